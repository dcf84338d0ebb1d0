//! Undirected passes: each converges to `eps` with random numbers of its own, and the solver
//! shows their mean, whose noise falls as `1 / sqrt(passes)` and whose spread estimates it.

use glam::DVec3;

use super::gather::{Gathered, spread};
use super::ledger::PowerLedger;
use super::queue::ShooterQueue;
use super::{EmissionShot, Solver, solution};
use crate::scene::Scene;

/// The passes of an undirected solve of more than one that have ended, and their mean: what
/// the solver shows once the first has ended, while the next is solved beside it.
#[derive(Default)]
pub(super) struct Passes {
    pub(super) done: u32,
    pub(super) radiosity: Vec<DVec3>,
    pub(super) unshot: Vec<DVec3>,
    /// Per patch, the sum over the passes of their direct light (see [`Solver::receive`]).
    pub(super) direct: Vec<DVec3>,
    /// Per patch, the sum over the passes of the square of its reflected luminance less the
    /// direct light's: the shots' indirect light, for its spread.
    pub(super) indirect_squares: Vec<f64>,
    /// Per emitter, the passes whose direct light holds its emission (it shot alone).
    pub(super) emission_alone: Vec<u32>,
    /// Per patch, the sum over the passes of the square of its reflected luminance, for the
    /// spread between them.
    pub(super) luminance_squares: Vec<f64>,
    pub(super) power: PowerLedger,
    /// The means of the sums above.
    pub(super) mean_radiosity: Vec<DVec3>,
    pub(super) mean_unshot: Vec<DVec3>,
    pub(super) mean_direct: Vec<DVec3>,
    pub(super) mean_power: PowerLedger,
    /// See [`Solver::standard_error`]: computed when a pass ends, the only time it changes.
    pub(super) standard_error: Option<f64>,
    /// See [`Solver::error_awaits_samples`]: set when a pass ends, with the estimate.
    pub(super) awaits_samples: bool,
}

impl Solver {
    /// Adds the pass just converged to the passes' sums and means, gathers the patches' light
    /// from them where the settings ask for it, and if another pass is wanted,
    /// starts it from the emission. Returns the rays the gathering traced.
    pub(super) fn end_pass(&mut self) -> u64 {
        let n = self.scene.patches.len();
        let p = &mut self.passes;
        if p.done == 0 {
            p.radiosity = vec![DVec3::ZERO; n];
            p.unshot = vec![DVec3::ZERO; n];
            p.direct = vec![DVec3::ZERO; n];
            p.indirect_squares = vec![0.0; n];
            p.emission_alone = vec![0; n];
            p.luminance_squares = vec![0.0; n];
        }
        p.done += 1;
        let k = p.done as f64;
        for (i, patch) in self.scene.patches.iter().enumerate() {
            p.radiosity[i] += self.patch_radiosity[i];
            p.unshot[i] += self.patch_unshot[i];
            let reflected = self.patch_radiosity[i] - patch.emission.as_dvec3();
            p.luminance_squares[i] += solution::luminance(reflected).powi(2);
            p.direct[i] += self.patch_direct[i];
            p.indirect_squares[i] += solution::luminance(reflected - self.patch_direct[i]).powi(2);
            p.emission_alone[i] += (self.emission_shots[i] == EmissionShot::Alone) as u32;
        }
        p.power = p.power.plus(self.power);
        p.mean_radiosity = p.radiosity.iter().map(|b| *b / k).collect();
        p.mean_unshot = p.unshot.iter().map(|b| *b / k).collect();
        p.mean_direct = p.direct.iter().map(|b| *b / k).collect();
        p.mean_power = p.power.over(k);
        let (seed, shot) = (self.settings.seed, self.rays_traced);
        let gathered = match &mut self.gathered {
            Some(g) => g.pass_ended(&self.scene, &self.bvh, seed, &self.passes, shot, &self.interrupt),
            None => 0,
        };
        let p = &mut self.passes;
        p.awaits_samples = p.done >= 2 && self.gathered.as_ref().is_some_and(Gathered::awaits_second_samples);
        let estimable = p.done >= 2 && !p.awaits_samples;
        p.standard_error = estimable.then(|| spread_error(&self.scene, p, self.gathered.as_ref())).flatten();
        if self.wants_another_pass() {
            let emission: Vec<DVec3> = self.scene.patches.iter().map(|p| p.emission.as_dvec3()).collect();
            self.patch_radiosity.clone_from(&emission);
            self.patch_unshot = emission;
            self.patch_direct = vec![DVec3::ZERO; n];
            self.emission_shots = vec![EmissionShot::Held; n];
            self.vertex_radiosity.clone_from(&self.topology.vertex_emission);
            self.power = PowerLedger { emitted: self.power.emitted, unshot: self.power.emitted, ..Default::default() };
            self.queue = ShooterQueue::new(&self.scene, &self.groups, &self.shooting_whole, &self.patch_unshot);
        }
        gathered
    }
}

/// The standard error of the passes' mean from their spread (see [`Solver::standard_error`]),
/// the gathering patches' from their samples' (their passes' values are not what is shown);
/// `None` where the mean reflects nothing.
fn spread_error(scene: &Scene, p: &Passes, gathered: Option<&Gathered>) -> Option<f64> {
    let k = p.done as f64;
    let mut spread: Vec<(f64, f64)> = scene
        .patches
        .iter()
        .enumerate()
        .map(|(i, patch)| {
            let mean = solution::luminance(p.mean_radiosity[i] - patch.emission.as_dvec3());
            (mean, spread(p.luminance_squares[i], mean, k))
        })
        .collect();
    if let Some(g) = gathered {
        for (&m, &variance) in g.members().iter().zip(&g.variance) {
            let patch = scene.patch(m);
            spread[m.index()] = (solution::luminance(g.radiosity[m.index()] - patch.emission.as_dvec3()), variance);
        }
    }
    let (mut variance, mut total) = (0.0, 0.0);
    for (patch, (mean, v)) in scene.patches.iter().zip(spread) {
        let area = patch.area as f64;
        variance += area * v;
        total += area * mean * mean;
    }
    (total > 0.0).then(|| (variance / total).sqrt())
}
