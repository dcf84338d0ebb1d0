//! Progressive radiosity (Cohen et al. 88) with ray-traced form factors, in the paper's two
//! modes: undirected shooting (`undirected.rs`) and directed shooting (`directed.rs`).
//!
//! Pure computation: no UI, GPU, channel or thread of its own beyond rayon. One call to
//! [`Solver::step`] shoots once and reports what it did; [`Solver::run`] steps until the stop
//! criterion or a cap, handing each report to the caller, who may stop it.
//!
//! Undirected solves may run in passes ([`Settings::passes`]): each converges to `eps` with
//! random numbers of its own, and the solver shows their mean, whose noise falls as
//! `1 / sqrt(passes)` and whose spread estimates it ([`Solver::standard_error`]; a gathered
//! small piece's from its own samples).
//!
//! Radiosities are RGB in f64. The shooter is the patch with the largest unshot power, and
//! "power" here and in the stop criterion is the sum of the three channels' powers (the L1
//! norm of the RGB power): the total energy to be moved, with no channel preferred.

pub mod boxes;
mod directed;
mod gather;
pub mod grouping;
mod ledger;
mod passes;
mod queue;
pub mod settings;
mod shot;
pub mod solution;
mod topology;
mod undirected;

use std::ops::ControlFlow;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use glam::DVec3;

use crate::scene::{PatchId, Scene};
use crate::trace::SceneBvh;

pub use grouping::groups::{Group, GroupError, GroupId, Groups};
pub use grouping::{GroupingSettings, Threshold, Weighting};
pub use ledger::PowerLedger;
pub use settings::{
    DEFAULT_TARGET_ERROR, DELTA_AREAS, Gather, MOST_DIRECT_POINTS, Mode, Overshoot, Preset, RayBudget, Settings,
    SettingsError,
};
pub use solution::Solution;
pub use topology::RECEIVER_INSET;

use grouping::plan::ReceivePlan;
use grouping::shooting::ShootingAsOne;
use ledger::{Received, fraction};
use passes::Passes;
use queue::ShooterQueue;
use topology::Topology;

/// What shot in an iteration.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shooter {
    Patch(PatchId),
    /// A group shooting all its members' unshot power at once.
    Group(GroupId),
    /// Every patch shooting what it holds at once, in rays of equal power: how an undirected
    /// pass by power ends once it reached `eps` (see [`Settings::closes_with_sweeps`]).
    Sweep,
}

impl std::fmt::Display for Shooter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Shooter::Patch(p) => write!(f, "patch:{p}"),
            Shooter::Group(g) => write!(f, "group:{g}"),
            Shooter::Sweep => write!(f, "sweep"),
        }
    }
}

/// What one iteration did.
#[derive(Clone, Debug)]
pub struct IterationReport {
    /// Iterations done, this one included.
    pub iteration: u32,
    pub shooter: Shooter,
    /// The power it shot, per channel.
    pub shot_power: DVec3,
    /// Rays traced in this iteration (closest-hit or shadow).
    pub rays: u64,
    /// Wall time of this iteration.
    pub seconds: f64,
    /// Unshot power left over emitted power, after this iteration, in its pass.
    pub unshot_fraction: f64,
    /// Patches whose radiosity as the solver shows it changed, in id order.
    pub changed: Vec<PatchId>,
    /// The ledger of its pass.
    pub power: PowerLedger,
    /// Patches that received through a group this iteration (undirected: of the groups a ray
    /// reached; the others are not judged).
    pub grouped_patches: usize,
    /// Groups, or parts of their hierarchies, that acted as one this iteration (undirected: of
    /// those a ray reached).
    pub active_groups: usize,
    /// The pass this shot belongs to, from 1 (see [`Settings::passes`]).
    pub pass: u32,
}

/// Why a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// The unshot power fell below `eps` of the emitted power (or nothing was emitted).
    Converged,
    IterationCap,
    TimeCap,
    /// The caller's callback asked to stop.
    Interrupted,
}

impl StopReason {
    pub fn name(self) -> &'static str {
        match self {
            StopReason::Converged => "converged",
            StopReason::IterationCap => "iteration cap",
            StopReason::TimeCap => "time cap",
            StopReason::Interrupted => "interrupted",
        }
    }
}

