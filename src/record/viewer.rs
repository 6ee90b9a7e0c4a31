//! A running Rerun viewer as a second destination of a recording (`--connect [URL]`, `--spawn`).
//!
//! The contract: quadsim only ever *connects* (it never listens on a port); a viewer that is not there is
//! a clear message within [`CONNECT_TIMEOUT`], never a hang; a viewer that goes away mid-run, or takes
//! longer than [`FLUSH_TIMEOUT`] to take what is queued, loses the stream and not the run, whose file and
//! metrics are written as without a viewer.
//!
//! Why the care: Rerun's gRPC client queues 100 messages and then blocks its sender while it retries a
//! missing server forever, and its `Drop` waits for the queue to drain without a limit. So the sink below
//! forwards nothing until the connection is up, gives up for good on the first sign of trouble, and leaks
//! (rather than drops) a client it gave up on.

use std::net::{TcpStream, ToSocketAddrs};
use std::str::FromStr;
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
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
    #[error(
        "--connect {url}: not a Rerun viewer address ({why}); give rerun+http://HOST:PORT/proxy, e.g. {DEFAULT_URL}"
    )]
    Url { url: String, why: String },
    #[error(
        "no Rerun viewer answered at {url} within {} s ({why}); start one with `rerun` \
         (`pip install rerun-sdk==0.36.3`), or pass --spawn",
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

/// A viewer that accepted a connection when asked: where to stream.
#[derive(Clone, Debug, PartialEq)]
pub struct Viewer {
    uri: ProxyUri,
}

