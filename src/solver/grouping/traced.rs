//! Traced hits, undirected shooting's default rule. After a shot's rays are traced, a group
//! they hit at least [`TRACED_HITS`] times a member acts whole, and shares what they bring by
//! form factors traced from its members to the shooter ([`TRACED_RAYS`] shadow rays a member):
//! so much light is worth the shadow rays, and traced shares take in the shadows other objects
//! cast on the group and the shooter's extent, which a raster from the shooter's centre misses.
//! A group hit less often receives member by member, unless one patch's shot hits it
//! [`KEPT_HITS`] times or more: that (group, patch) pair then keeps shares traced once and made
//! finer as its hits accumulate, for all the patch's later shots (`KeptShares`). A strong
//! patch (the light) shoots every pass, and a group of thousands of small members gets a few
//! hundred of its rays a pass: too few for any member alone, and too few to trace shares for at
//! each shot, but enough to share out by shares traced once.
//!
//! Every round of shadow rays draws from a stream of its own, keyed by the shot and the group
//! (traced shares) or by the pair and the round (kept shares), so the result is the same on any thread count.
//! The figures behind the defaults are in `docs/measured-defaults.md`.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};

use rayon::prelude::*;

use super::groups::{GroupId, Groups};
use super::plan::ActiveGroup;
use super::weighting::Share;
use crate::rng::Rng;
use crate::sampling::PatchSampler;
use crate::scene::{PatchId, Scene};
use crate::solver::undirected::RayShare;
use crate::trace::SceneBvh;

/// The default traced-hits threshold: at most 64 shadow rays for each of a group's hits.
pub const TRACED_HITS: f64 = 0.5;

/// Shadow rays a member traces in one round of traced or kept shares.
pub const TRACED_RAYS: u32 = 32;

/// A shot of one patch that hits a group at least this often makes the group's shares for that
/// shooter and keeps them for the rest of the solve: one patch that shoots so many rays at a
/// group shoots again every pass, so the shadow rays are spent once for every later hit.
pub const KEPT_HITS: u32 = 8;

/// The random stream of the traced shares, apart from the rays' batches.
const TRACED_STREAM: u64 = u64::MAX / 2;

/// The random stream of the kept shares, apart from both.
const KEPT_STREAM: u64 = u64::MAX / 2 - 1;

/// The traced weights of a group's members towards one shooting patch, summed over the rounds
/// that traced them, and how many shadow rays each member has traced so far.
struct Kept {
    weights: Vec<f64>,
    rays: u32,
    /// The pair's hits since its last round of shadow rays.
    hits_since: u32,
}

/// The shares of (group, shooting patch) pairs whose shots hit the group [`KEPT_HITS`] times:
/// made at their first such shot, made finer whenever the pair's hits since add up to what buys
/// a shot its own shares, and used whenever that patch's rays reach the group again, in this
/// pass and the later ones. The passes then share the shares' own error, which their spread
/// does not show.
#[derive(Default)]
pub(in crate::solver) struct KeptShares(HashMap<(GroupId, PatchId), Kept>);

impl KeptShares {
    /// Forgets every pair, which name groups by their ids: for a solve that goes on with other
    /// groups.
    pub fn forget(&mut self) {
        self.0.clear();
    }
}

/// One undirected shot judged by the traced-hits rule: who shoots and how the shares are traced.
pub(in crate::solver) struct TracedHits<'a> {
    pub scene: &'a Scene,
    pub bvh: &'a SceneBvh,
    pub groups: &'a Groups,
    /// The shooting members with their rays and power.
    pub emitters: &'a [RayShare],
    /// The group that shoots, which receives as plain patches.
    pub shooting_group: Option<GroupId>,
    /// Hits a member that make a group act whole with shares of its own.
    pub per_member: f64,
    pub seed: u64,
    pub iteration: u32,
    pub interrupt: &'a AtomicBool,
}

