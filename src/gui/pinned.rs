//! Pinned runs: any number of previews kept while tuning, each with its settings, its colour and a label
//! naming what differs from the current settings (`k_s 0.5 -> 2`: the pinned value, then the current one).
//! The metrics grid gives each a column, the plots overlay its series in its colour, the 3D view draws its
//! path; *Restore* makes its settings the current ones (one undo step), *×* forgets it.

use eframe::egui;

use super::preview::Preview;
use crate::scenario::{Scenario, describe};

/// Pinned runs' colours, in turn.
pub const PALETTE: [[u8; 3]; 6] =
    [[255, 200, 80], [90, 220, 200], [240, 120, 200], [150, 200, 90], [255, 150, 150], [250, 140, 90]];

/// One pinned run.
#[derive(Clone, Debug)]
pub struct Pinned {
    /// P1, P2, … in the order pinned (kept when others are removed).
    pub name: String,
    pub preview: Preview,
    pub color: [u8; 3],
}

impl Pinned {
    /// What differs from `current`, as `key pinned -> current` labels; "the current settings" when nothing.
    pub fn label(&self, current: &Scenario) -> String {
        describe(&self.preview.scenario, current).unwrap_or_else(|| "the current settings".into())
    }

    pub fn color32(&self) -> egui::Color32 {
        let [r, g, b] = self.color;
        egui::Color32::from_rgb(r, g, b)
    }
}

/// What the user asked of the pinned list.
pub enum Action {
    Restore(usize),
    Remove(usize),
}

/// The list: each run's name in its colour, its label (`labels`, one per run, made by [`Pinned::label`]
/// when the settings change rather than every frame), Restore and ×.
pub fn list(ui: &mut egui::Ui, pinned: &[Pinned], labels: &[String]) -> Option<Action> {
    let mut action = None;
    for (i, (p, label)) in pinned.iter().zip(labels).enumerate() {
        ui.horizontal_wrapped(|ui| {
            ui.colored_label(p.color32(), egui::RichText::new(&p.name).strong());
            ui.label(label).on_hover_text("each key: the pinned value -> the current one");
            if ui.small_button(format!("Restore {}", p.name)).clicked() {
                action = Some(Action::Restore(i));
            }
            if ui.small_button(format!("× {}", p.name)).on_hover_text(format!("forget {}", p.name)).clicked() {
                action = Some(Action::Remove(i));
            }
        });
    }
    action
}
