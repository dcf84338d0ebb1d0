//! What a solve is asked to do: the shooting mode, its sample counts, the stop criterion and
//! the seed. A plain struct with named presets; [`Settings::validate`] turns nonsense into a
//! clear error before any work is done.

/// How a shooter's power reaches the scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    // The aliases read what the viewer kept before the result JSON took these names.
    /// Rays leave random points of the shooter in cosine-distributed directions, each carrying
    /// an equal share of its power (Malley 88); the patch a ray hits receives it.
    #[serde(alias = "Undirected")]
    Undirected,
    /// The shooter is cut into delta areas; every vertex facing it receives through Wallace's
    /// disk-approximation form factor and one shadow ray per delta area (Wallace et al. 89).
    #[serde(alias = "Directed")]
    Directed,
}

impl Mode {
    pub fn name(self) -> &'static str {
        match self {
            Mode::Undirected => "undirected",
            Mode::Directed => "directed",
        }
    }
}

/// The named starting points of a solve's settings: [`Settings::default_for`] (every front
/// end's default), [`Settings::by_power`], [`Settings::preview`], [`Settings::paper`] and
/// [`Settings::reference`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Preset {
    /// The best measured: undirected, 2 x 10^5 rays by power in passes with the light
    /// gathered at each pass's end (every patch's direct light; the small pieces' all, and that of
    /// the patches the shots reach too seldom), until the stop given (or an estimated 2%); directed, 16
    /// delta areas to 1% unshot.
    #[default]
    Default,
    /// Undirected: 2 x 10^5 rays by power to 0.1% unshot, one pass, every patch's light shot.
    ByPower,
    /// 10^4 rays a shot, eps 1e-2.
    Preview,
    /// The paper's: 10^5 rays a shot, 16 delta areas for every shot, eps 1e-3, members above
    /// 3e-3 sr alone, one visibility ray a group.
    Paper,
    /// 10^6 rays a shot, 36 delta areas (1024 for an emitter's), eps 1e-3.
    Reference,
}

/// How many rays an undirected shot traces.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RayBudget {
    /// The paper's: `rays_per_shot` rays for every shot, whatever the power it shoots.
    #[default]
    #[serde(alias = "PerShot")]
    PerShot,
    /// In proportion to the power shot, so that every ray carries about the same power: a shot
    /// of all the emitted power traces `rays_per_shot` rays, a weaker one its share of them,
    /// and none fewer than [`MIN_RAYS_BY_POWER`]. The allocation of a fixed number of rays
    /// that minimises the variance of the result (Shirley 91; Bekaert's stochastic radiosity).
    #[serde(alias = "ByPower")]
    ByPower,
}

impl RayBudget {
    pub fn name(self) -> &'static str {
        match self {
            RayBudget::PerShot => "per_shot",
            RayBudget::ByPower => "by_power",
        }
    }
}

/// Whether directed shots overshoot: shoot what the ambient term says a shooter will still
/// receive besides what it holds (Feda and Purgathofer 92).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Overshoot {
    Off,
    On,
    /// On in a bright scene, whose mean reflectance (the mean of the channels' area-weighted
    /// means) is at least [`OVERSHOOT_REFLECTANCE`]; off elsewhere.
    #[default]
    Auto,
}

/// Where [`Overshoot::Auto`] turns overshooting on. There light bounces five times and more
/// before it is absorbed, and shooting only what a patch holds takes hundreds of shots per
/// patch; in the dimmer rooms a solve often ends before every patch has shot, and the ambient
/// term's promise, the scene's mean committed where the light is not even, reads worse
/// (measured in `docs/measured-defaults.md`).
pub const OVERSHOOT_REFLECTANCE: f64 = 0.8;

impl Overshoot {
    pub fn name(self) -> &'static str {
        match self {
            Overshoot::Off => "off",
            Overshoot::On => "on",
            Overshoot::Auto => "auto",
        }
    }

    /// Whether a directed solve of `scene` overshoots.
    pub fn applies_to(self, scene: &crate::scene::Scene) -> bool {
        match self {
            Overshoot::Off => false,
            Overshoot::On => true,
            Overshoot::Auto => scene.mean_reflectance().element_sum() / 3.0 >= OVERSHOOT_REFLECTANCE,
        }
    }
}

