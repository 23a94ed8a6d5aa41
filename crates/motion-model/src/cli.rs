//! What every binary does the same way: report an error once, at the top,
//! with the exit codes of DESIGN.md (0 ok, 1 runtime failure, 2 bad input or
//! usage), and draw progress on stderr only when it is a terminal.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::process::ExitCode;

/// An error as a binary reports it: a message and an exit code.
#[derive(Debug)]
pub struct CliError {
    pub code: u8,
    pub msg: String,
}

impl CliError {
    /// Bad input or usage (exit 2).
    pub fn input(msg: impl std::fmt::Display) -> Self {
        CliError { code: 2, msg: msg.to_string() }
    }
    /// Runtime failure (exit 1).
    pub fn runtime(msg: impl std::fmt::Display) -> Self {
        CliError { code: 1, msg: msg.to_string() }
    }
}

impl From<crate::Error> for CliError {
    fn from(e: crate::Error) -> Self {
        CliError { code: e.exit_code(), msg: e.to_string() }
    }
}

/// Runs a binary's body and turns its result into the process exit code,
/// printing `<bin>: error: <msg>` once on stderr.
pub fn run(bin: &str, body: impl FnOnce() -> Result<(), CliError>) -> ExitCode {
    match body() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{bin}: error: {}", e.msg);
            ExitCode::from(e.code)
        }
    }
}

/// A progress bar on stderr, hidden when stderr is not a terminal (pipes,
/// CI, make logs stay clean).
pub fn progress(len: u64, msg: &str) -> ProgressBar {
    let target =
        if std::io::stderr().is_terminal() { ProgressDrawTarget::stderr() } else { ProgressDrawTarget::hidden() };
    let pb = ProgressBar::with_draw_target(Some(len), target);
    pb.set_style(
        ProgressStyle::with_template("{msg:>12} [{bar:40}] {pos}/{len} {elapsed_precise} eta {eta}")
            .expect("static template")
            .progress_chars("=> "),
    );
    pb.set_message(msg.to_string());
    pb
}
