//! The one error type of the crate. Every variant names the file, and text
//! formats also the 1-based line, so a binary prints the message as is and
//! the user can jump straight to the offending spot.

use motion_model::error::shown_path;
use motion_model::{ExitCode, EXIT_BAD_INPUT};
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum ParseError {
    /// Reading or writing failed (missing file, permissions, disk).
    #[error("{}: {source}", shown_path(path))]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// Malformed content at a 1-based line of a text format.
    #[error("{}:{line}: {msg}", shown_path(path))]
    Syntax { path: PathBuf, line: usize, msg: String },
    /// Bad input that belongs to the whole file rather than one line
    /// (no ASF found for an AMC, unknown extension, …).
    #[error("{}: {msg}", shown_path(path))]
    Invalid { path: PathBuf, msg: String },
    /// The skeleton cannot be mapped onto the canonical joints; `msg` should
    /// list the source joints so the user can write a mapping file.
    #[error("{}: {msg}", shown_path(path))]
    Mapping { path: PathBuf, msg: String },
}

impl ParseError {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        ParseError::Io { path: path.into(), source }
    }
    pub fn syntax(path: &Path, line: usize, msg: impl Into<String>) -> Self {
        ParseError::Syntax { path: path.to_path_buf(), line, msg: msg.into() }
    }
    pub fn invalid(path: &Path, msg: impl Into<String>) -> Self {
        ParseError::Invalid { path: path.to_path_buf(), msg: msg.into() }
    }
    pub fn mapping(path: &Path, msg: impl Into<String>) -> Self {
        ParseError::Mapping { path: path.to_path_buf(), msg: msg.into() }
    }

    /// The line a text-format error points at, if any.
    pub fn line(&self) -> Option<usize> {
        match self {
            ParseError::Syntax { line, .. } => Some(*line),
            _ => None,
        }
    }

    /// True when the file itself is fine but its skeleton does not map (a
    /// folder of mixed skeletons skips such files by default).
    pub fn is_mapping(&self) -> bool {
        matches!(self, ParseError::Mapping { .. })
    }
}

impl From<motion_model::Error> for ParseError {
    fn from(e: motion_model::Error) -> Self {
        match e {
            motion_model::Error::Io { path, source } => ParseError::Io { path, source },
            motion_model::Error::Format { path, line: 0, msg } => ParseError::Invalid { path, msg },
            motion_model::Error::Format { path, line, msg } => ParseError::Syntax { path, line, msg },
        }
    }
}

/// Reads a whole input file (`-`: stdin) the way every stage does
/// (`motion_model::io::read_bytes`): a FIFO or device is refused, and so is
/// a file over the input limit.
pub fn read_input(path: &Path) -> Result<Vec<u8>, ParseError> {
    Ok(motion_model::io::read_bytes(path)?)
}

/// A token of an input file as error messages quote it: at most 40 bytes
/// (a binary file's first "word" may be megabytes long), invalid UTF-8
/// replaced. Control characters are escaped when the message is printed
/// (`motion_model::cli::printable`).
pub fn quoted(tok: &[u8]) -> String {
    const MAX: usize = 40;
    let cut = &tok[..tok.len().min(MAX)];
    let mut s = String::from_utf8_lossy(cut).into_owned();
    if tok.len() > MAX {
        s.push('…');
    }
    s
}

impl ExitCode for ParseError {
    /// Bad input (malformed content) is the user's to fix; a failing read
    /// or write is as `motion_model::io_exit_code` says.
    fn exit_code(&self) -> u8 {
        match self {
            ParseError::Io { source, .. } => motion_model::io_exit_code(source),
            _ => EXIT_BAD_INPUT,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_file_and_line_and_codes_follow_design() {
        let p = Path::new("dir/a.bvh");
        let e = ParseError::syntax(p, 7, "short row");
        assert_eq!(e.to_string(), "dir/a.bvh:7: short row");
        assert_eq!(e.exit_code(), 2);
        assert_eq!(e.line(), Some(7));
        let nf = ParseError::io(p, std::io::Error::from(std::io::ErrorKind::NotFound));
        assert_eq!(nf.exit_code(), 2);
        let denied = ParseError::io(p, std::io::Error::from(std::io::ErrorKind::PermissionDenied));
        assert_eq!(denied.exit_code(), 2);
        let full = ParseError::io(p, std::io::Error::from(std::io::ErrorKind::StorageFull));
        assert_eq!(full.exit_code(), 1);
        assert_eq!(ParseError::mapping(p, "no LHip").exit_code(), 2);
        assert!(ParseError::invalid(p, "x").to_string().starts_with("dir/a.bvh: "));
        assert_eq!(quoted(b"root:x:0:0"), "root:x:0:0");
        assert_eq!(quoted(&[b'a'; 50]), format!("{}…", "a".repeat(40)));
    }
}
