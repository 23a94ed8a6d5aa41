//! What the `mocap-parse` binary does, as library calls (so it is tested
//! without a process and reusable by scripts written in Rust).
//!
//! Inputs are files or folders; folders are searched recursively, entries
//! in byte order of their names, picking `.bvh` and `.amc` in any case (a
//! folder reached twice through symbolic links is searched once). `-` reads
//! one clip from stdin: BVH, or AMC when an ASF is given. Files are parsed
//! in parallel (rayon's pool, which the binary's `-j` sets) a chunk at a
//! time, each chunk written in input order before the next is read, so the
//! output bytes never depend on the thread count and the memory never
//! grows with the library (10 000 synthetic clips, 2.1 GB of motions.jsonl:
//! 32 MB peak, where holding every motion took 1.25 GB).
//!
//! **Inputs that cannot be used** ([`OnError`]). Real folders mix
//! skeletons: by default a file whose skeleton does not map onto the
//! canonical joints is skipped, the others are written, and the run reports
//! what it skipped and why and ends with exit 1; a broken file (malformed,
//! unreadable) stops the run (exit 2, nothing written), reported as the
//! first such file in input order. `--on-error fail` stops at either kind,
//! `--on-error skip` skips both (exit 0, the report as a warning). A run in
//! which no input can be used writes nothing and fails (exit 2). Two inputs
//! with the same file name are a broken input too: their ids would clash
//! in every later stage.
//!
//! **What each motion records** (`meta`, beside what [`crate::features`]
//! writes): `parse`, the options the library was parsed with (`asf`, `fps`,
//! `up`, and the mapping file's tables under `mapping`), only those given,
//! so that `retrieve` parses a query file as its library was; and, for an
//! AMC file, `asf`, the skeleton file it was read with.
//!
//! Labels are matched by file name (the motion `id`). A label whose file is
//! not among the inputs and an input without a label are warnings, not
//! errors: a labels file usually covers a whole library while one runs on a
//! part of it, and an unlabelled motion can still be retrieved (it only
//! does not count in the metrics). So is a mapping file's table that
//! applied to no input (likely a misspelt joint name).

use crate::error::ParseError;
use crate::features::{parse_motion, ParseOptions};
use crate::fk::{forward_kinematics, is_mocap_file, read_clip, write_positions_csv};
use crate::labels::read_labels;
use motion_model::io::{is_stdio, Output};
use motion_model::{clipped, Motion};
use rayon::prelude::*;
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet, HashSet};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// What a run does with an input it cannot use (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum OnError {
    /// Skip and report a file whose skeleton does not map (exit 1); stop at
    /// a broken one.
    #[default]
    SkipUnmapped,
    /// Stop at any file that cannot be used.
    Fail,
    /// Skip and report every file that cannot be used (exit 0).
    Skip,
}

impl FromStr for OnError {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "skip-unmapped" => Ok(OnError::SkipUnmapped),
            "fail" => Ok(OnError::Fail),
            "skip" => Ok(OnError::Skip),
            _ => Err(format!("unknown --on-error '{s}' (expected skip, fail or skip-unmapped)")),
        }
    }
}

impl OnError {
    fn skips(self, e: &ParseError) -> bool {
        match self {
            OnError::SkipUnmapped => e.is_mapping(),
            OnError::Fail => false,
            OnError::Skip => true,
        }
    }
}

/// One run of the binary in its motions mode.
#[derive(Clone, Debug, Default)]
pub struct MotionsJob {
    pub inputs: Vec<PathBuf>,
    pub output: PathBuf,
    pub labels: Option<PathBuf>,
    pub opts: ParseOptions,
    pub on_error: OnError,
}

/// What a run that wrote its output has to say.
#[derive(Debug, Default)]
pub struct Report {
    /// Motions written.
    pub written: usize,
    /// Inputs skipped, in input order, with the reason.
    pub skipped: Vec<ParseError>,
    pub warnings: Vec<String>,
}

impl Report {
    /// The lines reporting the skipped inputs (empty when none was).
    pub fn skipped_summary(&self, output: &Path) -> String {
        if self.skipped.is_empty() {
            return String::new();
        }
        let total = self.written + self.skipped.len();
        let mut s = format!(
            "skipped {} of {total} inputs; the other {} are in {}:",
            self.skipped.len(),
            self.written,
            output.display()
        );
        for e in &self.skipped {
            s.push_str(&format!("\n  {e}"));
        }
        s
    }
}

/// Expands files and folders into the mocap files to parse, in order.
pub fn collect_inputs(inputs: &[PathBuf]) -> Result<Vec<PathBuf>, ParseError> {
    let mut out = Vec::new();
    for p in inputs {
        if is_stdio(p) {
            out.push(p.clone());
            continue;
        }
        let meta = std::fs::metadata(p).map_err(|e| ParseError::io(p, e))?;
        if meta.is_dir() {
            let before = out.len();
            walk(p, &mut out)?;
            if out.len() == before {
                return Err(ParseError::invalid(p, "folder holds no .bvh or .amc files"));
            }
        } else {
            out.push(p.clone());
        }
    }
    Ok(out)
}

