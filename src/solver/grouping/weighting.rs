//! How an active group shares out what it receives among its members: by their solid angles
//! (`sum`), the paper's normalisation (`paper`), or their visible projected areas (`visible`).

use super::plan::View;
use super::raster::VisibilityRaster;
use crate::scene::{PatchId, Scene};

/// How a group shares out the energy of a ray that hits it (undirected receiving).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Weighting {
    // The aliases read what the viewer kept before the result JSON took these names.
    /// In proportion to the members' solid angles, normalised by their sum: energy is right,
    /// but lit members come out too dark where members overlap (the paper's dilemma).
    #[serde(alias = "Sum")]
    Sum,
    /// The paper's answer: displayed radiosity normalised by the group's geometric solid angle
    /// (its silhouette), unshot radiosity by the sum of solid angles.
    #[serde(alias = "Paper")]
    Paper,
    /// In proportion to each member's visible projected area, from an orthographic depth
    /// raster of the group along the source direction: hidden members get nothing and the
    /// weights sum to the silhouette, so energy and shading are both right.
    #[serde(alias = "Visible")]
    Visible,
}

impl Weighting {
    pub fn name(self) -> &'static str {
        match self {
            Weighting::Sum => "sum",
            Weighting::Paper => "paper",
            Weighting::Visible => "visible",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub(in crate::solver) struct Share {
    pub patch: PatchId,
    /// Fraction of the group's energy added to the member's displayed radiosity.
    pub display: f64,
    /// Fraction added to its unshot radiosity.
    pub unshot: f64,
    /// Fraction of its projected area that the other members leave visible from the source:
    /// from the raster under `visible`, 1 under `sum` and `paper`. Directed receiving scales
    /// the member's light by it, so shadows inside a group survive grouping.
    pub visible: f64,
}

/// The members' shares as `view` sees them; `None` when no member faces the source.
pub(super) fn shares(
    scene: &Scene,
    members: &[(PatchId, f64)],
    occluders: impl FnOnce() -> Vec<PatchId>,
    view: View,
) -> Option<Vec<Share>> {
    let View { direction, r, weighting, source, size } = view;
    let facing: Vec<(PatchId, f64)> = members.iter().copied().filter(|&(_, w)| w > 0.0).collect();
    let total: f64 = facing.iter().map(|&(_, w)| w).sum();
    if facing.is_empty() || total <= 0.0 {
        return None;
    }
    let r2 = r as f64 * r as f64;
    let ids = || facing.iter().map(|&(p, _)| p).collect::<Vec<_>>();
    Some(match weighting {
        Weighting::Sum => facing
            .iter()
            .map(|&(patch, w)| Share { patch, display: w / total, unshot: w / total, visible: 1.0 })
            .collect(),
        Weighting::Paper => {
            // The paper's geometric solid angle is the members' own silhouette: no occluders.
            let raster = VisibilityRaster::new(scene, &ids(), &[], direction, size);
            let geometric = raster.silhouette_area() / r2;
            let display_norm = if geometric > 0.0 { geometric } else { total };
            facing
                .iter()
                .map(|&(patch, w)| Share { patch, display: w / display_norm, unshot: w / total, visible: 1.0 })
                .collect()
        }
        Weighting::Visible => {
            let raster = VisibilityRaster::new(scene, &ids(), &occluders(), direction, size);
            // A ray of the source reaches a member's visible area in proportion to the solid
            // angle it subtends and the source's cosine towards it: the nearest members of a
            // group three radii off, at half its distance, take four times the light of the
            // farthest, at one and a half times it.
            let spread: Vec<f64> = facing
                .iter()
                .zip(&raster.visible_area)
                .map(|(&(patch, _), &v)| {
                    let to_member = scene.patch(patch).centroid - source.center;
                    let d2 = to_member.length_squared().max(f32::MIN_POSITIVE) as f64;
                    let cos = source.normal.map_or(1.0, |n| (n.dot(to_member) as f64 / d2.sqrt()).max(0.0));
                    v * cos * r2 / d2
                })
                .collect();
            let (visible, reached): (f64, f64) = (raster.visible_area.iter().sum(), spread.iter().sum());
            if visible <= 0.0 || reached <= 0.0 {
                return None;
            }
            // A member covering few pixels reads its visible fraction coarsely (0, or twice
            // its area); it is drawn towards the group's mean fraction with the weight of
            // `PRIOR_PIXELS` pixels, so only members the raster resolves speak for themselves.
            let mean_fraction = visible / (total * r2);
            let prior = PRIOR_PIXELS * raster.full_pixel_area;
            facing
                .iter()
                .zip(&raster.visible_area)
                .zip(&spread)
                .map(|((&(patch, w), &v), &spread)| Share {
                    patch,
                    display: spread / reached,
                    unshot: spread / reached,
                    visible: (v + prior * mean_fraction) / (w * r2 + prior),
                })
                .collect()
        }
    })
}

/// See [`shares`]: how many pixels of evidence a member's visible fraction must outweigh, in
/// pixels of a full-sized raster of the same extent (a coarser raster of a small part weighs its
/// evidence by area, as a full one would).
const PRIOR_PIXELS: f64 = 16.0;
