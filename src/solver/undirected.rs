//! Undirected shooting: `R` rays from stratified points of the shooter in stratified
//! cosine-distributed directions, each carrying `Phi / R`; a ray gives its energy to the
//! front of the patch it hits, or, if that patch is in a group acting as one, to the group's
//! members by their shares. A group shoots the `R` rays a patch would, member `p` shooting
//! `R_p` of them in proportion to its unshot power, each carrying `Phi_p / R_p`.
//!
//! A shot is traced, judged and delivered (`Rays::shoot`). Which groups act as one is judged
//! after the rays are traced, and only for the groups they reached: a late shot of a few dozen
//! rays reaches few of them, and judging every group (or even clearing a table the size of the
//! scene) would cost more than its rays. Under the default rule, traced hits
//! ([`super::grouping::traced`]), the shadow rays of the shares count among the shot's rays.
//!
//! Rays are traced in fixed batches on rayon. Each batch draws from its own random stream,
//! keyed by (seed, iteration, batch), and collects its hits in a list of its own: no locks on
//! the hot path. The lists are merged in batch order and summed in f64, so the result is the
//! same bit for bit whatever the number of threads.

use std::sync::atomic::{AtomicBool, Ordering};

use glam::DVec3;
use rayon::prelude::*;

use super::Received;
use super::grouping::GroupingSettings;
use super::grouping::groups::Groups;
use super::grouping::plan::{self, ActiveGroup, Source};
use super::grouping::traced::{KeptShares, TracedHits};
use crate::rng::Rng;
use crate::sampling::{PatchSampler, Strata, cosine_direction};
use crate::scene::{PatchId, Scene};
use crate::trace::SceneBvh;

/// Rays per batch: large enough to amortise scheduling, small enough to spread over threads.
const BATCH: u32 = 1024;

/// One patch's part of a shot: its rays and the power they carry between them.
#[derive(Clone, Copy, Debug)]
pub(super) struct RayShare {
    pub patch: PatchId,
    pub rays: u32,
    pub power: DVec3,
}

/// Who receives a shot's rays.
#[derive(Clone, Copy)]
pub(super) enum Receiving<'a> {
    /// Every patch on its own.
    Alone,
    /// Patches in groups, judged by `settings` for `source`.
    Grouped { groups: &'a Groups, settings: &'a GroupingSettings, source: &'a Source },
}

const NO_SLOT: u32 = u32::MAX;

struct Batch {
    emitter: usize,
    start: u32,
    end: u32,
}

#[derive(Default)]
struct BatchHits {
    /// The patches hit on their fronts.
    hits: Vec<u32>,
    back: u32,
    missed: u32,
}

/// Splits `rays` among the members of a shooting group in proportion to their unshot power
/// (largest remainders, so the counts sum to `rays`).
pub(super) fn share_rays(members: &[(PatchId, DVec3)], rays: u32) -> Vec<RayShare> {
    let total: f64 = members.iter().map(|(_, p)| p.element_sum()).sum();
    if total <= 0.0 {
        return Vec::new();
    }
    let exact: Vec<f64> = members.iter().map(|(_, p)| rays as f64 * p.element_sum() / total).collect();
    let mut counts: Vec<u32> = exact.iter().map(|e| e.floor() as u32).collect();
    let mut left = rays - counts.iter().sum::<u32>();
    let mut order: Vec<usize> = (0..members.len()).collect();
    order.sort_by(|&a, &b| (exact[b] - exact[b].floor()).total_cmp(&(exact[a] - exact[a].floor())).then(a.cmp(&b)));
    for &i in &order {
        if left == 0 {
            break;
        }
        counts[i] += 1;
        left -= 1;
    }
    members
        .iter()
        .zip(counts)
        .filter(|&(_, n)| n > 0)
        .map(|(&(patch, power), rays)| RayShare { patch, rays, power })
        .collect()
}

