//! Undirected shooting: `R` rays from stratified points of the shooter in stratified
//! cosine-distributed directions, each carrying `Phi / R`; a ray gives its energy to the
//! front of the patch it hits, or, if that patch is in a group acting as one, to the group's
//! members by their shares. A group shoots the `R` rays a patch would, member `p` shooting
//! `R_p` of them in proportion to its unshot power, each carrying `Phi_p / R_p`.
//!
//! Which groups act as one is judged after the rays are traced, and only for the groups they
//! reached: a late shot of a few dozen rays reaches few of them, and judging every group (or
//! even clearing a table the size of the scene) would cost more than its rays. Under the
//! default traced-hits rule a group acts whole where the shot's rays hit it often for its size,
//! and its members' shares are form factors traced to the shooter (the shadow rays count among
//! the shot's rays); it also acts whole where one patch's shot hits it [`KEPT_HITS`] times, by
//! shares traced for that patch once and kept for its shots in the later passes (see
//! [`Accumulator`]); elsewhere its members receive alone.
//!
//! Rays are traced in fixed batches on rayon. Each batch draws from its own random stream,
//! keyed by (seed, iteration, batch), and collects its hits in a list of its own: no locks on
//! the hot path. The lists are merged in batch order and summed in f64, so the result is the
//! same bit for bit whatever the number of threads.

use std::sync::atomic::{AtomicBool, Ordering};

use glam::DVec3;
use rayon::prelude::*;

use super::Received;
use super::grouping::{self, ActiveGroup, GroupingSettings, Source};
use super::groups::{GroupId, Groups};
use super::sampling::{PatchSampler, Strata, cosine_direction};
use crate::rng::Rng;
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
pub(super) enum Receivers<'a> {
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

/// The random stream of the traced shares, apart from the rays' batches.
const TRACED_STREAM: u64 = u64::MAX / 2;

/// The random stream of the kept shares, apart from both.
const KEPT_STREAM: u64 = u64::MAX / 2 - 1;

/// A shot of one patch that hits a group at least this often makes the group's shares for that
/// shooter and keeps them for the rest of the solve (see [`Accumulator::kept`]). One patch that
/// shoots so many rays at a group is a strong shooter for it, and shoots again every pass, so
/// the shadow rays are spent once for every later hit; a weaker one's hits go member by member.
pub const KEPT_HITS: u32 = 8;

/// Each member's weight towards what `emitters` send to `members`: its area times the sum,
/// over `rays` pairs of a uniform point on it and a point of the shooter drawn by power, of
/// `V cos cos / d^2`. Each term is an unbiased estimate of the form factor's integrand, so the
/// shares made from them (see [`traced_shares`]) are right on average where a member lies in a
/// penumbra, and exact where it sees the whole shooter or none of it. `None` if interrupted.
fn traced_weights(
    scene: &Scene,
    bvh: &SceneBvh,
    members: &[PatchId],
    emitters: &[RayShare],
    rays: u32,
    mut rng: Rng,
    interrupt: &AtomicBool,
) -> Option<Vec<f64>> {
    let sources: Vec<(PatchSampler, glam::Vec3)> =
        emitters.iter().map(|e| (PatchSampler::new(scene, e.patch), scene.patch(e.patch).normal)).collect();
    // The shooter's members by power, as a running sum: a group of hundreds shoots, and each
    // of its receivers' rays picks one.
    let cumulative: Vec<f64> = emitters
        .iter()
        .scan(0.0, |sum, e| {
            *sum += e.power.element_sum();
            Some(*sum)
        })
        .collect();
    let total = cumulative.last().copied().unwrap_or(0.0);
    let pick = |u: f64| cumulative.partition_point(|&c| c <= u * total).min(emitters.len() - 1);
    let streams: Vec<Rng> = members.iter().map(|_| Rng::for_stream(rng.next_u64(), &[])).collect();
    let weights: Vec<f64> = members
        .par_iter()
        .zip(streams)
        .map(|(&member, mut rng)| {
            // An abandoned shot skips its remaining members; the caller discards it.
            if interrupt.load(Ordering::Relaxed) {
                return 0.0;
            }
            let patch = scene.patch(member);
            let sampler = PatchSampler::new(scene, member);
            let sum: f64 = (0..rays)
                .map(|_| {
                    let x = sampler.point(rng.next_f32(), rng.next_f32());
                    let (source, normal) = &sources[pick(rng.next_f64())];
                    let y = source.point(rng.next_f32(), rng.next_f32());
                    let d = y - x;
                    let d2 = d.length_squared();
                    let (cos_member, cos_source) = (patch.normal.dot(d), -normal.dot(d));
                    if cos_member <= 0.0 || cos_source <= 0.0 || d2 <= 0.0 || bvh.occluded_leaving(member, x, y) {
                        return 0.0;
                    }
                    (cos_member * cos_source) as f64 / (d2 as f64 * d2 as f64)
                })
                .sum();
            patch.area as f64 * sum
        })
        .collect();
    (!interrupt.load(Ordering::Relaxed)).then_some(weights)
}

