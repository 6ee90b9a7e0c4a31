//! `quadsim design`: gains derived from the vehicle, checked by flying them. For every preset of `vehicles/`
//! and every feedback controller, the designed gains keep every loop's margins, x and y included (30° of
//! phase, two control periods of delay), and fly `hover_gust` on that vehicle (its real rotors, their lag,
//! the gusts scaled to it) without diverging, where the paper's Table 3 gains diverge on several.

use quadsim::analysis::design::{DELAY_MARGIN_PERIODS, PHASE_MARGIN_DEG, design};
use quadsim::scenario::preset::Preset;
use quadsim::{ControllerKind, Scenario, Simulation};

use crate::common::root;

/// The controllers `design` has rules for: every feedback kind.
fn designed() -> impl Iterator<Item = ControllerKind> {
    ControllerKind::ALL.into_iter().filter(|k| k.is_feedback())
}

/// `hover_gust` on `preset`, its gusts scaled to the vehicle: the paper vehicle's 1.5 N force gust and 0.03 N·m
/// yaw step become the same accelerations (1.25 m/s², 0.55 rad/s²) on this one.
fn hover_gust(preset: Preset) -> Scenario {
    let set = [format!("vehicle.preset={}", preset.name()).parse().unwrap()];
    let mut s = Scenario::load(&root().join("scenarios/hover_gust.toml"), &set).unwrap();
    let p = s.vehicle.params;
    s.disturbance.force.gusts[0].value *= p.mass / 1.2;
    s.disturbance.torque.gusts[0].value *= p.inertia.z / 0.055;
    s
}

/// A markdown table's header: the `first` columns, then one per controller of `kinds`.
fn table_header(first: &[&str], kinds: &[ControllerKind]) -> String {
    let names: Vec<String> =
        first.iter().map(|c| c.to_string()).chain(kinds.iter().map(|k| format!("`{k}`"))).collect();
    format!("| {} |\n|{}\n", names.join(" | "), "---|".repeat(names.len()))
}

/// A length in metres as the design chapter's tables give it: two significant figures, in mm under 0.1 m.
fn length(m: f64) -> String {
    let (value, unit) = if m < 0.1 { (1000.0 * m, "mm") } else { (m, "m") };
    let decimals = (1 - value.log10().floor() as i32).max(0) as usize;
    format!("{value:.decimals$} {unit}")
}

