//! The desktop app driven through egui_kittest on software Vulkan (lavapipe): sliders move the preview,
//! controllers switch, playback pauses and steps, scenarios export and reload, and the 3D view puts the
//! quadrotor and the spiral where the camera's projection says.

use std::time::Duration;

use eframe::egui;
use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT as _, Queryable as _};
use glam::Vec3;
use quadsim::gui::{AppOptions, QuadsimApp};
use quadsim::{ControllerKind, Scenario};

const WAIT: Duration = Duration::from_secs(60);

fn harness(scenario: Scenario) -> Harness<'static, QuadsimApp> {
    harness_sized(scenario, 800.0)
}

/// [`harness`] in a window `height` pixels tall (widgets scrolled out of the panel are not in the tree).
fn harness_sized(scenario: Scenario, height: f32) -> Harness<'static, QuadsimApp> {
    harness_with(AppOptions { scenario: Some(scenario), ..AppOptions::default() }, egui::vec2(1280.0, height))
}

/// The app started with `options` in a window of `size`, once its first preview has arrived.
fn harness_with(options: AppOptions, size: egui::Vec2) -> Harness<'static, QuadsimApp> {
    let mut h = Harness::builder()
        .with_size(size)
        .with_max_steps(12)
        .wgpu()
        .build_eframe(move |cc| QuadsimApp::new(cc, options));
    assert!(h.state_mut().wait_for_preview(WAIT), "the first preview arrives");
    h.run_ok();
    h
}

fn short_paper() -> Scenario {
    Scenario::paper().with_overrides(&["sim.duration=8".into()]).unwrap()
}

#[test]
fn moving_a_gain_slider_updates_the_preview_and_keeps_the_old_metrics_as_a() {
    let mut h = harness(short_paper());
    let before = h.state().preview.as_ref().unwrap().metrics.clone();
    h.get_by_role_and_label(Role::Slider, "Position k_s").set_value_accesskit(2.0);
    h.run_ok();
    assert_eq!(h.state().bench.settings.controller.position.k_s.to_array(), [2.0; 3], "the slider sets all axes");
    assert!(h.state_mut().wait_for_preview(WAIT));
    h.run_ok();
    let app = h.state();
    let after = &app.preview.as_ref().unwrap().metrics;
    assert_ne!(after.position_rmse_m, before.position_rmse_m, "the preview follows the new gain");
    assert!(after.position_rmse_m[0] < before.position_rmse_m[0], "a larger k_s shortens the x reaching phase");
    assert_eq!(app.previous.as_ref().unwrap().metrics.position_rmse_m, before.position_rmse_m, "A is the old B");
    assert!(h.query_by_label_contains("Whole-run preview").is_some());
}

#[test]
fn switching_controllers_shows_their_gains() {
    let mut h = harness(short_paper());
    h.get_by_role_and_label(Role::ComboBox, "Controller").click();
    h.run_ok();
    h.get_by_role_and_label(Role::Button, "pid").click();
    h.run_ok();
    assert_eq!(h.state().bench.settings.controller.kind, ControllerKind::Pid);
    assert!(h.query_by_role_and_label(Role::Slider, "Position kp").is_some(), "the PID gains are shown");
    assert!(h.query_by_role_and_label(Role::Slider, "Position k_s").is_none(), "the sliding gains are not");
    assert!(h.state_mut().wait_for_preview(WAIT));
    assert_eq!(h.state().preview.as_ref().unwrap().metrics.controller, "pid");
    h.run_ok();
    assert!(h.query_by_label_contains("this controller has no observer").is_some());
}

#[test]
fn play_pause_step_and_restart() {
    let mut h = harness(short_paper());
    let t0 = h.state().live.time();
    h.get_by_label("Step").click();
    h.run_ok();
    let dt = h.state().live.scenario.sim.dt;
    assert!((h.state().live.time() - t0 - dt).abs() < 1e-12, "one control period");
    h.get_by_label_contains("Play").click();
    h.step();
    h.step(); // the button shows its new label on the frame after the click
    assert!(h.state().playing);
    h.state_mut().advance(0.5); // half a second of wall time at 1×
    assert!(h.state().live.time() > 0.4, "t = {}", h.state().live.time());
    h.get_by_label_contains("Pause").click();
    h.step();
    assert!(!h.state().playing);
    let paused = h.state().live.time();
    h.state_mut().advance(0.5);
    assert_eq!(h.state().live.time(), paused, "a paused run stays put");
    h.state_mut().bench.settings.controller.attitude.c = glam::DVec3::splat(12.0);
    h.run_ok();
    h.get_by_label("Restart with new gains").click();
    h.run_ok();
    assert_eq!(h.state().live.time(), 0.0);
    assert_eq!(h.state().live.scenario.controller.attitude.c.x, 12.0);
}

#[test]
fn an_unstable_observer_gain_is_reported_at_once() {
    let mut h = harness(short_paper());
    h.get_by_role_and_label(Role::Slider, "Attitude β2").set_value_accesskit(100.0);
    h.run_ok();
    h.run_ok();
    assert!(
        h.query_by_label_contains("UNSTABLE: attitude observer (φ) violates the Routh–Hurwitz condition β1·β2 > β3")
            .is_some(),
        "the observers panel names the violated condition"
    );
}

#[test]
fn exported_scenarios_reload_and_recordings_match_the_headless_ones() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = harness(short_paper());
    h.state_mut().bench.settings.vehicle.params.mass = 1.3;
    let toml = dir.path().join("tuned.toml");
    h.state_mut().save_scenario(&toml).unwrap();
    let loaded = Scenario::load(&toml, &[]).unwrap();
    assert_eq!(loaded, h.state().bench.settings);
    let rrd = dir.path().join("tuned.rrd");
    h.state_mut().export_recording(&rrd).unwrap();
    // The export runs on its own thread; the UI shows its progress meanwhile.
    h.run_ok();
    assert!(h.state_mut().poll_export(true).expect("an export was running").is_ok());
    h.run_ok();
    assert!(h.query_by_label_contains("recorded").is_some());
    let contents = crate::recording::read(&rrd);
    assert!(contents.has_footer);
    assert_eq!(Scenario::from_toml_str(&contents.texts["scenario"], "stored", &[]).unwrap(), loaded);
    let rows = &contents.scalars["position/error"];
    let mut sim = quadsim::Simulation::new(&loaded);
    let mut trace = quadsim::Trace::new(1, sim.total_steps());
    sim.run(&mut trace);
    assert_eq!(rows.len(), trace.records.len());
    let r = &trace.records[4321];
    assert_eq!(rows[4321].1, (r.state.position - r.reference.position).to_array().to_vec());
}

