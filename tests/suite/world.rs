//! The harsher world of issue 9 from first principles: the general mixer against eq. 3 and against r × F,
//! rotor faults against a hand-computed hover trim, and the errors of bad fault keys.

use glam::DVec3;
use quadsim::model::{Frame, Mixer, VehicleParams};
use quadsim::sim::{Simulation, Trace};

use crate::common::{assert_close, paper_with};

#[test]
fn the_plus_frame_is_eq_3_exactly() {
    let p = VehicleParams::default();
    let (b, l, d) = (p.lift_coefficient, p.arm_length, p.drag_coefficient);
    let lb = l * b;
    let eq3 = [[b, b, b, b], [0.0, -lb, 0.0, lb], [-lb, 0.0, lb, 0.0], [d, -d, d, -d]].map(|row| row.to_vec());
    assert_eq!(Mixer::new(&p).matrix(), eq3);
}

#[test]
fn every_frame_mixes_as_forces_at_the_arm_tips_and_inverts() {
    // Rotor i of an n-rotor frame at r_i = l (cos α_i, sin α_i, 0), α_i = α_1 − i 360°/n (clockwise seen from
    // above), lifting b along body z: torque r_i × (0, 0, b), plus the reaction c_i d about z with spins
    // alternating from clockwise (c = +1); and B B⁺ = I.
    let frames = [(Frame::Plus, 4, 0.0), (Frame::X, 4, 45.0), (Frame::HexaPlus, 6, 0.0), (Frame::HexaX, 6, 30.0)];
    let frames = frames.into_iter().chain([(Frame::OctoPlus, 8, 0.0), (Frame::OctoX, 8, 22.5)]);
    for (frame, n, first) in frames {
        let p = VehicleParams { frame, ..VehicleParams::default() };
        let mixer = Mixer::new(&p);
        assert_eq!(mixer.count(), n);
        let m = mixer.matrix();
        let columns: Vec<[f64; 4]> = (0..n).map(|i| std::array::from_fn(|row| m[row][i])).collect();
        for (i, column) in columns.iter().enumerate() {
            let alpha = (first - 360.0 / n as f64 * i as f64).to_radians();
            let spin = if i % 2 == 0 { 1.0 } else { -1.0 };
            let r = p.arm_length * DVec3::new(alpha.cos(), alpha.sin(), 0.0);
            let torque = r.cross(DVec3::Z * p.lift_coefficient) + DVec3::Z * spin * p.drag_coefficient;
            assert_close(column[0], p.lift_coefficient, 1e-20, "lift");
            for k in 0..3 {
                assert_close(column[k + 1], torque[k], 1e-18, &format!("{frame} rotor {} torque {k}", i + 1));
            }
        }
        let u = [11.0, 0.05, -0.03, 0.004];
        let back = mixer.wrench(mixer.speed_squared(u));
        for k in 0..4 {
            assert_close(back[k], u[k], 1e-12 * u[k].abs().max(1.0), "B B⁺ u = u");
        }
    }
    // The x frame needs √2 more roll torque per rotor-speed difference than the plus frame's arm gives.
    let x = Mixer::new(&VehicleParams { frame: Frame::X, ..VehicleParams::default() }).matrix();
    assert_close(x[1][3], 0.25 * 1.2e-6 * std::f64::consts::FRAC_1_SQRT_2, 1e-20, "x frame roll arm");
}

/// Hover at rest with the paper's controller and no disturbances, `extra` applied; the record at the end.
fn hover(extra: &[&str]) -> quadsim::StepRecord {
    let s = crate::common::quiet_hover(&[&["sim.duration=25"], extra].concat());
    let mut trace = Trace::new(1, 25_001);
    let m = Simulation::new(&s).run(&mut trace);
    assert!(m.divergence_cause.is_none(), "{:?}", m.divergence_cause);
    *trace.records.last().expect("steps")
}

#[test]
fn hover_trim_with_a_weakened_rotor_matches_the_hand_computation() {
    // Rotor 1 at η = 0.7, unknown to the controller, whose observers absorb the torque it no longer makes.
    // At rest the real wrench is (m g, 0, 0, 0). With the "+" frame, roll and pitch need T4 = T2 and
    // T3 = T1, yaw needs η1 ω1² − ω2² + ω3² − ω4² = 0 in thrust units, i.e. T1 − T2 + T3 − T4 = 0 (equal
    // drag-to-lift ratios), so all four thrusts are m g/4: ωi² = m g/(4 b ηi). By hand, m g/(4 b) =
    // 1.2 · 9.81 / 4.8e-6 = 2 452 500 rad²/s²: ω = 1566.05 rad/s for the healthy rotors and
    // 1566.05/√0.7 = 1871.8 rad/s for rotor 1.
    let r = hover(&["faults.rotors=[{ rotor = 1, start = 2.0, effectiveness = 0.7 }]"]);
    assert_eq!(r.rotor_effectiveness[..4], [0.7, 1.0, 1.0, 1.0]);
    let healthy = (2_452_500.0f64).sqrt();
    let expected = [healthy / 0.7f64.sqrt(), healthy, healthy, healthy];
    for (i, (speed, want)) in r.rotor_speed.unwrap().iter().zip(expected).enumerate() {
        assert_close(*speed, want, 1e-3 * want, &format!("rotor {} trim speed", i + 1));
    }
    assert!(r.position_error().length() < 1e-3, "and the vehicle holds its place: {}", r.position_error());
    // Known to the controller, the allocation is right from the start and the result the same.
    let known = hover(&["faults.rotors=[{ rotor = 1, start = 2.0, effectiveness = 0.7, known = true }]"]);
    for (speed, want) in known.rotor_speed.unwrap().iter().zip(expected) {
        assert_close(*speed, want, 1e-3 * want, "known fault trim");
    }
}

