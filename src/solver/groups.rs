//! Groups of patches: small patches close together that receive and shoot energy as one
//! (the paper's sections 3 and 4). A patch belongs to at most one group; radiosities stay on
//! the members.
//!
//! Groups come from a JSON file, one per scene object, or none. The file names the scene and
//! its patch count so that a file made for another mesh is refused rather than misapplied:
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
}

/// A scene's groups: each patch in at most one.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Groups {
    groups: Vec<Group>,
    shapes: Vec<GroupShape>,
    of_patch: Vec<Option<GroupId>>,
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
        Groups { groups: Vec::new(), shapes: Vec::new(), of_patch: vec![None; scene.patches.len()] }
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
        Ok(Groups { groups, shapes, of_patch })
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

    /// Reads groups for `scene` from a JSON file, refusing a file made for another mesh.
    pub fn load(path: &Path, scene: &Scene) -> Result<Groups, GroupError> {
        let text = std::fs::read_to_string(path).map_err(|source| GroupError::Io { path: path.into(), source })?;
        let file: GroupsFile =
            serde_json::from_str(&text).map_err(|source| GroupError::Parse { path: path.into(), source })?;
        if file.scene != scene.name || file.patch_count != scene.patches.len() {
            return Err(GroupError::OtherScene {
                path: path.into(),
                file_scene: file.scene,
                file_count: file.patch_count,
                scene: scene.name.clone(),
                count: scene.patches.len(),
            });
        }
        Groups::new(scene, file.groups)
    }

    /// Writes the groups as JSON, atomically: to a temporary file beside `path`, then renamed
    /// over it, so a failure part-way leaves any old file whole.
    pub fn save(&self, path: &Path, scene: &Scene) -> std::io::Result<()> {
        let file =
            GroupsFile { scene: scene.name.clone(), patch_count: scene.patches.len(), groups: self.groups.clone() };
        let text = serde_json::to_string_pretty(&file).map_err(std::io::Error::other)?;
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let temporary = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
        std::fs::write(&temporary, text + "\n")?;
        std::fs::rename(&temporary, path).inspect_err(|_| {
            let _ = std::fs::remove_file(&temporary);
        })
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
    GroupShape { center, radius, area }
}