impl TracedHits<'_> {
    /// The groups acting whole for a shot whose rays hit group `g` `hits[g]` times, with their
    /// shares, and the shadow rays traced for them; `None` if the shot was interrupted while
    /// kept shares were traced (nothing of it is then kept).
    pub fn judge(&self, hits: &[u32], kept: &mut KeptShares) -> Option<(Vec<ActiveGroup>, u64)> {
        // One shooting patch keeps its shares; a shooting group's members shoot by their
        // unshot power, which changes from shot to shot.
        let shooter = match self.emitters {
            [one] => Some(one.patch),
            _ => None,
        };
        let (mut traced, mut keeping) = (Vec::new(), Vec::new());
        let reached = self.groups.ids().filter(|g| hits[g.index()] > 0 && self.shooting_group != Some(*g));
        for g in reached {
            if hits[g.index()] as f64 >= self.per_member * self.members(g) as f64 {
                traced.push(g);
            } else if shooter.is_some_and(|s| hits[g.index()] >= KEPT_HITS || kept.0.contains_key(&(g, s))) {
                keeping.push(g);
            }
        }
        let (mut parts, mut shadow_rays) = self.traced_parts(&traced);
        if let Some(shooter) = shooter {
            let (kept_parts, kept_rays) = self.kept_parts(shooter, &keeping, hits, kept)?;
            parts.extend(kept_parts);
            shadow_rays += kept_rays;
        }
        Some((parts, shadow_rays))
    }

    fn members(&self, g: GroupId) -> usize {
        self.groups.group(g).patches.len()
    }

    /// The groups hit often enough, each with shares traced for this shot alone.
    fn traced_parts(&self, traced: &[GroupId]) -> (Vec<ActiveGroup>, u64) {
        let parts: Vec<Option<ActiveGroup>> = traced
            .par_iter()
            .map(|&g| {
                let members = &self.groups.group(g).patches;
                let rng = Rng::for_stream(self.seed, &[self.iteration as u64, TRACED_STREAM, g.index() as u64]);
                let shares = shares(members, &self.weights(members, rng)?)?;
                Some(ActiveGroup::with_shares(members.clone(), shares))
            })
            .collect();
        let shadow_rays = traced.iter().map(|&g| self.members(g) as u64).sum::<u64>() * TRACED_RAYS as u64;
        (parts.into_iter().flatten().collect(), shadow_rays)
    }

    /// The groups `shooter` keeps shares for, after a new pair's first round of shadow rays and
    /// another round for each kept pair whose hits since the last would have bought one shot
    /// its own shares: the per-shot rule's price, spread over the shots, so kept shares grow
    /// finer as a long solve goes on, as per-shot ones average over its passes.
    fn kept_parts(
        &self,
        shooter: PatchId,
        keeping: &[GroupId],
        hits: &[u32],
        kept: &mut KeptShares,
    ) -> Option<(Vec<ActiveGroup>, u64)> {
        let (mut finer, mut waiting) = (Vec::new(), Vec::new());
        for &g in keeping {
            let pair = kept.0.get(&(g, shooter));
            let (rays, since) = pair.map_or((0, 0), |k| (k.rays, k.hits_since + hits[g.index()]));
            if rays == 0 || since as f64 >= self.per_member * self.members(g) as f64 {
                finer.push((g, rays));
            } else {
                waiting.push((g, since));
            }
        }
        let rounds: Vec<Option<Vec<f64>>> = finer
            .par_iter()
            .map(|&(g, rays)| {
                let key = [KEPT_STREAM, g.index() as u64, shooter.0 as u64, rays as u64];
                self.weights(&self.groups.group(g).patches, Rng::for_stream(self.seed, &key))
            })
            .collect();
        if self.interrupt.load(Ordering::Relaxed) {
            return None;
        }
        for (g, since) in waiting {
            kept.0.get_mut(&(g, shooter)).expect("a waiting pair is kept").hits_since = since;
        }
        let mut shadow_rays = 0u64;
        for (&(g, _), round) in finer.iter().zip(rounds) {
            let Some(round) = round else { continue };
            shadow_rays += round.len() as u64 * TRACED_RAYS as u64;
            let entry = kept.0.entry((g, shooter)).or_insert_with(|| Kept {
                weights: vec![0.0; round.len()],
                rays: 0,
                hits_since: 0,
            });
            entry.weights.iter_mut().zip(round).for_each(|(w, r)| *w += r);
            entry.rays += TRACED_RAYS;
            entry.hits_since = 0;
        }
        let parts = keeping
            .iter()
            .filter_map(|&g| {
                let members = &self.groups.group(g).patches;
                let shares = shares(members, &kept.0.get(&(g, shooter))?.weights)?;
                Some(ActiveGroup::with_shares(members.clone(), shares))
            })
            .collect();
        Some((parts, shadow_rays))
    }

    /// Each member's weight towards what the emitters send to `members`: its area times the sum,
    /// over [`TRACED_RAYS`] pairs of a uniform point on it and a point of the shooter drawn by
    /// power, of `V cos cos / d^2`. Each term is an unbiased estimate of the form factor's
    /// integrand, so the shares made from them are right on average where a member lies in a
    /// penumbra, and exact where it sees the whole shooter or none of it. `None` if interrupted.
    fn weights(&self, members: &[PatchId], mut rng: Rng) -> Option<Vec<f64>> {
        let (scene, bvh, emitters) = (self.scene, self.bvh, self.emitters);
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
                if self.interrupt.load(Ordering::Relaxed) {
                    return 0.0;
                }
                let patch = scene.patch(member);
                let sampler = PatchSampler::new(scene, member);
                let sum: f64 = (0..TRACED_RAYS)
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
        (!self.interrupt.load(Ordering::Relaxed)).then_some(weights)
    }
}

/// Each member's share of what the shooter sends the group: its weight over their sum. `None`
/// if no member sees the shooter.
fn shares(members: &[PatchId], weights: &[f64]) -> Option<Vec<Share>> {
    let sum: f64 = weights.iter().sum();
    if sum <= 0.0 || !sum.is_finite() {
        return None;
    }
    Some(
        members
            .iter()
            .zip(weights)
            .filter(|&(_, &w)| w > 0.0)
            .map(|(&patch, &w)| Share { patch, display: w / sum, unshot: w / sum, visible: 1.0 })
            .collect(),
    )
}
