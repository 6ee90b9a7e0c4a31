//! `quadsim run` and `quadsim compare`.

use std::path::Path;
use std::process::ExitCode;

use anyhow::{Result, bail};
use rayon::prelude::*;

use super::ScenarioArgs;
use super::{csv, table};
use crate::control::ControllerKind;
use crate::metrics::Metrics;
use crate::output::AtomicFile;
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
pub fn load(args: &ScenarioArgs, controller: Option<&str>) -> Result<Scenario> {
    let mut overrides = args.overrides.clone();
    if let Some(name) = controller {
        controller_kind(name, "--controller")?;
        overrides.push(format!("controller.kind=\"{name}\""));
    }
    Ok(Scenario::load(&args.scenario, &overrides)?)
}

/// Prints a warning for each unstable observer; the run goes on.
fn warn_unstable(sim: &Simulation) {
    for report in sim.observer_reports() {
        if let Some(violation) = report.violation() {
            eprintln!("warning: {violation}; the run goes on so that you can see what instability does");
        }
    }
}

/// Runs `scenario` flown by `kind`, keeping a full trace when asked.
pub fn simulate(scenario: &Scenario, kind: ControllerKind, keep_trace: bool) -> (Metrics, Option<Trace>) {
    let mut sim = Simulation::with_controller(scenario, kind);
    if keep_trace {
        let mut trace = Trace::new(1, sim.total_steps());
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

/// `quadsim run`.
pub fn run(
    args: &ScenarioArgs,
    controller: Option<&str>,
    rrd: Option<&Path>,
    metrics_path: Option<&Path>,
    csv_path: Option<&Path>,
) -> Result<ExitCode> {
    let scenario = load(args, controller)?;
    let kind = scenario.controller.kind;
    // Every output is opened before anything is simulated.
    let recorder = rrd.map(|p| Recorder::create(p, &scenario, &[kind.name()])).transpose()?;
    let metrics_file = metrics_path.map(AtomicFile::create).transpose()?;
    let csv_file = csv_path.map(AtomicFile::create).transpose()?;

    let sim = Simulation::new(&scenario);
    warn_unstable(&sim);
    drop(sim);
    let (metrics, trace) = simulate(&scenario, kind, recorder.is_some() || csv_file.is_some());

    println!("quadsim run: {} — {}", args.scenario.display(), scenario.description);
    println!("{}", metrics.status_line());
    table::print_run(&metrics);
    if scenario.is_paper_experiment() {
        table::print_table4(&metrics);
    }

    if let (Some(recorder), Some(trace)) = (recorder, &trace) {
        recorder.log_run(&RunLog { label: kind.name(), trace, metrics: &metrics })?;
        let path = recorder.finish()?;
        println!("recording: {}", path.display());
    }
    if let Some(file) = metrics_file {
        let path = file.commit(serde_json::to_string_pretty(&metrics)?.as_bytes())?;
        println!("metrics: {}", path.display());
    }
    if let (Some(file), Some(trace)) = (csv_file, &trace) {
        let path = file.commit(csv::trace_csv(trace).as_bytes())?;
        println!("csv: {}", path.display());
    }
    if let Some(message) = divergence_error(&[&metrics]) {
        eprintln!("error: {message}");
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

/// `quadsim compare`.
pub fn compare(
    args: &ScenarioArgs,
    controllers: &[String],
    rrd: Option<&Path>,
    metrics_path: Option<&Path>,
) -> Result<ExitCode> {
    let kinds: Vec<ControllerKind> =
        controllers.iter().map(|c| controller_kind(c.trim(), "--controllers")).collect::<Result<_>>()?;
    if kinds.is_empty() {
        bail!("--controllers: give at least one controller");
    }
    let scenario = load(args, None)?;
    let labels: Vec<&str> = kinds.iter().map(|k| k.name()).collect();
    let recorder = rrd.map(|p| Recorder::create(p, &scenario, &labels)).transpose()?;
    let metrics_file = metrics_path.map(AtomicFile::create).transpose()?;
    for &kind in &kinds {
        warn_unstable(&Simulation::with_controller(&scenario, kind));
    }

    let runs: Vec<(Metrics, Option<Trace>)> =
        kinds.par_iter().map(|&kind| simulate(&scenario, kind, recorder.is_some())).collect();

    println!("quadsim compare: {} — {}", args.scenario.display(), scenario.description);
    for (m, _) in &runs {
        println!("{}", m.status_line());
    }
    let all: Vec<&Metrics> = runs.iter().map(|(m, _)| m).collect();
    table::print_compare(&all);

    if let Some(recorder) = recorder {
        for (m, trace) in &runs {
            if let Some(trace) = trace {
                recorder.log_run(&RunLog { label: &m.controller, trace, metrics: m })?;
            }
        }
        println!("recording: {}", recorder.finish()?.display());
    }
    if let Some(file) = metrics_file {
        let object: serde_json::Map<String, serde_json::Value> =
            runs.iter().map(|(m, _)| Ok((m.controller.clone(), serde_json::to_value(m)?))).collect::<Result<_>>()?;
        let path = file.commit(serde_json::to_string_pretty(&object)?.as_bytes())?;
        println!("metrics: {}", path.display());
    }
    if let Some(message) = divergence_error(&all) {
        eprintln!("error: {message}");
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}
