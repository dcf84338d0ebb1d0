//! Progressive radiosity (Cohen et al. 88) with ray-traced form factors, in the paper's two
//! modes: undirected shooting ([`undirected`]) and directed shooting ([`directed`]).
//!
//! Pure computation: no UI, GPU, channel or thread of its own beyond rayon. One call to
//! [`Solver::step`] shoots once and reports what it did; [`Solver::run`] steps until the stop
//! criterion or a cap, handing each report to the caller, who may stop it.
//!
//! Undirected solves may run in passes ([`Settings::passes`]): each converges to `eps` with
//! random numbers of its own, and the solver shows their mean, whose noise falls as
//! `1 / sqrt(passes)` and whose spread estimates it ([`Solver::standard_error`]).
//!
//! Radiosities are RGB in f64. The shooter is the patch with the largest unshot power, and
//! "power" here and in the stop criterion is the sum of the three channels' powers (the L1
//! norm of the RGB power): the total energy to be moved, with no channel preferred.

pub mod boxes;
mod directed;
pub mod grouping;
pub mod groups;
mod queue;
pub mod refine;
pub mod sampling;
pub mod settings;
mod shot;
pub mod solution;
mod undirected;

use std::ops::ControlFlow;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use glam::DVec3;

use crate::scene::{PatchId, Scene, VertexId};
use crate::trace::SceneBvh;

pub use grouping::{GroupingSettings, Threshold, Weighting};
pub use groups::{Group, GroupError, GroupId, Groups};
pub use settings::{Mode, Overshoot, Preset, RayBudget, Settings, SettingsError};
pub use solution::Solution;

use grouping::ReceivePlan;
use queue::ShooterQueue;

/// What shot in an iteration.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shooter {
    Patch(PatchId),
    /// A group shooting all its members' unshot power at once.
    Group(GroupId),
}

impl std::fmt::Display for Shooter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Shooter::Patch(p) => write!(f, "patch:{p}"),
            Shooter::Group(g) => write!(f, "group:{g}"),
        }
    }
}

/// The largest radius, in mean free paths of the scene ([`Scene::mean_free_path`]), of a group
/// that shoots as one in directed mode: a receiver at the typical distance then sees the
/// group within about a sixteenth of its own size, where a point source stands in for it.
const SHOOTING_GROUP_RADIUS: f64 = 0.25;

/// A directed shot carrying at least this share of the unshot power traces the members of
/// a group it sees in part (a shadow edge across it) with their own shadow rays; a weaker one
/// lets them share the group's visibility, as the paper does. Strong shots so resolve the
/// shadows that matter, and the thousands of weak late shots stay cheap. Measured on desk with
/// automatic groups, directed, 60 s on two threads: 4.20% error at 0.003 (the keyboard and
/// the casing below ungrouped), 4.16% at 0.01, 4.22% at 0.03, 4.36% tracing in every shot.
const TRACE_PARTIAL_SHARE: f64 = 0.003;

/// Where the emitted power is, per RGB channel (W). `emitted = unshot + absorbed + escaped`:
/// exactly, to round-off, in undirected mode, where every ray's energy lands somewhere. In
/// directed mode `escaped` is the power shot minus the power the form factors delivered: what
/// left an open scene plus the estimate's error, which can be negative. In a closed scene
/// nothing can leave, and a directed shot delivers all it sends: what its form factors failed
/// to deliver (or delivered too much) is spread over its receivers in proportion, and booked
/// in `redistributed`, outside the balance.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PowerLedger {
    pub emitted: DVec3,
    pub unshot: DVec3,
    pub absorbed: DVec3,
    pub escaped: DVec3,
    pub redistributed: DVec3,
}

impl PowerLedger {
    /// The two ledgers' sums, field by field.
    fn plus(self, other: PowerLedger) -> PowerLedger {
        PowerLedger {
            emitted: self.emitted + other.emitted,
            unshot: self.unshot + other.unshot,
            absorbed: self.absorbed + other.absorbed,
            escaped: self.escaped + other.escaped,
            redistributed: self.redistributed + other.redistributed,
        }
    }

    /// Every field over `k`.
    fn over(self, k: f64) -> PowerLedger {
        PowerLedger {
            emitted: self.emitted / k,
            unshot: self.unshot / k,
            absorbed: self.absorbed / k,
            escaped: self.escaped / k,
            redistributed: self.redistributed / k,
        }
    }

