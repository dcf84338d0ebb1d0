//! The desktop viewer (feature `viewer`): an eframe window with the wgpu backend, where a
//! solve runs live on a worker thread ([`worker`]), drawn by [`gpu`] through the camera of
//! [`camera`], one [`pane`] per solve. [`app`] holds them together with picking and input; the
//! side bar's [`panels`] change the [`prefs`] and ask the app for what follows; [`editing`]
//! edits the hand-made groups.

pub mod app;
pub mod camera;
pub mod editing;
pub mod gpu;
pub mod pane;
pub mod panels;
pub mod prefs;
pub mod worker;

use std::sync::Arc;

use crate::analysis::reference::Reference;
use crate::scene::Scene;
use crate::solver::Groups;

/// A scene opened from the window: meshed as the command line meshes it, with the reference
/// kept for it (and where it came from), if there is one, and groups to start with, if the
/// opener was told of any.
pub struct Opened {
    pub scene: Arc<Scene>,
    pub reference: Option<(Arc<Reference>, String)>,
    pub groups: Option<Groups>,
    /// What the window should say of it beside its patch count (a reference or groups asked
    /// for that could not be used), if anything.
    pub note: Option<String>,
}

/// How the window opens a scene file or a built-in's name: called on a thread of its own (a
/// scene may take a while to mesh), telling the progress how far it has come; an error says
/// why, naming the file.
pub type Opener = Arc<dyn Fn(&str, crate::refine::Progress) -> Result<Opened, String> + Send + Sync>;

/// Opens the viewer on `scene` and returns when its window is closed. With a `reference` (and
/// where it came from), the panes are measured against it as they solve; `opener` opens the
/// scenes asked for from the window. With `first` (a scene and how to open it), `scene` is only
/// shown, unlit and paused, while `first` is prepared (a big scene's mesh takes a while to
/// refine), and the window then solves `first` in its place.
pub fn open_window(
    scene: Arc<Scene>,
    groups: Option<Groups>,
    reference: Option<(Reference, String)>,
    opener: Opener,
    first: Option<(String, Opener)>,
) -> Result<(), eframe::Error> {
    let title = format!("grouprad: {}", scene.name);
    let options = eframe::NativeOptions {
        renderer: eframe::Renderer::Wgpu,
        viewport: egui::ViewportBuilder::default().with_inner_size([1280.0, 800.0]).with_title(title),
        ..Default::default()
    };
    eframe::run_native(
        "grouprad",
        options,
        Box::new(move |cc| {
            let mut app = app::ViewerApp::new(&cc.egui_ctx, cc.storage, scene, groups, first.is_none());
            app.reference = reference.map(|(r, source)| (Arc::new(r), source));
            app.opener = Some(opener);
            if let Some((spec, opener)) = first {
                app.open_as_first(spec, opener);
            }
            Ok(Box::new(app))
        }),
    )
}