/// The app's *Export C* writes what `quadsim export --lang c` writes for the current settings (the replay
/// of their run, the gains as they are now); an existing folder and a kind without a generator are errors.
#[test]
fn the_controller_exports_as_code_from_the_app() {
    use quadsim::codegen::{self, Language};
    let dir = tempfile::tempdir().unwrap();
    let mut h = harness(short_paper());
    h.state_mut().bench.settings.vehicle.params.mass = 1.3;
    let out = dir.path().join("c");
    h.state_mut().export_code(&out, Language::C).unwrap();
    let settings = h.state().bench.settings.clone();
    let source = std::fs::read_to_string(out.join("quadsim_controller.c")).unwrap();
    assert!(source.contains(&format!("QS_MASS = {:?};", settings.model_params().mass)), "the gains as they are now");
    let headless =
        codegen::export(&settings, settings.controller.kind, Language::C, Some(codegen::REPLAY_SECONDS), "t").unwrap();
    let replay = &headless.files.iter().find(|(name, _)| name == "replay.csv").unwrap().1;
    assert!(std::fs::read(out.join("replay.csv")).unwrap() == *replay, "the headless export's replay");
    let again = h.state_mut().export_code(&out, Language::C).unwrap_err().to_string();
    assert!(again.contains("exists"), "{again}");
    h.state_mut().bench.settings.controller.kind = quadsim::ControllerKind::Px4;
    let px4 = h.state_mut().export_code(&dir.path().join("px4"), Language::Rust).unwrap_err().to_string();
    assert!(px4.contains("no code generator for it"), "{px4}");
    assert!(!dir.path().join("px4").exists());
}

/// A plot's time axis is labelled in 1, 2 or 5 × 10ⁿ s steps that put two to four labels on it, whatever
/// its span (powers of ten alone left a 60 s run one label, "0").
#[test]
fn every_time_axis_gets_two_to_four_labels() {
    for span in [0.5, 1.0, 3.0, 4.0, 8.0, 10.0, 30.0, 60.0, 66.0, 100.0, 600.0] {
        let step = quadsim::gui::time_step(span);
        let labels = (span / step + 1e-9).floor() + 1.0;
        assert!((2.0..=4.0).contains(&labels), "{span} s: step {step}, {labels} labels");
        let mantissa = step / 10f64.powf(step.log10().floor());
        assert!([1.0, 2.0, 5.0].iter().any(|m| (mantissa - m).abs() < 1e-9), "{span} s: step {step}");
    }
}

/// The colour at pixel (x, y) of an RGBA8 image `w` wide.
fn pixel(pixels: &[u8], w: u32, x: f32, y: f32) -> [u8; 3] {
    let i = ((y.round() as u32 * w + x.round() as u32) * 4) as usize;
    [pixels[i], pixels[i + 1], pixels[i + 2]]
}

#[test]
fn the_3d_view_draws_what_the_camera_projects() {
    let mut h = harness(short_paper());
    {
        let app = h.state_mut();
        app.camera.target = Vec3::new(0.0, 0.0, 0.5); // the quadrotor's start
        app.camera.distance = 2.0;
        app.camera.pitch = 0.9;
    }
    h.run_ok();
    let app = h.state();
    let ([w, height], pixels) = app.scene_pixels().expect("the view was rendered");
    assert_eq!([w, height], app.view_size);
    // The quadrotor's body sits at the camera target, which projects to the centre.
    let quad = app.camera.project(Vec3::new(0.0, 0.0, 0.5), [w, height]).unwrap();
    assert!((quad[0] - w as f32 / 2.0).abs() < 1.0 && (quad[1] - height as f32 / 2.0).abs() < 1.0);
    let body = pixel(&pixels, w, quad[0], quad[1]);
    assert!(body.iter().all(|&c| c > 90), "the light-grey body is drawn at its projection: {body:?}");
    let mut luma: Vec<u8> = pixels.chunks_exact(4).map(|p| p[1]).collect();
    luma.sort_unstable();
    assert!(luma[luma.len() / 2] < 45, "most of the view is dark background and grid: median {}", luma[luma.len() / 2]);

    // The reference spiral, seen from far above, is drawn in blue along its projected path.
    {
        let app = h.state_mut();
        app.camera.target = Vec3::new(0.0, 0.0, 1.0);
        app.camera.distance = 12.0;
        app.camera.pitch = 1.45;
    }
    h.run_ok();
    let app = h.state();
    let ([w, height], pixels) = app.scene_pixels().unwrap();
    let reference = &app.live.scenario.trajectory;
    let mut blue = 0;
    let samples = [0.5, 1.5, 2.5, 3.5, 4.5, 5.5, 6.5, 7.5];
    for t in samples {
        let p = reference.reference(t).position.as_vec3();
        let [x, y] = app.camera.project(p, [w, height]).unwrap();
        // Lines are one pixel wide and anti-aliased: look in a 5×5 neighbourhood for the bluest pixel.
        let best = (-2..=2)
            .flat_map(|dx| (-2..=2).map(move |dy| (dx as f32, dy as f32)))
            .map(|(dx, dy)| {
                pixel(&pixels, w, (x + dx).clamp(0.0, w as f32 - 1.0), (y + dy).clamp(0.0, height as f32 - 1.0))
            })
            .max_by_key(|c| i32::from(c[2]) - i32::from(c[0]))
            .unwrap();
        if best[2] > 120 && i32::from(best[2]) > i32::from(best[0]) + 40 {
            blue += 1;
        }
    }
    assert!(blue >= samples.len() - 1, "the spiral is blue where it projects ({blue} of {})", samples.len());
}

#[test]
fn a_scenario_that_fails_to_load_is_shown_in_the_app() {
    let options = AppOptions {
        load_error: Some("bad.toml: vehicle.mass = -1 kg is out of range: allowed (0, 1000] kg".into()),
        ..AppOptions::default()
    };
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .with_max_steps(12)
        .wgpu()
        .build_eframe(move |cc| QuadsimApp::new(cc, options));
    h.run_ok();
    let said = h.get_by_label_contains("could not open the scenario: bad.toml: vehicle.mass").rect();
    assert!(said.top() < 120.0, "said at the top of the panel, where it is seen: {said:?}");
    assert_eq!(h.state().bench.settings, Scenario::paper(), "the app opens the paper's experiment instead");
    h.get_by_label("Dismiss").click();
    h.run_ok();
    assert!(h.query_by_label_contains("could not open the scenario").is_none(), "until dismissed");
}

#[test]
fn a_run_that_diverges_in_live_play_stops_with_its_cause_and_can_be_exported() {
    // The literal eq. 16 observer diverges at 0.71 s.
    let s = Scenario::paper()
        .with_overrides(&["sim.duration=3".into(), "controller.observer_feed=paper-eq16".into()])
        .unwrap();
    let mut h = harness(s);
    h.state_mut().live.advance_to(3.0, Duration::from_secs(60));
    h.run_ok();
    assert!(!h.state().live.running(), "the live run stopped");
    assert!(h.query_by_label_contains("DIVERGED at t = 0.").is_some(), "the cause is shown");
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("diverged.rrd");
    h.state_mut().export_recording(&rrd).unwrap();
    h.state_mut().poll_export(true).unwrap().unwrap();
    let contents = crate::recording::read(&rrd);
    assert!(contents.has_footer);
    assert!(contents.texts["events"].contains("diverged at t ="), "{}", contents.texts["events"]);
}

/// Everything the 3D view draws is finite.
fn geometry_is_finite(app: &QuadsimApp) -> bool {
    let g = app.geometry();
    g.triangles.iter().chain(&g.lines).all(|v| v.position.iter().chain(&v.color).all(|x| x.is_finite()))
}

