//! Who shoots next: the shooters (patches, then groups that shoot whole) ranked by the unshot
//! power each holds, in a tournament tree, so that finding the strongest costs nothing and a shot
//! updates only the shooters it touched. A scan of every patch per shot was more than half of a
//! solve with rays by power, whose late shots trace a few dozen rays each.
//!
//! A node holds the larger of its children's powers; ties go to the left, so among equals a
//! patch goes before a group and a lower id before a higher: the order a scan would find.
//! Every value is recomputed from the patches, never updated by differences, so the ranking
//! depends only on the unshot powers now, not on the order of the updates that made them.

use glam::DVec3;

use super::Shooter;
use super::grouping::groups::{GroupId, Groups};
use crate::scene::{PatchId, Scene};

pub(super) struct ShooterQueue {
    /// Leaves at `leaves..2 * leaves`: patch `i` at `leaves + i` (zero if in a group that
    /// shoots whole), group `g` at `leaves + patches + g` (zero if it does not), padded with
    /// zeros; node `k`'s children at `2k` and `2k + 1`.
    tree: Vec<f64>,
    /// Per group, whether it shoots whole; the members of one that does not (directed: too
    /// wide for its points to stand in for it) are ranked alone, by what each would shoot.
    whole: Vec<bool>,
    leaves: usize,
    patches: usize,
    /// Groups whose sum is to be redone, with a flag per group so each is listed once.
    stale: Vec<GroupId>,
    is_stale: Vec<bool>,
}

/// The power a patch's unshot radiosity stands for, as shooters are ranked by it: its
/// channels' magnitudes, since an overshot patch owes negative power.
fn power(scene: &Scene, unshot: &[DVec3], p: PatchId) -> f64 {
    (unshot[p.index()] * scene.patch(p).area as f64).abs().element_sum()
}

impl ShooterQueue {
    /// The queue of `scene`'s shooters holding `unshot`, group `g` shooting whole where
    /// `whole[g]`.
    pub fn new(scene: &Scene, groups: &Groups, whole: &[bool], unshot: &[DVec3]) -> ShooterQueue {
        let patches = scene.patches.len();
        let leaves = (patches + groups.len()).max(1).next_power_of_two();
        let mut queue = ShooterQueue {
            tree: vec![0.0; 2 * leaves],
            whole: whole.to_vec(),
            leaves,
            patches,
            stale: Vec::new(),
            is_stale: vec![false; groups.len()],
        };
        for p in scene.patch_ids() {
            if !queue.in_whole_group(groups, p) {
                queue.tree[leaves + p.index()] = power(scene, unshot, p);
            }
        }
        for g in groups.ids().filter(|g| whole[g.index()]) {
            queue.tree[leaves + patches + g.index()] = group_power(scene, groups, unshot, g);
        }
        for k in (1..leaves).rev() {
            queue.tree[k] = queue.tree[2 * k].max(queue.tree[2 * k + 1]);
        }
        queue
    }

    /// Ranks `changed` patches by their unshot radiosity now.
    pub fn update(
        &mut self,
        scene: &Scene,
        groups: &Groups,
        unshot: &[DVec3],
        changed: impl IntoIterator<Item = PatchId>,
    ) {
        for p in changed {
            match groups.of(p) {
                Some(g) if self.whole[g.index()] => {
                    if !self.is_stale[g.index()] {
                        self.is_stale[g.index()] = true;
                        self.stale.push(g);
                    }
                }
                _ => self.set(p.index(), power(scene, unshot, p)),
            }
        }
        for g in std::mem::take(&mut self.stale) {
            self.is_stale[g.index()] = false;
            self.set(self.patches + g.index(), group_power(scene, groups, unshot, g));
        }
    }

