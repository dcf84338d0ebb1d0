//! PLY out: the solved mesh with a colour per vertex, as MeshLab and Blender read it.

use std::fmt::Write as _;
use std::path::Path;

use glam::Vec3;

use super::Scene;

/// Writes `scene` as ASCII PLY, vertex `v` coloured `colours[v]` (linear, in `[0, 1]`),
/// stored as 8-bit sRGB as PLY viewers expect; faces are the patches, quads kept.
pub fn write(scene: &Scene, colours: &[Vec3], path: &Path) -> std::io::Result<()> {
    let mut text = String::new();
    let _ = write!(
        text,
        "ply\nformat ascii 1.0\ncomment grouprad scene '{}'\nelement vertex {}\n\
         property float x\nproperty float y\nproperty float z\n\
         property uchar red\nproperty uchar green\nproperty uchar blue\n\
         element face {}\nproperty list uchar int vertex_indices\nend_header\n",
        scene.name,
        scene.vertices.len(),
        scene.patches.len()
    );
    for (vertex, colour) in scene.vertices.iter().zip(colours) {
        let p = vertex.position + scene.origin;
        let [r, g, b] = colour.to_array().map(crate::colour::srgb8);
        let _ = writeln!(text, "{} {} {} {r} {g} {b}", p.x, p.y, p.z);
    }
    for patch in &scene.patches {
        let _ = write!(text, "{}", patch.vertices().len());
        for v in patch.vertices() {
            let _ = write!(text, " {}", v.0);
        }
        text.push('\n');
    }
    crate::files::write_atomically(path, text.as_bytes())
}
