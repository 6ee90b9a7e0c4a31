//! `quadsim design`: gains derived from the vehicle, checked by flying them. For every preset of `vehicles/`
//! and every feedback controller, the designed gains keep every modelled loop's margins (30° of phase, two
//! control periods of delay) and fly `hover_gust` on that vehicle (its real rotors, their lag, the gusts
//! scaled to it) without diverging, where the paper's Table 3 gains diverge on several.

use quadsim::analysis::design::{DELAY_MARGIN_PERIODS, PHASE_MARGIN_DEG, design};
use quadsim::scenario::preset::Preset;
use quadsim::{ControllerKind, Scenario, Simulation};

use crate::common::root;

/// The controllers `design` has rules for: every feedback kind but `px4` and `se3-eso` (the loop model
/// holds neither PX4's cascade nor the body-rate observer yet; `design` refuses them and says so).
fn designed() -> impl Iterator<Item = ControllerKind> {
    ControllerKind::ALL
        .into_iter()
        .filter(|k| k.is_feedback() && !matches!(k, ControllerKind::Px4 | ControllerKind::Se3Eso))
}

/// `hover_gust` on `preset`, its gusts scaled to the vehicle: the paper vehicle's 1.5 N force gust and 0.03 N·m
/// yaw step become the same accelerations (1.25 m/s², 0.55 rad/s²) on this one.
fn hover_gust(preset: Preset) -> Scenario {
    let set = [format!("vehicle.preset={}", preset.name()).parse().unwrap()];
    let mut s = Scenario::load(&root().join("scenarios/hover_gust.toml"), &set).unwrap();
    let p = s.vehicle.params;
    s.disturbance.force.gusts[0].value *= p.mass / 1.2;
    s.disturbance.torque.gusts[0].value *= p.inertia.z / 0.055;
    s
}

#[test]
fn designed_gains_keep_their_margins_and_fly_every_preset() {
    let mut paper_diverged = 0;
    for preset in Preset::ALL {
        let scenario = hover_gust(preset);
        let h = scenario.sim.control_period();
        for kind in designed() {
            let d = design(&scenario, kind).unwrap_or_else(|e| panic!("{preset} {kind}: {e}"));
            for l in &d.margins {
                let m = l.margins.as_ref().unwrap_or_else(|| panic!("{preset} {kind} {}: not linear", l.name));
                assert!(m.stable, "{preset} {kind} {}: unstable", l.name);
                if let Some(pm) = m.phase_margin_deg {
                    assert!(pm >= PHASE_MARGIN_DEG - 1e-9, "{preset} {kind} {}: phase margin {pm}", l.name);
                }
                if let Some(dm) = m.delay_margin_s {
                    assert!(dm >= DELAY_MARGIN_PERIODS * h - 1e-12, "{preset} {kind} {}: delay margin {dm}", l.name);
                }
            }
            let m = Simulation::new(&d.scenario).run(&mut ());
            assert!(!m.diverged, "{preset} {kind} designed: {}", m.status_line());
            // It holds the hover through the gust; how tightly is tuning's job (the design table of docs/src/design.md).
            let worst = m.position_max_error_m.iter().copied().fold(0.0, f64::max);
            assert!(worst < 10.0, "{preset} {kind} designed holds the hover: max error {worst} m");
            let paper = Simulation::with_controller(&scenario, kind).run(&mut ());
            paper_diverged += usize::from(paper.diverged);
        }
    }
    // The paper's gains diverge on several vehicles (every controller on the Crazyflie): what the design is for.
    assert!(paper_diverged >= 5, "the paper's gains diverged {paper_diverged} times");
}

/// The file `quadsim design` writes loads as a scenario with the designed gains, its header saying how.
#[test]
fn the_design_is_written_as_a_scenario_that_loads() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("designed.toml");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_quadsim"))
        .current_dir(root())
        .args(["design", "hover_gust", "--set", "vehicle.preset=crazyflie", "--controller", "pid", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(status.status.success(), "{}", String::from_utf8_lossy(&status.stderr));
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.starts_with("# Gains for `pid` designed by `quadsim design`"), "{text}");
    assert!(text.contains("attitude bandwidth roll/pitch") && text.contains("least phase margin"), "{text}");
    let s = Scenario::load(&out, &[]).unwrap();
    assert_eq!(s.controller.kind, ControllerKind::Pid);
    let expected = design(&hover_gust(Preset::Crazyflie), ControllerKind::Pid).unwrap();
    assert_eq!(s.controller.pid, expected.scenario.controller.pid);
}

/// A vehicle that cannot lift itself with room to spare is refused, with its numbers.
#[test]
fn a_vehicle_that_cannot_hover_has_no_design() {
    let heavy = hover_gust(Preset::Paper).with_overrides(&["vehicle.rotors.max_speed=1000".into()]).unwrap();
    let e = design(&heavy, ControllerKind::Pid).unwrap_err().to_string();
    assert!(e.contains("thrust-to-weight") && e.contains("below 1.05"), "{e}");
}

/// `tune --from-design` starts from the designed gains: what it does not tune stays the design's.
#[test]
fn tuning_starts_from_the_design_when_asked() {
    let dir = tempfile::tempdir().unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_quadsim"))
        .current_dir(root())
        .args(["tune", "hover_gust", "--set", "vehicle.preset=crazyflie", "--controller", "pid", "--from-design"])
        // The gust scaled to the 30 g vehicle (hover_gust's 1.5 N is five times its weight).
        .args(["--set", "disturbance.force.gusts[0].value=[0.0375, 0, 0]"])
        .args(["--set", "disturbance.torque.gusts[0].value=[0, 0, 1.576e-5]"])
        .args(["--objective", "position_rmse_after_transient_m.norm", "--params", "controller.pid.position.kp"])
        .args(["--budget", "4", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("starting from the designed gains"), "{stdout}");
    let tuned = Scenario::load(&dir.path().join("tuned.toml"), &[]).unwrap();
    let set = ["vehicle.preset=crazyflie".parse().unwrap()];
    let base = Scenario::load(&root().join("scenarios/hover_gust.toml"), &set).unwrap();
    let designed = design(&base, ControllerKind::Pid).unwrap().scenario;
    assert_eq!(tuned.controller.pid.attitude, designed.controller.pid.attitude, "the untuned gains are the design's");
}

/// With sensors and the fusion estimator (`mocap_mems`: MEMS IMU, mocap fixes, real rotors), the loop model
/// holds no estimator: the design checks the loops reading the truth, says so, and the flown designs (with
/// the estimator) all fly the paper's spiral, where the paper's gains diverge with four of the five.
#[test]
fn designs_with_an_estimator_say_what_the_margins_leave_out_and_fly() {
    let s = Scenario::load(&root().join("scenarios/mocap_mems.toml"), &[]).unwrap();
    let mut paper_diverged = 0;
    for kind in designed() {
        let d = design(&s, kind).unwrap_or_else(|e| panic!("{kind}: {e}"));
        assert!(d.derivation.iter().any(|l| l.contains("without the sensors and estimator")), "{:?}", d.derivation);
        let m = Simulation::new(&d.scenario).run(&mut ());
        assert!(!m.diverged, "{kind} designed: {}", m.status_line());
        paper_diverged += usize::from(Simulation::with_controller(&s, kind).run(&mut ()).diverged);
    }
    assert_eq!(paper_diverged, 4, "the paper's gains on real rotors with sensing");
}