#[test]
fn random_slider_moves_never_panic_nor_draw_nan() {
    // A seeded walk over every slider of the panel: each step sets one slider to a random point of its
    // range (ends included), plays a little, and checks the 3D view's geometry and the plotted history.
    let mut h = harness(Scenario::paper().with_overrides(&["sim.duration=2".into()]).unwrap());
    let mut rng = quadsim::support::rng::SplitMix64::new(20261214);
    let mut moved = 0;
    for step in 0..240 {
        let sliders: Vec<(String, f64, f64)> = h
            .query_all_by_role(Role::Slider)
            .filter_map(|n| {
                let node = n.accesskit_node();
                Some((node.label()?.to_string(), node.min_numeric_value()?, node.max_numeric_value()?))
            })
            .collect();
        assert!(!sliders.is_empty());
        let (label, lo, hi) = &sliders[(rng.next_u64() % sliders.len() as u64) as usize];
        let u = rng.uniform();
        let value = match rng.next_u64() % 4 {
            0 => *lo,
            1 => *hi,
            _ => lo + (hi - lo) * u,
        };
        if let Some(node) = h.query_all_by_role_and_label(Role::Slider, label).next() {
            node.set_value_accesskit(value);
            moved += 1;
        }
        h.run_ok();
        if step % 20 == 0 {
            let t = h.state().live.time() + 0.2;
            h.state_mut().live.advance_to(t, Duration::from_secs(10));
            h.run_ok();
        }
        let app = h.state();
        assert!(geometry_is_finite(app), "step {step}: {label} = {value} put a non-finite value into the 3D view");
        assert!(
            app.live
                .history
                .records
                .iter()
                .all(|r| r.state.position.is_finite() && r.control.u.iter().all(|u| u.is_finite())),
            "step {step}: {label} = {value} put a non-finite value into the plots"
        );
    }
    assert!(moved > 200, "{moved} slider moves");
}

#[test]
fn wind_and_faults_panel_and_fail_rotor_now() {
    let mut h = harness_sized(short_paper(), 2400.0);
    // The panel: a mean wind through rotor drag reaches the preview.
    h.get_by_label("Wind & faults").click();
    h.run_ok();
    h.get_by_role_and_label(Role::Slider, "Mean wind x").set_value_accesskit(4.0);
    h.run_ok();
    assert!(h.query_by_label_contains("No drag: the wind moves nothing.").is_some(), "says why nothing moves yet");
    h.get_by_role_and_label(Role::Slider, "Rotor drag (linear)").set_value_accesskit(0.5);
    h.run_ok();
    assert_eq!(h.state().bench.settings.wind.mean.to_array(), [4.0, 0.0, 0.0]);
    assert!(h.state_mut().wait_for_preview(WAIT));
    h.get_by_label("Add a rotor fault").click();
    h.run_ok();
    assert_eq!(h.state().bench.settings.faults.rotors.len(), 1, "a scheduled fault is added");
    // Live: rotor 3 fails to η = 0 now; the run's rotor stops and the view paints it red.
    h.state_mut().live.advance_to(1.0, WAIT);
    h.get_by_role_and_label(Role::Slider, "Live fault rotor").set_value_accesskit(3.0);
    h.get_by_role_and_label(Role::Slider, "Live fault η").set_value_accesskit(0.0);
    h.run_ok();
    h.get_by_label("Fail rotor now").click();
    h.run_ok();
    h.state_mut().live.advance_to(1.2, WAIT);
    h.run_ok();
    let app = h.state();
    let last = app.live.last.expect("a step");
    assert_eq!(last.rotor_effectiveness[..4], [1.0, 1.0, 0.0, 1.0]);
    let fault = quadsim::gui::scene::srgb(quadsim::gui::scene::style::FAULT_COLOR, 1.0);
    assert!(app.geometry().triangles.iter().any(|v| v.color == fault), "the stopped rotor is drawn magenta");
    assert!(app.bench.settings.faults.rotors.iter().all(|f| f.rotor == 1), "the live fault is not a setting");
}

#[test]
fn sensors_panel_moves_the_preview_and_the_live_run_loses_position_on_demand() {
    let scenario = Scenario::load(&crate::common::root().join("scenarios/mocap_mems.toml"), &[])
        .unwrap()
        .with_overrides(&[
            "sim.duration=8".into(),
            "metrics.transient=2".into(),
            "controller.kind=smc-eso".into(),
            // The sensors' panel on the ideal wrench: on real rotors these gains saturate and diverge.
            "vehicle.actuation=wrench".into(),
        ])
        .unwrap();
    let mut h = harness_sized(scenario, 3400.0);
    let before = h.state().preview.as_ref().unwrap().metrics.clone();
    // The section is open from the start for a scenario on sensors.
    // A gyro a hundred times noisier than the MPU-6000's: the belief's attitude gets noisier.
    h.get_by_role_and_label(Role::Slider, "Gyro noise density").set_value_accesskit(1e-2);
    h.run_ok();
    assert_eq!(h.state().bench.settings.sensors.gyro.noise_density, 1e-2);
    assert!(h.state_mut().wait_for_preview(WAIT));
    h.run_ok();
    let after = h.state().preview.as_ref().unwrap().metrics.clone();
    let tilt = |m: &quadsim::Metrics| m.belief_attitude_rmse_deg.unwrap()[0];
    assert!(tilt(&after) > 2.0 * tilt(&before), "belief roll RMSE {} → {}", tilt(&before), tilt(&after));
    assert!(
        h.query_all_by_label_contains("belief position RMSE").next().is_some(),
        "the grids show the belief's metrics"
    );
    // Live: the believed pose is drawn as a ghost; "Lose position now" cuts the fixes of the live run.
    h.state_mut().live.advance_to(1.0, WAIT);
    h.run_ok();
    let ghost = quadsim::gui::scene::srgb(quadsim::gui::scene::style::BELIEF_COLOR, 0.35);
    assert!(h.state().geometry().triangles.iter().any(|v| v.color == ghost), "the belief's ghost");
    h.get_by_label("Lose position now").click();
    h.run_ok();
    h.state_mut().live.advance_to(2.0, WAIT);
    let lost = h.state().live.sim.metrics().position_fixes_lost_fraction.unwrap();
    // 3 s from t = 1 s: every fix from then to 2 s, 100 of 201.
    assert!((lost - 100.0 / 201.0).abs() < 0.01, "{lost}");
    assert!(h.state().bench.settings.sensors.position.outages.is_empty(), "the live outage is not a setting");
}

