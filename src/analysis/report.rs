//! Speed against error: a matrix of solves of one scene, each measured against a reference
//! after every iteration, and what is written of them (the rows, the plots, the pictures and
//! a summary of the time and rays each needs to reach an error).

use std::fmt::Write as _;
use std::path::Path;
use std::sync::Arc;

use super::metrics;
use super::plot::{Anchor, Canvas, Plot, Series};
use super::reference::Reference;
use super::render;
use crate::scene::Scene;
use crate::setup::{GroupSource, Setup};
use crate::solver::grouping::EXPECTED_HITS;
use crate::solver::{Gather, Mode, Settings, SettingsError, Solver, StopReason, Threshold, Weighting};
use crate::trace::SceneBvh;

/// The groups a run solves with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Grouping {
    None,
    /// One group per scene object, sharing by this weighting.
    Objects(Weighting),
    /// Groups found from the geometry, adaptive, `visible` weighting.
    Auto,
    /// The automatic groups replaced by their bounding boxes (the baseline).
    BoundingBoxes,
}

impl Grouping {
    pub fn name(self) -> String {
        match self {
            Grouping::None => "ungrouped".into(),
            Grouping::Objects(w) => format!("objects/{}", w.name()),
            Grouping::Auto => "auto".into(),
            Grouping::BoundingBoxes => "bbox".into(),
        }
    }
}

/// How a run shoots: the paper's two modes, and undirected shooting as it is solved by
/// default (rays by power, in passes without end).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shooting {
    /// The paper's undirected shooting: the same number of rays every shot.
    Undirected,
    /// Undirected, rays in proportion to the power shot, passes to 0.1% unshot one after
    /// another until the time cap, their mean shown.
    ByPower,
    /// As `ByPower`, the small pieces' light gathered at each pass's end
    /// ([`crate::solver::Gather`]).
    Gathered,
    Directed,
}

impl Shooting {
    pub fn name(self) -> &'static str {
        match self {
            Shooting::Undirected => "undirected",
            Shooting::ByPower => "by-power",
            Shooting::Gathered => "gathered",
            Shooting::Directed => "directed",
        }
    }

    pub fn mode(self) -> Mode {
        match self {
            Shooting::Undirected | Shooting::ByPower | Shooting::Gathered => Mode::Undirected,
            Shooting::Directed => Mode::Directed,
        }
    }
}

/// One solve of the matrix.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Run {
    pub shooting: Shooting,
    pub grouping: Grouping,
}

impl Run {
    pub fn name(&self) -> String {
        format!("{} {}", self.shooting.name(), self.grouping.name())
    }

    /// The name as its files take it, `by-power-auto`: what `--runs` asks for.
    pub fn file_name(&self) -> String {
        self.name().replace([' ', '/'], "-")
    }
}

/// The runs of [`default_runs`] by their [`Run::file_name`]s, in the matrix's order; all of
/// them for no names. An unknown name is an error that lists the known ones.
pub fn runs_named(names: &[String]) -> Result<Vec<Run>, String> {
    let all = default_runs();
    if let Some(unknown) = names.iter().find(|n| !all.iter().any(|r| r.file_name() == **n)) {
        let known: Vec<String> = all.iter().map(Run::file_name).collect();
        return Err(format!("no run '{unknown}': the runs are {}", known.join(", ")));
    }
    Ok(all.into_iter().filter(|r| names.is_empty() || names.contains(&r.file_name())).collect())
}

