//! Outputs that never clobber. Every file quadsim writes goes through [`Output`], which knows what it is
//! writing to:
//!
//! - `-`: standard output (the caller's human-readable text then goes to standard error, see
//!   `cli::console`);
//! - a regular file, new or existing: written to a hidden partial file beside it
//!   (`.NAME.PID.partial`), fsynced, renamed over the target, and the folder fsynced, so the name holds
//!   either the old content or the whole new one, even across a power loss;
//! - a character device or a FIFO (`/dev/null`, `/dev/full`, a named pipe): written through directly,
//!   never renamed over, and a failed write (ENOSPC, EPIPE) is an error;
//! - a symlink: followed, and its final target treated as above (the link stays a link);
//! - a directory, a block device, a socket, a missing folder, a read-only location: an error naming the
//!   flag and the path, raised by [`Output::create`], which commands call before they simulate anything.
//!
//! Every partial file is registered while it exists. [`install_signal_handlers`] makes SIGINT and SIGTERM
//! remove them all, say what was stopped, and exit with 128 + the signal number (130, 143); completed
//! outputs are left as they are.

use std::fs::File;
use std::io::{BufWriter, IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use anyhow::{Context, Result, bail};

/// The partial files that exist now, removed by a signal.
static PARTIALS: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());
/// Which flag took standard output, if one did.
static STDOUT_TAKEN: Mutex<Option<String>> = Mutex::new(None);
/// The regular files being written now (their final names, folders canonical) and the flag of each: two
/// outputs of one command must not name the same file.
static TARGETS: Mutex<Vec<(PathBuf, String)>> = Mutex::new(Vec::new());
/// What the process is doing, for the message a signal prints.
static ACTIVITY: Mutex<String> = Mutex::new(String::new());

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// The hidden name a file is written under before it is renamed to `target`: `.NAME.PID.N.partial`, with
/// the process id and a counter, so that no two outputs ever share a partial file (two processes, or two
/// flags of one command naming the same file).
pub fn partial_path(target: &Path) -> PathBuf {
    static COUNTER: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let name = target.file_name().map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
    target.with_file_name(format!(".{name}.{}.{n}.partial", std::process::id()))
}

/// True for a path that names one of this process's own file descriptors (`/dev/stdout`, `/dev/fd/3`,
/// `/proc/self/fd/1`, as `>(cmd)` gives): written through, never replaced, whatever it refers to.
fn names_a_descriptor(path: &Path) -> bool {
    let text = path.to_string_lossy();
    ["/dev/stdout", "/dev/stderr"].contains(&text.as_ref())
        || text.starts_with("/dev/fd/")
        || text.starts_with("/proc/self/fd/")
        || text.starts_with(&format!("/proc/{}/fd/", std::process::id()))
}

/// True for a descriptor path that names standard output itself: writing there takes it, as `-` does.
fn names_stdout(path: &Path) -> bool {
    let text = path.to_string_lossy();
    ["/dev/stdout", "/dev/fd/1", "/proc/self/fd/1"].contains(&text.as_ref())
        || text == format!("/proc/{}/fd/1", std::process::id())
}

/// Claims standard output for `flag`: refused when another output has it; human text then goes to stderr.
fn claim_stdout(flag: &str) -> std::result::Result<(), String> {
    let mut taken = lock(&STDOUT_TAKEN);
    if let Some(other) = taken.as_ref() {
        return Err(format!("standard output is already taken by {other}"));
    }
    *taken = Some(flag.to_string());
    Ok(())
}

/// True once an output has claimed standard output: human-readable text must then go elsewhere.
pub fn stdout_is_taken() -> bool {
    lock(&STDOUT_TAKEN).is_some()
}

/// A registered partial file: removed when dropped, unless [`Partial::persist`] moved it into place.
pub struct Partial {
    path: Option<PathBuf>,
}

impl Partial {
    /// Registers `path` (not yet created) as a partial file, for a writer that creates it itself (the
    /// figures' bitmap backend).
    pub fn register(path: PathBuf) -> Self {
        lock(&PARTIALS).push(path.clone());
        Self { path: Some(path) }
    }

    /// Creates `path` as a new file (never an existing one, nor through a symlink planted there) and
    /// registers it, both under the registry's lock, so that a signal in between cannot leave it behind.
    fn create(path: PathBuf) -> std::io::Result<(Self, File)> {
        let mut partials = lock(&PARTIALS);
        let file = std::fs::OpenOptions::new().write(true).create_new(true).open(&path)?;
        partials.push(path.clone());
        Ok((Self { path: Some(path) }, file))
    }

