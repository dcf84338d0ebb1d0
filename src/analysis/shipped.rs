//! References kept with the project: the default method's reference of each small built-in
//! scene's default mesh (desk, cornell, the furnace, CIE 5.8), made by `grouprad reference NAME`
//! and built into the program, so that a solve or a pane of the viewer measures its error from
//! the first second on a fresh machine. A [`super::reference::Store`] falls back on them where
//! its folder keeps none. The plant's and the office's (15 and 27 MB) are left to be made.
//!
//! Each is named as the store names it, by a hash of its mesh and method: a change of a mesh
//! or of the default method leaves it unfound, and the test below fails until it is made again
//! (`grouprad reference NAME --cache assets/references`, then the old file removed).

/// The file name of each, as [`super::reference::Reference::cache_path`] names it, and its
/// text.
const SHIPPED: &[(&str, &[u8])] = &[
    (
        "desk-73b065f5374f24b4.reference.json",
        include_bytes!("../../assets/references/desk-73b065f5374f24b4.reference.json"),
    ),
    (
        "cornell-7e80dc2da300720c.reference.json",
        include_bytes!("../../assets/references/cornell-7e80dc2da300720c.reference.json"),
    ),
    (
        "furnace-063fc16e924866e0.reference.json",
        include_bytes!("../../assets/references/furnace-063fc16e924866e0.reference.json"),
    ),
    (
        "cie-5-8-28b35625f61cdda9.reference.json",
        include_bytes!("../../assets/references/cie-5-8-28b35625f61cdda9.reference.json"),
    ),
];

/// The text of the reference kept with the project under `file_name`, if there is one.
pub(super) fn find(file_name: &str) -> Option<&'static [u8]> {
    SHIPPED.iter().find(|(name, _)| *name == file_name).map(|(_, text)| *text)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::reference::{Method, Store};
    use crate::refine::RefineSettings;
    use crate::refine::kept::KeptMeshes;
    use crate::scene::MeshSettings;

    /// Each built-in scene kept with the project is found for its default mesh by the default
    /// method, from an empty folder, and fits that mesh: stale after a change of either, it
    /// fails here.
    #[test]
    fn each_kept_reference_fits_its_scene_today() {
        let empty = tempfile::tempdir().unwrap();
        let store = Store::new(Some(empty.path()));
        let meshes = KeptMeshes::new(Some(empty.path()));
        for (file, _) in SHIPPED {
            // Named as the store names it: the scene, a hyphen, the key.
            let name = file.rsplit_once('-').map(|(name, _)| name).expect("a scene's name and a key");
            let prepared = crate::prepare::prepare(
                name,
                &MeshSettings::default(),
                Some(&RefineSettings::default()),
                &meshes,
                false,
                &crate::refine::quietly,
            )
            .unwrap();
            let path = store.path(&prepared.scene, &Method::default());
            assert_eq!(
                path.file_name().unwrap().to_str(),
                Some(*file),
                "{name}: its mesh or the default method changed"
            );
            let (reference, label) = store.kept(&prepared.scene, &Method::default()).unwrap().expect("found");
            assert_eq!(reference.mesh_hash, prepared.scene.mesh_hash(), "{name}");
            assert!(label.to_string_lossy().contains("kept with grouprad"), "{}", label.display());
        }
    }
}
