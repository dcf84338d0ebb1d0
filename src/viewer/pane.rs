//! One running solve as the viewer shows it: its worker, the radiosities received so far, its
//! convergence curve, and the per-corner shades that go to its GPU view. Two panes side by side
//! are the compare mode.

use std::sync::Arc;

use crate::analysis::metrics::{compare, luminance};
use crate::analysis::reference::Reference;
use crate::scene::Scene;
use crate::solver::{Groups, Settings, SettingsError};
use crate::trace::SceneBvh;

use super::gpu::{CornerLayout, Shade};
use super::worker::{Command, Progress, RunState, Update, Worker};

/// What the light on the patches shows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Shading {
    /// Radiosity interpolated from the vertices.
    #[default]
    Smooth,
    /// Each patch's own radiosity.
    Flat,
    /// A heat map of the unshot radiosity, over four decades below the largest.
    Unshot,
    /// Each patch coloured by how far its radiosity is from another solution's (the other
    /// pane's, or the reference's): blue below, white alike, red above, full at
    /// [`DIFFERENCE_SPAN`].
    Difference,
}

/// The relative difference the difference view shows at full colour.
pub const DIFFERENCE_SPAN: f64 = 0.5;

/// The colour of relative difference `d`: blue for `-DIFFERENCE_SPAN`, white for 0, red for
/// `+DIFFERENCE_SPAN`. Shown with exposure 1.
pub fn diverging(d: f64) -> [f32; 3] {
    let t = (d / DIFFERENCE_SPAN).clamp(-1.0, 1.0) as f32;
    if t < 0.0 { [1.0 + t, 1.0 + 0.6 * t, 1.0] } else { [1.0, 1.0 - 0.75 * t, 1.0 - t] }
}

/// The relative difference of radiosity `value` from `against`, by luminance (0 where both are
/// dark).
pub fn relative_difference(value: [f32; 3], against: [f32; 3]) -> f64 {
    let (a, b) = (luminance(glam::Vec3::from(value).as_dvec3()), luminance(glam::Vec3::from(against).as_dvec3()));
    if b > 0.0 {
        a / b - 1.0
    } else if a > 0.0 {
        DIFFERENCE_SPAN
    } else {
        0.0
    }
}

/// A solve in the viewer.
pub struct Pane {
    pub label: String,
    /// Whether this pane solves with the viewer's groups (or with none).
    pub grouped: bool,
    pub settings: Settings,
    worker: Worker,
    pub patch_radiosity: Vec<[f32; 3]>,
    pub patch_unshot: Vec<[f32; 3]>,
    pub vertex_radiosity: Vec<[f32; 3]>,
    pub curve: Vec<Progress>,
    /// The error against the viewer's reference, when it has one: a point per update received
    /// (not per iteration: it is measured on what the UI holds).
    pub error_curve: Vec<(Progress, f64)>,
    /// The worst object's error at the same points, and the object's name at the last.
    pub worst_curve: Vec<(Progress, f64)>,
    pub worst_object: String,
    pub state: RunState,
    pub error: Option<String>,
    /// The values (patch radiosities, unshot radiosities and vertex radiosities) and bytes of
    /// the last update that changed any.
    pub update_size: Option<(usize, usize)>,
    dirty_patches: Vec<u32>,
    dirty_vertices: Vec<u32>,
    all_dirty: bool,
    pub shades: Vec<Shade>,
    pub view: Option<super::gpu::SceneView>,
}

