//! The one table of a step's signals: for every quantity a [`StepRecord`] carries to the outside, its
//! recording entity path, its component names, its units, how often it is recorded, its colours, its CSV
//! columns and its getter. The recording's series (`record`), the CSV (`quadsim run --csv`), the app's
//! plots and the report's figures all read this table, so a quantity has one name and one getter
//! everywhere; adding one is a [`StepRecord`] field and one entry of [`SIGNALS`].
//!
//! Values are SI (angles in rad) as the getter returns them; [`Unit::shown`] is what a person reads: the
//! recording, the app and the report show angles in degrees, the CSV keeps radians (its column names say
//! so: `_rad`).

use glam::DVec3;

use super::step::StepRecord;
use crate::model::{MAX_ROTORS, PerRotor};

/// The most components a signal has (a per-rotor one has one per rotor, up to [`MAX_ROTORS`]).
pub const MAX_COMPONENTS: usize = MAX_ROTORS;

/// A signal's components at one record (only the first `names.len()` are meaningful).
pub type Values = [f64; MAX_COMPONENTS];

/// The unit of a component, as the getter returns it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unit {
    M,
    MPerS,
    MPerS2,
    Rad,
    RadPerS,
    RadPerS2,
    /// A squared rotor speed (rad²/s²).
    RadSqPerS2,
    N,
    Nm,
    /// Volts and amperes (the battery).
    V,
    A,
    /// A ratio (rotor effectiveness η).
    One,
}

impl Unit {
    /// The CSV column's suffix (`x_m`, `vx_m_s`, `roll_rad`).
    pub fn csv_suffix(self) -> &'static str {
        match self {
            Unit::M => "_m",
            Unit::MPerS => "_m_s",
            Unit::MPerS2 => "_m_s2",
            Unit::Rad => "_rad",
            Unit::RadPerS => "_rad_s",
            Unit::RadPerS2 => "_rad_s2",
            Unit::RadSqPerS2 => "_rad2_s2",
            Unit::N => "_n",
            Unit::Nm => "_nm",
            Unit::V => "_v",
            Unit::A => "_a",
            Unit::One => "",
        }
    }

    /// The unit a person reads (angles in degrees) and the factor from the getter's value to it.
    pub fn shown(self) -> (&'static str, f64) {
        match self {
            Unit::M => ("m", 1.0),
            Unit::MPerS => ("m/s", 1.0),
            Unit::MPerS2 => ("m/s²", 1.0),
            Unit::Rad => ("deg", 180.0 / std::f64::consts::PI),
            Unit::RadPerS => ("rad/s", 1.0),
            Unit::RadPerS2 => ("rad/s²", 1.0),
            Unit::RadSqPerS2 => ("rad²/s²", 1.0),
            Unit::N => ("N", 1.0),
            Unit::Nm => ("N·m", 1.0),
            Unit::V => ("V", 1.0),
            Unit::A => ("A", 1.0),
            Unit::One => ("", 1.0),
        }
    }
}

/// How often a signal is recorded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rate {
    /// Every step (or at `--rrd-rate`): what chatters or is compared with a truth.
    EveryStep,
    /// Every `record::SLOW_PERIOD`: smooth states, references and true disturbances.
    Smooth,
    /// At a sensor's own sample times (the getter has a value only then); not in the CSV.
    Samples,
}

/// When a run's recording holds a signal at all (the CSV holds every signal with columns, always).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Presence {
    Always,
    /// The controller has a position-loop observer.
    PositionObserver,
    /// The controller has an attitude-loop observer.
    AttitudeObserver,
    /// The scenario has sensors (their samples).
    Sensing,
    /// The scenario has sensors and the estimator's belief is recorded.
    Belief,
    /// The run has a world (wind, drag, a fault, the ground), from the first step it shows.
    World,
    /// The vehicle flies real rotors (`vehicle.actuation = "rotors"`): with the ideal wrench no rotor
    /// speed made the thrust, and the command is what acted.
    Rotors,
    /// The vehicle flies on a battery (`vehicle.battery.enabled`).
    Battery,
    /// Never: the CSV's only (the velocity and body rate, which the recording's 3D pose and the errors
    /// show, and which would take the paper run's recording past its 25 MB budget).
    Never,
}

