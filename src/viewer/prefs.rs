//! What the user chooses in the viewer's panels and keeps between runs: the solver's settings,
//! where the groups come from, the hand-made groups, the display and the camera.

use std::collections::BTreeSet;

use crate::solver::{Group, Settings};

use super::camera::OrbitCamera;
use super::pane::Shading;

/// Where the viewer's groups come from, as the grouping panel offers it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum GroupChoice {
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

impl Display {
    /// The exposure the views are drawn with, `auto` being the first pane's automatic one. Under
    /// auto exposure the light's own exposure is kept, whichever view is shown, for the bake and
    /// the next run: the unshot and difference views draw their own scales at 1, which is not
    /// the light's exposure.
    pub fn exposure_to_draw(&mut self, auto: Option<f32>) -> f32 {
        if let (true, Some(auto)) = (self.auto_exposure, auto) {
            self.exposure = auto;
        }
        match self.shading {
            Shading::Unshot | Shading::Difference => 1.0,
            Shading::Smooth | Shading::Flat => self.exposure,
        }
    }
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
    pub source: GroupChoice,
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The unshot and difference views draw at 1 but keep the light's automatic exposure for
    /// the bake; a fixed exposure is never overwritten.
    #[test]
    fn views_drawn_at_their_own_scale_keep_the_lights_exposure() {
        let mut display = Display::default();
        for shading in [Shading::Unshot, Shading::Difference] {
            display.shading = shading;
            assert_eq!(display.exposure_to_draw(Some(4.5)), 1.0);
            assert_eq!(display.exposure, 4.5, "{shading:?}");
        }
        display.shading = Shading::Smooth;
        assert_eq!(display.exposure_to_draw(Some(3.0)), 3.0);
        assert_eq!(display.exposure_to_draw(None), 3.0, "no pane: the last exposure stays");
        let mut fixed =
            Display { auto_exposure: false, exposure: 0.25, shading: Shading::Difference, ..Display::default() };
        assert_eq!(fixed.exposure_to_draw(Some(9.0)), 1.0);
        assert_eq!(fixed.exposure, 0.25);
        fixed.shading = Shading::Smooth;
        assert_eq!(fixed.exposure_to_draw(Some(9.0)), 0.25);
    }
}
