//! The `quadsim` binary: see `quadsim --help` and the README.

fn main() -> std::process::ExitCode {
    quadsim::cli::main()
}
