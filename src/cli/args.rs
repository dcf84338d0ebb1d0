//! The command line's arguments: each command's options, checked and turned into the
//! library's settings, and the scene they name, loaded and meshed.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use grouprad::analysis::discrete::GatherMethod;
use grouprad::analysis::records::CSV_HEADER;
use grouprad::analysis::reference::{self, DirectedMethod};
use grouprad::analysis::report;
use grouprad::prepare::{self, Preparation};
use grouprad::refine::kept::{KeptMeshes, Source};
use grouprad::refine::{self, RefineSettings};
use grouprad::scene::{self, MeshSettings, Scene};
use grouprad::solver::grouping::{GROUP_RAYS, GROUP_SOURCES, KEPT_HITS, RECEIVED_SHARE, TRACED_HITS};
use grouprad::solver::settings::{MIN_RAYS_BY_POWER, OVERSHOOT_REFLECTANCE};
use grouprad::solver::{DEFAULT_TARGET_ERROR, Gather, GroupingSettings, Mode, Overshoot, Preset, Settings, Weighting};

/// How `grouprad reference` computes a reference.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum ReferenceKind {
    Gathered,
    Directed,
}

#[derive(Args)]
pub(crate) struct ReferenceArgs {
    /// A built-in scene name, or an OBJ, glTF (.gltf, .glb) or MGF file.
    pub scene: String,
    #[command(flatten)]
    pub mesh: MeshArgs,
    /// How: `gathered`, the discrete system by gathering rays and an exact solve, with its
    /// own error bar; or `directed`, ungrouped directed shooting to a small unshot fraction.
    #[arg(long, value_enum, default_value_t = ReferenceKind::Gathered)]
    pub method: ReferenceKind,
    /// Gathered: rays per patch for the indirect light.
    #[arg(long, default_value_t = GatherMethod::default().rays_per_patch)]
    pub rays_per_patch: u32,
    /// Gathered: points per patch, rounded to a square, at which the direct light is sampled.
    #[arg(long, default_value_t = GatherMethod::default().direct_points)]
    pub direct_points: u32,
    /// Gathered: cells an emitter is cut into for the direct light, rounded to a square.
    #[arg(long, default_value_t = GatherMethod::default().emitter_cells)]
    pub emitter_cells: u32,
    /// Directed: delta areas per shooter.
    #[arg(long, default_value_t = DirectedMethod::default().delta_areas)]
    pub delta_areas: u32,
    /// Directed: delta areas per emitting shooter (its shot casts the direct light's shadows).
    #[arg(long, default_value_t = DirectedMethod::default().emitter_delta_areas)]
    pub emitter_delta_areas: u32,
    /// Directed: stop when the unshot power is below this fraction of the emitted power.
    #[arg(long, default_value_t = DirectedMethod::default().eps, allow_negative_numbers = true)]
    pub eps: f64,
    /// Directed: give up after this many seconds (the reference then says it is not converged).
    #[arg(long, allow_negative_numbers = true)]
    pub max_seconds: Option<f64>,
    #[arg(long, default_value_t = GatherMethod::default().seed)]
    pub seed: u64,
    /// Also solve by undirected shooting with this many rays per shot and report how far it
    /// lies from the reference: an estimate of the reference's own error.
    #[arg(long, value_name = "RAYS")]
    pub check: Option<u32>,
    /// The stop criterion of the check's solve.
    #[arg(long, default_value_t = 0.01)]
    pub check_eps: f64,
    /// The folder references are kept in (default: $GROUPRAD_CACHE, else
    /// $XDG_CACHE_HOME/grouprad, else ~/.cache/grouprad).
    #[arg(long, value_name = "DIR")]
    pub cache: Option<PathBuf>,
    /// Write the reference to this file instead of the cache.
    #[arg(long, value_name = "FILE", conflicts_with = "cache")]
    pub out: Option<PathBuf>,
    /// Compute it again even if a reference is kept already.
    #[arg(long)]
    pub force: bool,
    /// Worker threads (default: one per core).
    #[arg(long)]
    pub threads: Option<usize>,
}

