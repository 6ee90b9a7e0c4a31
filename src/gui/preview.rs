//! Whole-run preview: every change of the settings re-simulates the complete run on a background thread,
//! so the predicted path and final metrics appear while the user is still dragging. A newer request
//! supersedes an older one, which stops at its next checkpoint; the UI thread never waits.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use crate::metrics::Metrics;
use crate::scenario::Scenario;
use crate::sim::{Simulation, Trace};

/// Steps between two checks for a newer request.
const CHECKPOINT_STEPS: usize = 4000;
/// Sampling period of the preview's trace (s): enough for a path and for plots.
const PREVIEW_PERIOD: f64 = 0.02;

/// A finished preview.
#[derive(Clone, Debug)]
pub struct Preview {
    /// Which request it answers.
    pub generation: u64,
    /// The settings it was run with.
    pub scenario: Scenario,
    pub metrics: Metrics,
    /// Every step kept at [`PREVIEW_PERIOD`].
    pub trace: Trace,
    /// How long the whole run took on the worker.
    pub elapsed: Duration,
}

struct Shared {
    job: Mutex<Option<(u64, Scenario)>>,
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
    pub fn new(repaint: impl Fn() + Send + 'static) -> Self {
        let shared = Arc::new(Shared { job: Mutex::new(None), wake: Condvar::new(), latest: AtomicU64::new(0) });
        let (tx, results) = channel();
        let worker = Arc::clone(&shared);
        std::thread::Builder::new()
            .name("quadsim-preview".into())
            .spawn(move || work(&worker, &tx, &repaint))
            .expect("the preview thread starts");
        Self { shared, results, next: 0 }
    }

    /// Asks for a preview of `scenario`; returns its generation. Any older request is abandoned.
    pub fn request(&mut self, scenario: Scenario) -> u64 {
        self.next += 1;
        let generation = self.next;
        self.shared.latest.store(generation, Ordering::SeqCst);
        *self.shared.job.lock().expect("preview lock") = Some((generation, scenario));
        self.shared.wake.notify_one();
        generation
    }

    /// The newest finished preview, if one arrived since the last call.
    pub fn poll(&self) -> Option<Preview> {
        self.results.try_iter().last()
    }

    /// Waits up to `timeout` for the preview of `generation` (for tests and screenshots).
    pub fn wait(&self, generation: u64, timeout: Duration) -> Option<Preview> {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.checked_duration_since(Instant::now())?;
            match self.results.recv_timeout(left) {
                Ok(p) if p.generation >= generation => return Some(p),
                Ok(_) => {}
                Err(_) => return None,
            }
        }
    }
}

fn work(shared: &Shared, results: &Sender<Preview>, repaint: &dyn Fn()) {
    loop {
        let (generation, scenario) = {
            let mut job = shared.job.lock().expect("preview lock");
            loop {
                if let Some(j) = job.take() {
                    break j;
                }
                job = shared.wake.wait(job).expect("preview lock");
            }
        };
        let start = Instant::now();
        let mut sim = Simulation::new(&scenario);
        let decimation = ((PREVIEW_PERIOD / scenario.sim.dt).round() as usize).max(1);
        let mut trace = Trace::new(decimation, sim.total_steps());
        let mut superseded = false;
        loop {
            let until = (sim.steps_done() + CHECKPOINT_STEPS) as f64 * sim.dt();
            let running = sim.run_until(until, &mut trace);
            if shared.latest.load(Ordering::SeqCst) != generation {
                superseded = true;
                break;
            }
            if !running {
                break;
            }
        }
        if superseded {
            continue;
        }
        let metrics = sim.metrics();
        let preview = Preview { generation, scenario, metrics, trace, elapsed: start.elapsed() };
        if results.send(preview).is_err() {
            return; // the app is gone
        }
        repaint();
    }
}
