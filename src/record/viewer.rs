//! A running Rerun viewer as a second destination of a recording (`--connect [URL]`, `--spawn`).
//!
//! The contract: quadsim only ever *connects* (it never listens on a port); a viewer that is not there is
//! a clear message within [`CONNECT_TIMEOUT`], never a hang; a viewer that goes away mid-run, or takes
//! longer than [`FLUSH_TIMEOUT`] to take what is queued, loses the stream and not the run, whose file and
//! metrics are written as without a viewer.
//!
//! Why the care: Rerun's gRPC client queues 100 messages and then blocks its sender, while it retries a
//! missing server forever or while a connected viewer does not read; its flush queues behind them; and
//! its `Drop` waits for the queue to drain without a limit. So the client lives on a thread of its own
//! that nothing waits for, behind a short queue the run waits on for at most [`STALL_TIMEOUT`], and the
//! stream is given up for good on the first sign of trouble.

use std::net::{TcpStream, ToSocketAddrs};
use std::str::FromStr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{SyncSender, TrySendError};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

use rerun::external::re_uri::ProxyUri;
use rerun::log::LogMsg;
use rerun::sink::{GrpcSink, GrpcSinkConnectionState, LogSink, SinkFlushError};

/// The viewer's own default address (`rerun` with no arguments listens there).
pub const DEFAULT_URL: &str = rerun::DEFAULT_CONNECT_URL;
/// How long a viewer has to accept the connection.
pub const CONNECT_TIMEOUT: Duration = Duration::from_secs(2);
/// How long a spawned viewer has to start listening.
pub const SPAWN_TIMEOUT: Duration = Duration::from_secs(20);
/// How long finishing a recording waits for the viewer to take what is still queued.
pub const FLUSH_TIMEOUT: Duration = Duration::from_secs(30);

/// Why a viewer cannot be streamed to.
#[derive(Debug, thiserror::Error)]
pub enum ViewerError {
    #[error("{url}: not a Rerun viewer address ({why}); give rerun+http://HOST:PORT/proxy, e.g. {DEFAULT_URL}")]
    Url { url: String, why: String },
    #[error(
        "no Rerun viewer answered at {url} within {} s ({why}); start one with `rerun` \
         (`pip install rerun-sdk==0.36.3`)",
        CONNECT_TIMEOUT.as_secs()
    )]
    Unreachable { url: String, why: String },
    #[error(
        "--spawn: no `rerun` on the PATH to start; install the viewer with `pip install rerun-sdk==0.36.3` \
         (or `cargo binstall rerun-cli@0.36.3`), or start one yourself and pass --connect"
    )]
    NotInstalled,
    #[error("--spawn: cannot start the Rerun viewer: {0}")]
    Spawn(String),
}

/// A viewer's address, `rerun+http://HOST:PORT/proxy`.
fn parse(url: &str) -> Result<ProxyUri, ViewerError> {
    ProxyUri::from_str(url).map_err(|e| ViewerError::Url { url: url.into(), why: e.to_string() })
}

/// A viewer that accepted a connection when asked: where to stream.
#[derive(Clone, Debug, PartialEq)]
pub struct Viewer {
    uri: ProxyUri,
}

impl Viewer {
    /// The viewer at `url` (a `rerun+http://HOST:PORT/proxy` address), once a TCP connection to it
    /// succeeds within [`CONNECT_TIMEOUT`].
    pub fn connect(url: &str) -> Result<Self, ViewerError> {
        let uri = parse(url)?;
        let unreachable = |why: String| ViewerError::Unreachable { url: url.into(), why };
        let host = uri.origin.format_host();
        let host = host.trim_start_matches('[').trim_end_matches(']');
        let addresses: Vec<_> =
            (host, uri.origin.port).to_socket_addrs().map_err(|e| unreachable(e.to_string()))?.collect();
        let mut why = format!("{host} has no address");
        for address in addresses {
            match TcpStream::connect_timeout(&address, CONNECT_TIMEOUT) {
                Ok(_) => return Ok(Self { uri }),
                Err(e) => why = e.to_string(),
            }
        }
        Err(unreachable(why))
    }

