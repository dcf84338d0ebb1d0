//! Directed shooting (Wallace et al. 89): the shooter is cut into delta areas `a_k` with
//! centres `y_k`; every vertex `x` facing it receives irradiance
//! `dB_s * sum_k V(y_k, x) a_k cos(t_k) cos(t_x) / (pi r_k^2 + a_k)`, one shadow ray per delta
//! area (the `+ a_k` keeps the disk approximation finite as `r -> 0`); in the near field the
//! delta area's exact form factor replaces the approximation. Vertices carry the radiosity
//! that is displayed; a patch's received power, which it will shoot, is estimated from its
//! corners and its centre together.
//!
//! A group acting as one (see [`super::grouping`]) takes `q` rays per delta area to random
//! points on its members facing it, ignoring its own members; the fraction that arrives, `V_g`,
//! stands in for every member vertex's shadow ray, times its unoccluded form factor.
//!
//! Parallel over receivers; the group rays' points come from streams keyed by (seed,
//! iteration, group, delta area), so the result is the same on any number of threads.

use glam::{DVec3, Vec3};
use rayon::prelude::*;

use super::grouping::ReceivePlan;
use super::sampling::{DeltaArea, PatchSampler, delta_areas, polygon_form_factor};
use super::{Received, Topology};
use crate::rng::Rng;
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

/// What the shot needs to know of groups: the plan, `q`, and the stream for its random points.
pub(super) struct GroupReceiving<'a> {
    pub plan: &'a ReceivePlan,
    pub rays: u32,
    pub seed: u64,
    pub iteration: u32,
}

/// Per active group and delta area, the fraction of `q` rays from the delta area's centre to
/// random points on members facing it that arrive, ignoring the group's own members: the
/// group's visibility `V_g`. Also the rays it took.
fn group_visibility(
    scene: &Scene,
    bvh: &SceneBvh,
    shooter: PatchId,
    deltas: &[DeltaArea],
    groups: &GroupReceiving,
) -> (Vec<Vec<f64>>, u64) {
    let results: Vec<(Vec<f64>, u64)> = groups
        .plan
        .active
        .par_iter()
        .enumerate()
        .map(|(slot, group)| {
            let mut rays = 0u64;
            let visibility = deltas
                .iter()
                .enumerate()
                .map(|(k, delta)| {
                    let facing: Vec<(PatchId, f64)> = group
                        .all
                        .iter()
                        .map(|&p| (p, scene.patch(p)))
                        .filter(|(_, patch)| patch.normal.dot(delta.center - patch.centroid) > 0.0)
                        .map(|(p, patch)| (p, patch.area as f64))
                        .collect();
                    let total: f64 = facing.iter().map(|&(_, a)| a).sum();
                    if facing.is_empty() || total <= 0.0 {
                        return 0.0;
                    }
                    let mut rng = Rng::for_stream(groups.seed, &[groups.iteration as u64, slot as u64, k as u64]);
                    let mut arrived = 0u32;
                    for _ in 0..groups.rays {
                        // A member by area, then a uniform point on it.
                        let mut pick = rng.next_f64() * total;
                        let member = facing.iter().find(|&&(_, a)| {
                            pick -= a;
                            pick < 0.0
                        });
                        let member = member.unwrap_or(&facing[facing.len() - 1]).0;
                        let point = PatchSampler::new(scene, member).point(rng.next_f32(), rng.next_f32());
                        rays += 1;
                        let own = |p: PatchId| p == shooter || group.all.binary_search(&p).is_ok();
                        if !bvh.occluded_skipping(delta.center, point, own) {
                            arrived += 1;
                        }
                    }
                    arrived as f64 / groups.rays as f64
                })
                .collect();
            (visibility, rays)
        })
        .collect();
    let rays = results.iter().map(|(_, r)| r).sum();
    (results.into_iter().map(|(v, _)| v).collect(), rays)
}

pub(super) fn shoot(
    scene: &Scene,
    bvh: &SceneBvh,
    topology: &Topology,
    shooter: PatchId,
    unshot: DVec3,
    side: u32,
    groups: &GroupReceiving,
) -> Received {
    let deltas = delta_areas(scene, shooter, side);
    let shooter_normal = scene.patch(shooter).normal;
    let (visibility, group_rays) = group_visibility(scene, bvh, shooter, &deltas, groups);
    // A vertex receives through a group when every patch around it is in that active group.
    let vertex_slot = |v: usize| -> Option<u32> {
        let around = topology.patches_of(VertexId(v as u32));
        let first = groups.plan.slot(*around.first()?)?;
        around.iter().all(|&p| groups.plan.slot(p) == Some(first)).then_some(first)
    };
    // The summed form factor to the shooter from one receiving point, and the rays it took;
    // a point in an active group takes the group's visibility instead of a shadow ray.
    let factor_at = |point: Vec3, normal: Vec3, slot: Option<u32>| -> (f64, u32) {
        let mut factor = 0.0f64;
        let mut rays = 0u32;
        for (k, delta) in deltas.iter().enumerate() {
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
            let unoccluded = || {
                if (r2 as f64) < NEAR_FIELD * delta.diameter2 {
                    polygon_form_factor(point, normal, delta.outline())
                } else {
                    delta.area * (cos_source * cos_receiver) as f64 / (std::f64::consts::PI * r2 as f64 + delta.area)
                }
            };
            match slot {
                Some(slot) => factor += visibility[slot as usize][k] * unoccluded(),
                None => {
                    rays += 1;
                    if !bvh.occluded_leaving(shooter, delta.center, point) {
                        factor += unoccluded();
                    }
                }
            }
        }
        (factor, rays)
    };
    let vertex_factors: Vec<(f64, u32)> = scene
        .vertices
        .par_iter()
        .zip(&topology.receive_points)
        .enumerate()
        .with_min_len(256)
        .map(|(v, (vertex, &point))| factor_at(point, vertex.normal, vertex_slot(v)))
        .collect();
    let centre_factors: Vec<(f64, u32)> = scene
        .patches
        .par_iter()
        .enumerate()
        .with_min_len(256)
        .map(|(i, p)| factor_at(p.centroid, p.normal, groups.plan.slot(PatchId(i as u32))))
        .collect();

    let rays: u64 = vertex_factors.iter().chain(&centre_factors).map(|&(_, r)| r as u64).sum::<u64>() + group_rays;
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
