//! What acts whole for one shot: for the source that is shooting, which groups (or parts of
//! their hierarchies) act as one and which of their members act alone, by the rules of
//! [`super::threshold`], with their members' shares from [`super::weighting`].
//!
//! For a group `g` seen from the source, `r_g` is the distance from the group's centre to the
//! source and `d_g` the direction. A group whose source is inside it or nearer than a few group
//! radii is dissolved for the iteration, into the parts of its hierarchy that are far enough.
//! Under a rule that follows the shot's strength (expected hits, the received share) a part the
//! shot could light strongly is split too. Otherwise member `p` subtends
//! `w_p = A_p max(0, n_p . d_g) / r_g^2`; a member whose `w_p` is above the threshold leaves
//! the group for the iteration and receives as a patch. Members facing away get nothing.

use glam::Vec3;
use rayon::prelude::*;

use super::groups::{GroupId, Groups, Node};
use super::weighting::{Share, shares};
use super::{GroupingSettings, Weighting};
use crate::sampling::tangent_frame;
use crate::scene::{PatchId, Scene};

/// Where the energy is coming from this iteration.
#[derive(Clone, Copy, Debug)]
pub(in crate::solver) struct Source {
    pub center: Vec3,
    /// The shooting patch's normal, for the expected-hits threshold; `None` for a group.
    pub normal: Option<Vec3>,
    /// Undirected rays in the shot.
    pub rays: u32,
    /// The shot's power over the unshot power before it (at most 1): how much of what the
    /// solve has still to shoot this shot carries.
    pub share: f64,
    /// The group that shoots, which receives as plain patches.
    pub group: Option<GroupId>,
}

/// A group acting as one this iteration: its members with their shares of what it receives,
/// normalised so that the unshot shares sum to one.
#[derive(Clone, Debug)]
pub(in crate::solver) struct ActiveGroup {
    /// The members that face the source, with their shares; empty where the plan deferred
    /// them ([`ReceivePlan::new`]) until [`ActiveGroup::shares`] asks.
    pub members: Vec<Share>,
    /// What the shares are made from, where they were deferred.
    deferred: Option<Deferred>,
    /// Every member in the group this iteration, facing or not, in id order.
    pub all: Vec<PatchId>,
}

/// The makings of an active group's shares, kept to compute them only if the group receives.
#[derive(Clone, Debug)]
struct Deferred {
    kept: Vec<(PatchId, f64)>,
    occluders: Vec<PatchId>,
    view: View,
}

/// How a part is seen from `source`: along `direction`, `r` off, under a weighting, in a raster
/// `size` pixels a side.
#[derive(Clone, Copy, Debug)]
pub(super) struct View {
    pub(super) direction: Vec3,
    pub(super) r: f32,
    pub(super) weighting: Weighting,
    pub(super) source: Source,
    pub(super) size: usize,
}

impl ActiveGroup {
    /// A group acting whole with shares already made: `all` its members, `members` those with a
    /// share.
    pub fn with_shares(mut all: Vec<PatchId>, members: Vec<Share>) -> ActiveGroup {
        all.sort_unstable();
        ActiveGroup { members, deferred: None, all }
    }

    /// The members that face the source with their shares, computed now if they were
    /// deferred; `None` where the raster then finds every member hidden by other patches,
    /// which planned at once would not have made the group active: its members then receive
    /// as plain patches.
    pub fn shares(&self, scene: &Scene) -> Option<std::borrow::Cow<'_, [Share]>> {
        match &self.deferred {
            None => Some(std::borrow::Cow::Borrowed(&self.members)),
            Some(d) => shares(scene, &d.kept, || d.occluders.clone(), d.view).map(std::borrow::Cow::Owned),
        }
    }
}

/// The groups acting as one this iteration, and for each patch the one it belongs to.
pub(in crate::solver) struct ReceivePlan {
    /// Per patch, the index of its active group in `active`, or `NONE`.
    slot_of_patch: Vec<u32>,
    /// Per patch, [`Share::visible`] if it faces the source in an active group, else 1.
    visible_of_patch: Vec<f32>,
    pub active: Vec<ActiveGroup>,
    /// Patches that receive through a group this iteration.
    pub grouped_patches: usize,
}

