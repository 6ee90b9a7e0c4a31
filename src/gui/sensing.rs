//! The "Sensors & estimation" section of the side panel: every sensor and estimator key, densities on log
//! sliders, rates as the whole divisors of the step rate (so that no choice is invalid), latencies snapped
//! to whole steps. Each slider reads its key's allowed range and unit (`Limit`); the filter gains' spans are
//! bounded by the gyro's period.

use eframe::egui;

use super::widgets::{choice, free_slider, slider, vec3};
use crate::control::VelocitySource;
use crate::estimator::EstimatorKind;
use crate::estimator::{AttitudeFilterParams, PositionFilterParams};
use crate::scenario::Scenario;
use crate::sensors::{FixSourceParams, HeadingParams, ImuSensorParams};

const XYZ: [&str; 3] = ["x", "y", "z"];

/// Draws the section; returns true when any value changed.
pub fn section(ui: &mut egui::Ui, s: &mut Scenario) -> bool {
    let mut changed = false;
    let (dt, duration) = (s.sim.dt, s.sim.duration);
    // Open from the start when the scenario flies on sensors.
    let open = s.has_sensing();
    egui::CollapsingHeader::new("Sensors & estimation").default_open(open).show(ui, |ui| {
        let e = &mut s.estimator;
        changed |= choice(ui, "Estimator", &mut e.kind, &EstimatorKind::ALL, EstimatorKind::name);
        if e.kind == EstimatorKind::Ideal {
            ui.label(egui::RichText::new("reads the truth; sensors only recorded").small());
        }
        if s.controller.kind.has_observer() {
            let sources = &VelocitySource::ALL;
            changed |= choice(ui, "Surface velocity", &mut s.controller.velocity_source, sources, VelocitySource::name);
        }
        changed |= delay(ui, "Control latency", &mut s.sim.control_latency, dt);

        ui.label(egui::RichText::new("Gyroscope").strong());
        changed |= imu(ui, "Gyro", &mut s.sensors.gyro, dt, ("rad/s/√Hz", "rad/s²/√Hz", "rad/s"));
        ui.label(egui::RichText::new("Accelerometer").strong());
        changed |= imu(ui, "Accel", &mut s.sensors.accel, dt, ("m/s²/√Hz", "m/s³/√Hz", "m/s²"));

        ui.label(egui::RichText::new("Position fixes").strong());
        changed |= ui.checkbox(&mut s.sensors.position.enabled, "Position source").changed();
        if s.sensors.position.enabled {
            changed |= fixes(ui, "Position", &mut s.sensors.position, dt, duration, "m");
        }
        ui.label(egui::RichText::new("Velocity fixes").strong());
        changed |= ui.checkbox(&mut s.sensors.velocity.enabled, "Velocity source").changed();
        if s.sensors.velocity.enabled {
            changed |= fixes(ui, "Velocity", &mut s.sensors.velocity, dt, duration, "m/s");
        }
        ui.label(egui::RichText::new("Heading").strong());
        let h = &mut s.sensors.heading;
        changed |= ui.checkbox(&mut h.enabled, "Heading source").changed();
        if h.enabled {
            changed |= rate(ui, "Heading rate", &mut h.rate, dt);
            changed |=
                slider(ui, "Heading noise σ", &mut h.noise, 0.0..=std::f64::consts::PI, HeadingParams::NOISE, true);
        }

        if s.estimator.kind == EstimatorKind::Fusion {
            let e = &mut s.estimator;
            // kp · (gyro period) ≤ 0.5, the file's check.
            let fastest = (0.5 / (crate::sensors::every(s.sensors.gyro.rate, dt) as f64 * dt)).min(1e3);
            ui.label(egui::RichText::new("Attitude filter (Mahony)").strong());
            changed |= slider(ui, "k_P", &mut e.attitude.kp, 0.0..=fastest, AttitudeFilterParams::KP, true);
            changed |= slider(ui, "k_I", &mut e.attitude.ki, 0.0..=1e3, AttitudeFilterParams::KI, true);
            changed |= slider(
                ui,
                "Heading gain",
                &mut e.attitude.heading_gain,
                0.0..=fastest,
                AttitudeFilterParams::HEADING_GAIN,
                true,
            );
            let tau = &mut e.attitude.linear_acceleration_time_constant;
            changed |= slider(
                ui,
                "Lin. accel. τ (0 off)",
                tau,
                0.0..=100.0,
                AttitudeFilterParams::LINEAR_ACCELERATION_TIME_CONSTANT,
                true,
            );
            let shortest = crate::sensors::every(s.sensors.accel.rate, dt) as f64 * dt;
            if *tau > 0.0 && *tau < shortest {
                *tau = shortest;
                changed = true;
            }
            ui.label(egui::RichText::new("Position filter (Kalman)").strong());
            let q = &mut e.position.acceleration_noise;
            changed |=
                vec3(ui, "Acceleration noise q_a", q, 1e-4..=1e3, PositionFilterParams::ACCELERATION_NOISE, true, XYZ);
            let b = &mut e.position.bias_noise;
            changed |= vec3(ui, "Bias random walk q_b", b, 0.0..=1e3, PositionFilterParams::BIAS_NOISE, true, XYZ);
            let b0 = &mut e.position.bias_start;
            changed |= vec3(ui, "Bias at start σ", b0, 0.0..=1e3, PositionFilterParams::BIAS_START, true, XYZ);
            changed |= ui.checkbox(&mut e.position.compensate_latency, "Compensate fix latency").changed();
        }
    });
    changed
}

