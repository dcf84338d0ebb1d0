//! Rays against the scene: a compressed wide BVH (obvhs CWBVH) over the patches' triangles,
//! with closest-hit queries, queries that skip a set of patches (a group's own members), and
//! shadow rays between two points.
//!
//! Triangles are intersected with the watertight test of Woop, Benthin and Wald (2013), not
//! obvhs's Möller–Trumbore: a ray through a shared edge or vertex hits one of the faces that
//! meet there, so no ray leaks out of a closed room. Offsets against self-intersection scale
//! with the scene's size and its distance from the origin, never fixed constants.
//!
//! obvhs's node test has one fixed constant of its own: it clips every box to `t >= 1e-4`, in
//! whatever units the tree is in, which would cull hits closer than that to the ray's start
//! (a ray starting beside a wall, or any ray in a millimetre-sized scene). The tree is
//! therefore built in coordinates scaled by a power of two that makes the scene about a
//! million units across: exact in floating point, and it shrinks that constant to 1e-10 of
//! the scene.

use std::time::Duration;

use glam::{Vec3, Vec3A};
use obvhs::BvhBuildParams;
use obvhs::aabb::Aabb;
use obvhs::cwbvh::{CwBvh, builder::build_cwbvh};
use obvhs::ray::{Ray, RayHit};
use obvhs::triangle::Triangle;

use crate::scene::{PatchId, Scene};

mod fans;
pub use fans::{Fan, MAX_FAN, ShadowFans};

/// What a closest-hit query found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub patch: PatchId,
    /// Distance along the (unit) ray direction.
    pub t: f32,
}

/// A triangle in BVH order with the patch it belongs to.
#[derive(Clone, Copy, Debug)]
struct TraceTriangle {
    v: [Vec3A; 3],
    patch: PatchId,
}

/// Per-ray constants of the watertight test: the axis the ray mostly travels along and the
/// shear that maps the ray onto it.
#[derive(Clone, Copy)]
struct Shear {
    k: [usize; 3],
    s: [f32; 3],
}

impl Shear {
    #[inline]
    fn new(d: Vec3A) -> Shear {
        let kz = d.abs().max_position();
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        if d[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        Shear { k: [kx, ky, kz], s: [d[kx] / d[kz], d[ky] / d[kz], 1.0 / d[kz]] }
    }
}

/// Watertight ray-triangle distance, `INFINITY` for a miss or a hit outside `tmin..=tmax`.
#[inline(always)]
fn intersect_watertight(tri: &[Vec3A; 3], origin: Vec3A, shear: &Shear, tmin: f32, tmax: f32) -> f32 {
    let [kx, ky, kz] = shear.k;
    let [sx, sy, sz] = shear.s;
    let a = tri[0] - origin;
    let b = tri[1] - origin;
    let c = tri[2] - origin;
    let (ax, ay) = (a[kx] - sx * a[kz], a[ky] - sy * a[kz]);
    let (bx, by) = (b[kx] - sx * b[kz], b[ky] - sy * b[kz]);
    let (cx, cy) = (c[kx] - sx * c[kz], c[ky] - sy * c[kz]);
    let mut u = cx * by - cy * bx;
    let mut v = ax * cy - ay * cx;
    let mut w = bx * ay - by * ax;
    // On an edge in single precision: decide it in double, so both faces agree.
    if u == 0.0 || v == 0.0 || w == 0.0 {
        let (ax, ay, bx, by, cx, cy) = (ax as f64, ay as f64, bx as f64, by as f64, cx as f64, cy as f64);
        u = (cx * by - cy * bx) as f32;
        v = (ax * cy - ay * cx) as f32;
        w = (bx * ay - by * ax) as f32;
    }
    if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
        return f32::INFINITY;
    }
    let det = u + v + w;
    if det == 0.0 {
        return f32::INFINITY;
    }
    let t_scaled = u * (sz * a[kz]) + v * (sz * b[kz]) + w * (sz * c[kz]);
    let t = t_scaled / det;
    if t >= tmin && t <= tmax { t } else { f32::INFINITY }
}

/// Keeps the nearer of `best` and a hit on `patch` at `t` (`INFINITY` for a miss); equally
/// near hits go to the lower patch id, so the answer does not depend on the order of testing.
#[inline]
fn keep_nearer(best: &mut Option<Hit>, patch: PatchId, t: f32) {
    if t.is_finite() && best.is_none_or(|b| t < b.t || (t == b.t && patch < b.patch)) {
        *best = Some(Hit { patch, t });
    }
}

/// A triangle's box grown by `pad` on every side.
fn padded_box(v: &[Vec3A; 3], pad: f32) -> Aabb {
    let pad = Vec3A::splat(pad);
    Aabb::new(v[0].min(v[1]).min(v[2]) - pad, v[0].max(v[1]).max(v[2]) + pad)
}

