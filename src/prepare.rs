//! A scene made ready to solve, as every front end makes it: loaded (a built-in built, a file
//! read and meshed), its mesh refined to the light or read from the kept refinement, and the
//! time each stage took, so that what a user waits for is what is reported.

use std::time::Instant;

use serde::Serialize;

use crate::refine::kept::{KeptMeshes, Source};
use crate::refine::{Progress, RefineReport, RefineSettings};
use crate::scene::{MeshSettings, Scene, SceneError};

/// How a scene was made ready, and how long each stage took (wall-clock seconds).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Preparation {
    /// Building or reading the scene and meshing it.
    pub load_seconds: f64,
    /// Refining the mesh, or reading the kept refinement (zero for the fixed mesh).
    pub mesh_seconds: f64,
    /// The refined mesh was read from a kept file.
    pub kept_mesh: bool,
    /// The solver's BVH and set-up, where the front end built one (zero until then).
    pub bvh_seconds: f64,
}

impl Preparation {
    pub fn seconds(&self) -> f64 {
        self.load_seconds + self.mesh_seconds + self.bvh_seconds
    }
}

impl std::fmt::Display for Preparation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{:.2} s (load {:.2} s, mesh {:.2} s{}, BVH {:.2} s)",
            self.seconds(),
            self.load_seconds,
            self.mesh_seconds,
            if self.kept_mesh { " kept" } else { "" },
            self.bvh_seconds
        )
    }
}

/// A scene made ready: the scene, what refining it did (none for the fixed mesh), where the
/// refinement came from, and the times.
#[derive(Debug)]
pub struct Prepared {
    pub scene: Scene,
    pub refined: Option<(RefineReport, Source)>,
    pub preparation: Preparation,
}

/// Loads `spec` (a built-in's name or a file) meshed by `mesh`, and refines it by `refine`
/// (`None`: the fixed mesh) through `kept` (`fresh`: refined even where a kept refinement
/// is sound). `progress` hears each stage.
pub fn prepare(
    spec: &str,
    mesh: &MeshSettings,
    refine: Option<&RefineSettings>,
    kept: &KeptMeshes,
    fresh: bool,
    progress: Progress,
) -> Result<Prepared, SceneError> {
    let start = Instant::now();
    progress("loading", 0.0);
    let coarse = crate::scene::load(spec, mesh)?;
    let load_seconds = start.elapsed().as_secs_f64();
    let Some(settings) = refine else {
        let preparation = Preparation { load_seconds, ..Default::default() };
        return Ok(Prepared { scene: coarse, refined: None, preparation });
    };
    let start = Instant::now();
    let refined = kept.refine(&coarse, settings, mesh, fresh, progress)?;
    let preparation = Preparation {
        load_seconds,
        mesh_seconds: start.elapsed().as_secs_f64(),
        kept_mesh: matches!(refined.source, Source::Kept(_)),
        bvh_seconds: 0.0,
    };
    Ok(Prepared { scene: refined.scene, refined: Some((refined.report, refined.source)), preparation })
}
