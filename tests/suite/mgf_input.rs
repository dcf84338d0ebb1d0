//! MGF in: the hand-made cube room with its transforms, includes and primitives, a closed
//! room's energy balance in MGF's units, and bad files refused by line.

use std::path::Path;

use glam::Vec3;
use grouprad::scene::{MeshSettings, PatchId, Scene, mgf};

use crate::common::scratch;

fn cube() -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/mgf/cube.mgf");
    mgf::load(&path, &MeshSettings::default()).unwrap()
}

#[test]
fn the_cube_reads_with_its_transforms_includes_primitives_and_units() {
    let scene = cube();
    let names: Vec<&str> = scene.objects.iter().map(|o| o.name.as_str()).collect();
    assert_eq!(names, ["room", "light", "boxes", "ornament"]);
    // Three boxes of six faces: one included, two as an array of one include.
    let boxes = &scene.objects[2];
    assert_eq!(boxes.patch_count(), 18);
    // A sphere of 16 x 8 facets, an open cylinder of 16 and a disk of 16 sides in 14 triangles.
    assert_eq!(scene.objects[3].patch_count(), 128 + 16 + 14);
    // MGF's z up is y up here: the 4 m room spans y 0..4, and MGF's y runs along -z.
    let bounds = scene.bounds();
    assert!(
        (bounds.min - Vec3::new(0.0, 0.0, -4.0)).length() < 1e-5
            && (bounds.max - Vec3::splat(4.0).with_z(0.0)).length() < 1e-5
    );
    // The floor faces up into the room, the ceiling down.
    let room: Vec<Vec3> = scene.objects[0].patch_ids().map(|p| scene.patch(p).normal).collect();
    assert!((room[0] - Vec3::Y).length() < 1e-6 && (room[1] + Vec3::Y).length() < 1e-6, "{room:?}");
    // Neutral white at 0.6 is grey 0.6. The light's reflectance 0.5 and emittance 17 900 lm/m^2
    // (100 W/m^2 at 179 lm/W) share one warm colour (more red than blue): its emission is
    // exactly 200 times its reflectance.
    let wall = scene.patch(PatchId(0));
    assert!((wall.reflectance - Vec3::splat(0.6)).abs().max_element() < 2e-3, "{}", wall.reflectance);
    let light = scene.patch(scene.objects[1].patch_ids().next().unwrap());
    assert!(light.emission.x > light.emission.y && light.emission.y > light.emission.z, "{}", light.emission);
    assert!(
        (light.emission - 200.0 * light.reflectance).abs().max_element() < 1e-4,
        "{} {}",
        light.emission,
        light.reflectance
    );
    // The red box turned 20 degrees about MGF's z stands on the floor, its base facing down.
    let red: Vec<_> = boxes.patch_ids().take(6).map(|p| scene.patch(p)).collect();
    assert!(red.iter().any(|p| (p.normal + Vec3::Y).length() < 1e-5 && p.centroid.y.abs() < 1e-6));
    let turned = red.iter().filter(|p| p.normal.y.abs() < 1e-5).map(|p| (-p.normal.z).atan2(p.normal.x).to_degrees());
    assert!(turned.into_iter().any(|a| (a.rem_euclid(90.0) - 20.0).abs() < 1e-3));
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
}

/// A closed 1 m room of reflectance 0.5 everywhere, lit by 179 lm/m^2 (1 W/m^2) over 1 m^2:
/// converged, `sum B A = Phi / (1 - rho) = 2`.
#[test]
fn a_closed_mgf_room_balances_in_its_own_units() {
    let dir = scratch("mgf-furnace");
    let mut text = String::from("m grey =\n\tsides 1\n\tc\n\trd 0.5\nm lamp = grey\n\ted 179\n");
    for (i, [x, y, z]) in
        [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]].iter().enumerate()
    {
        text += &format!("v c{i} =\n\tp {x} {y} {z}\n");
    }
    text +=
        "m grey\nf c0 c1 c2 c3\nf c0 c4 c5 c1\nf c1 c5 c6 c2\nf c2 c6 c7 c3\nf c3 c7 c4 c0\nm lamp\nf c4 c7 c6 c5\n";
    let path = dir.join("furnace.mgf");
    std::fs::write(&path, text).unwrap();
    let scene = std::sync::Arc::new(mgf::load(&path, &MeshSettings::default()).unwrap());
    assert_eq!(scene.emitted_power().as_vec3(), Vec3::ONE);
    let settings = grouprad::solver::Settings { eps: 1e-4, ..grouprad::solver::Settings::default() };
    let mut solver = grouprad::solver::Solver::new(scene.clone(), settings).unwrap();
    assert_eq!(crate::common::run_checked(&mut solver), grouprad::solver::StopReason::Converged);
    let kept: f64 = solver.patch_radiosity().iter().zip(&scene.patches).map(|(b, p)| b.x * p.area as f64).sum();
    assert!((kept - 2.0).abs() < 2e-3, "sum B A = {kept}");
}

