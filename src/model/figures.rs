//! What a vehicle can do, derived from its parameters and rotors (`quadsim show`, the app): the figures a
//! control engineer checks before tuning.
//!
//! - hover rotor speed ω_h = √(m g / Σ b_i) with the n rotors alike: √(m g / (n b)) (with a thrust
//!   curve T(ω), the ω at which T(ω) = m g / n);
//! - thrust-to-weight T/W = n b ω_max² / (m g) (n T(ω_max) / (m g));
//! - the largest tilt that still holds altitude, θ_max = acos(1 / (T/W)) (all the thrust's vertical part
//!   carries the weight);
//! - the largest angular acceleration about each body axis, u_max / I: each torque's row r of the mixer
//!   (eq. 3) is largest with every rotor at ω_max² where r_i > 0 and at ω_min² where r_i < 0, the thrust
//!   left free;
//! - the motor's bandwidth 1/(2π τ) spinning up and down (none for rotors without lag).

use glam::DVec3;

use super::params::{RotorParams, VehicleParams};
use super::rotor::Mixer;

/// A vehicle's derived figures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Figures {
    /// ω_h (rad/s), the speed at which the n equal rotors carry the weight.
    pub hover_speed: f64,
    /// T/W at ω_max on every rotor.
    pub thrust_to_weight: f64,
    /// The largest tilt that holds altitude (deg); None when the vehicle cannot hover (T/W < 1).
    pub max_level_tilt_deg: Option<f64>,
    /// The largest roll, pitch and yaw accelerations (rad/s²).
    pub max_angular_acceleration: DVec3,
    /// The motors' bandwidth spinning up and down (Hz); None without lag.
    pub motor_bandwidth_hz: Option<(f64, f64)>,
}

impl Figures {
    /// The figures of `params` on `rotors`.
    pub fn of(params: &VehicleParams, rotors: &RotorParams) -> Self {
        let weight = params.mass * params.gravity;
        let (n, b) = (params.rotor_count() as f64, params.lift_coefficient);
        // In the mixer's units σ (ω², or T(ω)/b with a thrust curve): b σ is a rotor's thrust.
        let (lower, upper) = rotors.units_range(b, 1.0);
        let thrust_to_weight = n * b * upper / weight;
        let rows = Mixer::new(params).matrix();
        let torque = |row: &[f64]| row.iter().map(|r| if *r > 0.0 { r * upper } else { r * lower }).sum::<f64>();
        let max_torque = DVec3::new(torque(&rows[1]), torque(&rows[2]), torque(&rows[3]));
        Self {
            hover_speed: rotors.speed_of(params.hover_speed_squared(), b),
            thrust_to_weight,
            max_level_tilt_deg: (thrust_to_weight >= 1.0).then(|| (1.0 / thrust_to_weight).acos().to_degrees()),
            max_angular_acceleration: max_torque / params.inertia,
            motor_bandwidth_hz: rotors.lag().then(|| {
                let (up, down) = rotors.lag_rates();
                (up / std::f64::consts::TAU, down / std::f64::consts::TAU)
            }),
        }
    }

    /// The figures, one per line, as a person reads them.
    pub fn lines(&self, rotors: &RotorParams) -> Vec<String> {
        let a = self.max_angular_acceleration;
        let mut lines = vec![
            format!(
                "hover rotor speed {:.0} rad/s ({:.0} % of vehicle.rotors.max_speed = {} rad/s)",
                self.hover_speed,
                100.0 * self.hover_speed / rotors.max_speed,
                rotors.max_speed
            ),
            format!("thrust-to-weight {:.2}", self.thrust_to_weight),
            match self.max_level_tilt_deg {
                Some(tilt) => format!("largest tilt that holds altitude {tilt:.1}°"),
                None => "cannot hover: the rotors at full speed lift less than the weight".to_string(),
            },
            format!("largest angular acceleration roll {:.1}, pitch {:.1}, yaw {:.1} rad/s²", a.x, a.y, a.z),
        ];
        lines.push(match self.motor_bandwidth_hz {
            Some((up, down)) if up == down => format!("motor bandwidth {up:.1} Hz"),
            Some((up, down)) => format!("motor bandwidth {up:.1} Hz spinning up, {down:.1} Hz spinning down"),
            None => "motors without lag (vehicle.rotors.time_constant = 0)".to_string(),
        });
        lines
    }
}
