//! A solve as every front end sets it up: the groups a source names (none, objects, automatic,
//! a file, or any of those solved as bounding boxes) resolved against the scene, and the scene
//! the solver then works on, the real one or the bounding-box baseline's proxy, with the way
//! back to the real scene's patches. The command line, the report and the viewer start their
//! solves from here, so the rules of setting one up are written once.

use std::path::PathBuf;
use std::sync::Arc;

use glam::DVec3;

use crate::scene::Scene;
use crate::solver::boxes::BoundingBoxes;
use crate::solver::grouping::groups::{AutoGrouping, GroupError};
use crate::solver::{Groups, Mode, Settings, SettingsError, Solution, Solver, solution};
use crate::trace::SceneBvh;

/// Where a solve's groups come from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum GroupSource {
    /// Every patch on its own.
    None,
    /// One group per scene object with at least two patches.
    Objects,
    /// Found from the geometry ([`AutoGrouping::default`]).
    Auto,
    /// A groups JSON file.
    File(PathBuf),
    /// The groups of the inner source, each solved as its bounding box (the paper's rejected
    /// baseline); never nested.
    BoundingBoxes(Box<GroupSource>),
}

impl std::str::FromStr for GroupSource {
    type Err = String;

    /// `none`, `objects`, `auto`, `bbox` (`bbox:auto`), `bbox:SOURCE`, or a file's path.
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        Ok(match text {
            "" => return Err("an empty groups source: use none, objects, auto, a groups file or bbox[:SOURCE]".into()),
            "none" => GroupSource::None,
            "objects" => GroupSource::Objects,
            "auto" => GroupSource::Auto,
            "bbox" => GroupSource::BoundingBoxes(Box::new(GroupSource::Auto)),
            _ => match text.strip_prefix("bbox:") {
                Some(inner) => match inner.parse()? {
                    GroupSource::BoundingBoxes(_) => return Err(format!("'{text}': bounding boxes of bounding boxes")),
                    GroupSource::None => return Err(format!("'{text}': no groups to box")),
                    inner => GroupSource::BoundingBoxes(Box::new(inner)),
                },
                None => GroupSource::File(PathBuf::from(text)),
            },
        })
    }
}

impl std::fmt::Display for GroupSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GroupSource::None => f.write_str("none"),
            GroupSource::Objects => f.write_str("objects"),
            GroupSource::Auto => f.write_str("auto"),
            GroupSource::File(path) => write!(f, "{}", path.display()),
            GroupSource::BoundingBoxes(inner) => write!(f, "bbox:{inner}"),
        }
    }
}

impl GroupSource {
    /// The groups a solve in `mode` has unless told: none undirected, whose sweeps reach the
    /// smallest patches at a few rays each; automatic directed, where a shot costs the same
    /// whatever it carries. Ungrouped, desk's 1782 keyboard patches hardly shoot in two minutes,
    /// the ambient term spreads their light over the room, and the keyboard reads 22% dark;
    /// grouped, it reads within 2% (`docs/measured-defaults.md`).
    pub fn default_for(mode: Mode) -> GroupSource {
        match mode {
            Mode::Undirected => GroupSource::None,
            Mode::Directed => GroupSource::Auto,
        }
    }

    /// The groups it names on `scene` (for bounding boxes, the groups that are boxed).
    pub fn groups(&self, scene: &Scene) -> Result<Groups, GroupError> {
        Ok(match self {
            GroupSource::None => Groups::none(scene),
            GroupSource::Objects => Groups::by_object(scene),
            GroupSource::Auto => Groups::automatic(scene, &AutoGrouping::default()),
            GroupSource::File(path) => Groups::load(path, scene)?,
            GroupSource::BoundingBoxes(inner) => inner.groups(scene)?,
        })
    }

    pub fn is_bounding_boxes(&self) -> bool {
        matches!(self, GroupSource::BoundingBoxes(_))
    }
}

