//! `quadsim tune`: derivative-free tuning of chosen gains (argmin's Nelder–Mead) against a weighted sum of
//! metrics, optionally averaged over a small Monte Carlo set with fixed draws (common random numbers, so
//! the objective is deterministic). A diverged run costs at least [`DIVERGED_COST`], more the sooner it
//! diverged; a point out of the keys' ranges costs more than any diverged run.

use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use anyhow::{Context as _, Result, bail};
use argmin::core::{CostFunction, Executor};
use argmin::solver::neldermead::NelderMead;
use rayon::prelude::*;

use super::montecarlo::{draws, pin_model};
use super::spec::{DIVERGED_COST, Objective, Value, Variation, value_of};
use super::{Job, Outputs, Row, write_tables};
use crate::control::ControllerKind;
use crate::metrics::Metrics;
use crate::scenario::Scenario;
use crate::sim::Simulation;
use crate::support::output::Output;

/// What to tune and against what: the optimiser's inputs, the same for `quadsim tune`, the app's Tune
/// panel and a library caller.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TuneStudy {
    /// The weighted sum of metrics minimised.
    pub objective: Objective,
    /// The keys tuned (a vector key is tuned as one number setting all components).
    pub params: Vec<String>,
    /// Objective evaluations.
    pub budget: usize,
    /// Average the objective over this many Monte Carlo draws of `variations` (0: the scenario alone).
    pub robust_runs: usize,
    /// The varied keys of the robust draws, as for a Monte Carlo study.
    pub variations: Vec<Variation>,
    pub seed: u64,
    /// The controller tuned (None: the scenario's).
    pub controller: Option<ControllerKind>,
}

impl TuneStudy {
    /// Objective evaluations unless told.
    pub const BUDGET: usize = 60;
}

/// A tuning as it goes, shared with whoever watches it (the app's Tune panel): each evaluation's objective
/// in the order evaluated, and a flag that stops the solver at its next evaluation after its initial
/// simplex (the n + 1 points argmin evaluates before it can be stopped); the best point so far is then the
/// result, evaluated once more.
#[derive(Debug, Default)]
pub struct TuneProgress {
    costs: Mutex<Vec<f64>>,
    stop: AtomicBool,
}

impl TuneProgress {
    /// The objective of every evaluation so far (at least [`DIVERGED_COST`] for a diverged run).
    pub fn costs(&self) -> Vec<f64> {
        self.costs.lock().expect("costs lock").clone()
    }

    /// Stops the tuning at its next evaluation after the initial simplex.
    pub fn stop(&self) {
        self.stop.store(true, Ordering::SeqCst);
    }

    fn stopped(&self) -> bool {
        self.stop.load(Ordering::SeqCst)
    }
}

/// The optimiser's result.
#[derive(Debug)]
pub struct Tuned {
    pub start: Vec<f64>,
    pub best: Vec<f64>,
    pub start_cost: f64,
    pub best_cost: f64,
    /// Evaluations the solver made (the start's and the best's re-evaluation aside).
    pub evaluations: usize,
    /// True when the stop flag ended the tuning (before its budget or convergence).
    pub stopped: bool,
    /// The first run's metrics at the start and at the best point.
    pub before: Metrics,
    pub after: Metrics,
    /// The scenario as given with the best values set (and the controller tuned).
    pub tuned: Scenario,
    /// Every evaluation: its point and its first run's metrics, with its objective.
    pub history: Vec<(Row, f64)>,
}

/// The result of `quadsim tune`: the tuning and the files written.
#[derive(Debug)]
pub struct TuneOutput {
    pub tuned: Tuned,
    pub files: Vec<PathBuf>,
}

struct Problem<'a> {
    base: &'a Scenario,
    spec: &'a TuneStudy,
    draws: Vec<Vec<(String, Value)>>,
    progress: &'a TuneProgress,
    history: Mutex<Vec<(Row, f64)>>,
    /// The lowest cost seen and where.
    best: Mutex<Option<(f64, Vec<f64>)>>,
    evaluations: AtomicUsize,
    /// Set when `cost` refused an evaluation because of the stop flag.
    stopped: AtomicBool,
}

