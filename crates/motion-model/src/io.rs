//! File plumbing shared by every binary: `-` for stdin/stdout, bounded
//! reading, JSON Lines with file:line errors, and atomic outputs.
//!
//! **Inputs.** A named input must be a regular file: a FIFO, a socket or a
//! device (`/dev/zero`) is refused before it is opened, so it can neither
//! hang the run nor fill memory; `-` reads standard input. No input is read
//! without a bound: a file read whole may hold at most [`max_input`] bytes,
//! and a file read line by line (JSON Lines, CSV) may hold lines of at most
//! that many bytes ([`DEFAULT_MAX_INPUT`], 1 GiB, unless a binary's
//! `--max-input-mib` raised it). Going past it is bad input (exit 2) naming
//! the file and the limit. Stdin read whole is kept, so every reader of `-`
//! in one run sees the same bytes.
//!
//! **Outputs.** [`Output`] writes to a temporary file created with an
//! unpredictable name beside the target (`tempfile`), flushes and fsyncs
//! it, and renames it into place on [`Output::commit`]; dropping an
//! uncommitted [`Output`] removes the temporary file. So a run that fails
//! half-way leaves neither a half-written file nor a stray temporary, and
//! `make`'s timestamps stay honest. A missing output folder is created;
//! an output that is a folder, or ends in a slash, is bad input.
//! Temporary names carry the writer's process id (`.NAME.PID.XXXXXX.tmp`),
//! so the temporaries of a killed run (kill -9 runs no clean-up) are
//! removed by the next run writing the same file, once that process is
//! gone. Errors name the target, never the temporary. A run refuses an
//! output that is one of its inputs, or two outputs that are one file
//! ([`check_outputs`]), before it writes anything. A target that
//! exists and is not a regular file (`/dev/null`, `/dev/stdout`, a FIFO;
//! through a symlink too) is written in place, as the shell's `>` would:
//! renaming over it would replace the device or pipe with a file, and a
//! stream has no half-written state to hide.
//!
//! **Broken pipes.** A write to stdout that fails because the reader went
//! away (`… | head -1`) is remembered ([`broken_pipe`]); the binaries then
//! end quietly with exit 0 (`crate::cli::run`), as Unix tools do.

use crate::error::{Error, Result};
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::fs::File;
use std::io::{self, BufRead, BufReader, BufWriter, Read, Seek, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Mutex;

/// The default bound on one input read whole, and on one line of an input
/// read line by line: 1 GiB, far above any real mocap file or motion record
/// (the largest in the test data is under 4 MiB) and far below the memory
/// of the machines the project runs on.
pub const DEFAULT_MAX_INPUT: u64 = 1 << 30;

static MAX_INPUT: AtomicU64 = AtomicU64::new(DEFAULT_MAX_INPUT);
static BROKEN_PIPE: AtomicBool = AtomicBool::new(false);
/// Standard input once [`read_bytes`] has read it whole, kept for the
/// process: a run that reads `-` twice (a query parsed to be matched, then
/// again to be drawn) gets the same bytes, where the stream would be empty.
static STDIN: Mutex<Option<Vec<u8>>> = Mutex::new(None);

/// The current input bound in bytes (see the module docs).
pub fn max_input() -> u64 {
    MAX_INPUT.load(Ordering::Relaxed)
}

/// Sets the input bound for the rest of the process (a binary's
/// `--max-input-mib`).
pub fn set_max_input(bytes: u64) {
    MAX_INPUT.store(bytes.max(1), Ordering::Relaxed);
}

/// True once a write to stdout failed because its reader closed the pipe.
pub fn broken_pipe() -> bool {
    BROKEN_PIPE.load(Ordering::Relaxed)
}

/// True for the conventional `-` meaning stdin or stdout.
pub fn is_stdio(path: &Path) -> bool {
    path.as_os_str() == "-"
}

fn limit_text(limit: u64) -> String {
    if limit >= 1 << 20 {
        format!("{} MiB", limit >> 20)
    } else {
        format!("{limit} bytes")
    }
}

/// The message of an input over the bound `limit` (`what`: "file" or "a line").
fn over_limit(what: &str, limit: u64) -> String {
    format!("{what} larger than the input limit of {} (raise it with --max-input-mib)", limit_text(limit))
}

/// Checks that `path` names a regular file (following symlinks) and returns
/// its size. A folder, FIFO, socket or device is bad input: reading a FIFO
/// may never end and a device may never run dry.
pub fn check_regular(path: &Path) -> Result<u64> {
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
    if meta.is_dir() {
        return Err(Error::format(path, 0, "is a folder, not a file"));
    }
    if !meta.is_file() {
        return Err(Error::format(
            path,
            0,
            "not a regular file (a FIFO, socket or device); give - to read standard input",
        ));
    }
    Ok(meta.len())
}

/// A reader that fails with `InvalidData` once a line (bytes between
/// newlines) grows past the input bound, so line-by-line readers never
/// buffer an endless line.
struct LineLimit<R> {
    inner: R,
    limit: u64,
    since_newline: u64,
}

impl<R: Read> Read for LineLimit<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let n = self.inner.read(buf)?;
        let got = &buf[..n];
        self.since_newline = match got.iter().rposition(|&b| b == b'\n') {
            Some(k) => (n - k - 1) as u64,
            None => self.since_newline + n as u64,
        };
        if self.since_newline > self.limit {
            return Err(io::Error::new(io::ErrorKind::InvalidData, over_limit("a line", self.limit)));
        }
        Ok(n)
    }
}