const NONE: u32 = u32::MAX;

impl ReceivePlan {
    /// Every patch on its own.
    pub fn ungrouped(scene: &Scene) -> ReceivePlan {
        ReceivePlan {
            slot_of_patch: vec![NONE; scene.patches.len()],
            visible_of_patch: vec![1.0; scene.patches.len()],
            active: Vec::new(),
            grouped_patches: 0,
        }
    }

    /// See [`Share::visible`].
    #[inline]
    pub fn visible_fraction(&self, patch: PatchId) -> f64 {
        self.visible_of_patch[patch.index()] as f64
    }

    /// The active group a patch receives through, if any.
    #[inline]
    pub fn slot(&self, patch: PatchId) -> Option<u32> {
        let slot = self.slot_of_patch[patch.index()];
        (slot != NONE).then_some(slot)
    }

    /// Applies the adaptive rule and the weighting for `source`. A group too near the source
    /// is not simply dissolved: its hierarchy is descended, and each part far enough for its
    /// own size acts as one; only parts too near at the leaves fall apart into patches. Groups
    /// are judged in parallel (each builds its own rasters) and enter the plan in id order, so
    /// the plan is the same on any number of threads. With `defer`, the members' shares (a
    /// depth raster each under the `visible` and `paper` weightings) wait until
    /// [`ActiveGroup::shares`] asks: an undirected shot of a few rays reaches few groups, and
    /// rasters for all of them would cost more than its rays.
    pub fn new(
        scene: &Scene,
        groups: &Groups,
        settings: &GroupingSettings,
        source: &Source,
        defer: bool,
    ) -> ReceivePlan {
        let ids: Vec<GroupId> = groups.ids().collect();
        let judged = judge(scene, groups, settings, source, &ids, defer);
        let mut plan = ReceivePlan::ungrouped(scene);
        for group in judged {
            let slot = plan.active.len() as u32;
            for &p in &group.all {
                plan.slot_of_patch[p.index()] = slot;
            }
            for share in &group.members {
                plan.visible_of_patch[share.patch.index()] = share.visible as f32;
            }
            plan.grouped_patches += group.all.len();
            plan.active.push(group);
        }
        plan
    }
}

/// The parts of groups `ids` that act as one for `source`, in the order of `ids` (the
/// shooting group, which receives as plain patches, has none): see [`ReceivePlan::new`].
pub(in crate::solver) fn judge(
    scene: &Scene,
    groups: &Groups,
    settings: &GroupingSettings,
    source: &Source,
    ids: &[GroupId],
    defer: bool,
) -> Vec<ActiveGroup> {
    let judged: Vec<Vec<ActiveGroup>> = ids
        .par_iter()
        .filter(|&&id| source.group != Some(id))
        .map(|&id| {
            let nodes = groups.nodes(id);
            let ordered = groups.ordered_members(id);
            let mut parts = Vec::new();
            let mut pending = vec![0usize];
            while let Some(index) = pending.pop() {
                let node = &nodes[index];
                let to_source = source.center - node.shape.center;
                let r = to_source.length();
                let near = r == 0.0 || r < settings.dissolve_radii * node.shape.radius;
                if near || (node.children.is_some() && too_bright(node, to_source, settings, source)) {
                    if let Some([a, b]) = node.children {
                        pending.push(b as usize);
                        pending.push(a as usize);
                    }
                    continue;
                }
                let (start, end) = (node.start as usize, node.end as usize);
                let rest = Rest { nodes, ordered, part: index };
                parts.extend(activation(scene, &ordered[start..end], rest, to_source, settings, source, defer));
            }
            parts
        })
        .collect();
    judged.into_iter().flatten().collect()
}

