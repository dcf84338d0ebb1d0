//! Shadow fans: many shadow rays that end at one point (an emitter's cells seen from a point
//! being lit), traced together.
//!
//! One walk of a binary tree, culled by the planes of the pyramid that holds every ray, finds
//! the few triangles that may stand in any of them; only those are tested ray by ray, with the
//! same watertight test and the same segments as [`SceneBvh::occluded_leaving_any`], so every
//! answer is that query's, bit for bit. A fan that nothing stands in, most of them, costs one
//! walk instead of one traversal a ray.

use std::time::Duration;

use glam::{DVec3, Vec3, Vec3A};
use obvhs::aabb::Aabb;
use obvhs::bvh2::Bvh2;
use obvhs::bvh2::builder::build_bvh2;

use super::{SceneBvh, Shear, intersect_watertight};
use crate::scene::PatchId;

/// The most rays one fan holds (the bits of its answer).
pub const MAX_FAN: usize = 64;

/// A half-space `normal . x + d >= 0`, in tree coordinates.
#[derive(Clone, Copy)]
struct Plane {
    normal: Vec3A,
    d: f32,
}

impl Plane {
    /// Whether all of `b` lies outside by more than `margin`.
    #[inline]
    fn excludes(&self, b: &Aabb, margin: f32) -> bool {
        let far = Vec3A::select(self.normal.cmpgt(Vec3A::ZERO), b.max, b.min);
        self.normal.dot(far) + self.d < -margin
    }

    #[inline]
    fn excludes_points(&self, points: &[Vec3A; 3], margin: f32) -> bool {
        points.iter().all(|&p| self.normal.dot(p) + self.d < -margin)
    }
}

/// A scene's triangles in a binary tree, for shadow fans.
pub struct ShadowFans<'a> {
    bvh: &'a SceneBvh,
    tree: Bvh2,
}

impl SceneBvh {
    /// The tree for [`ShadowFans`] over this BVH's triangles (built in a few milliseconds for
    /// ten thousand).
    pub fn shadow_fans(&self) -> ShadowFans<'_> {
        let pad = self.offset * self.scale;
        let boxes: Vec<Aabb> = self.triangles.iter().map(|t| super::padded_box(&t.v, pad)).collect();
        let tree = if boxes.is_empty() {
            Bvh2::default()
        } else {
            build_bvh2(&boxes, SceneBvh::build_params(), &mut Duration::default())
        };
        ShadowFans { bvh: self, tree }
    }
}

/// The starts of a fan's rays, points on or near a plane (an emitter's cells' centres), with
/// their convex outline in that plane (the pyramid's sides stand on its edges) and their
/// coordinates in it (a triangle seen from the point lit covers a few of them).
#[derive(Clone, Debug)]
pub struct Fan {
    from: Vec<Vec3>,
    outline: Vec<Vec3>,
    /// The plane: a point on it and an orthonormal frame, its normal last.
    origin: Vec3,
    frame: [Vec3; 3],
    /// The starts in the plane's frame, and how far the farthest lies off it.
    flat: Vec<[f32; 2]>,
    lift: f32,
    /// The box of the starts, and the farthest a start lies from `origin`.
    bounds: Aabb,
    reach: f32,
    /// The starts binned on a grid over their box in the plane, for finding those under a
    /// triangle's shadow without looking at all of them.
    bins: Bins,
}

/// Points of a plane binned on a `BINS x BINS` grid over their box: per row and per column
/// of bins, the points up to it.
#[derive(Clone, Debug)]
struct Bins {
    origin: [f32; 2],
    /// Bins per unit, along each axis.
    density: [f32; 2],
    /// Along each axis, bit `i` of entry `k` set where point `i` lies in bin `k` or before.
    upto: [[u64; BINS]; 2],
}

const BINS: usize = 8;

impl Bins {
    fn of(flat: &[[f32; 2]]) -> Bins {
        let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
        for p in flat {
            for d in 0..2 {
                (lo[d], hi[d]) = (lo[d].min(p[d]), hi[d].max(p[d]));
            }
        }
        let density = [0, 1].map(|d| if hi[d] > lo[d] { BINS as f32 / (hi[d] - lo[d]) } else { 0.0 });
        let mut bins = Bins { origin: lo, density, upto: [[0; BINS]; 2] };
        for (i, p) in flat.iter().enumerate() {
            let at = bins.bin(*p);
            for (upto, from) in bins.upto.iter_mut().zip(at) {
                for mask in &mut upto[from..] {
                    *mask |= 1 << i;
                }
            }
        }
        bins
    }

