//! Gathered light ([`super::Settings::gather`]): at each pass's end every piece of the
//! refined mesh (below [`Gather::below`] of the mean patch) gathers its light from the
//! passes' mean, and every other patch its direct light (all its light too once its passes'
//! spread says the shots reach it too seldom), their samples accumulating over the passes. A
//! round spends its rays where the samples' spread says the error is: every patch keeps a
//! floor of samples, and the rest go to the samples that most lower the scene's and each
//! object's error per ray. How many samples a patch draws follows its own samples, so while
//! they are few its mean leans a little toward what they happened to read; the floor makes
//! that lean vanish as they grow.

use std::cmp::Ordering as Order;
use std::collections::BinaryHeap;
use std::sync::atomic::{AtomicBool, Ordering};

use glam::DVec3;
use rayon::prelude::*;

use super::passes::Passes;
use super::settings::{Gather, MOST_DIRECT_POINTS};
use super::solution::luminance;
use crate::gather::{direct_factors_at, gather_hits};
use crate::rng::Rng;
use crate::sampling::{EmitterCells, Spread};
use crate::scene::{PatchId, Scene};
use crate::trace::SceneBvh;

/// The first key of a gathering stream: above every iteration number, the first key of the
/// shots' streams, so no gathering draws a shot's numbers.
const GATHER_STREAM: u64 = 1 << 40;

/// The first key of the stream that shifts a piece's [`Spread`] of direct-light points: above
/// every sample's key.
const SPREAD_STREAM: u64 = 1 << 41;

/// Every this many rounds a patch draws at least one sample of each kind it gathers, however
/// settled its samples look: no patch's estimate is ever left to its first few samples. Its
/// second direct sample comes in the second round: one sample says nothing of its spread, and
/// until it has two its reading counts as off by all its direct light, which on a scene of
/// many small pieces would hold the estimated error far above the measured.
const FLOOR_EVERY: u32 = 4;

/// A patch that gathers its direct light only gathers all its light from the pass's end when
/// the standard error of its passes' mean indirect light is more than this fraction of its
/// reflected light: the shots reach it too seldom (a stem in a plant's shade), and its own
/// rays, where the planner spends them, do better.
const PROMOTE_SPREAD: f64 = 0.02;

/// How many samples' worth a member's object's mean variance counts for beside the member's
/// own ([`Gathered::sample_variances`]).
const PRIOR_SAMPLES: u32 = 2;

/// Passes before a patch's passes' spread is trusted to say it should gather all its light.
const PROMOTE_AFTER: u32 = 4;

/// The gathering patches, their samples so far, and the solution they make.
pub(super) struct Gathered {
    settings: Gather,
    members: Vec<PatchId>,
    rows: Vec<Row>,
    emitters: EmitterCells,
    rounds: u32,
    /// Rays the samples have traced.
    rays: u64,
    /// Members small enough to gather all their light from the start.
    small: usize,
    /// The solution shown: the passes' mean, each member's radiosity gathered.
    pub(super) radiosity: Vec<DVec3>,
    /// Per member, the variance of its shown reflected luminance as its samples (and for the
    /// light it does not gather, its passes) estimate it: what the passes' spread is for the
    /// emitters.
    pub(super) variance: Vec<f64>,
}

/// One patch's samples so far.
#[derive(Clone, Default)]
struct Row {
    /// Whether it gathers its indirect light too (from the start if it is small, or once its
    /// passes spread, [`PROMOTE_SPREAD`]), or its direct light only.
    whole: bool,
    /// Whether it shows all its light gathered: from its first rays if it is small, once
    /// they spread less than its passes' indirect light if it was promoted.
    shows_all: bool,
    /// Direct-light points a direct sample.
    points: u32,
    /// Rays that met the front of patch `j`: `(j, count)`, by `j`.
    hits: Vec<(u32, u32)>,
    /// Gathering rays traced, [`Gather::rays`] a sample.
    rays: u64,
    /// Per emitter, the sum over the direct samples of each one's estimate of the form factor
    /// to it.
    direct: Vec<f64>,
    /// The sum over the direct samples of the square of each one's reflected direct luminance.
    direct_squares: f64,
    /// Direct samples drawn.
    rounds: u32,
    /// Shadow rays the direct samples traced.
    shadow: u64,
    /// What the last reading made of the variance of its reflected luminance's gathered
    /// indirect part and of its direct part: what a sample more of each would lower.
    spreads: (f64, f64),
}

/// How many samples of each kind a member draws in a round: gathering rays' (of
/// [`Gather::rays`] each) and direct light's.
#[derive(Clone, Copy, Default, Debug)]
struct Draw {
    rays: u32,
    direct: u32,
}

impl Gathered {
    /// The patches of `scene` that gather: those that emit nothing, all their light those
    /// smaller than `settings.below` of the mean patch.
    pub(super) fn new(scene: &Scene, settings: Gather) -> Gathered {
        let mean_area = scene.total_area() / scene.patches.len().max(1) as f64;
        let members: Vec<PatchId> = scene.patch_ids().filter(|&p| !scene.patch(p).is_emitter()).collect();
        Gathered::of(scene, settings, members, |p| (scene.patch(p).area as f64) < settings.below * mean_area)
    }

