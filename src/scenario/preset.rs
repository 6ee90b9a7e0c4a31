//! Vehicle presets (`vehicle.preset`): the TOML files of `vehicles/`, built into the binary, each a
//! `[vehicle]` table from a published identification with every value's source in a comment. A scenario
//! that names one flies that vehicle; its own `[vehicle]` keys and every `--set` still win, so a preset is a
//! starting point and any key may be overridden:
//!
//! defaults < preset < the scenario file < `--set`. A `--set vehicle.preset` (or the app's picker) loads
//! the preset at that point: the airframe, rotor and drag keys before it give way to the preset's (the
//! scenario's start, legs, actuation and battery stay), and the `--set`s after it override it.

use toml::{Table, Value};

crate::named_enum! {
    /// A vehicle of `vehicles/` (`vehicle.preset`).
    pub enum Preset {
        /// The paper's quadrotor (its Table 2), quadsim's default vehicle.
        Paper => "paper",
        /// Crazyflie 2.x nano quadrotor (RotorPy's parameters).
        Crazyflie => "crazyflie",
        /// AscTec Hummingbird (RotorPy's parameters).
        Hummingbird => "hummingbird",
        /// PX4's x500 as its Gazebo model has it.
        X500 => "x500",
        /// A 5-inch racing quadrotor (UZH's Agilicious, as Flightmare flies it).
        Racer5 => "racer5",
        /// The AscTec Firefly hexacopter as RotorS models it.
        Firefly => "firefly",
    }
}

impl Preset {
    /// The preset file's text.
    pub fn text(self) -> &'static str {
        match self {
            Self::Paper => include_str!("../../vehicles/paper.toml"),
            Self::Crazyflie => include_str!("../../vehicles/crazyflie.toml"),
            Self::Hummingbird => include_str!("../../vehicles/hummingbird.toml"),
            Self::X500 => include_str!("../../vehicles/x500.toml"),
            Self::Racer5 => include_str!("../../vehicles/racer5.toml"),
            Self::Firefly => include_str!("../../vehicles/firefly.toml"),
        }
    }

    /// The file's `[vehicle]` keys, and its one-line description (the preset's own, not a key).
    fn parsed(self) -> (Table, String) {
        let mut table: Table = self.text().parse().expect("a shipped vehicle preset is valid TOML");
        let description = table.remove("description").and_then(|d| d.as_str().map(str::to_string));
        (table, description.unwrap_or_default())
    }

    /// The file's `[vehicle]` keys.
    pub fn table(self) -> Table {
        self.parsed().0
    }

    /// The file's one-line description.
    pub fn description(self) -> String {
        self.parsed().1
    }
}

/// The `[vehicle]` keys a preset describes: the airframe, its rotors and its drag. The rest (where it
/// starts, its legs, its actuation, its battery, gravity) is the scenario's.
const VEHICLE_KEYS: [&str; 9] = [
    "mass",
    "inertia",
    "arm_length",
    "lift_coefficient",
    "drag_coefficient",
    "frame",
    "rotor_layout",
    "rotors",
    "drag",
];

/// Loads `preset` into the `[vehicle]` table of the scenario table `table`: the keys a preset describes
/// return to their defaults, then the preset's are merged over them (so that one preset's rotor drag or
/// spin-down lag does not stay behind when another is picked), and `vehicle.preset` names it.
pub fn apply(table: &mut Table, preset: Preset) {
    let defaults = super::merge::defaults().get("vehicle").and_then(Value::as_table).cloned().unwrap_or_default();
    let vehicle = table.entry("vehicle").or_insert_with(|| Value::Table(Table::new()));
    if let Value::Table(vehicle) = vehicle {
        for key in VEHICLE_KEYS {
            match defaults.get(key) {
                Some(value) => vehicle.insert(key.to_string(), value.clone()),
                None => vehicle.remove(key),
            };
        }
        super::merge::merge_vehicle(vehicle, preset.table());
        vehicle.insert("preset".into(), Value::String(preset.name().into()));
    }
}

/// The preset `table` (a scenario file's table) names, if it names one; an error message when it names
/// one that does not exist, with the list.
pub fn named(table: &Table) -> Result<Option<Preset>, String> {
    let Some(value) = table.get("vehicle").and_then(Value::as_table).and_then(|v| v.get("preset")) else {
        return Ok(None);
    };
    let names: Vec<&str> = Preset::ALL.iter().map(|p| p.name()).collect();
    match value.as_str().map(Preset::from_name) {
        Some(Some(preset)) => Ok(Some(preset)),
        _ => Err(format!("vehicle.preset = {value} is not a vehicle preset: they are {}", names.join(", "))),
    }
}
