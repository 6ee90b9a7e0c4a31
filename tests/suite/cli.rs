//! The `quadsim` binary end to end: outputs, exit codes and error messages.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use crate::common::root;

fn quadsim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_quadsim")).args(args).current_dir(root()).output().expect("quadsim runs")
}

fn text(out: &[u8]) -> String {
    String::from_utf8_lossy(out).into_owned()
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn paper() -> String {
    root().join("scenarios/paper_spiral.toml").display().to_string()
}

#[test]
fn run_prints_table4_and_writes_every_output() {
    let dir = tempfile::tempdir().unwrap();
    let (metrics, rrd, csv) = (dir.path().join("m.json"), dir.path().join("p.rrd"), dir.path().join("p.csv"));
    let out = quadsim(&[
        "run",
        &paper(),
        "--metrics",
        metrics.to_str().unwrap(),
        "--rrd",
        rrd.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]);
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{}", text(&out.stderr));
    assert!(stdout.contains("The paper's Table 4"), "{stdout}");
    assert!(stdout.contains("0.6328"), "the paper's x position RMSE is printed beside ours");
    let m = json(&metrics);
    for key in [
        "position_rmse_m",
        "position_rmse_after_transient_m",
        "position_max_error_m",
        "attitude_rmse_deg",
        "attitude_rmse_after_transient_deg",
        "force_disturbance_estimation_rmse_n",
        "compensated_force_disturbance_estimation_rmse_n",
        "peak_gyroscopic_torque_nm",
    ] {
        assert_eq!(m[key].as_array().map(Vec::len), Some(3), "{key}: {}", m[key]);
    }
    assert_eq!(m["control_total_variation_per_s"].as_array().unwrap().len(), 4);
    assert!(m["thrust_min_n"].as_f64().unwrap() < m["thrust_max_n"].as_f64().unwrap());
    assert_eq!(m["diverged"], false);
    assert_eq!(m["divergence_time_s"], serde_json::Value::Null);
    assert_eq!(m["observer_stable"], true);
    assert_eq!(m["steps"], 60_000);
    assert!(m["wall_time_s"].as_f64().unwrap() > 0.0);
    let contents = crate::recording::read(&rrd);
    assert!(contents.has_footer);
    let lines = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(lines.lines().count(), 60_001, "a header and one row per step");
}

#[test]
fn compare_writes_one_table_one_json_and_one_recording() {
    let dir = tempfile::tempdir().unwrap();
    let (metrics, rrd) = (dir.path().join("c.json"), dir.path().join("c.rrd"));
    let out = quadsim(&[
        "compare",
        &paper(),
        "--controllers",
        "smc-ieso,smc,pid",
        "--set",
        "sim.duration=4",
        "--metrics",
        metrics.to_str().unwrap(),
        "--rrd",
        rrd.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    assert!(stdout.contains("smc-ieso") && stdout.contains("pid"), "{stdout}");
    let m = json(&metrics);
    for name in ["smc-ieso", "smc", "pid"] {
        assert_eq!(m[name]["controller"], name);
        assert_eq!(m[name]["steps"], 4000);
    }
    assert_eq!(m["pid"]["force_disturbance_estimation_rmse_n"], serde_json::Value::Null, "no observer, no estimate");
    let contents = crate::recording::read(&rrd);
    for name in ["smc-ieso", "smc", "pid"] {
        assert!(contents.scalars.contains_key(&format!("{name}/position/error")), "{name} in the recording");
    }
}

#[test]
fn set_changes_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.json"), dir.path().join("b.json"));
    let args = |path: &PathBuf| {
        vec![
            "run".to_string(),
            paper(),
            "--set".into(),
            "sim.duration=3".into(),
            "--metrics".into(),
            path.display().to_string(),
        ]
    };
    assert!(quadsim(&args(&a).iter().map(String::as_str).collect::<Vec<_>>()).status.success());
    let mut with_mass = args(&b);
    with_mass.extend(["--set".into(), "vehicle.mass=1.5".into()]);
    assert!(quadsim(&with_mass.iter().map(String::as_str).collect::<Vec<_>>()).status.success());
    assert_ne!(json(&a)["thrust_max_n"], json(&b)["thrust_max_n"]);
}

#[test]
fn bad_input_is_a_clear_error_and_exit_code_2() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "[vehicle]\nmass = 2000.0\n").unwrap();
    let out = quadsim(&["run", bad.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(err.contains("bad.toml") && err.contains("vehicle.mass = 2000 kg") && err.contains("(0, 1000]"), "{err}");

    let out = quadsim(&["run", &paper(), "--controller", "lqr"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        {
            let e = text(&out.stderr);
            e.contains("'lqr'") && e.contains("--controller") && e.contains("smc-ieso, smc-eso, smc, pid, pid-eso")
        },
        "{}",
        text(&out.stderr)
    );

    let out = quadsim(&["run", &paper(), "--set", "controller.position.k_s=[1, 1]"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("controller.position.k_s"), "{}", text(&out.stderr));

    let out = quadsim(&["run", "no/such/scenario.toml"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("no/such/scenario.toml: cannot read the scenario"), "{}", text(&out.stderr));
}

#[test]
fn an_unwritable_output_is_reported_before_simulating() {
    let out = quadsim(&["run", &paper(), "--metrics", "/nonexistent-dir/m.json"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("/nonexistent-dir/m.json"), "{}", text(&out.stderr));
    assert!(text(&out.stdout).is_empty(), "nothing was simulated or printed: {}", text(&out.stdout));
    let out = quadsim(&["run", &paper(), "--rrd", "/nonexistent-dir/p.rrd"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("/nonexistent-dir/p.rrd"), "{}", text(&out.stderr));
}

#[test]
fn a_diverging_run_exits_1_and_still_writes_its_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let (metrics, rrd) = (dir.path().join("d.json"), dir.path().join("d.rrd"));
    let out = quadsim(&[
        "run",
        &paper(),
        "--set",
        "controller.observer_feed=paper-eq16",
        "--metrics",
        metrics.to_str().unwrap(),
        "--rrd",
        rrd.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(err.contains("Routh–Hurwitz condition") && err.contains("diverged at t = "), "{err}");
    let m = json(&metrics);
    assert_eq!(m["diverged"], true);
    assert!(m["divergence_time_s"].as_f64().unwrap() > 0.0);
    assert_eq!(m["observer_stable"], false);
    assert!(crate::recording::read(&rrd).has_footer);
}

#[test]
fn show_prints_the_effective_scenario_loadably() {
    let dir = tempfile::tempdir().unwrap();
    let gust = dir.path().join("gust.toml");
    std::fs::write(&gust, "[[disturbance.force.gusts]]\nstart = 2.0\nvalue = 1.0\n").unwrap();
    let out = quadsim(&["show", gust.to_str().unwrap(), "--set", "vehicle.mass=1.3", "--controller", "pid"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let shown = dir.path().join("shown.toml");
    std::fs::write(&shown, &out.stdout).unwrap();
    let back = quadsim::Scenario::load(&shown, &[]).unwrap();
    let expected =
        quadsim::Scenario::load(&gust, &["vehicle.mass=1.3".parse().unwrap(), "controller.kind=pid".parse().unwrap()])
            .unwrap();
    assert_eq!(back, expected, "show's TOML loads as the scenario that would run");
    assert_eq!(back.disturbance.force.amplitude, quadsim::Scenario::paper().disturbance.force.amplitude);
    assert_eq!(back.disturbance.force.gusts[0].value.to_array(), [1.0; 3]);
}

#[test]
fn keys_a_controller_ignores_are_refused_and_out_of_range_draws_are_redrawn() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    let out = quadsim(&[
        "tune",
        &paper(),
        "--params",
        "controller.pid.position.kp",
        "--objective",
        "position_rmse_m.norm",
        "--out",
        d,
    ]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("smc-ieso does not use this key (it is a PID gain)"), "{stderr}");
    // normal(1.2, 1) puts about 11 % of the draws at or below zero mass: each is drawn again, and counted.
    let out = quadsim(&[
        "montecarlo",
        &paper(),
        "--set",
        "sim.duration=0.5",
        "--runs",
        "40",
        "--vary",
        "vehicle.mass=normal(1.2,1)",
        "--out",
        d,
    ]);
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(stdout.contains("were drawn again"), "{stdout}");
    let rows: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("results.json")).unwrap()).unwrap();
    let masses: Vec<f64> = rows.as_array().unwrap().iter().map(|r| r["vehicle.mass"].as_f64().unwrap()).collect();
    assert_eq!(masses.len(), 40);
    assert!(masses.iter().all(|m| *m > 0.0 && *m <= 1000.0), "{masses:?}");
}

/// `quadsim tune` from a start where the objective had no value reported "3 evaluations", 1e12 before and
/// after, exit status 0 and an unchanged `tuned.toml`. An objective undefined at the start is now refused
/// before anything is optimised or written; a search in which nothing flies exits non-zero and says so, and
/// its `tuned.toml` says that its gains are the start's.
#[test]
fn tuning_that_has_nowhere_to_go_says_so() {
    let dir = tempfile::tempdir().unwrap();
    // The pitch step's window cut to 50 ms, before the step settles: no settling time at the start.
    let undefined = dir.path().join("undefined");
    let out = quadsim(&[
        "tune",
        "scenarios/pitch_step.toml",
        "--set",
        "trajectory.test.duration=0.05",
        "--params",
        "controller.attitude.k_s",
        "--objective",
        "step_settling_time_s",
        "--out",
        undefined.to_str().unwrap(),
    ]);
    let stderr = text(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    assert!(stderr.contains("undefined at the start (step_settling_time_s = NaN)"), "{stderr}");
    assert!(!undefined.exists(), "nothing is written");
    // A divergence limit of 1 cm against the spiral's 2.5 m initial offset: every run stops at t = 0.
    let diverging = dir.path().join("diverging");
    let out = quadsim(&[
        "tune",
        &paper(),
        "--set",
        "sim.duration=1",
        "--set",
        "sim.divergence.max_position_error=0.01",
        "--params",
        "controller.position.k_s",
        "--budget",
        "4",
        "--objective",
        "position_rmse_m.norm",
        "--out",
        diverging.to_str().unwrap(),
    ]);
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(1), "{stdout}{stderr}");
    assert!(stderr.contains("no point of the") && stderr.contains("longest-lasting at t = 0.000 s"), "{stderr}");
    assert!(stdout.contains("diverged 0.00 s"), "the objective is not shown as a number: {stdout}");
    let tuned = std::fs::read_to_string(diverging.join("tuned.toml")).unwrap();
    assert!(tuned.starts_with("# quadsim tune found no result in"), "{tuned}");
}

/// `quadsim margins` prints and writes (`--json`) the numbers of the loop model the app's table shows, from
/// the same code: on the pitch step flown by PID with motor lag, the JSON's margins are `LoopModel`'s; a
/// scenario with an estimator says which loops the model does not cover and why.
#[test]
fn margins_are_scriptable_and_the_models_own() {
    use quadsim::analysis::margins::LoopModel;
    use quadsim::control::Loop;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("margins.json");
    let set = ["--set", "vehicle.rotors.time_constant=0.008"];
    let out = quadsim(
        &[
            &["margins", "scenarios/pitch_step.toml", "--controller", "pid"][..],
            &set,
            &["--json", path.to_str().unwrap()],
        ]
        .concat(),
    );
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(stdout.contains("attitude θ") && stdout.contains("8.0 ms") && stdout.contains("no observer"), "{stdout}");
    let scenario = quadsim::Scenario::load(
        &root().join("scenarios/pitch_step.toml"),
        &["controller.kind=pid".parse().unwrap(), "vehicle.rotors.time_constant=0.008".parse().unwrap()],
    )
    .unwrap();
    let model = LoopModel::new(&scenario, Loop::Attitude, 1).unwrap().margins();
    let json = json(&path);
    let theta = &json["loops"][1];
    assert_eq!(theta["name"], "attitude θ");
    assert_eq!(theta["delay_margin_s"].as_f64(), model.delay_margin_s);
    assert_eq!(theta["phase_margin_deg"].as_f64(), model.phase_margin_deg);
    assert_eq!(theta["motor_lag_s"].as_f64(), Some(0.008));
    // With an estimator the loops are read through its belief: the model's numbers all the same.
    let out = quadsim(&["margins", "scenarios/mocap_mems.toml", "--json", "-"]);
    let listed: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let sensing = quadsim::Scenario::load(&root().join("scenarios/mocap_mems.toml"), &[]).unwrap();
    let model = LoopModel::new(&sensing, Loop::Attitude, 0).unwrap().margins();
    assert_eq!(listed["loops"][0]["phase_margin_deg"].as_f64(), model.phase_margin_deg, "{listed}");
    assert!(listed["loops"][0]["not_linear"].is_null(), "{listed}");
    assert_eq!(listed["observers"].as_array().unwrap().len(), 2, "the observers' reports");
    // A loop the model cannot hold says why.
    let vertical = ["--set", "estimator.attitude.linear_acceleration_time_constant=0"];
    let out = quadsim(&[&["margins", "scenarios/mocap_mems.toml", "--json", "-"][..], &vertical].concat());
    let listed: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(listed["loops"][0]["not_linear"].as_str().unwrap().contains("accelerometer"), "{listed}");
    // The attitude ESO's triple pole at −100 reads as three reals, not "−100.0+0.0j, −100.0−0.0j".
    let printed = text(&quadsim(&["margins", "scenarios/pitch_step.toml"]).stdout);
    assert!(printed.contains("poles -100.0, -100.0, -100.0;"), "{printed}");
}

/// The metrics file of `run` and of `compare` carries the same loop margins as `quadsim margins`, per
/// controller flown.
#[test]
fn the_metrics_file_carries_the_loop_margins() {
    let dir = tempfile::tempdir().unwrap();
    let (run, cmp, margins) = (dir.path().join("run.json"), dir.path().join("cmp.json"), dir.path().join("m.json"));
    let set = ["--set", "vehicle.rotors.time_constant=0.008", "--set", "sim.duration=1"];
    let ok = |args: &[&str]| assert!(quadsim(args).status.success(), "{args:?}");
    ok(&[
        &["run", "scenarios/pitch_step.toml", "--controller", "pid"][..],
        &set,
        &["--metrics", run.to_str().unwrap()],
    ]
    .concat());
    ok(&[
        &["compare", "scenarios/pitch_step.toml", "--controllers", "smc,pid"][..],
        &set,
        &["--metrics", cmp.to_str().unwrap()],
    ]
    .concat());
    ok(&[
        &["margins", "scenarios/pitch_step.toml", "--controller", "pid"][..],
        &set,
        &["--json", margins.to_str().unwrap()],
    ]
    .concat());
    let (run, cmp, margins) = (json(&run), json(&cmp), json(&margins));
    assert_eq!(run["loop_margins"], margins["loops"]);
    assert_eq!(cmp["pid"]["loop_margins"], margins["loops"]);
    assert_ne!(cmp["smc"]["loop_margins"], margins["loops"], "each controller its own");
}

/// `quadsim export --format px4-params` writes QGC's file of the scenario's PX4 parameters, and `quadsim
/// import --px4-params` reads a vehicle's file (with parameters quadsim does not model, which it names)
/// into a scenario that flies px4 with those values; a format without an exporter is refused.
#[test]
fn px4_parameters_go_out_to_qgc_and_come_back() {
    let dir = tempfile::tempdir().unwrap();
    let params = dir.path().join("tuned.params");
    let out = quadsim(&[
        "export",
        "scenarios/hover_gust.toml",
        "--set",
        "controller.px4.MC_ROLLRATE_P=0.21",
        "--format",
        "px4-params",
        "--out",
        params.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let mut file = std::fs::read_to_string(&params).unwrap();
    assert!(file.contains("1\t1\tMC_ROLLRATE_P\t0.21\t9\n"), "{file}");
    file += "1\t1\tSYS_AUTOSTART\t4001\t6\n";
    std::fs::write(&params, file).unwrap();
    let scenario = dir.path().join("imported.toml");
    let out = quadsim(&[
        "import",
        "scenarios/hover_gust.toml",
        "--px4-params",
        params.to_str().unwrap(),
        "--out",
        scenario.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        text(&out.stderr).contains("not modelled by quadsim and were ignored: SYS_AUTOSTART"),
        "{}",
        text(&out.stderr)
    );
    let s = quadsim::Scenario::load(&scenario, &[]).unwrap();
    assert_eq!(s.controller.kind, quadsim::ControllerKind::Px4);
    assert_eq!(s.controller.px4.mc_rollrate_p, 0.21);
    let out = quadsim(&["export", "scenarios/hover_gust.toml", "--format", "c", "--out", params.to_str().unwrap()]);
    assert!(!out.status.success() && text(&out.stderr).contains("no exporter"), "{}", text(&out.stderr));
}
