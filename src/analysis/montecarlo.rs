//! `quadsim montecarlo`: seeded random plant/model mismatch and disturbance draws, the same draws for every
//! controller (common random numbers), run in parallel; distribution statistics and histograms.

use std::path::PathBuf;

use anyhow::{Result, bail};
use serde::Serialize;

use super::plot::{self, Format};
use super::shard::ShardSpec;
use super::spec::{MetricSelector, Value, Variation, value_of};
use super::sweep::slug;
use super::{Job, Outputs, Row, best_and_worst, record, run_jobs, write_tables};
use crate::control::ControllerKind;
use crate::figure;
use crate::metrics::Metrics;
use crate::scenario::{Scenario, Setting};
use crate::support::rng::SplitMix64;

/// What to vary: `runs` draws of the varied keys (each draw depends on (seed, run index) only), each flown
/// by every controller.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MonteCarloStudy {
    pub runs: usize,
    pub variations: Vec<Variation>,
    pub seed: u64,
    pub controllers: Vec<ControllerKind>,
}

impl MonteCarloStudy {
    /// Draws unless told.
    pub const RUNS: usize = 100;
    /// The seed unless told.
    pub const SEED: u64 = 1;

    /// The study's jobs: runs × controllers, controller-major (job j flies draw j mod runs).
    pub fn jobs(&self) -> usize {
        self.runs * self.controllers.len()
    }
}

/// Distribution of one metric for one controller, over the runs that did not diverge.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Stats {
    pub metric: String,
    pub controller: String,
    pub mean: f64,
    pub p5: f64,
    pub p50: f64,
    pub p95: f64,
    pub max: f64,
    /// Of all runs.
    pub diverged_fraction: f64,
    pub runs: usize,
}

/// The metrics summarised.
pub const SUMMARY_METRICS: [&str; 5] = [
    "position_rmse_after_transient_m.norm",
    "attitude_rmse_after_transient_deg.norm",
    "compensated_force_disturbance_estimation_rmse_n.norm",
    "control_total_variation_after_transient_per_s.sum",
    "thrust_max_n",
];

/// What a Monte Carlo study produced.
#[derive(Debug)]
pub struct MonteCarloOutput {
    pub rows: Vec<Row>,
    pub stats: Vec<Stats>,
    pub files: Vec<PathBuf>,
    /// Draws that fell outside their key's range and were drawn again.
    pub redrawn: usize,
    /// For a shard, the job index (in the unsharded run) of each row; its tables are not written.
    pub part: Option<super::shard::Part>,
}

/// `base` with the controller's model written out, so that drawing `vehicle.*` keys varies the plant
/// alone: a Monte Carlo of plant/model mismatch.
pub fn pin_model(base: &Scenario) -> Scenario {
    let mut s = base.clone();
    s.model = base.model_params().into();
    s
}

/// Draws of run `index`, the same for every controller, and how many draws fell outside their key's
/// allowed range and were drawn again (so a `normal(…)` is truncated to the range, not an abort).
#[derive(Clone, Debug, PartialEq)]
pub struct Draws {
    pub keys: Vec<(String, Value)>,
    pub redrawn: usize,
}

/// The most draws tried for one key of one run before the distribution is declared outside the range.
const MAX_REDRAWS: usize = 1000;

/// The draws of run `index`: they depend on (`seed`, `index`) alone. Each key's draw is checked together
/// with the draws before it, so that a check of two keys (a gust's rise against its duration) redraws
/// rather than failing the study later.
pub fn draws(base: &Scenario, variations: &[Variation], seed: u64, index: usize) -> Result<Draws> {
    let mut rng = SplitMix64::stream(seed, index as u64);
    let mut keys = Vec::new();
    let mut accepted: Vec<Setting> = Vec::new();
    let mut redrawn = 0;
    for v in variations {
        let around = value_of(base, &v.key)?;
        let mut value = v.sample(&around, &mut rng);
        let mut tries = 0;
        loop {
            let mut settings = accepted.clone();
            settings.push(value.setting(&v.key)?);
            match base.with_settings(&settings) {
                Ok(_) => {
                    accepted = settings;
                    break;
                }
                Err(e) => {
                    tries += 1;
                    if tries == MAX_REDRAWS {
                        bail!("--vary {}: {MAX_REDRAWS} draws in a row fell outside the key's range ({e})", v.key);
                    }
                    value = v.sample(&around, &mut rng);
                }
            }
        }
        redrawn += tries;
        keys.push((v.key.clone(), value));
    }
    // Each run has its own random disturbances (when the scenario has any).
    keys.push(("sim.seed".into(), Value::Integer((rng.next_u64() >> 12) as i64)));
    Ok(Draws { keys, redrawn })
}

