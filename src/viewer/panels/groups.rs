//! The groups panel: the selection, making groups of it, each group's colour, name, size and
//! edits, and saving and loading the groups.

use egui::{Color32, Sense, Vec2};

use crate::solver::Groups;
use crate::viewer::editing::GroupEdit;
use crate::viewer::prefs::{OnGroupEdit, Prefs};

use super::{Action, group_colour};

#[derive(Default)]
pub struct GroupsPanel {
    /// The name for the next group made from the selection.
    pub new_group_name: String,
    /// A drag on the view selects a rectangle (as with ctrl held) instead of orbiting.
    pub drag_selects: bool,
}

impl GroupsPanel {
    /// The panel for `groups`, the groups in use, with `selected` patches selected.
    pub fn ui(&mut self, ui: &mut egui::Ui, prefs: &mut Prefs, groups: &Groups, selected: usize) -> Vec<Action> {
        let mut actions = Vec::new();
        ui.horizontal(|ui| {
            ui.label(format!("{selected} selected"));
            ui.checkbox(&mut self.drag_selects, "drag selects").on_hover_text(
                "a drag on the view selects a rectangle of patches (as with ctrl held) instead of orbiting (default off); a click selects a patch, shift-click adds one",
            );
            if ui.button("Clear").on_hover_text("select nothing").clicked() {
                actions.push(Action::ClearSelection);
            }
        });
        ui.horizontal(|ui| {
            let label = ui.label("name");
            ui.add(egui::TextEdit::singleline(&mut self.new_group_name).desired_width(90.0))
                .labelled_by(label.id)
                .on_hover_text("the new group's name (default: its number)");
            let new = ui.button("New group from selection");
            if new.on_hover_text("a group of exactly the selected patches, added to the hand-made groups").clicked() {
                actions.push(Action::Edit(GroupEdit::New(std::mem::take(&mut self.new_group_name))));
            }
        });
        ui.horizontal(|ui| {
            ui.label("on edit");
            ui.radio_value(&mut prefs.on_edit, OnGroupEdit::Restart, "restart")
                .on_hover_text("an edit of the groups starts the solve again (default)");
            ui.radio_value(&mut prefs.on_edit, OnGroupEdit::Continue, "continue")
                .on_hover_text("an edit of the groups carries the solve on from where it is");
        });
        // One edit a frame: a later one would find the rows renumbered.
        let mut edit: Option<GroupEdit> = None;
        egui::Grid::new("groups").num_columns(4).show(ui, |ui| {
            for (i, group) in groups.groups().iter().enumerate() {
                let name = &group.name;
                let number = ui.horizontal(|ui| {
                    let (rect, _) = ui.allocate_exact_size(Vec2::splat(12.0), Sense::hover());
                    ui.painter().rect_filled(rect, 2.0, group_colour(i));
                    ui.label(format!("{}", i + 1))
                });
                let number = number.inner;
                let mut visible = !prefs.hidden_groups.contains(name);
                if ui.checkbox(&mut visible, "").on_hover_text("show its colour").labelled_by(number.id).changed() {
                    if visible {
                        prefs.hidden_groups.remove(name);
                    } else {
                        prefs.hidden_groups.insert(name.clone());
                    }
                    actions.push(Action::Reshade);
                }
                let mut edited = name.clone();
                let field = ui
                    .add(egui::TextEdit::singleline(&mut edited).desired_width(120.0))
                    .labelled_by(number.id)
                    .on_hover_text("its name: edit to rename it");
                if field.lost_focus() && edited != *name {
                    edit = Some(GroupEdit::Rename(i, edited));
                }
                ui.label(format!("{}", group.patches.len()));
                ui.horizontal(|ui| {
                    if ui.small_button("+").on_hover_text("add the selection").clicked() {
                        edit = Some(GroupEdit::Add(i));
                    }
                    if ui.small_button("-").on_hover_text("remove the selection").clicked() {
                        edit = Some(GroupEdit::Remove(i));
                    }
                    if ui.small_button("delete").on_hover_text("delete the group: its patches act alone").clicked() {
                        edit = Some(GroupEdit::Delete(i));
                    }
                });
                ui.end_row();
            }
        });
        actions.extend(edit.map(Action::Edit));
        ui.horizontal(|ui| {
            let label = ui.label("file");
            ui.add(egui::TextEdit::singleline(&mut prefs.groups_file).desired_width(150.0))
                .labelled_by(label.id)
                .on_hover_text(
                    "the groups file (JSON), as `grouprad solve --groups FILE` reads it (default SCENE-groups.json)",
                );
            if ui.button("Save").on_hover_text("write the groups shown to the file").clicked() {
                actions.push(Action::SaveGroups);
            }
            if ui
                .button("Load")
                .on_hover_text("read the file's groups, made for this scene, as the hand-made ones")
                .clicked()
            {
                actions.push(Action::LoadGroups);
            }
        });
        if prefs.groups_unsaved {
            ui.colored_label(Color32::from_rgb(240, 200, 90), "unsaved group edits (kept until saved)");
        }
        actions
    }
}
