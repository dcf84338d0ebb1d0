//! Turning polygons into patches: validation, quads kept or split, polygons triangulated,
//! subdivision to a maximum edge length, and vertex welding within smooth surfaces.
//!
//! The built-in scenes and the OBJ loader both describe a scene as objects of polygons and let
//! [`MeshBuilder::build`] make the patches, so both follow the same rules.

use std::collections::HashMap;
use std::path::PathBuf;

use glam::{DVec3, Quat, Vec3};

use super::{Camera, Material, Object, ObjectId, Patch, Scene, SceneError, Vertex, VertexId};

/// How polygons become patches.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshSettings {
    /// Subdivide every patch whose edges are longer than this (scene units). `None` keeps the
    /// faces as given, which for the built-in scenes is already as fine as their lighting needs.
    pub max_edge: Option<f32>,
    /// Patches of one object and material meeting at an angle below this share vertices (one
    /// smooth surface); at larger angles they get vertices of their own (a crease).
    pub crease_angle_degrees: f32,
}

impl Default for MeshSettings {
    fn default() -> Self {
        MeshSettings { max_edge: None, crease_angle_degrees: 30.0 }
    }
}

/// No coordinate may lie further out than this: the squares of lengths (areas) must stay far
/// inside `f32`'s range (`3.4e38`).
pub const MAX_COORDINATE: f32 = 1e15;

/// No scene may grow beyond this many patches through subdivision: it would not fit in memory.
pub const MAX_PATCHES: usize = 20_000_000;

/// A quad whose corners stray from their common plane by more than this fraction of its longer
/// diagonal is not planar and is split into two triangles.
const PLANARITY_TOLERANCE: f64 = 1e-3;

/// A face is degenerate, and dropped, when its area is below `(this * scene diagonal)^2`: far
/// below any real patch (a ten-millionth of a scene's area is about `3e-4` diagonals wide), and
/// above what rounding leaves of a face whose corners are collinear or repeated.
const DEGENERATE_SIZE: f64 = 1e-6;

#[derive(Clone, Copy, Debug)]
struct Face {
    start: u32,
    len: u32,
    material: u32,
    object: u32,
}

/// Which faces of a box to make.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BoxFace {
    PosX,
    NegX,
    PosY,
    NegY,
    PosZ,
    NegZ,
}

impl BoxFace {
    pub const ALL: [BoxFace; 6] =
        [BoxFace::PosX, BoxFace::NegX, BoxFace::PosY, BoxFace::NegY, BoxFace::PosZ, BoxFace::NegZ];
    /// All but the bottom: a box standing on something.
    pub const NO_BOTTOM: [BoxFace; 5] = [BoxFace::PosX, BoxFace::NegX, BoxFace::PosY, BoxFace::PosZ, BoxFace::NegZ];

    /// The outward unit normal of the face of an unrotated box.
    pub fn normal(self) -> Vec3 {
        match self {
            BoxFace::PosX => Vec3::X,
            BoxFace::NegX => Vec3::NEG_X,
            BoxFace::PosY => Vec3::Y,
            BoxFace::NegY => Vec3::NEG_Y,
            BoxFace::PosZ => Vec3::Z,
            BoxFace::NegZ => Vec3::NEG_Z,
        }
    }

    /// Corner signs, counter-clockwise seen from outside the box.
    fn corner_signs(self) -> [[f32; 3]; 4] {
        match self {
            BoxFace::PosX => [[1., -1., 1.], [1., -1., -1.], [1., 1., -1.], [1., 1., 1.]],
            BoxFace::NegX => [[-1., -1., -1.], [-1., -1., 1.], [-1., 1., 1.], [-1., 1., -1.]],
            BoxFace::PosY => [[-1., 1., 1.], [1., 1., 1.], [1., 1., -1.], [-1., 1., -1.]],
            BoxFace::NegY => [[-1., -1., -1.], [1., -1., -1.], [1., -1., 1.], [-1., -1., 1.]],
            BoxFace::PosZ => [[-1., -1., 1.], [1., -1., 1.], [1., 1., 1.], [-1., 1., 1.]],
            BoxFace::NegZ => [[1., -1., -1.], [-1., -1., -1.], [-1., 1., -1.], [1., 1., -1.]],
        }
    }
}

