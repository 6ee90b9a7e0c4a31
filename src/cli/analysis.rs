//! The analysis commands: `sweep`, `montecarlo`, `tune`, `report` and `freqresp`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use super::console::say;
use anyhow::{Result, bail};

use super::ScenarioArgs;
use super::run::load;
use crate::analysis::freqresp::{FreqRespArgs, freqresp};
use crate::analysis::montecarlo::{MonteCarloArgs, montecarlo};
use crate::analysis::report::{ReportArgs, report};
use crate::analysis::spec::{GridAxis, MetricSelector, Objective, Variation};
use crate::analysis::sweep::{SweepArgs, sweep};
use crate::analysis::tune::{TuneArgs, tune};
use crate::control::ControllerKind;
use crate::metrics::format_value;

/// Options shared by the analysis commands.
#[derive(Debug, clap::Args, Clone)]
pub struct OutputArgs {
    /// Folder for results.csv, results.json and the pictures.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Also write one recording of the best and worst runs.
    #[arg(long, value_name = "PATH")]
    pub rrd: Option<PathBuf>,
    /// How many best and how many worst runs go into the recording.
    #[arg(long, default_value_t = 3, value_name = "N")]
    pub rrd_runs: usize,
}

/// The controllers given, or the scenario's own.
fn kinds(given: &[ControllerKind], scenario_kind: ControllerKind) -> Vec<ControllerKind> {
    if given.is_empty() { vec![scenario_kind] } else { given.to_vec() }
}

fn print_files(files: &[PathBuf]) {
    for f in files {
        say!("wrote {}", f.display());
    }
}

/// `quadsim sweep`.
pub fn run_sweep(
    s: &ScenarioArgs,
    grid: &[String],
    controllers: &[ControllerKind],
    metrics: &[String],
    out: &OutputArgs,
) -> Result<ExitCode> {
    let axes: Vec<GridAxis> = grid.iter().map(|g| GridAxis::parse(g)).collect::<Result<_>>()?;
    let metrics: Vec<MetricSelector> = metrics.iter().map(|m| MetricSelector::parse(m)).collect::<Result<_>>()?;
    let base = load(s, None)?;
    let controllers = kinds(controllers, base.controller.kind);
    let args =
        SweepArgs { axes, controllers, metrics, out: out.out.clone(), rrd: out.rrd.clone(), rrd_runs: out.rrd_runs };
    let result = sweep(&base, &args)?;
    let diverged = result.rows.iter().filter(|r| r.metrics.diverged).count();
    say!("quadsim sweep: {} runs ({} diverged)", result.rows.len(), diverged);
    for m in &args.metrics {
        let best = result
            .rows
            .iter()
            .filter(|r| !r.metrics.diverged && m.eval(&r.metrics).is_finite())
            .min_by(|a, b| m.eval(&a.metrics).total_cmp(&m.eval(&b.metrics)));
        match best {
            Some(best) => {
                let keys: Vec<String> = best.keys.iter().map(|(k, v)| v.assignment(k)).collect();
                say!(
                    "lowest {}: {} at {} ({})",
                    m.text(),
                    format_value(Some(m.eval(&best.metrics))),
                    keys.join(" "),
                    best.controller.name()
                );
            }
            None => say!("lowest {}: n/a (no run that did not diverge has a value of it)", m.text()),
        }
    }
    print_files(&result.files);
    Ok(ExitCode::SUCCESS)
}

/// `quadsim montecarlo`.
pub fn run_montecarlo(
    s: &ScenarioArgs,
    runs: usize,
    vary: &[String],
    seed: u64,
    controllers: &[ControllerKind],
    out: &OutputArgs,
) -> Result<ExitCode> {
    let variations: Vec<Variation> = vary.iter().map(|v| Variation::parse(v)).collect::<Result<_>>()?;
    let base = load(s, None)?;
    let controllers = kinds(controllers, base.controller.kind);
    let args = MonteCarloArgs {
        runs,
        variations,
        seed,
        controllers,
        out: out.out.clone(),
        rrd: out.rrd.clone(),
        rrd_runs: out.rrd_runs,
    };
    let result = montecarlo(&base, &args)?;
    say!("quadsim montecarlo: {runs} draws × {} controllers, seed {seed}", args.controllers.len());
    if result.redrawn > 0 {
        say!(
            "{} draws fell outside their key's allowed range and were drawn again (the distributions are \
             truncated to the ranges)",
            result.redrawn
        );
    }
    say!(
        "{:<56} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>9}",
        "metric",
        "controller",
        "mean",
        "p5",
        "p50",
        "p95",
        "max",
        "diverged"
    );
    for st in &result.stats {
        let v = |x: f64| format_value(x.is_finite().then_some(x));
        say!(
            "{:<56} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>8.1}%",
            st.metric,
            st.controller,
            v(st.mean),
            v(st.p5),
            v(st.p50),
            v(st.p95),
            v(st.max),
            100.0 * st.diverged_fraction
        );
    }
    print_files(&result.files);
    Ok(ExitCode::SUCCESS)
}

