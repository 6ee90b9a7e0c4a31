//! Physical parameters of the vehicle (the paper's Table 2) and of its rotors.

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// Rigid-body and rotor coefficients of a "+"-configuration quadrotor (Table 2 by default).
/// Its keys are `[vehicle]`'s own (flattened there, so serde cannot deny unknown ones; the scenario's
/// template check does).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct VehicleParams {
    /// Mass m (kg).
    pub mass: f64,
    /// Principal moments of inertia (Ix, Iy, Iz) (kg·m²).
    pub inertia: DVec3,
    /// Rotor arm length l (m).
    pub arm_length: f64,
    /// Lift coefficient b (N·s²/rad²): one rotor's thrust is b ωi².
    pub lift_coefficient: f64,
    /// Drag coefficient d (N·m·s²/rad²): one rotor's reaction torque is d ωi².
    pub drag_coefficient: f64,
    /// Gravitational acceleration g (m/s²).
    pub gravity: f64,
}

impl Default for VehicleParams {
    fn default() -> Self {
        Self {
            mass: 1.2,
            inertia: DVec3::new(0.035, 0.045, 0.055),
            arm_length: 0.25,
            lift_coefficient: 1.2e-6,
            drag_coefficient: 2.3e-8,
            gravity: 9.81,
        }
    }
}

impl VehicleParams {
    /// Rotor speed squared (rad²/s²) at which four rotors carry the weight.
    pub fn hover_speed_squared(&self) -> f64 {
        self.mass * self.gravity / (4.0 * self.lift_coefficient)
    }
}

/// Actuator options the paper leaves off (its rotors are ideal).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RotorParams {
    /// Enforce 0 ≤ ωi ≤ `max_speed`; when false, any command is applied, even one needing ωi² < 0.
    pub limits: bool,
    /// Maximum rotor speed (rad/s). Also the bound above which a command counts as not realisable.
    pub max_speed: f64,
    /// First-order motor time constant τ (s): τ ω̇i = ωi,cmd − ωi. Zero means ideal motors.
    /// A lagged motor cannot spin backwards, so a non-zero τ implies ωi² ≥ 0.
    pub time_constant: f64,
}

impl Default for RotorParams {
    fn default() -> Self {
        Self { limits: false, max_speed: 2500.0, time_constant: 0.0 }
    }
}
