//! "Stream to Rerun": the live run streamed to a viewer as it plays, each restart a recording of its
//! own, and the row that turns it on and off.

use eframe::egui;

use super::app::QuadsimApp;
use crate::record::Viewer;

impl QuadsimApp {
    /// True while "Stream to Rerun" is on.
    pub fn streaming(&self) -> bool {
        self.stream.is_some()
    }

    /// Turns "Stream to Rerun" on (connecting to `stream_url`; a viewer that is not there is the status
    /// line's message and the toggle stays off) or off (the live run's recording ends where it is).
    pub fn set_streaming(&mut self, on: bool) {
        if !on {
            self.stream = None;
            let ended = self.live.end_stream();
            self.stream_ended(ended);
            return;
        }
        match Viewer::connect(self.stream_url.trim()) {
            Ok(viewer) => {
                self.stream = Some(viewer);
                let what = format!("{} from t = {:.2} s", self.scenario_label(), self.live.time());
                self.stream_live(what);
            }
            Err(e) => self.status = e.to_string(),
        }
    }

    /// Says how the live run's stream ended; one that failed turns "Stream to Rerun" off (a viewer that
    /// went away is not streamed to again until the toggle is turned on).
    pub(super) fn stream_ended(&mut self, outcome: Option<Result<String, String>>) {
        match outcome {
            Some(Ok(note)) => self.status = note,
            Some(Err(why)) => {
                self.stream = None;
                self.status = format!("Stream to Rerun turned off: {why}");
            }
            None => {}
        }
    }

    /// While streaming, makes the live run a new recording in the viewer, numbered and named `what`.
    pub(super) fn stream_live(&mut self, what: String) {
        let Some(viewer) = self.stream.clone() else { return };
        self.streamed += 1;
        let name = format!("quadsim live {}: {what}", self.streamed);
        match self.live.stream_to(&viewer, name.clone()) {
            Ok(()) => self.status = format!("streaming \"{name}\" to {}", viewer.url()),
            Err(e) => {
                self.stream = None;
                self.status = format!("cannot stream to {}: {e:#}", viewer.url());
            }
        }
    }

    pub(super) fn stream_row(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            let mut on = self.streaming();
            let hover = "the live run streams to a running Rerun viewer as it plays; each restart is a new \
                         recording named after what changed";
            if ui.checkbox(&mut on, "Stream to Rerun").on_hover_text(hover).changed() {
                self.set_streaming(on);
            }
            ui.add_enabled(
                !on,
                egui::TextEdit::singleline(&mut self.stream_url)
                    .desired_width(230.0)
                    .hint_text("rerun+http://HOST:PORT/proxy"),
            );
        });
    }
}
