//! The grouping panel: where the groups come from, the adaptive rule and its threshold, and how
//! a group's members share what it receives.

use crate::solver::grouping::{DIRECTED_SOLID_ANGLE, EXPECTED_HITS, RECEIVED_SHARE, TRACED_HITS};
use crate::solver::{Threshold, Weighting};
use crate::viewer::prefs::{GroupChoice, Prefs};

use super::Action;

#[derive(Default)]
pub struct GroupingPanel;

impl GroupingPanel {
    pub fn ui(&mut self, ui: &mut egui::Ui, prefs: &mut Prefs) -> Vec<Action> {
        let mut actions = Vec::new();
        let before = prefs.source;
        ui.horizontal(|ui| {
            let choices = [
                (GroupChoice::None, "None", "every patch shoots and receives alone"),
                (GroupChoice::Objects, "Objects", "one group per object of the scene"),
                (
                    GroupChoice::Auto,
                    "Auto",
                    "groups found from the geometry: small patches close together on one surface (on when a scene first opens)",
                ),
                (GroupChoice::Manual, "Manual", "the groups made by clicking patches (below, Groups) or loaded from a file"),
            ];
            for (choice, name, what) in choices {
                ui.radio_value(&mut prefs.source, choice, name).on_hover_text(what);
            }
        });
        let mut changed = false;
        egui::CollapsingHeader::new("Advanced grouping rule")
            .default_open(false)
            .show(ui, |ui| changed |= Self::rule(ui, prefs));
        if prefs.source != before {
            actions.push(Action::RebuildGroups);
            changed = true;
        }
        if changed {
            actions.push(Action::ApplySettings);
        }
        actions
    }

    /// The adaptive rule, its threshold and the weighting: whether they changed.
    fn rule(ui: &mut egui::Ui, prefs: &mut Prefs) -> bool {
        let mut changed = false;
        let g = &mut prefs.settings.grouping;
        changed |= ui
            .checkbox(&mut g.adaptive, "Adaptive (the threshold below decides what acts whole)")
            .on_hover_text("off: every group always acts whole (default on)")
            .changed();
        ui.horizontal(|ui| {
            let kinds = [
                Threshold::SolidAngle(DIRECTED_SOLID_ANGLE),
                Threshold::ExpectedHits(EXPECTED_HITS),
                Threshold::TracedHits(TRACED_HITS),
                Threshold::ReceivedShare(RECEIVED_SHARE),
            ];
            for kind in kinds {
                let name = kind.name();
                let on = std::mem::discriminant(&g.threshold) == std::mem::discriminant(&kind);
                let enabled = kind.applies_to(prefs.settings.mode);
                let what = match kind {
                    Threshold::SolidAngle(_) => format!(
                        "the paper's rule: members subtending more than the threshold's solid angle from the shooter act alone (the paper's {DIRECTED_SOLID_ANGLE:e} sr)"
                    ),
                    Threshold::ExpectedHits(_) => format!(
                        "undirected: members expected to be hit by at least the threshold's rays act alone ({EXPECTED_HITS})"
                    ),
                    Threshold::TracedHits(_) => format!(
                        "undirected, the default: a group hit by at least the threshold's rays per member acts whole, its shares traced ({TRACED_HITS})"
                    ),
                    Threshold::ReceivedShare(_) => format!(
                        "directed, the default: a part of a group the shot could give more than the threshold's share of the unshot power is split ({RECEIVED_SHARE:e})"
                    ),
                };
                let button = ui.add_enabled(enabled, egui::RadioButton::new(on, name)).on_hover_text(&what);
                if button.on_disabled_hover_text(format!("{what}; not a rule of this mode")).clicked() && !on {
                    g.threshold = kind;
                    changed = true;
                }
            }
        });
        let (value, range) = match &mut g.threshold {
            Threshold::SolidAngle(omega) => (omega, 1e-6..=1.0),
            Threshold::ExpectedHits(hits) => (hits, 0.1..=1000.0),
            Threshold::TracedHits(hits) => (hits, 0.01..=100.0),
            Threshold::ReceivedShare(share) => (share, 1e-7..=1e-1),
        };
        changed |= ui
            .add(egui::Slider::new(value, range).logarithmic(true).show_value(false).text("threshold"))
            .on_hover_text("the rule's threshold, its default in brackets beside the rule's name")
            .changed();
        ui.label(match g.threshold {
            Threshold::SolidAngle(omega) => format!("{omega:.2e} sr"),
            Threshold::ExpectedHits(hits) => format!("{hits:.1} expected hits"),
            Threshold::TracedHits(hits) => format!("groups hit {hits:.2} times a member act whole"),
            Threshold::ReceivedShare(share) => format!("parts given {share:.1e} of the unshot power split"),
        });
        // Traced hits shares by the form factors it traces, which only `visible` means.
        let traced = g.traced_hits().is_some();
        if traced {
            g.weighting = Weighting::Visible;
        }
        ui.add_enabled_ui(!traced, |ui| {
            egui::ComboBox::from_label("weighting").selected_text(g.weighting.name()).show_ui(ui, |ui| {
                for w in [Weighting::Visible, Weighting::Sum, Weighting::Paper] {
                    changed |= ui.selectable_value(&mut g.weighting, w, w.name()).changed();
                }
            });
        })
        .response
        .on_disabled_hover_text("traced hits shares by form factors it traces: the visible weighting")
        .on_hover_text("how a group shares what it receives among its members (default visible)");
        changed
    }
}