/// An oriented box: a centre, half extents and a rotation about the vertical (y) axis.
#[derive(Clone, Copy, Debug)]
pub struct Cuboid {
    pub center: Vec3,
    pub half: Vec3,
    pub yaw_degrees: f32,
}

impl Cuboid {
    pub fn new(center: Vec3, half: Vec3) -> Self {
        Cuboid { center, half, yaw_degrees: 0.0 }
    }

    /// A box from its lowest corner to its highest, unrotated.
    pub fn from_min_max(min: Vec3, max: Vec3) -> Self {
        Cuboid::new((min + max) * 0.5, (max - min) * 0.5)
    }

    pub fn rotated(mut self, yaw_degrees: f32) -> Self {
        self.yaw_degrees = yaw_degrees;
        self
    }

    /// The four corners of one face, counter-clockwise seen from outside.
    pub fn face_corners(&self, face: BoxFace) -> [Vec3; 4] {
        let rotation = Quat::from_rotation_y(self.yaw_degrees.to_radians());
        face.corner_signs().map(|s| self.center + rotation * (Vec3::from(s) * self.half))
    }
}

/// Collects a scene's objects and polygons; [`MeshBuilder::build`] makes the patches.
#[derive(Clone, Debug, Default)]
pub struct MeshBuilder {
    name: String,
    object_names: Vec<String>,
    points: Vec<Vec3>,
    faces: Vec<Face>,
    materials: Vec<Material>,
    camera: Option<Camera>,
    warnings: Vec<String>,
}

impl MeshBuilder {
    pub fn new(name: impl Into<String>) -> Self {
        MeshBuilder { name: name.into(), ..Default::default() }
    }

    /// The object called `name`, made if it does not exist yet: faces added under one name
    /// form one object wherever they come in the input.
    pub fn object(&mut self, name: &str) -> ObjectId {
        if let Some(i) = self.object_names.iter().position(|n| n == name) {
            return ObjectId(i as u32);
        }
        self.object_names.push(name.to_string());
        ObjectId(self.object_names.len() as u32 - 1)
    }

    pub fn set_camera(&mut self, camera: Camera) {
        self.camera = Some(camera);
    }

    pub fn warn(&mut self, message: impl Into<String>) {
        self.warnings.push(message.into());
    }

    fn material_index(&mut self, material: Material) -> u32 {
        let same = |m: &Material| {
            m.reflectance.to_array().map(f32::to_bits) == material.reflectance.to_array().map(f32::to_bits)
                && m.emission.to_array().map(f32::to_bits) == material.emission.to_array().map(f32::to_bits)
        };
        match self.materials.iter().position(same) {
            Some(i) => i as u32,
            None => {
                self.materials.push(material);
                self.materials.len() as u32 - 1
            }
        }
    }

    /// A planar polygon, counter-clockwise seen from its front. Three points make a triangle,
    /// four a quad (split if it is not planar and convex), more are triangulated.
    pub fn polygon(&mut self, object: ObjectId, points: &[Vec3], material: Material) {
        let material = self.material_index(material);
        self.faces.push(Face { start: self.points.len() as u32, len: points.len() as u32, material, object: object.0 });
        self.points.extend_from_slice(points);
    }

    /// A quad cut into `nu` by `nv` quads, bilinearly: `nu` along `corners[0] -> corners[1]`.
    pub fn grid(&mut self, object: ObjectId, corners: [Vec3; 4], nu: u32, nv: u32, material: Material) {
        for [a, b, c, d] in bilinear_cells(corners, nu.max(1), nv.max(1)) {
            self.polygon(object, &[a, b, c, d], material);
        }
    }