    /// `members` gathering, all their light those that are `whole`; each draws
    /// `settings.direct_points` direct-light points a round for each mean patch of its area.
    fn of(scene: &Scene, settings: Gather, members: Vec<PatchId>, whole: impl Fn(PatchId) -> bool) -> Gathered {
        let side = ((settings.emitter_cells as f64).sqrt().round() as u32).max(1);
        let emitters = EmitterCells::of(scene, side);
        let mean_area = scene.total_area() / scene.patches.len().max(1) as f64;
        let points = |m: PatchId| {
            let wanted = (settings.direct_points as f64 * scene.patch(m).area as f64 / mean_area).ceil();
            (wanted as u32).clamp(1, MOST_DIRECT_POINTS.max(settings.direct_points))
        };
        let row = |m: PatchId| Row {
            whole: whole(m),
            shows_all: whole(m),
            points: points(m),
            direct: vec![0.0; emitters.patches.len()],
            ..Row::default()
        };
        let rows: Vec<Row> = members.iter().map(|&m| row(m)).collect();
        let small = rows.iter().filter(|r| r.whole).count();
        Gathered {
            settings,
            members,
            rows,
            emitters,
            rounds: 0,
            rays: 0,
            small,
            radiosity: Vec::new(),
            variance: Vec::new(),
        }
    }

    pub(super) fn members(&self) -> &[PatchId] {
        &self.members
    }

    /// Whether a member lit by an emitter holds a single direct-light sample, whose spread is
    /// not known: until the second round draws every member's second, the error of what the
    /// members show cannot be estimated (counted as off by all their direct light, it would
    /// read many times the error).
    pub(super) fn awaits_second_samples(&self) -> bool {
        self.rows.iter().any(|r| r.shadow > 0 && r.rounds == 1)
    }

    /// How many members gather all their light: small from the start, and promoted since.
    pub(super) fn whole(&self) -> (usize, usize) {
        let whole = self.rows.iter().filter(|r| r.whole).count();
        (self.small, whole - self.small)
    }

    /// At a pass's end, the shots having traced `shot` rays: a round of samples unless the
    /// samples have traced their share of the shots' rays already (the first round always
    /// draws; counted in rays, not seconds, so that the same seed gives the same solve on any
    /// machine), then the solution from the `passes`' means. A raised `stop` leaves the
    /// members not yet sampled for the next round. Returns the rays traced.
    pub(super) fn pass_ended(
        &mut self,
        scene: &Scene,
        bvh: &SceneBvh,
        seed: u64,
        passes: &Passes,
        shot: u64,
        stop: &AtomicBool,
    ) -> u64 {
        let sample = self.rounds == 0 || self.rays as f64 <= self.settings.share * shot as f64;
        if sample {
            self.promote(scene, passes);
        }
        let rays = if sample { self.round(scene, bvh, seed, stop) } else { 0 };
        self.rays += rays;
        self.read(scene, passes);
        rays
    }

    /// One more round of samples: the first draws one of each kind for every member, a later
    /// one what [`Gathered::plan`] gives. Each member's streams are keyed by the seed, the
    /// member and its samples so far, so any thread count draws the same; members reached
    /// after `stop` is raised draw nothing. Returns the rays traced.
    fn round(&mut self, scene: &Scene, bvh: &SceneBvh, seed: u64, stop: &AtomicBool) -> u64 {
        let plan: Vec<Draw> = if self.rounds == 0 {
            self.rows.iter().map(|r| Draw { rays: r.whole as u32, direct: 1 }).collect()
        } else {
            self.plan(scene)
        };
        let rays = self.settings.rays;
        let emitters = &self.emitters;
        let traced: u64 = self
            .rows
            .par_iter_mut()
            .zip(&self.members)
            .zip(&plan)
            .map(|((row, &member), draw)| {
                if stop.load(Ordering::Relaxed) {
                    return 0;
                }
                let mut traced = 0;
                if draw.rays > 0 {
                    let mut rng = Rng::for_stream(seed, &[GATHER_STREAM | row.rays, member.0 as u64, 0]);
                    let n = draw.rays * rays;
                    let mut met: Vec<u32> = Vec::with_capacity(n as usize);
                    gather_hits(scene, bvh, member, n, &mut rng, |j| met.push(j.0));
                    row.rays += n as u64;
                    row.merge(met);
                    traced += n as u64;
                }
                if draw.direct == 0 {
                    return traced;
                }
                let mut rng = Rng::for_stream(seed, &[GATHER_STREAM | row.rounds as u64, member.0 as u64, 1]);
                // Sample after sample, the points spread over the whole patch.
                let spread = Spread::new(&mut Rng::for_stream(seed, &[SPREAD_STREAM, member.0 as u64]));
                let mut factors = vec![0.0; emitters.patches.len()];
                for _ in 0..draw.direct {
                    let first = row.rounds as u64 * row.points as u64;
                    let point = |r: u32, _: &mut Rng| spread.point(first + r as u64);
                    factors.fill(0.0);
                    let shadow =
                        direct_factors_at(scene, bvh, emitters, member, row.points, point, &mut rng, &mut factors);
                    let direct: DVec3 =
                        factors.iter().zip(&emitters.patches).map(|(f, e)| *f * emission(scene, *e)).sum();
                    row.direct_squares += luminance(scene.patch(member).reflectance.as_dvec3() * direct).powi(2);
                    for (d, f) in row.direct.iter_mut().zip(&factors) {
                        *d += f;
                    }
                    row.rounds += 1;
                    row.shadow += shadow;
                    traced += shadow;
                }
                traced
            })
            .sum();
        self.rounds += 1;
        traced
    }

