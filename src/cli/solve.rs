//! `grouprad solve`: one solve, its figures printed, and what was asked for written.

use std::ops::ControlFlow;
use std::sync::Arc;

use anyhow::{Context, Result};

use super::args::{SolveArgs, load_scene};
use super::progress::{Progress, use_threads};
use super::reference::reference_for;
use grouprad::analysis::reference::Reference;
use grouprad::analysis::{metrics, records, render};
use grouprad::scene::{Scene, bake};
use grouprad::solver::{Solution, Solver, StopReason};
use grouprad::trace::SceneBvh;

pub(crate) fn solve(args: &SolveArgs) -> Result<()> {
    let settings = args.settings()?;
    use_threads(args.threads)?;
    let (scene, mut preparation) = load_scene(&args.scene, &args.mesh)?;
    let scene = Arc::new(scene);
    let groups = args.groups.clone().unwrap_or_else(|| grouprad::setup::GroupSource::default_for(settings.mode));
    let setup = grouprad::setup::Setup::new(scene.clone(), &groups)?;
    for name in &args.roughness {
        anyhow::ensure!(scene.object_by_name(name).is_some(), "--roughness: no object '{name}' in {}", scene.name);
    }
    let reference =
        args.reference.as_deref().map(|spec| reference_for(spec, &scene, args.cache.as_deref())).transpose()?;
    // The baseline solves a proxy scene with the groups boxed, and maps its result back.
    let started = std::time::Instant::now();
    let mut solver = setup.solver(None, settings)?;
    preparation.bvh_seconds = started.elapsed().as_secs_f64();
    let stopped_by = solve_with_rows(args, &setup, &mut solver, reference.as_ref(), &preparation)?;
    print_summary(&setup, &solver, stopped_by, &preparation);

    // What the solver holds, on the real scene's patches (for the baseline, mapped back).
    let solution = setup.solution(&solver);
    for name in &args.roughness {
        let object = scene.object_by_name(name).expect("checked before the solve");
        let r = metrics::neighbour_roughness(&scene, object, &solution.patch_radiosity);
        println!("roughness    {name}: {:.2}% over {} neighbour pairs", r.value * 100.0, r.pairs);
    }
    // Pictures show the real scene, also for the baseline.
    let picture_bvh = match setup.boxes() {
        Some(_) if reference.is_some() || args.image.is_some() => Arc::new(SceneBvh::build(&scene)),
        _ => solver.bvh().clone(),
    };
    let comparison = reference.as_ref().map(|reference| print_errors(args, &scene, &picture_bvh, &solution, reference));
    if let Some(path) = &args.json {
        let outcome = records::Outcome {
            solver: &solver,
            scene: &scene,
            groups: &setup.groups,
            solution: &solution,
            bounding_boxes: setup.boxes().is_some(),
            stopped_by,
            preparation,
            comparison: comparison.as_ref(),
        };
        records::write_result_json(path, &outcome).with_context(|| format!("{}: cannot write", path.display()))?;
        println!("wrote {}", path.display());
    }
    write_picture_and_bake(args, &scene, &picture_bvh, &solution)
}

/// Runs the solve to its stop, with a progress bar, writing a CSV row per iteration if asked
/// (with the error against `reference`, where there is one).
fn solve_with_rows(
    args: &SolveArgs,
    setup: &grouprad::setup::Setup,
    solver: &mut Solver,
    reference: Option<&Reference>,
    preparation: &grouprad::prepare::Preparation,
) -> Result<StopReason> {
    let scene = &setup.scene;
    let mut csv = match &args.csv {
        Some(path) => Some(
            records::IterationCsv::create(path, reference.is_some(), preparation.seconds())
                .with_context(|| format!("{}: cannot write", path.display()))?,
        ),
        None => None,
    };
    let mut progress = Progress::new(solver.settings().eps, "");
    let mut csv_error = None;
    let mut errors = None;
    super::interrupt::catch();
    // Ctrl-C ends the solve after the iteration under way, its row written.
    let go_on = || if super::interrupt::interrupted() { ControlFlow::Break(()) } else { ControlFlow::Continue(()) };
    let stopped_by = solver.run(|solver, report| {
        progress.update(report.iteration, report.unshot_fraction);
        let Some(csv) = &mut csv else { return go_on() };
        // Once a pass has ended, what is shown (the passes' mean) changes only when another
        // ends: measured again only then, which on a large scene is most of the time saved.
        let unchanged = solver.passes_done() > 0 && report.changed.is_empty() && errors.is_some();
        if !unchanged {
            errors = reference
                .map(|reference| metrics::compare(scene, &setup.estimate(solver), &reference.patch_radiosity).errors());
        }
        if let Err(e) = csv.row(solver, report, errors) {
            csv_error = Some(e);
            return ControlFlow::Break(());
        }
        go_on()
    });
    progress.finish();
    super::interrupt::release();
    if super::interrupt::interrupted() {
        eprintln!("interrupted: writing what was asked for from the solution so far (Ctrl-C again ends at once)");
    }
    if let (Some(e), Some(path)) = (csv_error, &args.csv) {
        anyhow::bail!("{}: cannot write: {e}", path.display());
    }
    if let (Some(csv), Some(path)) = (csv, &args.csv) {
        csv.commit().with_context(|| format!("{}: cannot write", path.display()))?;
    }
    Ok(stopped_by)
}

