//! Bad input never panics: generated OBJ and MTL text, damaged OBJ and glTF exports and generated groups
//! files either load into a valid scene (or groups) or are refused with an error naming the
//! file. The property tests run a fixed number of cases from a fixed seed, so CI spends a
//! bounded time on them and a failure is repeatable.

use std::path::Path;

use crate::common::scratch;
use grouprad::scene::{self, MeshSettings, Scene, SceneError};
use grouprad::solver::{GroupError, Groups};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

fn config(cases: u32) -> Config {
    Config { cases, rng_seed: RngSeed::Fixed(20261214), failure_persistence: None, ..Config::default() }
}

/// What a loaded scene must be, whatever the file: finite, positive areas, unit normals,
/// reflectance in [0, 1), finite non-negative emission, valid indices.
fn assert_valid(scene: &Scene) {
    assert!(!scene.patches.is_empty());
    for (i, p) in scene.patches.iter().enumerate() {
        assert!(p.area.is_finite() && p.area > 0.0, "patch {i} area {}", p.area);
        assert!((p.normal.length() - 1.0).abs() < 1e-3, "patch {i} normal {}", p.normal);
        assert!(p.reflectance.cmpge(glam::Vec3::ZERO).all() && p.reflectance.cmplt(glam::Vec3::ONE).all());
        assert!(p.emission.is_finite() && p.emission.cmpge(glam::Vec3::ZERO).all());
        assert!(p.vertices().iter().all(|v| v.index() < scene.vertices.len()));
        assert!(p.object.index() < scene.objects.len());
    }
    assert!(scene.vertices.iter().all(|v| v.position.is_finite()));
}

/// Loads `obj` (with `mtl` beside it as `m.mtl`), and checks the outcome: a valid scene or an
/// error that names the file.
fn load_checked(dir: &Path, obj: &[u8], mtl: &[u8]) -> Result<Scene, SceneError> {
    let path = dir.join("case.obj");
    std::fs::write(&path, obj).unwrap();
    std::fs::write(dir.join("m.mtl"), mtl).unwrap();
    let result = scene::obj::load(&path, &MeshSettings::default());
    match &result {
        Ok(scene) => assert_valid(scene),
        Err(e) => {
            assert!(e.to_string().contains(&path.display().to_string()) || e.to_string().contains("m.mtl"), "{e}")
        }
    }
    result
}

fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        6 => (-10.0f32..10.0).prop_map(|x| x.to_string()),
        1 => prop::sample::select(vec!["nan", "inf", "-inf", "1e39", "-0", "1e-45", "3.4e38", "0x10", "", "1.5.2"])
            .prop_map(String::from),
    ]
}

fn index() -> impl Strategy<Value = String> {
    prop_oneof![
        8 => (1i64..12).prop_map(|i| i.to_string()),
        1 => (-12i64..0).prop_map(|i| i.to_string()),
        1 => prop::sample::select(vec!["0", "99999999999999999999", "4294967297", "-4294967297", "1/2/3", "2//1", "x"])
            .prop_map(String::from),
    ]
}

fn obj_line() -> impl Strategy<Value = String> {
    prop_oneof![
        6 => (number(), number(), number()).prop_map(|(x, y, z)| format!("v {x} {y} {z}")),
        4 => prop::collection::vec(index(), 1..6).prop_map(|i| format!("f {}", i.join(" "))),
        1 => (0..4u8).prop_map(|m| format!("usemtl m{m}")),
        1 => Just("mtllib m.mtl".to_string()),
        1 => "[a-z]{0,6}".prop_map(|n| format!("o {n}")),
        1 => "[a-z]{0,6}".prop_map(|n| format!("g {n}")),
        1 => (number(), number(), number()).prop_map(|(x, y, z)| format!("vn {x} {y} {z}")),
        1 => "[ -~]{0,20}",
    ]
}

