//! The robustness band: its members' draws (common random numbers: the same u whatever the settings and
//! the spreads), the nominal model kept by the controller, bad specs refused, and the parallel prediction
//! equal to the runs it stands for, one by one.

use quadsim::analysis::band::{BandSpec, Spreads, predict, predict_band};
use quadsim::{Scenario, Simulation};

fn short_paper() -> Scenario {
    Scenario::paper().with_overrides(&["sim.duration=3".into()]).unwrap()
}

/// The metrics as text, wall time aside (NaN equals NaN there).
fn text(mut m: quadsim::Metrics) -> String {
    m.wall_time_s = 0.0;
    format!("{m:?}")
}

/// Member i's relative mass and inertia offsets, (x_i − x)/x.
fn offsets(spec: &BandSpec, nominal: &Scenario, i: usize) -> [f64; 4] {
    let m = spec.member(nominal, i).unwrap();
    let v = &m.vehicle.params;
    let n = &nominal.vehicle.params;
    let inertia = (v.inertia - n.inertia) / n.inertia;
    [(v.mass - n.mass) / n.mass, inertia.x, inertia.y, inertia.z]
}

#[test]
fn members_scale_each_quantity_by_their_own_draw_whatever_the_settings_and_the_spreads() {
    let nominal = short_paper();
    let spec = BandSpec::default();
    assert_eq!(format!("{:?}", spec.member(&nominal, 0).unwrap()), format!("{nominal:?}"), "member 0 is nominal");
    let mut distinct = Vec::new();
    for i in 1..=spec.members {
        let o = offsets(&spec, &nominal, i);
        assert!(o[0].abs() <= spec.spreads.mass && o[1..].iter().all(|x| x.abs() <= spec.spreads.inertia), "{o:?}");
        distinct.push(o[0]);
        // The controller keeps the nominal model: the member's plant is one the gains were not tuned for.
        assert_eq!(spec.member(&nominal, i).unwrap().model_params(), nominal.model_params());
    }
    distinct.sort_by(f64::total_cmp);
    distinct.dedup();
    assert_eq!(distinct.len(), spec.members, "every member draws its own mass");

    // Doubling the mass spread doubles every member's mass offset, and moves nothing else.
    let wide = BandSpec { spreads: Spreads { mass: 2.0 * spec.spreads.mass, ..spec.spreads }, ..spec };
    // A spread of zero leaves the quantity nominal and shifts no other draw.
    let none = BandSpec { spreads: Spreads { mass: 0.0, ..spec.spreads }, ..spec };
    // A new gain (and a new mass) in the settings: the members' offsets stay.
    let mut tuned = nominal.clone();
    tuned.controller.position.k_s *= 2.0;
    tuned.vehicle.params.mass = 1.5;
    for i in 1..=spec.members {
        let (o, w, z, t) = (
            offsets(&spec, &nominal, i),
            offsets(&wide, &nominal, i),
            offsets(&none, &nominal, i),
            offsets(&spec, &tuned, i),
        );
        assert!((w[0] - 2.0 * o[0]).abs() < 1e-12, "member {i}: {} against 2 × {}", w[0], o[0]);
        assert_eq!(&w[1..], &o[1..]);
        assert_eq!(z[0], 0.0);
        assert_eq!(&z[1..], &o[1..], "no draw shifts when a spread is zero");
        for k in 0..4 {
            assert!((t[k] - o[k]).abs() < 1e-12, "member {i}, quantity {k}: {} against {}", t[k], o[k]);
        }
        assert_eq!(spec.member(&tuned, i).unwrap().controller.position.k_s, tuned.controller.position.k_s);
    }

    // The disturbance channels and the sensor noise scale as wholes, each by one draw per member.
    let m = spec.member(&nominal, 3).unwrap();
    let force = m.disturbance.force.amplitude / nominal.disturbance.force.amplitude;
    assert!((force.x - force.y).abs() < 1e-12 && (force.y - force.z).abs() < 1e-12, "{force:?}");
    assert!((force.x - 1.0).abs() <= spec.spreads.force_disturbance);
    assert_ne!(m.sim.seed, nominal.sim.seed, "a perturbed member has its own random streams");
}

