//! The solver panel: the shooting mode, rays, passes, delta areas, overshooting, the stop
//! criterion and seed; play, pause, step and reset; and the switch to compare grouped with
//! ungrouped.

use crate::solver::{Gather, Mode, Overshoot, RayBudget, Settings};
use crate::viewer::pane::Pane;
use crate::viewer::prefs::Prefs;
use crate::viewer::worker::Command;

use super::Action;

#[derive(Default)]
pub struct SolverPanel {
    /// In compare mode, the pane the settings go to (`None`: both).
    pub edit_target: Option<usize>,
}

impl SolverPanel {
    pub fn ui(&mut self, ui: &mut egui::Ui, prefs: &mut Prefs, panes: &[Pane]) -> Vec<Action> {
        let mut actions = Vec::new();
        let mut changed = false;
        if panes.len() > 1 {
            ui.horizontal(|ui| {
                ui.label("settings of");
                let mut target = self.edit_target;
                ui.radio_value(&mut target, None, "both").on_hover_text("a change of settings goes to both panes");
                for (i, pane) in panes.iter().enumerate() {
                    ui.radio_value(&mut target, Some(i), pane.label.as_str())
                        .on_hover_text(format!("a change of settings goes to the {} pane alone", pane.label));
                }
                if target != self.edit_target {
                    self.edit_target = target;
                    // Show the settings of the pane now edited.
                    if let Some(i) = target {
                        prefs.settings = panes[i].settings.clone();
                    }
                }
            });
        }
        // What a first-time user needs first: run it, the mode, the comparison.
        ui.horizontal(|ui| {
            let commands = [
                ("Play", Command::Play, "solve on (space)"),
                ("Pause", Command::Pause, "stop where it is, keeping the solution (space)"),
                ("Step", Command::Step, "one iteration: one shot, or a sweep (S)"),
                ("Reset", Command::Reset, "start the solve again from the beginning (R)"),
            ];
            for (name, command, what) in commands {
                if ui.button(name).on_hover_text(what).clicked() {
                    actions.push(Action::Send(command));
                }
            }
        });
        ui.horizontal(|ui| {
            let mut mode = prefs.settings.mode;
            ui.radio_value(&mut mode, Mode::Undirected, "Undirected").on_hover_text(
                "rays from random points of the shooter in cosine-distributed directions, as many as its power earns (default)",
            );
            ui.radio_value(&mut mode, Mode::Directed, "Directed")
                .on_hover_text("rays from the shooter's delta areas to every vertex facing it, with Wallace's form factor");
            if mode != prefs.settings.mode {
                // What the mode needs, resolved here so that the grouping panel shows the rule
                // the solve will use (a directed solve has no hits to count).
                prefs.settings = prefs.settings.clone().with_mode(mode);
                changed = true;
            }
        });
        let mut compare = prefs.compare;
        let response = ui.checkbox(&mut compare, "Compare grouped with ungrouped").on_hover_text(
            "two panes side by side, solving at once: the groups chosen below, and none (on when a scene first opens)",
        );
        if response.changed() {
            self.edit_target = None;
            actions.push(Action::Compare(compare));
        }
        egui::CollapsingHeader::new("Advanced solver settings").default_open(false).show(ui, |ui| {
            self.advanced(ui, prefs, &mut changed);
        });
        if changed {
            actions.push(Action::ApplySettings);
        }
        actions
    }

