//! Converged reference solutions, to measure other solves against, and the file that keeps
//! one so it is computed once.
//!
//! Two methods, which err in different ways:
//!
//! - **Gathered** (the default, [`super::discrete`]): the discrete system the solver solves,
//!   piecewise-constant patches, estimated by gathering rays for the indirect light and a fine
//!   quadrature of every receiver for the direct light, then solved exactly. It has no
//!   quadrature bias in the limit and carries its own error bar (two independent halves).
//!   Speed against error is measured against it.
//! - **Directed**: ungrouped directed shooting (Wallace's disk form factor, the exact polygon
//!   form factor in the near field, one shadow ray per delta area and receiving vertex) with
//!   many delta areas, and far more for the emitters, to a small unshot fraction, the rest
//!   spread by Cohen's ambient term. No ray noise, but the bias of its quadrature: visibility
//!   seen from delta-area centres, and a patch's irradiance from its corners and centre.
//!
//! A reference file names the mesh it was made for by a hash of every vertex position and
//! every patch's corners, reflectance, emission and object, and the method by its settings;
//! [`Reference::load`] refuses a file made for another mesh, by another method, or that is not
//! a reference at all.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::discrete::{self, GatherMethod};
use crate::scene::Scene;
use crate::solver::{Groups, Mode, Settings, Solution, Solver, StopReason};
use crate::trace::SceneBvh;

/// The `format` field of every reference file.
const FORMAT: &str = "grouprad-reference-2";

/// How a directed reference is computed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DirectedMethod {
    /// Delta areas each shooter is cut into.
    pub delta_areas: u32,
    /// Delta areas an emitting shooter is cut into: its shot casts the direct light's
    /// shadows, the sharpest in the scene, and emitters are few.
    pub emitter_delta_areas: u32,
    /// Stop when the unshot power is below this fraction of the emitted power.
    pub eps: f64,
    /// Give up after this many seconds, converged or not (the file then says so).
    pub max_seconds: Option<f64>,
    pub seed: u64,
}

impl Default for DirectedMethod {
    fn default() -> Self {
        let reference = Settings::reference();
        DirectedMethod {
            delta_areas: reference.delta_areas,
            emitter_delta_areas: reference.emitter_delta_areas.unwrap_or(reference.delta_areas),
            eps: reference.eps,
            max_seconds: None,
            seed: reference.seed,
        }
    }
}

impl DirectedMethod {
    /// The solver settings of the method.
    pub fn settings(&self) -> Settings {
        Settings {
            mode: Mode::Directed,
            delta_areas: self.delta_areas,
            emitter_delta_areas: Some(self.emitter_delta_areas),
            eps: self.eps,
            max_seconds: self.max_seconds,
            seed: self.seed,
            ..Settings::reference()
        }
    }
}

/// How a reference is computed: see the module's text.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Method {
    Gathered(GatherMethod),
    Directed(DirectedMethod),
}

impl Default for Method {
    fn default() -> Self {
        Method::Gathered(GatherMethod::default())
    }
}

impl Method {
    pub fn seed(&self) -> u64 {
        match self {
            Method::Gathered(m) => m.seed,
            Method::Directed(m) => m.seed,
        }
    }

    /// The unshot fraction a directed reference stops at; 0 for a gathered one, solved exactly.
    pub fn eps(&self) -> f64 {
        match self {
            Method::Gathered(_) => 0.0,
            Method::Directed(m) => m.eps,
        }
    }
}

/// How far undirected shooting with many rays lies from the reference: see [`check`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Check {
    pub rays_per_shot: u32,
    pub eps: f64,
    pub iterations: u32,
    /// Area-weighted RMS relative luminance difference over the scene.
    pub relative_rms: f64,
}