#[test]
fn a_rotor_error_is_a_fault_from_the_start() {
    // A rotor built 30 % weak (lift_error = −0.3, drag_error = −0.3) trims exactly as η = 0.7.
    let r = hover(&["vehicle.rotors.lift_error=[-0.3, 0, 0, 0]", "vehicle.rotors.drag_error=[-0.3, 0, 0, 0]"]);
    let healthy = (2_452_500.0f64).sqrt();
    assert_close(r.rotor_speed.unwrap()[0], healthy / 0.7f64.sqrt(), 2.0, "weak rotor's trim");
}

#[test]
fn bad_fault_keys_name_the_key_and_range() {
    let msg = |set: &str| {
        quadsim::Scenario::paper().with_overrides(&[set.to_string()]).expect_err("must be refused").to_string()
    };
    let m = msg("faults.rotors=[{ rotor = 5, start = 1.0, effectiveness = 0.5 }]");
    assert!(m.contains("faults.rotors[0].rotor = 5 is out of range: allowed [1, 4]"), "{m}");
    let m = msg("faults.rotors=[{ rotor = 2, start = 1.0, effectiveness = 1.5 }]");
    assert!(m.contains("faults.rotors[0].effectiveness = 1.5 is out of range: allowed [0, 1]"), "{m}");
    let m = msg("faults.rotors=[{ rotor = 2, start = 1.0, effectiveness = 0.0, known = true }]");
    assert!(m.contains("faults.rotors[0].known") && m.contains("cannot make the thrust and all three torques"), "{m}");
    let m = msg("vehicle.rotors.lift_error[2]=-1");
    assert!(m.contains("vehicle.rotors.lift_error[2] = -1 is out of range: allowed (-1, 1]"), "{m}");
    let m = msg("vehicle.frame=h");
    assert!(m.contains("vehicle.frame") && m.contains("plus") && m.contains("x"), "{m}");
}

/// The open-loop vehicle (`none`) in calm paper conditions with `extra`, flown for `seconds`; the states at
/// every 0.1 s.
fn open_loop(extra: &[&str], seconds: f64) -> Vec<quadsim::StepRecord> {
    let base = ["disturbance.force.amplitude=0", "disturbance.torque.amplitude=0", "controller.kind=none"];
    let duration = format!("sim.duration={seconds}");
    let s = paper_with(&[&base[..], extra, &[duration.as_str(), "sim.divergence.max_position_error=1e6"]].concat());
    let mut trace = Trace::new(100, (seconds * 1000.0) as usize);
    let m = Simulation::new(&s).run(&mut trace);
    assert!(m.divergence_cause.is_none(), "{:?}", m.divergence_cause);
    trace.records
}

#[test]
fn falling_through_still_air_reaches_the_terminal_velocity_of_its_drag() {
    // No thrust, m v̇ = −m g − c v (linear): v = −(m g / c)(1 − e^{−c t/m}); with quadratic drag
    // m v̇ = −m g + c_q v², v = −v_t tanh(g t / v_t), v_t = √(m g / c_q).
    let (m, g) = (1.2, 9.81);
    let records = open_loop(&["controller.open_loop_thrust=0", "vehicle.drag.linear=[0, 0, 0.6]"], 10.0);
    for r in &records {
        let expected = -(m * g / 0.6) * (1.0 - (-0.6 * r.t / m).exp());
        assert_close(r.state.velocity.z, expected, 1e-9, &format!("linear drag fall at t = {}", r.t));
    }
    let records = open_loop(&["controller.open_loop_thrust=0", "vehicle.drag.quadratic=[0, 0, 0.05]"], 10.0);
    let vt = (m * g / 0.05f64).sqrt();
    for r in &records {
        assert_close(r.state.velocity.z, -vt * (g * r.t / vt).tanh(), 1e-8, &format!("quadratic drag fall at {}", r.t));
    }
    let last = records.last().expect("records").state.velocity.z;
    assert!((last + vt).abs() < 0.01 * vt, "terminal velocity {last} vs −{vt}");
}