    /// A quad cut into cells no longer than `max_edge` on a side.
    pub fn grid_max_edge(&mut self, object: ObjectId, corners: [Vec3; 4], max_edge: f32, material: Material) {
        let (nu, nv) = quad_divisions(corners, max_edge);
        self.grid(object, corners, nu, nv, material);
    }

    /// The given faces of a box, facing out, each cut into cells no longer than `max_edge`.
    pub fn cuboid(
        &mut self,
        object: ObjectId,
        cuboid: Cuboid,
        faces: &[BoxFace],
        max_edge: Option<f32>,
        material: Material,
    ) {
        for &face in faces {
            let corners = cuboid.face_corners(face);
            match max_edge {
                Some(edge) => self.grid_max_edge(object, corners, edge, material),
                None => self.polygon(object, &corners, material),
            }
        }
    }

    /// The inside of a box (a room), facing in, cut into cells no longer than `max_edge`.
    pub fn room(&mut self, object: ObjectId, cuboid: Cuboid, max_edge: f32, material: impl Fn(BoxFace) -> Material) {
        for face in BoxFace::ALL {
            let [a, b, c, d] = cuboid.face_corners(face);
            self.grid_max_edge(object, [a, d, c, b], max_edge, material(face));
        }
    }

    /// Makes the scene: every face checked, split or subdivided as `settings` say, vertices
    /// welded. Zero-area faces are dropped with a counted warning; a scene without any face
    /// left is an error.
    pub fn build(self, settings: &MeshSettings) -> Result<Scene, SceneError> {
        self.build_with_sources(settings).map(|(scene, _)| scene)
    }

