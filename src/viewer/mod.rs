//! The desktop viewer (feature `viewer`): an eframe window with the wgpu backend, where a
//! solve runs live on a worker thread ([`worker`]), drawn by [`gpu`] through the camera of
//! [`camera`], one [`pane`] per solve, with the panels and picking of [`app`].

pub mod app;
pub mod camera;
pub mod gpu;
pub mod pane;
pub mod worker;

use std::sync::Arc;

use crate::scene::Scene;
use crate::solver::Groups;

/// Opens the viewer on `scene` and returns when its window is closed.
pub fn run(scene: Arc<Scene>, groups: Option<Groups>) -> Result<(), eframe::Error> {
    let title = format!("grouprad: {}", scene.name);
    let options = eframe::NativeOptions {
        renderer: eframe::Renderer::Wgpu,
        viewport: egui::ViewportBuilder::default().with_inner_size([1280.0, 800.0]).with_title(title),
        ..Default::default()
    };
    eframe::run_native(
        "grouprad",
        options,
        Box::new(move |cc| Ok(Box::new(app::ViewerApp::new(&cc.egui_ctx, cc.storage, scene, groups, true)))),
    )
}
