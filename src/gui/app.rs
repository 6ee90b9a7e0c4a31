//! The desktop app: the live run in 3D with its plots, the parameters, the whole-run preview with A/B
//! metrics, and export. The simulation advances in `logic`, never in drawing code; `ui` draws a snapshot.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use eframe::egui;
use image::ImageEncoder as _;

use super::live::LiveRun;
use super::preview::{Preview, PreviewWorker};
use super::scene::{Camera, Geometry, SceneRenderer};
use super::workbench::Workbench;
use super::{panel, plots};
use crate::analysis::band::{Band, BandSpec};
use crate::record::Viewer;
use crate::scenario::Scenario;
use crate::support::mesh::Mesh;
use crate::world::fault::RotorFault;

/// How the app was started.
#[derive(Clone, Debug, Default)]
pub struct AppOptions {
    /// The scenario file opened first (None: the paper's experiment).
    pub scenario_path: Option<PathBuf>,
    /// The scenario itself, already loaded and validated.
    pub scenario: Option<Scenario>,
    /// Screenshot mode: simulate to `at`, render the window once to `path`, exit.
    pub screenshot: Option<ScreenshotRequest>,
    /// Start playing at once.
    pub autoplay: bool,
    /// Why the scenario asked for could not be loaded: shown in the app, which opens the paper's
    /// experiment instead.
    pub load_error: Option<String>,
    /// Start with "Stream to Rerun" on, to this viewer (`quadsim gui --connect`).
    pub viewer: Option<Viewer>,
    /// Why the viewer asked for could not be reached: shown in the app, with the toggle off.
    pub viewer_error: Option<String>,
    /// The last session's text (from eframe's storage), restored at start instead of `scenario`.
    pub session: Option<String>,
}

/// `--screenshot PATH --at SECONDS`.
#[derive(Clone, Debug)]
pub struct ScreenshotRequest {
    pub path: PathBuf,
    pub at: f64,
}

/// Playback speed limits (× real time); the top of the slider means "as fast as it goes".
const MIN_SPEED: f64 = 0.1;
const MAX_SPEED: f64 = 100.0;
/// Wall time a frame may spend simulating.
const FRAME_BUDGET: Duration = Duration::from_millis(6);

/// CPU-side time of the last frame's parts, for the benchmark and the status bar.
#[derive(Clone, Copy, Debug, Default)]
pub struct FrameTimes {
    pub simulate: Duration,
    pub scene_build: Duration,
    /// Vertex and uniform upload and command recording; with a software renderer (lavapipe) the submit
    /// also rasterises, which is GPU work done on the CPU and is counted in `scene_submit`.
    pub scene_upload: Duration,
    pub scene_submit: Duration,
    /// The whole `ui` pass (the scene's parts included), and the plots' share of it.
    pub ui: Duration,
    pub ui_plots: Duration,
}

/// The application state.
pub struct QuadsimApp {
    pub(super) scenario_files: Vec<PathBuf>,
    /// The settings, their origin and history, the pinned runs (see `workbench`).
    pub bench: Workbench,
    pub(super) settings_error: Option<String>,
    /// The run being played.
    pub live: LiveRun,
    pub playing: bool,
    /// Playback speed (× real time); `MAX_SPEED` means as fast as it goes.
    pub speed: f64,
    /// Scrubbed time, or None to follow the live end.
    pub view_time: Option<f64>,
    pub(super) worker: PreviewWorker,
    pub(super) requested: Option<(u64, Scenario, BandSpec)>,
    /// The robustness band the preview predicts beside the nominal run.
    pub band_spec: BandSpec,
    pub(super) envelopes: plots::Envelopes,
    /// The pinned runs' labels and the settings they were made against.
    pub(super) pinned_labels: (Vec<String>, Option<Scenario>),
    /// The Tune panel and the tuning it runs.
    pub tuner: super::tune::Tuner,
    /// The preview of the current settings (B) and of the previous ones (A).
    pub preview: Option<Preview>,
    pub previous: Option<Preview>,
    pub(super) pin_a: bool,
    /// The rotor and effectiveness "Fail rotor now" applies to the live run.
    pub live_fault: RotorFault,
    /// How long "Lose position now" cuts the position fixes of the live run (s).
    pub live_outage: f64,
    /// The loops' margins, Bode plot and observer poles, with the settings (`loops`).
    pub loops: super::loops::Loops,
    pub(super) scene: Option<SceneRenderer>,
    pub(super) texture: Option<egui::TextureId>,
    pub(super) render_state: Option<eframe::egui_wgpu::RenderState>,
    /// The 3D camera.
    pub camera: Camera,
    pub follow: bool,
    /// The last viewport size of the 3D view (pixels).
    pub view_size: [u32; 2],
    pub(super) mesh: Mesh,
    pub(super) export_scenario: String,
    pub(super) export_rrd: String,
    pub(super) export_code: String,
    pub(super) session_path: String,
    pub(super) status: String,
    pub(super) screenshot: Option<ScreenshotRequest>,
    pub(super) screenshot_stage: u32,
    pub(super) screenshot_done: Arc<AtomicBool>,
    /// Timings of the last frame.
    pub frame_times: FrameTimes,
    /// The recording being exported, if one is.
    pub(super) export: Option<super::exports::Export>,
    /// "Stream to Rerun": the viewer the live run streams to, and the address the toggle connects to.
    pub(super) stream: Option<Viewer>,
    pub stream_url: String,
    /// Live runs streamed so far, to number their recordings.
    pub(super) streamed: usize,
}