/// Directed: delta areas of the shot of an emitter's emission unless the settings say: on desk
/// the 2 x 2 of its other shots leave the keyboard's front without direct light (the casing
/// hides both delta areas it faces), and the direct light errs by 4.8% RMS over the patches;
/// 16 by 2.2%, 64 by 1.6%, 256 by 1.4%, near the 1.35% of 1024 (`docs/measured-defaults.md`).
pub const EMITTER_DELTA_AREAS: u32 = 256;

/// Directed: delta areas of a shot (of light reflected, and of emission unless
/// [`EMITTER_DELTA_AREAS`] says): the report's 16, with which grouped desk reaches 3% in 14.5 s
/// and ungrouped never; with 4 neither does (`docs/results.md`).
pub const DELTA_AREAS: u32 = 16;

/// Where a solve that is given no other stop ends: once its passes' estimated standard error
/// is at most this. On desk that is 7 passes and 4 s (1.9% measured), where the picture has
/// settled to within one sRGB level; 1% takes 26 passes and 13 s.
pub const DEFAULT_TARGET_ERROR: f64 = 0.02;

/// The fewest rays a shot traces under [`RayBudget::ByPower`]: a weak shot's few rays still
/// sample its patch's hemisphere, rather than one ray taking all its power one way.
pub const MIN_RAYS_BY_POWER: u32 = 16;

fn one_pass() -> Option<u32> {
    Some(1)
}

/// The settings of one progressive solve.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Settings {
    pub mode: Mode,
    /// Undirected: rays shot per iteration (the paper's `R`), or under
    /// [`RayBudget::ByPower`] the rays of a shot of all the emitted power.
    pub rays_per_shot: u32,
    /// Undirected: whether every shot traces `rays_per_shot` rays or rays by its power.
    #[serde(default)]
    pub ray_budget: RayBudget,
    /// Directed: delta areas the shooter is cut into (the paper's `m`). A quad is cut into a
    /// `k x k` grid and a triangle into `k^2` triangles, `k = round(sqrt(m))`.
    pub delta_areas: u32,
    /// Directed: delta areas for the shot of an emitter's emission, which should have more: it
    /// carries the direct light, whose shadows are the sharpest in the scene (`None`: the same
    /// as `delta_areas`). The emitter's later shots, of light it reflects, use `delta_areas`.
    #[serde(default)]
    pub emitter_delta_areas: Option<u32>,
    /// Stop when the unshot power is below this fraction of the emitted power (in undirected
    /// mode, end the pass; under rays by power, close it with sweeps, see
    /// [`Settings::pass_end`]).
    pub eps: f64,
    /// Undirected: independent passes, each a solve to `eps` with random numbers of its own,
    /// whose mean is the solution: its noise falls as `1 / sqrt(passes)`, with no floor.
    /// `None`: passes go on until a cap, the caller or `target_error` stops them (an anytime
    /// solve).
    #[serde(default = "one_pass")]
    pub passes: Option<u32>,
    /// Undirected: end the passes once their estimated standard error
    /// ([`super::Solver::standard_error`]) is at most this fraction.
    #[serde(default)]
    pub target_error: Option<f64>,
    /// Stop after this many iterations, converged or not.
    pub max_iterations: Option<u32>,
    /// Stop after this much wall time (seconds), converged or not.
    pub max_seconds: Option<f64>,
    /// Directed: whether every shooter also shoots what the ambient term says it will still
    /// receive (overshooting): by default in bright scenes only (see [`Overshoot`]).
    #[serde(default)]
    pub overshoot: Overshoot,
    /// Every random choice of the run derives from this.
    pub seed: u64,
    /// How groups behave, when the solver has any.
    pub grouping: super::GroupingSettings,
    /// Undirected solves in passes: every patch's direct light, and all the light of the small
    /// pieces and of the patches the shots reach too seldom, gathered at each pass's end rather
    /// than left to the shots (see [`Gather`]); `None`, as shot.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gather: Option<Gather>,
}

