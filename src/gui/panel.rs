//! The side panel: every parameter of the scenario the user may tune, grouped as a control engineer
//! looks for them. It edits a copy of the scenario; the app notices the change and re-simulates.

use super::widgets::{choice, slider, vec3};
use crate::control::command_filter::CommandFilterParams;
use crate::control::observer::Discretization;
use crate::control::{
    CommandDerivatives, ControllerKind, ControllerParams, Law, LoopGains, ObserverFeed, PidLoopGains, Se3Gains,
    Switching, XyObserverInput,
};
use crate::model::battery::BatteryParams;
use crate::model::ground::GroundParams;
use crate::model::{Actuation, DragParams, Frame, RotorParams};
use crate::scenario::preset::Preset;
use crate::scenario::{MetricsParams, ModelSection, Scenario, SimParams, VehicleSection};
use crate::world::disturbance::DisturbanceParams;
use crate::world::fault::{FaultsSection, RotorFault};
use crate::world::signal::{SignalAxis, SignalKind, TestSignal};
use crate::world::trajectory::{TrajectoryKind, TrajectoryParams};
use crate::world::wind::{TurbulenceModel, WindParams};
use eframe::egui;

const XYZ: [&str; 3] = ["x", "y", "z"];
const EULER: [&str; 3] = ["φ", "θ", "ψ"];

