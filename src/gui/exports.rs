//! The app's exports: the settings as a scenario file, the full run of the current settings (and of
//! every pinned run) as a recording written by the core's recorder on its own thread, with its progress,
//! and the session; and the panel that asks for them.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use eframe::egui;

use super::app::QuadsimApp;
use crate::record::{Destination, Recorder};
use crate::sim::Simulation;

/// A recording being written on its own thread.
pub(super) struct Export {
    path: PathBuf,
    steps: Arc<AtomicUsize>,
    total: usize,
    handle: std::thread::JoinHandle<anyhow::Result<String>>,
}

/// Counts the steps an export has simulated, for its progress bar.
struct Progress<'a>(&'a AtomicUsize);

impl crate::sim::StepSink for Progress<'_> {
    fn record(&mut self, _record: &crate::sim::StepRecord) {
        self.0.fetch_add(1, Ordering::Relaxed);
    }
}

impl QuadsimApp {
    /// Saving the scenario, exporting recordings (with the pinned runs), saving and opening sessions, and
    /// an export's progress.
    pub(super) fn exports_panel(&mut self, ui: &mut egui::Ui) {
        ui.heading("Export");
        ui.horizontal(|ui| {
            ui.add(egui::TextEdit::singleline(&mut self.export_scenario).desired_width(150.0).hint_text("file.toml"))
                .labelled_by(ui.label("Scenario").id);
            if ui.button("Save scenario").clicked() {
                let path = PathBuf::from(&self.export_scenario);
                if let Err(e) = self.save_scenario(&path) {
                    self.status = format!("{e:#}");
                }
            }
        });
        ui.horizontal(|ui| {
            ui.add(egui::TextEdit::singleline(&mut self.export_rrd).desired_width(150.0).hint_text("file.rrd"))
                .labelled_by(ui.label("Recording").id);
            let idle = self.export.is_none();
            if ui.add_enabled(idle, egui::Button::new("Export .rrd")).clicked() {
                let path = PathBuf::from(&self.export_rrd);
                if let Err(e) = self.export_recording(&path) {
                    self.status = format!("{e:#}");
                }
            }
            let pinned = idle && !self.bench.pinned.is_empty();
            let button = egui::Button::new("Export with pinned");
            let hover = "the current settings and every pinned run in one recording, each under its name";
            if ui.add_enabled(pinned, button).on_hover_text(hover).clicked() {
                let path = PathBuf::from(&self.export_rrd);
                if let Err(e) = self.export_pinned(&path) {
                    self.status = format!("{e:#}");
                }
            }
        });
        ui.horizontal(|ui| {
            ui.add(egui::TextEdit::singleline(&mut self.export_code).desired_width(150.0).hint_text("folder"))
                .labelled_by(ui.label("Controller").id);
            let kind = self.bench.settings.controller.kind;
            let exportable = crate::codegen::exportable(kind);
            let hover = if exportable {
                format!(
                    "{kind} with the current gains as code for a flight computer, with a replay of the run and \
                     the check that the code gives quadsim's commands (quadsim export --lang)"
                )
            } else {
                format!(
                    "quadsim has no code generator for {kind}; it has one for {}",
                    crate::codegen::exportable_names()
                )
            };
            for language in crate::codegen::Language::ALL {
                let button = egui::Button::new(format!("Export {}", language.name().to_uppercase()));
                if ui.add_enabled(exportable, button).on_hover_text(&hover).on_disabled_hover_text(&hover).clicked() {
                    let path = PathBuf::from(&self.export_code);
                    if let Err(e) = self.export_code(&path, language) {
                        self.status = format!("{e:#}");
                    }
                }
            }
        });
        ui.horizontal(|ui| {
            ui.add(egui::TextEdit::singleline(&mut self.session_path).desired_width(150.0).hint_text("session.toml"))
                .labelled_by(ui.label("Session").id);
            let hover = "the settings, the scenario they came from and every pinned run, as TOML";
            if ui.button("Save session").on_hover_text(hover).clicked() {
                let path = PathBuf::from(&self.session_path);
                if let Err(e) = self.save_session(&path) {
                    self.status = format!("cannot save the session: {e:#}");
                }
            }
            if ui.button("Open session").clicked() {
                let path = PathBuf::from(&self.session_path);
                if let Err(e) = self.open_session(&path) {
                    self.status = format!("could not open the session: {e:#}");
                }
            }
        });
        if let Some(fraction) = self.export_progress() {
            ui.add(
                egui::ProgressBar::new(fraction).show_percentage().text(format!("exporting {:.0} %", 100.0 * fraction)),
            );
        }
    }

    /// Saves the current settings as a scenario file, loadable by `quadsim run`.
    pub fn save_scenario(&mut self, path: &Path) -> anyhow::Result<()> {
        let file = crate::support::output::Output::create("save scenario", path)?;
        file.commit_bytes(self.bench.settings.to_toml().as_bytes())?;
        self.status = format!("saved {}", path.display());
        Ok(())
    }

