//! glTF 2.0: reading scenes (`.gltf` or `.glb`, through the `gltf` crate) and writing them as
//! binary glTF, with or without baked light.
//!
//! Read: every mesh of the default scene (or the first) with its nodes' transforms; a node's
//! name (or its mesh's) names its object. The base colour (its factor, times its texture's mean
//! colour) is the reflectance, the emissive factor times `KHR_materials_emissive_strength` the
//! emission; what a diffuse model cannot use (metal, specular, transmission, transparency, the
//! detail of textures) is named in one warning. The first perspective camera, if any, is the
//! scene's camera. Errors name the file and the node, primitive or accessor at fault.
//!
//! Written: one node and mesh per object, the positions in the scene's own coordinates, a
//! primitive per run of patches of one material and kind of face (the patches keep their order); quads as pairs of triangles `(a, b, c), (a, c, d)`
//! marked in the primitive's extras, so that grouprad reads them back as quads; each material's
//! exact values in its extras; the camera as a camera node. With baked light, each vertex
//! carries its displayed colour as `COLOR_0` (linear) and the materials are unlit, so a glTF
//! viewer shows the light as grouprad does.

use std::collections::{BTreeSet, HashMap};
use std::path::Path;

use glam::{Mat4, Vec3};
use serde_json::{Value, json};

use super::obj::DEFAULT_REFLECTANCE;
use super::{Camera, MAX_REFLECTANCE, Material, MeshBuilder, MeshSettings, Scene, SceneError, capped_reflectance};
use crate::colour::srgb_to_linear;

/// The first buffer or image that `path` names by a file which cannot be read, as the field
/// that names it and why: what a failed import of an otherwise sound file comes to.
fn missing_resource(path: &Path) -> Option<String> {
    let document = gltf::Gltf::open(path).ok()?;
    let dir = path.parent().unwrap_or(Path::new(""));
    let unreadable = |field: String, uri: &str| {
        if uri.starts_with("data:") {
            return None;
        }
        let file = dir.join(percent_decoded(uri));
        std::fs::metadata(&file).err().map(|e| format!("{field} names {}, which cannot be read: {e}", file.display()))
    };
    let buffers = document.buffers().filter_map(|b| match b.source() {
        gltf::buffer::Source::Uri(uri) => unreadable(format!("buffers[{}].uri", b.index()), uri),
        gltf::buffer::Source::Bin => None,
    });
    let images = document.images().filter_map(|i| match i.source() {
        gltf::image::Source::Uri { uri, .. } => unreadable(format!("images[{}].uri", i.index()), uri),
        gltf::image::Source::View { .. } => None,
    });
    buffers.chain(images).next()
}

