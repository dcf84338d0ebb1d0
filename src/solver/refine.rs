//! A mesh as fine as the light needs, made from the mesh a scene was built with.
//!
//! 1. **Contact cuts.** Where an edge of other geometry lies on a patch (a key standing on a
//!    keyboard's base, a stand on a desk), the patch is cut along it, and a piece that other
//!    geometry covers (a face lies on it, or it looks into the inside of a box whose walls
//!    stand around it) is dropped: nothing can see it, and kept it would spread over its whole area, and shine, the
//!    light that only its uncovered part received.
//! 2. **Adaptive splitting.** Every piece's direct irradiance is evaluated at its corners and
//!    centre (the exact form factor of each cell of each emitter, a shadow ray each); a piece
//!    whose centre disagrees with its corners' mean by more than the tolerance is split in four,
//!    and its children are looked at again, up to a depth. A shadow edge, a peak beside a light
//!    and the light in a narrow gap are resolved where they are and nowhere else. A smooth
//!    ramp is left whole, its mean well read, unless a surface standing clear of it looks at it
//!    from close by and from beside it (the casing over a desk, through the mouth of the gap
//!    under it): that surface sees the ramp's near end, so there a piece whose light spreads by
//!    more than `near_spread` of its mean is split too (with `spread`, everywhere).
//!
//! Visibility is traced in the unrefined scene: cutting a surface changes no geometry. The
//! result is a new [`Scene`] whose [`Refinement`] says which unrefined patch each patch is part
//! of, so that groups, references and errors can be read on the unrefined mesh. Everything is
//! deterministic: no random numbers, results collected in order.

use glam::{DVec2, DVec3, Vec3};
use rayon::prelude::*;

use super::sampling::{EmitterCells, facing_alike, polygon_form_factor, tangent_frame};
use crate::scene::{Material, MeshBuilder, MeshSettings, PatchId, Refinement, Scene, SceneError};
use crate::trace::SceneBvh;

/// How far a mesh is refined.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RefineSettings {
    /// A piece is split when the direct irradiance at its centre and the mean of its corners'
    /// differ by more than this fraction of their mean.
    pub tolerance: f64,
    /// How many times a piece may be split in four.
    pub max_depth: u8,
    /// Splitting stops (and says so) before the mesh passes this many patches.
    pub max_patches: usize,
    /// Also split a piece where the direct light across its probes spreads by more than this
    /// fraction of their mean, even evenly (a ramp): what a surface close to the piece's dark
    /// or bright end sees is not its mean. `None`: only where the light curves.
    pub spread: Option<f64>,
    /// The same, only where a surface standing clear of the piece looks at it from close by
    /// and from beside it (the casing over a desk, through the mouth of the gap under it):
    /// only there is the near end of a ramp seen instead of its mean. `None`: nowhere.
    pub near_spread: Option<f64>,
}

impl Default for RefineSettings {
    fn default() -> Self {
        RefineSettings { tolerance: 0.25, max_depth: 4, max_patches: 250_000, spread: None, near_spread: Some(0.5) }
    }
}

/// What refining did.
#[derive(Clone, Debug, PartialEq)]
pub struct RefineReport {
    pub coarse_patches: usize,
    /// Coarse patches cut along the edges of geometry standing on them.
    pub cut: usize,
    /// Pieces dropped as covered, and their area.
    pub dropped: usize,
    pub dropped_area: f64,
    /// Pieces split in four by the direct light's variation.
    pub split: usize,
    pub patches: usize,
    /// The patch cap stopped the splitting before the tolerance was met everywhere.
    pub capped: bool,
}

impl std::fmt::Display for RefineReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "refined {} patches into {}: {} cut along contact edges, {} covered pieces dropped (area {:.4}), {} pieces split{}",
            self.coarse_patches,
            self.patches,
            self.cut,
            self.dropped,
            self.dropped_area,
            self.split,
            if self.capped { " (stopped at the patch cap)" } else { "" }
        )
    }
}

/// Below this fraction of the scene's mean direct irradiance a piece is dark enough that its
/// variation does not matter: no split.
const DARK: f64 = 0.1;

/// Emitter cells per side for the direct light near an emitter.
const EMITTER_SIDE: u32 = 8;