/// Every preset's `hover_gust` with every controller designed: every loop keeps its margins and the hover
/// holds. Beside each, the paper's gains on the same run. The test writes the table of x's RMSE after the
/// transient in `docs/src/design.md` and checks the count of the paper's laws' runs that diverge there.
#[test]
fn designed_gains_keep_their_margins_and_fly_every_preset() {
    use rayon::prelude::*;
    let kinds: Vec<ControllerKind> = designed().collect();
    let jobs: Vec<(Preset, ControllerKind)> =
        Preset::ALL.into_iter().flat_map(|p| kinds.iter().map(move |&k| (p, k))).collect();
    let cells: Vec<(f64, Option<f64>)> = jobs
        .par_iter()
        .map(|&(preset, kind)| {
            let scenario = hover_gust(preset);
            let h = scenario.sim.control_period();
            let d = design(&scenario, kind).unwrap_or_else(|e| panic!("{preset} {kind}: {e}"));
            for l in d.margins.iter() {
                let m = l.margins.as_ref().unwrap_or_else(|| panic!("{preset} {kind} {}: not linear", l.name));
                assert!(m.stable, "{preset} {kind} {}: unstable", l.name);
                if let Some(pm) = m.phase_margin_deg {
                    assert!(pm >= PHASE_MARGIN_DEG - 1e-9, "{preset} {kind} {}: phase margin {pm}", l.name);
                }
                if let Some(dm) = m.delay_margin_s {
                    assert!(dm >= DELAY_MARGIN_PERIODS * h - 1e-12, "{preset} {kind} {}: delay margin {dm}", l.name);
                }
            }
            let m = Simulation::new(&d.scenario).run(&mut ());
            assert!(!m.diverged, "{preset} {kind} designed: {}", m.status_line());
            // It holds the hover through the gust; how tightly is tuning's job.
            let worst = m.position_max_error_m.iter().copied().fold(0.0, f64::max);
            assert!(worst < 10.0, "{preset} {kind} designed holds the hover: max error {worst} m");
            let paper = Simulation::with_controller(&scenario, kind).run(&mut ());
            (
                m.position_rmse_after_transient_m[0],
                (!paper.diverged).then_some(paper.position_rmse_after_transient_m[0]),
            )
        })
        .collect();
    let mut table = table_header(&["preset"], &kinds);
    for (row, chunk) in cells.chunks(kinds.len()).enumerate() {
        let cells: Vec<String> = chunk
            .iter()
            .map(|&(designed, paper)| {
                format!("{} ({})", length(designed), paper.map_or("**diverges**".to_string(), length))
            })
            .collect();
        table += &format!("| `{}` | {} |\n", jobs[row * kinds.len()].0.name(), cells.join(" | "));
    }
    crate::common::generated_block("docs/src/design.md", "hover-designs", &table);
    // The paper's own five laws (the others' defaults are not Table 3's).
    let paper_laws =
        |k: ControllerKind| !matches!(k, ControllerKind::Se3 | ControllerKind::Se3Eso | ControllerKind::Px4);
    let runs = jobs.iter().filter(|j| paper_laws(j.1)).count();
    let diverged = jobs.iter().zip(&cells).filter(|(j, c)| paper_laws(j.1) && c.1.is_none()).count();
    // The paper's gains diverge on several vehicles: what the design is for.
    assert!(diverged >= 5, "the paper's gains diverged {diverged} times");
    let chapter = std::fs::read_to_string(root().join("docs/src/design.md")).unwrap();
    let said = format!("the paper's diverge in {diverged} of the {runs} runs of its five laws");
    assert!(chapter.contains(&said), "docs/src/design.md says \"{said}\"");
}

/// The file `quadsim design` writes loads as a scenario with the designed gains, its header saying how.
#[test]
fn the_design_is_written_as_a_scenario_that_loads() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("designed.toml");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_quadsim"))
        .current_dir(root())
        .args(["design", "hover_gust", "--set", "vehicle.preset=crazyflie", "--controller", "pid", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(status.status.success(), "{}", String::from_utf8_lossy(&status.stderr));
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.starts_with("# Gains for `pid` designed by `quadsim design`"), "{text}");
    assert!(text.contains("attitude bandwidth roll/pitch") && text.contains("least phase margin"), "{text}");
    let s = Scenario::load(&out, &[]).unwrap();
    assert_eq!(s.controller.kind, ControllerKind::Pid);
    let expected = design(&hover_gust(Preset::Crazyflie), ControllerKind::Pid).unwrap();
    assert_eq!(s.controller.pid, expected.scenario.controller.pid);
}

/// A vehicle that cannot lift itself with room to spare is refused, with its numbers.
#[test]
fn a_vehicle_that_cannot_hover_has_no_design() {
    let heavy = hover_gust(Preset::Paper).with_overrides(&["vehicle.rotors.max_speed=1000".into()]).unwrap();
    let e = design(&heavy, ControllerKind::Pid).unwrap_err().to_string();
    assert!(e.contains("thrust-to-weight") && e.contains("below 1.05"), "{e}");
}

