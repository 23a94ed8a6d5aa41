//! What the `mocap-parse` binary does, as library calls (so it is tested
//! without a process and reusable by scripts written in Rust).
//!
//! Inputs are files or folders; folders are searched recursively, entries
//! in byte order of their names, picking `.bvh` and `.amc` in any case.
//! Files are parsed in parallel (rayon, `jobs` threads) and written in input
//! order, so the output bytes never depend on the thread count. The first
//! failing input in that order is the error reported.
//!
//! Labels are matched by file name (the motion `id`). A label whose file is
//! not among the inputs and an input without a label are warnings, not
//! errors: a labels file usually covers a whole library while one runs on a
//! part of it, and an unlabelled motion can still be retrieved (it only
//! does not count in the metrics). Two inputs with the same file name are a
//! warning too: their ids clash in every later stage.

use crate::error::ParseError;
use crate::features::{parse_motion, ParseOptions};
use crate::fk::{forward_kinematics, is_mocap_file, read_clip, write_positions_csv};
use crate::labels::read_labels;
use motion_model::io::Output;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// One run of the binary in its motions mode.
#[derive(Clone, Debug, Default)]
pub struct MotionsJob {
    pub inputs: Vec<PathBuf>,
    pub output: PathBuf,
    pub labels: Option<PathBuf>,
    /// Threads; `None` = all cores.
    pub jobs: Option<usize>,
    pub opts: ParseOptions,
}

/// Expands files and folders into the mocap files to parse, in order.
pub fn collect_inputs(inputs: &[PathBuf]) -> Result<Vec<PathBuf>, ParseError> {
    let mut out = Vec::new();
    for p in inputs {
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

fn walk(dir: &Path, out: &mut Vec<PathBuf>) -> Result<(), ParseError> {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| ParseError::io(dir, e))?
        .map(|e| e.map(|e| e.path()).map_err(|e| ParseError::io(dir, e)))
        .collect::<Result<_, _>>()?;
    entries.sort();
    for p in entries {
        if p.is_dir() {
            walk(&p, out)?;
        } else if is_mocap_file(&p) {
            out.push(p);
        }
    }
    Ok(())
}

fn model_error(e: motion_model::Error) -> ParseError {
    match e {
        motion_model::Error::Io { path, source } => ParseError::Io { path, source },
        motion_model::Error::Format { path, msg, .. } => ParseError::Invalid { path, msg },
    }
}

/// Parses every input into `job.output` (JSON Lines, one motion per line);
/// returns the warnings to show.
pub fn run_motions(job: &MotionsJob) -> Result<Vec<String>, ParseError> {
    let files = collect_inputs(&job.inputs)?;
    let labels = job.labels.as_deref().map(read_labels).transpose()?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(job.jobs.unwrap_or(0))
        .build()
        .map_err(|e| ParseError::invalid(Path::new("-j"), e.to_string()))?;
    let pb = motion_model::cli::progress(files.len() as u64, "parsing");
    let results: Vec<Result<motion_model::Motion, ParseError>> = pool.install(|| {
        files
            .par_iter()
            .map(|f| {
                let r = parse_motion(f, &job.opts);
                pb.inc(1);
                r
            })
            .collect()
    });
    pb.finish_and_clear();
    let mut motions = Vec::with_capacity(results.len());
    for r in results {
        motions.push(r?);
    }

    let mut warnings = Vec::new();
    let mut seen: BTreeMap<&str, usize> = BTreeMap::new();
    for (i, m) in motions.iter().enumerate() {
        if let Some(first) = seen.insert(&m.id, i) {
            warnings.push(format!("{} and {} share the id '{}'", files[first].display(), files[i].display(), m.id));
        }
    }
    if let (Some(labels), Some(lpath)) = (&labels, &job.labels) {
        for m in motions.iter_mut() {
            match labels.get(&m.id) {
                Some(l) => m.label = Some(l.clone()),
                None => warnings.push(format!("{}: no label for '{}'", lpath.display(), m.id)),
            }
        }
        let ids: std::collections::BTreeSet<&str> = motions.iter().map(|m| m.id.as_str()).collect();
        let unused: Vec<&str> = labels.keys().map(String::as_str).filter(|f| !ids.contains(f)).collect();
        if !unused.is_empty() {
            let shown: Vec<&str> = unused.iter().take(5).copied().collect();
            warnings.push(format!(
                "{}: {} labelled file(s) not among the inputs ({}{})",
                lpath.display(),
                unused.len(),
                shown.join(", "),
                if unused.len() > shown.len() { ", …" } else { "" }
            ));
        }
    }

    let mut out = Output::create(&job.output).map_err(model_error)?;
    for m in &motions {
        serde_json::to_writer(&mut out, m).map_err(|e| ParseError::io(&job.output, e.into()))?;
        out.write_all(b"\n").map_err(|e| ParseError::io(&job.output, e))?;
    }
    out.commit().map_err(model_error)?;
    Ok(warnings)
}

/// Writes the FK world positions of every source joint of `input` as CSV
/// `frame,joint,x,y,z` to `output` (atomically; `-` = stdout).
pub fn run_positions(input: &Path, opts: &ParseOptions, output: &Path) -> Result<(), ParseError> {
    let clip = read_clip(input, opts.asf.as_deref(), opts.fps)?;
    let fk = forward_kinematics(&clip);
    motion_model::io::write_with(output, |w| write_positions_csv(&clip, &fk, w)).map_err(model_error)
}
