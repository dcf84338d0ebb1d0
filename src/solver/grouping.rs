//! How groups receive in one iteration: the adaptive rule that decides, for the source that is
//! shooting, which groups act as one and which of their members act alone, and the weights by
//! which a group shares out what it receives.
//!
//! For a group `g` seen from the source, `r_g` is the distance from the group's centre to the
//! source and `d_g` the direction. A group whose source is inside it or nearer than a few group
//! radii is dissolved for the iteration, into the parts of its hierarchy that are far enough.
//! Under a rule that follows the shot's strength (expected hits, the received share) a part the
//! shot could light strongly is split too. Otherwise member `p` subtends
//! `w_p = A_p max(0, n_p . d_g) / r_g^2`; a member whose `w_p` is above the threshold leaves
//! the group for the iteration and receives as a patch. Members facing away get nothing.

use glam::{DVec3, Vec3};
use rayon::prelude::*;

use super::groups::{GroupId, Groups};
use super::sampling::tangent_frame;
use crate::scene::{PatchId, Scene};

/// How a group shares out the energy of a ray that hits it (undirected receiving).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
pub enum Weighting {
    /// In proportion to the members' solid angles, normalised by their sum: energy is right,
    /// but lit members come out too dark where members overlap (the paper's dilemma).
    Sum,
    /// The paper's answer: displayed radiosity normalised by the group's geometric solid angle
    /// (its silhouette), unshot radiosity by the sum of solid angles.
    Paper,
    /// In proportion to each member's visible projected area, from an orthographic depth
    /// raster of the group along the source direction: hidden members get nothing and the
    /// weights sum to the silhouette, so energy and shading are both right.
    Visible,
}

impl Weighting {
    pub fn name(self) -> &'static str {
        match self {
            Weighting::Sum => "sum",
            Weighting::Paper => "paper",
            Weighting::Visible => "visible",
        }
    }
}

/// Above what a member leaves its group for an iteration.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Threshold {
    /// A solid angle in steradians: members subtending more act alone.
    SolidAngle(f64),
    /// Undirected only: members expected to be hit by at least this many of the shot's rays
    /// act alone. Expected hits are about `R * w_p * cos(t_s) / pi`.
    ExpectedHits(f64),
    /// Undirected only, under the `visible` weighting: a group the shot's rays hit at least
    /// this many times per member acts whole and shares what they bring by form factors traced
    /// from its members to the shooter ([`TRACED_RAYS`] shadow rays a member); a group hit
    /// less often receives member by member, unless one patch's shot hits it a few times (8):
    /// that patch and group then keep shares traced once for all the patch's later shots, as
    /// the light's in every pass. So much light is worth the shadow rays, and the
    /// traced shares take in the shadows other objects cast on the group and the shooter's
    /// extent, which a raster from the shooter's centre misses (on desk, the light's shot, measured
    /// once against 10^8 rays ungrouped: the raster's shares 9.9% RMS off the keyboard's own
    /// light, form factors traced to its members' centroids 4.3%).
    TracedHits(f64),
    /// Directed only, the error-controlled rule: a part of a group's hierarchy, or a member,
    /// that the shot could give more than this share of the power the solve has still to shoot
    /// (the shot's share of the unshot power times the part's unoccluded form factor from the
    /// source, at most `cos(t_s) A / (pi r^2)`) is split, down to members acting alone, as
    /// hierarchical radiosity refines a link whose `B F` is too large. The light's first shots
    /// so take fine cuts, and the many weak late shots whole groups; the tolerance is relative
    /// to what is left to shoot, so it tightens as the solve goes on.
    ReceivedShare(f64),
}