fn mtl_line() -> impl Strategy<Value = String> {
    prop_oneof![
        2 => (0..4u8).prop_map(|m| format!("newmtl m{m}")),
        3 => (number(), number(), number()).prop_map(|(r, g, b)| format!("Kd {r} {g} {b}")),
        2 => (number(), number(), number()).prop_map(|(r, g, b)| format!("Ke {r} {g} {b}")),
        1 => "[ -~]{0,20}",
    ]
}

/// Damage done to generated text: none, cut short, or a byte that is not UTF-8.
fn damage(text: String, cut: usize, kind: u8) -> Vec<u8> {
    let mut bytes = text.into_bytes();
    match kind {
        0 => {}
        1 => bytes.truncate(cut % (bytes.len() + 1)),
        _ => {
            let at = cut % (bytes.len() + 1);
            bytes.insert(at, 0xff);
        }
    }
    bytes
}

proptest! {
    #![proptest_config(config(256))]

    #[test]
    fn generated_obj_and_mtl_text_loads_or_is_refused(
        obj in prop::collection::vec(obj_line(), 0..24),
        mtl in prop::collection::vec(mtl_line(), 0..8),
        cut in 0usize..2000,
        kind in 0u8..4,
    ) {
        let dir = scratch("generated");
        let obj = damage(obj.join("\n"), cut, kind);
        let _ = load_checked(&dir, &obj, mtl.join("\n").as_bytes());
    }
}

/// A real export cut short at every 61st byte: each prefix loads into a valid scene or is
/// refused with an error naming the file; none panics.
#[test]
fn a_truncated_export_loads_or_names_its_line() {
    let dir = scratch("truncated");
    let cornell = scene::load("cornell", &MeshSettings::default()).unwrap();
    let path = dir.join("full.obj");
    scene::obj::write(&cornell, &path).unwrap();
    let text = std::fs::read(&path).unwrap();
    let mtl = std::fs::read(path.with_extension("mtl")).unwrap();
    let (mut loaded, mut refused) = (0, 0);
    // The cut files name `full.mtl`, which stays whole beside them.
    std::fs::write(dir.join("full.mtl"), &mtl).unwrap();
    for cut in (0..text.len()).step_by(61) {
        let case = dir.join("case.obj");
        std::fs::write(&case, &text[..cut]).unwrap();
        match scene::obj::load(&case, &MeshSettings::default()) {
            Ok(scene) => {
                assert_valid(&scene);
                loaded += 1;
            }
            Err(e) => {
                assert!(e.to_string().starts_with(&case.display().to_string()), "{e}");
                refused += 1;
            }
        }
    }
    println!("{loaded} prefixes loaded, {refused} refused");
    assert!(loaded > 0 && refused > 0);
}

#[test]
fn huge_indices_and_bytes_that_are_not_utf8_are_named() {
    let dir = scratch("named");
    let huge = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999\n";
    let error = load_checked(&dir, huge, b"").unwrap_err().to_string();
    assert!(error.ends_with("case.obj:4: face vertex '99999999999999999999' is not an index"), "{error}");
    let wide = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4294967297\n";
    let error = load_checked(&dir, wide, b"").unwrap_err().to_string();
    assert!(
        error.ends_with("case.obj:4: face refers to vertex 4294967297, but 3 vertices are defined before it"),
        "{error}"
    );
    let binary = b"v 0 0 0\nv 1 0 0\nv 0 1 \xff\xfe 0\nf 1 2 3\n";
    let error = load_checked(&dir, binary, b"").unwrap_err().to_string();
    assert!(error.ends_with("case.obj:3: not valid UTF-8 text"), "{error}");
}

