//! The paper's experiment: bounds a correct implementation must meet and a wrong one would miss, and the
//! paper's comparative claims where our own independent checks support them (docs/src/paper.md: "Reproducing the
//! paper" lists the claims that do not hold).

use quadsim::control::ControllerKind;
use quadsim::control::observer::{EsoGains, estimation_error_response};
use quadsim::sim::Trace;
use quadsim::{Metrics, Scenario, Simulation};

use crate::common::{paper_with, run};

fn traced(scenario: &Scenario) -> (Metrics, Trace) {
    let mut sim = Simulation::new(scenario);
    let mut trace = Trace::new(1, sim.total_steps());
    let m = sim.run(&mut trace);
    (m, trace)
}

#[test]
fn paper_run_meets_bounds_derived_from_the_design() {
    let scenario = Scenario::paper();
    let (m, trace) = traced(&scenario);
    assert!(!m.diverged, "{}", m.status_line());
    assert!(m.observer_stable);

    // Reaching phase: s_x(0) = c e_x(0) = 2·(−2.5), reached at rate k_s = 0.5 m/s² less the residual
    // disturbance: about 10 s. Well after that, every axis is within the paper's ±0.1 m band.
    for r in trace.records.iter().filter(|r| r.t > 15.0) {
        let e = r.state.position - r.reference.position;
        assert!(e.abs().max_element() < 0.1, "position error {e} at t = {}", r.t);
    }
    for axis in 1..3 {
        assert!(m.position_max_error_after_transient_m[axis] < 0.1, "{:?}", m.position_max_error_after_transient_m);
    }

    // The raw estimate d̂ of a sinusoid A sin(ωt) has RMS error |G(jω)| A/√2 with G of the ESO alone;
    // with d̂ + k m e_o the error must be several times smaller (its own G has the zero s²).
    let gains = EsoGains { beta1: 300.0, beta2: 3.0e4, beta3: 1.0e6 };
    let force = &scenario.disturbance.force;
    let raw = m.force_disturbance_estimation_rmse_after_transient_n.unwrap();
    let compensated = m.compensated_force_disturbance_estimation_rmse_after_transient_n.unwrap();
    for axis in 0..3 {
        let omega = std::f64::consts::TAU * force.frequency[axis];
        let predicted =
            estimation_error_response(&gains, 1.0 / 1.2, 0.0, omega).norm() * force.amplitude[axis] / 2f64.sqrt();
        let rel = (raw[axis] - predicted).abs() / predicted;
        assert!(rel < 0.1, "axis {axis}: d̂ error {} vs linear prediction {predicted}", raw[axis]);
        assert!(compensated[axis] < raw[axis] / 4.0, "axis {axis}: {} vs {}", compensated[axis], raw[axis]);
    }

    // Gyroscopic torques: (Iz − Ix) q r with r up to Aψ·2πfψ ≈ 1.1 rad/s and tilt rates of a few 0.1 rad/s:
    // of the order of the paper's 0.01 N·m.
    let peak = m.peak_gyroscopic_torque_nm.iter().copied().fold(0.0, f64::max);
    assert!((0.003..0.03).contains(&peak), "peak gyroscopic torque {peak}");

    // Thrust after the transient stays in the paper's 10.5–13 N (hover is 11.77 N).
    for r in trace.records.iter().filter(|r| r.t >= scenario.metrics.transient) {
        assert!((10.5..=13.0).contains(&r.applied[0]), "u1 = {} at t = {}", r.applied[0], r.t);
    }
}

#[test]
fn force_disturbances_are_estimated_within_a_tenth_of_a_second() {
    // Section 4.3 (3). With ω0 = 100 rad/s the observer's slowest pole is about 25 ms.
    let m = run(&Scenario::paper());
    for t in m.force_disturbance_settling_time_s.unwrap() {
        let t = t.expect("settles");
        assert!(t <= 0.1, "settling time {t}");
    }
}

#[test]
fn the_paper_literal_wirings_fail_as_decisions_1_and_2_say() {
    // Decision 1: the eq. 16 loop with k = β2 violates Routh–Hurwitz and diverges.
    let m = run(&paper_with(&["controller.observer_feed=paper-eq16"]));
    assert!(!m.observer_stable);
    let violations: Vec<String> = m.observers.iter().filter_map(|o| o.violation()).collect();
    assert!(violations.iter().any(|v| v.contains("β1·(β2 − k) > β3/m")), "{violations:?}");
    assert!(m.diverged && m.divergence_time_s.unwrap() < 5.0, "{}", m.status_line());
    // Decision 2: feeding the commanded u_vx, u_vy to the x/y observers diverges within the first second.
    let m = run(&paper_with(&["controller.xy_observer_input=commanded"]));
    assert!(m.observer_stable, "the observer itself is fine");
    assert!(m.diverged && m.divergence_time_s.unwrap() < 1.0, "{}", m.status_line());
    // Our readings of both fly.
    assert!(!run(&Scenario::paper()).diverged);
}