/// Opens a file, or stdin for `-`, buffered, for reading line by line: a
/// named input must be a regular file, and no line may pass the input
/// bound.
pub fn open_input(path: &Path) -> Result<Box<dyn BufRead>> {
    open_input_within(path, max_input())
}

fn open_input_within(path: &Path, limit: u64) -> Result<Box<dyn BufRead>> {
    let inner: Box<dyn Read> = if is_stdio(path) {
        Box::new(io::stdin())
    } else {
        check_regular(path)?;
        Box::new(File::open(path).map_err(|e| Error::io(path, e))?)
    };
    Ok(Box::new(BufReader::with_capacity(1 << 16, LineLimit { inner, limit, since_newline: 0 })))
}

/// Reads a whole file (or stdin) as bytes: a named input must be a regular
/// file, and neither may hold more than the input bound. Stdin is read
/// once; a second call returns the same bytes.
pub fn read_bytes(path: &Path) -> Result<Vec<u8>> {
    read_bytes_within(path, max_input())
}

fn read_bytes_within(path: &Path, limit: u64) -> Result<Vec<u8>> {
    if is_stdio(path) {
        let mut kept = STDIN.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        if kept.is_none() {
            *kept = Some(read_within(io::stdin(), path, limit, Vec::new())?);
        }
        return Ok(kept.clone().unwrap_or_default());
    }
    let len = check_regular(path)?;
    if len > limit {
        return Err(Error::format(path, 0, over_limit("file", limit)));
    }
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    read_within(file, path, limit, Vec::with_capacity(len as usize))
}

/// Reads `reader` to its end into `buf`, failing past `limit` bytes.
fn read_within(reader: impl Read, path: &Path, limit: u64, mut buf: Vec<u8>) -> Result<Vec<u8>> {
    // One byte past the bound tells a file at the bound from a longer one
    // (a file may grow while it is read; stdin has no size). Saturating: a
    // limit raised to u64::MAX must not wrap to reading nothing.
    reader.take(limit.saturating_add(1)).read_to_end(&mut buf).map_err(|e| Error::io(path, e))?;
    if buf.len() as u64 > limit {
        return Err(Error::format(path, 0, over_limit("file", limit)));
    }
    Ok(buf)
}

/// Reads JSON Lines: one value per non-blank line. A line that does not
/// parse is an error naming the file and the 1-based line.
pub fn read_jsonl<T: DeserializeOwned + Send>(path: &Path) -> Result<Vec<T>> {
    let mut out = Vec::new();
    for_each_jsonl(path, |_, v| {
        out.push(v);
        Ok(())
    })?;
    Ok(out)
}

/// Streams JSON Lines into `f(line_number, value)`; `f` may reject a value
/// with a message, which becomes a file:line error.
pub fn for_each_jsonl<T: DeserializeOwned + Send>(
    path: &Path,
    mut f: impl FnMut(usize, T) -> Result<(), String>,
) -> Result<()> {
    for_each_jsonl_in(open_input(path)?, path, |span, v| f(span.line, v))
}

/// [`for_each_jsonl`] with each record's [`Span`], so that a reader can
/// later read one record again without the rest ([`LineFile`]).
pub fn for_each_jsonl_span<T: DeserializeOwned + Send>(
    path: &Path,
    f: impl FnMut(Span, T) -> Result<(), String>,
) -> Result<()> {
    for_each_jsonl_in(open_input(path)?, path, f)
}

/// [`for_each_jsonl_span`] over any reader; `path` names it in errors.
/// Lines are parsed in parallel a batch at a time (parsing is what reading
/// a motions.jsonl costs) and handed to `f` in order, so `f` sees exactly
/// what a line-by-line reader gives it, errors included: the first failing
/// line, in line order, is the error. (Reading the next batch while one is
/// parsed measured no faster on 2 cores: the parse is the work.)
pub fn for_each_jsonl_in<T: DeserializeOwned + Send>(
    reader: impl BufRead,
    path: &Path,
    mut f: impl FnMut(Span, T) -> Result<(), String>,
) -> Result<()> {
    let (mut batch, mut bytes, mut offset) = (Vec::new(), 0, 0u64);
    for (i, line) in reader.split(b'\n').enumerate() {
        let line = match line {
            Ok(line) => line,
            Err(e) => {
                // The lines before a failed read come first, as they would
                // line by line.
                parse_batch(&mut batch, path, &mut f)?;
                return Err(Error::io(path, e));
            }
        };
        bytes += line.len();
        let span = Span { line: i + 1, offset, len: line.len() as u64 };
        offset += span.len + 1;
        batch.push((span, line));
        if batch.len() == BATCH_LINES || bytes >= BATCH_BYTES {
            parse_batch(&mut batch, path, &mut f)?;
            bytes = 0;
        }
    }
    parse_batch(&mut batch, path, &mut f)
}

/// Where a JSON Lines record lies in its file: its line number (1-based)
/// and its bytes, newline excluded. Stored as `[line, offset, len]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(from = "[u64; 3]", into = "[u64; 3]")]
pub struct Span {
    pub line: usize,
    pub offset: u64,
    pub len: u64,
}

impl From<[u64; 3]> for Span {
    fn from([line, offset, len]: [u64; 3]) -> Span {
        Span { line: line as usize, offset, len }
    }
}

impl From<Span> for [u64; 3] {
    fn from(s: Span) -> [u64; 3] {
        [s.line as u64, s.offset, s.len]
    }
}

