//! The Tune panel: `quadsim tune`'s optimiser ([`crate::analysis::tune::optimise`], the same code and the
//! same checks) on the current settings, on its own thread: the keys to tune, the objective, the budget and,
//! for a robust tuning, the Monte Carlo draws to average over (`--robust N --vary KEY=DIST`). While it runs
//! the panel shows the evaluations against the budget, the best objective so far and the cost curve; Stop
//! ends it with the best point so far. Its result is flown in full and pinned like any pinned run, and
//! offered: Accept makes its settings the current ones (one undo step), Discard forgets it.

use std::sync::Arc;
use std::thread::JoinHandle;

use eframe::egui;
use egui_plot::{Legend, Line, Plot, PlotPoints, Points};

use crate::analysis::band::{Prediction, predict};
use crate::analysis::spec::{DIVERGED_COST, Objective, Variation};
use crate::analysis::tune::{TuneProgress, TuneStudy, Tuned, optimise};
use crate::scenario::Scenario;

/// The Tune panel's inputs and the tuning it runs.
pub struct Tuner {
    /// The keys to tune, comma-separated, as `--params` takes them.
    pub params: String,
    /// The objective, as `--objective` takes it.
    pub objective: String,
    pub budget: usize,
    /// Monte Carlo draws to average the objective over (0: the settings alone).
    pub robust_runs: usize,
    /// The draws' varied keys, `KEY=DIST` separated by `;` (a distribution holds commas).
    pub vary: String,
    pub seed: u64,
    job: Option<Job>,
    /// The finished tuning, pinned and waiting to be accepted or discarded.
    pub offer: Option<Offer>,
    /// Why the last tuning could not start or failed.
    pub error: Option<String>,
    /// The objective of each evaluation of the last tuning (kept once it ends).
    costs: Vec<f64>,
}

/// A tuning on its thread.
struct Job {
    progress: Arc<TuneProgress>,
    /// The keys it tunes, as it was started with them.
    params: Vec<String>,
    budget: usize,
    handle: JoinHandle<anyhow::Result<(Tuned, Prediction)>>,
    /// Its settings are no longer the app's (another scenario or session was opened): stopped, and its
    /// result dropped when it ends.
    abandoned: bool,
}

/// A finished tuning: its result, the tuned scenario's run and what it changed (`key start -> best`).
pub struct Finished {
    pub tuned: Tuned,
    pub run: Prediction,
    pub changes: String,
}

/// A finished tuning, pinned under `name`.
#[derive(Clone, Debug)]
pub struct Offer {
    pub name: String,
    pub start_cost: f64,
    pub best_cost: f64,
    pub evaluations: usize,
    pub stopped: bool,
    /// What the tuning changed, `key start -> best`.
    pub changes: String,
}

/// What the user asked of the panel.
pub enum Action {
    Start,
    Accept(String),
    Discard(String),
}

/// The keys a tuning of `settings` starts with: the tested axis's gains when a test signal flies (its
/// loop's c and k_s, or kp and kd for a PID), else the position loops' k_s and the boundary layer.
fn default_params(settings: &Scenario) -> String {
    let kind = settings.controller.kind;
    let test = &settings.trajectory.test;
    let (loop_name, axis) = if test.is_on() {
        (if test.axis.is_attitude() { "attitude" } else { "position" }, Some(test.axis.index()))
    } else {
        ("position", None)
    };
    let index = axis.map_or(String::new(), |i| format!("[{i}]"));
    let keys = if kind.is_sliding_mode() {
        match axis {
            Some(_) => [format!("controller.{loop_name}.c{index}"), format!("controller.{loop_name}.k_s{index}")],
            None => ["controller.position.k_s".into(), "controller.boundary_layer".into()],
        }
    } else {
        [format!("controller.pid.{loop_name}.kp{index}"), format!("controller.pid.{loop_name}.kd{index}")]
    };
    keys.join(", ")
}