    /// The shooter with the most unshot power, if any holds some.
    pub fn strongest(&self) -> Option<Shooter> {
        if self.tree[1] <= 0.0 {
            return None;
        }
        let mut k = 1;
        while k < self.leaves {
            k = if self.tree[2 * k] >= self.tree[2 * k + 1] { 2 * k } else { 2 * k + 1 };
        }
        let leaf = k - self.leaves;
        Some(if leaf < self.patches {
            Shooter::Patch(PatchId(leaf as u32))
        } else {
            Shooter::Group(GroupId((leaf - self.patches) as u32))
        })
    }

    fn in_whole_group(&self, groups: &Groups, p: PatchId) -> bool {
        groups.of(p).is_some_and(|g| self.whole[g.index()])
    }

    fn set(&mut self, leaf: usize, value: f64) {
        let mut k = self.leaves + leaf;
        self.tree[k] = value;
        while k > 1 {
            k /= 2;
            let best = self.tree[2 * k].max(self.tree[2 * k + 1]);
            if self.tree[k] == best {
                break;
            }
            self.tree[k] = best;
        }
    }
}

fn group_power(scene: &Scene, groups: &Groups, unshot: &[DVec3], g: GroupId) -> f64 {
    groups.group(g).patches.iter().map(|&p| power(scene, unshot, p)).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use crate::scene::{MeshSettings, builtin};

    /// What a scan of every patch finds: the strongest patch outside the groups that shoot
    /// whole (the first of equals), unless such a group holds strictly more.
    fn scanned(scene: &Scene, groups: &Groups, whole: &[bool], unshot: &[DVec3]) -> Option<Shooter> {
        let mut best: Option<(Shooter, f64)> = None;
        for p in scene.patch_ids().filter(|&p| groups.of(p).is_none_or(|g| !whole[g.index()])) {
            let power = power(scene, unshot, p);
            if power > 0.0 && best.is_none_or(|(_, b)| power > b) {
                best = Some((Shooter::Patch(p), power));
            }
        }
        for g in groups.ids().filter(|g| whole[g.index()]) {
            let power = group_power(scene, groups, unshot, g);
            if power > 0.0 && best.is_none_or(|(_, b)| power > b) {
                best = Some((Shooter::Group(g), power));
            }
        }
        best.map(|(s, _)| s)
    }

    /// Through shots that zero a few patches and reflect onto others, ties included (equal
    /// powers drawn from a handful of values), the queue names the shooter a scan would: with
    /// no groups, with two, and with every object a group, every other one shooting whole.
    #[test]
    fn the_queue_names_the_shooter_a_scan_would() {
        let scene = builtin::cornell(&MeshSettings::default()).unwrap();
        let objects = Groups::by_object(&scene);
        let some: Vec<_> = objects.groups().iter().take(2).cloned().collect();
        let all_whole = |groups: &Groups| vec![true; groups.len()];
        let every_other: Vec<bool> = objects.ids().map(|g| g.index() % 2 == 0).collect();
        let cases = [
            (Groups::none(&scene), Vec::new()),
            (Groups::new(&scene, some).unwrap(), vec![true; 2]),
            (objects.clone(), all_whole(&objects)),
            (objects, every_other),
        ];
        for (groups, whole) in cases {
            let n = scene.patches.len();
            let mut rng = Rng::new(7);
            let mut unshot = vec![DVec3::ZERO; n];
            let mut queue = ShooterQueue::new(&scene, &groups, &whole, &unshot);
            assert_eq!(queue.strongest(), None);
            for _ in 0..400 {
                let changed: Vec<PatchId> =
                    (0..1 + rng.below(6)).map(|_| PatchId(rng.below(n as u64) as u32)).collect();
                for &p in &changed {
                    let level = rng.below(4) as f64;
                    unshot[p.index()] = DVec3::splat(level / scene.patch(p).area as f64);
                }
                queue.update(&scene, &groups, &unshot, changed);
                assert_eq!(queue.strongest(), scanned(&scene, &groups, &whole, &unshot));
            }
            assert_eq!(ShooterQueue::new(&scene, &groups, &whole, &unshot).strongest(), queue.strongest());
        }
    }
}