/// `tune --from-design` starts from the designed gains: what it does not tune stays the design's.
#[test]
fn tuning_starts_from_the_design_when_asked() {
    let dir = tempfile::tempdir().unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_quadsim"))
        .current_dir(root())
        .args(["tune", "hover_gust", "--set", "vehicle.preset=crazyflie", "--controller", "pid", "--from-design"])
        // The gust scaled to the 30 g vehicle (hover_gust's 1.5 N is five times its weight).
        .args(["--set", "disturbance.force.gusts[0].value=[0.0375, 0, 0]"])
        .args(["--set", "disturbance.torque.gusts[0].value=[0, 0, 1.576e-5]"])
        .args(["--objective", "position_rmse_after_transient_m.norm", "--params", "controller.pid.position.kp"])
        .args(["--budget", "4", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("starting from the designed gains"), "{stdout}");
    let tuned = Scenario::load(&dir.path().join("tuned.toml"), &[]).unwrap();
    let set = ["vehicle.preset=crazyflie".parse().unwrap()];
    let base = Scenario::load(&root().join("scenarios/hover_gust.toml"), &set).unwrap();
    let designed = design(&base, ControllerKind::Pid).unwrap().scenario;
    assert_eq!(tuned.controller.pid.attitude, designed.controller.pid.attitude, "the untuned gains are the design's");
}

/// The sensing each preset is designed and flown with: a MEMS IMU and the fusion estimator with
/// mocap-class fixes (`mocap_mems`'s sensors: 100 Hz, 0.5 mm, 10 ms late) and with GNSS-class ones
/// (`gnss_position`'s: 10 Hz, 1–2 m, 100 ms late, Doppler velocity and a magnetometer).
const SENSING: [(&str, &str); 2] = [("mocap", "mocap_mems"), ("GNSS", "gnss_position")];

/// `scenario` with the sensors and estimator of `source`.
fn with_sensing(mut scenario: Scenario, source: &Scenario) -> Scenario {
    scenario.sensors = source.sensors.clone();
    scenario.estimator = source.estimator;
    scenario
}

/// The paper's spiral on `preset`, on real rotors, for 30 s, its disturbances scaled to the vehicle (the
/// same accelerations as on the paper's 1.2 kg, [0.035, 0.045, 0.055] kg·m²).
fn spiral(preset: Preset) -> Scenario {
    let set = [format!("vehicle.preset={}", preset.name()).parse().unwrap(), "sim.duration=30".parse().unwrap()];
    let mut s = Scenario::load(&root().join("scenarios/paper_spiral.toml"), &set).unwrap();
    s.vehicle.actuation = quadsim::model::Actuation::Rotors;
    let p = s.vehicle.params;
    s.disturbance.force.amplitude *= p.mass / 1.2;
    s.disturbance.torque.amplitude *= p.inertia / glam::DVec3::new(0.035, 0.045, 0.055);
    s
}

/// For every preset, on its real rotors and their lag, a MEMS IMU and the fusion estimator with mocap-class
/// and with GNSS-class fixes, every controller's designed gains keep every loop's margins (read through
/// the estimator: attitude φ, θ, ψ and position z) and fly `hover_gust` and the spiral scaled to the vehicle
/// without diverging. Beside them the paper's gains (Table 3; for `se3`, `se3-eso` and `px4` their
/// defaults) on the same runs: which of those diverge is the docs' table (`docs/src/design.md`, written
/// with QUADSIM_WRITE_DOCS=1).
#[test]
fn designs_with_sensors_keep_their_margins_and_fly_every_preset() {
    use rayon::prelude::*;
    let sources: Vec<Scenario> = SENSING
        .iter()
        .map(|(_, file)| Scenario::load(&root().join(format!("scenarios/{file}.toml")), &[]).unwrap())
        .collect();
    let kinds: Vec<ControllerKind> = ControllerKind::ALL.into_iter().filter(|k| k.is_feedback()).collect();
    let jobs: Vec<(Preset, usize, ControllerKind)> = Preset::ALL
        .into_iter()
        .flat_map(|p| (0..SENSING.len()).flat_map(move |s| ControllerKind::ALL.into_iter().map(move |k| (p, s, k))))
        .filter(|j| j.2.is_feedback())
        .collect();
    let outcomes: Vec<(bool, bool)> = jobs
        .par_iter()
        .map(|&(preset, sensing, kind)| {
            let hover = with_sensing(hover_gust(preset), &sources[sensing]);
            let spiral = with_sensing(spiral(preset), &sources[sensing]);
            let name = format!("{preset} {} {kind}", SENSING[sensing].0);
            let d = design(&hover, kind).unwrap_or_else(|e| panic!("{name}: {e}"));
            let h = hover.sim.control_period();
            for l in d.margins.iter() {
                let m = l.margins.as_ref().unwrap_or_else(|| panic!("{name} {}: {:?}", l.name, l.not_linear));
                assert!(m.stable, "{name} {}: unstable", l.name);
                let pm = m.phase_margin_deg.unwrap_or(180.0);
                assert!(pm >= PHASE_MARGIN_DEG - 1e-9, "{name} {}: phase margin {pm}", l.name);
                let dm = m.delay_margin_s.unwrap_or(f64::INFINITY);
                assert!(dm >= DELAY_MARGIN_PERIODS * h - 1e-12, "{name} {}: delay margin {dm}", l.name);
            }
            let flown = Simulation::new(&d.scenario).run(&mut ());
            assert!(!flown.diverged, "{name} designed, hover: {}", flown.status_line());
            let mut designed_spiral = spiral.clone();
            designed_spiral.controller = d.scenario.controller;
            let flown = Simulation::new(&designed_spiral).run(&mut ());
            assert!(!flown.diverged, "{name} designed, spiral: {}", flown.status_line());
            (
                Simulation::with_controller(&hover, kind).run(&mut ()).diverged,
                Simulation::with_controller(&spiral, kind).run(&mut ()).diverged,
            )
        })
        .collect();
    let mut table = table_header(&["preset", "fixes"], &kinds);
    for (row, chunk) in outcomes.chunks(kinds.len()).enumerate() {
        let (preset, sensing, _) = jobs[row * kinds.len()];
        let cells: Vec<&str> = chunk
            .iter()
            .map(|&o| match o {
                (false, false) => "flies",
                (true, false) => "hover diverges",
                (false, true) => "spiral diverges",
                (true, true) => "**both diverge**",
            })
            .collect();
        table += &format!("| `{}` | {} | {} |\n", preset.name(), SENSING[sensing].0, cells.join(" | "));
    }
    let diverged = outcomes.iter().map(|&(a, b)| usize::from(a) + usize::from(b)).sum::<usize>();
    assert!(diverged > 40, "the paper's gains diverge in {diverged} of {} runs", 2 * outcomes.len());
    crate::common::generated_block("docs/src/design.md", "sensing-designs", &table);
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let said = format!("the paper’s gains diverge in {diverged} of {} runs", 2 * outcomes.len());
    assert!(readme.contains(&said), "the README's tour says \"{said}\"");
}

/// What designing with the sensors buys: the Hummingbird's PID designed on the truth (its bandwidths set
/// by its rotors and fast motors alone) flies `hover_gust` through a MEMS IMU and mocap with its rotors
/// saturated at most steps, the x/y commands' noise turned into torque by the command filter's derivatives,
/// and drifts metres away; designed with its sensors (the quiet hover slows it until the noise fits) it
/// holds the hover, within 1 m through the gust.
#[test]
fn designing_with_the_sensors_is_what_holds_the_hummingbird() {
    let mocap = Scenario::load(&root().join("scenarios/mocap_mems.toml"), &[]).unwrap();
    let flown = with_sensing(hover_gust(Preset::Hummingbird), &mocap);
    let mut truth = flown.clone();
    truth.estimator.kind = quadsim::estimator::EstimatorKind::Ideal;
    let worst = |controller: &quadsim::control::ControllerParams| {
        let mut s = flown.clone();
        s.controller = *controller;
        let mut trace = quadsim::Trace::new(1, s.sim.steps() + 1);
        let m = Simulation::new(&s).run(&mut trace);
        let saturated = trace.records.iter().filter(|r| r.unrealisable).count() as f64 / trace.records.len() as f64;
        (m.diverged || m.position_max_error_m.iter().any(|e| *e > 5.0), saturated, m.position_max_error_m)
    };
    let blind = design(&truth, ControllerKind::Pid).unwrap();
    let (lost, saturated, error) = worst(&blind.scenario.controller);
    assert!(lost && saturated > 0.5, "designed on the truth: saturated {saturated}, max error {error:?} m");
    let seeing = design(&flown, ControllerKind::Pid).unwrap();
    assert!(seeing.derivation.iter().any(|l| l.contains("lowered for the sensors' noise")), "{:?}", seeing.derivation);
    let (lost, saturated, error) = worst(&seeing.scenario.controller);
    assert!(!lost && error.iter().all(|e| *e < 1.0), "designed with the sensors: saturated {saturated}, {error:?} m");
}

/// Sensors too poor for any design, and a control rate too slow for the motors, are errors that say which
/// limit binds and by how much.
#[test]
fn sensors_too_poor_and_a_control_rate_too_slow_have_no_design() {
    let mocap = Scenario::load(&root().join("scenarios/mocap_mems.toml"), &[]).unwrap();
    // 5 Hz fixes of σ 5 m read as they come: a velocity differenced from them of σ √2 · 5 m · 5 Hz.
    let poor = with_sensing(hover_gust(Preset::Paper), &mocap)
        .with_overrides(&[
            "estimator.kind=direct".into(),
            "sensors.position.rate=5".into(),
            "sensors.position.noise=[5, 5, 5]".into(),
        ])
        .unwrap();
    let e = design(&poor, ControllerKind::Pid).unwrap_err().to_string();
    assert!(e.contains("the sensors are too poor") && e.contains("% of the authority"), "{e}");
    assert!(e.contains("[sensors.position]"), "it names the sensors that feed the loop: {e}");
    let slow = hover_gust(Preset::Hummingbird).with_overrides(&["sim.control_dt=0.05".into()]).unwrap();
    let e = design(&slow, ControllerKind::Pid).unwrap_err().to_string();
    assert!(
        e.contains("too slow for the motors") && e.contains("6.3 %") && e.contains("sim.control_dt at most"),
        "{e}"
    );
}

/// With noisy sensors the observers' speed is the flown optimum of the rejection/noise trade-off: the header
/// lists the position RMSE (`analysis::bandwidth`'s criterion) of each observer speed that keeps the margins
/// and the noise budget, the one chosen is the least of them, and the written scenario flies to it.
#[test]
fn the_observers_are_at_the_flown_optimum_of_rejection_and_noise() {
    let mut chose_slower = false;
    for (file, kind) in [("mocap_mems", ControllerKind::SmcIeso), ("mocap_mems", ControllerKind::PidEso)] {
        let s = Scenario::load(&root().join(format!("scenarios/{file}.toml")), &[]).unwrap();
        let d = design(&s, kind).unwrap();
        let line = d
            .derivation
            .iter()
            .find(|l| l.contains("the least position RMSE flown on this scenario"))
            .unwrap_or_else(|| panic!("{file} {kind}: {:?}", d.derivation));
        let chosen: f64 = line["observers at ".len()..].split(' ').next().unwrap().parse().unwrap();
        let listed: Vec<(f64, f64)> = line[line.rfind('(').unwrap() + 1..line.rfind(')').unwrap()]
            .split(", ")
            .map(|item| {
                let (r, e) = item.split_once(" ω: ").unwrap();
                (r.parse().unwrap(), e.trim_end_matches(" m").parse().unwrap())
            })
            .collect();
        assert!(listed.len() >= 2, "{file} {kind}: more than one speed flown: {line}");
        let least = listed.iter().map(|l| l.1).fold(f64::INFINITY, f64::min);
        let of_chosen = listed.iter().find(|l| l.0 == chosen).unwrap().1;
        assert_eq!(of_chosen, least, "{file} {kind}: the least is chosen: {line}");
        chose_slower |= chosen < listed[0].0;
        let flown = quadsim::analysis::bandwidth::tracking_error(&d.scenario);
        assert!((flown - of_chosen).abs() < 5e-4, "{file} {kind}: the written gains fly {flown} m: {line}");
        let written = Scenario::from_toml_str(&d.to_toml(file), file, &[]).unwrap();
        assert_eq!(quadsim::analysis::bandwidth::tracking_error(&written), flown, "{file} {kind}: the file flies it");
    }
    assert!(chose_slower, "a noisy case where a slower observer than the budget's flies better");
}
