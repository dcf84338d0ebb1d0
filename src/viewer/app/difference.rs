//! The difference view: what each pane is compared with (the other pane, or the reference),
//! and the key drawn in each view.

use egui::{Color32, Rect, Vec2};

use crate::analysis::reference::Reference;
use crate::scene::PatchId;
use crate::viewer::pane::{DIFFERENCE_SPAN, Pane, Shading, diverging};

use super::ViewerApp;

impl ViewerApp {
    /// What pane `i` of `panes` is compared with in the difference view: the reference where
    /// asked for (or where there is no other pane), else the other pane.
    fn compared_with<'a>(&'a self, panes: &'a [Pane], i: usize) -> Option<Compared<'a>> {
        if self.prefs.display.shading != Shading::Difference {
            return None;
        }
        let reference = self.reference.as_ref().filter(|_| self.prefs.display.against_reference || panes.len() < 2);
        if let Some((reference, _)) = reference {
            return Some(Compared::Reference(reference));
        }
        panes.iter().enumerate().find(|&(j, _)| j != i).map(|(_, other)| Compared::Pane(other))
    }

    /// Every patch's value of what pane `i` is compared with, and its name.
    pub(super) fn difference_against(&self, panes: &[Pane], i: usize) -> Option<(Vec<[f32; 3]>, String)> {
        let compared = self.compared_with(panes, i)?;
        Some(((0..self.scene.patches.len()).map(|p| compared.value(p)).collect(), compared.name()))
    }

    /// Patch `p`'s value of what pane `pane` is compared with, and its name.
    pub(super) fn difference_at(&self, pane: usize, p: PatchId) -> Option<([f32; 3], String)> {
        let compared = self.compared_with(&self.panes, pane)?;
        Some((compared.value(p.index()), compared.name()))
    }
}

/// What the difference view compares a pane with.
enum Compared<'a> {
    Reference(&'a Reference),
    Pane(&'a Pane),
}

impl Compared<'_> {
    fn value(&self, patch: usize) -> [f32; 3] {
        match self {
            Compared::Reference(r) => r.patch_radiosity[patch].as_vec3().to_array(),
            Compared::Pane(p) => p.patch_radiosity[patch],
        }
    }

    fn name(&self) -> String {
        match self {
            Compared::Reference(_) => "the reference".into(),
            Compared::Pane(p) => format!("the {} pane", p.label),
        }
    }
}

/// The difference view's key, in the lower left of a view `rect`: blue below, white alike, red
/// above, against `what` (or nothing to compare with).
pub(super) fn legend(painter: &egui::Painter, rect: Rect, what: Option<&str>) {
    let origin = rect.left_bottom() + Vec2::new(10.0, -34.0);
    let Some(what) = what else {
        let text = "difference: nothing to compare with (compare two panes, or load a reference)";
        let galley = painter.layout_no_wrap(text.into(), egui::FontId::proportional(13.0), Color32::WHITE);
        painter.rect_filled(
            Rect::from_min_size(origin - Vec2::splat(4.0), galley.size() + Vec2::splat(8.0)),
            4.0,
            Color32::from_black_alpha(170),
        );
        painter.galley(origin, galley, Color32::WHITE);
        return;
    };
    let (steps, width, height) = (41, 160.0, 10.0);
    // On a dark plate: the view under it may be white.
    let plate = Rect::from_min_size(
        origin - Vec2::new(6.0, 5.0),
        Vec2::new(width + 22.0 + 6.5 * (what.len() as f32 + 8.0), 36.0),
    );
    painter.rect_filled(plate, 4.0, Color32::from_black_alpha(170));
    for k in 0..steps {
        let d = (k as f64 / (steps - 1) as f64 * 2.0 - 1.0) * DIFFERENCE_SPAN;
        let [r, g, b] = diverging(d).map(|c| (crate::colour::linear_to_srgb(c) * 255.0) as u8);
        let x = origin.x + width * k as f32 / steps as f32;
        let cell = Rect::from_min_size(egui::pos2(x, origin.y), Vec2::new(width / steps as f32 + 0.5, height));
        painter.rect_filled(cell, 0.0, Color32::from_rgb(r, g, b));
    }
    let span = (DIFFERENCE_SPAN * 100.0) as i32;
    let font = egui::FontId::proportional(12.0);
    let below = origin.y + height + 2.0;
    painter.text(
        egui::pos2(origin.x, below),
        egui::Align2::LEFT_TOP,
        format!("-{span}%"),
        font.clone(),
        Color32::WHITE,
    );
    painter.text(
        egui::pos2(origin.x + width / 2.0, below),
        egui::Align2::CENTER_TOP,
        "0",
        font.clone(),
        Color32::WHITE,
    );
    painter.text(
        egui::pos2(origin.x + width, below),
        egui::Align2::RIGHT_TOP,
        format!("+{span}%"),
        font.clone(),
        Color32::WHITE,
    );
    painter.text(
        egui::pos2(origin.x + width + 10.0, origin.y - 1.0),
        egui::Align2::LEFT_TOP,
        format!("against {what}"),
        font,
        Color32::WHITE,
    );
}