    /// [`build`](Self::build), and for each patch the index of the face (in the order faces
    /// were added) it came from: a face may make several patches, or none if degenerate.
    pub fn build_with_sources(mut self, settings: &MeshSettings) -> Result<(Scene, Vec<u32>), SceneError> {
        let scene_diagonal = {
            let (mut min, mut max) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
            for p in &self.points {
                min = min.min(p.as_dvec3());
                max = max.max(p.as_dvec3());
            }
            if self.points.is_empty() { 0.0 } else { (max - min).length() }
        };
        if !scene_diagonal.is_finite() {
            return Err(SceneError::Invalid {
                path: PathBuf::from(&self.name),
                message: "a coordinate is not finite".into(),
            });
        }
        if let Some(far) = self.points.iter().find(|p| p.abs().max_element() > MAX_COORDINATE) {
            return Err(SceneError::Invalid {
                path: PathBuf::from(&self.name),
                message: format!(
                    "a vertex at ({:?} {:?} {:?}) lies beyond {MAX_COORDINATE:e} on an axis: its areas would not fit in single precision",
                    far.x, far.y, far.z
                ),
            });
        }
        let origin = self.move_near_origin(scene_diagonal);
        let min_area = (DEGENERATE_SIZE * scene_diagonal).powi(2);
        let max_edge = settings.max_edge;
        if let Some(edge) = settings.max_edge
            && !(edge.is_finite() && edge > 0.0)
        {
            return Err(SceneError::Invalid {
                path: PathBuf::from(&self.name),
                message: format!("max edge {edge} must be a positive length"),
            });
        }

        // Faces grouped by object, in the order the objects were named.
        let mut order: Vec<usize> = (0..self.faces.len()).collect();
        order.sort_by_key(|&i| self.faces[i].object);

        let mut shapes: Vec<Shape> = Vec::new();
        let mut degenerate = 0usize;
        let mut split_quads = 0usize;
        for &fi in &order {
            let face = self.faces[fi];
            let points = &self.points[face.start as usize..(face.start + face.len) as usize];
            let mut pieces: Vec<Vec<Vec3>> = Vec::new();
            match points.len() {
                0..=2 => {
                    degenerate += 1;
                    continue;
                }
                3 => pieces.push(points.to_vec()),
                4 => {
                    if is_planar_convex_quad(points) {
                        pieces.push(points.to_vec());
                    } else {
                        split_quads += 1;
                        pieces.extend(split_quad(points).into_iter().map(|t| t.to_vec()));
                    }
                }
                _ => pieces.extend(triangulate(points).into_iter().map(|t| t.to_vec())),
            }
            for piece in pieces {
                if polygon_area_normal(&piece).0 <= min_area {
                    degenerate += 1;
                    continue;
                }
                let cells = match max_edge {
                    Some(edge) => subdivide(&piece, edge),
                    None => vec![piece],
                };
                for cell in cells {
                    let (area, normal) = polygon_area_normal(&cell);
                    if area <= min_area {
                        degenerate += 1;
                        continue;
                    }
                    shapes.push(Shape { points: cell, area, normal, face, source: fi as u32 });
                    if shapes.len() > MAX_PATCHES {
                        return Err(SceneError::Invalid {
                            path: PathBuf::from(&self.name),
                            message: format!("meshing makes more than {MAX_PATCHES} patches; choose a longer max edge"),
                        });
                    }
                }
            }
        }
        if degenerate > 0 {
            self.warnings.push(format!("dropped {degenerate} degenerate (zero-area) face(s)"));
        }
        if split_quads > 0 {
            self.warnings.push(format!("split {split_quads} quad(s) that were not planar and convex into triangles"));
        }
        if shapes.is_empty() {
            return Err(SceneError::Empty { path: PathBuf::from(&self.name) });
        }

        let (patches, vertices, objects) = self.weld(&shapes, settings.crease_angle_degrees);
        let sources = shapes.iter().map(|s| s.source).collect();
        let mut scene = Scene {
            name: self.name,
            patches,
            vertices,
            objects,
            origin,
            camera: Camera { eye: Vec3::Z, target: Vec3::ZERO, up: Vec3::Y, fov_y_degrees: 45.0 },
            warnings: self.warnings,
            refinement: None,
        };
        let bounds = scene.bounds();
        scene.camera = self.camera.unwrap_or_else(|| default_camera(&scene.patches, bounds.min, bounds.max));
        if scene.emitters().next().is_none() {
            scene.warnings.push("the scene has no emitter: every radiosity will be zero".into());
        }
        Ok((scene, sources))
    }

    /// Moves the points of a scene lying far from the origin (on any axis, further than 16
    /// times the scene's diagonal) to around it, and returns the offset taken off. The offset
    /// on such an axis is the middle of the points' range there, in f32, so each subtraction
    /// is exact (the two numbers lie within a factor of two): the shape is kept bit for bit,
    /// and from then on every coordinate, sample and ray has precision relative to the scene.
    fn move_near_origin(&mut self, scene_diagonal: f64) -> Vec3 {
        let (mut min, mut max) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
        for p in &self.points {
            min = min.min(*p);
            max = max.max(*p);
        }
        let middle = (min + max) * 0.5;
        let far = |m: f32| (m.abs() as f64) > 16.0 * scene_diagonal;
        let origin = Vec3::new(
            if far(middle.x) { middle.x } else { 0.0 },
            if far(middle.y) { middle.y } else { 0.0 },
            if far(middle.z) { middle.z } else { 0.0 },
        );
        if origin != Vec3::ZERO {
            self.points.iter_mut().for_each(|p| *p -= origin);
            if let Some(camera) = &mut self.camera {
                camera.eye -= origin;
                camera.target -= origin;
            }
        }
        origin
    }

