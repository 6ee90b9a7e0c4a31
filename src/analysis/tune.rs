//! `quadsim tune`: derivative-free tuning of chosen gains (argmin's Nelder–Mead) against a weighted sum of
//! metrics, optionally averaged over a small Monte Carlo set with fixed draws (common random numbers, so
//! the objective is deterministic). Diverged runs cost [`DIVERGED_COST`].

use std::path::PathBuf;
use std::sync::Mutex;

use anyhow::{Result, bail};
use argmin::core::{CostFunction, Executor};
use argmin::solver::neldermead::NelderMead;
use rayon::prelude::*;

use super::montecarlo::{draws, pin_model};
use super::spec::{DIVERGED_COST, Objective, Value, Variation, value_of};
use super::{Job, Row, prepare_out, write_tables};
use crate::control::ControllerKind;
use crate::metrics::Metrics;
use crate::output::Output;
use crate::scenario::Scenario;
use crate::sim::Simulation;

/// What to tune: the options of `quadsim tune`, as the command line gives them.
#[derive(Clone, Debug, clap::Args)]
pub struct TuneArgs {
    /// Weighted sum of metrics, e.g. "position_rmse_after_transient_m.norm + 0.01*control_total_variation_after_transient_per_s.sum".
    #[arg(long)]
    pub objective: Objective,
    /// Keys to tune, comma-separated (a vector key is tuned as one number setting all components).
    #[arg(long, value_delimiter = ',', required = true, value_parser = trimmed)]
    pub params: Vec<String>,
    /// Objective evaluations.
    #[arg(long, default_value_t = 60)]
    pub budget: usize,
    /// Average the objective over this many Monte Carlo draws of --vary (0: the scenario alone).
    #[arg(long = "robust", default_value_t = 0)]
    pub robust_runs: usize,
    /// A varied key of the robust draws, as for montecarlo (repeatable).
    #[arg(long = "vary", value_name = "KEY=DIST")]
    pub variations: Vec<Variation>,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Controller to tune (default: the scenario's).
    #[arg(long)]
    pub controller: Option<ControllerKind>,
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Also record the runs before and after tuning.
    #[arg(long, value_name = "PATH")]
    pub rrd: Option<PathBuf>,
    #[command(flatten)]
    pub viewer: crate::record::ViewerArgs,
}

/// A key as written, without the spaces around it.
fn trimmed(text: &str) -> Result<String, std::convert::Infallible> {
    Ok(text.trim().to_string())
}

/// The result of a tuning.
#[derive(Debug)]
pub struct TuneOutput {
    pub start: Vec<f64>,
    pub best: Vec<f64>,
    pub start_cost: f64,
    pub best_cost: f64,
    pub evaluations: usize,
    pub before: Metrics,
    pub after: Metrics,
    pub tuned: Scenario,
    pub files: Vec<PathBuf>,
}

struct Problem<'a> {
    base: &'a Scenario,
    args: &'a TuneArgs,
    draws: Vec<Vec<(String, Value)>>,
    history: Mutex<Vec<Row>>,
    /// The lowest cost seen and where.
    best: Mutex<Option<(f64, Vec<f64>)>>,
    evaluations: std::sync::atomic::AtomicUsize,
}

/// What `cost` returns once the budget is spent, to stop the solver.
#[derive(Debug, thiserror::Error)]
#[error("the evaluation budget is spent")]
struct BudgetSpent;

/// The run of the parameter values `x`.
fn problem_job(args: &TuneArgs, controller: ControllerKind, x: &[f64]) -> Job {
    let keys = args.params.iter().cloned().zip(x.iter().map(|v| Value::Scalar(*v))).collect();
    Job { controller, keys }
}

impl Problem<'_> {
    fn job(&self, x: &[f64], extra: &[(String, Value)]) -> Job {
        let mut job = problem_job(self.args, self.base.controller.kind, x);
        job.keys.extend(extra.iter().cloned());
        job
    }

    /// The objective at `x` and the metrics of its first run.
    fn evaluate(&self, x: &[f64]) -> (f64, Option<Metrics>) {
        let sets: Vec<Vec<(String, Value)>> = if self.draws.is_empty() { vec![vec![]] } else { self.draws.clone() };
        let results: Vec<Option<Metrics>> = sets
            .par_iter()
            .map(|extra| self.job(x, extra).scenario(self.base).ok().map(|s| Simulation::new(&s).run(&mut ())))
            .collect();
        if results.iter().any(Option::is_none) {
            return (DIVERGED_COST, None); // out of the allowed ranges
        }
        let metrics: Vec<Metrics> = results.into_iter().flatten().collect();
        let cost = metrics.iter().map(|m| self.args.objective.eval(m)).sum::<f64>() / metrics.len() as f64;
        let first = metrics.into_iter().next();
        if let Some(m) = &first {
            self.history.lock().expect("history lock").push(Row {
                controller: self.base.controller.kind,
                keys: self.job(x, &[]).keys,
                metrics: m.clone(),
            });
        }
        (cost, first)
    }
}

