//! The "Robustness band" section of the metrics panel: how many perturbed runs the preview flies beside
//! the nominal one, their seed, and the spread of each perturbed quantity (in percent on the sliders,
//! fractions in [`BandSpec`]). The contract of the draws is `crate::analysis::band`'s.

use eframe::egui;

use super::widgets::free_slider;
use crate::analysis::band::{BandSpec, MAX_MEMBERS, MAX_SPREAD};

/// Draws the section; returns true when the spec changed.
pub fn panel(ui: &mut egui::Ui, spec: &mut BandSpec) -> bool {
    let mut changed = false;
    egui::CollapsingHeader::new("Robustness band").default_open(true).show(ui, |ui| {
        changed |= ui
            .add(egui::Slider::new(&mut spec.members, 0..=MAX_MEMBERS).text("Band members"))
            .on_hover_text("perturbed runs beside the nominal one (0: no band)")
            .changed();
        changed |= ui.add(egui::Slider::new(&mut spec.seed, 1..=1000).text("Band seed")).changed();
        let s = &mut spec.spreads;
        let max = 100.0 * MAX_SPREAD;
        for (label, value) in [
            ("Mass spread", &mut s.mass),
            ("Inertia spread", &mut s.inertia),
            ("Force disturbance spread", &mut s.force_disturbance),
            ("Torque disturbance spread", &mut s.torque_disturbance),
            ("Sensor noise spread", &mut s.sensor_noise),
        ] {
            let mut percent = 100.0 * *value;
            if free_slider(ui, label, &mut percent, 0.0..=max, "±%", false) {
                *value = percent / 100.0;
                changed = true;
            }
        }
        ui.label(
            egui::RichText::new(
                "each member scales each quantity by 1 + s·u, u uniform in [−1, 1] from (seed, member): \
                 the same draws whatever the settings; the controller keeps the nominal model",
            )
            .small(),
        );
    });
    changed
}