/// What `cost` returns once the budget is spent or the tuning is stopped, to stop the solver.
#[derive(Debug, thiserror::Error)]
#[error("the evaluation budget is spent or the tuning was stopped")]
struct Spent;

/// The run of the parameter values `x`.
fn problem_job(spec: &TuneStudy, controller: ControllerKind, x: &[f64]) -> Job {
    let keys = spec.params.iter().cloned().zip(x.iter().map(|v| Value::Scalar(*v))).collect();
    Job { controller, keys }
}

impl Problem<'_> {
    fn job(&self, x: &[f64], extra: &[(String, Value)]) -> Job {
        let mut job = problem_job(self.spec, self.base.controller.kind, x);
        job.keys.extend(extra.iter().cloned());
        job
    }

    /// The objective at `x` (the mean over the robust draws) and the metrics of its first run.
    fn evaluate(&self, x: &[f64]) -> (f64, Option<Metrics>) {
        let sets: Vec<Vec<(String, Value)>> = if self.draws.is_empty() { vec![vec![]] } else { self.draws.clone() };
        let results: Vec<Option<Metrics>> = sets
            .par_iter()
            .map(|extra| self.job(x, extra).scenario(self.base).ok().map(|s| Simulation::new(&s).run(&mut ())))
            .collect();
        if results.iter().any(Option::is_none) {
            // Out of the allowed ranges: worse than any diverged run, so that a search ranking divergences
            // is not pushed out of range.
            return (3.0 * DIVERGED_COST, None);
        }
        let metrics: Vec<Metrics> = results.into_iter().flatten().collect();
        // The mean over the draws, or, when any draw has no result (diverged), the worst draw's cost: a mean
        // would dilute a divergence to below DIVERGED_COST and count it as a result.
        let costs: Vec<f64> = metrics.iter().map(|m| self.spec.objective.eval(m)).collect();
        let cost = if costs.iter().any(|c| *c >= DIVERGED_COST) {
            costs.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        } else {
            costs.iter().sum::<f64>() / costs.len() as f64
        };
        let first = metrics.into_iter().next();
        if let Some(m) = &first {
            let row = Row { controller: self.base.controller.kind, keys: self.job(x, &[]).keys, metrics: m.clone() };
            self.history.lock().expect("history lock").push((row, cost));
            self.progress.costs.lock().expect("costs lock").push(cost);
        }
        (cost, first)
    }
}

impl CostFunction for &Problem<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, x: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        let done = self.evaluations.load(Ordering::SeqCst);
        // The solver's first evaluations are its initial simplex, which it cannot be stopped in (argmin
        // unwraps them); `check` leaves the budget room for them.
        let initial = done <= self.spec.params.len();
        if done >= self.spec.budget {
            return Err(Spent.into());
        }
        if self.progress.stopped() && !initial {
            self.stopped.store(true, Ordering::SeqCst);
            return Err(Spent.into());
        }
        self.evaluations.fetch_add(1, Ordering::SeqCst);
        let cost = self.evaluate(x).0;
        let mut best = self.best.lock().expect("best lock");
        if best.as_ref().is_none_or(|(c, _)| cost < *c) {
            *best = Some((cost, x.clone()));
        }
        Ok(cost)
    }
}

/// Checks a tuning's inputs against the scenario, naming what is wrong and what would do.
pub fn check(base: &Scenario, spec: &TuneStudy) -> Result<()> {
    let kind = spec.controller.unwrap_or(base.controller.kind);
    if spec.params.is_empty() {
        bail!(
            "--params: give at least one key to tune, e.g. --params controller.position.k_s,controller.boundary_layer"
        );
    }
    if spec.budget < spec.params.len() + 2 {
        bail!(
            "--budget {}: Nelder–Mead needs at least {} evaluations for {} parameters",
            spec.budget,
            spec.params.len() + 2,
            spec.params.len()
        );
    }
    if spec.robust_runs > 0 && spec.variations.is_empty() {
        bail!(
            "--robust {}: give the draws to average over with --vary, e.g. --vary vehicle.mass=±20%",
            spec.robust_runs
        );
    }
    for key in &spec.params {
        if let Some(why) = kind.ignores(key) {
            bail!(
                "--params {key}: {} does not use this key ({why}), so tuning it would change nothing; \
                 choose another --controller or another key",
                kind.name()
            );
        }
        value_of(base, key).with_context(|| format!("--params {key}"))?;
    }
    Ok(())
}

