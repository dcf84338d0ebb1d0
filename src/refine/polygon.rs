//! Convex planar polygons in a patch's plane: its 2D frame, areas, centres, and cuts by a line.

use glam::{DVec2, DVec3};

use crate::sampling::tangent_frame;
use crate::scene::{PatchId, Scene};

/// A patch's plane with an orthonormal frame, for working in its 2D coordinates.
pub(super) struct Frame {
    origin: DVec3,
    normal: DVec3,
    t: DVec3,
    s: DVec3,
}

impl Frame {
    pub(super) fn of(scene: &Scene, id: PatchId) -> Frame {
        let p = scene.patch(id);
        let (t, s) = tangent_frame(p.normal);
        let origin = scene.vertex(p.corners[0]).position.as_dvec3();
        Frame { origin, normal: p.normal.as_dvec3(), t: t.as_dvec3(), s: s.as_dvec3() }
    }
    pub(super) fn flat(&self, x: DVec3) -> DVec2 {
        let d = x - self.origin;
        DVec2::new(d.dot(self.t), d.dot(self.s))
    }
    pub(super) fn height(&self, x: DVec3) -> f64 {
        (x - self.origin).dot(self.normal)
    }
}

pub(super) fn area2(points: &[DVec2]) -> f64 {
    let mut sum = 0.0;
    for i in 0..points.len() {
        let (a, b) = (points[i], points[(i + 1) % points.len()]);
        sum += a.perp_dot(b);
    }
    sum * 0.5
}

/// Area of a planar polygon in 3D (Newell).
pub(super) fn area3(points: &[DVec3]) -> f64 {
    let mut sum = DVec3::ZERO;
    for i in 0..points.len() {
        sum += points[i].cross(points[(i + 1) % points.len()]);
    }
    sum.length() * 0.5
}

pub(super) fn centroid(points: &[DVec3]) -> DVec3 {
    points.iter().sum::<DVec3>() / points.len() as f64
}

/// Whether the segment `a..b` passes through the convex counter-clockwise polygon `poly`
/// (touching its outline counts: the cut that follows then makes a sliver and is refused).
pub(super) fn crosses(poly: &[DVec2], a: DVec2, b: DVec2) -> bool {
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
pub(super) fn split_by_line(
    points: &[DVec3],
    frame: &Frame,
    a: DVec2,
    b: DVec2,
    on_line: f64,
) -> [(Vec<DVec3>, f64); 2] {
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
