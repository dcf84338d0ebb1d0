//! Wavefront OBJ and MTL: reading scenes through `tobj`, and writing them back out.
//!
//! `Kd` is the diffuse reflectance and `Ke` the emitted radiosity; `o`/`g` names become
//! objects. `tobj` reports errors without a line number, so the file is first checked line by
//! line here (text encoding, vertex numbers, face indices): every error names the file and the
//! line or material at fault. A camera written by [`write()`] rides along in a comment line.

use std::cell::RefCell;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::io::Cursor;
use std::path::{Path, PathBuf};

use glam::Vec3;

use super::{Camera, Material, MeshBuilder, MeshSettings, Scene, SceneError};

/// The reflectance a face gets when it has no usable material.
pub const DEFAULT_REFLECTANCE: f32 = 0.5;

const CAMERA_TAG: &str = "# grouprad camera";

/// Reads an OBJ file (and the MTL files it names) into a scene.
pub fn load(path: &Path, settings: &MeshSettings) -> Result<Scene, SceneError> {
    let bytes = std::fs::read(path).map_err(|error| SceneError::Io { path: path.to_path_buf(), error })?;
    let text = std::str::from_utf8(&bytes)
        .map_err(|e| SceneError::NotUtf8 { path: path.to_path_buf(), line: line_of_offset(&bytes, e.valid_up_to()) })?;
    let checked = check_lines(path, text)?;

    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    // Each material library asked for: its path and its material names, or why it failed.
    type Library = (PathBuf, Result<Vec<String>, String>);
    let mtl_files: RefCell<Vec<Library>> = RefCell::new(Vec::new());
    let options =
        tobj::LoadOptions { single_index: false, triangulate: false, ignore_points: true, ignore_lines: true };
    let (models, materials) = tobj::load_obj_buf(&mut Cursor::new(text.as_bytes()), &options, |mtl: &Path| {
        let mtl_path = dir.join(mtl);
        let loaded = tobj::load_mtl(&mtl_path);
        let record = match &loaded {
            Ok((mats, _)) => Ok(mats.iter().map(|m| m.name.clone()).collect()),
            Err(e) => Err(e.to_string()),
        };
        mtl_files.borrow_mut().push((mtl_path, record));
        loaded
    })
    .map_err(|e| SceneError::MalformedFile { path: path.to_path_buf(), message: e.to_string() })?;

    let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "scene".into());
    let mut builder = MeshBuilder::new(name);
    let mtl_files = mtl_files.into_inner();
    for (mtl_path, record) in &mtl_files {
        if let Err(e) = record {
            // Named with the line that asks for it.
            let name = mtl_path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            let asked = text.lines().position(|l| {
                let mut words = l.split_whitespace();
                words.next() == Some("mtllib") && words.any(|w| Path::new(w).file_name() == Some(name.as_ref()))
            });
            let at = asked.map_or(String::new(), |i| format!("{}:{}: ", path.display(), i + 1));
            builder.warn(format!(
                "{at}material library {}: cannot read ({e}); its faces get grey reflectance {DEFAULT_REFLECTANCE}",
                mtl_path.display()
            ));
        }
    }
    let materials = materials.unwrap_or_default();
    let material_file = |name: &str| -> PathBuf {
        mtl_files
            .iter()
            .find(|(_, r)| r.as_ref().is_ok_and(|names| names.iter().any(|n| n == name)))
            .map(|(p, _)| p.clone())
            .unwrap_or_else(|| path.to_path_buf())
    };
    let converted: Vec<Material> =
        materials.iter().map(|m| convert_material(m, &material_file(&m.name))).collect::<Result<_, _>>()?;
    let grey = Material::diffuse(DEFAULT_REFLECTANCE, DEFAULT_REFLECTANCE, DEFAULT_REFLECTANCE);

    let mut unknown: Vec<&str> = checked
        .used_materials
        .iter()
        .map(String::as_str)
        .filter(|name| !materials.iter().any(|m| m.name == *name))
        .collect();
    unknown.dedup();
    if !unknown.is_empty() {
        builder.warn(format!(
            "material(s) {} are not defined by any library; their faces get grey reflectance {DEFAULT_REFLECTANCE}",
            unknown.join(", ")
        ));
    }
    for model in &models {
        let object = builder.object(&model.name);
        let mesh = &model.mesh;
        let material = mesh.material_id.and_then(|id| converted.get(id).copied()).unwrap_or(grey);
        let mut corners = Vec::new();
        let mut start = 0usize;
        let arities: Box<dyn Iterator<Item = usize>> = if mesh.face_arities.is_empty() {
            Box::new(std::iter::repeat_n(3, mesh.indices.len() / 3))
        } else {
            Box::new(mesh.face_arities.iter().map(|&a| a as usize))
        };
        for arity in arities {
            corners.clear();
            for &index in &mesh.indices[start..start + arity] {
                let i = index as usize * 3;
                corners.push(Vec3::new(mesh.positions[i], mesh.positions[i + 1], mesh.positions[i + 2]));
            }
            start += arity;
            builder.polygon(object, &corners, material);
        }
    }
    if let Some(camera) = checked.camera {
        builder.set_camera(camera);
    }
    builder.build(settings).map_err(|e| e.at(path))
}

