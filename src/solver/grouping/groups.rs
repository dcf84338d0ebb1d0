//! Groups of patches: small patches close together that receive and shoot energy as one
//! (the paper's sections 3 and 4). A patch belongs to at most one group; radiosities stay on
//! the members.
//!
//! Groups come from a JSON file, one per scene object, found from the geometry
//! ([`AutoGrouping`]), or none. The file names the scene and
//! its patch count so that a file made for another mesh is refused rather than misapplied (a
//! file of the mesh as built also serves the mesh refined from it):
//!
//! ```json
//! {"scene": "desk", "patch_count": 2843,
//!  "groups": [{"name": "keyboard", "patches": [1684, 1685, 1686]}]}
//! ```

use std::path::{Path, PathBuf};

use glam::{DVec3, Vec3};
use serde::{Deserialize, Serialize};

use crate::scene::{PatchId, Scene};

/// Index of a group in [`Groups`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct GroupId(pub u32);

impl GroupId {
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

impl std::fmt::Display for GroupId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.0)
    }
}

/// A named set of patches.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Group {
    pub name: String,
    pub patches: Vec<PatchId>,
}

/// The geometry of a group that the adaptive rule needs: its area-weighted centre and the
/// radius of the sphere about it that holds every member's corners.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GroupShape {
    pub center: Vec3,
    pub radius: f32,
    pub area: f64,
    /// The share of the members' area that faces the centre: near 1 for a room's walls, which
    /// wrap what they light, 0 for a box seen from outside or a flat group.
    pub inward: f64,
    /// `|sum n A| / sum A` over the members: 0 where they face every way alike (a room's
    /// walls, a closed box), 1 for a flat group.
    pub openness: f64,
}

impl GroupShape {
    /// Whether the group wraps what it lights: most of its area faces its centre, from all
    /// sides alike (its area-weighted normals cancel to a tenth), as a room's walls do, so that
    /// its light cannot leave from points around it, which would stand outside the room.
    /// Plates facing each other (a lamp and what it lights, two quads at an angle) face their
    /// centre but are open to the sides, and do not wrap.
    pub fn wraps(&self) -> bool {
        self.inward > 0.5 && self.openness < 0.1
    }
}

/// A node of a group's hierarchy: a spatially compact subset of its members (a contiguous
/// range of [`Groups::ordered_members`]), split in two at the median of its longest axis until
/// no more than [`LEAF_MEMBERS`] remain. The adaptive rule takes a coarser or finer cut of it
/// for each source, as clustering in hierarchical radiosity does.
#[derive(Clone, Debug, PartialEq)]
pub struct Node {
    pub start: u32,
    pub end: u32,
    pub shape: GroupShape,
    /// Indices of the two children in the group's node list, if split.
    pub children: Option<[u32; 2]>,
}

/// Nodes with at most this many members are not split further.
pub const LEAF_MEMBERS: usize = 8;

/// A scene's groups: each patch in at most one.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Groups {
    groups: Vec<Group>,
    shapes: Vec<GroupShape>,
    of_patch: Vec<Option<GroupId>>,
    /// Per group, its members in hierarchy order and its nodes (the root first).
    hierarchies: Vec<(Vec<PatchId>, Vec<Node>)>,
}

/// Why a set of groups cannot be used, naming the group, patch or file.
#[derive(Debug, thiserror::Error)]
pub enum GroupError {
    #[error("group '{group}' names patch {patch}, but the scene has {count} patches (0 to {last})", last = .count.saturating_sub(1))]
    UnknownPatch { group: String, patch: u32, count: usize },
    #[error("patch {patch} is in group '{first}' and again in group '{second}': a patch belongs to at most one group")]
    TwoGroups { patch: u32, first: String, second: String },
    #[error("group '{group}' has no patches")]
    Empty { group: String },
    #[error("no object '{object}' in {scene}")]
    UnknownObject { object: String, scene: String },
    #[error("{}: cannot read: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{}: not a groups file: {source}", path.display())]
    Parse { path: PathBuf, source: serde_json::Error },
    #[error("{}: made for scene '{file_scene}' with {file_count} patches, not '{scene}' with {count}", path.display())]
    OtherScene { path: PathBuf, file_scene: String, file_count: usize, scene: String, count: usize },
}

