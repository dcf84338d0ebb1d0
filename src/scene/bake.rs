//! The light of a solution baked into a mesh's vertex colours: each vertex's radiosity times an
//! exposure, clamped to white, written as binary glTF (linear `COLOR_0`, unlit materials) or
//! PLY (8-bit sRGB), by the file's extension. The command line's `--export` and the viewer's
//! bake both write through here.

use std::path::Path;

use glam::Vec3;

use super::{Scene, gltf, ply};

/// The kinds of file light is baked into.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BakeFormat {
    Glb,
    Ply,
}

impl BakeFormat {
    /// The kind `path` names by its extension, any case; `None` for any other.
    pub fn of(path: &Path) -> Option<BakeFormat> {
        match path.extension()?.to_string_lossy().to_ascii_lowercase().as_str() {
            "glb" => Some(BakeFormat::Glb),
            "ply" => Some(BakeFormat::Ply),
            _ => None,
        }
    }
}

/// Why light could not be baked into a file.
#[derive(Debug, thiserror::Error)]
pub enum BakeError {
    #[error("{0}: the file must end in .glb or .ply")]
    Format(std::path::PathBuf),
    #[error("{path}: cannot write: {why}")]
    Write { path: std::path::PathBuf, why: std::io::Error },
}

/// Each vertex's colour: its radiosity times `exposure`, clamped to `[0, 1]`.
pub fn colours(vertex_radiosity: impl IntoIterator<Item = Vec3>, exposure: f32) -> Vec<Vec3> {
    vertex_radiosity.into_iter().map(|b| (b * exposure).clamp(Vec3::ZERO, Vec3::ONE)).collect()
}

/// Writes `scene` with `vertex_radiosity` at `exposure` baked into its vertex colours, as the
/// kind of file `path` names.
pub fn bake(
    scene: &Scene,
    vertex_radiosity: impl IntoIterator<Item = Vec3>,
    exposure: f32,
    path: &Path,
) -> Result<(), BakeError> {
    let format = BakeFormat::of(path).ok_or_else(|| BakeError::Format(path.to_path_buf()))?;
    let colours = colours(vertex_radiosity, exposure);
    let written = match format {
        BakeFormat::Glb => gltf::write_glb(scene, Some(&colours), path),
        BakeFormat::Ply => ply::write(scene, &colours, path),
    };
    written.map_err(|why| BakeError::Write { path: path.to_path_buf(), why })
}