impl Viewer {
    /// The viewer at `url` (a `rerun+http://HOST:PORT/proxy` address), once a TCP connection to it
    /// succeeds within [`CONNECT_TIMEOUT`].
    pub fn connect(url: &str) -> Result<Self, ViewerError> {
        let uri = ProxyUri::from_str(url).map_err(|e| ViewerError::Url { url: url.into(), why: e.to_string() })?;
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

    /// Starts `rerun` from the PATH listening on `port` and connects to it once it listens (within
    /// [`SPAWN_TIMEOUT`]); something already listening there is taken to be a viewer and used as it is,
    /// as Rerun's own `spawn` does. Not Rerun's `spawn` itself: its viewer inherits our standard output and
    /// error, and would hold a pipe (`quadsim run --spawn --metrics - | jq`) open until it is closed.
    pub fn spawn(port: u16) -> Result<Self, ViewerError> {
        let url = format!("rerun+http://127.0.0.1:{port}/proxy");
        if let Ok(viewer) = Self::connect(&url) {
            return Ok(viewer);
        }
        let mut child = std::process::Command::new("rerun")
            .args(["--port", &port.to_string(), "--expect-data-soon"])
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

    /// A sink streaming to this viewer, and the handle that tells what became of the stream.
    pub(super) fn sink(&self) -> (ViewerSink, ViewerLink) {
        let state = Arc::new(Mutex::new(LinkState { client: Some(GrpcSink::new(self.uri.clone())), problem: None }));
        (ViewerSink(state.clone()), ViewerLink { state, url: self.url() })
    }
}

struct LinkState {
    /// None once given up on.
    client: Option<GrpcSink>,
    problem: Option<String>,
}

impl LinkState {
    /// Stops streaming for good, keeping the first reason. The client is leaked, not dropped: its `Drop`
    /// waits without a limit for a queue that may never drain.
    fn give_up(&mut self, why: String) {
        if let Some(client) = self.client.take() {
            std::mem::forget(client);
        }
        self.problem.get_or_insert(why);
    }

    /// The client, once connected; gives up when it cannot connect in time or was disconnected.
    fn connected(&mut self) -> Option<&GrpcSink> {
        loop {
            match self.client.as_ref()?.status() {
                GrpcSinkConnectionState::Connected => break,
                GrpcSinkConnectionState::Connecting { started } if started.elapsed() < CONNECT_TIMEOUT => {
                    std::thread::sleep(Duration::from_millis(5));
                }
                GrpcSinkConnectionState::Connecting { .. } => {
                    self.give_up(format!(
                        "the viewer did not accept the stream within {} s",
                        CONNECT_TIMEOUT.as_secs()
                    ));
                }
                GrpcSinkConnectionState::Disconnected(result) => {
                    let why = result.err().map_or("the connection closed".to_string(), |e| e.to_string());
                    self.give_up(format!("the viewer went away ({why})"));
                }
            }
        }
        self.client.as_ref()
    }
}

fn lock(state: &Mutex<LinkState>) -> MutexGuard<'_, LinkState> {
    state.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Rerun's side of the viewer destination.
pub(super) struct ViewerSink(Arc<Mutex<LinkState>>);

impl LogSink for ViewerSink {
    fn send(&self, msg: LogMsg) {
        if let Some(client) = lock(&self.0).connected() {
            client.send(msg);
        }
    }

    /// Never an error: a stream that failed is reported by [`ViewerLink::finish`], and the file beside it
    /// is written regardless.
    fn flush_blocking(&self, timeout: Duration) -> Result<(), SinkFlushError> {
        let mut state = lock(&self.0);
        if let Some(client) = state.connected()
            && let Err(e) = client.flush_blocking(timeout.min(FLUSH_TIMEOUT))
        {
            state.give_up(format!("the viewer did not take the stream: {e}"));
        }
        Ok(())
    }
}

/// What the recorder keeps of its viewer destination.
pub(super) struct ViewerLink {
    state: Arc<Mutex<LinkState>>,
    url: String,
}

impl ViewerLink {
    /// Waits (at most [`FLUSH_TIMEOUT`]) for everything sent to reach the viewer: its address, or what
    /// went wrong.
    pub(super) fn finish(&self) -> Result<String, String> {
        let start = Instant::now();
        let mut state = lock(&self.state);
        if let Some(client) = state.connected() {
            let left = FLUSH_TIMEOUT.saturating_sub(start.elapsed());
            if let Err(e) = client.flush_blocking(left) {
                state.give_up(format!("the viewer did not take the stream: {e}"));
            }
        }
        match &state.problem {
            None => Ok(self.url.clone()),
            Some(why) => Err(format!("streaming to {}: {why}", self.url)),
        }
    }
}

/// `--connect [URL]` and `--spawn`, as every command that records takes them.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ViewerArgs {
    /// Also stream the recording to a running Rerun viewer, live (default: the viewer's own address,
    /// rerun+http://127.0.0.1:9876/proxy); with --rrd, to both.
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = DEFAULT_URL)]
    pub connect: Option<String>,
    /// Start a Rerun viewer (`rerun` on the PATH) and stream to it; on the port of --connect's address
    /// when both are given.
    #[arg(long)]
    pub spawn: bool,
}

impl ViewerArgs {
    /// The viewer asked for: Ok(None) when none was, an error saying why when it cannot be reached.
    pub fn viewer(&self) -> Result<Option<Viewer>, ViewerError> {
        let url = self.connect.as_deref().unwrap_or(DEFAULT_URL);
        if self.spawn {
            let uri = ProxyUri::from_str(url).map_err(|e| ViewerError::Url { url: url.into(), why: e.to_string() })?;
            return Viewer::spawn(uri.origin.port).map(Some);
        }
        self.connect.as_deref().map(Viewer::connect).transpose()
    }

    /// [`ViewerArgs::viewer`], with a viewer that cannot be reached a warning on standard error: the run
    /// goes on and writes its files.
    pub fn viewer_or_warn(&self) -> Option<Viewer> {
        self.viewer()
            .map_err(|e| {
                use std::io::Write as _;
                let _ = writeln!(std::io::stderr(), "warning: {e}; the run goes on without the viewer");
            })
            .ok()
            .flatten()
    }
}
