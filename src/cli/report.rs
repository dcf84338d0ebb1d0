//! `grouprad report`: every run of the matrix against one reference, written to a folder.

use anyhow::{Context, Result};

use super::args::{ReportArgs, load_scene};
use super::progress::{Progress, use_threads};
use grouprad::analysis::{reference, report};

pub(crate) fn make_report(args: &ReportArgs) -> Result<()> {
    let settings = report::ReportSettings {
        rays_per_shot: args.rays,
        rays_by_power: args.rays_by_power,
        delta_areas: args.delta_areas,
        eps: args.eps,
        max_seconds: args.max_seconds,
        seed: args.seed,
        picture: args.size.unwrap_or(report::ReportSettings::default().picture),
    };
    settings.validate()?;
    let runs = report::runs_named(&args.runs).map_err(|e| anyhow::anyhow!("--runs: {e}"))?;
    use_threads(args.threads)?;
    let (scene, mut preparation) = load_scene(&args.scene, &args.mesh)?;
    let scene = std::sync::Arc::new(scene);
    let started = std::time::Instant::now();
    let bvh = std::sync::Arc::new(grouprad::trace::SceneBvh::build(&scene));
    preparation.bvh_seconds = started.elapsed().as_secs_f64();
    println!("prepared     {} in {preparation}", scene.name);
    let reference = match &args.reference {
        Some(path) => reference::Reference::load(path, &scene, None)?,
        None => {
            let method = reference::Method::default();
            let mut progress = Progress::new(method.eps(), "reference ");
            let store = reference::Store::new(args.cache.as_deref());
            let note = |why: &str| eprintln!("{why}");
            let made = store.get_or_compute(&scene, &bvh, &method, note, |i, u| progress.update(i, u))?;
            progress.finish();
            made
        }
    };
    let truth = report::reference_picture(&scene, &bvh, &reference, &settings);
    report::warm_up(&scene, &bvh, &reference, &truth, runs[0], &settings)?;
    let mut results = Vec::new();
    for (i, run) in runs.iter().enumerate() {
        let mut progress = Progress::new(settings.eps, format!("run {}/{} {:<28}", i + 1, runs.len(), run.name()));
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
    let made = report::Made { command: &command, preparation };
    report::write(&args.out, &scene, &reference, &truth, &settings, &results, &made)
        .with_context(|| format!("{}: cannot write the report", args.out.display()))?;
    println!("wrote        {} (runs.csv, summary.md, plots, pictures)", args.out.display());
    Ok(())
}
