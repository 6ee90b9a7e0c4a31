//! The loops as tuned, beside the preview: each loop axis's linear margins ([`crate::analysis::margins`]),
//! the Bode plot of L(e^{jωh}) of the loop chosen, and the observers' error poles in the complex plane with
//! their root locus as one gain of the chosen observer moves over a decade each way
//! ([`crate::control::observer::locus`]). All of it is recomputed when the settings change, never per frame.

use eframe::egui;
use egui_plot::{HLine, Legend, Line, MarkerShape, Plot, PlotPoints, Points, VLine};

use crate::analysis::margins::{LOOP_AXES as LOOPS, LoopModel, Margins};
use crate::control::observer::{ErrorGain, ObserverReport};
use crate::scenario::Scenario;

/// Points of the Bode plot, log-spaced from 0.01 Hz to the Nyquist frequency.
const BODE_POINTS: usize = 400;
/// Points of a root locus, log-spaced over factors 0.1 to 10 of the gain.
const LOCUS_POINTS: usize = 241;

/// The loops section's state.
pub struct Loops {
    /// Each loop axis's margins, or why the linear model does not hold for it.
    pub margins: Vec<(String, Result<Margins, String>)>,
    /// The loop the Bode plot shows (an index into [`LOOPS`]).
    pub bode_loop: usize,
    /// (log10 f in Hz, |L| in dB, ∠L in degrees) of that loop, or why there is none.
    bode: Result<Vec<[f64; 3]>, String>,
    pub observers: Vec<ObserverReport>,
    /// The observer and the gain the locus moves.
    pub locus_observer: usize,
    pub locus_gain: ErrorGain,
    /// The locus's poles (re, im), each as the factor moves, for the chosen observer and gain.
    locus: Vec<[f64; 2]>,
    settings: Option<Scenario>,
}

impl Loops {
    pub fn new(settings: &Scenario) -> Self {
        let mut loops = Self {
            margins: Vec::new(),
            bode_loop: 1,
            bode: Ok(Vec::new()),
            observers: Vec::new(),
            locus_observer: 0,
            locus_gain: ErrorGain::Beta3,
            locus: Vec::new(),
            settings: None,
        };
        loops.update(settings);
        loops
    }

    /// Recomputes everything for `settings` if they changed.
    pub fn update(&mut self, settings: &Scenario) {
        if self.settings.as_ref() == Some(settings) {
            return;
        }
        self.margins = LOOPS
            .iter()
            .map(|&(which, axis, name)| {
                let model = LoopModel::new(settings, which, axis);
                (name.to_string(), model.map(|m| m.margins()).map_err(|e| e.to_string()))
            })
            .collect();
        self.observers = crate::sim::observer_reports(settings);
        self.settings = Some(settings.clone());
        self.update_bode();
        self.update_locus();
    }

    fn update_bode(&mut self) {
        let Some(settings) = &self.settings else { return };
        let (which, axis, _) = LOOPS[self.bode_loop.min(LOOPS.len() - 1)];
        let crossover = self.margins.get(self.bode_loop).and_then(|(_, m)| m.as_ref().ok()?.gain_crossover_hz);
        self.bode = LoopModel::new(settings, which, axis).map_err(|e| e.to_string()).map(|model| {
            let two_pi = 2.0 * std::f64::consts::PI;
            let top = model.nyquist() * (1.0 - 1e-9);
            let omegas = crate::analysis::margins::log_space(0.01 * two_pi, top, BODE_POINTS);
            let bode = model.bode(&omegas);
            // Whole turns off the phase so that it reads −180° + PM at the gain crossover the margins report
            // (at the last point without one): unwrapped from the lowest frequency it can sit turns away.
            let at = match crossover {
                Some(f) => bode
                    .iter()
                    .enumerate()
                    .min_by(|a, b| (a.1.0 - two_pi * f).abs().total_cmp(&(b.1.0 - two_pi * f).abs()))
                    .map_or(bode.len() - 1, |(i, _)| i),
                None => bode.len() - 1,
            };
            let turns = (bode[at].2 / 360.0).ceil();
            bode.into_iter().map(|(w, db, deg)| [(w / two_pi).log10(), db, deg - 360.0 * turns]).collect()
        });
    }