/// A converged solution of one mesh, as kept in a reference file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Reference {
    format: String,
    /// Hash of the mesh: see [`Scene::mesh_hash`].
    pub mesh_hash: String,
    pub scene: String,
    pub patches: usize,
    pub vertices: usize,
    pub method: Method,
    /// Whether the solve reached `method.eps` (false: the time cap stopped it first); a
    /// gathered reference is solved exactly and always converges.
    pub converged: bool,
    /// Directed: shots; gathered: Gauss–Seidel sweeps.
    pub iterations: u32,
    pub unshot_fraction: f64,
    pub seconds: f64,
    /// Gathered: the estimated standard error of the whole, relative, as the error metric
    /// measures (see [`discrete::DiscreteSolution::relative_error`]).
    #[serde(default)]
    pub relative_error_bar: Option<f64>,
    pub check: Option<Check>,
    /// Per patch and per vertex, with the ambient term added. A reference read for the coarse
    /// mesh of a refined one has NaN for a patch wholly covered there: it measures nothing.
    pub patch_radiosity: Vec<DVec3>,
    pub vertex_radiosity: Vec<DVec3>,
    /// A reference of a refined mesh: the same solution on the mesh it was refined from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coarse: Option<CoarseMeans>,
    /// Read for the coarse mesh of the refined one it was made on: that mesh's patch count.
    #[serde(skip)]
    pub refined_patches: Option<usize>,
}

/// A refined mesh's reference seen on the mesh it was refined from: per coarse patch, the area
/// mean over its pieces ([`crate::scene::Refinement::coarse_means`]), so that a solve of the
/// paper's fixed mesh can be measured against a reference of the mesh refined to the light.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CoarseMeans {
    pub mesh_hash: String,
    pub patches: usize,
    pub vertices: usize,
    /// `null` for a coarse patch wholly covered on the refined mesh.
    pub patch_radiosity: Vec<Option<DVec3>>,
}

/// A reference file that cannot be used, with why.
#[derive(Debug, thiserror::Error)]
pub enum ReferenceError {
    #[error("{path}: cannot read: {source}")]
    Read { path: PathBuf, source: std::io::Error },
    #[error("{path}: cannot write: {source}")]
    Write { path: PathBuf, source: std::io::Error },
    #[error("{path}: not a grouprad reference file ({why})")]
    Foreign { path: PathBuf, why: String },
    #[error("{0}")]
    OtherMesh(Box<OtherMesh>),
    #[error("{path}: computed with {found}, not the {wanted} asked for; compute one with `grouprad reference`")]
    OtherMethod { path: PathBuf, found: String, wanted: String },
}

/// A reference file made for another mesh than the one it is read for.
#[derive(Debug)]
pub struct OtherMesh {
    pub path: PathBuf,
    pub file_scene: String,
    pub file_patches: usize,
    pub file_hash: String,
    pub scene: String,
    pub patches: usize,
    pub hash: String,
}

impl std::fmt::Display for OtherMesh {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: a reference of '{}' with {} patches (mesh {}), not of this mesh of '{}' with {} patches (mesh {}); \
             compute one with `grouprad reference`",
            self.path.display(),
            self.file_scene,
            self.file_patches,
            self.file_hash,
            self.scene,
            self.patches,
            self.hash
        )
    }
}

fn describe(method: &Method) -> String {
    match method {
        Method::Gathered(m) => format!(
            "gathered discrete solution, {} rays a patch, {} direct-light points a patch, {} cells an emitter, seed {}",
            m.rays_per_patch, m.direct_points, m.emitter_cells, m.seed
        ),
        Method::Directed(m) => {
            let cap = m.max_seconds.map_or(String::new(), |s| format!(", at most {s} s"));
            format!(
                "directed shooting, {} delta areas ({} for emitters), eps {}, seed {}{cap}",
                m.delta_areas, m.emitter_delta_areas, m.eps, m.seed
            )
        }
    }
}

impl Reference {
    /// Solves `scene` by `method`, calling `on_iteration` with each directed iteration and
    /// the unshot fraction after it.
    pub fn compute(
        scene: Arc<Scene>,
        bvh: Arc<SceneBvh>,
        method: &Method,
        on_iteration: impl FnMut(u32, f64),
    ) -> Result<Reference, crate::solver::SettingsError> {
        Reference::compute_watched(scene, bvh, method, on_iteration, &|_| {})
    }