impl Pane {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        label: &str,
        scene: &Arc<Scene>,
        bvh: &Arc<SceneBvh>,
        settings: Settings,
        groups: Groups,
        grouped: bool,
        running: bool,
        wake: impl Fn() + Send + 'static,
    ) -> Result<Pane, SettingsError> {
        let groups = if grouped { groups } else { Groups::none(scene) };
        let worker = Worker::spawn(scene.clone(), bvh.clone(), settings.clone(), groups, running, wake)?;
        Ok(Pane {
            label: label.to_owned(),
            grouped,
            settings,
            worker,
            patch_radiosity: vec![[0.0; 3]; scene.patches.len()],
            patch_unshot: vec![[0.0; 3]; scene.patches.len()],
            vertex_radiosity: vec![[0.0; 3]; scene.vertices.len()],
            curve: Vec::new(),
            error_curve: Vec::new(),
            worst_curve: Vec::new(),
            worst_object: String::new(),
            state: RunState::Paused,
            error: None,
            update_size: None,
            dirty_patches: Vec::new(),
            dirty_vertices: Vec::new(),
            all_dirty: true,
            shades: Vec::new(),
            view: None,
        })
    }

    pub fn send(&self, command: Command) {
        self.worker.send(command);
    }

    /// New settings, and the viewer's groups if this pane is grouped: the solve starts again.
    pub fn configure(&mut self, settings: Settings, groups: &Groups, scene: &Scene) {
        self.settings = settings.clone();
        let groups = if self.grouped { groups.clone() } else { Groups::none(scene) };
        self.send(Command::Configure { settings: Box::new(settings), groups: Box::new(groups) });
    }

    /// Applies every update waiting, oldest first; whether there was any.
    pub fn poll(&mut self) -> bool {
        let updates = self.worker.drain();
        let any = !updates.is_empty();
        for update in updates {
            self.apply(update);
        }
        any
    }

    /// The oldest update waiting, not yet applied.
    pub fn poll_one(&mut self) -> Option<Update> {
        self.worker.try_next()
    }

    pub fn apply(&mut self, update: Update) {
        if update.restarted {
            self.curve.clear();
            self.error_curve.clear();
            self.worst_curve.clear();
        }
        let values = update.patch_radiosity.len() + update.patch_unshot.len() + update.vertex_radiosity.len();
        if values > 0 {
            let bytes = values * std::mem::size_of::<(u32, [f32; 3])>()
                + update.progress.len() * std::mem::size_of::<Progress>();
            self.update_size = Some((values, bytes));
        }
        self.curve.extend(update.progress);
        for (p, value) in update.patch_radiosity {
            self.patch_radiosity[p as usize] = value;
            self.dirty_patches.push(p);
        }
        for (p, value) in update.patch_unshot {
            self.patch_unshot[p as usize] = value;
            self.dirty_patches.push(p);
        }
        for (v, value) in update.vertex_radiosity {
            self.vertex_radiosity[v as usize] = value;
            self.dirty_vertices.push(v);
        }
        self.state = update.state;
        if update.error.is_some() {
            self.error = update.error;
        }
    }

    /// Adds the error of the radiosities held now (with the ambient term) against `reference`,
    /// the scene's and its worst object's, to the error curves, if the solve moved since the
    /// last point.
    pub fn measure(&mut self, scene: &Scene, reference: &Reference) {
        let Some(last) = self.last() else { return };
        if self.error_curve.last().is_some_and(|(p, _)| p.iteration == last.iteration) {
            return;
        }
        let dvec = |c: &[f32; 3]| glam::Vec3::from(*c).as_dvec3();
        let radiosity: Vec<glam::DVec3> = self.patch_radiosity.iter().map(dvec).collect();
        let unshot: glam::DVec3 =
            self.patch_unshot.iter().zip(&scene.patches).map(|(u, p)| dvec(u) * p.area as f64).sum();
        let estimate = crate::solver::solution::estimate(scene, &radiosity, unshot);
        let comparison = compare(scene, &estimate, &reference.patch_radiosity);
        self.error_curve.push((last, comparison.scene.relative_rms));
        if let Some((name, worst)) = comparison.worst_object() {
            self.worst_curve.push((last, worst.relative_rms));
            name.clone_into(&mut self.worst_object);
        }
    }

    /// The newest point of the curve.
    pub fn last(&self) -> Option<Progress> {
        self.curve.last().copied()
    }

    /// Everything must be shaded again (the overlay or the shading changed).
    pub fn invalidate(&mut self) {
        self.all_dirty = true;
    }

    /// An exposure that maps the 95th percentile of patch luminance to white.
    pub fn auto_exposure(&self) -> f32 {
        let step = (self.patch_radiosity.len() / 4096).max(1);
        let mut values: Vec<f64> = self
            .patch_radiosity
            .iter()
            .step_by(step)
            .map(|c| luminance(glam::Vec3::from(*c).as_dvec3()))
            .filter(|&l| l > 0.0)
            .collect();
        if values.is_empty() {
            return 1.0;
        }
        values.sort_by(f64::total_cmp);
        let high = values[(values.len() * 95 / 100).min(values.len() - 1)];
        (1.0 / high) as f32
    }

    /// Recomputes the shades of the corners that changed and returns the runs of corners
    /// to upload, as (first corner, count). The difference view compares with `against`, a
    /// radiosity per patch (grey where there is none).
    pub fn reshade(
        &mut self,
        layout: &CornerLayout,
        shading: Shading,
        against: Option<&[[f32; 3]]>,
        overlay: &dyn Fn(u32) -> [f32; 4],
    ) -> Vec<(u32, u32)> {
        let count = layout.corner_count();
        if self.shades.len() != count {
            self.shades = vec![Shade::default(); count];
            self.all_dirty = true;
        }
        // The heat map is relative to the largest unshot value, which moves every iteration; the
        // difference, to the other solution, which moves on its own.
        let moved = !(self.dirty_patches.is_empty() && self.dirty_vertices.is_empty());
        if shading == Shading::Unshot && moved || shading == Shading::Difference {
            self.all_dirty = true;
        }
        let max_unshot = if shading == Shading::Unshot {
            self.patch_unshot.iter().map(|c| luminance(glam::Vec3::from(*c).as_dvec3())).fold(0.0, f64::max)
        } else {
            0.0
        };
        let shade = |c: usize| -> Shade {
            let (p, v) = layout.corners[c];
            let radiosity = match shading {
                Shading::Smooth => self.vertex_radiosity[v as usize],
                Shading::Flat => self.patch_radiosity[p as usize],
                Shading::Unshot => {
                    heat(luminance(glam::Vec3::from(self.patch_unshot[p as usize]).as_dvec3()), max_unshot)
                }
                Shading::Difference => match against {
                    Some(against) => {
                        diverging(relative_difference(self.patch_radiosity[p as usize], against[p as usize]))
                    }
                    None => [0.5; 3],
                },
            };
            Shade { radiosity, overlay: overlay(p) }
        };
        let mut corners: Vec<u32> = if self.all_dirty {
            (0..count as u32).collect()
        } else {
            let mut corners: Vec<u32> = self.dirty_patches.iter().flat_map(|&p| layout.patch_corners(p)).collect();
            corners.extend(self.dirty_vertices.iter().flat_map(|&v| layout.vertex_corners(v).iter().copied()));
            corners.sort_unstable();
            corners.dedup();
            corners
        };
        for &c in &corners {
            self.shades[c as usize] = shade(c as usize);
        }
        self.all_dirty = false;
        self.dirty_patches.clear();
        self.dirty_vertices.clear();
        // Contiguous runs, merging gaps of a few corners: fewer, slightly larger uploads.
        let mut runs: Vec<(u32, u32)> = Vec::new();
        for c in corners.drain(..) {
            match runs.last_mut() {
                Some((start, len)) if c <= *start + *len + 8 => *len = c - *start + 1,
                _ => runs.push((c, 1)),
            }
        }
        runs
    }
}

/// A heat colour for `value` of `max`, over four decades: dark blue, through red, to yellow.
/// Shown with exposure 1.
fn heat(value: f64, max: f64) -> [f32; 3] {
    if max <= 0.0 || value <= 0.0 {
        return [0.0, 0.0, 0.1];
    }
    let t = ((value / max).log10() / 4.0 + 1.0).clamp(0.0, 1.0) as f32;
    [(t * 2.0).min(1.0), (t * 2.0 - 1.0).max(0.0), 0.1 + 0.4 * (1.0 - t)]
}
