//! The scene model: patches, vertices and objects, with the materials radiosity needs
//! (diffuse reflectance and emission) and nothing more.
//!
//! Scenes come from the built-in builders ([`builtin`]), from OBJ/MTL files ([`obj`]), glTF
//! files ([`gltf`]) or MGF files ([`mgf`]); all go through [`mesh::MeshBuilder`], which validates faces, keeps planar quads as quads,
//! triangulates the rest, subdivides to a maximum edge length and welds vertices.

pub mod bake;
pub mod builtin;
pub mod gltf;
pub(crate) mod hash;
pub mod mesh;
pub mod mgf;
pub mod obj;
pub mod ply;

use std::ops::Range;
use std::path::{Path, PathBuf};

use glam::{DVec3, Vec3};

pub use mesh::{MeshBuilder, MeshSettings};

/// An RGB triple: reflectance (each channel in [0,1)) or radiosity (W/m², per channel).
pub type Rgb = Vec3;

macro_rules! id_type {
    ($(#[$doc:meta])* $name:ident) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
        #[derive(serde::Serialize, serde::Deserialize)]
        #[serde(transparent)]
        pub struct $name(pub u32);

        impl $name {
            /// The index into the scene's array of this kind.
            #[inline]
            pub fn index(self) -> usize {
                self.0 as usize
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                write!(f, "{}", self.0)
            }
        }
    };
}

id_type!(
    /// Index of a patch in [`Scene::patches`].
    PatchId
);
id_type!(
    /// Index of a vertex in [`Scene::vertices`].
    VertexId
);
id_type!(
    /// Index of an object in [`Scene::objects`].
    ObjectId
);

/// What a surface is made of: all a diffuse radiosity solver needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// Diffuse reflectance per channel, each in [0, 1).
    pub reflectance: Rgb,
    /// Emitted radiosity per channel (W/m²), each >= 0.
    pub emission: Rgb,
}

/// A reflectance read from a file that is more than this (glTF's white is 1, an MGF colour can
/// push a channel past 1) is read as this: no diffuse surface reflects all, and a closed room
/// of such would never converge.
pub const MAX_REFLECTANCE: f32 = 0.95;

/// `reflectance` with each channel at most [`MAX_REFLECTANCE`], and whether one was more.
pub fn capped_reflectance(reflectance: Vec3) -> (Vec3, bool) {
    (reflectance.min(Vec3::splat(MAX_REFLECTANCE)), reflectance.max_element() > MAX_REFLECTANCE)
}

impl Material {
    /// A surface that reflects but does not emit.
    pub const fn diffuse(r: f32, g: f32, b: f32) -> Self {
        Material { reflectance: Vec3::new(r, g, b), emission: Vec3::ZERO }
    }

    /// A surface that emits `emission` and reflects `reflectance`.
    pub const fn emitter(reflectance: Rgb, emission: Rgb) -> Self {
        Material { reflectance, emission }
    }

    /// Whether this material emits any light.
    pub fn is_emitter(&self) -> bool {
        self.emission.max_element() > 0.0
    }
}

/// A planar triangle or quad of the scene: the unit of radiosity.
#[derive(Clone, Debug, PartialEq)]
pub struct Patch {
    /// Corners, counter-clockwise seen from the front (the side the normal points to). For a
    /// triangle the fourth entry repeats the third and is not used.
    pub corners: [VertexId; 4],
    /// 3 for a triangle, 4 for a quad.
    pub corner_count: u8,
    /// Area in square scene units.
    pub area: f32,
    /// Unit normal of the front side; patches receive and emit on the front side only.
    pub normal: Vec3,
    /// Area-weighted centre.
    pub centroid: Vec3,
    pub reflectance: Rgb,
    pub emission: Rgb,
    pub object: ObjectId,
}

impl Patch {
    /// The patch's vertices, in order.
    pub fn vertices(&self) -> &[VertexId] {
        &self.corners[..self.corner_count as usize]
    }

    pub fn is_quad(&self) -> bool {
        self.corner_count == 4
    }

    pub fn is_emitter(&self) -> bool {
        self.emission.max_element() > 0.0
    }
}

/// A mesh vertex. Patches of one smooth surface share vertices; across creases, materials and
/// objects they do not, so a vertex has one normal and one material.
#[derive(Clone, Debug, PartialEq)]
pub struct Vertex {
    pub position: Vec3,
    /// Area-weighted mean normal of the patches that share this vertex.
    pub normal: Vec3,
}