    /// Shares a vertex between patches of one object and material whose corners coincide and
    /// whose normals differ by less than the crease angle.
    fn weld(&self, shapes: &[Shape], crease_angle_degrees: f32) -> (Vec<Patch>, Vec<Vertex>, Vec<Object>) {
        let cos_crease = crease_angle_degrees.to_radians().cos() as f64;
        // Per welding key, the vertices made so far with the normal of the patch that made them.
        let mut by_key: HashMap<WeldKey, Vec<(u32, DVec3)>> = HashMap::new();
        let mut vertex_positions: Vec<Vec3> = Vec::new();
        let mut vertex_normal_sums: Vec<DVec3> = Vec::new();
        let mut patches = Vec::with_capacity(shapes.len());
        let mut objects: Vec<Object> =
            self.object_names.iter().map(|n| Object { name: n.clone(), patches: 0..0 }).collect();

        for shape in shapes {
            let mut corners = [VertexId(0); 4];
            for (slot, &p) in corners.iter_mut().zip(&shape.points) {
                let key = (shape.face.object, shape.face.material, p.to_array().map(f32::to_bits));
                let candidates = by_key.entry(key).or_default();
                let found = candidates.iter().find(|(_, n)| n.dot(shape.normal) >= cos_crease);
                let id = match found {
                    Some(&(id, _)) => id,
                    None => {
                        let id = vertex_positions.len() as u32;
                        vertex_positions.push(p);
                        vertex_normal_sums.push(DVec3::ZERO);
                        candidates.push((id, shape.normal));
                        id
                    }
                };
                vertex_normal_sums[id as usize] += shape.normal * shape.area;
                *slot = VertexId(id);
            }
            let n = shape.points.len();
            if n == 3 {
                corners[3] = corners[2];
            }
            let material = self.materials[shape.face.material as usize];
            let patch_index = patches.len() as u32;
            let object = &mut objects[shape.face.object as usize];
            if object.patches.is_empty() {
                object.patches = patch_index..patch_index;
            }
            object.patches.end = patch_index + 1;
            patches.push(Patch {
                corners,
                corner_count: n as u8,
                area: shape.area as f32,
                normal: shape.normal.as_vec3(),
                centroid: polygon_centroid(&shape.points),
                reflectance: material.reflectance,
                emission: material.emission,
                object: ObjectId(shape.face.object),
            });
        }

        // Objects left with no patches (every face degenerate) are dropped, and ids renumbered.
        let mut renumber = vec![u32::MAX; objects.len()];
        let mut kept = Vec::new();
        for (i, o) in objects.into_iter().enumerate() {
            if !o.patches.is_empty() {
                renumber[i] = kept.len() as u32;
                kept.push(o);
            }
        }
        for p in &mut patches {
            p.object = ObjectId(renumber[p.object.index()]);
        }

        let vertices = vertex_positions
            .into_iter()
            .zip(vertex_normal_sums)
            .map(|(position, n)| Vertex { position, normal: n.normalize_or_zero().as_vec3() })
            .collect();
        (patches, vertices, kept)
    }
}

/// Vertices are welded only within one object and material, at bit-identical positions.
type WeldKey = (u32, u32, [u32; 3]);

struct Shape {
    points: Vec<Vec3>,
    area: f64,
    normal: DVec3,
    face: Face,
    /// Index of the face in the builder's order.
    source: u32,
}

/// Area and unit normal of a planar polygon by Newell's method, in f64 about its first point.
pub fn polygon_area_normal(points: &[Vec3]) -> (f64, DVec3) {
    let origin = points[0].as_dvec3();
    let mut sum = DVec3::ZERO;
    for i in 1..points.len().saturating_sub(1) {
        let a = points[i].as_dvec3() - origin;
        let b = points[i + 1].as_dvec3() - origin;
        sum += a.cross(b);
    }
    let length = sum.length();
    if length > 0.0 && length.is_finite() { (0.5 * length, sum / length) } else { (0.0, DVec3::ZERO) }
}

