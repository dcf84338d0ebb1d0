//! The rules that judge a group's members by geometry, and by the shot's strength where the
//! rule follows it: the paper's solid angle, expected hits (undirected) and the received share
//! (directed, error-controlled). A member the rule finds too strong for its group acts alone;
//! under the strength rules a part of a group's hierarchy the shot could light strongly is split
//! first ([`super::plan`]). Traced hits, the fourth rule, has a file of its own
//! ([`super::traced`]).

use glam::Vec3;

use super::plan::Source;
use super::raster::{RASTER_SIZE, raster_size};

/// Above what a member leaves its group for an iteration.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Threshold {
    // The aliases read what the viewer kept before the result JSON took these names.
    /// A solid angle in steradians: members subtending more act alone.
    #[serde(alias = "SolidAngle")]
    SolidAngle(f64),
    /// Undirected only: members expected to be hit by at least this many of the shot's rays
    /// act alone. Expected hits are about `R * w_p * cos(t_s) / pi`.
    #[serde(alias = "ExpectedHits")]
    ExpectedHits(f64),
    /// Undirected only, under the `visible` weighting: groups hit at least this many times a
    /// member act whole, their shares traced to the shooter (see [`super::traced`]).
    #[serde(alias = "TracedHits")]
    TracedHits(f64),
    /// Directed only, the error-controlled rule: a part of a group's hierarchy, or a member,
    /// that the shot could give more than this share of the power the solve has still to shoot
    /// (the shot's share of the unshot power times the part's unoccluded form factor from the
    /// source, at most `cos(t_s) A / (pi r^2)`) is split, down to members acting alone, as
    /// hierarchical radiosity refines a link whose `B F` is too large. The light's first shots
    /// so take fine cuts, and the many weak late shots whole groups; the tolerance is relative
    /// to what is left to shoot, so it tightens as the solve goes on.
    #[serde(alias = "ReceivedShare")]
    ReceivedShare(f64),
}

impl Threshold {
    /// Whether shooting in `mode` can use it: directed grouping takes a solid angle or a
    /// received share, undirected anything but a received share.
    pub fn applies_to(self, mode: crate::solver::Mode) -> bool {
        match self {
            Threshold::SolidAngle(_) => true,
            Threshold::ExpectedHits(_) | Threshold::TracedHits(_) => mode == crate::solver::Mode::Undirected,
            Threshold::ReceivedShare(_) => mode == crate::solver::Mode::Directed,
        }
    }

    /// The rule's name, as the command line prints it and the viewer lists it.
    pub fn name(self) -> &'static str {
        match self {
            Threshold::SolidAngle(_) => "solid angle",
            Threshold::ExpectedHits(_) => "expected hits",
            Threshold::TracedHits(_) => "traced hits",
            Threshold::ReceivedShare(_) => "received share",
        }
    }

    /// The number it compares against.
    pub fn value(self) -> f64 {
        match self {
            Threshold::SolidAngle(t)
            | Threshold::ExpectedHits(t)
            | Threshold::TracedHits(t)
            | Threshold::ReceivedShare(t) => t,
        }
    }

    /// The solid angle above which a member leaves its group for a shot from `source`, seen
    /// along `direction` (towards the source): the rule's own under a solid angle; under a rule
    /// that follows the shot's strength, where the shot reaches it with `cos(t_s) w / pi` of
    /// its power at [`Threshold::split_scale`]; none under traced hits, which judges groups by
    /// their hits instead and reaches this only for groups kept whole.
    pub(in crate::solver) fn member_limit(self, source: &Source, direction: Vec3) -> f64 {
        match (self, self.split_scale(source)) {
            (Threshold::SolidAngle(omega), _) => omega,
            (_, Some(scale)) => {
                let cos_source = source.normal.map_or(1.0, |n| (-n.dot(direction)).max(1e-6) as f64);
                std::f64::consts::PI / (scale.max(f64::MIN_POSITIVE) * cos_source)
            }
            (_, None) => f64::INFINITY,
        }
    }

    /// The raster side for a part of `members` under this rule: expected hits are undirected shooting's,
    /// whose strong shots cut groups into small parts and which reads only the shares, so its
    /// rasters follow the part's size; directed shooting's rules (a solid angle, the received
    /// share), which shade the vertices by each member's visible fraction, keep full rasters
    /// (`docs/measured-defaults.md`).
    pub(in crate::solver) fn raster_side(self, members: usize) -> usize {
        match self {
            Threshold::ExpectedHits(_) | Threshold::TracedHits(_) => raster_size(members),
            Threshold::SolidAngle(_) | Threshold::ReceivedShare(_) => RASTER_SIZE,
        }
    }

    /// Under a rule that follows the shot's strength, the scale `s` at which a part or member
    /// the shot could reach with the share `f` of its power (`f = cos(t_s) A / (pi r^2)` for
    /// an area `A` facing it) is split or acts alone when `s f >= 1`: the rays per expected
    /// hit of an undirected shot, or the shot's share of the unshot power per tolerated share.
    pub(in crate::solver) fn split_scale(self, source: &Source) -> Option<f64> {
        match self {
            Threshold::ExpectedHits(hits) => Some(source.rays as f64 / hits),
            Threshold::ReceivedShare(share) => Some(source.share / share),
            Threshold::SolidAngle(_) | Threshold::TracedHits(_) => None,
        }
    }
}

/// The paper's rule's solid angle for directed shooting, where one is asked for (`--threshold`,
/// the viewer's starting value): about what 10 expected hits mean to an undirected shot of
/// 10^4 rays (`10 pi / 10^4`).
pub const DIRECTED_SOLID_ANGLE: f64 = 3e-3;

/// The share of the unshot power above which directed shooting's error-controlled rule
/// ([`Threshold::ReceivedShare`]) splits a part of a group: level with 1e-3 within the seeds'
/// spread on desk (`docs/measured-defaults.md`).
pub const RECEIVED_SHARE: f64 = 3e-4;

/// The expected hits at which a member leaves its group, where that rule is asked for without a
/// value (the viewer's starting value, the report's objects-as-groups rows).
pub const EXPECTED_HITS: f64 = 10.0;