    /// What a round spends: one sample of each kind for every member, as their samples so
    /// far cost (the direct light only of members whose samples met an emitter's cell).
    fn budget(&self) -> f64 {
        let rays = self.settings.rays as f64;
        let cost = |r: &Row| if r.whole { rays } else { 0.0 } + if r.shadow > 0 { direct_cost(r) } else { 0.0 };
        self.rows.iter().map(cost).sum()
    }

    /// Marks as gathering all its light every member whose passes' mean indirect light has a
    /// standard error above [`PROMOTE_SPREAD`] of its reflected light, once
    /// [`PROMOTE_AFTER`] passes have ended. It shows its passes' indirect light until it has
    /// drawn its own rays.
    fn promote(&mut self, scene: &Scene, passes: &Passes) {
        if passes.done < PROMOTE_AFTER || self.radiosity.is_empty() {
            return;
        }
        for (row, &m) in self.rows.iter_mut().zip(&self.members) {
            let (_, variance) = shot_indirect(scene, m, passes);
            let reflected = luminance(self.radiosity[m.index()] - emission(scene, m));
            row.whole |= variance > (PROMOTE_SPREAD * reflected).powi(2);
        }
    }

    /// What each member draws in a round after the first, spending [`Gathered::budget`]:
    /// first the sample of each kind a member is behind its floor (one of each every
    /// [`FLOOR_EVERY`] rounds, the second direct sample in the second round), then, one at a
    /// time, the sample that lowers the error most per ray. A sample's worth is the variance
    /// it takes off its member's reflected luminance, as its member's samples so far estimate
    /// it, weighted by the member's area over the scene's and over its object's squared
    /// luminance: so a small object's error counts as its own, not as its share of the scene's.
    fn plan(&self, scene: &Scene) -> Vec<Draw> {
        let rays = self.settings.rays as f64;
        let (rays_floor, direct_floor) = (1 + self.rounds / FLOOR_EVERY, 1 + self.rounds.div_ceil(FLOOR_EVERY));
        let mut plan = vec![Draw::default(); self.rows.len()];
        let mut budget = self.budget();
        for (draw, row) in plan.iter_mut().zip(&self.rows) {
            if row.whole && row.rays < rays_floor as u64 * self.settings.rays as u64 {
                draw.rays = 1;
                budget -= rays;
            }
            if row.rounds < direct_floor {
                draw.direct = 1;
                budget -= direct_cost(row);
            }
        }
        let weights = self.weights(scene);
        let variances = self.sample_variances(scene);
        let mut heap = BinaryHeap::new();
        for (member, ((row, draw), (indirect, direct))) in self.rows.iter().zip(&plan).zip(variances).enumerate() {
            if row.whole && row.rays > 0 {
                let drawn = row.rays as f64 + rays * draw.rays as f64;
                heap.push(Candidate::new(member, false, weights[member] * indirect, drawn, rays, rays));
            }
            if row.shadow > 0 {
                let drawn = (row.rounds + draw.direct) as f64;
                heap.push(Candidate::new(member, true, weights[member] * direct, drawn, 1.0, direct_cost(row)));
            }
        }
        while budget > 0.0 {
            let Some(best) = heap.pop() else { break };
            let draw = &mut plan[best.member];
            if best.direct {
                draw.direct += 1;
            } else {
                draw.rays += 1;
            }
            budget -= best.cost;
            heap.push(best.drawn());
        }
        plan
    }

    /// Per member, the variance of one gathering ray's and of one direct sample's estimate of
    /// its reflected luminance: its mean's times the rays or samples drawn, drawn toward its
    /// object's mean over the members with two samples or more as if that were
    /// [`PRIOR_SAMPLES`] samples more. A member whose first sample happened to fall in the dark
    /// (a piece at a shadow's edge) looks settled on its own; its object says it may not be.
    fn sample_variances(&self, scene: &Scene) -> Vec<(f64, f64)> {
        let rays = self.settings.rays as f64;
        let own: Vec<(f64, f64)> =
            self.rows.iter().map(|r| (r.spreads.0 * r.rays as f64, r.spreads.1 * r.rounds as f64)).collect();
        // Per object: summed indirect, members, summed direct, members.
        let mut objects = vec![[0.0; 4]; scene.objects.len()];
        for ((row, &m), (indirect, direct)) in self.rows.iter().zip(&self.members).zip(&own) {
            let sums = &mut objects[scene.patch(m).object.index()];
            if row.whole && row.rays as f64 >= 2.0 * rays {
                sums[0] += indirect;
                sums[1] += 1.0;
            }
            if row.shadow > 0 && row.rounds >= 2 {
                sums[2] += direct;
                sums[3] += 1.0;
            }
        }
        let mean = |sum: f64, n: f64| if n > 0.0 { sum / n } else { 0.0 };
        let prior = PRIOR_SAMPLES as f64;
        self.rows
            .iter()
            .zip(&self.members)
            .zip(own)
            .map(|((row, &m), (indirect, direct))| {
                let o = &objects[scene.patch(m).object.index()];
                let n = row.rays as f64 / rays;
                let indirect = (n * indirect + prior * mean(o[0], o[1])) / (n + prior);
                let n = row.rounds as f64;
                (indirect, (n * direct + prior * mean(o[2], o[3])) / (n + prior))
            })
            .collect()
    }