    /// Writes the current controller with the current gains as code in `language` into the new folder
    /// `path`, with the replay of the current settings' run and its check: what `quadsim export --lang`
    /// writes for the saved scenario.
    pub fn export_code(&mut self, path: &Path, language: crate::codegen::Language) -> anyhow::Result<()> {
        crate::support::output::check_new_folder("export controller", path)?;
        let settings = &self.bench.settings;
        let kind = settings.controller.kind;
        let origin = format!(
            "Exported by the quadsim {} app (controller {kind}, control period {} s).",
            env!("CARGO_PKG_VERSION"),
            settings.sim.control_period()
        );
        let seconds = Some(crate::codegen::REPLAY_SECONDS);
        let export = crate::codegen::export(settings, kind, language, seconds, &origin)?;
        let shown = crate::support::output::commit_folder("export controller", path, &export.files)?;
        self.status = format!("{kind} as {language}: {shown} ({} control steps in replay.csv)", export.steps);
        Ok(())
    }

    /// Starts writing the full run of the current settings through the core's recorder, on its own thread
    /// (the UI goes on and shows its progress): the file `quadsim run --rrd` writes for the saved scenario.
    /// An output that cannot be written is the error at once.
    pub fn export_recording(&mut self, path: &Path) -> anyhow::Result<()> {
        if self.export.is_some() {
            anyhow::bail!("an export is already running");
        }
        let settings = self.bench.settings.clone();
        let kind = settings.controller.kind;
        let output = crate::support::output::Output::create_binary("export .rrd", path)?;
        let recorder = Recorder::create(Destination::file(output), &settings, &[kind.name()])?;
        let steps = Arc::new(AtomicUsize::new(0));
        let counter = steps.clone();
        let handle = std::thread::Builder::new().name("export".into()).spawn(move || {
            let mut sim = Simulation::new(&settings);
            let mut recording = recorder.run_sink(kind.name(), settings.sim.dt);
            let metrics = sim.run(&mut (&mut recording, Progress(&counter)));
            recording.finish(&metrics)?;
            Ok(recorder.finish()?.file.unwrap_or_default())
        })?;
        let total = self.bench.settings.sim.steps();
        self.export = Some(Export { path: path.to_path_buf(), steps, total, handle });
        self.status = format!("exporting {}", path.display());
        Ok(())
    }

    /// Starts writing the current settings' run and every pinned run into one recording, each under its
    /// name (`current`, `P1`, …) with its label (what differs from the current settings) and controller as
    /// its recording properties and its own scenario under `<name>/scenario`, on the export thread. Each is
    /// flown again in full through the core and logged as its own scenario asks (sensors, world).
    pub fn export_pinned(&mut self, path: &Path) -> anyhow::Result<()> {
        if self.export.is_some() {
            anyhow::bail!("an export is already running");
        }
        if self.bench.pinned.is_empty() {
            anyhow::bail!("pin a run first: this export holds the current settings and every pinned run");
        }
        let mut runs = vec![("current".to_string(), "the current settings".to_string(), self.bench.settings.clone())];
        runs.extend(
            self.bench
                .pinned
                .iter()
                .map(|p| (p.name.clone(), p.label(&self.bench.settings), p.preview.scenario.clone())),
        );
        let names: Vec<&str> = runs.iter().map(|(name, _, _)| name.as_str()).collect();
        let output = crate::support::output::Output::create_binary("export .rrd", path)?;
        let recorder = Recorder::create(Destination::file(output), &self.bench.settings, &names)?;
        for (name, label, scenario) in &runs {
            let kind = scenario.controller.kind.name().to_string();
            recorder.log_properties(name, &[("label".into(), label.clone()), ("controller.kind".into(), kind)])?;
        }
        let total = runs.iter().map(|(_, _, s)| s.sim.steps()).sum();
        let steps = Arc::new(AtomicUsize::new(0));
        let counter = steps.clone();
        let handle = std::thread::Builder::new().name("export".into()).spawn(move || {
            for (name, _, scenario) in &runs {
                let mut recording = recorder.run_sink_of(name, scenario)?;
                let metrics = Simulation::new(scenario).run(&mut (&mut recording, Progress(&counter)));
                recording.finish(&metrics)?;
            }
            Ok(recorder.finish()?.file.unwrap_or_default())
        })?;
        self.export = Some(Export { path: path.to_path_buf(), steps, total, handle });
        self.status = format!("exporting {}", path.display());
        Ok(())
    }

    /// The export's progress in [0, 1], while one runs.
    pub fn export_progress(&self) -> Option<f32> {
        self.export.as_ref().map(|e| e.steps.load(Ordering::Relaxed) as f32 / e.total.max(1) as f32)
    }

    /// Takes the finished export's outcome into the status line; with `wait`, blocks until it finishes.
    pub fn poll_export(&mut self, wait: bool) -> Option<anyhow::Result<String>> {
        if !wait && !self.export.as_ref()?.handle.is_finished() {
            return None;
        }
        let export = self.export.take()?;
        let result = export.handle.join().unwrap_or_else(|_| Err(anyhow::anyhow!("the export thread panicked")));
        self.status = match &result {
            Ok(_) => format!("recorded {}", export.path.display()),
            Err(e) => format!("cannot export {}: {e:#}", export.path.display()),
        };
        Some(result)
    }
}
