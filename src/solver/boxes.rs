//! The bounding-box baseline the paper rejects (its section 3): each group is replaced by the
//! six faces of its members' axis-aligned bounding box, with the members' area-weighted mean
//! reflectance, and the members are hidden. The proxy scene is solved like any other; then each
//! member takes the radiosity of the box face whose normal is nearest its own. Built so that
//! its faults (six directions only, shadows of the box's shape, patches partly inside the box
//! lit wrongly) can be measured rather than argued.
//!
//! Members that emit stay in the scene as themselves: a box cannot emit in their place.

use std::sync::Arc;

use glam::{DVec3, Vec3, Vec3Swizzles};

use crate::scene::mesh::BoxFace;
use crate::scene::{Object, ObjectId, Patch, PatchId, Scene, Vertex, VertexId};

use super::{Groups, Solution};

/// A scene with its groups boxed, and the way back from the proxy's patches to the real ones.
#[derive(Clone, Debug)]
pub struct BoundingBoxes {
    proxy: Arc<Scene>,
    /// Per real patch, the proxy patch whose radiosity it takes.
    patch_source: Vec<PatchId>,
    /// Per real vertex, the same vertex in the proxy, if a patch kept there uses it.
    vertex_source: Vec<Option<VertexId>>,
    boxes: usize,
}

impl BoundingBoxes {
    /// The proxy of `scene` with every group of `groups` replaced by its box.
    pub fn new(scene: &Scene, groups: &Groups) -> BoundingBoxes {
        let boxed = |p: PatchId| groups.of(p).is_some() && !scene.patch(p).is_emitter();
        let mut proxy = Scene {
            name: format!("{} (groups as bounding boxes)", scene.name),
            patches: Vec::new(),
            vertices: Vec::new(),
            objects: Vec::new(),
            origin: scene.origin,
            camera: scene.camera,
            warnings: Vec::new(),
            refinement: None,
        };
        let mut patch_source = vec![PatchId(u32::MAX); scene.patches.len()];
        let mut vertex_source = vec![None; scene.vertices.len()];

        // The patches that stay, object by object, so objects stay contiguous ranges.
        for object in &scene.objects {
            let start = proxy.patches.len() as u32;
            for id in object.patch_ids().filter(|&p| !boxed(p)) {
                let mut patch = scene.patch(id).clone();
                for corner in &mut patch.corners[..patch.corner_count as usize] {
                    *corner = *vertex_source[corner.index()].get_or_insert_with(|| {
                        proxy.vertices.push(scene.vertex(*corner).clone());
                        VertexId(proxy.vertices.len() as u32 - 1)
                    });
                }
                patch.object = ObjectId(proxy.objects.len() as u32);
                patch_source[id.index()] = PatchId(proxy.patches.len() as u32);
                proxy.patches.push(patch);
            }
            let end = proxy.patches.len() as u32;
            if end > start {
                proxy.objects.push(Object { name: object.name.clone(), patches: start..end });
            }
        }

        // One box per group with members left to box.
        let mut boxes = 0;
        for id in groups.ids() {
            let members: Vec<PatchId> = groups.group(id).patches.iter().copied().filter(|&p| boxed(p)).collect();
            if members.is_empty() {
                continue;
            }
            boxes += 1;
            let (mut min, mut max) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
            let (mut reflectance, mut area) = (DVec3::ZERO, 0.0);
            for &p in &members {
                for corner in scene.corner_positions(p) {
                    min = min.min(corner);
                    max = max.max(corner);
                }
                let patch = scene.patch(p);
                reflectance += patch.reflectance.as_dvec3() * patch.area as f64;
                area += patch.area as f64;
            }
            let reflectance = if area > 0.0 { (reflectance / area).as_vec3() } else { Vec3::ZERO };
            let cuboid = crate::scene::mesh::Cuboid::from_min_max(min, max);
            let object = ObjectId(proxy.objects.len() as u32);
            let start = proxy.patches.len() as u32;
            let mut faces: Vec<(Vec3, PatchId)> = Vec::new();
            for face in BoxFace::ALL {
                let normal = face.normal();
                // The product of the two other extents; zero for the sides of a flat group.
                let extent = max - min;
                let face_area = (extent.yzx() * extent.zxy()).dot(normal.abs());
                // NaN (a group of degenerate patches) is skipped like zero.
                if face_area.is_nan() || face_area <= 0.0 {
                    continue;
                }
                let first = proxy.vertices.len() as u32;
                let corners = cuboid.face_corners(face);
                proxy.vertices.extend(corners.iter().map(|&position| Vertex { position, normal }));
                faces.push((normal, PatchId(proxy.patches.len() as u32)));
                proxy.patches.push(Patch {
                    corners: std::array::from_fn(|i| VertexId(first + i as u32)),
                    corner_count: 4,
                    area: face_area,
                    normal,
                    centroid: corners.iter().copied().sum::<Vec3>() / 4.0,
                    reflectance,
                    emission: Vec3::ZERO,
                    object,
                });
            }
            proxy.objects.push(Object {
                name: format!("{} (box)", groups.group(id).name),
                patches: start..proxy.patches.len() as u32,
            });
            for &p in &members {
                let normal = scene.patch(p).normal;
                let nearest = faces.iter().max_by(|a, b| a.0.dot(normal).total_cmp(&b.0.dot(normal)));
                // A group with no face has no area at all; its members take the first kept patch.
                patch_source[p.index()] = nearest.map_or(PatchId(0), |&(_, f)| f);
            }
        }
        BoundingBoxes { proxy: Arc::new(proxy), patch_source, vertex_source, boxes }
    }

    /// The scene to solve in place of the real one.
    pub fn proxy(&self) -> &Arc<Scene> {
        &self.proxy
    }

    /// How many groups were replaced by a box.
    pub fn boxes(&self) -> usize {
        self.boxes
    }

    /// The proxy's solution mapped back to the real `scene`: a kept patch or vertex keeps its
    /// value; a member takes its box face's; a vertex only members use takes the area-weighted
    /// mean of theirs.
    pub fn solution(&self, scene: &Scene, proxy: &Solution) -> Solution {
        let take = |values: &[DVec3]| -> Vec<DVec3> {
            self.patch_source.iter().map(|p| values.get(p.index()).copied().unwrap_or(DVec3::ZERO)).collect()
        };
        let patch_radiosity = take(&proxy.patch_radiosity);
        let patch_unshot = take(&proxy.patch_unshot);
        let mut sums = vec![(DVec3::ZERO, 0.0f64); scene.vertices.len()];
        for (patch, b) in scene.patches.iter().zip(&patch_radiosity) {
            for v in patch.vertices() {
                sums[v.index()].0 += *b * patch.area as f64;
                sums[v.index()].1 += patch.area as f64;
            }
        }
        let vertex_radiosity = self
            .vertex_source
            .iter()
            .zip(&sums)
            .map(|(source, &(sum, area))| match source {
                Some(v) => proxy.vertex_radiosity[v.index()],
                None if area > 0.0 => sum / area,
                None => DVec3::ZERO,
            })
            .collect();
        Solution { patch_radiosity, patch_unshot, vertex_radiosity, ambient: proxy.ambient }
    }
}