    /// Per member, its area over the scene's summed area times squared reflected luminance,
    /// plus the same over its object's, both as shown now.
    fn weights(&self, scene: &Scene) -> Vec<f64> {
        let square = |p: PatchId| {
            let b = luminance(self.radiosity[p.index()] - emission(scene, p));
            scene.patch(p).area as f64 * b * b
        };
        let mut objects = vec![0.0; scene.objects.len()];
        for p in scene.patch_ids() {
            objects[scene.patch(p).object.index()] += square(p);
        }
        let total: f64 = objects.iter().sum();
        let over = |t: f64| if t > 0.0 { 1.0 / t } else { 0.0 };
        self.members
            .iter()
            .map(|&m| {
                let patch = scene.patch(m);
                patch.area as f64 * (over(total) + over(objects[patch.object.index()]))
            })
            .collect()
    }

    /// The solution from the `passes`' means: the members that gather their direct light
    /// only, from the mean and their samples; then those that gather all theirs, through
    /// their samples from the mean, the former, and each other as last gathered. A member no
    /// round has reached yet (the first cut short by Pause) shows the passes' mean.
    fn read(&mut self, scene: &Scene, passes: &Passes) {
        let mean = &passes.mean_radiosity;
        let direct: Vec<Option<Reading>> = self
            .rows
            .par_iter()
            .zip(&self.members)
            .map(|(row, &m)| match row.rounds {
                0 => Some(as_shot(scene, m, passes)),
                _ => (!row.shows_all).then(|| self.direct_only(scene, row, m, passes)),
            })
            .collect();
        let mut read = mean.to_vec();
        for (&m, direct) in self.members.iter().zip(&direct) {
            match direct {
                Some(reading) => read[m.index()] = reading.radiosity,
                None if !self.radiosity.is_empty() => read[m.index()] = self.radiosity[m.index()],
                None => {}
            }
        }
        let whole: Vec<Option<Reading>> = self
            .rows
            .par_iter()
            .zip(&self.members)
            .map(|(row, &m)| (row.whole && row.rays > 0 && row.rounds > 0).then(|| self.gathered(scene, row, m, &read)))
            .collect();
        self.radiosity = mean.to_vec();
        self.variance = Vec::with_capacity(self.members.len());
        for (((&m, row), direct), whole) in self.members.iter().zip(&mut self.rows).zip(direct).zip(whole) {
            let gathered_spread = whole.as_ref().map_or(0.0, |w| w.spreads.0);
            let reading = match (direct, whole) {
                // A promoted member shows its own rays once they beat its passes.
                (Some(shot), Some(gathered)) if gathered.spreads.0 <= shot.variance - shot.spreads.1 => {
                    row.shows_all = true;
                    gathered
                }
                (Some(shot), _) => shot,
                (None, gathered) => gathered.expect("a member that shows its gathered light has drawn it"),
            };
            self.radiosity[m.index()] = reading.radiosity;
            self.variance.push(reading.variance);
            row.spreads = (gathered_spread, reading.spreads.1);
        }
    }

    /// The irradiance of `row`'s direct-light samples, `sum_e F_e E_e` over the rounds, each
    /// emitter's weighted by `weight(e)`.
    fn sampled_direct(&self, scene: &Scene, row: &Row, weight: impl Fn(usize) -> f64) -> DVec3 {
        let rounds = row.rounds.max(1) as f64;
        let direct: DVec3 = row
            .direct
            .iter()
            .enumerate()
            .map(|(e, f)| *f / rounds * weight(e) * emission(scene, self.emitters.patches[e]))
            .sum();
        direct
    }

    /// The variance of the rounds' mean direct luminance `direct`: their spread over their
    /// count, or after one round its square (a single point may be off by as much as it reads).
    fn direct_variance(row: &Row, direct: f64) -> f64 {
        if row.rounds > 1 { spread(row.direct_squares, direct, row.rounds as f64) } else { direct * direct }
    }