    /// The bin of a point, clamped to the grid.
    #[inline]
    fn bin(&self, p: [f32; 2]) -> [usize; 2] {
        [0, 1].map(|d| (((p[d] - self.origin[d]) * self.density[d]).max(0.0) as usize).min(BINS - 1))
    }

    /// Whether the box `lo..hi` misses the grid.
    #[inline]
    fn outside(&self, lo: [f32; 2], hi: [f32; 2]) -> bool {
        (0..2).any(|d| {
            (hi[d] - self.origin[d]) * self.density[d] < 0.0 || (lo[d] - self.origin[d]) * self.density[d] > BINS as f32
        })
    }

    /// The points in bins that the box `lo..hi` touches (every point inside it among them):
    /// those whose column and row both fall in the box's.
    #[inline]
    fn within(&self, lo: [f32; 2], hi: [f32; 2]) -> u64 {
        let (from, to) = (self.bin(lo), self.bin(hi));
        let span = |d: usize| self.upto[d][to[d]] & !from[d].checked_sub(1).map_or(0, |k| self.upto[d][k]);
        span(0) & span(1)
    }
}

impl Fan {
    /// The fan from `from` (one to [`MAX_FAN`] points), which lie on or near the plane of
    /// unit normal `normal`.
    pub fn new(from: Vec<Vec3>, normal: Vec3) -> Fan {
        assert!(from.len() <= MAX_FAN, "a fan holds at most {MAX_FAN} rays");
        assert!(!from.is_empty(), "a fan has a ray");
        let outline = convex_outline(&from, normal);
        let origin = from.iter().copied().sum::<Vec3>() / from.len().max(1) as f32;
        let (t, s) = crate::sampling::tangent_frame(normal);
        let flat: Vec<[f32; 2]> = from.iter().map(|&x| [t.dot(x - origin), s.dot(x - origin)]).collect();
        let lift = from.iter().map(|&x| normal.dot(x - origin).abs()).fold(0.0, f32::max);
        let bounds = Aabb::from_points(&from.iter().map(|&x| Vec3A::from(x)).collect::<Vec<_>>());
        let bins = Bins::of(&flat);
        let reach = flat.iter().map(|&[a, b]| (a * a + b * b).sqrt()).fold(0.0, f32::max);
        Fan { from, outline, origin, frame: [t, s, normal], flat, lift, bounds, reach, bins }
    }

    pub fn starts(&self) -> &[Vec3] {
        &self.from
    }
}

/// Where a triangle seen from a fan's apex falls among its starts: a box in the fan's plane
/// that holds every start whose ray may meet it, or `None` where it reaches behind the apex
/// (there every ray may).
struct Shadows {
    /// The apex in the plane's frame, and its height over the plane.
    across: [f32; 2],
    height: f32,
    /// How far a start may lie outside the box of the triangle's corners cast on the plane
    /// and its ray still meet it: rounding, and starts off the plane.
    slack: f32,
}

impl Shadows {
    fn of(fan: &Fan, apex: Vec3A, scale: f32, margin: f32) -> Option<Shadows> {
        let origin = Vec3A::from(fan.origin) * scale;
        let frame = fan.frame.map(Vec3A::from);
        let height = frame[2].dot(apex - origin);
        let lift = fan.lift * scale;
        if height.is_nan() || height <= 4.0 * lift + margin {
            return None;
        }
        // A start `lift` off the plane meets it up to `lift` times its ray's slope away.
        let reach = fan.reach * scale;
        let across = frame[0].dot(apex - origin).hypot(frame[1].dot(apex - origin)) + reach;
        // Rounding and the starts' lift, both off the plane, land in it stretched by the slope.
        let slack = (4.0 * margin + lift) * (1.0 + across / (height - lift));
        let across = [frame[0].dot(apex - origin), frame[1].dot(apex - origin)];
        Some(Shadows { across, height, slack })
    }

