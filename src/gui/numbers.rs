//! The numbers panel: the live run's metrics (with its live fault, outage and streaming rows), the
//! whole-run preview's grid of A, B, the pinned runs and the band's worst, Pin A/B and the pinned list.

use eframe::egui;

use super::app::QuadsimApp;
use crate::analysis::band::Prediction;
use crate::metrics::{MetricDef, Metrics, format_value};

impl QuadsimApp {
    /// The numbers: the live run's metrics with its live faults and streaming, the whole-run preview's
    /// A/B/pinned/band grid, and the pinned runs.
    pub(super) fn numbers_panel(&mut self, ui: &mut egui::Ui) {
        // Folded at the start of a test signal's scenario, whose preview holds the same step metrics: the
        // loop margins, which tuning a loop starts from, are then on the first screen.
        let test = self.live.scenario.trajectory.test.is_on();
        egui::CollapsingHeader::new(egui::RichText::new("Live run").heading()).default_open(!test).show(ui, |ui| {
            self.stream_row(ui);
            let live = self.live.sim.metrics();
            ui.label(live.status_line());
            warn(ui, &live.warnings());
            self.live_fault_row(ui);
            self.live_outage_row(ui);
            if self.live.scenario != self.bench.settings {
                ui.colored_label(
                    egui::Color32::from_rgb(230, 180, 60),
                    "the settings changed: Restart with new gains to fly them",
                );
            }
            metrics_grid(ui, "live", &[Column::Run("live", &live)]);
        });
        ui.separator();
        ui.heading("Whole-run preview");
        if let Some(e) = &self.settings_error {
            ui.colored_label(egui::Color32::from_rgb(240, 90, 80), e);
        }
        // Settings that cannot act on the run (wind without drag, sensor noise with the ideal estimator, …).
        warn(ui, &self.bench.settings.warnings());
        match (&self.previous, &self.preview) {
            (_, None) => {
                ui.label("simulating…");
            }
            (previous, Some(b)) => {
                let settled = self.preview_settled();
                ui.label(format!(
                    "B: current settings, {} ({:.1} ms){}",
                    b.metrics.controller,
                    b.elapsed.as_secs_f64() * 1e3,
                    if settled { "" } else { " — updating…" }
                ));
                warn(ui, &b.metrics.warnings());
                let mut columns: Vec<Column> =
                    self.bench.pinned.iter().map(|p| Column::Run(p.name.as_str(), &p.preview.metrics)).collect();
                if let Some(a) = previous {
                    columns.push(Column::Run("A", &a.metrics));
                }
                columns.push(Column::Run("B", &b.metrics));
                match &b.band {
                    Some(Ok(band)) => {
                        let (diverged, first) = band.diverged();
                        ui.label(format!(
                            "band: {} runs (nominal + {} perturbed) in {:.0} ms{}",
                            band.members.len(),
                            band.members.len() - 1,
                            b.band_elapsed.unwrap_or_default().as_secs_f64() * 1e3,
                            match first {
                                Some(t) => format!(", {diverged} diverged (first at {t:.2} s)"),
                                None => ", none diverged".into(),
                            }
                        ));
                        columns.push(Column::Worst("band worst", &band.members));
                    }
                    Some(Err(e)) => {
                        ui.colored_label(egui::Color32::from_rgb(240, 90, 80), format!("band: {e}"));
                    }
                    None if b.spec.members > 0 => {
                        ui.label("band: simulating…");
                    }
                    None => {}
                }
                // Sideways inside the panel: with pinned runs the grid is wider than any panel (left to
                // grow, it pushed the panel's widgets off the window).
                egui::ScrollArea::horizontal().id_salt("preview grid").show(ui, |ui| {
                    metrics_grid(ui, "preview", &columns);
                });
            }
        }
        ui.horizontal(|ui| {
            ui.checkbox(&mut self.pin_a, "Pin A (keep it while tuning)");
            let ready = self.preview_settled();
            if ui
                .add_enabled(ready, egui::Button::new("Pin B"))
                .on_hover_text("keep this run beside the others")
                .clicked()
            {
                self.pin_current();
            }
        });
        if self.pinned_labels.1.as_ref() != Some(&self.bench.settings) {
            self.pinned_labels = (
                self.bench.pinned.iter().map(|p| p.label(&self.bench.settings)).collect(),
                Some(self.bench.settings.clone()),
            );
        }
        match super::pinned::list(ui, &self.bench.pinned, &self.pinned_labels.0) {
            Some(super::pinned::Action::Restore(i)) => self.restore_pinned(i),
            Some(super::pinned::Action::Remove(i)) => self.remove_pinned(i),
            None => {}
        }
    }
}

/// Warnings, one amber line each, as the command line prints them after a run.
fn warn(ui: &mut egui::Ui, warnings: &[String]) {
    for w in warnings {
        ui.colored_label(egui::Color32::from_rgb(230, 170, 60), format!("warning: {w}"));
    }
}

