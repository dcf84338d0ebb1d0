//! What the user chooses in the viewer's panels and keeps between runs: the solver's settings,
//! where the groups come from, the hand-made groups, the display and the camera.

use std::collections::BTreeSet;

use crate::solver::{Group, Settings};

use super::camera::OrbitCamera;
use super::pane::Shading;

/// Where the viewer's groups come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum GroupSource {
    None,
    Objects,
    Auto,
    /// Edited by hand in the groups panel (or loaded from a file).
    Manual,
}

/// What happens to a running solve when the groups are edited.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum OnGroupEdit {
    Restart,
    Continue,
}

/// How the views are drawn.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Display {
    pub shading: Shading,
    pub auto_exposure: bool,
    pub exposure: f32,
    pub show_groups: bool,
    pub edges: bool,
    /// The difference view compares with the reference rather than the other pane.
    #[serde(default)]
    pub against_reference: bool,
}

impl Default for Display {
    fn default() -> Self {
        Display {
            shading: Shading::Smooth,
            auto_exposure: true,
            exposure: 1.0,
            show_groups: false,
            edges: false,
            against_reference: false,
        }
    }
}

/// What the user chose, kept between runs (eframe storage) for each scene.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Prefs {
    pub settings: Settings,
    pub source: GroupSource,
    /// The hand-edited groups (what `Manual` uses).
    pub manual: Vec<Group>,
    pub hidden_groups: BTreeSet<String>,
    pub groups_file: String,
    pub groups_unsaved: bool,
    pub on_edit: OnGroupEdit,
    pub display: Display,
    pub compare: bool,
    pub camera: OrbitCamera,
}