    /// `member`'s radiosity with its direct light its samples' and its indirect light the
    /// shots': the passes' mean less their direct light, plus the samples' direct light of
    /// each emitter weighted by the share of the passes whose direct light held that emitter's
    /// (a pass where it shot in a group kept its light in the mean). And the variance of its
    /// reflected luminance: the passes' spread of their indirect light, and the rounds'.
    fn direct_only(&self, scene: &Scene, row: &Row, member: PatchId, passes: &Passes) -> Reading {
        let patch = scene.patch(member);
        let rho = patch.reflectance.as_dvec3();
        let k = passes.done.max(1) as f64;
        let share = |e: usize| passes.emission_alone[self.emitters.patches[e].index()] as f64 / k;
        let direct = rho * self.sampled_direct(scene, row, share);
        let (indirect, spread_of_passes) = shot_indirect(scene, member, passes);
        // Exact where every emitter shot alone in the same passes (one lamp, no groups); with
        // shares unlike it takes the largest, overstating the variance.
        let most = (0..self.emitters.patches.len()).map(share).fold(0.0, f64::max);
        let sampled =
            most * most * Self::direct_variance(row, luminance(rho * self.sampled_direct(scene, row, |_| 1.0)));
        Reading {
            radiosity: patch.emission.as_dvec3() + indirect + direct,
            variance: spread_of_passes + sampled,
            spreads: (0.0, sampled),
        }
    }

    /// `E + rho (sum_e F_e E_e + sum_j F_j (B_j - E_j))` of `member`, from its samples and the
    /// radiosities `read`, and the variance of its reflected luminance: the rays' spread over
    /// their count, and the rounds' direct estimates' spread over theirs, or after one round
    /// the direct light's square (a single point may be off by as much as it reads). The
    /// noise of the radiosities the rays read is not counted.
    fn gathered(&self, scene: &Scene, row: &Row, member: PatchId, read: &[DVec3]) -> Reading {
        let patch = scene.patch(member);
        let rho = patch.reflectance.as_dvec3();
        let direct = self.sampled_direct(scene, row, |_| 1.0);
        let rays = row.rays.max(1) as f64;
        let (mut indirect, mut squares) = (DVec3::ZERO, 0.0);
        for &(j, count) in &row.hits {
            let met = (read[j as usize] - emission(scene, PatchId(j))) * count as f64;
            indirect += met;
            squares += luminance(rho * (read[j as usize] - emission(scene, PatchId(j)))).powi(2) * count as f64;
        }
        indirect /= rays;
        let direct_variance = Self::direct_variance(row, luminance(rho * direct));
        let indirect_variance = spread(squares, luminance(rho * indirect), row.rays as f64);
        Reading {
            radiosity: patch.emission.as_dvec3() + rho * (direct + indirect),
            variance: indirect_variance + direct_variance,
            spreads: (indirect_variance, direct_variance),
        }
    }
}

/// The shadow rays a direct sample of `row` traces (as seen so far), at least one: a sample
/// that traces almost none still costs its points' form factors, and a round must not be able
/// to draw it without end.
fn direct_cost(row: &Row) -> f64 {
    (row.shadow as f64 / row.rounds.max(1) as f64).max(1.0)
}

/// One more sample a member may draw, ordered by what it lowers the error per ray.
struct Candidate {
    /// The error it takes off per ray.
    gain: f64,
    member: usize,
    /// A direct-light sample, or a gathering rays'.
    direct: bool,
    /// The member's weight times a sample's variance: over the samples drawn, the error.
    worth: f64,
    /// Samples drawn and planned so far, counted as `per` a sample.
    drawn: f64,
    per: f64,
    /// Rays a sample traces.
    cost: f64,
}

impl Candidate {
    fn new(member: usize, direct: bool, worth: f64, drawn: f64, per: f64, cost: f64) -> Candidate {
        // worth/n - worth/(n + per): what the next sample takes off.
        let gain = worth * per / (drawn * (drawn + per)) / cost;
        Candidate { gain, member, direct, worth, drawn, per, cost }
    }

    /// The same member's next sample, this one planned.
    fn drawn(&self) -> Candidate {
        Candidate::new(self.member, self.direct, self.worth, self.drawn + self.per, self.per, self.cost)
    }
}

impl Ord for Candidate {
    /// The larger gain first, ties to the lower member and the gathering rays: one order on
    /// every machine.
    fn cmp(&self, other: &Candidate) -> Order {
        self.gain
            .total_cmp(&other.gain)
            .then_with(|| other.member.cmp(&self.member))
            .then_with(|| other.direct.cmp(&self.direct))
    }
}

impl PartialOrd for Candidate {
    fn partial_cmp(&self, other: &Candidate) -> Option<Order> {
        Some(self.cmp(other))
    }
}

impl PartialEq for Candidate {
    fn eq(&self, other: &Candidate) -> bool {
        self.cmp(other) == Order::Equal
    }
}

impl Eq for Candidate {}

/// A member's radiosity as shown, the variance of its reflected luminance, and that
/// variance's parts a sample more would lower ([`Row::spreads`]).
struct Reading {
    radiosity: DVec3,
    variance: f64,
    spreads: (f64, f64),
}

/// `member`'s indirect light as the passes shot it (their mean less their direct light), and
/// the variance of its luminance their spread gives.
fn shot_indirect(scene: &Scene, member: PatchId, passes: &Passes) -> (DVec3, f64) {
    let i = member.index();
    let indirect = passes.mean_radiosity[i] - emission(scene, member) - passes.mean_direct[i];
    (indirect, spread(passes.indirect_squares[i], luminance(indirect), passes.done.max(1) as f64))
}

