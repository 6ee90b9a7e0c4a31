//! `quadsim export --lang c|rust`: the exported controller, compiled by the system's C compiler (and by
//! cargo for the Rust crate), replays quadsim's own run and gives quadsim's commands to 1e-9 — for every
//! kind with a generator, on the paper's run and on sensing scenarios, and across the settings that change
//! the code's path (switching functions, command derivatives, observer wiring, control period, latency,
//! resets of the estimator, saturation, an attitude test). A constant changed by one part in a million is
//! caught.

use std::path::Path;
use std::process::Command;

use quadsim::codegen::{self, Language, replay};
use quadsim::support::output::commit_folder;
use quadsim::{ControllerKind, Scenario};

use crate::common::root;

const KINDS: [&str; 5] = ["smc-ieso", "smc-eso", "smc", "pid", "pid-eso"];

fn scenario(file: &str, settings: &[&str]) -> Scenario {
    let settings: Vec<_> = settings.iter().map(|s| s.parse().unwrap()).collect();
    Scenario::load(&root().join(format!("scenarios/{file}.toml")), &settings).unwrap()
}

/// Exports `kind` of `s` in `language` to the new folder `dir`; the replay's rows.
fn export(s: &Scenario, kind: &str, language: Language, dir: &Path) -> Vec<Vec<f64>> {
    let kind = ControllerKind::from_name(kind).unwrap();
    let export = codegen::export(s, kind, language, None, "a test of quadsim").unwrap();
    commit_folder("--out", dir, &export.files).unwrap();
    let text = std::fs::read_to_string(dir.join("replay.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), replay::COLUMNS.join(","));
    lines.map(|l| l.split(',').map(|c| c.parse().unwrap()).collect()).collect()
}

/// Compiles the C export in `dir` with `cc` and runs its check; the largest difference it prints, and
/// whether it passed.
fn check_c(dir: &Path) -> (f64, bool) {
    let cc = Command::new("cc")
        .args(["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-ffp-contract=off", "-o", "check"])
        .args(["check.c", "quadsim_controller.c", "-lm"])
        .current_dir(dir)
        .output()
        .expect("the system C compiler (cc) runs");
    assert!(cc.status.success(), "cc: {}", String::from_utf8_lossy(&cc.stderr));
    let run = Command::new(dir.join("check")).arg("replay.csv").current_dir(dir).output().unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout).into_owned();
    (largest(&stdout), run.status.success())
}

fn largest(stdout: &str) -> f64 {
    let line = stdout.lines().find(|l| l.starts_with("largest difference: ")).unwrap_or_else(|| panic!("{stdout}"));
    line["largest difference: ".len()..].split_whitespace().next().unwrap().parse().unwrap()
}

/// The C export of `kind` on `s` replays the run to 1e-9; the replay's rows, for what the case covers.
fn c_agrees(s: &Scenario, kind: &str, case: &str) -> Vec<Vec<f64>> {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("out");
    let rows = export(s, kind, Language::C, &dir);
    assert!(rows.len() > 100, "{case}: {} rows", rows.len());
    let commands: f64 = rows.iter().skip(1).map(|r| r[37].abs() + r[38].abs()).sum();
    assert!(commands > 0.0, "{case}: the run's torques are all zero, which checks little");
    let (difference, passed) = check_c(&dir);
    assert!(passed && difference <= 1e-9, "{case} with {kind}: largest difference {difference:e}");
    rows
}

#[test]
fn the_c_export_of_every_cascade_kind_gives_quadsims_commands() {
    for kind in KINDS {
        c_agrees(&scenario("paper_spiral", &["sim.duration=3"]), kind, "paper_spiral");
        c_agrees(&scenario("mocap_mems", &["sim.duration=3"]), kind, "mocap_mems");
    }
}

#[test]
fn the_c_export_follows_every_setting_that_changes_its_path() {
    let paper = |extra: &str, kind: &str| c_agrees(&scenario("paper_spiral", &["sim.duration=2", extra]), kind, extra);
    for kind in ["smc-ieso", "pid-eso"] {
        for setting in [
            "controller.switching=\"sign\"",
            "controller.switching=\"tanh\"",
            "controller.command_derivatives=\"none\"",
            "controller.command_derivatives=\"difference\"",
            "controller.command_filter.difference_time_constant=0.01",
            "controller.velocity_source=\"observer\"",
            "controller.xy_observer_input=\"commanded\"",
            "controller.observer_discretization=\"euler\"",
            "sim.control_dt=0.004",
            "sim.control_latency=0.003",
        ] {
            paper(setting, kind);
        }
    }
    // The difference mode with its low-pass, on both laws.
    for kind in ["smc", "pid"] {
        let s = scenario(
            "paper_spiral",
            &[
                "sim.duration=2",
                "controller.command_derivatives=\"difference\"",
                "controller.command_filter.difference_time_constant=0.01",
            ],
        );
        c_agrees(&s, kind, "difference with a low-pass");
    }
    // Estimator resets: a motion-capture outage that ends within the replay.
    for kind in ["smc-ieso", "pid-eso"] {
        let s = scenario("position_outage", &["sim.duration=3", "sensors.position.outages=[[1.0, 1.0]]"]);
        let rows = c_agrees(&s, kind, "position_outage");
        assert!(rows.iter().any(|r| r[14] > 0.0), "the outage's end resets the estimator");
    }
    // Saturated rotors: the PID integrators hold.
    let rows = c_agrees(&scenario("rotor_limits", &["sim.duration=3"]), "pid", "rotor_limits");
    assert!(rows.iter().any(|r| r[44] != 0.0), "the rotors clip some command");
    // An attitude test: the position loop off, the tilt commanded.
    for kind in ["smc-ieso", "pid"] {
        let rows = c_agrees(&scenario("pitch_step", &[]), kind, "pitch_step");
        assert!(rows.iter().any(|r| r[33] != 0.0), "the reference carries a tilt");
    }
}

#[test]
fn a_constant_off_by_one_part_in_a_million_fails_the_check() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("out");
    let s = scenario("paper_spiral", &["sim.duration=2"]);
    export(&s, "smc-ieso", Language::C, &dir);
    let path = dir.join("quadsim_controller.c");
    let source = std::fs::read_to_string(&path).unwrap();
    let line = source.lines().find(|l| l.starts_with("static const double QS_MASS = ")).unwrap();
    let mass: f64 = line["static const double QS_MASS = ".len()..].split(';').next().unwrap().parse().unwrap();
    assert_eq!(mass, s.model_params().mass, "the exported mass is the scenario's, to the bit");
    let wrong = format!("static const double QS_MASS = {:?};", mass * (1.0 + 1e-6));
    std::fs::write(&path, source.replacen(line.split(" /*").next().unwrap(), &wrong, 1)).unwrap();
    let (difference, passed) = check_c(&dir);
    assert!(!passed && difference > 1e-9, "the check must catch it: {difference:e}");
}

