//! The battery (`[vehicle.battery]`) against hand computations: the current and voltage of a hover, the
//! charge it leaves, the energy, the top speed the sagging voltage leaves the motors, and the packs too weak
//! to hover, refused before the run.

use quadsim::{Scenario, Simulation, Trace};

use crate::common::{assert_close, paper_with, quiet_hover};

/// The paper's vehicle hovering without disturbances on a 4S pack of 5000 mAh, 20 mΩ, 70 % drive.
fn hover() -> Scenario {
    quiet_hover(&["vehicle.battery.enabled=true", "sim.duration=10"])
}

#[test]
fn a_hover_draws_the_hand_computed_current_and_voltage() {
    let s = hover();
    let mut trace = Trace::new(1, s.sim.steps() + 1);
    let m = Simulation::new(&s).run(&mut trace);
    // By hand: ω_h = √(m g / 4 b) = √(1.2 · 9.81 / 4.8e-6) = 1566.05 rad/s; four rotors' shaft power
    // 4 d ω_h³ = 353.4 W, over η = 0.7: P = 504.8 W. Full 4S pack E = 16.8 V, R = 0.02 Ω:
    // V = (E + √(E² − 4 R P)) / 2 = 16.18 V, I = P / V = 31.2 A.
    let w = (1.2f64 * 9.81 / 4.8e-6).sqrt();
    let p = 4.0 * 2.3e-8 * w.powi(3) / 0.7;
    let v_full = (16.8 + (16.8f64 * 16.8 - 4.0 * 0.02 * p).sqrt()) / 2.0;
    assert_close(p, 504.8, 0.1, "hover power");
    let first = trace.records[1].battery.expect("a battery");
    assert_close(first.voltage, v_full, 2e-3 * v_full, "voltage at the start of the hover");
    assert_close(first.current, p / v_full, 2e-3 * p / v_full, "current at the start");
    // At t = 10 s the charge drawn is ∫ I dt: I rises as E falls with the charge, by under 0.5 % here, so
    // the charge left is 1 − I T / C to 1e-4 (C = 5000 mAh = 18000 A·s).
    let last = trace.records.last().unwrap().battery.unwrap();
    let drawn = p / v_full * 10.0 / 18_000.0;
    assert_close(last.charge, 1.0 - drawn, 1e-4, "charge left after 10 s");
    // The open-circuit voltage at that charge, E = 4 (3.3 + 0.9 s), and the same hover power give the
    // terminal voltage there.
    let e = 4.0 * (3.3 + 0.9 * last.charge);
    let v_end = (e + (e * e - 4.0 * 0.02 * p).sqrt()) / 2.0;
    assert_close(last.voltage, v_end, 2e-3 * v_end, "voltage after 10 s");
    // The energy is P T, the lowest voltage the last one.
    assert_close(m.battery_energy_wh.unwrap(), p * 10.0 / 3600.0, 0.01 * p * 10.0 / 3600.0, "energy");
    assert_close(m.battery_lowest_voltage_v.unwrap(), last.voltage, 1e-9, "lowest voltage");
    assert_eq!(m.battery_charge_left_fraction, Some(last.charge));
}

#[test]
fn a_sagging_battery_lowers_the_top_speed() {
    // A pitch step asks for more than the rotors give; on a soft pack (3S, 0.05 Ω) the voltage sags under
    // the load, and no rotor may then exceed ω_max V / (n v_full) with the voltage of the step before.
    let s = Scenario::load(&crate::common::root().join("scenarios/pitch_step.toml"), &[])
        .unwrap()
        .with_overrides(&[
            "vehicle.battery.enabled=true".into(),
            "vehicle.battery.cells=3".into(),
            "vehicle.battery.internal_resistance=0.05".into(),
        ])
        .unwrap();
    let mut trace = Trace::new(1, s.sim.steps() + 1);
    Simulation::new(&s).run(&mut trace);
    let mut binding = 0;
    let mut lowest_cap = f64::INFINITY;
    for pair in trace.records.windows(2) {
        let cap = 2500.0 * pair[0].battery.unwrap().voltage / (3.0 * 4.2);
        let top = pair[1].rotor_speed.unwrap().into_iter().fold(0.0, f64::max);
        assert!(top <= cap + 1e-9, "t = {}: {top} rad/s above the {cap} rad/s the pack allows", pair[1].t);
        if top > cap - 1e-6 {
            binding += 1;
            lowest_cap = lowest_cap.min(cap);
        }
    }
    assert!(binding > 5 && lowest_cap < 0.9 * 2500.0, "the cap binds ({binding} steps) below ω_max: {lowest_cap}");
}

#[test]
fn a_pack_too_weak_to_hover_is_refused_before_the_run() {
    // 1S: E = 4.2 V delivers at most E² / 4R = 220.5 W, less than the 504.8 W a hover draws.
    let e = Scenario::default()
        .with_overrides(&["vehicle.battery.enabled=true".into(), "vehicle.battery.cells=1".into()])
        .unwrap_err()
        .to_string();
    assert!(e.contains("too weak to hover") && e.contains("505 W") && e.contains("220 W"), "{e}");
    // 3S with 0.05 Ω and ω_max = 1800 rad/s: it delivers the power, but sagged to 10.1 V the motors reach
    // 1800 · 10.1 / 12.6 = 1443 rad/s, less than ω_h.
    let sag = Scenario::default()
        .with_overrides(&[
            "vehicle.battery.enabled=true".into(),
            "vehicle.battery.cells=3".into(),
            "vehicle.battery.internal_resistance=0.05".into(),
            "vehicle.rotors.max_speed=1800".into(),
        ])
        .unwrap_err()
        .to_string();
    assert!(sag.contains("too weak to hover") && sag.contains("10.10 V") && sag.contains("1443 rad/s"), "{sag}");
    assert!(sag.contains("below the 1566 rad/s"), "{sag}");
    // On the ideal wrench a battery cannot act, and says so.
    let idle = paper_with(&["vehicle.battery.enabled=true"]);
    assert!(
        idle.warnings().iter().any(|w| w.contains("vehicle.battery.enabled = true cannot act")),
        "{:?}",
        idle.warnings()
    );
}