    /// The triangle whose corners are `v` in the plane's frame ([`in_frame`]): its shadow on
    /// the plane, in that frame (in tree units).
    #[inline]
    fn cast(&self, v: &[[f32; 3]; 3]) -> Option<Shadow> {
        let mut q = [[0f32; 2]; 3];
        let mut stretch = 1f32;
        for (k, p) in v.iter().enumerate() {
            let below = self.height - p[2];
            if below.is_nan() || below <= 1e-3 * self.height {
                return None;
            }
            let f = self.height / below;
            stretch = stretch.max(f);
            // The apex plus `f` times the way from it to the corner, in the plane's frame.
            q[k] = [0, 1].map(|d| self.across[d] + (p[d] - self.across[d]) * f);
        }
        let slack = self.slack * stretch;
        let lo = [0, 1].map(|d| q[0][d].min(q[1][d]).min(q[2][d]) - slack);
        let hi = [0, 1].map(|d| q[0][d].max(q[1][d]).max(q[2][d]) + slack);
        Some(Shadow { lo, hi, corners: q, slack })
    }
}

/// The corners `v` (tree units) in the frame of `fan`'s plane, from its origin: computed once
/// a walk for the points it serves, not once a point.
fn in_frame(fan: &Fan, scale: f32, v: &[Vec3A; 3]) -> [[f32; 3]; 3] {
    let origin = Vec3A::from(fan.origin) * scale;
    let frame = fan.frame.map(Vec3A::from);
    v.map(|p| frame.map(|axis| axis.dot(p - origin)))
}

/// A triangle's shadow on a fan's plane, cast from the point lit: its corners in the plane's
/// frame, their box grown by the slack.
#[derive(Clone, Copy)]
struct Shadow {
    lo: [f32; 2],
    hi: [f32; 2],
    corners: [[f32; 2]; 3],
    slack: f32,
}

/// A shadow's edges grown by its slack, each as a unit normal facing in and an offset
/// (`n . q + c >= 0` inside); where the triangle is seen edge on, none (as `0 . q + 1`), and
/// the shadow is a sliver that its box holds well enough. Every start whose ray meets the
/// triangle lies inside the box and the edges.
struct Edges([[f32; 3]; 3]);

impl Shadow {
    /// Its edges, made only for a shadow that falls on some start's bin.
    #[inline]
    fn edges(&self) -> Edges {
        let q = &self.corners;
        let side = |a: [f32; 2], b: [f32; 2]| [b[0] - a[0], b[1] - a[1]];
        let (u, w) = (side(q[0], q[1]), side(q[0], q[2]));
        let turn = u[0] * w[1] - u[1] * w[0];
        let longest2 = [u, w, side(q[1], q[2])].iter().map(|d| d[0] * d[0] + d[1] * d[1]).fold(0.0, f32::max);
        let mut edges = [[0f32, 0.0, 1.0]; 3];
        if turn.abs() > 1e-4 * longest2 {
            let sign = turn.signum();
            for k in 0..3 {
                let (a, b) = (q[k], q[(k + 1) % 3]);
                let d = side(a, b);
                let unit = sign / (d[0] * d[0] + d[1] * d[1]).sqrt();
                let n = [-d[1] * unit, d[0] * unit];
                edges[k] = [n[0], n[1], -(n[0] * a[0] + n[1] * a[1]) + self.slack];
            }
        }
        Edges(edges)
    }

    #[inline]
    fn holds(&self, edges: &Edges, q: [f32; 2]) -> bool {
        let boxed = q[0] >= self.lo[0] && q[0] <= self.hi[0] && q[1] >= self.lo[1] && q[1] <= self.hi[1];
        boxed && edges.0.iter().all(|e| e[0] * q[0] + e[1] * q[1] + e[2] >= 0.0)
    }
}

/// The fan's rays seen from the point lit, in double precision: from it to each start.
struct Away {
    towards: [DVec3; MAX_FAN],
    length: [f64; MAX_FAN],
}

impl Away {
    fn of(from: &[Vec3], scale: f32, open: u64, apex: Vec3A) -> Away {
        let mut away = Away { towards: [DVec3::ZERO; MAX_FAN], length: [0.0; MAX_FAN] };
        let mut bits = open;
        while bits != 0 {
            let i = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            // Exact: both are single-precision values (the scale is a power of two).
            let d = (from[i] * scale).as_dvec3() - apex.as_dvec3();
            (away.towards[i], away.length[i]) = (d, d.length());
        }
        away
    }
}

