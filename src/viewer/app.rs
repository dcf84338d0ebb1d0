//! The eframe application: the panes (one solve, or two side by side sharing the camera), the
//! side panels' actions, picking, hovering and the keys. Its parts: `difference`, what the
//! difference view compares each pane with, and its key; `opening`, scenes opened from the
//! window and the light shown baked to a file.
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
use crate::solver::{Groups, Mode, Settings};
use crate::trace::SceneBvh;

use super::Opener;
use super::camera::OrbitCamera;
use super::editing::{self, GroupEdit};
use super::gpu::{CornerLayout, DrawParams, SceneRenderer, SceneView};
use super::pane::{Pane, Shading};
use super::panels::{Action, Panels, StatisticsView, group_colour};
use super::prefs::{Display, GroupChoice, OnGroupEdit, Prefs};
use super::worker::{Command, RunState};

mod difference;
mod opening;

use difference::legend;

/// [`Prefs`] with the scene they belong to.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
struct Persisted {
    scene: String,
    patch_count: usize,
    prefs: Prefs,
}

const STORAGE_KEY: &str = "grouprad";
/// Where the scenes opened lately are kept, newest first.
const RECENT_KEY: &str = "grouprad-recent";
/// How many of them.
const RECENT: usize = 8;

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
    pub panels: Panels,
    /// Where a rectangle selection began.
    drag_start: Option<egui::Pos2>,
    /// What draws the views, made on the first frame with a device.
    renderer: Option<SceneRenderer>,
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
    /// Opens the scenes asked for from the window (none: the window opens no other scene).
    pub opener: Option<Opener>,
    /// The scene being opened.
    opening: Option<opening::Opening>,
    /// The scene shown is only a preview of the one being opened first (its coarse mesh): its
    /// panes stay paused and its preferences are not kept.
    preview: bool,
    /// The scenes opened lately, newest first.
    pub recent: Vec<String>,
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
        // A scene opened for the first time shows the point of the tool at once: automatic
        // groups beside none, each measured against the reference where one is kept. A large
        // one opens in one pane without groups, the fastest measured, so that the window stays
        // responsive on the cores two solves would share with the software renderer.
        let compare = scene.patches.len() <= COMPARED_AT_FIRST_OPEN;
        let mut prefs = stored.map(|p| p.prefs).unwrap_or_else(|| Prefs {
            settings: viewer_settings(),
            source: if compare { GroupChoice::Auto } else { GroupChoice::None },
            manual: Vec::new(),
            hidden_groups: BTreeSet::new(),
            groups_file: format!("{}-groups.json", scene.name),
            groups_unsaved: false,
            on_edit: OnGroupEdit::Restart,
            display: Display::default(),
            compare,
            camera: OrbitCamera::from_camera(&scene.camera, &scene.bounds()),
        });
        // Kept by an earlier version, the settings may name a rule their mode cannot use: the
        // panels show what the solve will use. They may also hold no delta areas of the panel's
        // shot of its own, the default of its time, which the viewer has no control for: such
        // settings take today's.
        prefs.settings = prefs.settings.clone().with_mode(prefs.settings.mode);
        prefs.settings.emitter_delta_areas =
            prefs.settings.emitter_delta_areas.or(viewer_settings().emitter_delta_areas);
        let mut app = ViewerApp {
            layout: CornerLayout::new(&scene),
            prefs,
            groups: Groups::none(&scene),
            selection: BTreeSet::new(),
            hovered: None,
            panes: Vec::new(),
            message: None,
            panels: Panels::default(),
            drag_start: None,
            renderer: None,
            repaint: ctx.clone(),
            frame_ms: 0.0,
            frame_interval_ms: 0.0,
            last_frame: None,
            show_timings: true,
            view_rects: Vec::new(),
            reference: None,
            opener: None,
            opening: None,
            preview: false,
            recent: storage.and_then(|s| eframe::get_value::<Vec<String>>(s, RECENT_KEY)).unwrap_or_default(),
            bvh,
            scene,
        };
        if let Some(groups) = groups {
            app.prefs.manual = groups.groups().to_vec();
            app.prefs.source = GroupChoice::Manual;
        }
        app.groups = app.build_groups();
        app.start_panes(running);
        app
    }

    /// The groups `source` gives. Hand-edited groups that no longer fit the scene (they were
    /// checked when made) fall back to none, with a message.
    fn build_groups(&mut self) -> Groups {
        let named = |source: crate::setup::GroupSource| source.groups(&self.scene).expect("reads no file");
        match self.prefs.source {
            GroupChoice::None => named(crate::setup::GroupSource::None),
            GroupChoice::Objects => named(crate::setup::GroupSource::Objects),
            GroupChoice::Auto => named(crate::setup::GroupSource::Auto),
            GroupChoice::Manual => match Groups::new(&self.scene, self.prefs.manual.clone()) {
                Ok(groups) => groups,
                Err(e) => {
                    self.message = Some(format!("groups: {e}"));
                    Groups::none(&self.scene)
                }
            },
        }
    }

    /// Settings the solver accepts for these groups: a grouping rule the mode can use (as kept
    /// preferences may hold another), and directed shooting one pass.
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
            if self.panels.solver.targets(i) {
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
            GroupChoice::Manual => self.prefs.manual.clone(),
            _ => self.groups.groups().to_vec(),
        };
        if let Err(why) = editing::apply(&mut manual, &self.selection, edit) {
            self.message = Some(why);
            return;
        }
        self.prefs.manual = manual;
        self.prefs.source = GroupChoice::Manual;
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
                self.prefs.source = GroupChoice::Manual;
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
        self.keys(&ctx);
        if let Some(path) = ctx.input(|i| i.raw.dropped_files.first().map(|f| f.path().to_path_buf())) {
            self.open(path.display().to_string());
        }
        self.finish_opening(&ctx, frame);
        egui::Panel::left("controls").default_size(300.0).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| self.controls(ui));
        });
        // What a user watches during a solve stays in view, under the scene.
        egui::Panel::bottom("statistics").resizable(true).default_size(240.0).show(ui, |ui| self.statistics(ui));
        egui::CentralPanel::default().show(ui, |ui| self.views(ui, frame));
        self.frame_ms = started.elapsed().as_secs_f32() * 1000.0;
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        if self.preview {
            return;
        }
        let persisted = Persisted {
            scene: self.scene.name.clone(),
            patch_count: self.scene.patches.len(),
            prefs: self.prefs.clone(),
        };
        eframe::set_value(storage, STORAGE_KEY, &persisted);
        eframe::set_value(storage, RECENT_KEY, &self.recent);
    }
}