#[test]
fn the_preview_brings_a_robustness_band_that_moves_with_its_spreads() {
    let mut h = harness_sized(short_paper(), 2400.0);
    // A gain moved: the new preview comes with its band of 1 + 8 runs.
    h.get_by_role_and_label(Role::Slider, "Position k_s").set_value_accesskit(2.0);
    h.run_ok();
    assert!(h.state_mut().wait_for_band(WAIT), "the band arrives");
    h.run_ok();
    let members = |app: &QuadsimApp| -> Vec<quadsim::Metrics> {
        app.band().expect("a band").members.iter().map(|m| m.metrics.clone()).collect()
    };
    let before = members(h.state());
    assert_eq!(before.len(), 9, "the nominal run and the default 8 perturbed ones");
    let alone = quadsim::Simulation::new(&h.state().bench.settings).run(&mut ());
    assert_eq!(before[0].position_rmse_m, alone.position_rmse_m, "member 0 is the settings' own run");
    let a = h.state().previous.as_ref().unwrap().metrics.clone();
    assert!(h.query_by_label_contains("band worst").is_some(), "the grid shows the band's worst");
    assert!(h.query_by_label_contains("band: 9 runs").is_some());
    let faint = quadsim::gui::scene::srgb(quadsim::gui::scene::style::BAND_COLOR, 0.18);
    assert!(h.state().geometry().lines.iter().any(|v| v.color == faint), "the members' paths are drawn");

    // A wider mass spread: the perturbed members move, the nominal run does not.
    h.get_by_role_and_label(Role::Slider, "Mass spread").set_value_accesskit(40.0);
    h.run_ok();
    assert_eq!(h.state().band_spec.spreads.mass, 0.4);
    assert!(h.state_mut().wait_for_band(WAIT));
    h.run_ok();
    let after = members(h.state());
    assert_eq!(after.len(), 9);
    assert_eq!(after[0].position_rmse_m, before[0].position_rmse_m, "the nominal run stays");
    let still = &h.state().previous.as_ref().unwrap().metrics;
    assert_eq!(still.position_rmse_m, a.position_rmse_m, "a band slider is not a new A/B comparison");
    let moved = (1..9).filter(|&i| after[i].position_rmse_m != before[i].position_rmse_m).count();
    assert_eq!(moved, 8, "every perturbed member moves with the spread");
    // Fewer members: the band shrinks to match.
    h.get_by_role_and_label(Role::Slider, "Band members").set_value_accesskit(3.0);
    h.run_ok();
    assert!(h.state_mut().wait_for_band(WAIT));
    assert_eq!(members(h.state()).len(), 4);
}

#[test]
fn the_band_envelope_holds_every_member_sample_in_stepped_buckets() {
    // Three members whose position error is known at each sample: e_x = (k + 1) sin(i), k the member.
    let scenario = Scenario::paper().with_overrides(&["sim.duration=20".into()]).unwrap();
    let band = quadsim::analysis::band::predict_band(
        &scenario,
        &quadsim::analysis::band::BandSpec { members: 2, ..Default::default() },
        &|| false,
        &|_| {},
    )
    .unwrap()
    .unwrap();
    let mut band = band;
    for (k, m) in band.members.iter_mut().enumerate() {
        for (i, r) in m.trace.records.iter_mut().enumerate() {
            r.state.position.x = r.reference.position.x + (k as f64 + 1.0) * (i as f64).sin();
        }
    }
    band.members[2].trace.records.truncate(500); // a member that diverged at 10 s
    let (t, low, high) = quadsim::gui::envelope(&band, &|r| r.position_error().x);
    let n = band.members[0].trace.records.len(); // 1000 samples at 50 Hz
    assert_eq!(n, 1000);
    let stride = n.div_ceil(300);
    assert_eq!(t.len(), 2 * n.div_ceil(stride), "two points per bucket");
    for (b, start) in (0..n).step_by(stride).enumerate() {
        let end = (start + stride).min(n);
        let values: Vec<f64> = (start..end)
            .flat_map(|i| (0..3).filter(move |&k| k < 2 || i < 500).map(move |k| (k as f64 + 1.0) * (i as f64).sin()))
            .collect();
        let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let records = &band.members[0].trace.records;
        assert_eq!((t[2 * b], t[2 * b + 1]), (records[start].t, records[end - 1].t), "bucket {b} spans its samples");
        for j in [2 * b, 2 * b + 1] {
            assert!(
                (low[j] - lo).abs() < 1e-12 && (high[j] - hi).abs() < 1e-12,
                "bucket {b}: {} {} against {lo} {hi}",
                low[j],
                high[j]
            );
        }
    }
}

#[test]
fn undo_and_redo_walk_the_settings_back_and_forth() {
    let mut h = harness(short_paper());
    let original = h.state().bench.settings.controller.position.k_s;
    assert!(!h.state().bench.can_undo());
    for value in [2.0, 3.0] {
        h.get_by_role_and_label(Role::Slider, "Position k_s").set_value_accesskit(value);
        h.run_ok();
    }
    let k_s = |h: &Harness<'static, QuadsimApp>| h.state().bench.settings.controller.position.k_s.x;
    assert_eq!(k_s(&h), 3.0);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run_ok();
    assert_eq!(k_s(&h), 2.0, "Ctrl+Z: one step back");
    assert!(h.query_by_label_contains("undid position.k_s 3 -> 2").is_some(), "the status says what was undone");
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run_ok();
    assert_eq!(h.state().bench.settings.controller.position.k_s, original, "back to the scenario's gains");
    assert!(!h.state().bench.can_undo());
    h.key_press_modifiers(egui::Modifiers::COMMAND | egui::Modifiers::SHIFT, egui::Key::Z);
    h.run_ok();
    assert_eq!(k_s(&h), 2.0, "Ctrl+Shift+Z: redone");
    // The preview follows: it is the run of the redone settings.
    assert!(h.state_mut().wait_for_preview(WAIT));
    let alone = quadsim::Simulation::new(&h.state().bench.settings).run(&mut ());
    assert_eq!(h.state().preview.as_ref().unwrap().metrics.position_rmse_m, alone.position_rmse_m);
    // A new change after an undo drops what could be redone; the Redo button is then disabled.
    h.get_by_label("Undo").click();
    h.run_ok();
    h.get_by_role_and_label(Role::Slider, "Position k_s").set_value_accesskit(1.5);
    h.run_ok();
    assert!(!h.state().bench.can_redo());
    assert_eq!(k_s(&h), 1.5);
}

#[test]
fn a_drag_is_one_step_back_however_many_values_it_passed() {
    let mut history = quadsim::gui::History::default();
    let at = |k: f64| Scenario::paper().with_overrides(&[format!("controller.position.k_s={k}")]).unwrap();
    // A drag from 0.5 through 1, 1.5 to 2 (pointer held), released, then a typed 3.
    history.changed(at(0.5), true);
    history.changed(at(1.0), true);
    history.changed(at(1.5), true);
    history.released();
    history.changed(at(2.0), false);
    let now = at(3.0);
    let back = history.undo(&now).unwrap();
    assert_eq!(back.controller.position.k_s.x, 2.0, "the typed value is its own step");
    let back = history.undo(&back).unwrap();
    assert_eq!(back.controller.position.k_s.x, 0.5, "the whole drag is one step");
    assert!(history.undo(&back).is_none());
    let forward = history.redo(&back).unwrap();
    assert_eq!(forward.controller.position.k_s.x, 2.0);
}

