//! Refined meshes kept on disk, beside the kept references, so that a scene opened again costs
//! what reading its pieces costs instead of refining it again.
//!
//! A kept mesh is named by a hash of everything its refinement depends on: the coarse mesh
//! ([`Scene::mesh_hash`]), the refinement and mesh settings, this format, this build's version
//! and the source of the code that refines. Inside, it holds its key again, the coarse mesh's hash, the pieces (each a coarse
//! patch's id, its depth and its corners) and what refining did, the hash of the refined mesh
//! they weld into, and a checksum of all of it. A file that fails any of these (cut short,
//! changed, made for another mesh, welding into another mesh) is never used: the mesh is
//! refined again and the file replaced. Files are written whole or not at all (a temporary
//! file renamed into place).

use std::path::{Path, PathBuf};

use glam::DVec3;

use super::{Piece, Progress, RefineReport, RefineSettings, assemble, pieces};
use crate::scene::hash::Fnv;
use crate::scene::{MeshSettings, Scene, SceneError};
use crate::trace::SceneBvh;

/// The first bytes of a kept mesh.
const MAGIC: &[u8; 8] = b"grmesh\0\x01";

/// Raised whenever refinement changes what it makes from the same input: kept meshes made
/// before are then looked for under another name, and refined again.
const REVISION: u64 = 1;

/// The code a refined mesh depends on, hashed into its key: a build whose refinement differs
/// by a character looks for its meshes under other names, so a mesh kept by another build of
/// the same version (a change not yet released) is never taken for its own.
const SOURCES: &[&str] = &[
    include_str!("mod.rs"),
    include_str!("contact.rs"),
    include_str!("polygon.rs"),
    include_str!("split.rs"),
    include_str!("kept.rs"),
    include_str!("../trace/mod.rs"),
    include_str!("../trace/fans.rs"),
    include_str!("../sampling.rs"),
    include_str!("../scene/mesh.rs"),
    include_str!("../scene/hash.rs"),
];

/// Where a prepared mesh came from.
#[derive(Clone, Debug, PartialEq)]
pub enum Source {
    /// Read from this kept file.
    Kept(PathBuf),
    /// Refined now; kept in `kept_as` unless it could not be written (`note` says why), and
    /// `note` says why a kept file there was not used.
    Refined { kept_as: Option<PathBuf>, note: Option<String> },
}

/// A refined mesh, what refining it did, and where it came from.
#[derive(Debug)]
pub struct Prepared {
    pub scene: Scene,
    pub report: RefineReport,
    pub source: Source,
}

/// The folder refined meshes are kept in.
#[derive(Clone, Debug)]
pub struct KeptMeshes {
    dir: PathBuf,
}

impl KeptMeshes {
    /// The meshes kept in `dir`, or beside the kept references
    /// ([`crate::files::default_cache`]).
    pub fn new(dir: Option<&Path>) -> KeptMeshes {
        KeptMeshes { dir: dir.map_or_else(crate::files::default_cache, Path::to_path_buf) }
    }

    /// Where the refinement of `coarse` by `settings` and `mesh` is kept.
    pub fn path(&self, coarse: &Scene, settings: &RefineSettings, mesh: &MeshSettings) -> PathBuf {
        self.path_of(coarse, key(coarse, settings, mesh))
    }

