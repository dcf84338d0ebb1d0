//! Hand-made groups as a model apart from egui: the edits a user makes in the groups panel as
//! commands, applied to the list of groups and the selection, each either done whole or refused
//! with a message that says why. A patch stays in at most one group, and a group an edit
//! leaves empty is dropped.

use std::collections::BTreeSet;

use crate::scene::PatchId;
use crate::solver::Group;

/// One edit of the hand-made groups; groups are named by their place in the list.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum GroupEdit {
    /// A new group of exactly the selection, taken out of any group it was in; a blank name
    /// takes the first unused `group N`.
    New(String),
    /// The selection joins the group, leaving any other it was in.
    Add(usize),
    /// The selection leaves the group.
    Remove(usize),
    Delete(usize),
    Rename(usize, String),
}

/// Applies `edit` to `groups` with `selection` the selected patches.
pub fn apply(groups: &mut Vec<Group>, selection: &BTreeSet<PatchId>, edit: GroupEdit) -> Result<(), String> {
    let needs_selection = matches!(edit, GroupEdit::New(_) | GroupEdit::Add(_) | GroupEdit::Remove(_));
    if needs_selection && selection.is_empty() {
        return Err(
            "select patches first: click, shift-click, or drag a rectangle with ctrl held or \"drag selects\" on"
                .into(),
        );
    }
    let index = match edit {
        GroupEdit::New(_) => None,
        GroupEdit::Add(i) | GroupEdit::Remove(i) | GroupEdit::Delete(i) | GroupEdit::Rename(i, _) => Some(i),
    };
    if let Some(i) = index.filter(|&i| i >= groups.len()) {
        return Err(format!("no group {} (there are {})", i + 1, groups.len()));
    }
    match edit {
        GroupEdit::New(name) => {
            let name = if name.trim().is_empty() { unused_name(groups) } else { name.trim().to_owned() };
            if groups.iter().any(|g| g.name == name) {
                return Err(format!("a group named '{name}' exists already"));
            }
            take_out(groups, selection, None);
            groups.push(Group { name, patches: selection.iter().copied().collect() });
        }
        GroupEdit::Add(i) => {
            let members: BTreeSet<PatchId> = groups[i].patches.iter().chain(selection).copied().collect();
            take_out(groups, selection, Some(i));
            groups[i].patches = members.into_iter().collect();
        }
        GroupEdit::Remove(i) => groups[i].patches.retain(|p| !selection.contains(p)),
        GroupEdit::Delete(i) => {
            groups.remove(i);
        }
        GroupEdit::Rename(i, name) => {
            let name = name.trim().to_owned();
            if name.is_empty() || groups.iter().enumerate().any(|(j, g)| j != i && g.name == name) {
                return Err(format!("cannot rename to '{name}': names must be unique and not empty"));
            }
            groups[i].name = name;
        }
    }
    groups.retain(|g| !g.patches.is_empty());
    Ok(())
}

/// Takes the selection out of every group but `keep`.
fn take_out(groups: &mut [Group], selection: &BTreeSet<PatchId>, keep: Option<usize>) {
    for (i, group) in groups.iter_mut().enumerate() {
        if Some(i) != keep {
            group.patches.retain(|p| !selection.contains(p));
        }
    }
}

fn unused_name(groups: &[Group]) -> String {
    (1..).map(|i| format!("group {i}")).find(|n| !groups.iter().any(|g| &g.name == n)).expect("unbounded")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn patches(ids: &[u32]) -> BTreeSet<PatchId> {
        ids.iter().map(|&i| PatchId(i)).collect()
    }

    fn group(name: &str, ids: &[u32]) -> Group {
        Group { name: name.into(), patches: ids.iter().map(|&i| PatchId(i)).collect() }
    }

    #[test]
    fn new_add_remove_and_delete_keep_each_patch_in_one_group() {
        let mut groups = vec![group("a", &[1, 2, 3])];
        apply(&mut groups, &patches(&[3, 4]), GroupEdit::New(" ".into())).unwrap();
        assert_eq!(groups, vec![group("a", &[1, 2]), group("group 1", &[3, 4])]);
        apply(&mut groups, &patches(&[2, 4, 5]), GroupEdit::Add(0)).unwrap();
        assert_eq!(groups, vec![group("a", &[1, 2, 4, 5]), group("group 1", &[3])]);
        apply(&mut groups, &patches(&[3]), GroupEdit::Remove(1)).unwrap();
        assert_eq!(groups, vec![group("a", &[1, 2, 4, 5])], "an emptied group is dropped");
        apply(&mut groups, &patches(&[]), GroupEdit::Delete(0)).unwrap();
        assert!(groups.is_empty());
    }

    #[test]
    fn edits_that_cannot_be_made_change_nothing_and_say_why() {
        let mut groups = vec![group("a", &[1]), group("b", &[2])];
        let before = groups.clone();
        let refused =
            |groups: &mut Vec<Group>, selection: &[u32], edit| apply(groups, &patches(selection), edit).unwrap_err();
        assert!(refused(&mut groups, &[], GroupEdit::New("c".into())).starts_with("select patches first"));
        assert_eq!(refused(&mut groups, &[3], GroupEdit::New("b".into())), "a group named 'b' exists already");
        assert_eq!(
            refused(&mut groups, &[], GroupEdit::Rename(0, "b".into())),
            "cannot rename to 'b': names must be unique and not empty"
        );
        assert_eq!(
            refused(&mut groups, &[], GroupEdit::Rename(1, "  ".into())),
            "cannot rename to '': names must be unique and not empty"
        );
        assert_eq!(refused(&mut groups, &[3], GroupEdit::Add(2)), "no group 3 (there are 2)");
        assert_eq!(refused(&mut groups, &[], GroupEdit::Delete(5)), "no group 6 (there are 2)");
        assert_eq!(groups, before);
        apply(&mut groups, &patches(&[]), GroupEdit::Rename(0, " c ".into())).unwrap();
        assert_eq!(groups[0].name, "c");
    }
}