    fn update_locus(&mut self) {
        self.locus.clear();
        let Some(report) = self.observers.get(self.locus_observer) else { return };
        let factors: Vec<f64> =
            (0..LOCUS_POINTS).map(|i| 10f64.powf(-1.0 + 2.0 * i as f64 / (LOCUS_POINTS - 1) as f64)).collect();
        for poles in crate::control::observer::locus(&report.polynomial, self.locus_gain, &factors) {
            self.locus.extend(poles.iter().map(|p| [p.re, p.im]));
        }
    }

    /// The Bode plot's points (log10 f in Hz, dB, degrees), or why the loop has none.
    pub fn bode_points(&self) -> Result<&[[f64; 3]], &str> {
        self.bode.as_deref().map_err(String::as_str)
    }

    /// The locus's poles (re, im), every factor's three.
    pub fn locus_points(&self) -> &[[f64; 2]] {
        &self.locus
    }

    /// The margins table, the Bode plot and the observers with their locus.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Loop margins");
        ui.label(
            "Linear, inside the boundary layer, at the control rate, reading the estimator's belief; attitude as an attitude test flies it; x and y on the tilt loop.",
        )
        .on_hover_text(
            "analysis::margins: the loop broken at the plant input; observer, hold, latency, motor lag and the estimator (sensor ages, filters) included",
        );
        self.margins_table(ui);
        let mut chosen = self.bode_loop;
        egui::ComboBox::from_label("Bode plot of").selected_text(LOOPS[chosen].2).show_ui(ui, |ui| {
            for (i, (_, _, name)) in LOOPS.iter().enumerate() {
                ui.selectable_value(&mut chosen, i, *name);
            }
        });
        if chosen != self.bode_loop {
            self.bode_loop = chosen;
            self.update_bode();
        }
        match &self.bode {
            Ok(points) => bode_plot(ui, points, self.margins.get(self.bode_loop).and_then(|(_, m)| m.as_ref().ok())),
            Err(why) => {
                ui.label(why);
            }
        }
        ui.separator();
        self.observers_ui(ui);
    }

    fn margins_table(&self, ui: &mut egui::Ui) {
        // Sideways in its own area where the panel is narrower than the table.
        egui::ScrollArea::horizontal().id_salt("margins").show(ui, |ui| self.margins_grid(ui));
    }

    fn margins_grid(&self, ui: &mut egui::Ui) {
        egui::Grid::new("margins").striped(true).show(ui, |ui| {
            for heading in ["loop", "gain margin", "phase margin", "delay margin"] {
                ui.strong(heading);
            }
            ui.end_row();
            for (name, m) in &self.margins {
                ui.label(name);
                match m {
                    Ok(m) if !m.stable => {
                        let red = egui::Color32::from_rgb(240, 90, 80);
                        let db = m.gain_margin_db.map_or(String::new(), |v| format!("{v:.1} dB"));
                        let pm = m.phase_margin_deg.map_or(String::new(), |v| format!("{v:.1}°"));
                        ui.colored_label(red, format!("UNSTABLE {db}"));
                        ui.colored_label(red, pm);
                        ui.label("");
                    }
                    Ok(m) => {
                        let db = |v: Option<f64>| v.map_or("none".to_string(), |v| format!("{v:.1} dB"));
                        ui.monospace(db(m.gain_margin_db));
                        ui.monospace(match (m.phase_margin_deg, m.gain_crossover_hz) {
                            (Some(pm), Some(f)) => format!("{pm:.1}° at {f:.2} Hz"),
                            _ => "none".into(),
                        });
                        ui.monospace(m.delay_margin_s.map_or("none".into(), |d| format!("{:.1} ms", 1e3 * d)));
                    }
                    Err(why) => {
                        ui.label(why);
                    }
                }
                ui.end_row();
            }
        });
    }

    fn observers_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Observers");
        if self.observers.is_empty() {
            ui.label("this controller has no observer");
            return;
        }
        for o in &self.observers {
            ui.label(format!("{} ({}): poles {}", o.name, o.axis, o.poles_text()));
            match o.violation() {
                None => ui.colored_label(
                    egui::Color32::from_rgb(110, 200, 110),
                    "stable (Routh–Hurwitz, discrete radius < 1)",
                ),
                Some(v) => ui.colored_label(egui::Color32::from_rgb(240, 90, 80), format!("UNSTABLE: {v}")),
            };
        }
        let (mut observer, mut gain) = (self.locus_observer.min(self.observers.len() - 1), self.locus_gain);
        ui.horizontal(|ui| {
            let name = |o: &ObserverReport| format!("{} ({})", o.name, o.axis);
            egui::ComboBox::from_label("Locus of").selected_text(name(&self.observers[observer])).show_ui(ui, |ui| {
                for (i, o) in self.observers.iter().enumerate() {
                    ui.selectable_value(&mut observer, i, name(o));
                }
            });
            egui::ComboBox::from_label("as it moves").selected_text(gain.name()).show_ui(ui, |ui| {
                for g in ErrorGain::ALL {
                    ui.selectable_value(&mut gain, g, g.name());
                }
            });
        });
        if (observer, gain) != (self.locus_observer, self.locus_gain) {
            (self.locus_observer, self.locus_gain) = (observer, gain);
            self.update_locus();
        }
        let current: Vec<[f64; 2]> = self.observers[observer].poles.clone();
        Plot::new("observer locus")
            .height(180.0)
            .legend(Legend::default())
            .x_axis_label("Re (1/s)")
            .y_axis_label("Im (1/s)")
            .allow_scroll(false)
            .show(ui, |p| {
                p.vline(VLine::new("", 0.0).color(egui::Color32::GRAY));
                p.points(
                    Points::new(format!("{} × 0.1 … 10", gain.name()), PlotPoints::from(self.locus.clone()))
                        .radius(1.2)
                        .color(egui::Color32::from_rgb(120, 160, 240)),
                );
                p.points(
                    Points::new("poles now", PlotPoints::from(current))
                        .shape(MarkerShape::Cross)
                        .radius(5.0)
                        .color(egui::Color32::from_rgb(240, 170, 60)),
                );
            });
    }
}

