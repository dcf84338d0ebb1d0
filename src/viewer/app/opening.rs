//! Scene files in and out of the window: opening a scene on a thread of its own in place of the
//! one shown, and baking the light shown into a file.

use std::sync::{Arc, Mutex};

use super::{RECENT, ViewerApp};
use crate::viewer::worker::RunState;
use crate::viewer::{Opened, Opener};

/// A scene being opened on a thread of its own: what was asked for, where its result will
/// come, and the stage it has reached with the fraction of it done.
pub(in crate::viewer) struct Opening {
    pub spec: String,
    receiver: crossbeam_channel::Receiver<Result<Opened, String>>,
    pub stage: Arc<Mutex<(String, f64)>>,
}

impl ViewerApp {
    /// Starts opening `spec` (a file or a built-in's name) on a thread of its own; the scene
    /// shown stays until it has opened.
    pub fn open(&mut self, spec: String) {
        let Some(opener) = self.opener.clone() else {
            self.message = Some("this window opens no other scene (no opener was given)".into());
            return;
        };
        self.open_with(spec, opener);
    }

    /// Opens `spec` by `opener` in place of the scene shown, which is only a preview of it
    /// (its coarse mesh): its panes stay paused, and its preferences are not kept.
    pub fn open_as_first(&mut self, spec: String, opener: Opener) {
        self.preview = true;
        self.open_with(spec, opener);
    }

    fn open_with(&mut self, spec: String, opener: Opener) {
        if self.opening.is_some() {
            return;
        }
        let (sender, receiver) = crossbeam_channel::bounded(1);
        let stage = Arc::new(Mutex::new(("starting".to_string(), 0.0)));
        let (ctx, asked, told) = (self.repaint.clone(), spec.clone(), stage.clone());
        std::thread::spawn(move || {
            let progress = |name: &str, done: f64| {
                if let Ok(mut stage) = told.lock() {
                    if stage.0 != name {
                        stage.0 = name.to_string();
                    }
                    stage.1 = done;
                }
                // A few frames a second tell the stage; more would take the cores the
                // preparation runs on (a software renderer draws on them too).
                ctx.request_repaint_after(std::time::Duration::from_millis(250));
            };
            let _ = sender.send(opener(&asked, &progress));
            ctx.request_repaint();
        });
        self.message = None;
        self.opening = Some(Opening { spec, receiver, stage });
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
    /// kept for it, as when the window closes, unless it was only a preview); or says why it
    /// could not be opened.
    pub(super) fn finish_opening(&mut self, ctx: &egui::Context, frame: &mut eframe::Frame) {
        let Some(opening) = &self.opening else { return };
        let result = match opening.receiver.try_recv() {
            Ok(result) => result,
            Err(crossbeam_channel::TryRecvError::Empty) => return,
            Err(crossbeam_channel::TryRecvError::Disconnected) => Err("the thread opening it stopped".into()),
        };
        let spec = opening.spec.clone();
        self.opening = None;
        let opened = match result {
            Ok(opened) => opened,
            Err(why) => {
                self.message = Some(if why.contains(&spec) { why } else { format!("cannot open {spec}: {why}") });
                // The preview stays, now a scene like any other: its preferences are kept and
                // the next scene opened starts as the panes are.
                self.preview = false;
                return;
            }
        };
        if let Some(storage) = frame.storage_mut() {
            eframe::App::save(self, storage);
        }
        let running = self.preview || self.panes.iter().any(|p| p.state == RunState::Running);
        let mut next = ViewerApp::new(ctx, frame.storage(), opened.scene, opened.groups, running);
        next.reference = opened.reference;
        next.opener = self.opener.take();
        next.show_timings = self.show_timings;
        next.recent = std::mem::take(&mut self.recent);
        next.recent.retain(|s| *s != spec);
        next.recent.insert(0, spec.clone());
        next.recent.truncate(RECENT);
        let opened_note = opened.note.map_or(String::new(), |note| format!("; {note}"));
        next.message = Some(format!("opened {spec}: {} patches{opened_note}", next.scene.patches.len()));
        *self = next;
    }
}