/// Each member's share of what the shooter sends the group: its weight from
/// [`traced_weights`] over their sum. `None` if no member sees the shooter.
fn traced_shares(members: &[PatchId], weights: &[f64]) -> Option<Vec<grouping::Share>> {
    let sum: f64 = weights.iter().sum();
    if sum <= 0.0 || !sum.is_finite() {
        return None;
    }
    Some(
        members
            .iter()
            .zip(weights)
            .filter(|&(_, &w)| w > 0.0)
            .map(|(&patch, &w)| grouping::Share { patch, display: w / sum, unshot: w / sum, visible: 1.0 })
            .collect(),
    )
}

/// The traced weights of a group's members towards one shooting patch, summed over the shots
/// that traced them, and how many shadow rays each member has traced so far.
struct Kept {
    weights: Vec<f64>,
    rays: u32,
    /// The pair's hits since its last round of shadow rays.
    hits_since: u32,
}

/// What a shot's rays brought each patch, summed, and the active group each patch receives
/// through: kept from shot to shot, and cleared between them, so that a shot of a few rays on
/// a large scene costs no pass over its patches.
pub(super) struct Accumulator {
    unshot: Vec<DVec3>,
    display: Vec<DVec3>,
    /// Per patch, its active group's index in the shot's parts, or `NO_SLOT`.
    slot: Vec<u32>,
    /// Under the traced-hits rule, the shares of (group, shooting patch) pairs whose shots hit
    /// the group [`KEPT_HITS`] times: made at their first such shot, made finer whenever the
    /// pair's hits since add up to what buys a shot its own shares, and used whenever that
    /// patch's rays reach the group again, in this pass and the later ones.
    /// A strong patch (the light) shoots every pass, and a group of thousands of small members
    /// gets a few hundred of its rays a pass: too few for any member alone, and too few to
    /// trace shares for at each shot, but enough to share out by shares traced once. The
    /// passes then share the shares' own error, which their spread does not show.
    kept: std::collections::HashMap<(GroupId, PatchId), Kept>,
}

impl Accumulator {
    /// Forgets the kept shares, which name groups by their ids: for a solve that goes on with
    /// other groups.
    pub fn forget_groups(&mut self) {
        self.kept.clear();
    }

    pub fn new(patches: usize) -> Accumulator {
        Accumulator {
            unshot: vec![DVec3::ZERO; patches],
            display: vec![DVec3::ZERO; patches],
            slot: vec![NO_SLOT; patches],
            kept: std::collections::HashMap::new(),
        }
    }
}