/// Draws the parameter sections; returns true when any value changed.
pub fn parameters(ui: &mut egui::Ui, s: &mut Scenario) -> bool {
    let mut changed = false;
    let nyquist = 0.5 / s.sim.dt;
    let c = &mut s.controller;
    let design_id = egui::Id::unique("quadsim-design-for-this-vehicle");
    let mut design_asked = false;
    egui::CollapsingHeader::new("Controller").default_open(true).show(ui, |ui| {
        changed |= choice(ui, "Controller", &mut c.kind, &ControllerKind::ALL, ControllerKind::name);
        // The plug-ins this program registered (quadsim::control::plugins::register), flown instead.
        if crate::control::plugins::any() || c.plugin.is_some() {
            use crate::control::plugins::{PluginName, registered};
            let options: Vec<Option<PluginName>> =
                std::iter::once(None).chain(registered().into_iter().map(Some)).collect();
            changed |= choice(ui, "Plug-in", &mut c.plugin, &options, |p| p.map_or("none", PluginName::name));
            if let Some(p) = c.plugin {
                let note = format!("{} flies; the gains below are {}'s, which it does not read", p.name(), c.kind);
                ui.label(egui::RichText::new(note).small());
            }
        }
        if c.kind.is_feedback() {
            let hint = "Derive this controller's gains from the vehicle, its rotors and motors, the control rate and \
                        latency (quadsim design), checked on the loop model for 30° of phase and two control periods \
                        of delay margin";
            design_asked = ui.button("Design for this vehicle").on_hover_text(hint).clicked();
            if let Some(said) = ui.ctx().data(|d| d.get_temp::<String>(design_id)) {
                ui.label(egui::RichText::new(said).small());
            }
        }
        if c.kind.is_sliding_mode() {
            changed |= choice(ui, "Switching function", &mut c.switching, &Switching::ALL, Switching::name);
            if c.switching != Switching::Sign {
                changed |= slider(
                    ui,
                    "Boundary layer Φ",
                    &mut c.boundary_layer,
                    1e-3..=10.0,
                    ControllerParams::BOUNDARY_LAYER,
                    true,
                );
            }
            // Each loop may have its own; unticked, both follow the shorthand above.
            let loops = [&c.position, &c.attitude];
            let mut per_loop = loops.iter().any(|g| g.switching.is_some() || g.boundary_layer.is_some());
            if ui.checkbox(&mut per_loop, "Switching per loop").changed() {
                let (sw, phi) = (c.switching, c.boundary_layer);
                for g in [&mut c.position, &mut c.attitude] {
                    g.switching = per_loop.then_some(sw);
                    g.boundary_layer = per_loop.then_some(phi);
                }
                changed = true;
            }
            if per_loop {
                let (sw, phi) = (c.switching, c.boundary_layer);
                for (name, g, unit) in [("Position", &mut c.position, "m/s"), ("Attitude", &mut c.attitude, "rad/s")] {
                    let mut own = g.switching.unwrap_or(sw);
                    if choice(ui, &format!("{name} switching"), &mut own, &Switching::ALL, Switching::name) {
                        g.switching = Some(own);
                        changed = true;
                    }
                    if own != Switching::Sign {
                        let mut layer = g.boundary_layer.unwrap_or(phi);
                        if slider(
                            ui,
                            &format!("{name} Φ"),
                            &mut layer,
                            1e-3..=10.0,
                            LoopGains::BOUNDARY_LAYER.in_unit(unit),
                            true,
                        ) {
                            g.boundary_layer = Some(layer);
                            changed = true;
                        }
                    }
                }
            }
        }
        // Shown where the controller reads it: `ignores` is the one rule (px4 has MPC_TILTMAX_AIR).
        if c.kind.ignores("controller.max_tilt_deg").is_none() {
            changed |= slider(ui, "Tilt limit", &mut c.max_tilt_deg, 5.0..=89.0, ControllerParams::MAX_TILT_DEG, false);
        } else if !c.kind.is_feedback() {
            changed |= slider(
                ui,
                "Open-loop thrust",
                &mut c.open_loop_thrust,
                0.0..=4.0,
                ControllerParams::OPEN_LOOP_THRUST,
                false,
            );
        }
    });
    if !c.kind.is_feedback() {
        // The open loop has no gains.
    } else if c.kind.is_sliding_mode() {
        egui::CollapsingHeader::new("Sliding-mode gains").default_open(true).show(ui, |ui| {
            changed |= vec3(ui, "Position c", &mut c.position.c, 0.0..=20.0, LoopGains::C, false, XYZ);
            changed |= vec3(ui, "Position k_s", &mut c.position.k_s, 0.0..=20.0, LoopGains::POSITION_K_S, false, XYZ);
            changed |= vec3(ui, "Attitude c", &mut c.attitude.c, 0.0..=100.0, LoopGains::C, false, EULER);
            changed |=
                vec3(ui, "Attitude k_s", &mut c.attitude.k_s, 0.0..=100.0, LoopGains::ATTITUDE_K_S, false, EULER);
        });
    } else if c.kind.design().0 == Law::Px4 {
        egui::CollapsingHeader::new("PX4 parameters").default_open(true).show(ui, |ui| {
            // PX4's own names and ranges, straight from the parameter table.
            for &(name, default, range, unit) in crate::control::px4::Px4Params::TABLE {
                let Some(mut value) = c.px4.get(name) else { continue };
                if crate::control::px4::params::INTEGERS.contains(&name) {
                    // PX4's booleans: a tick box, not a slider between 0 and 1.
                    let mut on = value >= 0.5;
                    if ui.checkbox(&mut on, name).changed() {
                        c.px4.set(name, if on { 1.0 } else { 0.0 });
                        changed = true;
                    }
                    continue;
                }
                let limit = crate::support::check::Limit::new(range, unit);
                // A parameter without PX4 maximum gets a slider to ten times its default.
                let top = if range.hi.is_finite() { range.hi } else { (10.0 * default).max(1.0) };
                if slider(ui, name, &mut value, range.lo..=top, limit, false) {
                    c.px4.set(name, value);
                    changed = true;
                }
            }
        });
    } else if c.kind.design().0 == Law::Geometric {
        egui::CollapsingHeader::new("Geometric (SE(3)) gains").default_open(true).show(ui, |ui| {
            let g = &mut c.se3;
            changed |= vec3(ui, "Position k_x", &mut g.k_x, 0.0..=200.0, Se3Gains::K_X, false, XYZ);
            changed |= vec3(ui, "Velocity k_v", &mut g.k_v, 0.0..=50.0, Se3Gains::K_V, false, XYZ);
            changed |= vec3(ui, "Attitude k_R", &mut g.k_r, 0.0..=5000.0, Se3Gains::K_R, false, XYZ);
            changed |= vec3(ui, "Rate k_Ω", &mut g.k_omega, 0.0..=500.0, Se3Gains::K_OMEGA, false, XYZ);
        });
    } else {
        egui::CollapsingHeader::new("PID gains").default_open(true).show(ui, |ui| {
            for (name, g, axes) in [("Position", &mut c.pid.position, XYZ), ("Attitude", &mut c.pid.attitude, EULER)] {
                changed |= vec3(ui, &format!("{name} kp"), &mut g.kp, 0.0..=5000.0, PidLoopGains::KP, false, axes);
                changed |= vec3(ui, &format!("{name} ki"), &mut g.ki, 0.0..=20000.0, PidLoopGains::KI, false, axes);
                changed |= vec3(ui, &format!("{name} kd"), &mut g.kd, 0.0..=500.0, PidLoopGains::KD, false, axes);
            }
        });
    }
    if c.kind.has_observer() {
        egui::CollapsingHeader::new("Observers (ESO)").default_open(true).show(ui, |ui| {
            let geometric = c.kind.design().0 == Law::Geometric;
            for (name, gains, axes) in [("Position", &mut c.position, XYZ), ("Attitude", &mut c.attitude, EULER)] {
                ui.label(egui::RichText::new(format!("{name} loop")).strong());
                if geometric && name == "Attitude" {
                    // se3-eso's body-rate observer has one bandwidth (both poles at −ω0); β1 = 3 ω0 stands in.
                    let mut w = gains.omega0.unwrap_or(gains.beta[0] / 3.0);
                    if slider(ui, "Body-rate observer ω0", &mut w, 1.0..=2000.0, LoopGains::OMEGA0, true) {
                        gains.omega0 = Some(w);
                        changed = true;
                    }
                    continue;
                }
                let mut bandwidth = gains.omega0.is_some();
                if ui.checkbox(&mut bandwidth, format!("{name}: bandwidth ω0 (triple pole)")).changed() {
                    gains.omega0 = bandwidth.then_some(100.0);
                    changed = true;
                }
                if let Some(w) = &mut gains.omega0 {
                    changed |= slider(ui, &format!("{name} ω0"), w, 1.0..=2000.0, LoopGains::OMEGA0, true);
                } else {
                    changed |= slider(ui, &format!("{name} β1"), &mut gains.beta[0], 1.0..=1e4, LoopGains::BETA, true);
                    changed |= slider(ui, &format!("{name} β2"), &mut gains.beta[1], 1.0..=1e7, LoopGains::BETA, true);
                    changed |= slider(ui, &format!("{name} β3"), &mut gains.beta[2], 1.0..=1e10, LoopGains::BETA, true);
                }
                if c.kind == ControllerKind::SmcIeso {
                    changed |= vec3(ui, &format!("{name} k"), &mut gains.k, 0.0..=1e6, LoopGains::K, false, axes);
                }
            }
            if !geometric {
                changed |= choice(ui, "Observer feed", &mut c.observer_feed, &ObserverFeed::ALL, ObserverFeed::name);
                let inputs = &XyObserverInput::ALL;
                changed |= choice(ui, "x/y observer input", &mut c.xy_observer_input, inputs, XyObserverInput::name);
            }
            let methods = &Discretization::ALL;
            changed |= choice(ui, "Discretisation", &mut c.observer_discretization, methods, Discretization::name);
        });
    }
    // Shown where the controller reads it, by the rule that warns of a key that cannot act.
    let filtered = c.kind.ignores("controller.command_derivatives").is_none();
    if filtered {
        egui::CollapsingHeader::new("Command filter").show(ui, |ui| {
            changed |= choice(
                ui,
                "Command derivatives",
                &mut c.command_derivatives,
                &CommandDerivatives::ALL,
                CommandDerivatives::name,
            );
            match c.command_derivatives {
                CommandDerivatives::Filter => {
                    changed |= slider(
                        ui,
                        "Filter ωn",
                        &mut c.command_filter.natural_frequency,
                        1.0..=500.0,
                        CommandFilterParams::NATURAL_FREQUENCY,
                        true,
                    );
                    changed |= slider(
                        ui,
                        "Filter ζ",
                        &mut c.command_filter.damping,
                        0.1..=3.0,
                        CommandFilterParams::DAMPING,
                        false,
                    );
                }
                CommandDerivatives::Difference => {
                    let tau = &mut c.command_filter.difference_time_constant;
                    changed |= slider(
                        ui,
                        "Difference low-pass τ",
                        tau,
                        0.0..=0.5,
                        CommandFilterParams::DIFFERENCE_TIME_CONSTANT,
                        false,
                    );
                }
                CommandDerivatives::None => {}
            }
        });
    }
    if design_asked {
        // The designed gains replace the controller's (its kind and options stay); what binds is said.
        let said = match crate::analysis::design::design(s, s.controller.kind) {
            Ok(d) => {
                s.controller = d.scenario.controller;
                changed = true;
                let (a, p) = (d.attitude_bandwidth, d.position_bandwidth);
                format!(
                    "designed: attitude {:.1} rad/s (yaw {:.1}), position {:.1} rad/s (z {:.1}){}",
                    a.0,
                    a.1,
                    p.0,
                    p.1,
                    if d.backoff < 1.0 {
                        format!(", backed off to {:.0} % for the margins", 100.0 * d.backoff)
                    } else {
                        String::new()
                    }
                )
            }
            Err(e) => format!("no design: {e}"),
        };
        ui.ctx().data_mut(|d| d.insert_temp(design_id, said));
    }
    egui::CollapsingHeader::new("Disturbances").show(ui, |ui| {
        for (name, d, unit, axes) in
            [("Force", &mut s.disturbance.force, "N", XYZ), ("Torque", &mut s.disturbance.torque, "N·m", EULER)]
        {
            let big = if unit == "N" { 5.0 } else { 0.5 };
            changed |= vec3(
                ui,
                &format!("{name} amplitude"),
                &mut d.amplitude,
                -big..=big,
                DisturbanceParams::AMPLITUDE.in_unit(unit),
                false,
                axes,
            );
            changed |= vec3(
                ui,
                &format!("{name} frequency"),
                &mut d.frequency,
                0.0..=20.0,
                DisturbanceParams::frequency(nyquist),
                false,
                axes,
            );
            changed |=
                vec3(ui, &format!("{name} phase"), &mut d.phase, -7.0..=7.0, DisturbanceParams::PHASE, false, axes);
            changed |= vec3(
                ui,
                &format!("{name} constant"),
                &mut d.constant,
                -big..=big,
                DisturbanceParams::CONSTANT.in_unit(unit),
                false,
                axes,
            );
        }
    });
    changed |= world(ui, s);
    changed |= super::sensing::section(ui, s);
    egui::CollapsingHeader::new("Vehicle and model").show(ui, |ui| {
        changed |= vehicle_picker(ui, s);
        let v = &mut s.vehicle;
        changed |= slider(ui, "Mass", &mut v.params.mass, 0.2..=10.0, ModelSection::MASS, false);
        changed |= vec3(ui, "Inertia", &mut v.params.inertia, 0.005..=0.5, ModelSection::INERTIA, true, XYZ);
        let mut same = s.model.mass.is_none() && s.model.inertia.is_none();
        if ui.checkbox(&mut same, "Controller's model = vehicle").changed() {
            s.model.mass = (!same).then_some(v.params.mass);
            s.model.inertia = (!same).then_some(v.params.inertia);
            changed = true;
        }
        if let Some(m) = &mut s.model.mass {
            changed |= slider(ui, "Model mass", m, 0.2..=10.0, ModelSection::MASS, false);
        }
        if let Some(i) = &mut s.model.inertia {
            changed |= vec3(ui, "Model inertia", i, 0.005..=0.5, ModelSection::INERTIA, true, XYZ);
        }
        changed |= choice(ui, "Actuation", &mut v.actuation, &Actuation::ALL, Actuation::name);
        if v.actuation == Actuation::Wrench {
            ui.label("the paper's idealisation: the thrust and torques act as commanded, with no rotors");
        }
        changed |= slider(ui, "Min rotor speed", &mut v.rotors.min_speed, 0.0..=2000.0, RotorParams::MIN_SPEED, false);
        changed |=
            slider(ui, "Max rotor speed", &mut v.rotors.max_speed, 500.0..=5000.0, RotorParams::MAX_SPEED, false);
        changed |= slider(
            ui,
            "Motor time constant",
            &mut v.rotors.time_constant,
            0.0..=0.1,
            RotorParams::TIME_CONSTANT,
            false,
        );
        // A custom frame is offered only where the scenario gives its rotors (`vehicle.rotor_layout`).
        let frames: Vec<Frame> =
            Frame::ALL.into_iter().filter(|f| *f != Frame::Custom || !v.params.rotor_layout.is_empty()).collect();
        if choice(ui, "Frame", &mut v.params.frame, &frames, Frame::name) {
            changed = true;
            // One coefficient error per rotor of the new frame (the first ones kept).
            let n = v.params.rotor_count();
            for list in [&mut v.rotors.lift_error, &mut v.rotors.drag_error] {
                let kept: Vec<f64> = (0..n).map(|i| list.get(i)).collect();
                *list = crate::model::frame::RotorList::new(&kept);
            }
        }
        for (i, e) in v.rotors.lift_error.as_mut_slice().iter_mut().enumerate() {
            changed |= slider(
                ui,
                &format!("Rotor {} lift error", i + 1),
                e,
                -0.5..=0.5,
                RotorParams::COEFFICIENT_ERROR,
                false,
            );
        }
        let b = &mut v.battery;
        changed |= ui.checkbox(&mut b.enabled, "Battery (voltage sags, top speed follows)").changed();
        if b.enabled {
            changed |= slider(ui, "Cells", &mut b.cells, 1.0..=12.0, BatteryParams::CELLS, false);
            b.cells = b.cells.round();
            changed |= slider(ui, "Capacity", &mut b.capacity_mah, 100.0..=20000.0, BatteryParams::CAPACITY, true);
            changed |= slider(
                ui,
                "Internal resistance",
                &mut b.internal_resistance,
                0.0..=0.5,
                BatteryParams::INTERNAL_RESISTANCE,
                false,
            );
        }
    });
    egui::CollapsingHeader::new("Trajectory").show(ui, |ui| {
        let t = &mut s.trajectory;
        changed |= choice(ui, "Path", &mut t.kind, &TrajectoryKind::ALL, TrajectoryKind::name);
        changed |= slider(ui, "Radius", &mut t.radius, 0.0..=20.0, TrajectoryParams::RADIUS, false);
        changed |= slider(ui, "Angular rate", &mut t.angular_rate, -3.0..=3.0, TrajectoryParams::ANGULAR_RATE, false);
        changed |= slider(ui, "Climb rate", &mut t.climb_rate, -2.0..=2.0, TrajectoryParams::CLIMB_RATE, false);
        changed |= slider(ui, "Yaw amplitude", &mut t.yaw_amplitude, 0.0..=3.0, TrajectoryParams::YAW_AMPLITUDE, false);
        changed |= slider(ui, "Yaw frequency", &mut t.yaw_frequency, 0.0..=2.0, TrajectoryParams::YAW_FREQUENCY, false);
        let mut center = t.center;
        if vec3(ui, "Centre", &mut center, -20.0..=20.0, TrajectoryParams::CENTER, false, XYZ) {
            t.center = center;
            changed = true;
        }
    });
    egui::CollapsingHeader::new("Test signal").show(ui, |ui| {
        let duration = s.sim.duration;
        let t = &mut s.trajectory.test;
        changed |= choice(ui, "Signal", &mut t.kind, &SignalKind::ALL, SignalKind::name);
        if t.is_on() {
            changed |= choice(ui, "Axis", &mut t.axis, &SignalAxis::ALL, SignalAxis::name);
            let span = if t.axis.is_attitude() { -60.0..=60.0 } else { -5.0..=5.0 };
            let limit = t.amplitude_limit();
            changed |= slider(ui, "Test amplitude", &mut t.amplitude, span, limit, false);
            changed |= slider(ui, "Test start", &mut t.start, 0.0..=duration, TestSignal::START, false);
            let what = match t.kind {
                SignalKind::Step => "Step metrics window",
                SignalKind::Chirp => "Sweep duration",
                _ => "Doublet duration",
            };
            changed |= slider(ui, what, &mut t.duration, 0.05..=duration.max(0.05), TestSignal::DURATION, false);
            if t.kind == SignalKind::Chirp {
                changed |= slider(
                    ui,
                    "Start frequency",
                    &mut t.start_frequency,
                    0.01..=50.0,
                    TestSignal::frequency(nyquist),
                    true,
                );
                changed |= slider(
                    ui,
                    "Stop frequency",
                    &mut t.stop_frequency,
                    0.01..=50.0,
                    TestSignal::frequency(nyquist),
                    true,
                );
            }
            if t.axis.is_attitude() {
                ui.label("Attitude loop alone: the position loop is off, the vehicle drifts while tilted.");
            }
        }
    });
    egui::CollapsingHeader::new("Simulation").show(ui, |ui| {
        changed |= slider(ui, "Duration", &mut s.sim.duration, 1.0..=300.0, SimParams::DURATION, false);
        let mut start = s.vehicle.initial_position;
        if vec3(ui, "Start position", &mut start, -20.0..=20.0, VehicleSection::INITIAL_POSITION, false, XYZ) {
            s.vehicle.initial_position = start;
            changed = true;
        }
        changed |=
            slider(ui, "Transient window", &mut s.metrics.transient, 0.0..=60.0, MetricsParams::TRANSIENT, false);
    });
    changed
}