/// Gathered small pieces: a piece of the refined mesh, smaller than the scene's mean patch
/// (which its few coarse patches hold up), receives a shot's hit only every few passes, so
/// its shot estimate stays noisy long after the large surfaces have settled. Instead, at the
/// end of every pass each such piece traces rays of its own and reads the radiosity of what
/// they meet from the passes' mean, and samples the emitters' cells for its direct light
/// ([`crate::gather`]); its hits and samples accumulate over the passes, so its noise falls
/// with its samples whatever its size, and the radiosities it reads are the mean's, the
/// best-converged part of the solution. An estimator of the same
/// discrete system: `B_i = E_i + rho_i (sum_e F_ie E_e + sum_j F_ij (B_j - E_j))`, with
/// `F` estimated from the piece's own samples.
///
/// Every other patch gathers its direct light only: the passes' mean less what the emitters'
/// own shots gave it, plus the direct light of its samples, at a point a sample for each mean
/// patch of its area. Its indirect light stays the shots' unless their spread promotes it to
/// gather all its light. A round spends what one sample of each kind for every patch costs,
/// where the samples' spread says the error is, every patch keeping a floor of samples (a
/// round of floors alone may cost more).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Gather {
    /// Gathering rays a sample of a patch's light (a round draws at least one sample of each
    /// kind for every patch every few rounds, more where the error is).
    pub rays: u32,
    /// Points per mean patch area a direct-light sample at which the emitters' cells are
    /// sampled (at least one a patch, at most [`MOST_DIRECT_POINTS`] or this, whichever is
    /// more).
    pub direct_points: u32,
    /// Cells an emitter is cut into for the direct light, rounded to a square.
    pub emitter_cells: u32,
    /// A patch gathers all its light, not only its direct light, if its area is below this
    /// fraction of the scene's mean patch area: at 1, the refined pieces of a mesh whose few
    /// coarse patches hold the mean up; those, whose shots' hits are many, keep the shots'
    /// indirect light unless their spread promotes them.
    pub below: f64,
    /// The most rays the samples may trace, as a fraction of the rays the solve has traced
    /// (rather than of its seconds, so that a seed gives one solve on every machine): past
    /// it, a pass's end reads the new mean through the samples so far and draws none, so the
    /// passes that settle the large surfaces keep the rest.
    pub share: f64,
}

impl Default for Gather {
    fn default() -> Self {
        Gather { rays: 16, direct_points: 1, emitter_cells: 16, below: 1.0, share: 0.3 }
    }
}

/// The most direct-light points a patch draws a sample: a wall's worth.
pub const MOST_DIRECT_POINTS: u32 = 32;

impl Settings {
    /// Quick and rough: to watch a solve take shape.
    pub fn preview() -> Self {
        Settings {
            mode: Mode::Undirected,
            rays_per_shot: 10_000,
            ray_budget: RayBudget::PerShot,
            delta_areas: DELTA_AREAS,
            emitter_delta_areas: Some(EMITTER_DELTA_AREAS),
            eps: 1e-2,
            passes: one_pass(),
            target_error: None,
            max_iterations: None,
            max_seconds: None,
            overshoot: Overshoot::Auto,
            seed: 1,
            grouping: super::GroupingSettings::default(),
            gather: None,
        }
    }

    /// What every front end (the command line, the viewer) starts from: the best settings
    /// measured. Undirected, [`Settings::by_power`]'s rays in passes without end, the light
    /// gathered at each pass's end ([`Gather`]), to be stopped by the caller
    /// (a time, an iteration cap or a target error); directed, [`DELTA_AREAS`] to 1% unshot.
    pub fn default_for(mode: Mode) -> Self {
        let undirected = Settings { passes: None, gather: Some(Gather::default()), ..Settings::by_power() };
        match mode {
            Mode::Undirected => undirected,
            Mode::Directed => Settings::preview().with_mode(Mode::Directed),
        }
    }

    /// Undirected shooting as it converges best: 2 x 10^5 rays by power (a shot of all the
    /// emitted power traces that many, a weaker one its share), to 0.1% unshot: fewer rays
    /// make the first pass noisy, more make it late (`docs/measured-defaults.md`).
    pub fn by_power() -> Self {
        Settings { rays_per_shot: 200_000, ray_budget: RayBudget::ByPower, eps: 1e-3, ..Settings::preview() }
    }