#[derive(Serialize, Deserialize)]
struct GroupsFile {
    scene: String,
    patch_count: usize,
    groups: Vec<Group>,
}

impl Groups {
    /// No groups: every patch on its own.
    pub fn none(scene: &Scene) -> Groups {
        Groups { of_patch: vec![None; scene.patches.len()], ..Default::default() }
    }

    /// The given groups, checked: every patch exists, none is in two groups, none is empty.
    pub fn new(scene: &Scene, groups: Vec<Group>) -> Result<Groups, GroupError> {
        let count = scene.patches.len();
        let mut of_patch: Vec<Option<GroupId>> = vec![None; count];
        for (g, group) in groups.iter().enumerate() {
            if group.patches.is_empty() {
                return Err(GroupError::Empty { group: group.name.clone() });
            }
            for &p in &group.patches {
                let slot = of_patch.get_mut(p.index()).ok_or_else(|| GroupError::UnknownPatch {
                    group: group.name.clone(),
                    patch: p.0,
                    count,
                })?;
                if let Some(first) = *slot {
                    return Err(GroupError::TwoGroups {
                        patch: p.0,
                        first: groups[first.index()].name.clone(),
                        second: group.name.clone(),
                    });
                }
                *slot = Some(GroupId(g as u32));
            }
        }
        let shapes = groups.iter().map(|g| shape_of(scene, &g.patches)).collect();
        let hierarchies = groups.iter().map(|g| hierarchy(scene, &g.patches)).collect();
        Ok(Groups { groups, shapes, of_patch, hierarchies })
    }

    /// A group's members in the order its hierarchy's ranges refer to.
    pub fn ordered_members(&self, id: GroupId) -> &[PatchId] {
        &self.hierarchies[id.index()].0
    }

    /// A group's hierarchy, the root (all members) first.
    pub fn nodes(&self, id: GroupId) -> &[Node] {
        &self.hierarchies[id.index()].1
    }

    /// One group per scene object with at least two patches.
    pub fn by_object(scene: &Scene) -> Groups {
        let groups = scene
            .objects
            .iter()
            .filter(|o| o.patch_count() >= 2)
            .map(|o| Group { name: o.name.clone(), patches: o.patch_ids().collect() })
            .collect();
        Groups::new(scene, groups).expect("objects are disjoint and within the scene")
    }

    /// One group for each object named, holding its patches.
    pub fn of_objects(scene: &Scene, names: &[String]) -> Result<Groups, GroupError> {
        let groups = names
            .iter()
            .map(|name| {
                let id = scene
                    .object_by_name(name)
                    .ok_or_else(|| GroupError::UnknownObject { object: name.clone(), scene: scene.name.clone() })?;
                Ok(Group { name: name.clone(), patches: scene.object(id).patch_ids().collect() })
            })
            .collect::<Result<Vec<_>, GroupError>>()?;
        Groups::new(scene, groups)
    }

    pub fn len(&self) -> usize {
        self.groups.len()
    }

    pub fn is_empty(&self) -> bool {
        self.groups.is_empty()
    }

    pub fn group(&self, id: GroupId) -> &Group {
        &self.groups[id.index()]
    }

    pub fn shape(&self, id: GroupId) -> &GroupShape {
        &self.shapes[id.index()]
    }

    pub fn ids(&self) -> impl Iterator<Item = GroupId> + use<> {
        (0..self.groups.len() as u32).map(GroupId)
    }

    pub fn groups(&self) -> &[Group] {
        &self.groups
    }

    /// The group a patch belongs to, if any.
    pub fn of(&self, patch: PatchId) -> Option<GroupId> {
        self.of_patch.get(patch.index()).copied().flatten()
    }