fn convert_material(m: &tobj::Material, mtl_path: &Path) -> Result<Material, SceneError> {
    let reflectance = m.diffuse.unwrap_or([DEFAULT_REFLECTANCE; 3]);
    if reflectance.iter().any(|c| !(c.is_finite() && (0.0..1.0).contains(c))) {
        return Err(SceneError::ReflectanceOutOfRange {
            path: mtl_path.to_path_buf(),
            material: m.name.clone(),
            what: "reflectance Kd",
            value: format!("{} {} {}", reflectance[0], reflectance[1], reflectance[2]),
        });
    }
    let emission = m.emissive.unwrap_or([0.0; 3]);
    if emission.iter().any(|c| !(c.is_finite() && *c >= 0.0)) {
        return Err(SceneError::BadEmission {
            path: mtl_path.to_path_buf(),
            material: m.name.clone(),
            value: format!("{} {} {}", emission[0], emission[1], emission[2]),
        });
    }
    Ok(Material { reflectance: Vec3::from(reflectance), emission: Vec3::from(emission) })
}

/// The 1-based line that holds byte `offset`.
fn line_of_offset(bytes: &[u8], offset: usize) -> usize {
    bytes[..offset.min(bytes.len())].iter().filter(|&&b| b == b'\n').count() + 1
}

/// What the line check found besides errors.
struct Checked {
    camera: Option<Camera>,
    /// Material names given to `usemtl`, in order, repeats removed where adjacent.
    used_materials: Vec<String>,
}

/// Checks what `tobj` would report without a line number: vertex numbers and face indices.
fn check_lines(path: &Path, text: &str) -> Result<Checked, SceneError> {
    let malformed = |line: usize, message: String| SceneError::Malformed { path: path.to_path_buf(), line, message };
    let mut vertex_count = 0usize;
    let mut camera = None;
    let mut used_materials: Vec<String> = Vec::new();
    for (index, raw) in text.lines().enumerate() {
        let line = index + 1;
        if let Some(rest) = raw.trim_start().strip_prefix(CAMERA_TAG) {
            camera = Some(parse_camera(rest).ok_or_else(|| malformed(line, "unreadable grouprad camera line".into()))?);
            continue;
        }
        let content = raw.split('#').next().unwrap_or("");
        let mut words = content.split_whitespace();
        match words.next() {
            Some("v") => {
                vertex_count += 1;
                let coords: Vec<&str> = words.collect();
                if coords.len() < 3 {
                    return Err(malformed(
                        line,
                        format!("vertex {vertex_count} has {} coordinates, needs 3", coords.len()),
                    ));
                }
                for word in &coords[..3] {
                    let value: f32 = word
                        .parse()
                        .map_err(|_| malformed(line, format!("vertex {vertex_count}: '{word}' is not a number")))?;
                    if !value.is_finite() {
                        return Err(SceneError::NonFiniteVertex {
                            path: path.to_path_buf(),
                            line,
                            vertex: vertex_count,
                            text: coords[..3].join(" "),
                        });
                    }
                }
            }
            Some("f") => {
                let refs: Vec<&str> = words.collect();
                if refs.len() < 3 {
                    return Err(malformed(
                        line,
                        format!("a face needs at least 3 vertices, this one has {}", refs.len()),
                    ));
                }
                for word in refs {
                    let first = word.split('/').next().unwrap_or("");
                    let index: i64 =
                        first.parse().map_err(|_| malformed(line, format!("face vertex '{word}' is not an index")))?;
                    let resolved = if index < 0 { vertex_count as i64 + index + 1 } else { index };
                    if index == 0 || resolved < 1 || resolved > vertex_count as i64 {
                        return Err(malformed(
                            line,
                            format!("face refers to vertex {index}, but {vertex_count} vertices are defined before it"),
                        ));
                    }
                }
            }
            Some("usemtl") => {
                let name = words.collect::<Vec<_>>().join(" ");
                if used_materials.last() != Some(&name) {
                    used_materials.push(name);
                }
            }
            _ => {}
        }
    }
    used_materials.sort();
    used_materials.dedup();
    Ok(Checked { camera, used_materials })
}

