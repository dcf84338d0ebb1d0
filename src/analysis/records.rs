//! The records a solve leaves: one CSV row per iteration, and the whole result as JSON.

use std::io::Write;
use std::path::Path;

use glam::{DVec3, Vec3};
use serde::Serialize;

use crate::analysis::metrics::{Comparison, Errors};
use crate::files::Partial;
use crate::scene::{PatchId, Scene};
use crate::solver::{Groups, IterationReport, PowerLedger, Settings, Solution, Solver, StopReason};

/// Columns of the per-iteration CSV. `wall_seconds` and `rays` are the solver's totals so far;
/// `prepared_seconds`, the same on every row, is what making the scene ready took before
/// ([`crate::prepare::Preparation::seconds`]: load, mesh, BVH), so that the time a user waited
/// is their sum. Measured against a reference, `error` and `worst_object_error` columns
/// follow ([`ERROR_COLUMNS`]: the scene's area-weighted RMS relative error,
/// [`crate::analysis::metrics::PatchError::relative_rms`], and its worst object's,
/// [`crate::analysis::metrics::Comparison::worst_object`]).
pub const CSV_HEADER: &str =
    "iteration,wall_seconds,prepared_seconds,rays,unshot_fraction,shooter,grouped_patches,active_groups";

/// The columns a CSV measured against a reference adds.
pub const ERROR_COLUMNS: &str = "error,worst_object_error";

/// Writes one CSV row per iteration as the solve goes.
pub struct IterationCsv<W: Write> {
    out: W,
    with_error: bool,
    prepared_seconds: f64,
}

impl IterationCsv<Partial> {
    /// A CSV at `path`, in place once [`IterationCsv::commit`] says it is whole.
    pub fn create(path: &Path, with_error: bool, prepared_seconds: f64) -> std::io::Result<Self> {
        IterationCsv::new(Partial::create(path)?, with_error, prepared_seconds)
    }

    /// Puts the CSV in place, whole.
    pub fn commit(self) -> std::io::Result<()> {
        self.out.commit()
    }
}

impl<W: Write> IterationCsv<W> {
    /// With `with_error`, every row carries the error of its iteration.
    pub fn new(mut out: W, with_error: bool, prepared_seconds: f64) -> std::io::Result<Self> {
        writeln!(out, "{CSV_HEADER}{}", if with_error { format!(",{ERROR_COLUMNS}") } else { String::new() })?;
        Ok(IterationCsv { out, with_error, prepared_seconds })
    }

    /// One iteration's row; `errors` are written only by a CSV made `with_error`.
    pub fn row(&mut self, solver: &Solver, report: &IterationReport, errors: Option<Errors>) -> std::io::Result<()> {
        let shooter = report.shooter.to_string();
        write!(
            self.out,
            "{},{:.6},{:.6},{},{:.9},{},{},{}",
            report.iteration,
            solver.seconds(),
            self.prepared_seconds,
            solver.rays_traced(),
            report.unshot_fraction,
            shooter,
            report.grouped_patches,
            report.active_groups
        )?;
        match (self.with_error, errors) {
            (true, Some(e)) => writeln!(self.out, ",{:.9},{:.9}", e.scene, e.worst_object),
            (true, None) => writeln!(self.out, ",,"),
            (false, _) => writeln!(self.out),
        }
    }

    pub fn finish(mut self) -> std::io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}

fn rgb(v: DVec3) -> [f64; 3] {
    v.to_array()
}

fn xyz(v: Vec3) -> [f32; 3] {
    v.to_array()
}

#[derive(Serialize)]
struct PowerRecord {
    emitted: [f64; 3],
    unshot: [f64; 3],
    absorbed: [f64; 3],
    escaped: [f64; 3],
    redistributed: [f64; 3],
    recoloured: [f64; 3],
}

impl From<PowerLedger> for PowerRecord {
    fn from(p: PowerLedger) -> Self {
        PowerRecord {
            emitted: rgb(p.emitted),
            unshot: rgb(p.unshot),
            absorbed: rgb(p.absorbed),
            escaped: rgb(p.escaped),
            redistributed: rgb(p.redistributed),
            recoloured: rgb(p.recoloured),
        }
    }
}

#[derive(Serialize)]
struct PatchRecord<'a> {
    id: u32,
    object: &'a str,
    /// The name of the patch's group, or null.
    group: Option<&'a str>,
    area: f32,
    centroid: [f32; 3],
    normal: [f32; 3],
    reflectance: [f32; 3],
    emission: [f32; 3],
    radiosity: [f64; 3],
    unshot: [f64; 3],
}

