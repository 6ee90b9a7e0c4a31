//! The command line's human-readable text. It goes to standard output unless an output took standard
//! output (`--metrics -`, `--csv -`, `--rrd -`), and then to standard error, so that piped data stays
//! clean. A closed pipe (`quadsim run … | head`) is no error: text that nobody reads any more is dropped
//! quietly, and the command still finishes the files it was asked for.

use std::fmt;
use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};

static CLOSED: AtomicBool = AtomicBool::new(false);

/// Prints one line of text (what `println!` would, without its panic on a closed pipe).
macro_rules! say {
    () => { $crate::cli::console::line(format_args!("")) };
    ($($arg:tt)*) => { $crate::cli::console::line(format_args!($($arg)*)) };
}
pub(crate) use say;

/// Prints one line to standard error, as `eprintln!` would, without its panic when standard error is a
/// closed pipe (`2>&1 | head`): a warning that nobody reads must not cost the outputs.
macro_rules! tell {
    ($($arg:tt)*) => { $crate::cli::console::error_line(format_args!($($arg)*)) };
}
pub(crate) use tell;

/// Writes `args` and a newline to standard error, ignoring a failure.
pub fn error_line(args: fmt::Arguments) {
    let _ = writeln!(std::io::stderr().lock(), "{args}");
}

/// Writes `args` and a newline to the console.
pub fn line(args: fmt::Arguments) {
    if crate::support::output::stdout_is_taken() {
        error_line(args);
        return;
    }
    if CLOSED.load(Ordering::Relaxed) {
        return;
    }
    if let Err(e) = writeln!(std::io::stdout().lock(), "{args}")
        && e.kind() == std::io::ErrorKind::BrokenPipe
    {
        CLOSED.store(true, Ordering::Relaxed);
    }
}