/// The default matrix: the paper's two modes, each without groups, with objects as groups
/// under each weighting, with automatic adaptive groups and as the bounding-box baseline; and
/// rays by power, as shot and with the small pieces gathered, each without groups and with
/// automatic groups.
pub fn default_runs() -> Vec<Run> {
    let groupings = [
        Grouping::None,
        Grouping::Objects(Weighting::Sum),
        Grouping::Objects(Weighting::Paper),
        Grouping::Objects(Weighting::Visible),
        Grouping::Auto,
        Grouping::BoundingBoxes,
    ];
    let paper = [Shooting::Undirected, Shooting::Directed]
        .into_iter()
        .flat_map(|shooting| groupings.into_iter().map(move |grouping| Run { shooting, grouping }));
    let by_power = [Shooting::ByPower, Shooting::Gathered]
        .into_iter()
        .flat_map(|shooting| [Grouping::None, Grouping::Auto].map(move |grouping| Run { shooting, grouping }));
    paper.chain(by_power).collect()
}

/// What every run of a report shares. The defaults are the paper's ray and delta-area counts,
/// with a time cap that keeps a report of `desk` to a few minutes.
#[derive(Clone, Debug, PartialEq)]
pub struct ReportSettings {
    pub rays_per_shot: u32,
    /// Rays by power: the rays of a shot of all the emitted power.
    pub rays_by_power: u32,
    pub delta_areas: u32,
    /// Each run stops at this unshot fraction (a by-power pass, closed by sweeps, goes on to
    /// less than one ray's worth)...
    pub eps: f64,
    /// ...or after this many seconds of solving.
    pub max_seconds: f64,
    pub seed: u64,
    /// Size of each run's picture.
    pub picture: (u32, u32),
}

impl Default for ReportSettings {
    fn default() -> Self {
        ReportSettings {
            rays_per_shot: 100_000,
            rays_by_power: Settings::by_power().rays_per_shot,
            delta_areas: crate::solver::DELTA_AREAS,
            eps: 1e-2,
            max_seconds: 20.0,
            seed: 1,
            picture: (320, 240),
        }
    }
}

/// One iteration of a run: the first, then one whenever the solve's time has grown by
/// [`ROW_STEP`], and the last (by power, a run takes hundreds of thousands of iterations).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Row {
    pub iteration: u32,
    pub seconds: f64,
    pub rays: u64,
    pub unshot_fraction: f64,
    /// Area-weighted RMS relative error against the reference of the patch radiosities with
    /// the ambient term (the estimate a viewer shows).
    pub error: f64,
    /// The same over the worst object's patches ([`metrics::Comparison::worst_object`]).
    pub worst_object: f64,
}

/// A finished run: its rows, how it stopped, its error at the end and its picture.
pub struct RunResult {
    pub run: Run,
    pub rows: Vec<Row>,
    pub stopped_by: StopReason,
    pub comparison: metrics::Comparison,
    pub picture: render::Picture,
    pub image_rmse: f64,
    /// The solver's energy ledger at the end.
    pub power: crate::solver::PowerLedger,
}

/// The columns of a report's `runs.csv`.
pub const RUNS_HEADER: &str =
    "run,method,grouping,iteration,wall_seconds,rays,unshot_fraction,error,worst_object_error";

/// The growth of the solve's time from one row to the next, as a fraction.
pub const ROW_STEP: f64 = 0.02;

/// The errors the summary reports the cost of reaching.
pub const ERROR_LEVELS: [f64; 4] = [0.10, 0.05, 0.02, 0.01];

impl RunResult {
    /// The first row at or below `error`.
    pub fn reaching(&self, error: f64) -> Option<&Row> {
        self.rows.iter().find(|r| r.error <= error)
    }

    /// The first row whose worst object is at or below `error`.
    pub fn worst_object_reaching(&self, error: f64) -> Option<&Row> {
        self.rows.iter().find(|r| r.worst_object <= error)
    }
}

impl ReportSettings {
    /// Refuses settings some run of the report could not use, naming the value: the time cap,
    /// which stops the runs that do not converge, must be positive, and each method's solver
    /// settings must be ones a solver accepts.
    pub fn validate(&self) -> Result<(), SettingsError> {
        if !(self.max_seconds.is_finite() && self.max_seconds > 0.0) {
            return Err(SettingsError(format!("max seconds {}: must be a positive number", self.max_seconds)));
        }
        for shooting in [Shooting::Undirected, Shooting::Directed, Shooting::ByPower, Shooting::Gathered] {
            run_settings(Run { shooting, grouping: Grouping::None }, self).validate()?;
        }
        Ok(())
    }
}