/// How an emitter's emission has been shot in the pass under way. Its first shot of a pass
/// carries its emission (and what it received before); shot by the emitter alone, the
/// radiosity that shot gives each receiver is split into the emission's part, the pass's
/// direct light, and the rest. Shot in a group or a sweep, it is not split that pass.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum EmissionShot {
    Held,
    Alone,
    Mixed,
}

/// A progressive radiosity solution in progress.
pub struct Solver {
    scene: Arc<Scene>,
    bvh: Arc<SceneBvh>,
    settings: Settings,
    groups: Groups,
    topology: Topology,
    patch_radiosity: Vec<DVec3>,
    patch_unshot: Vec<DVec3>,
    /// The pass's direct light: per patch, the radiosity its emitters' emission shots gave it,
    /// and per emitter how its emission was shot (see [`EmissionShot`]).
    patch_direct: Vec<DVec3>,
    emission_shots: Vec<EmissionShot>,
    /// Directed mode accumulates radiosity at vertices; undirected derives it from patches.
    vertex_radiosity: Vec<DVec3>,
    /// The ledger of the pass in progress.
    power: PowerLedger,
    passes: Passes,
    /// The plan of every directed shot when there are no groups, made once.
    ungrouped: ReceivePlan,
    /// Directed mode: whether the scene is closed to light (see [`directed::closed`]), so
    /// that every shot must deliver all it sends.
    closed: bool,
    /// Directed mode: whether shots overshoot, [`Settings::overshoot`] resolved for the scene.
    overshooting: bool,
    /// Per group, whether it shoots whole (see [`shooting_whole`]).
    shooting_whole: Vec<bool>,
    accumulator: undirected::Accumulator,
    /// The small pieces gathering, where the settings ask for it.
    gathered: Option<gather::Gathered>,
    queue: ShooterQueue,
    iteration: u32,
    rays_traced: u64,
    seconds: f64,
    interrupt: Arc<AtomicBool>,
}

impl Solver {
    /// A solver for `scene`, building its BVH.
    pub fn new(scene: Arc<Scene>, settings: Settings) -> Result<Solver, SettingsError> {
        let bvh = Arc::new(SceneBvh::build(&scene));
        Solver::with_bvh(scene, bvh, settings)
    }

    /// A solver sharing a BVH already built for `scene`.
    pub fn with_bvh(scene: Arc<Scene>, bvh: Arc<SceneBvh>, settings: Settings) -> Result<Solver, SettingsError> {
        let groups = Groups::none(&scene);
        Solver::with_groups(scene, bvh, settings, groups)
    }

    /// A solver whose patches receive and shoot in `groups`.
    pub fn with_groups(
        scene: Arc<Scene>,
        bvh: Arc<SceneBvh>,
        settings: Settings,
        groups: Groups,
    ) -> Result<Solver, SettingsError> {
        settings.validate()?;
        Solver::check_groups(&settings, &groups)?;
        let topology = Topology::new(&scene);
        let emission: Vec<DVec3> = scene.patches.iter().map(|p| p.emission.as_dvec3()).collect();
        let emitted = scene.emitted_power();
        let vertex_radiosity = topology.vertex_emission.clone();
        let (ungrouped, accumulator) =
            (ReceivePlan::ungrouped(&scene), undirected::Accumulator::new(scene.patches.len()));
        let shooting_whole = shooting_whole(&scene, &settings, &groups);
        let queue = ShooterQueue::new(&scene, &groups, &shooting_whole, &emission);
        let closed = settings.mode == Mode::Directed && directed::closed(&scene, &bvh);
        let overshooting = settings.mode == Mode::Directed && settings.overshoot.applies_to(&scene);
        let gathered = settings.gather.map(|g| gather::Gathered::new(&scene, g));
        Ok(Solver {
            patch_radiosity: emission.clone(),
            patch_unshot: emission,
            patch_direct: vec![DVec3::ZERO; scene.patches.len()],
            emission_shots: vec![EmissionShot::Held; scene.patches.len()],
            vertex_radiosity,
            power: PowerLedger { emitted, unshot: emitted, ..Default::default() },
            topology,
            scene,
            bvh,
            settings,
            groups,
            passes: Passes::default(),
            ungrouped,
            closed,
            overshooting,
            shooting_whole,
            accumulator,
            gathered,
            queue,
            iteration: 0,
            rays_traced: 0,
            seconds: 0.0,
            interrupt: Arc::new(AtomicBool::new(false)),
        })
    }