    /// Reads groups for `scene` from a JSON file, refusing a file made for another mesh. A file
    /// made for the mesh as built serves the mesh refined from it: each group takes every piece
    /// of its patches (a patch dropped as covered takes none, and a group left with none is
    /// dropped).
    pub fn load(path: &Path, scene: &Scene) -> Result<Groups, GroupError> {
        let text = std::fs::read_to_string(path).map_err(|source| GroupError::Io { path: path.into(), source })?;
        let file: GroupsFile =
            serde_json::from_str(&text).map_err(|source| GroupError::Parse { path: path.into(), source })?;
        let other_scene = |file: GroupsFile| GroupError::OtherScene {
            path: path.into(),
            file_scene: file.scene,
            file_count: file.patch_count,
            scene: scene.name.clone(),
            count: scene.patches.len(),
        };
        if file.scene != scene.name {
            return Err(other_scene(file));
        }
        if file.patch_count == scene.patches.len() {
            return Groups::new(scene, file.groups);
        }
        match &scene.refinement {
            Some(refinement) if refinement.coarse_patches == file.patch_count => {
                let mut pieces = vec![Vec::new(); refinement.coarse_patches];
                for (piece, parent) in refinement.parent.iter().enumerate() {
                    pieces[parent.index()].push(PatchId(piece as u32));
                }
                let mut groups = Vec::with_capacity(file.groups.len());
                for group in file.groups {
                    let mut patches = Vec::new();
                    for p in &group.patches {
                        let of = pieces.get(p.index()).ok_or_else(|| GroupError::UnknownPatch {
                            group: group.name.clone(),
                            patch: p.0,
                            count: file.patch_count,
                        })?;
                        patches.extend_from_slice(of);
                    }
                    if !patches.is_empty() {
                        groups.push(Group { name: group.name, patches });
                    }
                }
                Groups::new(scene, groups)
            }
            _ => Err(other_scene(file)),
        }
    }

    /// Writes the groups as JSON, atomically ([`crate::files::write_atomically`]): a failure
    /// part-way leaves any old file whole.
    pub fn save(&self, path: &Path, scene: &Scene) -> std::io::Result<()> {
        let file =
            GroupsFile { scene: scene.name.clone(), patch_count: scene.patches.len(), groups: self.groups.clone() };
        let text = serde_json::to_string_pretty(&file).map_err(std::io::Error::other)?;
        crate::files::write_atomically(path, (text + "\n").as_bytes())
    }
}

fn shape_of(scene: &Scene, patches: &[PatchId]) -> GroupShape {
    let (weighted, area) = patches.iter().fold((DVec3::ZERO, 0.0), |(w, a), &p| {
        let patch = scene.patch(p);
        (w + patch.centroid.as_dvec3() * patch.area as f64, a + patch.area as f64)
    });
    let center = if area > 0.0 { (weighted / area).as_vec3() } else { Vec3::ZERO };
    let radius = patches
        .iter()
        .flat_map(|&p| scene.corner_positions(p).collect::<Vec<_>>())
        .map(|c| c.distance(center))
        .fold(0.0f32, f32::max);
    let facing_centre: f64 = patches
        .iter()
        .map(|&p| scene.patch(p))
        .filter(|patch| patch.normal.dot(center - patch.centroid) > 1e-6 * radius)
        .map(|patch| patch.area as f64)
        .sum();
    let normals: DVec3 =
        patches.iter().map(|&p| scene.patch(p)).map(|patch| patch.normal.as_dvec3() * patch.area as f64).sum();
    let (inward, openness) = if area > 0.0 { (facing_centre / area, normals.length() / area) } else { (0.0, 1.0) };
    GroupShape { center, radius, area, inward, openness }
}