/// Area-weighted centre of a polygon, as a fan of triangles from its first point.
fn polygon_centroid(points: &[Vec3]) -> Vec3 {
    let origin = points[0].as_dvec3();
    let mut weighted = DVec3::ZERO;
    let mut total = 0.0;
    for i in 1..points.len() - 1 {
        let a = points[i].as_dvec3() - origin;
        let b = points[i + 1].as_dvec3() - origin;
        let area = 0.5 * a.cross(b).length();
        weighted += (a + b) / 3.0 * area;
        total += area;
    }
    if total > 0.0 {
        (origin + weighted / total).as_vec3()
    } else {
        let mean = points.iter().map(|p| p.as_dvec3()).sum::<DVec3>() / points.len() as f64;
        mean.as_vec3()
    }
}

fn is_planar_convex_quad(p: &[Vec3]) -> bool {
    let (area, normal) = polygon_area_normal(p);
    if area <= 0.0 {
        return false;
    }
    let d: Vec<DVec3> = p.iter().map(|v| v.as_dvec3()).collect();
    let center = (d[0] + d[1] + d[2] + d[3]) / 4.0;
    let diagonal = (d[2] - d[0]).length().max((d[3] - d[1]).length());
    let planar = d.iter().all(|v| (v - center).dot(normal).abs() <= PLANARITY_TOLERANCE * diagonal);
    let convex = (0..4).all(|i| {
        let e0 = d[(i + 1) % 4] - d[i];
        let e1 = d[(i + 2) % 4] - d[(i + 1) % 4];
        e0.cross(e1).dot(normal) > 0.0
    });
    planar && convex
}

/// Two triangles from a quad, cut along the shorter diagonal (the better-shaped pair) unless
/// the quad is concave there, in which case along the other.
fn split_quad(p: &[Vec3]) -> [[Vec3; 3]; 2] {
    let along_02 = [[p[0], p[1], p[2]], [p[0], p[2], p[3]]];
    let along_13 = [[p[1], p[2], p[3]], [p[1], p[3], p[0]]];
    let (_, normal) = polygon_area_normal(p);
    let facing = |t: &[Vec3; 3]| {
        let (a, n) = polygon_area_normal(t);
        a > 0.0 && n.dot(normal) > 0.0
    };
    let shorter_02 = p[0].distance_squared(p[2]) <= p[1].distance_squared(p[3]);
    let (first, second) = if shorter_02 { (along_02, along_13) } else { (along_13, along_02) };
    if first.iter().all(facing) { first } else { second }
}

/// Ear-clipping triangulation of a simple polygon, in the plane of its Newell normal. A
/// polygon that is not simple falls back to a fan, which covers it where it is convex.
pub fn triangulate(points: &[Vec3]) -> Vec<[Vec3; 3]> {
    let (_, normal) = polygon_area_normal(points);
    // Project onto the two axes most perpendicular to the normal, keeping orientation.
    let axis = normal.abs().max_position();
    let (u, v) = match axis {
        0 => (1, 2),
        1 => (2, 0),
        _ => (0, 1),
    };
    let sign = if normal[axis] >= 0.0 { 1.0 } else { -1.0 };
    let flat: Vec<[f64; 2]> = points.iter().map(|p| [p[u] as f64, p[v] as f64 * sign]).collect();
    let cross = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
    let inside = |p: [f64; 2], a: [f64; 2], b: [f64; 2], c: [f64; 2]| {
        cross(a, b, p) >= 0.0 && cross(b, c, p) >= 0.0 && cross(c, a, p) >= 0.0
    };

    let mut remaining: Vec<usize> = (0..points.len()).collect();
    let mut triangles = Vec::with_capacity(points.len().saturating_sub(2));
    while remaining.len() > 3 {
        let n = remaining.len();
        let ear = (0..n).find(|&i| {
            let (a, b, c) = (remaining[(i + n - 1) % n], remaining[i], remaining[(i + 1) % n]);
            cross(flat[a], flat[b], flat[c]) > 0.0
                && remaining.iter().all(|&k| k == a || k == b || k == c || !inside(flat[k], flat[a], flat[b], flat[c]))
        });
        let Some(i) = ear else {
            // Not a simple polygon: fan what is left.
            for k in 1..remaining.len() - 1 {
                triangles.push([points[remaining[0]], points[remaining[k]], points[remaining[k + 1]]]);
            }
            return triangles;
        };
        let (a, b, c) = (remaining[(i + n - 1) % n], remaining[i], remaining[(i + 1) % n]);
        triangles.push([points[a], points[b], points[c]]);
        remaining.remove(i);
    }
    triangles.push([points[remaining[0]], points[remaining[1]], points[remaining[2]]]);
    triangles
}