/// A JSON Lines file read one record at a time at the [`Span`]s an earlier
/// full read recorded. It is opened only when it still has the size that
/// read saw, and each span must lie inside it; a record is parsed and
/// reported exactly as [`for_each_jsonl`] would report its line.
pub struct LineFile {
    path: PathBuf,
    file: Mutex<File>,
    size: u64,
}

impl LineFile {
    /// Opens `path` when it is a regular file of `size` bytes; `Ok(None)`
    /// when its size differs (it is not the file the spans describe).
    pub fn open(path: &Path, size: u64) -> Result<Option<LineFile>> {
        if check_regular(path)? != size {
            return Ok(None);
        }
        let file = File::open(path).map_err(|e| Error::io(path, e))?;
        Ok(Some(LineFile { path: path.to_path_buf(), file: Mutex::new(file), size }))
    }

    /// The record at `span`; a blank line, a span outside the file or over
    /// the input bound is an error naming the file and line.
    pub fn read<T: DeserializeOwned>(&self, span: Span) -> Result<T> {
        let at = |msg: &str| self.error(span, msg);
        if span.offset.checked_add(span.len).is_none_or(|end| end > self.size) {
            return Err(at("the recorded line lies outside the file: the file changed since it was indexed"));
        }
        if span.len > max_input() {
            return Err(at(&over_limit("a line", max_input())));
        }
        let mut line = vec![0; span.len as usize];
        {
            let mut file = self.file.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
            file.seek(io::SeekFrom::Start(span.offset)).map_err(|e| Error::io(&self.path, e))?;
            file.read_exact(&mut line).map_err(|e| Error::io(&self.path, e))?;
        }
        parse_line(&self.path, span.line, &line)?.ok_or_else(|| at("a blank line where a record was indexed"))
    }

    /// An error of the record at `span`, naming the file and its line.
    pub fn error(&self, span: Span, msg: impl Into<String>) -> Error {
        Error::format(&self.path, span.line, msg)
    }
}

/// Lines parsed at once by [`for_each_jsonl_in`]: a batch ends at this many
/// lines or this many bytes, whichever comes first.
const BATCH_LINES: usize = 4096;
const BATCH_BYTES: usize = 32 << 20;

/// Parses `batch` (spans and bytes) in parallel, then hands
/// each value to `f` in order; empties the batch.
fn parse_batch<T: DeserializeOwned + Send>(
    batch: &mut Vec<(Span, Vec<u8>)>,
    path: &Path,
    f: &mut impl FnMut(Span, T) -> Result<(), String>,
) -> Result<()> {
    use rayon::prelude::*;
    let parsed: Vec<Result<Option<T>>> = batch.par_iter().map(|(s, line)| parse_line(path, s.line, line)).collect();
    for ((s, _), v) in batch.iter().zip(parsed) {
        if let Some(v) = v? {
            f(*s, v).map_err(|msg| Error::format(path, s.line, msg))?;
        }
    }
    batch.clear();
    Ok(())
}

/// Line `n` of a JSON Lines file: its value, or `None` when it is blank.
fn parse_line<T: DeserializeOwned>(path: &Path, n: usize, line: &[u8]) -> Result<Option<T>> {
    let line = if n == 1 { without_bom(line) } else { line };
    let text = std::str::from_utf8(line).map_err(|_| Error::format(path, n, "not UTF-8"))?.trim();
    if text.is_empty() {
        return Ok(None);
    }
    serde_json::from_str(text).map(Some).map_err(|e| Error::format(path, n, e.to_string()))
}

/// The first record of a JSON Lines file, or `None` when it holds none
/// (the caller says what is missing). The rest of the file is read too, so a
/// broken later line is an error as with [`for_each_jsonl`]; `check` may
/// reject the first record with a message, which becomes a file:line error
/// before any later line is looked at.
pub fn read_first_jsonl<T: DeserializeOwned + Send>(
    path: &Path,
    check: impl FnOnce(&T) -> std::result::Result<(), String>,
) -> Result<Option<T>> {
    let mut check = Some(check);
    let mut first = None;
    for_each_jsonl(path, |_, v: T| {
        if let Some(check) = check.take() {
            check(&v)?;
            first = Some(v);
        }
        Ok(())
    })?;
    Ok(first)
}

/// Reads one JSON document.
pub fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T> {
    let bytes = read_bytes(path)?;
    serde_json::from_slice(without_bom(&bytes)).map_err(|e| Error::format(path, e.line(), e.to_string()))
}

/// `bytes` past a UTF-8 byte-order mark: JSON forbids one and BVH, ASF and
/// AMC say nothing of it, but editors on Windows write it and it carries
/// no content, so every reader skips it at the start of a file (line
/// numbers stay as they were).
pub fn without_bom(bytes: &[u8]) -> &[u8] {
    bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes)
}

/// What identifies a file an output may clash with: its device and inode
/// where it exists (so hard links, symlinks and `./a` against `a` match),
/// else the path it would be created at.
#[derive(PartialEq)]
enum FileId {
    Node(u64, u64),
    Path(PathBuf),
}

/// The identity of `path` as a file a run reads or replaces; `None` for
/// `-` and for what exists and is not a regular file (a device or FIFO is
/// written in place, and many outputs may go to `/dev/null` alike).
fn file_id(path: &Path) -> Option<FileId> {
    if is_stdio(path) {
        return None;
    }
    if let Ok(meta) = std::fs::metadata(path) {
        if !meta.is_file() {
            return None;
        }
        #[cfg(unix)]
        {
            use std::os::unix::fs::MetadataExt;
            return Some(FileId::Node(meta.dev(), meta.ino()));
        }
        #[cfg(not(unix))]
        return path.canonicalize().ok().map(FileId::Path);
    }
    let name = path.file_name()?;
    let dir = folder_of(path);
    let dir = dir.canonicalize().or_else(|_| std::path::absolute(&dir)).ok()?;
    Some(FileId::Path(dir.join(name)))
}

