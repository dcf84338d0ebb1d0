//! The eframe application: panels for the solver, grouping, groups, display and statistics;
//! one view of the scene, or two side by side sharing the camera; picking and hovering.
//!
//! The frame never waits on a solver: each frame drains whatever updates have arrived,
//! reshades the corners that changed and draws.

use std::collections::BTreeSet;
use std::path::PathBuf;
use std::sync::Arc;

use egui::{Color32, Rect, Sense, Vec2};
use glam::Vec2 as GVec2;

use crate::analysis::reference::Reference;
use crate::scene::{PatchId, Scene};
use crate::solver::grouping::{DIRECTED_SOLID_ANGLE, TRACED_HITS};
use crate::solver::{Group, Groups, Mode, Overshoot, RayBudget, Settings, Threshold, Weighting};
use crate::trace::SceneBvh;

use super::camera::OrbitCamera;
use super::editing::{self, GroupEdit};
use super::gpu::{CornerLayout, DrawParams, SceneView};
use super::pane::{Pane, Shading};
use super::worker::{Command, Progress, RunState};

/// A line of the statistics panel: its name, and how a pane reads it.
type StatisticsRow<'a> = (&'a str, &'a dyn Fn(&Pane) -> String);

/// Where the viewer's groups come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum GroupSource {
    None,
    Objects,
    Auto,
    /// Edited by hand in the groups panel (or loaded from a file).
    Manual,
}

/// What happens to a running solve when the groups are edited.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum OnGroupEdit {
    Restart,
    Continue,
}

/// How the views are drawn.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Display {
    pub shading: Shading,
    pub auto_exposure: bool,
    pub exposure: f32,
    pub show_groups: bool,
    pub edges: bool,
}

impl Default for Display {
    fn default() -> Self {
        Display { shading: Shading::Smooth, auto_exposure: true, exposure: 1.0, show_groups: false, edges: false }
    }
}

/// What the user chose, kept between runs (eframe storage) for each scene.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Prefs {
    pub settings: Settings,
    pub source: GroupSource,
    /// The hand-edited groups (what `Manual` uses).
    pub manual: Vec<Group>,
    pub hidden_groups: BTreeSet<String>,
    pub groups_file: String,
    pub groups_unsaved: bool,
    pub on_edit: OnGroupEdit,
    pub display: Display,
    pub compare: bool,
    pub camera: OrbitCamera,
}

/// [`Prefs`] with the scene they belong to.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
struct Persisted {
    scene: String,
    patch_count: usize,
    prefs: Prefs,
}

const STORAGE_KEY: &str = "grouprad";

/// The viewer.
pub struct ViewerApp {
    pub scene: Arc<Scene>,
    bvh: Arc<SceneBvh>,
    layout: CornerLayout,
    pub prefs: Prefs,
    /// The groups in use, from `prefs.source`.
    pub groups: Groups,
    pub selection: BTreeSet<PatchId>,
    pub hovered: Option<PatchId>,
    pub panes: Vec<Pane>,
    pub message: Option<String>,
    new_group_name: String,
    plot_against_time: bool,
    drag_start: Option<egui::Pos2>,
    /// A drag on the view selects a rectangle (as with ctrl held) instead of orbiting.
    pub drag_selects: bool,
    /// In compare mode, the pane the solver panel sets (`None`: both).
    pub edit_target: Option<usize>,
    repaint: egui::Context,
    /// The last frame's time in the UI thread, for the statistics.
    pub frame_ms: f32,
    /// Mean time from one frame to the next (exponentially weighted), and when the last began.
    frame_interval_ms: f32,
    last_frame: Option<std::time::Instant>,
    /// Show wall times and rates in the statistics (off for pictures that must not vary).
    pub show_timings: bool,
    /// Where each pane's view was drawn last frame.
    pub view_rects: Vec<Rect>,
    /// A converged solution to measure the panes against, with where it came from.
    pub reference: Option<(Arc<Reference>, String)>,
}