/// How many cells along each side of a quad keep every edge no longer than `max_edge`.
fn quad_divisions(c: [Vec3; 4], max_edge: f32) -> (u32, u32) {
    // The ratio is nudged down so that an edge of exactly k * max_edge gives k cells, not k + 1
    // through rounding.
    let count = |length: f32| (((length / max_edge) * (1.0 - 1e-6)).ceil() as u32).clamp(1, 1 << 16);
    let u = c[0].distance(c[1]).max(c[3].distance(c[2]));
    let v = c[0].distance(c[3]).max(c[1].distance(c[2]));
    (count(u), count(v))
}

/// The `nu * nv` cells of a bilinear quad, each counter-clockwise like the quad.
fn bilinear_cells(c: [Vec3; 4], nu: u32, nv: u32) -> impl Iterator<Item = [Vec3; 4]> {
    let point = move |i: u32, j: u32| {
        let (s, t) = (i as f32 / nu as f32, j as f32 / nv as f32);
        c[0].lerp(c[1], s).lerp(c[3].lerp(c[2], s), t)
    };
    (0..nv)
        .flat_map(move |j| (0..nu).map(move |i| [point(i, j), point(i + 1, j), point(i + 1, j + 1), point(i, j + 1)]))
}

/// Cuts a triangle or planar quad into pieces with no edge longer than `max_edge`: quads
/// bilinearly, triangles into `n^2` similar triangles.
fn subdivide(points: &[Vec3], max_edge: f32) -> Vec<Vec<Vec3>> {
    if points.len() == 4 {
        let c = [points[0], points[1], points[2], points[3]];
        let (nu, nv) = quad_divisions(c, max_edge);
        return bilinear_cells(c, nu, nv).map(|q| q.to_vec()).collect();
    }
    let [a, b, c] = [points[0], points[1], points[2]];
    let longest = a.distance(b).max(b.distance(c)).max(c.distance(a));
    let n = (((longest / max_edge) * (1.0 - 1e-6)).ceil() as u32).clamp(1, 1 << 12);
    if n == 1 {
        return vec![points.to_vec()];
    }
    let point = |i: u32, j: u32| a + (b - a) * (i as f32 / n as f32) + (c - a) * (j as f32 / n as f32);
    let mut out = Vec::with_capacity((n * n) as usize);
    for j in 0..n {
        for i in 0..n - j {
            out.push(vec![point(i, j), point(i + 1, j), point(i, j + 1)]);
            if i + j + 1 < n {
                out.push(vec![point(i + 1, j), point(i + 1, j + 1), point(i, j + 1)]);
            }
        }
    }
    out
}

