//! The error type shared by the file formats of this crate.

use std::path::PathBuf;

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
    /// Exit code of the convention in docs/formats.md: malformed input is
    /// the user's to fix (2); a failing read or write is a runtime failure
    /// (1), except a missing input file, which is bad usage (2), and input
    /// a reader refused as invalid (`InvalidData`: a line past the input
    /// limit), which is bad input (2).
    pub fn exit_code(&self) -> u8 {
        use std::io::ErrorKind::{InvalidData, NotFound};
        match self {
            Error::Format { .. } => 2,
            Error::Io { source, .. } if matches!(source.kind(), NotFound | InvalidData) => 2,
            Error::Io { .. } => 1,
        }
    }
}

pub type Result<T, E = Error> = std::result::Result<T, E>;