#[test]
fn a_level_vehicle_drifts_with_a_steady_wind_as_its_drag_says() {
    // Hover thrust and no torque keep the vehicle level; a wind w = 3 m/s along x then drags it along:
    // linear drag, m ė = −c e for e = w − v: v = w (1 − e^{−c t/m}); quadratic, m ė = −c_q e²:
    // v = w − w / (1 + c_q w t / m). The drag force recorded is c (w − v) (body = inertial when level).
    let records = open_loop(&["wind.mean=[3, 0, 0]", "vehicle.drag.linear=[0.4, 0.4, 0.1]"], 10.0);
    for r in &records {
        let v = 3.0 * (1.0 - (-0.4 * r.t / 1.2).exp());
        assert_close(r.state.velocity.x, v, 1e-9, &format!("linear drift at t = {}", r.t));
        assert_close(r.drag_force.x, 0.4 * (3.0 - r.state.velocity.x), 1e-9, "recorded drag");
        assert_eq!(r.wind, DVec3::new(3.0, 0.0, 0.0));
        assert!(r.state.velocity.z.abs() < 1e-9 && r.state.velocity.y.abs() < 1e-12);
    }
    let records = open_loop(&["wind.mean=[3, 0, 0]", "vehicle.drag.quadratic=[0.03, 0.03, 0.06]"], 10.0);
    for r in &records {
        let v = 3.0 - 3.0 / (1.0 + 0.03 * 3.0 * r.t / 1.2);
        assert_close(r.state.velocity.x, v, 1e-9, &format!("quadratic drift at t = {}", r.t));
    }
    // Without drag coefficients the wind moves nothing.
    let records = open_loop(&["wind.mean=[3, 0, 0]"], 2.0);
    assert!(records.iter().all(|r| r.state.velocity == DVec3::ZERO && r.drag_force == DVec3::ZERO));
}

/// In-place radix-2 FFT of (re, im) pairs; `data.len()` a power of two.
fn fft(data: &mut [(f64, f64)]) {
    let n = data.len();
    let mut j = 0;
    for i in 1..n {
        let mut bit = n >> 1;
        while j & bit != 0 {
            j ^= bit;
            bit >>= 1;
        }
        j |= bit;
        if i < j {
            data.swap(i, j);
        }
    }
    let mut len = 2;
    while len <= n {
        let angle = -std::f64::consts::TAU / len as f64;
        for start in (0..n).step_by(len) {
            for k in 0..len / 2 {
                let (s, c) = (angle * k as f64).sin_cos();
                let (a, b) = (data[start + k], data[start + k + len / 2]);
                let t = (b.0 * c - b.1 * s, b.0 * s + b.1 * c);
                data[start + k] = (a.0 + t.0, a.1 + t.1);
                data[start + k + len / 2] = (a.0 - t.0, a.1 - t.1);
            }
        }
        len <<= 1;
    }
}

#[test]
fn dryden_turbulence_has_the_dryden_spectra() {
    // 2²¹ samples at h = 0.01 s of turbulence with σ = (1.0, 0.8, 0.5) m/s, L = (20, 20, 10) m, V = 10 m/s.
    // Welch's estimate with K = 256 Hann segments of 8192 samples, averaged over B = 4 bins two apart
    // (nearly independent), is Φ̄ χ²_ν/ν with ν = 2 K B = 2048: its relative standard deviation is
    // √(2/ν) = 3.1 %, and each estimate must lie within ±4 of them (a 1-in-15 000 band) of the
    // analytic spectrum averaged over the same bins. The sample variances must be σ² within 10 %.
    use quadsim::world::wind::{Dryden, TurbulenceModel, TurbulenceParams};
    let params = TurbulenceParams {
        model: TurbulenceModel::Dryden,
        airspeed: Some(10.0),
        intensity: Some(DVec3::new(1.0, 0.8, 0.5)),
        scale_length: Some(DVec3::new(20.0, 20.0, 10.0)),
        ..TurbulenceParams::default()
    };
    let (h, segment, segments) = (0.01, 8192usize, 256usize);
    let mut dryden = Dryden::new(&params, DVec3::new(10.0, 0.0, 0.0), h, 42);
    let samples: Vec<DVec3> = (0..segment * segments)
        .map(|_| {
            let c = dryden.components();
            dryden.advance();
            c
        })
        .collect();
    let v = 10.0;
    let sigma = [1.0, 0.8, 0.5];
    let length = [20.0, 20.0, 10.0];
    let phi = |axis: usize, w: f64| {
        let (s, l) = (sigma[axis], length[axis]);
        let x = l * w / v;
        if axis == 0 {
            s * s * 2.0 * l / (std::f64::consts::PI * v) / (1.0 + x * x)
        } else {
            s * s * l / (std::f64::consts::PI * v) * (1.0 + 3.0 * x * x) / ((1.0 + x * x) * (1.0 + x * x))
        }
    };
    let window: Vec<f64> =
        (0..segment).map(|n| 0.5 - 0.5 * (std::f64::consts::TAU * n as f64 / segment as f64).cos()).collect();
    let power: f64 = window.iter().map(|w| w * w).sum();
    let band = 4.0 * (2.0 / (2.0 * segments as f64 * 4.0)).sqrt();
    for axis in 0..3 {
        let values: Vec<f64> = samples.iter().map(|c| c[axis]).collect();
        let variance = values.iter().map(|x| x * x).sum::<f64>() / values.len() as f64;
        assert_close(variance, sigma[axis] * sigma[axis], 0.1 * sigma[axis] * sigma[axis], "turbulence variance");
        let mut psd = vec![0.0; segment / 2];
        for chunk in values.chunks(segment) {
            let mut data: Vec<(f64, f64)> = chunk.iter().zip(&window).map(|(x, w)| (x * w, 0.0)).collect();
            fft(&mut data);
            for (k, p) in psd.iter_mut().enumerate() {
                // One-sided, per rad/s: 2 h |X|² / Σw² / (2π).
                *p += h * (data[k].0 * data[k].0 + data[k].1 * data[k].1) / (std::f64::consts::PI * power);
            }
        }
        let df = 1.0 / (segment as f64 * h);
        for f in [0.03, 0.1, 0.3, 1.0, 3.0] {
            let k0 = (f / df).round() as usize;
            let bins = [k0, k0 + 2, k0 + 4, k0 + 6];
            let estimate = bins.iter().map(|&k| psd[k] / segments as f64).sum::<f64>() / 4.0;
            let expected = bins.iter().map(|&k| phi(axis, std::f64::consts::TAU * k as f64 * df)).sum::<f64>() / 4.0;
            let ratio = estimate / expected;
            assert!(
                (ratio - 1.0).abs() < band,
                "axis {axis} at {f} Hz: estimate/Dryden = {ratio:.3} (band ±{band:.3})"
            );
        }
    }
}