/// A camera for a file that brings none: [`Camera::framing`] from outside, or, where more of the
/// scene's area faces a point inside its box (a room, whose walls face in), from in there,
/// looking across to the far lower corner.
fn default_camera(patches: &[super::Patch], min: Vec3, max: Vec3) -> Camera {
    let outside = Camera::framing(min, max);
    let centre = (min + max) * 0.5;
    let half = (max - min) * 0.5;
    let eye = centre + half * Vec3::new(0.6, 0.3, 0.8);
    let inside = Camera { eye, target: centre - half * Vec3::new(0.3, 0.3, 0.3), up: Vec3::Y, fov_y_degrees: 60.0 };
    let facing = |eye: Vec3| -> f64 {
        patches.iter().filter(|p| p.normal.dot(eye - p.centroid) > 0.0).map(|p| p.area as f64).sum()
    };
    if facing(inside.eye) > facing(outside.eye) { inside } else { outside }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grey() -> Material {
        Material::diffuse(0.5, 0.5, 0.5)
    }

    #[test]
    fn box_faces_point_outward() {
        let cuboid = Cuboid::new(Vec3::new(1.0, 2.0, 3.0), Vec3::new(0.5, 1.0, 2.0)).rotated(30.0);
        for face in BoxFace::ALL {
            let corners = cuboid.face_corners(face);
            let (_, n) = polygon_area_normal(&corners);
            let center = corners.iter().copied().sum::<Vec3>() / 4.0;
            assert!(n.dot((center - cuboid.center).as_dvec3()) > 0.0, "{face:?} faces inward");
        }
    }

    #[test]
    fn subdivision_keeps_area_and_edge_bound() {
        let tri = [Vec3::ZERO, Vec3::new(3.0, 0.0, 0.0), Vec3::new(0.0, 2.0, 0.0)];
        let pieces = subdivide(&tri, 0.5);
        let total: f64 = pieces.iter().map(|p| polygon_area_normal(p).0).sum();
        assert!((total - 3.0).abs() < 1e-5, "area {total}");
        for p in &pieces {
            for i in 0..p.len() {
                assert!(p[i].distance(p[(i + 1) % p.len()]) <= 0.5 + 1e-5);
            }
        }
        let quad = [Vec3::ZERO, Vec3::X * 2.0, Vec3::new(2.0, 1.0, 0.0), Vec3::Y];
        assert_eq!(subdivide(&quad, 0.5).len(), 4 * 2);
    }

    #[test]
    fn concave_polygon_triangulates_inside_its_outline() {
        // An L shape: area 3.
        let l = [
            Vec3::ZERO,
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(2.0, 1.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(1.0, 2.0, 0.0),
            Vec3::new(0.0, 2.0, 0.0),
        ];
        let tris = triangulate(&l);
        assert_eq!(tris.len(), 4);
        let total: f64 = tris.iter().map(|t| polygon_area_normal(t).0).sum();
        assert!((total - 3.0).abs() < 1e-9);
        for t in &tris {
            assert!(polygon_area_normal(t).1.z > 0.0, "triangle flipped");
        }
    }

    #[test]
    fn welding_shares_within_a_surface_and_splits_at_creases() {
        let mut b = MeshBuilder::new("t");
        let o = b.object("o");
        // Two coplanar quads sharing an edge, and one at a right angle sharing the other edge.
        b.polygon(o, &[Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y], grey());
        b.polygon(o, &[Vec3::X, Vec3::X * 2.0, Vec3::new(2.0, 1.0, 0.0), Vec3::new(1.0, 1.0, 0.0)], grey());
        b.polygon(o, &[Vec3::ZERO, Vec3::Y, Vec3::new(0.0, 1.0, 1.0), Vec3::Z], grey());
        let scene = b.build(&MeshSettings::default()).unwrap();
        assert_eq!(scene.patches.len(), 3);
        // 6 vertices on the plane z=0, and 4 of the crease-separated wall.
        assert_eq!(scene.vertices.len(), 10);
    }

    #[test]
    fn warped_quads_are_split_and_degenerate_faces_dropped() {
        let mut b = MeshBuilder::new("t");
        let o = b.object("o");
        b.polygon(o, &[Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.5), Vec3::Y], grey());
        b.polygon(o, &[Vec3::ZERO, Vec3::X, Vec3::X * 2.0], grey());
        let scene = b.build(&MeshSettings::default()).unwrap();
        assert_eq!(scene.patches.len(), 2);
        assert!(scene.patches.iter().all(|p| !p.is_quad()));
        assert!(scene.warnings.iter().any(|w| w.contains("dropped 1 degenerate")), "{:?}", scene.warnings);
        assert!(scene.warnings.iter().any(|w| w.contains("split 1 quad")));
    }
}
