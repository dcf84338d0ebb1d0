//! glTF in and out: exports read back as the same scene, transforms and materials as glTF
//! means them, bad files refused by name, and baked light that renders as the solve's picture.

use std::path::Path;

use glam::{DVec3, Vec3};
use grouprad::scene::{self, MeshSettings, Scene, builtin, gltf};

use crate::common::scratch;

/// Faces as the file gives them (the command line's `--fixed-mesh`).
fn fixed() -> MeshSettings {
    MeshSettings::default()
}

/// Every patch's corners, material and object name, in order.
fn patches(scene: &Scene) -> Vec<(Vec<Vec3>, Vec3, Vec3, String)> {
    scene
        .patches
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let corners = scene.corner_positions(scene::PatchId(i as u32)).map(|c| c + scene.origin).collect();
            (corners, p.reflectance, p.emission, scene.object(p.object).name.clone())
        })
        .collect()
}

#[test]
fn an_exported_scene_reads_back_as_the_same_patches_materials_and_camera() {
    let dir = scratch("gltf-round-trip");
    for name in ["cornell", "desk", "furnace"] {
        let built = builtin::build(name, &MeshSettings::default()).unwrap().unwrap();
        let path = dir.join(format!("{name}.glb"));
        gltf::write_glb(&built, None, &path).unwrap();
        let read = gltf::load(&path, &fixed()).unwrap();
        assert_eq!(read.patches.len(), built.patches.len(), "{name}");
        assert_eq!(read.quad_count(), built.quad_count(), "{name}: quads stay quads");
        assert_eq!(read.vertices.len(), built.vertices.len(), "{name}: welded alike");
        let (r, b) = (patches(&read), patches(&built));
        if let Some(i) = (0..r.len()).find(|&i| r[i] != b[i]) {
            panic!("{name}: patch {i} reads back as {:?}, was {:?}", r[i], b[i]);
        }
        let (a, b) = (read.camera, built.camera);
        assert!((a.eye - b.eye).length() < 1e-4 && (a.fov_y_degrees - b.fov_y_degrees).abs() < 1e-3, "{name}");
        let (da, db) = ((a.target - a.eye).normalize(), (b.target - b.eye).normalize());
        assert!(da.dot(db) > 0.999_999, "{name}: camera looks {da} against {db}");
        assert!(read.warnings.is_empty(), "{name}: {:?}", read.warnings);
    }
}

/// A glTF file of `json` with its buffer `bin` beside it.
fn write_gltf(dir: &Path, name: &str, json: serde_json::Value, bin: &[u8]) -> std::path::PathBuf {
    std::fs::write(dir.join(format!("{name}.bin")), bin).unwrap();
    let path = dir.join(format!("{name}.gltf"));
    std::fs::write(&path, serde_json::to_string_pretty(&json).unwrap()).unwrap();
    path
}

/// A unit square in the xy plane facing +z, as two triangles: positions then u16 indices.
fn square() -> Vec<u8> {
    let positions: [f32; 12] = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0, 0.0];
    let indices: [u16; 6] = [0, 1, 2, 0, 2, 3];
    let mut bin: Vec<u8> = positions.iter().flat_map(|f| f.to_le_bytes()).collect();
    bin.extend(indices.iter().flat_map(|i| i.to_le_bytes()));
    bin
}

/// The glTF of [`square`] under `nodes`, the mesh on node `mesh_node`, with `materials`.
fn square_gltf(
    name: &str,
    nodes: serde_json::Value,
    materials: serde_json::Value,
    index_count: u32,
) -> serde_json::Value {
    serde_json::json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": nodes,
        "meshes": [{"name": "square", "primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "material": 0}]}],
        "materials": materials,
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 0.0]},
            {"bufferView": 1, "componentType": 5123, "count": index_count, "type": "SCALAR"}
        ],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48}, {"buffer": 0, "byteOffset": 48, "byteLength": 12}],
        "buffers": [{"uri": format!("{name}.bin"), "byteLength": 60}]
    })
}