impl QuadsimApp {
    /// Builds the app; `cc.wgpu_render_state` provides the GPU for the 3D view (without it the view is
    /// replaced by a note).
    pub fn new(cc: &eframe::CreationContext<'_>, options: AppOptions) -> Self {
        let settings = options.scenario.clone().unwrap_or_else(Scenario::paper);
        let ctx = cc.egui_ctx.clone();
        let worker = PreviewWorker::new(move || ctx.request_repaint());
        let render_state = cc.wgpu_render_state.clone();
        let scene = render_state.as_ref().map(|rs| SceneRenderer::new(&rs.device));
        let mut app = Self {
            scenario_files: scenario_files(),
            live: LiveRun::new(settings.clone()),
            loops: super::loops::Loops::new(&settings),
            tuner: super::tune::Tuner::new(&settings),
            bench: Workbench::new(settings, options.scenario_path.clone()),
            settings_error: None,
            playing: options.autoplay,
            speed: 1.0,
            view_time: None,
            worker,
            requested: None,
            band_spec: BandSpec::default(),
            envelopes: plots::Envelopes::default(),
            pinned_labels: (Vec::new(), None),
            preview: None,
            previous: None,
            pin_a: false,
            live_fault: RotorFault { rotor: 1, start: 0.0, effectiveness: 0.5, known: false },
            live_outage: 3.0,
            scene,
            texture: None,
            render_state,
            camera: Camera::default(),
            follow: false,
            view_size: [1, 1],
            mesh: crate::support::mesh::quadrotor(),
            export_scenario: "tuned.toml".into(),
            session_path: "session.toml".into(),
            export_rrd: "tuned.rrd".into(),
            export_code: "controller".into(),
            status: options
                .load_error
                .map(|e| format!("could not open the scenario: {e}"))
                .or(options.viewer_error.map(|e| format!("Stream to Rerun is off: {e}")))
                .unwrap_or_default(),
            screenshot: options.screenshot,
            screenshot_stage: 0,
            screenshot_done: Arc::new(AtomicBool::new(false)),
            frame_times: FrameTimes::default(),
            export: None,
            stream_url: options.viewer.as_ref().map_or_else(|| crate::record::viewer::DEFAULT_URL.into(), Viewer::url),
            stream: options.viewer,
            streamed: 0,
        };
        let restored = match options.session.as_deref().map(|t| super::session::Session::parse(t, "the last session")) {
            Some(Ok(session)) => {
                // Restarts the live run, which streams it when streaming is on.
                app.restore_session(session);
                app.status = "restored the last session (Reset to scenario for the scenario's settings)".into();
                true
            }
            Some(Err(e)) => {
                app.status = format!("could not restore the last session: {e:#}");
                false
            }
            None => false,
        };
        if !restored {
            let first = app.scenario_label();
            app.stream_live(first);
        }
        app.request_preview();
        app
    }

    /// The open scenario's file name, or "paper experiment".
    pub(super) fn scenario_label(&self) -> String {
        self.bench
            .scenario_path
            .as_ref()
            .and_then(|p| p.file_stem())
            .map_or("paper experiment".into(), |s| s.to_string_lossy().into_owned())
    }

