//! What a loop reads, linearised: the estimator between the truth and the controller, as one axis's map
//! from the true output y and rate v to the belief's y_m and v_m,
//!   y_m = E_yy y,   v_m = E_vy y + E_vv v,
//! evaluated at s = jω, for the loop model of [`super::margins`]. Linearised without noise, biases or
//! outages (those set the noise the design must respect, not the loop's dynamics):
//!
//! - **Ages.** A sample held from its source's instant until the controller reads it is modelled by its
//!   mean age d as a delay e^(−s d): reads every h of samples every T (both whole steps of dt) find the
//!   latest sample (k h mod T) old, averaged over k; a fix's latency adds to it. A source as fast as the
//!   control rate, on its steps, has age 0. (The hold's magnitude, sinc(ωT/2), is left out: at the loops'
//!   crossovers, well below π/T, it is within a few per cent of 1.)
//! - **`ideal`**: the truth, E_yy = E_vv = 1.
//! - **`fusion`, position z**: the Kalman filter is fed the accelerometer, which (noise-free and with the
//!   attitude estimate right) is the true acceleration, and its belief is carried forward to the instant it
//!   is read; the error it leaves is the change of the acceleration since the last sample, second order in
//!   the sample period. The model takes the belief as the truth.
//! - **`fusion`, attitude φ and θ**: Mahony's filter with the correction k_P and the bias gain k_I leaves an
//!   error e = θ̂ − θ that obeys ė = −b̂ + k_P (δ − e), ḃ̂ = −k_I (δ − e), δ = θ_a − θ the error of the tilt the
//!   accelerometer reports; so e = E δ with E = (k_P s + k_I)/(s² + k_P s + k_I), and the rate it gives,
//!   ω − b̂, carries k_I s δ/(s² + k_P s + k_I). In the attitude loop as an attitude test flies it (hover
//!   thrust, the position loop off) the vehicle accelerates horizontally by g θ, which a quadrotor's
//!   accelerometer does not see as a tilt. With the reading as the vertical (τ = 0) θ_a = 0: E_yy → 0 at
//!   s = 0, the filter pulls its belief back to level and the controller tilts further, a drift of the true
//!   tilt that the loop's margins cannot show (the zero cancels the plant's poles): such a loop is refused.
//!   When the linear acceleration the position filter knows of, low-passed with τ, is removed first,
//!   θ_a = θ/(τ s + 1) (δ = −τ s θ/(τ s + 1)); without position fixes that correction vanishes, and so
//!   does δ.
//!   (Drag's share of the specific force, and the tilt error's feedback through the position filter, are
//!   second order and left out.) Yaw, corrected by an exact heading or not at all, is the gyro's.
//! - **`direct`**: the attitude integrated from the gyro and its rate (ages only); the position the last
//!   fix to arrive; the velocity the last velocity fix or, without a velocity source, the difference of the
//!   last two position fixes over their period T, E_vy = (1 − e^(−s T))/T (aged).
//!
//! The belief's attitude and rate are those of the last gyro sample, so both carry the gyro's age.

use num_complex::Complex64;

use super::margins::NotLinear;
use crate::control::Loop;
use crate::estimator::EstimatorKind;
use crate::scenario::Scenario;

/// One axis's map from the truth to the belief (see the module's documentation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BeliefModel {
    /// The truth.
    Ideal,
    /// Output and rate delayed by their sources' ages (s); `tilt`: the attitude filter's correction on φ
    /// or θ, `difference`: the rate as the difference of fixes `difference` seconds apart.
    Sampled { output_age: f64, rate_age: f64, tilt: Option<Tilt>, difference: Option<f64> },
}

/// Mahony's correction on a tilt axis: k_P, k_I and how the accelerometer's tilt follows the true one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tilt {
    kp: f64,
    ki: f64,
    /// τ of the linear-acceleration estimate removed from the reading (> 0).
    tau: f64,
}