/// The "Wind & faults" section: the air, the rotor faults and the ground. Returns true when any changed.
fn world(ui: &mut egui::Ui, s: &mut Scenario) -> bool {
    let mut changed = false;
    egui::CollapsingHeader::new("Wind & faults").show(ui, |ui| {
        ui.label(egui::RichText::new("Air").strong());
        let w = &mut s.wind;
        // Each component alone: one slider for all three would blow as hard upwards as sideways.
        for (i, axis) in ["x", "y", "z (updraft)"].iter().enumerate() {
            changed |= slider(ui, &format!("Mean wind {axis}"), &mut w.mean[i], -15.0..=15.0, WindParams::MEAN, false);
        }
        let t = &mut w.turbulence;
        changed |= choice(ui, "Turbulence", &mut t.model, &TurbulenceModel::ALL, TurbulenceModel::name);
        if t.model == TurbulenceModel::Dryden {
            changed |=
                slider(ui, "Wind at 6 m (W20)", &mut t.wind_speed_6m, 0.0..=30.0, WindParams::WIND_SPEED_6M, false);
            changed |= slider(ui, "Height", &mut t.height, 1.0..=300.0, WindParams::HEIGHT, true);
            let mut own = t.airspeed.is_some();
            if ui.checkbox(&mut own, "Airspeed of the frozen field (else the mean wind's)").changed() {
                t.airspeed = own.then_some(5.0);
                changed = true;
            }
            if let Some(v) = &mut t.airspeed {
                changed |= slider(ui, "Airspeed V", v, 0.1..=30.0, WindParams::AIRSPEED, false);
            }
        }
        let d = &mut s.vehicle.drag;
        changed |= vec3(ui, "Rotor drag (linear)", &mut d.linear, 0.0..=2.0, DragParams::LINEAR, false, XYZ);
        changed |=
            vec3(ui, "Parasitic drag (quadratic)", &mut d.quadratic, 0.0..=0.2, DragParams::QUADRATIC, false, XYZ);
        if d.is_none() && (w.mean != glam::DVec3::ZERO || w.turbulence.model != TurbulenceModel::None) {
            ui.colored_label(egui::Color32::from_rgb(230, 170, 60), "No drag: the wind moves nothing.");
        }

        ui.label(egui::RichText::new("Rotor faults (scheduled)").strong());
        let duration = s.sim.duration;
        let rotors = s.vehicle.params.rotor_count() as f64;
        let mut remove = None;
        for (i, f) in s.faults.rotors.iter_mut().enumerate() {
            ui.horizontal(|ui| {
                let mut rotor = f.rotor as f64;
                let slider = egui::Slider::new(&mut rotor, 1.0..=rotors).step_by(1.0).fixed_decimals(0).text("rotor");
                if ui.add(slider).changed() {
                    f.rotor = rotor as u32;
                    changed = true;
                }
                if ui.small_button("Remove").on_hover_text("remove this fault").clicked() {
                    remove = Some(i);
                }
            });
            changed |=
                slider(ui, &format!("Fault {} at", i + 1), &mut f.start, 0.0..=duration, FaultsSection::START, false);
            changed |= slider(
                ui,
                &format!("Fault {} effectiveness η", i + 1),
                &mut f.effectiveness,
                0.0..=1.0,
                FaultsSection::EFFECTIVENESS,
                false,
            );
            changed |= ui.checkbox(&mut f.known, format!("Fault {} known to the controller", i + 1)).changed();
        }
        if let Some(i) = remove {
            s.faults.rotors.remove(i);
            changed = true;
        }
        if ui.button("Add a rotor fault").clicked() {
            s.faults.rotors.push(RotorFault { start: 0.5 * duration, effectiveness: 0.7, ..RotorFault::default() });
            changed = true;
        }

        ui.label(egui::RichText::new("Ground").strong());
        let g = &mut s.ground;
        changed |= ui.checkbox(&mut g.enabled, "Ground at z = 0").changed();
        if g.enabled {
            changed |= slider(ui, "Friction μ", &mut g.friction, 0.0..=2.0, GroundParams::FRICTION, false);
            changed |= slider(ui, "Crash speed", &mut g.crash_speed, 0.1..=20.0, GroundParams::CRASH_SPEED, true);
            changed |= slider(ui, "Contact stiffness", &mut g.stiffness, 1e3..=1e5, GroundParams::STIFFNESS, true);
            changed |= slider(ui, "Contact damping", &mut g.damping, 0.0..=1000.0, GroundParams::DAMPING, false);
            changed |=
                slider(ui, "Leg length", &mut s.vehicle.leg_length, 0.0..=0.5, VehicleSection::LEG_LENGTH, false);
        }
    });
    changed
}