    /// Replaces the live run by a new one of `scenario` at t = 0; while streaming, it is a new recording
    /// named after what changed from the run before (so that runs line up side by side in the viewer).
    pub(super) fn start_live(&mut self, scenario: Scenario) {
        let ended = self.live.end_stream();
        self.stream_ended(ended);
        let what = crate::scenario::describe(&self.live.scenario, &scenario).unwrap_or_else(|| "same settings".into());
        self.live = LiveRun::new(scenario);
        self.view_time = None;
        self.stream_live(what);
    }

    /// Asks for a preview of the current settings if they changed and are valid.
    pub(super) fn request_preview(&mut self) {
        if self.requested.as_ref().is_some_and(|(_, s, b)| s == &self.bench.settings && b == &self.band_spec) {
            return;
        }
        match self.bench.settings.validate("settings") {
            Ok(()) => {
                self.settings_error = None;
                self.loops.update(&self.bench.settings);
                let generation = self.worker.request(self.bench.settings.clone(), self.band_spec);
                self.requested = Some((generation, self.bench.settings.clone(), self.band_spec));
            }
            Err(e) => self.settings_error = Some(e.to_string()),
        }
    }

    /// True once the preview of the current settings has arrived (its nominal run; the band may follow).
    pub fn preview_settled(&self) -> bool {
        match (&self.requested, &self.preview) {
            (Some((g, ..)), Some(p)) => p.generation == *g,
            _ => false,
        }
    }

    /// Blocks until the preview of the current settings arrives (tests and screenshots).
    pub fn wait_for_preview(&mut self, timeout: Duration) -> bool {
        self.wait_until(timeout, |_| true)
    }

    /// Blocks until the preview of the current settings and its band arrive (tests and screenshots).
    pub fn wait_for_band(&mut self, timeout: Duration) -> bool {
        self.wait_until(timeout, Preview::complete)
    }

    pub(super) fn wait_until(&mut self, timeout: Duration, done: fn(&Preview) -> bool) -> bool {
        self.request_preview();
        if self.preview_settled() && self.preview.as_ref().is_some_and(done) {
            return true;
        }
        let Some((generation, ..)) = self.requested.clone() else { return false };
        let mut arrived = Vec::new();
        let finished = self.worker.wait(generation, timeout, done, |p| arrived.push(p));
        for p in arrived {
            self.accept_preview(p);
        }
        finished
    }

    pub(super) fn accept_preview(&mut self, p: Preview) {
        // The same request now with its band, or the same settings with another band (a band slider moved):
        // B is replaced, A stays what it was.
        let same =
            self.preview.as_ref().is_some_and(|old| old.generation == p.generation || old.scenario == p.scenario);
        if !same && (!self.pin_a || self.previous.is_none()) {
            self.previous = self.preview.take().map(|mut a| {
                a.band = None; // A shows no band: its members would only hold memory.
                a
            });
        }
        self.preview = Some(p);
    }

    /// The band of the preview of the current settings, when it has arrived.
    pub fn band(&self) -> Option<&Band> {
        self.preview.as_ref()?.band.as_ref()?.as_ref().ok()
    }

    /// "Fail rotor now": which rotor, to what effectiveness, and the button.
    pub(super) fn live_fault_row(&mut self, ui: &mut egui::Ui) {
        // Two rows: the three side by side are wider than the panel is at 1280 points.
        ui.horizontal(|ui| {
            let mut rotor = f64::from(self.live_fault.rotor);
            let rotors = self.live.scenario.vehicle.params.rotor_count() as f64;
            if ui
                .add(
                    egui::Slider::new(&mut rotor, 1.0..=rotors).step_by(1.0).fixed_decimals(0).text("Live fault rotor"),
                )
                .changed()
            {
                self.live_fault.rotor = rotor as u32;
            }
            let fail = ui
                .button("Fail rotor now")
                .on_hover_text("sets the rotor's effectiveness to η in the live run, now, unknown to the controller");
            if fail.clicked() {
                self.fail_rotor_now();
            }
        });
        ui.add(egui::Slider::new(&mut self.live_fault.effectiveness, 0.0..=1.0).text("Live fault η"));
    }

    /// "Lose position now": for how long, and the button (with sensors only).
    pub(super) fn live_outage_row(&mut self, ui: &mut egui::Ui) {
        if !self.live.sim.has_sensing() {
            return;
        }
        ui.horizontal_wrapped(|ui| {
            ui.add(egui::Slider::new(&mut self.live_outage, 0.1..=20.0).logarithmic(true).text("Outage").suffix(" s"));
            let lose = ui
                .button("Lose position now")
                .on_hover_text("no position fix reaches the estimator for this long, from now, in the live run");
            if lose.clicked() {
                self.lose_position_now();
            }
        });
    }