/// Under a rule that follows the shot's strength ([`Threshold::split_scale`]), whether a node
/// could take so much of the shot (at most `cos(t_s) A / (pi r^2)` of it, its members all
/// facing the source) that where it lands among its children says more than any share would:
/// it is split, as a member that strong acts alone. Strong shots so cut groups finely, weak
/// ones use them whole.
fn too_bright(node: &Node, to_source: Vec3, settings: &GroupingSettings, source: &Source) -> bool {
    let Some(scale) = settings.threshold.split_scale(source) else {
        return false;
    };
    let r2 = to_source.length_squared() as f64;
    let cos_source = source.normal.map_or(1.0, |n| (-n.dot(to_source) as f64 / r2.sqrt()).max(0.0));
    settings.adaptive && scale * cos_source * node.shape.area / (std::f64::consts::PI * r2) >= 1.0
}

/// The members of a group outside the part of its hierarchy being activated: they receive
/// elsewhere, but still hide the part's members from the source.
#[derive(Clone, Copy)]
struct Rest<'a> {
    nodes: &'a [Node],
    ordered: &'a [PatchId],
    /// The node being activated.
    part: usize,
}

impl Rest<'_> {
    /// The members outside the part that could cover some of it seen from along `direction`
    /// (towards the source): the hierarchy is walked, and a node whose bounding sphere lies
    /// beside the part's or behind it is passed over whole. A strong shot cuts a group into
    /// many parts, and each drawing the whole rest of its group would cost its size each.
    fn occluders(&self, direction: Vec3, mut take: impl FnMut(PatchId)) {
        let part = &self.nodes[self.part].shape;
        let (u_axis, v_axis) = tangent_frame(direction);
        let across = |c: Vec3| glam::Vec2::new(c.dot(u_axis), c.dot(v_axis));
        let (part_across, part_depth) = (across(part.center), part.center.dot(direction));
        let mut pending = vec![0usize];
        while let Some(index) = pending.pop() {
            if index == self.part {
                continue;
            }
            let node = &self.nodes[index];
            let shape = &node.shape;
            let beside = across(shape.center).distance(part_across) > shape.radius + part.radius;
            // Larger depth is nearer the source.
            let behind = shape.center.dot(direction) + shape.radius < part_depth - part.radius;
            if beside || behind {
                continue;
            }
            let (start, end) = (node.start as usize, node.end as usize);
            let holds_part = (start..end).contains(&(self.nodes[self.part].start as usize));
            match node.children {
                Some([a, b]) if holds_part || end - start > super::groups::LEAF_MEMBERS => {
                    pending.push(b as usize);
                    pending.push(a as usize);
                }
                _ => self.ordered[start..end].iter().copied().for_each(&mut take),
            }
        }
    }
}