impl CostFunction for &Problem<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, x: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        use std::sync::atomic::Ordering;
        if self.evaluations.fetch_add(1, Ordering::SeqCst) >= self.args.budget {
            return Err(BudgetSpent.into());
        }
        let cost = self.evaluate(x).0;
        let mut best = self.best.lock().expect("best lock");
        if best.as_ref().is_none_or(|(c, _)| cost < *c) {
            *best = Some((cost, x.clone()));
        }
        Ok(cost)
    }
}

/// Tunes and writes `tuned.toml` and the evaluation history.
pub fn tune(base: &Scenario, args: &TuneArgs) -> Result<TuneOutput> {
    let kind = args.controller.unwrap_or(base.controller.kind);
    if args.params.is_empty() {
        bail!(
            "--params: give at least one key to tune, e.g. --params controller.position.k_s,controller.boundary_layer"
        );
    }
    if args.budget < args.params.len() + 2 {
        bail!(
            "--budget {}: Nelder–Mead needs at least {} evaluations for {} parameters",
            args.budget,
            args.params.len() + 2,
            args.params.len()
        );
    }
    for key in &args.params {
        if let Some(why) = kind.ignores(key) {
            bail!(
                "--params {key}: {} does not use this key ({why}), so tuning it would change nothing; \
                 choose another --controller or another key",
                kind.name()
            );
        }
    }
    let mut base = if args.robust_runs > 0 { pin_model(base) } else { base.clone() };
    if let Some(kind) = args.controller {
        base.controller.kind = kind;
    }
    let controller = base.controller.kind;
    let rrd = prepare_out(&args.out, args.rrd.as_deref(), &args.viewer)?;
    let start: Vec<f64> = args.params.iter().map(|k| value_of(&base, k).map(|v| v.scalar())).collect::<Result<_>>()?;
    let draws = (0..args.robust_runs)
        .map(|i| draws(&base, &args.variations, args.seed, i).map(|d| d.keys))
        .collect::<Result<Vec<_>>>()?;
    let problem = Problem {
        base: &base,
        args,
        draws,
        history: Mutex::new(Vec::new()),
        best: Mutex::new(None),
        evaluations: std::sync::atomic::AtomicUsize::new(0),
    };
    let (start_cost, before) = problem.evaluate(&start);
    let before = before.ok_or_else(|| anyhow::anyhow!("the starting point is not a valid scenario"))?;

    // The initial simplex: the start and a 25 % step along each parameter.
    let mut simplex = vec![start.clone()];
    for i in 0..start.len() {
        let mut p = start.clone();
        p[i] = if p[i] == 0.0 { 0.1 } else { p[i] * 1.25 };
        simplex.push(p);
    }
    let solver = NelderMead::new(simplex).with_sd_tolerance(1e-10)?;
    // The solver stops when it converges or when `cost` reports the budget spent.
    match Executor::new(&problem, solver).configure(|s| s.max_iters(args.budget as u64)).run() {
        Ok(_) => {}
        Err(e) if e.downcast_ref::<BudgetSpent>().is_some() => {}
        Err(e) => return Err(e),
    }
    let best = match problem.best.lock().expect("best lock").clone() {
        Some((cost, x)) if cost < start_cost => x,
        _ => start.clone(),
    };
    let (best_cost, after) = problem.evaluate(&best);
    let after = after.ok_or_else(|| anyhow::anyhow!("the tuned point is not a valid scenario"))?;
    let tuned = problem.job(&best, &[]).scenario(&base)?;
    let evaluations = problem.evaluations.load(std::sync::atomic::Ordering::SeqCst).min(args.budget);
    let history = problem.history.into_inner().expect("history lock");

    let (csv, json) = write_tables(&args.out, &history)?;
    let costs: Vec<f64> = history.iter().map(|r| args.objective.eval(&r.metrics)).collect();
    let picture = convergence(&args.out, &costs, args.objective.text())?;
    let path = args.out.join("tuned.toml");
    let header = format!(
        "# Tuned by quadsim tune: objective {} from {start_cost:.6} to {best_cost:.6} in {evaluations} evaluations.\n",
        args.objective.text()
    );
    Output::create("--out", &path)?.commit_bytes((header + &tuned.to_toml()).as_bytes())?;
    let mut files = vec![csv, json, path, picture];
    if let Some(rrd) = rrd {
        let runs = [
            ("before".to_string(), problem_job(args, controller, &start)),
            ("after".to_string(), problem_job(args, controller, &best)),
        ];
        files.extend(super::record(rrd, &base, &runs)?);
    }
    Ok(TuneOutput { start, best, start_cost, best_cost, evaluations, before, after, tuned, files })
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
