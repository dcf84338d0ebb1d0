//! Adaptive splitting: pieces cut in four where the direct light curves over them, or spreads
//! where a surface overlooks them from beside.

use glam::{DVec3, Vec3};
use std::sync::atomic::Ordering;

use rayon::prelude::*;

use super::polygon::{area3, centroid};
use super::{Piece, RefineSettings};
use crate::sampling::{EmitterCells, facing_alike, polygon_form_factor, tangent_frame};
use crate::scene::{PatchId, Scene};
use crate::trace::{Fan, SceneBvh, ShadowFans};

/// Below this fraction of the scene's mean direct irradiance a piece is dark enough that its
/// variation does not matter: no split.
pub(super) const DARK: f64 = 0.1;

/// Emitter cells per side for the direct light near an emitter.
pub(super) const EMITTER_SIDE: u32 = 8;
const _: () =
    assert!((EMITTER_SIDE * EMITTER_SIDE) as usize <= crate::trace::MAX_FAN, "an emitter's cells are one fan");

/// The emitters' cells, for the direct light.
pub(super) struct Emitters<'a> {
    cells: EmitterCells,
    /// Per emitter, the mean of its emission's channels: the criterion needs one number.
    grey: Vec<f64>,
    /// Per emitter, its cells' centres: the shadow rays near it start there.
    fans_from: Vec<Fan>,
    fans: ShadowFans<'a>,
}

