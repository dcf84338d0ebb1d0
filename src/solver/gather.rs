//! Gathered light ([`super::Settings::gather`]): at each pass's end every piece far smaller
//! than the scene's mean patch gathers its light from the passes' mean, and every other patch
//! its direct light, their samples accumulating over the passes.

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
/// every round's key.
const SPREAD_STREAM: u64 = 1 << 41;

/// The gathering patches, their samples so far, and the solution they make.
pub(super) struct Gathered {
    settings: Gather,
    members: Vec<PatchId>,
    rows: Vec<Row>,
    emitters: EmitterCells,
    rounds: u32,
    /// Rays the samples have traced.
    rays: u64,
    /// The solution shown: the passes' mean, each member's radiosity gathered.
    pub(super) radiosity: Vec<DVec3>,
    /// Per member, the variance of its shown reflected luminance as its samples (and for the
    /// light it does not gather, its passes) estimate it: what the passes' spread is for the
    /// emitters.
    pub(super) variance: Vec<f64>,
}

/// One patch's samples over the rounds so far.
#[derive(Clone, Default)]
struct Row {
    /// Whether it gathers its indirect light too, or its direct light only.
    whole: bool,
    /// Direct-light points a round.
    points: u32,
    /// Rays that met the front of patch `j`: `(j, count)`, by `j`.
    hits: Vec<(u32, u32)>,
    rays: u64,
    /// Per emitter, the sum over the rounds of each round's estimate of the form factor to it.
    direct: Vec<f64>,
    /// The sum over the rounds of the square of each round's reflected direct luminance.
    direct_squares: f64,
    /// The rounds this piece drew samples in.
    rounds: u32,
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
            points: points(m),
            direct: vec![0.0; emitters.patches.len()],
            ..Row::default()
        };
        let rows = members.iter().map(|&m| row(m)).collect();
        Gathered { settings, members, rows, emitters, rounds: 0, rays: 0, radiosity: Vec::new(), variance: Vec::new() }
    }

    pub(super) fn members(&self) -> &[PatchId] {
        &self.members
    }

    /// How many members gather all their light.
    pub(super) fn whole(&self) -> usize {
        self.rows.iter().filter(|r| r.whole).count()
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
        let rays = if sample { self.round(scene, bvh, seed, stop) } else { 0 };
        self.rays += rays;
        self.read(scene, passes);
        rays
    }

    /// One more round of samples for every member, its streams keyed by the seed, the round
    /// and the member, so any thread count draws the same; members reached after `stop` is
    /// raised draw nothing. Returns the rays traced.
    fn round(&mut self, scene: &Scene, bvh: &SceneBvh, seed: u64, stop: &AtomicBool) -> u64 {
        let (rays, round) = (self.settings.rays, self.rounds as u64);
        let emitters = &self.emitters;
        let traced: u64 = self
            .rows
            .par_iter_mut()
            .zip(&self.members)
            .map(|(row, &member)| {
                if stop.load(Ordering::Relaxed) {
                    return 0;
                }
                let mut rng = Rng::for_stream(seed, &[GATHER_STREAM | round, member.0 as u64]);
                let rays = if row.whole { rays } else { 0 };
                if rays > 0 {
                    let mut met: Vec<u32> = Vec::with_capacity(rays as usize);
                    gather_hits(scene, bvh, member, rays, &mut rng, |j| met.push(j.0));
                    row.rays += rays as u64;
                    row.merge(met);
                }
                // Round after round, the points spread over the whole piece.
                let spread = Spread::new(&mut Rng::for_stream(seed, &[SPREAD_STREAM, member.0 as u64]));
                let first = round * row.points as u64;
                let point = |r: u32, _: &mut Rng| spread.point(first + r as u64);
                let mut factors = vec![0.0; emitters.patches.len()];
                let shadow = direct_factors_at(scene, bvh, emitters, member, row.points, point, &mut rng, &mut factors);
                let direct: DVec3 = factors.iter().zip(&emitters.patches).map(|(f, e)| *f * emission(scene, *e)).sum();
                row.direct_squares += luminance(scene.patch(member).reflectance.as_dvec3() * direct).powi(2);
                for (d, f) in row.direct.iter_mut().zip(factors) {
                    *d += f;
                }
                row.rounds += 1;
                rays as u64 + shadow
            })
            .sum();
        self.rounds += 1;
        traced
    }

    /// The solution from the `passes`' means: the members that gather their direct light
    /// only, from the mean and their samples; then those that gather all theirs, through
    /// their samples from the mean, the former, and each other as last gathered. A member no
    /// round has reached yet (the first cut short by Pause) shows the passes' mean.
    fn read(&mut self, scene: &Scene, passes: &Passes) {
        let mean = &passes.mean_radiosity;
        let direct: Vec<Option<(DVec3, f64)>> = self
            .rows
            .par_iter()
            .zip(&self.members)
            .map(|(row, &m)| match row.rounds {
                0 => Some(as_shot(scene, m, passes)),
                _ => (!row.whole).then(|| self.direct_only(scene, row, m, passes)),
            })
            .collect();
        let mut read = mean.to_vec();
        for ((row, &m), direct) in self.rows.iter().zip(&self.members).zip(&direct) {
            match direct {
                Some((b, _)) => read[m.index()] = *b,
                None if row.whole && !self.radiosity.is_empty() => read[m.index()] = self.radiosity[m.index()],
                None => {}
            }
        }
        let whole: Vec<Option<(DVec3, f64)>> = self
            .rows
            .par_iter()
            .zip(&self.members)
            .map(|(row, &m)| (row.whole && row.rounds > 0).then(|| self.gathered(scene, row, m, &read)))
            .collect();
        self.radiosity = mean.to_vec();
        self.variance = Vec::with_capacity(self.members.len());
        for ((&m, direct), whole) in self.members.iter().zip(direct).zip(whole) {
            let (b, variance) = direct.or(whole).expect("every member gathers one way");
            self.radiosity[m.index()] = b;
            self.variance.push(variance);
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
    fn direct_only(&self, scene: &Scene, row: &Row, member: PatchId, passes: &Passes) -> (DVec3, f64) {
        let i = member.index();
        let patch = scene.patch(member);
        let rho = patch.reflectance.as_dvec3();
        let k = passes.done.max(1) as f64;
        let share = |e: usize| passes.emission_alone[self.emitters.patches[e].index()] as f64 / k;
        let direct = rho * self.sampled_direct(scene, row, share);
        let indirect = passes.mean_radiosity[i] - patch.emission.as_dvec3() - passes.mean_direct[i];
        let spread_of_passes = spread(passes.indirect_squares[i], luminance(indirect), k);
        // Exact where every emitter shot alone in the same passes (one lamp, no groups); with
        // shares unlike it takes the largest, overstating the variance.
        let most = (0..self.emitters.patches.len()).map(share).fold(0.0, f64::max);
        let variance = spread_of_passes
            + most * most * Self::direct_variance(row, luminance(rho * self.sampled_direct(scene, row, |_| 1.0)));
        (patch.emission.as_dvec3() + indirect + direct, variance)
    }

    /// `E + rho (sum_e F_e E_e + sum_j F_j (B_j - E_j))` of `member`, from its samples and the
    /// radiosities `read`, and the variance of its reflected luminance: the rays' spread over
    /// their count, and the rounds' direct estimates' spread over theirs, or after one round
    /// the direct light's square (a single point may be off by as much as it reads). The
    /// noise of the radiosities the rays read is not counted.
    fn gathered(&self, scene: &Scene, row: &Row, member: PatchId, read: &[DVec3]) -> (DVec3, f64) {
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
        let variance = spread(squares, luminance(rho * indirect), row.rays as f64) + direct_variance;
        (patch.emission.as_dvec3() + rho * (direct + indirect), variance)
    }
}

/// `member`'s passes' mean, and the variance of its reflected luminance their spread gives.
fn as_shot(scene: &Scene, member: PatchId, passes: &Passes) -> (DVec3, f64) {
    let b = passes.mean_radiosity[member.index()];
    let reflected = luminance(b - emission(scene, member));
    (b, spread(passes.luminance_squares[member.index()], reflected, passes.done as f64))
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
        assert!(one.1.contains(&0) && one.1.contains(&(3 * 16)), "both kinds of member gather");
        let whole = Gather { below: 10.0, ..Gather::default() };
        let (one, two) = (run(1, whole), run(2, whole));
        assert!(one == two, "the thread count changed the gathering");
        assert!(one.1.iter().all(|&r| r == 3 * 16), "{:?}", &one.1[..4]);
        assert!(!one.1.is_empty());
    }
}