/// The objective a tuning of `settings` starts with: settling, overshoot and the peak torque for a step
/// test, else the tracking error after the transient with a little of the control's variation.
fn default_objective(settings: &Scenario) -> String {
    let test = &settings.trajectory.test;
    if test.is_on() && test.kind == crate::world::signal::SignalKind::Step {
        "step_settling_time_s + 0.01*step_overshoot_pct + 0.01*step_peak_torque_nm.max".into()
    } else {
        crate::analysis::spec::EXAMPLE_OBJECTIVE.into()
    }
}

/// The numeric controller keys `settings`' controller reads: what the "add key" list offers (drawn every
/// frame while the list is open, so the settings are made a table once).
fn tunable_keys(settings: &Scenario) -> Vec<&'static str> {
    let kind = settings.controller.kind;
    let table = settings.to_table();
    let number = |v: &toml::Value| v.is_float() || v.is_integer();
    let numeric = |key: &str| {
        let segments: Vec<&str> = key.split('.').collect();
        crate::scenario::current_value(&table, &segments)
            .is_some_and(|v| number(&v) || v.as_array().is_some_and(|items| items.iter().all(number)))
    };
    crate::scenario::keys()
        .iter()
        .map(String::as_str)
        .filter(|k| k.starts_with("controller.") && !k.contains("[i]") && kind.ignores(k).is_none())
        .filter(|k| numeric(k))
        .collect()
}

impl Tuner {
    /// The panel for `settings`, with its default keys and objective.
    pub fn new(settings: &Scenario) -> Self {
        Self {
            params: default_params(settings),
            objective: default_objective(settings),
            budget: 40,
            robust_runs: 0,
            vary: "vehicle.mass=±10%; vehicle.inertia=±20%".into(),
            seed: 1,
            job: None,
            offer: None,
            error: None,
            costs: Vec::new(),
        }
    }

    /// The default keys and objective for `settings` (another scenario was opened).
    pub fn reset_inputs(&mut self, settings: &Scenario) {
        self.params = default_params(settings);
        self.objective = default_objective(settings);
    }

    /// The panel's inputs as the optimiser takes them, checked against `settings`.
    pub fn spec(&self, settings: &Scenario) -> anyhow::Result<TuneStudy> {
        let params: Vec<String> =
            self.params.split(',').map(str::trim).filter(|k| !k.is_empty()).map(String::from).collect();
        let variations = if self.robust_runs > 0 {
            self.vary
                .split(';')
                .map(str::trim)
                .filter(|v| !v.is_empty())
                .map(Variation::parse)
                .collect::<Result<_, _>>()?
        } else {
            Vec::new()
        };
        let spec = TuneStudy {
            objective: Objective::parse(&self.objective)?,
            params,
            budget: self.budget,
            robust_runs: self.robust_runs,
            variations,
            seed: self.seed,
            controller: None,
        };
        crate::analysis::tune::check(settings, &spec)?;
        Ok(spec)
    }

    /// Starts tuning `settings` on its own thread; an input that does not check is the panel's error.
    pub fn start(&mut self, settings: &Scenario) {
        if self.job.is_some() {
            return;
        }
        self.error = None;
        let spec = match self.spec(settings) {
            Ok(spec) => spec,
            Err(e) => {
                self.error = Some(format!("{e:#}"));
                return;
            }
        };
        let progress = Arc::new(TuneProgress::default());
        let watched = progress.clone();
        let base = settings.clone();
        let (budget, params) = (spec.budget, spec.params.clone());
        let spawned = std::thread::Builder::new().name("tune".into()).spawn(move || {
            let tuned = optimise(&base, &spec, &watched)?;
            let run = predict(&tuned.tuned, &|| false).expect("never cancelled");
            Ok((tuned, run))
        });
        match spawned {
            Ok(handle) => self.job = Some(Job { progress, params, budget, handle, abandoned: false }),
            Err(e) => self.error = Some(format!("cannot start the tuning: {e}")),
        }
    }