    /// Where the partial file is.
    pub fn path(&self) -> &Path {
        self.path.as_deref().expect("a partial file not yet persisted")
    }

    /// Fsyncs the partial file, renames it to `target` and fsyncs the folder. The rename happens under the
    /// registry's lock, so a signal sees the file either as partial (and removes it) or as finished.
    pub fn persist(mut self, target: &Path) -> std::io::Result<()> {
        let path = self.path.take().expect("persisted once");
        let result = File::open(&path).and_then(|f| f.sync_all()).and_then(|()| {
            let mut partials = lock(&PARTIALS);
            let renamed = std::fs::rename(&path, target);
            if renamed.is_ok() {
                partials.retain(|p| p != &path);
            }
            renamed
        });
        if result.is_err() {
            // Still registered until it is gone, so that a signal now removes it too.
            let _ = std::fs::remove_file(&path);
            lock(&PARTIALS).retain(|p| p != &path);
        }
        result?;
        let folder = folder_of(target);
        // Some file systems cannot fsync a folder; the rename itself has happened.
        let _ = File::open(folder).and_then(|f| f.sync_all());
        Ok(())
    }
}

impl Drop for Partial {
    fn drop(&mut self) {
        if let Some(path) = self.path.take() {
            let _ = std::fs::remove_file(&path);
            lock(&PARTIALS).retain(|p| p != &path);
        }
    }
}

/// Where an [`Output`] goes.
enum Destination {
    Stdout,
    /// A regular file, replaced whole by `partial` on commit.
    Replace {
        target: PathBuf,
        partial: Partial,
    },
    /// A character device or FIFO, written directly.
    Through {
        path: PathBuf,
    },
}

/// One output of a command (a `--metrics`, `--csv` or `--rrd` file, a file in `--out`), opened before the
/// work starts and committed when it is complete. Dropped uncommitted, it leaves nothing behind.
pub struct Output {
    flag: String,
    shown: String,
    destination: Destination,
    writer: Option<Box<dyn Write + Send>>,
}

impl Output {
    /// Opens the output `path` given to `flag` (`-` for standard output), checking that it can be
    /// written.
    pub fn create(flag: &str, path: &Path) -> Result<Self> {
        Self::open(flag, path, false)
    }

    /// As [`Output::create`], for binary data: standard output is refused when it is a terminal.
    pub fn create_binary(flag: &str, path: &Path) -> Result<Self> {
        Self::open(flag, path, true)
    }

    fn open(flag: &str, path: &Path, binary: bool) -> Result<Self> {
        let shown = path.display().to_string();
        let fail = |what: String| anyhow::anyhow!("{flag} {shown}: {what}");
        if path.as_os_str() == "-" {
            if binary && std::io::stdout().is_terminal() {
                bail!(fail("standard output is a terminal; pipe it (`| rerun -`) or give a file name".into()));
            }
            claim_stdout(flag).map_err(fail)?;
            // Buffered: standard output alone flushes at every newline, a write per CSV row.
            let writer: Box<dyn Write + Send> = Box::new(BufWriter::new(std::io::stdout()));
            return Ok(Self { flag: flag.into(), shown, destination: Destination::Stdout, writer: Some(writer) });
        }
        if names_a_descriptor(path) {
            // Appending keeps what a redirected stdout already holds (`>> log`), and a pipe does not care.
            let file = std::fs::OpenOptions::new()
                .append(true)
                .open(path)
                .map_err(|e| fail(format!("cannot open for writing: {e}")))?;
            if names_stdout(path) {
                claim_stdout(flag).map_err(fail)?;
                let writer: Box<dyn Write + Send> = Box::new(BufWriter::new(file));
                return Ok(Self { flag: flag.into(), shown, destination: Destination::Stdout, writer: Some(writer) });
            }
            return Ok(Self {
                flag: flag.into(),
                shown,
                destination: Destination::Through { path: path.to_path_buf() },
                writer: Some(Box::new(BufWriter::new(file))),
            });
        }
        let resolved = follow_links(path).map_err(|e| fail(e.to_string()))?;
        let kind = match std::fs::metadata(&resolved) {
            Ok(meta) => Some(meta.file_type()),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
            Err(e) => bail!(fail(e.to_string())),
        };
        use std::os::unix::fs::FileTypeExt;
        match kind {
            Some(t) if t.is_dir() => bail!(fail("is a folder; give the name of a file to write".into())),
            Some(t) if t.is_char_device() || t.is_fifo() => {
                // Opening a FIFO waits for its reader, as any writer's does.
                let file = std::fs::OpenOptions::new()
                    .write(true)
                    .open(&resolved)
                    .map_err(|e| fail(format!("cannot open for writing: {e}")))?;
                Ok(Self {
                    flag: flag.into(),
                    shown,
                    destination: Destination::Through { path: resolved },
                    writer: Some(Box::new(BufWriter::new(file))),
                })
            }
            Some(t) if t.is_block_device() || t.is_socket() => bail!(fail(format!(
                "is a {}; quadsim writes regular files, character devices (such as /dev/null) and FIFOs",
                if t.is_socket() { "socket" } else { "block device" }
            ))),
            _ => {
                let folder = folder_of(&resolved);
                if !folder.is_dir() {
                    bail!(fail(format!("the folder {} does not exist", folder.display())));
                }
                if resolved.file_name().is_none() {
                    bail!(fail("names no file; give the name of a file to write".into()));
                }
                let key = target_key(&resolved);
                {
                    let mut targets = lock(&TARGETS);
                    if let Some((_, other)) = targets.iter().find(|(t, _)| t == &key) {
                        bail!(fail(format!("is also the file of {other}; give each output its own file")));
                    }
                    targets.push((key, flag.to_string()));
                }
                let (partial, file) = Partial::create(partial_path(&resolved)).map_err(|e| {
                    release_target(&resolved);
                    fail(format!("cannot write into {}: {e}", folder.display()))
                })?;
                Ok(Self {
                    flag: flag.into(),
                    shown,
                    destination: Destination::Replace { target: resolved, partial },
                    writer: Some(Box::new(BufWriter::new(file))),
                })
            }
        }
    }