impl ViewerApp {
    /// The viewer on `scene`, with `groups` if given (else what was stored for this scene, or
    /// none), paused or running.
    pub fn new(
        ctx: &egui::Context,
        storage: Option<&dyn eframe::Storage>,
        scene: Arc<Scene>,
        groups: Option<Groups>,
        running: bool,
    ) -> ViewerApp {
        let bvh = Arc::new(SceneBvh::build(&scene));
        let stored: Option<Persisted> = storage
            .and_then(|s| eframe::get_value::<Persisted>(s, STORAGE_KEY))
            .filter(|p| p.scene == scene.name && p.patch_count == scene.patches.len());
        let prefs = stored.map(|p| p.prefs).unwrap_or_else(|| Prefs {
            settings: viewer_settings(),
            source: GroupSource::None,
            manual: Vec::new(),
            hidden_groups: BTreeSet::new(),
            groups_file: format!("{}-groups.json", scene.name),
            groups_unsaved: false,
            on_edit: OnGroupEdit::Restart,
            display: Display::default(),
            compare: false,
            camera: OrbitCamera::from_camera(&scene.camera, &scene.bounds()),
        });
        let mut app = ViewerApp {
            layout: CornerLayout::new(&scene),
            prefs,
            groups: Groups::none(&scene),
            selection: BTreeSet::new(),
            hovered: None,
            panes: Vec::new(),
            message: None,
            new_group_name: String::new(),
            plot_against_time: false,
            drag_start: None,
            drag_selects: false,
            edit_target: None,
            repaint: ctx.clone(),
            frame_ms: 0.0,
            frame_interval_ms: 0.0,
            last_frame: None,
            show_timings: true,
            view_rects: Vec::new(),
            reference: None,
            bvh,
            scene,
        };
        if let Some(groups) = groups {
            app.prefs.manual = groups.groups().to_vec();
            app.prefs.source = GroupSource::Manual;
        }
        app.groups = app.build_groups();
        app.start_panes(running);
        app
    }

    /// The groups `source` gives. Hand-edited groups that no longer fit the scene (they were
    /// checked when made) fall back to none, with a message.
    fn build_groups(&mut self) -> Groups {
        let named = |source: crate::run::GroupSource| source.groups(&self.scene).expect("reads no file");
        match self.prefs.source {
            GroupSource::None => named(crate::run::GroupSource::None),
            GroupSource::Objects => named(crate::run::GroupSource::Objects),
            GroupSource::Auto => named(crate::run::GroupSource::Auto),
            GroupSource::Manual => match Groups::new(&self.scene, self.prefs.manual.clone()) {
                Ok(groups) => groups,
                Err(e) => {
                    self.message = Some(format!("groups: {e}"));
                    Groups::none(&self.scene)
                }
            },
        }
    }

    /// Settings the solver accepts for these groups: directed grouping takes a solid angle,
    /// and directed shooting one pass.
    fn effective_settings(&self) -> Settings {
        let mut settings = self.prefs.settings.clone().with_mode(self.prefs.settings.mode);
        if settings.mode == Mode::Directed {
            settings.passes = Some(1);
            settings.target_error = None;
        }
        settings
    }

    fn start_panes(&mut self, running: bool) {
        self.panes.clear();
        let layouts: &[(&str, bool)] =
            if self.prefs.compare { &[("grouped", true), ("ungrouped", false)] } else { &[("", true)] };
        for &(label, grouped) in layouts {
            let ctx = self.repaint.clone();
            let pane = Pane::new(
                label,
                &self.scene,
                &self.bvh,
                self.effective_settings(),
                self.groups.clone(),
                grouped,
                running,
                move || ctx.request_repaint(),
            );
            match pane {
                Ok(pane) => self.panes.push(pane),
                Err(e) => self.message = Some(e.to_string()),
            }
        }
    }

    /// Sends the settings to every pane: their solves start again.
    pub fn apply_settings(&mut self) {
        let settings = self.effective_settings();
        if let Err(e) = settings.validate() {
            self.message = Some(e.to_string());
            return;
        }
        for (i, pane) in self.panes.iter_mut().enumerate() {
            if self.edit_target.is_none_or(|t| t == i) {
                pane.configure(settings.clone(), &self.groups, &self.scene);
            }
        }
    }

    /// After the groups changed: restart or continue, as the user chose.
    pub fn apply_groups(&mut self) {
        self.groups = self.build_groups();
        match self.prefs.on_edit {
            OnGroupEdit::Restart => {
                for pane in &mut self.panes {
                    pane.configure(pane.settings.clone(), &self.groups, &self.scene);
                }
            }
            OnGroupEdit::Continue => {
                for pane in self.panes.iter().filter(|p| p.grouped) {
                    pane.send(Command::SetGroups(Box::new(self.groups.clone())));
                }
            }
        }
        for pane in &mut self.panes {
            pane.invalidate();
        }
    }

    pub fn send_all(&self, command: Command) {
        for pane in &self.panes {
            pane.send(command.clone());
        }
    }