/// Refuses a run that would replace one of its own inputs with an output,
/// or write two of its outputs to one file (one would silently replace the
/// other): bad usage (exit 2) naming the output, before anything is
/// written. `-` is never a file.
pub fn check_outputs<'a, 'b>(
    inputs: impl IntoIterator<Item = &'a Path>,
    outputs: impl IntoIterator<Item = &'b Path>,
) -> Result<()> {
    let inputs: Vec<(&Path, FileId)> = inputs.into_iter().filter_map(|p| Some((p, file_id(p)?))).collect();
    let mut seen: Vec<(&Path, FileId)> = Vec::new();
    for out in outputs {
        let Some(id) = file_id(out) else { continue };
        if let Some((input, _)) = inputs.iter().find(|(_, i)| *i == id) {
            let aka = if *input == out { String::new() } else { format!(" ({})", input.display()) };
            return Err(Error::format(out, 0, format!("the output is also an input{aka}: give another output file")));
        }
        if let Some((other, _)) = seen.iter().find(|(_, o)| *o == id) {
            let aka = if *other == out { String::new() } else { format!(" ({})", other.display()) };
            return Err(Error::format(out, 0, format!("named for two outputs{aka}: one would replace the other")));
        }
        seen.push((out, id));
    }
    Ok(())
}

/// Stdout that remembers a broken pipe (see the module docs).
struct Stdout(io::Stdout);

impl Stdout {
    fn note<T>(r: io::Result<T>) -> io::Result<T> {
        if let Err(e) = &r {
            if e.kind() == io::ErrorKind::BrokenPipe {
                BROKEN_PIPE.store(true, Ordering::Relaxed);
            }
        }
        r
    }
}

impl Write for Stdout {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        Stdout::note(self.0.write(buf))
    }
    fn flush(&mut self) -> io::Result<()> {
        Stdout::note(self.0.flush())
    }
}

enum Sink {
    Stdout(BufWriter<Stdout>),
    File(BufWriter<tempfile::NamedTempFile>),
    /// A device or FIFO, opened as it is (see the module docs).
    Stream(BufWriter<File>),
    /// Stdout or a stream, written only at the commit from an unnamed
    /// temporary file ([`Output::create_staged`]).
    Staged(BufWriter<File>, Box<Sink>),
}

/// An output file written atomically (temp + fsync + rename), or stdout for
/// `-` (see the module docs).
pub struct Output {
    target: PathBuf,
    sink: Option<Sink>,
}

