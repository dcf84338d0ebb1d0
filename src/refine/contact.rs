//! Contact cuts (a patch cut along the edges of geometry lying on it) and the probes that find a
//! piece covered by other geometry.

use glam::{DVec2, DVec3, Vec3};
use rayon::prelude::*;

use super::polygon::{Frame, crosses, split_by_line};
use crate::sampling::tangent_frame;
use crate::scene::{PatchId, Scene};
use crate::trace::SceneBvh;

/// Every patch's edges, with the patch: `(a, b, patch)`.
pub(super) type Edge = (DVec3, DVec3, u32);

pub(super) fn edges(scene: &Scene) -> Vec<Edge> {
    scene
        .patch_ids()
        .flat_map(|id| {
            let corners: Vec<DVec3> = scene.corner_positions(id).map(Vec3::as_dvec3).collect();
            (0..corners.len()).map(move |i| (corners[i], corners[(i + 1) % corners.len()], id.0)).collect::<Vec<_>>()
        })
        .collect()
}

/// How close to a plane a point is in it: `1e-5` of the scene's diagonal.
pub(super) fn touching(scene: &Scene) -> f64 {
    1e-5 * (scene.bounds().diagonal() as f64).max(f64::MIN_POSITIVE)
}

/// Each patch cut along the edges of other patches that lie in its plane and cross it.
pub(super) fn contact_cuts(scene: &Scene, edges: &[Edge]) -> Vec<Vec<Vec<DVec3>>> {
    let bounds = scene.bounds();
    let diagonal = (bounds.diagonal() as f64).max(f64::MIN_POSITIVE);
    let touching = touching(scene);
    // Every edge once per patch, bucketed in a uniform grid by its bounding box.
    let cells = ((edges.len() as f64).cbrt().ceil() as usize).clamp(1, 128);
    let cell = diagonal / cells as f64;
    let min = bounds.min.as_dvec3();
    let index =
        |x: DVec3| ((x - min) / cell).floor().as_ivec3().clamp(glam::IVec3::ZERO, glam::IVec3::splat(cells as i32 - 1));
    let mut grid: std::collections::HashMap<glam::IVec3, Vec<u32>> = std::collections::HashMap::new();
    for (e, (a, b, _)) in edges.iter().enumerate() {
        let (lo, hi) = (index(a.min(*b) - touching), index(a.max(*b) + touching));
        for x in lo.x..=hi.x {
            for y in lo.y..=hi.y {
                for z in lo.z..=hi.z {
                    grid.entry(glam::IVec3::new(x, y, z)).or_default().push(e as u32);
                }
            }
        }
    }
    scene
        .patch_ids()
        .collect::<Vec<_>>()
        .into_par_iter()
        .map(|id| {
            let frame = Frame::of(scene, id);
            let points: Vec<DVec3> = scene.corner_positions(id).map(Vec3::as_dvec3).collect();
            let (lo, hi) =
                points.iter().fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(l, h), p| (l.min(*p), h.max(*p)));
            let (lo, hi) = (index(lo - touching), index(hi + touching));
            let mut candidates = Vec::new();
            for x in lo.x..=hi.x {
                for y in lo.y..=hi.y {
                    for z in lo.z..=hi.z {
                        if let Some(list) = grid.get(&glam::IVec3::new(x, y, z)) {
                            candidates.extend_from_slice(list);
                        }
                    }
                }
            }
            candidates.sort_unstable();
            candidates.dedup();
            let whole = scene.patch(id).area as f64;
            let mut pieces = vec![points];
            for e in candidates {
                let (a, b, owner) = edges[e as usize];
                if owner == id.0 || frame.height(a).abs() > touching || frame.height(b).abs() > touching {
                    continue;
                }
                let (a2, b2) = (frame.flat(a), frame.flat(b));
                if a2.distance_squared(b2) == 0.0 {
                    continue;
                }
                let mut next = Vec::with_capacity(pieces.len() + 1);
                for piece in pieces {
                    let flat: Vec<DVec2> = piece.iter().map(|&x| frame.flat(x)).collect();
                    if crosses(&flat, a2, b2) {
                        let [(left, la), (right, ra)] = split_by_line(&piece, &frame, a2, b2, touching);
                        // A cut along the outline, or one leaving a sliver, is no cut.
                        if la > 1e-6 * whole && ra > 1e-6 * whole {
                            next.push(left);
                            next.push(right);
                            continue;
                        }
                    }
                    next.push(piece);
                }
                pieces = next;
            }
            pieces
        })
        .collect()
}

