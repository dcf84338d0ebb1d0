//! OBJ/MTL input: what is read, and a clear error or warning for each kind of bad input.

use std::path::PathBuf;

use crate::common::{Scratch, scratch};
use grouprad::scene::{self, MeshSettings, Scene, SceneError};

/// A scratch folder of files for one test.
struct Files(Scratch);

impl Files {
    fn new(test: &str) -> Files {
        Files(scratch(&format!("obj-{test}")))
    }

    fn write(&self, name: &str, contents: impl AsRef<[u8]>) -> PathBuf {
        let path = self.0.join(name);
        std::fs::write(&path, contents).unwrap();
        path
    }

    fn load(&self, obj: &str) -> Result<Scene, SceneError> {
        scene::obj::load(&self.0.join(obj), &MeshSettings::default())
    }
}

const MTL: &str = "newmtl white\nKd 0.7 0.7 0.7\nnewmtl lamp\nKd 0.5 0.5 0.5\nKe 10 10 10\n";

/// A unit square lit by a small square lamp above it.
const OBJ: &str = "mtllib m.mtl\no floor\nusemtl white\nv 0 0 0\nv 1 0 0\nv 1 0 1\nv 0 0 1\nf 1 4 3 2\n\
o lamp\nusemtl lamp\nv 0.4 1 0.4\nv 0.6 1 0.4\nv 0.6 1 0.6\nv 0.4 1 0.6\nf 5 6 7 8\n";

#[test]
fn reads_objects_materials_and_quads() {
    let f = Files::new("good");
    f.write("m.mtl", MTL);
    f.write("s.obj", OBJ);
    let scene = f.load("s.obj").unwrap();
    assert_eq!(scene.patches.len(), 2);
    assert_eq!(scene.quad_count(), 2);
    assert_eq!(scene.objects.iter().map(|o| o.name.as_str()).collect::<Vec<_>>(), ["floor", "lamp"]);
    let floor = &scene.patches[0];
    assert_eq!(floor.reflectance, glam::Vec3::splat(0.7));
    assert!((floor.normal - glam::Vec3::Y).length() < 1e-6);
    let lamp = &scene.patches[1];
    assert_eq!(lamp.emission, glam::Vec3::splat(10.0));
    assert!((lamp.normal + glam::Vec3::Y).length() < 1e-6);
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
}

#[test]
fn polygons_are_triangulated_and_warped_quads_split() {
    let f = Files::new("poly");
    f.write("m.mtl", MTL);
    // An L-shaped hexagon (4 triangles), and a quad with one corner lifted (2 triangles).
    f.write(
        "s.obj",
        "mtllib m.mtl\nusemtl lamp\nv 0 0 0\nv 2 0 0\nv 2 1 0\nv 1 1 0\nv 1 2 0\nv 0 2 0\nf 1 2 3 4 5 6\n\
         v 0 0 1\nv 1 0 1\nv 1 1 1.5\nv 0 1 1\nf 7 8 9 10\n",
    );
    let scene = f.load("s.obj").unwrap();
    assert_eq!(scene.patches.len(), 6);
    assert_eq!(scene.quad_count(), 0);
    let area: f64 = scene.patches[..4].iter().map(|p| p.area as f64).sum();
    assert!((area - 3.0).abs() < 1e-6);
    assert!(scene.warnings.iter().any(|w| w.contains("not planar")), "{:?}", scene.warnings);
}