    /// Applies `edit` to the hand-made groups (starting them from the groups in use, if
    /// those came from elsewhere) and uses them; a refused edit changes nothing and says why.
    pub fn edit(&mut self, edit: GroupEdit) {
        let (new, rename) = (matches!(edit, GroupEdit::New(_)), matches!(edit, GroupEdit::Rename(..)));
        let mut manual = match self.prefs.source {
            GroupSource::Manual => self.prefs.manual.clone(),
            _ => self.groups.groups().to_vec(),
        };
        if let Err(why) = editing::apply(&mut manual, &self.selection, edit) {
            self.message = Some(why);
            return;
        }
        self.prefs.manual = manual;
        self.prefs.source = GroupSource::Manual;
        self.prefs.groups_unsaved = true;
        if new {
            // The new group shows in its colour, not as the selection.
            self.selection.clear();
        }
        if rename {
            self.groups = self.build_groups();
        } else {
            self.apply_groups();
        }
    }

    pub fn save_groups(&mut self) {
        let path = PathBuf::from(&self.prefs.groups_file);
        match self.groups.save(&path, &self.scene) {
            Ok(()) => {
                self.prefs.groups_unsaved = false;
                self.message = Some(format!("saved {} groups to {}", self.groups.len(), path.display()));
            }
            Err(e) => self.message = Some(format!("{}: cannot write: {e}", path.display())),
        }
    }

    pub fn load_groups(&mut self) {
        let path = PathBuf::from(&self.prefs.groups_file);
        match Groups::load(&path, &self.scene) {
            Ok(groups) => {
                self.prefs.manual = groups.groups().to_vec();
                self.prefs.source = GroupSource::Manual;
                self.prefs.groups_unsaved = false;
                self.message = Some(format!("loaded {} groups from {}", groups.len(), path.display()));
                self.apply_groups();
            }
            Err(e) => self.message = Some(e.to_string()),
        }
    }

    /// The patch seen through `uv` (in `[0, 1]^2` of a view `aspect` wide per unit high).
    pub fn pick(&self, uv: GVec2, aspect: f32) -> Option<PatchId> {
        let (origin, direction) = self.prefs.camera.ray(uv, aspect);
        self.bvh.closest_hit(origin, direction).map(|hit| hit.patch)
    }

    /// Every patch whose centre is inside the rectangle `a..b` (view fractions) and seen there.
    fn pick_rectangle(&self, a: GVec2, b: GVec2, aspect: f32) -> Vec<PatchId> {
        let (lo, hi) = (a.min(b), a.max(b));
        let view_projection = self.prefs.camera.view_projection(aspect);
        let eye = self.prefs.camera.eye();
        self.scene
            .patch_ids()
            .filter(|&p| {
                let centre = self.scene.patch(p).centroid;
                let clip = view_projection * centre.extend(1.0);
                if clip.w <= 0.0 {
                    return false;
                }
                let uv = GVec2::new(clip.x / clip.w * 0.5 + 0.5, 0.5 - clip.y / clip.w * 0.5);
                if uv.cmplt(lo).any() || uv.cmpgt(hi).any() {
                    return false;
                }
                let direction = (centre - eye).normalize_or_zero();
                self.bvh.closest_hit(eye, direction).is_some_and(|hit| hit.patch == p)
            })
            .collect()
    }

    /// The overlay colour of a patch: selection, hover, then its group's colour.
    fn overlay(&self) -> impl Fn(u32) -> [f32; 4] + '_ {
        move |p: u32| {
            let id = PatchId(p);
            if self.selection.contains(&id) {
                return [1.0, 0.85, 0.1, 0.65];
            }
            if self.hovered == Some(id) {
                return [1.0, 1.0, 1.0, 0.35];
            }
            if self.prefs.display.show_groups
                && let Some(g) = self.groups.of(id)
                && !self.prefs.hidden_groups.contains(&self.groups.group(g).name)
            {
                let c = group_colour(g.index());
                return [c.r() as f32 / 255.0, c.g() as f32 / 255.0, c.b() as f32 / 255.0, 0.55];
            }
            [0.0; 4]
        }
    }

    fn invalidate_views(&mut self) {
        for pane in &mut self.panes {
            pane.invalidate();
        }
    }
}

/// A distinct colour for group `i` (hues a golden angle apart).
pub fn group_colour(i: usize) -> Color32 {
    let hue = (i as f32 * 0.618_034).fract();
    egui::ecolor::Hsva::new(hue, 0.75, 0.95, 1.0).into()
}

impl eframe::App for ViewerApp {
    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        let started = std::time::Instant::now();
        if let Some(last) = self.last_frame {
            let interval = (started - last).as_secs_f32() * 1000.0;
            self.frame_interval_ms += 0.1 * (interval - self.frame_interval_ms);
        }
        self.last_frame = Some(started);
        for pane in &mut self.panes {
            if pane.poll()
                && let Some((reference, _)) = &self.reference
            {
                pane.measure(&self.scene, reference);
            }
        }
        let ctx = ui.ctx().clone();
        if ctx.input(|i| i.key_pressed(egui::Key::Space)) && !ctx.egui_wants_keyboard_input() {
            let running = self.panes.iter().any(|p| p.state == RunState::Running);
            self.send_all(if running { Command::Pause } else { Command::Play });
        }
        egui::Panel::left("controls").default_size(300.0).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| self.controls(ui));
        });
        egui::CentralPanel::default().show(ui, |ui| self.views(ui, frame));
        self.frame_ms = started.elapsed().as_secs_f32() * 1000.0;
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        let persisted = Persisted {
            scene: self.scene.name.clone(),
            patch_count: self.scene.patches.len(),
            prefs: self.prefs.clone(),
        };
        eframe::set_value(storage, STORAGE_KEY, &persisted);
    }
}