    fn path_of(&self, coarse: &Scene, key: u64) -> PathBuf {
        let name: String =
            coarse.name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '_' }).collect();
        self.dir.join(format!("{name}-{key:016x}.mesh"))
    }

    /// The refinement of `coarse`: read from its kept file where that is sound, else refined
    /// (`fresh` refines even so) and kept. `progress` hears how far it has come.
    pub fn refine(
        &self,
        coarse: &Scene,
        settings: &RefineSettings,
        mesh: &MeshSettings,
        fresh: bool,
        progress: Progress,
    ) -> Result<Prepared, SceneError> {
        let key = key(coarse, settings, mesh);
        let path = self.path_of(coarse, key);
        let mut note = None;
        if !fresh {
            match std::fs::read(&path) {
                Ok(bytes) => {
                    progress("reading the kept mesh", 0.0);
                    match read(&bytes, key, coarse).and_then(|(kept, report, refined_hash)| {
                        progress("welding the kept mesh", 0.5);
                        let (scene, report) = assemble(coarse, &kept, report, mesh).map_err(|e| e.to_string())?;
                        if scene.mesh_hash() == refined_hash {
                            Ok((scene, report))
                        } else {
                            Err(format!(
                                "its pieces weld into mesh {}, not the {refined_hash} it was kept as",
                                scene.mesh_hash()
                            ))
                        }
                    }) {
                        Ok((scene, report)) => return Ok(Prepared { scene, report, source: Source::Kept(path) }),
                        Err(why) => note = Some(format!("{}: not used ({why}); refined again", path.display())),
                    }
                }
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => note = Some(format!("{}: cannot be read ({e}); refined again", path.display())),
            }
        }
        progress("building the coarse mesh's BVH", 0.0);
        let bvh = SceneBvh::build(coarse);
        let (done, report) = pieces(coarse, &bvh, settings, progress)?;
        progress("welding the refined mesh", 0.0);
        let (scene, report) = assemble(coarse, &done, report, mesh)?;
        let written = write(key, coarse, &scene.mesh_hash(), &report, &done)
            .ok_or_else(|| std::io::Error::other("a piece has more than 255 corners"));
        let kept_as = match written.and_then(|bytes| keep(&path, &bytes)) {
            Ok(()) => Some(path),
            Err(e) => {
                let why = format!("{}: the refined mesh could not be kept ({e})", path.display());
                note = Some(note.map_or(why.clone(), |n| format!("{n}; {why}")));
                None
            }
        };
        Ok(Prepared { scene, report, source: Source::Refined { kept_as, note } })
    }
}

/// The hash of [`SOURCES`], taken once.
fn sources_hash() -> u64 {
    static HASH: std::sync::OnceLock<u64> = std::sync::OnceLock::new();
    *HASH.get_or_init(|| {
        let mut h = Fnv::new();
        SOURCES.iter().for_each(|source| h.bytes(source.as_bytes()));
        h.0
    })
}

/// The name of a refinement: what it depends on, hashed.
fn key(coarse: &Scene, settings: &RefineSettings, mesh: &MeshSettings) -> u64 {
    let mut h = Fnv::new();
    h.bytes(MAGIC);
    h.u64(REVISION);
    h.bytes(env!("CARGO_PKG_VERSION").as_bytes());
    h.u64(sources_hash());
    h.bytes(coarse.mesh_hash().as_bytes());
    let option = |h: &mut Fnv, v: Option<f64>| h.u64(v.map_or(u64::MAX, f64::to_bits));
    h.u64(settings.tolerance.to_bits());
    h.u64(settings.max_depth as u64);
    h.u64(settings.max_patches as u64);
    option(&mut h, settings.spread);
    option(&mut h, settings.near_spread);
    h.f32(mesh.crease_angle_degrees);
    option(&mut h, mesh.max_edge.map(f64::from));
    h.0
}

/// Writes `bytes` to `path` whole or not at all, making its folder.
fn keep(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    std::fs::create_dir_all(path.parent().unwrap_or(Path::new(".")))?;
    crate::files::write_atomically(path, bytes)
}

/// The file of a refinement, or `None` where a piece has more corners than it can say.
fn write(key: u64, coarse: &Scene, refined_hash: &str, report: &RefineReport, done: &[Piece]) -> Option<Vec<u8>> {
    let mut out = Vec::with_capacity(64 + done.len() * 56);
    out.extend_from_slice(MAGIC);
    let u64 = |out: &mut Vec<u8>, v: u64| out.extend_from_slice(&v.to_le_bytes());
    u64(&mut out, key);
    for hash in [coarse.mesh_hash(), refined_hash.to_string()] {
        out.extend_from_slice(hash.as_bytes());
    }
    for count in [report.coarse_patches, report.cut, report.dropped, report.split, done.len()] {
        u64(&mut out, count as u64);
    }
    u64(&mut out, report.dropped_area.to_bits());
    out.push(u8::from(report.capped));
    for piece in done {
        out.extend_from_slice(&piece.parent.to_le_bytes());
        out.push(piece.depth);
        out.push(u8::try_from(piece.points.len()).ok()?);
        for p in &piece.points {
            // The mesh is welded in single precision: these are the corners it is made of.
            for c in p.as_vec3().to_array() {
                out.extend_from_slice(&c.to_le_bytes());
            }
        }
    }
    let mut h = Fnv::new();
    h.bytes(&out);
    u64(&mut out, h.0);
    Some(out)
}