fn message(result: Result<Scene, SceneError>) -> String {
    match result {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_nan_vertex_is_named_with_its_line() {
    let f = Files::new("nan");
    f.write("m.mtl", MTL);
    let path = f.write("s.obj", "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 1 nan 1\nf 1 2 3\n");
    let m = message(f.load("s.obj"));
    assert_eq!(m, format!("{}:4: vertex 3 has a non-finite coordinate (1 nan 1)", path.display()));
    f.write("inf.obj", "v 0 0 0\nv inf 0 0\nv 1 0 1\nf 1 2 3\n");
    assert!(message(f.load("inf.obj")).contains("inf.obj:2: vertex 2 has a non-finite coordinate"));
}

#[test]
fn reflectance_outside_the_unit_interval_is_named_with_its_material() {
    let f = Files::new("rho");
    let mtl = f.write("m.mtl", "newmtl hot\nKd 1.5 0.2 0.2\n");
    f.write("s.obj", "mtllib m.mtl\nusemtl hot\nv 0 0 0\nv 1 0 0\nv 1 0 1\nf 1 3 2\n");
    assert_eq!(
        message(f.load("s.obj")),
        format!("{}: material 'hot': reflectance Kd 1.5 0.2 0.2 is outside [0, 1)", mtl.display())
    );
    f.write("m.mtl", "newmtl one\nKd 1 1 1\n");
    f.write("t.obj", "mtllib m.mtl\nusemtl one\nv 0 0 0\nv 1 0 0\nv 1 0 1\nf 1 3 2\n");
    assert!(message(f.load("t.obj")).contains("material 'one': reflectance Kd 1 1 1 is outside [0, 1)"));
    f.write("m.mtl", "newmtl neg\nKd 0.5 0.5 0.5\nKe -1 0 0\n");
    f.write("u.obj", "mtllib m.mtl\nusemtl neg\nv 0 0 0\nv 1 0 0\nv 1 0 1\nf 1 3 2\n");
    assert!(message(f.load("u.obj")).contains("material 'neg': emission Ke -1 0 0 must be finite and not negative"));
}

#[test]
fn missing_and_unreadable_files_are_named() {
    let f = Files::new("missing");
    let m = message(f.load("nope.obj"));
    assert!(m.contains("nope.obj: cannot read"), "{m}");
    let path = f.write("bin.obj", b"v 0 0 0\nv 1 0 0\nv 1 \xff\xfe 1\n".as_slice());
    assert_eq!(message(f.load("bin.obj")), format!("{}:3: not valid UTF-8 text", path.display()));
}

#[test]
fn malformed_lines_are_named() {
    let f = Files::new("malformed");
    f.write("a.obj", "v 0 0 0\nv 1 zero 0\n");
    assert!(message(f.load("a.obj")).ends_with("a.obj:2: vertex 2: 'zero' is not a number"));
    f.write("b.obj", "v 0 0 0\nv 1 0 0\nv 1 0 1\nf 1 2 9\n");
    assert!(
        message(f.load("b.obj")).ends_with("b.obj:4: face refers to vertex 9, but 3 vertices are defined before it")
    );
    f.write("c.obj", "v 0 0 0\nv 1 0 0\nv 1 0 1\nf 1 2 99999999999999999999999\n");
    assert!(message(f.load("c.obj")).contains("c.obj:4: face vertex '99999999999999999999999' is not an index"));
    f.write("d.obj", "v 0 0 0\nv 1 0 0\nf 1 2\n");
    assert!(message(f.load("d.obj")).contains("d.obj:3: a face needs at least 3 vertices"));
    f.write("e.obj", "v 0 0\n");
    assert!(message(f.load("e.obj")).contains("e.obj:1: vertex 1 has 2 coordinates"));
    f.write("g.obj", "v 0 0 0\nv 1 0 0\nv 1 0 1\nf -1 -2 -4\n");
    assert!(message(f.load("g.obj")).contains("g.obj:4: face refers to vertex -4"));
}

#[test]
fn an_empty_scene_is_an_error() {
    let f = Files::new("empty");
    let path = f.write("e.obj", "# nothing here\n");
    assert_eq!(message(f.load("e.obj")), format!("{}: the scene has no faces with area", path.display()));
    f.write("flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n");
    assert!(message(f.load("flat.obj")).contains("flat.obj: the scene has no faces with area"));
}

#[test]
fn degenerate_faces_missing_mtl_and_darkness_are_warnings() {
    let f = Files::new("warn");
    f.write("s.obj", "mtllib gone.mtl\nusemtl white\nv 0 0 0\nv 1 0 0\nv 1 0 1\nv 2 0 0\nf 1 3 2\nf 1 2 4\nf 1 1 2\n");
    let scene = f.load("s.obj").unwrap();
    assert_eq!(scene.patches.len(), 1);
    assert_eq!(scene.patches[0].reflectance, glam::Vec3::splat(scene::obj::DEFAULT_REFLECTANCE));
    let w = scene.warnings.join("\n");
    assert!(w.contains("dropped 2 degenerate (zero-area) face(s)"), "{w}");
    assert!(w.contains("s.obj:1: material library ") && w.contains("gone.mtl: cannot read"), "{w}");
    assert!(w.contains("no emitter"), "{w}");
}

#[test]
fn unknown_scene_names_list_the_built_ins() {
    let m = scene::load("nosuchscene", &MeshSettings::default()).unwrap_err().to_string();
    assert!(m.contains("unknown scene 'nosuchscene'") && m.contains("desk, cornell"), "{m}");
}
