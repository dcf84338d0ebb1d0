//! The scene panel: which scene is open, a path to open another (or a built-in's name), the
//! scenes opened lately, where to bake the light shown, and the keys the window answers to.

use super::Action;

#[derive(Default)]
pub struct ScenePanel {
    /// The path (or built-in name) typed to open.
    pub path: String,
    /// Where to write the light shown.
    pub export: String,
}

/// The keys of the window, as the panel lists them.
const KEYS: &str = "space play/pause · S step · R reset · F fit";

impl ScenePanel {
    /// The panel for the scene `name`, with `recent` scenes, while `opening` one (if any: what,
    /// and the stage its preparation has reached with the fraction of it done).
    pub fn ui(
        &mut self,
        ui: &mut egui::Ui,
        name: &str,
        recent: &[String],
        opening: Option<&(&str, (String, f64))>,
    ) -> Vec<Action> {
        let mut actions = Vec::new();
        ui.label(format!("scene: {name}"));
        ui.horizontal(|ui| {
            let label = ui.label("open");
            let field = ui
                .add(
                    egui::TextEdit::singleline(&mut self.path)
                        .hint_text("FILE.obj|.glb|.gltf|.mgf or a built-in")
                        .desired_width(170.0),
                )
                .labelled_by(label.id)
                .on_hover_text("a scene file (OBJ with its MTL, glTF, MGF) or a built-in's name; Enter opens it");
            let enter = field.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
            let open = ui.add_enabled(opening.is_none(), egui::Button::new("Open"));
            let open = open.on_hover_text("open it in place of this scene, its mesh refined to the light");
            if (open.clicked() || enter) && !self.path.trim().is_empty() {
                actions.push(Action::Open(self.path.trim().to_owned()));
            }
        });
        match opening {
            Some((spec, (stage, done))) => {
                // No spinner: it would redraw the window without end, on the cores the
                // preparation needs; the bar is redrawn as the stage moves.
                ui.label(format!("preparing {spec}: {stage}"));
                ui.add(egui::ProgressBar::new(*done as f32).show_percentage());
            }
            None => {
                ui.weak("or drop a scene file on the window");
            }
        }
        if !recent.is_empty() {
            ui.horizontal_wrapped(|ui| {
                ui.label("recent:");
                for spec in recent {
                    let short = std::path::Path::new(spec)
                        .file_name()
                        .map_or(spec.clone(), |n| n.to_string_lossy().into_owned());
                    if ui.add_enabled(opening.is_none(), egui::Button::new(short).small()).on_hover_text(spec).clicked()
                    {
                        actions.push(Action::Open(spec.clone()));
                    }
                }
            });
        }
        ui.horizontal(|ui| {
            let label = ui.label("bake to");
            ui.add(egui::TextEdit::singleline(&mut self.export).hint_text("FILE.glb or FILE.ply").desired_width(140.0))
                .labelled_by(label.id)
                .on_hover_text("the file to bake the first pane's light into: binary glTF or PLY");
            if ui.button("Export").on_hover_text("the light shown, in the mesh's vertex colours").clicked() {
                actions.push(Action::Export(self.export.trim().to_owned()));
            }
        });
        ui.weak(format!("keys: {KEYS}"));
        actions
    }
}