/// A kept mesh's pieces, what refining did and the refined mesh's hash, or why the file is not
/// one made by `key` from `coarse`.
fn read(bytes: &[u8], key: u64, coarse: &Scene) -> Result<(Vec<Piece>, RefineReport, String), String> {
    let body = bytes.len().checked_sub(8).ok_or("it is cut short")?;
    let mut h = Fnv::new();
    h.bytes(&bytes[..body]);
    if h.0.to_le_bytes() != bytes[body..] {
        return Err("its checksum does not match: damaged or cut short".into());
    }
    let mut at = Reader { bytes: &bytes[..body], at: 0 };
    if at.take(MAGIC.len())? != MAGIC {
        return Err("it is not a kept mesh of this format".into());
    }
    if at.u64()? != key {
        return Err("it was kept for other settings or another build".into());
    }
    let hash = |at: &mut Reader| -> Result<String, String> {
        String::from_utf8(at.take(16)?.to_vec()).map_err(|_| "its mesh hash is not text".to_string())
    };
    if hash(&mut at)? != coarse.mesh_hash() {
        return Err("it was refined from another mesh".into());
    }
    let refined_hash = hash(&mut at)?;
    let (coarse_patches, cut, dropped, split, count) =
        (at.count()?, at.count()?, at.count()?, at.count()?, at.count()?);
    let dropped_area = f64::from_bits(at.u64()?);
    let capped = at.take(1)?[0] != 0;
    if coarse_patches != coarse.patches.len() {
        return Err("it was refined from another mesh".into());
    }
    let mut done = Vec::with_capacity(count.min(body / 6));
    for _ in 0..count {
        let parent = u32::from_le_bytes(at.take(4)?.try_into().expect("four bytes"));
        let [depth, corners] = at.take(2)?.try_into().expect("two bytes");
        if parent as usize >= coarse_patches || corners < 3 {
            return Err("a piece names no patch of its mesh".into());
        }
        let points = (0..corners)
            .map(|_| {
                let c = at.take(12)?;
                let f = |i: usize| f32::from_le_bytes(c[4 * i..4 * i + 4].try_into().expect("four bytes")) as f64;
                Ok(DVec3::new(f(0), f(1), f(2)))
            })
            .collect::<Result<Vec<_>, String>>()?;
        done.push(Piece { parent, points, depth });
    }
    if at.at != at.bytes.len() {
        return Err("it holds more than its pieces".into());
    }
    let report = RefineReport { coarse_patches, cut, dropped, dropped_area, split, patches: 0, capped };
    Ok((done, report, refined_hash))
}