impl ReferenceArgs {
    pub(crate) fn method(&self) -> Result<reference::Method> {
        let method = if self.method == ReferenceKind::Directed {
            let method = DirectedMethod {
                delta_areas: self.delta_areas,
                emitter_delta_areas: self.emitter_delta_areas,
                eps: self.eps,
                max_seconds: self.max_seconds,
                seed: self.seed,
            };
            method.settings().validate()?;
            reference::Method::Directed(method)
        } else {
            for (flag, value) in [
                ("--rays-per-patch", self.rays_per_patch),
                ("--direct-points", self.direct_points),
                ("--emitter-cells", self.emitter_cells),
            ] {
                anyhow::ensure!(value > 0, "{flag} 0: must be at least 1");
            }
            anyhow::ensure!(self.rays_per_patch >= 2, "--rays-per-patch 1: must be at least 2 (two halves)");
            reference::Method::Gathered(GatherMethod {
                rays_per_patch: self.rays_per_patch,
                direct_points: self.direct_points,
                emitter_cells: self.emitter_cells,
                seed: self.seed,
            })
        };
        anyhow::ensure!(self.check != Some(0), "--check 0: must be at least 1 ray per shot");
        anyhow::ensure!(
            self.check_eps.is_finite() && self.check_eps > 0.0 && self.check_eps < 1.0,
            "--check-eps {}: must be in (0, 1)",
            self.check_eps
        );
        Ok(method)
    }
}

#[derive(Args)]
pub(crate) struct ReportArgs {
    /// A built-in scene name, or an OBJ, glTF (.gltf, .glb) or MGF file.
    pub scene: String,
    #[command(flatten)]
    pub mesh: MeshArgs,
    /// The folder to write into.
    #[arg(long)]
    pub out: PathBuf,
    /// Undirected runs: rays per shot.
    #[arg(long, default_value_t = report::ReportSettings::default().rays_per_shot)]
    pub rays: u32,
    /// By-power runs: the rays of a shot of all the emitted power.
    #[arg(long, value_name = "R", default_value_t = report::ReportSettings::default().rays_by_power)]
    pub rays_by_power: u32,
    /// Directed runs: delta areas per shooter.
    #[arg(long, default_value_t = report::ReportSettings::default().delta_areas)]
    pub delta_areas: u32,
    /// Each run stops at this unshot fraction...
    #[arg(long, default_value_t = report::ReportSettings::default().eps)]
    pub eps: f64,
    /// ...or after this many seconds of solving.
    #[arg(long, default_value_t = report::ReportSettings::default().max_seconds)]
    pub max_seconds: f64,
    #[arg(long, default_value_t = report::ReportSettings::default().seed)]
    pub seed: u64,
    #[arg(long, value_parser = parse_size, help = {
        let (w, h) = report::ReportSettings::default().picture;
        format!("Size of each run's picture, WIDTHxHEIGHT [default: {w}x{h}]")
    })]
    pub size: Option<(u32, u32)>,
    /// The reference to measure against (default: the kept one, computed first if there is none).
    #[arg(long, value_name = "FILE")]
    pub reference: Option<PathBuf>,
    /// The folder the kept references are in (as for `grouprad reference`).
    #[arg(long, value_name = "DIR")]
    pub cache: Option<PathBuf>,
    /// Only these runs of the matrix, by the names its files take, separated by commas (for
    /// example `by-power-ungrouped,by-power-auto`; default: all of them).
    #[arg(long, value_name = "RUNS", value_delimiter = ',')]
    pub runs: Vec<String>,
    /// Worker threads (default: one per core).
    #[arg(long)]
    pub threads: Option<usize>,
}