    /// The paper's figures: 10^5 rays per shot, 16 delta areas for every shot, its solid-angle rule (3e-3 sr)
    /// with one visibility ray per delta area for a group, stop at 0.1% unshot, no
    /// overshooting.
    pub fn paper() -> Self {
        let mut paper = Settings {
            rays_per_shot: 100_000,
            delta_areas: 16,
            emitter_delta_areas: None,
            eps: 1e-3,
            overshoot: Overshoot::Off,
            ..Settings::preview()
        };
        paper.grouping.threshold = super::Threshold::SolidAngle(super::grouping::DIRECTED_SOLID_ANGLE);
        paper.grouping.group_rays = 1;
        paper
    }

    /// Converged solutions to measure others against: 10^6 rays, or 36 delta areas and 1024
    /// for emitters, to 0.1% unshot, the rest of which the ambient term places well enough for
    /// a reference (see [`crate::analysis::reference`]).
    pub fn reference() -> Self {
        Settings {
            rays_per_shot: 1_000_000,
            delta_areas: 36,
            emitter_delta_areas: Some(1024),
            eps: 1e-3,
            ..Settings::preview()
        }
    }

    /// Whether a pass that reached `eps` is closed by sweeps ([`super::Shooter::Sweep`]) rather
    /// than left to the ambient term: undirected shooting with rays by power. What a pass leaves
    /// unshot is not spread as the ambient term spreads it, evenly, but held where light is
    /// trapped, in the gaps between keys and leaves, whose own light it is: on desk a pass
    /// stopped at 0.1% leaves the keyboard 2.5% dark (`docs/measured-defaults.md`). A sweep
    /// shoots everything at once in rays of equal power, a few hundred rays where shooting the
    /// same light patch by patch takes a hundred thousand.
    pub fn closes_with_sweeps(&self) -> bool {
        self.mode == Mode::Undirected && self.ray_budget == RayBudget::ByPower
    }

    /// The unshot fraction at which a pass ends: `eps`, or where sweeps close it, less than one
    /// ray's worth (`1 / rays_per_shot` of the emitted power), all that a ray of the budget
    /// could carry; where `eps` is already lower, `eps`.
    pub fn pass_end(&self) -> f64 {
        if self.closes_with_sweeps() { self.eps.min(1.0 / self.rays_per_shot as f64) } else { self.eps }
    }

    /// Undirected rays for a shot of `shot` of the `emitted` power (both the sum of the
    /// channels' watts).
    pub fn rays_for(&self, shot: f64, emitted: f64) -> u32 {
        match self.ray_budget {
            RayBudget::PerShot => self.rays_per_shot,
            RayBudget::ByPower => {
                let share = if emitted > 0.0 { (shot / emitted).clamp(0.0, 1.0) } else { 1.0 };
                let rays = (self.rays_per_shot as f64 * share).ceil() as u32;
                rays.clamp(MIN_RAYS_BY_POWER.min(self.rays_per_shot), self.rays_per_shot)
            }
        }
    }

    /// The undirected ray count as a user reads it: "N rays per shot" or "N rays by power".
    pub fn rays_description(&self) -> String {
        match self.ray_budget {
            RayBudget::PerShot => format!("{} rays per shot", self.rays_per_shot),
            RayBudget::ByPower => format!("{} rays by power", self.rays_per_shot),
        }
    }

    /// These settings in `mode`, with what the mode needs: a threshold the mode cannot use
    /// becomes the mode's own default (directed grouping has no hits to count, undirected no
    /// share of the unshot power to split by), a directed solve gathers nothing (it has no
    /// passes to gather at the end of), and under traced hits the weighting is `visible`, whose
    /// shares that rule traces. The one place the mode-aware defaults are
    /// resolved: the presets, the report's runs and the viewer's settings all pass through it.
    pub fn with_mode(mut self, mode: Mode) -> Self {
        self.mode = mode;
        // Directed shots solve one pass, whose end no piece gathers at.
        if mode == Mode::Directed {
            self.gather = None;
        }
        if !self.grouping.threshold.applies_to(mode) {
            self.grouping.threshold = super::grouping::default_threshold(mode);
        }
        // Traced hits traces its shares: a weighting of settings kept from before it was the
        // rule would be refused by `validate`.
        if self.grouping.traced_hits().is_some() {
            self.grouping.weighting = super::Weighting::Visible;
        }
        self
    }