    /// As [`Reference::compute`], telling `gathered` (from any thread) the fraction of the
    /// patches a gathered reference has gathered.
    pub fn compute_watched(
        scene: Arc<Scene>,
        bvh: Arc<SceneBvh>,
        method: &Method,
        mut on_iteration: impl FnMut(u32, f64),
        gathered: &(dyn Fn(f64) + Sync),
    ) -> Result<Reference, crate::solver::SettingsError> {
        let made = |converged,
                    iterations,
                    unshot_fraction,
                    seconds,
                    relative_error_bar,
                    patch_radiosity: Vec<DVec3>,
                    vertex_radiosity| {
            Reference {
                format: FORMAT.to_string(),
                mesh_hash: scene.mesh_hash(),
                scene: scene.name.clone(),
                patches: scene.patches.len(),
                vertices: scene.vertices.len(),
                method: method.clone(),
                converged,
                iterations,
                unshot_fraction,
                seconds,
                relative_error_bar,
                check: None,
                coarse: scene.refinement.as_ref().map(|r| CoarseMeans {
                    mesh_hash: r.coarse_hash.clone(),
                    patches: r.coarse_patches,
                    vertices: r.coarse_vertices,
                    patch_radiosity: r.coarse_means(&scene, &patch_radiosity),
                }),
                refined_patches: None,
                patch_radiosity,
                vertex_radiosity,
            }
        };
        match method {
            Method::Gathered(m) => {
                let solved = discrete::solve_watched(&scene, &bvh, m, gathered);
                let vertices = crate::solver::solution::vertex_means(&scene, &solved.radiosity);
                Ok(made(
                    true,
                    solved.sweeps,
                    0.0,
                    solved.seconds,
                    Some(solved.relative_error),
                    solved.radiosity,
                    vertices,
                ))
            }
            Method::Directed(m) => {
                let mut solver = Solver::with_groups(scene.clone(), bvh, m.settings(), Groups::none(&scene))?;
                let stopped_by = solver.run(|_, report| {
                    on_iteration(report.iteration, report.unshot_fraction);
                    std::ops::ControlFlow::Continue(())
                });
                let solution = Solution::of(&solver);
                Ok(made(
                    stopped_by == StopReason::Converged,
                    solver.iteration(),
                    solver.unshot_fraction(),
                    solver.seconds(),
                    None,
                    solution.patch_radiosity_with_ambient(&scene),
                    solution.display_vertex_radiosity(&scene, true),
                ))
            }
        }
    }

    /// The reference as a [`Solution`] (its ambient term is already in the radiosities).
    pub fn solution(&self) -> Solution {
        Solution {
            patch_radiosity: self.patch_radiosity.clone(),
            patch_unshot: vec![DVec3::ZERO; self.patch_radiosity.len()],
            vertex_radiosity: self.vertex_radiosity.clone(),
            ambient: DVec3::ZERO,
        }
    }