    /// Starts `rerun` from the PATH listening on `port` of loopback and connects to it once it listens (within
    /// [`SPAWN_TIMEOUT`]); something already listening there is taken to be a viewer and used as it is,
    /// as Rerun's own `spawn` does. Not Rerun's `spawn` itself: its viewer inherits our standard output and
    /// error, and would hold a pipe (`quadsim run --spawn --metrics - | jq`) open until it is closed.
    pub fn spawn(port: u16) -> Result<Self, ViewerError> {
        let url = format!("rerun+http://127.0.0.1:{port}/proxy");
        if let Ok(viewer) = Self::connect(&url) {
            return Ok(viewer);
        }
        // Its own process group (a Ctrl-C of ours is not the viewer's), on loopback only.
        use std::os::unix::process::CommandExt as _;
        let mut child = std::process::Command::new("rerun")
            .args(["--bind", "127.0.0.1", "--port", &port.to_string(), "--expect-data-soon"])
            .process_group(0)
            .stdin(std::process::Stdio::null())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .map_err(|e| match e.kind() {
                std::io::ErrorKind::NotFound => ViewerError::NotInstalled,
                _ => ViewerError::Spawn(e.to_string()),
            })?;
        let start = Instant::now();
        loop {
            if let Ok(viewer) = Self::connect(&url) {
                return Ok(viewer);
            }
            if let Ok(Some(status)) = child.try_wait() {
                return Err(ViewerError::Spawn(format!("`rerun --port {port}` exited ({status})")));
            }
            if start.elapsed() > SPAWN_TIMEOUT {
                // The whole group: pip's `rerun` is a launcher that starts the viewer as its child.
                let group = format!("-{}", child.id());
                let _ = std::process::Command::new("kill").args(["-KILL", "--", &group]).status();
                let _ = child.wait();
                return Err(ViewerError::Spawn(format!(
                    "`rerun --port {port}` did not listen within {} s",
                    SPAWN_TIMEOUT.as_secs()
                )));
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// The address, as `rerun --connect` takes it.
    pub fn url(&self) -> String {
        self.uri.to_string()
    }

    /// A sink streaming to this viewer, and the handle that tells what became of the stream. The gRPC
    /// client lives on a thread of its own (the pump), fed through a short queue: whatever the client
    /// does (wait for a connection, block on a viewer that stopped reading, wait in its `Drop`), it
    /// waits there, and the run only ever waits [`STALL_TIMEOUT`] for room in the queue before giving up.
    pub(super) fn sink(&self) -> (ViewerSink, ViewerLink) {
        let (tx, rx) = std::sync::mpsc::sync_channel(QUEUE);
        let (done_tx, done) = std::sync::mpsc::channel();
        let shared = Arc::new(Shared::default());
        let (uri, pump_shared) = (self.uri.clone(), shared.clone());
        let spawned = std::thread::Builder::new()
            .name("viewer-stream".into())
            .spawn(move || pump(uri, rx, &pump_shared, done_tx));
        if let Err(e) = spawned {
            shared.give_up(format!("cannot start the streaming thread: {e}"));
        }
        (
            ViewerSink { tx: tx.clone(), shared: shared.clone() },
            ViewerLink { tx, done: Mutex::new(done), shared, url: self.url() },
        )
    }
}

/// Messages the pump holds at most before the run waits for it.
const QUEUE: usize = 64;
/// How long the run waits for room in a full queue before it gives the stream up (a viewer that stopped
/// reading: suspended, overloaded, or a remote one gone without closing the connection).
pub const STALL_TIMEOUT: Duration = Duration::from_secs(5);

enum Cmd {
    Msg(LogMsg),
    Flush(std::sync::mpsc::Sender<Result<(), String>>),
}

/// What the run and the pump share: whether the stream was given up, and why.
#[derive(Default)]
struct Shared {
    given_up: AtomicBool,
    problem: Mutex<Option<String>>,
}

impl Shared {
    /// Stops streaming for good, keeping the first reason.
    fn give_up(&self, why: String) {
        self.problem.lock().unwrap_or_else(PoisonError::into_inner).get_or_insert(why);
        self.given_up.store(true, Ordering::Release);
    }

    fn given_up(&self) -> bool {
        self.given_up.load(Ordering::Acquire)
    }

    fn problem(&self) -> Option<String> {
        self.problem.lock().unwrap_or_else(PoisonError::into_inner).clone()
    }
}

/// The pump: connects, then hands the queue's messages to the gRPC client until the run's side is gone.
/// A client it is done with is dropped here, where its unbounded `Drop` (which delivers what the
/// transport still holds and closes the stream) can only keep this thread; `done` closes after it, which
/// is what [`ViewerLink::close`] waits for, within a bound.
fn pump(uri: ProxyUri, rx: std::sync::mpsc::Receiver<Cmd>, shared: &Shared, done: std::sync::mpsc::Sender<()>) {
    let _done = done; // declared before `client`, so dropped after it
    let client = GrpcSink::new(uri);
    loop {
        match client.status() {
            GrpcSinkConnectionState::Connected => break,
            GrpcSinkConnectionState::Connecting { started } if started.elapsed() < CONNECT_TIMEOUT => {
                std::thread::sleep(Duration::from_millis(5));
            }
            GrpcSinkConnectionState::Connecting { .. } => {
                shared.give_up(format!("the viewer did not accept the stream within {} s", CONNECT_TIMEOUT.as_secs()));
                // Free the senders now, not once the client's Drop has waited for its connection.
                return drop(rx);
            }
            GrpcSinkConnectionState::Disconnected(result) => {
                shared.give_up(went_away(result));
                return drop(rx);
            }
        }
    }
    for cmd in rx {
        match cmd {
            Cmd::Msg(_) if shared.given_up() => {}
            Cmd::Msg(msg) => client.send(msg),
            Cmd::Flush(reply) => {
                let result = match shared.problem() {
                    Some(why) => Err(why),
                    None => client.flush_blocking(FLUSH_TIMEOUT).map_err(|e| {
                        let why = format!("the viewer did not take the stream: {e}");
                        shared.give_up(why.clone());
                        why
                    }),
                };
                let _ = reply.send(result);
            }
        }
        if let GrpcSinkConnectionState::Disconnected(result) = client.status() {
            shared.give_up(went_away(result));
        }
    }
}

fn went_away(result: Result<(), rerun::sink::GrpcSinkConnectionFailure>) -> String {
    format!("the viewer went away ({})", result.err().map_or("the connection closed".to_string(), |e| e.to_string()))
}

/// Puts `cmd` on the pump's queue, waiting at most [`STALL_TIMEOUT`] for room; false (and the stream
/// given up) when it could not.
fn enqueue(tx: &SyncSender<Cmd>, shared: &Shared, mut cmd: Cmd) -> bool {
    let deadline = Instant::now() + STALL_TIMEOUT;
    loop {
        match tx.try_send(cmd) {
            Ok(()) => return true,
            Err(TrySendError::Full(_)) if shared.given_up() => return false,
            Err(TrySendError::Full(back)) if Instant::now() < deadline => {
                cmd = back;
                std::thread::sleep(Duration::from_millis(1));
            }
            Err(TrySendError::Full(_)) => {
                shared.give_up(format!("the viewer stopped taking the stream for {} s", STALL_TIMEOUT.as_secs()));
                return false;
            }
            Err(TrySendError::Disconnected(_)) => {
                shared.give_up("the streaming thread ended".into());
                return false;
            }
        }
    }
}

/// Waits (at most `timeout`, and [`FLUSH_TIMEOUT`]) for everything queued before to reach the viewer.
fn flush(tx: &SyncSender<Cmd>, shared: &Shared, timeout: Duration) -> Result<(), String> {
    if let Some(why) = shared.problem() {
        return Err(why);
    }
    let (reply, answer) = std::sync::mpsc::channel();
    if !enqueue(tx, shared, Cmd::Flush(reply)) {
        return Err(shared.problem().unwrap_or_default());
    }
    // The pump's own flush is bounded by FLUSH_TIMEOUT; a pump stuck on a stalled viewer never answers.
    match answer.recv_timeout(timeout.min(FLUSH_TIMEOUT) + Duration::from_secs(1)) {
        Ok(result) => result,
        Err(_) => {
            shared.give_up(format!("the viewer did not take the stream within {} s", FLUSH_TIMEOUT.as_secs()));
            Err(shared.problem().unwrap_or_default())
        }
    }
}

/// Rerun's side of the viewer destination.
pub(super) struct ViewerSink {
    tx: SyncSender<Cmd>,
    shared: Arc<Shared>,
}

impl LogSink for ViewerSink {
    fn send(&self, msg: LogMsg) {
        if !self.shared.given_up() {
            enqueue(&self.tx, &self.shared, Cmd::Msg(msg));
        }
    }

    /// Never an error: a stream that failed is reported by [`ViewerLink::finish`], and the file beside it
    /// is written regardless.
    fn flush_blocking(&self, timeout: Duration) -> Result<(), SinkFlushError> {
        let _ = flush(&self.tx, &self.shared, timeout);
        Ok(())
    }
}

/// What the recorder keeps of its viewer destination.
pub(super) struct ViewerLink {
    tx: SyncSender<Cmd>,
    /// Closes when the pump has dropped its client (in a mutex: a recorder is shared between runs'
    /// threads, and a receiver alone cannot be).
    done: Mutex<std::sync::mpsc::Receiver<()>>,
    shared: Arc<Shared>,
    url: String,
}

impl ViewerLink {
    /// Why the stream was given up, if it was.
    pub(super) fn problem(&self) -> Option<String> {
        self.shared.problem()
    }

    /// Closes a stream that went well, once Rerun's sink is gone too: waits (at most `within`) for the
    /// pump to drop its client, which delivers what the transport still holds; a process that exits
    /// before that could lose the end of the stream (the flown path, the metrics).
    pub(super) fn close(self, within: Duration) -> Result<(), String> {
        let Self { tx, done, shared, url } = self;
        drop(tx);
        if let Some(why) = shared.problem() {
            return Err(format!("streaming to {url}: {why}"));
        }
        match done.into_inner().unwrap_or_else(PoisonError::into_inner).recv_timeout(within) {
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                Err(format!("streaming to {url}: the viewer did not close the stream within {} s", within.as_secs()))
            }
            _ => Ok(()),
        }
    }

    /// Waits (at most [`FLUSH_TIMEOUT`]) for everything sent to reach the viewer: its address, or what
    /// went wrong.
    pub(super) fn finish(&self) -> Result<String, String> {
        flush(&self.tx, &self.shared, FLUSH_TIMEOUT)
            .map(|()| self.url.clone())
            .map_err(|why| format!("streaming to {}: {why}", self.url))
    }
}

/// The viewer a run asks for (the command line's `--connect [URL]` and `--spawn`): none, a running one at
/// `connect` (its address; the viewer's own when empty), or one started for it.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ViewerRequest {
    /// Stream to a running viewer at this address.
    pub connect: Option<String>,
    /// Start a viewer (`rerun` on the PATH) and stream to it; on the port of `connect` when both are given.
    pub spawn: bool,
}

impl ViewerRequest {
    /// The viewer asked for: Ok(None) when none was, an error saying why when it cannot be reached.
    pub fn viewer(&self) -> Result<Option<Viewer>, ViewerError> {
        let url = self.connect.as_deref().unwrap_or(DEFAULT_URL);
        if self.spawn {
            return Viewer::spawn(parse(url)?.origin.port).map(Some);
        }
        self.connect.as_deref().map(Viewer::connect).transpose()
    }

    /// [`ViewerRequest::viewer`], with a viewer that cannot be reached a warning on standard error: the run
    /// goes on and writes its files.
    pub fn viewer_or_warn(&self) -> Option<Viewer> {
        self.viewer()
            .map_err(|e| {
                use std::io::Write as _;
                let _ =
                    writeln!(std::io::stderr(), "warning: {}; the run goes on without the viewer", Self::explain(&e));
            })
            .ok()
            .flatten()
    }

    /// `e` as the command line says it: naming the flag, and the other flag that would help.
    pub fn explain(e: &ViewerError) -> String {
        match e {
            ViewerError::Url { .. } => format!("--connect {e}"),
            ViewerError::Unreachable { .. } => format!("{e}, or pass --spawn"),
            _ => e.to_string(),
        }
    }
}