#[derive(Args)]
pub(crate) struct SolveArgs {
    /// A built-in scene name, or an OBJ, glTF (.gltf, .glb) or MGF file.
    pub scene: String,
    #[command(flatten)]
    pub mesh: MeshArgs,
    /// Start from these settings; the options below override them.
    #[arg(long, value_enum, default_value_t = Preset::Default, help_heading = "Sampling")]
    pub preset: Preset,
    /// Shooting mode.
    #[arg(long, value_enum, help_heading = "Sampling")]
    pub mode: Option<Mode>,
    /// Undirected: rays shot per iteration, whatever its power (the paper's count).
    #[arg(long, conflicts_with = "rays_by_power", help_heading = "Sampling")]
    pub rays: Option<u32>,
    #[arg(long, value_name = "R", help_heading = "Sampling", help = format!(
        "Undirected: rays in proportion to the power a shot carries, so that every ray carries about the same \
         power: a shot of all the emitted power traces R rays, a weaker one its share of them (at least \
         {MIN_RAYS_BY_POWER})"
    ))]
    pub rays_by_power: Option<u32>,
    /// Directed: delta areas per shooter (rounded to a square).
    #[arg(long, help_heading = "Sampling")]
    pub delta_areas: Option<u32>,
    /// Directed: delta areas for a shooter that emits (rounded to a square): its shot carries
    /// the direct light, whose shadows are the sharpest in the scene.
    #[arg(long, help_heading = "Sampling")]
    pub emitter_delta_areas: Option<u32>,
    #[arg(long, value_enum, value_name = "on|off|auto", num_args = 0..=1, default_missing_value = "on",
        help_heading = "Sampling", help = format!(
        "Directed: every shooter also shoots what the ambient term says it will still receive (overshooting): \
         far fewer shots in bright rooms, whose light takes many bounces; worse where a solve ends in fewer \
         shots than the scene has patches. `auto` overshoots where the scene's mean reflectance is at least \
         {OVERSHOOT_REFLECTANCE}; a bare `--overshoot` is `on` [default: {}]", Overshoot::default().name()
    ))]
    pub overshoot: Option<Overshoot>,
    /// Seed of every random choice; the same seed gives the same result on any thread count.
    #[arg(long, help_heading = "Sampling")]
    pub seed: Option<u64>,
    /// Worker threads (default: one per core).
    #[arg(long, help_heading = "Sampling")]
    pub threads: Option<usize>,
    /// Stop when the unshot power is below this fraction of the emitted power; undirected,
    /// end the pass there, and with rays by power close it by sweeps until less than one ray's
    /// worth is left.
    #[arg(long, allow_negative_numbers = true, help_heading = "Stopping")]
    pub eps: Option<f64>,
    /// Undirected: solve this many independent passes, each to `--eps` with random numbers of
    /// its own, and keep their mean: the noise falls as 1/sqrt(passes), and the passes' spread
    /// estimates the error that is left. By default as many as the stop needs: `--max-seconds`
    /// or `--max-iterations` spent, `--target-error` met, or with none of them an estimated 2%
    /// (the `paper`, `preview`, `by-power` and `reference` presets, given no stop: one).
    #[arg(long, value_name = "N", conflicts_with = "anytime", help_heading = "Stopping")]
    pub passes: Option<u32>,
    /// Undirected: passes without end, until `--max-seconds`, `--max-iterations` or
    /// `--target-error` stops them (what any of those implies, whatever the preset).
    #[arg(long, help_heading = "Stopping")]
    pub anytime: bool,
    #[arg(long, value_name = "FRACTION", allow_negative_numbers = true, help_heading = "Stopping", help = format!(
        "Undirected: stop the passes once their estimated standard error is at most this fraction (without \
         `--passes`, as many as it takes) [default, given no other stop: {DEFAULT_TARGET_ERROR}]"
    ))]
    pub target_error: Option<f64>,
    #[arg(long, value_name = "RAYS", num_args = 0..=1, require_equals = true, conflicts_with = "no_gather",
        help_heading = "Sampling", help = format!(
        "Undirected passes: at each pass's end, every patch samples the emitters' cells at points of its own \
         for its direct light, in place of what the emitters' shots gave it; and every patch smaller than \
         the mean patch (the refined pieces), and every patch the shots' spread says they reach too seldom, gathers all its light \
         from the passes' mean with rays of its own (this many a sample, `--gather=RAYS`), rather than waiting for \
         shots to hit it; each round's samples go where their spread says the error is. On by default in the default preset wherever there are passes; the \
         other presets gather only when asked [default: {} rays]",
        Gather::default().rays
    ))]
    pub gather: Option<Option<u32>>,
    /// Undirected passes: every patch's light as the shots give it, direct light and small pieces
    /// too (no gathering).
    #[arg(long, help_heading = "Sampling")]
    pub no_gather: bool,
    #[arg(long, value_name = "N", help_heading = "Sampling", help = format!(
        "Gathering: cells an emitter is cut into for the gathered direct light [default: {}]",
        Gather::default().emitter_cells
    ))]
    pub gather_cells: Option<u32>,
    #[arg(long, value_name = "FRACTION", help_heading = "Sampling", help = format!(
        "Gathering: the most rays its samples may trace, as a fraction of the solve's [default: {}]",
        Gather::default().share
    ))]
    pub gather_share: Option<f64>,
    #[arg(long, value_name = "FRACTION", help_heading = "Sampling", help = format!(
        "Gathering: a patch smaller than this fraction of the mean patch gathers all its light from the start, \
         not its direct light only (0: none; the default takes every piece of a refined mesh) [default: {}]",
        Gather::default().below
    ))]
    pub gather_below: Option<f64>,
    /// Stop after this many iterations.
    #[arg(long, help_heading = "Stopping")]
    pub max_iterations: Option<u32>,
    /// Stop after this many seconds of solving.
    #[arg(long, allow_negative_numbers = true, help_heading = "Stopping")]
    pub max_seconds: Option<f64>,
    /// Groups of patches: none, objects (one per scene object), auto (found from the geometry),
    /// or a groups JSON file. `bbox:SOURCE` solves the groups of SOURCE as their bounding boxes
    /// instead (the baseline the paper rejects); plain `bbox` is `bbox:auto`. By default none
    /// for undirected shooting and auto for directed, whose shots cost the same whatever they
    /// carry, so that ungrouped its small patches hardly ever shoot.
    #[arg(long, value_name = "none|objects|auto|FILE.json|bbox[:SOURCE]", help_heading = "Grouping")]
    pub groups: Option<grouprad::setup::GroupSource>,
    #[arg(long, value_enum, help_heading = "Grouping", help = format!(
        "How a group shares what it receives: sum, paper or visible [default: {}; the traced-hits rule takes \
         only visible, whose shares it traces]", GroupingSettings::default().weighting.name()
    ))]
    pub weighting: Option<Weighting>,
    /// The paper's rule: members subtending more than this solid angle (steradians) from the
    /// source act alone, however strong the shot.
    #[arg(long, value_name = "SR", conflicts_with_all = ["expected_hits", "traced_hits", "received_share"],
        help_heading = "Grouping")]
    pub threshold: Option<f64>,
    /// Undirected: members expected to be hit by at least this many rays act alone (the paper's
    /// kind of rule, with the group's shares from a raster).
    #[arg(long, value_name = "K", conflicts_with = "traced_hits", help_heading = "Grouping")]
    pub expected_hits: Option<f64>,
    #[arg(long, value_name = "H", conflicts_with = "received_share", help_heading = "Grouping", help = format!(
        "Undirected (the default rule, {TRACED_HITS}): a group hit by at least this many of a shot's rays per \
         member acts whole, its shares traced from its members to the shooter; one hit less often receives \
         member by member, unless one patch's shot hits it {KEPT_HITS} times or more: then the shares traced \
         for that patch are kept for its later shots (the light's, every pass)"
    ))]
    pub traced_hits: Option<f64>,
    #[arg(long, value_name = "F", conflicts_with = "expected_hits", help_heading = "Grouping", help = format!(
        "Directed (the default rule, {RECEIVED_SHARE:e}): a part of a group, or a member, that the shot could \
         give more than this share of the power still to shoot is split, down to members acting alone; strong \
         shots cut groups finely, weak ones use them whole"
    ))]
    pub received_share: Option<f64>,
    #[arg(long, value_name = "Q", help_heading = "Grouping", help = format!(
        "Directed: visibility rays per delta area per active group (default {GROUP_RAYS}; the paper's preset \
         {}). Where some arrive and some do not, the group's members take their own shadow rays",
        Settings::paper().grouping.group_rays
    ))]
    pub group_rays: Option<u32>,
    #[arg(long, value_name = "N", help_heading = "Grouping",
        help = format!("Directed: source points a shooting group shoots from (default {GROUP_SOURCES})"))]
    pub group_sources: Option<u32>,
    /// Keep every group whole (unless its source is in it or near it): no adaptive grouping.
    #[arg(long, help_heading = "Grouping")]
    pub no_adaptive: bool,
    /// Measure the solve against a reference: a reference file, or with no value the one
    /// `grouprad reference` keeps for this scene. Prints the error over the scene and per
    /// object and adds an error column to the CSV.
    #[arg(long, value_name = "FILE", num_args = 0..=1, default_missing_value = CACHED, help_heading = "Measuring")]
    pub reference: Option<String>,
    /// The folder `--reference` without a file looks in (as for `grouprad reference`).
    #[arg(long, value_name = "DIR", help_heading = "Measuring")]
    pub cache: Option<PathBuf>,
    /// Print the neighbour roughness (aliasing) of these objects, separated by commas.
    #[arg(long, value_name = "OBJECTS", value_delimiter = ',', help_heading = "Measuring")]
    pub roughness: Vec<String>,
    #[arg(long, value_name = "FILE", help_heading = "Output", help = format!(
        "Write one row per iteration: {CSV_HEADER} (totals so far; measured against a reference, an error \
         column follows)"
    ))]
    pub csv: Option<PathBuf>,
    /// Write the result: settings, ledger, every patch and vertex with its radiosity.
    #[arg(long, value_name = "FILE", help_heading = "Output")]
    pub json: Option<PathBuf>,
    /// Write a picture of the solution from the scene's camera (CPU ray caster).
    #[arg(long, value_name = "FILE.png", help_heading = "Output")]
    pub image: Option<PathBuf>,
    /// Picture size, WIDTHxHEIGHT.
    #[arg(long, default_value = "800x600", value_parser = parse_size, help_heading = "Output")]
    pub size: (u32, u32),
    /// Exposure: display value per unit radiosity (default: automatic).
    #[arg(long, help_heading = "Output")]
    pub exposure: Option<f32>,
    /// Add Cohen's ambient term to the picture (display only).
    #[arg(long, help_heading = "Output")]
    pub ambient: bool,
    /// Write the solved mesh with its light baked into vertex colours, as it looks in the
    /// picture (the same exposure and ambient term): binary glTF (.glb, linear COLOR_0 and unlit
    /// materials) or PLY (.ply, 8-bit sRGB).
    #[arg(long, value_name = "FILE.glb|FILE.ply", help_heading = "Output")]
    pub export: Option<PathBuf>,
}

