//! `grouprad reference`, and the reference a `--reference` value names.

use anyhow::Result;

use super::args::{CACHED, ReferenceArgs, load_scene};
use super::progress::{Progress, use_threads};
use grouprad::analysis::reference;
use grouprad::scene::Scene;

/// The reference a `--reference` value names: a file, or the cached one of `scene`.
pub(crate) fn reference_for(
    spec: &str,
    scene: &Scene,
    cache: Option<&std::path::Path>,
) -> Result<reference::Reference> {
    if spec != CACHED {
        return Ok(reference::Reference::load(std::path::Path::new(spec), scene, None)?);
    }
    let store = reference::Store::new(cache);
    let method = reference::Method::default();
    match store.kept(scene, &method)? {
        Some((kept, _)) => Ok(kept),
        None => anyhow::bail!(
            "no reference of this mesh of '{}' is kept in {}: run `grouprad reference` on it first",
            scene.name,
            store.path(scene, &method).parent().unwrap_or(std::path::Path::new(".")).display()
        ),
    }
}

pub(crate) fn make_reference(args: &ReferenceArgs) -> Result<()> {
    let method = args.method()?;
    use_threads(args.threads)?;
    let (scene, preparation) = load_scene(&args.scene, &args.mesh)?;
    let scene = std::sync::Arc::new(scene);
    let path = match &args.out {
        Some(path) => path.clone(),
        None => reference::Store::new(args.cache.as_deref()).path(&scene, &method),
    };
    // Kept in the folder (or, for the folder's own file, with grouprad), it is not made again.
    let kept = match &args.out {
        Some(path) if path.exists() => {
            reference::Reference::load(path, &scene, Some(&method)).map(|r| Some((r, path.clone())))
        }
        Some(_) => Ok(None),
        None => reference::Store::new(args.cache.as_deref()).kept(&scene, &method),
    };
    if !args.force {
        match kept {
            Ok(Some((kept, found))) => {
                println!("kept         {} ({})", found.display(), kept.describe_state());
                return Ok(());
            }
            Ok(None) => {}
            Err(e) => eprintln!("warning: computing again: {e}"),
        }
    }
    let mut preparation = preparation;
    let started = std::time::Instant::now();
    let bvh = std::sync::Arc::new(grouprad::trace::SceneBvh::build(&scene));
    preparation.bvh_seconds = started.elapsed().as_secs_f64();
    println!("scene        {} ({} patches, {} vertices)", scene.name, scene.patches.len(), scene.vertices.len());
    println!("prepared     in {preparation}");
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
pub(crate) fn compute_reference(
    scene: &std::sync::Arc<Scene>,
    bvh: &std::sync::Arc<grouprad::trace::SceneBvh>,
    method: &reference::Method,
) -> Result<reference::Reference> {
    let mut progress = Progress::new(method.eps(), "");
    let gathering = super::progress::Fraction::new("gathering");
    let made = reference::Reference::compute_watched(
        scene.clone(),
        bvh.clone(),
        method,
        |i, u| progress.update(i, u),
        &|done| gathering.show(done),
    )?;
    gathering.finish();
    progress.finish();
    Ok(made)
}