#[test]
fn three_pinned_runs_are_labelled_overlaid_and_restored() {
    let mut h = harness_sized(short_paper(), 2400.0);
    let mut pinned_at = Vec::new();
    for value in [1.0, 2.0, 3.0] {
        h.get_by_role_and_label(Role::Slider, "Position k_s").set_value_accesskit(value);
        h.run_ok();
        // The whole preview, its band included, before the click (the grid's columns move the button).
        assert!(h.state_mut().wait_for_band(WAIT));
        h.run_ok();
        h.get_by_label("Pin B").click();
        h.run_ok();
        assert_eq!(h.state().bench.pinned.len(), pinned_at.len() + 1, "pinned at k_s = {value}");
        pinned_at.push(h.state().bench.settings.clone());
    }
    let app = h.state();
    assert_eq!(app.bench.pinned.len(), 3);
    assert_eq!(app.bench.pinned.iter().map(|p| p.name.as_str()).collect::<Vec<_>>(), ["P1", "P2", "P3"]);
    for (p, s) in app.bench.pinned.iter().zip(&pinned_at) {
        assert_eq!(&p.preview.scenario, s, "{} keeps its settings", p.name);
        let alone = quadsim::Simulation::new(s).run(&mut ());
        assert_eq!(p.preview.metrics.position_rmse_m, alone.position_rmse_m, "{} keeps its run", p.name);
    }
    // Labels name what differs from the current settings (k_s = 3), the pinned value first.
    assert!(h.query_by_label("position.k_s 1 -> 3").is_some());
    assert!(h.query_by_label("position.k_s 2 -> 3").is_some());
    assert!(h.query_by_label("the current settings").is_some(), "P3 is the current settings");
    // Each has a column in the grid and a path in its colour.
    for name in ["P1", "P2", "P3"] {
        assert!(h.query_all_by_label(name).count() >= 2, "{name}: its list entry and its grid column");
    }
    let geometry = h.state().geometry();
    for p in &h.state().bench.pinned {
        let c = quadsim::gui::scene::srgb(p.color, 0.8);
        assert!(geometry.lines.iter().any(|v| v.color == c), "{}'s path is drawn", p.name);
    }
    // Restore P1: its settings come back, as one undo step, and the labels follow.
    h.get_by_label("Restore P1").click();
    h.run_ok();
    assert_eq!(h.state().bench.settings, pinned_at[0]);
    assert!(h.query_by_label("position.k_s 3 -> 1").is_some(), "P3 now differs from the current settings");
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run_ok();
    assert_eq!(h.state().bench.settings, pinned_at[2], "the restore is undone in one step");
    // × forgets a run.
    h.get_by_label("× P1").click();
    h.run_ok();
    assert_eq!(h.state().bench.pinned.iter().map(|p| p.name.as_str()).collect::<Vec<_>>(), ["P2", "P3"]);
}

#[test]
fn undo_in_the_middle_of_a_drag_makes_the_rest_of_the_drag_a_step_of_its_own() {
    let mut history = quadsim::gui::History::default();
    let at = |k: f64| Scenario::paper().with_overrides(&[format!("controller.position.k_s={k}")]).unwrap();
    history.changed(at(0.5), true);
    let back = history.undo(&at(1.0)).unwrap(); // Ctrl+Z with the pointer still down
    assert_eq!(back.controller.position.k_s.x, 0.5);
    history.changed(at(0.5), true); // the drag goes on from the undone value
    assert!(history.undo(&at(2.0)).is_some(), "the rest of the drag is a step of its own");
}

#[test]
fn a_pitch_step_test_shows_its_step_metrics_and_a_slider_moves_them() {
    let scenario = Scenario::load(std::path::Path::new("scenarios/pitch_step.toml"), &[]).unwrap();
    let mut h = harness_sized(scenario, 2400.0);
    let before = h.state().preview.as_ref().unwrap().metrics.clone();
    assert_eq!(before.step_axis.as_deref(), Some("pitch"));
    assert!(h.query_by_label_contains("step overshoot (%)").is_some(), "the grid leads with the step metrics");
    let shown = quadsim::metrics::format_value(before.step_overshoot_pct);
    assert!(h.query_all_by_label_contains(&shown).next().is_some(), "the grid shows the overshoot {shown}");
    h.get_by_label("Test signal").click();
    h.run_ok();
    h.get_by_role_and_label(Role::Slider, "Test amplitude").set_value_accesskit(2.0);
    h.run_ok();
    assert_eq!(h.state().bench.settings.trajectory.test.amplitude, 2.0);
    assert!(h.state_mut().wait_for_preview(WAIT));
    h.run_ok();
    let after = h.state().preview.as_ref().unwrap().metrics.clone();
    let expected = quadsim::Simulation::new(&h.state().bench.settings).run(&mut ());
    assert_eq!(after.step_overshoot_pct, expected.step_overshoot_pct, "the app's metrics are the library's");
    assert_eq!(after.step_rise_time_s, expected.step_rise_time_s);
    assert_ne!(after.step_overshoot_pct, before.step_overshoot_pct, "a smaller step stays nearer the boundary layer");
    assert!(h.query_by_label_contains("the position loop is off").is_some());
    // The margins shown are the library's for the same settings.
    let model =
        quadsim::analysis::margins::LoopModel::new(&h.state().bench.settings, quadsim::control::Loop::Attitude, 1);
    let m = model.unwrap().margins();
    let (pm, f) = (m.phase_margin_deg.unwrap(), m.gain_crossover_hz.unwrap());
    assert!(h.query_all_by_label_contains(&format!("{pm:.1}° at {f:.2} Hz")).count() >= 1, "phase margin {pm:.1}°");
    assert!(h.query_all_by_label_contains(&format!("{:.1} dB", m.gain_margin_db.unwrap())).count() >= 1);
}

#[test]
fn pinned_runs_export_together_each_under_its_name() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = Scenario::load(std::path::Path::new("scenarios/pitch_step.toml"), &[]).unwrap();
    let mut h = harness_sized(scenario, 2400.0);
    let rrd = dir.path().join("pinned.rrd");
    assert!(h.state_mut().export_pinned(&rrd).is_err(), "nothing pinned yet");
    assert!(!rrd.exists());
    for value in [2.0, 8.0, 4.0] {
        h.get_by_role_and_label(Role::Slider, "Attitude k_s").set_value_accesskit(value);
        h.run_ok();
        assert!(h.state_mut().wait_for_band(WAIT));
        h.run_ok();
        if value != 4.0 {
            assert!(h.state_mut().pin_current().is_some());
        }
    }
    assert!(h.query_by_label("Export with pinned").is_some());
    let current = h.state().bench.settings.clone();
    let pinned: Vec<Scenario> = h.state().bench.pinned.iter().map(|p| p.preview.scenario.clone()).collect();
    h.state_mut().export_pinned(&rrd).unwrap();
    h.run_ok();
    assert!(h.state_mut().poll_export(true).expect("an export was running").is_ok());
    let contents = crate::recording::read(&rrd);
    assert!(contents.has_footer && contents.has_blueprint);
    assert_eq!(current.controller.attitude.k_s, glam::DVec3::splat(4.0));
    for (name, scenario) in [("current", &current), ("P1", &pinned[0]), ("P2", &pinned[1])] {
        // Each run under its name is its settings' own run, step for step.
        let rows = &contents.scalars[&format!("{name}/attitude/error")];
        let mut sim = quadsim::Simulation::new(scenario);
        let mut trace = quadsim::Trace::new(1, sim.total_steps());
        let metrics = sim.run(&mut trace);
        assert_eq!(rows.len(), trace.records.len(), "{name}");
        let deg = 180.0 / std::f64::consts::PI;
        assert_eq!(rows.last().unwrap().1, (trace.records.last().unwrap().attitude_error() * deg).to_array().to_vec());
        assert!(
            contents.texts[&format!("{name}/metrics")]
                .contains(&quadsim::metrics::format_value(metrics.step_overshoot_pct))
        );
    }
}

