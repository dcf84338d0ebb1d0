//! Directed mode's rules for groups as whole shooters and as receivers seen in part: which
//! groups shoot as one, from points around them, and which shots are strong enough that the
//! members of a group crossed by a shadow edge take their own shadow rays.

use super::groups::{GroupId, Groups};
use crate::scene::Scene;

/// The largest radius, in mean free paths of the scene ([`Scene::mean_free_path`]), of a group
/// that shoots as one in directed mode: a receiver at the typical distance then sees the
/// group within about a sixteenth of its own size, where a point source stands in for it.
const SHOOTING_GROUP_RADIUS: f64 = 0.25;

/// A directed shot carrying at least this share of the unshot power traces the members of
/// a group it sees in part (a shadow edge across it) with their own shadow rays; a weaker one
/// lets them share the group's visibility, as the paper does. Strong shots so resolve the
/// shadows that matter, and the thousands of weak late shots stay cheap (measured in
/// `docs/measured-defaults.md`).
pub(in crate::solver) const TRACE_PARTIAL_SHARE: f64 = 0.003;

/// Which groups of a scene shoot as one in directed mode.
#[derive(Clone, Copy, Debug)]
pub(in crate::solver) struct ShootingAsOne {
    /// The widest radius of a group that does, from the scene's mean free path.
    widest: f64,
}

impl ShootingAsOne {
    pub fn of(scene: &Scene) -> ShootingAsOne {
        ShootingAsOne { widest: SHOOTING_GROUP_RADIUS * scene.mean_free_path() }
    }

    /// Whether group `g` shoots as one, from points around it. Not if it wraps what it lights
    /// (a room's walls: its points would stand outside the room), nor if it is large for the
    /// scene (a floor): its points then stand where it ends, far from most of its members, and
    /// light a receiver as a source of the group's whole silhouette only where that receiver is
    /// much farther off than the group is wide. The members of such a group shoot alone, ranked
    /// among the other shooters by what each holds.
    pub fn shoots_as_one(&self, groups: &Groups, g: GroupId) -> bool {
        let shape = groups.shape(g);
        !shape.wraps() && shape.radius as f64 <= self.widest
    }
}
