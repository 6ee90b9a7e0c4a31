//! The battery (`[vehicle.battery]`): a pack of n lithium-polymer cells in series whose voltage sags with
//! the current the rotors draw, and with it the speed the motors can reach.
//!
//! - open-circuit voltage per cell, linear in the state of charge s ∈ [0, 1] (a stated simplification of
//!   the LiPo discharge curve, flat in its middle and steep at both ends): E(s) = v_empty + (v_full − v_empty) s,
//!   the pack's E_p = n E(s);
//! - the electrical power the rotors draw, each rotor's shaft power (its reaction torque d ωi² times ωi)
//!   over the drive's efficiency η (motor and ESC): P = Σ d_i ωi³ / η;
//! - the terminal voltage with the pack's internal resistance R: V = E_p − I R with I = P / V, so
//!   V = (E_p + √(E_p² − 4 R P)) / 2. When E_p² < 4 R P the pack cannot deliver P; it delivers its most,
//!   E_p² / 4 R, at V = E_p / 2;
//! - the charge Q = s C (C the capacity) falls as Q̇ = −I, advanced once per integration step with the
//!   step's current (first order in dt, which at dt ≤ 10 ms and hours of capacity is far below the model's
//!   own error), and stops at empty;
//! - the motors' top speed follows the voltage, as a motor's no-load speed is K_v V:
//!   ω_max(V) = ω_max V / (n v_full), `vehicle.rotors.max_speed` being the top speed on a full pack.

use serde::{Deserialize, Serialize};

use crate::support::check::{Checker, Limit, Range};

/// The pack (`[vehicle.battery]`); off by default (the rotors then always reach `max_speed`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BatteryParams {
    pub enabled: bool,
    /// Cells in series, n.
    pub cells: f64,
    /// Capacity C (mAh).
    pub capacity_mah: f64,
    /// The pack's internal resistance R (Ω).
    pub internal_resistance: f64,
    /// A full cell's open-circuit voltage (V).
    pub cell_full: f64,
    /// An empty cell's open-circuit voltage (V).
    pub cell_empty: f64,
    /// The drive's efficiency η, shaft power over electrical power.
    pub efficiency: f64,
    /// The state of charge at the start, s(0).
    pub initial_charge: f64,
}

impl Default for BatteryParams {
    fn default() -> Self {
        Self {
            enabled: false,
            cells: 4.0,
            capacity_mah: 5000.0,
            internal_resistance: 0.02,
            cell_full: 4.2,
            cell_empty: 3.3,
            efficiency: 0.7,
            initial_charge: 1.0,
        }
    }
}

impl BatteryParams {
    pub const CELLS: Limit = Limit::new(Range::closed(1.0, 24.0), "");
    pub const CAPACITY: Limit = Limit::new(Range::positive(1e6), "mAh");
    pub const INTERNAL_RESISTANCE: Limit = Limit::new(Range::closed(0.0, 100.0), "Ω");
    pub const CELL_VOLTAGE: Limit = Limit::new(Range::positive(10.0), "V");
    pub const EFFICIENCY: Limit = Limit::new(Range { lo: 0.0, hi: 1.0, lo_open: true, hi_open: false }, "");
    pub const INITIAL_CHARGE: Limit = Limit::new(Range::closed(0.0, 1.0), "");

    /// The ranges of `vehicle.battery.*`, a whole number of cells, and an empty cell below a full one.
    pub fn check(&self, c: &mut Checker, key: &str) {
        c.limit(&format!("{key}.cells"), self.cells, Self::CELLS);
        if self.cells.fract() != 0.0 {
            c.fail(&format!("{key}.cells"), format!("{key}.cells = {} is not a whole number of cells", self.cells));
        }
        c.limit(&format!("{key}.capacity_mah"), self.capacity_mah, Self::CAPACITY);
        c.limit(&format!("{key}.internal_resistance"), self.internal_resistance, Self::INTERNAL_RESISTANCE);
        c.limit(&format!("{key}.cell_full"), self.cell_full, Self::CELL_VOLTAGE);
        c.limit(&format!("{key}.cell_empty"), self.cell_empty, Self::CELL_VOLTAGE);
        if self.cell_empty >= self.cell_full && Self::CELL_VOLTAGE.range.contains(self.cell_full) {
            c.fail(
                &format!("{key}.cell_empty"),
                format!("{key}.cell_empty = {} V is not below {key}.cell_full = {} V", self.cell_empty, self.cell_full),
            );
        }
        c.limit(&format!("{key}.efficiency"), self.efficiency, Self::EFFICIENCY);
        c.limit(&format!("{key}.initial_charge"), self.initial_charge, Self::INITIAL_CHARGE);
    }