impl<'a> Emitters<'a> {
    pub(super) fn of(scene: &Scene, bvh: &'a SceneBvh) -> Emitters<'a> {
        let cells = EmitterCells::of(scene, EMITTER_SIDE);
        let grey = cells.patches.iter().map(|&p| scene.patch(p).emission.as_dvec3().element_sum() / 3.0).collect();
        let fans_from = (0..cells.patches.len())
            .map(|e| {
                let centres = cells.seen_from(e, cells.whole(e).center).iter().map(|c| c.center).collect();
                Fan::new(centres, scene.patch(cells.patches[e]).normal)
            })
            .collect();
        Emitters { cells, grey, fans_from, fans: bvh.shadow_fans() }
    }

    /// The direct irradiance (the channels' mean) at each of the points `xs` of patch `at`
    /// (one piece's probes): per emitter, the exact form factor of each of its cells that a
    /// point sees. The shadow rays to one point are traced as a fan, the fans to the points
    /// together, and where none of a fan's rays is blocked the cells' factors are summed as the
    /// whole emitter's.
    pub(super) fn irradiance(&self, scene: &Scene, bvh: &SceneBvh, at: PatchId, xs: &[DVec3]) -> Vec<f64> {
        let normal = scene.patch(at).normal;
        let points: Vec<Vec3> = xs.iter().map(|x| x.as_vec3()).collect();
        let mut sums = vec![0.0; xs.len()];
        let (mut near, mut blocked) = (Vec::with_capacity(xs.len()), vec![0u64; xs.len()]);
        for (e, &emitter) in self.cells.patches.iter().enumerate() {
            let source = scene.patch(emitter);
            if emitter == at || facing_alike(normal, source.normal) {
                continue;
            }
            let whole = self.cells.whole(e);
            let skip = |p| p == emitter || p == at;
            near.clear();
            for (k, &xf) in points.iter().enumerate() {
                if source.normal.dot(xf - whole.center) <= 0.0 {
                    continue;
                }
                if self.cells.seen_from(e, xf).len() > 1 {
                    near.push(k);
                    continue;
                }
                let unoccluded = polygon_form_factor(xf, normal, whole.outline());
                if unoccluded > 0.0 && !bvh.occluded_leaving_any(whole.center, xf, skip) {
                    sums[k] += unoccluded * self.grey[e];
                }
            }
            let to: Vec<Vec3> = near.iter().map(|&k| points[k]).collect();
            self.fans.occluded_towards(&self.fans_from[e], &to, skip, &mut blocked[..to.len()]);
            for (&k, &blocked) in near.iter().zip(&blocked) {
                let xf = points[k];
                if blocked == 0 {
                    sums[k] += polygon_form_factor(xf, normal, whole.outline()).max(0.0) * self.grey[e];
                    continue;
                }
                let cells = self.cells.seen_from(e, xf).iter().enumerate();
                for (_, cell) in cells.filter(|&(i, _)| blocked & (1 << i) == 0) {
                    let unoccluded = polygon_form_factor(xf, normal, cell.outline());
                    if unoccluded > 0.0 {
                        sums[k] += unoccluded * self.grey[e];
                    }
                }
            }
        }
        sums
    }
}

/// How far a surface beside a piece may reach, in the piece's widths measured from its
/// centre, and still see its near end rather than its mean.
pub(super) const REACH: f64 = 3.0;

/// The scene's smooth surfaces (patches joined by shared vertices: a floor, one face of a box),
/// each with its vertices' positions.
pub(super) struct Surfaces {
    of_patch: Vec<u32>,
    vertices: Vec<Vec<DVec3>>,
}

impl Surfaces {
    pub(super) fn of(scene: &Scene) -> Surfaces {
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
    pub(super) fn clearance(&self, patch: PatchId, c: DVec3, n: DVec3) -> f64 {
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
pub(super) fn overlooked_from_beside(scene: &Scene, bvh: &SceneBvh, surfaces: &Surfaces, piece: &Piece) -> bool {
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
    // Only a hit nearer than the reach counts, so the ray stops there: the closest hit of the
    // shortened ray is the whole ray's wherever it lies within the reach (the bound is rounded
    // up, never cutting a hit the test below would take).
    let reach = (REACH * width) as f32;
    let reach = if f64::from(reach) < REACH * width { reach.next_up() } else { reach };
    let overlooks = |d: Vec3| {
        bvh.closest_hit_in(origin, d, 0.0, reach, |p| p == parent).is_some_and(|hit| {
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
pub(super) fn probe_points(piece: &Piece) -> Vec<DVec3> {
    let c = centroid(&piece.points);
    piece.points.iter().map(|&p| p.lerp(c, 1e-2)).chain(std::iter::once(c)).collect()
}

/// A piece cut in four (a quad through its edges' midpoints and centre, a triangle through its
/// edges' midpoints); a polygon of more corners, left by contact cuts, in triangles about its
/// centre.
pub(super) fn quarters(piece: &Piece) -> Vec<Piece> {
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

/// Splits pieces of `scene`'s patches where the direct light at their centre and the mean of
/// their corners disagree, or with `settings.spread` where it spreads (step 2), looking at
/// every child again; returns the pieces kept, how
/// many were split, and whether the patch cap stopped it. The pieces come back in their
/// parents' order.
pub(super) fn split_adaptively(
    scene: &Scene,
    bvh: &SceneBvh,
    live: Vec<Piece>,
    settings: &RefineSettings,
    progress: super::Progress,
) -> (Vec<Piece>, usize, bool) {
    let emitters = Emitters::of(scene, bvh);
    let surfaces = Surfaces::of(scene);
    // A piece at the depth limit is never split, so its light is never looked at: not
    // probing it halves the work (half of a refined mesh's pieces lie at the limit).
    let round = std::sync::atomic::AtomicUsize::new(0);
    let values = |pieces: &[Piece]| -> Vec<Vec<f64>> {
        let depth = round.fetch_add(1, Ordering::Relaxed);
        let stage = format!("splitting to the light: depth {depth} of {}, {} pieces", settings.max_depth, pieces.len());
        let looked = std::sync::atomic::AtomicUsize::new(0);
        pieces
            .par_iter()
            .map(|piece| {
                let k = looked.fetch_add(1, Ordering::Relaxed);
                if k.is_multiple_of(1024) {
                    progress(&stage, k as f64 / pieces.len() as f64);
                }
                let parent = PatchId(piece.parent);
                if piece.depth >= settings.max_depth {
                    return Vec::new();
                }
                emitters.irradiance(scene, bvh, parent, &probe_points(piece))
            })
            .collect()
    };
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let mut done: Vec<Piece> = Vec::new();
    let mut open = live;
    // Every piece there is, looked at or not: the cap holds for the mesh made. A mesh already
    // too big for one more split is not probed at all.
    let mut pieces = open.len();
    if pieces + 3 > settings.max_patches {
        open.sort_by_key(|p| p.parent);
        return (open, 0, true);
    }
    let mut open_values = values(&open);
    let scene_mean = {
        let area: f64 = scene.total_area();
        let weighted: f64 =
            open.iter().zip(&open_values).filter(|(_, v)| !v.is_empty()).map(|(p, v)| area3(&p.points) * mean(v)).sum();
        if area > 0.0 { weighted / area } else { 0.0 }
    };
    // Corners and centre are the trapezoid's and the midpoint's rule: where they agree the
    // field is near linear over the piece and its mean is well read (a ramp up from a wall's
    // edge, say); where they do not, a shadow edge, a peak or a gap lies inside it.
    let wants_split = |piece: &Piece, v: &Vec<f64>| {
        if piece.depth >= settings.max_depth {
            return false;
        }
        let (centre, corners) = v.split_last().expect("a piece has corners");
        let scale = mean(v).max(DARK * scene_mean);
        let (lo, hi) = v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
        let curved = (centre - mean(corners)).abs() > settings.tolerance * scale;
        let spread = |threshold: Option<f64>| threshold.is_some_and(|spread| hi - lo > spread * scale);
        // The fan of rays looking for a surface beside the piece only where it would decide.
        let ramp = || {
            spread(settings.spread)
                || (spread(settings.near_spread) && overlooked_from_beside(scene, bvh, &surfaces, piece))
        };
        curved || ramp()
    };
    let (mut split, mut capped) = (0usize, false);
    while !open.is_empty() {
        let wanted: Vec<bool> = open.par_iter().zip(&open_values).map(|(piece, v)| wants_split(piece, v)).collect();
        let mut next = Vec::new();
        for (piece, wanted) in open.into_iter().zip(wanted) {
            if wanted && !capped {
                let children = quarters(&piece);
                if pieces - 1 + children.len() <= settings.max_patches {
                    pieces += children.len() - 1;
                    split += 1;
                    next.extend(children);
                    continue;
                }
                capped = true;
            }
            done.push(piece);
        }
        // Once capped, nothing is split again: what is left needs no probes.
        if capped {
            done.append(&mut next);
        }
        open_values = values(&next);
        open = next;
    }
    done.sort_by_key(|p| p.parent);
    (done, split, capped)
}