/// A named part of the scene (an OBJ `o`/`g`, or a built-in scene's part). Its patches are
/// contiguous in [`Scene::patches`].
#[derive(Clone, Debug, PartialEq)]
pub struct Object {
    pub name: String,
    pub patches: Range<u32>,
}

impl Object {
    pub fn patch_count(&self) -> usize {
        self.patches.len()
    }

    pub fn patch_ids(&self) -> impl Iterator<Item = PatchId> + '_ {
        self.patches.clone().map(PatchId)
    }
}

/// A pinhole camera: where pictures of the scene are taken from by default.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub eye: Vec3,
    pub target: Vec3,
    pub up: Vec3,
    /// Vertical field of view in degrees.
    pub fov_y_degrees: f32,
}

impl Camera {
    /// A camera that looks at the whole box `min..max` from the front (+z side) and a little
    /// above, for files that bring no camera of their own.
    pub fn framing(min: Vec3, max: Vec3) -> Camera {
        let center = (min + max) * 0.5;
        let radius = ((max - min).length() * 0.5).max(f32::MIN_POSITIVE);
        let fov_y_degrees = 50.0f32;
        let distance = radius / (fov_y_degrees.to_radians() * 0.5).sin();
        let direction = Vec3::new(0.35, 0.45, 1.0).normalize();
        Camera { eye: center + direction * distance, target: center, up: Vec3::Y, fov_y_degrees }
    }
}

/// An axis-aligned box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    pub min: Vec3,
    pub max: Vec3,
}

impl Bounds {
    pub fn diagonal(&self) -> f32 {
        (self.max - self.min).length()
    }

    pub fn center(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }

    /// The largest absolute coordinate in the box: how far from the origin it reaches.
    pub fn max_abs_coordinate(&self) -> f32 {
        self.min.abs().max(self.max.abs()).max_element()
    }
}

/// A meshed scene, ready to be solved.
#[derive(Clone, Debug)]
pub struct Scene {
    pub name: String,
    pub patches: Vec<Patch>,
    pub vertices: Vec<Vertex>,
    pub objects: Vec<Object>,
    /// Where the scene's own coordinates start, in the coordinates it was given in. A scene
    /// far from the origin of its file (further than 16 times its size) is moved next to it,
    /// so every position, sample and ray keeps f32's full precision relative to the scene;
    /// what is written back out adds this again. Zero for most scenes.
    pub origin: Vec3,
    pub camera: Camera,
    /// Things the user should know that did not stop the scene from loading.
    pub warnings: Vec<String>,
    /// Where this mesh was refined from a coarser one (`crate::refine`), which patch of that
    /// mesh each patch is part of; `None` for a mesh as it was built.
    pub refinement: Option<Refinement>,
}

/// How a refined mesh relates to the mesh it was refined from: a two-level hierarchy, each
/// coarse patch the union of its pieces (less any covered part, which was dropped).
#[derive(Clone, Debug, PartialEq)]
pub struct Refinement {
    /// Patches of the coarse mesh.
    pub coarse_patches: usize,
    /// The coarse mesh's [`Scene::mesh_hash`]: a reference of this mesh can measure solves of
    /// that one on its patches' area means ([`Refinement::coarse_means`]).
    pub coarse_hash: String,
    /// Vertices of the coarse mesh.
    pub coarse_vertices: usize,
    /// Per patch of the refined mesh, the coarse patch it is part of.
    pub parent: Vec<PatchId>,
    /// Per patch of the refined mesh, how many times it was split in four (0: the coarse patch
    /// itself or a piece of it cut along a contact edge).
    pub depth: Vec<u8>,
}

impl Refinement {
    /// Per coarse patch, the area-weighted mean of `values` over its pieces in `refined` (the
    /// mesh this refinement made), or `None` where every piece was dropped as covered.
    pub fn coarse_means(&self, refined: &Scene, values: &[DVec3]) -> Vec<Option<DVec3>> {
        let mut sums = vec![(DVec3::ZERO, 0.0f64); self.coarse_patches];
        for ((patch, value), parent) in refined.patches.iter().zip(values).zip(&self.parent) {
            let sum = &mut sums[parent.index()];
            sum.0 += *value * patch.area as f64;
            sum.1 += patch.area as f64;
        }
        sums.into_iter().map(|(sum, area)| (area > 0.0).then(|| sum / area)).collect()
    }
}