/// The entries of a folder, sorted, reversed (to be popped in order).
fn entries(dir: &Path) -> Result<Vec<PathBuf>, ParseError> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| ParseError::io(dir, e))?
        .map(|e| e.map(|e| e.path()).map_err(|e| ParseError::io(dir, e)))
        .collect::<Result<_, _>>()?;
    v.sort_by(|a, b| b.cmp(a));
    Ok(v)
}

/// Depth first in sorted order, with an explicit stack; a folder already
/// searched (a symbolic link back up the tree) is not searched again.
fn walk(root: &Path, out: &mut Vec<PathBuf>) -> Result<(), ParseError> {
    let real = |p: &Path| std::fs::canonicalize(p).map_err(|e| ParseError::io(p, e));
    let mut seen = HashSet::from([real(root)?]);
    let mut stack = vec![entries(root)?];
    while let Some(top) = stack.last_mut() {
        let Some(p) = top.pop() else {
            stack.pop();
            continue;
        };
        if p.is_dir() {
            if seen.insert(real(&p)?) {
                stack.push(entries(&p)?);
            }
        } else if is_mocap_file(&p) {
            out.push(p);
        }
    }
    Ok(())
}

/// The options as `meta.parse` records them: only those given.
fn options_record(opts: &ParseOptions) -> Option<Value> {
    let mut rec = serde_json::Map::new();
    if let Some(a) = &opts.asf {
        rec.insert("asf".into(), Value::from(a.display().to_string()));
    }
    if let Some(f) = opts.fps {
        rec.insert("fps".into(), Value::from(f));
    }
    if let Some(u) = opts.up {
        rec.insert("up".into(), Value::from(u.to_string()));
    }
    if let Some(m) = &opts.mapping {
        rec.insert("mapping".into(), m.to_value());
    }
    (!rec.is_empty()).then_some(Value::Object(rec))
}

/// Parses one input into its motions.jsonl record: checked as every later
/// stage checks it, with what this run records in `meta`.
fn parse_one(path: &Path, opts: &ParseOptions, record: Option<&Value>) -> Result<Motion, ParseError> {
    let mut m = parse_motion(path, opts)?;
    m.validate().map_err(|e| ParseError::invalid(path, e))?;
    if let Some(r) = record {
        m.meta.insert("parse".into(), r.clone());
    }
    if crate::fk::is_amc(path, opts.asf.as_deref()) {
        if let Some(asf) = opts.asf.clone().or_else(|| crate::asf::find_asf(path)) {
            m.meta.insert("asf".into(), Value::from(asf.display().to_string()));
        }
    }
    if is_stdio(path) {
        m.source = None;
    }
    Ok(m)
}

/// How many inputs are parsed at once: enough to keep every thread busy,
/// few enough that a library of any size is never held whole (each chunk
/// is written and dropped before the next is read).
fn chunk_len() -> usize {
    64 * rayon::current_num_threads()
}

/// Parses every input into `job.output` (JSON Lines, one motion per line),
/// skipping what `job.on_error` says to skip; returns what to report.
pub fn run_motions(job: &MotionsJob) -> Result<Report, ParseError> {
    let files = collect_inputs(&job.inputs)?;
    let read = files.iter().chain(&job.labels).chain(&job.opts.asf);
    motion_model::io::check_outputs(read.map(PathBuf::as_path), [job.output.as_path()])?;
    let labels = job.labels.as_deref().map(|p| Ok::<_, ParseError>((read_labels(p)?, p))).transpose()?;
    let record = options_record(&job.opts);
    // Written as the motions are parsed, so staged: a broken input leaves
    // even a pipe (`-o -`) without a line.
    let mut out = Output::create_staged(&job.output)?;
    let io_err = |e: std::io::Error| ParseError::io(&job.output, e);
    let mut kept = Kept::new(job.on_error);
    let pb = motion_model::progress::bar(files.len() as u64, "parsing");
    for (c, chunk) in files.chunks(chunk_len()).enumerate() {
        let results: Vec<Result<Motion, ParseError>> = chunk
            .par_iter()
            .map(|f| {
                let r = parse_one(f, &job.opts, record.as_ref());
                pb.inc(1);
                r
            })
            .collect();
        for (k, r) in results.into_iter().enumerate() {
            let Some(mut m) = kept.keep(&files, c * chunk_len() + k, r)? else { continue };
            if let Some((labels, lpath)) = &labels {
                kept.label(&mut m, labels, lpath);
            }
            serde_json::to_writer(&mut out, &m).map_err(|e| io_err(e.into()))?;
            out.write_all(b"\n").map_err(io_err)?;
        }
    }
    pb.finish_and_clear();
    let report = kept.finish(&files, labels.as_ref(), &job.opts)?;
    out.commit()?;
    Ok(report)
}

