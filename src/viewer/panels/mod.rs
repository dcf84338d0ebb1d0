//! The side panels, each a type with a `ui` method that draws it, changes the preferences it
//! owns in place and returns what the application must do about it ([`Action`]): the panels
//! never reach into the panes or the workers.

mod display;
mod grouping;
mod groups;
mod scene;
mod solver;
mod statistics;

pub use display::DisplayPanel;
pub use grouping::GroupingPanel;
pub use groups::GroupsPanel;
pub use scene::ScenePanel;
pub use solver::SolverPanel;
pub use statistics::{StatisticsPanel, StatisticsView};

use super::editing::GroupEdit;
use super::worker::Command;

/// What a panel asks of the application.
#[derive(Clone, Debug)]
pub enum Action {
    /// The solver's settings changed: the panes the solver panel sets start again with them.
    ApplySettings,
    /// A command for every pane's worker.
    Send(Command),
    /// Compare grouped with ungrouped (two panes), or show one.
    Compare(bool),
    /// Where the groups come from changed: make them again.
    RebuildGroups,
    /// An edit of the hand-made groups, with the selection.
    Edit(GroupEdit),
    SaveGroups,
    LoadGroups,
    ClearSelection,
    /// What the views show changed (shading, colours): shade them again.
    Reshade,
    /// Open this scene file (or built-in) in place of the one shown.
    Open(String),
    /// Write the first pane's light, as shown, baked into the mesh's vertex colours (`.glb` or
    /// `.ply`).
    Export(String),
}

/// The panels, in the order the side bar shows them, with the state each keeps of its own.
#[derive(Default)]
pub struct Panels {
    pub scene: ScenePanel,
    pub solver: SolverPanel,
    pub grouping: GroupingPanel,
    pub groups: GroupsPanel,
    pub display: DisplayPanel,
    pub statistics: StatisticsPanel,
}

/// A distinct colour for group `i` (hues a golden angle apart).
pub fn group_colour(i: usize) -> egui::Color32 {
    let hue = (i as f32 * 0.618_034).fract();
    egui::ecolor::Hsva::new(hue, 0.75, 0.95, 1.0).into()
}
