//! The analysis commands: `sweep`, `montecarlo`, `tune`, `report` and `freqresp`.

use std::path::PathBuf;
use std::process::ExitCode;

use super::console::say;
use anyhow::{Result, bail};

use super::ScenarioArgs;
use super::run::load;
use crate::analysis::freqresp::{FreqRespArgs, freqresp};
use crate::analysis::montecarlo::{MonteCarloArgs, montecarlo};
use crate::analysis::report::{ReportArgs, report};
use crate::analysis::sweep::{SweepArgs, sweep};
use crate::analysis::tune::{TuneArgs, tune};
use crate::control::ControllerKind;
use crate::metrics::format_value;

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
pub fn run_sweep(s: &ScenarioArgs, mut args: SweepArgs) -> Result<ExitCode> {
    let base = load(s, None)?;
    args.controllers = kinds(&args.controllers, base.controller.kind);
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
pub fn run_montecarlo(s: &ScenarioArgs, mut args: MonteCarloArgs) -> Result<ExitCode> {
    let base = load(s, None)?;
    args.controllers = kinds(&args.controllers, base.controller.kind);
    let (runs, seed) = (args.runs, args.seed);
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

/// `quadsim tune`.
pub fn run_tune(s: &ScenarioArgs, args: &TuneArgs) -> Result<ExitCode> {
    if args.robust_runs > 0 && args.variations.is_empty() {
        bail!(
            "--robust {}: give the draws to average over with --vary, e.g. --vary vehicle.mass=±20%",
            args.robust_runs
        );
    }
    let base = load(s, args.controller)?;
    let result = tune(&base, args)?;
    say!(
        "quadsim tune: {} on {}, {} evaluations",
        args.objective.text(),
        base.controller.kind.name(),
        result.evaluations
    );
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
pub fn run_report(s: &ScenarioArgs, args: &ReportArgs) -> Result<ExitCode> {
    let base = load(s, None)?;
    let start = std::time::Instant::now();
    let result = report(&base, &s.scenario.display().to_string(), args)?;
    let count = |ext: &str| result.figures.iter().filter(|p| p.extension().is_some_and(|e| e == ext)).count();
    let formats = if args.no_svg { "PNG" } else { "PNG and SVG" };
    say!("quadsim report: {} figures ({formats}) in {:.1} s", count("png"), start.elapsed().as_secs_f64());
    say!("wrote {}", result.markdown.display());
    print_files(&result.figures);
    Ok(ExitCode::SUCCESS)
}

/// `quadsim freqresp`.
pub fn run_freqresp(s: &ScenarioArgs, args: &FreqRespArgs) -> Result<ExitCode> {
    let base = load(s, None)?;
    let (points, files) = freqresp(&base, args)?;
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