    /// Where the reference of `scene` by `method` is kept in `cache` (default:
    /// [`default_cache`]): the scene's name with a hash of its mesh and of the method.
    pub fn cache_path(cache: Option<&Path>, scene: &Scene, method: &Method) -> PathBuf {
        let cache = cache.map_or_else(default_cache, Path::to_path_buf);
        let mut h = crate::scene::hash::Fnv::new();
        h.bytes(scene.mesh_hash().as_bytes());
        h.bytes(serde_json::to_string(method).expect("a method serialises").as_bytes());
        let name: String = scene
            .name
            .chars()
            .map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '.' { c } else { '_' })
            .collect();
        cache.join(format!("{name}-{:016x}.reference.json", h.0))
    }

    /// Writes the reference, atomically: a failure part-way leaves any old file whole.
    pub fn save(&self, path: &Path) -> Result<(), ReferenceError> {
        let fail = |source| ReferenceError::Write { path: path.to_path_buf(), source };
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(fail)?;
        }
        let text = serde_json::to_vec(self).map_err(|e| fail(std::io::Error::other(e)))?;
        crate::files::write_atomically(path, &text).map_err(fail)
    }

    /// Reads a reference of `scene`, refusing a file of another mesh, or, with `method`, one
    /// computed another way.
    pub fn load(path: &Path, scene: &Scene, method: Option<&Method>) -> Result<Reference, ReferenceError> {
        let text = std::fs::read(path).map_err(|source| ReferenceError::Read { path: path.to_path_buf(), source })?;
        Reference::read(&text, path, scene, method)
    }

    /// As [`Reference::load`], from `text` read from `path`.
    fn read(text: &[u8], path: &Path, scene: &Scene, method: Option<&Method>) -> Result<Reference, ReferenceError> {
        let foreign = |why: String| ReferenceError::Foreign { path: path.to_path_buf(), why };
        let value: serde_json::Value = serde_json::from_slice(text).map_err(|e| foreign(e.to_string()))?;
        match value.get("format").and_then(|f| f.as_str()) {
            Some(FORMAT) => {}
            Some(other) => return Err(foreign(format!("format '{other}', expected '{FORMAT}'"))),
            None => return Err(foreign("no 'format' field".into())),
        }
        let reference: Reference = serde_json::from_value(value).map_err(|e| foreign(e.to_string()))?;
        let hash = scene.mesh_hash();
        let consistent = reference.patch_radiosity.len() == reference.patches
            && reference.vertex_radiosity.len() == reference.vertices;
        if !consistent {
            return Err(foreign(format!(
                "{} patch and {} vertex values for {} patches and {} vertices",
                reference.patch_radiosity.len(),
                reference.vertex_radiosity.len(),
                reference.patches,
                reference.vertices
            )));
        }
        let reference =
            if reference.mesh_hash == hash && reference.patches == scene.patches.len() {
                reference
            } else if let Some(coarse) = reference.coarse.clone().filter(|c| {
                c.mesh_hash == hash && c.patches == scene.patches.len() && c.patch_radiosity.len() == c.patches
            }) {
                reference.seen_on_coarse(scene, coarse)
            } else {
                return Err(ReferenceError::OtherMesh(Box::new(OtherMesh {
                    path: path.to_path_buf(),
                    file_scene: reference.scene,
                    file_patches: reference.patches,
                    file_hash: reference.mesh_hash,
                    scene: scene.name.clone(),
                    patches: scene.patches.len(),
                    hash,
                })));
            };
        if let Some(method) = method
            && *method != reference.method
        {
            return Err(ReferenceError::OtherMethod {
                path: path.to_path_buf(),
                found: describe(&reference.method),
                wanted: describe(method),
            });
        }
        Ok(reference)
    }

    /// This reference of a refined mesh as the reference of `coarse` (the mesh it was refined
    /// from, which `coarse` is of): its area means, and vertex values from those.
    fn seen_on_coarse(self, scene: &Scene, coarse: CoarseMeans) -> Reference {
        let patch_radiosity: Vec<DVec3> = coarse.patch_radiosity.iter().map(|b| b.unwrap_or(DVec3::NAN)).collect();
        // Vertices of covered patches take only their uncovered neighbours' values.
        let shown: Vec<DVec3> = patch_radiosity.iter().map(|b| if b.is_finite() { *b } else { DVec3::ZERO }).collect();
        let weights: Vec<f32> =
            patch_radiosity.iter().zip(&scene.patches).map(|(b, p)| if b.is_finite() { p.area } else { 0.0 }).collect();
        let vertex_radiosity = crate::solver::solution::weighted_vertex_means(scene, &shown, &weights);
        Reference {
            refined_patches: Some(self.patches),
            mesh_hash: coarse.mesh_hash.clone(),
            patches: coarse.patches,
            vertices: coarse.vertices,
            patch_radiosity,
            vertex_radiosity,
            coarse: Some(coarse),
            ..self
        }
    }

    /// The method, in words.
    pub fn describe_method(&self) -> String {
        match self.refined_patches {
            Some(refined) => format!(
                "{}, on a mesh refined to {refined} patches, measured on the area means of this mesh's patches",
                describe(&self.method)
            ),
            None => describe(&self.method),
        }
    }

    /// How far it got, in words: its error bar, or its iterations and what was left unshot.
    pub fn describe_state(&self) -> String {
        match self.relative_error_bar {
            Some(bar) => format!("solved exactly, standard error {:.3}% RMS", bar * 100.0),
            None => format!(
                "{} iterations, unshot {:.3}%{}",
                self.iterations,
                self.unshot_fraction * 100.0,
                if self.converged { "" } else { ", not converged" }
            ),
        }
    }
}