#[test]
fn bad_mgf_is_refused_naming_the_file_and_the_line() {
    let dir = scratch("mgf-bad");
    let cases = [
        ("v a =\n\tp 0 0 0\nf a b c\n", "3: vertex 'b' is not defined"),
        ("v a =\n\tp 0 zero 0\n", "2: 'zero' is not a number"),
        ("i missing.inc\n", "missing.inc: cannot read"),
        ("xf\n", "1: 'xf' ends a transform that was never begun"),
        ("v c =\n\tp 0 0 0\nring c 0 1\n", "3: a ring wants a normal on its centre vertex 'c'"),
        ("m x =\n\trd 1.5\n", "2: diffuse reflectance 1.5 is outside [0, 1]"),
        ("xf -t 1 2\n", "1: xf: '-t' wants 3 number(s) after it"),
        ("xf -a 100000 -a 100000\n", "1: xf: arrays of more than a million instances"),
        ("i self.mgf\n", "includes nest deeper than 32"),
    ];
    for (i, (text, message)) in cases.iter().enumerate() {
        let name = if text.contains("self.mgf") { "self.mgf".to_owned() } else { format!("case{i}.mgf") };
        let path = dir.join(&name);
        std::fs::write(&path, text).unwrap();
        let e = mgf::load(&path, &MeshSettings::default()).unwrap_err().to_string();
        assert!(e.contains(&format!("{name}:")) || e.contains("missing.inc"), "{e}");
        assert!(e.contains(message), "{text:?}: {e}");
    }
    // A statement of no MGF entity (a stray line, as some converted classics have) is passed
    // over and told of.
    let path = dir.join("stray.mgf");
    std::fs::write(&path, "v a =\n\tp 0 0 0\nv b =\n\tp 1 0 0\nv c =\n\tp 0 1 0\n/some/path.rad\nf a b c\n").unwrap();
    let scene = mgf::load(&path, &MeshSettings::default()).unwrap();
    assert_eq!(scene.patches.len(), 1);
    assert!(
        scene.warnings.iter().any(|w| w.contains("passed over 1 statement(s) of no MGF entity, the first")
            && w.contains("stray.mgf:7: '/some/path.rad'")),
        "{:?}",
        scene.warnings
    );
}

/// Refined, the cube room loses floor where things stand on it (the boxes' footprints, 0.64
/// and 0.36 m², and under the rug, 0.77 m²) and nothing else: its walls stay whole, and its
/// ceiling, one patch with the light hanging 1 cm under its middle, too (covered at its
/// centre, not near its corners).
#[test]
fn refining_the_cube_drops_floor_under_what_stands_on_it_and_keeps_the_ceiling_over_the_light() {
    let scene = cube();
    let bvh = grouprad::trace::SceneBvh::build(&scene);
    let (refined, report) =
        grouprad::refine::refine(&scene, &bvh, &Default::default(), &MeshSettings::default()).unwrap();
    let room = refined.object_by_name("room").unwrap();
    let area_facing = |facing: &dyn Fn(Vec3) -> bool| -> f64 {
        refined
            .object(room)
            .patch_ids()
            .map(|p| refined.patch(p))
            .filter(|p| facing(p.normal))
            .map(|p| p.area as f64)
            .sum()
    };
    let ceiling = area_facing(&|n| n.y < -0.5);
    let walls = area_facing(&|n| n.y.abs() < 0.5);
    let floor = area_facing(&|n| n.y > 0.5);
    assert!((ceiling - 16.0).abs() < 1e-3, "ceiling {ceiling} m^2 ({report})");
    assert!((walls - 64.0).abs() < 1e-3, "walls {walls} m^2");
    assert!(floor < 16.0 - 1.0 - 0.7 && floor > 16.0 - 1.0 - 0.77 - 0.5, "floor {floor} m^2");
}

