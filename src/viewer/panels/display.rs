//! The display panel: shading (smooth, flat, the unshot heat map, or the difference from the other
//! pane or the reference), exposure, group colours, patch edges and the camera.

use crate::scene::Scene;
use crate::viewer::camera::OrbitCamera;
use crate::viewer::pane::Shading;
use crate::viewer::prefs::Prefs;

use super::Action;

#[derive(Default)]
pub struct DisplayPanel;

impl DisplayPanel {
    pub fn ui(&mut self, ui: &mut egui::Ui, prefs: &mut Prefs, scene: &Scene) -> Vec<Action> {
        let display = &mut prefs.display;
        let before = display.clone();
        ui.horizontal(|ui| {
            ui.radio_value(&mut display.shading, Shading::Smooth, "smooth")
                .on_hover_text("the radiosity interpolated from the vertices (default)");
            ui.radio_value(&mut display.shading, Shading::Flat, "flat").on_hover_text("each patch's own radiosity");
            ui.radio_value(&mut display.shading, Shading::Unshot, "unshot")
                .on_hover_text("a heat map of the power each patch still has to shoot");
            ui.radio_value(&mut display.shading, Shading::Difference, "difference")
                .on_hover_text("each patch by how far it is from the other pane, or from the reference");
        });
        if display.shading == Shading::Difference {
            ui.horizontal(|ui| {
                ui.label("against");
                ui.radio_value(&mut display.against_reference, false, "the other pane")
                    .on_hover_text("white where the two panes agree (default)");
                ui.radio_value(&mut display.against_reference, true, "the reference")
                    .on_hover_text("white where the pane agrees with the reference");
            });
        }
        ui.horizontal(|ui| {
            ui.checkbox(&mut display.auto_exposure, "auto exposure")
                .on_hover_text("the exposure set from the light in view (default on)");
            ui.add_enabled(
                !display.auto_exposure,
                egui::Slider::new(&mut display.exposure, 1e-3..=1e3).logarithmic(true).text("exposure"),
            )
            .on_hover_text("what the radiosity is multiplied by before it is shown")
            .on_disabled_hover_text(
                "what the radiosity is multiplied by before it is shown: untick auto exposure to set it",
            );
        });
        ui.checkbox(&mut display.show_groups, "group colours")
            .on_hover_text("each group's patches in its colour (default off)");
        ui.checkbox(&mut display.edges, "patch edges")
            .on_hover_text("the mesh's edges drawn over the light (default off)");
        let reshade = display.shading != before.shading || display.show_groups != before.show_groups;
        ui.horizontal(|ui| {
            if ui.button("Fit").on_hover_text("the whole scene in view (F)").clicked() {
                prefs.camera.fit(&scene.bounds());
            }
            if ui.button("Scene camera").on_hover_text("back to the scene's own camera").clicked() {
                prefs.camera = OrbitCamera::from_camera(&scene.camera, &scene.bounds());
            }
        });
        if reshade { vec![Action::Reshade] } else { Vec::new() }
    }
}