    /// The path as it was given (`-` for standard output).
    pub fn shown(&self) -> &str {
        &self.shown
    }

    /// Writes all of `bytes` and commits.
    pub fn commit_bytes(mut self, bytes: &[u8]) -> Result<String> {
        let result = self.write_all(bytes);
        result.map_err(|e| self.error(&e))?;
        self.commit()
    }

    /// Flushes what was written and puts it in place: the rename for a regular file, a flush for the
    /// others. Returns the path as given.
    pub fn commit(mut self) -> Result<String> {
        let mut writer = self.writer.take().expect("an output is committed once");
        writer.flush().map_err(|e| self.error(&e))?;
        drop(writer);
        match std::mem::replace(&mut self.destination, Destination::Stdout) {
            Destination::Replace { target, partial } => {
                release_target(&target);
                partial.persist(&target).map_err(|e| {
                    anyhow::anyhow!("{} {}: cannot move the finished file into place: {e}", self.flag, self.shown)
                })?
            }
            Destination::Through { .. } | Destination::Stdout => {}
        }
        Ok(std::mem::take(&mut self.shown))
    }

    fn error(&self, e: &std::io::Error) -> anyhow::Error {
        let what = match &self.destination {
            Destination::Stdout => "standard output".to_string(),
            Destination::Replace { target, .. } | Destination::Through { path: target } => target.display().to_string(),
        };
        anyhow::anyhow!("{} {}: cannot write {what}: {e}", self.flag, self.shown)
    }
}

impl Drop for Output {
    /// An output dropped before it was committed gives standard output or its file name back (a check
    /// that only opened it, or a command that failed).
    fn drop(&mut self) {
        match &self.destination {
            Destination::Stdout if self.writer.is_some() => *lock(&STDOUT_TAKEN) = None,
            Destination::Replace { target, .. } => release_target(target),
            _ => {}
        }
    }
}

/// Forgets that `target` (a final name) is being written.
fn release_target(target: &Path) {
    let key = target_key(target);
    lock(&TARGETS).retain(|(t, _)| t != &key);
}

/// The folder a file is in (`.` for a bare name).
fn folder_of(path: &Path) -> &Path {
    path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."))
}

/// A file's name with its folder made canonical: two spellings of one file (`a.json`, `./a.json`) agree.
fn target_key(path: &Path) -> PathBuf {
    let folder = folder_of(path);
    std::fs::canonicalize(folder).unwrap_or_else(|_| folder.to_path_buf()).join(path.file_name().unwrap_or_default())
}

impl Write for Output {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.writer.as_mut().expect("an uncommitted output").write(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.writer.as_mut().expect("an uncommitted output").flush()
    }
}

