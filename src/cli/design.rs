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
    super::margins::print_loops(&designed.margins);
    let written = output.commit_bytes(designed.to_toml(&args.scenario.display().to_string()).as_bytes())?;
    say!("scenario: {written}");
    Ok(ExitCode::SUCCESS)
}