#[test]
fn low_altitude_dryden_parameters_are_mil_f_8785c() {
    // By hand at h = 10 m = 32.81 ft: 0.177 + 0.000823 · 32.81 = 0.20400; L_u = L_v = 32.81 / 0.20400^1.2
    // = 221.0 ft = 67.37 m, L_w = 10 m; σ_w = 0.1 W₂₀ and σ_u = σ_v = σ_w / 0.20400^0.4 = 1.889 σ_w.
    let t = quadsim::world::wind::TurbulenceParams { wind_speed_6m: 15.4, height: 10.0, ..Default::default() };
    let (l, s) = (t.scale_lengths(), t.intensities());
    assert_close(l.x, 67.37, 0.01, "L_u");
    assert_close(l.z, 10.0, 1e-9, "L_w");
    assert_close(s.z, 1.54, 1e-9, "σ_w");
    assert_close(s.x / s.z, 1.889, 0.001, "σ_u / σ_w");
}

#[test]
fn bad_air_keys_name_the_key_and_range() {
    let msg = |sets: &[&str]| {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        quadsim::Scenario::paper().with_overrides(&sets).expect_err("must be refused").to_string()
    };
    let m = msg(&["vehicle.drag.linear[1]=-0.2"]);
    assert!(m.contains("vehicle.drag.linear[1] = -0.2 N·s/m is out of range: allowed [0, 1000] N·s/m"), "{m}");
    let m = msg(&["wind.turbulence.intensity=[1, 1, 30]"]);
    assert!(m.contains("wind.turbulence.intensity[2] = 30 m/s is out of range: allowed [0, 20] m/s"), "{m}");
    let m = msg(&["wind.turbulence.model=dryden"]);
    assert!(m.contains("wind.turbulence.airspeed") && m.contains("needs an airspeed"), "{m}");
}

#[test]
fn the_ground_carries_the_vehicle_and_friction_stops_it() {
    // On its feet with no thrust: the contact spring settles at a sink of m g / k below touching.
    let (m, g, k) = (1.2, 9.81, 2e4);
    let on_ground = ["ground.enabled=true", "controller.open_loop_thrust=0", "vehicle.initial_position=[0, 0, 0.1]"];
    let records = open_loop(&on_ground, 3.0);
    let last = records.last().expect("records");
    assert_close(last.state.position.z, 0.1 - m * g / k, 1e-6, "resting height");
    assert!(last.state.velocity.length() < 1e-6, "at rest: {}", last.state.velocity);
    assert_close(last.contact_force.z, m * g, 1e-4, "the ground carries the weight");
    // Sliding at 1 m/s: Coulomb friction decelerates at μ g, stopping in v/(μ g) = 0.170 s after
    // v²/(2 μ g) = 0.0850 m (within the regularisation and the rocking on the feet: 5 %).
    let sliding = [&on_ground[..], &["vehicle.initial_velocity=[1, 0, 0]"]];
    let records = open_loop(&sliding.concat(), 1.0);
    let last = records.last().expect("records");
    assert_close(last.state.position.x, 1.0 / (2.0 * 0.6 * g), 0.05 * 0.085, "sliding distance");
    assert!(last.state.velocity.x.abs() < 1e-3, "stopped: {}", last.state.velocity.x);
}