/// Solves `scene` by undirected shooting with `rays_per_shot` rays to `eps` and measures how
/// far it lies from `reference`: an independent estimate of the reference's own error, as the
/// two methods err in different ways (ray noise against visibility sampled at vertices).
pub fn check(
    scene: Arc<Scene>,
    bvh: Arc<SceneBvh>,
    reference: &Reference,
    rays_per_shot: u32,
    eps: f64,
) -> Result<Check, crate::solver::SettingsError> {
    let settings =
        Settings { mode: Mode::Undirected, rays_per_shot, eps, seed: reference.method.seed(), ..Settings::reference() };
    let mut solver = Solver::with_groups(scene.clone(), bvh, settings, Groups::none(&scene))?;
    solver.run(|_, _| std::ops::ControlFlow::Continue(()));
    let radiosity = Solution::of(&solver).patch_radiosity_with_ambient(&scene);
    let relative_rms = super::metrics::relative_rms(&scene, scene.patch_ids(), &radiosity, &reference.patch_radiosity);
    Ok(Check { rays_per_shot, eps, iterations: solver.iteration(), relative_rms })
}

/// The folder of kept references: where each scene's reference by a method is found, read
/// back, or computed and kept for next time. The command line's `reference`, `solve
/// --reference`, `report` and `view` all look here.
#[derive(Clone, Debug)]
pub struct Store {
    dir: PathBuf,
}

impl Store {
    /// The store in `dir`, or where [`default_cache`] says.
    pub fn new(dir: Option<&Path>) -> Store {
        Store { dir: dir.map_or_else(default_cache, Path::to_path_buf) }
    }

    /// Where the reference of `scene` by `method` is kept.
    pub fn path(&self, scene: &Scene, method: &Method) -> PathBuf {
        Reference::cache_path(Some(&self.dir), scene, method)
    }

    /// The kept reference of `scene` by `method` and its path: `Ok(None)` where none is
    /// kept, an error where the file kept there cannot be used. Where the folder keeps none,
    /// the one kept with the project, if any (`assets/references`), named as "kept with
    /// grouprad".
    pub fn kept(&self, scene: &Scene, method: &Method) -> Result<Option<(Reference, PathBuf)>, ReferenceError> {
        let path = self.path(scene, method);
        if path.exists() {
            return Ok(Some((Reference::load(&path, scene, Some(method))?, path)));
        }
        let file = path.file_name().and_then(|n| n.to_str()).unwrap_or_default();
        let Some(text) = super::shipped::find(file) else { return Ok(None) };
        let label = PathBuf::from(format!("{file} (kept with grouprad)"));
        Ok(Some((Reference::read(text, &label, scene, Some(method))?, label)))
    }

    /// The kept reference, or one computed now by `method` and kept. `note` hears why one is
    /// computed; `on_iteration` each directed iteration of the computing.
    pub fn get_or_compute(
        &self,
        scene: &Arc<Scene>,
        bvh: &Arc<SceneBvh>,
        method: &Method,
        mut note: impl FnMut(&str),
        on_iteration: impl FnMut(u32, f64),
    ) -> Result<Reference, StoreError> {
        let path = self.path(scene, method);
        match self.kept(scene, method) {
            Ok(Some((kept, _))) => return Ok(kept),
            Ok(None) => {}
            Err(e) => note(&format!("computing the reference again: {e}")),
        }
        note(&format!("computing the reference of {} first (kept in {} for next time)", scene.name, path.display()));
        let made = Reference::compute(scene.clone(), bvh.clone(), method, on_iteration)?;
        made.save(&path)?;
        Ok(made)
    }
}

/// Why the store could not give a reference.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error(transparent)]
    File(#[from] ReferenceError),
    #[error(transparent)]
    Settings(#[from] crate::solver::SettingsError),
}

pub use crate::files::default_cache;
