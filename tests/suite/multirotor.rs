//! Any multirotor: n rotors from a frame name or a custom layout, allocated by the effectiveness matrix's
//! pseudo-inverse and desaturated with the thrust and roll/pitch ahead of yaw. Checked against the
//! pseudo-inverse's defining properties (B B⁺ = I, least norm), against hand computations of a hover, and
//! by flying: a hexacopter that loses a rotor it knows of keeps hovering; a quadrotor does not, and says why.

use glam::DVec3;
use quadsim::Scenario;
use quadsim::model::figures::Figures;
use quadsim::model::frame::{Frame, MAX_ROTORS, per_rotor};
use quadsim::model::{Mixer, VehicleParams};
use quadsim::sim::Simulation;

use crate::common::{assert_close, paper_with, quiet_hover};

/// B s for the first `n` entries of `s`, computed from the matrix's rows.
fn apply(rows: &[Vec<f64>; 4], s: &[f64]) -> [f64; 4] {
    std::array::from_fn(|k| rows[k].iter().zip(s).map(|(b, s)| b * s).sum())
}

/// B⁺ is a right inverse (B B⁺ u = u) and gives the least-norm speeds: adding any null-space direction of B
/// (speeds that make no thrust and no torque) only lengthens them. With the n rotors alike a pure thrust
/// is shared equally, m g / (n b) each.
#[test]
fn the_pseudo_inverse_allocates_every_frame_with_the_least_speeds() {
    for frame in [Frame::HexaPlus, Frame::HexaX, Frame::OctoPlus, Frame::OctoX, Frame::Plus, Frame::X] {
        let p = VehicleParams { frame, ..VehicleParams::default() };
        let mixer = Mixer::new(&p);
        let n = mixer.count();
        let rows = mixer.matrix();
        let u = [11.0, 0.05, -0.03, 0.004];
        let s = mixer.speed_squared(u);
        let back = apply(&rows, &s[..n]);
        for k in 0..4 {
            assert_close(back[k], u[k], 1e-12 * u[k].abs().max(1.0), &format!("{frame}: B B⁺ u = u"));
        }
        assert!(s[n..].iter().all(|&x| x == 0.0), "{frame}: nothing for rotors it does not have");
        // Null-space directions: e_k − B⁺ B e_k (B of it is zero); each one lengthens s (s ⊥ null(B)).
        let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>();
        for k in 0..n {
            let column: [f64; 4] = std::array::from_fn(|r| rows[r][k]);
            let projected = mixer.speed_squared(column);
            let z: Vec<f64> = (0..n).map(|i| f64::from(u8::from(i == k)) - projected[i]).collect();
            let scale = 1e5 / z.iter().map(|x| x.abs()).fold(1e-300, f64::max);
            let bz = apply(&rows, &z);
            assert!(bz.iter().all(|x| x.abs() < 1e-9), "{frame}: e_k − B⁺B e_k is in the null space: {bz:?}");
            if n > 4 {
                // Least norm: s is orthogonal to every null direction (so any step along one lengthens it).
                let along: f64 = (0..n).map(|i| s[i] * z[i]).sum();
                assert!(along.abs() < 1e-9 * norm(&s[..n]).sqrt(), "{frame}: B⁺ u ⟂ null(B): {along:e}");
                let moved: Vec<f64> = (0..n).map(|i| s[i] + scale * z[i]).collect();
                assert!(norm(&moved) > norm(&s[..n]), "{frame}: B⁺ u has the least norm");
            }
        }
        let hover = mixer.speed_squared([p.mass * p.gravity, 0.0, 0.0, 0.0]);
        for &h in &hover[..n] {
            assert_close(h, p.mass * p.gravity / (n as f64 * p.lift_coefficient), 1e-6, &format!("{frame} hover"));
        }
        assert_close(p.hover_speed_squared(), p.mass * p.gravity / (n as f64 * p.lift_coefficient), 1e-9, "hover");
    }
}