/// The options of `quadsim tune`.
pub struct TuneOptions {
    pub objective: String,
    pub params: Vec<String>,
    pub budget: usize,
    pub robust: usize,
    pub vary: Vec<String>,
    pub seed: u64,
    pub controller: Option<ControllerKind>,
    pub out: PathBuf,
    pub rrd: Option<PathBuf>,
}

/// `quadsim tune`.
pub fn run_tune(s: &ScenarioArgs, o: &TuneOptions) -> Result<ExitCode> {
    let (objective, params, budget, robust, vary, seed) =
        (&o.objective, &o.params, o.budget, o.robust, &o.vary, o.seed);
    let controller = o.controller;
    let objective = Objective::parse(objective)?;
    let variations: Vec<Variation> = vary.iter().map(|v| Variation::parse(v)).collect::<Result<_>>()?;
    if robust > 0 && variations.is_empty() {
        bail!("--robust {robust}: give the draws to average over with --vary, e.g. --vary vehicle.mass=±20%");
    }
    let base = load(s, controller)?;
    let args = TuneArgs {
        objective,
        params: params.iter().map(|p| p.trim().to_string()).collect(),
        budget,
        robust_runs: robust,
        variations,
        seed,
        controller: base.controller.kind,
        out: o.out.clone(),
        rrd: o.rrd.clone(),
    };
    let result = tune(&base, &args)?;
    say!("quadsim tune: {} on {}, {} evaluations", args.objective.text(), args.controller.name(), result.evaluations);
    say!("{:<44} {:>14} {:>14}", "parameter", "before", "after");
    for (i, p) in args.params.iter().enumerate() {
        say!("{p:<44} {:>14} {:>14}", format_value(Some(result.start[i])), format_value(Some(result.best[i])));
    }
    say!(
        "{:<44} {:>14} {:>14}",
        "objective",
        format_value(Some(result.start_cost)),
        format_value(Some(result.best_cost))
    );
    for term in &args.objective.terms {
        let sel = &term.1;
        say!(
            "{:<44} {:>14} {:>14}",
            sel.text(),
            format_value(Some(sel.eval(&result.before))),
            format_value(Some(sel.eval(&result.after)))
        );
    }
    print_files(&result.files);
    Ok(ExitCode::SUCCESS)
}

/// `quadsim report`.
pub fn run_report(s: &ScenarioArgs, out: &Path, no_svg: bool, rrd: Option<PathBuf>) -> Result<ExitCode> {
    let base = load(s, None)?;
    let start = std::time::Instant::now();
    let result =
        report(&base, &s.scenario.display().to_string(), &ReportArgs { out: out.to_path_buf(), svg: !no_svg, rrd })?;
    let count = |ext: &str| result.figures.iter().filter(|p| p.extension().is_some_and(|e| e == ext)).count();
    let formats = if no_svg { "PNG" } else { "PNG and SVG" };
    say!("quadsim report: {} figures ({formats}) in {:.1} s", count("png"), start.elapsed().as_secs_f64());
    say!("wrote {}", result.markdown.display());
    print_files(&result.figures);
    Ok(ExitCode::SUCCESS)
}

/// `quadsim freqresp`.
pub fn run_freqresp(
    s: &ScenarioArgs,
    axis: &str,
    amplitude: f64,
    frequencies: &str,
    controllers: &[ControllerKind],
    output: &OutputArgs,
) -> Result<ExitCode> {
    let axis = match axis {
        "x" => 0,
        "y" => 1,
        "z" => 2,
        other => bail!("--axis {other}: expected x, y or z"),
    };
    let frequencies = GridAxis::parse(&format!("frequency={frequencies}"))?;
    if frequencies.values.iter().any(|f| *f <= 0.0) {
        bail!("--frequencies: every frequency must be above zero (Hz)");
    }
    let base = load(s, None)?;
    let controllers = if controllers.is_empty() {
        vec![ControllerKind::SmcEso, ControllerKind::SmcIeso]
    } else {
        controllers.to_vec()
    };
    let args = FreqRespArgs {
        axis,
        amplitude,
        frequencies,
        controllers,
        out: output.out.clone(),
        rrd: output.rrd.clone(),
        rrd_runs: output.rrd_runs,
    };
    let (points, files) = freqresp(&base, &args)?;
    say!("quadsim freqresp: {} points", points.len());
    say!(
        "{:<10} {:>10} {:>14} {:>14} {:>12} {:>12} {:>14} {:>14}",
        "controller",
        "f (Hz)",
        "|e|/|d| m/N",
        "predicted",
        "d̂ error",
        "predicted",
        "d̂+kme error",
        "predicted"
    );
    let v = |x: Option<f64>| format_value(x);
    for p in &points {
        say!(
            "{:<10} {:>10} {:>14} {:>14} {:>12} {:>12} {:>14} {:>14}",
            p.controller,
            v(Some(p.frequency_hz)),
            v(Some(p.tracking_gain_m_per_n)),
            v(p.tracking_gain_predicted_m_per_n),
            v(p.estimation_gain),
            v(p.estimation_gain_predicted),
            v(p.compensated_estimation_gain),
            v(p.compensated_estimation_gain_predicted)
        );
    }
    print_files(&files);
    Ok(ExitCode::SUCCESS)
}