/// The solver's settings for `run`: its shooting's, and for objects as groups the weighting it
/// names, under a rule that uses one.
pub fn run_settings(run: Run, settings: &ReportSettings) -> Settings {
    let (max_seconds, seed) = (Some(settings.max_seconds), settings.seed);
    let mut s = match run.shooting {
        Shooting::ByPower | Shooting::Gathered => Settings {
            rays_per_shot: settings.rays_by_power,
            passes: None,
            max_seconds,
            seed,
            gather: (run.shooting == Shooting::Gathered).then(Gather::default),
            ..Settings::by_power()
        },
        Shooting::Undirected | Shooting::Directed => Settings {
            rays_per_shot: settings.rays_per_shot,
            delta_areas: settings.delta_areas,
            eps: settings.eps,
            max_seconds,
            seed,
            ..Settings::preview()
        }
        .with_mode(run.shooting.mode()),
    };
    if let Grouping::Objects(weighting) = run.grouping {
        s.grouping.weighting = weighting;
        // The weightings are compared under a rule that uses them: undirected shooting's
        // default, traced hits, traces its shares instead.
        if s.mode == Mode::Undirected {
            s.grouping.threshold = Threshold::ExpectedHits(EXPECTED_HITS);
        }
    }
    s
}

/// The settings and the setup of `run` on `scene`.
fn setup(scene: &Arc<Scene>, run: Run, settings: &ReportSettings) -> (Settings, Setup) {
    let source = match run.grouping {
        Grouping::None => GroupSource::None,
        Grouping::Objects(_) => GroupSource::Objects,
        Grouping::Auto => GroupSource::Auto,
        Grouping::BoundingBoxes => GroupSource::BoundingBoxes(Box::new(GroupSource::Auto)),
    };
    let setup = Setup::new(scene.clone(), &source).expect("built-in group sources read no file");
    (run_settings(run, settings), setup)
}

/// The reference's picture from the scene's camera, at the report's size: what every run's
/// picture is compared with and shown beside.
pub fn reference_picture(
    scene: &Scene,
    bvh: &SceneBvh,
    reference: &Reference,
    settings: &ReportSettings,
) -> render::Picture {
    let (width, height) = settings.picture;
    render::render(scene, bvh, &reference.vertex_radiosity, &scene.camera, width, height)
}

/// A second of `run`, thrown away: the first solve in a process pays for the thread pool and
/// the page faults, which would count against whichever run of a report came first.
pub fn warm_up(
    scene: &Arc<Scene>,
    bvh: &Arc<SceneBvh>,
    reference: &Reference,
    truth: &render::Picture,
    run: Run,
    settings: &ReportSettings,
) -> Result<(), SettingsError> {
    let brief = ReportSettings { max_seconds: 1.0, ..settings.clone() };
    solve(scene, bvh, reference, truth, run, &brief, |_, _| {}).map(|_| ())
}