    pub fn scene(&self) -> &Arc<Scene> {
        &self.scene
    }

    pub fn bvh(&self) -> &Arc<SceneBvh> {
        &self.bvh
    }

    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    pub fn groups(&self) -> &Groups {
        &self.groups
    }

    pub fn iteration(&self) -> u32 {
        self.iteration
    }

    pub fn rays_traced(&self) -> u64 {
        self.rays_traced
    }

    /// Wall time spent in iterations so far.
    pub fn seconds(&self) -> f64 {
        self.seconds
    }

    /// Where the power of the solution shown is: the pass in progress's, or once a pass of
    /// several has ended, the mean of those that have.
    pub fn power(&self) -> PowerLedger {
        if self.passes.done > 0 { self.passes.mean_power } else { self.power }
    }

    /// Unshot power over emitted power of the solution shown (0 when nothing is emitted);
    /// overshooting, of the unshot powers' magnitudes, some being negative.
    pub fn unshot_fraction(&self) -> f64 {
        if self.passes.done > 0 { fraction(&self.passes.mean_power) } else { self.pass_fraction() }
    }

    /// Whether shots overshoot: directed mode, with [`Settings::overshoot`] on or, `auto`, in a
    /// bright scene.
    pub fn overshooting(&self) -> bool {
        self.overshooting
    }

    /// The ambient term of the pass in progress: what its unshot power will add, spread.
    fn ambient_of_pass(&self) -> DVec3 {
        solution::ambient(&self.scene, self.power.unshot)
    }

    /// The pass's unshot power over the emitted, overshooting the sum of the magnitudes of
    /// the patches' unshot powers: the solution's residual is what they still owe or hold.
    fn pass_fraction(&self) -> f64 {
        if !self.overshooting() {
            return fraction(&self.power);
        }
        let emitted = self.power.emitted.element_sum();
        let owed: f64 = self
            .patch_unshot
            .iter()
            .zip(&self.scene.patches)
            .map(|(u, p)| (*u * p.area as f64).abs().element_sum())
            .sum();
        if emitted > 0.0 { owed / emitted } else { 0.0 }
    }

    /// Whether the solve is done: its pass has converged to `eps` and no further pass is
    /// wanted.
    pub fn is_converged(&self) -> bool {
        let dark = self.power.emitted == DVec3::ZERO;
        self.pass_converged() && (self.single_pass() || dark || !self.wants_another_pass())
    }

    fn pass_converged(&self) -> bool {
        self.pass_fraction() <= self.settings.pass_end()
    }

    /// Whether the pass is to be closed by sweeps now: it reached `eps`, and sweeps close it.
    fn sweeping(&self) -> bool {
        self.settings.closes_with_sweeps() && self.pass_fraction() <= self.settings.eps
    }

    /// The paper's solve, one pass to `eps`, keeps no means.
    fn single_pass(&self) -> bool {
        self.settings.passes == Some(1) && self.settings.target_error.is_none()
    }

    fn wants_another_pass(&self) -> bool {
        self.settings.passes.is_none_or(|n| self.passes.done < n)
            && !self.settings.target_error.is_some_and(|t| self.standard_error().is_some_and(|e| e <= t))
    }

    /// Passes that have ended (always 0 in a solve of one pass).
    pub fn passes_done(&self) -> u32 {
        self.passes.done
    }

    /// The standard error of the mean of the passes ended, from their spread: the
    /// area-weighted RMS over the patches of the standard error of each one's reflected
    /// luminance, relative to the RMS of the mean's; a gathering patch's from its own samples'
    /// spread (and its passes' spread of the light it does not gather), its shown value being
    /// theirs. `None` before two passes have ended, and while gathering patches hold a single
    /// direct-light sample ([`Solver::error_awaits_samples`]).
    pub fn standard_error(&self) -> Option<f64> {
        self.passes.standard_error
    }

