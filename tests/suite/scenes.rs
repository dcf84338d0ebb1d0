//! The built-in scenes: their make-up, their validity, and their OBJ twins under `assets/`.

use std::path::Path;

use grouprad::scene::{self, MeshSettings, Scene, builtin};

fn built(name: &str) -> Scene {
    builtin::build(name, &MeshSettings::default()).expect("a built-in").expect("builds")
}

#[test]
fn desk_has_the_papers_keyboard_and_a_finely_meshed_monitor() {
    let scene = built("desk");
    let keyboard = scene.object(scene.object_by_name("keyboard").unwrap());
    let patches = &scene.patches[keyboard.patches.start as usize..keyboard.patches.end as usize];
    assert_eq!(patches.len(), 496);
    assert!(patches.iter().all(|p| p.is_quad()));
    // No vertex is shared across the keys' creases: 4 per quad, as in the paper (1984).
    let mut vertices: Vec<u32> = patches.iter().flat_map(|p| p.vertices().iter().map(|v| v.0)).collect();
    vertices.sort_unstable();
    vertices.dedup();
    assert_eq!(vertices.len(), 1984);

    let casing = scene.object(scene.object_by_name("monitor_casing").unwrap());
    assert!(casing.patch_count() > 300, "casing has {} patches", casing.patch_count());
    let screen = scene.object(scene.object_by_name("monitor_screen").unwrap());
    assert_eq!(screen.patch_count(), 1);
    assert_eq!(scene.emitters().count(), 1);
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
}

/// The office is four of the desk scene's workstations, each keyboard the desk's moved (the
/// same 496 quads of the same areas to round-off, in the same order), one plant of 1000 leaves and a lamp
/// over each row.
#[test]
fn the_office_is_four_desks_a_plant_and_two_lamps() {
    let office = built("office");
    let desk = built("desk");
    let areas = |scene: &Scene, name: &str| -> Vec<f32> {
        let object = scene.object(scene.object_by_name(name).unwrap_or_else(|| panic!("no {name}")));
        scene.patches[object.patches.start as usize..object.patches.end as usize].iter().map(|p| p.area).collect()
    };
    let keyboard = areas(&desk, "keyboard");
    for i in 1..=4 {
        let moved = areas(&office, &format!("keyboard_{i}"));
        assert_eq!(moved.len(), 496, "keyboard_{i}");
        // Moved up to 3.2 m, a 2 mm edge of a key is rounded to f32's 2.4e-7 there: 1e-4 of it.
        assert!(moved.iter().zip(&keyboard).all(|(a, b)| (a - b).abs() <= 1e-3 * b), "keyboard_{i}");
        for part in ["desk", "monitor_casing", "monitor_screen"] {
            assert!(office.object_by_name(&format!("{part}_{i}")).is_some(), "{part}_{i}");
        }
    }
    assert!(office.object_by_name("keyboard_5").is_none());
    assert_eq!(areas(&office, "leaves").len(), 2 * builtin::OFFICE_LEAVES);
    assert_eq!(office.emitters().count(), 2);
}

#[test]
fn every_built_in_is_a_valid_scene() {
    for name in builtin::NAMES {
        let scene = built(name);
        assert_eq!(scene.name, name);
        assert!(scene.emitters().count() > 0, "{name} has no light");
        for (i, p) in scene.patches.iter().enumerate() {
            assert!(p.area > 0.0 && p.area.is_finite(), "{name} patch {i} area {}", p.area);
            assert!((p.normal.length() - 1.0).abs() < 1e-5, "{name} patch {i} normal");
            assert!(p.reflectance.min_element() >= 0.0 && p.reflectance.max_element() < 1.0);
            assert!(p.emission.min_element() >= 0.0 && p.emission.is_finite());
            // The normal agrees with the winding of the corners.
            let c: Vec<_> = scene.corner_positions(grouprad::scene::PatchId(i as u32)).collect();
            let winding = (c[1] - c[0]).cross(c[2] - c[0]);
            assert!(winding.dot(p.normal) > 0.0, "{name} patch {i} winds against its normal");
        }
        // Objects cover the patches exactly, in order.
        let mut next = 0;
        for o in &scene.objects {
            assert_eq!(o.patches.start, next);
            next = o.patches.end;
        }
        assert_eq!(next as usize, scene.patches.len());
    }
}