#[test]
fn ieso_compensation_beats_a_plain_eso_and_no_observer() {
    let paper = Scenario::paper();
    let runs: Vec<Metrics> = [ControllerKind::SmcIeso, ControllerKind::SmcEso, ControllerKind::Smc]
        .iter()
        .map(|&k| Simulation::with_controller(&paper, k).run(&mut ()))
        .collect();
    let (ieso, eso, smc) = (&runs[0], &runs[1], &runs[2]);
    // What the law cancels: d̂ + k m e_o for IESO, d̂ for the plain ESO (whose k is 0).
    let effective = ieso.compensated_force_disturbance_estimation_rmse_after_transient_n.unwrap();
    let plain = eso.compensated_force_disturbance_estimation_rmse_after_transient_n.unwrap();
    for axis in 0..3 {
        assert!(effective[axis] * 4.0 < plain[axis], "axis {axis}: {effective:?} vs {plain:?}");
    }
    // k does not change d̂ itself (docs/src/decisions.md): the raw estimates agree closely.
    let (a, b) = (
        ieso.force_disturbance_estimation_rmse_after_transient_n.unwrap(),
        eso.force_disturbance_estimation_rmse_after_transient_n.unwrap(),
    );
    for axis in 0..3 {
        assert!((a[axis] - b[axis]).abs() < 0.1 * b[axis], "raw d̂: {a:?} vs {b:?}");
    }
    // Better estimates, better tracking on the axes past their reaching phase.
    for axis in 1..3 {
        let (i, e, s) = (
            ieso.position_rmse_after_transient_m[axis],
            eso.position_rmse_after_transient_m[axis],
            smc.position_rmse_after_transient_m[axis],
        );
        assert!(i < e && e < s, "axis {axis}: smc-ieso {i}, smc-eso {e}, smc {s}");
    }
}

/// Yaw tracking (RMSE after the transient, deg) and yaw-torque chattering (total variation of u4 per second)
/// with sign switching and attitude sliding gain `k_s`.
fn yaw_with_sign(kind: &str, k_s: f64) -> (f64, f64) {
    let m = run(&paper_with(&[
        &format!("controller.kind={kind}"),
        "controller.switching=sign",
        &format!("controller.attitude.k_s={k_s}"),
    ]));
    assert!(!m.diverged, "{}", m.status_line());
    (m.attitude_rmse_after_transient_deg[2], m.control_total_variation_after_transient_per_s[3])
}

#[test]
fn ieso_needs_less_sliding_gain_and_chatters_less_for_the_same_yaw_tracking() {
    // Section 4.3 (2), checked on the yaw channel, whose torque is not driven by the position loop. With the
    // ideal sign function the chattering of u4 grows with k_s; IESO reaches a given tracking with a smaller
    // k_s because less disturbance is left for the switching term.
    let (ieso_rmse, ieso_tv) = yaw_with_sign("smc-ieso", 1.0);
    let needed = [1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0]
        .into_iter()
        .map(|k| (k, yaw_with_sign("smc", k)))
        .find(|(_, (rmse, _))| *rmse <= ieso_rmse);
    let (k_smc, (rmse, tv)) = needed.expect("standard SMC reaches the IESO's yaw tracking within k_s ≤ 8");
    assert!(k_smc > 1.0, "standard SMC needs a larger gain (k_s = {k_smc})");
    assert!(
        tv > 2.0 * ieso_tv,
        "u4 total variation: SMC {tv:.1}/s (k_s = {k_smc}, RMSE {rmse:.4}°) vs IESO {ieso_tv:.1}/s"
    );
}

#[test]
fn observers_absorb_a_twenty_percent_mass_error() {
    // The plant is 0.24 kg heavier than the model: 0.2 g = 1.96 m/s² of unmodelled acceleration, more than
    // k_s = 0.5 m/s² can reject, but a constant that an ESO estimates.
    let scenario = Scenario::load(&crate::common::root().join("scenarios/lemniscate_mass_error.toml"), &[]).unwrap();
    let ieso = Simulation::with_controller(&scenario, ControllerKind::SmcIeso).run(&mut ());
    let smc = Simulation::with_controller(&scenario, ControllerKind::Smc).run(&mut ());
    assert!(ieso.position_rmse_after_transient_m[2] < 0.01, "{:?}", ieso.position_rmse_after_transient_m);
    assert!(smc.position_rmse_after_transient_m[2] > 1.0, "{:?}", smc.position_rmse_after_transient_m);
}

