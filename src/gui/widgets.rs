//! Small widgets for parameters: sliders with typed entry, units and ranges, for scalars and per-axis
//! vectors. Each returns whether it changed the value. A key's slider takes the key's [`Limit`], the one
//! its check reads: the unit shown is the check's, and the slider's span is cut to the allowed range.

use std::ops::RangeInclusive;

use eframe::egui;
use glam::DVec3;

pub use crate::support::check::Limit;

/// A key's slider: dragged over `span` (cut to the key's allowed range), in the key's unit; `log` for
/// parameters that span decades. A value typed beyond the span is kept when the key allows it, and held
/// at the allowed range's edge when not; a value loaded from a file is never changed by being shown.
pub fn slider(
    ui: &mut egui::Ui,
    label: &str,
    value: &mut f64,
    span: RangeInclusive<f64>,
    limit: Limit,
    log: bool,
) -> bool {
    let changed = labelled(ui, label, value, limit.inside(span), limit.unit, log, egui::SliderClamping::Never);
    if changed {
        *value = limit.clamp(*value);
    }
    changed
}

/// A slider of a value that is no scenario key (a band's spread, an outage's window), with its unit and
/// held to its range.
pub fn free_slider(
    ui: &mut egui::Ui,
    label: &str,
    value: &mut f64,
    range: RangeInclusive<f64>,
    unit: &str,
    log: bool,
) -> bool {
    labelled(ui, label, value, range, unit, log, egui::SliderClamping::Always)
}

fn labelled(
    ui: &mut egui::Ui,
    label: &str,
    value: &mut f64,
    range: RangeInclusive<f64>,
    unit: &str,
    log: bool,
    clamping: egui::SliderClamping,
) -> bool {
    let suffix = if unit.is_empty() { String::new() } else { format!(" {unit}") };
    ui.add(egui::Slider::new(value, range).text(label).suffix(suffix).logarithmic(log).clamping(clamping)).changed()
}

/// A three-component key: one slider that sets all axes, and per-axis sliders in a fold-out.
pub fn vec3(
    ui: &mut egui::Ui,
    label: &str,
    value: &mut DVec3,
    span: RangeInclusive<f64>,
    limit: Limit,
    log: bool,
    axes: [&str; 3],
) -> bool {
    let mut changed = false;
    let uniform = value.x == value.y && value.y == value.z;
    let mut all = if uniform { value.x } else { (value.x + value.y + value.z) / 3.0 };
    let name = if uniform { label.to_string() } else { format!("{label} (mean)") };
    if slider(ui, &name, &mut all, span.clone(), limit, log) {
        *value = DVec3::splat(all);
        changed = true;
    }
    egui::CollapsingHeader::new(format!("{label} per axis")).id_salt(label).show(ui, |ui| {
        for (i, axis) in axes.iter().enumerate() {
            changed |= slider(ui, &format!("{label} {axis}"), &mut value[i], span.clone(), limit, log);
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