/// The value of `--reference` that asks for the cached reference.
pub(crate) const CACHED: &str = "cached";

/// `--refine-near-spread`: a positive fraction, or `off` (`None`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct NearSpread(Option<f64>);

pub(crate) fn parse_near_spread(text: &str) -> Result<NearSpread, String> {
    if text == "off" {
        return Ok(NearSpread(None));
    }
    match text.parse::<f64>() {
        Ok(spread) if spread.is_finite() && spread > 0.0 => Ok(NearSpread(Some(spread))),
        _ => Err(format!("'{text}': expected a positive fraction, or off")),
    }
}

pub(crate) fn parse_size(text: &str) -> Result<(u32, u32), String> {
    let (w, h) = text.split_once('x').ok_or_else(|| format!("'{text}': expected WIDTHxHEIGHT, like 800x600"))?;
    let parse = |v: &str| v.parse::<u32>().ok().filter(|&n| (1..=16384).contains(&n));
    match (parse(w), parse(h)) {
        (Some(w), Some(h)) => Ok((w, h)),
        _ => Err(format!("'{text}': width and height must be whole numbers from 1 to 16384")),
    }
}

impl SolveArgs {
    pub(crate) fn settings(&self) -> Result<Settings> {
        let mut s = Settings::preset(self.preset, self.mode.unwrap_or(Mode::Undirected));
        if let Some(rays) = self.rays {
            s.rays_per_shot = rays;
            s.ray_budget = grouprad::solver::RayBudget::PerShot;
        }
        if let Some(rays) = self.rays_by_power {
            s.rays_per_shot = rays;
            s.ray_budget = grouprad::solver::RayBudget::ByPower;
        }
        s.delta_areas = self.delta_areas.unwrap_or(s.delta_areas);
        s.emitter_delta_areas = self.emitter_delta_areas.or(s.emitter_delta_areas);
        s.overshoot = self.overshoot.unwrap_or(s.overshoot);
        s.eps = self.eps.unwrap_or(s.eps);
        s.max_iterations = self.max_iterations.or(s.max_iterations);
        let budget = self.max_seconds.is_some() || self.max_iterations.is_some();
        anyhow::ensure!(
            !self.anytime || budget || self.target_error.is_some(),
            "--anytime goes on until stopped: give --max-seconds, --max-iterations or --target-error"
        );
        // A time to spend or an error to meet is spent or met in passes, whatever the preset,
        // unless the passes are counted; a solve given no stop ends at a stated error.
        let undirected = s.mode == Mode::Undirected;
        s.target_error = self.target_error;
        s.passes = match self.passes {
            Some(n) => Some(n),
            None if self.anytime || self.target_error.is_some() || (undirected && budget) => None,
            None => s.passes,
        };
        if undirected && s.passes.is_none() && !budget && s.target_error.is_none() {
            s.target_error = Some(DEFAULT_TARGET_ERROR);
        }
        s.max_seconds = self.max_seconds.or(s.max_seconds);
        s.seed = self.seed.unwrap_or(s.seed);
        // Asked for, gathering is on (and refused where it cannot be); by default, wherever
        // there are passes to gather at the end of.
        let asked = self.gather.map(|rays| rays.unwrap_or(Gather::default().rays));
        s.gather = match asked {
            Some(rays) => Some(Gather { rays, ..s.gather.unwrap_or_default() }),
            None if self.no_gather || s.passes == Some(1) || !undirected => None,
            None => s.gather,
        };
        if let Some(g) = &mut s.gather {
            g.emitter_cells = self.gather_cells.unwrap_or(g.emitter_cells);
            g.share = self.gather_share.unwrap_or(g.share);
            g.below = self.gather_below.unwrap_or(g.below);
        } else {
            anyhow::ensure!(
                self.gather_cells.is_none() && self.gather_share.is_none() && self.gather_below.is_none(),
                "--gather-cells, --gather-share and --gather-below shape the gathering, which this solve does not do \
                 (one pass, directed shooting, --no-gather, or a preset that gathers only with --gather)"
            );
        }
        if let Some(w) = self.weighting {
            s.grouping.weighting = w;
        }
        if let Some(t) = self.threshold {
            s.grouping.threshold = grouprad::solver::Threshold::SolidAngle(t);
        }
        if let Some(k) = self.expected_hits {
            anyhow::ensure!(s.mode == Mode::Undirected, "--expected-hits is for undirected shooting; use --threshold");
            s.grouping.threshold = grouprad::solver::Threshold::ExpectedHits(k);
        } else if let Some(h) = self.traced_hits {
            anyhow::ensure!(s.mode == Mode::Undirected, "--traced-hits is for undirected shooting; use --threshold");
            s.grouping.threshold = grouprad::solver::Threshold::TracedHits(h);
        } else if let Some(f) = self.received_share {
            anyhow::ensure!(s.mode == Mode::Directed, "--received-share is for directed shooting; use --traced-hits");
            s.grouping.threshold = grouprad::solver::Threshold::ReceivedShare(f);
        }
        if let Some(q) = self.group_rays {
            s.grouping.group_rays = q;
        }
        if let Some(n) = self.group_sources {
            s.grouping.group_sources = n;
        }
        s.grouping.adaptive = !self.no_adaptive;
        s.validate()?;
        if let Some(e) = self.exposure {
            anyhow::ensure!(e.is_finite() && e > 0.0, "--exposure {e}: must be a positive number");
        }
        if let Some(path) = &self.export {
            anyhow::ensure!(
                scene::bake::BakeFormat::of(path).is_some(),
                "--export {}: the file must end in .glb or .ply",
                path.display()
            );
        }
        if self.threads == Some(0) {
            anyhow::bail!("--threads 0: must be at least 1");
        }
        Ok(s)
    }
}

