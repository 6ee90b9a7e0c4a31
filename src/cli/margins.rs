//! `quadsim margins`: the loop margins and the observers' poles of a scenario's controller, as the app's
//! *Loop margins* and *Observers* tables show them, printed and optionally written as JSON.

use std::path::Path;
use std::process::ExitCode;

use anyhow::Result;

use super::ScenarioArgs;
use super::console::say;
use super::run::load;
use crate::analysis::margins::{LoopReport, report};
use crate::control::ControllerKind;
use crate::control::observer::ObserverReport;
use crate::support::output::Output;

/// What `--json` holds.
#[derive(serde::Serialize)]
struct MarginsJson<'a> {
    controller: &'a str,
    loops: &'a [LoopReport],
    observers: &'a [ObserverReport],
}

/// `quadsim margins`.
pub fn margins(args: &ScenarioArgs, controller: Option<ControllerKind>, json: Option<&Path>) -> Result<ExitCode> {
    let out = json.map(|p| Output::create("--json", p)).transpose()?;
    let scenario = load(args, controller)?;
    let loops = report(&scenario);
    let observers = crate::sim::observer_reports(&scenario);
    let kind = scenario.controller.kind.name();
    let to_stdout = json.is_some_and(|p| p.as_os_str() == "-");
    if !to_stdout {
        print(args, kind, &loops, &observers);
    }
    if let Some(out) = out {
        let text =
            serde_json::to_string_pretty(&MarginsJson { controller: kind, loops: &loops, observers: &observers })?;
        let written = out.commit_bytes(format!("{text}\n").as_bytes())?;
        if !to_stdout {
            say!("json: {written}");
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn print(args: &ScenarioArgs, kind: &str, loops: &[LoopReport], observers: &[ObserverReport]) {
    say!(
        "quadsim margins: {} — {kind}, linear inside the boundary layer, at the control rate",
        args.scenario.display()
    );
    print_loops(loops);
    for o in observers {
        let verdict = if o.stable { "stable".to_string() } else { o.violation().unwrap_or_default() };
        say!(
            "observer {} ({}): poles {}; discrete radius {:.4}; {verdict}",
            o.name,
            o.axis,
            o.poles_text(),
            o.discrete_spectral_radius
        );
    }
    if observers.is_empty() {
        say!("no observer");
    }
}

/// Every loop's margins and crossovers, a line each under a header (`quadsim margins`, `quadsim design`).
pub(super) fn print_loops(loops: &[LoopReport]) {
    let opt =
        |v: Option<f64>, unit: &str, digits: usize| v.map_or("—".to_string(), |x| format!("{x:.digits$} {unit}"));
    say!(
        "{:<12} {:>10} {:>12} {:>10} {:>12} {:>11} {:>9}",
        "loop",
        "gain m.",
        "at",
        "phase m.",
        "at",
        "delay m.",
        "motor τ"
    );
    for l in loops {
        match (&l.margins, &l.not_linear) {
            (Some(m), _) => say!(
                "{:<12} {:>10} {:>12} {:>10} {:>12} {:>11} {:>9}{}",
                l.name,
                opt(m.gain_margin_db, "dB", 1),
                opt(m.phase_crossover_hz, "Hz", 2),
                opt(m.phase_margin_deg, "°", 1),
                opt(m.gain_crossover_hz, "Hz", 2),
                opt(m.delay_margin_s.map(|s| 1e3 * s), "ms", 2),
                opt(l.motor_lag_s.filter(|t| *t > 0.0).map(|t| 1e3 * t), "ms", 1),
                if m.stable { "" } else { "  UNSTABLE" }
            ),
            (None, why) => {
                say!("{:<12} not linear: {}", l.name, why.as_ref().map(ToString::to_string).unwrap_or_default())
            }
        }
    }
}
