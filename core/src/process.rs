//! What every binary does around its command, written once: log to stderr (`RUST_LOG`, default
//! `info`; colour only on a terminal, so logs captured to files stay plain), and turn the command's
//! result into the exit code, printing the error with its causes.

use std::io::IsTerminal;
use std::process::ExitCode;

/// Logging for a binary: stderr, filtered by `RUST_LOG` (default `info`). Stdout stays free for a
/// command's JSON.
pub fn init_logging() {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()),
        )
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .init();
}

/// Success, or `error: <the error and its causes>` on stderr and a failure exit code. `{:#}` is how
/// an `anyhow::Error` prints its chain ("reading x: permission denied").
pub fn exit_code<E: std::fmt::Display>(result: Result<(), E>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