/// How the scene's surfaces are cut into patches.
#[derive(Args, Clone)]
pub(crate) struct MeshArgs {
    /// Subdivide patches so that no edge is longer than this (scene units).
    #[arg(long, help_heading = "Mesh", value_name = "LENGTH", allow_negative_numbers = true)]
    pub max_edge: Option<f32>,
    /// Patches of one surface meeting at less than this angle share vertices (degrees).
    #[arg(long, help_heading = "Mesh", value_name = "DEGREES", default_value_t = MeshSettings::default().crease_angle_degrees)]
    pub crease_angle: f32,
    /// Keep the paper's fixed mesh, as built. Without it the mesh is refined to the light: cut
    /// along the edges of geometry standing on a patch, the pieces it covers dropped, and split
    /// where the direct light varies across a patch (see `--refine-tolerance`,
    /// `--refine-depth`, `--refine-near-spread`, `--refine-spread`).
    #[arg(long, help_heading = "Mesh")]
    pub fixed_mesh: bool,
    /// Refine the mesh again even where a kept refinement of it is sound, and keep the new one.
    /// Refined meshes are kept in $GROUPRAD_CACHE, else $XDG_CACHE_HOME/grouprad, else
    /// ~/.cache/grouprad (`--cache` names where references go, not meshes), named by a hash of
    /// the scene's mesh, these options and the build.
    #[arg(long, help_heading = "Mesh", conflicts_with = "fixed_mesh")]
    pub remesh: bool,
    #[arg(long, help_heading = "Mesh", value_name = "FRACTION", conflicts_with = "fixed_mesh", allow_negative_numbers = true, help = format!(
        "Split a patch where the direct light at its centre and the mean of its corners' differ by more than \
         this fraction of their mean [default: {}]", RefineSettings::default().tolerance
    ))]
    pub refine_tolerance: Option<f64>,
    #[arg(long, help_heading = "Mesh", value_name = "LEVELS", conflicts_with = "fixed_mesh",
        help = format!("Split a patch in four at most this many times [default: {}]", RefineSettings::default().max_depth))]
    pub refine_depth: Option<u8>,
    /// Also split a patch where the direct light across it spreads by more than this fraction
    /// of its mean, even as a smooth ramp (default: only where it curves).
    #[arg(
        long,
        help_heading = "Mesh",
        value_name = "FRACTION",
        conflicts_with = "fixed_mesh",
        allow_negative_numbers = true
    )]
    pub refine_spread: Option<f64>,
    #[arg(long, help_heading = "Mesh", value_name = "FRACTION|off", conflicts_with = "fixed_mesh", value_parser = parse_near_spread,
        help = format!(
        "Split a patch where the direct light across it spreads by more than this fraction of its mean and a \
         surface standing clear of it beside it looks at it from close by (the casing over a desk, through the \
         mouth of the gap under it): that surface sees the patch's near end, not its mean. `off` leaves such \
         ramps whole [default: {}]",
        RefineSettings::default().near_spread.map_or("off".to_string(), |s| s.to_string())
    ))]
    pub refine_near_spread: Option<NearSpread>,
}

