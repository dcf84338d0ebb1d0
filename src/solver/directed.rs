//! Directed shooting (Wallace et al. 89): the shooter is cut into delta areas `a_k` with
//! centres `y_k`; every vertex `x` facing it receives irradiance
//! `dB_s * sum_k V(y_k, x) a_k cos(t_k) cos(t_x) / (pi r_k^2 + a_k)`, one shadow ray per delta
//! area (the `+ a_k` keeps the disk approximation finite as `r -> 0`); in the near field the
//! delta area's exact form factor replaces the approximation. Vertices carry the radiosity
//! that is displayed; a patch's received power, which it will shoot, is estimated from its
//! corners and its centre together.
//!
//! Parallel over vertices; no randomness, so the result is the same on any number of threads.

use glam::{DVec3, Vec3};
use rayon::prelude::*;

use super::sampling::{delta_areas, polygon_form_factor};
use super::{Received, Topology};
use crate::scene::{PatchId, Scene, VertexId};
use crate::trace::SceneBvh;

/// Closer than `sqrt(NEAR_FIELD)` of its diameters to a delta area, the disk approximation
/// (exact for a coaxial disk, with the cosines taken at the centres) is not good enough: across
/// a delta area beside the receiver the cosines change completely, and further out its error
/// falls only as `(diameter / r)^2`. There the unoccluded factor is computed exactly from the
/// delta area's outline, still with the one shadow ray to its centre. Measured: the disk
/// approximation alone reads 8% low on two perpendicular squares sharing an edge, and 2% low
/// for a point under a disk of twice its height in radius; beyond seven diameters its error is
/// below 0.1%.
const NEAR_FIELD: f64 = 50.0;

pub(super) fn shoot(
    scene: &Scene,
    bvh: &SceneBvh,
    topology: &Topology,
    shooter: PatchId,
    unshot: DVec3,
    side: u32,
) -> Received {
    let deltas = delta_areas(scene, shooter, side);
    let shooter_normal = scene.patch(shooter).normal;
    // The summed form factor to the shooter from one receiving point, and the rays it took.
    let factor_at = |point: Vec3, normal: Vec3| -> (f64, u32) {
        let mut factor = 0.0f64;
        let mut rays = 0u32;
        for delta in &deltas {
            let to_source = delta.center - point;
            let r2 = to_source.length_squared();
            if r2 == 0.0 {
                continue;
            }
            let r = r2.sqrt();
            let cos_receiver = normal.dot(to_source) / r;
            let cos_source = -shooter_normal.dot(to_source) / r;
            if cos_receiver <= 0.0 || cos_source <= 0.0 {
                continue;
            }
            rays += 1;
            if !bvh.occluded_leaving(shooter, delta.center, point) {
                factor += if (r2 as f64) < NEAR_FIELD * delta.diameter2 {
                    polygon_form_factor(point, normal, delta.outline())
                } else {
                    delta.area * (cos_source * cos_receiver) as f64 / (std::f64::consts::PI * r2 as f64 + delta.area)
                };
            }
        }
        (factor, rays)
    };
    let vertex_factors: Vec<(f64, u32)> = scene
        .vertices
        .par_iter()
        .zip(&topology.receive_points)
        .with_min_len(256)
        .map(|(vertex, &point)| factor_at(point, vertex.normal))
        .collect();
    let centre_factors: Vec<(f64, u32)> =
        scene.patches.par_iter().with_min_len(256).map(|p| factor_at(p.centroid, p.normal)).collect();

    let rays: u64 = vertex_factors.iter().chain(&centre_factors).map(|&(_, r)| r as u64).sum();
    let vertices: Vec<(VertexId, DVec3)> = vertex_factors
        .iter()
        .enumerate()
        .filter(|(_, (f, _))| *f > 0.0)
        .map(|(v, &(f, _))| (VertexId(v as u32), unshot * f))
        .collect();

    // A patch receives its area times the mean factor over its surface, estimated from its
    // corners and its centre with the weights that cancel both rules' leading error terms:
    // (2 * centre + mean of corners) / 3, as Simpson's rule is (2 * midpoint + trapezoid) / 3.
    let mut delivered = DVec3::ZERO;
    let mut patches: Vec<(PatchId, DVec3, DVec3)> = Vec::new();
    for (i, patch) in scene.patches.iter().enumerate() {
        let corners = patch.vertices();
        let corner_mean = corners.iter().map(|v| vertex_factors[v.index()].0).sum::<f64>() / corners.len() as f64;
        let mean_factor = (2.0 * centre_factors[i].0 + corner_mean) / 3.0;
        if mean_factor > 0.0 {
            let incident = unshot * mean_factor * patch.area as f64;
            delivered += incident;
            patches.push((PatchId(i as u32), incident, incident));
        }
    }
    let shot = unshot * scene.patch(shooter).area as f64;
    Received { patches, vertices, back: DVec3::ZERO, escaped: shot - delivered, rays }
}
