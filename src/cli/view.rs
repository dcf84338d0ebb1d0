//! `grouprad view`: the window on a scene, its groups and its kept reference.

use anyhow::Result;

use super::args::MeshArgs;
#[cfg(feature = "viewer")]
use {super::args::load_scene, grouprad::analysis::reference};

#[cfg(feature = "viewer")]
pub(crate) fn view(
    scene: &str,
    mesh: &MeshArgs,
    groups: Option<&grouprad::run::GroupSource>,
    reference: Option<&std::path::Path>,
    cache: Option<&std::path::Path>,
) -> Result<()> {
    if let Some(source) = groups.filter(|g| g.is_bounding_boxes()) {
        anyhow::bail!("--groups {source}: the viewer solves groups as groups, not as bounding boxes");
    }
    let scene = std::sync::Arc::new(load_scene(scene, mesh)?);
    let groups = groups.map(|g| g.groups(&scene)).transpose()?;
    let reference = match reference {
        Some(path) => Some((reference::Reference::load(path, &scene, None)?, path.display().to_string())),
        // The kept reference, when there is a usable one; without, the viewer just has no error curve.
        None => match reference::Store::new(cache).kept(&scene, &reference::Method::default()) {
            Ok(kept) => kept.map(|(kept, path)| (kept, path.display().to_string())),
            Err(e) => {
                eprintln!("warning: no error curve: {e}");
                None
            }
        },
    };
    grouprad::viewer::run(scene, groups, reference).map_err(|e| anyhow::anyhow!("the viewer failed: {e}"))
}

#[cfg(not(feature = "viewer"))]
pub(crate) fn view(
    _scene: &str,
    _mesh: &MeshArgs,
    _groups: Option<&grouprad::run::GroupSource>,
    _reference: Option<&std::path::Path>,
    _cache: Option<&std::path::Path>,
) -> Result<()> {
    <crate::Cli as clap::CommandFactory>::command().print_help()?;
    println!();
    eprintln!("note: this grouprad was built without the viewer (feature `viewer`); the commands above work");
    Ok(())
}
