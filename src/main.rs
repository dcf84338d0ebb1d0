//! The `grouprad` command line: a thin layer that parses arguments, calls the library and
//! turns its errors into messages on stderr and a non-zero exit code.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};

use grouprad::analysis::discrete::GatherMethod;
use grouprad::analysis::reference::DirectedMethod;
use grouprad::analysis::{metrics, records, reference, render, report};
use grouprad::scene::{self, MeshSettings, Scene, builtin};
use grouprad::solver::boxes::BoundingBoxes;
use grouprad::solver::refine::{self, RefineSettings};
use grouprad::solver::{Group, Groups, Mode, Settings, Solution, Solver};

#[derive(Parser)]
#[command(
    name = "grouprad",
    version,
    about = "Progressive radiosity with grouping of small patches (after Kok 1993)",
    long_about = "Progressive radiosity with grouping of small patches (after A. J. F. Kok, \
                  Grouping of patches in progressive radiosity, 1993).\n\n\
                  SCENE is the name of a built-in scene (see `grouprad scenes`) or the path of \
                  an OBJ file with its MTL materials (Kd = reflectance, Ke = emission)."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Open the viewer on a scene: a live solve, groups by clicking, grouped against ungrouped
    /// side by side. `grouprad` alone opens it on `desk`.
    View {
        /// A built-in scene name or an OBJ file.
        #[arg(default_value = "desk")]
        scene: String,
        #[command(flatten)]
        mesh: MeshArgs,
        /// Groups to start with: none, objects, auto or a groups JSON file (default: what the
        /// viewer kept for this scene, or none).
        #[arg(long, value_name = "none|objects|auto|FILE.json")]
        groups: Option<String>,
        /// Measure the solve against this reference file (default: the one `grouprad
        /// reference` keeps for the scene, if there is one).
        #[arg(long, value_name = "FILE")]
        reference: Option<PathBuf>,
        /// The folder the kept references are in (as for `grouprad reference`).
        #[arg(long, value_name = "DIR")]
        cache: Option<PathBuf>,
    },
    /// List the built-in scenes.
    Scenes,
    /// Print a scene's patches, vertices, objects, emitters, area, bounds and warnings.
    Info {
        /// A built-in scene name or an OBJ file.
        scene: String,
        #[command(flatten)]
        mesh: MeshArgs,
    },
    /// Solve a scene by progressive radiosity and write what was asked for.
    Solve(Box<SolveArgs>),
    /// Compute a converged reference solution of a scene, to measure solves against, and keep
    /// it in the cache (once: a later call finds it there).
    Reference(ReferenceArgs),
    /// Speed against error: solve the scene under a matrix of settings, measure each against
    /// its reference after every iteration, and write runs.csv, plots, pictures and a summary.
    Report(ReportArgs),
    /// Write a groups file for a scene: one group per named object (default: every object).
    Groups {
        /// A built-in scene name or an OBJ file.
        scene: String,
        #[command(flatten)]
        mesh: MeshArgs,
        /// Objects to make groups of, separated by commas.
        #[arg(long, value_delimiter = ',')]
        objects: Vec<String>,
        /// The groups file to write (JSON).
        #[arg(long)]
        out: PathBuf,
    },
    /// Write a scene as OBJ with an MTL file beside it (same name, .mtl).
    Export {
        /// A built-in scene name or an OBJ file.
        scene: String,
        /// The OBJ file to write.
        out: PathBuf,
        #[command(flatten)]
        mesh: MeshArgs,
    },
}

#[derive(Args)]
struct ReferenceArgs {
    /// A built-in scene name or an OBJ file.
    scene: String,
    #[command(flatten)]
    mesh: MeshArgs,
    /// How: `gathered`, the discrete system by gathering rays and an exact solve, with its
    /// own error bar; or `directed`, ungrouped directed shooting to a small unshot fraction.
    #[arg(long, default_value = "gathered", value_parser = ["gathered", "directed"])]
    method: String,
    /// Gathered: rays per patch for the indirect light.
    #[arg(long, default_value_t = GatherMethod::default().rays_per_patch)]
    rays_per_patch: u32,
    /// Gathered: points per patch, rounded to a square, at which the direct light is sampled.
    #[arg(long, default_value_t = GatherMethod::default().direct_points)]
    direct_points: u32,
    /// Gathered: cells an emitter is cut into for the direct light, rounded to a square.
    #[arg(long, default_value_t = GatherMethod::default().emitter_cells)]
    emitter_cells: u32,
    /// Directed: delta areas per shooter.
    #[arg(long, default_value_t = DirectedMethod::default().delta_areas)]
    delta_areas: u32,
    /// Directed: delta areas per emitting shooter (its shot casts the direct light's shadows).
    #[arg(long, default_value_t = DirectedMethod::default().emitter_delta_areas)]
    emitter_delta_areas: u32,
    /// Directed: stop when the unshot power is below this fraction of the emitted power.
    #[arg(long, default_value_t = DirectedMethod::default().eps, allow_negative_numbers = true)]
    eps: f64,
    /// Directed: give up after this many seconds (the reference then says it is not converged).
    #[arg(long, allow_negative_numbers = true)]
    max_seconds: Option<f64>,
    #[arg(long, default_value_t = GatherMethod::default().seed)]
    seed: u64,
    /// Also solve by undirected shooting with this many rays per shot and report how far it
    /// lies from the reference: an estimate of the reference's own error.
    #[arg(long, value_name = "RAYS")]
    check: Option<u32>,
    /// The stop criterion of the check's solve.
    #[arg(long, default_value_t = 0.01)]
    check_eps: f64,
    /// The folder references are kept in (default: $GROUPRAD_CACHE, else
    /// $XDG_CACHE_HOME/grouprad, else ~/.cache/grouprad).
    #[arg(long, value_name = "DIR")]
    cache: Option<PathBuf>,
    /// Write the reference to this file instead of the cache.
    #[arg(long, value_name = "FILE", conflicts_with = "cache")]
    out: Option<PathBuf>,
    /// Compute it again even if a reference is kept already.
    #[arg(long)]
    force: bool,
    /// Worker threads (default: one per core).
    #[arg(long)]
    threads: Option<usize>,
}