/// A triangle seen from the point lit, for telling which rays cannot come near it.
///
/// A ray that [`intersect_watertight`] says meets the triangle passes, exactly, within
/// `slack` of it (rounding in tree units is far below the offset), and ends one offset short
/// of the point: so where it passes, it is at least `nearest - slack` from the point. There it
/// must lie within `slack` of the triangle's plane, and its direction within the angle
/// `asin(slack / nearest)` of the cone from the point over the triangle (taken as
/// `2 slack / nearest`, which is larger for `nearest > 2 slack`).
struct Beside {
    /// The triangle's plane: unit normal, and the point's signed distance from it.
    normal: DVec3,
    height: f64,
    /// The cone's sides as unit normals facing in; none where the point lies too near the
    /// triangle's plane for the cone's sense to be sure.
    sides: [DVec3; 3],
    sided: bool,
    /// The least distance from the point to the triangle, less the slack.
    from: f64,
    /// The angle, as the most a unit direction's dot with a side may fall below zero.
    spread: f64,
    slack: f64,
}

impl Beside {
    /// `None` where the triangle passes within two slacks of the point, or is degenerate:
    /// every ray is then tested.
    fn of(v: &[Vec3A; 3], apex: Vec3A, margin: f32) -> Option<Beside> {
        let [a, b, c] = v.map(|p| p.as_dvec3() - apex.as_dvec3());
        let slack = 1.25 * margin as f64;
        let nearest = nearest_on_triangle(a, b, c).length();
        let normal = (b - a).cross(c - a).try_normalize()?;
        if nearest.is_nan() || nearest <= 2.0 * slack {
            return None;
        }
        let height = -normal.dot(a);
        let turn = a.dot(b.cross(c));
        let sided = turn.abs() > 1e-6 * a.length() * b.length() * c.length();
        let sides =
            [a.cross(b), b.cross(c), c.cross(a)].map(|m| m.try_normalize().map_or(DVec3::ZERO, |m| m * turn.signum()));
        Some(Beside { normal, height, sides, sided, from: nearest - slack, spread: 2.0 * slack / nearest, slack })
    }

    /// Whether the ray from the point along `towards` (its start `length` away) may meet the
    /// triangle.
    #[inline]
    fn may_meet(&self, towards: DVec3, length: f64) -> bool {
        if length <= self.from {
            return false;
        }
        let rise = self.normal.dot(towards);
        let (near, far) = (self.height + rise * (self.from / length), self.height + rise);
        if near.min(far) > self.slack || near.max(far) < -self.slack {
            return false;
        }
        !self.sided || self.sides.iter().all(|m| m.dot(towards) >= -self.spread * length)
    }
}