/// A command a rotor cannot make is desaturated in priority: the yaw torque is given up before the
/// thrust, roll and pitch; what is left fits every rotor.
#[test]
fn desaturation_gives_up_yaw_first_on_any_frame() {
    let p = VehicleParams { frame: Frame::HexaX, ..VehicleParams::default() };
    let mixer = Mixer::new(&p);
    let rows = mixer.matrix();
    let upper = 2500.0f64.powi(2);
    // Hover thrust and a small pitch, with far more yaw torque than six rotors of d = 2.3e-8 can give.
    let u = [11.772, 0.0, 0.2, 0.5];
    let s = mixer.desaturate(u, 0.0, upper);
    assert!(s[..6].iter().all(|x| (0.0..=upper).contains(x)), "{s:?}");
    let made = apply(&rows, &s[..6]);
    assert_close(made[0], u[0], 1e-9, "thrust kept");
    assert_close(made[1], 0.0, 1e-9, "roll kept");
    assert_close(made[2], u[2], 1e-9, "pitch kept");
    assert!(made[3] > 0.0 && made[3] < u[3], "yaw given up, in its direction: {made:?}");
    // As much yaw as fits: some rotor is at a limit.
    assert!(s[..6].iter().any(|&x| x < 1e-6 * upper || x > (1.0 - 1e-9) * upper), "{s:?}");
}

/// The vehicle's figures for six rotors, by hand: the AscTec Firefly (1.5 kg, b = 8.54858e-6, ω_max = 838)
/// hovers at √(m g / (6 b)) = 535.6 rad/s with T/W = 6 b ω_max² / (m g) = 2.448.
#[test]
fn the_firefly_preset_is_a_hexacopter_with_its_figures() {
    let s = Scenario::from_toml_str("[vehicle]\npreset = \"firefly\"\n", "t.toml", &[]).unwrap();
    let p = &s.vehicle.params;
    assert_eq!(p.frame, Frame::Custom);
    assert_eq!(p.rotor_count(), 6);
    let layout = p.layout();
    for i in 0..6 {
        let (x, y) = layout.hubs[i];
        assert_close(x.hypot(y), 0.215, 1e-5, "arm length");
        // RotorS's order: anticlockwise from 30°, spins alternating from anticlockwise.
        assert_close(y.atan2(x).to_degrees(), [30.0, 90.0, 150.0, -150.0, -90.0, -30.0][i], 1e-3, "arm angle");
        assert_eq!(layout.spins[i], if i % 2 == 0 { -1.0 } else { 1.0 });
    }
    let f = Figures::of(p, &s.vehicle.rotors);
    let weight: f64 = 1.5 * 9.81;
    assert_close(f.hover_speed, (weight / (6.0 * 8.54858e-6)).sqrt(), 1e-9, "hover speed");
    assert_close(f.thrust_to_weight, 6.0 * 8.54858e-6 * 838.0 * 838.0 / weight, 1e-12, "T/W");
    assert_close(f.hover_speed, 535.6, 0.1, "by hand");
}

