//! Measures of a solution's quality that need no reference.

use glam::DVec3;

use crate::scene::{ObjectId, Scene};

/// Luminance of linear RGB (Rec. 709 weights).
pub fn luminance(rgb: DVec3) -> f64 {
    rgb.dot(DVec3::new(0.2126, 0.7152, 0.0722))
}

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

/// The difference between two solutions over some patches, relative to the second: the
/// area-weighted RMS of the luminance difference over the area-weighted RMS luminance of
/// `reference`. Normalising by the whole set rather than patch by patch keeps dark patches,
/// where any relative error is huge, from drowning the measure.
pub fn relative_rms(
    scene: &Scene,
    patches: impl IntoIterator<Item = crate::scene::PatchId>,
    radiosity: &[DVec3],
    reference: &[DVec3],
) -> f64 {
    let (mut difference, mut total) = (0.0, 0.0);
    for p in patches {
        let area = scene.patch(p).area as f64;
        let (value, truth) = (luminance(radiosity[p.index()]), luminance(reference[p.index()]));
        difference += area * (value - truth).powi(2);
        total += area * truth * truth;
    }
    if total > 0.0 { (difference / total).sqrt() } else { 0.0 }
}

/// The area-weighted mean luminance of some patches.
pub fn mean_luminance(
    scene: &Scene,
    patches: impl IntoIterator<Item = crate::scene::PatchId>,
    radiosity: &[DVec3],
) -> f64 {
    let (mut sum, mut area) = (0.0, 0.0);
    for p in patches {
        let a = scene.patch(p).area as f64;
        sum += a * luminance(radiosity[p.index()]);
        area += a;
    }
    if area > 0.0 { sum / area } else { 0.0 }
}