    /// Whether the passes' error is not estimated yet because some gathering patch holds a
    /// single direct-light sample, whose spread is unknown: the gathering's second round draws
    /// every patch's second. Computed when a pass ends, the only time it changes (the viewer
    /// asks at every iteration).
    pub fn error_awaits_samples(&self) -> bool {
        self.passes.awaits_samples
    }

    /// Radiosity of each patch (W/m² per channel): in directed mode, the mean of the
    /// increments its vertices received; once a pass of several has ended, the passes' mean,
    /// the patches' gathered light in it where the settings ask for that.
    pub fn patch_radiosity(&self) -> &[DVec3] {
        match &self.gathered {
            _ if self.passes.done == 0 => &self.patch_radiosity,
            Some(gathered) => &gathered.radiosity,
            None => &self.passes.mean_radiosity,
        }
    }

    /// The patches whose light is gathered (none unless the settings ask for it): every
    /// patch's direct light, and all the light of [`Solver::gathering_all_light`] of them.
    pub fn gathering(&self) -> &[PatchId] {
        self.gathered.as_ref().map_or(&[], |g| g.members())
    }

    /// How many of the patches [`Solver::gathering`] gather all their light, not only their
    /// direct light: the small pieces, and the patches promoted since because their passes'
    /// indirect light spread.
    pub fn gathering_all_light(&self) -> (usize, usize) {
        self.gathered.as_ref().map_or((0, 0), |g| g.whole())
    }

    /// Unshot radiosity of each patch, of the solution shown.
    pub fn patch_unshot(&self) -> &[DVec3] {
        if self.passes.done > 0 { &self.passes.mean_unshot } else { &self.patch_unshot }
    }

    /// Radiosity at each vertex: in directed mode what the vertex received; in undirected mode
    /// the area-weighted mean of the patches around it.
    pub fn vertex_radiosity(&self) -> Vec<DVec3> {
        match self.settings.mode {
            Mode::Directed => self.vertex_radiosity.clone(),
            Mode::Undirected => solution::vertex_means(&self.scene, self.patch_radiosity()),
        }
    }

    /// Cohen's ambient term for display: the unshot power spread over the scene and
    /// interreflected, `ambient = R * sum(dB A) / sum(A)`, `R = 1 / (1 - mean rho)`. Display
    /// `B + rho * ambient`; the solution itself never includes it.
    pub fn ambient(&self) -> DVec3 {
        solution::ambient(&self.scene, self.power().unshot)
    }

    /// Goes on with other groups: the radiosities so far stay, and the next shots use
    /// `groups`. Refused, leaving the groups as they were, where the settings cannot use them.
    pub fn set_groups(&mut self, groups: Groups) -> Result<(), SettingsError> {
        Solver::check_groups(&self.settings, &groups)?;
        self.shooting_whole = shooting_whole(&self.scene, &self.settings, &groups);
        self.queue = ShooterQueue::new(&self.scene, &groups, &self.shooting_whole, &self.patch_unshot);
        self.accumulator.forget_groups();
        self.groups = groups;
        Ok(())
    }

    fn check_groups(settings: &Settings, groups: &Groups) -> Result<(), SettingsError> {
        if !groups.is_empty() && !settings.grouping.threshold.applies_to(settings.mode) {
            return Err(SettingsError(match settings.mode {
                Mode::Directed => {
                    "expected and traced hits are thresholds of undirected shooting: give directed grouping a solid angle or a received share".into()
                }
                Mode::Undirected => {
                    "a received share is a threshold of directed shooting: give undirected grouping hits or a solid angle".into()
                }
            }));
        }
        Ok(())
    }

    /// A flag that, raised from any thread, makes the shot in progress (or the next) give up
    /// within a ray batch: [`Solver::step`] then returns `None` having changed nothing, and
    /// [`Solver::run`] returns [`StopReason::Interrupted`]. Lower it to go on.
    pub fn interrupt_flag(&self) -> Arc<AtomicBool> {
        self.interrupt.clone()
    }

