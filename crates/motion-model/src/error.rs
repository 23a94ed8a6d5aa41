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

/// The exit code of a failing read or write of a file the user named.
///
/// [`EXIT_BAD_INPUT`] when the path cannot be used as it was given, which
/// only the user can change: missing, not theirs to open, a folder where a
/// file is wanted or a file where a folder is (`x.bvh/y`), a name the
/// system refuses (too long, a NUL byte in a path recorded in a file); and
/// input a reader refused (`InvalidData`: a line past the input limit).
/// That holds for outputs too, as an output that is a folder is bad input.
/// [`EXIT_RUNTIME`] for everything else: the system failing under a valid
/// path (disk full, an I/O error, a read-only file system).
pub fn io_exit_code(e: &std::io::Error) -> u8 {
    use std::io::ErrorKind::{
        InvalidData, InvalidFilename, InvalidInput, IsADirectory, NotADirectory, NotFound, PermissionDenied,
    };
    match e.kind() {
        NotFound | PermissionDenied | NotADirectory | IsADirectory | InvalidFilename | InvalidInput | InvalidData => {
            EXIT_BAD_INPUT
        }
        _ => EXIT_RUNTIME,
    }
}

impl ExitCode for Error {
    /// Malformed input is the user's to fix; a failing read or write is
    /// as [`io_exit_code`] says.
    fn exit_code(&self) -> u8 {
        match self {
            Error::Format { .. } => EXIT_BAD_INPUT,
            Error::Io { source, .. } => io_exit_code(source),
        }
    }
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::ErrorKind;

    #[test]
    fn a_path_that_cannot_be_used_is_bad_input_and_a_failing_system_a_runtime_failure() {
        let code = |kind: ErrorKind| Error::io("x.jsonl", std::io::Error::from(kind)).exit_code();
        for kind in [
            ErrorKind::NotFound,
            ErrorKind::PermissionDenied,
            ErrorKind::NotADirectory,
            ErrorKind::IsADirectory,
            ErrorKind::InvalidFilename,
            ErrorKind::InvalidInput,
            ErrorKind::InvalidData,
        ] {
            assert_eq!(code(kind), EXIT_BAD_INPUT, "{kind:?}");
        }
        for kind in [ErrorKind::StorageFull, ErrorKind::ReadOnlyFilesystem, ErrorKind::Interrupted, ErrorKind::Other] {
            assert_eq!(code(kind), EXIT_RUNTIME, "{kind:?}");
        }
        // As the system reports them.
        let d = tempfile::tempdir().unwrap();
        let file = d.path().join("a.bvh");
        std::fs::write(&file, "").unwrap();
        for (path, kind) in [(file.join("b"), ErrorKind::NotADirectory), ("a\0b".into(), ErrorKind::InvalidInput)] {
            let e = std::fs::File::open(&path).unwrap_err();
            assert_eq!(e.kind(), kind, "{}", path.display());
            assert_eq!(io_exit_code(&e), EXIT_BAD_INPUT);
        }
    }
}