#[test]
fn a_fall_onto_the_ground_is_a_crash_at_the_speed_of_free_fall() {
    // From z = 3 m with the feet 0.1 m below: t = √(2 · 2.9 / g) = 0.7689 s, v = g t = 7.543 m/s.
    let s = paper_with(&[
        "disturbance.force.amplitude=0",
        "disturbance.torque.amplitude=0",
        "controller.kind=none",
        "controller.open_loop_thrust=0",
        "ground.enabled=true",
        "vehicle.initial_position=[0, 0, 3]",
        "sim.duration=3",
    ]);
    let m = Simulation::new(&s).run(&mut ());
    let cause = m.divergence_cause.expect("a crash");
    assert!(cause.starts_with("hit the ground at t = 0.769 s, v = "), "{cause}");
    // The speed is the last one before the touch: at most one step (g h = 0.01 m/s) short of 7.543.
    let v: f64 = cause["hit the ground at t = 0.769 s, v = ".len()..].split(' ').next().unwrap().parse().unwrap();
    assert!((7.53..=7.55).contains(&v), "{cause}");
    assert_close(m.divergence_time_s.expect("its time"), 0.769, 1.5e-3, "crash time");
}

#[test]
fn a_gliding_touch_down_is_not_a_crash() {
    // Hover thrust, 3 m/s sideways and 0.5 m/s down, the feet 5 cm above the ground: the touch comes at
    // |v| = 3.04 m/s, above the 2 m/s crash speed, but descending at 0.5 m/s: a landing, not a crash.
    let records = open_loop(
        &[
            "ground.enabled=true",
            "vehicle.initial_position=[0, 0, 0.15]",
            "vehicle.initial_velocity=[3, 0, -0.5]",
            "controller.open_loop_thrust=1",
        ],
        1.0,
    );
    assert!(records.iter().any(|r| r.contact_force != DVec3::ZERO), "it touched the ground");
}

#[test]
fn a_takeoff_climbs_hovers_and_lands_back_on_the_pad() {
    let s = crate::common::root().join("scenarios/takeoff_landing.toml");
    let s = quadsim::Scenario::load(&s, &[]).expect("shipped scenario");
    let mut trace = Trace::new(10, s.sim.steps());
    let m = Simulation::new(&s).run(&mut trace);
    assert!(m.divergence_cause.is_none(), "{:?}", m.divergence_cause);
    let top = trace.records.iter().map(|r| r.state.position.z).fold(f64::NEG_INFINITY, f64::max);
    assert_close(top, s.trajectory.center.z, 0.05, "hover height");
    let first = &trace.records[100]; // t = 1 s, on the pad
    let last = trace.records.last().expect("records");
    assert!(first.contact_force.z > 0.0 && last.contact_force.z > 0.0, "starts and ends on the ground");
    assert!(trace.records.iter().any(|r| r.contact_force == DVec3::ZERO), "and flies in between");
    assert!((last.state.position - first.state.position).length() < 0.02, "back on the pad");
}

#[test]
fn bad_ground_keys_name_the_key_and_range() {
    let msg = |sets: &[&str]| {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        quadsim::Scenario::paper().with_overrides(&sets).expect_err("must be refused").to_string()
    };
    let m = msg(&["ground.enabled=true", "trajectory.kind=takeoff", "vehicle.initial_position=[0, 0, 0.05]"]);
    assert!(m.contains("vehicle.initial_position[2] = 0.05 m puts a foot or rotor 0.050 m below the ground"), "{m}");
    let m = msg(&["ground.enabled=true", "ground.stiffness=1e6", "vehicle.initial_position=[0, 0, 1]"]);
    assert!(m.contains("ground.stiffness = 1000000 N/m is too large for sim.dt = 0.001 s: its bounce"), "{m}");
    let m = msg(&["ground.enabled=true", "ground.damping=5000", "vehicle.initial_position=[0, 0, 1]"]);
    assert!(m.contains("ground.damping = 5000 N·s/m is too large for sim.dt = 0.001 s: its damping c/m"), "{m}");
    let m = msg(&["ground.friction=-1"]);
    assert!(m.contains("ground.friction = -1 is out of range: allowed [0, 5]"), "{m}");
}

#[test]
fn desaturation_with_a_known_weak_rotor_keeps_the_most_thrust_that_fits() {
    // Rotor 1 at η = 0.7 and known, rotors limited to 2500 rad/s, a command of 26 N with 0.4 N·m of pitch
    // (too much thrust for the weak rotor): the result must keep every rotor in range, keep the pitch
    // torque and yaw (zero), and give up thrust only until a rotor sits at its limit. By hand: pitch needs
    // T3 − T1 = 0.4/l = 1.6 N, yaw (equal drag-to-lift ratios) T1 + T3 = T2 + T4 and roll T2 = T4, so the
    // thrust is 2 (T1 + T3); rotor 1 tops out at η b ω_max² = 5.25 N, so T3 = 6.85 N (below 7.5 N) and the
    // most thrust that fits is 24.2 N.
    let p = VehicleParams::default();
    let weak = quadsim::model::frame::per_rotor(&[0.7, 1.0, 1.0, 1.0]);
    let mixer = Mixer::with_rotors(&p, weak, weak);
    let upper = 2500.0f64 * 2500.0;
    let s = mixer.desaturate([26.0, 0.0, 0.4, 0.0], 0.0, upper);
    assert!(s.iter().all(|x| (0.0..=upper).contains(x)), "{s:?}");
    let u = mixer.wrench(s);
    assert_close(u[2], 0.4, 1e-9, "pitch torque kept");
    assert!(u[1].abs() < 1e-9 && u[3].abs() < 1e-9, "roll and yaw kept at zero: {u:?}");
    assert_close(u[0], 24.2, 1e-9, "the most thrust that fits");
    assert!(s.iter().any(|x| (x - upper).abs() < 1e-6 * upper), "a rotor is at its limit: {s:?}");
}