    /// The pack's open-circuit voltage E_p at state of charge `s` (V).
    pub fn open_circuit(&self, s: f64) -> f64 {
        self.cells * (self.cell_empty + (self.cell_full - self.cell_empty) * s)
    }

    /// The terminal voltage and current (V, A) while the pack at state of charge `s` delivers the electrical
    /// power `power` (W), or its most where it cannot deliver that much.
    pub fn terminal(&self, s: f64, power: f64) -> (f64, f64) {
        let e = self.open_circuit(s);
        let r = self.internal_resistance;
        let disc = e * e - 4.0 * r * power;
        let v = if disc > 0.0 { 0.5 * (e + disc.sqrt()) } else { 0.5 * e };
        let i = if r > 0.0 { (e - v) / r } else { power / v };
        (v, i)
    }

    /// The electrical power (W) rotors with reaction-torque coefficients `drag` at `speed` (rad/s) draw.
    pub fn power(&self, drag: &[f64], speed: &[f64]) -> f64 {
        drag.iter().zip(speed).map(|(d, w)| d * w * w * w.abs()).sum::<f64>() / self.efficiency
    }

    /// The electrical power (W) `rotors` with reaction-torque coefficients `drag` draw at `speed` (rad/s):
    /// [`BatteryParams::power`], or with a thrust curve d_i σ_i |ωi|, its σ_i = T(ωi)/b not being ωi².
    pub fn rotor_power(&self, drag: &[f64], speed: &[f64], rotors: &super::params::RotorParams, b: f64) -> f64 {
        match rotors.thrust_curve {
            None => self.power(drag, speed),
            Some(_) => {
                let shaft = drag.iter().zip(speed).map(|(d, &w)| d * rotors.thrust_units(w, b) * w.abs());
                shaft.sum::<f64>() / self.efficiency
            }
        }
    }

    /// The fraction of `vehicle.rotors.max_speed` the motors reach at terminal voltage `voltage`.
    pub fn speed_fraction(&self, voltage: f64) -> f64 {
        (voltage / (self.cells * self.cell_full)).min(1.0)
    }

    /// The capacity C (A·s).
    pub fn capacity_coulombs(&self) -> f64 {
        self.capacity_mah * 3.6
    }
}

/// The pack as it is during a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Battery {
    pub params: BatteryParams,
    /// State of charge s.
    pub charge: f64,
    /// Terminal voltage and current of the last step (V, A).
    pub voltage: f64,
    pub current: f64,
}

impl Battery {
    /// A pack at its initial charge, unloaded.
    pub fn new(params: BatteryParams) -> Self {
        let charge = params.initial_charge;
        Self { params, charge, voltage: params.open_circuit(charge), current: 0.0 }
    }

    /// Draws `power` (W) for `dt` seconds: the terminal voltage and current now, then the charge they
    /// leave.
    pub fn draw(&mut self, power: f64, dt: f64) {
        let (v, i) = self.params.terminal(self.charge, power);
        self.voltage = v;
        self.current = i;
        self.charge = (self.charge - i * dt / self.params.capacity_coulombs()).max(0.0);
    }

    /// The fraction of `vehicle.rotors.max_speed` the motors reach now.
    pub fn speed_fraction(&self) -> f64 {
        self.params.speed_fraction(self.voltage)
    }
}