#[allow(clippy::too_many_arguments)]
pub(super) fn shoot(
    scene: &Scene,
    bvh: &SceneBvh,
    emitters: &[RayShare],
    receivers: Receivers,
    seed: u64,
    iteration: u32,
    interrupt: &AtomicBool,
    accumulator: &mut Accumulator,
) -> Received {
    let samplers: Option<Vec<(PatchSampler, Strata)>> = emitters
        .iter()
        .enumerate()
        .map(|(i, e)| {
            // Each emitter's shuffle has a stream of its own, apart from the batches'.
            let mut rng = Rng::for_stream(seed, &[iteration as u64, u64::MAX - i as u64]);
            Some((PatchSampler::new(scene, e.patch), Strata::new_unless(e.rays, &mut rng, interrupt)?))
        })
        .collect();
    // Interrupted while shuffling: the caller discards the shot.
    let Some(samplers) = samplers else {
        return Received::default();
    };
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
    let results: Vec<BatchHits> = batches
        .par_iter()
        .enumerate()
        .map(|(index, batch)| {
            let emitter = &emitters[batch.emitter];
            let (sampler, strata) = &samplers[batch.emitter];
            let normal = scene.patch(emitter.patch).normal;
            let mut rng = Rng::for_stream(seed, &[iteration as u64, index as u64]);
            let mut out = BatchHits::default();
            // An abandoned shot skips its remaining batches; the caller discards it.
            if interrupt.load(Ordering::Relaxed) {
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

    // The groups some ray reached. Under the traced-hits rule those it reached often for their
    // size act whole and share by form factors traced from their members to the shooter, and
    // the others' members receive alone; under the other rules the groups reached are judged
    // for the source. The parts that act as one mark their members' slots, and those a ray
    // reached get their shares.
    let (parts, shadow_rays) = match receivers {
        Receivers::Alone => (Vec::new(), 0),
        Receivers::Grouped { groups, settings, source } => {
            let mut hits = vec![0u32; groups.len()];
            for &hit in results.iter().flat_map(|r| &r.hits) {
                if let Some(g) = groups.of(PatchId(hit)) {
                    hits[g.index()] += 1;
                }
            }
            let reached = groups.ids().filter(|g| hits[g.index()] > 0);
            match settings.traced_hits() {
                Some(per_member) => {
                    // One shooting patch keeps its shares; a shooting group's members shoot
                    // by their unshot power, which changes from shot to shot.
                    let shooter = match emitters {
                        [one] => Some(one.patch),
                        _ => None,
                    };
                    let (mut traced, mut kept): (Vec<GroupId>, Vec<GroupId>) = (Vec::new(), Vec::new());
                    for g in reached.filter(|&g| source.group != Some(g)) {
                        let members = groups.group(g).patches.len() as f64;
                        if hits[g.index()] as f64 >= per_member * members {
                            traced.push(g);
                        } else if shooter
                            .is_some_and(|s| hits[g.index()] >= KEPT_HITS || accumulator.kept.contains_key(&(g, s)))
                        {
                            kept.push(g);
                        }
                    }
                    let shared: Vec<Option<ActiveGroup>> = traced
                        .par_iter()
                        .map(|&g| {
                            let members = &groups.group(g).patches;
                            let rng = Rng::for_stream(seed, &[iteration as u64, TRACED_STREAM, g.index() as u64]);
                            let weights =
                                traced_weights(scene, bvh, members, emitters, grouping::TRACED_RAYS, rng, interrupt)?;
                            let shares = traced_shares(members, &weights)?;
                            Some(ActiveGroup::with_shares(members.clone(), shares))
                        })
                        .collect();
                    let mut shadow_rays: u64 =
                        traced.iter().map(|&g| groups.group(g).patches.len() as u64).sum::<u64>()
                            * grouping::TRACED_RAYS as u64;
                    let mut parts: Vec<ActiveGroup> = shared.into_iter().flatten().collect();
                    if let Some(shooter) = shooter {
                        // A new pair traces its first round of shadow rays; a kept one another
                        // whenever its hits since the last would have bought one shot: the
                        // per-shot rule's price, spread over the shots, so kept shares grow
                        // finer as a long solve goes on, as per-shot ones average over its
                        // passes. Each round on a stream of the pair and the round.
                        let mut finer: Vec<(GroupId, u32)> = Vec::new();
                        let mut waiting: Vec<(GroupId, u32)> = Vec::new();
                        for &g in &kept {
                            let members = groups.group(g).patches.len() as f64;
                            let pair = accumulator.kept.get(&(g, shooter));
                            let (rays, since) = pair.map_or((0, 0), |k| (k.rays, k.hits_since + hits[g.index()]));
                            if rays == 0 || since as f64 >= per_member * members {
                                finer.push((g, rays));
                            } else {
                                waiting.push((g, since));
                            }
                        }
                        let rounds: Vec<Option<Vec<f64>>> = finer
                            .par_iter()
                            .map(|&(g, rays)| {
                                let members = &groups.group(g).patches;
                                let key = [KEPT_STREAM, g.index() as u64, shooter.0 as u64, rays as u64];
                                let rng = Rng::for_stream(seed, &key);
                                traced_weights(scene, bvh, members, emitters, grouping::TRACED_RAYS, rng, interrupt)
                            })
                            .collect();
                        // Interrupted, the caller discards the shot: nothing of it is kept.
                        if interrupt.load(Ordering::Relaxed) {
                            return Received::default();
                        }
                        for (g, since) in waiting {
                            accumulator.kept.get_mut(&(g, shooter)).expect("a waiting pair is kept").hits_since = since;
                        }
                        for (&(g, _), round) in finer.iter().zip(rounds) {
                            let Some(round) = round else { continue };
                            shadow_rays += round.len() as u64 * grouping::TRACED_RAYS as u64;
                            let entry = accumulator.kept.entry((g, shooter)).or_insert_with(|| Kept {
                                weights: vec![0.0; round.len()],
                                rays: 0,
                                hits_since: 0,
                            });
                            entry.weights.iter_mut().zip(round).for_each(|(w, r)| *w += r);
                            entry.rays += grouping::TRACED_RAYS;
                            entry.hits_since = 0;
                        }
                        parts.extend(kept.iter().filter_map(|&g| {
                            let members = &groups.group(g).patches;
                            let shares = traced_shares(members, &accumulator.kept.get(&(g, shooter))?.weights)?;
                            Some(ActiveGroup::with_shares(members.clone(), shares))
                        }));
                    }
                    (parts, shadow_rays)
                }
                None => (grouping::judge(scene, groups, settings, source, &reached.collect::<Vec<_>>(), true), 0),
            }
        }
    };
    let slot = &mut accumulator.slot;
    for (i, part) in parts.iter().enumerate() {
        for &p in &part.all {
            slot[p.index()] = i as u32;
        }
    }
    let mut reached = vec![false; parts.len()];
    for &hit in results.iter().flat_map(|r| &r.hits) {
        if let Some(r) = reached.get_mut(slot[hit as usize] as usize) {
            *r = true;
        }
    }
    let shares: Vec<_> =
        parts.par_iter().zip(&reached).map(|(group, &reached)| reached.then(|| group.shares(scene))).collect();

    // Merge in batch order, each patch's sums adding in that order. Per patch, power for its
    // unshot (and absorbed) radiosity and power for its displayed radiosity; they differ only
    // under the paper's weighting.
    let Accumulator { unshot, display, slot, .. } = accumulator;
    let mut touched: Vec<u32> = Vec::new();
    let (mut back, mut escaped) = (DVec3::ZERO, DVec3::ZERO);
    let mut group_energy = vec![DVec3::ZERO; parts.len()];
    for (batch, result) in batches.iter().zip(results) {
        let emitter = &emitters[batch.emitter];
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
    for part in &parts {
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
        rays: emitters.iter().map(|e| e.rays as u64).sum::<u64>() + shadow_rays,
        grouped_patches: parts.iter().map(|g| g.all.len()).sum(),
        active_groups: parts.len(),
        ..Received::default()
    }
}
