//! A stable hash of a mesh: what reference files and caches name the mesh they were made for by.

use super::Scene;

/// 64-bit FNV-1a: a stable hash (unlike std's, which may change between Rust releases).
pub(crate) struct Fnv(pub(crate) u64);

impl Fnv {
    pub(crate) fn new() -> Fnv {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    pub(crate) fn bytes(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    pub(crate) fn u64(&mut self, v: u64) {
        self.bytes(&v.to_le_bytes());
    }
    pub(crate) fn f32(&mut self, v: f32) {
        self.bytes(&v.to_bits().to_le_bytes());
    }
}

impl Scene {
    /// A hash of everything in a scene that its radiosities depend on: the vertices' positions
    /// and each patch's corners, reflectance, emission and object. The mesh settings are in it
    /// through the mesh they made; names, cameras and warnings are not.
    pub fn mesh_hash(&self) -> String {
        let mut h = Fnv::new();
        h.u64(self.vertices.len() as u64);
        for v in &self.vertices {
            v.position.to_array().into_iter().for_each(|c| h.f32(c));
        }
        h.u64(self.patches.len() as u64);
        for p in &self.patches {
            h.u64(p.corner_count as u64);
            p.vertices().iter().for_each(|v| h.u64(v.0 as u64));
            p.reflectance.to_array().into_iter().chain(p.emission.to_array()).for_each(|c| h.f32(c));
            h.u64(p.object.0 as u64);
        }
        format!("{:016x}", h.0)
    }
}
