//! The robustness band: its members' draws (common random numbers: the same u whatever the settings and
//! the spreads), the nominal model kept by the controller, bad specs refused, and the parallel prediction
//! equal to the runs it stands for, one by one.

use quadsim::band::{BandSpec, Spreads, predict, predict_band};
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
    let first = std::sync::Mutex::new(None);
    let band =
        predict_band(&nominal, &spec, &never, &|p| *first.lock().unwrap() = Some(p.metrics.clone())).unwrap().unwrap();
    let first = first.into_inner().unwrap().expect("the nominal run is handed over as soon as it is done");
    assert_eq!(text(first), text(band.nominal().metrics.clone()));
    assert_eq!(band.members.len(), 5, "the nominal run and 4 perturbed ones");
    for (i, member) in band.members.iter().enumerate() {
        let scenario = spec.member(&nominal, i).unwrap();
        let alone = Simulation::new(&scenario).run(&mut ());
        assert_eq!(text(member.metrics.clone()), text(alone), "member {i}");
        assert_eq!(member.trace.records.len(), 150, "3 s at 50 Hz: steps 0, 20, …, 2980");
    }
    let rmse: Vec<f64> = band.members.iter().map(|m| m.metrics.position_rmse_after_transient_m[0]).collect();
    assert!(rmse.windows(2).any(|w| w[0] != w[1]), "the members differ: {rmse:?}");
    // The preview's prediction is the nominal member.
    let preview = predict(&nominal, &never).unwrap();
    assert_eq!(text(preview.metrics), text(band.nominal().metrics.clone()));
    // A superseded request stops at its next checkpoint and returns nothing.
    let superseded = || true;
    assert!(predict(&nominal, &superseded).is_none());
    assert!(predict_band(&nominal, &spec, &superseded, &|_| {}).is_none());
}