/// `member`'s passes' mean, and the variance of its reflected luminance their spread gives.
fn as_shot(scene: &Scene, member: PatchId, passes: &Passes) -> Reading {
    let b = passes.mean_radiosity[member.index()];
    let reflected = luminance(b - emission(scene, member));
    let variance = spread(passes.luminance_squares[member.index()], reflected, passes.done as f64);
    Reading { radiosity: b, variance, spreads: (0.0, 0.0) }
}

/// The variance of the mean of `n` samples whose squares sum to `squares` and whose mean is
/// `mean`: their spread over their count (none known below two).
pub(super) fn spread(squares: f64, mean: f64, n: f64) -> f64 {
    if n > 1.0 { (squares - n * mean * mean).max(0.0) / (n - 1.0) / n } else { 0.0 }
}

/// What patch `p` emits.
fn emission(scene: &Scene, p: PatchId) -> DVec3 {
    scene.patch(p).emission.as_dvec3()
}

impl Row {
    /// Adds the patches `met` (in any order) to the counts.
    fn merge(&mut self, mut met: Vec<u32>) {
        met.sort_unstable();
        let mut merged: Vec<(u32, u32)> = Vec::with_capacity(self.hits.len() + met.len());
        let mut old = self.hits.iter().copied().peekable();
        let mut new = met.chunk_by(|a, b| a == b).map(|run| (run[0], run.len() as u32)).peekable();
        loop {
            let next = match (old.peek(), new.peek()) {
                (Some(a), Some(b)) if a.0 == b.0 => {
                    let (a, b) = (old.next().unwrap(), new.next().unwrap());
                    (a.0, a.1 + b.1)
                }
                (Some(a), Some(b)) if a.0 < b.0 => old.next().unwrap(),
                (Some(_), None) => old.next().unwrap(),
                (_, Some(_)) => new.next().unwrap(),
                (None, None) => break,
            };
            merged.push(next);
        }
        self.hits = merged;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{MeshSettings, builtin};

    impl Gathered {
        /// A round of samples, then the solution from `mean`.
        fn sample_and_read(&mut self, scene: &Scene, bvh: &SceneBvh, seed: u64, mean: &[DVec3]) -> u64 {
            let rays = self.round(scene, bvh, seed, &AtomicBool::new(false));
            self.read(scene, &one_pass(mean));
            rays
        }
    }

    /// One pass that ended at `mean`, with no direct light of its own.
    fn one_pass(mean: &[DVec3]) -> Passes {
        let n = mean.len();
        Passes {
            done: 1,
            mean_radiosity: mean.to_vec(),
            mean_direct: vec![DVec3::ZERO; n],
            indirect_squares: vec![0.0; n],
            luminance_squares: vec![0.0; n],
            emission_alone: vec![0; n],
            ..Passes::default()
        }
    }

    /// The furnace with its light put out: a closed box whose every ray meets a front face.
    fn dark_box() -> Scene {
        let mut scene = builtin::furnace(0.5, &MeshSettings::default()).unwrap();
        for p in &mut scene.patches {
            p.emission = glam::Vec3::ZERO;
        }
        scene
    }

    /// Inside a closed box whose walls all shine with one radiosity, a piece receives that
    /// radiosity exactly, whatever its rays and rounds: each ray meets a wall, and every wall
    /// reads the same.
    #[test]
    fn a_piece_in_a_uniformly_lit_closed_box_gets_the_box_radiosity() {
        let scene = dark_box();
        let bvh = SceneBvh::build(&scene);
        let shine = DVec3::new(2.0, 3.0, 5.0);
        let uniform = vec![shine; scene.patches.len()];
        for piece in scene.patch_ids().step_by(17) {
            let mut gathered = Gathered::of(&scene, Gather { rays: 8, ..Gather::default() }, vec![piece], |_| true);
            for round in 0..3u64 {
                assert!(gathered.sample_and_read(&scene, &bvh, 7, &uniform) >= 8, "round {round}");
                let row = &gathered.rows[0];
                let met: u64 = row.hits.iter().map(|&(_, c)| c as u64).sum();
                assert_eq!((met, row.rays), (8 * (round + 1), 8 * (round + 1)), "patch {piece}: a ray left the box");
                let expected = scene.patch(piece).reflectance.as_dvec3() * shine;
                let b = gathered.radiosity[piece.index()];
                assert!((b - expected).abs().max_element() < 1e-12, "patch {piece}: {b} not {expected}");
            }
        }
    }

    /// Past its share of the rays a pass's end draws no samples but reads the new mean through
    /// those it has; a raised stop leaves the pieces unsampled.
    #[test]
    fn past_its_share_a_pass_end_reads_the_new_mean_without_samples() {
        let scene = dark_box();
        let bvh = SceneBvh::build(&scene);
        let piece = PatchId(5);
        let rho = scene.patch(piece).reflectance.as_dvec3();
        let mut gathered = Gathered::of(&scene, Gather { share: 1e-9, ..Gather::default() }, vec![piece], |_| true);
        let (go, stop) = (AtomicBool::new(false), AtomicBool::new(true));
        let uniform = |b: f64| vec![DVec3::splat(b); scene.patches.len()];
        let first = gathered.pass_ended(&scene, &bvh, 1, &one_pass(&uniform(1.0)), 1_000_000, &go);
        assert!(first > 0, "the first round always draws");
        assert!((gathered.radiosity[piece.index()] - rho).abs().max_element() < 1e-12);
        let rows_before = gathered.rows[0].rays;
        assert_eq!(gathered.pass_ended(&scene, &bvh, 1, &one_pass(&uniform(3.0)), 1_000_000, &go), 0);
        assert_eq!(gathered.rows[0].rays, rows_before, "no samples past the share");
        assert!((gathered.radiosity[piece.index()] - rho * 3.0).abs().max_element() < 1e-12, "the new mean read");

        let mut stopped = Gathered::of(&scene, Gather::default(), vec![piece], |_| true);
        assert_eq!(stopped.pass_ended(&scene, &bvh, 1, &one_pass(&uniform(1.0)), 1_000_000, &stop), 0);
        assert_eq!((stopped.rows[0].rays, stopped.rows[0].rounds), (0, 0));
    }

    /// A patch the shots reach too seldom (its passes' indirect light spreads) gathers all
    /// its light from the next round, and shows it once its rays spread less than its passes;
    /// one whose passes agree keeps their indirect light.
    #[test]
    fn a_patch_whose_passes_spread_gathers_all_its_light() {
        let scene = dark_box();
        let bvh = SceneBvh::build(&scene);
        let (spread_out, settled) = (PatchId(3), PatchId(40));
        let mut gathered = Gathered::of(&scene, Gather::default(), vec![spread_out, settled], |_| false);
        let go = AtomicBool::new(false);
        let n = scene.patches.len();
        let mut passes = one_pass(&vec![DVec3::ONE; n]);
        gathered.pass_ended(&scene, &bvh, 1, &passes, 1_000_000, &go);
        assert!(gathered.rows.iter().all(|r| !r.whole && r.rays == 0));
        // Four passes whose indirect luminance averages 1: one patch's spread by 0.2, the
        // other's by 0.001, against the 2% of its reflected light that promotes.
        passes.done = PROMOTE_AFTER;
        passes.indirect_squares = vec![4.0; n];
        passes.indirect_squares[spread_out.index()] += 3.0 * 0.2f64.powi(2);
        passes.indirect_squares[settled.index()] += 3.0 * 0.001f64.powi(2);
        gathered.pass_ended(&scene, &bvh, 1, &passes, 1_000_000, &go);
        let (promoted, kept) = (&gathered.rows[0], &gathered.rows[1]);
        assert!(promoted.whole && promoted.shows_all && promoted.rays == 16, "promoted and gathered");
        assert!(!kept.whole && !kept.shows_all && kept.rays == 0, "kept to its passes");
        // The box shines alike everywhere, so the promoted patch's rays read it exactly.
        let rho = |p: PatchId| scene.patch(p).reflectance.as_dvec3();
        assert!((gathered.radiosity[spread_out.index()] - rho(spread_out)).abs().max_element() < 1e-12);
        assert_eq!(gathered.radiosity[settled.index()], DVec3::ONE, "the passes' mean, none of it direct");
    }

    /// A piece sees nothing of the wall it lies in: lit by that wall alone, it gets nothing,
    /// and lit by the opposite wall alone, something.
    #[test]
    fn a_piece_gets_nothing_from_what_it_cannot_see() {
        let scene = dark_box();
        let bvh = SceneBvh::build(&scene);
        let piece = PatchId(0);
        let (normal, at) = (scene.patch(piece).normal, scene.patch(piece).centroid);
        let in_plane = |p: PatchId| {
            let q = scene.patch(p);
            q.normal.dot(normal) > 0.999 && normal.dot(q.centroid - at).abs() < 1e-5
        };
        let facing = |p: PatchId| scene.patch(p).normal.dot(normal) < -0.999;
        for (lit, expect_light) in [(&in_plane as &dyn Fn(PatchId) -> bool, false), (&facing, true)] {
            let mut gathered = Gathered::of(&scene, Gather { rays: 64, ..Gather::default() }, vec![piece], |_| true);
            let shine: Vec<DVec3> =
                scene.patch_ids().map(|p| if lit(p) && p != piece { DVec3::ONE } else { DVec3::ZERO }).collect();
            assert!(shine.iter().any(|b| *b != DVec3::ZERO));
            gathered.sample_and_read(&scene, &bvh, 3, &shine);
            let b = gathered.radiosity[piece.index()];
            assert_eq!(b != DVec3::ZERO, expect_light, "{b}");
        }
    }

    /// Samples accumulate over the rounds, and the same seed and rounds give the same bits
    /// whatever the thread count.
    #[test]
    fn rounds_accumulate_and_any_thread_count_draws_the_same() {
        let scene = builtin::build("cornell", &MeshSettings::default()).unwrap().unwrap();
        let bvh = SceneBvh::build(&scene);
        let mean: Vec<DVec3> = scene.patches.iter().map(|p| p.emission.as_dvec3() + DVec3::splat(0.3)).collect();
        let run = |threads: usize, settings: Gather| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let mut gathered = Gathered::new(&scene, settings);
                for _ in 0..3 {
                    gathered.sample_and_read(&scene, &bvh, 11, &mean);
                }
                let rays: Vec<u64> = gathered.rows.iter().map(|r| r.rays).collect();
                (gathered.radiosity.iter().map(|b| b.to_array().map(f64::to_bits)).collect::<Vec<_>>(), rays)
            })
        };
        // The patches above the mean gather their direct light only.
        let mixed = Gather { below: 1.0, ..Gather::default() };
        let (one, two) = (run(1, mixed), run(2, mixed));
        assert!(one == two, "the thread count changed the gathering");
        assert!(one.1.contains(&0) && one.1.iter().any(|&r| r >= 16), "both kinds of member gather");
        let whole = Gather { below: 10.0, ..Gather::default() };
        let (one, two) = (run(1, whole), run(2, whole));
        assert!(one == two, "the thread count changed the gathering");
        assert!(!one.1.is_empty() && one.1.iter().all(|&r| r >= 16 && r % 16 == 0), "{:?}", &one.1[..4]);
        assert!(one.1.iter().any(|&r| r != one.1[0]), "the later rounds follow the spread: {:?}", &one.1[..4]);
    }

    /// A round after the first spends what a sample of each kind for every member costs:
    /// every member behind its floor draws a sample of each kind (the second round a second
    /// direct sample for every member), and of the rest the member
    /// whose samples spread the most draws the most; one whose samples trace almost no ray
    /// still draws a bounded number.
    #[test]
    fn a_round_spends_its_rays_where_the_samples_spread() {
        let scene = builtin::build("cornell", &MeshSettings::default()).unwrap().unwrap();
        let bvh = SceneBvh::build(&scene);
        let mean: Vec<DVec3> = scene.patches.iter().map(|p| p.emission.as_dvec3() + DVec3::splat(0.3)).collect();
        let mut gathered = Gathered::new(&scene, Gather { below: 10.0, ..Gather::default() });
        gathered.sample_and_read(&scene, &bvh, 5, &mean);
        let budget = gathered.budget();
        assert!(budget > 0.0);
        let settled = gathered.rows.iter().map(|r| r.spreads.0 + r.spreads.1).fold(0.0, f64::max);
        let lit = gathered.rows.iter().position(|r| r.shadow > 0).expect("a member sees the light");
        let unsettled = &mut gathered.rows[lit];
        unsettled.spreads = (1e3 * settled.max(1.0), 1e3 * settled.max(1.0));
        let rays = gathered.settings.rays as f64;
        let cost = |plan: &[Draw], g: &Gathered| -> f64 {
            plan.iter().zip(&g.rows).map(|(d, r)| d.rays as f64 * rays + d.direct as f64 * direct_cost(r)).sum()
        };
        let most = gathered.rows.iter().map(direct_cost).fold(rays, f64::max);

        let plan = gathered.plan(&scene);
        let spent = cost(&plan, &gathered);
        assert!(spent >= budget && spent < budget + most, "{spent} of {budget}");
        assert!(plan.iter().all(|d| d.direct >= 1), "the second round draws every member's second direct sample");
        assert!(gathered.awaits_second_samples(), "after one round no lit member's spread is known");
        let others =
            |kind: fn(&Draw) -> u32| plan.iter().enumerate().filter(|&(i, _)| i != lit).map(|(_, d)| kind(d)).max();
        assert!(plan[lit].rays > others(|d| d.rays).unwrap(), "{:?}", plan[lit]);
        assert!(plan[lit].direct > others(|d| d.direct).unwrap(), "{:?}", plan[lit]);

        // Four rounds on, every member is owed its second sample of each kind.
        gathered.rounds = FLOOR_EVERY;
        let plan = gathered.plan(&scene);
        assert!(plan.iter().all(|d| d.rays >= 1 && d.direct >= 1));
        gathered.rounds = 1;

        // A member whose samples met a lit cell once in 64, the only one unsettled, draws
        // many samples, but no more than the budget holds rays.
        for (i, row) in gathered.rows.iter_mut().enumerate() {
            row.spreads = if i == lit { (0.0, 1e3 * settled.max(1.0)) } else { (0.0, 0.0) };
            row.rounds = row.rounds.max(2);
        }
        (gathered.rows[lit].shadow, gathered.rows[lit].rounds) = (1, 64);
        let plan = gathered.plan(&scene);
        assert!(plan[lit].direct > 1 && (plan[lit].direct as f64) <= gathered.budget(), "{:?}", plan[lit]);
    }

    /// The error of what the members show is estimated once the second round has drawn every
    /// lit member's second direct sample, not before.
    #[test]
    fn the_second_round_makes_every_direct_spread_known() {
        let scene = builtin::build("cornell", &MeshSettings::default()).unwrap().unwrap();
        let bvh = SceneBvh::build(&scene);
        let mean: Vec<DVec3> = scene.patches.iter().map(|p| p.emission.as_dvec3() + DVec3::splat(0.3)).collect();
        let mut gathered = Gathered::new(&scene, Gather::default());
        gathered.sample_and_read(&scene, &bvh, 5, &mean);
        assert!(gathered.rows.iter().any(|r| r.shadow > 0 && r.rounds == 1) && gathered.awaits_second_samples());
        gathered.sample_and_read(&scene, &bvh, 5, &mean);
        assert!(gathered.rows.iter().all(|r| r.rounds >= 2) && !gathered.awaits_second_samples());
    }
}