/// Builds a group's hierarchy by recursive median splits of its members' centroids.
fn hierarchy(scene: &Scene, members: &[PatchId]) -> (Vec<PatchId>, Vec<Node>) {
    let mut order = members.to_vec();
    let mut nodes = vec![Node { start: 0, end: order.len() as u32, shape: shape_of(scene, &order), children: None }];
    let mut pending = vec![0usize];
    while let Some(index) = pending.pop() {
        let (start, end) = (nodes[index].start as usize, nodes[index].end as usize);
        if end - start <= LEAF_MEMBERS {
            continue;
        }
        let slice = &mut order[start..end];
        let (lo, hi) = slice.iter().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &p| {
            let c = scene.patch(p).centroid;
            (lo.min(c), hi.max(c))
        });
        let axis = (hi - lo).max_position();
        let key = |p: &PatchId| scene.patch(*p).centroid[axis];
        slice.sort_by(|a, b| key(a).total_cmp(&key(b)).then(a.cmp(b)));
        let mid = start + slice.len() / 2;
        let mut child = |from: usize, to: usize| {
            nodes.push(Node {
                start: from as u32,
                end: to as u32,
                shape: shape_of(scene, &order[from..to]),
                children: None,
            });
            nodes.len() as u32 - 1
        };
        let children = [child(start, mid), child(mid, end)];
        nodes[index].children = Some(children);
        pending.extend(children.iter().map(|&c| c as usize));
    }
    (order, nodes)
}

/// Parameters of automatic grouping, as fractions of the scene's bounding-box diagonal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AutoGrouping {
    /// A patch is small when the side of a square of its area is below this.
    pub small_patch: f32,
    /// A group is close together when its radius is at most this.
    pub max_radius: f32,
    /// Fewer small patches than this are not worth a group.
    pub min_members: usize,
    /// A group has at most this many members. When a group shoots in directed mode every member
    /// shoots to every other and to what lies in the group's near field, so its shot costs its
    /// size times its near field's: bounded groups keep that cost, and every other per-group
    /// cost, bounded as a scene grows finer.
    pub max_members: usize,
}

impl Default for AutoGrouping {
    fn default() -> Self {
        AutoGrouping { small_patch: 0.01, max_radius: 0.1, min_members: 8, max_members: 1024 }
    }
}

impl Groups {
    /// Finds groups from the geometry alone: within each object, its small patches, split at the
    /// median of their longest axis until each part is close together and no larger than
    /// `max_members`; parts with too few patches are left alone. Groups never cross objects.
    pub fn automatic(scene: &Scene, params: &AutoGrouping) -> Groups {
        let diagonal = scene.bounds().diagonal();
        let small = params.small_patch * diagonal;
        let mut groups = Vec::new();
        for object in &scene.objects {
            let members: Vec<PatchId> = object.patch_ids().filter(|&p| scene.patch(p).area.sqrt() < small).collect();
            if members.len() < params.min_members {
                continue;
            }
            let (order, nodes) = hierarchy(scene, &members);
            // The coarsest nodes that are close together and small enough.
            let fits = |n: &Node| {
                n.shape.radius <= params.max_radius * diagonal && (n.end - n.start) as usize <= params.max_members
            };
            let mut parts: Vec<&Node> = Vec::new();
            let mut pending = vec![&nodes[0]];
            while let Some(node) = pending.pop() {
                match node.children {
                    Some([a, b]) if !fits(node) => {
                        pending.push(&nodes[b as usize]);
                        pending.push(&nodes[a as usize]);
                    }
                    _ => parts.push(node),
                }
            }
            let mut parts: Vec<Vec<PatchId>> = parts
                .into_iter()
                .filter(|n| (n.end - n.start) as usize >= params.min_members && fits(n))
                .map(|n| {
                    let mut patches = order[n.start as usize..n.end as usize].to_vec();
                    patches.sort_unstable();
                    patches
                })
                .collect();
            parts.sort();
            let single = parts.len() == 1;
            for (k, patches) in parts.into_iter().enumerate() {
                let name = if single { object.name.clone() } else { format!("{}/{k}", object.name) };
                groups.push(Group { name, patches });
            }
        }
        Groups::new(scene, groups).expect("automatic groups are disjoint and within the scene")
    }
}
