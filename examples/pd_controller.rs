//! A controller written outside quadsim and flown through its loop: a PD cascade (position PD to a desired
//! acceleration, that acceleration to a thrust and a roll/pitch command, attitude PD to torques), about 60
//! lines against the public [`quadsim::control::Controller`] trait. It flies with whatever the scenario
//! gives every controller: sensors and estimator, latency, rotors and their limits, wind, metrics and the
//! recording.
//!
//! `cargo run --release --example pd_controller [SCENARIO]` flies it on `hover_gust` (or SCENARIO) and
//! prints its metrics beside the built-in PID's; `cargo run --release --example pd_controller -- quadsim gui
//! hover_gust --set controller.plugin=pd-cascade` opens the app with it registered and flying.

use glam::DVec3;
use quadsim::control::{ControlOutput, Controller};
use quadsim::sim::measurement::Measurement;
use quadsim::world::trajectory::Reference;
use quadsim::{Scenario, Simulation};

/// A PD cascade on the vehicle the controller believes in (its mass and inertia).
pub struct PdCascade {
    mass: f64,
    gravity: f64,
    inertia: DVec3,
    /// Position: a_d = p̈_d − kp (p − p_d) − kd (v − v_d) (1/s², 1/s).
    position: (f64, f64),
    /// Attitude, per axis: η̈ = −kp (η − η_d) − kd η̇ (1/s², 1/s).
    attitude: (f64, f64),
    /// Roll and pitch command limit (rad).
    max_tilt: f64,
}

impl PdCascade {
    pub fn new(scenario: &Scenario) -> Self {
        let model = scenario.model_params();
        Self {
            mass: model.mass,
            gravity: model.gravity,
            inertia: model.inertia,
            position: (4.0, 3.0),
            attitude: (150.0, 25.0),
            max_tilt: 0.5,
        }
    }
}

impl Controller for PdCascade {
    fn name(&self) -> String {
        "pd-cascade (example)".into()
    }

    fn command_into(&mut self, m: &Measurement, r: &Reference, out: &mut ControlOutput) {
        let (kp, kd) = self.position;
        let a = r.acceleration - kp * (m.position() - r.position) - kd * (m.velocity() - r.velocity)
            + DVec3::Z * self.gravity;
        // ZYX: the thrust direction R e3 points along a; roll and pitch follow from it and the yaw command.
        let (s, c) = r.yaw.sin_cos();
        let roll = ((a.x * s - a.y * c) / a.length()).clamp(-1.0, 1.0).asin().clamp(-self.max_tilt, self.max_tilt);
        let pitch = (a.x * c + a.y * s).atan2(a.z).clamp(-self.max_tilt, self.max_tilt);
        let desired = DVec3::new(roll, pitch, r.yaw);
        let eta = m.attitude();
        let (kp, kd) = self.attitude;
        let error = eta - desired;
        let rate_error = m.euler_rates() - DVec3::new(0.0, 0.0, r.yaw_rate);
        let torque = self.inertia * (-kp * error - kd * rate_error);
        let thrust = self.mass * a.z / (eta.x.cos() * eta.y.cos()).max(0.2);
        *out = ControlOutput {
            u: [thrust, torque.x, torque.y, torque.z],
            virtual_control: a - DVec3::Z * self.gravity,
            attitude_desired: desired,
            ..ControlOutput::default()
        };
    }

    fn parameters(&self) -> Vec<(String, f64)> {
        let (p, a) = (self.position, self.attitude);
        vec![
            ("position kp".into(), p.0),
            ("position kd".into(), p.1),
            ("attitude kp".into(), a.0),
            ("attitude kd".into(), a.1),
        ]
    }
}

/// Registers the PD cascade as the plug-in `pd-cascade`: one call, after which the whole of quadsim run
/// from this program (`quadsim::cli::main`: the app's *Plug-in* menu, `run`, sweeps, Monte Carlo, tune)
/// flies it wherever a scenario says `controller.plugin = "pd-cascade"`.
pub fn register() -> Result<quadsim::control::plugins::PluginName, String> {
    quadsim::control::plugins::register("pd-cascade", |scenario, _initial| Box::new(PdCascade::new(scenario)))
}

fn main() -> anyhow::Result<std::process::ExitCode> {
    // `cargo run --release --example pd_controller -- quadsim ARGS…` is the quadsim command line with the
    // plug-in registered: `… -- quadsim gui hover_gust --set controller.plugin=pd-cascade`.
    if std::env::args().nth(1).as_deref() == Some("quadsim") {
        register().map_err(anyhow::Error::msg)?;
        return Ok(quadsim::cli::main_with_args(std::env::args_os().skip(1)));
    }
    let name = std::env::args().nth(1).unwrap_or_else(|| "hover_gust".into());
    let scenario = Scenario::load(std::path::Path::new(&name), &[])?;
    let ours = Simulation::with_plugin(&scenario, |_| Box::new(PdCascade::new(&scenario))).run(&mut ());
    let pid = Simulation::with_controller(&scenario, quadsim::ControllerKind::Pid).run(&mut ());
    for m in [&ours, &pid] {
        println!("{}", m.status_line());
        let e = m.position_rmse_m;
        println!(
            "  position RMSE {:.4} {:.4} {:.4} m, thrust {:.2}–{:.2} N",
            e[0], e[1], e[2], m.thrust_min_n, m.thrust_max_n
        );
    }
    Ok(std::process::ExitCode::SUCCESS)
}