/// Nelder–Mead from the scenario's values of the tuned keys, within `spec.budget` evaluations, reporting
/// each evaluation to `progress` (which can stop it).
pub fn optimise(base: &Scenario, spec: &TuneStudy, progress: &TuneProgress) -> Result<Tuned> {
    check(base, spec)?;
    let mut given = base.clone();
    if let Some(kind) = spec.controller {
        given.controller.kind = kind;
    }
    // The robust draws perturb the vehicle, not the controller's model of it.
    let base = if spec.robust_runs > 0 { pin_model(&given) } else { given.clone() };
    let start: Vec<f64> = spec.params.iter().map(|k| value_of(&base, k).map(|v| v.scalar())).collect::<Result<_>>()?;
    let draws = (0..spec.robust_runs)
        .map(|i| draws(&base, &spec.variations, spec.seed, i).map(|d| d.keys))
        .collect::<Result<Vec<_>>>()?;
    let problem = Problem {
        base: &base,
        spec,
        draws,
        progress,
        history: Mutex::new(Vec::new()),
        best: Mutex::new(None),
        evaluations: AtomicUsize::new(0),
        stopped: AtomicBool::new(false),
    };
    let (start_cost, before) = problem.evaluate(&start);
    let before = before.ok_or_else(|| anyhow::anyhow!("the starting point is not a valid scenario"))?;
    refuse_undefined(spec, &before)?;

    // The initial simplex: the start and a 25 % step along each parameter.
    let mut simplex = vec![start.clone()];
    for i in 0..start.len() {
        let mut p = start.clone();
        p[i] = if p[i] == 0.0 { 0.1 } else { p[i] * 1.25 };
        simplex.push(p);
    }
    let solver = NelderMead::new(simplex).with_sd_tolerance(1e-10)?;
    // The solver stops when it converges or when `cost` reports the budget spent or a stop.
    let solved = if progress.stopped() {
        problem.stopped.store(true, Ordering::SeqCst);
        Ok(())
    } else {
        Executor::new(&problem, solver).configure(|s| s.max_iters(spec.budget as u64)).run().map(drop)
    };
    match solved {
        Ok(()) => {}
        Err(e) if e.downcast_ref::<Spent>().is_some() => {}
        Err(e) => return Err(e),
    }
    // A point with no result (every one diverged) is no improvement: the start stays, as tuned.toml says.
    let best = match problem.best.lock().expect("best lock").clone() {
        Some((cost, x)) if cost < start_cost && cost < DIVERGED_COST => x,
        _ => start.clone(),
    };
    let (best_cost, after) = problem.evaluate(&best);
    let after = after.ok_or_else(|| anyhow::anyhow!("the tuned point is not a valid scenario"))?;
    let tuned = problem.job(&best, &[]).scenario(&given)?;
    let evaluations = problem.evaluations.load(Ordering::SeqCst);
    let stopped = problem.stopped.load(Ordering::SeqCst);
    let history = problem.history.into_inner().expect("history lock");
    Ok(Tuned { start, best, start_cost, best_cost, evaluations, stopped, before, after, tuned, history })
}

/// The latest divergence among a tuning's evaluations (s): how long its longest-lasting run flew.
pub fn longest_lasting(tuned: &Tuned) -> Option<f64> {
    tuned.history.iter().filter_map(|(row, _)| row.metrics.divergence_time_s).reduce(f64::max)
}

/// Refuses a start where the objective has no value (and no divergence to rank by): there the search has
/// nowhere to go, and would report the start's "infinite" cost as its result.
pub fn check_start(base: &Scenario, spec: &TuneStudy) -> Result<()> {
    let mut start = base.clone();
    if let Some(kind) = spec.controller {
        start.controller.kind = kind;
    }
    refuse_undefined(spec, &Simulation::new(&start).run(&mut ()))
}