/// An IMU sensor's keys.
fn imu(
    ui: &mut egui::Ui,
    name: &str,
    p: &mut ImuSensorParams,
    dt: f64,
    (density, walk, unit): (&'static str, &'static str, &'static str),
) -> bool {
    let mut changed = rate(ui, &format!("{name} rate"), &mut p.rate, dt);
    changed |= slider(
        ui,
        &format!("{name} noise density"),
        &mut p.noise_density,
        0.0..=1e3,
        ImuSensorParams::NOISE_DENSITY.in_unit(density),
        true,
    );
    changed |= slider(
        ui,
        &format!("{name} bias random walk"),
        &mut p.bias_random_walk,
        0.0..=1e3,
        ImuSensorParams::BIAS_RANDOM_WALK.in_unit(walk),
        true,
    );
    changed |= slider(
        ui,
        &format!("{name} turn-on bias σ"),
        &mut p.turn_on_bias,
        0.0..=1e3,
        ImuSensorParams::TURN_ON_BIAS.in_unit(unit),
        true,
    );
    changed |= vec3(
        ui,
        &format!("{name} scale error"),
        &mut p.scale_error,
        -0.99..=0.99,
        ImuSensorParams::SCALE_ERROR,
        false,
        XYZ,
    );
    let mut limited = p.range.is_some();
    if ui.checkbox(&mut limited, format!("{name} range")).changed() {
        p.range = limited.then_some(if unit == "rad/s" { 34.9 } else { 156.9 });
        changed = true;
    }
    if let Some(r) = &mut p.range {
        changed |= slider(ui, &format!("{name} full scale"), r, 1e-3..=1e5, ImuSensorParams::RANGE.in_unit(unit), true);
    }
    changed
}

/// A fix source's keys, its outages among them.
fn fixes(ui: &mut egui::Ui, name: &str, p: &mut FixSourceParams, dt: f64, duration: f64, unit: &'static str) -> bool {
    let mut changed = rate(ui, &format!("{name} rate"), &mut p.rate, dt);
    changed |=
        vec3(ui, &format!("{name} noise σ"), &mut p.noise, 0.0..=1e3, FixSourceParams::NOISE.in_unit(unit), true, XYZ);
    changed |= delay(ui, &format!("{name} latency"), &mut p.latency, dt);
    changed |= slider(
        ui,
        &format!("{name} drop probability"),
        &mut p.drop_probability,
        0.0..=0.99,
        FixSourceParams::DROP_PROBABILITY,
        false,
    );
    let mut remove = None;
    for (i, window) in p.outages.iter_mut().enumerate() {
        ui.horizontal(|ui| {
            ui.label(format!("{name} outage {}", i + 1));
            if ui.small_button("Remove").clicked() {
                remove = Some(i);
            }
        });
        // An outage starts before the run ends (the file's check).
        let last = (duration - dt).max(0.0);
        changed |= free_slider(ui, &format!("{name} outage {} at", i + 1), &mut window[0], 0.0..=last, "s", false);
        let room = (duration - window[0]).max(dt);
        window[1] = window[1].min(room);
        changed |= free_slider(ui, &format!("{name} outage {} for", i + 1), &mut window[1], dt..=room, "s", false);
    }
    if let Some(i) = remove {
        p.outages.remove(i);
        changed = true;
    }
    if ui.button(format!("Add a {} outage", name.to_lowercase())).clicked() {
        p.outages.push([0.5 * duration, (3.0_f64).min(0.25 * duration)]);
        changed = true;
    }
    changed
}

/// A sample rate chosen among the whole divisors of 1/dt (or every step).
fn rate(ui: &mut egui::Ui, label: &str, rate: &mut Option<f64>, dt: f64) -> bool {
    let before = *rate;
    let text = |r: Option<f64>| {
        r.map_or("every step".to_string(), |r| format!("{} Hz", crate::support::format::format_number(r)))
    };
    egui::ComboBox::from_label(label).selected_text(text(*rate)).show_ui(ui, |ui| {
        ui.selectable_value(rate, None, text(None));
        for n in [1, 2, 4, 5, 10, 20, 25, 50, 100, 200] {
            let r = 1.0 / (n as f64 * dt);
            if r >= 1.0 {
                ui.selectable_value(rate, Some(r), text(Some(r)));
            }
        }
    });
    *rate != before
}

/// A delay (s) snapped to whole steps of `dt`.
fn delay(ui: &mut egui::Ui, label: &str, value: &mut f64, dt: f64) -> bool {
    if slider(ui, label, value, 0.0..=2.0, crate::support::check::DELAY, true) {
        *value = (*value / dt).round() * dt;
        return true;
    }
    false
}