/// The point of the triangle `abc` nearest the origin.
fn nearest_on_triangle(a: DVec3, b: DVec3, c: DVec3) -> DVec3 {
    // By the origin's Voronoi region of the triangle's corners, edges and face.
    let (ab, ac) = (b - a, c - a);
    let (d1, d2) = (ab.dot(-a), ac.dot(-a));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let (d3, d4) = (ab.dot(-b), ac.dot(-b));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let (d5, d6) = (ab.dot(-c), ac.dot(-c));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

/// The convex hull of `points` projected on the plane of normal `n` (Andrew's monotone chain),
/// as the points themselves, collinear ones left out.
fn convex_outline(points: &[Vec3], n: Vec3) -> Vec<Vec3> {
    let (t, s) = crate::sampling::tangent_frame(n);
    let flat = |p: Vec3| (p.as_dvec3().dot(t.as_dvec3()), p.as_dvec3().dot(s.as_dvec3()));
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.sort_by(|&a, &b| flat(points[a]).partial_cmp(&flat(points[b])).unwrap_or(std::cmp::Ordering::Equal));
    order.dedup_by(|a, b| flat(points[*a]) == flat(points[*b]));
    if order.len() < 3 {
        return order.into_iter().map(|i| points[i]).collect();
    }
    let turn = |o: usize, a: usize, b: usize| {
        let ((ox, oy), (ax, ay), (bx, by)) = (flat(points[o]), flat(points[a]), flat(points[b]));
        (ax - ox) * (by - oy) - (ay - oy) * (bx - ox)
    };
    let mut hull: Vec<usize> = Vec::with_capacity(2 * order.len());
    for pass in [order.clone(), order.iter().rev().copied().collect()] {
        let floor = hull.len();
        for &i in &pass {
            while hull.len() >= floor + 2 && turn(hull[hull.len() - 2], hull[hull.len() - 1], i) <= 0.0 {
                hull.pop();
            }
            hull.push(i);
        }
        hull.pop();
    }
    hull.into_iter().map(|i| points[i]).collect()
}

impl ShadowFans<'_> {
    /// Bit `i` set where [`SceneBvh::occluded_leaving_any`]`(fan.starts()[i], to, skip)` is
    /// true.
    pub fn occluded_leaving_any(&self, fan: &Fan, to: Vec3, skip: impl Fn(PatchId) -> bool) -> u64 {
        let mut blocked = [0];
        self.occluded_towards(fan, &[to], skip, &mut blocked);
        blocked[0]
    }

    /// As [`ShadowFans::occluded_leaving_any`] for each of `to` into `blocked`. The points
    /// should lie close together (the probes of one piece of a mesh): one walk of the tree, in
    /// planes that hold all their pyramids, finds the triangles for them all.
    pub fn occluded_towards(&self, fan: &Fan, to: &[Vec3], skip: impl Fn(PatchId) -> bool, blocked: &mut [u64]) {
        assert_eq!(to.len(), blocked.len(), "one answer a point");
        blocked.fill(0);
        if to.is_empty() || self.tree.nodes.is_empty() {
            return;
        }
        let (scale, offset) = (self.bvh.scale, self.bvh.offset);
        let apexes: Vec<Vec3A> = to.iter().map(|&p| Vec3A::from(p) * scale).collect();
        let (planes, count) = fan_planes(&fan.outline, to, scale, 2.0 * fan.lift * scale);
        let planes = &planes[..count];
        // Rounding in the planes, in f32 at a million units, is far below the boxes' padding.
        let margin = offset * scale;
        let (mut lo, mut hi) = (fan.bounds.min * scale, fan.bounds.max * scale);
        for &apex in &apexes {
            (lo, hi) = (lo.min(apex), hi.max(apex));
        }
        let grown = Aabb::new(lo - margin, hi + margin);
        let centre = apexes.iter().copied().sum::<Vec3A>() / apexes.len() as f32;
        // Walk the tree nearest first from the points lit, where what blocks a fan stands (the
        // desk over a floor), for the triangles inside the pyramids.
        let mut found: Vec<u32> = Vec::with_capacity(64);
        let mut cut_short = false;
        let mut stack: Vec<u32> = Vec::with_capacity(64);
        stack.push(0);
        'walk: while let Some(index) = stack.pop() {
            let node = &self.tree.nodes[index as usize];
            let b = node.aabb();
            if !b.intersect_aabb(&grown) || planes.iter().any(|p| p.excludes(b, margin)) {
                continue;
            }
            if !node.is_leaf() {
                let (a, c) = (node.first_index, node.first_index + 1);
                let near = |i: u32| self.tree.nodes[i as usize].aabb().center().distance_squared(centre);
                let (first, second) = if near(a) <= near(c) { (a, c) } else { (c, a) };
                stack.push(second);
                stack.push(first);
                continue;
            }
            for slot in node.first_index..node.first_index + node.prim_count {
                let index = self.tree.primitive_indices[slot as usize];
                let tri = &self.bvh.triangles[index as usize];
                if skip(tri.patch) || planes.iter().any(|p| p.excludes_points(&tri.v, margin)) {
                    continue;
                }
                if found.len() == FOUND {
                    cut_short = true;
                    break 'walk;
                }
                found.push(index);
            }
        }
        let framed: Vec<[[f32; 3]; 3]> =
            found.iter().map(|&i| in_frame(fan, scale, &self.bvh.triangles[i as usize].v)).collect();
        for (k, &point) in to.iter().enumerate() {
            blocked[k] = self.blocked_at(fan, point, (&found, &framed), cut_short, &skip);
        }
    }

    /// The fan's rays to `to` that the triangles `found` (all there are in the pyramids of the
    /// points walked for, unless `cut_short`; with their corners `framed` in the fan's plane's
    /// frame) block. Past a few triangles that fall on some
    /// start's bin or cannot be cast, the rays pass through clutter (a plant's leaves), where
    /// each ray left open is cheaper traced on its own.
    fn blocked_at(
        &self,
        fan: &Fan,
        to: Vec3,
        (found, framed): (&[u32], &[[[f32; 3]; 3]]),
        cut_short: bool,
        skip: impl Fn(PatchId) -> bool,
    ) -> u64 {
        let (scale, offset) = (self.bvh.scale, self.bvh.offset);
        let mut rays = [(Vec3A::ZERO, Shear { k: [0, 1, 2], s: [0.0; 3] }, 0f32); MAX_FAN];
        let mut open = 0u64;
        let mut distances = [0f32; MAX_FAN];
        for (i, &x) in fan.from.iter().enumerate() {
            // As `occluded_between` with a start of zero, step for step.
            let distance = (to - x).length();
            if distance.is_nan() || distance <= offset {
                continue;
            }
            distances[i] = distance;
            open |= 1 << i;
        }
        // Each ray is made ready for the watertight test when a triangle first needs it.
        let mut ready = 0u64;
        let mut ray = |i: usize| {
            if ready & (1 << i) == 0 {
                let (x, distance) = (fan.from[i], distances[i]);
                let direction = Vec3A::from((to - x) / distance);
                rays[i] = (Vec3A::from(x) * scale, Shear::new(direction), (distance - offset) * scale);
                ready |= 1 << i;
            }
            rays[i]
        };
        if open == 0 {
            return 0;
        }
        let apex = Vec3A::from(to) * scale;
        let margin = offset * scale;
        // Exact, as dividing is: the scale is a power of two.
        let unscale = 1.0 / scale;
        let shadows = Shadows::of(fan, apex, scale, margin);
        let mut remaining = open;
        let one_by_one = |mut remaining: u64| {
            let mut bits = remaining;
            while bits != 0 {
                let i = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                if self.bvh.occluded_leaving_any(fan.from[i], to, &skip) {
                    remaining &= !(1 << i);
                }
            }
            open & !remaining
        };
        let mut tested = 0;
        let mut away: Option<Away> = None;
        for (&index, corners) in found.iter().zip(framed) {
            let tri = &self.bvh.triangles[index as usize];
            let shadow = shadows.as_ref().and_then(|s| s.cast(corners));
            let (mut bits, edges) = match &shadow {
                Some(s) => {
                    let (lo, hi) = (s.lo.map(|c| c * unscale), s.hi.map(|c| c * unscale));
                    let bits = if fan.bins.outside(lo, hi) { 0 } else { remaining & fan.bins.within(lo, hi) };
                    if bits == 0 {
                        continue;
                    }
                    (bits, Some(s.edges()))
                }
                None => (remaining, None),
            };
            if tested == CROWDED {
                return one_by_one(remaining);
            }
            tested += 1;
            // A triangle that cannot be cast (one reaching beside or behind the point lit: a
            // leaf's neighbour) is looked at from the point instead.
            let beside = if shadow.is_none() { Beside::of(&tri.v, apex, margin) } else { None };
            if beside.is_some() && away.is_none() {
                away = Some(Away::of(&fan.from, scale, open, apex));
            }
            while bits != 0 {
                let i = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                if let (Some(s), Some(edges)) = (&shadow, &edges)
                    && !s.holds(edges, fan.flat[i].map(|c| c * scale))
                {
                    continue;
                }
                if let (Some(b), Some(away)) = (&beside, &away)
                    && !b.may_meet(away.towards[i], away.length[i])
                {
                    continue;
                }
                let (origin, shear, tmax) = ray(i);
                if intersect_watertight(&tri.v, origin, &shear, 0.0, tmax) < tmax {
                    remaining &= !(1 << i);
                }
            }
            if remaining == 0 {
                return open;
            }
        }
        if cut_short { one_by_one(remaining) } else { open & !remaining }
    }
}

