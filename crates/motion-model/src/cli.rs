//! What every binary does the same way: report an error once, at the top,
//! with the exit codes of docs/formats.md (0 ok, 1 runtime failure, 2 bad
//! input or usage), end quietly with 0 when the reader of its stdout went
//! away (`… | head -1`), escape control characters that messages echo
//! from input files, and size its thread pool (`-j`). Their progress bars
//! are [`crate::progress`].

use crate::{EXIT_BAD_INPUT, EXIT_RUNTIME};
use std::borrow::Cow;
use std::process::ExitCode;

/// An error as a binary reports it: a message and an exit code.
#[derive(Debug)]
pub struct CliError {
    pub code: u8,
    pub msg: String,
}

impl CliError {
    /// Bad input or usage.
    pub fn input(msg: impl std::fmt::Display) -> Self {
        CliError { code: EXIT_BAD_INPUT, msg: msg.to_string() }
    }
    /// Runtime failure.
    pub fn runtime(msg: impl std::fmt::Display) -> Self {
        CliError { code: EXIT_RUNTIME, msg: msg.to_string() }
    }
}

/// Every stage's error, reported with its own exit code.
impl<E: crate::ExitCode> From<E> for CliError {
    fn from(e: E) -> Self {
        CliError { code: e.exit_code(), msg: e.to_string() }
    }
}

/// Runs a binary's body and turns its result into the process exit code,
/// printing `<bin>: error: <msg>` once on stderr. A body that failed
/// because its stdout's reader closed the pipe ends with 0 and says
/// nothing: the reader had all it wanted.
pub fn run(bin: &str, body: impl FnOnce() -> Result<(), CliError>) -> ExitCode {
    let result = body();
    if crate::io::broken_pipe() {
        return ExitCode::SUCCESS;
    }
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{bin}: error: {}", printable(&e.msg));
            ExitCode::from(e.code)
        }
    }
}

/// Prints `<bin>: warning: <msg>` on stderr, control characters escaped.
pub fn warn(bin: &str, msg: &str) {
    eprintln!("{bin}: warning: {}", printable(msg));
}

/// A message fit for a terminal: control characters other than newline and
/// tab, which messages quote from input files (a BVH that is really
/// `/etc/passwd`, an escape sequence in a joint name), are written as
/// `\u{..}` escapes instead of being sent to the terminal.
pub fn printable(msg: &str) -> Cow<'_, str> {
    let bad = |c: char| c.is_control() && c != '\n' && c != '\t';
    if !msg.chars().any(bad) {
        return Cow::Borrowed(msg);
    }
    Cow::Owned(msg.chars().map(|c| if bad(c) { c.escape_unicode().to_string() } else { c.to_string() }).collect())
}

/// The most worker threads a binary's `-j` may ask for. Rayon starts every
/// thread it is given, and thousands of workers on a small machine make a
/// run crawl as if it hung (`elastic matrix -j 10000` on 2 cores ran over a
/// minute, `-j 2` 0.1 s); no machine the project runs on has this many
/// cores, and the output does not depend on the count.
pub const MAX_JOBS: usize = 1024;

/// Sets the worker threads of every rayon loop in the process, once, before
/// the first: `-j N` threads, or with `-j 0` or no `-j` rayon's default
/// (`RAYON_NUM_THREADS`, else all cores). Every binary calls it after
/// parsing its arguments, so `-j` overrides the variable and the variable
/// is bounded as `-j` is ([`MAX_JOBS`]) only where it is the one read.
#[cfg(feature = "cli")]
pub fn threads(jobs: Option<usize>) -> Result<(), CliError> {
    let n = match jobs {
        Some(n) if n > 0 => n,
        _ => match std::env::var("RAYON_NUM_THREADS").ok().and_then(|v| v.trim().parse::<usize>().ok()) {
            Some(n) if n > MAX_JOBS => {
                let msg = format!("RAYON_NUM_THREADS={n}: at most {MAX_JOBS} threads (the same bound as -j)");
                return Err(CliError::input(msg));
            }
            // Rayon reads the variable itself; what it makes of values
            // that are not a count (the core count) is left to it.
            _ => return Ok(()),
        },
    };
    rayon::ThreadPoolBuilder::new().num_threads(n).build_global().map_err(CliError::runtime)
}

/// Parses a `-j N` thread count (clap's `value_parser`): at most
/// [`MAX_JOBS`]; 0 is the default, all cores ([`threads`]).
pub fn parse_jobs(s: &str) -> Result<usize, String> {
    let n: usize = s.parse().map_err(|e| format!("expected a thread count, got '{s}' ({e})"))?;
    if n > MAX_JOBS {
        return Err(format!("at most {MAX_JOBS} threads, got {n}"));
    }
    Ok(n)
}

/// Parses a count of results (`--top N`, clap's `value_parser`): at least
/// 1, since a run asked for no results has nothing to write, and reading 0
/// as 1 (as `--top` once did) answers a question nobody asked.
pub fn parse_count(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(0) => Err("at least 1, got 0".into()),
        Ok(n) => Ok(n),
        Err(e) => Err(format!("expected a count, got '{s}' ({e})")),
    }
}

/// Applies a binary's `--max-input-mib` (see [`crate::io::max_input`]).
pub fn set_max_input_mib(mib: Option<u64>) {
    if let Some(m) = mib {
        crate::io::set_max_input(m.saturating_mul(1 << 20));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_are_at_least_one() {
        assert_eq!(parse_count("3"), Ok(3));
        assert!(parse_count("0").unwrap_err().contains("at least 1"));
        assert!(parse_count("-1").unwrap_err().contains("'-1'"));
    }

    #[test]
    fn thread_counts_are_bounded() {
        assert_eq!(parse_jobs("0"), Ok(0));
        assert_eq!(parse_jobs("1024"), Ok(MAX_JOBS));
        assert_eq!(parse_jobs("1025"), Err("at most 1024 threads, got 1025".into()));
        assert!(parse_jobs("-1").is_err() && parse_jobs("x").is_err());
    }

    #[test]
    fn control_characters_are_escaped_but_newlines_kept() {
        assert!(matches!(printable("a.bvh:1: expected HIERARCHY"), Cow::Borrowed(_)));
        assert_eq!(printable("found '\u{1b}[2Jx\r'\nnext\tline"), "found '\\u{1b}[2Jx\\u{d}'\nnext\tline");
    }
}