/// The vehicle: a preset of `vehicles/` to start from (its keys loaded over the scenario's, as
/// `--set vehicle.preset` does), and the figures derived from the vehicle as it now is.
fn vehicle_picker(ui: &mut egui::Ui, s: &mut Scenario) -> bool {
    let before = s.vehicle.preset;
    let mut picked = before;
    let shown = |p: Option<Preset>| p.map_or("(none: the values below)", Preset::name);
    egui::ComboBox::from_label("Vehicle preset").selected_text(shown(picked)).show_ui(ui, |ui| {
        ui.selectable_value(&mut picked, None, shown(None));
        for preset in Preset::ALL {
            ui.selectable_value(&mut picked, Some(preset), preset.name()).on_hover_text(preset.description());
        }
    });
    let changed = picked != before;
    match picked {
        Some(preset) if changed => {
            if let Err(e) = s.set("vehicle.preset", preset.name()) {
                ui.colored_label(egui::Color32::from_rgb(230, 170, 60), e.to_string());
            }
        }
        None if changed => s.vehicle.preset = None,
        _ => {}
    }
    let v = &s.vehicle;
    let figures = crate::model::figures::Figures::of(&v.params, &v.rotors);
    for line in figures.lines(&v.rotors) {
        ui.small(line);
    }
    changed
}