/// Solves `run` on `scene`, measuring against `reference` after every iteration and its
/// picture against `truth` ([`reference_picture`]) at the end; `progress` hears each
/// iteration and the unshot fraction after it.
pub fn solve(
    scene: &Arc<Scene>,
    bvh: &Arc<SceneBvh>,
    reference: &Reference,
    truth: &render::Picture,
    run: Run,
    settings: &ReportSettings,
    mut progress: impl FnMut(u32, f64),
) -> Result<RunResult, crate::solver::SettingsError> {
    let (solver_settings, setup) = setup(scene, run, settings);
    let mut solver = setup.solver(Some(bvh.clone()), solver_settings)?;
    let mut rows: Vec<Row> = Vec::new();
    // Measured outside the solver's clock: the error costs the solve nothing.
    let row = |solver: &Solver, unshot_fraction: f64| {
        let errors = metrics::compare(scene, &setup.estimate(solver), &reference.patch_radiosity).errors();
        Row {
            iteration: solver.iteration(),
            seconds: solver.seconds(),
            rays: solver.rays_traced(),
            unshot_fraction,
            error: errors.scene,
            worst_object: errors.worst_object,
        }
    };
    let mut last_unshot = 1.0;
    let stopped_by = solver.run(|solver, report| {
        last_unshot = report.unshot_fraction;
        if rows.last().is_none_or(|r| solver.seconds() >= r.seconds * (1.0 + ROW_STEP)) {
            rows.push(row(solver, report.unshot_fraction));
        }
        progress(report.iteration, report.unshot_fraction);
        std::ops::ControlFlow::Continue(())
    });
    if rows.last().is_some_and(|r| r.iteration < solver.iteration()) {
        rows.push(row(&solver, last_unshot));
    }
    let solution = setup.solution(&solver);
    let comparison = metrics::compare(scene, &solution.patch_radiosity_with_ambient(scene), &reference.patch_radiosity);
    let (width, height) = settings.picture;
    let shown = solution.display_vertex_radiosity(scene, true);
    let picture = render::render(scene, bvh, &shown, &scene.camera, width, height);
    let image_rmse = metrics::image_rmse(&picture, truth);
    Ok(RunResult { run, rows, stopped_by, comparison, picture, image_rmse, power: solver.power() })
}

/// Writes `runs.csv`, the plots, the pictures and `summary.md` into `dir`.
pub fn write(
    dir: &Path,
    scene: &Scene,
    reference: &Reference,
    truth: &render::Picture,
    settings: &ReportSettings,
    runs: &[RunResult],
    made: &Made,
) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    let mut csv = format!("{RUNS_HEADER}\n");
    for result in runs {
        for r in &result.rows {
            let _ = writeln!(
                csv,
                "{},{},{},{},{:.6},{},{:.9},{:.9},{:.9}",
                result.run.name(),
                result.run.shooting.name(),
                result.run.grouping.name(),
                r.iteration,
                r.seconds,
                r.rays,
                r.unshot_fraction,
                r.error,
                r.worst_object
            );
        }
    }
    crate::files::write_atomically(&dir.join("runs.csv"), csv.as_bytes())?;

    type Axis = fn(&Row) -> f64;
    for (name, what, x_label, x, y) in [
        ("error-vs-time", "error", "wall time (s)", (|r: &Row| r.seconds) as Axis, (|r: &Row| r.error) as Axis),
        ("error-vs-rays", "error", "rays traced", |r: &Row| r.rays as f64, |r: &Row| r.error),
        (
            "worst-object-vs-time",
            "worst object's error",
            "wall time (s)",
            |r: &Row| r.seconds,
            |r: &Row| r.worst_object,
        ),
    ] {
        let series = runs
            .iter()
            .map(|result| Series {
                name: result.run.name(),
                dashed: result.run.shooting == Shooting::Directed,
                points: result.rows.iter().map(|r| (x(r), y(r))).filter(|&(x, e)| x > 0.0 && e > 0.0).collect(),
            })
            .collect();
        let plot = Plot {
            title: format!("{}: {what} against {x_label}", scene.name),
            x_label: x_label.into(),
            y_label: format!("RMS relative {what}"),
            series,
        };
        crate::files::write_atomically(&dir.join(format!("{name}.svg")), plot.svg().as_bytes())?;
        plot.write_png(&dir.join(format!("{name}.png")))?;
    }

    // The pictures side by side, one row per method, the reference first, all under the
    // reference's exposure.
    let exposure = truth.auto_exposure();
    truth.write_png(&dir.join("reference.png"), exposure)?;
    for result in runs {
        let file = format!("{}.png", result.run.file_name());
        result.picture.write_png(&dir.join(file), exposure)?;
    }
    pictures_side_by_side(truth, runs, exposure)?.write_png(&dir.join("pictures.png"))?;

    crate::files::write_atomically(&dir.join("summary.md"), summary(scene, reference, settings, runs, made).as_bytes())
}

