//! Measures of a solution's quality: alone (how rough an object's light looks) and against a
//! reference (how far its radiosities and its picture lie from a converged solution).

use glam::DVec3;

use super::render::Picture;
use crate::scene::{ObjectId, PatchId, Scene};

pub use crate::solver::solution::luminance;

/// How rough the light on an object looks, as a number: see [`neighbour_roughness`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Roughness {
    /// RMS relative luminance difference over the pairs.
    pub value: f64,
    pub pairs: usize,
}

/// Aliasing on an object without a reference: each patch is paired with the nearest patch of
/// the same object that faces the same way (normals within 1 degree) and is about as large
/// (areas within 10%), as each key top with the next key's; the roughness is the RMS over the
/// distinct pairs of their luminance difference relative to the pair's mean. Smoothly varying
/// light gives a small value; the speckle of too few rays on many small patches a large one.
pub fn neighbour_roughness(scene: &Scene, object: ObjectId, radiosity: &[DVec3]) -> Roughness {
    let ids: Vec<usize> = scene.object(object).patch_ids().map(|p| p.index()).collect();
    let same_way = 1.0f32.to_radians().cos();
    let mut pairs: Vec<(usize, usize)> = Vec::new();
    for &i in &ids {
        let a = &scene.patches[i];
        let nearest = ids
            .iter()
            .filter(|&&j| j != i)
            .filter(|&&j| {
                let b = &scene.patches[j];
                a.normal.dot(b.normal) >= same_way && (a.area - b.area).abs() <= 0.1 * a.area.max(b.area)
            })
            .min_by(|&&j, &&k| {
                let dj = scene.patches[j].centroid.distance_squared(a.centroid);
                let dk = scene.patches[k].centroid.distance_squared(a.centroid);
                dj.total_cmp(&dk).then(j.cmp(&k))
            });
        if let Some(&j) = nearest {
            pairs.push((i.min(j), i.max(j)));
        }
    }
    pairs.sort_unstable();
    pairs.dedup();
    let (mut sum, mut count) = (0.0, 0usize);
    for &(i, j) in &pairs {
        let (a, b) = (luminance(radiosity[i]), luminance(radiosity[j]));
        let mean = 0.5 * (a + b);
        if mean > 0.0 {
            sum += ((a - b) / mean).powi(2);
            count += 1;
        }
    }
    Roughness { value: if count > 0 { (sum / count as f64).sqrt() } else { 0.0 }, pairs: count }
}

/// How far a solution lies from a reference over some patches, in the luminance of the
/// reflected radiosity `B - E`: an emitter's own emission is exact in both and, thousands of
/// times brighter than the rest, would swamp the measure.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PatchError {
    /// Area-weighted RMS of the difference over the area-weighted RMS of the reference.
    /// Normalising by the whole set rather than patch by patch keeps dark patches, where any
    /// relative error is huge, from drowning the measure.
    pub relative_rms: f64,
    /// The largest difference of one patch, over the same RMS of the reference.
    pub largest: f64,
    /// The patch with the largest difference (None for an empty set).
    pub largest_patch: Option<PatchId>,
    /// Relative difference of the power leaving the set (area times radiosity, summed).
    pub power: f64,
    /// The area-weighted sum of the squared differences, `sum A (B - B_ref)^2`: what the set
    /// adds to the squared error of any set that holds it (see [`Comparison::share`]).
    pub squared_difference: f64,
}

/// See [`PatchError`]. A set the reference leaves dark measures 0 throughout.
pub fn patch_error(
    scene: &Scene,
    patches: impl IntoIterator<Item = PatchId>,
    radiosity: &[DVec3],
    reference: &[DVec3],
) -> PatchError {
    let (mut difference, mut total, mut area, mut power, mut reference_power) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let mut largest: Option<(f64, PatchId)> = None;
    // A patch the reference does not measure (NaN: wholly covered on the refined mesh the
    // reference was made on, see `reference::CoarseMeans`) counts for nothing.
    for p in patches.into_iter().filter(|p| reference[p.index()].is_finite()) {
        let a = scene.patch(p).area as f64;
        let emission = scene.patch(p).emission.as_dvec3();
        let (value, truth) = (luminance(radiosity[p.index()] - emission), luminance(reference[p.index()] - emission));
        difference += a * (value - truth).powi(2);
        total += a * truth * truth;
        area += a;
        power += a * value;
        reference_power += a * truth;
        if largest.is_none_or(|(d, _)| (value - truth).abs() > d) {
            largest = Some(((value - truth).abs(), p));
        }
    }
    let rms = if area > 0.0 { (total / area).sqrt() } else { 0.0 };
    let relative = |x: f64, of: f64| if of > 0.0 { x / of } else { 0.0 };
    PatchError {
        relative_rms: relative(difference.sqrt(), total.sqrt()),
        largest: relative(largest.map_or(0.0, |(d, _)| d), rms),
        largest_patch: largest.map(|(_, p)| p),
        power: relative(power - reference_power, reference_power),
        squared_difference: difference,
    }
}