/// The error of a starting run `m` on which the objective is undefined (and which did not diverge).
fn refuse_undefined(spec: &TuneStudy, m: &Metrics) -> Result<()> {
    if !m.diverged && spec.objective.eval(m) >= DIVERGED_COST {
        bail!(
            "--objective {}: undefined at the start ({}), so no search can improve on it; choose terms the \
             starting run has (a step's settling time needs a step that settles within its window: lengthen \
             trajectory.test.duration, or tune against step_overshoot_pct and the RMSE instead)",
            spec.objective.text(),
            spec.objective.undefined_terms(m).join(", ")
        );
    }
    Ok(())
}

/// Tunes and writes `tuned.toml`, the evaluation history and its convergence plot.
pub fn tune(base: &Scenario, spec: &TuneStudy, out: &Outputs) -> Result<TuneOutput> {
    // Bad input fails before the output folder is made (optimise checks both again, on the start it
    // flies anyway, for its other callers: the app's Tune panel).
    check(base, spec)?;
    check_start(base, spec)?;
    let rrd = out.prepare()?;
    let tuned = optimise(base, spec, &TuneProgress::default())?;
    let rows: Vec<Row> = tuned.history.iter().map(|(row, _)| row.clone()).collect();
    let (csv, json) = write_tables(&out.dir, &rows)?;
    let costs: Vec<f64> = tuned.history.iter().map(|(_, cost)| *cost).collect();
    let picture = convergence(&out.dir, &costs, spec.objective.text())?;
    let path = out.dir.join("tuned.toml");
    let header = if tuned.best_cost >= DIVERGED_COST {
        let why = match longest_lasting(&tuned) {
            Some(t) => format!("every one diverged, the longest-lasting at t = {t:.3} s"),
            None => "none had the objective defined".to_string(),
        };
        format!(
            "# quadsim tune found no result in {} evaluations: {why}.\n# These are the starting gains, unchanged.\n",
            tuned.evaluations
        )
    } else {
        format!(
            "# Tuned by quadsim tune: objective {} from {:.6} to {:.6} in {} evaluations.\n",
            spec.objective.text(),
            tuned.start_cost,
            tuned.best_cost,
            tuned.evaluations
        )
    };
    Output::create("--out", &path)?.commit_bytes((header + &tuned.tuned.to_toml()).as_bytes())?;
    let mut files = vec![csv, json, path, picture];
    if let Some(rrd) = rrd {
        let controller = tuned.tuned.controller.kind;
        let runs = [
            ("before".to_string(), problem_job(spec, controller, &tuned.start)),
            ("after".to_string(), problem_job(spec, controller, &tuned.best)),
        ];
        let mut recorded = base.clone();
        recorded.controller.kind = controller;
        files.extend(super::record(rrd, &recorded, &runs)?);
    }
    Ok(TuneOutput { tuned, files })
}

/// The objective of every evaluation and the best so far, against the evaluation count.
fn convergence(out: &std::path::Path, costs: &[f64], objective: &str) -> Result<PathBuf> {
    use super::plot::{self, Curve, Format, PALETTE};
    let finite = |v: f64| if v < DIVERGED_COST { v } else { f64::NAN };
    let evaluated: Vec<(f64, f64)> = costs.iter().enumerate().map(|(i, c)| (i as f64, finite(*c))).collect();
    let mut best = f64::INFINITY;
    let best_so_far: Vec<(f64, f64)> = costs
        .iter()
        .enumerate()
        .map(|(i, c)| {
            best = best.min(*c);
            (i as f64, finite(best))
        })
        .collect();
    let curves = [
        Curve { markers: true, ..Curve::line("evaluated", evaluated, PALETTE[6]) },
        Curve::line("best so far", best_so_far, PALETTE[0]),
    ];
    let path = out.join("convergence.png");
    // A log axis only when the costs span decades: within one, it would show no tick label at all.
    let log = plot::spans_decades(&curves);
    crate::figure!(&path, Format::Png, (900, 520), |area| {
        plot::lines(&area, &format!("Nelder–Mead on {objective}"), "evaluation", "objective", &curves, false, log)
    })?;
    Ok(path)
}
