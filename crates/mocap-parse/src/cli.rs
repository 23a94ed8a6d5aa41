//! What the `mocap-parse` binary does, as library calls (so it is tested
//! without a process and reusable by scripts written in Rust).
//!
//! Inputs are files or folders; folders are searched recursively, entries
//! in byte order of their names, picking `.bvh` and `.amc` in any case (a
//! folder reached twice through symbolic links is searched once). `-` reads
//! one clip from stdin: BVH, or AMC when an ASF is given. Files are parsed
//! in parallel (rayon's pool, which the binary's `-j` sets) and written in
//! input order, so the output bytes never depend on the thread count.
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

/// Motions in input order, each input's failure turned into a skip or the
/// run's error by `on_error`; a second input of the same id is a broken
/// input.
fn keep_or_fail(
    files: &[PathBuf],
    results: Vec<Result<Motion, ParseError>>,
    on_error: OnError,
) -> Result<(Vec<Motion>, Vec<ParseError>), ParseError> {
    let mut motions = Vec::with_capacity(results.len());
    let mut skipped = Vec::new();
    let mut first_of: BTreeMap<String, usize> = BTreeMap::new();
    for (i, r) in results.into_iter().enumerate() {
        let r = r.and_then(|m| match first_of.get(&m.id) {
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
                first_of.insert(m.id.clone(), i);
                motions.push(m);
            }
            Err(e) if on_error.skips(&e) => skipped.push(e),
            Err(e) => return Err(e),
        }
    }
    if motions.is_empty() {
        let mut skipped = skipped;
        if skipped.len() == 1 {
            return Err(skipped.remove(0));
        }
        let reasons: Vec<String> = skipped.iter().map(|e| format!("\n  {e}")).collect();
        return Err(ParseError::invalid(
            Path::new(&files.first().map_or(String::from("-"), |f| f.display().to_string())),
            format!("none of the {} inputs could be used:{}", files.len(), reasons.concat()),
        ));
    }
    Ok((motions, skipped))
}

/// Labels and their warnings.
fn attach_labels(motions: &mut [Motion], labels: &BTreeMap<String, String>, lpath: &Path, warnings: &mut Vec<String>) {
    for m in motions.iter_mut() {
        match labels.get(&m.id) {
            Some(l) => m.label = Some(l.clone()),
            None => warnings.push(format!("{}: no label for '{}'", lpath.display(), clipped(&m.id))),
        }
    }
    let ids: BTreeSet<&str> = motions.iter().map(|m| m.id.as_str()).collect();
    let unused: Vec<&str> = labels.keys().map(String::as_str).filter(|f| !ids.contains(f)).collect();
    if !unused.is_empty() {
        let shown: Vec<_> = unused.iter().take(5).map(|f| clipped(f)).collect();
        warnings.push(format!(
            "{}: {} labelled file(s) not among the inputs ({}{})",
            lpath.display(),
            unused.len(),
            shown.join(", "),
            if unused.len() > shown.len() { ", …" } else { "" }
        ));
    }
}

/// Warnings for a mapping file's tables that applied to no motion.
fn unused_tables(motions: &[Motion], opts: &ParseOptions, warnings: &mut Vec<String>) {
    let Some(m) = &opts.mapping else { return };
    for t in &m.tables {
        let label = t.label();
        let used = motions.iter().any(|m| {
            m.meta
                .get("skeleton")
                .and_then(Value::as_str)
                .is_some_and(|s| s == label || s.ends_with(&format!("+{label}")))
        });
        if !used {
            warnings.push(format!(
                "mapping file: {label} applied to no input (each lacked one of its joints: a misspelt name?)"
            ));
        }
    }
}

/// Parses every input into `job.output` (JSON Lines, one motion per line),
/// skipping what `job.on_error` says to skip; returns what to report.
pub fn run_motions(job: &MotionsJob) -> Result<Report, ParseError> {
    let files = collect_inputs(&job.inputs)?;
    let read = files.iter().chain(&job.labels).chain(&job.opts.asf);
    motion_model::io::check_outputs(read.map(PathBuf::as_path), [job.output.as_path()])?;
    let labels = job.labels.as_deref().map(read_labels).transpose()?;
    let record = options_record(&job.opts);
    let pb = motion_model::progress::bar(files.len() as u64, "parsing");
    let results: Vec<Result<Motion, ParseError>> = files
        .par_iter()
        .map(|f| {
            let r = parse_one(f, &job.opts, record.as_ref());
            pb.inc(1);
            r
        })
        .collect();
    pb.finish_and_clear();
    let (mut motions, skipped) = keep_or_fail(&files, results, job.on_error)?;

    let mut warnings = Vec::new();
    if let (Some(labels), Some(lpath)) = (&labels, &job.labels) {
        attach_labels(&mut motions, labels, lpath, &mut warnings);
    }
    unused_tables(&motions, &job.opts, &mut warnings);

    let mut out = Output::create(&job.output)?;
    for m in &motions {
        serde_json::to_writer(&mut out, m).map_err(|e| ParseError::io(&job.output, e.into()))?;
        out.write_all(b"\n").map_err(|e| ParseError::io(&job.output, e))?;
    }
    out.commit()?;
    Ok(Report { written: motions.len(), skipped, warnings })
}

/// Writes the FK world positions of every source joint of `input` as CSV
/// `frame,joint,x,y,z` to `output` (atomically; `-` = stdout).
pub fn run_positions(input: &Path, opts: &ParseOptions, output: &Path) -> Result<(), ParseError> {
    motion_model::io::check_outputs([input].into_iter().chain(opts.asf.as_deref()), [output])?;
    let clip = read_clip(input, opts.asf.as_deref(), opts.fps)?;
    let fk = forward_kinematics(&clip);
    Ok(motion_model::io::write_with(output, |w| write_positions_csv(&clip, &fk, w))?)
}
