//! `quadsim run` and `quadsim compare`.

use std::path::Path;
use std::process::ExitCode;

use super::console::say;
use anyhow::{Result, bail};
use rayon::prelude::*;

use super::ScenarioArgs;
use super::{csv, table};
use crate::control::ControllerKind;
use crate::metrics::Metrics;
use crate::output::Output;
use crate::record::{Recorder, RunLog};
use crate::scenario::Scenario;
use crate::sim::{Simulation, Trace};

/// With no subcommand: the desktop app when built in, else a pointer to the headless commands.
pub fn default_command() -> Result<ExitCode> {
    #[cfg(feature = "gui")]
    {
        crate::gui::launch(crate::gui::GuiArgs::default())
    }
    #[cfg(not(feature = "gui"))]
    {
        eprintln!(
            "quadsim was built without the desktop app (feature `gui`). Try:\n  \
             quadsim run scenarios/paper_spiral.toml --rrd paper.rrd\n  quadsim --help"
        );
        Ok(ExitCode::from(2))
    }
}

/// Parses a controller name given on the command line.
pub fn controller_kind(name: &str, flag: &str) -> Result<ControllerKind> {
    ControllerKind::from_name(name).ok_or_else(|| {
        let names: Vec<&str> = ControllerKind::ALL.iter().map(|k| k.name()).collect();
        anyhow::anyhow!("{flag} {name}: unknown controller; expected one of {}", names.join(", "))
    })
}

/// Loads the scenario with its overrides, and the controller given by `--controller`.
/// Prints the scenario's warnings once (an empty metric window, a tilt limit given in radians, ...).
pub fn load(args: &ScenarioArgs, controller: Option<&str>) -> Result<Scenario> {
    let kind = controller.map(|name| controller_kind(name, "--controller")).transpose()?;
    let mut scenario = Scenario::load(&args.scenario, &args.overrides)?;
    if let Some(kind) = kind {
        scenario.controller.kind = kind;
    }
    for warning in scenario.warnings() {
        eprintln!("warning: {warning}");
    }
    Ok(scenario)
}

/// `quadsim show`: the effective scenario as loadable TOML.
pub fn show(args: &ScenarioArgs, controller: Option<&str>) -> Result<ExitCode> {
    let scenario = load(args, controller)?;
    say!(
        "# The effective scenario of {}{}: every key, defaults included.\n\
         # [model] keys left out equal the vehicle's; quadsim run loads this file as it is.",
        args.scenario.display(),
        args.overrides.iter().map(|o| format!(" --set {o}")).collect::<String>()
    );
    say!("{}", scenario.to_toml().trim_end());
    Ok(ExitCode::SUCCESS)
}

/// Prints a warning for each unstable observer; the run goes on.
fn warn_unstable(sim: &Simulation) {
    for report in sim.observer_reports() {
        if let Some(violation) = report.violation() {
            eprintln!("warning: {violation}; the run goes on so that you can see what instability does");
        }
    }
}

/// Runs `scenario` flown by `kind`, keeping one step in `keep_trace` of them when asked (the metrics see
/// every step).
pub fn simulate(scenario: &Scenario, kind: ControllerKind, keep_trace: Option<usize>) -> (Metrics, Option<Trace>) {
    let mut sim = Simulation::with_controller(scenario, kind);
    if let Some(decimation) = keep_trace {
        let mut trace = Trace::new(decimation, sim.total_steps());
        let metrics = sim.run(&mut trace);
        (metrics, Some(trace))
    } else {
        (sim.run(&mut ()), None)
    }
}

fn divergence_error(metrics: &[&Metrics]) -> Option<String> {
    let lines: Vec<String> = metrics
        .iter()
        .filter_map(|m| {
            m.divergence_time_s.map(|t| {
                format!(
                    "{} diverged at t = {t:.3} s: {}",
                    m.controller,
                    m.divergence_cause.as_deref().unwrap_or("unknown cause")
                )
            })
        })
        .collect();
    (!lines.is_empty()).then(|| {
        format!(
            "{}. The outputs asked for hold the run up to that moment, with `diverged: true` in the metrics.",
            lines.join("; ")
        )
    })
}

/// Where `run` and `compare` write, opened before anything is simulated.
pub struct Outputs {
    pub rrd: Option<Recorder>,
    pub metrics: Option<Output>,
    pub csv: Option<Output>,
}

/// The output flags of `run` and `compare`.
#[derive(Clone, Copy, Default)]
pub struct OutputPaths<'a> {
    pub rrd: Option<&'a Path>,
    pub rrd_rate: Option<f64>,
    pub metrics: Option<&'a Path>,
    pub csv: Option<&'a Path>,
}