    /// Makes `flag` this solver's interrupt flag, so one flag held elsewhere can serve a
    /// solver that replaces another.
    pub fn share_interrupt(&mut self, flag: Arc<AtomicBool>) {
        self.interrupt = flag;
    }

    /// Whether the interrupt flag is raised.
    pub fn is_interrupted(&self) -> bool {
        self.interrupt.load(Ordering::Relaxed)
    }

    /// Shoots once, from the patch or group with the most unshot power (in directed mode the
    /// members of a group that does not shoot as one rank alone). `None` when the
    /// solution has converged (or nothing is left to shoot), or when the interrupt flag was
    /// raised; either way nothing changes.
    pub fn step(&mut self) -> Option<IterationReport> {
        if self.is_converged() || self.is_interrupted() {
            return None;
        }
        let start = Instant::now();
        let (shooter, promise) = self.select()?;
        let shot = self.spend(shooter, promise);
        let received = self.shoot(&shot);
        if self.is_interrupted() {
            self.give_back(&shot);
            return None;
        }
        let mut changed = self.receive(&shot, &received);
        let mut rays = received.rays;
        // The report tells of the pass this shot belongs to, even when it ends it.
        let (pass, ledger, unshot_fraction) = (self.passes.done + 1, self.power, self.pass_fraction());
        if !self.single_pass() {
            // After the first pass the solver shows the mean of those ended, which a shot of
            // the next does not change; when a pass ends, the mean changes everywhere.
            if self.passes.done > 0 {
                changed.clear();
            }
            if self.pass_converged() {
                rays += self.end_pass();
                changed = self.scene.patch_ids().collect();
            }
        }

        self.iteration += 1;
        self.rays_traced += rays;
        let seconds = start.elapsed().as_secs_f64();
        self.seconds += seconds;
        Some(IterationReport {
            iteration: self.iteration,
            shooter,
            shot_power: self.shot_power(&shot),
            rays,
            seconds,
            unshot_fraction,
            changed,
            power: ledger,
            grouped_patches: received.grouped_patches,
            active_groups: received.active_groups,
            pass,
        })
    }

    /// Why the solve should stop now, if it should: converged, or at a cap in the settings.
    /// The one rule for [`Solver::run`] and for callers that step themselves.
    pub fn stop_reason(&self) -> Option<StopReason> {
        if self.is_converged() {
            Some(StopReason::Converged)
        } else if self.settings.max_iterations.is_some_and(|cap| self.iteration >= cap) {
            Some(StopReason::IterationCap)
        } else if self.settings.max_seconds.is_some_and(|cap| self.seconds >= cap) {
            Some(StopReason::TimeCap)
        } else {
            None
        }
    }

    /// Steps until converged, or a cap in the settings, or `on_iteration` breaks.
    pub fn run(&mut self, mut on_iteration: impl FnMut(&Solver, &IterationReport) -> ControlFlow<()>) -> StopReason {
        loop {
            if let Some(reason) = self.stop_reason() {
                return reason;
            }
            let Some(report) = self.step() else {
                return if self.is_interrupted() { StopReason::Interrupted } else { StopReason::Converged };
            };
            if on_iteration(self, &report).is_break() {
                return StopReason::Interrupted;
            }
        }
    }
}

/// Per group, whether it shoots whole, all its members' unshot power at once: every group in
/// undirected mode; in directed mode those [`ShootingAsOne`] lets and that hold no emitter, the
/// members of the others ranked and shot alone. Ranked by their sum, a group too wide to shoot
/// as one (a room's walls) would always outrank a small one that can (a keyboard), and lend
/// every shot to a member of its own: with every object a group, desk's keyboard never shot as
/// one. An emitter shoots alone so that its emission, the direct light, takes the emitter's
/// delta areas ([`Settings::emitter_delta_areas`]), not the group's points.
fn shooting_whole(scene: &Scene, settings: &Settings, groups: &Groups) -> Vec<bool> {
    let rule = ShootingAsOne::of(scene);
    let holds_emitter = |g: GroupId| groups.group(g).patches.iter().any(|&p| scene.patch(p).is_emitter());
    groups
        .ids()
        .map(|g| settings.mode == Mode::Undirected || (rule.shoots_as_one(groups, g) && !holds_emitter(g)))
        .collect()
}