/// Rotor 1 stops at 5 s and the controller's allocation knows (`scenarios/hexa_rotor_loss.toml`, the paper's
/// disturbances). Spun PPNNPN, the five left keep authority on every axis and the hexacopter holds its hover;
/// spun alternately (PNPNPN, `hexa_x`) they hold the hover only with the opposite rotor at zero, lack torque of
/// one sign, and the run falls saying so; the paper's quadrotor cannot be allocated at all.
#[test]
fn a_hexacopter_that_loses_a_rotor_keeps_hovering_and_a_quadrotor_does_not() {
    let file = crate::common::root().join("scenarios/hexa_rotor_loss.toml");
    let scenario = |sets: &[&str]| {
        let sets: Vec<_> = sets.iter().map(|s| s.parse().unwrap()).collect();
        Scenario::load(&file, &sets).unwrap()
    };
    for kind in [quadsim::ControllerKind::Pid, quadsim::ControllerKind::SmcIeso] {
        let mut trace = quadsim::sim::Trace::new(10, 2001);
        let m = Simulation::with_controller(&scenario(&[]), kind).run(&mut trace);
        assert!(!m.diverged, "{kind}: {}", m.status_line());
        let last = trace.records.last().unwrap();
        assert_eq!(last.rotor_effectiveness[0], 0.0);
        assert_eq!(last.rotor_speed.unwrap()[0], 0.0, "{kind}: the allocation gives the stopped rotor nothing");
        let late = trace.records.iter().filter(|r| r.t > 6.0);
        let worst = late.map(|r| (r.state.position - DVec3::new(0.0, 0.0, 1.0)).length()).fold(0.0, f64::max);
        assert!(worst < 0.1, "{kind}: the hexacopter holds its hover within 0.1 m, off by {worst:.3} m");

        let m = Simulation::with_controller(&scenario(&["vehicle.frame=hexa_x"]), kind).run(&mut ());
        let cause = m.divergence_cause.clone().unwrap_or_default();
        assert!(m.diverged && cause.contains("cannot make") && cause.contains("yaw"), "{kind}: {}", m.status_line());
    }
    let quad = scenario(&["vehicle.frame=plus", "faults.rotors[0].known=false"]);
    let m = Simulation::with_controller(&quad, quadsim::ControllerKind::Pid).run(&mut ());
    assert!(m.diverged, "{}", m.status_line());
    let cause = m.divergence_cause.unwrap_or_default();
    assert!(cause.contains("rotor 1 has stopped: the 3 left cannot make the thrust"), "{cause}");
}

/// A custom layout flies like the named frame it equals: six rotors placed by hand where `hexa_x` puts them
/// give the same run, to the last bit.
#[test]
fn a_custom_layout_is_the_frame_it_describes() {
    let named = VehicleParams { frame: Frame::HexaX, ..VehicleParams::default() }.layout();
    let places: Vec<String> = (0..6)
        .map(|i| {
            let (x, y) = named.hubs[i];
            let spin = if named.spins[i] > 0.0 { "cw" } else { "ccw" };
            format!("{{ position = [{x:?}, {y:?}], spin = \"{spin}\" }}")
        })
        .collect();
    let layout = format!("vehicle.rotor_layout=[{}]", places.join(", "));
    let custom = quiet_hover(&["vehicle.frame=custom", &layout, "sim.duration=3"]);
    let hexa = quiet_hover(&["vehicle.frame=hexa_x", "sim.duration=3"]);
    let (mut a, mut b) = (quadsim::sim::Trace::new(1, 3001), quadsim::sim::Trace::new(1, 3001));
    Simulation::new(&custom).run(&mut a);
    Simulation::new(&hexa).run(&mut b);
    assert_eq!(a.records.len(), b.records.len());
    for (x, y) in a.records.iter().zip(&b.records) {
        assert_eq!(x.state, y.state, "t = {}", x.t);
    }
}