impl Threshold {
    /// Whether shooting in `mode` can use it: directed grouping takes a solid angle or a
    /// received share, undirected anything but a received share.
    pub fn applies_to(self, mode: super::Mode) -> bool {
        match self {
            Threshold::SolidAngle(_) => true,
            Threshold::ExpectedHits(_) | Threshold::TracedHits(_) => mode == super::Mode::Undirected,
            Threshold::ReceivedShare(_) => mode == super::Mode::Directed,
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

    /// Under a rule that follows the shot's strength, the scale `s` at which a part or member
    /// the shot could reach with the share `f` of its power (`f = cos(t_s) A / (pi r^2)` for
    /// an area `A` facing it) is split or acts alone when `s f >= 1`: the rays per expected
    /// hit of an undirected shot, or the shot's share of the unshot power per tolerated share.
    fn split_scale(self, source: &Source) -> Option<f64> {
        match self {
            Threshold::ExpectedHits(hits) => Some(source.rays as f64 / hits),
            Threshold::ReceivedShare(share) => Some(source.share / share),
            Threshold::SolidAngle(_) | Threshold::TracedHits(_) => None,
        }
    }
}

/// The default traced-hits threshold: at most 64 shadow rays for each of a group's hits.
/// Desk, 60 s on two threads, automatic groups, a build for each pair (`grouprad solve desk
/// --anytime --max-seconds 60 --threads 2 --groups auto --reference R`): 0.5 hits and 32 rays a
/// member read the casing at 0.59% and the keyboard at 2.64%; 0.25 and 16 at 0.66% and 2.60%;
/// 0.25 and 4 at 0.95% and 2.81%; 0.25 and 1 at 1.59% and 3.95%.
pub const TRACED_HITS: f64 = 0.5;

/// Shadow rays a member traces under [`Threshold::TracedHits`].
pub const TRACED_RAYS: u32 = 32;

/// How groups behave.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GroupingSettings {
    pub weighting: Weighting,
    pub threshold: Threshold,
    /// Apply the adaptive rule; off, every group always acts whole (unless its source is in it).
    pub adaptive: bool,
    /// A group whose source is nearer than this many group radii is dissolved.
    pub dissolve_radii: f32,
    /// Directed: visibility rays per delta area per active group (the paper's `q`, 1 in its
    /// figures). Where some arrive and some do not, a shadow edge crosses the group and its
    /// members take their own shadow rays; with one ray a group is always seen whole or not.
    pub group_rays: u32,
    /// Directed: source points a shooting group shoots from (the paper's `n`).
    pub group_sources: u32,
}

impl GroupingSettings {
    /// The traced-hits rule's hits a member, where it applies: adaptive, under the `visible`
    /// weighting (see [`Threshold::TracedHits`]).
    pub fn traced_hits(&self) -> Option<f64> {
        match self.threshold {
            Threshold::TracedHits(hits) if self.adaptive && self.weighting == Weighting::Visible => Some(hits),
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
            dissolve_radii: 3.0,
            group_rays: GROUP_RAYS,
            group_sources: 12,
        }
    }
}

/// The default `q`: enough rays that a shadow edge across a group is seen (16 read desk's
/// automatic groups at 4.4% after 60 s, 4 at 4.8%, the paper's 1 at 7.6%).
pub const GROUP_RAYS: u32 = 16;

/// The paper's rule's solid angle for directed shooting, where one is asked for (`--threshold`,
/// the viewer's starting value): about what 10 expected hits mean to an undirected shot of
/// 10^4 rays (`10 pi / 10^4`).
pub const DIRECTED_SOLID_ANGLE: f64 = 3e-3;

/// The share of the unshot power above which directed shooting's error-controlled rule
/// ([`Threshold::ReceivedShare`]) splits a part of a group. Desk, automatic groups, 60 s on two
/// threads (`grouprad solve desk --mode directed --groups auto --received-share F --max-seconds
/// 60 --threads 2 --reference R`, three seeds each), scene, casing and keyboard errors: 1e-3
/// 3.98 to 4.01%, 2.95 to 2.96%, 18.0 to 18.3%; 3e-4 4.01 to 4.04%, 2.95 to 2.96%, 18.4 to
/// 18.9%; 1e-4 4.04 to 4.05%, 2.96 to 2.97%, 18.9 to 19.1%; 1e-5 (one seed) 4.10%, 3.47%,
/// 18.7%, its fine cuts costing shots (6059 in the 60 s against 6978). The solid-angle rule at
/// 3e-3 read 3.98 to 4.07%, 3.07 to 3.09% and 17.7 to 18.7%; ungrouped 4.60 to 4.84%, 2.91 to
/// 3.01% and 26.2 to 26.5%. 1e-3 and 3e-4 are level within the seeds' spread; the reports
/// were made with 3e-4, which is kept (how they compare at the report's 16 delta areas is not
/// measured).
pub const RECEIVED_SHARE: f64 = 3e-4;

/// The threshold grouping uses in `mode` when none is given: traced hits undirected, the
/// received share directed.
pub fn default_threshold(mode: super::Mode) -> Threshold {
    match mode {
        super::Mode::Undirected => Threshold::TracedHits(TRACED_HITS),
        super::Mode::Directed => Threshold::ReceivedShare(RECEIVED_SHARE),
    }
}

/// Most pixels on a side of a visibility raster.
pub const RASTER_SIZE: usize = 128;

/// Pixels on a side of the raster of `members` patches: about 64 a member, from 32 to
/// [`RASTER_SIZE`]. A strong undirected shot cuts groups into parts of a few members each, and
/// a raster of 16 384 pixels for each would cost far more than its rays.
pub fn raster_size(members: usize) -> usize {
    ((64.0 * members as f64).sqrt().ceil() as usize).clamp(32, RASTER_SIZE)
}

/// The raster side for `members` under `threshold`: expected hits are undirected shooting's,
/// whose strong shots cut groups into small parts and which reads only the shares, so its
/// rasters follow the part's size; directed shooting's rules (a solid angle, the received
/// share), which shade the vertices by each member's visible fraction, keep full rasters: on
/// desk, the received share at 1e-5 read the casing at 3.47% with them, 3.77% with rasters by
/// the part's size.
fn raster_side(threshold: Threshold, members: usize) -> usize {
    match threshold {
        Threshold::ExpectedHits(_) | Threshold::TracedHits(_) => raster_size(members),
        Threshold::SolidAngle(_) | Threshold::ReceivedShare(_) => RASTER_SIZE,
    }
}

/// Where the energy is coming from this iteration.
#[derive(Clone, Copy, Debug)]
pub(super) struct Source {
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
pub(super) struct ActiveGroup {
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
struct View {
    direction: Vec3,
    r: f32,
    weighting: Weighting,
    source: Source,
    size: usize,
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

#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Share {
    pub patch: PatchId,
    /// Fraction of the group's energy added to the member's displayed radiosity.
    pub display: f64,
    /// Fraction added to its unshot radiosity.
    pub unshot: f64,
    /// Fraction of its projected area that the other members leave visible from the source:
    /// from the raster under `visible`, 1 under `sum` and `paper`. Directed receiving scales
    /// the member's light by it, so shadows inside a group survive grouping.
    pub visible: f64,
}

/// The groups acting as one this iteration, and for each patch the one it belongs to.
pub(super) struct ReceivePlan {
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
pub(super) fn judge(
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
fn too_bright(node: &super::groups::Node, to_source: Vec3, settings: &GroupingSettings, source: &Source) -> bool {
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
    nodes: &'a [super::groups::Node],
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
    let limit = match (settings.threshold, settings.threshold.split_scale(source)) {
        (Threshold::SolidAngle(omega), _) => omega,
        // A member the shot reaches with `cos(t_s) w / pi` of its power, at scale `s`.
        (_, Some(scale)) => {
            let cos_source = source.normal.map_or(1.0, |n| (-n.dot(direction)).max(1e-6) as f64);
            std::f64::consts::PI / (scale.max(f64::MIN_POSITIVE) * cos_source)
        }
        // Traced hits: judged only where groups are kept whole (not adaptive).
        (_, None) => f64::INFINITY,
    };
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
    let size = raster_side(settings.threshold, kept.len());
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

/// The members' shares as `view` sees them; `None` when no member faces the source.
fn shares(
    scene: &Scene,
    members: &[(PatchId, f64)],
    occluders: impl FnOnce() -> Vec<PatchId>,
    view: View,
) -> Option<Vec<Share>> {
    let View { direction, r, weighting, source, size } = view;
    let facing: Vec<(PatchId, f64)> = members.iter().copied().filter(|&(_, w)| w > 0.0).collect();
    let total: f64 = facing.iter().map(|&(_, w)| w).sum();
    if facing.is_empty() || total <= 0.0 {
        return None;
    }
    let r2 = r as f64 * r as f64;
    let ids = || facing.iter().map(|&(p, _)| p).collect::<Vec<_>>();
    Some(match weighting {
        Weighting::Sum => facing
            .iter()
            .map(|&(patch, w)| Share { patch, display: w / total, unshot: w / total, visible: 1.0 })
            .collect(),
        Weighting::Paper => {
            // The paper's geometric solid angle is the members' own silhouette: no occluders.
            let raster = VisibilityRaster::new(scene, &ids(), &[], direction, size);
            let geometric = raster.silhouette_area() / r2;
            let display_norm = if geometric > 0.0 { geometric } else { total };
            facing
                .iter()
                .map(|&(patch, w)| Share { patch, display: w / display_norm, unshot: w / total, visible: 1.0 })
                .collect()
        }
        Weighting::Visible => {
            let raster = VisibilityRaster::new(scene, &ids(), &occluders(), direction, size);
            // A ray of the source reaches a member's visible area in proportion to the solid
            // angle it subtends and the source's cosine towards it: the nearest members of a
            // group three radii off, at half its distance, take four times the light of the
            // farthest, at one and a half times it.
            let spread: Vec<f64> = facing
                .iter()
                .zip(&raster.visible_area)
                .map(|(&(patch, _), &v)| {
                    let to_member = scene.patch(patch).centroid - source.center;
                    let d2 = to_member.length_squared().max(f32::MIN_POSITIVE) as f64;
                    let cos = source.normal.map_or(1.0, |n| (n.dot(to_member) as f64 / d2.sqrt()).max(0.0));
                    v * cos * r2 / d2
                })
                .collect();
            let (visible, reached): (f64, f64) = (raster.visible_area.iter().sum(), spread.iter().sum());
            if visible <= 0.0 || reached <= 0.0 {
                return None;
            }
            // A member covering few pixels reads its visible fraction coarsely (0, or twice
            // its area); it is drawn towards the group's mean fraction with the weight of
            // `PRIOR_PIXELS` pixels, so only members the raster resolves speak for themselves.
            let mean_fraction = visible / (total * r2);
            let prior = PRIOR_PIXELS * raster.full_pixel_area;
            facing
                .iter()
                .zip(&raster.visible_area)
                .zip(&spread)
                .map(|((&(patch, w), &v), &spread)| Share {
                    patch,
                    display: spread / reached,
                    unshot: spread / reached,
                    visible: (v + prior * mean_fraction) / (w * r2 + prior),
                })
                .collect()
        }
    })
}

/// See [`shares`]: how many pixels of evidence a member's visible fraction must outweigh, in
/// pixels of a full-sized raster of the same extent (a coarser raster of a small part weighs its
/// evidence by area, as a full one would).
const PRIOR_PIXELS: f64 = 16.0;

/// An orthographic depth raster of some patches seen from far along `direction`: which patch
/// is in front at each pixel, and so each patch's visible projected area.
pub struct VisibilityRaster {
    /// Per patch (in the order given), its visible projected area.
    pub visible_area: Vec<f64>,
    pixel_area: f64,
    /// The area of a pixel of a [`RASTER_SIZE`] raster of the same extent.
    full_pixel_area: f64,
    covered: usize,
}

impl VisibilityRaster {
    /// The `size x size` raster of `patches` seen from far off along `direction` (larger depth
    /// is nearer), hidden also by `occluders`, which are drawn but own no area. The raster spans
    /// the patches alone: occluders matter only where they cover them.
    pub fn new(
        scene: &Scene,
        patches: &[PatchId],
        occluders: &[PatchId],
        direction: Vec3,
        size: usize,
    ) -> VisibilityRaster {
        let (u_axis, v_axis) = tangent_frame(direction);
        let project = |p: Vec3| (p.dot(u_axis) as f64, p.dot(v_axis) as f64, p.dot(direction) as f64);
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for &p in patches {
            for c in scene.corner_positions(p) {
                let (u, v, _) = project(c);
                lo = [lo[0].min(u), lo[1].min(v)];
                hi = [hi[0].max(u), hi[1].max(v)];
            }
        }
        let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(f64::MIN_POSITIVE);
        let pixel = extent / size as f64;
        let mut depth = vec![f64::NEG_INFINITY; size * size];
        let mut owner = vec![u32::MAX; size * size];
        for (index, &p) in patches.iter().chain(occluders).enumerate() {
            let (triangles, n) = scene.patch_triangles(p);
            for t in &triangles[..n] {
                let q = t.map(|c| {
                    let (u, v, d) = project(c);
                    DVec3::new((u - lo[0]) / pixel, (v - lo[1]) / pixel, d)
                });
                rasterize(&q, size, |i, d| {
                    // Larger depth is nearer the source; ties to the earlier patch.
                    if d > depth[i] {
                        depth[i] = d;
                        owner[i] = index as u32;
                    }
                });
            }
        }
        let pixel_area = pixel * pixel;
        let mut visible_area = vec![0.0; patches.len()];
        let mut covered = 0;
        for &o in &owner {
            if (o as usize) < patches.len() {
                visible_area[o as usize] += pixel_area;
                covered += 1;
            }
        }
        let full_pixel_area = (extent / RASTER_SIZE as f64).powi(2);
        VisibilityRaster { visible_area, pixel_area, full_pixel_area, covered }
    }

    /// Area of the union of the patches' projections.
    pub fn silhouette_area(&self) -> f64 {
        self.covered as f64 * self.pixel_area
    }
}

/// Calls `plot(pixel index, depth)` for every pixel centre of a `size x size` grid inside the
/// triangle `q` (x, y in pixels, z the depth), by edge functions with a top-left fill rule so
/// that triangles sharing an edge never both take a pixel.
fn rasterize(q: &[DVec3; 3], size: usize, mut plot: impl FnMut(usize, f64)) {
    let area = (q[1].x - q[0].x) * (q[2].y - q[0].y) - (q[1].y - q[0].y) * (q[2].x - q[0].x);
    if area == 0.0 {
        return;
    }
    // Orient counter-clockwise so all edge functions are positive inside.
    let q = if area > 0.0 { *q } else { [q[0], q[2], q[1]] };
    let area = area.abs();
    let min_x = q.iter().map(|p| p.x).fold(f64::INFINITY, f64::min).floor().max(0.0) as usize;
    let max_x = (q.iter().map(|p| p.x).fold(f64::NEG_INFINITY, f64::max).ceil() as usize).min(size);
    let min_y = q.iter().map(|p| p.y).fold(f64::INFINITY, f64::min).floor().max(0.0) as usize;
    let max_y = (q.iter().map(|p| p.y).fold(f64::NEG_INFINITY, f64::max).ceil() as usize).min(size);
    let edge = |a: DVec3, b: DVec3, x: f64, y: f64| (b.x - a.x) * (y - a.y) - (b.y - a.y) * (x - a.x);
    // Top-left rule: an edge owns the pixels exactly on it if it is a left or top edge.
    let owns = |a: DVec3, b: DVec3| (b.y < a.y) || (b.y == a.y && b.x < a.x);
    for y in min_y..max_y {
        for x in min_x..max_x {
            let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
            let w0 = edge(q[1], q[2], px, py);
            let w1 = edge(q[2], q[0], px, py);
            let w2 = edge(q[0], q[1], px, py);
            let inside = |w: f64, a: DVec3, b: DVec3| w > 0.0 || (w == 0.0 && owns(a, b));
            if inside(w0, q[1], q[2]) && inside(w1, q[2], q[0]) && inside(w2, q[0], q[1]) {
                let depth = (w0 * q[0].z + w1 * q[1].z + w2 * q[2].z) / area;
                plot(y * size + x, depth);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{MeshSettings, builtin};
    use crate::solver::groups::AutoGrouping;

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