#[test]
fn runs_are_deterministic() {
    let scenario = Scenario::load(&crate::common::root().join("scenarios/circle_random_wind.toml"), &[]).unwrap();
    let mut a = run(&scenario);
    let mut b = run(&scenario);
    a.wall_time_s = 0.0;
    b.wall_time_s = 0.0;
    assert_eq!(a, b);
    let other = scenario.with_overrides(&["sim.seed=8".into()]).unwrap();
    assert_ne!(run(&other).position_rmse_m, a.position_rmse_m, "the seed matters");
}

/// The docs' "what each controller survives" tables (`docs/src/robustness.md`) (the harsher world's and the sensors'): scenario
/// name → one cell per feedback controller, in the order of `ControllerKind::ALL` (smc-ieso, smc-eso, smc,
/// pid, pid-eso, se3).
fn survival_table() -> std::collections::BTreeMap<String, Vec<String>> {
    let readme = std::fs::read_to_string(crate::common::root().join("docs/src/robustness.md")).unwrap();
    ["## A harsher world", "## Truth and belief"]
        .iter()
        .flat_map(|heading| {
            let section = readme.split(heading).nth(1).expect("the docs' survival table").to_string();
            section
                .lines()
                .skip_while(|l| !l.starts_with("| scenario"))
                .skip(2)
                .take_while(|l| l.starts_with('|'))
                .map(|l| {
                    let cells: Vec<String> = l.split('|').map(|c| c.trim().to_string()).collect();
                    let name = cells[1].split('`').nth(1).expect("a scenario name in backquotes").to_string();
                    let kinds = ControllerKind::ALL.iter().filter(|k| k.is_feedback()).count();
                    assert_eq!(cells.len(), kinds + 3, "a cell per controller: {l}");
                    (name, cells[2..2 + kinds].to_vec())
                })
                .collect::<Vec<_>>()
        })
        .collect()
}

#[test]
fn every_shipped_scenario_runs_and_fails_only_where_the_docs_say() {
    // Each scenario flies with every controller; a run may diverge or crash only where the docs'
    // survival table says it does, and every run the table calls a crash or a divergence must be one.
    let table = survival_table();
    assert_eq!(table.len(), 9, "{table:?}");
    let dir = crate::common::root().join("scenarios");
    let mut count = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let scenario = Scenario::load(&path, &[]).unwrap_or_else(|e| panic!("{e}"));
            let name = path.file_stem().unwrap().to_string_lossy().to_string();
            for (i, kind) in ControllerKind::ALL.into_iter().filter(|k| k.is_feedback()).enumerate() {
                let m = Simulation::with_controller(&scenario, kind).run(&mut ());
                let said = table.get(&name).map(|cells| &cells[i]);
                let fails = said.is_some_and(|c| c.contains("crashes") || c.contains("diverges"));
                assert_eq!(m.diverged, fails, "{name} with {kind}: {} (docs: {said:?})", m.status_line());
                if let Some(cell) = said.filter(|c| c.contains("crashes")) {
                    let cause = m.divergence_cause.unwrap_or_default();
                    assert!(cause.contains("hit the ground"), "{name} with {kind}: {cause} (docs: {cell})");
                }
            }
            assert!(run(&scenario).observer_stable, "{}", path.display());
            count += 1;
        }
    }
    assert!(count >= 15, "only {count} scenarios");
}

#[test]
fn the_paper_scenario_file_is_the_default() {
    let file = Scenario::load(&crate::common::root().join("scenarios/paper_spiral.toml"), &[]).unwrap();
    assert_eq!(file, Scenario::paper());
    assert!(file.is_paper_experiment());
}

#[test]
fn a_slower_controller_still_tracks() {
    let scenario = Scenario::load(&crate::common::root().join("scenarios/slow_control.toml"), &[]).unwrap();
    assert_eq!(scenario.sim.control_every(), 5);
    let m = run(&scenario);
    for axis in 1..3 {
        assert!(m.position_rmse_after_transient_m[axis] < 0.01, "{:?}", m.position_rmse_after_transient_m);
    }
}