    /// The live run's position fixes stop for `live_outage` seconds from now.
    pub fn lose_position_now(&mut self) {
        let duration = self.live_outage;
        self.live.sim.lose_position(duration);
        self.status = format!("position fixes lost from t = {:.2} s for {duration:.1} s", self.live.time());
    }

    /// The live fault's rotor loses its effectiveness now, in the live run only.
    pub fn fail_rotor_now(&mut self) {
        let fault = RotorFault { start: self.live.time(), ..self.live_fault };
        self.live.sim.inject_fault(&fault);
    }

    /// Restarts the live run with the current settings.
    pub fn restart(&mut self) {
        self.start_live(self.bench.settings.clone());
    }

    /// Pins the preview of the current settings (B), once it has arrived; returns its name.
    pub fn pin_current(&mut self) -> Option<String> {
        let b = self.preview.as_ref().filter(|_| self.preview_settled())?;
        // A pinned run keeps its own run, not its band (not even for a moment: it can be tens of MB).
        let preview = b.clone_without_band();
        Some(self.pin(preview))
    }

    /// Pins `preview` under the next name and colour; returns its name.
    pub(super) fn pin(&mut self, preview: Preview) -> String {
        self.pinned_labels.1 = None;
        self.bench.pin(preview)
    }

    /// Forgets pinned run `i` (and the tuning offered as it, if it was).
    pub fn remove_pinned(&mut self, i: usize) {
        let Some(removed) = self.bench.unpin(i) else { return };
        if self.tuner.offer.as_ref().is_some_and(|o| o.name == removed.name) {
            self.tuner.offer = None;
        }
        self.pinned_labels.1 = None;
    }

    /// Starts the Tune panel's tuning of the current settings.
    pub fn start_tuning(&mut self) {
        self.tuner.start(&self.bench.settings);
        if self.tuner.running() {
            self.status = "tuning…".into();
        }
    }

    /// Takes a finished tuning in (with `wait`, blocks until it finishes): its result is pinned and
    /// offered. Returns the pinned run's name.
    pub fn poll_tuning(&mut self, wait: bool) -> Option<String> {
        let super::tune::Finished { tuned, run, changes } = self.tuner.poll(wait)?;
        let preview = Preview::of(tuned.tuned.clone(), run, BandSpec { members: 0, ..self.band_spec });
        let name = self.pin(preview);
        self.status = format!("tuned: {name} pinned; Accept or Discard it in the Tune panel");
        self.tuner.offer = Some(super::tune::Offer {
            name: name.clone(),
            start_cost: tuned.start_cost,
            best_cost: tuned.best_cost,
            evaluations: tuned.evaluations,
            stopped: tuned.stopped,
            changes,
        });
        Some(name)
    }

    /// Accepts or discards the tuning offered as pinned run `name`.
    pub(super) fn settle_offer(&mut self, name: &str, accept: bool) {
        let Some(i) = self.bench.pinned.iter().position(|p| p.name == name) else { return };
        if accept {
            self.restore_pinned(i);
            self.status = format!("accepted {name}");
        } else {
            self.remove_pinned(i);
            self.status = format!("discarded {name}");
        }
        self.tuner.offer = None;
    }

    /// Makes pinned run `i`'s settings the current ones (an undo step).
    pub fn restore_pinned(&mut self, i: usize) {
        let Some(name) = self.bench.restore_pinned(i) else { return };
        self.status = format!("restored {name}");
        self.request_preview();
    }

    /// Goes back to the settings before the last change (Ctrl+Z); false when there is none.
    pub fn undo(&mut self) -> bool {
        let Some(what) = self.bench.undo() else { return false };
        self.status = format!("undid {what}");
        self.request_preview();
        true
    }

    /// Makes the last undone change again (Ctrl+Shift+Z); false when there is none.
    pub fn redo(&mut self) -> bool {
        let Some(what) = self.bench.redo() else { return false };
        self.status = format!("redid {what}");
        self.request_preview();
        true
    }