    /// `emitted - (unshot + absorbed + escaped)`, relative to the emitted power (0 if none).
    pub fn imbalance(&self) -> f64 {
        let total = self.emitted.element_sum();
        if total == 0.0 {
            return 0.0;
        }
        (self.emitted - self.unshot - self.absorbed - self.escaped).element_sum() / total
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

/// Which patches meet at each vertex, and the material a vertex carries.
struct Topology {
    offsets: Vec<u32>,
    patches: Vec<PatchId>,
    vertex_reflectance: Vec<DVec3>,
    vertex_emission: Vec<DVec3>,
    /// Where a vertex samples incoming light in directed mode: moved a little into its
    /// patches (see [`RECEIVER_INSET`]).
    receive_points: Vec<glam::Vec3>,
}

/// Directed mode samples a vertex's irradiance this fraction of the way from the vertex to the
/// mean centre of its patches. Exactly at a vertex the field can be singular: a vertex on the
/// edge where a wall meets the shooting floor lies in the shooter's plane and sees nothing,
/// while every point just above it sees half its hemisphere filled. The inset takes the limit
/// from inside the surface, where the patch's own values live.
pub const RECEIVER_INSET: f32 = 1e-2;

impl Topology {
    fn new(scene: &Scene) -> Topology {
        let mut counts = vec![0u32; scene.vertices.len() + 1];
        for p in &scene.patches {
            for v in p.vertices() {
                counts[v.index() + 1] += 1;
            }
        }
        for i in 1..counts.len() {
            counts[i] += counts[i - 1];
        }
        let offsets = counts.clone();
        let mut fill = counts;
        let mut patches = vec![PatchId(0); *offsets.last().unwrap_or(&0) as usize];
        let mut vertex_reflectance = vec![DVec3::ZERO; scene.vertices.len()];
        let mut vertex_emission = vec![DVec3::ZERO; scene.vertices.len()];
        for (i, p) in scene.patches.iter().enumerate() {
            for v in p.vertices() {
                patches[fill[v.index()] as usize] = PatchId(i as u32);
                fill[v.index()] += 1;
                // Welding keeps one material per vertex: any of its patches will do.
                vertex_reflectance[v.index()] = p.reflectance.as_dvec3();
                vertex_emission[v.index()] = p.emission.as_dvec3();
            }
        }
        let receive_points = (0..scene.vertices.len())
            .map(|v| {
                let position = scene.vertices[v].position;
                let around = &patches[offsets[v] as usize..offsets[v + 1] as usize];
                let (sum, area) = around.iter().fold((glam::DVec3::ZERO, 0.0), |(s, a), &p| {
                    let patch = scene.patch(p);
                    (s + patch.centroid.as_dvec3() * patch.area as f64, a + patch.area as f64)
                });
                if area > 0.0 { position.lerp((sum / area).as_vec3(), RECEIVER_INSET) } else { position }
            })
            .collect();
        Topology { offsets, patches, vertex_reflectance, vertex_emission, receive_points }
    }

    fn patches_of(&self, v: VertexId) -> &[PatchId] {
        &self.patches[self.offsets[v.index()] as usize..self.offsets[v.index() + 1] as usize]
    }
}

/// The power each patch received in one shot, and in directed mode the irradiance each
/// vertex received; plus what was lost on the way.
#[derive(Default)]
struct Received {
    /// Per patch, in patch order, each patch once: the incident power (W per channel) that
    /// counts for its unshot radiosity and the energy ledger, and the incident power that counts
    /// for its displayed radiosity. The two differ only under the paper's group weighting.
    patches: Vec<(PatchId, DVec3, DVec3)>,
    /// Directed mode: incident irradiance (W/m²) per vertex.
    vertices: Vec<(VertexId, DVec3)>,
    /// Power that hit the back of a one-sided patch: absorbed there.
    back: DVec3,
    /// Power that left the scene, or in directed mode was not delivered.
    escaped: DVec3,
    rays: u64,
    /// Directed mode in a closed scene: the power the shot's quadrature failed to deliver,
    /// spread over the receivers (see [`Received::deliver_all`]).
    redistributed: DVec3,
    /// Patches that received through a group, and the groups (or parts of them) acting as one:
    /// in undirected mode only of the groups a ray reached, the others are never judged.
    grouped_patches: usize,
    active_groups: usize,
}

impl Received {
    /// Makes a directed shot of `shot` (W per channel) in a closed scene deliver all of it:
    /// every receiver's power and every vertex's irradiance is scaled, channel by channel, by
    /// what was shot over what arrived. Returns the power so spread (what would have been
    /// booked as escaped). A channel of which nothing arrived, or where what arrived has the
    /// other sign (an overshot shot, negative, that delivered little), is left as it is.
    fn deliver_all(&mut self, shot: DVec3) -> DVec3 {
        let delivered = shot - self.escaped;
        let arrived = (delivered * shot).cmpgt(DVec3::ZERO);
        let scale = DVec3::select(arrived, shot / delivered, DVec3::ONE);
        for (_, incident, displayed) in &mut self.patches {
            *incident *= scale;
            *displayed *= scale;
        }
        for (_, irradiance) in &mut self.vertices {
            *irradiance *= scale;
        }
        let spread = DVec3::select(arrived, self.escaped, DVec3::ZERO);
        self.escaped -= spread;
        spread
    }
}

/// The passes of an undirected solve of more than one that have ended, and their mean: what
/// the solver shows once the first has ended, while the next is solved beside it.
#[derive(Default)]
struct Passes {
    done: u32,
    radiosity: Vec<DVec3>,
    unshot: Vec<DVec3>,
    /// Per patch, the sum over the passes of the square of its reflected luminance, for the
    /// spread between them.
    luminance_squares: Vec<f64>,
    power: PowerLedger,
    /// The means of the sums above.
    mean_radiosity: Vec<DVec3>,
    mean_unshot: Vec<DVec3>,
    mean_power: PowerLedger,
    /// See [`Solver::standard_error`]: computed when a pass ends, the only time it changes.
    standard_error: Option<f64>,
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
    /// Directed mode: the widest radius of a group that shoots as one (see
    /// [`Solver::shoots_as_one`]), from the scene's mean free path.
    widest_shooting_group: f64,
    accumulator: undirected::Accumulator,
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
        let queue = ShooterQueue::new(&scene, &groups, &emission);
        let closed = settings.mode == Mode::Directed && directed::closed(&scene, &bvh);
        let overshooting = settings.mode == Mode::Directed && settings.overshoot.applies_to(&scene);
        let widest_shooting_group = SHOOTING_GROUP_RADIUS * scene.mean_free_path();
        Ok(Solver {
            patch_radiosity: emission.clone(),
            patch_unshot: emission,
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
            widest_shooting_group,
            accumulator,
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
        self.pass_fraction() <= self.settings.eps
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
    /// luminance, relative to the RMS of the mean's. `None` before two passes have ended.
    pub fn standard_error(&self) -> Option<f64> {
        self.passes.standard_error
    }

    /// Radiosity of each patch (W/m² per channel): in directed mode, the mean of the
    /// increments its vertices received; once a pass of several has ended, the passes' mean.
    pub fn patch_radiosity(&self) -> &[DVec3] {
        if self.passes.done > 0 { &self.passes.mean_radiosity } else { &self.patch_radiosity }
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

    /// Adds the pass just converged to the passes' sums and means, and if another is wanted,
    /// starts it from the emission.
    fn end_pass(&mut self) {
        let n = self.scene.patches.len();
        let p = &mut self.passes;
        if p.done == 0 {
            p.radiosity = vec![DVec3::ZERO; n];
            p.unshot = vec![DVec3::ZERO; n];
            p.luminance_squares = vec![0.0; n];
        }
        p.done += 1;
        let k = p.done as f64;
        for (i, patch) in self.scene.patches.iter().enumerate() {
            p.radiosity[i] += self.patch_radiosity[i];
            p.unshot[i] += self.patch_unshot[i];
            p.luminance_squares[i] += solution::luminance(self.patch_radiosity[i] - patch.emission.as_dvec3()).powi(2);
        }
        p.power = p.power.plus(self.power);
        p.mean_radiosity = p.radiosity.iter().map(|b| *b / k).collect();
        p.mean_unshot = p.unshot.iter().map(|b| *b / k).collect();
        p.mean_power = p.power.over(k);
        p.standard_error = (p.done >= 2).then(|| spread_error(&self.scene, p)).flatten();
        if self.wants_another_pass() {
            let emission: Vec<DVec3> = self.scene.patches.iter().map(|p| p.emission.as_dvec3()).collect();
            self.patch_radiosity.clone_from(&emission);
            self.patch_unshot = emission;
            self.vertex_radiosity.clone_from(&self.topology.vertex_emission);
            self.power = PowerLedger { emitted: self.power.emitted, unshot: self.power.emitted, ..Default::default() };
            self.queue = ShooterQueue::new(&self.scene, &self.groups, &self.patch_unshot);
        }
    }

    /// Goes on with other groups: the radiosities so far stay, and the next shots use
    /// `groups`. Refused, leaving the groups as they were, where the settings cannot use them.
    pub fn set_groups(&mut self, groups: Groups) -> Result<(), SettingsError> {
        Solver::check_groups(&self.settings, &groups)?;
        self.queue = ShooterQueue::new(&self.scene, &groups, &self.patch_unshot);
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

    /// Whether group `g` shoots as one in directed mode, from points around it. Not if it wraps
    /// what it lights (a room's walls: its points would stand outside the room), nor if it is
    /// large for the scene (a floor): its points then stand where it ends, far from most of
    /// its members, and light a receiver as a source of the group's whole silhouette only
    /// where that receiver is much farther off than the group is wide. Such a group lends
    /// its shots to its members, the strongest first.
    fn shoots_as_one(&self, g: GroupId) -> bool {
        let shape = self.groups.shape(g);
        !shape.wraps() && shape.radius as f64 <= self.widest_shooting_group
    }

    /// The member of group `g` that would shoot the most power, its unshot and what it is
    /// `promised` (see [`Solver::step`]); ties go to the lower patch id.
    fn strongest_member(&self, g: GroupId, promise: DVec3) -> PatchId {
        let power = |p: PatchId| {
            let patch = self.scene.patch(p);
            ((self.patch_unshot[p.index()] + patch.reflectance.as_dvec3() * promise) * patch.area as f64)
                .abs()
                .element_sum()
        };
        let members = &self.groups.group(g).patches;
        members.iter().copied().fold(members[0], |best, p| {
            if power(p) > power(best) || (power(p) == power(best) && p < best) { p } else { best }
        })
    }

    /// Shoots once, from the patch or group with the most unshot power (in directed mode a
    /// group that does not shoot as one lends the shot to its strongest member). `None` when the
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
        // The report tells of the pass this shot belongs to, even when it ends it.
        let (pass, ledger, unshot_fraction) = (self.passes.done + 1, self.power, self.pass_fraction());
        if !self.single_pass() {
            // After the first pass the solver shows the mean of those ended, which a shot of
            // the next does not change; when a pass ends, the mean changes everywhere.
            if self.passes.done > 0 {
                changed.clear();
            }
            if self.pass_converged() {
                self.end_pass();
                changed = self.scene.patch_ids().collect();
            }
        }

        self.iteration += 1;
        self.rays_traced += received.rays;
        let seconds = start.elapsed().as_secs_f64();
        self.seconds += seconds;
        Some(IterationReport {
            iteration: self.iteration,
            shooter,
            shot_power: self.shot_power(&shot),
            rays: received.rays,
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

/// Unshot power over emitted power of a ledger (0 when nothing is emitted).
fn fraction(power: &PowerLedger) -> f64 {
    let emitted = power.emitted.element_sum();
    if emitted > 0.0 { power.unshot.element_sum() / emitted } else { 0.0 }
}

/// The standard error of the passes' mean from their spread (see [`Solver::standard_error`]);
/// `None` where the mean reflects nothing.
fn spread_error(scene: &Scene, p: &Passes) -> Option<f64> {
    let k = p.done as f64;
    let (mut variance, mut total) = (0.0, 0.0);
    for (i, patch) in scene.patches.iter().enumerate() {
        let area = patch.area as f64;
        let mean = solution::luminance(p.mean_radiosity[i] - patch.emission.as_dvec3());
        let spread = (p.luminance_squares[i] / k - mean * mean).max(0.0) * k / (k - 1.0);
        variance += area * spread / k;
        total += area * mean * mean;
    }
    (total > 0.0).then(|| (variance / total).sqrt())
}