fn white() -> serde_json::Value {
    serde_json::json!([{"pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.5, 0.5, 1.0], "metallicFactor": 0.0}}])
}

#[test]
fn a_transform_hierarchy_places_the_mesh_and_a_mirror_keeps_its_front() {
    let dir = scratch("gltf-hierarchy");
    // The parent moves by (10, 0, 0) and doubles; the child turns 90 degrees about +y (its +z
    // to +x) and moves by (0, 1, 0) in the parent's frame, so by (0, 2, 0) in the world.
    let half = std::f32::consts::FRAC_1_SQRT_2;
    let nodes = serde_json::json!([
        {"name": "parent", "translation": [10.0, 0.0, 0.0], "scale": [2.0, 2.0, 2.0], "children": [1]},
        {"name": "child", "rotation": [0.0, half, 0.0, half], "translation": [0.0, 1.0, 0.0], "mesh": 0}
    ]);
    let path = write_gltf(&dir, "placed", square_gltf("placed", nodes, white(), 6), &square());
    let scene = gltf::load(&path, &fixed()).unwrap();
    // Triangles from elsewhere stay triangles: only grouprad's own files mark quads.
    assert_eq!(scene.patches.len(), 2);
    assert!(scene.patches.iter().all(|p| (p.normal - Vec3::X).length() < 1e-5), "faces +x");
    assert!((scene.total_area() - 4.0).abs() < 1e-4, "doubled: area {}", scene.total_area());
    let centre = scene.patches.iter().map(|p| p.centroid + scene.origin).sum::<Vec3>() / 2.0;
    // The square's centre (0.5, 0.5, 0) turns to (0, 0.5, -0.5), doubles and moves.
    assert!((centre - Vec3::new(10.0, 3.0, -1.0)).length() < 1e-4, "centre {centre}");
    assert_eq!(scene.object(scene.patches[0].object).name, "child", "the node names the object");

    // Mirrored in x, the square would face -z by its winding; glTF keeps its front facing as
    // the mirror image does: +z still.
    let nodes = serde_json::json!([{"name": "mirror", "scale": [-1.0, 1.0, 1.0], "mesh": 0}]);
    let path = write_gltf(&dir, "mirrored", square_gltf("mirrored", nodes, white(), 6), &square());
    let scene = gltf::load(&path, &fixed()).unwrap();
    assert!((scene.patches[0].normal - Vec3::Z).length() < 1e-5, "{}", scene.patches[0].normal);
}

#[test]
fn materials_give_reflectance_and_emission_and_one_warning_names_what_is_dropped() {
    let dir = scratch("gltf-materials");
    let materials = serde_json::json!([{
        "name": "hot metal",
        "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.4, 0.2, 1.0], "metallicFactor": 1.0},
        "emissiveFactor": [1.0, 0.5, 0.25],
        "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 4.0}}
    }]);
    let nodes = serde_json::json!([{"name": "lamp", "mesh": 0}]);
    let mut json = square_gltf("lamp", nodes, materials, 6);
    json["extensionsUsed"] = serde_json::json!(["KHR_materials_emissive_strength"]);
    let path = write_gltf(&dir, "lamp", json, &square());
    let scene = gltf::load(&path, &fixed()).unwrap();
    let patch = &scene.patches[0];
    assert_eq!(patch.reflectance, Vec3::new(0.8, 0.4, 0.2));
    assert_eq!(patch.emission, Vec3::new(4.0, 2.0, 1.0));
    let dropped: Vec<&String> = scene.warnings.iter().filter(|w| w.contains("keeps none of")).collect();
    assert_eq!(dropped.len(), 1, "{:?}", scene.warnings);
    assert!(dropped[0].contains("metal, read as diffuse ('hot metal')"), "{}", dropped[0]);

    // glTF's white is more than a diffuse surface reflects.
    let materials = serde_json::json!([{"name": "paper", "pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 0.0}}]);
    let path =
        write_gltf(&dir, "paper", square_gltf("paper", serde_json::json!([{"mesh": 0}]), materials, 6), &square());
    let scene = gltf::load(&path, &fixed()).unwrap();
    assert_eq!(scene.patches[0].reflectance, Vec3::splat(scene::MAX_REFLECTANCE));
    assert!(scene.warnings.iter().any(|w| w.contains("base colours above 0.95 ('paper'")), "{:?}", scene.warnings);
}

#[test]
fn bad_gltf_is_refused_naming_the_file_and_the_accessor_or_node() {
    let dir = scratch("gltf-bad");
    // An index past the four vertices.
    let mut bin = square();
    bin[48 + 4..48 + 6].copy_from_slice(&9u16.to_le_bytes());
    let path = write_gltf(&dir, "index", square_gltf("index", serde_json::json!([{"mesh": 0}]), white(), 6), &bin);
    let e = gltf::load(&path, &fixed()).unwrap_err().to_string();
    assert!(
        e.contains("index.gltf: node 'node 0', mesh 0 primitive 0: index accessor 1: index 9 past the 4 vertices"),
        "{e}"
    );
    // A vertex that is not a number.
    let mut bin = square();
    bin[4..8].copy_from_slice(&f32::NAN.to_le_bytes());
    let path =
        write_gltf(&dir, "nan", square_gltf("nan", serde_json::json!([{"name": "n", "mesh": 0}]), white(), 6), &bin);
    let e = gltf::load(&path, &fixed()).unwrap_err().to_string();
    assert!(e.contains("nan.gltf: node 'n', mesh 0 primitive 0: POSITION accessor 0: vertex 0 is not finite"), "{e}");
    // Five indices: not triangles.
    let path = write_gltf(&dir, "five", square_gltf("five", serde_json::json!([{"mesh": 0}]), white(), 5), &square());
    let e = gltf::load(&path, &fixed()).unwrap_err().to_string();
    assert!(e.contains("5 indices, not a whole number of triangles"), "{e}");
    // Not glTF at all, and a file that is not there.
    let junk = dir.join("junk.glb");
    std::fs::write(&junk, b"glTF but not really").unwrap();
    let e = gltf::load(&junk, &fixed()).unwrap_err().to_string();
    assert!(e.starts_with(&format!("{}: not a glTF file grouprad can read", junk.display())), "{e}");
    let e = scene::load(dir.join("none.glb").to_str().unwrap(), &fixed()).unwrap_err().to_string();
    assert!(e.contains("none.glb: cannot read"), "{e}");
}

/// The baked light of a solve of desk, read back and drawn by grouprad's ray caster, is the
/// solve's own picture.
#[test]
fn baked_light_read_back_renders_as_the_solves_picture() {
    let dir = scratch("gltf-baked");
    let (picture, baked, ply) = (dir.join("solve.png"), dir.join("baked.glb"), dir.join("baked.ply"));
    let path = |p: &Path| p.to_str().unwrap().to_owned();
    let args = ["solve", "desk", "--fixed-mesh", "--mode", "directed", "--max-iterations", "100", "--size", "160x120"];
    let run = |extra: &[&str]| {
        let all: Vec<&str> = args.iter().copied().chain(extra.iter().copied()).collect();
        assert_cmd::cargo::cargo_bin_cmd!("grouprad")
            .env("GROUPRAD_CACHE", std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("kept"))
            .args(&all)
            .assert()
            .success();
    };
    // An exposure under which only the light saturates: a vertex colour stops at 1 where the
    // picture clamps each pixel, so near a saturated vertex the two would differ.
    run(&["--image", &path(&picture), "--export", &path(&baked), "--exposure", "0.4"]);
    run(&["--export", &path(&ply)]);

    let (scene, colours) = gltf::load_baked(&baked, &fixed()).unwrap();
    let colours: Vec<DVec3> = colours.expect("every primitive has COLOR_0").iter().map(|c| c.as_dvec3()).collect();
    assert!(colours.iter().all(|c| c.min_element() >= 0.0 && c.max_element() <= 1.0));
    let bvh = grouprad::trace::SceneBvh::build(&scene);
    let drawn = grouprad::analysis::render::render(&scene, &bvh, &colours, &scene.camera, 160, 120).to_srgb8(1.0);
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&picture).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut solved = vec![0; reader.output_buffer_size().unwrap()];
    reader.next_frame(&mut solved).unwrap();
    assert_eq!(solved.len(), drawn.len());
    // Where the picture saturates, a vertex beyond white may stand behind it, which the baked
    // colours hold at white: there they can only be darker.
    for (i, (a, b)) in solved.chunks(3).zip(drawn.chunks(3)).enumerate() {
        let (x, y) = (i % 160, i / 160);
        if a.contains(&255) {
            assert!(a.iter().zip(b).all(|(a, b)| b <= a), "pixel ({x}, {y}): {b:?} baked against {a:?}");
        } else {
            assert!(a.iter().zip(b).all(|(a, b)| a.abs_diff(*b) <= 1), "pixel ({x}, {y}): {b:?} baked against {a:?}");
        }
    }
    assert!(solved.iter().filter(|&&v| v > 0 && v < 255).count() > solved.len() / 2, "a picture, not black or white");

    let text = std::fs::read_to_string(&ply).unwrap();
    let built = builtin::build("desk", &MeshSettings::default()).unwrap().unwrap();
    assert!(text.starts_with("ply\nformat ascii 1.0\n"));
    assert!(text.contains(&format!("element vertex {}\n", built.vertices.len())));
    assert!(text.contains(&format!("element face {}\n", built.patches.len())));
    let faces = text.lines().rev().take(built.patches.len());
    assert!(faces.zip(built.patches.iter().rev()).all(|(l, p)| l.starts_with(&format!("{} ", p.vertices().len()))));
}

/// A base colour texture counts by its mean linear colour, times the factor.
#[test]
fn a_base_colour_texture_counts_by_its_mean_linear_colour() {
    let dir = scratch("gltf-texture");
    // Two pixels: sRGB 255 and 0 in red, 128 in green, 0 in blue: linear means 0.5, 0.2158, 0.
    let mut png_bytes = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut png_bytes, 2, 1);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.write_header().unwrap().write_image_data(&[255, 128, 0, 0, 128, 0]).unwrap();
    }
    std::fs::write(dir.join("t.png"), &png_bytes).unwrap();
    let materials = serde_json::json!([{
        "name": "painted",
        "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.8, 0.8, 1.0], "metallicFactor": 0.0, "baseColorTexture": {"index": 0}}
    }]);
    let mut json = square_gltf("tex", serde_json::json!([{"mesh": 0}]), materials, 6);
    json["textures"] = serde_json::json!([{"source": 0}]);
    json["images"] = serde_json::json!([{"uri": "t.png"}]);
    let path = write_gltf(&dir, "tex", json, &square());
    let scene = gltf::load(&path, &fixed()).unwrap();
    let r = scene.patches[0].reflectance;
    let green = grouprad::colour::srgb_to_linear(128.0 / 255.0) * 0.8;
    assert!((r - Vec3::new(0.4, green, 0.0)).abs().max_element() < 1e-5, "{r}");
    assert!(
        scene.warnings.iter().any(|w| w.contains("the detail of textures (their mean colour is kept)")),
        "{:?}",
        scene.warnings
    );
}