impl ViewerApp {
    fn controls(&mut self, ui: &mut egui::Ui) {
        if let Some(message) = self.message.clone() {
            ui.horizontal(|ui| {
                ui.colored_label(Color32::from_rgb(240, 200, 90), message);
                if ui.small_button("x").clicked() {
                    self.message = None;
                }
            });
        }
        egui::CollapsingHeader::new("Solver").default_open(true).show(ui, |ui| self.solver_panel(ui));
        egui::CollapsingHeader::new("Grouping").default_open(true).show(ui, |ui| self.grouping_panel(ui));
        egui::CollapsingHeader::new("Groups").default_open(true).show(ui, |ui| self.groups_panel(ui));
        egui::CollapsingHeader::new("Display").default_open(true).show(ui, |ui| self.display_panel(ui));
        egui::CollapsingHeader::new("Statistics").default_open(true).show(ui, |ui| self.statistics_panel(ui));
    }

    fn solver_panel(&mut self, ui: &mut egui::Ui) {
        let mut changed = false;
        if self.panes.len() > 1 {
            ui.horizontal(|ui| {
                ui.label("settings of");
                let mut target = self.edit_target;
                ui.radio_value(&mut target, None, "both");
                for (i, pane) in self.panes.iter().enumerate() {
                    ui.radio_value(&mut target, Some(i), pane.label.as_str());
                }
                if target != self.edit_target {
                    self.edit_target = target;
                    // Show the settings of the pane now edited.
                    if let Some(i) = target {
                        self.prefs.settings = self.panes[i].settings.clone();
                    }
                }
            });
        }
        ui.horizontal(|ui| {
            changed |= ui.radio_value(&mut self.prefs.settings.mode, Mode::Undirected, "Undirected").changed();
            changed |= ui.radio_value(&mut self.prefs.settings.mode, Mode::Directed, "Directed").changed();
        });
        egui::Grid::new("solver").num_columns(2).show(ui, |ui| {
            let s = &mut self.prefs.settings;
            let mut row = |ui: &mut egui::Ui, name: &str, widget: &mut dyn FnMut(&mut egui::Ui) -> egui::Response| {
                let label = ui.label(name);
                changed |= widget(ui).labelled_by(label.id).changed();
                ui.end_row();
            };
            row(ui, "rays per shot", &mut |ui| {
                ui.add(egui::DragValue::new(&mut s.rays_per_shot).range(1..=100_000_000).speed(100))
            });
            row(ui, "rays by power", &mut |ui| {
                let mut by_power = s.ray_budget == RayBudget::ByPower;
                let response = ui
                    .checkbox(&mut by_power, "")
                    .on_hover_text("rays in proportion to a shot's power: the rays above for all the emitted power");
                s.ray_budget = if by_power { RayBudget::ByPower } else { RayBudget::PerShot };
                response
            });
            row(ui, "passes without end", &mut |ui| {
                let mut anytime = s.passes.is_none();
                let response = ui.checkbox(&mut anytime, "").on_hover_text(
                    "undirected: when a pass has converged, solve another and show the passes' mean, for as long as it runs",
                );
                s.passes = if anytime { None } else { Some(1) };
                response
            });
            row(ui, "delta areas", &mut |ui| ui.add(egui::DragValue::new(&mut s.delta_areas).range(1..=1024)));
            row(ui, "overshoot", &mut |ui| {
                ui.horizontal(|ui| {
                    [Overshoot::Auto, Overshoot::On, Overshoot::Off]
                        .map(|o| ui.radio_value(&mut s.overshoot, o, o.name()))
                        .into_iter()
                        .reduce(|a, b| a | b)
                        .expect("three buttons")
                        .on_hover_text(
                            "directed: every shooter also shoots what the ambient term says it will still receive; far fewer shots in bright rooms, worse in a solve of fewer shots than patches; auto: where the mean reflectance is at least 0.8",
                        )
                })
                .inner
            });
            row(ui, "group visibility rays", &mut |ui| {
                ui.add(egui::DragValue::new(&mut s.grouping.group_rays).range(1..=64))
            });
            row(ui, "stop at unshot (eps)", &mut |ui| {
                ui.add(egui::Slider::new(&mut s.eps, 1e-5..=0.5).logarithmic(true).show_value(false))
            });
            row(ui, "seed", &mut |ui| ui.add(egui::DragValue::new(&mut s.seed)));
        });
        let eps = self.prefs.settings.eps * 100.0;
        ui.label(match self.prefs.settings.passes {
            None if self.prefs.settings.mode == Mode::Undirected => format!("each pass ends at {eps:.3} % unshot"),
            _ => format!("stops at {eps:.3} % unshot"),
        });
        if changed {
            self.apply_settings();
        }
        ui.horizontal(|ui| {
            if ui.button("Play").clicked() {
                self.send_all(Command::Play);
            }
            if ui.button("Pause").clicked() {
                self.send_all(Command::Pause);
            }
            if ui.button("Step").clicked() {
                self.send_all(Command::Step);
            }
            if ui.button("Reset").clicked() {
                self.send_all(Command::Reset);
            }
        });
        let mut compare = self.prefs.compare;
        if ui.checkbox(&mut compare, "Compare grouped with ungrouped").changed() {
            self.prefs.compare = compare;
            self.edit_target = None;
            let running = self.panes.iter().any(|p| p.state == RunState::Running);
            self.start_panes(running);
        }
    }