/// The BVH over a scene's patches.
pub struct SceneBvh {
    bvh: CwBvh,
    /// In tree coordinates: scene coordinates times `scale`.
    triangles: Vec<TraceTriangle>,
    /// In scene units.
    offset: f32,
    /// A power of two: tree coordinates over scene coordinates.
    scale: f32,
}

/// The size, in tree units, the scene is scaled to.
const TREE_SIZE: f32 = (1u32 << 20) as f32;

impl SceneBvh {
    /// The build settings: the BVH is built once per scene, so a fast build is the right trade.
    pub fn build_params() -> BvhBuildParams {
        BvhBuildParams::fast_build()
    }

    /// The scene's patches as plain triangles, with the patch each came from (a quad gives two).
    pub fn scene_triangles(scene: &Scene) -> (Vec<Triangle>, Vec<PatchId>) {
        let mut tris = Vec::with_capacity(scene.patches.len() * 2);
        let mut owners = Vec::with_capacity(scene.patches.len() * 2);
        for id in scene.patch_ids() {
            let (pair, n) = scene.patch_triangles(id);
            for t in &pair[..n] {
                tris.push(Triangle { v0: t[0].into(), v1: t[1].into(), v2: t[2].into() });
                owners.push(id);
            }
        }
        (tris, owners)
    }

    pub fn build(scene: &Scene) -> SceneBvh {
        let bounds = scene.bounds();
        let scale = if bounds.diagonal() > 0.0 && bounds.diagonal().is_finite() {
            2f32.powi((TREE_SIZE / bounds.diagonal()).log2().round() as i32)
        } else {
            1.0
        };
        let (mut tris, owners) = Self::scene_triangles(scene);
        for t in &mut tris {
            t.v0 *= scale;
            t.v1 *= scale;
            t.v2 *= scale;
        }
        // Rounding in f32 grows with the coordinates' magnitude; the geometry's own scale sets
        // how far a spawned ray must step to leave its surface for good.
        let offset =
            (1e-5 * bounds.diagonal() + 64.0 * f32::EPSILON * bounds.max_abs_coordinate()).max(f32::MIN_POSITIVE);
        // Boxes padded by the offset: a ray that meets a triangle exactly on its boundary (an
        // edge or corner shared with a neighbour, a ray in the plane of a flat node) must not
        // be culled by rounding in the box test before the watertight test sees it.
        let boxes: Vec<Aabb> = tris.iter().map(|t| padded_box(&[t.v0, t.v1, t.v2], offset * scale)).collect();
        let bvh = build_cwbvh(&boxes, Self::build_params(), &mut Duration::default());
        // Stored in BVH leaf order, so traversal indexes them directly.
        let triangles = bvh
            .primitive_indices
            .iter()
            .map(|&i| {
                let t = &tris[i as usize];
                TraceTriangle { v: [t.v0, t.v1, t.v2], patch: owners[i as usize] }
            })
            .collect();
        SceneBvh { bvh, triangles, offset, scale }
    }

    /// The distance by which rays start past their origin and stop short of their target.
    pub fn offset(&self) -> f32 {
        self.offset
    }

    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// The closest patch hit by the ray from `origin` along unit `direction` at a distance in
    /// `tmin..=tmax`, skipping patches for which `skip` is true. Ties go to the lower patch id,
    /// so the answer does not depend on the tree's layout.
    #[inline]
    pub fn closest_hit_in(
        &self,
        origin: Vec3,
        direction: Vec3,
        tmin: f32,
        tmax: f32,
        skip: impl Fn(PatchId) -> bool,
    ) -> Option<Hit> {
        let origin = Vec3A::from(origin) * self.scale;
        let direction = Vec3A::from(direction);
        let shear = Shear::new(direction);
        let ray = Ray::new(origin, direction, tmin * self.scale, tmax * self.scale);
        let mut best: Option<Hit> = None;
        let mut hit = RayHit::none();
        self.bvh.ray_traverse(ray, &mut hit, |r, index| {
            let tri = &self.triangles[index];
            if skip(tri.patch) {
                return f32::INFINITY;
            }
            let t = intersect_watertight(&tri.v, origin, &shear, r.tmin, r.tmax);
            keep_nearer(&mut best, tri.patch, t);
            t
        });
        best.map(|h| Hit { t: h.t / self.scale, ..h })
    }

    /// The closest hit of a ray leaving a surface point: it starts one offset out.
    #[inline]
    pub fn closest_hit(&self, origin: Vec3, direction: Vec3) -> Option<Hit> {
        self.closest_hit_in(origin, direction, self.offset, f32::INFINITY, |_| false)
    }