#[test]
fn furnace_and_cie_emit_their_stated_power() {
    let furnace = built("furnace");
    assert!((furnace.emitted_power().x - 1.0).abs() < 1e-6);
    assert!((furnace.total_area() - 6.0).abs() < 1e-5);
    let cie = built("cie-5-8");
    assert!((cie.emitted_power().x - builtin::CIE_SOURCE_POWER as f64).abs() < 1e-3);
    let walls = cie.object(cie.object_by_name("cube").unwrap());
    let wall_area: f64 = walls.patch_ids().map(|id| cie.patch(id).area as f64).sum();
    assert!((wall_area - 96.0).abs() < 1e-4);
}

#[test]
fn max_edge_subdivides_to_the_bound_and_keeps_area() {
    let coarse = built("furnace");
    let fine = builtin::furnace(0.5, &MeshSettings { max_edge: Some(0.07), ..Default::default() }).unwrap();
    assert_eq!(fine.patches.len(), coarse.patches.len() * 9);
    assert!((fine.total_area() - coarse.total_area()).abs() < 1e-4);
    assert!((fine.emitted_power().x - 1.0).abs() < 1e-5);
    for id in fine.patch_ids() {
        let c: Vec<_> = fine.corner_positions(id).collect();
        for i in 0..c.len() {
            assert!(c[i].distance(c[(i + 1) % c.len()]) <= 0.07 + 1e-6);
        }
    }
}

fn assert_same_scene(a: &Scene, b: &Scene) {
    assert_eq!(a.patches.len(), b.patches.len());
    assert_eq!(a.vertices.len(), b.vertices.len());
    assert_eq!(a.objects.len(), b.objects.len());
    for (x, y) in a.objects.iter().zip(&b.objects) {
        assert_eq!((x.name.as_str(), x.patches.clone()), (y.name.as_str(), y.patches.clone()));
    }
    for (x, y) in a.patches.iter().zip(&b.patches) {
        assert_eq!(x, y);
    }
    for (x, y) in a.vertices.iter().zip(&b.vertices) {
        assert_eq!(x, y);
    }
    assert_eq!(a.camera, b.camera);
}

#[test]
fn export_then_load_gives_the_same_scene() {
    let dir = crate::common::scratch("roundtrip");
    for name in builtin::NAMES {
        let scene = built(name);
        let path = dir.join(format!("{name}.obj"));
        scene::obj::write(&scene, &path).unwrap();
        let loaded = scene::obj::load(&path, &MeshSettings::default()).unwrap();
        assert_same_scene(&scene, &loaded);
        assert!(loaded.warnings.is_empty(), "{name}: {:?}", loaded.warnings);
    }
}

#[test]
fn shipped_assets_are_what_export_writes() {
    let dir = crate::common::scratch("assets");
    let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
    for name in builtin::NAMES {
        let fresh = dir.join(format!("{name}.obj"));
        scene::obj::write(&built(name), &fresh).unwrap();
        for ext in ["obj", "mtl"] {
            let shipped = assets.join(format!("{name}.{ext}"));
            let shipped = std::fs::read(&shipped).unwrap_or_else(|e| panic!("{}: {e}", shipped.display()));
            let written = std::fs::read(fresh.with_extension(ext)).unwrap();
            assert!(
                shipped == written,
                "assets/{name}.{ext} differs from `grouprad export {name}`: run `grouprad export {name} assets/{name}.obj`"
            );
        }
    }
}

#[test]
fn the_shipped_desk_groups_are_the_keyboard_and_the_monitor_casing() {
    let scene = built("desk");
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/desk-groups.json");
    let groups = grouprad::solver::Groups::load(&path, &scene).unwrap();
    for (group, object) in groups.groups().iter().zip(["keyboard", "monitor_casing"]) {
        let object = scene.object(scene.object_by_name(object).unwrap());
        assert_eq!(group.patches, object.patch_ids().collect::<Vec<_>>());
    }
    assert_eq!(groups.len(), 2);
}