    /// The expert's knobs, folded away by default: each says what it does and its default.
    fn advanced(&mut self, ui: &mut egui::Ui, prefs: &mut Prefs, changed: &mut bool) {
        let default = Settings::default_for(prefs.settings.mode);
        let gather = Gather::default();
        egui::Grid::new("solver").num_columns(2).show(ui, |ui| {
            let s = &mut prefs.settings;
            let mut row = |ui: &mut egui::Ui,
                           name: &str,
                           what: String,
                           widget: &mut dyn FnMut(&mut egui::Ui) -> egui::Response| {
                let label = ui.label(name).on_hover_text(&what);
                let control = widget(ui).labelled_by(label.id);
                // A knob of the other mode is disabled, and says so.
                let disabled = format!("{what}; not used in this mode");
                *changed |= control.on_hover_text(what).on_disabled_hover_text(disabled).changed();
                ui.end_row();
            };
            let undirected = s.mode == Mode::Undirected;
            row(
                ui,
                "rays per shot",
                format!(
                    "undirected: the rays of a shot, or with rays by power those of a shot of all the emitted power (default {})",
                    default.rays_per_shot
                ),
                &mut |ui| ui.add_enabled(undirected, egui::DragValue::new(&mut s.rays_per_shot).range(1..=100_000_000).speed(100)),
            );
            row(
                ui,
                "rays by power",
                "undirected: rays in proportion to a shot's power, so that every ray carries about the same (default on)".into(),
                &mut |ui| {
                    let mut by_power = s.ray_budget == RayBudget::ByPower;
                    let response = ui.add_enabled(undirected, egui::Checkbox::new(&mut by_power, ""));
                    s.ray_budget = if by_power { RayBudget::ByPower } else { RayBudget::PerShot };
                    response
                },
            );
            row(
                ui,
                "passes without end",
                "undirected: when a pass has converged, solve another and show the passes' mean, for as long as it runs (default on)".into(),
                &mut |ui| {
                    let mut anytime = s.passes.is_none();
                    let response = ui.add_enabled(undirected, egui::Checkbox::new(&mut anytime, ""));
                    s.passes = if anytime { None } else { Some(1) };
                    if !anytime {
                        s.gather = None;
                    }
                    response
                },
            );
            row(
                ui,
                "gather light",
                format!(
                    "undirected passes: at each pass's end every patch samples the lamps' cells at points of its own for its direct light, in place of what the lamps' shots gave it; and every patch smaller than {}x the mean patch (a refined mesh's pieces) also traces {} rays of its own and reads the light of what they meet from the passes' mean, rather than waiting for shots to hit it (default on)",
                    gather.below, gather.rays
                ),
                &mut |ui| {
                    let mut gathers = s.gather.is_some();
                    let response = ui.add_enabled(undirected, egui::Checkbox::new(&mut gathers, ""));
                    s.gather = gathers.then(|| s.gather.unwrap_or_default());
                    if gathers && s.passes == Some(1) {
                        s.passes = None;
                    }
                    response
                },
            );
            row(
                ui,
                "delta areas",
                format!(
                    "directed: the cells a shooter is cut into, each sending one shadow ray to every vertex (default {}; {} for the shot of an emitter's emission)",
                    crate::solver::DELTA_AREAS,
                    crate::solver::settings::EMITTER_DELTA_AREAS
                ),
                &mut |ui| ui.add_enabled(!undirected, egui::DragValue::new(&mut s.delta_areas).range(1..=1024)),
            );
            let overshoot = "directed: every shooter also shoots what the ambient term says it will still receive; far fewer shots in bright rooms, worse in a solve of fewer shots than patches; auto: where the mean reflectance is at least 0.8 (default auto)";
            row(
                ui,
                "overshoot",
                overshoot.into(),
                &mut |ui| {
                    ui.add_enabled_ui(!undirected, |ui| {
                        ui.horizontal(|ui| {
                            [Overshoot::Auto, Overshoot::On, Overshoot::Off]
                                .map(|o| {
                                    ui.radio_value(&mut s.overshoot, o, o.name())
                                        .on_hover_text(overshoot)
                                        .on_disabled_hover_text(format!("{overshoot}; not used in this mode"))
                                })
                                .into_iter()
                                .reduce(|a, b| a | b)
                                .expect("three buttons")
                        })
                        .inner
                    })
                    .inner
                },
            );
            row(
                ui,
                "group visibility rays",
                format!(
                    "directed: the shadow rays a group casts per delta area; where some arrive and some do not, its members cast their own (default {})",
                    default.grouping.group_rays
                ),
                &mut |ui| ui.add_enabled(!undirected, egui::DragValue::new(&mut s.grouping.group_rays).range(1..=64)),
            );
            row(
                ui,
                "stop at unshot (eps)",
                format!(
                    "a pass (undirected) or the solve (directed) ends when the power still to shoot is below this fraction of the emitted power (default {})",
                    default.eps
                ),
                &mut |ui| ui.add(egui::Slider::new(&mut s.eps, 1e-5..=0.5).logarithmic(true).show_value(false)),
            );
            row(
                ui,
                "seed",
                format!("of every random choice: the same seed gives the same solve on any thread count (default {})", default.seed),
                &mut |ui| ui.add(egui::DragValue::new(&mut s.seed)),
            );
        });
        let eps = prefs.settings.eps * 100.0;
        ui.label(match prefs.settings.passes {
            None if prefs.settings.mode == Mode::Undirected => format!("each pass ends at {eps:.3} % unshot"),
            _ => format!("stops at {eps:.3} % unshot"),
        });
    }

    /// Whether a change of settings goes to pane `i`.
    pub fn targets(&self, i: usize) -> bool {
        self.edit_target.is_none_or(|t| t == i)
    }
}
