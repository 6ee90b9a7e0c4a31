//! PX4's multicopter rate controller (`RateControl`), in PX4's body frame (FRD) and its normalised torque
//! units: a PID on the body-rate error with the derivative taken on the measured rate, a feed-forward of
//! the setpoint, and an integrator that is limited, fades out with large errors and stops where the
//! allocation saturates:
//!
//! τ = K_P (ω_sp − ω) + ∫ − K_D ω̇_f + K_FF ω_sp, with ∫⁺ = clamp(∫ + f_i K_I (ω_sp − ω) h, ±INT_LIM),
//! f_i = max(0, 1 − (e/400°/s)²) (its "I term factor", against the bounce-back after a flip). As PX4's
//! `VehicleAngularVelocity` makes them, ω is the gyro through a two-pole Butterworth low-pass at
//! `IMU_GYRO_CUTOFF` (`math::LowPassFilter2p`) and ω̇_f its backward difference through a first-order one
//! at `IMU_DGYRO_CUTOFF` (`AlphaFilter`). P, I and D are each `MC_*RATE_K` times the parameter of that
//! name; FF and the integrator limit are not scaled.

use glam::DVec3;

/// PX4's two-pole Butterworth low-pass (`math::LowPassFilter2p`), direct form II; off (the input passed on)
/// for a cutoff at zero or at or above the Nyquist frequency.
#[derive(Clone, Copy, Debug)]
pub struct LowPass2p {
    b: [f64; 3],
    a: [f64; 2],
    delay: [DVec3; 2],
    on: bool,
}

impl LowPass2p {
    /// The filter for samples at `sample_hz` with its cutoff at `cutoff_hz`.
    pub fn new(sample_hz: f64, cutoff_hz: f64) -> Self {
        let on = cutoff_hz > 0.0 && cutoff_hz < 0.5 * sample_hz;
        if !on {
            return Self { b: [1.0, 0.0, 0.0], a: [0.0, 0.0], delay: [DVec3::ZERO; 2], on };
        }
        let ohm = (std::f64::consts::PI * cutoff_hz / sample_hz).tan();
        let cos_quarter = std::f64::consts::FRAC_PI_4.cos();
        let c = 1.0 + 2.0 * cos_quarter * ohm + ohm * ohm;
        let b0 = ohm * ohm / c;
        let a1 = 2.0 * (ohm * ohm - 1.0) / c;
        let a2 = (1.0 - 2.0 * cos_quarter * ohm + ohm * ohm) / c;
        Self { b: [b0, 2.0 * b0, b0], a: [a1, a2], delay: [DVec3::ZERO; 2], on }
    }

    /// Its transfer function's coefficients, (b0, b1, b2) over (1, a1, a2) in z⁻¹; None when it is off.
    pub fn coefficients(&self) -> Option<([f64; 3], [f64; 2])> {
        self.on.then_some((self.b, self.a))
    }

    /// Starts the filter at rest on `value` (its output then stays `value` for a steady input).
    pub fn reset(&mut self, value: DVec3) {
        if self.on {
            let dc = 1.0 / (self.b[0] + self.b[1] + self.b[2]);
            self.delay = [value * dc, value * dc];
        }
    }

    /// The next output for `sample`.
    pub fn apply(&mut self, sample: DVec3) -> DVec3 {
        if !self.on {
            return sample;
        }
        let d0 = sample - self.delay[0] * self.a[0] - self.delay[1] * self.a[1];
        let out = d0 * self.b[0] + self.delay[0] * self.b[1] + self.delay[1] * self.b[2];
        self.delay = [d0, self.delay[0]];
        out
    }
}

/// A first-order low-pass y += α (x − y) with α = h/(h + 1/(2π f_c)) (PX4's `AlphaFilter` set by its cutoff);
/// off (the input passed on) for a cutoff at zero.
#[derive(Clone, Copy, Debug)]
pub struct AlphaFilter {
    alpha: f64,
    state: DVec3,
}

impl AlphaFilter {
    /// Its coefficient α.
    pub fn alpha(&self) -> f64 {
        self.alpha
    }

    pub fn new(sample_interval: f64, cutoff_hz: f64) -> Self {
        let alpha = if cutoff_hz > 0.0 {
            sample_interval / (sample_interval + 1.0 / (std::f64::consts::TAU * cutoff_hz))
        } else {
            1.0
        };
        Self { alpha, state: DVec3::ZERO }
    }

    pub fn update(&mut self, sample: DVec3) -> DVec3 {
        self.state += self.alpha * (sample - self.state);
        self.state
    }
}

/// The rate loop's gains, each per body axis (roll, pitch, yaw), in PX4's units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RateGains {
    pub p: DVec3,
    pub i: DVec3,
    pub d: DVec3,
    pub ff: DVec3,
    /// The integrator's limit (normalised torque).
    pub integrator_limit: DVec3,
}

/// The rate controller's state.
#[derive(Clone, Debug)]
pub struct RateControl {
    gains: RateGains,
    integral: DVec3,
    /// Per axis: the allocation saturated upwards, and downwards (PX4's saturation flags).
    saturation_positive: [bool; 3],
    saturation_negative: [bool; 3],
}

impl RateControl {
    pub fn new(gains: RateGains) -> Self {
        Self { gains, integral: DVec3::ZERO, saturation_positive: [false; 3], saturation_negative: [false; 3] }
    }

    /// Where the allocation saturated, per axis, upwards and downwards: the integrator winds no further
    /// that way.
    pub fn set_saturation(&mut self, positive: [bool; 3], negative: [bool; 3]) {
        self.saturation_positive = positive;
        self.saturation_negative = negative;
    }

    /// The integral so far.
    pub fn integral(&self) -> DVec3 {
        self.integral
    }

    /// The normalised torque for the measured `rate`, its setpoint `rate_sp` and the measured angular
    /// acceleration `angular_accel` (rad/s²), then the integral advanced over `dt` (s) unless `landed`.
    pub fn update(&mut self, rate: DVec3, rate_sp: DVec3, angular_accel: DVec3, dt: f64, landed: bool) -> DVec3 {
        let g = &self.gains;
        let error = rate_sp - rate;
        let torque = g.p * error + self.integral - g.d * angular_accel + g.ff * rate_sp;
        if !landed {
            self.update_integral(error, dt);
        }
        torque
    }

    fn update_integral(&mut self, mut error: DVec3, dt: f64) {
        for i in 0..3 {
            // No further wind-up into a saturated direction.
            if self.saturation_positive[i] {
                error[i] = error[i].min(0.0);
            }
            if self.saturation_negative[i] {
                error[i] = error[i].max(0.0);
            }
            let factor = error[i] / 400f64.to_radians();
            let factor = (1.0 - factor * factor).max(0.0);
            let next = self.integral[i] + factor * self.gains.i[i] * error[i] * dt;
            if next.is_finite() {
                let limit = self.gains.integrator_limit[i];
                self.integral[i] = next.clamp(-limit, limit);
            }
        }
    }
}