/// Bad layouts and per-rotor keys are refused before the run, each naming the key and why.
#[test]
fn bad_multirotor_input_is_refused_with_its_reason() {
    let msg = |sets: &[&str]| {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        Scenario::paper().with_overrides(&sets).unwrap_err().to_string()
    };
    let four = "{ position = [0.2, 0], spin = \"cw\" }, { position = [0, 0.2], spin = \"ccw\" }, \
                { position = [-0.2, 0], spin = \"cw\" }";
    let m = msg(&[
        "vehicle.frame=custom",
        &format!("vehicle.rotor_layout=[{four}, {{ position = [0.2, 0], spin = \"ccw\" }}]"),
    ]);
    assert!(
        m.contains("vehicle.rotor_layout[3].position") && m.contains("coincides with vehicle.rotor_layout[0]"),
        "{m}"
    );
    let m = msg(&["vehicle.frame=custom", &format!("vehicle.rotor_layout=[{four}]")]);
    assert!(m.contains("needs vehicle.rotor_layout with 4 to 8 rotors") && m.contains("it has 3"), "{m}");
    let same_spin = "[{ position = [0.2, 0], spin = \"cw\" }, { position = [0, 0.2], spin = \"cw\" }, \
                     { position = [-0.2, 0], spin = \"cw\" }, { position = [0, -0.2], spin = \"cw\" }]";
    let m = msg(&["vehicle.frame=custom", &format!("vehicle.rotor_layout={same_spin}")]);
    assert!(m.contains("cannot make the thrust and all three torques independently"), "{m}");
    let layout = format!("vehicle.rotor_layout=[{four}, {{ position = [0, -0.2], spin = \"ccw\" }}]");
    let ignored = paper_with(&[&layout]).warnings();
    assert!(ignored.iter().any(|w| w.contains("vehicle.rotor_layout cannot act")), "{ignored:?}");
    let m = msg(&["vehicle.frame=hexa_x", "vehicle.rotors.lift_error=[0.1, 0, 0, 0]"]);
    assert!(m.contains("vehicle.rotors.lift_error has 4 entries but the vehicle has 6 rotors"), "{m}");
    let m = msg(&["faults.rotors=[{ rotor = 5, start = 1.0, effectiveness = 0.5 }]"]);
    assert!(m.contains("faults.rotors[0].rotor = 5 is out of range: allowed [1, 4]"), "{m}");
    let hexa =
        ["vehicle.frame=hexa_x", "faults.rotors=[{ rotor = 6, start = 1.0, effectiveness = 0.0, known = true }]"];
    let sets: Vec<String> = hexa.iter().map(|s| s.to_string()).collect();
    assert!(Scenario::paper().with_overrides(&sets).is_ok(), "a hexacopter allocates without a rotor");
    let m = msg(&["faults.rotors=[{ rotor = 2, start = 1.0, effectiveness = 0.0, known = true }]"]);
    assert!(m.contains("faults.rotors[0].known") && m.contains("cannot make the"), "{m}");
    let m = msg(&["vehicle.frame=hexa_x", "model.frame=x"]);
    assert!(m.contains("model.frame = \"x\" has 4 rotors but the vehicle"), "{m}");
    let nine: Vec<String> =
        (0..9).map(|i| format!("{{ position = [{}, 0.1], spin = \"cw\" }}", i as f64 * 0.1)).collect();
    let m = msg(&["vehicle.frame=custom", &format!("vehicle.rotor_layout=[{}]", nine.join(", "))]);
    assert!(m.contains("a vehicle has at most 8 rotors"), "{m}");
    assert_eq!(MAX_ROTORS, 8);
    assert_eq!(per_rotor(&[1.0, 2.0])[..3], [1.0, 2.0, 0.0]);
}

/// A hexacopter's run writes one speed column per rotor and the recording draws six rotors; a quadrotor's
/// stays as it was, four.
#[test]
fn a_hexacopters_outputs_have_six_rotors() {
    let s = paper_with(&["vehicle.actuation=rotors", "vehicle.frame=hexa_plus"]);
    let header = quadsim::sim::signals::csv_header(s.vehicle.params.rotor_count());
    for w in ["w1_rad_s", "w6_rad_s", "w6_sq_rad2_s2", "eta6"] {
        assert!(header.iter().any(|h| h == w), "{w}: {header:?}");
    }
    assert!(!header.iter().any(|h| h == "w7_rad_s"));
    let mesh = quadsim::support::mesh::quadrotor().for_layout(&s.vehicle.params.layout());
    let rotors: Vec<&str> = mesh.parts.iter().map(|p| p.name.as_str()).filter(|n| n.starts_with("rotor")).collect();
    assert_eq!(rotors, ["rotor1", "rotor2", "rotor3", "rotor4", "rotor5", "rotor6"]);
    // Rotor 4 of hexa_plus is on −x (α = −180°): its mesh sits behind the body.
    let rotor4 = mesh.part("rotor4").unwrap().centroid();
    assert!(rotor4[0] < -0.2 && rotor4[1].abs() < 1e-3, "{rotor4:?}");
    let quad = quadsim::support::mesh::quadrotor();
    assert_eq!(quad.clone().for_layout(&VehicleParams::default().layout()), quad, "the plus frame's mesh is the file");
}