/// Bytes read in order, each read failing where they run out.
struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], String> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.bytes.len()).ok_or("it is cut short")?;
        let taken = &self.bytes[self.at..end];
        self.at = end;
        Ok(taken)
    }
    fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().expect("eight bytes")))
    }
    fn count(&mut self) -> Result<usize, String> {
        usize::try_from(self.u64()?).map_err(|_| "a count is out of range".to_string())
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;
    use crate::refine::quietly;
    use crate::scene::builtin;
    use crate::solver::{Settings, Solver};

    fn cornell() -> Scene {
        builtin::cornell(&MeshSettings::default()).unwrap()
    }

    fn prepared(kept: &KeptMeshes, coarse: &Scene, settings: &RefineSettings) -> Prepared {
        kept.refine(coarse, settings, &MeshSettings::default(), false, &quietly).unwrap()
    }

    /// The radiosities after a few seeded shots.
    fn solved(scene: Scene) -> Vec<glam::DVec3> {
        let settings = Settings { max_iterations: Some(40), seed: 7, ..Settings::default() };
        let mut solver = Solver::new(Arc::new(scene), settings).unwrap();
        while solver.step().is_some() {}
        solver.patch_radiosity().to_vec()
    }

    /// A mesh refined once is kept; opened again it is read, not refined, and it is the same
    /// mesh patch for patch (its hash, its patches' coarse parents and depths), so a solve of
    /// it is the same bit for bit.
    #[test]
    fn a_kept_mesh_is_the_mesh_refined_and_solves_the_same() {
        let dir = tempfile::tempdir().unwrap();
        let kept = KeptMeshes::new(Some(dir.path()));
        let (coarse, settings) = (cornell(), RefineSettings::default());
        let first = prepared(&kept, &coarse, &settings);
        let path = kept.path(&coarse, &settings, &MeshSettings::default());
        assert_eq!(first.source, Source::Refined { kept_as: Some(path.clone()), note: None });
        let second = prepared(&kept, &coarse, &settings);
        assert_eq!(second.source, Source::Kept(path));
        assert_eq!(second.report, first.report);
        assert_eq!(second.scene.mesh_hash(), first.scene.mesh_hash());
        assert_eq!(second.scene.refinement, first.scene.refinement);
        assert_eq!(second.scene.warnings, first.scene.warnings);
        assert_eq!(solved(second.scene), solved(first.scene));
    }

    /// A kept mesh cut short, with a byte changed, or with its checksum made good again over a
    /// moved corner (so that only the welded mesh's hash tells) is not used: the mesh is
    /// refined again, says why, and the file is replaced by a sound one.
    #[test]
    fn a_damaged_kept_mesh_is_refined_again_not_used() {
        let dir = tempfile::tempdir().unwrap();
        let kept = KeptMeshes::new(Some(dir.path()));
        let (coarse, settings) = (cornell(), RefineSettings::default());
        let fresh = prepared(&kept, &coarse, &settings);
        let path = kept.path(&coarse, &settings, &MeshSettings::default());
        let sound = std::fs::read(&path).unwrap();
        let resealed = {
            // The first piece's first corner's x, moved, and the checksum made anew.
            let mut bytes = sound[..sound.len() - 8].to_vec();
            let corner = MAGIC.len() + 8 + 32 + 6 * 8 + 1 + 6;
            bytes[corner + 2] ^= 0x40;
            let mut h = Fnv::new();
            h.bytes(&bytes);
            bytes.extend_from_slice(&h.0.to_le_bytes());
            bytes
        };
        let flipped = {
            let mut bytes = sound.clone();
            let middle = bytes.len() / 2;
            bytes[middle] ^= 1;
            bytes
        };
        let damages = [
            (sound[..sound.len() / 3].to_vec(), "checksum"),
            (flipped, "checksum"),
            (resealed, "weld into mesh"),
            (Vec::new(), "cut short"),
        ];
        for (damaged, why) in damages {
            std::fs::write(&path, &damaged).unwrap();
            let again = prepared(&kept, &coarse, &settings);
            match &again.source {
                Source::Refined { kept_as: Some(p), note: Some(note) } => {
                    assert_eq!(p, &path);
                    assert!(note.contains(why) && note.contains("refined again"), "{note}");
                }
                other => panic!("a kept mesh damaged ({why}) was used: {other:?}"),
            }
            assert_eq!(again.scene.mesh_hash(), fresh.scene.mesh_hash());
            assert_eq!(std::fs::read(&path).unwrap(), sound, "the file is whole again");
        }
    }

    /// A kept mesh sound in itself but made for another scene, or for other settings, found at
    /// this one's path (copied there) is not used.
    #[test]
    fn a_kept_mesh_of_another_scene_or_settings_is_not_used() {
        let dir = tempfile::tempdir().unwrap();
        let kept = KeptMeshes::new(Some(dir.path()));
        let mesh = MeshSettings::default();
        let (coarse, settings) = (cornell(), RefineSettings::default());
        let coarser = RefineSettings { tolerance: 0.5, ..settings };
        prepared(&kept, &coarse, &coarser);
        let furnace = builtin::furnace(0.5, &mesh).unwrap();
        prepared(&kept, &furnace, &settings);
        for other in [kept.path(&coarse, &coarser, &mesh), kept.path(&furnace, &settings, &mesh)] {
            std::fs::copy(other, kept.path(&coarse, &settings, &mesh)).unwrap();
            let again = prepared(&kept, &coarse, &settings);
            match &again.source {
                Source::Refined { note: Some(note), .. } => assert!(note.contains("other settings"), "{note}"),
                other => panic!("a kept mesh of something else was used: {other:?}"),
            }
        }
        assert_ne!(kept.path(&coarse, &settings, &mesh), kept.path(&coarse, &coarser, &mesh));
    }
}