/// How far from an uncut patch's centre towards each corner the covering test also probes:
/// near the corners, inside the patch.
pub(super) const COVER_PROBE_REACH: f64 = 0.8;

/// Whether point `x` of a piece of patch `from` lies under other geometry, which nothing
/// can see: either a face lies on it (the probe ray along the normal touches one at once: a
/// casing's bottom on its stand), or probes every way meet, within `reach`, the backs of faces
/// (the inside of a box) and walls standing on the patch enclose the point: a ray in the plane,
/// each of eight ways, crosses an edge of a patch that lies in the plane and is not parallel
/// to it. The walls are what tell a box over the point from a canopy of one-sided leaves.
pub(super) fn covered(scene: &Scene, bvh: &SceneBvh, edges: &[Edge], from: PatchId, x: DVec3, reach: f64) -> bool {
    let n = scene.patch(from).normal;
    let Some(hit) = bvh.closest_hit_leaving(from, x.as_vec3(), n) else {
        return false;
    };
    if hit.t <= 4.0 * bvh.offset() {
        return true;
    }
    // Every probe, along the normal and eight ways at 45 and at 80 degrees to it, must meet
    // the back of a face: an open pot under a canopy of one-sided leaves lets some out.
    let (t, s) = tangent_frame(n);
    let probes = std::iter::once(n).chain([45f32, 80.0].into_iter().flat_map(|tilt| {
        let (cos, sin) = (tilt.to_radians().cos(), tilt.to_radians().sin());
        (0..8).map(move |k| {
            let phi = k as f32 * std::f32::consts::FRAC_PI_4;
            (n * cos + (t * phi.cos() + s * phi.sin()) * sin).normalize()
        })
    }));
    let inside = |d: Vec3| match bvh.closest_hit_leaving(from, x.as_vec3(), d) {
        Some(hit) if hit.t as f64 > reach => false,
        Some(hit) if scene.patch(hit.patch).normal.dot(d) > 0.0 => true,
        // A front face and a back face in one plane (a leg's top against the underside of the
        // desk top it holds) meet the probe at the same distance, and the tie may name either:
        // a back face there counts.
        Some(hit) => {
            let tie = hit.t + 4.0 * bvh.offset();
            let front = |p: PatchId| p == from || scene.patch(p).normal.dot(d) <= 0.0;
            bvh.closest_hit_in(x.as_vec3(), d, 0.0, tie, front).is_some()
        }
        None => false,
    };
    if !probes.into_iter().all(inside) {
        return false;
    }
    let frame = Frame::of(scene, from);
    let (touching, normal) = (touching(scene), scene.patch(from).normal);
    let walls: Vec<(DVec2, DVec2)> = edges
        .iter()
        .filter(|&&(a, b, owner)| {
            owner != from.0
                && frame.height(a).abs() <= touching
                && frame.height(b).abs() <= touching
                && scene.patch(PatchId(owner)).normal.dot(normal).abs() < 0.99
        })
        .map(|&(a, b, _)| (frame.flat(a), frame.flat(b)))
        .collect();
    let origin = frame.flat(x);
    (0..8).all(|k| {
        let phi = k as f64 * std::f64::consts::FRAC_PI_4;
        let d = DVec2::new(phi.cos(), phi.sin());
        walls.iter().any(|&(a, b)| {
            // Where the ray origin + t d meets the segment a + u (b - a), t > 0 and u in [0, 1].
            let e = b - a;
            let denominator = d.perp_dot(e);
            if denominator == 0.0 {
                return false;
            }
            let w = a - origin;
            let t = w.perp_dot(e) / denominator;
            let u = w.perp_dot(d) / denominator;
            t > 0.0 && (0.0..=1.0).contains(&u)
        })
    })
}