/// A convex planar piece of a coarse patch.
#[derive(Clone, Debug)]
struct Piece {
    parent: u32,
    points: Vec<DVec3>,
    depth: u8,
}

/// A patch's plane with an orthonormal frame, for working in its 2D coordinates.
struct Frame {
    origin: DVec3,
    normal: DVec3,
    t: DVec3,
    s: DVec3,
}

impl Frame {
    fn of(scene: &Scene, id: PatchId) -> Frame {
        let p = scene.patch(id);
        let (t, s) = tangent_frame(p.normal);
        let origin = scene.vertex(p.corners[0]).position.as_dvec3();
        Frame { origin, normal: p.normal.as_dvec3(), t: t.as_dvec3(), s: s.as_dvec3() }
    }
    fn flat(&self, x: DVec3) -> DVec2 {
        let d = x - self.origin;
        DVec2::new(d.dot(self.t), d.dot(self.s))
    }
    fn height(&self, x: DVec3) -> f64 {
        (x - self.origin).dot(self.normal)
    }
}

fn area2(points: &[DVec2]) -> f64 {
    let mut sum = 0.0;
    for i in 0..points.len() {
        let (a, b) = (points[i], points[(i + 1) % points.len()]);
        sum += a.perp_dot(b);
    }
    sum * 0.5
}

/// Area of a planar polygon in 3D (Newell).
fn area3(points: &[DVec3]) -> f64 {
    let mut sum = DVec3::ZERO;
    for i in 0..points.len() {
        sum += points[i].cross(points[(i + 1) % points.len()]);
    }
    sum.length() * 0.5
}

fn centroid(points: &[DVec3]) -> DVec3 {
    points.iter().sum::<DVec3>() / points.len() as f64
}

/// Whether the segment `a..b` passes through the convex counter-clockwise polygon `poly`
/// (touching its outline counts: the cut that follows then makes a sliver and is refused).
fn crosses(poly: &[DVec2], a: DVec2, b: DVec2) -> bool {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    let d = b - a;
    for i in 0..poly.len() {
        let (p, q) = (poly[i], poly[(i + 1) % poly.len()]);
        let inward = (q - p).perp();
        let start = (a - p).dot(inward);
        let rate = d.dot(inward);
        if rate == 0.0 {
            if start < 0.0 {
                return false;
            }
        } else {
            let t = -start / rate;
            if rate > 0.0 { t0 = t0.max(t) } else { t1 = t1.min(t) }
        }
        if t0 > t1 {
            return false;
        }
    }
    true
}

/// The two sides of a convex polygon cut by the line through `a` and `b` (Sutherland–Hodgman),
/// in 3D, with their 2D areas. Corners within `on_line` of the line lie on it, in both sides:
/// a line along the outline, computed in rounding, then cuts off nothing.
fn split_by_line(points: &[DVec3], frame: &Frame, a: DVec2, b: DVec2, on_line: f64) -> [(Vec<DVec3>, f64); 2] {
    let m = (b - a).perp().normalize();
    let side = |x: DVec3| {
        let s = (frame.flat(x) - a).dot(m);
        if s.abs() <= on_line { 0.0 } else { s }
    };
    let mut halves = [Vec::new(), Vec::new()];
    for i in 0..points.len() {
        let (p, q) = (points[i], points[(i + 1) % points.len()]);
        let (sp, sq) = (side(p), side(q));
        if sp >= 0.0 {
            halves[0].push(p);
        }
        if sp <= 0.0 {
            halves[1].push(p);
        }
        if (sp > 0.0 && sq < 0.0) || (sp < 0.0 && sq > 0.0) {
            let x = p + (q - p) * (sp / (sp - sq));
            halves[0].push(x);
            halves[1].push(x);
        }
    }
    halves.map(|h| {
        let flat: Vec<DVec2> = h.iter().map(|&x| frame.flat(x)).collect();
        let area = if h.len() >= 3 { area2(&flat).abs() } else { 0.0 };
        (h, area)
    })
}

/// Every patch's edges, with the patch: `(a, b, patch)`.
type Edge = (DVec3, DVec3, u32);