impl Scene {
    pub fn patch(&self, id: PatchId) -> &Patch {
        &self.patches[id.index()]
    }

    pub fn vertex(&self, id: VertexId) -> &Vertex {
        &self.vertices[id.index()]
    }

    pub fn object(&self, id: ObjectId) -> &Object {
        &self.objects[id.index()]
    }

    pub fn object_by_name(&self, name: &str) -> Option<ObjectId> {
        self.objects.iter().position(|o| o.name == name).map(|i| ObjectId(i as u32))
    }

    pub fn patch_ids(&self) -> impl Iterator<Item = PatchId> + use<> {
        (0..self.patches.len() as u32).map(PatchId)
    }

    /// Corner positions of a patch.
    pub fn corner_positions(&self, id: PatchId) -> impl Iterator<Item = Vec3> + '_ {
        self.patch(id).vertices().iter().map(|v| self.vertices[v.index()].position)
    }

    /// The patch as one or two triangles (a quad `abcd` as `abc`, `acd`), in scene coordinates.
    pub fn patch_triangles(&self, id: PatchId) -> ([[Vec3; 3]; 2], usize) {
        let p = self.patch(id);
        let pos = |i: usize| self.vertices[p.corners[i].index()].position;
        let first = [pos(0), pos(1), pos(2)];
        if p.is_quad() { ([first, [pos(0), pos(2), pos(3)]], 2) } else { ([first, first], 1) }
    }

    pub fn bounds(&self) -> Bounds {
        let mut min = Vec3::splat(f32::INFINITY);
        let mut max = Vec3::splat(f32::NEG_INFINITY);
        for v in &self.vertices {
            min = min.min(v.position);
            max = max.max(v.position);
        }
        if self.vertices.is_empty() {
            min = Vec3::ZERO;
            max = Vec3::ZERO;
        }
        Bounds { min, max }
    }

    /// Sum of patch areas, accumulated in f64.
    pub fn total_area(&self) -> f64 {
        self.patches.iter().map(|p| p.area as f64).sum()
    }

    /// The area-weighted mean reflectance per channel: what the ambient term's interreflection
    /// factor `1 / (1 - rho)` is made of. Zero for an empty scene.
    pub fn mean_reflectance(&self) -> DVec3 {
        let area = self.total_area();
        if area == 0.0 {
            return DVec3::ZERO;
        }
        self.patches.iter().map(|p| p.reflectance.as_dvec3() * p.area as f64).sum::<DVec3>() / area
    }

    /// `4 V / S` for the volume `V` of the scene's bounding box and its surfaces' area `S`:
    /// in a closed room, the mean length of the paths light takes between bounces (Cauchy's
    /// mean chord). Zero for a flat or empty scene.
    pub fn mean_free_path(&self) -> f64 {
        let bounds = self.bounds();
        let size = (bounds.max - bounds.min).as_dvec3();
        let area = self.total_area();
        if area > 0.0 { 4.0 * size.x * size.y * size.z / area } else { 0.0 }
    }

    pub fn emitters(&self) -> impl Iterator<Item = PatchId> + '_ {
        self.patches.iter().enumerate().filter(|(_, p)| p.is_emitter()).map(|(i, _)| PatchId(i as u32))
    }

    /// Emitted power per channel: the sum of emission times area, in f64.
    pub fn emitted_power(&self) -> DVec3 {
        self.patches.iter().map(|p| p.emission.as_dvec3() * p.area as f64).sum()
    }

    pub fn quad_count(&self) -> usize {
        self.patches.iter().filter(|p| p.is_quad()).count()
    }
}

/// Why a scene could not be had. Each names the file and, where there is one, the line or
/// element at fault.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("unknown scene '{name}': not a built-in ({known}) and no such file")]
    UnknownScene { name: String, known: String },
    // Not a `source` field: the message says the cause, which a chain would say twice.
    #[error("{}: cannot read: {error}", path.display())]
    Io { path: PathBuf, error: std::io::Error },
    #[error("{}:{line}: not valid UTF-8 text", path.display())]
    NotUtf8 { path: PathBuf, line: usize },
    #[error("{}:{line}: {message}", path.display())]
    Malformed { path: PathBuf, line: usize, message: String },
    #[error("{}: malformed OBJ: {message}", path.display())]
    MalformedFile { path: PathBuf, message: String },
    #[error("{}:{line}: vertex {vertex} has a non-finite coordinate ({text})", path.display())]
    NonFiniteVertex { path: PathBuf, line: usize, vertex: usize, text: String },
    #[error("{}: material '{material}': {what} {value} is outside [0, 1)", path.display())]
    ReflectanceOutOfRange { path: PathBuf, material: String, what: &'static str, value: String },
    #[error("{}: material '{material}': emission Ke {value} must be finite and not negative", path.display())]
    BadEmission { path: PathBuf, material: String, value: String },
    #[error("{}: the scene has no faces with area", path.display())]
    Empty { path: PathBuf },
    #[error("{}: {message}", path.display())]
    Invalid { path: PathBuf, message: String },
}

