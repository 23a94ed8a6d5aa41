//! The error type shared by the file formats of this crate, and the
//! exit-code convention every stage's error follows.

use std::borrow::Cow;
use std::path::{Path, PathBuf};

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
    #[error("{}: {source}", shown_path(path))]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// Malformed content: `line` is 1-based; 0 means the whole file.
    #[error("{}", fmt_at(path, *line, msg))]
    Format { path: PathBuf, line: usize, msg: String },
}

fn fmt_at(path: &Path, line: usize, msg: &str) -> String {
    if line == 0 {
        format!("{}: {msg}", shown_path(path))
    } else {
        format!("{}:{line}: {msg}", shown_path(path))
    }
}

/// The most characters of a string from the user's files (an id, a file
/// name, a header) that a message quotes: any real one is shorter, and a
/// 30 MB "file name" in a labels CSV must not become a 30 MB warning.
pub const QUOTE_MAX: usize = 200;

/// The most characters of a path a message shows: PATH_MAX on Linux, so
/// every path the system could open is shown whole (a longer one, read
/// from a file, is refused as a name too long).
pub const PATH_QUOTE_MAX: usize = 4096;

/// `s` as messages quote it: whole up to [`QUOTE_MAX`] characters, else
/// its first ones, an ellipsis and its length (`abc… (30000000 bytes)`).
pub fn clipped(s: &str) -> Cow<'_, str> {
    clipped_to(s, QUOTE_MAX)
}

/// [`clipped`] to at most `max` characters.
pub fn clipped_to(s: &str, max: usize) -> Cow<'_, str> {
    match s.char_indices().nth(max) {
        None => Cow::Borrowed(s),
        Some((cut, _)) => Cow::Owned(format!("{}… ({} bytes)", &s[..cut], s.len())),
    }
}

/// A path as messages show it: [`clipped_to`] [`PATH_QUOTE_MAX`].
pub fn shown_path(path: &Path) -> String {
    clipped_to(&path.to_string_lossy(), PATH_QUOTE_MAX).into_owned()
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
/// system refuses (too long, a NUL byte in a path recorded in a file), a
/// symlink loop (ELOOP: links the user made point at each other); and
/// input a reader refused (`InvalidData`: a line past the input limit).
/// That holds for outputs too, as an output that is a folder is bad input.
/// [`EXIT_RUNTIME`] for everything else: the system failing under a valid
/// path (disk full, an I/O error, a read-only file system).
pub fn io_exit_code(e: &std::io::Error) -> u8 {
    use std::io::ErrorKind::{
        InvalidData, InvalidFilename, InvalidInput, IsADirectory, NotADirectory, NotFound, PermissionDenied,
    };
    // std gives ELOOP the unstable kind FilesystemLoop, which stable code
    // cannot match: the errno tells it.
    #[cfg(unix)]
    if e.raw_os_error() == Some(libc::ELOOP) {
        return EXIT_BAD_INPUT;
    }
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
    fn long_strings_are_clipped_with_their_length_and_short_ones_kept() {
        assert!(matches!(clipped("walk_001.bvh"), Cow::Borrowed("walk_001.bvh")));
        let exact = "é".repeat(QUOTE_MAX);
        assert!(matches!(clipped(&exact), Cow::Borrowed(_)));
        let long = format!("{exact}x");
        assert_eq!(clipped(&long), format!("{exact}… ({} bytes)", long.len()));
        let huge = "a".repeat(30_000_000);
        assert_eq!(clipped(&huge).len(), QUOTE_MAX + "… (30000000 bytes)".len());
        let e = Error::format(huge.as_str(), 3, "bad").to_string();
        assert!(e.ends_with("a… (30000000 bytes):3: bad") && e.len() < 5000, "{}", &e[..100]);
    }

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
        #[cfg(unix)]
        {
            let (a, b) = (d.path().join("a"), d.path().join("b"));
            std::os::unix::fs::symlink(&b, &a).unwrap();
            std::os::unix::fs::symlink(&a, &b).unwrap();
            let e = std::fs::File::open(&a).unwrap_err();
            assert_eq!(io_exit_code(&e), EXIT_BAD_INPUT, "a symlink loop: {e}");
        }
    }
}