/// The metrics a control engineer watches while tuning, from the registry.
const GRID_METRICS: [&str; 7] = [
    "position_rmse_after_transient_m",
    "position_rmse_m",
    "attitude_rmse_after_transient_deg",
    "compensated_force_disturbance_estimation_rmse_n",
    "control_total_variation_after_transient_per_s",
    "thrust_min_n",
    "thrust_max_n",
];

/// The registry's step metrics (its `Window::Step` table entries): first in the grid when a run has a step
/// test.
fn step_metrics() -> impl Iterator<Item = &'static str> {
    crate::metrics::METRICS
        .iter()
        .filter(|d| d.table && d.window == crate::metrics::registry::Window::Step)
        .map(|d| d.key)
}

/// Added to the grid when a run has an estimator: how far its belief is from the truth, and what the
/// noise does to the rotors.
const SENSING_METRICS: [&str; 4] = [
    "belief_position_rmse_m",
    "belief_attitude_rmse_deg",
    "rotor_speed_std_after_transient_rad_s",
    "outage_max_error_m",
];

/// One column of a metrics grid: a run, or the worst of a band's members per metric and axis.
enum Column<'a> {
    Run(&'a str, &'a Metrics),
    Worst(&'a str, &'a [Prediction]),
}

impl Column<'_> {
    pub(super) fn name(&self) -> &str {
        match self {
            Column::Run(name, _) | Column::Worst(name, _) => name,
        }
    }

    pub(super) fn runs(&self) -> Vec<&Metrics> {
        match self {
            Column::Run(_, m) => vec![m],
            Column::Worst(_, members) => members.iter().map(|p| &p.metrics).collect(),
        }
    }

    /// The metric's values, per axis the worst over the column's runs: the lowest for a minimum (of
    /// thrust), the highest for everything else the grid shows (errors, variations, maxima).
    pub(super) fn values(&self, metric: &MetricDef) -> Vec<Option<f64>> {
        let lower_is_worse = metric.key.ends_with("_min_n");
        let mut worst: Vec<Option<f64>> = Vec::new();
        for m in self.runs() {
            let values = metric.values(m).unwrap_or_default();
            worst.resize(values.len().max(worst.len()), None);
            for (w, v) in worst.iter_mut().zip(values) {
                *w = match (*w, v) {
                    (Some(a), Some(b)) if a.is_nan() || b.is_nan() => Some(f64::NAN),
                    (Some(a), Some(b)) => Some(if lower_is_worse { a.min(b) } else { a.max(b) }),
                    (a, b) => a.or(b),
                };
            }
        }
        worst
    }

    pub(super) fn divergence(&self) -> String {
        let runs = self.runs();
        match (crate::analysis::band::diverged(runs.iter().copied()), runs.len()) {
            ((_, None), _) => "no".into(),
            ((_, Some(t)), 1) => format!("at {t:.2} s"),
            ((count, Some(t)), n) => format!("{count} of {n}, first at {t:.2} s"),
        }
    }
}

/// [`GRID_METRICS`] (after the registry's step metrics for a step test, before [`SENSING_METRICS`] with an estimator)
/// as a grid with one column per run (or band).
fn metrics_grid(ui: &mut egui::Ui, id: &str, columns: &[Column]) {
    // The metric's name wraps at 40 % of the panel, so that the values keep the rest; a grid still wider
    // scrolls sideways.
    // In a panel too narrow for a run's axes side by side (about 250 points a column), they stack.
    let width = ui.available_width();
    let label_width = (0.4 * width).max(140.0);
    let stacked = width < label_width + 250.0 * columns.len() as f32;
    egui::ScrollArea::horizontal().id_salt(id).show(ui, |ui| metrics_grid_rows(ui, id, columns, label_width, stacked));
}

fn metrics_grid_rows(ui: &mut egui::Ui, id: &str, columns: &[Column], label_width: f32, stacked: bool) {
    egui::Grid::new(id).striped(true).num_columns(columns.len() + 1).show(ui, |ui| {
        ui.label("");
        for c in columns {
            ui.strong(c.name());
        }
        ui.end_row();
        let sensing = columns.iter().flat_map(Column::runs).any(|m| m.belief_position_rmse_m.is_some());
        let extra = if sensing { &SENSING_METRICS[..] } else { &[] };
        let step = columns.iter().flat_map(Column::runs).any(|m| m.step_axis.is_some());
        let first: Vec<&str> = if step { step_metrics().collect() } else { Vec::new() };
        for key in first.iter().chain(&GRID_METRICS).chain(extra) {
            let metric = MetricDef::find(key).expect("a registered metric");
            ui.scope(|ui| {
                ui.set_max_width(label_width);
                ui.add(egui::Label::new(metric.heading()).wrap());
            });
            for c in columns {
                let values: Vec<String> = c.values(metric).into_iter().map(format_value).collect();
                ui.monospace(values.join(if stacked { "\n" } else { "  " }));
            }
            ui.end_row();
        }
        ui.label("diverged");
        for c in columns {
            ui.label(c.divergence());
        }
        ui.end_row();
    });
}