    /// Ctrl+Z and Ctrl+Shift+Z, unless a text field has the keyboard (it has its own undo).
    pub(super) fn undo_shortcuts(&mut self, ctx: &egui::Context) {
        if ctx.text_edit_focused() {
            return;
        }
        use egui::{Key, KeyboardShortcut, Modifiers};
        let redo = KeyboardShortcut::new(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z);
        let undo = KeyboardShortcut::new(Modifiers::COMMAND, Key::Z);
        // Shift first: the plain shortcut would match Ctrl+Shift+Z too.
        if ctx.input_mut(|i| i.consume_shortcut(&redo)) {
            self.redo();
        } else if ctx.input_mut(|i| i.consume_shortcut(&undo)) {
            self.undo();
        }
    }

    /// Makes `session` the app's (the settings as one undo step): its pinned runs replace the pinned
    /// runs, each flown again from its settings (in parallel), and the live run restarts with its settings.
    pub fn restore_session(&mut self, session: super::session::Session) {
        use rayon::prelude::*;
        let runs: Vec<crate::analysis::band::Prediction> = session
            .pinned
            .par_iter()
            .map(|p| crate::analysis::band::predict(&p.settings, &|| false).expect("never cancelled"))
            .collect();
        let pinned = session
            .pinned
            .iter()
            .zip(runs)
            .map(|(p, run)| super::pinned::Pinned {
                name: p.name.clone(),
                color: p.color,
                preview: Preview::of(p.settings.clone(), run, BandSpec { members: 0, ..self.band_spec }),
            })
            .collect();
        self.bench.restore(session, pinned);
        self.pinned_labels.1 = None;
        self.tuner.offer = None;
        self.tuner.abandon();
        self.tuner.reset_inputs(&self.bench.settings);
        self.restart();
        self.request_preview();
    }

    /// Makes the scenario as opened (the file, or the paper's experiment) the settings again, as one undo
    /// step; the pinned runs stay.
    pub fn reset_to_scenario(&mut self) {
        if self.bench.reset_to_origin() {
            self.request_preview();
        }
        self.status = format!("settings reset to {}", self.scenario_label());
    }

    /// Writes the session to a file (whole or not at all, never replacing what is not ours).
    pub fn save_session(&mut self, path: &Path) -> anyhow::Result<()> {
        self.bench.session().save(path)?;
        self.status = format!("saved the session {} ({} pinned runs)", path.display(), self.bench.pinned.len());
        Ok(())
    }

    /// Opens a session file (see [`Self::restore_session`]); one that does not read changes nothing.
    pub fn open_session(&mut self, path: &Path) -> anyhow::Result<()> {
        let session = super::session::Session::load(path)?;
        self.restore_session(session);
        self.status = format!("opened the session {}", path.display());
        Ok(())
    }

    /// Replaces the settings by a scenario file's.
    pub fn open(&mut self, path: &Path) {
        match Scenario::load(path, &[]) {
            Ok(s) => {
                self.bench.open(s, Some(path.to_path_buf()));
                self.tuner.abandon();
                self.tuner.reset_inputs(&self.bench.settings);
                self.status = format!("opened {}", path.display());
                self.restart();
                self.request_preview();
            }
            Err(e) => self.status = e.to_string(),
        }
    }

    /// Advances the live run by one frame of wall time `dt` at the playback speed.
    pub fn advance(&mut self, dt: f64) {
        let start = Instant::now();
        if self.playing && self.view_time.is_none() && self.live.running() {
            let target = if self.speed >= MAX_SPEED { f64::INFINITY } else { self.live.time() + dt * self.speed };
            self.live.advance_to(target.min(self.live.scenario.sim.duration), FRAME_BUDGET);
        }
        let ended = self.live.send();
        self.stream_ended(ended);
        if !self.live.running() {
            self.playing = false;
        }
        self.frame_times.simulate = start.elapsed();
    }

    /// Builds what the 3D view draws at the shown time.
    pub fn geometry(&self) -> Geometry {
        super::scene::world::build(&super::scene::world::World {
            live: &self.live,
            view_time: self.view_time,
            previews: [self.previous.as_ref(), self.preview.as_ref()],
            pinned: &self.bench.pinned,
            band: self.band(),
            mesh: &self.mesh,
        })
    }