    fn grouping_panel(&mut self, ui: &mut egui::Ui) {
        let before = self.prefs.source;
        ui.horizontal(|ui| {
            ui.radio_value(&mut self.prefs.source, GroupSource::None, "None");
            ui.radio_value(&mut self.prefs.source, GroupSource::Objects, "Objects");
            ui.radio_value(&mut self.prefs.source, GroupSource::Auto, "Auto");
            ui.radio_value(&mut self.prefs.source, GroupSource::Manual, "Manual");
        });
        let mut changed = false;
        let g = &mut self.prefs.settings.grouping;
        changed |= ui.checkbox(&mut g.adaptive, "Adaptive (the threshold below decides what acts whole)").changed();
        ui.horizontal(|ui| {
            let directed = self.prefs.settings.mode == Mode::Directed;
            let kinds = [
                (Threshold::SolidAngle(DIRECTED_SOLID_ANGLE), "solid angle"),
                (Threshold::ExpectedHits(10.0), "expected hits"),
                (Threshold::TracedHits(TRACED_HITS), "traced hits"),
            ];
            for (kind, name) in kinds {
                let on = std::mem::discriminant(&g.threshold) == std::mem::discriminant(&kind);
                let enabled = !directed || !kind.undirected_only();
                if ui.add_enabled(enabled, egui::RadioButton::new(on, name)).clicked() && !on {
                    g.threshold = kind;
                    changed = true;
                }
            }
        });
        let (value, range) = match &mut g.threshold {
            Threshold::SolidAngle(omega) => (omega, 1e-6..=1.0),
            Threshold::ExpectedHits(hits) => (hits, 0.1..=1000.0),
            Threshold::TracedHits(hits) => (hits, 0.01..=100.0),
        };
        changed |=
            ui.add(egui::Slider::new(value, range).logarithmic(true).show_value(false).text("threshold")).changed();
        ui.label(match g.threshold {
            Threshold::SolidAngle(omega) => format!("{omega:.2e} sr"),
            Threshold::ExpectedHits(hits) => format!("{hits:.1} expected hits"),
            Threshold::TracedHits(hits) => format!("groups hit {hits:.2} times a member act whole"),
        });
        egui::ComboBox::from_label("weighting").selected_text(g.weighting.name()).show_ui(ui, |ui| {
            for w in [Weighting::Visible, Weighting::Sum, Weighting::Paper] {
                changed |= ui.selectable_value(&mut g.weighting, w, w.name()).changed();
            }
        });
        if self.prefs.source != before {
            self.groups = self.build_groups();
            self.invalidate_views();
            changed = true;
        }
        if changed {
            self.apply_settings();
        }
    }