#[test]
fn the_shaping_filters_step_noise_is_exact_even_for_slow_turbulence() {
    // Q = ∫₀ʰ e^{Aτ} B Bᵀ e^{Aᵀτ} dτ for A = [0 1; −a² −2a], B = (0, 1): for a h ≪ 1 its Taylor expansion is
    // Q₁₁ = h³/3 − a h⁴/2, Q₂₁ = h²/2 − a h³, Q₂₂ = h − 2 a h² (+ O(a² h^{n+2})), which the closed form
    // must meet to ~1e-9 relative at a h = 1e-6, where P − Φ P Φᵀ loses every digit of Q₁₁. At a h = 0.5
    // the subtraction is harmless and must agree.
    use quadsim::world::wind::shaping_noise_covariance;
    let (a, h) = (1e-3, 1e-3);
    let q = shaping_noise_covariance(a, h);
    assert_close(q.x_axis.x, h.powi(3) / 3.0 - a * h.powi(4) / 2.0, 1e-9 * h.powi(3), "Q11");
    assert_close(q.x_axis.y, h * h / 2.0 - a * h.powi(3), 1e-9 * h * h, "Q21");
    assert_close(q.y_axis.y, h - 2.0 * a * h * h, 1e-9 * h, "Q22");
    // At 2 a h = 0.2 (the series) and 1.0 and 6.0 (the direct form) the subtraction loses at most a few
    // digits, and the two must agree.
    for (a, h, tol) in [(10.0, 0.01, 1e-9), (50.0, 0.01, 1e-12), (300.0, 0.01, 1e-12)] {
        let x = a * h;
        let phi =
            glam::DMat2::from_cols(glam::DVec2::new(1.0 + x, -a * a * h), glam::DVec2::new(h, 1.0 - x)) * (-x).exp();
        let p = glam::DMat2::from_diagonal(glam::DVec2::new(1.0 / (4.0 * a * a * a), 1.0 / (4.0 * a)));
        let direct = p - phi * p * phi.transpose();
        let q = shaping_noise_covariance(a, h);
        for (got, want) in [(q.x_axis.x, direct.x_axis.x), (q.x_axis.y, direct.x_axis.y), (q.y_axis.y, direct.y_axis.y)]
        {
            assert_close(got, want, tol * want.abs(), &format!("closed form against P − Φ P Φᵀ at 2ah = {}", 2.0 * x));
        }
    }
}

#[test]
fn a_fault_between_control_steps_reaches_the_plant_at_once() {
    // The controller runs every 5 ms; rotor 1 fails to η = 0.5 at t = 1.002 s, between two control steps.
    // The thrust the plant produces must drop at 1.002 s by (1 − η) b ω1², not at the next control step.
    let s = paper_with(&[
        "sim.control_dt=0.005",
        "faults.rotors=[{ rotor = 1, start = 1.002, effectiveness = 0.5 }]",
        "vehicle.actuation=rotors",
    ]);
    let mut trace = Trace::new(1, 1100);
    let mut sim = Simulation::new(&s);
    sim.run_until(1.004, &mut trace);
    let (before, after) = (&trace.records[1001], &trace.records[1002]);
    assert_eq!(before.control.u, after.control.u, "the command is held");
    assert_eq!(before.rotor_speed, after.rotor_speed, "and with it the rotor speeds");
    let w = before.rotor_speed.expect("real rotors");
    let made: f64 = w.iter().map(|w| 1.2e-6 * w * w).sum();
    assert_close(before.applied[0], made, 1e-9, "healthy until the fault");
    let lost = 0.5 * 1.2e-6 * w[0] * w[0];
    assert_close(after.applied[0], before.applied[0] - lost, 1e-9, "thrust lost at the fault");
}