/// One signal.
#[derive(Clone, Copy)]
pub struct Signal {
    /// The recording's entity path, relative to a run's prefix; also the signal's name in the tables.
    pub path: &'static str,
    /// The components' names, as the recording, the app's legends and the report read them.
    pub names: &'static [&'static str],
    /// Each component's unit (the getter's, SI).
    pub units: &'static [Unit],
    /// The CSV's column names without their unit suffix; empty: not in the CSV.
    pub csv: &'static [&'static str],
    pub rate: Rate,
    pub presence: Presence,
    /// One colour per component.
    pub colors: &'static [[u8; 3]],
    /// One component per rotor: `names` has [`MAX_ROTORS`], and a run has the vehicle's rotor count of them.
    pub per_rotor: bool,
    /// The components at a record (SI), or None where the signal has no value (a sensor between samples).
    pub get: fn(&StepRecord) -> Option<Values>,
}

impl std::fmt::Debug for Signal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.path)
    }
}

impl PartialEq for Signal {
    fn eq(&self, other: &Self) -> bool {
        self.path == other.path
    }
}

impl Signal {
    /// How many components in a run of a vehicle with `rotors` rotors.
    pub fn len(&self, rotors: usize) -> usize {
        if self.per_rotor { rotors.min(self.names.len()) } else { self.names.len() }
    }

    /// The signal called `path`.
    pub fn find(path: &str) -> Option<&'static Signal> {
        SIGNALS.iter().find(|s| s.path == path)
    }

    /// Component `i`'s name for a plot's legend ([`legible`]).
    pub fn label(&self, i: usize) -> String {
        legible(self.names[i])
    }

    /// The components at `r` as a person reads them (angles in degrees), or None.
    pub fn shown(&self, r: &StepRecord) -> Option<Values> {
        let mut v = (self.get)(r)?;
        for (x, unit) in v.iter_mut().zip(self.units) {
            *x *= unit.shown().1;
        }
        Some(v)
    }

    /// Component `i` at `r` as a person reads it; NaN where the signal has no value.
    pub fn shown_component(&self, r: &StepRecord, i: usize) -> f64 {
        (self.get)(r).map_or(f64::NAN, |v| v[i] * self.units[i].shown().1)
    }

    /// The unit a person reads for the whole signal: the components' one unit, or theirs joined by " | "
    /// (the sliding surfaces: m/s | rad/s).
    pub fn shown_unit(&self) -> String {
        let mut units: Vec<&str> = self.units.iter().map(|u| u.shown().0).collect();
        units.dedup();
        units.join(" | ")
    }

    /// The CSV's column names of this signal for a vehicle with `rotors` rotors, unit suffix included.
    pub fn csv_columns(&self, rotors: usize) -> impl Iterator<Item = String> + '_ {
        let n = self.len(rotors);
        self.csv.iter().zip(self.units).take(n).map(|(name, unit)| format!("{name}{}", unit.csv_suffix()))
    }
}

/// A name as a plot can draw it: the app's fonts have no combining marks, and the figures' places them on
/// the wrong letter, so d̂x, p̂_x and φ̂ read d_hat_x, p_hat_x and φ_hat there, and η̈_φ reads η''_φ.
pub fn legible(name: &str) -> String {
    let mut out = String::with_capacity(name.len() + 8);
    let mut chars = name.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\u{302}' => {
                out.push_str("_hat");
                if chars.peek().is_some_and(|n| n.is_alphanumeric()) {
                    out.push('_');
                }
            }
            '\u{308}' => out.push_str("''"),
            c => out.push(c),
        }
    }
    out
}