impl MeshArgs {
    pub(crate) fn settings(&self) -> Result<MeshSettings> {
        if let Some(edge) = self.max_edge {
            anyhow::ensure!(edge.is_finite() && edge > 0.0, "--max-edge {edge}: must be a positive length");
        }
        anyhow::ensure!(
            self.crease_angle.is_finite() && (0.0..=180.0).contains(&self.crease_angle),
            "--crease-angle {}: must be between 0 and 180 degrees",
            self.crease_angle
        );
        Ok(MeshSettings { max_edge: self.max_edge, crease_angle_degrees: self.crease_angle })
    }

    /// How the mesh is refined after it is built, or `None` for the fixed mesh.
    pub(crate) fn refinement(&self) -> Result<Option<RefineSettings>> {
        if self.fixed_mesh {
            return Ok(None);
        }
        let defaults = RefineSettings::default();
        let tolerance = self.refine_tolerance.unwrap_or(defaults.tolerance);
        anyhow::ensure!(
            tolerance.is_finite() && tolerance > 0.0,
            "--refine-tolerance {tolerance}: must be a positive fraction"
        );
        if let Some(spread) = self.refine_spread {
            anyhow::ensure!(
                spread.is_finite() && spread > 0.0,
                "--refine-spread {spread}: must be a positive fraction"
            );
        }
        Ok(Some(RefineSettings {
            tolerance,
            max_depth: self.refine_depth.unwrap_or(defaults.max_depth),
            spread: self.refine_spread,
            near_spread: match self.refine_near_spread {
                Some(NearSpread(spread)) => spread,
                None => defaults.near_spread,
            },
            ..defaults
        }))
    }
}