impl ReferenceArgs {
    fn method(&self) -> Result<reference::Method> {
        let method = if self.method == "directed" {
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
struct ReportArgs {
    /// A built-in scene name or an OBJ file.
    scene: String,
    #[command(flatten)]
    mesh: MeshArgs,
    /// The folder to write into.
    #[arg(long)]
    out: PathBuf,
    /// Undirected runs: rays per shot.
    #[arg(long, default_value_t = report::ReportSettings::default().rays_per_shot)]
    rays: u32,
    /// By-power runs: the rays of a shot of all the emitted power.
    #[arg(long, value_name = "R", default_value_t = report::ReportSettings::default().rays_by_power)]
    rays_by_power: u32,
    /// Directed runs: delta areas per shooter.
    #[arg(long, default_value_t = report::ReportSettings::default().delta_areas)]
    delta_areas: u32,
    /// Each run stops at this unshot fraction...
    #[arg(long, default_value_t = report::ReportSettings::default().eps)]
    eps: f64,
    /// ...or after this many seconds of solving.
    #[arg(long, default_value_t = report::ReportSettings::default().max_seconds)]
    max_seconds: f64,
    #[arg(long, default_value_t = report::ReportSettings::default().seed)]
    seed: u64,
    /// Size of each run's picture, WIDTHxHEIGHT.
    #[arg(long, default_value = "320x240", value_parser = parse_size)]
    size: (u32, u32),
    /// The reference to measure against (default: the kept one, computed first if there is none).
    #[arg(long, value_name = "FILE")]
    reference: Option<PathBuf>,
    /// The folder the kept references are in (as for `grouprad reference`).
    #[arg(long, value_name = "DIR")]
    cache: Option<PathBuf>,
    /// Only these runs of the matrix, by the names its files take, separated by commas (for
    /// example `by-power-ungrouped,by-power-auto`; default: all of them).
    #[arg(long, value_name = "RUNS", value_delimiter = ',')]
    runs: Vec<String>,
    /// Worker threads (default: one per core).
    #[arg(long)]
    threads: Option<usize>,
}

#[derive(Args)]
struct SolveArgs {
    /// A built-in scene name or an OBJ file.
    scene: String,
    #[command(flatten)]
    mesh: MeshArgs,
    /// Start from these settings; the options below override them.
    #[arg(long, value_parser = ["by-power", "preview", "paper", "reference"], default_value = "by-power")]
    preset: String,
    /// Shooting mode.
    #[arg(long, value_parser = ["undirected", "directed"])]
    mode: Option<String>,
    /// Undirected: rays shot per iteration, whatever its power (the paper's count).
    #[arg(long, conflicts_with = "rays_by_power")]
    rays: Option<u32>,
    /// Undirected: rays in proportion to the power a shot carries, so that every ray carries
    /// about the same power: a shot of all the emitted power traces R rays, a weaker one its
    /// share of them (at least 16).
    #[arg(long, value_name = "R")]
    rays_by_power: Option<u32>,
    /// Directed: delta areas per shooter (rounded to a square).
    #[arg(long)]
    delta_areas: Option<u32>,
    /// Directed: every shooter also shoots what the ambient term says it will still receive
    /// (overshooting): far fewer shots in bright rooms, whose light takes many bounces; worse
    /// where a solve ends in fewer shots than the scene has patches. `auto` overshoots where
    /// the scene's mean reflectance is at least 0.8; a bare `--overshoot` is `on` [default: auto]
    #[arg(long, value_name = "on|off|auto", num_args = 0..=1, default_missing_value = "on")]
    overshoot: Option<grouprad::solver::Overshoot>,
    /// Stop when the unshot power is below this fraction of the emitted power.
    #[arg(long, allow_negative_numbers = true)]
    eps: Option<f64>,
    /// Undirected: solve this many independent passes, each to `--eps` with random numbers of
    /// its own, and keep their mean: the noise falls as 1/sqrt(passes), and the passes' spread
    /// estimates the error that is left [default: 1].
    #[arg(long, value_name = "N", conflicts_with = "anytime")]
    passes: Option<u32>,
    /// Undirected: passes without end, until `--max-seconds`, `--max-iterations` or
    /// `--target-error` stops them.
    #[arg(long)]
    anytime: bool,
    /// Undirected: stop the passes once their estimated standard error is at most this
    /// fraction (without `--passes`, as many as it takes).
    #[arg(long, value_name = "FRACTION", allow_negative_numbers = true)]
    target_error: Option<f64>,
    /// Stop after this many iterations.
    #[arg(long)]
    max_iterations: Option<u32>,
    /// Stop after this many seconds of solving.
    #[arg(long, allow_negative_numbers = true)]
    max_seconds: Option<f64>,
    /// Seed of every random choice; the same seed gives the same result on any thread count.
    #[arg(long)]
    seed: Option<u64>,
    /// Print the neighbour roughness (aliasing) of these objects, separated by commas.
    #[arg(long, value_name = "OBJECTS", value_delimiter = ',')]
    roughness: Vec<String>,
    /// Worker threads (default: one per core).
    #[arg(long)]
    threads: Option<usize>,
    /// Groups of patches: none, objects (one per scene object), auto (found from the geometry),
    /// or a groups JSON file. `bbox:SOURCE` solves the groups of SOURCE as their bounding boxes
    /// instead (the baseline the paper rejects); plain `bbox` is `bbox:auto`.
    #[arg(long, value_name = "none|objects|auto|FILE.json|bbox[:SOURCE]", default_value = "none")]
    groups: String,
    /// How a group shares what it receives: sum, paper or visible.
    #[arg(long, value_parser = ["sum", "paper", "visible"])]
    weighting: Option<String>,
    /// Members subtending more than this solid angle (steradians) from the source act alone.
    #[arg(long, value_name = "SR", conflicts_with_all = ["expected_hits", "traced_hits"])]
    threshold: Option<f64>,
    /// Undirected: members expected to be hit by at least this many rays act alone (the paper's
    /// kind of rule, with the group's shares from a raster).
    #[arg(long, value_name = "K", conflicts_with = "traced_hits")]
    expected_hits: Option<f64>,
    /// Undirected (the default rule, 0.5): a group hit by at least this many of a shot's rays
    /// per member acts whole, its shares traced from its members to the shooter; one hit less
    /// often receives member by member.
    #[arg(long, value_name = "H")]
    traced_hits: Option<f64>,
    /// Directed: visibility rays per delta area per active group (default 16; the paper's
    /// preset 1). Where some arrive and some do not, the group's members take their own
    /// shadow rays.
    #[arg(long, value_name = "Q")]
    group_rays: Option<u32>,
    /// Directed: source points a shooting group shoots from (default 12).
    #[arg(long, value_name = "N")]
    group_sources: Option<u32>,
    /// Keep every group whole (unless its source is in it or near it): no adaptive grouping.
    #[arg(long)]
    no_adaptive: bool,
    /// Measure the solve against a reference: a reference file, or with no value the one
    /// `grouprad reference` keeps for this scene. Prints the error over the scene and per
    /// object and adds an error column to the CSV.
    #[arg(long, value_name = "FILE", num_args = 0..=1, default_missing_value = CACHED)]
    reference: Option<String>,
    /// The folder `--reference` without a file looks in (as for `grouprad reference`).
    #[arg(long, value_name = "DIR")]
    cache: Option<PathBuf>,
    /// Write one row per iteration: iteration,wall_seconds,rays,unshot_fraction,shooter.
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
    /// Write the result: settings, ledger, every patch and vertex with its radiosity.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Write a picture of the solution from the scene's camera (CPU ray caster).
    #[arg(long, value_name = "FILE.png")]
    image: Option<PathBuf>,
    /// Picture size, WIDTHxHEIGHT.
    #[arg(long, default_value = "800x600", value_parser = parse_size)]
    size: (u32, u32),
    /// Exposure: display value per unit radiosity (default: automatic).
    #[arg(long)]
    exposure: Option<f32>,
    /// Add Cohen's ambient term to the picture (display only).
    #[arg(long)]
    ambient: bool,
}

/// The value of `--reference` that asks for the cached reference.
const CACHED: &str = "cached";

/// The reference a `--reference` value names: a file, or the cached one of `scene`.
fn reference_for(spec: &str, scene: &Scene, cache: Option<&std::path::Path>) -> Result<reference::Reference> {
    if spec != CACHED {
        return Ok(reference::Reference::load(std::path::Path::new(spec), scene, None)?);
    }
    let method = reference::Method::default();
    let path = reference::Reference::cache_path(cache, scene, &method);
    anyhow::ensure!(
        path.exists(),
        "no reference of this mesh of '{}' is kept in {}: run `grouprad reference` on it first",
        scene.name,
        path.parent().unwrap_or(std::path::Path::new(".")).display()
    );
    Ok(reference::Reference::load(&path, scene, Some(&method))?)
}

/// `--refine-near-spread`: a positive fraction, or `off` (`None`).
#[derive(Clone, Copy, Debug)]
struct NearSpread(Option<f64>);

fn parse_near_spread(text: &str) -> Result<NearSpread, String> {
    if text == "off" {
        return Ok(NearSpread(None));
    }
    match text.parse::<f64>() {
        Ok(spread) if spread.is_finite() && spread > 0.0 => Ok(NearSpread(Some(spread))),
        _ => Err(format!("'{text}': expected a positive fraction, or off")),
    }
}

fn parse_size(text: &str) -> Result<(u32, u32), String> {
    let (w, h) = text.split_once('x').ok_or_else(|| format!("'{text}': expected WIDTHxHEIGHT, like 800x600"))?;
    let parse = |v: &str| v.parse::<u32>().ok().filter(|&n| (1..=16384).contains(&n));
    match (parse(w), parse(h)) {
        (Some(w), Some(h)) => Ok((w, h)),
        _ => Err(format!("'{text}': width and height must be whole numbers from 1 to 16384")),
    }
}

impl SolveArgs {
    fn settings(&self) -> Result<Settings> {
        let mode = match &self.mode {
            Some(mode) => mode.parse::<Mode>().map_err(anyhow::Error::msg)?,
            None => Mode::Undirected,
        };
        let mut s = Settings::preset(&self.preset, mode).expect("clap checked the preset");
        if let Some(rays) = self.rays {
            s.rays_per_shot = rays;
            s.ray_budget = grouprad::solver::RayBudget::PerShot;
        }
        if let Some(rays) = self.rays_by_power {
            s.rays_per_shot = rays;
            s.ray_budget = grouprad::solver::RayBudget::ByPower;
        }
        s.delta_areas = self.delta_areas.unwrap_or(s.delta_areas);
        s.overshoot = self.overshoot.unwrap_or(s.overshoot);
        s.eps = self.eps.unwrap_or(s.eps);
        s.max_iterations = self.max_iterations.or(s.max_iterations);
        s.target_error = self.target_error;
        s.passes = match (self.passes, self.anytime || self.target_error.is_some()) {
            (Some(n), _) => Some(n),
            (None, true) => None,
            (None, false) => s.passes,
        };
        anyhow::ensure!(
            !self.anytime || self.max_seconds.is_some() || self.max_iterations.is_some() || self.target_error.is_some(),
            "--anytime goes on until stopped: give --max-seconds, --max-iterations or --target-error"
        );
        s.max_seconds = self.max_seconds.or(s.max_seconds);
        s.seed = self.seed.unwrap_or(s.seed);
        if let Some(w) = &self.weighting {
            s.grouping.weighting = w.parse().map_err(anyhow::Error::msg)?;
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
        } else if self.threshold.is_none() && s.mode == Mode::Directed {
            s.grouping.threshold =
                grouprad::solver::Threshold::SolidAngle(grouprad::solver::grouping::DIRECTED_SOLID_ANGLE);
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
        if self.threads == Some(0) {
            anyhow::bail!("--threads 0: must be at least 1");
        }
        Ok(s)
    }
}

/// How the scene's surfaces are cut into patches.
#[derive(Args, Default)]
struct MeshArgs {
    /// Subdivide patches so that no edge is longer than this (scene units).
    #[arg(long, value_name = "LENGTH", allow_negative_numbers = true)]
    max_edge: Option<f32>,
    /// Patches of one surface meeting at less than this angle share vertices (degrees).
    #[arg(long, value_name = "DEGREES", default_value_t = MeshSettings::default().crease_angle_degrees)]
    crease_angle: f32,
    /// Keep the paper's fixed mesh, as built. Without it the mesh is refined to the light: cut
    /// along the edges of geometry standing on a patch, the pieces it covers dropped, and split
    /// where the direct light varies across a patch (see `--refine-tolerance`,
    /// `--refine-depth`, `--refine-near-spread`, `--refine-spread`).
    #[arg(long)]
    fixed_mesh: bool,
    /// Split a patch where the direct light at its centre and the mean of its corners' differ
    /// by more than this fraction of their mean [default: 0.25].
    #[arg(long, value_name = "FRACTION", conflicts_with = "fixed_mesh", allow_negative_numbers = true)]
    refine_tolerance: Option<f64>,
    /// Split a patch in four at most this many times [default: 4].
    #[arg(long, value_name = "LEVELS", conflicts_with = "fixed_mesh")]
    refine_depth: Option<u8>,
    /// Also split a patch where the direct light across it spreads by more than this fraction
    /// of its mean, even as a smooth ramp (default: only where it curves).
    #[arg(long, value_name = "FRACTION", conflicts_with = "fixed_mesh", allow_negative_numbers = true)]
    refine_spread: Option<f64>,
    /// Split a patch where the direct light across it spreads by more than this fraction of
    /// its mean and a surface standing clear of it beside it looks at it from close by (the
    /// casing over a desk, through the mouth of the gap under it): that surface sees the
    /// patch's near end, not its mean. `off` leaves such ramps whole [default: 0.5].
    #[arg(long, value_name = "FRACTION|off", conflicts_with = "fixed_mesh", value_parser = parse_near_spread)]
    refine_near_spread: Option<NearSpread>,
}

impl MeshArgs {
    fn settings(&self) -> Result<MeshSettings> {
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
    fn refinement(&self) -> Result<Option<RefineSettings>> {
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
fn mesh_scene(spec: &str, mesh: &MeshArgs) -> Result<(Scene, Option<refine::RefineReport>)> {
    let settings = mesh.settings()?;
    let scene = scene::load(spec, &settings)?;
    match mesh.refinement()? {
        None => Ok((scene, None)),
        Some(refinement) => {
            let bvh = grouprad::trace::SceneBvh::build(&scene);
            let (refined, report) = refine::refine(&scene, &bvh, &refinement, &settings)?;
            Ok((refined, Some(report)))
        }
    }
}

fn load_scene(spec: &str, mesh: &MeshArgs) -> Result<Scene> {
    let (scene, _) = mesh_scene(spec, mesh)?;
    for warning in &scene.warnings {
        eprintln!("warning: {warning}");
    }
    Ok(scene)
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        None => view("desk", &MeshArgs::default(), None, None, None)?,
        Some(Command::View { scene, mesh, groups, reference, cache }) => {
            view(&scene, &mesh, groups.as_deref(), reference.as_deref(), cache.as_deref())?
        }
        Some(Command::Scenes) => {
            for name in builtin::NAMES {
                println!("{name:<10} {}", builtin::describe(name));
            }
        }
        Some(Command::Info { scene, mesh }) => {
            let (scene, refined) = mesh_scene(&scene, &mesh)?;
            print!("{}", grouprad::scene::summary(&scene));
            if let Some(report) = refined {
                println!("mesh        {report}");
            }
        }
        Some(Command::Solve(args)) => solve(&args)?,
        Some(Command::Reference(args)) => make_reference(&args)?,
        Some(Command::Report(args)) => make_report(&args)?,
        Some(Command::Groups { scene, mesh, objects, out }) => {
            let scene = load_scene(&scene, &mesh)?;
            let groups = if objects.is_empty() {
                Groups::by_object(&scene)
            } else {
                let mut list = Vec::new();
                for name in &objects {
                    let id = scene
                        .object_by_name(name)
                        .ok_or_else(|| anyhow::anyhow!("no object '{name}' in {}", scene.name))?;
                    list.push(Group { name: name.clone(), patches: scene.object(id).patch_ids().collect() });
                }
                Groups::new(&scene, list)?
            };
            groups.save(&out, &scene).with_context(|| format!("{}: cannot write", out.display()))?;
            println!("wrote {} ({} groups)", out.display(), groups.len());
        }
        Some(Command::Export { scene, out, mesh }) => {
            let scene = load_scene(&scene, &mesh)?;
            scene::obj::write(&scene, &out).with_context(|| format!("{}: cannot write", out.display()))?;
            println!(
                "wrote {} and {} ({} patches, {} objects)",
                out.display(),
                out.with_extension("mtl").display(),
                scene.patches.len(),
                scene.objects.len()
            );
        }
    }
    Ok(())
}

/// A one-line progress display on stderr, redrawn at most ten times a second, only when
/// stderr is a terminal.
struct Progress {
    enabled: bool,
    last: std::time::Instant,
    eps: f64,
    /// Printed before the bar.
    label: String,
}

impl Progress {
    fn new(eps: f64) -> Progress {
        use std::io::IsTerminal;
        Progress {
            enabled: std::io::stderr().is_terminal(),
            last: std::time::Instant::now(),
            eps,
            label: String::new(),
        }
    }

    fn update(&mut self, iteration: u32, unshot: f64) {
        if !self.enabled || self.last.elapsed().as_millis() < 100 {
            return;
        }
        self.last = std::time::Instant::now();
        // Progress in orders of magnitude of unshot power, from 1 down to eps.
        let done = if self.eps > 0.0 && unshot > 0.0 { (unshot.ln() / self.eps.ln()).clamp(0.0, 1.0) } else { 0.0 };
        let width = 30;
        let filled = (done * width as f64) as usize;
        eprint!(
            "\r{}[{}{}] iteration {iteration:>7}  unshot {:>8.4}%  (stop at {}%)",
            self.label,
            "=".repeat(filled),
            " ".repeat(width - filled),
            unshot * 100.0,
            self.eps * 100.0
        );
    }

    fn finish(&self) {
        if self.enabled {
            eprintln!();
        }
    }
}

/// The groups a `--groups` value names: none, objects, auto or a file.
fn groups_from(source: &str, scene: &Scene) -> Result<Groups> {
    Ok(match source {
        "none" => Groups::none(scene),
        "objects" => Groups::by_object(scene),
        "auto" => Groups::automatic(scene, &grouprad::solver::groups::AutoGrouping::default()),
        path => Groups::load(std::path::Path::new(path), scene)?,
    })
}

#[cfg(feature = "viewer")]
fn view(
    scene: &str,
    mesh: &MeshArgs,
    groups: Option<&str>,
    reference: Option<&std::path::Path>,
    cache: Option<&std::path::Path>,
) -> Result<()> {
    let scene = std::sync::Arc::new(load_scene(scene, mesh)?);
    let groups = groups.map(|g| groups_from(g, &scene)).transpose()?;
    let reference = match reference {
        Some(path) => Some((reference::Reference::load(path, &scene, None)?, path.display().to_string())),
        // The kept reference, when there is a usable one; without, the viewer just has no error curve.
        None => {
            let path = reference::Reference::cache_path(cache, &scene, &reference::Method::default());
            match path.exists().then(|| reference::Reference::load(&path, &scene, None)) {
                Some(Ok(kept)) => Some((kept, path.display().to_string())),
                Some(Err(e)) => {
                    eprintln!("warning: no error curve: {e}");
                    None
                }
                None => None,
            }
        }
    };
    grouprad::viewer::run(scene, groups, reference).map_err(|e| anyhow::anyhow!("the viewer failed: {e}"))
}

#[cfg(not(feature = "viewer"))]
fn view(
    _scene: &str,
    _mesh: &MeshArgs,
    _groups: Option<&str>,
    _reference: Option<&std::path::Path>,
    _cache: Option<&std::path::Path>,
) -> Result<()> {
    <Cli as clap::CommandFactory>::command().print_help()?;
    println!();
    eprintln!("note: this grouprad was built without the viewer (feature `viewer`); the commands above work");
    Ok(())
}

/// Sizes the worker pool: `threads` workers, or one per core.
fn use_threads(threads: Option<usize>) -> Result<()> {
    if let Some(threads) = threads {
        anyhow::ensure!(threads > 0, "--threads 0: must be at least 1");
        rayon::ThreadPoolBuilder::new().num_threads(threads).build_global()?;
    }
    Ok(())
}

fn make_reference(args: &ReferenceArgs) -> Result<()> {
    let method = args.method()?;
    use_threads(args.threads)?;
    let scene = std::sync::Arc::new(load_scene(&args.scene, &args.mesh)?);
    let path = match &args.out {
        Some(path) => path.clone(),
        None => reference::Reference::cache_path(args.cache.as_deref(), &scene, &method),
    };
    if !args.force && path.exists() {
        match reference::Reference::load(&path, &scene, Some(&method)) {
            Ok(kept) => {
                println!("kept         {} ({})", path.display(), kept.describe_state());
                return Ok(());
            }
            Err(e) => eprintln!("warning: computing again: {e}"),
        }
    }
    let bvh = std::sync::Arc::new(grouprad::trace::SceneBvh::build(&scene));
    println!("scene        {} ({} patches, {} vertices)", scene.name, scene.patches.len(), scene.vertices.len());
    let mut made = compute_reference(&scene, &bvh, &method)?;
    println!("method       {}", made.describe_method());
    match made.relative_error_bar {
        Some(bar) => println!(
            "solved       exactly ({} sweeps) in {:.1} s; standard error {:.3}% RMS",
            made.iterations,
            made.seconds,
            bar * 100.0
        ),
        None => println!(
            "solved       {} iterations in {:.1} s, unshot {:.4}%{}",
            made.iterations,
            made.seconds,
            made.unshot_fraction * 100.0,
            if made.converged { "" } else { " (stopped by the time cap, not converged)" }
        ),
    }
    if !made.converged {
        eprintln!("warning: the reference did not reach its eps in {} s", made.seconds.round());
    }
    if let Some(rays) = args.check {
        let check = reference::check(scene.clone(), bvh, &made, rays, args.check_eps)?;
        println!(
            "check        undirected {rays} rays per shot to eps {}: {} iterations, {:.3}% RMS from the reference",
            check.eps,
            check.iterations,
            check.relative_rms * 100.0
        );
        made.check = Some(check);
    }
    made.save(&path)?;
    println!("wrote        {}", path.display());
    Ok(())
}

/// Computes a reference by `method`, with a progress line for a directed one.
fn compute_reference(
    scene: &std::sync::Arc<Scene>,
    bvh: &std::sync::Arc<grouprad::trace::SceneBvh>,
    method: &reference::Method,
) -> Result<reference::Reference> {
    let eps = match method {
        reference::Method::Directed(m) => m.eps,
        reference::Method::Gathered(_) => 0.0,
    };
    let mut progress = Progress::new(eps);
    let made = reference::Reference::compute(scene.clone(), bvh.clone(), method, |i, u| progress.update(i, u))?;
    progress.finish();
    Ok(made)
}

fn make_report(args: &ReportArgs) -> Result<()> {
    let settings = report::ReportSettings {
        rays_per_shot: args.rays,
        rays_by_power: args.rays_by_power,
        delta_areas: args.delta_areas,
        eps: args.eps,
        max_seconds: args.max_seconds,
        seed: args.seed,
        picture: args.size,
    };
    anyhow::ensure!(
        settings.max_seconds.is_finite() && settings.max_seconds > 0.0,
        "--max-seconds {}: must be a positive number",
        settings.max_seconds
    );
    anyhow::ensure!(settings.rays_by_power > 0, "--rays-by-power 0: must be at least 1");
    Settings { rays_per_shot: args.rays, delta_areas: args.delta_areas, eps: args.eps, ..Settings::preview() }
        .validate()?;
    let runs = report::runs_named(&args.runs).map_err(|e| anyhow::anyhow!("--runs: {e}"))?;
    use_threads(args.threads)?;
    let scene = std::sync::Arc::new(load_scene(&args.scene, &args.mesh)?);
    let bvh = std::sync::Arc::new(grouprad::trace::SceneBvh::build(&scene));
    let reference = match &args.reference {
        Some(path) => reference::Reference::load(path, &scene, None)?,
        None => {
            let method = reference::Method::default();
            let path = reference::Reference::cache_path(args.cache.as_deref(), &scene, &method);
            match reference::Reference::load(&path, &scene, Some(&method)) {
                Ok(kept) => kept,
                Err(e) => {
                    if path.exists() {
                        eprintln!("warning: computing the reference again: {e}");
                    }
                    eprintln!(
                        "computing the reference of {} first (kept in {} for next time)",
                        scene.name,
                        path.display()
                    );
                    let made = compute_reference(&scene, &bvh, &method)?;
                    made.save(&path)?;
                    made
                }
            }
        }
    };
    // A second of the first run, thrown away: the first solve in a process pays for the
    // thread pool and the page faults, which would count against whichever run came first.
    let warm_up = report::ReportSettings { max_seconds: 1.0, ..settings.clone() };
    let truth = report::reference_picture(&scene, &bvh, &reference, &settings);
    report::solve(&scene, &bvh, &reference, &truth, runs[0], &warm_up, |_, _| {})?;
    let mut results = Vec::new();
    for (i, run) in runs.iter().enumerate() {
        let mut progress = Progress::new(settings.eps);
        progress.label = format!("run {}/{} {:<28}", i + 1, runs.len(), run.name());
        let result = report::solve(&scene, &bvh, &reference, &truth, *run, &settings, |i, u| progress.update(i, u))?;
        progress.finish();
        let last = result.rows.last().copied();
        println!(
            "{:<30} {:>6} iterations {:>7.2} s  error {:.2}%  ({})",
            run.name(),
            last.map_or(0, |r| r.iteration),
            last.map_or(0.0, |r| r.seconds),
            result.comparison.scene.relative_rms * 100.0,
            result.stopped_by.name()
        );
        results.push(result);
    }
    let command: Vec<String> = std::env::args().collect();
    let command = format!("grouprad {}", command[1..].join(" "));
    report::write(&args.out, &scene, &reference, &truth, &settings, &results, &command)
        .with_context(|| format!("{}: cannot write the report", args.out.display()))?;
    println!("wrote        {} (runs.csv, summary.md, plots, pictures)", args.out.display());
    Ok(())
}

fn solve(args: &SolveArgs) -> Result<()> {
    let settings = args.settings()?;
    use_threads(args.threads)?;
    let scene = std::sync::Arc::new(load_scene(&args.scene, &args.mesh)?);
    let (source, bounding_boxes) = match args.groups.strip_prefix("bbox") {
        Some("") => ("auto", true),
        Some(rest) if rest.starts_with(':') => (&rest[1..], true),
        _ => (args.groups.as_str(), false),
    };
    let groups = groups_from(source, &scene)?;
    for name in &args.roughness {
        anyhow::ensure!(scene.object_by_name(name).is_some(), "--roughness: no object '{name}' in {}", scene.name);
    }
    let reference =
        args.reference.as_deref().map(|spec| reference_for(spec, &scene, args.cache.as_deref())).transpose()?;
    // The baseline solves a proxy scene with the groups boxed, and maps its result back.
    let boxes = bounding_boxes.then(|| BoundingBoxes::new(&scene, &groups));
    let (solved_scene, solved_groups) = match &boxes {
        Some(boxes) => (boxes.proxy().clone(), Groups::none(boxes.proxy())),
        None => (scene.clone(), groups.clone()),
    };
    let bvh = std::sync::Arc::new(grouprad::trace::SceneBvh::build(&solved_scene));
    let mut solver = Solver::with_groups(solved_scene, bvh, settings.clone(), solved_groups)?;
    let mut csv = match &args.csv {
        Some(path) => Some(
            records::IterationCsv::create(path, reference.is_some())
                .with_context(|| format!("{}: cannot write", path.display()))?,
        ),
        None => None,
    };
    let mut progress = Progress::new(settings.eps);
    let mut csv_error = None;
    let stopped_by = solver.run(|solver, report| {
        progress.update(report.iteration, report.unshot_fraction);
        let error = match (&reference, &csv) {
            (Some(reference), Some(_)) => Some(metrics::relative_rms(
                &scene,
                scene.patch_ids(),
                &grouprad::solver::solution::estimate_of(solver, &scene, boxes.as_ref()),
                &reference.patch_radiosity,
            )),
            _ => None,
        };
        if let Some(csv) = &mut csv
            && let Err(e) = csv.row(solver, report, error)
        {
            csv_error = Some(e);
            return std::ops::ControlFlow::Break(());
        }
        std::ops::ControlFlow::Continue(())
    });
    progress.finish();
    if let (Some(e), Some(path)) = (csv_error, &args.csv) {
        anyhow::bail!("{}: cannot write: {e}", path.display());
    }
    if let (Some(csv), Some(path)) = (csv, &args.csv) {
        csv.finish().with_context(|| format!("{}: cannot write", path.display()))?;
    }

    let power = solver.power();
    let sum = |v: glam::DVec3| v.element_sum();
    println!("scene        {} ({} patches, {} vertices)", scene.name, scene.patches.len(), scene.vertices.len());
    println!(
        "mode         {} ({}, {} delta areas{}, eps {})",
        settings.mode.name(),
        settings.rays_description(),
        settings.delta_area_side(false).pow(2),
        if solver.overshooting() { ", overshooting" } else { "" },
        settings.eps
    );
    let names: Vec<String> = groups.groups().iter().map(|g| format!("{} ({})", g.name, g.patches.len())).collect();
    match &boxes {
        Some(boxes) => println!(
            "groups       {}: {} as {} bounding boxes ({} patches solved)",
            groups.len(),
            names.join(", "),
            boxes.boxes(),
            boxes.proxy().patches.len()
        ),
        None if !groups.is_empty() => println!(
            "groups       {}: {} ({} weighting, {})",
            groups.len(),
            names.join(", "),
            settings.grouping.weighting.name(),
            if settings.grouping.adaptive { "adaptive" } else { "whole" }
        ),
        None => {}
    }
    println!("stopped by   {} after {} iterations", stopped_by.name(), solver.iteration());
    println!(
        "rays         {} in {:.3} s ({:.0} rays/s)",
        solver.rays_traced(),
        solver.seconds(),
        solver.rays_traced() as f64 / solver.seconds().max(1e-9)
    );
    if solver.passes_done() > 0 {
        let error = solver.standard_error().map_or("not estimated: one pass".into(), |e| format!("{:.3}%", e * 100.0));
        println!("passes       {} (estimated standard error {error})", solver.passes_done());
    }
    println!("unshot       {:.4}% of emitted", solver.unshot_fraction() * 100.0);
    println!(
        "power (W)    emitted {:.6}  unshot {:.6}  absorbed {:.6}  escaped {:.6}  (imbalance {:.1e})",
        sum(power.emitted),
        sum(power.unshot),
        sum(power.absorbed),
        sum(power.escaped),
        power.imbalance()
    );
    if power.redistributed != glam::DVec3::ZERO {
        println!(
            "closed       nothing can leave: the {:.6} W the directed shots' form factors missed went to their receivers",
            sum(power.redistributed)
        );
    }

    // What the solver holds, on the real scene's patches (for the baseline, mapped back).
    let solution = match &boxes {
        Some(boxes) => boxes.solution(&scene, &Solution::of(&solver)),
        None => Solution::of(&solver),
    };
    for name in &args.roughness {
        let object = scene.object_by_name(name).expect("checked before the solve");
        let r = metrics::neighbour_roughness(&scene, object, &solution.patch_radiosity);
        println!("roughness    {name}: {:.2}% over {} neighbour pairs", r.value * 100.0, r.pairs);
    }
    // Pictures show the real scene, also for the baseline.
    let picture_bvh = match &boxes {
        Some(_) if reference.is_some() || args.image.is_some() => {
            std::sync::Arc::new(grouprad::trace::SceneBvh::build(&scene))
        }
        _ => solver.bvh().clone(),
    };
    let (width, height) = args.size;
    if let Some(reference) = &reference {
        // Measured on what a viewer shows: the radiosities with the ambient term.
        let comparison =
            metrics::compare(&scene, &solution.patch_radiosity_with_ambient(&scene), &reference.patch_radiosity);
        let line = |name: &str, e: &metrics::PatchError| {
            println!(
                "error        {name}: RMS {:.3}%, largest {:.2}% (patch {}), power {:+.3}%",
                e.relative_rms * 100.0,
                e.largest * 100.0,
                e.largest_patch.map_or("-".to_string(), |p| p.to_string()),
                e.power * 100.0
            )
        };
        println!(
            "reference    {} ({})",
            reference.describe_method(),
            if reference.converged { "converged" } else { "not converged" }
        );
        line("scene", &comparison.scene);
        for (name, error) in &comparison.objects {
            line(name, error);
        }
        let render =
            |values: &[glam::DVec3]| render::render(&scene, &picture_bvh, values, &scene.camera, width, height);
        let shown = solution.display_vertex_radiosity(&scene, true);
        let rmse = metrics::image_rmse(&render(&shown), &render(&reference.vertex_radiosity));
        println!("error        image: RMSE {rmse:.2} of 255 sRGB levels ({width}x{height}, the reference's exposure)");
    }
    if let Some(path) = &args.json {
        let outcome = records::Outcome {
            solver: &solver,
            scene: &scene,
            groups: &groups,
            solution: &solution,
            bounding_boxes,
            stopped_by,
        };
        records::write_result_json(path, &outcome).with_context(|| format!("{}: cannot write", path.display()))?;
        println!("wrote {}", path.display());
    }
    if let Some(path) = &args.image {
        let vertex_radiosity = solution.display_vertex_radiosity(&scene, args.ambient);
        let picture = render::render(&scene, &picture_bvh, &vertex_radiosity, &scene.camera, width, height);
        let exposure = args.exposure.unwrap_or_else(|| picture.auto_exposure());
        picture.write_png(path, exposure).with_context(|| format!("{}: cannot write", path.display()))?;
        println!("wrote {} ({width}x{height}, exposure {exposure:.4})", path.display());
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error:#}");
            ExitCode::FAILURE
        }
    }
}