    /// A preset in `mode`. [`Preset::ByPower`] allocates rays, which directed shooting has
    /// none of: in directed mode it is `preview` (to 1% unshot, where 0.1% would take a
    /// directed desk many times as long).
    pub fn preset(preset: Preset, mode: Mode) -> Settings {
        let settings = match preset {
            Preset::Default => Settings::default_for(mode),
            Preset::ByPower if mode == Mode::Directed => Settings::preview(),
            Preset::ByPower => Settings::by_power(),
            Preset::Preview => Settings::preview(),
            Preset::Paper => Settings::paper(),
            Preset::Reference => Settings::reference(),
        };
        settings.with_mode(mode)
    }

    /// Side of the delta-area grid: `m` rounded to the nearest square; for a shot of an
    /// emitter's emission (`emitting`), of `emitter_delta_areas` if set.
    pub fn delta_area_side(&self, emitting: bool) -> u32 {
        let m = if emitting { self.emitter_delta_areas.unwrap_or(self.delta_areas) } else { self.delta_areas };
        ((m as f64).sqrt().round() as u32).max(1)
    }

    /// Refuses settings no solve can run with, naming the value.
    pub fn validate(&self) -> Result<(), SettingsError> {
        let bad = |what: &str, why: &str| Err(SettingsError(format!("{what}: {why}")));
        if self.rays_per_shot == 0 {
            return bad("rays per shot 0", "must be at least 1");
        }
        if self.delta_areas == 0 || self.emitter_delta_areas == Some(0) {
            return bad("delta areas 0", "must be at least 1");
        }
        if !(self.eps.is_finite() && self.eps >= 0.0 && self.eps < 1.0) {
            return bad(&format!("eps {}", self.eps), "must be in [0, 1)");
        }
        let threshold = self.grouping.threshold.value();
        if !(threshold.is_finite() && threshold >= 0.0) {
            return bad(&format!("group threshold {threshold}"), "must be a non-negative number");
        }
        if !(self.grouping.dissolve_radii.is_finite() && self.grouping.dissolve_radii >= 0.0) {
            return bad(&format!("dissolve radii {}", self.grouping.dissolve_radii), "must be a non-negative number");
        }
        if self.grouping.traced_hits().is_some() && self.grouping.weighting != super::Weighting::Visible {
            return bad(
                &format!("the {} weighting under the traced-hits rule", self.grouping.weighting.name()),
                "that rule shares what a group receives by form factors it traces, not by a weighting: use the visible weighting, or weight under expected hits or a solid angle",
            );
        }
        if self.grouping.group_rays == 0 {
            return bad("group rays 0", "must be at least 1");
        }
        if self.grouping.group_sources == 0 {
            return bad("group sources 0", "must be at least 1");
        }
        if let Some(s) = self.max_seconds
            && !(s.is_finite() && s >= 0.0)
        {
            return bad(&format!("max seconds {s}"), "must be a non-negative number");
        }
        if self.passes == Some(0) {
            return bad("passes 0", "must be at least 1");
        }
        if let Some(t) = self.target_error
            && !(t.is_finite() && t > 0.0)
        {
            return bad(&format!("target error {t}"), "must be a positive fraction");
        }
        if self.target_error.is_some() && self.passes == Some(1) {
            return bad(
                "target error with one pass",
                "the error is estimated from the passes' spread: give more passes, or no limit",
            );
        }
        if let Some(g) = self.gather {
            if g.rays == 0 || g.direct_points == 0 || g.emitter_cells == 0 {
                return bad("gathering with no rays, points or cells", "each must be at least 1");
            }
            if !(g.below.is_finite() && g.below >= 0.0) {
                return bad(&format!("gathering below {}", g.below), "must be a non-negative fraction");
            }
            if !(g.share.is_finite() && g.share > 0.0 && g.share <= 1.0) {
                return bad(&format!("gathering's share {}", g.share), "must be a fraction in (0, 1]");
            }
            if self.mode == Mode::Directed || self.passes == Some(1) {
                return bad(
                    "gathered light in one pass",
                    "patches gather at each pass's end: give undirected passes (more than one, or no limit)",
                );
            }
        }
        if self.mode == Mode::Directed && (self.passes != Some(1) || self.target_error.is_some()) {
            return bad(
                "passes in directed mode",
                "passes average the noise of undirected rays; directed shots sample fixed delta areas, so use one pass",
            );
        }
        Ok(())
    }
}