/// The solve's figures: the scene, the settings and groups, how it stopped, its rays and time,
/// its passes and its power ledger.
fn print_summary(
    setup: &grouprad::setup::Setup,
    solver: &Solver,
    stopped_by: StopReason,
    preparation: &grouprad::prepare::Preparation,
) {
    let (scene, groups, settings) = (&setup.scene, &setup.groups, solver.settings());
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
    match setup.boxes() {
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
            match settings.grouping.adaptive {
                true => format!(
                    "adaptive by {} {}",
                    settings.grouping.threshold.name(),
                    settings.grouping.threshold.value()
                ),
                false => "whole".to_string(),
            }
        ),
        None => {}
    }
    if let Some(g) = settings.gather {
        let (small, promoted) = solver.gathering_all_light();
        println!(
            "gathered     the direct light of {} patches ({} point a sample a mean patch, {} cells an emitter), \
             all the light of {small} small pieces (below {}x the mean patch) and of {promoted} patches \
             whose passes' indirect light spread ({} rays a sample; each round's samples where the error is)",
            solver.gathering().len(),
            g.direct_points,
            g.emitter_cells,
            g.below,
            g.rays
        );
    }
    // A solve of passes converges when its target error is met: say which target.
    let stop = match (stopped_by, settings.target_error, solver.standard_error()) {
        (StopReason::Converged, Some(target), Some(e)) if e <= target => {
            // Rounded as given: 0.07 is 7%, not 7.000000000000001%.
            format!("the target error {}% (estimated {:.3}%)", (target * 1e8).round() / 1e6, e * 100.0)
        }
        _ => stopped_by.name().to_string(),
    };
    println!("stopped by   {stop} after {} iterations", solver.iteration());
    println!(
        "rays         {} in {:.3} s ({:.0} rays/s)",
        solver.rays_traced(),
        solver.seconds(),
        solver.rays_traced() as f64 / solver.seconds().max(1e-9)
    );
    println!("prepared     in {preparation}: {:.3} s from start to end", preparation.seconds() + solver.seconds());
    if solver.passes_done() > 0 {
        let error = match solver.standard_error() {
            Some(e) => format!("estimated standard error {:.3}%", e * 100.0),
            None if solver.error_awaits_samples() => {
                "standard error not estimated until the gathering's second round: a patch holds one direct-light sample"
                    .into()
            }
            None => "standard error not estimated: one pass".into(),
        };
        println!("passes       {} ({error})", solver.passes_done());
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
}

/// The solution's error against `reference`: over the scene, its worst object's, per object
/// with its part of the scene's squared error, and of the picture; the comparison made.
fn print_errors(
    args: &SolveArgs,
    scene: &Scene,
    bvh: &SceneBvh,
    solution: &Solution,
    reference: &Reference,
) -> metrics::Comparison {
    // Measured on what a viewer shows: the radiosities with the ambient term.
    let comparison = metrics::compare(scene, &solution.patch_radiosity_with_ambient(scene), &reference.patch_radiosity);
    let line = |name: &str, e: &metrics::PatchError, share: &str| {
        println!(
            "error        {name}: RMS {:.3}%, largest {:.2}% (patch {}), power {:+.3}%{share}",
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
    line("scene", &comparison.scene, "");
    if let Some((name, worst)) = comparison.worst_object() {
        println!("error        worst object: {name}, RMS {:.3}%", worst.relative_rms * 100.0);
    }
    for (name, error) in &comparison.objects {
        line(name, error, &format!(", {:.1}% of the scene's squared error", comparison.share(error) * 100.0));
    }
    let (width, height) = args.size;
    let render = |values: &[glam::DVec3]| render::render(scene, bvh, values, &scene.camera, width, height);
    let shown = solution.display_vertex_radiosity(scene, true);
    let rmse = metrics::image_rmse(&render(&shown), &render(&reference.vertex_radiosity));
    println!("error        image: RMSE {rmse:.2} of 255 sRGB levels ({width}x{height}, the reference's exposure)");
    comparison
}

/// The picture and the baked light, where asked for: the picture sets the exposure the baked
/// colours take too, unless it is given.
fn write_picture_and_bake(args: &SolveArgs, scene: &Scene, bvh: &SceneBvh, solution: &Solution) -> Result<()> {
    if args.image.is_none() && args.export.is_none() {
        return Ok(());
    }
    let (width, height) = args.size;
    let vertex_radiosity = solution.display_vertex_radiosity(scene, args.ambient);
    let picture = (args.image.is_some() || args.exposure.is_none())
        .then(|| render::render(scene, bvh, &vertex_radiosity, &scene.camera, width, height));
    let exposure = args.exposure.unwrap_or_else(|| picture.as_ref().map_or(1.0, |p| p.auto_exposure()));
    if let (Some(path), Some(picture)) = (&args.image, &picture) {
        picture.write_png(path, exposure).with_context(|| format!("{}: cannot write", path.display()))?;
        println!("wrote {} ({width}x{height}, exposure {exposure:.4})", path.display());
    }
    if let Some(path) = &args.export {
        bake::bake(scene, vertex_radiosity.iter().map(|b| b.as_vec3()), exposure, path)?;
        println!("wrote {} (light baked into vertex colours, exposure {exposure:.4})", path.display());
    }
    Ok(())
}