/// Loads and meshes a scene, refined unless `--fixed-mesh`; says what refining did.
/// `spec` made ready as `mesh` says: loaded, and refined or read from its kept refinement,
/// with a progress bar on a terminal; what refining did, and the times.
pub(crate) fn mesh_scene(spec: &str, mesh: &MeshArgs) -> Result<(Scene, Option<refine::RefineReport>, Preparation)> {
    let bar = super::progress::Stages::new(spec);
    let prepared = mesh_scene_watched(spec, mesh, &|stage: &str, done: f64| bar.show(stage, done));
    bar.finish();
    prepared
}

/// As [`mesh_scene`], telling `progress` how far it has come.
pub(crate) fn mesh_scene_watched(
    spec: &str,
    mesh: &MeshArgs,
    progress: refine::Progress,
) -> Result<(Scene, Option<refine::RefineReport>, Preparation)> {
    let settings = mesh.settings()?;
    let refinement = mesh.refinement()?;
    let kept = KeptMeshes::new(None);
    let prepared = prepare::prepare(spec, &settings, refinement.as_ref(), &kept, mesh.remesh, progress)?;
    let report = prepared.refined.map(|(report, source)| {
        if let Source::Refined { note: Some(note), .. } = source {
            eprintln!("warning: {note}");
        }
        report
    });
    Ok((prepared.scene, report, prepared.preparation))
}