/// Every CSV column of a run of a vehicle with `rotors` rotors: `t_s`, then every signal's that has
/// columns, in the table's order.
pub fn csv_header(rotors: usize) -> Vec<String> {
    std::iter::once("t_s".to_string()).chain(SIGNALS.iter().flat_map(|s| s.csv_columns(rotors))).collect()
}

fn v3(v: DVec3) -> Values {
    [v.x, v.y, v.z, 0.0, 0.0, 0.0, 0.0, 0.0]
}

fn v4(v: [f64; 4]) -> Values {
    [v[0], v[1], v[2], v[3], 0.0, 0.0, 0.0, 0.0]
}

fn v6(a: DVec3, b: DVec3) -> Values {
    [a.x, a.y, a.z, b.x, b.y, b.z, 0.0, 0.0]
}

fn one(x: f64) -> Values {
    [x, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
}

/// A per-rotor quantity as a signal's components (the table's `MAX_COMPONENTS` is `MAX_ROTORS`).
fn rotors(v: PerRotor) -> Values {
    v
}

/// The position observer's estimate, zero without one (the recording then has no such series).
fn position_estimate(r: &StepRecord) -> crate::control::Estimate {
    r.control.position_estimate.unwrap_or_default()
}

fn attitude_estimate(r: &StepRecord) -> crate::control::Estimate {
    r.control.attitude_estimate.unwrap_or_default()
}

const XYZ: [[u8; 3]; 3] = [[230, 70, 60], [70, 180, 70], [60, 110, 230]];
const XYZ_LIGHT: [[u8; 3]; 3] = [[245, 160, 150], [160, 220, 160], [150, 180, 245]];
const XYZ_DARK: [[u8; 3]; 3] = [[140, 30, 25], [30, 100, 30], [25, 50, 140]];
const SURFACES: [[u8; 3]; 6] =
    [[230, 70, 60], [70, 180, 70], [60, 110, 230], [140, 30, 25], [30, 100, 30], [25, 50, 140]];
const ROTORS: [[u8; 3]; MAX_ROTORS] = [
    [230, 70, 60],
    [70, 180, 70],
    [60, 110, 230],
    [200, 160, 40],
    [160, 70, 200],
    [40, 170, 180],
    [120, 120, 120],
    [230, 130, 40],
];
/// u1..u4 drawn as the first four rotors are.
const COMMANDS: [[u8; 3]; 4] = [ROTORS[0], ROTORS[1], ROTORS[2], ROTORS[3]];

const M3: [Unit; 3] = [Unit::M; 3];
const MPS3: [Unit; 3] = [Unit::MPerS; 3];
const RAD3: [Unit; 3] = [Unit::Rad; 3];
const RADPS3: [Unit; 3] = [Unit::RadPerS; 3];
const RADPS2_3: [Unit; 3] = [Unit::RadPerS2; 3];
const N3: [Unit; 3] = [Unit::N; 3];
const NM3: [Unit; 3] = [Unit::Nm; 3];
const SURFACE_UNITS: [Unit; 6] = [Unit::MPerS, Unit::MPerS, Unit::MPerS, Unit::RadPerS, Unit::RadPerS, Unit::RadPerS];
const XYZ_NAMES: [&str; 3] = ["x", "y", "z"];
const EULER_NAMES: [&str; 3] = ["φ", "θ", "ψ"];

/// An entry, three lines: `path, names, units, csv columns,` / `rate, presence, colours,` / the getter.
macro_rules! signal {
    ($path:expr, $names:expr, $units:expr, $csv:expr, $rate:ident, $presence:ident, $colors:expr, $get:expr) => {
        Signal {
            path: $path,
            names: &$names,
            units: &$units,
            csv: &$csv,
            rate: Rate::$rate,
            presence: Presence::$presence,
            colors: &$colors,
            per_rotor: false,
            get: $get,
        }
    };
}

/// An entry with one component per rotor: `path, names, unit, csv columns,` / `rate, presence,` / the
/// getter of the per-rotor array.
macro_rules! rotor_signal {
    ($path:expr, $names:expr, $unit:expr, $csv:expr, $rate:ident, $presence:ident, $get:expr) => {
        Signal {
            path: $path,
            names: &$names,
            units: &[$unit; MAX_ROTORS],
            csv: &$csv,
            rate: Rate::$rate,
            presence: Presence::$presence,
            colors: &ROTORS,
            per_rotor: true,
            get: $get,
        }
    };
}

pub const POSITION: Signal = signal! {
    "position/actual", XYZ_NAMES, M3, ["x", "y", "z"],
    Smooth, Always, XYZ,
    |r| Some(v3(r.state.position))
};
pub const VELOCITY: Signal = signal! {
    "velocity/actual", ["v_x", "v_y", "v_z"], MPS3, ["vx", "vy", "vz"],
    Smooth, Never, XYZ,
    |r| Some(v3(r.state.velocity))
};
pub const ATTITUDE: Signal = signal! {
    "attitude/actual", EULER_NAMES, RAD3, ["roll", "pitch", "yaw"],
    Smooth, Always, XYZ,
    |r| Some(v3(r.attitude))
};
pub const BODY_RATE: Signal = signal! {
    "body_rate/actual", ["p", "q", "r"], RADPS3, ["p", "q", "r"],
    Smooth, Never, XYZ,
    |r| Some(v3(r.state.body_rate))
};
pub const POSITION_DESIRED: Signal = signal! {
    "position/desired", ["x_d", "y_d", "z_d"], M3, ["x_d", "y_d", "z_d"],
    Smooth, Always, XYZ_LIGHT,
    |r| Some(v3(r.reference.position))
};
pub const ATTITUDE_DESIRED: Signal = signal! {
    "attitude/desired", ["φ_d", "θ_d", "ψ_d"], RAD3, ["roll_d", "pitch_d", "yaw_d"],
    Smooth, Always, XYZ_LIGHT,
    |r| Some(v3(r.control.attitude_desired))
};
/// The thrust and torques that acted on the vehicle: what the rotors made (eq. 3 of their speeds, each
/// rotor's own coefficients, the ground effect), or with the ideal wrench the command in effect (after a
/// latency; through the plant's rotor coefficients when errors or faults make them differ).
pub const THRUST: Signal = signal! {
    "control/thrust", ["u1"], [Unit::N], ["u1"],
    EveryStep, Always, [[200, 120, 40]],
    |r| Some(one(r.applied[0]))
};
pub const TORQUE: Signal = signal! {
    "control/torque", ["u2", "u3", "u4"], NM3, ["u2", "u3", "u4"],
    EveryStep, Always, XYZ,
    |r| Some(v3(DVec3::new(r.applied[1], r.applied[2], r.applied[3])))
};
/// The rotor speeds that made the thrust and torques; none with the ideal wrench.
pub const ROTOR_SPEED: Signal = rotor_signal! {
    "rotors/speed", ["ω1", "ω2", "ω3", "ω4", "ω5", "ω6", "ω7", "ω8"], Unit::RadPerS,
    ["w1", "w2", "w3", "w4", "w5", "w6", "w7", "w8"], EveryStep, Rotors,
    |r| r.rotor_speed.map(rotors)
};
/// What the controller asked for, u1..u4 of its last control step (what acted differs where the rotors
/// saturated, lag, or a latency delays it).
pub const COMMAND: Signal = signal! {
    "control/command", ["u1_cmd", "u2_cmd", "u3_cmd", "u4_cmd"], [Unit::N, Unit::Nm, Unit::Nm, Unit::Nm],
    ["u1_cmd", "u2_cmd", "u3_cmd", "u4_cmd"],
    EveryStep, Rotors, COMMANDS,
    |r| Some(v4(r.control.u))
};
/// The squared rotor speeds the command in effect needs, B⁺ u: negative where a rotor would have to spin
/// backwards, above ω_max² where it cannot spin that fast.
pub const ROTOR_DEMAND: Signal = rotor_signal! {
    "rotors/demand", ["ω1²", "ω2²", "ω3²", "ω4²", "ω5²", "ω6²", "ω7²", "ω8²"], Unit::RadSqPerS2,
    ["w1_sq", "w2_sq", "w3_sq", "w4_sq", "w5_sq", "w6_sq", "w7_sq", "w8_sq"], EveryStep, Never,
    |r| Some(rotors(r.rotor_demand))
};
pub const FORCE_TRUE: Signal = signal! {
    "disturbance/force/true", ["d_fx", "d_fy", "d_fz"], N3, ["dfx", "dfy", "dfz"],
    Smooth, Always, XYZ_LIGHT,
    |r| Some(v3(r.force_disturbance))
};
/// The total disturbance of the position observer's model (injected + unmodelled).
pub const FORCE_TOTAL: Signal = signal! {
    "disturbance/force/total", ["d_x total", "d_y total", "d_z total"], N3, ["dfx_total", "dfy_total", "dfz_total"],
    Smooth, Always, XYZ_DARK,
    |r| Some(v3(r.force_disturbance_total))
};
pub const FORCE_ESTIMATED: Signal = signal! {
    "disturbance/force/estimated", ["d̂x", "d̂y", "d̂z"], N3, ["dfx_hat", "dfy_hat", "dfz_hat"],
    EveryStep, PositionObserver, XYZ,
    |r| Some(v3(position_estimate(r).disturbance))
};
pub const FORCE_COMPENSATED: Signal = signal! {
    "disturbance/force/compensated", ["d̂x + k m e_o", "d̂y + k m e_o", "d̂z + k m e_o"], N3,
    ["dfx_comp", "dfy_comp", "dfz_comp"], EveryStep, PositionObserver, XYZ_DARK,
    |r| Some(v3(position_estimate(r).compensated_disturbance))
};
pub const TORQUE_DISTURBANCE: Signal = signal! {
    "disturbance/torque/true", ["d_τx", "d_τy", "d_τz"], NM3, ["dtx", "dty", "dtz"],
    Smooth, Never, XYZ_LIGHT,
    |r| Some(v3(r.torque_disturbance))
};
pub const ATTITUDE_DISTURBANCE_TRUE: Signal = signal! {
    "disturbance/attitude/true", ["D_φ (eq. 46)", "D_θ (eq. 46)", "D_ψ (eq. 46)"], RADPS2_3,
    ["D_roll", "D_pitch", "D_yaw"], Smooth, Always, XYZ_LIGHT,
    |r| Some(v3(r.attitude_disturbance))
};
pub const ATTITUDE_DISTURBANCE_ESTIMATED: Signal = signal! {
    "disturbance/attitude/estimated", ["D̂_φ", "D̂_θ", "D̂_ψ"], RADPS2_3,
    ["D_roll_hat", "D_pitch_hat", "D_yaw_hat"], EveryStep, AttitudeObserver, XYZ,
    |r| Some(v3(attitude_estimate(r).disturbance))
};
/// (s_x, s_y, s_z) in m/s, then (s_φ, s_θ, s_ψ) in rad/s.
pub const SLIDING_SURFACES: Signal = signal! {
    "sliding/surfaces", ["s_x", "s_y", "s_z", "s_φ", "s_θ", "s_ψ"], SURFACE_UNITS,
    ["s_x", "s_y", "s_z", "s_roll", "s_pitch", "s_yaw"], EveryStep, Always, SURFACES,
    |r| Some(v6(r.control.position_surface, r.control.attitude_surface))
};
/// The belief the controller flew on: the estimator's, or the truth with the ideal estimator (in the
/// recording only with sensing).
pub const BELIEF_POSITION: Signal = signal! {
    "estimate/position", ["p̂_x", "p̂_y", "p̂_z"], M3, ["x_hat", "y_hat", "z_hat"],
    Smooth, Belief, XYZ_DARK,
    |r| Some(v3(r.believed().position))
};
pub const BELIEF_VELOCITY: Signal = signal! {
    "estimate/velocity", ["v̂_x", "v̂_y", "v̂_z"], MPS3, ["vx_hat", "vy_hat", "vz_hat"],
    Smooth, Belief, XYZ_DARK,
    |r| Some(v3(r.believed().velocity))
};
pub const BELIEF_ATTITUDE: Signal = signal! {
    "estimate/attitude", ["φ̂", "θ̂", "ψ̂"], RAD3, ["roll_hat", "pitch_hat", "yaw_hat"],
    Smooth, Belief, XYZ_DARK,
    |r| Some(v3(r.believed().attitude))
};
pub const BELIEF_BODY_RATE: Signal = signal! {
    "estimate/body_rate", ["p̂", "q̂", "r̂"], RADPS3, ["p_hat", "q_hat", "r_hat"],
    Smooth, Never, XYZ_DARK,
    |r| Some(v3(r.believed().body_rate))
};
// The columns above are the CSV's first 66 (with t_s), in their order since the CSV began; what follows
// was only in the recording before the table, and is appended to the CSV.
pub const POSITION_ERROR: Signal = signal! {
    "position/error", XYZ_NAMES, M3, ["e_x", "e_y", "e_z"],
    EveryStep, Always, XYZ,
    |r| Some(v3(r.position_error()))
};
pub const ATTITUDE_ERROR: Signal = signal! {
    "attitude/error", EULER_NAMES, RAD3, ["e_roll", "e_pitch", "e_yaw"],
    EveryStep, Always, XYZ,
    |r| Some(v3(r.attitude_error()))
};
/// The position observer's estimate of the position (x̂ of eqs. 34–35).
pub const ESTIMATED_POSITION: Signal = signal! {
    "estimation/position", ["x̂", "ŷ", "ẑ"], M3, ["x_eso", "y_eso", "z_eso"],
    Smooth, PositionObserver, XYZ_DARK,
    |r| Some(v3(position_estimate(r).value))
};
pub const ESTIMATED_ATTITUDE: Signal = signal! {
    "estimation/attitude", ["φ̂", "θ̂", "ψ̂"], RAD3, ["roll_eso", "pitch_eso", "yaw_eso"],
    Smooth, AttitudeObserver, XYZ_DARK,
    |r| Some(v3(attitude_estimate(r).value))
};
pub const GYROSCOPIC_TORQUE: Signal = signal! {
    "gyroscopic/torque", XYZ_NAMES, NM3, ["gyro_torque_x", "gyro_torque_y", "gyro_torque_z"],
    Smooth, Always, XYZ,
    |r| Some(v3(r.gyroscopic_torque))
};
pub const ATTITUDE_DISTURBANCE_KINEMATIC: Signal = signal! {
    "disturbance/attitude/kinematic", ["η̈_φ − u/I", "η̈_θ − u/I", "η̈_ψ − u/I"], RADPS2_3,
    ["D_roll_kinematic", "D_pitch_kinematic", "D_yaw_kinematic"], Smooth, Always, XYZ_DARK,
    |r| Some(v3(r.attitude_disturbance_kinematic))
};
/// The belief − the truth (with sensing).
pub const BELIEF_ERROR_POSITION: Signal = signal! {
    "estimate/error/position", ["p̂_x − x", "p̂_y − y", "p̂_z − z"], M3, ["x_hat_err", "y_hat_err", "z_hat_err"],
    EveryStep, Belief, XYZ,
    |r| Some(v3(r.estimation_error().0))
};
pub const BELIEF_ERROR_VELOCITY: Signal = signal! {
    "estimate/error/velocity", ["v̂_x − v_x", "v̂_y − v_y", "v̂_z − v_z"], MPS3,
    ["vx_hat_err", "vy_hat_err", "vz_hat_err"], EveryStep, Belief, XYZ,
    |r| Some(v3(r.estimation_error().1))
};
pub const BELIEF_ERROR_ATTITUDE: Signal = signal! {
    "estimate/error/attitude", ["φ̂ − φ", "θ̂ − θ", "ψ̂ − ψ"], RAD3,
    ["roll_hat_err", "pitch_hat_err", "yaw_hat_err"], EveryStep, Belief, XYZ,
    |r| Some(v3(r.estimation_error().2))
};
/// The air's velocity (inertial).
pub const AIR_VELOCITY: Signal = signal! {
    "air/velocity", ["w_x", "w_y", "w_z"], MPS3, ["wind_x", "wind_y", "wind_z"],
    Smooth, World, XYZ,
    |r| Some(v3(r.wind))
};
/// The airframe drag (inertial).
pub const DRAG_FORCE: Signal = signal! {
    "air/drag", ["drag_x", "drag_y", "drag_z"], N3, ["drag_x", "drag_y", "drag_z"],
    Smooth, World, XYZ,
    |r| { Some(v3(r.drag_force)) }
};
/// Each rotor's effectiveness η (1 healthy, 0 stopped).
pub const ROTOR_EFFECTIVENESS: Signal = rotor_signal! {
    "rotors/effectiveness", ["η1", "η2", "η3", "η4", "η5", "η6", "η7", "η8"], Unit::One,
    ["eta1", "eta2", "eta3", "eta4", "eta5", "eta6", "eta7", "eta8"], Smooth, World,
    |r| Some(rotors(r.rotor_effectiveness))
};
/// The ground's force on the vehicle (inertial).
pub const CONTACT_FORCE: Signal = signal! {
    "ground/contact", ["contact_x", "contact_y", "contact_z"], N3, ["contact_x", "contact_y", "contact_z"],
    Smooth, World, XYZ,
    |r| Some(v3(r.contact_force))
};
/// The battery: terminal voltage, current and state of charge.
pub const BATTERY: Signal = signal! {
    "battery", ["voltage", "current", "charge"], [Unit::V, Unit::A, Unit::One],
    ["battery_voltage", "battery_current", "battery_charge"],
    Smooth, Battery, [[200, 160, 40], [230, 70, 60], [70, 180, 70]],
    |r| r.battery.map(|b| [b.voltage, b.current, b.charge, 0.0, 0.0, 0.0, 0.0, 0.0])
};
/// Sensor samples at their own sample times: gyro (body), accelerometer (specific force, body), position
/// and velocity fixes as sampled, heading.
pub const SENSOR_GYRO: Signal = signal! {
    "sensors/gyro", ["gyro_x", "gyro_y", "gyro_z"], RADPS3, [],
    Samples, Sensing, XYZ,
    |r| r.samples.gyro.map(v3)
};
pub const SENSOR_ACCEL: Signal = signal! {
    "sensors/accel", ["accel_x", "accel_y", "accel_z"], [Unit::MPerS2; 3], [],
    Samples, Sensing, XYZ,
    |r| r.samples.accel.map(v3)
};
pub const SENSOR_POSITION: Signal = signal! {
    "sensors/position", ["fix_x", "fix_y", "fix_z"], M3, [],
    Samples, Sensing, XYZ_LIGHT,
    |r| r.samples.position.map(v3)
};
pub const SENSOR_VELOCITY: Signal = signal! {
    "sensors/velocity", ["fix_vx", "fix_vy", "fix_vz"], MPS3, [],
    Samples, Sensing, XYZ_LIGHT,
    |r| r.samples.velocity.map(v3)
};
pub const SENSOR_HEADING: Signal = signal! {
    "sensors/heading", ["heading"], [Unit::Rad], [],
    Samples, Sensing, [[40, 40, 200]],
    |r| r.samples.heading.map(one)
};

/// Every signal: the CSV's columns in this order.
pub const SIGNALS: &[Signal] = &[
    POSITION,
    VELOCITY,
    ATTITUDE,
    BODY_RATE,
    POSITION_DESIRED,
    ATTITUDE_DESIRED,
    THRUST,
    TORQUE,
    ROTOR_SPEED,
    FORCE_TRUE,
    FORCE_TOTAL,
    FORCE_ESTIMATED,
    FORCE_COMPENSATED,
    TORQUE_DISTURBANCE,
    ATTITUDE_DISTURBANCE_TRUE,
    ATTITUDE_DISTURBANCE_ESTIMATED,
    SLIDING_SURFACES,
    BELIEF_POSITION,
    BELIEF_VELOCITY,
    BELIEF_ATTITUDE,
    BELIEF_BODY_RATE,
    POSITION_ERROR,
    ATTITUDE_ERROR,
    ESTIMATED_POSITION,
    ESTIMATED_ATTITUDE,
    GYROSCOPIC_TORQUE,
    ATTITUDE_DISTURBANCE_KINEMATIC,
    BELIEF_ERROR_POSITION,
    BELIEF_ERROR_VELOCITY,
    BELIEF_ERROR_ATTITUDE,
    AIR_VELOCITY,
    DRAG_FORCE,
    ROTOR_EFFECTIVENESS,
    CONTACT_FORCE,
    COMMAND,
    ROTOR_DEMAND,
    BATTERY,
    SENSOR_GYRO,
    SENSOR_ACCEL,
    SENSOR_POSITION,
    SENSOR_VELOCITY,
    SENSOR_HEADING,
];

/// The table as Markdown, one row per signal: the reference of the recording's series and the CSV's
/// columns (the README holds it verbatim; a test compares).
pub fn markdown() -> String {
    let mut out =
        String::from("| entity | components (unit) | CSV columns | rate | recorded |\n|---|---|---|---|---|\n");
    for s in SIGNALS {
        let components = if s.per_rotor {
            format!("{}, {}, … one per rotor ({})", s.names[0], s.names[1], s.shown_unit())
        } else {
            format!("{} ({})", s.names.join(", "), s.shown_unit())
        };
        let columns: Vec<String> = s.csv_columns(MAX_ROTORS).collect();
        let csv = match columns.as_slice() {
            [] => "—".to_string(),
            [one] => format!("`{one}`"),
            [first, second, ..] if s.per_rotor => format!("`{first}`, `{second}`, … one per rotor"),
            [first, .., last] => format!("`{first}` … `{last}`"),
        };
        let rate = match s.rate {
            _ if s.presence == Presence::Never => "—",
            Rate::EveryStep => "every step",
            Rate::Smooth => "100 Hz",
            Rate::Samples => "at the sensor's sample times",
        };
        let presence = match s.presence {
            Presence::Always => "always",
            Presence::PositionObserver => "with a position observer",
            Presence::AttitudeObserver => "with an attitude observer",
            Presence::Sensing => "with sensors, an estimator or a control latency",
            Presence::Belief => "the same, with an estimator other than `ideal`",
            Presence::World => {
                "from t = 0 with wind, drag, faults, rotor errors or a ground, else from the first chunk where one acts"
            }
            Presence::Rotors => "with real rotors (`vehicle.actuation = \"rotors\"`, the default)",
            Presence::Battery => "with a battery (`vehicle.battery.enabled`)",
            Presence::Never => "no: the CSV's only",
        };
        out += &format!("| `{}` | {components} | {csv} | {rate} | {presence} |\n", s.path);
    }
    out
}
