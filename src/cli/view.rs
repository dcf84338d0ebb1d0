//! `grouprad view`: the window on a scene, its groups and its kept reference.

use anyhow::Result;

use super::args::MeshArgs;
#[cfg(feature = "viewer")]
use {super::args::load_scene_watched, anyhow::Context, grouprad::analysis::reference};

#[cfg(feature = "viewer")]
pub(crate) fn view(
    scene: &str,
    mesh: &MeshArgs,
    groups: Option<&grouprad::setup::GroupSource>,
    reference: Option<&std::path::Path>,
    cache: Option<&std::path::Path>,
) -> Result<()> {
    use std::sync::Arc;
    if let Some(source) = groups.filter(|g| g.is_bounding_boxes()) {
        anyhow::bail!("--groups {source}: the viewer solves groups as groups, not as bounding boxes");
    }
    // A reference is read once the mesh it must fit is made; one that is not there at all is
    // said now, before any waiting.
    if let Some(path) = reference {
        std::fs::metadata(path).with_context(|| format!("{}: cannot read", path.display()))?;
    }
    // Scenes opened from the window are meshed with the same options, and measured against
    // their kept reference.
    let (fixed, coarse) = (mesh.fixed_mesh, grouprad::scene::load(scene, &mesh.settings()?)?);
    let (mesh, cache) = (mesh.clone(), cache.map(std::path::Path::to_path_buf));
    let kept_in = cache.clone();
    let open = move |spec: &str, progress: grouprad::refine::Progress| {
        // The scene's own error names the file and the cause; its chain would say the cause twice.
        let scene = Arc::new(load_scene_watched(spec, &mesh, progress).map_err(|e| e.to_string())?.0);
        let reference = kept_reference(&scene, cache.as_deref()).map(|(r, source)| (Arc::new(r), source));
        Ok(grouprad::viewer::Opened { scene, reference, groups: None, note: None })
    };
    let open = Arc::new(open);
    let opener: grouprad::viewer::Opener = open.clone();
    let (groups, reference) = (groups.cloned(), reference.map(std::path::Path::to_path_buf));
    if fixed {
        // The mesh as built is the scene: nothing to prepare, and what was asked for is checked
        // before the window opens.
        coarse.warnings.iter().for_each(|warning| eprintln!("warning: {warning}"));
        let scene = Arc::new(coarse);
        let groups = groups.map(|g| g.groups(&scene)).transpose()?;
        let reference = match &reference {
            Some(path) => Some((reference::Reference::load(path, &scene, None)?, path.display().to_string())),
            None => kept_reference(&scene, kept_in.as_deref()),
        };
        return grouprad::viewer::open_window(scene, groups, reference, opener, None)
            .map_err(|e| anyhow::anyhow!("the viewer failed: {e}"));
    }
    // The first scene as asked: its groups, and the reference named, if one was. What cannot be
    // used is said in the window; the scene, prepared at length, is kept.
    let first: grouprad::viewer::Opener = Arc::new(move |spec: &str, progress: grouprad::refine::Progress| {
        let mut opened = open(spec, progress)?;
        let mut notes = Vec::new();
        match groups.as_ref().map(|g| g.groups(&opened.scene)).transpose() {
            Ok(groups) => opened.groups = groups,
            Err(e) => notes.push(format!("no groups: {e}")),
        }
        if let Some(path) = &reference {
            match reference::Reference::load(path, &opened.scene, None) {
                Ok(made) => opened.reference = Some((Arc::new(made), path.display().to_string())),
                Err(e) => notes.push(format!("no reference: {e}")),
            }
        }
        opened.note = (!notes.is_empty()).then(|| notes.join("; "));
        Ok(opened)
    });
    // The window opens at once on the scene's mesh as built, shown while the mesh is prepared.
    grouprad::viewer::open_window(Arc::new(coarse), None, None, opener, Some((scene.to_string(), first)))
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