/// A URI's path with its `%XX` escapes decoded (glTF's relative URIs are percent-encoded).
fn percent_decoded(uri: &str) -> String {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = |b: u8| (b as char).to_digit(16);
        match (bytes[i], bytes.get(i + 1).and_then(|&b| hex(b)), bytes.get(i + 2).and_then(|&b| hex(b))) {
            (b'%', Some(high), Some(low)) => {
                out.push((high * 16 + low) as u8);
                i += 3;
            }
            (b, _, _) => {
                out.push(b);
                i += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Reads a glTF scene.
pub fn load(path: &Path, settings: &MeshSettings) -> Result<Scene, SceneError> {
    load_baked(path, settings).map(|(scene, _)| scene)
}

/// Reads a glTF scene, and the light baked into it: a linear colour per scene vertex, where
/// every primitive has `COLOR_0` (as [`write_glb`] writes them).
pub fn load_baked(path: &Path, settings: &MeshSettings) -> Result<(Scene, Option<Vec<Vec3>>), SceneError> {
    let invalid = |message: String| SceneError::Invalid { path: path.to_path_buf(), message };
    let (document, buffers, images) = match std::fs::metadata(path) {
        Err(error) => return Err(SceneError::Io { path: path.to_path_buf(), error }),
        Ok(_) => gltf::import(path).map_err(|e| match missing_resource(path) {
            Some(missing) => invalid(missing),
            None => invalid(format!("not a glTF file grouprad can read: {e}")),
        })?,
    };
    let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "scene".into());
    let mut builder = MeshBuilder::new(name);
    let scene = document.default_scene().or_else(|| document.scenes().next());
    let Some(scene) = scene else {
        return Err(invalid("holds no scene".into()));
    };
    let mut reader = Reader {
        buffers: &buffers,
        images: &images,
        materials: HashMap::new(),
        dropped: BTreeSet::new(),
        faces: Vec::new(),
        uncoloured: false,
    };
    let mut camera = None;
    let mut stack: Vec<(gltf::Node, Mat4)> = scene.nodes().map(|n| (n, Mat4::IDENTITY)).collect();
    stack.reverse();
    let mut visited = 0usize;
    while let Some((node, parent)) = stack.pop() {
        visited += 1;
        if visited > document.nodes().len() {
            return Err(invalid("its node hierarchy has a cycle".into()));
        }
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        if let Some(mesh) = node.mesh() {
            reader.mesh(&mut builder, &node, &mesh, world).map_err(invalid)?;
        }
        let yfov = node.camera().and_then(|c| match c.projection() {
            gltf::camera::Projection::Perspective(p) => Some(p.yfov()),
            gltf::camera::Projection::Orthographic(_) => None,
        });
        if camera.is_none()
            && let Some(yfov) = yfov
        {
            let eye = world.transform_point3(Vec3::ZERO);
            let forward = world.transform_vector3(Vec3::NEG_Z).normalize_or_zero();
            let up = world.transform_vector3(Vec3::Y).normalize_or_zero();
            if eye.is_finite() && forward != Vec3::ZERO && up != Vec3::ZERO && yfov > 0.0 && yfov < 3.1 {
                camera = Some(Camera { eye, target: eye + forward, up, fov_y_degrees: yfov.to_degrees() });
            }
        }
        let children: Vec<_> = node.children().map(|c| (c, world)).collect();
        stack.extend(children.into_iter().rev());
    }
    if !reader.dropped.is_empty() {
        let dropped: Vec<&str> = reader.dropped.iter().map(String::as_str).collect();
        builder.warn(format!("{}: a diffuse model keeps none of: {}", path.display(), dropped.join("; ")));
    }
    if let Some(camera) = camera {
        builder.set_camera(camera);
    }
    let (scene, sources) = builder.build_with_sources(settings).map_err(|e| e.at(path))?;
    if reader.uncoloured {
        return Ok((scene, None));
    }
    // Each patch corner takes the colour of the nearest corner of the face it came from: the
    // same corner where the face was kept whole.
    let mut colours = vec![Vec3::ZERO; scene.vertices.len()];
    for (patch, &source) in scene.patches.iter().zip(&sources) {
        let face = &reader.faces[source as usize];
        for v in patch.vertices() {
            let at = scene.vertex(*v).position + scene.origin;
            let nearest = face.iter().min_by(|a, b| a.0.distance_squared(at).total_cmp(&b.0.distance_squared(at)));
            colours[v.index()] = nearest.map_or(Vec3::ZERO, |c| c.1);
        }
    }
    Ok((scene, Some(colours)))
}

/// What reading a file needs as it goes: its data, the materials converted so far and what
/// was dropped from them.
struct Reader<'a> {
    buffers: &'a [gltf::buffer::Data],
    images: &'a [gltf::image::Data],
    materials: HashMap<Option<usize>, Material>,
    dropped: BTreeSet<String>,
    /// Per face added, its corners with their `COLOR_0` colours.
    faces: Vec<Vec<(Vec3, Vec3)>>,
    /// Whether some primitive has no `COLOR_0`.
    uncoloured: bool,
}

impl Reader<'_> {
    /// Adds the triangles of `mesh` at `node`, placed by `world`.
    fn mesh(
        &mut self,
        builder: &mut MeshBuilder,
        node: &gltf::Node,
        mesh: &gltf::Mesh,
        world: Mat4,
    ) -> Result<(), String> {
        let node_name = node.name().map(str::to_owned).unwrap_or_else(|| format!("node {}", node.index()));
        // The node names the instance (two chairs of one mesh are two objects); its mesh's name
        // serves where it has none.
        let object = builder.object(node.name().or(mesh.name()).unwrap_or(node_name.as_str()));
        // A mirroring transform turns the faces over: keep their fronts.
        let mirrored = world.determinant() < 0.0;
        for primitive in mesh.primitives() {
            let at = format!("node '{node_name}', mesh {} primitive {}", mesh.index(), primitive.index());
            let triangles = match primitive.mode() {
                gltf::mesh::Mode::Triangles => true,
                gltf::mesh::Mode::TriangleStrip | gltf::mesh::Mode::TriangleFan => false,
                other => {
                    self.dropped.insert(format!("{other:?} primitives (no area)"));
                    continue;
                }
            };
            let data = primitive.reader(|b| self.buffers.get(b.index()).map(|d| d.0.as_slice()));
            let Some(positions) = data.read_positions() else {
                return Err(format!("{at}: no POSITION attribute"));
            };
            let accessor = primitive.get(&gltf::Semantic::Positions).map_or(0, |a| a.index());
            let points: Vec<Vec3> = positions.map(|p| world.transform_point3(Vec3::from(p))).collect();
            if let Some((i, p)) = points.iter().enumerate().find(|(_, p)| !p.is_finite()) {
                return Err(format!(
                    "{at}: POSITION accessor {accessor}: vertex {i} is not finite ({} {} {})",
                    p.x, p.y, p.z
                ));
            }
            let colours: Option<Vec<Vec3>> = data.read_colors(0).map(|c| c.into_rgb_f32().map(Vec3::from).collect());
            let colours = colours.filter(|c| c.len() == points.len());
            self.uncoloured |= colours.is_none();
            let indices: Vec<u32> = match data.read_indices() {
                Some(indices) => indices.into_u32().collect(),
                None => (0..points.len() as u32).collect(),
            };
            if let Some(&bad) = indices.iter().find(|&&i| i as usize >= points.len()) {
                let accessor = primitive.indices().map_or(0, |a| a.index());
                return Err(format!("{at}: index accessor {accessor}: index {bad} past the {} vertices", points.len()));
            }
            let mut faces: Vec<[u32; 3]> = if triangles {
                if !indices.len().is_multiple_of(3) {
                    return Err(format!("{at}: {} indices, not a whole number of triangles", indices.len()));
                }
                indices.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect()
            } else if primitive.mode() == gltf::mesh::Mode::TriangleStrip {
                (2..indices.len())
                    .map(|i| {
                        if i % 2 == 0 {
                            [indices[i - 2], indices[i - 1], indices[i]]
                        } else {
                            [indices[i - 1], indices[i - 2], indices[i]]
                        }
                    })
                    .collect()
            } else {
                (2..indices.len()).map(|i| [indices[0], indices[i - 1], indices[i]]).collect()
            };
            if mirrored {
                faces.iter_mut().for_each(|f| f.swap(1, 2));
            }
            let material = self.material(&primitive.material());
            let quads = triangles && grouprad_extra(primitive.extras(), "quads") == Some(Value::Bool(true));
            let mut i = 0;
            while i < faces.len() {
                let (a, b) = (faces[i], faces.get(i + 1));
                let corners: Vec<u32> = match b {
                    // Written as (a, b, c), (a, c, d), mirrored as (a, c, b), (a, d, c).
                    Some(&b) if quads && !mirrored && b[0] == a[0] && b[1] == a[2] => {
                        i += 1;
                        vec![a[0], a[1], a[2], b[2]]
                    }
                    Some(&b) if quads && mirrored && b[0] == a[0] && b[2] == a[1] => {
                        i += 1;
                        vec![a[0], b[1], a[1], a[2]]
                    }
                    _ => a.to_vec(),
                };
                let at: Vec<Vec3> = corners.iter().map(|&k| points[k as usize]).collect();
                let colour = |k: u32| colours.as_ref().map_or(Vec3::ZERO, |c| c[k as usize]);
                self.faces.push(corners.iter().map(|&k| (points[k as usize], colour(k))).collect());
                builder.polygon(object, &at, material);
                i += 1;
            }
        }
        Ok(())
    }

    /// The diffuse material of a glTF material, made once per material.
    fn material(&mut self, m: &gltf::Material) -> Material {
        if let Some(material) = self.materials.get(&m.index()) {
            return *material;
        }
        let converted = self.convert(m);
        self.materials.insert(m.index(), converted);
        converted
    }

    fn convert(&mut self, m: &gltf::Material) -> Material {
        let rgb = |v: &Value| -> Option<Vec3> {
            let a = v.as_array()?;
            let c: Vec<f32> = a.iter().filter_map(|x| x.as_f64()).map(|x| x as f32).collect();
            (c.len() == 3 && c.iter().all(|x| x.is_finite() && *x >= 0.0)).then(|| Vec3::new(c[0], c[1], c[2]))
        };
        // What grouprad wrote is read back exactly.
        if let (Some(r), Some(e)) = (
            grouprad_extra(m.extras(), "reflectance").as_ref().and_then(rgb),
            grouprad_extra(m.extras(), "emission").as_ref().and_then(rgb),
        ) && r.max_element() < 1.0
        {
            return Material::emitter(r, e);
        }
        let name = m.name().map_or_else(|| format!("material {}", m.index().map_or(-1, |i| i as i64)), str::to_owned);
        let Some(_) = m.index() else {
            self.dropped.insert(format!(
                "glTF's default white for primitives with no material (grey {DEFAULT_REFLECTANCE} instead)"
            ));
            return Material::diffuse(DEFAULT_REFLECTANCE, DEFAULT_REFLECTANCE, DEFAULT_REFLECTANCE);
        };
        let pbr = m.pbr_metallic_roughness();
        let [r, g, b, _] = pbr.base_color_factor();
        let mut reflectance = Vec3::new(r, g, b);
        if let Some(texture) = pbr.base_color_texture() {
            reflectance *= self.mean_colour(texture.texture().source().index(), true);
            self.dropped.insert("the detail of textures (their mean colour is kept)".into());
        }
        let (reflectance, capped) = capped_reflectance(reflectance);
        if capped {
            self.dropped.insert(format!("base colours above {MAX_REFLECTANCE} ('{name}': read as {MAX_REFLECTANCE})"));
        }
        let mut emission = Vec3::from(m.emissive_factor()) * m.emissive_strength().unwrap_or(1.0);
        if let Some(texture) = m.emissive_texture() {
            emission *= self.mean_colour(texture.texture().source().index(), true);
            self.dropped.insert("the detail of textures (their mean colour is kept)".into());
        }
        if !emission.is_finite() || emission.min_element() < 0.0 {
            self.dropped.insert(format!("'{name}': an emission that is not a finite colour"));
            emission = Vec3::ZERO;
        }
        let mut drop = |what: &str| {
            self.dropped.insert(format!("{what} ('{name}')"));
        };
        if pbr.metallic_factor() > 0.0 && !m.unlit() {
            drop("metal, read as diffuse");
        }
        if m.specular().is_some() {
            drop("specular reflection");
        }
        if m.transmission().is_some() {
            drop("transmission");
        }
        if m.alpha_mode() != gltf::material::AlphaMode::Opaque {
            drop("transparency, read as opaque");
        }
        if m.normal_texture().is_some() {
            drop("normal maps");
        }
        Material::emitter(reflectance, emission)
    }

    /// The mean linear colour of image `index` (white if it cannot be read), its 8- and 16-bit
    /// channels decoded from sRGB when `srgb`.
    fn mean_colour(&self, index: usize, srgb: bool) -> Vec3 {
        use gltf::image::Format::*;
        let Some(image) = self.images.get(index) else { return Vec3::ONE };
        let (channels, bytes) = match image.format {
            R8 => (1, 1),
            R8G8 => (2, 1),
            R8G8B8 => (3, 1),
            R8G8B8A8 => (4, 1),
            R16 => (1, 2),
            R16G16 => (2, 2),
            R16G16B16 => (3, 2),
            R16G16B16A16 => (4, 2),
            R32G32B32FLOAT => (3, 4),
            R32G32B32A32FLOAT => (4, 4),
        };
        let value = |c: &[u8]| -> f32 {
            let v = match bytes {
                1 => c[0] as f32 / 255.0,
                2 => u16::from_le_bytes([c[0], c[1]]) as f32 / 65535.0,
                _ => return f32::from_le_bytes([c[0], c[1], c[2], c[3]]),
            };
            if srgb { srgb_to_linear(v) } else { v }
        };
        let mut sum = glam::DVec3::ZERO;
        let pixels = image.pixels.chunks_exact(channels * bytes);
        let count = pixels.len();
        for pixel in pixels {
            let channel = |k: usize| value(&pixel[k.min(channels - 1).min(2) * bytes..][..bytes]) as f64;
            sum += glam::DVec3::new(channel(0), channel(1), channel(2));
        }
        if count == 0 { Vec3::ONE } else { (sum / count as f64).as_vec3() }
    }
}