impl ViewerApp {
    fn controls(&mut self, ui: &mut egui::Ui) {
        if let Some(message) = self.message.clone() {
            // Wrapped to the panel: a long message (a path, an error) must not widen it.
            ui.add(egui::Label::new(egui::RichText::new(message).color(Color32::from_rgb(240, 200, 90))).wrap());
            if ui.small_button("dismiss").clicked() {
                self.message = None;
            }
        }
        let mut actions = Vec::new();
        let panels = &mut self.panels;
        let mut section = |ui: &mut egui::Ui, name: &str, panel: &mut dyn FnMut(&mut egui::Ui) -> Vec<Action>| {
            if let Some(done) = egui::CollapsingHeader::new(name).default_open(true).show(ui, panel).body_returned {
                actions.extend(done);
            }
        };
        let opening = self.opening.as_ref().map(|o| {
            let stage = o.stage.lock().map(|s| s.clone()).unwrap_or_default();
            (o.spec.as_str(), stage)
        });
        section(ui, "Scene", &mut |ui| panels.scene.ui(ui, &self.scene.name, &self.recent, opening.as_ref()));
        section(ui, "Solver", &mut |ui| panels.solver.ui(ui, &mut self.prefs, &self.panes));
        section(ui, "Grouping", &mut |ui| panels.grouping.ui(ui, &mut self.prefs));
        section(ui, "Display", &mut |ui| panels.display.ui(ui, &mut self.prefs, &self.scene));
        section(ui, "Groups", &mut |ui| panels.groups.ui(ui, &mut self.prefs, &self.groups, self.selection.len()));
        for action in actions {
            self.act(action);
        }
    }

    /// The statistics of the panes, and their convergence plot.
    fn statistics(&mut self, ui: &mut egui::Ui) {
        let timings = self.show_timings.then_some((self.frame_ms, self.frame_interval_ms));
        let view = StatisticsView {
            panes: &self.panes,
            reference: self.reference.as_ref().map(|(_, source)| source.as_str()),
            timings,
            scene: &self.scene.name,
        };
        self.panels.statistics.ui(ui, view);
    }

    /// The window's keys, while no text field takes them: space plays or pauses, S steps, R
    /// resets, F fits the camera to the scene.
    fn keys(&mut self, ctx: &egui::Context) {
        if ctx.egui_wants_keyboard_input() {
            return;
        }
        let pressed = |key| ctx.input(|i| i.key_pressed(key));
        if pressed(egui::Key::Space) {
            let running = self.panes.iter().any(|p| p.state == RunState::Running);
            self.send_all(if running { Command::Pause } else { Command::Play });
        }
        if pressed(egui::Key::S) {
            self.send_all(Command::Step);
        }
        if pressed(egui::Key::R) {
            self.send_all(Command::Reset);
        }
        if pressed(egui::Key::F) {
            self.prefs.camera.fit(&self.scene.bounds());
        }
    }

