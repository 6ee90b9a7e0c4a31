//! The analysis commands: `sweep`, `montecarlo`, `tune`, `report` and `freqresp`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use super::console::{say, tell};
use anyhow::{Result, bail};
use clap::Parser as _;

use super::ScenarioArgs;
use super::args::{FreqRespArgs, MonteCarloArgs, ReportArgs, SweepArgs, TuneArgs};
use super::run::load;
use crate::analysis::freqresp::freqresp;
use crate::analysis::montecarlo::{self, MonteCarloOutput, MonteCarloStudy, montecarlo};
use crate::analysis::report::report;
use crate::analysis::shard::{self, ShardSpec, Study};
use crate::analysis::spec::DIVERGED_COST;
use crate::analysis::sweep::{self, SweepOutput, SweepStudy, sweep};
use crate::analysis::tune::{TuneOutput, tune};
use crate::analysis::{Outputs, fingerprint_of};
use crate::metrics::{Metrics, format_value};
use crate::scenario::Scenario;

fn print_files(files: &[PathBuf]) {
    for f in files {
        say!("wrote {}", f.display());
    }
}

/// `quadsim sweep`.
pub fn run_sweep(s: &ScenarioArgs, args: &SweepArgs) -> Result<ExitCode> {
    let base = load(s, None)?;
    let options = args.study(base.controller.kind);
    let mut result = sweep(&base, &options, args.shard, &args.output.outputs())?;
    if let (Some(spec), Some(part)) = (args.shard, result.part.take()) {
        let study = study("sweep", &base, fingerprint_of(&options), part.total);
        return save_shard(study, spec, 0, &part, result.rows, &args.output.out);
    }
    print_sweep(&options, &result);
    Ok(ExitCode::SUCCESS)
}

fn print_sweep(args: &SweepStudy, result: &SweepOutput) {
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
}

/// The study a shard of `command` on `base` belongs to: the command line as given, and its options.
fn study(command: &str, base: &Scenario, options: String, jobs: usize) -> Study {
    Study { command: command.into(), argv: std::env::args().skip(1).collect(), options, scenario: base.to_toml(), jobs }
}

/// Saves a shard's rows with its study into `out`.
fn save_shard(
    study: Study,
    spec: ShardSpec,
    redrawn: usize,
    part: &shard::Part,
    rows: Vec<crate::analysis::Row>,
    out: &Path,
) -> Result<ExitCode> {
    let (command, count) = (study.command.clone(), rows.len());
    let path = shard::save(out, study, spec, redrawn, &part.jobs, rows)?;
    say!(
        "quadsim {command}: shard {spec}, {count} of {} runs; merge the {} shards with quadsim merge OUT_DIR SHARD_DIR...",
        part.total,
        spec.n
    );
    say!("wrote {}", path.display());
    Ok(ExitCode::SUCCESS)
}

/// `quadsim montecarlo`.
pub fn run_montecarlo(s: &ScenarioArgs, args: &MonteCarloArgs) -> Result<ExitCode> {
    let base = load(s, None)?;
    let options = args.study(base.controller.kind);
    let mut result = montecarlo(&base, &options, args.shard, &args.output.outputs())?;
    if let (Some(spec), Some(part)) = (args.shard, result.part.take()) {
        let study = study("montecarlo", &base, fingerprint_of(&options), part.total);
        return save_shard(study, spec, result.redrawn, &part, result.rows, &args.output.out);
    }
    print_montecarlo(&options, &result);
    Ok(ExitCode::SUCCESS)
}

fn print_montecarlo(args: &MonteCarloStudy, result: &MonteCarloOutput) {
    say!("quadsim montecarlo: {} draws × {} controllers, seed {}", args.runs, args.controllers.len(), args.seed);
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
}