/// The Tune panel runs `quadsim tune`'s optimiser on the pitch step: the result, pinned, beats the start on
/// the panel's objective and is the library's tuning of the same settings; Accept makes it the current
/// settings in one undo step; a stopped tuning is offered too and Discard forgets it.
#[test]
fn tuning_from_the_app_improves_the_objective_and_can_be_accepted() {
    let scenario = Scenario::load(std::path::Path::new("scenarios/pitch_step.toml"), &[]).unwrap();
    let start = scenario.clone();
    let mut h = harness_sized(scenario, 2400.0);
    assert_eq!(h.state().tuner.params, "controller.attitude.c[1], controller.attitude.k_s[1]", "the tested axis");
    h.get_by_role_and_label(Role::Slider, "Budget (evaluations)").set_value_accesskit(12.0);
    h.run_ok();
    assert_eq!(h.state().tuner.budget, 12);
    h.get_by_label("Start tuning").click();
    h.run_ok();
    // The frames above may already have taken the finished tuning in.
    h.state_mut().poll_tuning(true);
    h.run_ok();
    let name = h.state().tuner.offer.as_ref().expect("the tuning finished and is offered").name.clone();
    let app = h.state();
    let objective = quadsim::analysis::spec::Objective::parse(&app.tuner.objective).unwrap();
    let pinned = app.bench.pinned.iter().find(|p| p.name == name).expect("the result is pinned");
    let before = objective.eval(&quadsim::Simulation::new(&start).run(&mut ()));
    let after = objective.eval(&quadsim::Simulation::new(&pinned.preview.scenario).run(&mut ()));
    assert!(after < before, "the tuned objective {after} is below the start's {before}");
    assert_eq!(objective.eval(&pinned.preview.metrics), after, "the pinned run is its settings' run");
    let spec = app.tuner.spec(&start).unwrap();
    let library = quadsim::analysis::tune::optimise(&start, &spec, &Default::default()).unwrap();
    assert_eq!(pinned.preview.scenario, library.tuned, "the app's tuning is the library's");
    assert_eq!(library.best_cost, after);
    let costs = h.state().tuner.offer.as_ref().map(|o| (o.start_cost, o.best_cost)).unwrap();
    assert_eq!(costs, (before, after));
    assert!(h.query_by_label_contains("best objective so far").is_some(), "the cost curve's heading");
    // Accept: the tuned settings become the current ones, and Ctrl+Z goes back to the start.
    h.get_by_label(&format!("Accept {name}")).click();
    h.run_ok();
    assert_eq!(h.state().bench.settings, library.tuned);
    assert!(h.state().tuner.offer.is_none());
    assert!(h.query_by_label(&format!("Accept {name}")).is_none());
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run_ok();
    assert_eq!(h.state().bench.settings, start);

    // A stopped tuning is offered with its best point so far; Discard forgets it.
    h.state_mut().tuner.budget = 400;
    h.state_mut().start_tuning();
    h.state().tuner.stop();
    let stopped = h.state_mut().poll_tuning(true);
    let stopped = stopped.unwrap_or_else(|| panic!("a stopped tuning ends: {:?}", h.state().tuner.error));
    h.run_ok();
    assert!(h.state().tuner.offer.as_ref().is_some_and(|o| o.stopped));
    h.get_by_label(&format!("Discard {stopped}")).click();
    h.run_ok();
    assert!(h.state().bench.pinned.iter().all(|p| p.name != stopped));
    assert_eq!(h.state().bench.pinned.len(), 1);

    // Opening another scenario while a tuning runs stops it and drops its result: it tuned settings that
    // are gone.
    h.state_mut().start_tuning();
    assert!(h.state().tuner.running());
    h.state_mut().open(std::path::Path::new("scenarios/altitude_step.toml"));
    assert!(h.state_mut().poll_tuning(true).is_none());
    assert!(h.state().tuner.offer.is_none() && !h.state().tuner.running());
    assert_eq!(h.state().bench.pinned.len(), 1, "nothing pinned");
    assert_eq!(h.state().tuner.params, "controller.position.c[2], controller.position.k_s[2]", "z's gains now");

    // An objective that is no metric is the panel's error, naming it; nothing starts. (The new scenario's
    // preview first: its arrival moves the panel, and a click aimed before it would miss the button.)
    assert!(h.state_mut().wait_for_preview(WAIT));
    h.run_ok();
    h.state_mut().tuner.objective = "overshoot".into();
    h.get_by_label("Start tuning").click();
    h.run_ok();
    assert!(!h.state().tuner.running());
    let error = h.state().tuner.error.clone();
    assert!(error.as_deref().is_some_and(|e| e.contains("`overshoot` is not a metric")), "{error:?}");
    assert!(h.query_by_label_contains("`overshoot` is not a metric").is_some(), "the panel shows {error:?}");
}

/// eframe's storage in memory, as the app sees it at exit and at the next start.
#[derive(Default)]
struct MemoryStorage(std::collections::HashMap<String, String>);

impl eframe::Storage for MemoryStorage {
    fn get_string(&self, key: &str) -> Option<String> {
        self.0.get(key).cloned()
    }
    fn set_string(&mut self, key: &str, value: String) {
        self.0.insert(key.into(), value);
    }
    fn remove_string(&mut self, key: &str) {
        self.0.remove(key);
    }
    fn flush(&mut self) {}
}

