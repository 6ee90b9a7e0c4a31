//! `quadsim export --lang c|rust`: the scenario's controller as code in a new folder, with the replay of
//! its run and the check that replays it ([`crate::codegen`]).

use std::path::Path;
use std::process::ExitCode;

use anyhow::{Result, bail};

use super::ScenarioArgs;
use super::console::{say, tell};
use super::run::load;
use crate::codegen::{self, Language};
use crate::control::ControllerKind;
use crate::support::output::{check_new_folder, commit_folder};

/// `quadsim export --lang`.
pub fn export(
    args: &ScenarioArgs,
    language: Language,
    controller: Option<ControllerKind>,
    replay_seconds: Option<f64>,
    out: &Path,
) -> Result<ExitCode> {
    check_new_folder("--out", out)?;
    let seconds = replay_seconds.unwrap_or(codegen::REPLAY_SECONDS);
    if !(seconds > 0.0 && seconds.is_finite()) {
        bail!("--replay-seconds {seconds}: must be a positive number of seconds");
    }
    let scenario = load(args, controller)?;
    let kind = scenario.controller.kind;
    let origin = format!(
        "Exported by quadsim {} from {} (controller {kind}, control period {} s).",
        env!("CARGO_PKG_VERSION"),
        args.scenario.display(),
        scenario.sim.control_period()
    );
    let export = codegen::export(&scenario, kind, language, Some(seconds), &origin)?;
    let shown = commit_folder("--out", out, &export.files)?;
    let build = match language {
        Language::C => {
            "cc -std=c99 -O2 -ffp-contract=off -o check check.c quadsim_controller.c -lm && ./check replay.csv"
        }
        Language::Rust => "cargo test --release -- --nocapture",
    };
    say!(
        "{kind} as {language}: {shown} ({} files; replay.csv: {} control steps, the run {})",
        export.files.len(),
        export.steps,
        export.metrics.status_line()
    );
    if export.metrics.diverged {
        tell!(
            "warning: the run the replay is of diverged ({}): the code is quadsim's controller, but these gains do \
             not fly this scenario",
            export.metrics.status_line()
        );
    }
    say!("check it: cd {shown} && {build}");
    Ok(ExitCode::SUCCESS)
}
