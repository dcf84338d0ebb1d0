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

mod contact;
pub mod kept;
mod polygon;
mod split;

use glam::{DVec3, Vec3};
use rayon::prelude::*;

use crate::scene::{Material, MeshBuilder, MeshSettings, PatchId, Refinement, Scene, SceneError};
use crate::trace::SceneBvh;
use contact::{COVER_PROBE_REACH, contact_cuts, covered, edges};
use polygon::{area3, centroid};
use split::split_adaptively;

/// How far a mesh is refined.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RefineSettings {
    /// A piece is split when the direct irradiance at its centre and the mean of its corners'
    /// differ by more than this fraction of their mean.
    pub tolerance: f64,
    /// How many times a piece may be split in four.
    pub max_depth: u8,
    /// Splitting stops (and says so) before the pieces pass this many (the welded mesh may have
    /// a few more patches: a piece of five corners or more is welded as several).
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
    /// The patch cap stopped the splitting before the tolerance was checked everywhere (a mesh
    /// built with more pieces than the cap is not probed at all).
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

/// A convex planar piece of a coarse patch.
#[derive(Clone, Debug)]
struct Piece {
    parent: u32,
    points: Vec<DVec3>,
    depth: u8,
}

/// How far preparing a mesh has come: a stage's name and the fraction of it done, called from
/// any thread (so a window can draw it while the work goes on).
pub type Progress<'a> = &'a (dyn Fn(&str, f64) + Sync);

/// A progress that nobody watches.
pub fn quietly(_: &str, _: f64) {}

/// Refines `scene` (traced by `bvh`, its own BVH) as the module says; `mesh` gives the crease
/// angle the refined mesh is welded with.
pub fn refine(
    scene: &Scene,
    bvh: &SceneBvh,
    settings: &RefineSettings,
    mesh: &MeshSettings,
) -> Result<(Scene, RefineReport), SceneError> {
    refine_watched(scene, bvh, settings, mesh, &quietly)
}

/// As [`refine`], telling `progress` how far it has come.
pub fn refine_watched(
    scene: &Scene,
    bvh: &SceneBvh,
    settings: &RefineSettings,
    mesh: &MeshSettings,
    progress: Progress,
) -> Result<(Scene, RefineReport), SceneError> {
    let (done, report) = pieces(scene, bvh, settings, progress)?;
    progress("welding the refined mesh", 0.0);
    assemble(scene, &done, report, mesh)
}

/// The refined mesh's pieces, in their parents' order, and what refining did (its patch
/// count still to be set by [`assemble`]).
fn pieces(
    scene: &Scene,
    bvh: &SceneBvh,
    settings: &RefineSettings,
    progress: Progress,
) -> Result<(Vec<Piece>, RefineReport), SceneError> {
    check(scene, settings)?;
    let coarse = scene.patches.len();
    progress("cutting along contact edges", 0.0);
    let edges = edges(scene);
    let cuts = contact_cuts(scene, &edges);
    let cut = cuts.iter().filter(|c| c.len() > 1).count();
    let pieces: Vec<Piece> = cuts
        .into_iter()
        .enumerate()
        .flat_map(|(i, list)| list.into_iter().map(move |points| Piece { parent: i as u32, points, depth: 0 }))
        .collect();
    progress("dropping covered pieces", 0.0);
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

    let (done, split, capped) = split_adaptively(scene, bvh, live, settings, progress);
    let report = RefineReport { coarse_patches: coarse, cut, dropped, dropped_area, split, patches: 0, capped };
    Ok((done, report))
}

/// The refined scene of `done`, pieces of `scene`'s patches, and `report` with its patch
/// count.
fn assemble(
    scene: &Scene,
    done: &[Piece],
    mut report: RefineReport,
    mesh: &MeshSettings,
) -> Result<(Scene, RefineReport), SceneError> {
    let mut refined = rebuild(scene, done, mesh)?;
    let total = scene.total_area();
    if total > 0.0 && report.dropped_area > 0.1 * total {
        refined.warnings.push(format!(
            "refining dropped {:.0}% of the surface as covered by other geometry; if faces point the wrong way, fix them or solve the mesh unrefined",
            100.0 * report.dropped_area / total
        ));
    }
    report.patches = refined.patches.len();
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

/// The mesh of `done`, pieces of `scene`'s patches, with its [`Refinement`] referring to
/// `scene`.
fn rebuild(scene: &Scene, done: &[Piece], mesh: &MeshSettings) -> Result<Scene, SceneError> {
    let mut b = MeshBuilder::new(scene.name.clone());
    let objects: Vec<_> = scene.objects.iter().map(|o| b.object(&o.name)).collect();
    for piece in done {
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
    use split::{Surfaces, overlooked_from_beside};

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

    /// The patch cap holds for the mesh made, counting the pieces not yet looked at: capped
    /// below what the desk refines to, the mesh stops at the cap and says so; capped below its
    /// cut pieces, nothing is split at all.
    #[test]
    fn the_patch_cap_holds_for_the_whole_mesh() {
        let scene = crate::scene::builtin::desk(&MeshSettings::default()).unwrap();
        let bvh = SceneBvh::build(&scene);
        let refine_to = |max_patches| {
            let settings = RefineSettings { max_patches, ..RefineSettings::default() };
            refine(&scene, &bvh, &settings, &MeshSettings::default()).unwrap().1
        };
        let free = refine_to(usize::MAX);
        assert!(!free.capped && free.split > 100);
        let cut = free.patches - 3 * free.split;
        let half = refine_to(cut + 3 * (free.split / 2));
        assert!(half.capped && half.patches <= cut + 3 * (free.split / 2) && half.split >= free.split / 3, "{half:?}");
        let none = refine_to(cut);
        assert!(none.capped && none.split == 0 && none.patches == cut, "{none:?}");
    }
}
