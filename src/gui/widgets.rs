//! Small widgets for parameters: sliders with typed entry, units and ranges, for scalars and per-axis
//! vectors. Each returns whether it changed the value.

use std::ops::RangeInclusive;

use eframe::egui;
use glam::DVec3;

/// A labelled slider with a unit; `log` for parameters that span decades.
pub fn slider(
    ui: &mut egui::Ui,
    label: &str,
    value: &mut f64,
    range: RangeInclusive<f64>,
    unit: &str,
    log: bool,
) -> bool {
    let suffix = if unit.is_empty() { String::new() } else { format!(" {unit}") };
    ui.add(
        egui::Slider::new(value, range)
            .text(label)
            .suffix(suffix)
            .logarithmic(log)
            .clamping(egui::SliderClamping::Always),
    )
    .changed()
}

/// A three-component parameter: one slider that sets all axes, and per-axis sliders in a fold-out.
pub fn vec3(
    ui: &mut egui::Ui,
    label: &str,
    value: &mut DVec3,
    range: RangeInclusive<f64>,
    unit: &str,
    log: bool,
    axes: [&str; 3],
) -> bool {
    let mut changed = false;
    let uniform = value.x == value.y && value.y == value.z;
    let mut all = if uniform { value.x } else { (value.x + value.y + value.z) / 3.0 };
    let name = if uniform { label.to_string() } else { format!("{label} (mean)") };
    if slider(ui, &name, &mut all, range.clone(), unit, log) {
        *value = DVec3::splat(all);
        changed = true;
    }
    egui::CollapsingHeader::new(format!("{label} per axis")).id_salt(label).show(ui, |ui| {
        for (i, axis) in axes.iter().enumerate() {
            changed |= slider(ui, &format!("{label} {axis}"), &mut value[i], range.clone(), unit, log);
        }
    });
    changed
}

/// A combo box over `options`, showing each by `name`.
pub fn choice<T: PartialEq + Copy>(
    ui: &mut egui::Ui,
    label: &str,
    value: &mut T,
    options: &[T],
    name: impl Fn(T) -> &'static str,
) -> bool {
    let before = *value;
    egui::ComboBox::from_label(label).selected_text(name(*value)).show_ui(ui, |ui| {
        for &option in options {
            ui.selectable_value(value, option, name(option));
        }
    });
    *value != before
}