/// The app at exit stores its session; the next app started with it has the same settings and pinned runs,
/// each its settings' own run, and numbers new pins after them; Reset to scenario goes back to the
/// scenario as opened (one undo step); a session file saved and opened gives the same session, and a bad
/// one names its key and changes nothing.
#[test]
fn the_session_is_restored_at_start_and_saved_as_a_file() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = Scenario::load(std::path::Path::new("scenarios/pitch_step.toml"), &[]).unwrap();
    let mut h = harness_sized(scenario.clone(), 2400.0);
    for value in [2.0, 8.0] {
        h.get_by_role_and_label(Role::Slider, "Attitude k_s").set_value_accesskit(value);
        h.run_ok();
        assert!(h.state_mut().wait_for_preview(WAIT));
        h.run_ok();
        assert!(h.state_mut().pin_current().is_some());
    }
    h.get_by_role_and_label(Role::Slider, "Attitude k_s").set_value_accesskit(4.0);
    h.run_ok();
    let (settings, session) = (h.state().bench.settings.clone(), h.state().bench.session());
    let mut storage = MemoryStorage::default();
    eframe::App::save(h.state_mut(), &mut storage);
    let text =
        eframe::Storage::get_string(&storage, quadsim::gui::session::STORAGE_KEY).expect("the app stored its session");

    // The next start, on the paper's experiment, restores it.
    let mut next =
        harness_with(AppOptions { session: Some(text), ..AppOptions::default() }, egui::vec2(1280.0, 2400.0));
    let app = next.state();
    assert_eq!(app.bench.settings, settings);
    assert_eq!(app.bench.session(), session);
    assert_eq!(app.bench.pinned.iter().map(|p| p.name.as_str()).collect::<Vec<_>>(), ["P1", "P2"]);
    for p in &app.bench.pinned {
        let alone = quadsim::Simulation::new(&p.preview.scenario).run(&mut ());
        assert_eq!(p.preview.metrics.step_overshoot_pct, alone.step_overshoot_pct, "{} flies again", p.name);
    }
    assert!(next.query_by_label_contains("restored the last session").is_some());
    assert_eq!(next.state_mut().pin_current().as_deref(), Some("P3"), "new pins come after the restored ones");

    // Reset to scenario: the pitch step as opened, as one undo step.
    next.get_by_label("Reset to scenario").click();
    next.run_ok();
    assert_eq!(next.state().bench.settings, scenario);
    assert_eq!(next.state().bench.pinned.len(), 3, "pinned runs stay");
    next.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    next.run_ok();
    assert_eq!(next.state().bench.settings, settings);

    // As a file: what is saved opens as the same session.
    let file = dir.path().join("session.toml");
    next.state_mut().save_session(&file).unwrap();
    let saved = next.state().bench.session();
    let reread = quadsim::gui::session::Session::load(&file).unwrap();
    assert_eq!(reread, saved);
    assert!(std::fs::read_to_string(&file).unwrap().contains("[[pinned]]"));
    assert!(next.state_mut().save_session(dir.path()).is_err(), "a folder is not replaced");
    let mut h2 = harness_sized(short_paper(), 2400.0);
    h2.state_mut().open_session(&file).unwrap();
    assert_eq!(h2.state().bench.session(), saved);

    // A bad value inside a pinned run's settings names the file, the table and the key; so does an unknown
    // key and a name out of range; nothing changes.
    let text = std::fs::read_to_string(&file).unwrap();
    let (head, runs) = text.split_at(text.find("[[pinned]]").expect("pinned runs"));
    let bad_file = dir.path().join("bad.toml");
    let before = h2.state().bench.session();
    for (bad, expected) in [
        (runs.replacen("boundary_layer = 0.1", "boundary_layer = -1.0", 1), "[pinned[0].settings]"),
        (runs.replacen("color =", "colour =", 1), "`pinned[0].colour` is not a session key"),
        (runs.replacen("name = \"P1\"", "name = \"P18446744073709551615\"", 1), "pinned[0].name"),
    ] {
        assert_ne!(bad, runs, "the edit for {expected} applies");
        std::fs::write(&bad_file, format!("{head}{bad}")).unwrap();
        let error = format!("{:#}", h2.state_mut().open_session(&bad_file).unwrap_err());
        assert!(error.contains("bad.toml") && error.contains(expected), "{error}");
        assert_eq!(h2.state().bench.session(), before);
    }
    let error = format!(
        "{:#}",
        quadsim::gui::session::Session::parse(
            &format!("{head}{}", runs.replacen("boundary_layer = 0.1", "boundary_layer = -1.0", 1)),
            "s"
        )
        .unwrap_err()
    );
    assert!(error.contains("controller.boundary_layer"), "the key is named: {error}");
}

/// The Bode plot's data are the library's loop gain for the loop chosen; the locus passes through the
/// observer's poles as they are.
#[test]
fn the_bode_plot_and_the_locus_are_the_librarys() {
    let mut h = harness_sized(short_paper(), 2400.0);
    h.get_by_role_and_label(Role::ComboBox, "Bode plot of").click();
    h.run_ok();
    h.get_by_role_and_label(Role::Button, "position z").click();
    h.run_ok();
    let app = h.state();
    let points = app.loops.bode_points().expect("z has a linear model");
    let model =
        quadsim::analysis::margins::LoopModel::new(&app.bench.settings, quadsim::control::Loop::Position, 2).unwrap();
    let (f, db, deg) = (points[123][0], points[123][1], points[123][2]);
    let omega = 2.0 * std::f64::consts::PI * 10f64.powf(f);
    let l = model.loop_gain(omega);
    assert!((20.0 * l.norm().log10() - db).abs() < 1e-9, "{db} dB");
    // The same angle, whole turns apart: the remainder of their difference is 0 or 360.
    let rest = (l.arg().to_degrees() - deg).rem_euclid(360.0);
    assert!(rest.min(360.0 - rest) < 1e-9, "{deg}° against {}° (mod 360)", l.arg().to_degrees());
    // The phase is shown so that it reads −180° + PM at the gain crossover.
    let m = model.margins();
    let fc = m.gain_crossover_hz.unwrap().log10();
    let near = points.iter().min_by(|a, b| (a[0] - fc).abs().total_cmp(&(b[0] - fc).abs())).unwrap();
    let pm = m.phase_margin_deg.unwrap();
    assert!((near[2] - (-180.0 + pm)).abs() < 2.0, "{}° at the crossover, PM {pm}°", near[2]);
    // The locus is drawn for the observer's own error polynomial: it passes through its poles.
    let poles = &app.loops.observers[app.loops.locus_observer].poles;
    let locus = app.loops.locus_points();
    for p in poles {
        let nearest = locus.iter().map(|q| (q[0] - p[0]).hypot(q[1] - p[1])).fold(f64::INFINITY, f64::min);
        assert!(nearest < 1e-3 * p[0].hypot(p[1]), "the pole {p:?} is on the locus ({nearest})");
    }
}

/// The tuning workflow of docs/src/design.md, flown through the app as a user would and photographed (not run by CI:
/// `cargo test --release --test suite -- --ignored readme_workflow` writes `target/readme/*.png`, which
/// go into `assets/readme/` as 256-colour PNGs, the first scaled to 1200 px wide).
#[test]
#[ignore]
fn readme_workflow_screenshots() {
    let out = std::path::Path::new("target/readme");
    std::fs::create_dir_all(out).unwrap();
    let scenario = Scenario::load(std::path::Path::new("scenarios/pitch_step.toml"), &[]).unwrap();
    let scenario_path = Some(std::path::PathBuf::from("scenarios/pitch_step.toml"));
    let options = AppOptions { scenario: Some(scenario), scenario_path, ..AppOptions::default() };
    let mut h = harness_with(options, egui::vec2(1600.0, 1900.0));
    assert!(h.state_mut().wait_for_band(WAIT));
    h.run_ok();
    // Three candidates: the scenario's k_s, a stiffer one and a softer one.
    for value in [5.0, 12.0, 2.5] {
        h.get_by_role_and_label(Role::Slider, "Attitude k_s").set_value_accesskit(value);
        h.run_ok();
        assert!(h.state_mut().wait_for_band(WAIT));
        h.run_ok();
        h.get_by_label("Pin B").click();
        h.run_ok();
    }
    h.get_by_role_and_label(Role::Slider, "Attitude k_s").set_value_accesskit(5.0);
    h.run_ok();
    assert!(h.state_mut().wait_for_band(WAIT));
    h.state_mut().live.advance_to(2.0, Duration::from_secs(60));
    h.run_ok();
    h.render().unwrap().save(out.join("workflow_pinned.png")).unwrap();
    h.get_by_role_and_label(Role::Slider, "Budget (evaluations)").set_value_accesskit(30.0);
    h.run_ok();
    h.get_by_label("Start tuning").click();
    h.run_ok();
    h.state_mut().poll_tuning(true);
    h.run_ok();
    let name = h.state().tuner.offer.as_ref().unwrap().name.clone();
    assert!(h.state_mut().wait_for_band(WAIT));
    h.run_ok();
    // The right panel alone, scrolled to the tuner: its cost curve and the result beside the candidates.
    h.get_by_label(&format!("Accept {name}")).scroll_to_me();
    h.run_ok();
    let shot = h.render().unwrap();
    let (w, height) = shot.dimensions();
    let x = w * 990 / 1600;
    image::imageops::crop_imm(&shot, x, 0, w - x, height).to_image().save(out.join("workflow_tuned.png")).unwrap();
    h.get_by_label(&format!("Accept {name}")).click();
    h.run_ok();
    assert_eq!(
        h.state().bench.settings,
        h.state().bench.pinned.iter().find(|p| p.name == name).unwrap().preview.scenario
    );
}

