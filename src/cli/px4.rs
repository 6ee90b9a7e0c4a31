//! `quadsim export --format px4-params` and `quadsim import --px4-params`: a scenario's `[controller.px4]`
//! as a QGroundControl parameter file, and such a file read into a scenario
//! ([`crate::control::px4::qgc`]).

use std::path::Path;
use std::process::ExitCode;

use anyhow::{Context, Result};

use super::ScenarioArgs;
use super::console::{say, tell};
use super::run::load;
use crate::control::ControllerKind;
use crate::control::px4::qgc;
use crate::support::output::Output;

/// The formats `quadsim export` writes.
pub const EXPORT_FORMATS: [&str; 1] = ["px4-params"];

/// `quadsim export`.
pub fn export(args: &ScenarioArgs, format: &str, out: &Path) -> Result<ExitCode> {
    if !EXPORT_FORMATS.contains(&format) {
        anyhow::bail!("--format {format}: no exporter for it; the formats are {}", EXPORT_FORMATS.join(", "));
    }
    let output = Output::create("--out", out)?;
    let scenario = load(args, None)?;
    if scenario.controller.kind != ControllerKind::Px4 {
        tell!(
            "note: controller.kind = {} does not fly these parameters; they are the scenario's [controller.px4] \
             (PX4's defaults where it sets none)",
            scenario.controller.kind
        );
    }
    let text = qgc::write(&scenario.controller.px4, 1, &args.scenario.display().to_string());
    let written = output.commit_bytes(text.as_bytes())?;
    say!("px4 parameters: {written}");
    Ok(ExitCode::SUCCESS)
}

/// `quadsim import`: the scenario with `[controller.px4]` read from `file` and `controller.kind = px4`.
pub fn import(args: &ScenarioArgs, file: &Path, out: &Path) -> Result<ExitCode> {
    let output = Output::create("--out", out)?;
    let mut scenario = load(args, None)?;
    let shown = file.display().to_string();
    let text = std::fs::read_to_string(file).with_context(|| format!("--px4-params {shown}"))?;
    let imported = qgc::read(&text, &shown, &scenario.controller.px4)?;
    if !imported.ignored.is_empty() {
        let names: Vec<&str> = imported.ignored.iter().map(|(_, n)| n.as_str()).collect();
        tell!(
            "warning: {shown}: {} parameters are not modelled by quadsim and were ignored: {}",
            names.len(),
            names.join(", ")
        );
    }
    scenario.controller.px4 = imported.params;
    scenario.controller.kind = ControllerKind::Px4;
    scenario.validate(&shown)?;
    let header = format!(
        "# [controller.px4] read from {shown} by `quadsim import`: {} parameters taken, {} not modelled and \
         ignored.\n",
        imported.taken,
        imported.ignored.len()
    );
    let written = output.commit_bytes((header + &scenario.to_toml()).as_bytes())?;
    say!("scenario: {written} ({} parameters from {shown})", imported.taken);
    Ok(ExitCode::SUCCESS)
}