    /// Renders the 3D view at `size` pixels into the app's texture; returns its egui id.
    pub fn render_scene(&mut self, size: [u32; 2]) -> Option<egui::TextureId> {
        let build = Instant::now();
        if self.follow
            && let Some(r) = self.live.record_at(self.view_time)
        {
            self.camera.target = r.state.position.as_vec3();
        }
        let geometry = self.geometry();
        self.frame_times.scene_build = build.elapsed();
        let rs = self.render_state.as_ref()?;
        let scene = self.scene.as_mut()?;
        let (view, recreated, timings) = scene.render(&rs.device, &rs.queue, size, &self.camera, &geometry);
        self.frame_times.scene_upload = timings.0;
        self.frame_times.scene_submit = timings.1;
        let mut renderer = rs.renderer.write();
        match self.texture {
            Some(id) if recreated => {
                renderer.update_egui_texture_from_wgpu_texture(&rs.device, view, eframe::wgpu::FilterMode::Linear, id)
            }
            Some(_) => {}
            None => {
                self.texture =
                    Some(renderer.register_native_texture(&rs.device, view, eframe::wgpu::FilterMode::Linear))
            }
        }
        self.view_size = size;
        self.texture
    }

    /// The last rendered 3D view as RGBA8 pixels (tests).
    pub fn scene_pixels(&self) -> Option<([u32; 2], Vec<u8>)> {
        let rs = self.render_state.as_ref()?;
        self.scene.as_ref()?.read_pixels(&rs.device, &rs.queue)
    }

    pub(super) fn top_bar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            ui.heading("quadsim");
            let label =
                self.bench.scenario_path.as_ref().map_or("paper experiment".to_string(), |p| p.display().to_string());
            let mut chosen = None;
            egui::ComboBox::from_label("Scenario").selected_text(label).show_ui(ui, |ui| {
                for f in &self.scenario_files {
                    if ui
                        .selectable_label(self.bench.scenario_path.as_ref() == Some(f), f.display().to_string())
                        .clicked()
                    {
                        chosen = Some(f.clone());
                    }
                }
            });
            if let Some(f) = chosen {
                self.open(&f);
            }
            ui.separator();
            let play = if self.playing { "Pause" } else { "Play" };
            if ui.button(play).clicked() {
                self.playing = !self.playing;
                self.view_time = None;
            }
            if ui.button("Step").on_hover_text("one control period").clicked() {
                self.playing = false;
                self.view_time = None;
                for _ in 0..self.live.scenario.sim.control_every() {
                    self.live.step();
                }
                let ended = self.live.send();
                self.stream_ended(ended);
            }
            if ui.button("Reset").on_hover_text("back to t = 0 with the run's settings").clicked() {
                self.start_live(self.live.scenario.clone());
            }
            if ui.button("Restart with new gains").clicked() {
                self.restart();
            }
            let hover = "the settings of the scenario as opened (one undo step); pinned runs stay";
            if ui.button("Reset to scenario").on_hover_text(hover).clicked() {
                self.reset_to_scenario();
            }
            if ui.add_enabled(self.bench.can_undo(), egui::Button::new("Undo")).on_hover_text("Ctrl+Z").clicked() {
                self.undo();
            }
            if ui.add_enabled(self.bench.can_redo(), egui::Button::new("Redo")).on_hover_text("Ctrl+Shift+Z").clicked()
            {
                self.redo();
            }