/// All the pictures on one sheet, as the paper's figures 5 to 7: a row per method, each the
/// reference and then that method's runs in order, every one named above it.
fn pictures_side_by_side(truth: &render::Picture, runs: &[RunResult], exposure: f32) -> std::io::Result<Canvas> {
    let modes: Vec<Shooting> = runs.iter().fold(Vec::new(), |mut modes, r| {
        if !modes.contains(&r.run.shooting) {
            modes.push(r.run.shooting);
        }
        modes
    });
    let columns = 1 + modes.iter().map(|&m| runs.iter().filter(|r| r.run.shooting == m).count()).max().unwrap_or(0);
    let (w, h) = (truth.width as usize, truth.height as usize);
    let (gap, label) = (8, 24);
    let mut sheet = Canvas::new(columns * (w + gap) + gap, modes.len() * (h + label + gap) + gap);
    for (row, &mode) in modes.iter().enumerate() {
        let y = gap + row * (h + label + gap);
        let cells = std::iter::once(("reference".to_string(), truth))
            .chain(runs.iter().filter(|r| r.run.shooting == mode).map(|r| (r.run.name(), &r.picture)));
        for (column, (name, picture)) in cells.enumerate() {
            let x = gap + column * (w + gap);
            sheet.text(&name, (x + w / 2) as f64, (y + label - 7) as f64, 13.0, Anchor::Middle)?;
            sheet.paste(x, y + label, w, h, &picture.to_srgb8(exposure));
        }
    }
    Ok(sheet)
}

fn cost(row: Option<&Row>) -> String {
    row.map_or("not reached".into(), |r| format!("{:.2} s, {:.2} M rays", r.seconds, r.rays as f64 / 1e6))
}

/// Each grouped run's speed-up over the ungrouped run of the same shooting, at each error level.
fn speed_ups(md: &mut String, runs: &[RunResult]) {
    let ungrouped_twin = |result: &RunResult| {
        runs.iter().find(|t| t.run.shooting == result.run.shooting && t.run.grouping == Grouping::None)
    };
    let grouped = runs.iter().filter(|r| r.run.grouping != Grouping::None);
    ratio_table(
        md,
        "Speed-up over the ungrouped run of the same method",
        "Ratio of the ungrouped run's wall time (and rays) to the grouped run's, to reach each error; measured in this one report.",
        ("grouped", "ungrouped"),
        grouped.filter_map(|r| Some((ungrouped_twin(r)?, r))).collect(),
    );
    let shot_twin = |result: &RunResult| {
        runs.iter().find(|t| t.run.shooting == Shooting::ByPower && t.run.grouping == result.run.grouping)
    };
    let gathered = runs.iter().filter(|r| r.run.shooting == Shooting::Gathered);
    ratio_table(
        md,
        "Speed-up of gathering the small pieces over shooting them, with the same groups",
        "Ratio of the by-power run's wall time (and rays) to the gathered run's, to reach each error; measured in this one report.",
        ("gathered", "by-power"),
        gathered.filter_map(|r| Some((shot_twin(r)?, r))).collect(),
    );
}