/// The area-weighted RMS relative difference of [`PatchError`] alone.
pub fn relative_rms(
    scene: &Scene,
    patches: impl IntoIterator<Item = PatchId>,
    radiosity: &[DVec3],
    reference: &[DVec3],
) -> f64 {
    patch_error(scene, patches, radiosity, reference).relative_rms
}

/// A solution against a reference over the scene and over each object.
#[derive(Clone, Debug, PartialEq)]
pub struct Comparison {
    pub scene: PatchError,
    /// (object name, error over its patches), in the scene's order.
    pub objects: Vec<(String, PatchError)>,
}

impl Comparison {
    /// The part of the scene's squared error that some of its patches make (0 where the scene
    /// is exact): the objects' parts sum to 1. Where the error is, not how large it is: a
    /// tiny object far off can hold most of the scene's error, and then only a better answer
    /// there makes the scene's figure better.
    pub fn share(&self, part: &PatchError) -> f64 {
        let whole = self.scene.squared_difference;
        if whole > 0.0 { part.squared_difference / whole } else { 0.0 }
    }

    /// The object whose own relative RMS error is largest, the first of equals: what a person
    /// looking at the picture notices first (a keyboard's keys far off on a desk that is right
    /// shows in it, but hardly in the scene's figure). `None` for a scene without objects.
    pub fn worst_object(&self) -> Option<(&str, &PatchError)> {
        self.objects
            .iter()
            .reduce(|worst, o| if o.1.relative_rms > worst.1.relative_rms { o } else { worst })
            .map(|(name, e)| (name.as_str(), e))
    }

    /// The scene's error and its worst object's.
    pub fn errors(&self) -> Errors {
        Errors {
            scene: self.scene.relative_rms,
            worst_object: self.worst_object().map_or(0.0, |(_, e)| e.relative_rms),
        }
    }
}

/// The two figures a solve is judged by as it goes: the scene's error and its worst object's
/// (see [`Comparison::worst_object`]), both relative RMS.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Errors {
    pub scene: f64,
    pub worst_object: f64,
}

/// Compares patch radiosities over the scene and object by object.
pub fn compare(scene: &Scene, radiosity: &[DVec3], reference: &[DVec3]) -> Comparison {
    Comparison {
        scene: patch_error(scene, scene.patch_ids(), radiosity, reference),
        objects: scene
            .objects
            .iter()
            .map(|o| (o.name.clone(), patch_error(scene, o.patch_ids(), radiosity, reference)))
            .collect(),
    }
}

/// RMS difference of two pictures as they are shown, in 8-bit sRGB levels (0 to 255), both
/// under the reference picture's automatic exposure, so a picture is judged as a viewer would
/// see it beside the reference.
pub fn image_rmse(picture: &Picture, reference: &Picture) -> f64 {
    assert_eq!((picture.width, picture.height), (reference.width, reference.height), "pictures of one size");
    let exposure = reference.auto_exposure();
    let (a, b) = (picture.to_srgb8(exposure), reference.to_srgb8(exposure));
    if a.is_empty() {
        return 0.0;
    }
    let sum: f64 = a.iter().zip(&b).map(|(&x, &y)| (x as f64 - y as f64).powi(2)).sum();
    (sum / a.len() as f64).sqrt()
}

/// The area-weighted mean luminance of some patches.
pub fn mean_luminance(scene: &Scene, patches: impl IntoIterator<Item = PatchId>, radiosity: &[DVec3]) -> f64 {
    let (mut sum, mut area) = (0.0, 0.0);
    for p in patches {
        let a = scene.patch(p).area as f64;
        sum += a * luminance(radiosity[p.index()]);
        area += a;
    }
    if area > 0.0 { sum / area } else { 0.0 }
}
