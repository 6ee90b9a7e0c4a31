//! `quadsim design`: the designed gains of [`crate::analysis::design`], written as a scenario file that
//! flies, with a header saying what was derived from what, and the margins printed.

use std::path::Path;
use std::process::ExitCode;

use anyhow::Result;

use super::ScenarioArgs;
use super::console::say;
use super::run::load;
use crate::control::ControllerKind;
use crate::support::output::Output;

/// `quadsim design`.
pub fn design(args: &ScenarioArgs, controller: Option<ControllerKind>, out: &Path) -> Result<ExitCode> {
    let output = Output::create("--out", out)?;
    let scenario = load(args, controller)?;
    let kind = scenario.controller.kind;
    let designed = match crate::analysis::design::design(&scenario, kind) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("error: quadsim design {}: {e}", args.scenario.display());
            return Ok(ExitCode::FAILURE);
        }
    };
    say!("quadsim design: {} — {kind}", args.scenario.display());
    for line in &designed.derivation {
        say!("  {line}");
    }
    for l in &designed.margins {
        if let Some(m) = &l.margins {
            let opt = |v: Option<f64>, f: &dyn Fn(f64) -> String| v.map_or("—".to_string(), f);
            say!(
                "  {:<12} phase margin {:>8}, delay margin {:>9}",
                l.name,
                opt(m.phase_margin_deg, &|x| format!("{x:.1}°")),
                opt(m.delay_margin_s, &|x| format!("{:.1} ms", 1e3 * x))
            );
        }
    }
    let written = output.commit_bytes(designed.to_toml(&args.scenario.display().to_string()).as_bytes())?;
    say!("scenario: {written}");
    Ok(ExitCode::SUCCESS)
}
