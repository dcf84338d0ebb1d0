//! Gathering at a patch: the light that reaches it, estimated from its own samples rather than
//! from the shots that happen to hit it. What the reference's discrete solve
//! ([`crate::analysis::discrete`]) and the solver's gathered light
//! ([`crate::solver::Settings::gather`]) both draw on.
//!
//! - **Indirect**: cosine-distributed rays from stratified uniform points of the patch; the
//!   fraction that first meets the front of patch `j` estimates the form factor `F_ij`
//!   without bias (a back face or a miss counts for nothing).
//! - **Direct**: at points of the patch (stratified, or the caller's), every cell of every
//!   emitter adds its exact unoccluded form factor times the visibility of a random point in
//!   the cell.

use glam::Vec3;

use crate::rng::Rng;
use crate::sampling::{DeltaArea, EmitterCells, PatchSampler, Strata, cosine_direction, polygon_form_factor};
use crate::scene::{PatchId, Scene};
use crate::trace::SceneBvh;

/// Traces `n` gathering rays (closest hits) from `patch`, calling `hit` with the patch whose
/// front each ray first meets.
pub fn gather_hits(scene: &Scene, bvh: &SceneBvh, patch: PatchId, n: u32, rng: &mut Rng, mut hit: impl FnMut(PatchId)) {
    let normal = scene.patch(patch).normal;
    let sampler = PatchSampler::new(scene, patch);
    let strata = Strata::new(n, rng);
    for r in 0..n {
        let (u, v) = strata.first(r, rng);
        let origin = sampler.point(u, v);
        let (a, b) = strata.second(r, rng);
        let direction = cosine_direction(normal, a, b);
        if let Some(h) = bvh.closest_hit_leaving(patch, origin, direction)
            && scene.patch(h.patch).normal.dot(direction) < 0.0
        {
            hit(h.patch);
        }
    }
}

/// Adds to `factors[e]` the form factor from `patch` to emitter `e` (in [`EmitterCells`]
/// order) estimated at `n` stratified points, each cell's seen through one random point of
/// it; returns the shadow rays traced.
pub fn direct_factors(
    scene: &Scene,
    bvh: &SceneBvh,
    emitters: &EmitterCells,
    patch: PatchId,
    n: u32,
    rng: &mut Rng,
    factors: &mut [f64],
) -> u64 {
    let strata = Strata::new(n, rng);
    direct_factors_at(scene, bvh, emitters, patch, n, |r, rng| strata.first(r, rng), rng, factors)
}

/// As [`direct_factors`], point `r` of the `n` being `point(r, rng)` of the patch's unit
/// square.
#[allow(clippy::too_many_arguments)]
pub fn direct_factors_at(
    scene: &Scene,
    bvh: &SceneBvh,
    emitters: &EmitterCells,
    patch: PatchId,
    n: u32,
    mut point: impl FnMut(u32, &mut Rng) -> (f32, f32),
    rng: &mut Rng,
    factors: &mut [f64],
) -> u64 {
    let normal = scene.patch(patch).normal;
    let sampler = PatchSampler::new(scene, patch);
    let mut rays = 0;
    for r in 0..n {
        let (u, v) = point(r, rng);
        let x = sampler.point(u, v);
        for (e, &emitter) in emitters.patches.iter().enumerate() {
            if emitter == patch {
                continue;
            }
            let whole = emitters.whole(e);
            // Emitters are planar and shine from their front only.
            if scene.patch(emitter).normal.dot(x - whole.center) <= 0.0 {
                continue;
            }
            let mut sum = 0.0;
            for cell in emitters.seen_from(e, x) {
                let y = point_in(cell, rng.next_f32(), rng.next_f32());
                let unoccluded = polygon_form_factor(x, normal, cell.outline());
                if unoccluded <= 0.0 {
                    continue;
                }
                rays += 1;
                if !bvh.occluded_leaving_any(y, x, |p| p == emitter || p == patch) {
                    sum += unoccluded;
                }
            }
            factors[e] += sum / n as f64;
        }
    }
    rays
}

/// A uniform point of a delta area (a quad cell bilinearly, which is uniform for the
/// parallelograms a planar quad's grid makes, or a triangle).
fn point_in(cell: &DeltaArea, u: f32, v: f32) -> Vec3 {
    let c = &cell.corners;
    if cell.corner_count == 4 {
        c[0].lerp(c[1], u).lerp(c[3].lerp(c[2], u), v)
    } else {
        let su = u.sqrt();
        c[0] * (1.0 - su) + c[1] * (su * (1.0 - v)) + c[2] * (su * v)
    }
}