impl OutputPaths<'_> {
    /// One step in how many the trace must keep: every step for a CSV, else what `--rrd-rate` logs.
    fn decimation(&self, scenario: &Scenario) -> usize {
        match (self.rrd_rate, self.csv) {
            (Some(hz), None) => ((1.0 / (hz * scenario.sim.dt)).round() as usize).max(1),
            _ => 1,
        }
    }

    /// Opens every output, so that an unwritable one is reported before anything is simulated.
    pub fn open(&self, scenario: &Scenario, labels: &[&str]) -> Result<Outputs> {
        if let Some(hz) = self.rrd_rate
            && !(hz.is_finite() && hz > 0.0)
        {
            bail!("--rrd-rate {hz}: give a rate above zero, in Hz (e.g. 100)");
        }
        let rrd = self.rrd.map(|p| Output::create_binary("--rrd", p)).transpose()?;
        let metrics = self.metrics.map(|p| Output::create("--metrics", p)).transpose()?;
        let csv = self.csv.map(|p| Output::create("--csv", p)).transpose()?;
        let rrd = rrd.map(|o| Recorder::create(o, scenario, labels).map(|r| r.with_rate(self.rrd_rate))).transpose()?;
        Ok(Outputs { rrd, metrics, csv })
    }
}

/// `quadsim run`.
pub fn run(args: &ScenarioArgs, controller: Option<&str>, paths: OutputPaths) -> Result<ExitCode> {
    let scenario = load(args, controller)?;
    let kind = scenario.controller.kind;
    let outputs = paths.open(&scenario, &[kind.name()])?;

    let sim = Simulation::new(&scenario);
    warn_unstable(&sim);
    drop(sim);
    let keep = (outputs.rrd.is_some() || outputs.csv.is_some()).then(|| paths.decimation(&scenario));
    let (metrics, trace) = simulate(&scenario, kind, keep);

    say!("quadsim run: {} — {}", args.scenario.display(), scenario.description);
    say!("{}", metrics.status_line());
    for warning in metrics.warnings() {
        eprintln!("warning: {warning}");
    }
    table::print_run(&metrics);
    if scenario.is_paper_experiment() {
        table::print_table4(&metrics);
    }

    if let (Some(recorder), Some(trace)) = (outputs.rrd, &trace) {
        recorder.log_run(&RunLog { label: kind.name(), trace, metrics: &metrics })?;
        say!("recording: {}", recorder.finish()?);
    }
    if let Some(file) = outputs.metrics {
        say!("metrics: {}", file.commit_bytes(serde_json::to_string_pretty(&metrics)?.as_bytes())?);
    }
    if let (Some(file), Some(trace)) = (outputs.csv, &trace) {
        say!("csv: {}", file.commit_bytes(csv::trace_csv(trace).as_bytes())?);
    }
    if let Some(message) = divergence_error(&[&metrics]) {
        eprintln!("error: {message}");
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

/// `quadsim compare`.
pub fn compare(args: &ScenarioArgs, controllers: &[String], paths: OutputPaths) -> Result<ExitCode> {
    let kinds: Vec<ControllerKind> =
        controllers.iter().map(|c| controller_kind(c.trim(), "--controllers")).collect::<Result<_>>()?;
    if kinds.is_empty() {
        bail!("--controllers: give at least one controller");
    }
    let scenario = load(args, None)?;
    let labels: Vec<&str> = kinds.iter().map(|k| k.name()).collect();
    let outputs = paths.open(&scenario, &labels)?;
    let keep = outputs.rrd.is_some().then(|| paths.decimation(&scenario));
    for &kind in &kinds {
        warn_unstable(&Simulation::with_controller(&scenario, kind));
    }

    let runs: Vec<(Metrics, Option<Trace>)> = kinds.par_iter().map(|&kind| simulate(&scenario, kind, keep)).collect();

    say!("quadsim compare: {} — {}", args.scenario.display(), scenario.description);
    for (m, _) in &runs {
        say!("{}", m.status_line());
        for warning in m.warnings() {
            eprintln!("warning: {warning}");
        }
    }
    let all: Vec<&Metrics> = runs.iter().map(|(m, _)| m).collect();
    table::print_compare(&all);

    if let Some(recorder) = outputs.rrd {
        for (m, trace) in &runs {
            if let Some(trace) = trace {
                recorder.log_run(&RunLog { label: &m.controller, trace, metrics: m })?;
            }
        }
        say!("recording: {}", recorder.finish()?);
    }
    if let Some(file) = outputs.metrics {
        let object: serde_json::Map<String, serde_json::Value> =
            runs.iter().map(|(m, _)| Ok((m.controller.clone(), serde_json::to_value(m)?))).collect::<Result<_>>()?;
        say!("metrics: {}", file.commit_bytes(serde_json::to_string_pretty(&object)?.as_bytes())?);
    }
    if let Some(message) = divergence_error(&all) {
        eprintln!("error: {message}");
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}