/// The ground effect (Cheeseman and Bennett 1955): thrust T / T_∞ = 1 / (1 − (R / 4z)²), with the height
/// held at R/2 at least (4/3 there); none without a ground. On a level vehicle hovering its weight at 0.2 m
/// with 0.127 m propellers the plant's vertical acceleration is g (k − 1), k = 1 / (1 − (0.127 / 0.8)²).
#[test]
fn the_ground_effect_is_cheeseman_and_bennett() {
    use quadsim::model::dynamics::Environment;
    use quadsim::model::{DragParams, Plant, PlantInput, RotorParams, State};
    let rotors = RotorParams { radius: 0.127, ..RotorParams::default() };
    let r = 0.127;
    assert_close(rotors.ground_effect(r), 16.0 / 15.0, 1e-12, "at z = R");
    assert_close(rotors.ground_effect(2.0 * r), 64.0 / 63.0, 1e-12, "at z = 2R");
    assert_close(rotors.ground_effect(0.1 * r), 4.0 / 3.0, 1e-12, "held at z = R/2");
    assert_close(rotors.ground_effect(100.0 * r), 1.0, 1e-5, "far above");
    assert_eq!(RotorParams::default().ground_effect(0.01), 1.0, "no radius, no effect");

    let s = paper_with(&["ground.enabled=true", "vehicle.rotors.radius=0.127", "vehicle.initial_position=[0, 0, 0.2]"]);
    let weight = s.vehicle.params.mass * s.vehicle.params.gravity;
    let x = State { position: glam::DVec3::new(0.0, 0.0, 0.2), ..State::default() };
    let input = PlantInput::Wrench([weight, 0.0, 0.0, 0.0]);
    let with = Plant::new(s.vehicle.params, s.vehicle.rotors).with_world(DragParams::default(), s.contact());
    let k = 1.0 / (1.0 - (0.127f64 / 0.8).powi(2));
    let a = with.derivative(&x, &input, &Environment::default()).velocity.z;
    assert_close(a, 9.81 * (k - 1.0), 1e-12, "vertical acceleration in ground effect");
    assert_close(with.wrench(&x, &input)[0], k * weight, 1e-12, "the thrust recorded is the one that acts");
    let without = Plant::new(s.vehicle.params, s.vehicle.rotors).with_world(DragParams::default(), None);
    assert_close(without.derivative(&x, &input, &Environment::default()).velocity.z, 0.0, 1e-12, "no ground");
    // A radius without a ground is a setting that cannot act.
    let idle = paper_with(&["vehicle.rotors.radius=0.127"]);
    assert!(idle.warnings().iter().any(|w| w.contains("vehicle.rotors.radius = 0.127 m cannot act")));
}

/// Rotor drag against RotorPy's equation (`Multirotor.compute_body_wrench`: H_i = −ωi K (v_air + ω × r_i)
/// at hub r_i), written out component by component for a level "x" vehicle: the plant's acceleration is
/// Σ H_i / m and its angular acceleration (Σ r_i × H_i − ω × I ω) / I.
#[test]
fn rotor_drag_is_rotorpys_h_force() {
    use quadsim::model::dynamics::Environment;
    use quadsim::model::{DragParams, Plant, PlantInput, RotorParams, State};
    let params = VehicleParams { frame: Frame::X, ..VehicleParams::default() };
    let (kd, kz) = (1e-4, 2e-5);
    let rotors = RotorParams { drag: DVec3::new(kd, kd, kz), ..RotorParams::default() };
    let plant = Plant::new(params, rotors).with_world(DragParams::default(), None);
    let speeds = [1000.0, 1100.0, 900.0, 1050.0];
    let (v, w) = (DVec3::new(2.0, -1.0, 0.5), DVec3::new(0.3, -0.2, 0.1));
    let x =
        State { velocity: v, body_rate: w, rotor_speed: quadsim::model::frame::per_rotor(&speeds), ..State::default() };
    let wind = DVec3::new(0.5, 0.0, 0.0);
    let env = Environment { wind, ..Environment::default() };
    let rate = plant.derivative(&x, &PlantInput::Wrench([0.0; 4]), &env);
    // The "x" frame's hubs: l (cos α, sin α, 0) at α = 45°, −45°, 225°, 135°.
    let a = 0.25 * std::f64::consts::FRAC_1_SQRT_2;
    let hubs = [(a, a), (a, -a), (-a, -a), (-a, a)];
    let air = v - wind;
    let (mut f, mut m) = ([0.0; 3], [0.0; 3]);
    for ((rx, ry), s) in hubs.into_iter().zip(speeds) {
        // ω × r with r = (rx, ry, 0): (−ω_z r_y, ω_z r_x, ω_x r_y − ω_y r_x).
        let local = [air.x - w.z * ry, air.y + w.z * rx, air.z + w.x * ry - w.y * rx];
        let h = [-s * kd * local[0], -s * kd * local[1], -s * kz * local[2]];
        // r × h with r_z = 0: (r_y h_z, −r_x h_z, r_x h_y − r_y h_x).
        let t = [ry * h[2], -rx * h[2], rx * h[1] - ry * h[0]];
        for i in 0..3 {
            f[i] += h[i];
            m[i] += t[i];
        }
    }
    let gravity = DVec3::new(0.0, 0.0, -9.81);
    let accel = DVec3::from_array(f) / 1.2 + gravity;
    assert_close((rate.velocity - accel).length(), 0.0, 1e-12, "acceleration");
    let inertia = params.inertia;
    let gyro = -w.cross(inertia * w);
    let spin = (DVec3::from_array(m) + gyro) / inertia;
    assert_close((rate.body_rate - spin).length(), 0.0, 1e-12, "angular acceleration");
    // It is there at all: 2 m/s through 4000 rad/s of rotors at 1e-4 is 0.8 N, 0.63 m/s² on x.
    assert!(f[0] < -0.5, "{f:?}");
    // Tilted, the air reaches the rotors in body axes, q⁻¹ (v − w), and their force acts in the world
    // turned back, q (Σ H_i); the torque stays in body axes.
    let q = glam::DQuat::from_euler(glam::EulerRot::ZYX, 0.5, -0.2, 0.3);
    let tilted = State { attitude: q, ..x };
    let rate = plant.derivative(&tilted, &PlantInput::Wrench([0.0; 4]), &env);
    let body_air = q.inverse() * (v - wind);
    let (mut fb, mut mb) = (DVec3::ZERO, DVec3::ZERO);
    for ((rx, ry), s) in hubs.into_iter().zip(speeds) {
        let hub = DVec3::new(rx, ry, 0.0);
        let h = -s * DVec3::new(kd, kd, kz) * (body_air + w.cross(hub));
        fb += h;
        mb += hub.cross(h);
    }
    assert_close((rate.velocity - (q * fb / 1.2 + gravity)).length(), 0.0, 1e-12, "tilted acceleration");
    assert_close((rate.body_rate - (mb + gyro) / inertia).length(), 0.0, 1e-12, "tilted angular acceleration");
}

