//! What the `keyframe` binary does, as library calls: read a request's
//! parameters from an earlier `keyframes.jsonl` ([`params_from`]), key-frame
//! every motion of a `motions.jsonl` into `keyframes.jsonl` and optionally a
//! trace CSV ([`run`]), and the summary it prints ([`summary`]).
//!
//! Motions are read and key-framed a chunk at a time, in parallel (rayon),
//! and their records kept in input order, so the bytes never depend on the
//! thread count and the motions are never held whole; only a library-scope
//! threshold, resolved once on all input motions before any is key-framed,
//! reads the library into memory. A library
//! mixing feature options (`feature_spec`) is refused at the first motion
//! that differs, as `elastic` and `retrieve` refuse it. The trace is
//! written first and both files are committed only when both are complete,
//! so a failure leaves neither half-written.
//!
//! ```no_run
//! use keyframe::cli::{run, Job};
//! use keyframe::KeyframeParams;
//! let job = Job { input: "motions.jsonl".into(), output: "keyframes.jsonl".into(), ..Default::default() };
//! let (params, results) = run(KeyframeParams::default(), &job).unwrap();
//! eprintln!("{}", keyframe::cli::summary(&params, &results));
//! ```

use crate::{extract_traced, resolve, KeyframeError, KeyframeParams, Scope, Threshold, TraceRow};
use motion_model::io::{self, Output};
use motion_model::{Error, ExitCode, KeyframeRecord, LevelSel, LibraryCheck, Motion, EXIT_BAD_INPUT};
use rayon::prelude::*;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Why a run of the binary failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Reading or writing a file, or a malformed line (names file and line).
    #[error(transparent)]
    File(#[from] Error),
    /// Parameters out of range, or a motion that cannot be key-framed.
    #[error(transparent)]
    Keyframe(#[from] KeyframeError),
}

impl ExitCode for RunError {
    fn exit_code(&self) -> u8 {
        match self {
            RunError::File(e) => e.exit_code(),
            RunError::Keyframe(_) => EXIT_BAD_INPUT,
        }
    }
}

/// The files of one run.
#[derive(Clone, Debug, Default)]
pub struct Job {
    /// motions.jsonl (`-` = stdin).
    pub input: PathBuf,
    /// keyframes.jsonl (`-` = stdout), written atomically.
    pub output: PathBuf,
    /// The per-frame trace CSV ([`crate::trace`]), when wanted.
    pub trace: Option<PathBuf>,
    /// The file the parameters were read from ([`params_file`],
    /// [`params_from`]), if any: an input too, so no output may replace it.
    pub params: Option<PathBuf>,
}

/// The parameters recorded in the first record of a keyframes.jsonl, so a
/// query is key-framed exactly as its library was.
pub fn params_from(path: &Path) -> Result<KeyframeParams, RunError> {
    let first: Option<KeyframeRecord> = io::read_first_jsonl(path, |_| Ok(()))?;
    let rec = first.ok_or_else(|| Error::format(path, 0, "no key-frame records"))?;
    let p = serde_json::from_value(rec.params).map_err(|e| Error::format(path, 1, format!("params: {e}")))?;
    Ok(p)
}

/// The `keyframe` section of a params file (`tune`'s output).
pub fn params_file(path: &Path) -> Result<KeyframeParams, RunError> {
    let file = motion_model::params::ParamsFile::read(path)?
        .ok_or_else(|| Error::format(path, 1, "not a params file (its kind is not motion-index/params)"))?;
    let p: KeyframeParams =
        serde_json::from_value(file.keyframe).map_err(|e| Error::format(path, 1, format!("keyframe: {e}")))?;
    Ok(p)
}

/// Key-frames every motion of `job.input` with `request` and writes the
/// records (and the trace). Returns the parameters as resolved (a
/// library-scope threshold measured) and each motion's record with its
/// trace rows (empty unless a trace was asked for).
#[allow(clippy::type_complexity)]
pub fn run(
    request: KeyframeParams,
    job: &Job,
) -> Result<(KeyframeParams, Vec<(KeyframeRecord, Vec<TraceRow>)>), RunError> {
    let mut params = request;
    params.check()?;
    let read = [&job.input].into_iter().chain(&job.params).map(PathBuf::as_path);
    io::check_outputs(read, [&job.output].into_iter().chain(&job.trace).map(PathBuf::as_path))?;
    let library_scope = matches!(
        params.threshold,
        Threshold::Relative { scope: Scope::Library, .. } | Threshold::Rate { scope: Scope::Library, .. }
    );
    let want_trace = job.trace.is_some();
    let pb = motion_model::progress::counter("key-frames");
    let results = if library_scope && params.distances.is_empty() {
        // The threshold is measured over every motion before any is
        // key-framed: the one case that holds the library.
        let mut motions = Vec::new();
        let mut checks = LibraryCheck::default();
        io::for_each_jsonl(&job.input, |line, m: Motion| checks.check(line, &m).map(|()| motions.push(m)))?;
        non_empty(&checks, &job.input)?;
        params = resolve(&params, &motions)?;
        extract_all(&motions, &params, want_trace, &pb)?
    } else {
        extract_streamed(job, &params, want_trace, &pb)?
    };
    pb.finish_and_clear();
    write_outputs(job, &params, &results)?;
    Ok((params, results))
}

/// How many motions are key-framed at once: enough to keep every thread
/// busy, few enough that a library of any size is never held whole.
fn chunk_len() -> usize {
    64 * rayon::current_num_threads()
}

/// Every motion read is checked as every stage checks a library
/// ([`LibraryCheck`]: key-frames of motions computed with other feature
/// options could not be matched downstream, so the mix is refused here, at
/// its first record); an empty library is a mistake upstream (a filter
/// that matched nothing), not an empty result.
fn non_empty(checks: &LibraryCheck, input: &Path) -> Result<(), RunError> {
    if checks.count() == 0 {
        return Err(Error::format(input, 0, "no motions").into());
    }
    Ok(())
}

/// Every motion's record, read and key-framed a chunk at a time (each
/// chunk dropped before the next is read), in input order.
fn extract_streamed(
    job: &Job,
    params: &KeyframeParams,
    want_trace: bool,
    pb: &motion_model::progress::Bar,
) -> Result<Vec<(KeyframeRecord, Vec<TraceRow>)>, RunError> {
    let (mut results, mut chunk, mut checks) = (Vec::new(), Vec::new(), LibraryCheck::default());
    // A motion that cannot be key-framed is the run's error as it is, not
    // a message of the line that ended its chunk.
    let mut failed = None;
    let read = io::for_each_jsonl(&job.input, |line, m: Motion| {
        checks.check(line, &m)?;
        chunk.push(m);
        if chunk.len() == chunk_len() {
            match extract_all(&chunk, params, want_trace, pb) {
                Ok(r) => results.extend(r),
                Err(e) => return Err(failed.insert(e).to_string()),
            }
            chunk.clear();
        }
        Ok(())
    });
    if let Some(e) = failed {
        return Err(e);
    }
    read?;
    non_empty(&checks, &job.input)?;
    results.extend(extract_all(&chunk, params, want_trace, pb)?);
    Ok(results)
}

/// Every motion's record, in parallel, with its trace when one is wanted.
fn extract_all(
    motions: &[Motion],
    params: &KeyframeParams,
    want_trace: bool,
    pb: &motion_model::progress::Bar,
) -> Result<Vec<(KeyframeRecord, Vec<TraceRow>)>, RunError> {
    let results = motions
        .par_iter()
        .map(|m| {
            let r = extract_traced(m, params).map(|(rec, tr)| (rec, if want_trace { tr } else { Vec::new() }));
            pb.inc(1);
            r
        })
        .collect::<Result<_, _>>()?;
    Ok(results)
}

/// Writes the records and, when asked, the trace: both are written in
/// full before either replaces its old copy.
fn write_outputs(
    job: &Job,
    params: &KeyframeParams,
    results: &[(KeyframeRecord, Vec<TraceRow>)],
) -> Result<(), RunError> {
    let trace_out = match &job.trace {
        Some(path) => {
            let out = Output::create(path)?;
            Some(crate::trace::write_csv(out, params.method, results).map_err(|e| Error::io(path, e))?)
        }
        None => None,
    };
    let mut out = Output::create(&job.output)?;
    let fail = |e: std::io::Error| Error::io(&job.output, e);
    for (rec, _) in results {
        serde_json::to_writer(&mut out, rec).map_err(|e| fail(e.into()))?;
        out.write_all(b"\n").map_err(fail)?;
    }
    if let Some(t) = trace_out {
        t.commit()?;
    }
    out.commit()?;
    Ok(())
}

/// The summary the binary prints on stderr: mean key-frames per motion and
/// the mean reconstruction and coverage RMS, per level and for the body.
pub fn summary(params: &KeyframeParams, results: &[(KeyframeRecord, Vec<TraceRow>)]) -> String {
    let n = results.len().max(1) as f64;
    let mut kf = String::new();
    let mut rms = String::new();
    let mut cov = String::new();
    let mean = |key: &str, sel: LevelSel| -> f64 {
        results.iter().map(|(r, _)| r.meta.get(key).and_then(|m| m[sel.name()].as_f64()).unwrap_or(0.0)).sum::<f64>()
            / n
    };
    for sel in LevelSel::ALL {
        let k: usize = results.iter().map(|(r, _)| r.get(sel).len()).sum();
        kf.push_str(&format!(" {sel} {:.1}", k as f64 / n));
        rms.push_str(&format!(" {sel} {:.4}", mean("reconstruction_rms", sel)));
        cov.push_str(&format!(" {sel} {:.4}", mean("coverage_rms", sel)));
    }
    format!(
        "keyframe: {} motions, {}\n  mean key-frames per motion:{kf}\n  mean reconstruction RMS:{rms}\n  mean coverage RMS:{cov}",
        results.len(),
        params.method.name()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const MOTION: &str = r#"{"id":"a","fps":30.0,"frames":4,"features":{"L1":[[0.0],[1.0],[2.0],[3.0]],"L2":[[0.0],[0.0],[0.0],[0.0]],"L3":[[0.0],[0.0],[0.0],[0.0]],"L4":[[0.0],[0.0],[0.0],[0.0]],"L5":[[0.0],[0.0],[0.0],[0.0]]}}"#;

    #[test]
    fn run_writes_records_and_trace_that_read_back() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("m.jsonl");
        std::fs::write(&input, format!("{MOTION}\n")).unwrap();
        let job =
            Job { input, output: dir.path().join("kf.jsonl"), trace: Some(dir.path().join("t.csv")), params: None };
        let (params, results) = run(KeyframeParams::default(), &job).unwrap();
        assert_eq!(results.len(), 1);
        // The written record's params reproduce it (what --params-from relies on).
        let again = params_from(&job.output).unwrap();
        assert_eq!(crate::extract(&io::read_jsonl::<Motion>(&job.input).unwrap()[0], &again).unwrap(), results[0].0);
        let trace = std::fs::read_to_string(job.trace.as_ref().unwrap()).unwrap();
        // Header plus 4 frames × (5 levels + body).
        assert_eq!(trace.lines().count(), 1 + 4 * 6, "{trace}");
        assert!(summary(&params, &results).starts_with("keyframe: 1 motions, ace\n"));
    }

    #[test]
    fn failures_name_the_file_and_leave_no_output() {
        let dir = tempfile::tempdir().unwrap();
        let empty = dir.path().join("empty.jsonl");
        std::fs::write(&empty, "").unwrap();
        let e = params_from(&empty).unwrap_err();
        assert_eq!(e.to_string(), format!("{}: no key-frame records", empty.display()));
        assert_eq!(e.exit_code(), 2);

        let lib_scope = KeyframeParams {
            threshold: Threshold::Relative { factor: 3.0, scope: Scope::Library, step_s: crate::DEFAULT_STEP_S },
            ..KeyframeParams::default()
        };
        let (output, trace) = (dir.path().join("kf.jsonl"), Some(dir.path().join("t.csv")));
        let job = Job { input: empty.clone(), output, trace, params: None };
        let e = run(lib_scope, &job).unwrap_err();
        assert_eq!(e.to_string(), format!("{}: no motions", empty.display()));
        assert_eq!(e.exit_code(), 2);
        assert!(!job.output.exists() && !job.trace.as_ref().unwrap().exists());
        // Every threshold refuses an empty input, and a repeated id.
        assert_eq!(run(KeyframeParams::default(), &job).unwrap_err().exit_code(), 2);
        std::fs::write(&empty, format!("{MOTION}\n\n{MOTION}\n")).unwrap();
        let e = run(KeyframeParams::default(), &job).unwrap_err();
        assert_eq!(e.to_string(), format!("{}:3: motion 'a' appears twice (first on line 1)", empty.display()));
        assert!(!job.output.exists() && !job.trace.as_ref().unwrap().exists());
    }
}