/// A table of `(twin, run)` pairs: per error level, the twin's time and rays to reach it over
/// the run's (the run's speed-up), or which of them reached it.
fn ratio_table(md: &mut String, title: &str, what: &str, names: (&str, &str), pairs: Vec<(&RunResult, &RunResult)>) {
    if pairs.is_empty() {
        return;
    }
    let _ = writeln!(md, "\n## {title}\n\n{what}\n");
    let _ = writeln!(md, "| run | at 10% | at 5% | at 2% | at 1% |");
    let _ = writeln!(md, "| --- | --- | --- | --- | --- |");
    for (twin, result) in pairs {
        let cells: Vec<String> = ERROR_LEVELS
            .iter()
            .map(|&level| match (twin.reaching(level), result.reaching(level)) {
                (Some(u), Some(g)) if g.seconds > 0.0 && g.rays > 0 => {
                    format!("{:.2}x time, {:.2}x rays", u.seconds / g.seconds, u.rays as f64 / g.rays as f64)
                }
                (None, Some(_)) => format!("only {} reaches it", names.0),
                (Some(_), None) => format!("only {} reaches it", names.1),
                _ => "neither reaches it".into(),
            })
            .collect();
        let _ = writeln!(md, "| {} | {} |", result.run.name(), cells.join(" | "));
    }
}

/// How a report was made: its command line, and what preparing its scene took.
pub struct Made<'a> {
    pub command: &'a str,
    pub preparation: crate::prepare::Preparation,
}