/// A loaded value outside a slider's span (a 20 kg vehicle; the Mass slider drags over 0.2–10 kg) is left
/// as loaded when its section is drawn, and a value typed past the span is kept within the key's allowed
/// range, not the span's.
#[test]
fn opening_a_section_leaves_loaded_values_beyond_its_sliders_as_they_are() {
    let heavy = short_paper()
        .with_overrides(&[
            "vehicle.mass=20".into(),
            "vehicle.rotors.max_speed=8000".into(),
            "trajectory.radius=30".into(),
        ])
        .unwrap();
    let mut h = harness_sized(heavy.clone(), 4000.0);
    for section in ["Vehicle and model", "Trajectory"] {
        h.get_by_label(section).click();
        h.run_ok();
    }
    assert!(h.query_by_role_and_label(Role::Slider, "Max rotor speed").is_some(), "the section is open");
    let s = &h.state().bench.settings;
    assert_eq!((s.vehicle.params.mass, s.vehicle.rotors.max_speed, s.trajectory.radius), (20.0, 8000.0, 30.0));
    assert_eq!(*s, heavy, "drawing the sliders changed nothing");
    // Typed beyond the span, within the allowed range: kept.
    h.get_by_role_and_label(Role::Slider, "Mass").set_value_accesskit(50.0);
    h.run_ok();
    assert_eq!(h.state().bench.settings.vehicle.params.mass, 50.0);
    // Beyond the allowed range ((0, 1000] kg): held at its edge, so the settings stay valid.
    h.get_by_role_and_label(Role::Slider, "Mass").set_value_accesskit(5000.0);
    h.run_ok();
    assert_eq!(h.state().bench.settings.vehicle.params.mass, 1000.0);
}

/// What the command line warns of, the app says too: a setting that cannot act (wind without drag) under
/// the preview, and a run whose rotors were asked for what they cannot give, beside the live run and B.
#[test]
fn the_app_shows_the_warnings_the_command_line_prints() {
    let windy = short_paper().with_overrides(&["wind.mean=[4, 0, 0]".into()]).unwrap();
    let h = harness(windy.clone());
    assert!(!windy.warnings().is_empty());
    assert!(h.query_by_label_contains("warning: the wind moves nothing").is_some(), "the settings' warning");
    // (8 s of the paper's experiment, with its transient window inside the run.)
    let calm = harness(short_paper().with_overrides(&["metrics.transient=2".into()]).unwrap());
    let said: Vec<String> = calm
        .query_all_by_label_contains("warning:")
        .filter_map(|n| Some(n.accesskit_node().label()?.to_string()))
        .collect();
    assert!(said.is_empty(), "the paper's experiment warns of nothing: {said:?}");

    let saturating =
        Scenario::load(&crate::common::root().join("scenarios/mocap_mems.toml"), &["sim.duration=2".parse().unwrap()])
            .unwrap();
    let mut h2 = harness(saturating);
    h2.state_mut().live.advance_to(1.0, std::time::Duration::from_secs(30));
    h2.run_ok();
    let preview = h2.state().preview.as_ref().unwrap().metrics.clone();
    assert!(preview.rotor_command_unrealisable_fraction > 0.01, "{}", preview.rotor_command_unrealisable_fraction);
    let said = h2.query_all_by_label_contains("asked the rotors for more than they can give").count();
    assert!(said >= 2, "the live run and the preview (B) both say so: {said}");
}

/// The vehicle picker loads a preset into the settings (as `--set vehicle.preset` does), the preview
/// flies it, and the derived figures follow the vehicle.
#[test]
fn the_vehicle_picker_loads_a_preset_and_shows_its_figures() {
    let mut h = harness_sized(short_paper(), 2400.0);
    h.get_by_label("Vehicle and model").click();
    h.run_ok();
    assert!(h.query_by_label_contains("thrust-to-weight 2.55").is_some(), "the paper's vehicle's figures");
    h.get_by_role_and_label(Role::ComboBox, "Vehicle preset").click();
    h.run_ok();
    h.get_by_role_and_label(Role::Button, "x500").click();
    h.run_ok();
    let v = &h.state().bench.settings.vehicle;
    assert_eq!((v.params.mass, v.rotors.max_speed, v.rotors.time_constant_down), (2.0, 1000.0, Some(0.025)));
    assert!(h.query_by_label_contains("thrust-to-weight 1.74").is_some(), "the x500's figures");
    assert!(h.query_by_label_contains("motor bandwidth 12.7 Hz spinning up").is_some());
    assert!(h.state_mut().wait_for_preview(WAIT));
    let preview = &h.state().preview.as_ref().unwrap();
    assert_eq!(preview.scenario.vehicle.params.mass, 2.0, "the preview flies the preset");
}

/// The vehicle section with a preset picked, photographed for review (not run by CI:
/// `cargo test --release --test suite -- --ignored vehicle_panel_screenshot` writes
/// `target/readme/vehicle_panel.png`).
#[test]
#[ignore]
fn vehicle_panel_screenshot() {
    let out = std::path::Path::new("target/readme");
    std::fs::create_dir_all(out).unwrap();
    let scenario = Scenario::load(std::path::Path::new("scenarios/hover_gust.toml"), &[]).unwrap();
    let mut h =
        harness_with(AppOptions { scenario: Some(scenario), ..AppOptions::default() }, egui::vec2(1440.0, 900.0));
    h.get_by_label("Vehicle and model").click();
    h.run_ok();
    h.get_by_role_and_label(Role::ComboBox, "Vehicle preset").click();
    h.run_ok();
    h.get_by_role_and_label(Role::Button, "x500").click();
    h.run_ok();
    assert!(h.state_mut().wait_for_preview(WAIT));
    h.get_by_label("Vehicle preset").scroll_to_me();
    h.run_ok();
    h.render().unwrap().save(out.join("vehicle_panel.png")).unwrap();
}

/// *Design for this vehicle* puts the designed gains into the bench (those `quadsim design` writes) and
/// says what it derived; the preview flies them.
#[test]
fn design_for_this_vehicle_sets_the_designed_gains() {
    let crazyflie =
        short_paper().with_overrides(&["vehicle.preset=crazyflie".into(), "controller.kind=pid".into()]).unwrap();
    let expected = quadsim::analysis::design::design(&crazyflie, quadsim::ControllerKind::Pid).unwrap();
    let mut h = harness(crazyflie);
    h.get_by_label("Design for this vehicle").click();
    h.run_ok();
    assert_eq!(h.state().bench.settings.controller.pid, expected.scenario.controller.pid);
    assert!(h.query_by_label_contains("designed: attitude").is_some(), "it says what it derived");
    assert!(h.state_mut().wait_for_preview(WAIT));
}
