//! `grouprad view`: the window on a scene, its groups and its kept reference.

use anyhow::Result;

use super::args::MeshArgs;
#[cfg(feature = "viewer")]
use {super::args::load_scene, grouprad::analysis::reference};

#[cfg(feature = "viewer")]
pub(crate) fn view(
    scene: &str,
    mesh: &MeshArgs,
    groups: Option<&grouprad::setup::GroupSource>,
    reference: Option<&std::path::Path>,
    cache: Option<&std::path::Path>,
) -> Result<()> {
    if let Some(source) = groups.filter(|g| g.is_bounding_boxes()) {
        anyhow::bail!("--groups {source}: the viewer solves groups as groups, not as bounding boxes");
    }
    let scene = std::sync::Arc::new(load_scene(scene, mesh)?.0);
    let groups = groups.map(|g| g.groups(&scene)).transpose()?;
    let reference = match reference {
        Some(path) => Some((reference::Reference::load(path, &scene, None)?, path.display().to_string())),
        None => kept_reference(&scene, cache),
    };
    // Scenes opened from the window are meshed with the same options, and measured against
    // their kept reference.
    let (mesh, cache) = (mesh.clone(), cache.map(std::path::Path::to_path_buf));
    let opener: grouprad::viewer::Opener = std::sync::Arc::new(move |spec: &str| {
        // The scene's own error names the file and the cause; its chain would say the cause twice.
        let scene = std::sync::Arc::new(load_scene(spec, &mesh).map_err(|e| e.to_string())?.0);
        let reference = kept_reference(&scene, cache.as_deref()).map(|(r, source)| (std::sync::Arc::new(r), source));
        Ok(grouprad::viewer::Opened { scene, reference })
    });
    grouprad::viewer::open_window(scene, groups, reference, opener)
        .map_err(|e| anyhow::anyhow!("the viewer failed: {e}"))
}

/// The reference kept for `scene`, when there is a usable one; without, the viewer just has no
/// error curve.
#[cfg(feature = "viewer")]
fn kept_reference(
    scene: &grouprad::scene::Scene,
    cache: Option<&std::path::Path>,
) -> Option<(reference::Reference, String)> {
    match reference::Store::new(cache).kept(scene, &reference::Method::default()) {
        Ok(kept) => kept.map(|(kept, path)| (kept, path.display().to_string())),
        Err(e) => {
            eprintln!("warning: no error curve: {e}");
            None
        }
    }
}

/// Without the viewer there is no window to open: the command fails and says why, so that a
/// script asking for one does not take a printed help for success.
#[cfg(not(feature = "viewer"))]
pub(crate) fn view(
    _scene: &str,
    _mesh: &MeshArgs,
    _groups: Option<&grouprad::setup::GroupSource>,
    _reference: Option<&std::path::Path>,
    _cache: Option<&std::path::Path>,
) -> Result<()> {
    anyhow::bail!(
        "this grouprad was built without the viewer (cargo feature `viewer`), so it opens no window: build it \
         with the default features for that; `grouprad --help` lists the commands this build has"
    )
}
