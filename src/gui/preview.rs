//! Whole-run preview: every change of the settings re-simulates the complete run on a background thread,
//! so the predicted path and final metrics appear while the user is still dragging; then, for the same
//! request, its robustness band ([`crate::analysis::band`]), whose members run in parallel. A newer request
//! supersedes an older one, which stops at its next checkpoint; the UI thread never waits.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use crate::analysis::band::{Band, BandSpec, Prediction, predict, predict_band};
use crate::metrics::Metrics;
use crate::scenario::Scenario;
use crate::sim::Trace;

/// A finished preview: the nominal run first, then the same generation again with its band.
#[derive(Clone, Debug)]
pub struct Preview {
    /// Which request it answers.
    pub generation: u64,
    /// The settings it was run with.
    pub scenario: Scenario,
    pub metrics: Metrics,
    /// Every step kept at [`crate::analysis::band::PREDICTION_PERIOD`].
    pub trace: Trace,
    /// How long the nominal run took on the worker.
    pub elapsed: Duration,
    /// The band asked for.
    pub spec: BandSpec,
    /// The robustness band (member 0 is the nominal run), once it is there; None while it runs or when
    /// no band is asked for (`spec.members == 0`); an error when a member's settings are invalid.
    pub band: Option<Result<Band, String>>,
    /// From the request to the whole band.
    pub band_elapsed: Option<Duration>,
}

impl Preview {
    /// A preview of `scenario` from its finished run (a tuned or restored pinned run: no request, no band).
    pub fn of(scenario: Scenario, run: Prediction, spec: BandSpec) -> Preview {
        Preview {
            generation: 0,
            scenario,
            metrics: run.metrics,
            trace: run.trace,
            elapsed: Duration::ZERO,
            spec,
            band: None,
            band_elapsed: None,
        }
    }

    /// A copy without its band (whose members' traces can hold tens of MB).
    pub fn clone_without_band(&self) -> Preview {
        Preview {
            generation: self.generation,
            scenario: self.scenario.clone(),
            metrics: self.metrics.clone(),
            trace: self.trace.clone(),
            elapsed: self.elapsed,
            spec: self.spec,
            band: None,
            band_elapsed: None,
        }
    }

    /// True when nothing more is coming for this generation.
    pub fn complete(&self) -> bool {
        self.spec.members == 0 || self.band.is_some()
    }
}

struct Shared {
    job: Mutex<Option<(u64, Scenario, BandSpec)>>,
    wake: Condvar,
    latest: AtomicU64,
}

/// The background worker and its mailbox.
pub struct PreviewWorker {
    shared: Arc<Shared>,
    results: Receiver<Preview>,
    next: u64,
}

impl PreviewWorker {
    /// Starts the worker; `repaint` is called whenever a result is ready.
    pub fn new(repaint: impl Fn() + Send + Sync + 'static) -> Self {
        let shared = Arc::new(Shared { job: Mutex::new(None), wake: Condvar::new(), latest: AtomicU64::new(0) });
        let (tx, results) = channel();
        let worker = Arc::clone(&shared);
        std::thread::Builder::new()
            .name("quadsim-preview".into())
            .spawn(move || work(&worker, &tx, &repaint))
            .expect("the preview thread starts");
        Self { shared, results, next: 0 }
    }

    /// Asks for a preview of `scenario` with the band `spec`; returns its generation. Any older request is
    /// abandoned.
    pub fn request(&mut self, scenario: Scenario, spec: BandSpec) -> u64 {
        self.next += 1;
        let generation = self.next;
        self.shared.latest.store(generation, Ordering::SeqCst);
        *self.shared.job.lock().expect("preview lock") = Some((generation, scenario, spec));
        self.shared.wake.notify_one();
        generation
    }

    /// The finished previews that arrived since the last call, oldest first.
    pub fn poll(&self) -> Vec<Preview> {
        self.results.try_iter().collect()
    }

    /// Waits up to `timeout` for a preview of `generation` (or newer) that `done` accepts; every preview
    /// received on the way is handed to `seen` (tests and screenshots).
    pub fn wait(
        &self,
        generation: u64,
        timeout: Duration,
        done: impl Fn(&Preview) -> bool,
        mut seen: impl FnMut(Preview),
    ) -> bool {
        let deadline = Instant::now() + timeout;
        loop {
            let Some(left) = deadline.checked_duration_since(Instant::now()) else { return false };
            match self.results.recv_timeout(left) {
                Ok(p) => {
                    let finished = p.generation >= generation && done(&p);
                    seen(p);
                    if finished {
                        return true;
                    }
                }
                Err(_) => return false,
            }
        }
    }
}

fn work(shared: &Shared, results: &Sender<Preview>, repaint: &(dyn Fn() + Sync)) {
    loop {
        let (generation, scenario, spec) = {
            let mut job = shared.job.lock().expect("preview lock");
            loop {
                if let Some(j) = job.take() {
                    break j;
                }
                job = shared.wake.wait(job).expect("preview lock");
            }
        };
        let start = Instant::now();
        let gone = AtomicBool::new(false);
        // A newer request, or nobody left to show the result to.
        let superseded = || shared.latest.load(Ordering::SeqCst) != generation || gone.load(Ordering::SeqCst);
        let preview = |p: &Prediction| Preview {
            generation,
            scenario: scenario.clone(),
            metrics: p.metrics.clone(),
            trace: p.trace.clone(),
            elapsed: start.elapsed(),
            spec,
            band: None,
            band_elapsed: None,
        };
        // The nominal run first, as soon as it is done (the band's members run beside it).
        let sent: Mutex<Option<Preview>> = Mutex::new(None);
        let send_nominal = |p: &Prediction| {
            let message = preview(p);
            if results.send(message.clone()).is_err() {
                gone.store(true, Ordering::SeqCst); // the app is gone
            }
            *sent.lock().expect("preview lock") = Some(message);
            repaint();
        };
        let band = if spec.members == 0 {
            if let Some(p) = predict(&scenario, &superseded) {
                send_nominal(&p);
            }
            None
        } else {
            predict_band(&scenario, &spec, &superseded, &send_nominal)
        };
        if gone.load(Ordering::SeqCst) {
            return;
        }
        let (Some(band), Some(mut complete)) = (band, sent.into_inner().expect("preview lock")) else { continue };
        complete.band = Some(band);
        complete.band_elapsed = Some(start.elapsed());
        if results.send(complete).is_err() {
            return;
        }
        repaint();
    }
}