    fn groups_panel(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.label(format!("{} selected", self.selection.len()));
            ui.checkbox(&mut self.drag_selects, "drag selects");
            if ui.button("Clear").clicked() {
                self.selection.clear();
                self.invalidate_views();
            }
        });
        ui.horizontal(|ui| {
            let label = ui.label("name");
            ui.add(egui::TextEdit::singleline(&mut self.new_group_name).desired_width(90.0)).labelled_by(label.id);
            if ui.button("New group from selection").clicked() {
                let name = std::mem::take(&mut self.new_group_name);
                self.edit(GroupEdit::New(name));
            }
        });
        ui.horizontal(|ui| {
            ui.label("on edit");
            ui.radio_value(&mut self.prefs.on_edit, OnGroupEdit::Restart, "restart");
            ui.radio_value(&mut self.prefs.on_edit, OnGroupEdit::Continue, "continue");
        });
        let names: Vec<(String, usize)> =
            self.groups.groups().iter().map(|g| (g.name.clone(), g.patches.len())).collect();
        let mut action: Option<GroupEdit> = None;
        egui::Grid::new("groups").num_columns(4).show(ui, |ui| {
            for (i, (name, count)) in names.iter().enumerate() {
                let number = ui.horizontal(|ui| {
                    let (rect, _) = ui.allocate_exact_size(Vec2::splat(12.0), Sense::hover());
                    ui.painter().rect_filled(rect, 2.0, group_colour(i));
                    ui.label(format!("{}", i + 1))
                });
                let number = number.inner;
                let mut visible = !self.prefs.hidden_groups.contains(name);
                if ui.checkbox(&mut visible, "").on_hover_text("show its colour").labelled_by(number.id).changed() {
                    if visible {
                        self.prefs.hidden_groups.remove(name);
                    } else {
                        self.prefs.hidden_groups.insert(name.clone());
                    }
                    self.invalidate_views();
                }
                let mut edited = name.clone();
                let edit = ui.add(egui::TextEdit::singleline(&mut edited).desired_width(120.0)).labelled_by(number.id);
                if edit.lost_focus() && edited != *name {
                    action = Some(GroupEdit::Rename(i, edited));
                }
                ui.label(format!("{count}"));
                ui.horizontal(|ui| {
                    if ui.small_button("+").on_hover_text("add the selection").clicked() {
                        action = Some(GroupEdit::Add(i));
                    }
                    if ui.small_button("-").on_hover_text("remove the selection").clicked() {
                        action = Some(GroupEdit::Remove(i));
                    }
                    if ui.small_button("delete").clicked() {
                        action = Some(GroupEdit::Delete(i));
                    }
                });
                ui.end_row();
            }
        });
        if let Some(edit) = action {
            self.edit(edit);
        }
        ui.horizontal(|ui| {
            let label = ui.label("file");
            ui.add(egui::TextEdit::singleline(&mut self.prefs.groups_file).desired_width(150.0)).labelled_by(label.id);
            if ui.button("Save").clicked() {
                self.save_groups();
            }
            if ui.button("Load").clicked() {
                self.load_groups();
            }
        });
        if self.prefs.groups_unsaved {
            ui.colored_label(Color32::from_rgb(240, 200, 90), "unsaved group edits (kept until saved)");
        }
    }

    fn display_panel(&mut self, ui: &mut egui::Ui) {
        let before = self.prefs.display.clone();
        ui.horizontal(|ui| {
            ui.radio_value(&mut self.prefs.display.shading, Shading::Smooth, "smooth");
            ui.radio_value(&mut self.prefs.display.shading, Shading::Flat, "flat");
            ui.radio_value(&mut self.prefs.display.shading, Shading::Unshot, "unshot");
        });
        ui.horizontal(|ui| {
            ui.checkbox(&mut self.prefs.display.auto_exposure, "auto exposure");
            ui.add_enabled(
                !self.prefs.display.auto_exposure,
                egui::Slider::new(&mut self.prefs.display.exposure, 1e-3..=1e3).logarithmic(true).text("exposure"),
            );
        });
        ui.checkbox(&mut self.prefs.display.show_groups, "group colours");
        ui.checkbox(&mut self.prefs.display.edges, "patch edges");
        ui.horizontal(|ui| {
            if ui.button("Fit").clicked() {
                self.prefs.camera.fit(&self.scene.bounds());
            }
            if ui.button("Scene camera").clicked() {
                self.prefs.camera = OrbitCamera::from_camera(&self.scene.camera, &self.scene.bounds());
            }
        });
        if self.prefs.display.shading != before.shading || self.prefs.display.show_groups != before.show_groups {
            self.invalidate_views();
        }
    }

    fn statistics_panel(&mut self, ui: &mut egui::Ui) {
        egui::Grid::new("statistics").num_columns(self.panes.len() + 1).show(ui, |ui| {
            ui.label("");
            for pane in &self.panes {
                ui.strong(if pane.label.is_empty() { "solve" } else { &pane.label });
            }
            ui.end_row();
            let rows: [StatisticsRow; 9] = [
                ("mode", &|p| match p.settings.mode {
                    Mode::Undirected => format!("undirected, {}", p.settings.rays_description()),
                    Mode::Directed => format!("directed, {} delta areas", p.settings.delta_areas),
                }),
                ("state", &|p| format!("{:?}", p.state).to_lowercase()),
                ("iteration", &|p| p.last().map_or("0".into(), |l| l.iteration.to_string())),
                ("rays", &|p| p.last().map_or("0".into(), |l| format!("{:.3} M", l.rays as f64 / 1e6))),
                ("unshot", &|p| p.last().map_or("100 %".into(), |l| format!("{:.3} %", l.unshot_fraction * 100.0))),
                ("pass", &|p| match p.last() {
                    Some(Progress { pass, standard_error: Some(e), .. }) => {
                        format!("{pass}, mean ± {:.2} %", e * 100.0)
                    }
                    Some(l) => l.pass.to_string(),
                    None => "1".into(),
                }),
                ("rays/s", &|p| {
                    p.last().map_or("-".into(), |l| format!("{:.2} M", l.rays as f64 / l.seconds.max(1e-9) / 1e6))
                }),
                ("time", &|p| p.last().map_or("0 s".into(), |l| format!("{:.2} s", l.seconds))),
                ("error", &|p| p.error_curve.last().map_or("-".into(), |(_, e)| format!("{:.3} %", e * 100.0))),
            ];
            for (name, value) in rows {
                if !self.show_timings && matches!(name, "rays/s" | "time")
                    || self.reference.is_none() && name == "error"
                {
                    continue;
                }
                ui.label(name);
                for pane in &self.panes {
                    ui.label(value(pane));
                }
                ui.end_row();
            }
        });
        for pane in &self.panes {
            if let Some(e) = &pane.error {
                ui.colored_label(Color32::from_rgb(240, 120, 90), e);
            }
        }
        if self.show_timings {
            ui.label(format!(
                "frame: {:.1} ms in the UI thread, one every {:.1} ms",
                self.frame_ms, self.frame_interval_ms
            ));
        }
        match &self.reference {
            Some((_, source)) => ui.label(format!("error: RMS relative to the reference {source}")),
            None => ui
                .label(format!("no reference: `grouprad reference {}` makes one", self.scene.name))
                .on_hover_text("the viewer loads the kept reference of the scene when it opens"),
        };
        ui.horizontal(|ui| {
            ui.label("against");
            ui.radio_value(&mut self.plot_against_time, false, "iteration");
            ui.radio_value(&mut self.plot_against_time, true, "time (s)");
        });
        let against_time = self.plot_against_time && self.show_timings;
        egui_plot::Plot::new("convergence")
            .height(180.0)
            .legend(egui_plot::Legend::default())
            .y_axis_label(if self.reference.is_some() { "log10 unshot, error" } else { "log10 unshot" })
            .show(ui, |plot| {
                let x = |p: &Progress| if against_time { p.seconds } else { p.iteration as f64 };
                for (i, pane) in self.panes.iter().enumerate() {
                    let points: Vec<[f64; 2]> = pane
                        .curve
                        .iter()
                        .filter(|p| p.unshot_fraction > 0.0)
                        .map(|p| [x(p), p.unshot_fraction.log10()])
                        .collect();
                    let name = if pane.label.is_empty() { "solve".to_owned() } else { pane.label.clone() };
                    let colour = group_colour(i + 3);
                    if self.reference.is_some() {
                        let errors: Vec<[f64; 2]> =
                            pane.error_curve.iter().filter(|(_, e)| *e > 0.0).map(|(p, e)| [x(p), e.log10()]).collect();
                        plot.line(
                            egui_plot::Line::new(format!("{name} error"), errors)
                                .color(colour)
                                .style(egui_plot::LineStyle::dashed_loose()),
                        );
                    }
                    plot.line(egui_plot::Line::new(format!("{name} unshot"), points).color(colour));
                }
            });
    }

    fn views(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        let Some(render_state) = frame.wgpu_render_state().cloned() else {
            ui.label("no wgpu device: the viewer needs the wgpu backend");
            return;
        };
        let count = self.panes.len().max(1);
        let available = ui.available_size();
        let gap = 6.0;
        let width = ((available.x - gap * (count - 1) as f32) / count as f32).max(16.0);
        let size = Vec2::new(width, available.y.max(16.0));
        let aspect = size.x / size.y;
        let pixels_per_point = ui.ctx().pixels_per_point();
        let pixel_size = [(size.x * pixels_per_point) as u32, (size.y * pixels_per_point) as u32];
        let exposure = match (self.prefs.display.shading, self.prefs.display.auto_exposure) {
            (Shading::Unshot, _) => 1.0,
            (_, true) => self.panes.first().map_or(1.0, |p| p.auto_exposure()),
            (_, false) => self.prefs.display.exposure,
        };
        if self.prefs.display.auto_exposure {
            self.prefs.display.exposure = exposure;
        }
        let params = DrawParams {
            view_projection: self.prefs.camera.view_projection(aspect),
            exposure,
            edges: self.prefs.display.edges,
            overlay_strength: 1.0,
        };
        // The panes are taken out for the frame, so the overlay can read the rest of the app.
        let mut panes = std::mem::take(&mut self.panes);
        let mut responses = Vec::new();
        ui.horizontal(|ui| {
            for pane in &mut panes {
                let overlay = self.overlay();
                let runs = pane.reshade(&self.layout, self.prefs.display.shading, &overlay);
                let view = pane.view.get_or_insert_with(|| SceneView::new(&render_state.device, &self.layout));
                for (start, len) in runs {
                    view.upload(&render_state.queue, start, &pane.shades[start as usize..(start + len) as usize]);
                }
                let texture = view.draw(&render_state, pixel_size, &params);
                let response = ui
                    .add(egui::Image::new(egui::load::SizedTexture::new(texture, size)).sense(Sense::click_and_drag()));
                if !pane.label.is_empty() {
                    ui.painter().text(
                        response.rect.left_top() + Vec2::new(8.0, 6.0),
                        egui::Align2::LEFT_TOP,
                        &pane.label,
                        egui::FontId::proportional(14.0),
                        Color32::WHITE,
                    );
                }
                responses.push(response);
            }
        });
        self.panes = panes;
        self.view_rects = responses.iter().map(|r| r.rect).collect();
        for (i, response) in responses.into_iter().enumerate() {
            self.interact(ui, &response, aspect, i);
        }
    }

    /// Camera, picking and hovering on one view.
    fn interact(&mut self, ui: &egui::Ui, response: &egui::Response, aspect: f32, pane: usize) {
        let rect = response.rect;
        let to_uv = |p: egui::Pos2| GVec2::new((p.x - rect.left()) / rect.width(), (p.y - rect.top()) / rect.height());
        let (shift, ctrl) = ui.input(|i| (i.modifiers.shift, i.modifiers.command));
        let selecting = ctrl || self.drag_selects;
        let delta = response.drag_delta();
        if response.drag_started_by(egui::PointerButton::Primary) && selecting {
            self.drag_start = response.interact_pointer_pos();
        }
        if let Some(start) = self.drag_start {
            if let Some(now) = response.interact_pointer_pos() {
                let r = Rect::from_two_pos(start, now);
                ui.painter().rect_stroke(r, 0.0, (1.0, Color32::YELLOW), egui::StrokeKind::Middle);
            }
            if response.drag_stopped() {
                if let Some(end) = response.interact_pointer_pos() {
                    let picked = self.pick_rectangle(to_uv(start), to_uv(end), aspect);
                    if !shift {
                        self.selection.clear();
                    }
                    self.selection.extend(picked);
                    self.invalidate_views();
                }
                self.drag_start = None;
            }
        } else if response.dragged_by(egui::PointerButton::Primary) && !selecting {
            self.prefs.camera.orbit(GVec2::new(delta.x, delta.y));
        } else if response.dragged_by(egui::PointerButton::Secondary)
            || response.dragged_by(egui::PointerButton::Middle)
        {
            self.prefs.camera.pan(GVec2::new(delta.x, delta.y), rect.height());
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                self.prefs.camera.zoom(scroll / 50.0);
            }
        }
        if response.clicked()
            && let Some(pos) = response.interact_pointer_pos()
        {
            let picked = self.pick(to_uv(pos), aspect);
            if !shift {
                self.selection.clear();
            }
            if let Some(p) = picked
                && !self.selection.remove(&p)
            {
                self.selection.insert(p);
            }
            self.invalidate_views();
        }
        let hovered = response.hover_pos().and_then(|pos| self.pick(to_uv(pos), aspect));
        if hovered != self.hovered {
            self.hovered = hovered;
            self.invalidate_views();
        }
        if let Some(p) = hovered {
            let patch = self.scene.patch(p);
            let b = self.panes.get(pane).map_or([0.0; 3], |pane| pane.patch_radiosity[p.index()]);
            let group = self.groups.of(p).map_or("none".to_owned(), |g| self.groups.group(g).name.clone());
            response.clone().on_hover_text_at_pointer(format!(
                "patch {}\nobject {}\narea {:.3e} m²\nreflectance {:.2} {:.2} {:.2}\nradiosity {:.4} {:.4} {:.4} W/m²\ngroup {group}",
                p.0,
                self.scene.object(patch.object).name,
                patch.area,
                patch.reflectance.x,
                patch.reflectance.y,
                patch.reflectance.z,
                b[0],
                b[1],
                b[2],
            ));
        }
    }
}

/// What the viewer solves with until the user changes it: undirected, rays by power, and
/// passes without end, so the picture keeps getting better for as long as it runs.
fn viewer_settings() -> Settings {
    Settings { passes: None, ..Settings::by_power() }
}