/// The most triangles one walk gathers for the points it serves.
const FOUND: usize = 512;

/// Past this many triangles inside a fan's pyramid, its rays are traced one by one. On the
/// plant, 256 prepared in 2.92 s against 128's 2.99 s (ten runs each, in turn, 2026-12-21;
/// the office alike): most of a crowded point's rays are blocked by then, and the few left are
/// cheaper tested against the triangles found than traced through the tree.
const CROWDED: usize = 256;

/// At most this many planes bound a fan: its base and sides on the first edges of its outline
/// (an emitter's grid has four); leaving sides out culls less, never wrongly.
const PLANES: usize = 9;

/// The pyramid from the points `to` (their mean) over `outline`, as planes that every start
/// of the fan (within `lift` of the outline's plane, in tree units) and every point of `to`
/// lie inside: each side through the mean and an edge of the outline, and the outline's own
/// plane, each moved out as far as the outline's corners and the points need. A side that
/// rounding leaves without a direction is left out.
fn fan_planes(outline: &[Vec3], to: &[Vec3], scale: f32, lift: f32) -> ([Plane; PLANES], usize) {
    let apexes = || to.iter().map(|p| p.as_dvec3() * scale as f64);
    let apex = apexes().sum::<DVec3>() / to.len().max(1) as f64;
    let corners = || outline.iter().map(|p| p.as_dvec3() * scale as f64);
    let n = outline.len();
    let inside = corners().sum::<DVec3>() / n.max(1) as f64;
    let corner = |i: usize| outline[i % n].as_dvec3() * scale as f64;
    let base =
        (1..n.saturating_sub(1)).map(|i| (corner(i) - corner(0)).cross(corner(i + 1) - corner(0))).sum::<DVec3>();
    let mut planes = [Plane { normal: Vec3A::ZERO, d: 0.0 }; PLANES];
    let mut count = 0;
    // Each facing in: the base towards the apex, a side towards the outline's centre.
    let sides = (0..n.min(PLANES - 1)).map(|i| ((corner(i) - apex).cross(corner(i + 1) - apex), inside - apex));
    for (normal, towards) in std::iter::once((base, apex - inside)).chain(sides) {
        let Some(mut unit) = normal.try_normalize() else { continue };
        if unit.dot(towards) < 0.0 {
            unit = -unit;
        }
        let lowest = corners().chain(apexes()).map(|p| unit.dot(p)).fold(f64::INFINITY, f64::min);
        let d = -(lowest as f32) + lift;
        if d.is_finite() {
            planes[count] = Plane { normal: Vec3A::from(unit.as_vec3()), d };
            count += 1;
        }
    }
    (planes, count)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use crate::sampling::delta_areas;
    use crate::scene::{MeshSettings, builtin};

    /// The nearest point of a triangle, against the nearest of a fine grid of its points.
    #[test]
    fn the_nearest_point_of_a_triangle_is_nearest() {
        let mut rng = Rng::new(3);
        let mut point = || DVec3::new(rng.next_f64(), rng.next_f64(), rng.next_f64()) * 2.0 - 1.0;
        for _ in 0..200 {
            let [a, b, c] = [point(), point(), point()];
            let nearest = nearest_on_triangle(a, b, c).length();
            let n = 60;
            let mut grid = f64::INFINITY;
            for i in 0..=n {
                for j in 0..=n - i {
                    let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
                    grid = grid.min((a + (b - a) * u + (c - a) * v).length());
                }
            }
            assert!(nearest <= grid + 1e-12, "{nearest} past the grid's {grid}");
            assert!(grid - nearest < 0.05, "{nearest} far below the grid's {grid}");
        }
    }

    /// Triangles about a point lit (in its plane, straddling it, behind it) and rays from it to
    /// starts all around: no ray that the watertight test says meets a triangle is one that
    /// [`Beside`] rules out, and it rules out most of those that miss.
    #[test]
    fn a_triangle_beside_the_point_lit_rules_out_only_rays_that_miss_it() {
        let mut rng = Rng::new(11);
        let margin = 10.0;
        let (mut met, mut ruled_out, mut missed) = (0, 0, 0);
        for round in 0..4000 {
            let apex = Vec3A::new(rng.range_f32(-5e5, 5e5), rng.range_f32(-5e5, 5e5), rng.range_f32(-5e5, 5e5));
            let near = |rng: &mut Rng, r: f32| {
                apex + Vec3A::new(rng.range_f32(-r, r), rng.range_f32(-r, r), rng.range_f32(-r, r))
            };
            let size = [100.0, 1e3, 1e4][round % 3];
            let mut v = [near(&mut rng, size), near(&mut rng, size), near(&mut rng, size)];
            if round % 2 == 0 {
                // Flattened into a plane through the point, as a leaf's neighbours lie.
                let n = (v[1] - v[0]).cross(v[2] - v[0]).normalize();
                v = v.map(|p| p - n * n.dot(p - apex));
            }
            let Some(beside) = Beside::of(&v, apex, margin) else { continue };
            for k in 0..64 {
                // Half aimed through a point by an edge of the triangle, where rounding decides.
                let start = if k % 2 == 0 {
                    near(&mut rng, 4e5)
                } else {
                    let (u, w) = (rng.next_f32(), rng.range_f32(-1e-3, 1e-3));
                    let (a, b) = (v[k % 3], v[(k + 1) % 3]);
                    let by = a.lerp(b, u).lerp(v[(k + 2) % 3], w.max(0.0))
                        + (a - b).cross(b - v[(k + 2) % 3]).normalize_or_zero() * w * size;
                    apex + (by - apex) * rng.range_f32(1.5, 50.0)
                };
                let delta = apex - start;
                let distance = delta.length();
                let shear = Shear::new(delta / distance);
                let hit = intersect_watertight(&v, start, &shear, 0.0, distance - margin) < distance - margin;
                let d = start.as_dvec3() - apex.as_dvec3();
                let kept = beside.may_meet(d, d.length());
                assert!(kept || !hit, "round {round}: a ray that meets {v:?} from {start} ruled out");
                met += usize::from(hit);
                missed += usize::from(!hit);
                ruled_out += usize::from(!kept);
            }
        }
        assert!(met > 1000, "{met} rays met a triangle");
        assert!(ruled_out > missed / 2, "{ruled_out} of {missed} rays that miss ruled out");
    }

    /// On the desk (a keyboard's keys, a casing, a desk's edge between the lamp and much of the
    /// room) and the plant (leaves between most points and the window), every fan from an
    /// emitter's 8 x 8 cells to a patch's centre and points near its corners, traced together,
    /// answers what tracing each ray alone answers; many fans are blocked in part.
    #[test]
    fn a_fan_answers_what_its_rays_answer_one_by_one() {
        for (scene, every) in [
            (builtin::desk(&MeshSettings::default()).unwrap(), 1),
            (builtin::build("plant", &MeshSettings::default()).unwrap().unwrap(), 5),
        ] {
            let bvh = SceneBvh::build(&scene);
            let fans = bvh.shadow_fans();
            let (mut partly, mut checked) = (0, 0);
            for emitter in scene.emitters() {
                let starts: Vec<Vec3> = delta_areas(&scene, emitter, 8).iter().map(|c| c.center).collect();
                let fan = Fan::new(starts.clone(), scene.patch(emitter).normal);
                for at in scene.patch_ids().filter(|&p| p != emitter).step_by(every) {
                    let corners: Vec<Vec3> = scene.corner_positions(at).collect();
                    let centre = corners.iter().copied().sum::<Vec3>() / corners.len() as f32;
                    let to: Vec<Vec3> =
                        std::iter::once(centre).chain(corners.iter().map(|&c| c.lerp(centre, 0.01))).collect();
                    let skip = |p| p == emitter || p == at;
                    let mut together = vec![0; to.len()];
                    fans.occluded_towards(&fan, &to, skip, &mut together);
                    for (&to, &together) in to.iter().zip(&together) {
                        let alone = starts
                            .iter()
                            .enumerate()
                            .filter(|&(_, &from)| bvh.occluded_leaving_any(from, to, skip))
                            .fold(0u64, |bits, (i, _)| bits | 1 << i);
                        assert_eq!(together, alone, "{}: patch {at:?} at {to}", scene.name);
                        assert_eq!(
                            fans.occluded_leaving_any(&fan, to, skip),
                            alone,
                            "{}: patch {at:?} at {to}",
                            scene.name
                        );
                        partly += usize::from(alone != 0 && alone.count_ones() < starts.len() as u32);
                        checked += 1;
                    }
                }
            }
            assert!(partly > checked / 20, "{}: {partly} of {checked} fans blocked in part", scene.name);
        }
    }
}