    /// True while a tuning runs.
    pub fn running(&self) -> bool {
        self.job.is_some()
    }

    /// Stops the running tuning at its next evaluation after its initial simplex (its best point so far is
    /// the result).
    pub fn stop(&self) {
        if let Some(job) = &self.job {
            job.progress.stop();
        }
    }

    /// Stops the running tuning and drops its result when it ends: the settings it tunes are gone.
    pub fn abandon(&mut self) {
        if let Some(job) = &mut self.job {
            job.progress.stop();
            job.abandoned = true;
        }
    }

    /// The finished tuning, if it has finished (with `wait`, once it has); its error is the panel's, an
    /// abandoned one is dropped.
    pub fn poll(&mut self, wait: bool) -> Option<Finished> {
        let job = self.job.as_ref()?;
        self.costs = job.progress.costs();
        if !wait && !job.handle.is_finished() {
            return None;
        }
        let job = self.job.take()?;
        let outcome = job.handle.join().unwrap_or_else(|_| Err(anyhow::anyhow!("the tuning thread panicked")));
        self.costs = job.progress.costs();
        match outcome {
            _ if job.abandoned => {
                self.costs.clear();
                None
            }
            Ok((tuned, run)) => {
                let changes = changes(&job.params, &tuned);
                Some(Finished { tuned, run, changes })
            }
            Err(e) => {
                self.error = Some(format!("{e:#}"));
                None
            }
        }
    }

    /// The panel; returns what the user asked for.
    pub fn ui(&mut self, ui: &mut egui::Ui, settings: &Scenario) -> Option<Action> {
        let mut action = None;
        let idle = self.job.is_none();
        ui.add_enabled_ui(idle, |ui| {
            ui.horizontal(|ui| {
                let label = ui.label("Tune keys");
                ui.add(egui::TextEdit::singleline(&mut self.params).desired_width(250.0)).labelled_by(label.id);
            });
            egui::ComboBox::from_label("Add key").selected_text("choose…").show_ui(ui, |ui| {
                for key in tunable_keys(settings) {
                    if ui.selectable_label(false, key).clicked() {
                        if !self.params.trim().is_empty() {
                            self.params.push_str(", ");
                        }
                        self.params.push_str(key);
                    }
                }
            });
            ui.horizontal(|ui| {
                let label = ui.label("Objective");
                ui.add(egui::TextEdit::singleline(&mut self.objective).desired_width(250.0)).labelled_by(label.id);
            });
            ui.add(egui::Slider::new(&mut self.budget, 4..=400).logarithmic(true).text("Budget (evaluations)"));
            ui.add(egui::Slider::new(&mut self.robust_runs, 0..=32).text("Robust draws")).on_hover_text(
                "average the objective over this many Monte Carlo draws of the varied keys (0: the settings alone)",
            );
            if self.robust_runs > 0 {
                ui.horizontal(|ui| {
                    let label = ui.label("Vary");
                    ui.add(egui::TextEdit::singleline(&mut self.vary).desired_width(250.0))
                        .labelled_by(label.id)
                        .on_hover_text("KEY=±P%, ±A, uniform(a,b) or normal(mean,std), separated by ;");
                });
            }
        });
        ui.horizontal(|ui| {
            if ui
                .add_enabled(idle, egui::Button::new("Start tuning"))
                .on_hover_text("quadsim tune's Nelder–Mead on these settings")
                .clicked()
            {
                action = Some(Action::Start);
            }
            if ui
                .add_enabled(!idle, egui::Button::new("Stop tuning"))
                .on_hover_text("keep the best point so far")
                .clicked()
            {
                self.stop();
            }
            if ui.add_enabled(idle, egui::Button::new("Default keys")).clicked() {
                self.reset_inputs(settings);
            }
        });
        if let Some(job) = &self.job {
            // The start's evaluation is the first cost; the solver's follow it.
            let done = self.costs.len().saturating_sub(1).min(job.budget);
            let fraction = done as f32 / job.budget.max(1) as f32;
            ui.add(egui::ProgressBar::new(fraction).text(format!("tuning: {done} of {} evaluations", job.budget)));
        }
        if let Some(e) = &self.error {
            // One line (a metric's error lists every known metric): the whole message on hover.
            let text = egui::RichText::new(e).color(egui::Color32::from_rgb(240, 90, 80));
            ui.add(egui::Label::new(text).truncate());
        }
        if !self.costs.is_empty() {
            let best = self.costs.iter().copied().fold(f64::INFINITY, f64::min);
            let shown = if best < DIVERGED_COST { crate::analysis::spec::short(best) } else { "diverged".into() };
            ui.label(format!("best objective so far {shown} (start {})", crate::analysis::spec::short(self.costs[0])));
            cost_curve(ui, &self.costs);
        }
        if let Some(offer) = &self.offer {
            ui.label(format!(
                "{}: objective {} -> {} in {} evaluations{}; {}",
                offer.name,
                crate::analysis::spec::short(offer.start_cost),
                crate::analysis::spec::short(offer.best_cost),
                offer.evaluations,
                if offer.stopped { " (stopped)" } else { "" },
                offer.changes
            ));
            ui.horizontal(|ui| {
                if ui
                    .button(format!("Accept {}", offer.name))
                    .on_hover_text("make its settings the current ones")
                    .clicked()
                {
                    action = Some(Action::Accept(offer.name.clone()));
                }
                if ui.button(format!("Discard {}", offer.name)).clicked() {
                    action = Some(Action::Discard(offer.name.clone()));
                }
            });
        }
        action
    }
}