/// The folder an output goes to (`.` for a bare file name).
fn folder_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Removes the temporaries `.NAME.PID.*.tmp` of `name` in `dir` left by
/// processes that no longer run (a kill -9 between create and commit).
/// Where the system cannot tell whether a process runs (no `/proc`),
/// nothing is removed.
fn remove_stale_temporaries(dir: &Path, name: &str) {
    let proc = Path::new("/proc");
    if !proc.join("self").exists() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    let prefix = format!(".{name}.");
    for e in entries.flatten() {
        let file = e.file_name();
        let Some(rest) = file.to_str().and_then(|f| f.strip_prefix(&prefix)).and_then(|r| r.strip_suffix(".tmp"))
        else {
            continue;
        };
        let pid = rest.split('.').next().unwrap_or_default();
        if pid.parse::<u32>().is_ok() && !proc.join(pid).exists() {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

impl Output {
    /// Starts writing `path` (`-`: stdout). The output folder is created
    /// when missing.
    pub fn create(path: &Path) -> Result<Output> {
        if is_stdio(path) {
            let out = BufWriter::new(Stdout(io::stdout()));
            return Ok(Output { target: path.into(), sink: Some(Sink::Stdout(out)) });
        }
        if std::fs::metadata(path).is_ok_and(|m| !m.is_file() && !m.is_dir()) {
            let file = std::fs::OpenOptions::new().write(true).open(path).map_err(|e| Error::io(path, e))?;
            return Ok(Output {
                target: path.into(),
                sink: Some(Sink::Stream(BufWriter::with_capacity(1 << 16, file))),
            });
        }
        // Else the temporary would be written and only its rename fail, as
        // an I/O error; a trailing slash means a folder even before one
        // exists (the file name would be the folder's).
        if path.is_dir() || path.as_os_str().to_string_lossy().ends_with(std::path::is_separator) {
            return Err(Error::format(path, 0, "is a folder, not a file"));
        }
        let name = path.file_name().ok_or_else(|| Error::format(path, 0, "output path has no file name"))?;
        let dir = folder_of(path);
        if let Err(e) = std::fs::create_dir_all(&dir) {
            if dir.exists() && !dir.is_dir() {
                return Err(Error::format(
                    &dir,
                    0,
                    format!("is not a folder, so {} cannot be written", path.display()),
                ));
            }
            return Err(Error::io(&dir, e));
        }
        let name = name.to_string_lossy();
        remove_stale_temporaries(&dir, &name);
        let prefix = format!(".{name}.{}.", std::process::id());
        let mut builder = tempfile::Builder::new();
        builder.prefix(&prefix).suffix(".tmp");
        // The permissions File::create gives (0666 less the umask), not
        // tempfile's private 0600: the output is an ordinary file.
        #[cfg(unix)]
        builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
        let tmp = builder.tempfile_in(&dir).map_err(|e| Error::io(path, e))?;
        Ok(Output { target: path.into(), sink: Some(Sink::File(BufWriter::with_capacity(1 << 16, tmp))) })
    }

    pub fn path(&self) -> &Path {
        &self.target
    }

    /// [`Output::create`] for a run that writes while it still reads its
    /// inputs: a target written as it goes (stdout, a device, a FIFO) gets
    /// nothing until [`Output::commit`], what is written being staged in an
    /// unnamed temporary file and copied whole then, so a run that fails
    /// partway leaves a pipe without a line as it leaves a file as it was.
    pub fn create_staged(path: &Path) -> Result<Output> {
        let mut out = Output::create(path)?;
        if matches!(out.sink, Some(Sink::Stdout(_) | Sink::Stream(_))) {
            let file = tempfile::tempfile().map_err(|e| Error::io(path, e))?;
            let target = out.sink.take().expect("matched above");
            out.sink = Some(Sink::Staged(BufWriter::with_capacity(1 << 16, file), Box::new(target)));
        }
        Ok(out)
    }

    /// Flushes, syncs and moves the file into place.
    pub fn commit(mut self) -> Result<()> {
        let sink = self.sink.take().expect("output used after commit");
        self.commit_sink(sink)
    }

    fn commit_sink(&mut self, sink: Sink) -> Result<()> {
        let fail = |e| Error::io(&self.target, e);
        match sink {
            Sink::Staged(staged, target) => {
                let mut file = staged.into_inner().map_err(|e| fail(e.into_error()))?;
                file.seek(io::SeekFrom::Start(0)).map_err(fail)?;
                let mut target = *target;
                io::copy(&mut file, sink_writer(&mut target)).map_err(fail)?;
                self.commit_sink(target)
            }
            // A device or pipe has nothing to sync (fsync fails on some).
            Sink::Stdout(mut w) => w.flush().map_err(fail),
            Sink::Stream(mut w) => w.flush().map_err(fail),
            Sink::File(w) => {
                let tmp = w.into_inner().map_err(|e| fail(e.into_error()))?;
                tmp.as_file().sync_all().map_err(fail)?;
                tmp.persist(&self.target).map_err(|e| fail(e.error))?;
                // The rename itself is durable once the folder is synced;
                // best effort, as not every file system allows it.
                if let Ok(d) = File::open(folder_of(&self.target)) {
                    let _ = d.sync_all();
                }
                Ok(())
            }
        }
    }

    fn writer(&mut self) -> &mut dyn Write {
        sink_writer(self.sink.as_mut().expect("output used after commit"))
    }
}

fn sink_writer(sink: &mut Sink) -> &mut dyn Write {
    match sink {
        Sink::Stdout(w) => w,
        Sink::File(w) => w,
        Sink::Stream(w) => w,
        Sink::Staged(w, _) => w,
    }
}

impl Write for Output {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.writer().write(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.writer().flush()
    }
}

/// Writes everything `f` produces to `path` atomically.
pub fn write_with(path: &Path, f: impl FnOnce(&mut Output) -> io::Result<()>) -> Result<()> {
    written(path, f)?.commit()
}

/// Everything `f` produces, flushed to `path`'s temporary but not yet put
/// in place: a run with several outputs writes them all first and then
/// commits them ([`commit_all`]), so a run that fails on one leaves none.
pub fn written(path: &Path, f: impl FnOnce(&mut Output) -> io::Result<()>) -> Result<Output> {
    let mut out = Output::create(path)?;
    f(&mut out).and_then(|()| out.flush()).map_err(|e| Error::io(path, e))?;
    Ok(out)
}

/// [`written`] for one pretty-printed JSON document with a final newline.
pub fn json_written<T: Serialize>(path: &Path, value: &T) -> Result<Output> {
    written(path, |out| {
        serde_json::to_writer_pretty(&mut *out, value)?;
        out.write_all(b"\n")
    })
}

/// Commits outputs made by [`written`], in order.
pub fn commit_all(outputs: impl IntoIterator<Item = Output>) -> Result<()> {
    outputs.into_iter().try_for_each(Output::commit)
}

/// Writes values as JSON Lines, atomically.
pub fn write_jsonl<'a, T: Serialize + 'a>(path: &Path, items: impl IntoIterator<Item = &'a T>) -> Result<()> {
    write_with(path, |out| {
        for item in items {
            serde_json::to_writer(&mut *out, item)?;
            out.write_all(b"\n")?;
        }
        Ok(())
    })
}

/// Writes one pretty-printed JSON document with a final newline, atomically.
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    json_written(path, value)?.commit()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testdata::file_names as names_in;
    use crate::ExitCode;

    /// Lines are parsed a batch at a time in parallel: over several
    /// batches (blank lines between) every value reaches `f` once, in
    /// order, with its line number, and the first failing line, in line
    /// order, is the error whether `f` or the parse fails it and whichever
    /// batch holds the other.
    #[test]
    fn jsonl_in_batches_is_read_as_line_by_line() {
        let n = 2 * BATCH_LINES + 17;
        let text: String = (0..n).map(|i| if i % 5 == 4 { "\n".to_string() } else { format!("{i}\n") }).collect();
        let mut got = Vec::new();
        for_each_jsonl_in(text.as_bytes(), Path::new("x.jsonl"), |s, v: usize| {
            got.push((s.line, v));
            Ok(())
        })
        .unwrap();
        let want: Vec<(usize, usize)> = (0..n).filter(|i| i % 5 != 4).map(|i| (i + 1, i)).collect();
        assert_eq!(got, want);
        // A value refused on line 3 and a broken line 9 000: line 3.
        let broken = text.replace("\n8999\n", "\n[\n");
        let refuse = |s: Span, _: usize| if s.line == 3 { Err("refused".to_string()) } else { Ok(()) };
        let e = for_each_jsonl_in(broken.as_bytes(), Path::new("x.jsonl"), refuse).unwrap_err();
        assert!(e.to_string().starts_with("x.jsonl:3: refused"), "{e}");
        // The same with both in one batch: line 3 still.
        let broken = text.replace("\n8\n", "\n[\n");
        let e = for_each_jsonl_in(broken.as_bytes(), Path::new("x.jsonl"), refuse).unwrap_err();
        assert!(e.to_string().starts_with("x.jsonl:3: refused"), "{e}");
        // A broken line 9 and a value refused on line 5 000: line 9.
        let broken = text.replace("\n8\n", "\n[\n");
        let refuse = |s: Span, _: usize| if s.line == 5000 { Err("refused".to_string()) } else { Ok(()) };
        let e = for_each_jsonl_in(broken.as_bytes(), Path::new("x.jsonl"), refuse).unwrap_err();
        assert!(e.to_string().starts_with("x.jsonl:9:"), "{e}");
    }

    /// A read that fails mid-file: the lines before it reach `f` first (a
    /// refusal among them is the error), then the read's error.
    #[test]
    fn jsonl_lines_before_a_failed_read_come_first() {
        struct Failing(std::io::Cursor<Vec<u8>>);
        impl std::io::Read for Failing {
            fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
                match self.0.read(buf)? {
                    0 => Err(std::io::Error::other("the disk went away")),
                    k => Ok(k),
                }
            }
        }
        let reader = || std::io::BufReader::new(Failing(std::io::Cursor::new(b"1\n2\n3\n".to_vec())));
        let mut got = Vec::new();
        let e = for_each_jsonl_in(reader(), Path::new("x.jsonl"), |_, v: u32| {
            got.push(v);
            Ok(())
        })
        .unwrap_err();
        assert_eq!(got, [1, 2, 3]);
        assert!(e.to_string().contains("the disk went away"), "{e}");
        let e = for_each_jsonl_in(reader(), Path::new("x.jsonl"), |s, _: u32| {
            if s.line == 2 {
                return Err("refused".into());
            }
            Ok(())
        })
        .unwrap_err();
        assert!(e.to_string().starts_with("x.jsonl:2: refused"), "{e}");
    }

    /// Every record read back at its span is the record the full read
    /// gave (a BOM, blank and CRLF lines about it); a file of another size
    /// is not opened, and a span outside the file or on a blank line is an
    /// error naming the file and the span's line.
    #[test]
    fn records_read_again_at_their_spans() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("x.jsonl");
        let text = "\u{feff}{\"a\":1}\n\n{\"a\":[2,3]}\r\n  {\"a\":\"é\"}\n{\"a\":4}";
        std::fs::write(&p, text).unwrap();
        let mut read = Vec::new();
        for_each_jsonl_span(&p, |s, v: serde_json::Value| {
            read.push((s, v));
            Ok(())
        })
        .unwrap();
        assert_eq!(read.iter().map(|(s, _)| s.line).collect::<Vec<_>>(), [1, 3, 4, 5]);
        let file = LineFile::open(&p, text.len() as u64).unwrap().expect("same size");
        for (s, v) in read.iter().rev() {
            assert_eq!(&file.read::<serde_json::Value>(*s).unwrap(), v);
        }
        assert!(LineFile::open(&p, text.len() as u64 + 1).unwrap().is_none());
        let outside = Span { line: 5, offset: read[3].0.offset, len: 99 };
        let e = file.read::<serde_json::Value>(outside).unwrap_err().to_string();
        assert!(e.starts_with("x.jsonl:5:") || e.contains("x.jsonl:5:"), "{e}");
        assert!(e.contains("outside the file"), "{e}");
        let huge = Span { line: 5, offset: u64::MAX, len: 2 };
        assert!(file.read::<serde_json::Value>(huge).unwrap_err().to_string().contains("outside the file"));
        let blank = Span { line: 2, offset: read[0].0.offset + read[0].0.len + 1, len: 0 };
        let e = file.read::<serde_json::Value>(blank).unwrap_err();
        assert!(e.to_string().contains("x.jsonl:2: a blank line"), "{e}");
        assert_eq!(e.exit_code(), crate::EXIT_BAD_INPUT);
        // Spans round-trip as [line, offset, len].
        let json = serde_json::to_string(&read[1].0).unwrap();
        assert_eq!(json, format!("[3,{},{}]", read[1].0.offset, read[1].0.len));
        assert_eq!(serde_json::from_str::<Span>(&json).unwrap(), read[1].0);
    }

    #[test]
    fn first_jsonl_record_checked_and_the_rest_still_read() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("x.jsonl");
        std::fs::write(&p, "\n{\"a\":1}\n{\"a\":2}\n").unwrap();
        let v: Option<serde_json::Value> = read_first_jsonl(&p, |_| Ok(())).unwrap();
        assert_eq!(v, Some(serde_json::json!({"a": 1})));
        // A rejected first record names its line (the 2nd: the 1st is blank).
        let err = read_first_jsonl::<serde_json::Value>(&p, |_| Err("no good".into())).unwrap_err().to_string();
        assert!(err.contains("x.jsonl:2") && err.contains("no good"), "{err}");
        // A broken later line is still an error.
        std::fs::write(&p, "{\"a\":1}\n{\"a\":oops}\n").unwrap();
        let err = read_first_jsonl::<serde_json::Value>(&p, |_| Ok(())).unwrap_err().to_string();
        assert!(err.contains("x.jsonl:2"), "{err}");
        // A file of blank lines has no first record.
        std::fs::write(&p, "\n  \n").unwrap();
        assert_eq!(read_first_jsonl::<serde_json::Value>(&p, |_| Ok(())).unwrap(), None);
    }

    #[test]
    fn jsonl_errors_name_file_and_line() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("x.jsonl");
        std::fs::write(&p, "{\"a\":1}\n\n{\"a\":oops}\n").unwrap();
        let err = read_jsonl::<serde_json::Value>(&p).unwrap_err().to_string();
        assert!(err.contains("x.jsonl:3:"), "{err}");
    }

    #[test]
    fn a_byte_order_mark_opening_a_json_file_is_skipped() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("x.jsonl");
        std::fs::write(&p, "\u{feff}{\"a\":1}\n{\"a\":2}\n").unwrap();
        let v = read_jsonl::<serde_json::Value>(&p).unwrap();
        assert_eq!((v[0]["a"].as_i64(), v[1]["a"].as_i64()), (Some(1), Some(2)));
        // Only at the start of the file: elsewhere it is no JSON.
        std::fs::write(&p, "{\"a\":1}\n\u{feff}{\"a\":2}\n").unwrap();
        let err = read_jsonl::<serde_json::Value>(&p).unwrap_err().to_string();
        assert!(err.contains("x.jsonl:2:"), "{err}");
        let p = d.path().join("x.json");
        std::fs::write(&p, "\u{feff}{\"a\": 3}").unwrap();
        assert_eq!(read_json::<serde_json::Value>(&p).unwrap()["a"], 3);
    }

    #[test]
    fn uncommitted_output_leaves_nothing() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("out.csv");
        {
            let mut o = Output::create(&p).unwrap();
            o.write_all(b"half").unwrap();
            assert_eq!(names_in(d.path()).len(), 1, "the temporary is beside the target");
            assert!(names_in(d.path())[0].starts_with(&format!(".out.csv.{}.", std::process::id())));
        }
        assert!(names_in(d.path()).is_empty());
        write_with(&p, |o| o.write_all(b"whole")).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"whole");
        assert_eq!(names_in(d.path()), ["out.csv"]);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(&p).unwrap().permissions().mode();
            assert_ne!(mode & 0o044, 0, "an ordinary file's permissions, not a private temporary's: {mode:o}");
        }
    }

    /// A FIFO at `path` made by mkfifo(1), or `None` (with the reason
    /// printed) where there is none: the crate links no libc.
    #[cfg(unix)]
    fn mkfifo(path: &Path) -> Option<()> {
        match std::process::Command::new("mkfifo").arg(path).status() {
            Ok(s) if s.success() => Some(()),
            r => {
                eprintln!("skipped: mkfifo {} failed ({r:?})", path.display());
                None
            }
        }
    }

    #[cfg(unix)]
    #[test]
    fn a_fifo_output_is_written_through_not_replaced() {
        use std::os::unix::fs::FileTypeExt;
        use std::time::Duration;
        let d = tempfile::tempdir().unwrap();
        let fifo = d.path().join("pipe");
        let Some(()) = mkfifo(&fifo) else { return };
        let link = d.path().join("link");
        std::os::unix::fs::symlink(&fifo, &link).unwrap();
        // Writer and reader each on a thread, as a FIFO's open waits for the
        // other end; a timeout rather than a hang when one never comes.
        let (tx, rx) = std::sync::mpsc::channel();
        let (w, l) = (tx.clone(), link.clone());
        std::thread::spawn(move || w.send(write_with(&l, |o| o.write_all(b"through")).map(|_| String::new())));
        let r = fifo.clone();
        std::thread::spawn(move || tx.send(std::fs::read_to_string(&r).map_err(|e| Error::io(&r, e))));
        let mut got: Vec<String> = (0..2)
            .map(|_| rx.recv_timeout(Duration::from_secs(20)).expect("writer and reader finish").unwrap())
            .collect();
        got.sort();
        assert_eq!(got, ["", "through"]);
        assert!(std::fs::metadata(&fifo).unwrap().file_type().is_fifo(), "still a FIFO");
        assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink(), "still a symlink");
        assert_eq!(names_in(d.path()), ["link", "pipe"], "no temporary beside it");
    }

    #[cfg(unix)]
    #[test]
    fn a_device_output_is_written_to_and_stays_a_device() {
        use std::os::unix::fs::FileTypeExt;
        let d = tempfile::tempdir().unwrap();
        let null = d.path().join("null");
        // A copy of /dev/null's node (1, 3): only root may make one.
        match std::process::Command::new("mknod").arg(&null).args(["c", "1", "3"]).status() {
            Ok(s) if s.success() => {}
            r => return eprintln!("skipped: mknod {} c 1 3 failed ({r:?}): not root?", null.display()),
        }
        write_json(&null, &serde_json::json!({"a": 1})).unwrap();
        assert!(std::fs::metadata(&null).unwrap().file_type().is_char_device(), "still a device");
        assert_eq!(names_in(d.path()), ["null"]);
    }

    #[test]
    fn an_output_that_is_an_input_or_another_output_is_refused() {
        let d = tempfile::tempdir().unwrap();
        let a = d.path().join("a.csv");
        std::fs::write(&a, "in").unwrap();
        let linked = d.path().join("linked.csv");
        std::fs::hard_link(&a, &linked).unwrap();
        let new = d.path().join("new/b.csv");
        check_outputs([a.as_path()], [new.as_path(), d.path().join("c.csv").as_path()]).unwrap();
        // The same file however it is spelt.
        for out in [a.clone(), d.path().join("./a.csv"), linked.clone()] {
            let e = check_outputs([a.as_path()], [out.as_path()]).unwrap_err();
            assert_eq!(e.exit_code(), 2);
            let e = e.to_string();
            assert!(e.starts_with(&format!("{}: the output is also an input", out.display())), "{e}");
        }
        // Two outputs at one path, neither there yet, or one file by two names.
        for (x, y) in [(&new, &new), (&a, &linked)] {
            let e = check_outputs([], [x.as_path(), y.as_path()]).unwrap_err().to_string();
            assert!(e.starts_with(&format!("{}: named for two outputs", y.display())), "{e}");
        }
        // `-` is no file; a device takes any number of outputs.
        let dash = Path::new("-");
        check_outputs([dash], [dash, dash]).unwrap();
        if Path::new("/dev/null").exists() {
            check_outputs([], [Path::new("/dev/null"), Path::new("/dev/null")]).unwrap();
        }
    }

    #[test]
    fn a_missing_output_folder_is_created_and_errors_name_the_target() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("new/deeper/out.json");
        write_json(&p, &serde_json::json!({"a": 1})).unwrap();
        assert!(p.is_file());
        // A folder where the output's folder should be: the error names a
        // real path the user gave, never a temporary.
        std::fs::write(d.path().join("plain"), "").unwrap();
        let e = write_json(&d.path().join("plain/out.json"), &1).unwrap_err().to_string();
        assert!(e.contains("plain: is not a folder") && !e.contains(".out.json."), "{e}");
    }

    #[test]
    fn a_folder_as_the_output_is_bad_input() {
        let d = tempfile::tempdir().unwrap();
        let there = d.path().join("there");
        std::fs::create_dir(&there).unwrap();
        let slash = format!("{}/", d.path().join("new").display());
        for p in [there.clone(), PathBuf::from(&slash), PathBuf::from(format!("{}/", there.display()))] {
            let e = write_json(&p, &1).unwrap_err();
            assert_eq!(e.exit_code(), 2, "{e}");
            assert!(e.to_string().ends_with("is a folder, not a file"), "{e}");
        }
        assert!(!d.path().join("new").exists(), "nothing is made of a path meant as a folder");
    }

    #[test]
    fn temporaries_of_dead_processes_are_cleaned_up_by_the_next_run() {
        if !Path::new("/proc/self").exists() {
            return;
        }
        let d = tempfile::tempdir().unwrap();
        // A pid above the kernel's maximum (2^22) never runs; the old
        // naming `.NAME.PID.tmp` is recognised too. Our own live
        // temporary and other files stay.
        let stale = [".dist.csv.4999999.AbC123.tmp", ".dist.csv.4999998.tmp"];
        let kept = [".dist.csv.1.x.tmp", ".other.csv.4999999.a.tmp", "dist.csv.4999999.tmp"];
        for f in stale.iter().chain(&kept) {
            std::fs::write(d.path().join(f), "x").unwrap();
        }
        write_with(&d.path().join("dist.csv"), |o| o.write_all(b"m")).unwrap();
        let mut want: Vec<String> = kept.iter().map(|s| s.to_string()).collect();
        want.push("dist.csv".into());
        want.sort();
        assert_eq!(names_in(d.path()), want);
    }

    #[test]
    fn non_regular_and_oversized_inputs_are_refused() {
        let d = tempfile::tempdir().unwrap();
        let e = read_bytes(d.path()).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        assert!(e.to_string().contains("is a folder"), "{e}");
        if Path::new("/dev/zero").exists() {
            let e = read_bytes(Path::new("/dev/zero")).unwrap_err();
            assert_eq!(e.exit_code(), 2);
            assert!(e.to_string().starts_with("/dev/zero: not a regular file"), "{e}");
            assert!(open_input(Path::new("/dev/zero")).is_err());
        }
    }

    #[test]
    fn the_bound_applies_to_whole_files_and_to_lines() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("x.jsonl");
        std::fs::write(&p, "{\"a\":1}\n{\"a\":22222}\n").unwrap();
        let whole = read_bytes_within(&p, 10).unwrap_err();
        assert_eq!(whole.exit_code(), 2);
        assert!(whole.to_string().contains("file larger than the input limit of 10 bytes"), "{whole}");
        assert_eq!(read_bytes_within(&p, 20).unwrap().len(), 20, "a file at the bound is read");
        // What a huge --max-input-mib saturates to.
        assert_eq!(read_bytes_within(&p, u64::MAX).unwrap().len(), 20, "no bound reads the file whole");
        // Lines are checked as they stream in: a 100 kB line fails a bound
        // of 60 kB once it has grown past it.
        std::fs::write(&p, format!("{{\"a\":1}}\n{{\"a\":\"{}\"}}\n", "x".repeat(100_000))).unwrap();
        let lines = open_input_within(&p, 60_000).unwrap().split(b'\n');
        let e = Error::io(&p, lines.filter_map(|l| l.err()).next().expect("the long line fails"));
        assert_eq!(e.exit_code(), 2);
        assert!(e.to_string().contains("a line larger than the input limit of 60000 bytes"), "{e}");
        assert_eq!(read_jsonl::<serde_json::Value>(&p).unwrap().len(), 2);
    }
}