/// What the motions written so far add up to: their ids (a second input of
/// the same id is a broken input), the inputs skipped and the skeletons
/// used, so that nothing needs the motions themselves once written.
struct Kept {
    on_error: OnError,
    first_of: BTreeMap<String, usize>,
    skipped: Vec<ParseError>,
    skeletons: BTreeSet<String>,
    warnings: Vec<String>,
}

impl Kept {
    fn new(on_error: OnError) -> Self {
        Kept {
            on_error,
            first_of: BTreeMap::new(),
            skipped: Vec::new(),
            skeletons: BTreeSet::new(),
            warnings: Vec::new(),
        }
    }

    /// Input `i`'s result: its motion to write, `None` when `on_error`
    /// skips its failure, or the run's error.
    fn keep(
        &mut self,
        files: &[PathBuf],
        i: usize,
        r: Result<Motion, ParseError>,
    ) -> Result<Option<Motion>, ParseError> {
        let r = r.and_then(|m| match self.first_of.get(&m.id) {
            Some(&k) => Err(ParseError::invalid(
                &files[i],
                format!(
                    "same id '{}' as {}: every later stage needs the file names to differ",
                    clipped(&m.id),
                    files[k].display()
                ),
            )),
            None => Ok(m),
        });
        match r {
            Ok(m) => {
                self.first_of.insert(m.id.clone(), i);
                if let Some(s) = m.meta.get("skeleton").and_then(Value::as_str) {
                    self.skeletons.insert(s.to_string());
                }
                Ok(Some(m))
            }
            Err(e) if self.on_error.skips(&e) => {
                self.skipped.push(e);
                Ok(None)
            }
            Err(e) => Err(e),
        }
    }

    /// Gives `m` its label, or warns that the labels file has none.
    fn label(&mut self, m: &mut Motion, labels: &BTreeMap<String, String>, lpath: &Path) {
        match labels.get(&m.id) {
            Some(l) => m.label = Some(l.clone()),
            None => self.warnings.push(format!("{}: no label for '{}'", lpath.display(), clipped(&m.id))),
        }
    }

    /// The report, once every input is read: an error when none could be
    /// used; warnings for labels and mapping tables that applied to none.
    fn finish(
        mut self,
        files: &[PathBuf],
        labels: Option<&(BTreeMap<String, String>, &Path)>,
        opts: &ParseOptions,
    ) -> Result<Report, ParseError> {
        if self.first_of.is_empty() {
            return Err(none_usable(files, self.skipped));
        }
        if let Some((labels, lpath)) = labels {
            self.unused_labels(labels, lpath);
        }
        self.unused_tables(opts);
        Ok(Report { written: self.first_of.len(), skipped: self.skipped, warnings: self.warnings })
    }

    fn unused_labels(&mut self, labels: &BTreeMap<String, String>, lpath: &Path) {
        let unused: Vec<&str> = labels.keys().map(String::as_str).filter(|f| !self.first_of.contains_key(*f)).collect();
        if !unused.is_empty() {
            let shown: Vec<_> = unused.iter().take(5).map(|f| clipped(f)).collect();
            self.warnings.push(format!(
                "{}: {} labelled file(s) not among the inputs ({}{})",
                lpath.display(),
                unused.len(),
                shown.join(", "),
                if unused.len() > shown.len() { ", …" } else { "" }
            ));
        }
    }

    /// Warnings for a mapping file's tables that applied to no motion.
    fn unused_tables(&mut self, opts: &ParseOptions) {
        let Some(m) = &opts.mapping else { return };
        for t in &m.tables {
            let label = t.label();
            let used = self.skeletons.iter().any(|s| s == &label || s.ends_with(&format!("+{label}")));
            if !used {
                self.warnings.push(format!(
                    "mapping file: {label} applied to no input (each lacked one of its joints: a misspelt name?)"
                ));
            }
        }
    }
}

/// The error of a run in which no input could be used.
fn none_usable(files: &[PathBuf], mut skipped: Vec<ParseError>) -> ParseError {
    if skipped.len() == 1 {
        return skipped.remove(0);
    }
    let reasons: Vec<String> = skipped.iter().map(|e| format!("\n  {e}")).collect();
    ParseError::invalid(
        Path::new(&files.first().map_or(String::from("-"), |f| f.display().to_string())),
        format!("none of the {} inputs could be used:{}", files.len(), reasons.concat()),
    )
}

/// Writes the FK world positions of every source joint of `input` as CSV
/// `frame,joint,x,y,z` to `output` (atomically; `-` = stdout).
pub fn run_positions(input: &Path, opts: &ParseOptions, output: &Path) -> Result<(), ParseError> {
    motion_model::io::check_outputs([input].into_iter().chain(opts.asf.as_deref()), [output])?;
    let clip = read_clip(input, opts.asf.as_deref(), opts.fps)?;
    let fk = forward_kinematics(&clip);
    Ok(motion_model::io::write_with(output, |w| write_positions_csv(&clip, &fk, w))?)
}