/// The summary: per run the time and rays to each error level, the iterations to the stop,
/// the final errors, and each grouped run's speed-up over its ungrouped twin.
pub fn summary(
    scene: &Scene,
    reference: &Reference,
    settings: &ReportSettings,
    runs: &[RunResult],
    made: &Made,
) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# {}: speed against error\n", scene.name);
    let _ = writeln!(md, "Made by `{}`.\n", made.command);
    let p = &made.preparation;
    let _ = writeln!(
        md,
        "Preparing the scene took {:.2} s before the runs: load {:.2} s, mesh {:.2} s ({}), BVH {:.2} s. \
         Every time below is the solver's own, without it: a user waits the preparation and then the solver's time.\n",
        p.seconds(),
        p.load_seconds,
        p.mesh_seconds,
        if p.kept_mesh { "read from the kept refinement" } else { "refined" },
        p.bvh_seconds
    );
    let _ = writeln!(
        md,
        "{} patches. Reference: {} ({}). Every run: {} rays a shot \
         (undirected) or {} delta areas (directed), seed {}, to {}% unshot or {} s of solving; by-power: undirected, \
         {} rays by power, passes to 0.1% unshot one after another until the time cap, their mean measured. \
         Error: area-weighted RMS relative error of the reflected luminance of each patch, with the ambient term, against the reference; wall \
         time and rays are the solver's own, error measurement excluded. Objects as groups are compared under \
         each weighting, undirected under expected hits ({}), the rule that uses a weighting; automatic groups \
         under each mode's default rule.\n",
        scene.patches.len(),
        reference.describe_method(),
        reference.describe_state(),
        settings.rays_per_shot,
        settings.delta_areas,
        settings.seed,
        settings.eps * 100.0,
        settings.max_seconds,
        settings.rays_by_power,
        EXPECTED_HITS
    );
    let _ = writeln!(
        md,
        "At the end: `final error` as above; `worst object`, the object whose own error (the same measure over its patches) is largest, \
         and `worst object to 5%` when that figure, for whichever object is worst, first reached 5%; `worst patch`, the largest one patch's difference over the same RMS of the \
         reference; `power`, the difference of the total reflected power (area times radiosity) from the reference's; \
         `image RMSE` of the picture in sRGB levels (0 to 255); `ledger`, the solver's own account, emitted minus \
         unshot, absorbed and escaped, over emitted (directed mode books what its form factors did not deliver as \
         escaped), with the escaped share.\n"
    );
    let _ = writeln!(
        md,
        "| run | to 10% | to 5% | to 2% | to 1% | iterations | stopped by | final error | worst object | worst object to 5% | worst patch | power | image RMSE | ledger | escaped |"
    );
    let _ = writeln!(
        md,
        "| --- | --- | --- | --- | --- | ---: | --- | ---: | --- | --- | ---: | ---: | ---: | ---: | ---: |"
    );
    for result in runs {
        let last = result.rows.last();
        let scene_error = &result.comparison.scene;
        let escaped = result.power.escaped.element_sum() / result.power.emitted.element_sum().max(f64::MIN_POSITIVE);
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {:.2}% | {} | {} | {:.0}% | {:+.2}% | {:.2} | {:.1e} | {:.2}% |",
            result.run.name(),
            cost(result.reaching(0.10)),
            cost(result.reaching(0.05)),
            cost(result.reaching(0.02)),
            cost(result.reaching(0.01)),
            last.map_or(0, |r| r.iteration),
            result.stopped_by.name(),
            scene_error.relative_rms * 100.0,
            result
                .comparison
                .worst_object()
                .map_or("-".into(), |(name, e)| format!("{name} {:.2}%", e.relative_rms * 100.0)),
            cost(result.worst_object_reaching(0.05)),
            scene_error.largest * 100.0,
            scene_error.power * 100.0,
            result.image_rmse,
            result.power.imbalance(),
            escaped * 100.0
        );
    }
    speed_ups(&mut md, runs);
    // A row per run, a column per object, each cell what `cell` makes of the object's error.
    let names: Vec<&str> = scene.objects.iter().map(|o| o.name.as_str()).collect();
    let object_table = |md: &mut String, cell: &dyn Fn(&metrics::Comparison, &metrics::PatchError) -> String| {
        let _ = writeln!(md, "| run | {} |", names.join(" | "));
        let _ = writeln!(md, "| --- |{}", " ---: |".repeat(names.len()));
        for result in runs {
            let cells: Vec<String> =
                result.comparison.objects.iter().map(|(_, e)| cell(&result.comparison, e)).collect();
            let _ = writeln!(md, "| {} | {} |", result.run.name(), cells.join(" | "));
        }
    };
    let _ = writeln!(md, "\n## Error per object at the end\n");
    object_table(&mut md, &|_, e| format!("{:.2}%", e.relative_rms * 100.0));
    let _ = writeln!(
        md,
        "\n## Where the error is at the end\n\nEach object's part of the scene's squared error (area times squared difference, summed over its patches, over the scene's sum): the parts of a run sum to 100%, and only a better answer where the part is large makes the scene's figure better.\n"
    );
    object_table(&mut md, &|comparison, e| format!("{:.1}%", comparison.share(e) * 100.0));
    let _ = writeln!(md, "\n## Files\n");
    let _ = writeln!(
        md,
        "- `runs.csv`: rows of each run, at its first iteration, whenever its time has grown by 2%, and at its last (`{RUNS_HEADER}`)"
    );
    let _ = writeln!(
        md,
        "- `error-vs-time.svg`/`.png`, `error-vs-rays.svg`/`.png`: the error of every run, log scales (directed runs dashed); `worst-object-vs-time.svg`/`.png`: the worst object's error"
    );
    let _ = writeln!(
        md,
        "- `pictures.png`: every run's picture beside the reference's, a row per method; `reference.png` and `METHOD-GROUPING.png` alone. All with the ambient term, under the reference's exposure"
    );
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn report_settings_no_run_could_use_are_refused_by_name() {
        assert!(ReportSettings::default().validate().is_ok());
        let refused = |settings: ReportSettings| settings.validate().unwrap_err().0;
        let base = ReportSettings::default();
        assert_eq!(
            refused(ReportSettings { max_seconds: 0.0, ..base.clone() }),
            "max seconds 0: must be a positive number"
        );
        assert_eq!(refused(ReportSettings { rays_by_power: 0, ..base.clone() }), "rays per shot 0: must be at least 1");
        assert_eq!(refused(ReportSettings { delta_areas: 0, ..base }), "delta areas 0: must be at least 1");
    }
}