impl SceneError {
    /// The same error, reported against `path`.
    pub(crate) fn at(self, path: &Path) -> SceneError {
        match self {
            SceneError::Empty { .. } => SceneError::Empty { path: path.to_path_buf() },
            SceneError::Invalid { message, .. } => SceneError::Invalid { path: path.to_path_buf(), message },
            other => other,
        }
    }
}

/// Loads a built-in scene by name, or a file by path (glTF by its extension `.gltf` or
/// `.glb`, MGF by `.mgf`, OBJ otherwise), meshed with `settings`.
pub fn load(spec: &str, settings: &MeshSettings) -> Result<Scene, SceneError> {
    if let Some(scene) = builtin::build(spec, settings) {
        return scene;
    }
    let path = Path::new(spec);
    let lower = spec.to_ascii_lowercase();
    if lower.ends_with(".gltf") || lower.ends_with(".glb") {
        return gltf::load(path, settings);
    }
    if lower.ends_with(".mgf") {
        return mgf::load(path, settings);
    }
    if path.exists() || lower.ends_with(".obj") {
        return obj::load(path, settings);
    }
    Err(SceneError::UnknownScene { name: spec.to_string(), known: builtin::NAMES.join(", ") })
}

/// A human-readable account of a scene: what `grouprad info` prints.
pub fn summary(scene: &Scene) -> String {
    use std::fmt::Write as _;
    let mut out = String::new();
    let quads = scene.quad_count();
    let _ = writeln!(out, "scene       {}", scene.name);
    let _ = writeln!(
        out,
        "patches     {} ({} quads, {} triangles)",
        scene.patches.len(),
        quads,
        scene.patches.len() - quads
    );
    let _ = writeln!(out, "vertices    {}", scene.vertices.len());
    let _ = writeln!(out, "objects     {}", scene.objects.len());
    let width = scene.objects.iter().map(|o| o.name.len()).max().unwrap_or(0);
    for object in &scene.objects {
        let patches = &scene.patches[object.patches.start as usize..object.patches.end as usize];
        let quads = patches.iter().filter(|p| p.is_quad()).count();
        let area: f64 = patches.iter().map(|p| p.area as f64).sum();
        let _ = writeln!(
            out,
            "  {:<width$}  {:>7} patches ({} quads, {} triangles), area {:.4}",
            object.name,
            patches.len(),
            quads,
            patches.len() - quads,
            area
        );
    }
    let emitters: Vec<PatchId> = scene.emitters().collect();
    let emitter_area: f64 = emitters.iter().map(|&id| scene.patch(id).area as f64).sum();
    let power = scene.emitted_power();
    let _ = writeln!(
        out,
        "emitters    {} patches, area {:.6}, power {:.6} {:.6} {:.6}",
        emitters.len(),
        emitter_area,
        power.x,
        power.y,
        power.z
    );
    let _ = writeln!(out, "total area  {:.6}", scene.total_area());
    let rho = scene.mean_reflectance();
    let _ = writeln!(out, "reflectance {:.4} {:.4} {:.4} (area-weighted mean)", rho.x, rho.y, rho.z);
    let b = scene.bounds();
    let _ = writeln!(
        out,
        "bounds      min ({} {} {}) max ({} {} {})",
        b.min.x + scene.origin.x,
        b.min.y + scene.origin.y,
        b.min.z + scene.origin.z,
        b.max.x + scene.origin.x,
        b.max.y + scene.origin.y,
        b.max.z + scene.origin.z
    );
    let _ = writeln!(out, "mesh hash   {}", scene.mesh_hash());
    if scene.warnings.is_empty() {
        let _ = writeln!(out, "warnings    none");
    } else {
        let _ = writeln!(out, "warnings    {}", scene.warnings.len());
        for warning in &scene.warnings {
            let _ = writeln!(out, "  {warning}");
        }
    }
    out
}
