//! A CPU ray caster for pictures of a solution, with no GPU: each pixel's camera rays find a
//! patch through the BVH and interpolate its vertices' radiosity (Gouraud shading over the
//! patch's triangles), then an exposure maps radiosity to display values and sRGB encodes them.

use std::path::Path;

use glam::{DVec3, Vec3};
use rayon::prelude::*;

use crate::scene::{Camera, PatchId, Scene};
use crate::trace::SceneBvh;

/// A picture in linear radiosity units (W/m² per channel), row by row from the top.
#[derive(Clone, Debug)]
pub struct Picture {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<Vec3>,
}

/// Sub-pixel sample positions: a fixed 2 x 2 grid, so pictures are deterministic.
const SUBPIXELS: [(f32, f32); 4] = [(0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75)];

/// Renders `vertex_radiosity` (one value per scene vertex) seen from `camera`. Back faces and
/// the void are black.
pub fn render(
    scene: &Scene,
    bvh: &SceneBvh,
    vertex_radiosity: &[DVec3],
    camera: &Camera,
    width: u32,
    height: u32,
) -> Picture {
    let forward = (camera.target - camera.eye).normalize_or(Vec3::NEG_Z);
    let right = forward.cross(camera.up).normalize_or(Vec3::X);
    let up = right.cross(forward);
    let tan_half = (camera.fov_y_degrees.to_radians() * 0.5).tan();
    let aspect = width as f32 / height.max(1) as f32;
    let pixels = (0..height)
        .into_par_iter()
        .flat_map_iter(|y| {
            (0..width).map(move |x| {
                let mut sum = Vec3::ZERO;
                for (dx, dy) in SUBPIXELS {
                    let sx = (2.0 * (x as f32 + dx) / width as f32 - 1.0) * tan_half * aspect;
                    let sy = (1.0 - 2.0 * (y as f32 + dy) / height as f32) * tan_half;
                    let direction = (forward + right * sx + up * sy).normalize();
                    sum += shade(scene, bvh, vertex_radiosity, camera.eye, direction);
                }
                sum / SUBPIXELS.len() as f32
            })
        })
        .collect();
    Picture { width, height, pixels }
}

fn shade(scene: &Scene, bvh: &SceneBvh, vertex_radiosity: &[DVec3], eye: Vec3, direction: Vec3) -> Vec3 {
    let Some(hit) = bvh.closest_hit_in(eye, direction, 0.0, f32::INFINITY, |_| false) else {
        return Vec3::ZERO;
    };
    let patch = scene.patch(hit.patch);
    if patch.normal.dot(direction) >= 0.0 {
        return Vec3::ZERO;
    }
    interpolate(scene, hit.patch, eye + direction * hit.t, vertex_radiosity)
}

/// The vertex values of a patch interpolated at a point on it, over whichever of its
/// triangles holds the point.
pub fn interpolate(scene: &Scene, patch: PatchId, point: Vec3, vertex_values: &[DVec3]) -> Vec3 {
    let p = scene.patch(patch);
    let ids = p.vertices();
    let position = |i: usize| scene.vertex(ids[i]).position;
    let value = |i: usize| vertex_values[ids[i].index()].as_vec3();
    let triangles: &[[usize; 3]] = if p.is_quad() { &[[0, 1, 2], [0, 2, 3]] } else { &[[0, 1, 2]] };
    let mut best = (f32::NEG_INFINITY, Vec3::ZERO);
    for &[a, b, c] in triangles {
        let (pa, pb, pc) = (position(a), position(b), position(c));
        let n = (pb - pa).cross(pc - pa);
        let denom = n.length_squared();
        if denom == 0.0 {
            continue;
        }
        let wa = (pc - pb).cross(point - pb).dot(n) / denom;
        let wb = (pa - pc).cross(point - pc).dot(n) / denom;
        let wc = 1.0 - wa - wb;
        let inside = wa.min(wb).min(wc);
        if inside > best.0 {
            best = (inside, value(a) * wa + value(b) * wb + value(c) * wc);
        }
    }
    best.1.max(Vec3::ZERO)
}

impl Picture {
    /// The exposure that maps the 95th percentile of lit pixels' luminance to 0.9 of white:
    /// bright enough to read, with the light sources left to clip.
    pub fn auto_exposure(&self) -> f32 {
        let mut lum: Vec<f32> = self.pixels.iter().map(|p| luminance(*p)).filter(|&l| l > 0.0).collect();
        if lum.is_empty() {
            return 1.0;
        }
        let k = ((lum.len() - 1) as f64 * 0.95) as usize;
        let (_, &mut at, _) = lum.select_nth_unstable_by(k, f32::total_cmp);
        if at > 0.0 { 0.9 / at } else { 1.0 }
    }

    /// Display values in 8-bit sRGB, row-major RGB.
    pub fn to_srgb8(&self, exposure: f32) -> Vec<u8> {
        self.pixels
            .iter()
            .flat_map(|p| (*p * exposure).to_array())
            .map(|c| (linear_to_srgb(c) * 255.0 + 0.5) as u8)
            .collect()
    }

    /// Writes the picture as an 8-bit sRGB PNG.
    pub fn write_png(&self, path: &Path, exposure: f32) -> std::io::Result<()> {
        let mut file = crate::files::Partial::create(path)?;
        let mut encoder = png::Encoder::new(&mut file, self.width, self.height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().map_err(std::io::Error::other)?;
        writer.write_image_data(&self.to_srgb8(exposure)).map_err(std::io::Error::other)?;
        writer.finish().map_err(std::io::Error::other)?;
        file.commit()
    }
}

/// Rec. 709 luminance of a linear RGB value.
pub fn luminance(c: Vec3) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// The sRGB transfer function, clamped to [0, 1].
pub use crate::colour::linear_to_srgb;