/// A scene and its groups, ready to solve: as they are, or for the bounding-box baseline as a
/// proxy scene with the groups boxed, whose solution is mapped back onto the real patches.
pub struct Setup {
    pub scene: Arc<Scene>,
    /// The groups as named (for the baseline, those boxed).
    pub groups: Groups,
    boxes: Option<BoundingBoxes>,
}

impl Setup {
    /// Resolves `source` on `scene`.
    pub fn new(scene: Arc<Scene>, source: &GroupSource) -> Result<Setup, GroupError> {
        let groups = source.groups(&scene)?;
        Ok(Setup::with_groups(scene, groups, source.is_bounding_boxes()))
    }

    /// `groups` on `scene`, solved as they are or, with `bounding_boxes`, as their boxes.
    pub fn with_groups(scene: Arc<Scene>, groups: Groups, bounding_boxes: bool) -> Setup {
        let boxes = bounding_boxes.then(|| BoundingBoxes::new(&scene, &groups));
        Setup { scene, groups, boxes }
    }

    /// The bounding-box baseline's proxy and mapping, if this is one.
    pub fn boxes(&self) -> Option<&BoundingBoxes> {
        self.boxes.as_ref()
    }

    /// A solver for this setup: on the real scene with its groups (reusing `bvh`, the real
    /// scene's, where one is given), or on the proxy without groups.
    pub fn solver(&self, bvh: Option<Arc<SceneBvh>>, settings: Settings) -> Result<Solver, SettingsError> {
        let (scene, groups) = match &self.boxes {
            Some(boxes) => (boxes.proxy().clone(), Groups::none(boxes.proxy())),
            None => (self.scene.clone(), self.groups.clone()),
        };
        let bvh = match bvh {
            Some(bvh) if self.boxes.is_none() => bvh,
            _ => Arc::new(SceneBvh::build(&scene)),
        };
        Solver::with_groups(scene, bvh, settings, groups)
    }

    /// What `solver` holds as a viewer shows it (with the ambient term), on the real patches.
    pub fn estimate(&self, solver: &Solver) -> Vec<DVec3> {
        solution::estimate_of(solver, &self.scene, self.boxes.as_ref())
    }

    /// What `solver` holds, on the real scene's patches and vertices.
    pub fn solution(&self, solver: &Solver) -> Solution {
        match &self.boxes {
            Some(boxes) => boxes.solution(&self.scene, &Solution::of(solver)),
            None => Solution::of(solver),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn group_sources_read_back_as_written_and_refuse_what_is_not_one() {
        for text in ["none", "objects", "auto", "groups.json", "bbox:auto", "bbox:objects", "bbox:my.json"] {
            let source: GroupSource = text.parse().unwrap();
            assert_eq!(source.to_string(), text);
        }
        assert_eq!("bbox".parse::<GroupSource>().unwrap(), GroupSource::BoundingBoxes(Box::new(GroupSource::Auto)));
        assert_eq!("bbox:bbox".parse::<GroupSource>().unwrap_err(), "'bbox:bbox': bounding boxes of bounding boxes");
        assert_eq!("bbox:none".parse::<GroupSource>().unwrap_err(), "'bbox:none': no groups to box");
        assert!("".parse::<GroupSource>().is_err());
    }

    #[test]
    fn a_bounding_box_setup_solves_the_proxy_and_answers_on_the_real_patches() {
        let scene = Arc::new(crate::scene::builtin::desk(&crate::scene::MeshSettings::default()).unwrap());
        let setup = Setup::new(scene.clone(), &"bbox:objects".parse().unwrap()).unwrap();
        let boxes = setup.boxes().expect("a baseline");
        let settings = Settings { max_iterations: Some(3), ..Settings::preview() };
        let mut solver = setup.solver(None, settings).unwrap();
        solver.run(|_, _| std::ops::ControlFlow::Continue(()));
        assert_eq!(solver.scene().patches.len(), boxes.proxy().patches.len());
        assert_eq!(setup.solution(&solver).patch_radiosity.len(), scene.patches.len());
        assert_eq!(setup.estimate(&solver).len(), scene.patches.len());
    }
}