/// The value under `key` in the `grouprad` object of some extras (kept as raw JSON by the
/// crate: parsed here, once per primitive or material).
fn grouprad_extra(extras: &gltf::json::Extras, key: &str) -> Option<Value> {
    let value: Value = serde_json::from_str(extras.as_ref()?.get()).ok()?;
    value.get("grouprad")?.get(key).cloned()
}

/// Writes `scene` as binary glTF. With `baked` (a linear colour per scene vertex, what a viewer
/// should show), the vertices carry it as `COLOR_0` and the materials are unlit.
pub fn write_glb(scene: &Scene, baked: Option<&[Vec3]>, path: &Path) -> std::io::Result<()> {
    crate::files::write_atomically(path, &glb(scene, baked))
}

/// The bytes of [`write_glb`].
pub fn glb(scene: &Scene, baked: Option<&[Vec3]>) -> Vec<u8> {
    let mut glb = GlbWriter { baked, ..GlbWriter::default() };
    let (mut meshes, mut nodes) = (Vec::<Value>::new(), Vec::<Value>::new());
    for object in &scene.objects {
        if let Some(mesh) = glb.object(scene, object) {
            meshes.push(mesh);
            nodes.push(json!({"name": object.name, "mesh": meshes.len() - 1}));
        }
    }
    nodes.push(camera_node(scene));
    glb.finish(scene, nodes, meshes)
}