/// The library's plain default, quick and one pass: [`Settings::preview`]. What the front ends
/// start from is [`Settings::default_for`].
impl Default for Settings {
    fn default() -> Self {
        Settings::preview()
    }
}

/// Settings that cannot be run, with the reason.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct SettingsError(pub String);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{MeshSettings, builtin};
    use crate::solver::Threshold;
    use crate::solver::grouping::{DIRECTED_SOLID_ANGLE, RECEIVED_SHARE, TRACED_HITS};

    /// Each mode groups by its own rule unless the paper's is asked for: the paper preset keeps
    /// its solid angle and single visibility ray in both modes, the others take the mode's
    /// default, and a threshold one mode cannot use becomes the other's default on the way.
    #[test]
    fn every_preset_groups_by_a_rule_its_mode_can_use() {
        for mode in [Mode::Undirected, Mode::Directed] {
            for preset in [Preset::ByPower, Preset::Preview, Preset::Paper, Preset::Reference] {
                let grouping = Settings::preset(preset, mode).grouping;
                assert!(grouping.threshold.applies_to(mode), "{preset:?} {mode:?}: {:?}", grouping.threshold);
                if preset == Preset::Paper {
                    assert_eq!(
                        (grouping.threshold, grouping.group_rays),
                        (Threshold::SolidAngle(DIRECTED_SOLID_ANGLE), 1)
                    );
                }
            }
        }
        assert_eq!(
            Settings::preview().with_mode(Mode::Directed).grouping.threshold,
            Threshold::ReceivedShare(RECEIVED_SHARE)
        );
        let directed = Settings::preview().with_mode(Mode::Directed);
        assert_eq!(directed.with_mode(Mode::Undirected).grouping.threshold, Threshold::TracedHits(TRACED_HITS));
    }

    /// Settings kept by the viewer before the enums took the result JSON's names read back.
    #[test]
    fn settings_kept_under_the_old_names_read_back() {
        let mut settings = Settings::by_power();
        settings.grouping.weighting = crate::solver::Weighting::Sum;
        settings.grouping.threshold = Threshold::ExpectedHits(10.0);
        let text = serde_json::to_string(&settings).unwrap();
        assert!(text.contains(r#""mode":"undirected""#) && text.contains(r#""expected_hits":10.0"#), "{text}");
        let old = text
            .replace(r#""undirected""#, r#""Undirected""#)
            .replace(r#""by_power""#, r#""ByPower""#)
            .replace(r#""sum""#, r#""Sum""#)
            .replace(r#""expected_hits""#, r#""ExpectedHits""#);
        assert_ne!(old, text);
        assert_eq!(serde_json::from_str::<Settings>(&old).unwrap(), settings);
    }

    /// `auto` overshoots the bright furnace and none of the dimmer built-in rooms, whose
    /// directed solves it made worse; `on` and `off` do as they say.
    #[test]
    fn auto_overshoots_bright_scenes_only() {
        let mesh = MeshSettings::default();
        let bright = builtin::furnace(0.99, &mesh).unwrap();
        assert!(Overshoot::Auto.applies_to(&bright));
        assert!(!Overshoot::Off.applies_to(&bright));
        for name in ["desk", "cornell", "furnace", "plant", "office"] {
            let scene = builtin::build(name, &mesh).unwrap().unwrap();
            let rho = scene.mean_reflectance().element_sum() / 3.0;
            assert!(rho > 0.2 && rho < OVERSHOOT_REFLECTANCE, "{name}: mean reflectance {rho}");
            assert!(!Overshoot::Auto.applies_to(&scene), "{name}");
            assert!(Overshoot::On.applies_to(&scene), "{name}");
        }
    }
}
