//! The Rust export of the cascade's kinds: a `no_std` crate with no dependencies (`rust/lib.rs`, the law in
//! quadsim's order of operations, with the scenario's constants), and a test that replays `replay.csv`
//! through it (`rust/check.rs`). The constants come from [`Wiring`], as the C export's do.

use std::fmt::Write;

use anyhow::Result;
use glam::DVec3;

use super::{Wiring, literal, replay};
use crate::control::Switching;
use crate::control::command_filter::CommandDerivatives;
use crate::control::observer::EsoCoefficients;

const LIB: &str = include_str!("rust/lib.rs");
const CHECK: &str = include_str!("rust/check.rs");

fn array(v: DVec3) -> Result<String> {
    Ok(format!("[{}, {}, {}]", literal(v.x)?, literal(v.y)?, literal(v.z)?))
}

fn observer(name: &str, k: Option<&(EsoCoefficients, DVec3)>) -> Result<String> {
    let zero = (
        EsoCoefficients { f01: 0.0, f02: 0.0, f12: 0.0, g0: 0.0, g1: 0.0, l: [DVec3::ZERO; 3], disturbance_scale: 0.0 },
        DVec3::ZERO,
    );
    let (k, gain) = k.unwrap_or(&zero);
    let rows: Vec<String> = k.l.iter().map(|row| array(*row)).collect::<Result<_>>()?;
    Ok(format!(
        "const {name}: ObserverGains = ObserverGains {{\n    f01: {},\n    f02: {},\n    f12: {},\n    g0: {},\n    \
         g1: {},\n    l: [{}],\n    disturbance_scale: {},\n    innovation_gain: {},\n}};\n",
        literal(k.f01)?,
        literal(k.f02)?,
        literal(k.f12)?,
        literal(k.g0)?,
        literal(k.g1)?,
        rows.join(", "),
        literal(k.disturbance_scale)?,
        array(*gain)?,
    ))
}

/// The files of the Rust export, by path.
pub fn files(wiring: &Wiring, origin: &str) -> Result<Vec<(String, String)>> {
    let p = &wiring.params;
    let has_observers = wiring.observers.is_some();
    let mut k = String::new();
    writeln!(k, "/// The controller this crate is.\npub const KIND: &str = \"{}\";", p.kind)?;
    writeln!(
        k,
        "/// Call [`Controller::step`] this often (s).\npub const CONTROL_PERIOD: f64 = {};",
        literal(wiring.h)?
    )?;
    writeln!(k, "/// Sliding-mode laws (else PID).\nconst SLIDING_MODE: bool = {};", wiring.sliding)?;
    writeln!(k, "/// Extended state observers compensate the disturbance.\nconst OBSERVERS: bool = {has_observers};")?;
    let from_observer = wiring.velocity_from_observer;
    writeln!(k, "/// The laws use the observers' rates.\nconst VELOCITY_FROM_OBSERVER: bool = {from_observer};")?;
    let commanded = wiring.xy_input_commanded;
    writeln!(
        k,
        "/// The x/y observers take u_v, not the realised acceleration.\nconst XY_INPUT_COMMANDED: bool = {commanded};"
    )?;
    let derivatives = match wiring.filter.mode {
        CommandDerivatives::Filter => "Filter",
        CommandDerivatives::None => "None",
        CommandDerivatives::Difference => "Difference",
    };
    writeln!(
        k,
        "/// Where roll and pitch commands get their derivatives.\nconst DERIVATIVES: Derivatives = Derivatives::{derivatives};\n"
    )?;
    let model = &wiring.model;
    writeln!(k, "/// The vehicle the controller believes in: m (kg), g (m/s²), I (kg·m²).")?;
    writeln!(k, "const MASS: f64 = {};\nconst GRAVITY: f64 = {};", literal(model.mass)?, literal(model.gravity)?)?;
    writeln!(k, "const INERTIA: [f64; 3] = {};", array(model.inertia)?)?;
    writeln!(k, "/// The roll and pitch command limit (rad).\nconst MAX_TILT: f64 = {};\n", literal(wiring.max_tilt)?)?;
    for (name, law) in [("POSITION_LAW", &wiring.position), ("ATTITUDE_LAW", &wiring.attitude)] {
        let switching = match law.switching {
            Switching::Sign => "Sign",
            Switching::Sat => "Sat",
            Switching::Tanh => "Tanh",
        };
        writeln!(
            k,
            "const {name}: LawGains = LawGains {{\n    c: {},\n    k_s: {},\n    switching: Switching::{switching},\n    \
             boundary_layer: {},\n    kp: {},\n    ki: {},\n    kd: {},\n}};\n",
            array(law.c)?,
            array(law.k_s)?,
            literal(law.boundary_layer)?,
            array(law.kp)?,
            array(law.ki)?,
            array(law.kd)?,
        )?;
    }
    let observers = wiring.observers.as_ref();
    k += &observer("POSITION_OBSERVER", observers.map(|o| &o.0))?;
    k += &observer("ATTITUDE_OBSERVER", observers.map(|o| &o.1))?;
    let f = &wiring.filter;
    writeln!(
        k,
        "\nconst FILTER: FilterGains = FilterGains {{\n    omega: {},\n    zeta: {},\n    phi: [[{}, {}], [{}, {}]],\n    \
         gamma: [{}, {}],\n    h: {},\n    smoothing: {},\n}};",
        literal(f.omega)?,
        literal(f.zeta)?,
        literal(f.phi[0][0])?,
        literal(f.phi[0][1])?,
        literal(f.phi[1][0])?,
        literal(f.phi[1][1])?,
        literal(f.gamma[0])?,
        literal(f.gamma[1])?,
        literal(f.h)?,
        literal(f.smoothing)?,
    )?;
    let origin_line = origin.replace('\n', " ");
    let fill = |template: &str| {
        template
            .replace("@ORIGIN@", &origin_line)
            .replace("@CONSTANTS@", k.trim_end())
            .replace("@COLUMN_COUNT@", &replay::COLUMNS.len().to_string())
    };
    let manifest = format!(
        "# {origin_line}\n[package]\nname = \"quadsim_controller\"\nversion = \"0.1.0\"\nedition = \"2021\"\n\
         publish = false\n\n[lib]\npath = \"src/lib.rs\"\n\n[[test]]\nname = \"check\"\npath = \"tests/check.rs\"\n\n\
         [workspace]\n"
    );
    Ok(vec![("Cargo.toml".into(), manifest), ("src/lib.rs".into(), fill(LIB)), ("tests/check.rs".into(), fill(CHECK))])
}
