//! An orthographic depth raster of a group seen from far along a direction: which member is in
//! front at each pixel, and so each member's visible projected area.

use glam::{DVec3, Vec3};

use crate::sampling::tangent_frame;
use crate::scene::{PatchId, Scene};

/// Most pixels on a side of a visibility raster.
pub const RASTER_SIZE: usize = 128;

/// Pixels on a side of the raster of `members` patches: about 64 a member, from 32 to
/// [`RASTER_SIZE`]. A strong undirected shot cuts groups into parts of a few members each, and
/// a raster of 16 384 pixels for each would cost far more than its rays.
pub fn raster_size(members: usize) -> usize {
    ((64.0 * members as f64).sqrt().ceil() as usize).clamp(32, RASTER_SIZE)
}

/// An orthographic depth raster of some patches seen from far along `direction`: which patch
/// is in front at each pixel, and so each patch's visible projected area.
pub struct VisibilityRaster {
    /// Per patch (in the order given), its visible projected area.
    pub visible_area: Vec<f64>,
    pixel_area: f64,
    /// The area of a pixel of a [`RASTER_SIZE`] raster of the same extent.
    pub(super) full_pixel_area: f64,
    covered: usize,
}

impl VisibilityRaster {
    /// The `size x size` raster of `patches` seen from far off along `direction` (larger depth
    /// is nearer), hidden also by `occluders`, which are drawn but own no area. The raster spans
    /// the patches alone: occluders matter only where they cover them.
    pub fn new(
        scene: &Scene,
        patches: &[PatchId],
        occluders: &[PatchId],
        direction: Vec3,
        size: usize,
    ) -> VisibilityRaster {
        let (u_axis, v_axis) = tangent_frame(direction);
        let project = |p: Vec3| (p.dot(u_axis) as f64, p.dot(v_axis) as f64, p.dot(direction) as f64);
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for &p in patches {
            for c in scene.corner_positions(p) {
                let (u, v, _) = project(c);
                lo = [lo[0].min(u), lo[1].min(v)];
                hi = [hi[0].max(u), hi[1].max(v)];
            }
        }
        let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(f64::MIN_POSITIVE);
        let pixel = extent / size as f64;
        let mut depth = vec![f64::NEG_INFINITY; size * size];
        let mut owner = vec![u32::MAX; size * size];
        for (index, &p) in patches.iter().chain(occluders).enumerate() {
            let (triangles, n) = scene.patch_triangles(p);
            for t in &triangles[..n] {
                let q = t.map(|c| {
                    let (u, v, d) = project(c);
                    DVec3::new((u - lo[0]) / pixel, (v - lo[1]) / pixel, d)
                });
                rasterize(&q, size, |i, d| {
                    // Larger depth is nearer the source; ties to the earlier patch.
                    if d > depth[i] {
                        depth[i] = d;
                        owner[i] = index as u32;
                    }
                });
            }
        }
        let pixel_area = pixel * pixel;
        let mut visible_area = vec![0.0; patches.len()];
        let mut covered = 0;
        for &o in &owner {
            if (o as usize) < patches.len() {
                visible_area[o as usize] += pixel_area;
                covered += 1;
            }
        }
        let full_pixel_area = (extent / RASTER_SIZE as f64).powi(2);
        VisibilityRaster { visible_area, pixel_area, full_pixel_area, covered }
    }

    /// Area of the union of the patches' projections.
    pub fn silhouette_area(&self) -> f64 {
        self.covered as f64 * self.pixel_area
    }
}

/// Calls `plot(pixel index, depth)` for every pixel centre of a `size x size` grid inside the
/// triangle `q` (x, y in pixels, z the depth), by edge functions with a top-left fill rule so
/// that triangles sharing an edge never both take a pixel.
fn rasterize(q: &[DVec3; 3], size: usize, mut plot: impl FnMut(usize, f64)) {
    let area = (q[1].x - q[0].x) * (q[2].y - q[0].y) - (q[1].y - q[0].y) * (q[2].x - q[0].x);
    if area == 0.0 {
        return;
    }
    // Orient counter-clockwise so all edge functions are positive inside.
    let q = if area > 0.0 { *q } else { [q[0], q[2], q[1]] };
    let area = area.abs();
    let min_x = q.iter().map(|p| p.x).fold(f64::INFINITY, f64::min).floor().max(0.0) as usize;
    let max_x = (q.iter().map(|p| p.x).fold(f64::NEG_INFINITY, f64::max).ceil() as usize).min(size);
    let min_y = q.iter().map(|p| p.y).fold(f64::INFINITY, f64::min).floor().max(0.0) as usize;
    let max_y = (q.iter().map(|p| p.y).fold(f64::NEG_INFINITY, f64::max).ceil() as usize).min(size);
    let edge = |a: DVec3, b: DVec3, x: f64, y: f64| (b.x - a.x) * (y - a.y) - (b.y - a.y) * (x - a.x);
    // Top-left rule: an edge owns the pixels exactly on it if it is a left or top edge.
    let owns = |a: DVec3, b: DVec3| (b.y < a.y) || (b.y == a.y && b.x < a.x);
    for y in min_y..max_y {
        for x in min_x..max_x {
            let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
            let w0 = edge(q[1], q[2], px, py);
            let w1 = edge(q[2], q[0], px, py);
            let w2 = edge(q[0], q[1], px, py);
            let inside = |w: f64, a: DVec3, b: DVec3| w > 0.0 || (w == 0.0 && owns(a, b));
            if inside(w0, q[1], q[2]) && inside(w1, q[2], q[0]) && inside(w2, q[0], q[1]) {
                let depth = (w0 * q[0].z + w1 * q[1].z + w2 * q[2].z) / area;
                plot(y * size + x, depth);
            }
        }
    }
}