    /// The closest hit of a ray leaving a point of patch `from`. A planar patch cannot be hit
    /// again by a ray leaving it, so it is skipped and the ray starts at distance zero: no
    /// offset lets a ray that starts beside a crease slip past the wall it runs into.
    #[inline]
    pub fn closest_hit_leaving(&self, from: PatchId, origin: Vec3, direction: Vec3) -> Option<Hit> {
        self.closest_hit_in(origin, direction, 0.0, f32::INFINITY, |p| p == from)
    }

    /// Whether anything lies between a point of patch `from` and a surface point `to`: the
    /// segment starts at `from` itself (which it skips) and stops one offset short of `to`.
    #[inline]
    pub fn occluded_leaving(&self, from_patch: PatchId, from: Vec3, to: Vec3) -> bool {
        self.occluded_between(from, to, 0.0, |p| p == from_patch)
    }

    /// Whether anything but the patches `skip` names lies between `from`, a point on one of
    /// them or in open space, and a surface point `to`: the segment starts at `from` itself and
    /// stops one offset short of `to`.
    #[inline]
    pub fn occluded_leaving_any(&self, from: Vec3, to: Vec3, skip: impl Fn(PatchId) -> bool) -> bool {
        self.occluded_between(from, to, 0.0, skip)
    }

    /// Whether anything but the patches `skip` names lies between `from` and `to` (both
    /// surface points: the segment is shortened by an offset at each end).
    #[inline]
    pub fn occluded_skipping(&self, from: Vec3, to: Vec3, skip: impl Fn(PatchId) -> bool) -> bool {
        self.occluded_between(from, to, self.offset, skip)
    }

    #[inline]
    fn occluded_between(&self, from: Vec3, to: Vec3, start: f32, skip: impl Fn(PatchId) -> bool) -> bool {
        let delta = to - from;
        let distance = delta.length();
        // Endpoints this close (or NaN) cannot have anything between them.
        if distance.is_nan() || distance <= start + self.offset {
            return false;
        }
        let direction = Vec3A::from(delta / distance);
        let origin = Vec3A::from(from) * self.scale;
        let shear = Shear::new(direction);
        let (tmin, tmax) = (start * self.scale, (distance - self.offset) * self.scale);
        let ray = Ray::new(origin, direction, tmin, tmax);
        !self.bvh.ray_traverse_miss(ray, |_, index| {
            let tri = &self.triangles[index];
            if skip(tri.patch) {
                return f32::INFINITY;
            }
            intersect_watertight(&tri.v, origin, &shear, tmin, tmax)
        })
    }

    /// Whether anything lies between two surface points.
    #[inline]
    pub fn occluded(&self, from: Vec3, to: Vec3) -> bool {
        self.occluded_skipping(from, to, |_| false)
    }

    /// The closest hit found by testing every triangle: the reference the BVH is checked
    /// against, with the same intersection test and tie rule.
    pub fn brute_force_closest_hit(
        &self,
        origin: Vec3,
        direction: Vec3,
        tmin: f32,
        tmax: f32,
        skip: impl Fn(PatchId) -> bool,
    ) -> Option<Hit> {
        let origin = Vec3A::from(origin) * self.scale;
        let shear = Shear::new(Vec3A::from(direction));
        let (tmin, tmax) = (tmin * self.scale, tmax * self.scale);
        let mut best: Option<Hit> = None;
        for tri in self.triangles.iter().filter(|t| !skip(t.patch)) {
            keep_nearer(&mut best, tri.patch, intersect_watertight(&tri.v, origin, &shear, tmin, tmax));
        }
        best.map(|h| Hit { t: h.t / self.scale, ..h })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shared_edge_is_hit_by_exactly_one_side_or_both() {
        // Two triangles sharing the diagonal of the unit square, a ray straight down the edge.
        let a = [Vec3A::new(0.0, 0.0, 0.0), Vec3A::new(1.0, 0.0, 0.0), Vec3A::new(1.0, 1.0, 0.0)];
        let b = [Vec3A::new(0.0, 0.0, 0.0), Vec3A::new(1.0, 1.0, 0.0), Vec3A::new(0.0, 1.0, 0.0)];
        for k in 0..=100 {
            let p = k as f32 / 100.0;
            let origin = Vec3A::new(p, p, 1.0);
            let shear = Shear::new(Vec3A::new(0.0, 0.0, -1.0));
            let hits = [a, b]
                .iter()
                .filter(|t| intersect_watertight(t, origin, &shear, 0.0, f32::INFINITY).is_finite())
                .count();
            assert!(hits >= 1, "ray at {p} slipped through the shared edge");
        }
    }
}