/// Rotor inertia: rotors 1 and 3 turning clockwise seen from above (about −z) at 1200 rad/s, 2 and 4
/// counter-clockwise at 1000 rad/s, carry h = −J_r (2 · 1200 − 2 · 1000) = −400 J_r along body z. Rolling at
/// p = 2 rad/s the body feels −ω × h e3 = (0, p h, 0): a pitch torque of −800 J_r, by hand; and motors
/// spinning rotors 1 and 3 up at 1000 rad/s² each make −ḣ e3 = (0, 0, 2000 J_r) of yaw reaction.
#[test]
fn spinning_rotors_are_a_gyroscope_and_react_on_the_body() {
    use quadsim::model::dynamics::Environment;
    use quadsim::model::{Plant, PlantInput, RotorParams, State};
    let j = 3e-5;
    let params = VehicleParams::default();
    let rotors = RotorParams { inertia: j, time_constant: 0.05, ..RotorParams::default() };
    let plant = Plant::new(params, rotors);
    let speeds = quadsim::model::frame::per_rotor(&[1200.0, 1000.0, 1200.0, 1000.0]);
    let x = State { body_rate: DVec3::new(2.0, 0.0, 0.0), rotor_speed: speeds, ..State::default() };
    // The motors held at their speeds: no change of momentum, only the gyroscope.
    let held = plant.derivative(&x, &PlantInput::RotorCommand(speeds), &Environment::default());
    let made = Mixer::new(&params).wrench(speeds.map(|w| w * w));
    let rigid = -x.body_rate.cross(params.inertia * x.body_rate);
    let expected = (DVec3::new(made[1], made[2], made[3]) + rigid + DVec3::new(0.0, -800.0 * j, 0.0)) / params.inertia;
    assert_close((held.body_rate - expected).length(), 0.0, 1e-12, "the rotors' gyroscopic torque");
    // Rotors 1 and 3 commanded 50 rad/s faster with τ = 0.05 s: ω̇ = 1000 rad/s² each.
    let command = quadsim::model::frame::per_rotor(&[1250.0, 1000.0, 1250.0, 1000.0]);
    let spun = plant.derivative(&x, &PlantInput::RotorCommand(command), &Environment::default());
    assert_close(spun.rotor_speed[0], 1000.0, 1e-9, "the motor's rate");
    let reaction = (spun.body_rate - held.body_rate) * params.inertia;
    assert_close((reaction - DVec3::new(0.0, 0.0, 2000.0 * j)).length(), 0.0, 1e-12, "the motors' reaction");
}

/// A quadrotor that loses a rotor does not hover, and its run says why: rotor 1 stopped at 2 s, no
/// controller holds the hover, and a run that diverges names the stopped rotor in its cause; one only
/// weakened (η = 0.7) flies on.
#[test]
fn a_quadrotor_that_loses_a_rotor_says_so_when_it_falls() {
    for kind in quadsim::ControllerKind::ALL.into_iter().filter(|k| k.is_feedback()) {
        let s = crate::common::paper_with(&[
            "vehicle.actuation=rotors",
            "trajectory.kind=hover",
            "vehicle.initial_position=[0, 0, 1]",
            "faults.rotors=[{ rotor = 1, start = 2.0, effectiveness = 0.0 }]",
            "sim.duration=30",
        ]);
        let m = Simulation::with_controller(&s, kind).run(&mut ());
        // It diverges, the cause naming the stopped rotor, or it falls (SMC falls 73 m in 30 s).
        let cause = m.divergence_cause.clone().unwrap_or_default();
        let said = m.diverged && cause.contains("rotor 1 has stopped");
        assert!(said || m.position_max_error_m[2] > 10.0, "{kind}: {}", m.status_line());
    }
    let weak = crate::common::paper_with(&["faults.rotors=[{ rotor = 1, start = 2.0, effectiveness = 0.7 }]"]);
    let m = Simulation::new(&weak.with_overrides(&["sim.duration=10".into()]).unwrap()).run(&mut ());
    assert!(!m.diverged, "{}", m.status_line());
}