/// As [`mesh_scene`], its warnings printed.
pub(crate) fn load_scene(spec: &str, mesh: &MeshArgs) -> Result<(Scene, Preparation)> {
    let bar = super::progress::Stages::new(spec);
    let loaded = load_scene_watched(spec, mesh, &|stage: &str, done: f64| bar.show(stage, done));
    bar.finish();
    loaded
}

/// As [`load_scene`], telling `progress` how far it has come.
pub(crate) fn load_scene_watched(
    spec: &str,
    mesh: &MeshArgs,
    progress: refine::Progress,
) -> Result<(Scene, Preparation)> {
    let (scene, _, preparation) = mesh_scene_watched(spec, mesh, progress)?;
    for warning in &scene.warnings {
        eprintln!("warning: {warning}");
    }
    Ok((scene, preparation))
}

/// The options' own defaults, as a command given none of them parses them (the bare
/// `grouprad` opens the same mesh as `grouprad view desk`, and finds the same kept mesh and
/// reference).
impl Default for MeshArgs {
    fn default() -> Self {
        #[derive(clap::Parser)]
        struct Bare {
            #[command(flatten)]
            mesh: MeshArgs,
        }
        <Bare as clap::Parser>::try_parse_from(["grouprad"]).expect("every mesh option has a default").mesh
    }
}