/// Percentile (nearest rank) of sorted values.
fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let rank = ((p / 100.0) * (sorted.len() - 1) as f64).round() as usize;
    sorted[rank.min(sorted.len() - 1)]
}

/// The finite values of `metric` over the runs of `controller` that did not diverge, in run order.
fn finite_values(rows: &[Row], controller: ControllerKind, metric: &MetricSelector) -> Vec<f64> {
    let mine: Vec<&Metrics> = rows.iter().filter(|r| r.controller == controller).map(|r| &r.metrics).collect();
    finite_of(&mine, metric)
}

/// The finite values of `metric` over the runs `mine` that did not diverge, in their order.
fn finite_of(mine: &[&Metrics], metric: &MetricSelector) -> Vec<f64> {
    mine.iter().filter(|m| !m.diverged).map(|m| metric.eval(m)).filter(|v| v.is_finite()).collect()
}

/// Statistics of `metric` over the rows of `controller`.
pub fn stats(rows: &[Row], controller: ControllerKind, metric: &MetricSelector) -> Stats {
    let mine: Vec<&Metrics> = rows.iter().filter(|r| r.controller == controller).map(|r| &r.metrics).collect();
    stats_of(controller.name(), &mine, metric)
}

/// The study's statistics ([`SUMMARY_METRICS`]) of the runs `runs` of a controller named `name`: what
/// [`summary`] gives a built-in one, for a controller the study does not know (a Python controller).
pub fn summary_of(name: &str, runs: &[&Metrics]) -> Result<Vec<Stats>> {
    SUMMARY_METRICS.iter().map(|m| Ok(stats_of(name, runs, &MetricSelector::parse(m)?))).collect()
}

/// Statistics of `metric` over the runs `mine` of the controller `name`: over those that did not diverge
/// and gave a finite value, with the fraction that diverged.
pub fn stats_of(name: &str, mine: &[&Metrics], metric: &MetricSelector) -> Stats {
    let mut values = finite_of(mine, metric);
    values.sort_by(f64::total_cmp);
    let diverged = mine.iter().filter(|m| m.diverged).count();
    Stats {
        metric: metric.text().to_string(),
        controller: name.to_string(),
        mean: if values.is_empty() { f64::NAN } else { values.iter().sum::<f64>() / values.len() as f64 },
        p5: percentile(&values, 5.0),
        p50: percentile(&values, 50.0),
        p95: percentile(&values, 95.0),
        max: values.last().copied().unwrap_or(f64::NAN),
        diverged_fraction: if mine.is_empty() { 0.0 } else { diverged as f64 / mine.len() as f64 },
        runs: mine.len(),
    }
}

/// Runs the study and writes its outputs; with `--shard K/N`, runs only the shard's jobs and writes
/// nothing but checks its folder (the caller saves the shard, with its study).
pub fn montecarlo(
    base: &Scenario,
    study: &MonteCarloStudy,
    shard: Option<ShardSpec>,
    out: &Outputs,
) -> Result<MonteCarloOutput> {
    if study.runs == 0 {
        bail!("--runs: give at least one run");
    }
    super::shard::refuse_recording(shard, out)?;
    let rrd = out.prepare()?;
    let base = &pin_model(base);
    let selected = select(base, study, |j| shard.is_none_or(|s| s.takes(j)))?;
    let rows = run_jobs(base, &selected.jobs, "montecarlo")?;
    if shard.is_some() {
        let part = super::shard::Part { jobs: selected.indices, total: study.jobs() };
        let redrawn = selected.redrawn;
        return Ok(MonteCarloOutput { rows, stats: Vec::new(), files: Vec::new(), redrawn, part: Some(part) });
    }
    finish(base, study, out, rows, selected.redrawn, rrd)
}