/// What a tuning changed, `key start -> best` for each key, from its result.
fn changes(spec_params: &[String], tuned: &Tuned) -> String {
    use crate::analysis::spec::short;
    let parts: Vec<String> = spec_params
        .iter()
        .zip(tuned.start.iter().zip(&tuned.best))
        .map(|(k, (a, b))| format!("{} {} -> {}", k.trim_start_matches("controller."), short(*a), short(*b)))
        .collect();
    parts.join(", ")
}

/// Each evaluation's objective (diverged ones left out) and the best so far, against the evaluation count;
/// on a log scale (log10) when the costs span decades.
fn cost_curve(ui: &mut egui::Ui, costs: &[f64]) {
    let finite: Vec<(f64, f64)> =
        costs.iter().enumerate().filter(|(_, c)| **c < DIVERGED_COST).map(|(i, c)| (i as f64, *c)).collect();
    let (lo, hi) = finite.iter().fold((f64::INFINITY, 0.0_f64), |(lo, hi), (_, c)| (lo.min(*c), hi.max(*c)));
    let log = lo > 0.0 && hi / lo > 10.0;
    let y = |c: f64| if log { c.log10() } else { c };
    let mut best = f64::INFINITY;
    let best_so_far: Vec<[f64; 2]> = costs
        .iter()
        .enumerate()
        .filter_map(|(i, c)| {
            best = best.min(*c);
            (best < DIVERGED_COST).then(|| [i as f64, y(best)])
        })
        .collect();
    let evaluated: Vec<[f64; 2]> = finite.iter().map(|(i, c)| [*i, y(*c)]).collect();
    Plot::new("tune cost")
        .height(140.0)
        .legend(Legend::default())
        .x_axis_label("evaluation")
        .y_axis_label(if log { "log10 objective" } else { "objective" })
        .allow_scroll(false)
        .show(ui, |p| {
            p.points(Points::new("evaluated", PlotPoints::from(evaluated)).radius(2.0));
            p.line(Line::new("best so far", PlotPoints::from(best_so_far)).width(1.5));
        });
}
