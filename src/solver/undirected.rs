//! Undirected shooting: `R` rays from stratified points of the shooter in stratified
//! cosine-distributed directions, each carrying `Phi / R`; a ray gives its energy to the
//! front of the patch it hits.
//!
//! Rays are traced in fixed batches on rayon. Each batch draws from its own random stream,
//! keyed by (seed, iteration, batch), and collects its hits in a list of its own: no locks on
//! the hot path. The lists are merged in batch order and summed in f64, so the result is the
//! same bit for bit whatever the number of threads.

use glam::DVec3;
use rayon::prelude::*;

use super::Received;
use super::sampling::{PatchSampler, Strata, cosine_direction};
use crate::rng::Rng;
use crate::scene::{PatchId, Scene};
use crate::trace::SceneBvh;

/// Rays per batch: large enough to amortise scheduling, small enough to spread over threads.
const BATCH: u32 = 1024;

/// What one batch of rays found: energy weights (in units of one ray's energy) per patch hit.
#[derive(Default)]
struct BatchHits {
    hits: Vec<(u32, f64)>,
    back: u32,
    missed: u32,
}

pub(super) fn shoot(
    scene: &Scene,
    bvh: &SceneBvh,
    shooter: PatchId,
    power: DVec3,
    rays: u32,
    seed: u64,
    iteration: u32,
) -> Received {
    let sampler = PatchSampler::new(scene, shooter);
    let normal = scene.patch(shooter).normal;
    // The shuffle has a stream of its own, apart from the batches'.
    let strata = Strata::new(rays, &mut Rng::for_stream(seed, &[iteration as u64, u64::MAX]));
    let batches: Vec<BatchHits> = (0..rays.div_ceil(BATCH))
        .into_par_iter()
        .map(|batch| {
            let mut rng = Rng::for_stream(seed, &[iteration as u64, batch as u64]);
            let mut out = BatchHits::default();
            for i in batch * BATCH..((batch + 1) * BATCH).min(rays) {
                let (u, v) = strata.first(i, &mut rng);
                let origin = sampler.point(u, v);
                let (a, b) = strata.second(i, &mut rng);
                let direction = cosine_direction(normal, a, b);
                match bvh.closest_hit_leaving(shooter, origin, direction) {
                    Some(hit) if scene.patch(hit.patch).normal.dot(direction) < 0.0 => {
                        out.hits.push((hit.patch.0, 1.0))
                    }
                    Some(_) => out.back += 1,
                    None => out.missed += 1,
                }
            }
            out
        })
        .collect();

    let ray_energy = power / rays as f64;
    let (mut back, mut missed) = (0u64, 0u64);
    let mut hits: Vec<(u32, f64)> = Vec::with_capacity(batches.iter().map(|b| b.hits.len()).sum());
    for batch in batches {
        back += batch.back as u64;
        missed += batch.missed as u64;
        hits.extend(batch.hits);
    }
    // A stable sort keeps batch order among equal patches: the sums below are deterministic.
    hits.sort_by_key(|&(p, _)| p);
    let mut patches: Vec<(PatchId, DVec3)> = Vec::new();
    for chunk in hits.chunk_by(|a, b| a.0 == b.0) {
        let weight: f64 = chunk.iter().map(|&(_, w)| w).sum();
        patches.push((PatchId(chunk[0].0), ray_energy * weight));
    }
    Received {
        patches,
        vertices: Vec::new(),
        back: ray_energy * back as f64,
        escaped: ray_energy * missed as f64,
        rays: rays as u64,
    }
}