/// `quadsim merge`: the shards of one study into the files its unsharded run writes.
pub fn run_merge(shards: &[PathBuf], output: Outputs) -> Result<ExitCode> {
    let merged = shard::merge(shards)?;
    let argv = std::iter::once("quadsim".to_string()).chain(merged.study.argv.iter().cloned());
    let parsed = super::Cli::try_parse_from(argv)
        .map_err(|e| anyhow::anyhow!("the shards' command line does not parse with this build: {e}"))?;
    let base = Scenario::from_toml_str(&merged.study.scenario, "the shards' scenario", &[])?;
    let rrd = output.prepare()?;
    match parsed.command {
        Some(super::Command::Montecarlo { args, .. }) => {
            let study = args.study(base.controller.kind);
            let pinned = montecarlo::pin_model(&base);
            let result = montecarlo::finish(&pinned, &study, &output, merged.rows, merged.redrawn, rrd)?;
            print_montecarlo(&study, &result);
        }
        Some(super::Command::Sweep { args, .. }) => {
            let study = args.study(base.controller.kind);
            let result = sweep::finish(&base, &study, &output, merged.rows, rrd)?;
            print_sweep(&study, &result);
        }
        _ => bail!("the shards' command is `{}`, neither montecarlo nor sweep", merged.study.command),
    }
    Ok(ExitCode::SUCCESS)
}

/// `quadsim tune`.
pub fn run_tune(s: &ScenarioArgs, args: &TuneArgs) -> Result<ExitCode> {
    let spec = &args.study();
    let mut base = load(s, spec.controller)?;
    if args.from_design {
        let designed = crate::analysis::design::design(&base, base.controller.kind)
            .map_err(|e| anyhow::anyhow!("--from-design: {e}"))?;
        say!("quadsim tune: starting from the designed gains ({})", designed.derivation.join("; "));
        base = designed.scenario;
    }
    let TuneOutput { tuned: result, files } = tune(&base, spec, &args.outputs())?;
    // A cost at or above DIVERGED_COST is no result: say when the run diverged instead.
    let cost = |cost: f64, m: &Metrics| match (cost < DIVERGED_COST, m.divergence_time_s) {
        (true, _) => format_value(Some(cost)),
        (false, Some(t)) => format!("diverged {t:.2} s"),
        (false, None) => "undefined".to_string(),
    };
    say!(
        "quadsim tune: {} on {}, {} evaluations",
        spec.objective.text(),
        base.controller.kind.name(),
        result.evaluations
    );
    say!("{:<44} {:>14} {:>14}", "parameter", "before", "after");
    for (i, p) in spec.params.iter().enumerate() {
        say!("{p:<44} {:>14} {:>14}", format_value(Some(result.start[i])), format_value(Some(result.best[i])));
    }
    say!(
        "{:<44} {:>14} {:>14}",
        "objective",
        cost(result.start_cost, &result.before),
        cost(result.best_cost, &result.after)
    );
    for term in &spec.objective.terms {
        let sel = &term.1;
        say!(
            "{:<44} {:>14} {:>14}",
            sel.text(),
            format_value(Some(sel.eval(&result.before))),
            format_value(Some(sel.eval(&result.after)))
        );
    }
    print_files(&files);
    if result.best_cost >= DIVERGED_COST {
        let best = match crate::analysis::tune::longest_lasting(&result) {
            Some(t) => format!("every run diverged, the longest-lasting at t = {t:.3} s"),
            None => {
                format!("none had the objective defined ({})", spec.objective.undefined_terms(&result.after).join(", "))
            }
        };
        tell!(
            "error: no point of the {} evaluations gave a result: {best}; tuned.toml keeps the starting gains. \
             Start from gains that fly, or tune fewer keys at a time",
            result.evaluations
        );
        return Ok(ExitCode::FAILURE);
    }
    if result.before.diverged {
        tell!(
            "note: the starting point diverged at t = {:.3} s; the search ranked diverged runs by how long they \
             lasted until one flew",
            result.before.divergence_time_s.unwrap_or(0.0)
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// `quadsim report`.
pub fn run_report(s: &ScenarioArgs, args: &ReportArgs) -> Result<ExitCode> {
    let base = load(s, None)?;
    let start = std::time::Instant::now();
    let result = report(&base, &s.scenario.display().to_string(), &args.study(), &args.outputs())?;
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
    let (points, files) = freqresp(&base, &args.study(), &args.output.outputs())?;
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
