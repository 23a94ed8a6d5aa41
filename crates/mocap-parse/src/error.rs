//! The one error type of the crate. Every variant names the file, and text
//! formats also the 1-based line, so a binary prints the message as is and
//! the user can jump straight to the offending spot.

use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum ParseError {
    /// Reading or writing failed (missing file, permissions, disk).
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// Malformed content at a 1-based line of a text format.
    #[error("{}:{line}: {msg}", path.display())]
    Syntax { path: PathBuf, line: usize, msg: String },
    /// Bad input that belongs to the whole file rather than one line
    /// (no ASF found for an AMC, unknown extension, …).
    #[error("{}: {msg}", path.display())]
    Invalid { path: PathBuf, msg: String },
    /// The skeleton cannot be mapped onto the canonical joints; `msg` should
    /// list the source joints so the user can write a mapping file.
    #[error("{}: {msg}", path.display())]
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

    /// Exit code of the DESIGN.md convention: bad input (malformed content,
    /// a missing input file) is the user's to fix, 2; any other failing read
    /// or write is a runtime failure, 1.
    pub fn exit_code(&self) -> u8 {
        match self {
            ParseError::Io { source, .. } if source.kind() != std::io::ErrorKind::NotFound => 1,
            _ => 2,
        }
    }
}

impl From<ParseError> for motion_model::cli::CliError {
    fn from(e: ParseError) -> Self {
        motion_model::cli::CliError { code: e.exit_code(), msg: e.to_string() }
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
        assert_eq!(denied.exit_code(), 1);
        assert_eq!(ParseError::mapping(p, "no LHip").exit_code(), 2);
        assert!(ParseError::invalid(p, "x").to_string().starts_with("dir/a.bvh: "));
    }
}