            ui.add(
                egui::Slider::new(&mut self.speed, MIN_SPEED..=MAX_SPEED)
                    .logarithmic(true)
                    .text("Speed")
                    .custom_formatter(|v, _| if v >= MAX_SPEED { "max".into() } else { format!("{v:.1}×") }),
            );
            let end = self.live.time();
            let mut t = self.view_time.unwrap_or(end);
            if ui.add(egui::Slider::new(&mut t, 0.0..=end.max(1e-3)).text("Time").suffix(" s")).changed() {
                self.playing = false;
                self.view_time = (t < end - 1e-9).then_some(t);
            }
        });
    }

    /// The right-hand panel, top to bottom: the numbers, the loops, tuning, the band, the exports, the
    /// status line.
    pub(super) fn side_panel(&mut self, ui: &mut egui::Ui) {
        // A failure (a scenario that did not open, a viewer that cannot be reached, an export that failed)
        // is said at the top, where it is seen, until dismissed; other news goes at the bottom.
        if self.status_failed() {
            ui.horizontal_wrapped(|ui| {
                ui.colored_label(egui::Color32::from_rgb(240, 90, 80), &self.status);
                if ui.small_button("Dismiss").clicked() {
                    self.status.clear();
                }
            });
            ui.separator();
        }
        self.numbers_panel(ui);
        ui.separator();
        self.loops.ui(ui);
        ui.separator();
        egui::CollapsingHeader::new("Tune").default_open(true).show(ui, |ui| {
            match self.tuner.ui(ui, &self.bench.settings) {
                Some(super::tune::Action::Start) => self.start_tuning(),
                Some(super::tune::Action::Accept(name)) => self.settle_offer(&name, true),
                Some(super::tune::Action::Discard(name)) => self.settle_offer(&name, false),
                None => {}
            }
        });
        if super::band::panel(ui, &mut self.band_spec) {
            self.request_preview();
        }
        ui.separator();
        self.exports_panel(ui);
        if !self.status.is_empty() && !self.status_failed() {
            ui.label(&self.status);
        }
    }

    /// The status says something failed.
    fn status_failed(&self) -> bool {
        self.status.starts_with("could not") || self.status.contains("cannot") || self.status.contains(" is off: ")
    }

    fn view3d(&mut self, ui: &mut egui::Ui) {
        let size = ui.available_size();
        let ppp = ui.pixels_per_point();
        let px = [(size.x * ppp).round().max(16.0) as u32, (size.y * ppp).round().max(16.0) as u32];
        match self.render_scene(px) {
            Some(id) => {
                let response = ui.add(
                    egui::Image::new((id, size))
                        .sense(egui::Sense::click_and_drag())
                        .alt_text("3D view of the quadrotor"),
                );
                if response.dragged_by(egui::PointerButton::Primary) {
                    let d = response.drag_delta();
                    self.camera.orbit(d.x, d.y);
                }
                if response.dragged_by(egui::PointerButton::Secondary)
                    || response.dragged_by(egui::PointerButton::Middle)
                {
                    let d = response.drag_delta();
                    self.follow = false;
                    self.camera.pan(d.x, d.y, size.y);
                }
                if response.hovered() {
                    let scroll = ui.input(|i| i.smooth_scroll_delta.y);
                    if scroll != 0.0 {
                        self.camera.zoom((-scroll * 0.002).exp());
                    }
                }
                let overlay =
                    egui::Rect::from_min_size(response.rect.min + egui::vec2(8.0, 8.0), egui::vec2(320.0, 24.0));
                ui.scope_builder(egui::UiBuilder::new().max_rect(overlay), |ui| {
                    ui.horizontal(|ui| {
                        if ui.checkbox(&mut self.follow, "Follow").changed() && self.follow {
                            self.camera.distance = self.camera.distance.min(3.5);
                        }
                        if ui.button("Reset view").clicked() {
                            self.camera = Camera::default();
                            self.follow = false;
                        }
                        ui.label(format!("t = {:.2} s", self.view_time.unwrap_or(self.live.time())));
                    });
                });
            }
            None => {
                ui.label("The 3D view needs the wgpu renderer.");
            }
        }
    }

    pub(super) fn screenshot_logic(&mut self, ctx: &egui::Context) {
        let Some(request) = self.screenshot.clone() else { return };
        if self.screenshot_done.load(Ordering::SeqCst) {
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            return;
        }
        match self.screenshot_stage {
            0 => {
                self.live.advance_to(request.at, Duration::from_secs(600));
                self.wait_for_preview(Duration::from_secs(120));
                self.follow = true;
                self.camera.distance = 3.5;
            }
            // A few frames for the layout to settle and the scene texture to be shown.
            1..=3 => {}
            4 => {
                let path = request.path.clone();
                let done = Arc::clone(&self.screenshot_done);
                let repaint = ctx.clone();
                ctx.request_screenshot(move |image| {
                    if let Err(e) = save_png(&path, &image) {
                        eprintln!("error: cannot write the screenshot {}: {e:#}", path.display());
                    }
                    done.store(true, Ordering::SeqCst);
                    repaint.request_repaint();
                });
            }
            _ => {}
        }
        self.screenshot_stage += 1;
        ctx.request_repaint();
    }
}