#[test]
fn a_disturbance_channel_and_the_sensor_noise_scale_as_wholes_and_the_filter_keeps_its_assumptions() {
    use glam::DVec3;
    use quadsim::world::disturbance::{Gust, Sinusoid};
    let root = crate::common::root();
    let wrench = ["vehicle.actuation=wrench".parse().unwrap()];
    let mut nominal = Scenario::load(&root.join("scenarios/mocap_mems.toml"), &wrench).unwrap();
    nominal.sim.duration = 2.0;
    nominal.metrics.transient = 1.0;
    let t = &mut nominal.disturbance.torque;
    t.constant = DVec3::new(0.01, -0.02, 0.0);
    t.sinusoids.push(Sinusoid { amplitude: DVec3::splat(0.03), frequency: DVec3::ONE, ..Default::default() });
    t.gusts.push(Gust { start: 1.0, duration: 0.5, value: DVec3::new(0.0, 0.05, 0.0), rise: 0.1 });
    t.random.std = DVec3::splat(0.004);
    nominal.validate("test").unwrap();
    let spec = BandSpec::default();
    let n = &nominal;
    for i in 1..=spec.members {
        let m = spec.member(n, i).unwrap();
        let (d, d0) = (&m.disturbance.torque, &n.disturbance.torque);
        let k = d.amplitude.x / d0.amplitude.x;
        assert!((k - 1.0).abs() <= spec.spreads.torque_disturbance && k != 1.0, "member {i}: {k}");
        let same = |a: f64, b: f64| (a - k * b).abs() <= 1e-15 * b.abs();
        assert!(same(d.amplitude.z, d0.amplitude.z) && same(d.constant.y, d0.constant.y));
        assert!(same(d.sinusoids[0].amplitude.y, d0.sinusoids[0].amplitude.y));
        assert!(same(d.gusts[0].value.y, d0.gusts[0].value.y) && same(d.random.std.x, d0.random.std.x));
        assert_eq!(d.gusts[0].start, d0.gusts[0].start, "a gust keeps its timing");
        // Every white-noise level by one factor; the biases and the filter's assumptions untouched.
        let (s, s0) = (&m.sensors, &n.sensors);
        let f = s.gyro.noise_density / s0.gyro.noise_density;
        assert!((f - 1.0).abs() <= spec.spreads.sensor_noise && f != 1.0, "member {i}: {f}");
        assert!((s.accel.noise_density - f * s0.accel.noise_density).abs() <= 1e-15 * s0.accel.noise_density);
        assert!((s.position.noise - f * s0.position.noise).abs().max_element() <= 1e-15);
        assert_eq!(s.gyro.bias_random_walk, s0.gyro.bias_random_walk);
        let assumed = |x: &Scenario| x.estimator.position.assumed_sigma(x.sensors.fix_sigma());
        assert_eq!(assumed(&m), assumed(n), "member {i}: the filter assumes the nominal fix noise");
        assert_ne!(m.sensors.fix_sigma(), n.sensors.fix_sigma());
    }
    // Writing the assumptions out changes nothing where the noise is nominal: the same run, bit for bit.
    let calm = BandSpec { spreads: Spreads { sensor_noise: 0.0, ..Spreads::default() }, ..spec };
    let m = calm.member(n, 1).unwrap();
    let mut defaults = m.clone();
    defaults.estimator.position = n.estimator.position;
    assert_ne!(m.estimator.position, defaults.estimator.position);
    let (a, b) = (Simulation::new(&m).run(&mut ()), Simulation::new(&defaults).run(&mut ()));
    assert_eq!(text(a), text(b), "the written-out assumptions are the defaults");
}

#[test]
fn a_band_outside_its_ranges_is_refused_naming_what_is_allowed() {
    let nominal = short_paper();
    let never = || false;
    let too_wide = BandSpec { spreads: Spreads { inertia: 0.95, ..Spreads::default() }, ..BandSpec::default() };
    let e = predict_band(&nominal, &too_wide, &never, &|_| {}).unwrap().unwrap_err();
    assert!(e.contains("inertia") && e.contains("0.95") && e.contains("0 to 0.9"), "{e}");
    let too_many = BandSpec { members: 33, ..BandSpec::default() };
    let e = predict_band(&nominal, &too_many, &never, &|_| {}).unwrap().unwrap_err();
    assert!(e.contains("33") && e.contains("0 to 32"), "{e}");
}

#[test]
fn the_parallel_band_equals_its_members_flown_one_by_one_and_stops_when_superseded() {
    let nominal = short_paper();
    let spec = BandSpec { members: 4, ..BandSpec::default() };
    let never = || false;
    let handed = std::sync::atomic::AtomicUsize::new(0);
    let band = predict_band(&nominal, &spec, &never, &|_| {
        handed.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
    })
    .unwrap()
    .unwrap();
    assert_eq!(handed.into_inner(), 1, "the nominal run is handed over once, as soon as it is done");
    assert_eq!(band.members.len(), 5, "the nominal run and 4 perturbed ones");
    for (i, member) in band.members.iter().enumerate() {
        let scenario = spec.member(&nominal, i).unwrap();
        let mut trace = quadsim::Trace::new(20, 3000);
        let alone = Simulation::new(&scenario).run(&mut trace);
        assert_eq!(text(member.metrics.clone()), text(alone), "member {i}");
        assert_eq!(member.trace.records.len(), 150, "3 s at 50 Hz: steps 0, 20, …, 2980");
        assert_eq!(member.trace.records, trace.records, "member {i}'s trace");
    }
    let rmse: Vec<f64> = band.members.iter().map(|m| m.metrics.position_rmse_after_transient_m[0]).collect();
    assert!(rmse.windows(2).any(|w| w[0] != w[1]), "the members differ: {rmse:?}");
    // A superseded request stops at its next checkpoint and returns nothing.
    let superseded = || true;
    assert!(predict(&nominal, &superseded).is_none());
    assert!(predict_band(&nominal, &spec, &superseded, &|_| {}).is_none());
}
