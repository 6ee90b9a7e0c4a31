//! Controllers from outside the crate (`Simulation::with_plugin`): the door is the loop the built-in
//! controllers fly, and the example of `examples/` flies through it.

use quadsim::control::{ControlOutput, Controller};
use quadsim::sim::measurement::Measurement;
use quadsim::world::trajectory::Reference;
use quadsim::{Scenario, Simulation};

use crate::common::root;

#[allow(dead_code)]
#[path = "../../examples/pd_controller.rs"]
mod example;

/// A plug-in that hands every call to a built-in controller it built itself, as any user's would.
struct Delegate(Box<dyn Controller>);

impl Controller for Delegate {
    fn name(&self) -> String {
        "delegate".into()
    }
    fn command_into(&mut self, m: &Measurement, r: &Reference, out: &mut ControlOutput) {
        self.0.command_into(m, r, out);
    }
    fn observe(&mut self, h: f64, m: &Measurement, applied: [f64; 4], clamped: bool) {
        self.0.observe(h, m, applied, clamped);
    }
    fn observer_reports(&self) -> Vec<quadsim::control::observer::ObserverReport> {
        self.0.observer_reports()
    }
}

/// Through the plug-in door, a built-in controller's laws give the built-in run's metrics to the bit: the
/// door adds nothing and loses nothing (sensors, estimator, latency, rotors and observers' metrics
/// included), on the paper's run and on the MEMS/motion-capture one.
#[test]
fn a_built_in_flown_as_a_plug_in_is_the_built_in() {
    for (file, kind) in [("paper_spiral", "smc-ieso"), ("mocap_mems", "pid-eso"), ("rotor_limits", "smc")] {
        let settings = ["sim.duration=4".parse().unwrap(), format!("controller.kind={kind}").parse().unwrap()];
        let s = Scenario::load(&root().join(format!("scenarios/{file}.toml")), &settings).unwrap();
        let control_dt = s.sim.control_period();
        let mut built_in = Simulation::new(&s).run(&mut ());
        let mut plugged = Simulation::with_plugin(&s, |initial| {
            Box::new(Delegate(quadsim::control::build(
                &s.controller,
                &s.model_params(),
                &s.vehicle.rotors,
                control_dt,
                initial,
            )))
        })
        .run(&mut ());
        assert_eq!(plugged.controller, "delegate");
        plugged.controller = built_in.controller.clone();
        (built_in.wall_time_s, plugged.wall_time_s) = (0.0, 0.0);
        assert_eq!(format!("{plugged:?}"), format!("{built_in:?}"), "{file} with {kind}");
    }
}

/// The example's PD cascade, written against the public trait alone, flies the MEMS/motion-capture spiral
/// on real rotors to the end (where the paper's PID gains diverge at 15 s), under its own name.
#[test]
fn the_examples_controller_flies_the_sensing_spiral() {
    let s = Scenario::load(&root().join("scenarios/mocap_mems.toml"), &["sim.duration=30".parse().unwrap()]).unwrap();
    let m = Simulation::with_plugin(&s, |_| Box::new(example::PdCascade::new(&s))).run(&mut ());
    assert!(!m.diverged, "{}", m.status_line());
    assert_eq!(m.controller, "pd-cascade (example)");
    assert!(m.position_rmse_after_transient_m.iter().all(|e| *e < 0.1), "{:?}", m.position_rmse_after_transient_m);
    assert!(m.force_disturbance_estimation_rmse_n.is_none(), "no observer, no observer metrics");
    let pid = Simulation::with_controller(&s, quadsim::ControllerKind::Pid).run(&mut ());
    assert!(pid.diverged, "the comparison the example prints: {}", pid.status_line());
}

/// A registered plug-in flies wherever a scenario names it (`controller.plugin`): `Simulation::new`, and so
/// the app's preview and band, sweeps, Monte Carlo and tuning, give the run `with_plugin` gives; its loops are
/// not modelled (the margins say so, never the built-in kind's); an unregistered name is an error that
/// names what is registered; a name is registered once.
#[test]
fn a_registered_plug_in_flies_wherever_a_scenario_names_it() {
    use quadsim::control::plugins;
    let name = "delegate-to-smc (test)";
    plugins::register(name, |s, initial| {
        let mut params = s.controller;
        params.kind = quadsim::ControllerKind::Smc;
        Box::new(Delegate(quadsim::control::build(
            &params,
            &s.model_params(),
            &s.vehicle.rotors,
            s.sim.control_period(),
            initial,
        )))
    })
    .unwrap();
    assert!(plugins::register(name, |_, _| unreachable!()).unwrap_err().contains("already registered"));
    let settings = ["sim.duration=3".parse().unwrap(), format!("controller.plugin={name:?}").parse().unwrap()];
    let s = Scenario::load(&root().join("scenarios/rotor_limits.toml"), &settings).unwrap();
    assert_eq!(s.controller.plugin.map(|p| p.name()), Some(name));
    let named = Simulation::new(&s).run(&mut ());
    assert_eq!(named.controller, "delegate");
    let mut smc = s.clone();
    smc.controller.plugin = None;
    let plugged = Simulation::with_plugin(&smc, |initial| {
        Box::new(Delegate(quadsim::control::build(
            &quadsim::control::ControllerParams { kind: quadsim::ControllerKind::Smc, ..smc.controller },
            &smc.model_params(),
            &smc.vehicle.rotors,
            smc.sim.control_period(),
            initial,
        )))
    })
    .run(&mut ());
    let (mut a, mut b) = (named.clone(), plugged);
    (a.wall_time_s, b.wall_time_s) = (0.0, 0.0);
    assert_eq!(format!("{a:?}"), format!("{b:?}"), "the named plug-in is the plug-in");
    let built_in = Simulation::new(&smc).run(&mut ());
    assert_ne!(built_in.position_rmse_m, named.position_rmse_m, "smc-ieso is not what flew");
    // The app's preview flies it too.
    let preview = quadsim::analysis::band::predict(&s, &|| false).unwrap();
    assert_eq!(preview.metrics.controller, "delegate");
    // Its loops are not the built-in kind's.
    let margins = quadsim::analysis::margins::report(&s);
    assert!(margins.iter().all(|l| l.margins.is_none()), "{margins:?}");
    // The scenario says which plug-in flies, and reads back.
    assert!(s.to_toml().contains(&format!("plugin = {name:?}")));
    let error =
        Scenario::load(&root().join("scenarios/rotor_limits.toml"), &["controller.plugin=\"nobody\"".parse().unwrap()])
            .unwrap_err()
            .to_string();
    assert!(error.contains("no plug-in named \"nobody\"") && error.contains(name), "{error}");
}