/// A solve's error against its reference: the scene's, its worst object's and each object's
/// (relative RMS of the reflected light, as `grouprad solve` prints them).
#[derive(Serialize)]
struct ErrorsRecord<'a> {
    scene: f64,
    worst_object: Option<ObjectErrorRecord<'a>>,
    objects: Vec<ObjectErrorRecord<'a>>,
}

#[derive(Serialize)]
struct ObjectErrorRecord<'a> {
    name: &'a str,
    relative_rms: f64,
    largest: f64,
    power: f64,
}

impl<'a> From<&'a Comparison> for ErrorsRecord<'a> {
    fn from(c: &'a Comparison) -> Self {
        let object = |name: &'a str, e: &crate::analysis::metrics::PatchError| ObjectErrorRecord {
            name,
            relative_rms: e.relative_rms,
            largest: e.largest,
            power: e.power,
        };
        ErrorsRecord {
            scene: c.scene.relative_rms,
            worst_object: c.worst_object().map(|(name, e)| object(name, e)),
            objects: c.objects.iter().map(|(name, e)| object(name, e)).collect(),
        }
    }
}

#[derive(Serialize)]
struct VertexRecord {
    position: [f32; 3],
    radiosity: [f64; 3],
}

#[derive(Serialize)]
struct ResultRecord<'a> {
    scene: &'a str,
    /// The settings solved with, as the solver holds them.
    settings: &'a Settings,
    /// Directed: whether the shots did overshoot, [`Settings::overshoot`] resolved for the scene.
    overshooting: bool,
    /// Groups solved with.
    groups: usize,
    /// The groups were solved as their bounding boxes (the baseline), not as groups.
    bounding_boxes: bool,
    iterations: u32,
    stopped_by: &'static str,
    /// Passes ended (0 in a solve of one pass) and the estimated standard error of their mean.
    passes: u32,
    standard_error: Option<f64>,
    rays_traced: u64,
    /// The solver's time; what making the scene ready took before it is `preparation`.
    wall_seconds: f64,
    preparation: crate::prepare::Preparation,
    /// Against a reference, where the solve had one: absent otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    errors: Option<ErrorsRecord<'a>>,
    power: PowerRecord,
    patches: Vec<PatchRecord<'a>>,
    vertices: Vec<VertexRecord>,
}

/// A finished solve as the user sees it: the real scene and its groups, and the solution on
/// them; for the bounding-box baseline mapped back from the solver's proxy scene, whose
/// statistics (iterations, rays, ledger) the solver still gives.
pub struct Outcome<'a> {
    pub solver: &'a Solver,
    pub scene: &'a Scene,
    pub groups: &'a Groups,
    pub solution: &'a Solution,
    pub bounding_boxes: bool,
    pub stopped_by: StopReason,
    pub preparation: crate::prepare::Preparation,
    /// The solution against the solve's reference, where it had one.
    pub comparison: Option<&'a Comparison>,
}

/// Writes a solve's result as JSON: settings, how it stopped, the power ledger, and every
/// patch and vertex with its radiosity (RGB values as 3-element arrays).
pub fn write_result_json(path: &Path, outcome: &Outcome) -> std::io::Result<()> {
    let Outcome { solver, scene, groups, solution, bounding_boxes, stopped_by, preparation, comparison } = *outcome;
    let record = ResultRecord {
        scene: &scene.name,
        settings: solver.settings(),
        overshooting: solver.overshooting(),
        groups: groups.len(),
        bounding_boxes,
        iterations: solver.iteration(),
        stopped_by: stopped_by.name(),
        passes: solver.passes_done(),
        standard_error: solver.standard_error(),
        rays_traced: solver.rays_traced(),
        wall_seconds: solver.seconds(),
        preparation,
        errors: comparison.map(ErrorsRecord::from),
        power: solver.power().into(),
        patches: scene
            .patches
            .iter()
            .enumerate()
            .map(|(i, p)| PatchRecord {
                id: i as u32,
                object: &scene.object(p.object).name,
                group: groups.of(PatchId(i as u32)).map(|g| groups.group(g).name.as_str()),
                area: p.area,
                centroid: xyz(p.centroid + scene.origin),
                normal: xyz(p.normal),
                reflectance: xyz(p.reflectance),
                emission: xyz(p.emission),
                radiosity: rgb(solution.patch_radiosity[i]),
                unshot: rgb(solution.patch_unshot[i]),
            })
            .collect(),
        vertices: scene
            .vertices
            .iter()
            .zip(&solution.vertex_radiosity)
            .map(|(v, b)| VertexRecord { position: xyz(v.position + scene.origin), radiosity: rgb(*b) })
            .collect(),
    };
    let mut out = Partial::create(path)?;
    serde_json::to_writer(&mut out, &record).map_err(std::io::Error::other)?;
    writeln!(out)?;
    out.commit()
}