impl eframe::App for QuadsimApp {
    /// The session into eframe's storage, restored at the next start (not in screenshot mode, which
    /// neither reads nor writes it).
    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        if self.screenshot.is_none() {
            storage.set_string(super::session::STORAGE_KEY, self.bench.session().to_toml());
        }
    }

    /// The layout (panel sizes, open sections) is kept with the session, except in screenshot mode.
    fn persist_egui_memory(&self) -> bool {
        self.screenshot.is_none()
    }

    fn logic(&mut self, ctx: &egui::Context, _frame: &mut eframe::Frame) {
        // Wall time since the last frame, as egui measured it (capped, so a stall does not leap ahead).
        let dt = f64::from(ctx.input(|i| i.unstable_dt)).min(0.1);
        for p in self.worker.poll() {
            self.accept_preview(p);
        }
        if self.export.is_some() {
            self.poll_export(false);
            ctx.request_repaint_after(Duration::from_millis(50));
        }
        if self.tuner.running() {
            self.poll_tuning(false);
            ctx.request_repaint_after(Duration::from_millis(100));
        }
        self.undo_shortcuts(ctx);
        self.advance(dt);
        self.screenshot_logic(ctx);
        if self.playing {
            ctx.request_repaint();
        }
    }

    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let start = Instant::now();
        egui::Panel::top("top").show(ui, |ui| self.top_bar(ui));
        // A gesture: a drag, or a number being typed (its field updates the value at each keystroke).
        let dragging = ui.input(|i| i.pointer.any_down()) || ui.ctx().text_edit_focused();
        if !dragging {
            self.bench.history.released();
        }
        // A change with no input at all is no step (the sliders no longer clamp a loaded value as they draw).
        let acted = ui.input(|i| !i.events.is_empty() || i.pointer.any_down());
        // The side panels may not squeeze the 3D view and the plots: together they take at most 67 % of the
        // width (a wide grid scrolls sideways inside its panel, and a long label wraps).
        let width = ui.available_width();
        egui::Panel::left("parameters").resizable(true).default_size(330.0).max_size(0.25 * width).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| {
                // The settings as they were, kept only in a frame with input (no copy a frame while playing).
                let before = acted.then(|| self.bench.settings.clone());
                if panel::parameters(ui, &mut self.bench.settings) {
                    if let Some(before) = before {
                        self.bench.history.changed(before, dragging);
                    }
                    self.request_preview();
                }
            });
        });
        egui::Panel::right("metrics")
            .resizable(true)
            .default_size((0.38 * width).max(380.0))
            .max_size(0.42 * width)
            .show(ui, |ui| {
                // Down only, so that text and rows of controls wrap at the panel's width; a grid wider than
                // the panel (the metrics, the margins) scrolls sideways in its own area.
                egui::ScrollArea::vertical().show(ui, |ui| self.side_panel(ui));
            });
        let plots_start = Instant::now();
        let band = self.preview.as_ref().and_then(|p| Some((p.band.as_ref()?.as_ref().ok()?, p.generation)));
        let envelopes = &mut self.envelopes;
        let view = band.map(|(band, generation)| plots::BandView { band, generation, envelopes });
        let overlays: Vec<plots::Overlay> = self
            .bench
            .pinned
            .iter()
            .map(|p| plots::Overlay { name: &p.name, color: p.color32(), records: &p.preview.trace.records })
            .collect();
        egui::Panel::bottom("plots").resizable(true).default_size(330.0).show(ui, |ui| {
            let test = &self.live.scenario.trajectory.test;
            plots::show(ui, &self.live.history, (view, &overlays), self.view_time, test.is_on().then_some(test.axis));
        });
        self.frame_times.ui_plots = plots_start.elapsed();
        egui::CentralPanel::default().show(ui, |ui| self.view3d(ui));
        self.frame_times.ui = start.elapsed();
    }
}

/// The `.toml` files of `scenarios/` in the working directory and the shipped scenarios (which open from
/// any folder), sorted, each once.
fn scenario_files() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir("scenarios")
        .into_iter()
        .flatten()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .chain(
            crate::scenario::shipped::SHIPPED.iter().map(|(name, _)| PathBuf::from(format!("scenarios/{name}.toml"))),
        )
        .collect();
    files.sort();
    files.dedup();
    files
}

/// Writes an egui image as PNG (write, then rename).
pub fn save_png(path: &Path, image: &egui::ColorImage) -> anyhow::Result<()> {
    let [w, h] = image.size;
    let mut bytes = Vec::new();
    image::codecs::png::PngEncoder::new(&mut bytes).write_image(
        image.as_raw(),
        w as u32,
        h as u32,
        image::ExtendedColorType::Rgba8,
    )?;
    crate::support::output::Output::create_binary("--screenshot", path)?.commit_bytes(&bytes)?;
    Ok(())
}