/// The hand-made office: its objects and their primitives, the steel's specular part named as
/// dropped, and a solve of the closed room in which nothing escapes.
#[test]
fn the_office_reads_and_solves_closed() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/mgf/office.mgf");
    let scene = std::sync::Arc::new(mgf::load(&path, &MeshSettings::default()).unwrap());
    let counts: Vec<(&str, usize)> = scene.objects.iter().map(|o| (o.name.as_str(), o.patch_count())).collect();
    // The desk: a prism top of 6 faces and 2 x 2 legs of 16 facets each; the lamp a disk of 16
    // sides in 14 triangles.
    assert_eq!(counts, [("room", 6), ("window", 1), ("lamp", 14), ("desk", 6 + 4 * 16), ("chair", 6), ("cabinet", 6)]);
    assert!(scene.warnings.iter().any(|w| w.contains("specular reflection (rs)")), "{:?}", scene.warnings);
    // The window and the lamp light the room: the one faces in from its wall, the other down.
    let facing =
        |name: &str| scene.patch(scene.object(scene.object_by_name(name).unwrap()).patch_ids().next().unwrap()).normal;
    assert!((facing("window") - Vec3::X).length() < 1e-5, "{}", facing("window"));
    assert!((facing("lamp") + Vec3::Y).length() < 1e-5, "{}", facing("lamp"));
    // The lamp's 35 800 lm/m^2 are 200 W/m^2 at 179 lm/W in the colour of its reflectance 0.6;
    // the window's 3580 lm/m^2, 20 W/m^2 in the colour of its 0.1; they are all that emits.
    let lamp = scene.patch(scene.object(scene.object_by_name("lamp").unwrap()).patch_ids().next().unwrap());
    let window = scene.patch(scene.object(scene.object_by_name("window").unwrap()).patch_ids().next().unwrap());
    assert!((lamp.emission - lamp.reflectance * (200.0 / 0.6)).abs().max_element() < 1e-3, "{}", lamp.emission);
    assert!((window.emission - window.reflectance * 200.0).abs().max_element() < 1e-3, "{}", window.emission);
    let lit = |name: &str| -> glam::DVec3 {
        let object = scene.object(scene.object_by_name(name).unwrap());
        object.patch_ids().map(|p| scene.patch(p)).map(|p| p.emission.as_dvec3() * p.area as f64).sum()
    };
    assert!((scene.emitted_power() - lit("lamp") - lit("window")).abs().max_element() < 1e-9);
    let settings = grouprad::solver::Settings { eps: 0.02, ..grouprad::solver::Settings::preview() };
    let mut solver = grouprad::solver::Solver::new(scene, settings).unwrap();
    assert_eq!(crate::common::run_checked(&mut solver), grouprad::solver::StopReason::Converged);
    assert_eq!(solver.power().escaped, glam::DVec3::ZERO, "a closed room lets nothing out");
}

/// A prism placed through a mirror is the mirror image of the prism: it rises where it did, its
/// faces still pointing out.
#[test]
fn a_mirrored_prism_rises_where_it_did_and_faces_out() {
    let dir = scratch("mgf-mirror");
    let boxes = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/mgf/box.inc");
    std::fs::copy(&boxes, dir.join("box.inc")).unwrap();
    for transform in ["-t 1 1 0", "-mx -t 1 1 0", "-my -rz 30"] {
        let path = dir.join("mirror.mgf");
        std::fs::write(&path, format!("m w =\n\tsides 1\n\tc\n\trd 0.5\n\ted 1\ni box.inc {transform}\n")).unwrap();
        let scene = mgf::load(&path, &MeshSettings::default()).unwrap();
        assert_eq!(scene.patches.len(), 6);
        // It rises from MGF's z = 0 to 1 (y here) whichever way it was turned or mirrored.
        let bounds = scene.bounds();
        assert!(
            bounds.min.y.abs() < 1e-5 && (bounds.max.y - 1.0).abs() < 1e-5,
            "{transform}: y {} to {}",
            bounds.min.y,
            bounds.max.y
        );
        let centre = scene.patches.iter().map(|p| p.centroid).sum::<Vec3>() / 6.0;
        for p in &scene.patches {
            assert!(p.normal.dot(p.centroid - centre) > 0.0, "{transform}: a face points in");
        }
    }
}