fn edges(scene: &Scene) -> Vec<Edge> {
    scene
        .patch_ids()
        .flat_map(|id| {
            let corners: Vec<DVec3> = scene.corner_positions(id).map(Vec3::as_dvec3).collect();
            (0..corners.len()).map(move |i| (corners[i], corners[(i + 1) % corners.len()], id.0)).collect::<Vec<_>>()
        })
        .collect()
}

/// How close to a plane a point is in it: `1e-5` of the scene's diagonal.
fn touching(scene: &Scene) -> f64 {
    1e-5 * (scene.bounds().diagonal() as f64).max(f64::MIN_POSITIVE)
}

/// Each patch cut along the edges of other patches that lie in its plane and cross it.
fn contact_cuts(scene: &Scene, edges: &[Edge]) -> Vec<Vec<Vec<DVec3>>> {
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
const COVER_PROBE_REACH: f64 = 0.8;

/// Whether point `x` of a piece of patch `from` lies under other geometry, which nothing
/// can see: either a face lies on it (the probe ray along the normal touches one at once: a
/// casing's bottom on its stand), or probes every way meet, within `reach`, the backs of faces
/// (the inside of a box) and walls standing on the patch enclose the point: a ray in the plane,
/// each of eight ways, crosses an edge of a patch that lies in the plane and is not parallel
/// to it. The walls are what tell a box over the point from a canopy of one-sided leaves.
fn covered(scene: &Scene, bvh: &SceneBvh, edges: &[Edge], from: PatchId, x: DVec3, reach: f64) -> bool {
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

/// The emitters' cells, for the direct light.
struct Emitters {
    cells: EmitterCells,
    /// Per emitter, the mean of its emission's channels: the criterion needs one number.
    grey: Vec<f64>,
}

impl Emitters {
    fn of(scene: &Scene) -> Emitters {
        let cells = EmitterCells::of(scene, EMITTER_SIDE);
        let grey = cells.patches.iter().map(|&p| scene.patch(p).emission.as_dvec3().element_sum() / 3.0).collect();
        Emitters { cells, grey }
    }

    /// The direct irradiance (the channels' mean) at point `x` of patch `at`.
    fn irradiance(&self, scene: &Scene, bvh: &SceneBvh, at: PatchId, x: DVec3) -> f64 {
        let normal = scene.patch(at).normal;
        let xf = x.as_vec3();
        let mut sum = 0.0;
        for (e, &emitter) in self.cells.patches.iter().enumerate() {
            let source = scene.patch(emitter);
            if emitter == at || facing_alike(normal, source.normal) {
                continue;
            }
            if source.normal.dot(xf - self.cells.whole(e).center) <= 0.0 {
                continue;
            }
            for cell in self.cells.seen_from(e, xf) {
                let unoccluded = polygon_form_factor(xf, normal, cell.outline());
                if unoccluded > 0.0 && !bvh.occluded_leaving_any(cell.center, xf, |p| p == emitter || p == at) {
                    sum += unoccluded * self.grey[e];
                }
            }
        }
        sum
    }
}

/// How far a surface beside a piece may reach, in the piece's widths measured from its
/// centre, and still see its near end rather than its mean.
const REACH: f64 = 3.0;

/// The scene's smooth surfaces (patches joined by shared vertices: a floor, one face of a box),
/// each with its vertices' positions.
struct Surfaces {
    of_patch: Vec<u32>,
    vertices: Vec<Vec<DVec3>>,
}

impl Surfaces {
    fn of(scene: &Scene) -> Surfaces {
        let mut root: Vec<u32> = (0..scene.vertices.len() as u32).collect();
        fn find(root: &mut [u32], mut v: u32) -> u32 {
            while root[v as usize] != v {
                root[v as usize] = root[root[v as usize] as usize];
                v = root[v as usize];
            }
            v
        }
        for patch in &scene.patches {
            let first = find(&mut root, patch.corners[0].0);
            for corner in &patch.vertices()[1..] {
                let other = find(&mut root, corner.0);
                root[other as usize] = first;
            }
        }
        let mut index = vec![u32::MAX; scene.vertices.len()];
        let mut vertices: Vec<Vec<DVec3>> = Vec::new();
        for v in 0..scene.vertices.len() as u32 {
            let r = find(&mut root, v) as usize;
            if index[r] == u32::MAX {
                index[r] = vertices.len() as u32;
                vertices.push(Vec::new());
            }
            vertices[index[r] as usize].push(scene.vertices[v as usize].position.as_dvec3());
        }
        let of_patch = scene.patches.iter().map(|p| index[find(&mut root, p.corners[0].0) as usize]).collect();
        Surfaces { of_patch, vertices }
    }

    /// The height of the lowest point of `patch`'s surface over the plane through `c` with
    /// unit normal `n`: zero or less where the surface runs into the plane.
    fn clearance(&self, patch: PatchId, c: DVec3, n: DVec3) -> f64 {
        self.vertices[self.of_patch[patch.index()] as usize]
            .iter()
            .map(|&v| (v - c).dot(n))
            .fold(f64::INFINITY, f64::min)
    }
}

/// Whether a surface standing clear of `piece`'s plane faces it from within [`REACH`] of its
/// widths and reaches past its outline: the casing over a desk, seen through the mouth of the
/// gap under it, or a plate hovering over a larger piece. Such a surface sees the piece's near
/// end, not its mean. A surface the piece runs into (a wall on a floor, a key on its base) does
/// not count: its foot sees the same corner at every scale, and splitting for it would never
/// end. Found by a fan of rays from the piece's centre (the normal and three rings of eight,
/// down to 10 degrees above its plane).
fn overlooked_from_beside(scene: &Scene, bvh: &SceneBvh, surfaces: &Surfaces, piece: &Piece) -> bool {
    let parent = PatchId(piece.parent);
    let n = scene.patch(parent).normal;
    let nd = n.as_dvec3();
    let (t, s) = tangent_frame(n);
    let c = centroid(&piece.points);
    let width = piece.points.iter().map(|p| p.distance(c)).fold(0.0, f64::max) * 2.0;
    let origin = c.as_vec3();
    let points = &piece.points;
    let beside = |q: DVec3| {
        (0..points.len()).any(|i| {
            let (a, b) = (points[i], points[(i + 1) % points.len()]);
            (b - a).cross(q - a).dot(nd) < 0.0
        })
    };
    let overlooks = |d: Vec3| {
        bvh.closest_hit_leaving(parent, origin, d).is_some_and(|hit| {
            f64::from(hit.t) < REACH * width
                && scene.patch(hit.patch).normal.dot(d) < 0.0
                && beside((origin + d * hit.t).as_dvec3())
                && surfaces.clearance(hit.patch, c, nd) > 1e-3 * width
        })
    };
    overlooks(n)
        || [60f32, 30.0, 10.0].into_iter().any(|elevation| {
            let (sin_e, cos_e) = elevation.to_radians().sin_cos();
            (0..8).any(|k| {
                let (sin_a, cos_a) = (k as f32 * std::f32::consts::FRAC_PI_4).sin_cos();
                overlooks(n * sin_e + (t * cos_a + s * sin_a) * cos_e)
            })
        })
}

/// A piece's corners pulled 1% towards its centre (a point exactly on an outline may lie on
/// the edge of a shadow or of a box standing there), and its centre.
fn probe_points(piece: &Piece) -> Vec<DVec3> {
    let c = centroid(&piece.points);
    piece.points.iter().map(|&p| p.lerp(c, 1e-2)).chain(std::iter::once(c)).collect()
}

/// A piece cut in four (a quad through its edges' midpoints and centre, a triangle through its
/// edges' midpoints); a polygon of more corners, left by contact cuts, in triangles about its
/// centre.
fn quarters(piece: &Piece) -> Vec<Piece> {
    let p = &piece.points;
    let mid = |a: DVec3, b: DVec3| (a + b) * 0.5;
    let child = |points: Vec<DVec3>| Piece { parent: piece.parent, points, depth: piece.depth + 1 };
    match p.len() {
        3 => {
            let (ab, bc, ca) = (mid(p[0], p[1]), mid(p[1], p[2]), mid(p[2], p[0]));
            vec![
                child(vec![p[0], ab, ca]),
                child(vec![ab, p[1], bc]),
                child(vec![ca, bc, p[2]]),
                child(vec![ab, bc, ca]),
            ]
        }
        4 => {
            let (ab, bc, cd, da) = (mid(p[0], p[1]), mid(p[1], p[2]), mid(p[2], p[3]), mid(p[3], p[0]));
            let o = centroid(p);
            vec![
                child(vec![p[0], ab, o, da]),
                child(vec![ab, p[1], bc, o]),
                child(vec![o, bc, p[2], cd]),
                child(vec![da, o, cd, p[3]]),
            ]
        }
        n => {
            let o = centroid(p);
            (0..n).map(|i| child(vec![o, p[i], p[(i + 1) % n]])).collect()
        }
    }
}

/// Refines `scene` (traced by `bvh`, its own BVH) as the module says; `mesh` gives the crease
/// angle the refined mesh is welded with.
pub fn refine(
    scene: &Scene,
    bvh: &SceneBvh,
    settings: &RefineSettings,
    mesh: &MeshSettings,
) -> Result<(Scene, RefineReport), SceneError> {
    check(scene, settings)?;
    let coarse = scene.patches.len();
    let edges = edges(scene);
    let cuts = contact_cuts(scene, &edges);
    let cut = cuts.iter().filter(|c| c.len() > 1).count();
    let pieces: Vec<Piece> = cuts
        .into_iter()
        .enumerate()
        .flat_map(|(i, list)| list.into_iter().map(move |points| Piece { parent: i as u32, points, depth: 0 }))
        .collect();
    // What covers a piece stands on it, so it lies within half the scene; beyond that a back
    // face is more likely a surface turned the wrong way than a lid.
    let reach = 0.5 * scene.bounds().diagonal() as f64;
    // A piece cut along contact edges lies wholly on one side of each, under what touches it or
    // not, and its centre speaks for it. A patch left whole is covered where its centre and
    // points near each of its corners are: a light hanging just under the middle of a ceiling
    // of one patch (touching nothing, so cutting nothing) covers the centre, not the corners.
    let mut pieces_of = vec![0u32; coarse];
    for piece in &pieces {
        pieces_of[piece.parent as usize] += 1;
    }
    let keep: Vec<bool> = pieces
        .par_iter()
        .map(|piece| {
            let centre = centroid(&piece.points);
            let whole = pieces_of[piece.parent as usize] == 1;
            let near_corners =
                piece.points.iter().filter(|_| whole).map(|&c| centre + COVER_PROBE_REACH * (c - centre));
            !std::iter::once(centre)
                .chain(near_corners)
                .all(|x| covered(scene, bvh, &edges, PatchId(piece.parent), x, reach))
        })
        .collect();
    let (mut dropped, mut dropped_area) = (0usize, 0.0f64);
    let mut live = Vec::with_capacity(pieces.len());
    for (piece, keep) in pieces.into_iter().zip(keep) {
        if keep {
            live.push(piece);
        } else {
            dropped += 1;
            dropped_area += area3(&piece.points);
        }
    }

    let (done, split, capped) = split_adaptively(scene, bvh, live, settings);
    let mut refined = rebuild(scene, done, mesh)?;
    let total = scene.total_area();
    if total > 0.0 && dropped_area > 0.1 * total {
        refined.warnings.push(format!(
            "refining dropped {:.0}% of the surface as covered by other geometry; if faces point the wrong way, fix them or solve the mesh unrefined",
            100.0 * dropped_area / total
        ));
    }
    let report = RefineReport {
        coarse_patches: coarse,
        cut,
        dropped,
        dropped_area,
        split,
        patches: refined.patches.len(),
        capped,
    };
    Ok((refined, report))
}

fn check(scene: &Scene, settings: &RefineSettings) -> Result<(), SceneError> {
    let positive = |x: f64| x.is_finite() && x > 0.0;
    let bad = |what: &str, value: f64| SceneError::Invalid {
        path: scene.name.clone().into(),
        message: format!("refinement {what} {value} must be a positive number"),
    };
    if !positive(settings.tolerance) {
        return Err(bad("tolerance", settings.tolerance));
    }
    match settings.spread {
        Some(spread) if !positive(spread) => Err(bad("spread", spread)),
        _ => Ok(()),
    }
}

/// Splits pieces of `scene`'s patches where the direct light at their centre and the mean of
/// their corners disagree, or with `settings.spread` where it spreads (step 2), looking at
/// every child again; returns the pieces kept, how
/// many were split, and whether the patch cap stopped it. The pieces come back in their
/// parents' order.
fn split_adaptively(
    scene: &Scene,
    bvh: &SceneBvh,
    live: Vec<Piece>,
    settings: &RefineSettings,
) -> (Vec<Piece>, usize, bool) {
    let emitters = Emitters::of(scene);
    let surfaces = Surfaces::of(scene);
    let values = |pieces: &[Piece]| -> Vec<Vec<f64>> {
        pieces
            .par_iter()
            .map(|piece| {
                let parent = PatchId(piece.parent);
                probe_points(piece).into_iter().map(|x| emitters.irradiance(scene, bvh, parent, x)).collect()
            })
            .collect()
    };
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let mut done: Vec<Piece> = Vec::new();
    let mut open = live;
    let mut open_values = values(&open);
    let scene_mean = {
        let area: f64 = scene.total_area();
        let weighted: f64 = open.iter().zip(&open_values).map(|(p, v)| area3(&p.points) * mean(v)).sum();
        if area > 0.0 { weighted / area } else { 0.0 }
    };
    // Corners and centre are the trapezoid's and the midpoint's rule: where they agree the
    // field is near linear over the piece and its mean is well read (a ramp up from a wall's
    // edge, say); where they do not, a shadow edge, a peak or a gap lies inside it.
    let wants_split = |piece: &Piece, v: &Vec<f64>| {
        let (centre, corners) = v.split_last().expect("a piece has corners");
        let scale = mean(v).max(DARK * scene_mean);
        let (lo, hi) = v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
        let curved = (centre - mean(corners)).abs() > settings.tolerance * scale;
        let spread = |threshold: Option<f64>| threshold.is_some_and(|spread| hi - lo > spread * scale);
        let ramp = spread(settings.spread)
            || (spread(settings.near_spread) && overlooked_from_beside(scene, bvh, &surfaces, piece));
        piece.depth < settings.max_depth && (curved || ramp)
    };
    let (mut split, mut capped) = (0usize, false);
    while !open.is_empty() {
        let wanted: Vec<bool> = open.par_iter().zip(&open_values).map(|(piece, v)| wants_split(piece, v)).collect();
        let mut next = Vec::new();
        for (piece, wanted) in open.into_iter().zip(wanted) {
            if wanted && !capped && done.len() + next.len() + 4 <= settings.max_patches {
                split += 1;
                next.extend(quarters(&piece));
            } else {
                capped |= wanted;
                done.push(piece);
            }
        }
        open_values = values(&next);
        open = next;
    }
    done.sort_by_key(|p| p.parent);
    (done, split, capped)
}

/// The mesh of `done`, pieces of `scene`'s patches, with its [`Refinement`] referring to
/// `scene`.
fn rebuild(scene: &Scene, done: Vec<Piece>, mesh: &MeshSettings) -> Result<Scene, SceneError> {
    let mut b = MeshBuilder::new(scene.name.clone());
    let objects: Vec<_> = scene.objects.iter().map(|o| b.object(&o.name)).collect();
    for piece in &done {
        let patch = scene.patch(PatchId(piece.parent));
        let points: Vec<Vec3> = piece.points.iter().map(|p| p.as_vec3()).collect();
        b.polygon(
            objects[patch.object.index()],
            &points,
            Material { reflectance: patch.reflectance, emission: patch.emission },
        );
    }
    b.set_camera(scene.camera);
    let (mut refined, sources) = b.build_with_sources(&MeshSettings { max_edge: None, ..*mesh })?;
    refined.origin = scene.origin;
    refined.warnings = scene.warnings.clone();
    let (parent, depth) = sources.iter().map(|&f| (PatchId(done[f as usize].parent), done[f as usize].depth)).unzip();
    refined.refinement = Some(Refinement {
        coarse_patches: scene.patches.len(),
        coarse_hash: scene.mesh_hash(),
        coarse_vertices: scene.vertices.len(),
        parent,
        depth,
    });
    Ok(refined)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::mesh::{BoxFace, Cuboid};

    /// A square of the plane `y` from `(x0, z0)`, `w` wide, facing up or down.
    fn square(x0: f32, z0: f32, w: f32, y: f32, up: bool) -> Vec<Vec3> {
        let mut points = vec![
            Vec3::new(x0, y, z0 + w),
            Vec3::new(x0 + w, y, z0 + w),
            Vec3::new(x0 + w, y, z0),
            Vec3::new(x0, y, z0),
        ];
        if !up {
            points.reverse();
        }
        points
    }

    /// A floor with a box standing on it and a plate hovering 4 cm over it: a floor piece
    /// beside the hovering plate is overlooked from beside, and so is one under it (the plate
    /// reaches past its outline, where it sees the piece's near end); one at the box's foot
    /// is not (the box runs into the floor), nor one far from both.
    #[test]
    fn a_piece_is_overlooked_from_beside_by_what_stands_clear_of_it_only() {
        let mut b = MeshBuilder::new("overlooked");
        let grey = Material::diffuse(0.5, 0.5, 0.5);
        let floor = b.object("floor");
        b.polygon(floor, &square(-1.0, -1.0, 2.0, 0.0, true), grey);
        let block = b.object("box");
        let body = Cuboid::from_min_max(Vec3::new(0.1, 0.0, -0.1), Vec3::new(0.3, 0.2, 0.1));
        b.cuboid(block, body, &BoxFace::NO_BOTTOM, None, grey);
        let plate = b.object("plate");
        b.polygon(plate, &square(-0.6, -0.1, 0.2, 0.04, false), grey);
        let scene = b.build(&MeshSettings::default()).unwrap();
        let bvh = SceneBvh::build(&scene);
        let surfaces = Surfaces::of(&scene);
        let floor = scene.object(scene.object_by_name("floor").unwrap()).patch_ids().next().unwrap();
        assert!(scene.patch(floor).normal.y > 0.99);
        let piece = |x0: f32, z0: f32| Piece {
            parent: floor.0,
            points: square(x0, z0, 0.06, 0.0, true).into_iter().map(Vec3::as_dvec3).collect(),
            depth: 0,
        };
        let overlooked = |x0, z0| overlooked_from_beside(&scene, &bvh, &surfaces, &piece(x0, z0));
        assert!(overlooked(-0.4, -0.03), "beside the hovering plate");
        assert!(!overlooked(0.04, -0.03), "at the box's foot");
        assert!(!overlooked(0.6, 0.6), "far from both");
        assert!(overlooked(-0.53, -0.03), "under the plate");
    }

    /// A desk top on a leg whose top lies in the plane of the desk top's underside: from the
    /// floor inside the leg, the probe up meets the desk top's front and the leg top's back at
    /// the same distance. The tie goes to the desk top (the lower id), yet the floor there is
    /// covered; under the desk beside the leg it is not.
    #[test]
    fn a_floor_inside_a_leg_under_a_coplanar_top_is_covered() {
        let mut b = MeshBuilder::new("leg");
        let grey = Material::diffuse(0.5, 0.5, 0.5);
        let floor = b.object("floor");
        b.polygon(floor, &square(-1.0, -1.0, 2.0, 0.0, true), grey);
        let top = b.object("top");
        b.cuboid(
            top,
            Cuboid::from_min_max(Vec3::new(-0.5, 0.7, -0.5), Vec3::new(0.5, 0.75, 0.5)),
            &BoxFace::ALL,
            None,
            grey,
        );
        let leg = b.object("leg");
        let body = Cuboid::from_min_max(Vec3::new(-0.45, 0.0, -0.45), Vec3::new(-0.35, 0.7, -0.35));
        b.cuboid(leg, body, &BoxFace::NO_BOTTOM, None, grey);
        let scene = b.build(&MeshSettings::default()).unwrap();
        let bvh = SceneBvh::build(&scene);
        let edges = edges(&scene);
        let floor = scene.object(scene.object_by_name("floor").unwrap()).patch_ids().next().unwrap();
        let reach = 0.5 * scene.bounds().diagonal() as f64;
        let up = bvh.closest_hit_leaving(floor, Vec3::new(-0.4, 0.0, -0.4), Vec3::Y).unwrap();
        assert!(scene.patch(up.patch).normal.y < 0.0, "the tie names the desk top's underside");
        assert!(covered(&scene, &bvh, &edges, floor, DVec3::new(-0.4, 0.0, -0.4), reach), "inside the leg");
        assert!(!covered(&scene, &bvh, &edges, floor, DVec3::new(0.0, 0.0, 0.0), reach), "under the desk");
    }
}
