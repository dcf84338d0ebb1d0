//! Which patches meet at each vertex, the material a vertex carries, and where directed
//! shooting samples a vertex's light.

use glam::DVec3;

use crate::scene::{PatchId, Scene, VertexId};

/// Which patches meet at each vertex, and the material a vertex carries.
pub(super) struct Topology {
    pub(super) offsets: Vec<u32>,
    pub(super) patches: Vec<PatchId>,
    pub(super) vertex_reflectance: Vec<DVec3>,
    pub(super) vertex_emission: Vec<DVec3>,
    /// Where a vertex samples incoming light in directed mode: moved a little into its
    /// patches (see [`RECEIVER_INSET`]).
    pub(super) receive_points: Vec<glam::Vec3>,
}

/// Directed mode samples a vertex's irradiance this fraction of the way from the vertex to the
/// mean centre of its patches. Exactly at a vertex the field can be singular: a vertex on the
/// edge where a wall meets the shooting floor lies in the shooter's plane and sees nothing,
/// while every point just above it sees half its hemisphere filled. The inset takes the limit
/// from inside the surface, where the patch's own values live.
pub const RECEIVER_INSET: f32 = 1e-2;

impl Topology {
    pub(super) fn new(scene: &Scene) -> Topology {
        let mut counts = vec![0u32; scene.vertices.len() + 1];
        for p in &scene.patches {
            for v in p.vertices() {
                counts[v.index() + 1] += 1;
            }
        }
        for i in 1..counts.len() {
            counts[i] += counts[i - 1];
        }
        let offsets = counts.clone();
        let mut fill = counts;
        let mut patches = vec![PatchId(0); *offsets.last().unwrap_or(&0) as usize];
        let mut vertex_reflectance = vec![DVec3::ZERO; scene.vertices.len()];
        let mut vertex_emission = vec![DVec3::ZERO; scene.vertices.len()];
        for (i, p) in scene.patches.iter().enumerate() {
            for v in p.vertices() {
                patches[fill[v.index()] as usize] = PatchId(i as u32);
                fill[v.index()] += 1;
                // Welding keeps one material per vertex: any of its patches will do.
                vertex_reflectance[v.index()] = p.reflectance.as_dvec3();
                vertex_emission[v.index()] = p.emission.as_dvec3();
            }
        }
        let receive_points = (0..scene.vertices.len())
            .map(|v| {
                let position = scene.vertices[v].position;
                let around = &patches[offsets[v] as usize..offsets[v + 1] as usize];
                let (sum, area) = around.iter().fold((glam::DVec3::ZERO, 0.0), |(s, a), &p| {
                    let patch = scene.patch(p);
                    (s + patch.centroid.as_dvec3() * patch.area as f64, a + patch.area as f64)
                });
                if area > 0.0 { position.lerp((sum / area).as_vec3(), RECEIVER_INSET) } else { position }
            })
            .collect();
        Topology { offsets, patches, vertex_reflectance, vertex_emission, receive_points }
    }

    pub(super) fn patches_of(&self, v: VertexId) -> &[PatchId] {
        &self.patches[self.offsets[v.index()] as usize..self.offsets[v.index() + 1] as usize]
    }
}
