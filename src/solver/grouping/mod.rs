//! Grouping of patches (Kok 1993): which groups act as one for a shot, how their members share
//! what a group receives, and how a group shoots. Every rule lives here, a file each:
//!
//! - [`groups`]: the groups themselves, their hierarchies and shapes, and the groups file;
//! - [`threshold`]: the rules that judge a group by geometry and the shot's strength (a solid
//!   angle, expected hits, the received share), one piece they share;
//! - [`traced`]: undirected shooting's default rule, traced hits, with its traced and kept
//!   shares;
//! - [`plan`]: what acts whole for one shot, by the rules above, and the parts of a hierarchy
//!   that do;
//! - [`weighting`]: how an active group shares out what it receives;
//! - [`raster`]: the depth raster that tells which members the others hide;
//! - [`shooting`]: which groups shoot as one in directed mode, and when the members of a group
//!   seen in part take their own shadow rays.
//!
//! A new rule is a [`Threshold`] variant and its file beside these.

pub mod groups;
pub mod plan;
pub mod raster;
pub mod shooting;
pub mod threshold;
pub mod traced;
pub mod weighting;

pub use raster::{RASTER_SIZE, VisibilityRaster, raster_size};
pub use threshold::{DIRECTED_SOLID_ANGLE, EXPECTED_HITS, RECEIVED_SHARE, Threshold};
pub use traced::{KEPT_HITS, TRACED_HITS, TRACED_RAYS};
pub use weighting::Weighting;

/// How groups behave.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GroupingSettings {
    pub weighting: Weighting,
    pub threshold: Threshold,
    /// Apply the adaptive rule; off, every group always acts whole (unless its source is in it).
    pub adaptive: bool,
    /// A group whose source is nearer than this many group radii is dissolved; directed, a
    /// group shooting as one lights receivers nearer than this many of its radii (at least one)
    /// from its members, not from the points around it.
    pub dissolve_radii: f32,
    /// Directed: visibility rays per delta area per active group (the paper's `q`, 1 in its
    /// figures). Where some arrive and some do not, a shadow edge crosses the group and its
    /// members take their own shadow rays; with one ray a group is always seen whole or not.
    pub group_rays: u32,
    /// Directed: source points a shooting group shoots from (the paper's `n`).
    pub group_sources: u32,
}

impl GroupingSettings {
    /// The traced-hits rule's hits a member, where it applies: adaptive (whole groups are shared
    /// out by the weighting). [`super::Settings::validate`] refuses the rule under a weighting
    /// other than `visible`, whose shares it traces.
    pub fn traced_hits(&self) -> Option<f64> {
        match self.threshold {
            Threshold::TracedHits(hits) if self.adaptive => Some(hits),
            _ => None,
        }
    }
}

impl Default for GroupingSettings {
    fn default() -> Self {
        GroupingSettings {
            weighting: Weighting::Visible,
            threshold: Threshold::TracedHits(TRACED_HITS),
            adaptive: true,
            dissolve_radii: DISSOLVE_RADII,
            group_rays: GROUP_RAYS,
            group_sources: GROUP_SOURCES,
        }
    }
}

/// The default `q`: enough rays that a shadow edge across a group is seen (measured in
/// `docs/measured-defaults.md`).
pub const GROUP_RAYS: u32 = 16;

/// The default `n`: source points a shooting group shoots from.
pub const GROUP_SOURCES: u32 = 12;

/// A group whose source is nearer than this many of its radii is dissolved, by default.
pub const DISSOLVE_RADII: f32 = 3.0;

/// The threshold grouping uses in `mode` when none is given: traced hits undirected, the
/// received share directed.
pub fn default_threshold(mode: crate::solver::Mode) -> Threshold {
    match mode {
        crate::solver::Mode::Undirected => Threshold::TracedHits(TRACED_HITS),
        crate::solver::Mode::Directed => Threshold::ReceivedShare(RECEIVED_SHARE),
    }
}