const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;

/// A binary glTF being written: its binary chunk, buffer views, accessors and materials.
#[derive(Default)]
struct GlbWriter<'a> {
    /// The baked vertex colours, per scene vertex, if the light is baked.
    baked: Option<&'a [Vec3]>,
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
    /// Materials by their exact values, in order of first use.
    materials: Vec<Value>,
    material_index: HashMap<[u32; 6], usize>,
}

impl GlbWriter<'_> {
    /// Adds `bytes` as a buffer view and `accessor` over it; returns the accessor's index.
    fn add(&mut self, bytes: &[u8], target: u32, mut accessor: Value) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        self.views
            .push(json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len(), "target": target}));
        self.bin.extend_from_slice(bytes);
        accessor["bufferView"] = json!(self.views.len() - 1);
        self.accessors.push(accessor);
        self.accessors.len() - 1
    }

    /// The index of the material of these exact values, made at its first use: unlit white under
    /// baked light, else the reflectance as base colour and the emission as emissive, with the
    /// exact values kept in its extras.
    fn material(&mut self, reflectance: Vec3, emission: Vec3) -> usize {
        let key: [u32; 6] =
            std::array::from_fn(|i| [reflectance.to_array(), emission.to_array()].concat()[i].to_bits());
        if let Some(&index) = self.material_index.get(&key) {
            return index;
        }
        let exact = json!({"grouprad": {"reflectance": reflectance.to_array(), "emission": emission.to_array()}});
        let strength = emission.max_element();
        let mut m = match self.baked {
            Some(_) => json!({
                "pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 0.0},
                "extensions": {"KHR_materials_unlit": {}},
            }),
            None => json!({
                "pbrMetallicRoughness": {
                    "baseColorFactor": [reflectance.x, reflectance.y, reflectance.z, 1.0],
                    "metallicFactor": 0.0,
                    "roughnessFactor": 1.0,
                },
            }),
        };
        if self.baked.is_none() && strength > 0.0 {
            m["emissiveFactor"] = json!((emission / strength).to_array());
            if strength > 1.0 {
                m["extensions"] = json!({"KHR_materials_emissive_strength": {"emissiveStrength": strength}});
            }
        }
        m["name"] = json!(format!("m{}", self.materials.len()));
        m["extras"] = exact;
        self.materials.push(m);
        self.material_index.insert(key, self.materials.len() - 1);
        self.materials.len() - 1
    }

    /// The mesh of one object, its vertices in order of first use; `None` for an object with
    /// no patches.
    fn object(&mut self, scene: &Scene, object: &super::Object) -> Option<Value> {
        let patches = &scene.patches[object.patches.start as usize..object.patches.end as usize];
        let mut local: HashMap<u32, u32> = HashMap::new();
        let mut used: Vec<u32> = Vec::new();
        for patch in patches {
            for v in patch.vertices() {
                local.entry(v.0).or_insert_with(|| {
                    used.push(v.0);
                    used.len() as u32 - 1
                });
            }
        }
        if used.is_empty() {
            return None;
        }
        let floats =
            |v: &[Vec3]| -> Vec<u8> { v.iter().flat_map(|p| p.to_array()).flat_map(f32::to_le_bytes).collect() };
        // Back in the coordinates the scene was given in (see `Scene::origin`).
        let positions: Vec<Vec3> = used.iter().map(|&v| scene.vertices[v as usize].position + scene.origin).collect();
        let (min, max) =
            positions.iter().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &p| (lo.min(p), hi.max(p)));
        let position = self.add(
            &floats(&positions),
            ARRAY_BUFFER,
            json!({"componentType": FLOAT, "count": positions.len(), "type": "VEC3", "min": min.to_array(), "max": max.to_array()}),
        );
        let mut attributes = json!({"POSITION": position});
        if let Some(colours) = self.baked {
            let colours: Vec<Vec3> = used.iter().map(|&v| colours[v as usize]).collect();
            let colour = self.add(
                &floats(&colours),
                ARRAY_BUFFER,
                json!({"componentType": FLOAT, "count": colours.len(), "type": "VEC3"}),
            );
            attributes["COLOR_0"] = json!(colour);
        }
        // A primitive per run of patches of one material and kind of face, so that the patches
        // read back in their order (which groups files name them by).
        let mut kinds: Vec<((usize, bool), Vec<u32>)> = Vec::new();
        for patch in patches {
            let key = (self.material(patch.reflectance, patch.emission), patch.is_quad());
            if kinds.last().is_none_or(|(k, _)| *k != key) {
                kinds.push((key, Vec::new()));
            }
            let c: Vec<u32> = patch.vertices().iter().map(|v| local[&v.0]).collect();
            let indices = &mut kinds.last_mut().expect("pushed above").1;
            indices.extend([c[0], c[1], c[2]]);
            if patch.is_quad() {
                indices.extend([c[0], c[2], c[3]]);
            }
        }
        let primitives: Vec<Value> = kinds
            .iter()
            .map(|((material, quads), indices)| {
                let bytes: Vec<u8> = indices.iter().flat_map(|i| i.to_le_bytes()).collect();
                let accessor = self.add(
                    &bytes,
                    ELEMENT_ARRAY_BUFFER,
                    json!({"componentType": UNSIGNED_INT, "count": indices.len(), "type": "SCALAR"}),
                );
                let mut primitive = json!({"attributes": attributes, "indices": accessor, "material": material});
                if *quads {
                    primitive["extras"] = json!({"grouprad": {"quads": true}});
                }
                primitive
            })
            .collect();
        Some(json!({"name": object.name, "primitives": primitives}))
    }

    /// The document around `nodes` and `meshes` and the binary chunk, as one GLB file.
    fn finish(mut self, scene: &Scene, nodes: Vec<Value>, meshes: Vec<Value>) -> Vec<u8> {
        let cameras = json!([{"type": "perspective", "perspective": {"yfov": scene.camera.fov_y_degrees.to_radians(), "znear": 0.01}}]);
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let mut used_extensions = Vec::new();
        if self.baked.is_some() {
            used_extensions.push("KHR_materials_unlit");
        } else if self.materials.iter().any(|m| m["extensions"].get("KHR_materials_emissive_strength").is_some()) {
            used_extensions.push("KHR_materials_emissive_strength");
        }
        let mut document = json!({
            "asset": {"version": "2.0", "generator": "grouprad"},
            "scene": 0,
            "scenes": [{"name": scene.name, "nodes": (0..nodes.len()).collect::<Vec<_>>()}],
            "nodes": nodes,
            "meshes": meshes,
            "materials": self.materials,
            "cameras": cameras,
            "accessors": self.accessors,
            "bufferViews": self.views,
            "buffers": [{"byteLength": self.bin.len()}],
        });
        if !used_extensions.is_empty() {
            document["extensionsUsed"] = json!(used_extensions);
        }
        let mut text = serde_json::to_vec(&document).expect("JSON of plain values");
        while !text.len().is_multiple_of(4) {
            text.push(b' ');
        }
        let bin = self.bin;
        let total = 12 + 8 + text.len() + 8 + bin.len();
        let mut out = Vec::with_capacity(total);
        out.extend_from_slice(b"glTF");
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&(total as u32).to_le_bytes());
        out.extend_from_slice(&(text.len() as u32).to_le_bytes());
        out.extend_from_slice(b"JSON");
        out.extend_from_slice(&text);
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&bin);
        out
    }
}

/// The scene's camera as a node: glTF's looks down its -z, its up +y.
fn camera_node(scene: &Scene) -> Value {
    let c = &scene.camera;
    let forward = (c.target - c.eye).normalize_or(Vec3::NEG_Z);
    let right = forward.cross(c.up).normalize_or(Vec3::X);
    let up = right.cross(forward);
    let placed =
        Mat4::from_cols(right.extend(0.0), up.extend(0.0), (-forward).extend(0.0), (c.eye + scene.origin).extend(1.0));
    json!({"name": "camera", "camera": 0, "matrix": placed.to_cols_array()})
}