/// The mean age (s) of the latest sample of a source sampled every `period` s at a read every `h` s, both
/// whole multiples of `dt`.
pub fn mean_age(period: f64, h: f64, dt: f64) -> f64 {
    let (n_t, n_h) = ((period / dt).round().max(1.0) as u64, (h / dt).round().max(1.0) as u64);
    // The read instants k h fall on n_t / gcd(n_t, n_h) distinct phases of the sample period.
    let (mut a, mut b) = (n_t, n_h);
    while b != 0 {
        (a, b) = (b, a % b);
    }
    let phases = n_t / a;
    let total: u64 = (0..phases).map(|k| (k * n_h) % n_t).sum();
    total as f64 / phases as f64 * dt
}

impl BeliefModel {
    /// The belief `scenario`'s controller reads on `which` loop's `axis`.
    pub fn of(scenario: &Scenario, which: Loop, axis: usize) -> Result<Self, NotLinear> {
        let estimator = &scenario.estimator;
        if estimator.kind == EstimatorKind::Ideal {
            return Ok(Self::Ideal);
        }
        let (dt, h) = (scenario.sim.dt, scenario.sim.control_period());
        let sensors = &scenario.sensors;
        let period = |rate: Option<f64>| rate.map_or(dt, |f| 1.0 / f);
        let gyro_age = mean_age(period(sensors.gyro.rate), h, dt);
        let fixes = sensors.position.enabled;
        Ok(match (which, estimator.kind) {
            (Loop::Attitude, kind) => {
                let a = &estimator.attitude;
                let fused = kind == EstimatorKind::Fusion && a.kp > 0.0 && axis < 2;
                let tau = a.linear_acceleration_time_constant;
                if fused && tau == 0.0 {
                    return Err(NotLinear::NotModelled(
                        "an attitude test read through the accelerometer as the vertical \
                         (estimator.attitude.linear_acceleration_time_constant = 0: the tilt drifts)",
                    ));
                }
                let tilt = (fused && fixes).then_some(Tilt { kp: a.kp, ki: a.ki, tau });
                Self::Sampled { output_age: gyro_age, rate_age: gyro_age, tilt, difference: None }
            }
            (Loop::Position, EstimatorKind::Fusion) => Self::Ideal,
            (Loop::Position, _) => {
                if !fixes {
                    return Err(NotLinear::NotModelled("a position loop with no position source"));
                }
                let p = &sensors.position;
                let fix_period = period(p.rate);
                let output_age = p.latency + mean_age(fix_period, h, dt);
                let v = &sensors.velocity;
                if v.enabled {
                    let rate_age = v.latency + mean_age(period(v.rate), h, dt);
                    Self::Sampled { output_age, rate_age, tilt: None, difference: None }
                } else {
                    Self::Sampled { output_age, rate_age: output_age, tilt: None, difference: Some(fix_period) }
                }
            }
        })
    }

    /// (E_yy, E_vy, E_vv) at `omega` (rad/s).
    pub fn at(&self, omega: f64) -> (Complex64, Complex64, Complex64) {
        let (zero, one) = (Complex64::new(0.0, 0.0), Complex64::new(1.0, 0.0));
        let Self::Sampled { output_age, rate_age, tilt, difference } = *self else { return (one, zero, one) };
        let s = Complex64::new(0.0, omega);
        let age = |d: f64| (-s * d).exp();
        let (mut e_yy, mut e_vy, mut e_vv) = (one, zero, one);
        if let Some(Tilt { kp, ki, tau }) = tilt {
            // δ per θ, then e = E δ and the rate's share k_I s δ/(s² + k_P s + k_I).
            let delta = -(s * tau) / (s * tau + one);
            let characteristic = s * s + kp * s + ki;
            e_yy += (kp * s + ki) / characteristic * delta;
            e_vy += ki * s / characteristic * delta;
        }
        if let Some(period) = difference {
            // The difference of the last two fixes: the rate from the output, not the rate itself.
            e_vy = (one - age(period)) / period;
            e_vv = zero;
        }
        (e_yy * age(output_age), e_vy * age(rate_age), e_vv * age(rate_age))
    }
}