fn parse_camera(rest: &str) -> Option<Camera> {
    let words: Vec<&str> = rest.split_whitespace().collect();
    let field = |name: &str, count: usize| -> Option<Vec<f32>> {
        let at = words.iter().position(|w| *w == name)?;
        let values: Option<Vec<f32>> =
            words.get(at + 1..at + 1 + count)?.iter().map(|w| w.parse().ok().filter(|v: &f32| v.is_finite())).collect();
        values
    };
    let v3 = |name: &str| field(name, 3).map(|v| Vec3::new(v[0], v[1], v[2]));
    Some(Camera { eye: v3("eye")?, target: v3("target")?, up: v3("up")?, fov_y_degrees: field("fov", 1)?[0] })
}

/// Writes `scene` as `obj_path` and a material library beside it (same name, `.mtl`). Reading
/// the pair back with default mesh settings gives the same patches, vertices and objects.
pub fn write(scene: &Scene, obj_path: &Path) -> std::io::Result<()> {
    let mtl_path = obj_path.with_extension("mtl");
    let mtl_name = mtl_path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();

    // Materials, deduplicated by their exact values, named in order of first use.
    let mut material_names: HashMap<[u32; 6], usize> = HashMap::new();
    let mut mtl = String::from("# grouprad material library\n");
    let mut material_of = |p: &super::Patch, mtl: &mut String| -> usize {
        let key = [p.reflectance.to_array(), p.emission.to_array()].concat();
        let key: [u32; 6] = std::array::from_fn(|i| key[i].to_bits());
        let next = material_names.len();
        *material_names.entry(key).or_insert_with(|| {
            let (r, e) = (p.reflectance, p.emission);
            let _ = writeln!(mtl, "\nnewmtl m{next}\nKd {} {} {}", r.x, r.y, r.z);
            if p.is_emitter() {
                let _ = writeln!(mtl, "Ke {} {} {}", e.x, e.y, e.z);
            }
            next
        })
    };

    let c = Camera { eye: scene.camera.eye + scene.origin, target: scene.camera.target + scene.origin, ..scene.camera };
    let mut obj = String::new();
    let _ = writeln!(
        obj,
        "# grouprad scene '{}': {} patches, {} objects",
        scene.name,
        scene.patches.len(),
        scene.objects.len()
    );
    let _ = writeln!(
        obj,
        "{CAMERA_TAG} eye {} {} {} target {} {} {} up {} {} {} fov {}",
        c.eye.x, c.eye.y, c.eye.z, c.target.x, c.target.y, c.target.z, c.up.x, c.up.y, c.up.z, c.fov_y_degrees
    );
    let _ = writeln!(obj, "mtllib {mtl_name}");

    let mut written: Vec<u32> = vec![0; scene.vertices.len()]; // 1-based OBJ index, 0 = not yet
    let mut next_index = 1u32;
    for object in &scene.objects {
        let _ = writeln!(obj, "o {}", object.name);
        let patches = &scene.patches[object.patches.start as usize..object.patches.end as usize];
        for patch in patches {
            for v in patch.vertices() {
                if written[v.index()] == 0 {
                    // Back in the coordinates the scene was given in (see `Scene::origin`): exact,
                    // as taking the origin off was.
                    let p = scene.vertex(*v).position + scene.origin;
                    let _ = writeln!(obj, "v {} {} {}", p.x, p.y, p.z);
                    written[v.index()] = next_index;
                    next_index += 1;
                }
            }
        }
        let mut current = usize::MAX;
        for patch in patches {
            let m = material_of(patch, &mut mtl);
            if m != current {
                let _ = writeln!(obj, "usemtl m{m}");
                current = m;
            }
            obj.push('f');
            for v in patch.vertices() {
                let _ = write!(obj, " {}", written[v.index()]);
            }
            obj.push('\n');
        }
    }
    // The MTL first: an OBJ in place always has its materials beside it.
    crate::files::write_atomically(&mtl_path, mtl.as_bytes())?;
    crate::files::write_atomically(obj_path, obj.as_bytes())
}