    /// Does what a panel asked.
    fn act(&mut self, action: Action) {
        match action {
            Action::ApplySettings => self.apply_settings(),
            Action::Send(command) => self.send_all(command),
            Action::Compare(compare) => {
                self.prefs.compare = compare;
                let running = self.panes.iter().any(|p| p.state == RunState::Running);
                self.start_panes(running);
            }
            Action::RebuildGroups => {
                self.groups = self.build_groups();
                self.invalidate_views();
            }
            Action::Edit(edit) => self.edit(edit),
            Action::SaveGroups => self.save_groups(),
            Action::LoadGroups => self.load_groups(),
            Action::ClearSelection => {
                self.selection.clear();
                self.invalidate_views();
            }
            Action::Reshade => self.invalidate_views(),
            Action::Open(spec) => self.open(spec),
            Action::Export(path) => self.export(&path),
        }
    }

    fn views(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        let Some(render_state) = frame.wgpu_render_state().cloned() else {
            ui.label("no wgpu device: the viewer needs the wgpu backend");
            return;
        };
        if self.panes.len() > 1 && self.groups.is_empty() {
            // Both panes would solve the same thing.
            ui.horizontal(|ui| {
                ui.colored_label(Color32::from_rgb(240, 200, 90), "no groups: both panes solve the same, ungrouped");
                if ui.button("Use automatic groups").clicked() {
                    self.prefs.source = GroupChoice::Auto;
                    self.act(Action::RebuildGroups);
                    self.act(Action::ApplySettings);
                }
            });
        }
        let count = self.panes.len().max(1);
        let available = ui.available_size();
        let gap = 6.0;
        let width = ((available.x - gap * (count - 1) as f32) / count as f32).max(16.0);
        let size = Vec2::new(width, available.y.max(16.0));
        let aspect = size.x / size.y;
        let pixels_per_point = ui.ctx().pixels_per_point();
        let pixel_size = [(size.x * pixels_per_point) as u32, (size.y * pixels_per_point) as u32];
        let exposure = self.prefs.display.exposure_to_draw(self.panes.first().map(|p| p.auto_exposure()));
        let params = DrawParams {
            view_projection: self.prefs.camera.view_projection(aspect),
            exposure,
            edges: self.prefs.display.edges,
            overlay_strength: 1.0,
        };
        // The panes are taken out for the frame, so the overlay can read the rest of the app.
        let mut panes = std::mem::take(&mut self.panes);
        if self.renderer.is_none() {
            self.renderer = Some(SceneRenderer::new(&render_state.device, &self.layout));
        }
        let renderer = self.renderer.as_ref().expect("made above");
        let mut responses = Vec::new();
        let against: Vec<Option<(Vec<[f32; 3]>, String)>> =
            (0..panes.len()).map(|i| self.difference_against(&panes, i)).collect();
        ui.horizontal(|ui| {
            for (i, pane) in panes.iter_mut().enumerate() {
                let overlay = self.overlay();
                let against = against[i].as_ref();
                let runs = pane.reshade(
                    &self.layout,
                    self.prefs.display.shading,
                    against.map(|(a, _)| a.as_slice()),
                    &overlay,
                );
                let view = pane.view.get_or_insert_with(|| SceneView::new(&render_state.device, renderer));
                for (start, len) in runs {
                    view.upload(&render_state.queue, start, &pane.shades[start as usize..(start + len) as usize]);
                }
                let texture = view.draw(renderer, &render_state, pixel_size, &params);
                let response = ui
                    .add(egui::Image::new(egui::load::SizedTexture::new(texture, size)).sense(Sense::click_and_drag()));
                if !pane.label.is_empty() {
                    let painter = ui.painter();
                    let galley =
                        painter.layout_no_wrap(pane.label.clone(), egui::FontId::proportional(14.0), Color32::WHITE);
                    let at = response.rect.left_top() + Vec2::new(8.0, 6.0);
                    painter.rect_filled(
                        Rect::from_min_size(at - Vec2::splat(3.0), galley.size() + Vec2::splat(6.0)),
                        3.0,
                        Color32::from_black_alpha(140),
                    );
                    painter.galley(at, galley, Color32::WHITE);
                }
                if self.prefs.display.shading == Shading::Difference {
                    legend(ui.painter(), response.rect, against.map(|(_, what)| what.as_str()));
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
        let selecting = ctrl || self.panels.groups.drag_selects;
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
            let mut text = format!(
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
            );
            if let Some((against, what)) = self.difference_at(pane, p) {
                let d = super::pane::relative_difference(b, against) * 100.0;
                text += &format!(
                    "\n{what}: {:.4} {:.4} {:.4} W/m²\ndifference {d:+.1}%",
                    against[0], against[1], against[2]
                );
            }
            response.clone().on_hover_text_at_pointer(text);
        }
    }
}

/// The most patches a scene may have for its first open to compare two solves side by side:
/// the office's 176 064 in two panes on two cores drew a frame a second (one every 0.2 s in
/// one pane), desk's 6821 five a second.
const COMPARED_AT_FIRST_OPEN: usize = 50_000;

/// What the viewer solves with until the user changes it: every front end's default, whose
/// passes have no end, so the picture keeps getting better for as long as it runs, and whose
/// small pieces gather their light at each pass's end, so that keys and leaves settle with the
/// rest.
fn viewer_settings() -> Settings {
    Settings::default_for(Mode::Undirected)
}