/// Draws a sweep's `rays` over `members` by their power (the channels' sum), systematically:
/// laid end to end, the members' powers are cut at `rays` evenly spaced points from `offset`
/// (in [0, 1) of a spacing), and a member gets as many rays as points fall in its power. Every
/// ray carries the same power, `total / rays` in sum, in its member's colour; a member's
/// expected rays are its share, so it sends what it held on average, and a member holding
/// less than a ray's worth sends a ray or nothing. Unlike [`share_rays`], which lets a weak
/// member keep what it holds for a later shot, nothing is kept: a sweep of thousands of weak
/// patches and a few hundred rays would otherwise leave most of them holding all they had.
pub(super) fn sweep_rays(members: &[(PatchId, DVec3)], rays: u32, offset: f64) -> Vec<RayShare> {
    let members: Vec<(PatchId, DVec3, f64)> =
        members.iter().map(|&(p, power)| (p, power, power.element_sum())).filter(|m| m.2 > 0.0).collect();
    let total: f64 = members.iter().map(|m| m.2).sum();
    if members.is_empty() || rays == 0 {
        return Vec::new();
    }
    let spacing = total / rays as f64;
    let (mut before, mut below) = (0.0, 0u32);
    let mut shares = Vec::new();
    for (i, &(patch, power, scalar)) in members.iter().enumerate() {
        before += scalar;
        // The last member's end is the last point, whatever the round-off of the sum.
        let points = if i + 1 == members.len() { rays } else { ((before / spacing + offset).floor() as u32).min(rays) };
        let n = points.saturating_sub(below);
        below = below.max(points);
        if n > 0 {
            shares.push(RayShare { patch, rays: n, power: power * (n as f64 * spacing / scalar) });
        }
    }
    shares
}

/// What a shot's rays brought each patch, summed, and the active group each patch receives
/// through: kept from shot to shot, and cleared between them, so that a shot of a few rays on
/// a large scene costs no pass over its patches. Also the traced-hits rule's kept shares.
pub(super) struct Accumulator {
    unshot: Vec<DVec3>,
    display: Vec<DVec3>,
    /// Per patch, its active group's index in the shot's parts, or `NO_SLOT`.
    slot: Vec<u32>,
    kept: KeptShares,
}

impl Accumulator {
    /// Forgets the kept shares, which name groups by their ids: for a solve that goes on with
    /// other groups.
    pub fn forget_groups(&mut self) {
        self.kept.forget();
    }

    pub fn new(patches: usize) -> Accumulator {
        Accumulator {
            unshot: vec![DVec3::ZERO; patches],
            display: vec![DVec3::ZERO; patches],
            slot: vec![NO_SLOT; patches],
            kept: KeptShares::default(),
        }
    }
}

/// One undirected shot: who shoots with how many rays, and the streams its rays draw from.
pub(super) struct Rays<'a> {
    pub scene: &'a Scene,
    pub bvh: &'a SceneBvh,
    /// The shooting members, each with its rays and the power they carry.
    pub emitters: &'a [RayShare],
    pub seed: u64,
    pub iteration: u32,
    /// Raised from another thread to abandon the shot: batches left are skipped, and the
    /// caller discards what came back.
    pub interrupt: &'a AtomicBool,
}

/// A shot's rays, traced: its batches, each with the patches its rays hit.
struct RayHits {
    batches: Vec<Batch>,
    results: Vec<BatchHits>,
}

impl RayHits {
    /// The patches hit on their fronts, in batch order.
    fn hits(&self) -> impl Iterator<Item = u32> + '_ {
        self.results.iter().flat_map(|r| r.hits.iter().copied())
    }
}

