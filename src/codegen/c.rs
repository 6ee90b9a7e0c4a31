//! The C export of the cascade's kinds: the fixed law (`c/quadsim_controller.c`, written in quadsim's order
//! of operations) with the scenario's constants, a configuration header that selects the kind's parts at
//! compile time, the interface header, and `check.c`.
//!
//! Every constant is taken from the objects the built-in controller is made of (the observers' discrete
//! update, the command filter's transition), not recomputed here, and written in Rust's shortest round-trip
//! form so that the C compiler reads the same double.

use std::fmt::Write;

use anyhow::Result;
use glam::DVec3;

use super::{Wiring, literal as num, replay};
use crate::control::Switching;
use crate::control::command_filter::CommandDerivatives;
use crate::control::observer::EsoCoefficients;

const HEADER: &str = include_str!("c/quadsim_controller.h");
const SOURCE: &str = include_str!("c/quadsim_controller.c");
const CHECK: &str = include_str!("c/check.c");

fn vec3(v: DVec3) -> Result<String> {
    Ok(format!("{{{}, {}, {}}}", num(v.x)?, num(v.y)?, num(v.z)?))
}

fn switching(s: Switching) -> &'static str {
    match s {
        Switching::Sign => "QS_SIGN",
        Switching::Sat => "QS_SAT",
        Switching::Tanh => "QS_TANH",
    }
}

fn observer(name: &str, k: &EsoCoefficients, innovation_gain: DVec3, what: &str) -> Result<String> {
    let rows: Vec<String> = k.l.iter().map(|row| vec3(*row)).collect::<Result<_>>()?;
    Ok(format!(
        "/* The {what} observer (exact zero-order-hold update of the third-order ESO). */\n\
         static const qs_observer_gains {name} = {{\n    {}, {}, {}, {}, {},\n    {{{}}},\n    {},\n    {},\n}};\n",
        num(k.f01)?,
        num(k.f02)?,
        num(k.f12)?,
        num(k.g0)?,
        num(k.g1)?,
        rows.join(", "),
        num(k.disturbance_scale)?,
        vec3(innovation_gain)?,
    ))
}

/// The files of the C export, by name.
pub fn files(wiring: &Wiring, origin: &str) -> Result<Vec<(String, String)>> {
    let p = &wiring.params;
    let derivatives = match wiring.filter.mode {
        CommandDerivatives::Filter => "QS_DERIVATIVES_FILTER",
        CommandDerivatives::None => "QS_DERIVATIVES_NONE",
        CommandDerivatives::Difference => "QS_DERIVATIVES_DIFFERENCE",
    };
    let flag = |b: bool| if b { 1 } else { 0 };
    let config = format!(
        "/* quadsim_config.h: what the exported controller is made of.\n * {origin}\n */\n\
         #ifndef QUADSIM_CONFIG_H\n#define QUADSIM_CONFIG_H\n\n\
         #define QS_KIND \"{kind}\"\n\
         #define QS_CONTROL_PERIOD {h} /* s: call qs_step this often */\n\n\
         /* Switching functions and command-derivative modes. */\n\
         #define QS_SIGN 0\n#define QS_SAT 1\n#define QS_TANH 2\n\
         #define QS_DERIVATIVES_FILTER 0\n#define QS_DERIVATIVES_NONE 1\n#define QS_DERIVATIVES_DIFFERENCE 2\n\n\
         #define QS_SLIDING_MODE {sliding} /* 1: sliding-mode laws; 0: PID laws */\n\
         #define QS_OBSERVERS {observers} /* extended state observers compensate the disturbance */\n\
         #define QS_VELOCITY_FROM_OBSERVER {from_observer} /* the laws use the observers' rates */\n\
         #define QS_XY_INPUT_COMMANDED {commanded} /* the x/y observers take u_v, not the realised acceleration */\n\
         #define QS_DERIVATIVES {derivatives} /* where roll and pitch commands get their derivatives */\n\n\
         #endif\n",
        kind = p.kind,
        h = num(wiring.h)?,
        sliding = flag(wiring.sliding),
        observers = flag(wiring.observers.is_some()),
        from_observer = flag(wiring.velocity_from_observer),
        commanded = flag(wiring.xy_input_commanded),
    );

    let mut constants = String::new();
    let model = &wiring.model;
    writeln!(constants, "/* The vehicle the controller believes in. */")?;
    writeln!(constants, "static const double QS_MASS = {}; /* kg */", num(model.mass)?)?;
    writeln!(constants, "static const double QS_GRAVITY = {}; /* m/s^2 */", num(model.gravity)?)?;
    writeln!(constants, "static const double QS_INERTIA[3] = {}; /* kg m^2 */", vec3(model.inertia)?)?;
    writeln!(
        constants,
        "static const double QS_MAX_TILT = {}; /* rad (controller.max_tilt_deg) */\n",
        num(wiring.max_tilt)?
    )?;
    for (name, what, law) in
        [("QS_POSITION_LAW", "position", &wiring.position), ("QS_ATTITUDE_LAW", "attitude", &wiring.attitude)]
    {
        if wiring.sliding {
            writeln!(
                constants,
                "/* The {what} loop's sliding-mode law: c, k_s, sw, Phi. */\n\
                 static const qs_sliding_gains {name} = {{{}, {}, {}, {}}};\n",
                vec3(law.c)?,
                vec3(law.k_s)?,
                switching(law.switching),
                num(law.boundary_layer)?
            )?;
        } else {
            writeln!(
                constants,
                "/* The {what} loop's PID: kp, ki, kd. */\n\
                 static const qs_pid_gains {name} = {{{}, {}, {}}};\n",
                vec3(law.kp)?,
                vec3(law.ki)?,
                vec3(law.kd)?
            )?;
        }
    }
    if let Some((position, attitude)) = &wiring.observers {
        constants += &observer("QS_POSITION_OBSERVER", &position.0, position.1, "position")?;
        constants += "\n";
        constants += &observer("QS_ATTITUDE_OBSERVER", &attitude.0, attitude.1, "attitude")?;
        constants += "\n";
    }
    let f = &wiring.filter;
    writeln!(
        constants,
        "/* The command filter of roll and pitch: omega_n, zeta, Phi, Gamma, h, the difference low-pass. */\n\
         static const qs_filter_gains QS_FILTER = {{{}, {}, {{{{{}, {}}}, {{{}, {}}}}}, {{{}, {}}}, {}, {}}};",
        num(f.omega)?,
        num(f.zeta)?,
        num(f.phi[0][0])?,
        num(f.phi[0][1])?,
        num(f.phi[1][0])?,
        num(f.phi[1][1])?,
        num(f.gamma[0])?,
        num(f.gamma[1])?,
        num(f.h)?,
        num(f.smoothing)?,
    )?;
    constants += "\n#if QS_SLIDING_MODE\n#define QS_POSITION_INTEGRAL ((const double *)0)\n\
                  #define QS_ATTITUDE_INTEGRAL ((const double *)0)\n#else\n\
                  #define QS_POSITION_INTEGRAL (c->position_integral)\n\
                  #define QS_ATTITUDE_INTEGRAL (c->attitude_integral)\n#endif";

    let fill = |template: &str| {
        template
            .replace("@ORIGIN@", origin)
            .replace("@CONSTANTS@", &constants)
            .replace("@COLUMN_COUNT@", &replay::COLUMNS.len().to_string())
    };
    Ok(vec![
        ("quadsim_config.h".into(), config),
        ("quadsim_controller.h".into(), fill(HEADER)),
        ("quadsim_controller.c".into(), fill(SOURCE)),
        ("check.c".into(), fill(CHECK)),
    ])
}