/// The final target of `path` through any symlinks (at most 40, as the kernel allows); a dangling link
/// gives the missing path it points at.
fn follow_links(path: &Path) -> Result<PathBuf> {
    let mut current = path.to_path_buf();
    for _ in 0..40 {
        match std::fs::symlink_metadata(&current) {
            Ok(meta) if meta.file_type().is_symlink() => {
                let link = std::fs::read_link(&current)?;
                current = match current.parent() {
                    Some(parent) if link.is_relative() => parent.join(link),
                    _ => link,
                };
            }
            _ => return Ok(current),
        }
    }
    bail!("too many levels of symbolic links")
}

/// Checks that `target` can become a new folder of outputs for `flag`: it must not exist (quadsim never
/// replaces a folder, nor writes into one that is not its own), and its parent must be a folder.
pub fn check_new_folder(flag: &str, target: &Path) -> Result<()> {
    let shown = target.display();
    if std::fs::symlink_metadata(target).is_ok() {
        bail!("{flag} {shown}: exists; give a new folder (quadsim does not write into or replace one)");
    }
    let parent = folder_of(target);
    if !parent.is_dir() {
        bail!("{flag} {shown}: the folder {} does not exist", parent.display());
    }
    Ok(())
}

/// Writes `files` (name, content) as the new folder `target`, whole or not at all: into a hidden partial
/// folder beside it, each file fsynced, then renamed into place (a signal meanwhile removes the partial
/// folder). Refused as [`check_new_folder`] refuses. Returns the folder as shown.
pub fn commit_folder(flag: &str, target: &Path, files: &[(String, Vec<u8>)]) -> Result<String> {
    check_new_folder(flag, target)?;
    let shown = target.display().to_string();
    let partial = partial_path(target);
    {
        let mut partials = lock(&PARTIALS);
        std::fs::create_dir(&partial).with_context(|| format!("{flag} {shown}: cannot create the folder"))?;
        partials.push(partial.clone());
    }
    let written = (|| -> Result<()> {
        for (name, bytes) in files {
            let path = partial.join(name);
            if let Some(folder) = path.parent() {
                std::fs::create_dir_all(folder)?;
            }
            let mut file = File::create(path)?;
            file.write_all(bytes)?;
            file.sync_all()?;
        }
        check_new_folder(flag, target)
    })();
    // Renamed and unregistered under the registry's lock, so that a signal sees the folder either as partial
    // (and removes it) or as finished; a failure removes what was written.
    let mut partials = lock(&PARTIALS);
    let placed = written.and_then(|()| Ok(std::fs::rename(&partial, target)?));
    if placed.is_err() {
        let _ = std::fs::remove_dir_all(&partial);
    }
    partials.retain(|p| p != &partial);
    drop(partials);
    placed.with_context(|| format!("{flag} {shown}: cannot write the folder"))?;
    let _ = File::open(folder_of(target)).and_then(|f| f.sync_all());
    Ok(shown)
}

/// Says what the process is doing, for the message a signal prints ("run scenarios/paper_spiral.toml").
pub fn set_activity(what: impl Into<String>) {
    *lock(&ACTIVITY) = what.into();
}

/// Makes SIGINT and SIGTERM stop the process promptly: every partial file is removed, completed outputs
/// stay, a line says what was stopped, and the exit status is 128 + the signal (130, 143).
pub fn install_signal_handlers() -> Result<()> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let mut signals =
        signal_hook::iterator::Signals::new([SIGINT, SIGTERM]).context("cannot install the signal handlers")?;
    std::thread::Builder::new()
        .name("signals".into())
        .spawn(move || {
            if let Some(signal) = signals.forever().next() {
                let partials = lock(&PARTIALS);
                let removed: Vec<String> = partials
                    .iter()
                    .filter(|p| std::fs::remove_file(p).is_ok() || std::fs::remove_dir_all(p).is_ok())
                    .map(|p| p.display().to_string())
                    .collect();
                let name = if signal == SIGINT { "SIGINT" } else { "SIGTERM" };
                let activity = lock(&ACTIVITY).clone();
                let activity =
                    if activity.is_empty() { String::new() } else { format!(": stopped `quadsim {activity}`") };
                let removed = if removed.is_empty() {
                    String::new()
                } else {
                    format!("; removed the unfinished {}", removed.join(", "))
                };
                let _ = writeln!(std::io::stderr(), "quadsim: {name}{activity}{removed}; finished outputs are kept");
                std::process::exit(128 + signal);
            }
        })
        .context("cannot start the signal thread")?;
    Ok(())
}