/// |L| (dB) and ∠L (deg) against log10 of the frequency, the 0 dB and −180° lines and the crossovers.
fn bode_plot(ui: &mut egui::Ui, points: &[[f64; 3]], margins: Option<&Margins>) {
    let crossover = margins.and_then(|m| m.gain_crossover_hz).map(f64::log10);
    let group = ui.make_persistent_id("bode x");
    let magnitude = ("|L| (dB)", 0.0, egui::Color32::from_rgb(120, 160, 240));
    let phase = ("phase (°)", -180.0, egui::Color32::from_rgb(240, 170, 60));
    for (column, (label, reference, color)) in [(1, magnitude), (2, phase)] {
        let series: Vec<[f64; 2]> = points.iter().map(|p| [p[0], p[column]]).collect();
        Plot::new(("bode", column))
            .height(110.0)
            .link_axis(group, [true, false])
            .x_axis_formatter(|mark, _| {
                let f = 10f64.powf(mark.value);
                if f >= 1.0 { format!("{f:.0} Hz") } else { format!("{f:.2} Hz") }
            })
            .y_axis_label(label)
            .allow_scroll(false)
            .show(ui, |p| {
                p.hline(HLine::new("", reference).color(egui::Color32::GRAY));
                if let Some(x) = crossover {
                    p.vline(VLine::new("", x).color(egui::Color32::DARK_GRAY));
                }
                p.line(Line::new(label, PlotPoints::from(series)).color(color));
            });
    }
}