/// The Rust export is a crate of its own (no dependencies, `no_std`) whose test replays the run.
#[test]
fn the_rust_export_builds_alone_and_gives_quadsims_commands() {
    let tmp = tempfile::tempdir().unwrap();
    for (file, kind) in [("paper_spiral", "smc-ieso"), ("mocap_mems", "pid-eso"), ("rotor_limits", "pid")] {
        let dir = tmp.path().join(format!("{file}-{kind}"));
        export(&scenario(file, &["sim.duration=2"]), kind, Language::Rust, &dir);
        let lib = std::fs::read_to_string(dir.join("src/lib.rs")).unwrap();
        assert!(lib.contains("#![no_std]"));
        let manifest = std::fs::read_to_string(dir.join("Cargo.toml")).unwrap();
        assert!(!manifest.contains("[dependencies]"), "{manifest}");
        let out = Command::new(env!("CARGO"))
            .args(["test", "--release", "--offline", "--quiet", "--", "--nocapture"])
            .env("CARGO_TARGET_DIR", tmp.path().join("target"))
            .env_remove("RUSTFLAGS")
            .current_dir(&dir)
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
        assert!(out.status.success(), "{file} {kind}: {stdout}\n{}", String::from_utf8_lossy(&out.stderr));
        assert!(largest(&stdout) <= 1e-9, "{stdout}");
    }
}

/// A kind without a generator is refused by name, with the kinds that have one; an existing folder is
/// refused and left as it was.
#[test]
fn export_refuses_what_it_cannot_write() {
    let s = scenario("paper_spiral", &["sim.duration=1"]);
    for kind in [ControllerKind::Px4, ControllerKind::Se3, ControllerKind::None] {
        let error = codegen::export(&s, kind, Language::C, None, "t").err().unwrap().to_string();
        assert!(error.contains(kind.name()) && error.contains("smc-ieso, smc-eso, smc, pid, pid-eso"), "{error}");
    }
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("mine.txt"), "not quadsim's").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_quadsim"))
        .args(["export", "scenarios/paper_spiral.toml", "--lang", "c", "--out"])
        .arg(tmp.path())
        .current_dir(root())
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("--out") && stderr.contains("exists"), "{stderr}");
    let names: Vec<_> = std::fs::read_dir(tmp.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names, ["mine.txt"], "nothing added, nothing removed");
}
