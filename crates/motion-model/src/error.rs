//! The error type shared by the file formats of this crate, and the
//! exit-code convention every stage's error follows.

use std::path::PathBuf;

/// Exit code of a run that failed on its input or usage: the user's to fix.
pub const EXIT_BAD_INPUT: u8 = 2;
/// Exit code of a run that failed at run time (a failing read or write).
pub const EXIT_RUNTIME: u8 = 1;

/// The exit-code convention of docs/formats.md (0 ok, [`EXIT_RUNTIME`],
/// [`EXIT_BAD_INPUT`]), in one place: each stage's error type says which
/// of its failures is which, and [`crate::cli::run`] ends a binary with it
/// (any such error converts into a [`crate::cli::CliError`] with `?`).
/// Not `std::process::ExitCode`: the code a failure maps to.
pub trait ExitCode: std::fmt::Display {
    /// [`EXIT_BAD_INPUT`] or [`EXIT_RUNTIME`].
    fn exit_code(&self) -> u8;
}

/// Errors reading or writing the pipeline's files. Every variant names the
/// file, and the line where the format has lines, so a binary can print it
/// as is.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// Malformed content: `line` is 1-based; 0 means the whole file.
    #[error("{}", fmt_at(path, *line, msg))]
    Format { path: PathBuf, line: usize, msg: String },
}

fn fmt_at(path: &std::path::Path, line: usize, msg: &str) -> String {
    if line == 0 {
        format!("{}: {msg}", path.display())
    } else {
        format!("{}:{line}: {msg}", path.display())
    }
}

impl Error {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io { path: path.into(), source }
    }
    pub fn format(path: impl Into<PathBuf>, line: usize, msg: impl Into<String>) -> Self {
        Error::Format { path: path.into(), line, msg: msg.into() }
    }
}

impl ExitCode for Error {
    /// Malformed input is the user's to fix; a failing read or write is a
    /// runtime failure, except a missing input file, which is bad usage,
    /// and input a reader refused as invalid (`InvalidData`: a line past
    /// the input limit), which is bad input.
    fn exit_code(&self) -> u8 {
        use std::io::ErrorKind::{InvalidData, NotFound};
        match self {
            Error::Format { .. } => EXIT_BAD_INPUT,
            Error::Io { source, .. } if matches!(source.kind(), NotFound | InvalidData) => EXIT_BAD_INPUT,
            Error::Io { .. } => EXIT_RUNTIME,
        }
    }
}

pub type Result<T, E = Error> = std::result::Result<T, E>;
