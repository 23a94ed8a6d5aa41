//! File plumbing shared by every binary: `-` for stdin/stdout, JSON Lines
//! with file:line errors, and atomic outputs.
//!
//! Outputs are written to a temporary file beside the target and renamed
//! into place by [`Output::commit`]; dropping an uncommitted [`Output`]
//! removes the temporary file. So a run that fails half-way leaves neither a
//! half-written file nor a stale temporary behind, and `make`'s timestamps
//! stay honest.

use crate::error::{Error, Result};
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::fs::File;
use std::io::{self, BufRead, BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};

/// True for the conventional `-` meaning stdin or stdout.
pub fn is_stdio(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// Opens a file, or stdin for `-`, buffered.
pub fn open_input(path: &Path) -> Result<Box<dyn BufRead>> {
    if is_stdio(path) {
        Ok(Box::new(BufReader::new(io::stdin())))
    } else {
        let f = File::open(path).map_err(|e| Error::io(path, e))?;
        Ok(Box::new(BufReader::with_capacity(1 << 16, f)))
    }
}

/// Reads a whole file (or stdin) as bytes.
pub fn read_bytes(path: &Path) -> Result<Vec<u8>> {
    let mut buf = Vec::new();
    open_input(path)?.read_to_end(&mut buf).map_err(|e| Error::io(path, e))?;
    Ok(buf)
}

/// Reads JSON Lines: one value per non-blank line. A line that does not
/// parse is an error naming the file and the 1-based line.
pub fn read_jsonl<T: DeserializeOwned>(path: &Path) -> Result<Vec<T>> {
    let mut out = Vec::new();
    for_each_jsonl(path, |_, v| {
        out.push(v);
        Ok(())
    })?;
    Ok(out)
}

/// Streams JSON Lines into `f(line_number, value)`; `f` may reject a value
/// with a message, which becomes a file:line error.
pub fn for_each_jsonl<T: DeserializeOwned>(
    path: &Path,
    mut f: impl FnMut(usize, T) -> Result<(), String>,
) -> Result<()> {
    let reader = open_input(path)?;
    for (i, line) in reader.split(b'\n').enumerate() {
        let line = line.map_err(|e| Error::io(path, e))?;
        let text = std::str::from_utf8(&line).map_err(|_| Error::format(path, i + 1, "not UTF-8"))?.trim();
        if text.is_empty() {
            continue;
        }
        let v: T = serde_json::from_str(text).map_err(|e| Error::format(path, i + 1, e.to_string()))?;
        f(i + 1, v).map_err(|msg| Error::format(path, i + 1, msg))?;
    }
    Ok(())
}

/// The first record of a JSON Lines file, or `None` when it holds none
/// (the caller says what is missing). The rest of the file is read too, so a
/// broken later line is an error as with [`for_each_jsonl`]; `check` may
/// reject the first record with a message, which becomes a file:line error
/// before any later line is looked at.
pub fn read_first_jsonl<T: DeserializeOwned>(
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
    serde_json::from_slice(&bytes).map_err(|e| Error::format(path, e.line(), e.to_string()))
}

/// An output file written atomically (temp + rename), or stdout for `-`.
pub struct Output {
    target: PathBuf,
    tmp: Option<PathBuf>,
    inner: Option<BufWriter<Box<dyn Write>>>,
}

impl Output {
    pub fn create(path: &Path) -> Result<Output> {
        if is_stdio(path) {
            return Ok(Output { target: path.into(), tmp: None, inner: Some(BufWriter::new(Box::new(io::stdout()))) });
        }
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let name = path.file_name().ok_or_else(|| Error::format(path, 0, "output path has no file name"))?;
        let tmp = dir.join(format!(".{}.{}.tmp", name.to_string_lossy(), std::process::id()));
        let f = File::create(&tmp).map_err(|e| Error::io(&tmp, e))?;
        Ok(Output { target: path.into(), tmp: Some(tmp), inner: Some(BufWriter::with_capacity(1 << 16, Box::new(f))) })
    }

    pub fn path(&self) -> &Path {
        &self.target
    }

    /// Flushes and moves the file into place.
    pub fn commit(mut self) -> Result<()> {
        let mut w = self.inner.take().expect("output used after commit");
        w.flush().map_err(|e| Error::io(&self.target, e))?;
        drop(w);
        if let Some(tmp) = self.tmp.take() {
            if let Err(e) = std::fs::rename(&tmp, &self.target) {
                let _ = std::fs::remove_file(&tmp);
                return Err(Error::io(&self.target, e));
            }
        }
        Ok(())
    }
}

impl Write for Output {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.inner.as_mut().expect("output used after commit").write(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.inner.as_mut().expect("output used after commit").flush()
    }
}

impl Drop for Output {
    fn drop(&mut self) {
        self.inner.take();
        if let Some(tmp) = self.tmp.take() {
            let _ = std::fs::remove_file(tmp);
        }
    }
}

/// Writes everything `f` produces to `path` atomically.
pub fn write_with(path: &Path, f: impl FnOnce(&mut Output) -> io::Result<()>) -> Result<()> {
    let mut out = Output::create(path)?;
    f(&mut out).map_err(|e| Error::io(path, e))?;
    out.commit()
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
    write_with(path, |out| {
        serde_json::to_writer_pretty(&mut *out, value)?;
        out.write_all(b"\n")
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmpdir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("motion-model-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn first_jsonl_record_checked_and_the_rest_still_read() {
        let d = tmpdir("first");
        let p = d.join("x.jsonl");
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
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn jsonl_errors_name_file_and_line() {
        let d = tmpdir("jsonl");
        let p = d.join("x.jsonl");
        std::fs::write(&p, "{\"a\":1}\n\n{\"a\":oops}\n").unwrap();
        let err = read_jsonl::<serde_json::Value>(&p).unwrap_err().to_string();
        assert!(err.contains("x.jsonl:3:"), "{err}");
    }

    #[test]
    fn uncommitted_output_leaves_nothing() {
        let d = tmpdir("atomic");
        let p = d.join("out.csv");
        {
            let mut o = Output::create(&p).unwrap();
            o.write_all(b"half").unwrap();
        }
        assert_eq!(std::fs::read_dir(&d).unwrap().count(), 0);
        write_with(&p, |o| o.write_all(b"whole")).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"whole");
        assert_eq!(std::fs::read_dir(&d).unwrap().count(), 1);
    }
}