/// A groups file in JSON: a scene name, a patch count and groups of patch ids.
fn groups_json() -> impl Strategy<Value = String> {
    let ids =
        prop::collection::vec(prop_oneof![8 => 0u64..200, 1 => Just(u32::MAX as u64), 1 => Just(1u64 << 40)], 0..6);
    let group = ("[a-z]{0,4}", ids).prop_map(|(name, ids)| {
        let ids: Vec<String> = ids.iter().map(u64::to_string).collect();
        format!(r#"{{"name": "{name}", "patches": [{}]}}"#, ids.join(", "))
    });
    (
        prop::sample::select(vec!["cornell", "desk"]),
        prop::sample::select(vec![899usize, 898, 0]),
        prop::collection::vec(group, 0..4),
    )
        .prop_map(|(scene, count, groups)| {
            format!(r#"{{"scene": "{scene}", "patch_count": {count}, "groups": [{}]}}"#, groups.join(", "))
        })
}

proptest! {
    #![proptest_config(config(256))]

    #[test]
    fn generated_groups_files_load_only_when_valid(json in groups_json(), cut in 0usize..400, kind in 0u8..4) {
        let dir = scratch("groups");
        let cornell = scene::load("cornell", &MeshSettings::default()).unwrap();
        let path = dir.join("groups.json");
        std::fs::write(&path, damage(json, cut, kind)).unwrap();
        match Groups::load(&path, &cornell) {
            Ok(groups) => {
                let mut seen = std::collections::BTreeSet::new();
                for g in groups.groups() {
                    prop_assert!(!g.patches.is_empty());
                    for p in &g.patches {
                        prop_assert!(p.index() < cornell.patches.len() && seen.insert(*p));
                    }
                }
            }
            Err(e) => {
                let named = matches!(e, GroupError::Io { .. } | GroupError::Parse { .. } | GroupError::OtherScene { .. });
                prop_assert!(named == e.to_string().starts_with(&path.display().to_string()), "{}", e);
            }
        }
    }
}

/// A groups file naming a patch the scene does not have is refused, and the groups in use
/// (here: the file already on disk) are left as they were.
#[test]
fn a_groups_file_naming_missing_patches_is_refused_and_changes_nothing() {
    let dir = scratch("missing");
    let cornell = scene::load("cornell", &MeshSettings::default()).unwrap();
    let path = dir.join("groups.json");
    let text = r#"{"scene": "cornell", "patch_count": 899, "groups": [{"name": "blocks", "patches": [3, 899]}]}"#;
    std::fs::write(&path, text).unwrap();
    let error = Groups::load(&path, &cornell).unwrap_err();
    assert_eq!(error.to_string(), "group 'blocks' names patch 899, but the scene has 899 patches (0 to 898)");
    assert_eq!(std::fs::read_to_string(&path).unwrap(), text);
}

/// Saving over a file is atomic: when the write fails part-way (here the temporary file
/// cannot be made, a folder being in its place), the old file is whole and nothing is left
/// behind; for groups files and for reference files alike.
#[test]
fn a_failed_save_leaves_the_old_file_whole() {
    let dir = scratch("atomic");
    let cornell = scene::load("cornell", &MeshSettings::default()).unwrap();
    let path = dir.join("groups.json");
    Groups::by_object(&cornell).save(&path, &cornell).unwrap();
    let old = std::fs::read(&path).unwrap();
    let blocker = dir.join(format!(".groups.json.{}.tmp", std::process::id()));
    std::fs::create_dir_all(&blocker).unwrap();
    assert!(Groups::none(&cornell).save(&path, &cornell).is_err());
    assert_eq!(std::fs::read(&path).unwrap(), old, "the old groups file changed");
    std::fs::remove_dir(&blocker).unwrap();
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1, "something was left behind");

    let path = dir.join("reference.json");
    std::fs::write(&path, b"old reference").unwrap();
    std::fs::create_dir_all(dir.join(format!(".reference.json.{}.tmp", std::process::id()))).unwrap();
    let scene = std::sync::Arc::new(grouprad::scene::builtin::furnace(0.5, &MeshSettings::default()).unwrap());
    let bvh = std::sync::Arc::new(grouprad::trace::SceneBvh::build(&scene));
    let method = grouprad::analysis::reference::Method::Directed(grouprad::analysis::reference::DirectedMethod {
        delta_areas: 1,
        emitter_delta_areas: 1,
        eps: 0.5,
        max_seconds: None,
        seed: 1,
    });
    let reference = grouprad::analysis::reference::Reference::compute(scene, bvh, &method, |_, _| {}).unwrap();
    let error = reference.save(&path).unwrap_err();
    assert!(error.to_string().starts_with(&format!("{}: cannot write", path.display())), "{error}");
    assert_eq!(std::fs::read(&path).unwrap(), b"old reference");
}

/// A glTF export of cornell with bytes changed: `count` bytes from `at` set to `value`, or the
/// file cut at `at`.
fn damaged_glb(glb: &[u8], at: usize, count: usize, value: u8, cut: bool) -> Vec<u8> {
    let at = at % glb.len();
    if cut {
        return glb[..at].to_vec();
    }
    let mut bytes = glb.to_vec();
    for b in bytes.iter_mut().skip(at).take(count) {
        *b = value;
    }
    bytes
}

proptest! {
    #![proptest_config(config(256))]

    /// Damaged anywhere (its JSON, its binary chunk of positions and indices, or cut short), a
    /// glTF file loads into a valid scene or is refused with an error naming it.
    #[test]
    fn a_damaged_gltf_export_loads_or_is_refused(at in 0usize..1 << 20, count in 1usize..16, value: u8, cut: bool) {
        let dir = scratch("damaged-gltf");
        let cornell = scene::load("cornell", &MeshSettings::default()).unwrap();
        let glb = scene::gltf::glb(&cornell, None);
        // Half the cases in the JSON chunk, which is where the structure is.
        let json_length = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
        let at = if at % 2 == 0 { 20 + at / 2 % json_length } else { at };
        let path = dir.join("case.glb");
        std::fs::write(&path, damaged_glb(&glb, at, count, value, cut)).unwrap();
        match scene::gltf::load(&path, &MeshSettings::default()) {
            Ok(scene) => assert_valid(&scene),
            Err(e) => prop_assert!(e.to_string().starts_with(&path.display().to_string()), "{}", e),
        }
    }
}

/// A finite coordinate too large for the areas it makes: refused by name, not a patch of
/// infinite area.
#[test]
fn a_vertex_too_far_out_for_single_precision_is_refused() {
    let dir = scratch("far");
    let path = dir.join("far.obj");
    std::fs::write(&path, "v 0 0 0\nv 1e30 0 0\nv 0 0 1e30\nf 1 3 2\n").unwrap();
    let e = scene::obj::load(&path, &MeshSettings::default()).unwrap_err().to_string();
    assert!(e.starts_with(&format!("{}: a vertex at (0.0 0.0 1e30) lies beyond 1e15", path.display())), "{e}");
}

/// A line of MGF from the subset grouprad reads, with names and numbers that may not fit.
fn mgf_line() -> impl Strategy<Value = String> {
    let v = || (0u8..6).prop_map(|i| format!("v{i}"));
    prop_oneof![
        v().prop_map(|n| format!("v {n} =")),
        (number(), number(), number()).prop_map(|(x, y, z)| format!("\tp {x} {y} {z}")),
        (number(), number(), number()).prop_map(|(x, y, z)| format!("\tn {x} {y} {z}")),
        prop::collection::vec(v(), 0..6).prop_map(|vs| format!("f {}", vs.join(" "))),
        (0u8..3).prop_map(|i| format!("m m{i} =")),
        (0u8..3).prop_map(|i| format!("m m{i}")),
        number().prop_map(|r| format!("\trd {r}")),
        number().prop_map(|e| format!("\ted {e}")),
        Just("\tsides 1".to_owned()),
        Just("c".to_owned()),
        (number(), number()).prop_map(|(x, y)| format!("\tcxy {x} {y}")),
        Just("o part".to_owned()),
        Just("o".to_owned()),
        (number(), number(), number()).prop_map(|(x, y, z)| format!("xf -t {x} {y} {z} -rz 30")),
        number().prop_map(|s| format!("xf -s {s} -mx -a 3 -t 1 0 0")),
        Just("xf".to_owned()),
        (v(), number()).prop_map(|(c, r)| format!("sph {c} {r}")),
        (v(), number(), v()).prop_map(|(a, r, b)| format!("cyl {a} {r} {b}")),
        (v(), number(), v(), number()).prop_map(|(a, r, b, q)| format!("cone {a} {r} {b} {q}")),
        (v(), number(), number()).prop_map(|(c, a, b)| format!("ring {c} {a} {b}")),
        (v(), v(), v(), number()).prop_map(|(a, b, c, l)| format!("prism {a} {b} {c} {l}")),
        Just("i missing.inc".to_owned()),
    ]
}

proptest! {
    #![proptest_config(config(256))]

    /// Generated MGF loads into a valid scene or is refused with an error naming the file.
    #[test]
    fn generated_mgf_loads_or_is_refused(lines in prop::collection::vec(mgf_line(), 0..40), cut in 0usize..2000, kind in 0u8..4) {
        let dir = scratch("generated-mgf");
        let path = dir.join("case.mgf");
        std::fs::write(&path, damage(lines.join("\n"), cut, kind)).unwrap();
        match scene::mgf::load(&path, &MeshSettings::default()) {
            Ok(scene) => assert_valid(&scene),
            Err(e) => prop_assert!(e.to_string().contains("case.mgf") || e.to_string().contains("missing.inc"), "{}", e),
        }
    }
}

/// A file named inside another that cannot be read is named, with the line or field that
/// names it: an MGF include (an error, at the including line), an OBJ's material library (a
/// warning at its `mtllib` line: the faces are grey), a glTF buffer or image (an error naming
/// the field).
#[test]
fn a_file_named_inside_another_is_named_with_what_named_it() {
    let dir = scratch("nested");
    let mgf = dir.join("room.mgf");
    std::fs::write(&mgf, "# a room\ni walls.mgf\n").unwrap();
    let e = scene::mgf::load(&mgf, &MeshSettings::default()).unwrap_err().to_string();
    assert!(e.starts_with(&format!("{}:2: in the file it includes: ", mgf.display())), "{e}");
    assert!(e.contains("walls.mgf: cannot read"), "{e}");

    let obj = dir.join("tri.obj");
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nmtllib gone.mtl\nf 1 2 3\n").unwrap();
    let scene = scene::obj::load(&obj, &MeshSettings::default()).unwrap();
    let warning = scene.warnings.iter().find(|w| w.contains("gone.mtl")).expect("a warning");
    assert!(warning.starts_with(&format!("{}:4: material library ", obj.display())), "{warning}");

    let gltf = dir.join("tri.gltf");
    let document = |buffer: &str, image: &str| {
        format!(
            r#"{{"asset":{{"version":"2.0"}},"buffers":[{{"uri":"{buffer}","byteLength":36}}],
            "bufferViews":[{{"buffer":0,"byteLength":36}}],
            "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","max":[1,1,0],"min":[0,0,0]}}],
            "images":[{{"uri":"{image}"}}],
            "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],"nodes":[{{"mesh":0}}],"scenes":[{{"nodes":[0]}}],"scene":0}}"#
        )
    };
    std::fs::write(&gltf, document("tri%20data.bin", "wood.png")).unwrap();
    let e = scene::gltf::load(&gltf, &MeshSettings::default()).unwrap_err().to_string();
    let named = dir.join("tri data.bin");
    assert!(e.contains(&format!("buffers[0].uri names {}, which cannot be read", named.display())), "{e}");
    std::fs::write(&named, [0u8; 36]).unwrap();
    let e = scene::gltf::load(&gltf, &MeshSettings::default()).unwrap_err().to_string();
    assert!(e.contains("images[0].uri names") && e.contains("wood.png, which cannot be read"), "{e}");
}
