//! Scene files in and out of the window: opening a scene on a thread of its own in place of the
//! one shown, and baking the light shown into a file.

use super::{RECENT, ViewerApp};
use crate::viewer::worker::RunState;

impl ViewerApp {
    /// Starts opening `spec` (a file or a built-in's name) on a thread of its own; the scene
    /// shown stays until it has opened.
    pub fn open(&mut self, spec: String) {
        let Some(opener) = self.opener.clone() else {
            self.message = Some("this window opens no other scene (no opener was given)".into());
            return;
        };
        if self.opening.is_some() {
            return;
        }
        let (sender, receiver) = crossbeam_channel::bounded(1);
        let (ctx, asked) = (self.repaint.clone(), spec.clone());
        std::thread::spawn(move || {
            let _ = sender.send(opener(&asked));
            ctx.request_repaint();
        });
        self.message = None;
        self.opening = Some((spec, receiver));
    }

    /// Writes the first pane's light as shown (smooth, at the exposure in use), clamped to
    /// white, into the mesh's vertex colours: binary glTF or PLY by `path`'s extension.
    pub fn export(&mut self, path: &str) {
        if path.trim().is_empty() {
            self.message = Some("bake to: type the file to write, ending in .glb or .ply".into());
            return;
        }
        let path = std::path::Path::new(path);
        let Some(pane) = self.panes.first() else { return };
        let exposure = self.prefs.display.exposure;
        let radiosity = pane.vertex_radiosity.iter().map(|&b| glam::Vec3::from(b));
        let written = crate::scene::bake::bake(&self.scene, radiosity, exposure, path);
        self.message = Some(match written {
            Ok(()) => {
                let pane = if pane.label.is_empty() { String::new() } else { format!("the {} pane's ", pane.label) };
                format!("wrote {} ({pane}light as shown, exposure {exposure:.4})", path.display())
            }
            Err(e) => e.to_string(),
        });
    }

    /// Whether a scene is being opened.
    pub fn is_opening(&self) -> bool {
        self.opening.is_some()
    }

    /// Takes the scene opened, if it has, in place of this one (what this one's panels chose is
    /// kept for it, as when the window closes); or says why it could not be opened.
    pub(super) fn finish_opening(&mut self, ctx: &egui::Context, frame: &mut eframe::Frame) {
        let Some((spec, receiver)) = &self.opening else { return };
        let result = match receiver.try_recv() {
            Ok(result) => result,
            Err(crossbeam_channel::TryRecvError::Empty) => return,
            Err(crossbeam_channel::TryRecvError::Disconnected) => Err("the thread opening it stopped".into()),
        };
        let spec = spec.clone();
        self.opening = None;
        let opened = match result {
            Ok(opened) => opened,
            Err(why) => {
                self.message = Some(if why.contains(&spec) { why } else { format!("cannot open {spec}: {why}") });
                return;
            }
        };
        if let Some(storage) = frame.storage_mut() {
            eframe::App::save(self, storage);
        }
        let running = self.panes.iter().any(|p| p.state == RunState::Running);
        let mut next = ViewerApp::new(ctx, frame.storage(), opened.scene, None, running);
        next.reference = opened.reference;
        next.opener = self.opener.take();
        next.show_timings = self.show_timings;
        next.recent = std::mem::take(&mut self.recent);
        next.recent.retain(|s| *s != spec);
        next.recent.insert(0, spec.clone());
        next.recent.truncate(RECENT);
        next.message = Some(format!("opened {spec}: {} patches", next.scene.patches.len()));
        *self = next;
    }
}