/// Some of a study's jobs: their indices in the study's order, the jobs, and their draws' redraws.
#[derive(Clone, Debug)]
pub struct Selected {
    pub indices: Vec<usize>,
    pub jobs: Vec<Job>,
    pub redrawn: usize,
}

/// The jobs `take` picks out of the study on `base` (its model pinned): job j is draw j mod runs
/// flown by controller j / runs (controller-major, the unsharded order). Only the draws those jobs need
/// are drawn; a draw's redraws count once, with the job flying its first controller, so that any
/// partition of the jobs (shards, a Python executor's chunks) sums to the whole study's count.
pub fn select(base: &Scenario, study: &MonteCarloStudy, take: impl Fn(usize) -> bool) -> Result<Selected> {
    let total = study.jobs();
    let mut needed: Vec<usize> = (0..total).filter(|&j| take(j)).map(|j| j % study.runs).collect();
    needed.sort_unstable();
    needed.dedup();
    let draws: std::collections::BTreeMap<usize, Draws> =
        needed.into_iter().map(|i| Ok((i, draws(base, &study.variations, study.seed, i)?))).collect::<Result<_>>()?;
    let redrawn = draws.iter().filter(|(i, _)| take(**i)).map(|(_, d)| d.redrawn).sum();
    let (indices, jobs) = (0..total)
        .filter(|&j| take(j))
        .map(|j| {
            (j, Job { controller: study.controllers[j / study.runs], keys: draws[&(j % study.runs)].keys.clone() })
        })
        .unzip();
    Ok(Selected { indices, jobs, redrawn })
}

/// The statistics of every summarised metric ([`SUMMARY_METRICS`]) for each controller: `summary.json`.
pub fn summary(rows: &[Row], controllers: &[ControllerKind]) -> Result<Vec<Stats>> {
    let mut all = Vec::new();
    for name in SUMMARY_METRICS {
        let metric = MetricSelector::parse(name)?;
        all.extend(controllers.iter().map(|&c| stats(rows, c, &metric)));
    }
    Ok(all)
}

/// The study's outputs from its rows (every job's, in order): the tables, the statistics and histograms,
/// and the recording of the best and worst runs. `base` has its model pinned.
pub fn finish(
    base: &Scenario,
    study: &MonteCarloStudy,
    out: &Outputs,
    rows: Vec<Row>,
    redrawn: usize,
    rrd: Option<crate::record::Destination>,
) -> Result<MonteCarloOutput> {
    let (csv, json) = write_tables(&out.dir, &rows)?;
    let mut files = vec![csv, json];
    let all = summary(&rows, &study.controllers)?;
    for name in SUMMARY_METRICS {
        let metric = MetricSelector::parse(name)?;
        let samples: Vec<(String, Vec<f64>)> =
            study.controllers.iter().map(|&c| (c.name().to_string(), finite_values(&rows, c, &metric))).collect();
        if samples.iter().any(|(_, v)| !v.is_empty()) {
            let path = out.dir.join(format!("histogram_{}.png", slug(name)));
            let title = format!("{name} over {} runs", study.runs);
            figure!(&path, Format::Png, (900, 520), |area| plot::histograms(&area, &title, name, &samples, 30))?;
            files.push(path);
        }
    }
    let summary = out.dir.join("summary.json");
    crate::support::output::Output::create("--out", &summary)?
        .commit_bytes(serde_json::to_string_pretty(&all)?.as_bytes())?;
    files.push(summary);
    if let Some(rrd) = rrd {
        let metric = MetricSelector::parse(SUMMARY_METRICS[0])?;
        let chosen = best_and_worst(&rows, out.rrd_runs, |r| metric.eval(&r.metrics));
        files.extend(record(rrd, base, &chosen)?);
    }
    Ok(MonteCarloOutput { rows, stats: all, files, redrawn, part: None })
}
