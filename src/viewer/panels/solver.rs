//! The solver panel: the shooting mode, rays, passes, delta areas, overshooting, the stop
//! criterion and seed; play, pause, step and reset; and the switch to compare grouped with
//! ungrouped.

use crate::solver::{Mode, Overshoot, RayBudget};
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
                ui.radio_value(&mut target, None, "both");
                for (i, pane) in panes.iter().enumerate() {
                    ui.radio_value(&mut target, Some(i), pane.label.as_str());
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
        ui.horizontal(|ui| {
            let mut mode = prefs.settings.mode;
            ui.radio_value(&mut mode, Mode::Undirected, "Undirected");
            ui.radio_value(&mut mode, Mode::Directed, "Directed");
            if mode != prefs.settings.mode {
                // What the mode needs, resolved here so that the grouping panel shows the rule
                // the solve will use (a directed solve has no hits to count).
                prefs.settings = prefs.settings.clone().with_mode(mode);
                changed = true;
            }
        });
        egui::Grid::new("solver").num_columns(2).show(ui, |ui| {
            let s = &mut prefs.settings;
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
                if !anytime {
                    s.gather = None;
                }
                response
            });
            row(ui, "gather small pieces", &mut |ui| {
                let mut gather = s.gather.is_some();
                let undirected = s.mode == Mode::Undirected;
                let response = ui.add_enabled(undirected, egui::Checkbox::new(&mut gather, "")).on_hover_text(
                    "undirected passes: at each pass's end every piece smaller than a quarter of the mean patch traces rays of its own and reads the light of what they meet from the passes' mean, rather than waiting for shots to hit it (on by default)",
                );
                s.gather = gather.then(|| s.gather.unwrap_or_default());
                if gather && s.passes == Some(1) {
                    s.passes = None;
                }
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
        let eps = prefs.settings.eps * 100.0;
        ui.label(match prefs.settings.passes {
            None if prefs.settings.mode == Mode::Undirected => format!("each pass ends at {eps:.3} % unshot"),
            _ => format!("stops at {eps:.3} % unshot"),
        });
        if changed {
            actions.push(Action::ApplySettings);
        }
        ui.horizontal(|ui| {
            let commands = [
                ("Play", Command::Play),
                ("Pause", Command::Pause),
                ("Step", Command::Step),
                ("Reset", Command::Reset),
            ];
            for (name, command) in commands {
                if ui.button(name).clicked() {
                    actions.push(Action::Send(command));
                }
            }
        });
        let mut compare = prefs.compare;
        if ui.checkbox(&mut compare, "Compare grouped with ungrouped").changed() {
            self.edit_target = None;
            actions.push(Action::Compare(compare));
        }
        actions
    }

    /// Whether a change of settings goes to pane `i`.
    pub fn targets(&self, i: usize) -> bool {
        self.edit_target.is_none_or(|t| t == i)
    }
}