/// `members`, seen from the source `to_source` away (a nonzero vector), as one active group,
/// less those above the threshold; `None` if fewer than two stay or none faces the source.
/// `rest` and the members above the threshold occlude the others under the `visible`
/// weighting.
fn activation(
    scene: &Scene,
    members: &[PatchId],
    rest: Rest,
    to_source: Vec3,
    settings: &GroupingSettings,
    source: &Source,
    defer: bool,
) -> Option<ActiveGroup> {
    let r = to_source.length();
    let direction = to_source / r;
    let limit = settings.threshold.member_limit(source, direction);
    // Members that stay in the group, with their solid angles (zero if facing away).
    let mut kept: Vec<(PatchId, f64)> = Vec::with_capacity(members.len());
    let mut alone: Vec<PatchId> = Vec::new();
    for &p in members {
        let patch = scene.patch(p);
        let w = patch.area as f64 * patch.normal.dot(direction).max(0.0) as f64 / (r as f64 * r as f64);
        if settings.adaptive && w > limit {
            alone.push(p);
            continue;
        }
        kept.push((p, w));
    }
    // A group of one is just a patch.
    if kept.len() < 2 {
        return None;
    }
    // What else of the group could hide the kept members: only what faces the source is drawn,
    // as for the members themselves.
    let occluders = || -> Vec<PatchId> {
        let mut occluders = alone.clone();
        rest.occluders(direction, |p| occluders.push(p));
        occluders.retain(|&p| scene.patch(p).normal.dot(direction) > 0.0);
        occluders
    };
    let mut all: Vec<PatchId> = kept.iter().map(|&(p, _)| p).collect();
    all.sort_unstable();
    let size = settings.threshold.raster_side(kept.len());
    let view = View { direction, r, weighting: settings.weighting, source: *source, size };
    if defer {
        // As `shares` would refuse it: a group none of whose members face the source.
        if !kept.iter().any(|&(_, w)| w > 0.0) {
            return None;
        }
        let deferred = Deferred { occluders: occluders(), kept, view };
        return Some(ActiveGroup { members: Vec::new(), deferred: Some(deferred), all });
    }
    let shares = shares(scene, &kept, occluders, view)?;
    Some(ActiveGroup { members: shares, deferred: None, all })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{MeshSettings, builtin};
    use crate::solver::grouping::Threshold;
    use crate::solver::grouping::groups::AutoGrouping;
    use crate::solver::grouping::raster::{RASTER_SIZE, VisibilityRaster};
    use crate::solver::grouping::threshold::RECEIVED_SHARE;

    /// Deferring the shares changes nothing a shot sees: the same groups act, with the same
    /// members and shares, for strong and weak shots, near and far.
    #[test]
    fn deferred_shares_are_the_shares_planned_at_once() {
        let scene = builtin::build("desk", &MeshSettings::default()).unwrap().unwrap();
        let groups = Groups::automatic(&scene, &AutoGrouping::default());
        let keyboard = scene.object(scene.object_by_name("keyboard").unwrap()).patch_ids().next().unwrap();
        let shooters = [scene.emitters().next().unwrap(), keyboard, PatchId(0)];
        for weighting in [Weighting::Visible, Weighting::Paper, Weighting::Sum] {
            let settings = GroupingSettings { weighting, ..GroupingSettings::default() };
            for (&shooter, rays) in shooters.iter().zip([1_000_000, 16, 1000]) {
                let p = scene.patch(shooter);
                let source = Source { center: p.centroid, normal: Some(p.normal), rays, share: 1.0, group: None };
                let at_once = ReceivePlan::new(&scene, &groups, &settings, &source, false);
                let deferred = ReceivePlan::new(&scene, &groups, &settings, &source, true);
                // A deferred group whose members all turn out hidden has no shares: its members
                // receive alone, as they would had it not been planned.
                let acting: Vec<(Vec<PatchId>, Vec<Share>)> = deferred
                    .active
                    .iter()
                    .filter_map(|g| g.shares(&scene).map(|s| (g.all.clone(), s.into_owned())))
                    .collect();
                let planned: Vec<(Vec<PatchId>, Vec<Share>)> =
                    at_once.active.iter().map(|g| (g.all.clone(), g.members.clone())).collect();
                assert!(!planned.is_empty(), "{weighting:?}, shot of {rays} rays: no group acted");
                assert_eq!(acting, planned, "{weighting:?}, shot of {rays} rays from {shooter}");
            }
        }
    }

    /// Leaving out the members of a group that lie beside a part or behind it, seen from the
    /// source, changes nothing the part's raster sees: every member's visible area is the same
    /// as with the whole rest of the group drawn, for every node of the casing and keyboard
    /// seen from the light and from patches near them.
    #[test]
    fn occluders_passed_over_hide_nothing() {
        let scene = builtin::build("desk", &MeshSettings::default()).unwrap().unwrap();
        let groups = Groups::automatic(&scene, &AutoGrouping::default());
        let named = |name: &str| scene.object(scene.object_by_name(name).unwrap()).patch_ids().next().unwrap();
        let sources = [scene.emitters().next().unwrap(), PatchId(0), named("desk"), named("lamp")];
        let mut compared = 0;
        for id in groups.ids().filter(|&g| ["monitor_casing", "keyboard/0"].contains(&groups.group(g).name.as_str())) {
            let (nodes, ordered) = (groups.nodes(id), groups.ordered_members(id));
            for &source in &sources {
                let from = scene.patch(source).centroid;
                for (index, node) in nodes.iter().enumerate().step_by(7) {
                    let direction = (from - node.shape.center).normalize();
                    let (start, end) = (node.start as usize, node.end as usize);
                    let members = &ordered[start..end];
                    let mut culled = Vec::new();
                    Rest { nodes, ordered, part: index }.occluders(direction, |p| culled.push(p));
                    let all: Vec<PatchId> = ordered[..start].iter().chain(&ordered[end..]).copied().collect();
                    assert!(culled.iter().all(|p| all.contains(p)));
                    let seen = |occluders: &[PatchId]| {
                        VisibilityRaster::new(&scene, members, occluders, direction, RASTER_SIZE).visible_area
                    };
                    assert_eq!(seen(&culled), seen(&all), "node {index} of {} from {source}", groups.group(id).name);
                    compared += 1;
                }
            }
        }
        assert!(compared > 100, "{compared}");
    }

    /// Under both rules that follow a shot's strength, expected hits and the received share,
    /// the light's strong shot cuts the keyboard into small parts, while a weak shot from the
    /// same place takes each keyboard group whole.
    #[test]
    fn strong_shots_cut_groups_finely_and_weak_ones_use_them_whole() {
        let scene = builtin::build("desk", &MeshSettings::default()).unwrap().unwrap();
        let groups = Groups::automatic(&scene, &AutoGrouping::default());
        let keyboard: Vec<GroupId> = groups.ids().filter(|&g| groups.group(g).name.starts_with("keyboard")).collect();
        let light = scene.patch(scene.emitters().next().unwrap());
        // (threshold, the strong shot's rays and share, the weak one's)
        let rules = [
            (Threshold::ExpectedHits(10.0), (200_000, 1.0), (100, 1.0)),
            (Threshold::ReceivedShare(RECEIVED_SHARE), (10_000, 1.0), (10_000, 1e-6)),
        ];
        for (threshold, strong, weak) in rules {
            let settings = GroupingSettings { threshold, ..GroupingSettings::default() };
            let parts = |(rays, share)| {
                let source = Source { center: light.centroid, normal: Some(light.normal), rays, share, group: None };
                judge(&scene, &groups, &settings, &source, &keyboard, true)
            };
            let (strong, weak) = (parts(strong), parts(weak));
            assert_eq!(weak.len(), keyboard.len(), "{threshold:?}: a weak shot takes each keyboard group whole");
            assert!(strong.len() > 10 * weak.len(), "{threshold:?}: {} parts", strong.len());
            let largest = strong.iter().map(|p| p.all.len()).max().unwrap();
            let whole = keyboard.iter().map(|&g| groups.group(g).patches.len()).min().unwrap();
            assert!(
                largest * 10 < whole,
                "{threshold:?}: the strong shot's largest part has {largest} of {whole} members"
            );
        }
    }

    /// A received share of 0 tolerates no error: every part is split down to its members,
    /// which all act alone, so no group receives as one from any source, and grouped receiving
    /// is ungrouped receiving.
    #[test]
    fn no_tolerated_share_leaves_every_member_alone() {
        let scene = builtin::build("desk", &MeshSettings::default()).unwrap().unwrap();
        let groups = Groups::automatic(&scene, &AutoGrouping::default());
        let settings = GroupingSettings { threshold: Threshold::ReceivedShare(0.0), ..GroupingSettings::default() };
        let tolerant = GroupingSettings { threshold: Threshold::ReceivedShare(1.0), ..GroupingSettings::default() };
        let keyboard = scene.object(scene.object_by_name("keyboard").unwrap()).patch_ids().next().unwrap();
        for shooter in [scene.emitters().next().unwrap(), PatchId(0), keyboard] {
            let p = scene.patch(shooter);
            for share in [1.0, 1e-3, 1e-9] {
                let source = Source { center: p.centroid, normal: Some(p.normal), rays: 0, share, group: None };
                let plan = ReceivePlan::new(&scene, &groups, &settings, &source, false);
                assert_eq!(plan.grouped_patches, 0, "from {shooter}, share {share}");
                // Not vacuous: a rule that tolerates anything groups from the same source.
                let grouped = ReceivePlan::new(&scene, &groups, &tolerant, &source, false).grouped_patches;
                assert!(grouped > 100, "from {shooter}: {grouped} grouped");
            }
        }
    }
}