impl Rays<'_> {
    /// Traces the shot, judges which groups its rays reached act as one, and sums what each
    /// patch received; nothing if interrupted (the caller then discards the shot).
    pub fn shoot(&self, receiving: Receiving, accumulator: &mut Accumulator) -> Received {
        let Some(traced) = self.trace() else {
            return Received::default();
        };
        let Some((parts, shadow_rays)) = self.judge(&traced, receiving, &mut accumulator.kept) else {
            return Received::default();
        };
        let mut received = self.deliver(traced, &parts, accumulator);
        received.rays += shadow_rays;
        received
    }

    /// Every emitter's rays from stratified points in stratified cosine directions, in fixed
    /// batches on rayon, each on a random stream of its own; `None` if interrupted while the
    /// strata were shuffled.
    fn trace(&self) -> Option<RayHits> {
        let (scene, bvh, emitters, seed, iteration) = (self.scene, self.bvh, self.emitters, self.seed, self.iteration);
        let samplers: Vec<(PatchSampler, Strata)> = emitters
            .iter()
            .enumerate()
            .map(|(i, e)| {
                // Each emitter's shuffle has a stream of its own, apart from the batches'.
                let mut rng = Rng::for_stream(seed, &[iteration as u64, u64::MAX - i as u64]);
                Some((PatchSampler::new(scene, e.patch), Strata::new_unless(e.rays, &mut rng, self.interrupt)?))
            })
            .collect::<Option<_>>()?;
        let batches: Vec<Batch> = emitters
            .iter()
            .enumerate()
            .flat_map(|(i, e)| {
                (0..e.rays.div_ceil(BATCH)).map(move |b| Batch {
                    emitter: i,
                    start: b * BATCH,
                    end: ((b + 1) * BATCH).min(e.rays),
                })
            })
            .collect();
        let results = batches
            .par_iter()
            .enumerate()
            .map(|(index, batch)| {
                let emitter = &emitters[batch.emitter];
                let (sampler, strata) = &samplers[batch.emitter];
                let normal = scene.patch(emitter.patch).normal;
                let mut rng = Rng::for_stream(seed, &[iteration as u64, index as u64]);
                let mut out = BatchHits::default();
                // An abandoned shot skips its remaining batches; the caller discards it.
                if self.interrupt.load(Ordering::Relaxed) {
                    return out;
                }
                for i in batch.start..batch.end {
                    let (u, v) = strata.first(i, &mut rng);
                    let origin = sampler.point(u, v);
                    let (a, b) = strata.second(i, &mut rng);
                    let direction = cosine_direction(normal, a, b);
                    match bvh.closest_hit_leaving(emitter.patch, origin, direction) {
                        Some(hit) if scene.patch(hit.patch).normal.dot(direction) < 0.0 => out.hits.push(hit.patch.0),
                        Some(_) => out.back += 1,
                        None => out.missed += 1,
                    }
                }
                out
            })
            .collect();
        Some(RayHits { batches, results })
    }

    /// The groups the rays reached that act as one, and the shadow rays their shares took: under
    /// traced hits as [`TracedHits`] judges them, under the other rules as the plan does for
    /// the source. `None` if interrupted while kept shares were traced.
    fn judge(&self, traced: &RayHits, receiving: Receiving, kept: &mut KeptShares) -> Option<(Vec<ActiveGroup>, u64)> {
        let Receiving::Grouped { groups, settings, source } = receiving else {
            return Some((Vec::new(), 0));
        };
        let mut hits = vec![0u32; groups.len()];
        for hit in traced.hits() {
            if let Some(g) = groups.of(PatchId(hit)) {
                hits[g.index()] += 1;
            }
        }
        match settings.traced_hits() {
            Some(per_member) => {
                let rule = TracedHits {
                    scene: self.scene,
                    bvh: self.bvh,
                    groups,
                    emitters: self.emitters,
                    shooting_group: source.group,
                    per_member,
                    seed: self.seed,
                    iteration: self.iteration,
                    interrupt: self.interrupt,
                };
                rule.judge(&hits, kept)
            }
            None => {
                let reached: Vec<_> = groups.ids().filter(|g| hits[g.index()] > 0).collect();
                Some((plan::judge(self.scene, groups, settings, source, &reached, true), 0))
            }
        }
    }

    /// Sums what each ray brought the patch it hit or, where that patch is in an active group a
    /// ray reached, the group's members by their shares; merged in batch order, each patch's
    /// sums adding in that order. Per patch, power for its unshot (and absorbed) radiosity and
    /// power for its displayed radiosity; they differ only under the paper's weighting.
    fn deliver(&self, traced: RayHits, parts: &[ActiveGroup], accumulator: &mut Accumulator) -> Received {
        let Accumulator { unshot, display, slot, .. } = accumulator;
        for (i, part) in parts.iter().enumerate() {
            for &p in &part.all {
                slot[p.index()] = i as u32;
            }
        }
        let mut reached = vec![false; parts.len()];
        for hit in traced.hits() {
            if let Some(r) = reached.get_mut(slot[hit as usize] as usize) {
                *r = true;
            }
        }
        let shares: Vec<_> =
            parts.par_iter().zip(&reached).map(|(group, &reached)| reached.then(|| group.shares(self.scene))).collect();
        let mut touched: Vec<u32> = Vec::new();
        let (mut back, mut escaped) = (DVec3::ZERO, DVec3::ZERO);
        let mut group_energy = vec![DVec3::ZERO; parts.len()];
        for (batch, result) in traced.batches.iter().zip(traced.results) {
            let emitter = &self.emitters[batch.emitter];
            let ray_energy = emitter.power / emitter.rays as f64;
            back += ray_energy * result.back as f64;
            escaped += ray_energy * result.missed as f64;
            for hit in result.hits {
                let part = slot[hit as usize] as usize;
                // A group whose raster finds every member hidden does not act as one: the member
                // hit receives alone.
                if let Some(Some(Some(_))) = shares.get(part) {
                    group_energy[part] += ray_energy;
                    continue;
                }
                let patch = hit as usize;
                if unshot[patch] == DVec3::ZERO {
                    touched.push(patch as u32);
                }
                unshot[patch] += ray_energy;
                display[patch] += ray_energy;
            }
        }
        for (shares, energy) in shares.iter().zip(&group_energy) {
            let Some(Some(shares)) = shares else { continue };
            for share in shares.iter() {
                let p = share.patch.index();
                if unshot[p] == DVec3::ZERO && display[p] == DVec3::ZERO {
                    touched.push(share.patch.0);
                }
                unshot[p] += *energy * share.unshot;
                display[p] += *energy * share.display;
            }
        }
        for part in parts {
            for &p in &part.all {
                slot[p.index()] = NO_SLOT;
            }
        }
        touched.sort_unstable();
        touched.dedup();
        // Taken out, the sums leave the accumulator zero for the next shot.
        let patches = touched
            .into_iter()
            .map(|p| {
                let p = p as usize;
                (PatchId(p as u32), std::mem::take(&mut unshot[p]), std::mem::take(&mut display[p]))
            })
            .collect();
        Received {
            patches,
            vertices: Vec::new(),
            back,
            escaped,
            rays: self.emitters.iter().map(|e| e.rays as u64).sum::<u64>(),
            grouped_patches: parts.iter().map(|g| g.all.len()).sum(),
            active_groups: parts.len(),
            ..Received::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Members from far below a ray's worth to many rays' worth, in colours of their own.
    fn members() -> Vec<(PatchId, DVec3)> {
        (0..40u32)
            .map(|i| {
                let scale = 10f64.powi(i as i32 % 5 - 3) * (1.0 + i as f64 / 7.0);
                (PatchId(i), DVec3::new(1.0, 0.5 + (i % 3) as f64 * 0.2, 0.1 * (i % 4) as f64) * scale)
            })
            .chain([(PatchId(40), DVec3::ZERO)])
            .collect()
    }

    /// Every offset draws exactly the rays asked for, every ray carrying the same power in sum,
    /// so the sweep sends the sum of what its members held; over the offsets, each member sends
    /// what it held, channel by channel, and one holding nothing gets no ray.
    #[test]
    fn a_sweep_sends_what_each_member_held_on_average() {
        let members = members();
        let total: f64 = members.iter().map(|(_, p)| p.element_sum()).sum();
        let rays = 50;
        let offsets = 4000;
        let mut sent = vec![DVec3::ZERO; members.len()];
        for k in 0..offsets {
            let shares = sweep_rays(&members, rays, (k as f64 + 0.5) / offsets as f64);
            assert_eq!(shares.iter().map(|s| s.rays).sum::<u32>(), rays);
            let sum: f64 = shares.iter().map(|s| s.power.element_sum()).sum();
            assert!((sum / total - 1.0).abs() < 1e-12, "sent {sum} of {total}");
            for s in &shares {
                assert!((s.power.element_sum() / s.rays as f64 / (total / rays as f64) - 1.0).abs() < 1e-12);
                sent[s.patch.index()] += s.power / offsets as f64;
            }
        }
        assert_eq!(sent[40], DVec3::ZERO);
        for ((_, held), sent) in members.iter().zip(&sent) {
            // Evenly spaced offsets sample the draw to 1 / offsets of a ray's worth.
            let tolerance = total / rays as f64 / offsets as f64 + 1e-12 * total;
            assert!((*sent - *held).abs().max_element() <= tolerance, "sent {sent}, held {held}");
        }
    }
}
