//! What the `retrieve` binary does, as library calls: resolve a query given
//! as a file, a library id or a motions.jsonl line ([`resolve_query`]), and
//! run `query` ([`run_query`]), `eval` ([`run_eval`]) and `render`
//! ([`run_render`], [`run_strip`]) from files to files.
//!
//! A query by `id` is a library member: it is left out of votes and results
//! (leave-one-out). A query given as a `motion` line or a mocap `file` is
//! key-framed with the index's settings and never left out, even when its
//! id is in the library.
//!
//! **Parsing as the library was.** A query file is parsed with the options
//! its library was parsed with (`--mapping`, `--asf`, `--fps`, `--up`, which
//! mocap-parse records in each motion's `meta.parse`; index.json names the
//! motions.jsonl), each overridden by the option given here. Pictures
//! re-parse each library motion's source file to get joint positions,
//! exactly as mocap-parse read it: its frame rate, the up axis and the
//! joint mapping it recorded (`fps`, `meta.up`, `meta.mapping`) and, for an
//! AMC file, its ASF (`meta.asf`). Recorded paths relative and not found
//! from the working folder are looked up beside `index.json`.
//!
//! ```no_run
//! use retrieve::cli::{run_query, ParseSpec, QuerySpec};
//! use retrieve::query::Format;
//! use retrieve::QueryOptions;
//! let spec = QuerySpec { id: Some("walk_001.bvh".into()), ..Default::default() };
//! let opts = QueryOptions { top: 5, ..Default::default() };
//! run_query("out/index.json".as_ref(), &spec, &ParseSpec::default(), &opts, Format::Csv, "-".as_ref()).unwrap();
//! ```

use crate::eval::{self, EvalRequest};
use crate::query::{self, Format};
use crate::render::{self, FigureRow, Pose, RenderOptions};
use crate::{Library, QueryOptions, QuerySeqs, Result, RetrieveError};
use keyframe::KeyframeParams;
use motion_model::{ExitCode, KeyframeRecord, LevelSel, Motion};
use rayon::prelude::*;
use std::io::Write;
use std::path::{Path, PathBuf};

/// How a query mocap file is parsed, as `mocap-parse`'s options; the
/// mapping file is read only when a file is actually parsed.
#[derive(Clone, Debug, Default)]
pub struct ParseSpec {
    pub asf: Option<PathBuf>,
    pub up: Option<mocap_parse::UpAxis>,
    pub mapping: Option<PathBuf>,
    pub fps: Option<f64>,
}

impl ParseSpec {
    /// The files these options read.
    pub(crate) fn paths(&self) -> impl Iterator<Item = &Path> {
        self.asf.iter().chain(&self.mapping).map(PathBuf::as_path)
    }

    /// The parse options, reading the mapping file.
    pub fn options(&self) -> Result<mocap_parse::ParseOptions> {
        self.options_over(mocap_parse::ParseOptions::default())
    }

    /// The options given here, over those the library's motions were parsed
    /// with (see the module docs).
    pub fn options_for(&self, lib: Option<&Library>) -> Result<mocap_parse::ParseOptions> {
        self.options_over(lib.map(recorded_options).transpose()?.unwrap_or_default())
    }

    fn options_over(&self, base: mocap_parse::ParseOptions) -> Result<mocap_parse::ParseOptions> {
        let mapping = match &self.mapping {
            Some(path) => Some(mocap_parse::Mapping::from_file(path)?),
            None => base.mapping,
        };
        Ok(mocap_parse::ParseOptions {
            asf: self.asf.clone().or(base.asf),
            fps: self.fps.or(base.fps),
            up: self.up.or(base.up),
            mapping,
            features: base.features,
        })
    }

    /// The parse options of a query file for `lib`: these, over those the
    /// library's motions were parsed with, and the feature families and
    /// settings they were computed with.
    pub fn query_options(&self, lib: &Library) -> Result<mocap_parse::ParseOptions> {
        Ok(mocap_parse::ParseOptions { features: lib.feature_options()?, ..self.options_for(Some(lib))? })
    }
}

/// The files a query names are checked before its library is read, so a
/// mistyped name fails at once, not after the load (7 s on 10 000 clips).
pub(crate) fn named_files_exist<'a>(paths: impl IntoIterator<Item = &'a Path>) -> Result<()> {
    for p in paths.into_iter().filter(|p| !motion_model::io::is_stdio(p)) {
        motion_model::io::check_regular(p)?;
    }
    Ok(())
}

/// The library of `index` for a query run that also reads `inputs` and
/// writes `outputs`, each motion read when first measured
/// ([`Library::open`]): the inputs checked to exist first
/// ([`named_files_exist`]), the outputs against every file read
/// ([`check_outputs`]).
fn load_for<'a>(index: &Path, inputs: impl IntoIterator<Item = &'a Path>, outputs: &[&Path]) -> Result<Library> {
    let inputs: Vec<&Path> = inputs.into_iter().collect();
    named_files_exist(inputs.iter().copied())?;
    let lib = Library::open(index)?;
    check_outputs(&lib, inputs, outputs)?;
    Ok(lib)
}

/// Refuses outputs that are files the run reads: those named here and the
/// index with the motions and key-frames it names
/// (`motion_model::io::check_outputs`).
fn check_outputs<'a>(lib: &Library, inputs: impl IntoIterator<Item = &'a Path>, outputs: &[&Path]) -> Result<()> {
    let s = &lib.tree.settings;
    let named = [lib.tree.resolve(&lib.index_path, &s.motions), lib.tree.resolve(&lib.index_path, &s.keyframes)];
    let mut read: Vec<&Path> = inputs.into_iter().collect();
    read.push(&lib.index_path);
    read.extend(named.iter().map(PathBuf::as_path));
    Ok(motion_model::io::check_outputs(read, outputs.iter().copied())?)
}

impl QuerySpec {
    /// The files this query reads.
    fn paths(&self) -> impl Iterator<Item = &Path> {
        self.file.iter().chain(&self.motion).map(PathBuf::as_path)
    }
}

/// A path a library recorded (a motion's source, its ASF): as it is when it
/// exists or is absolute, else beside the library's index.json when there.
fn locate(lib: Option<&Library>, recorded: &Path) -> PathBuf {
    if !recorded.exists() && recorded.is_relative() {
        if let Some(dir) = lib.and_then(|l| l.index_path.parent()) {
            let alt = dir.join(recorded);
            if alt.exists() {
                return alt;
            }
        }
    }
    recorded.to_path_buf()
}

/// The options mocap-parse recorded in the library's first motion
/// (`meta.parse`: only those that were given).
fn recorded_options(lib: &Library) -> Result<mocap_parse::ParseOptions> {
    if lib.is_empty() {
        return Ok(mocap_parse::ParseOptions::default());
    }
    let m = lib.motion(0)?;
    let Some(rec) = m.meta.get("parse") else { return Ok(mocap_parse::ParseOptions::default()) };
    let bad = |what: &str, why: String| {
        let id = motion_model::clipped(&m.id);
        RetrieveError::Input(format!("{}: motion '{id}': meta.parse.{what}: {why}", lib.index_path.display()))
    };
    let mapping = match rec.get("mapping") {
        Some(v) => Some(mocap_parse::Mapping::from_json(&v.to_string()).map_err(|(_, e)| bad("mapping", e))?),
        None => None,
    };
    let up = match rec.get("up").and_then(|u| u.as_str()) {
        Some(u) => Some(u.parse().map_err(|e| bad("up", e))?),
        None => None,
    };
    Ok(mocap_parse::ParseOptions {
        asf: rec.get("asf").and_then(|a| a.as_str()).map(|a| locate(Some(lib), Path::new(a))),
        fps: rec.get("fps").and_then(|f| f.as_f64()),
        up,
        mapping,
        ..Default::default()
    })
}

/// Where the query comes from; the first given of `id`, `motion`, `file`
/// is used.
#[derive(Clone, Debug, Default)]
pub struct QuerySpec {
    /// A mocap file (BVH or AMC).
    pub file: Option<PathBuf>,
    /// A library motion, left out of votes and results.
    pub id: Option<String>,
    /// A motions.jsonl file whose first motion is the query.
    pub motion: Option<PathBuf>,
}

/// The motion behind a resolved query, for drawing it.
pub enum QueryMotion {
    /// Library motion `i`.
    Member(usize),
    /// A motion from outside the library, with its key-frames.
    Other(Box<Motion>, KeyframeRecord),
}

/// The query's sequences, the library motion to leave out, and the motion
/// itself.
pub fn resolve_query(
    lib: &Library,
    spec: &QuerySpec,
    parse: &ParseSpec,
) -> Result<(QuerySeqs, Option<usize>, QueryMotion)> {
    if let Some(id) = &spec.id {
        let i = lib
            .position(id)
            .ok_or_else(|| RetrieveError::Input(format!("{}: no motion with id '{id}'", lib.index_path.display())))?;
        return Ok((lib.seqs(i)?.clone(), Some(i), QueryMotion::Member(i)));
    }
    if let Some(path) = &spec.motion {
        let first: Option<Motion> = motion_model::io::read_first_jsonl(path, |_| Ok(()))?;
        let m = first.ok_or_else(|| RetrieveError::Input(format!("{}: no motion in this file", path.display())))?;
        let (kf, seqs) = lib.prepare_query(&m, &format!("{}:1", path.display()))?;
        return Ok((seqs, None, QueryMotion::Other(Box::new(m), kf)));
    }
    let path =
        spec.file.as_deref().ok_or_else(|| RetrieveError::Input("give a query FILE, --id or --motion".into()))?;
    let (m, kf, seqs) = lib.prepare_file(path, &parse.query_options(lib)?)?;
    Ok((seqs, None, QueryMotion::Other(Box::new(m), kf)))
}

/// Checks that the index at `index` was built with the params file
/// `params` (written by `tune`): the same full-body match and the same
/// key-framing request. A difference is bad input naming both files. The
/// params file is an input of the run whose `outputs` are given: one of
/// them naming it is refused, as for any input.
pub fn check_params(index: &Path, params: &Path, outputs: &[&Path]) -> Result<()> {
    motion_model::io::check_outputs([params], outputs.iter().copied())?;
    let file = motion_model::params::ParamsFile::read(params)?
        .ok_or_else(|| RetrieveError::Input(format!("{}: not a params file", params.display())))?;
    let tree = indextree::IndexTree::load(index)
        .map_err(|e| RetrieveError::Stage { code: e.exit_code(), msg: e.to_string() })?;
    let bad = |what: &str, built: &serde_json::Value, wanted: &serde_json::Value| {
        RetrieveError::Input(format!(
            "{} was built with {what} {built}, but {} says {wanted}",
            index.display(),
            params.display()
        ))
    };
    let built = tree.settings.match_params.get("body").cloned().unwrap_or_default();
    let built: elastic::MatchParams =
        serde_json::from_value(built.clone()).map_err(|_| bad("body match", &built, &file.match_params))?;
    let wanted: elastic::MatchParams = serde_json::from_value(file.match_params.clone())
        .map_err(|e| RetrieveError::Input(format!("{}: match: {e}", params.display())))?;
    if built != wanted {
        let json = |p: &elastic::MatchParams| serde_json::to_value(p).unwrap_or_default();
        return Err(bad("body match", &json(&built), &json(&wanted)));
    }
    let kf = |v: &serde_json::Value| -> Option<KeyframeParams> {
        // The request, not the thresholds it resolved to on the library.
        let mut p: KeyframeParams = serde_json::from_value(v.clone()).ok()?;
        p.distances.clear();
        Some(p)
    };
    if kf(&tree.settings.keyframe_params) != kf(&file.keyframe) {
        return Err(bad("key-frames", &tree.settings.keyframe_params, &file.keyframe));
    }
    Ok(())
}

/// `retrieve query`: the ranked hits of the query in `format` to `output`
/// (atomically; `-` = stdout). `opts.exclude` is set from the query.
pub fn run_query(
    index: &Path,
    spec: &QuerySpec,
    parse: &ParseSpec,
    opts: &QueryOptions,
    format: Format,
    output: &Path,
) -> Result<()> {
    let lib = load_for(index, spec.paths().chain(parse.paths()), &[output])?;
    let (seqs, exclude, _) = resolve_query(&lib, spec, parse)?;
    let res = lib.query(&seqs, &QueryOptions { exclude, ..opts.clone() })?;
    motion_model::io::write_with(output, |w| query::write_hits(&res.hits, format, w))?;
    Ok(())
}

/// `retrieve query` over several clips: the library read once, each clip
/// answered as [`run_query`] answers it (in parallel; listed in turn), its
/// results led by a `query` column (the file as given). The error is the
/// first library motion that could not be read, else the first clip that
/// fails, in the order given.
pub fn run_queries(
    index: &Path,
    files: &[PathBuf],
    parse: &ParseSpec,
    opts: &QueryOptions,
    format: Format,
    output: &Path,
) -> Result<()> {
    let lib = load_for(index, files.iter().map(PathBuf::as_path).chain(parse.paths()), &[output])?;
    let answer = |f: &PathBuf| {
        let spec = QuerySpec { file: Some(f.clone()), id: None, motion: None };
        let (seqs, exclude, _) = resolve_query(&lib, &spec, parse)?;
        let res = lib.query(&seqs, &QueryOptions { exclude, ..opts.clone() })?;
        Ok((f.display().to_string(), res.hits))
    };
    let answers: Vec<Result<_>> = files.par_iter().map(answer).collect();
    // A library motion that could not be read fails whichever query read
    // it first; the first such motion is the error whatever the timing.
    lib.failure()?;
    let answers: Vec<_> = answers.into_iter().collect::<Result<_>>()?;
    motion_model::io::write_with(output, |w| query::write_answers(&answers, format, w))?;
    Ok(())
}

/// The files of `retrieve eval`.
#[derive(Clone, Debug, Default)]
pub struct EvalFiles {
    pub index: PathBuf,
    /// A file holding the build time in seconds, used when the request
    /// carries no `build_s`.
    pub build_time: Option<PathBuf>,
    /// PR curves as CSV (`curve,recall,precision`).
    pub pr_csv: Option<PathBuf>,
    /// PR curves as an SVG plot (Fig. 7).
    pub pr_svg: Option<PathBuf>,
    /// metrics.json (`-` = stdout).
    pub output: PathBuf,
}

/// A build time in seconds from a file holding one number, as scripts
/// write it. Read as every input is (`motion_model::io::read_bytes`), so a
/// FIFO or `/dev/zero` given here is refused rather than read forever.
pub fn read_build_time(p: &Path) -> Result<f64> {
    let bytes = motion_model::io::read_bytes(p)?;
    let text = String::from_utf8_lossy(&bytes);
    // `nan`, `inf` and `-5` parse as f64 but are no build time: they were
    // written as `null` or a negative build_s without a word.
    match text.trim().parse::<f64>() {
        Ok(s) if build_time_ok(s) => Ok(s),
        _ => {
            let got = motion_model::clipped(text.trim());
            Err(RetrieveError::Input(format!("{}:1: expected a number of seconds ≥ 0, got '{got}'", p.display())))
        }
    }
}

/// A build time is a finite number of seconds, at least 0.
fn build_time_ok(s: f64) -> bool {
    s.is_finite() && s >= 0.0
}

/// `retrieve eval`: leave-one-out evaluation written as metrics.json, and
/// the PR curves as CSV and SVG when asked for.
pub fn run_eval(files: &EvalFiles, request: &EvalRequest) -> Result<()> {
    let mut req = request.clone();
    if let Some(s) = req.build_s.filter(|&s| !build_time_ok(s)) {
        return Err(RetrieveError::Input(format!("--build-s must be a number of seconds ≥ 0, got {s}")));
    }
    if req.build_s.is_none() {
        if let Some(p) = &files.build_time {
            req.build_s = Some(read_build_time(p)?);
        }
    }
    let lib = Library::load(&files.index)?;
    let compared = req.compare.iter().map(|(_, p)| p).chain(&req.ace_keyframes).chain(&req.ce_keyframes);
    let read = compared.chain(&files.build_time).map(PathBuf::as_path);
    let written: Vec<&Path> =
        [&files.output].into_iter().chain(&files.pr_csv).chain(&files.pr_svg).map(PathBuf::as_path).collect();
    check_outputs(&lib, read, &written)?;
    let ev = eval::evaluate(&lib, &req)?;
    // All three are written before any is put in place, so a failure on one
    // leaves none: never a new pr.csv beside an older run's metrics.json.
    let mut outputs = Vec::new();
    if let Some(p) = &files.pr_csv {
        outputs.push(text_written(p, &eval::pr_csv(&ev.curves))?);
    }
    if let Some(p) = &files.pr_svg {
        let curves: Vec<(String, Vec<(f64, f64)>)> = ev
            .curves
            .iter()
            .map(|(n, pr)| (n.clone(), pr.iter().enumerate().map(|(i, &p)| (i as f64 / 10.0, p)).collect()))
            .collect();
        let title = format!("11-point interpolated precision–recall, {} queries", ev.metrics.tree.queries);
        outputs.push(text_written(p, &crate::plot::pr_svg(&curves, &title))?);
    }
    outputs.push(motion_model::io::json_written(&files.output, &ev.metrics)?);
    Ok(motion_model::io::commit_all(outputs)?)
}

fn write_text(path: &Path, text: &str) -> Result<()> {
    Ok(text_written(path, text)?.commit()?)
}

fn text_written(path: &Path, text: &str) -> Result<motion_model::io::Output> {
    Ok(motion_model::io::written(path, |w| w.write_all(text.as_bytes()))?)
}

/// Frames of a motion for drawing, parsed again from its source file (a
/// relative path not found from the working folder is looked up beside
/// the library's index.json).
pub fn positions(lib: Option<&Library>, source: &Path, parse: &mocap_parse::ParseOptions) -> Result<Vec<Pose>> {
    Ok(mocap_parse::canonical_positions(&locate(lib, source), parse)?.frames)
}

/// Frames of library motion `i` for drawing, its source read exactly as
/// mocap-parse read it (see the module docs).
pub fn member_positions(lib: &Library, i: usize) -> Result<Vec<Pose>> {
    motion_positions(lib.motion(i)?, Some(lib))
}

/// Frames of a motion for drawing, parsed again from its source file as
/// its library was parsed (`lib`, when there is one, to find relative paths).
pub fn motion_positions(m: &Motion, lib: Option<&Library>) -> Result<Vec<Pose>> {
    let src = m.source.as_deref().ok_or_else(|| {
        let id = motion_model::clipped(&m.id);
        RetrieveError::Input(format!("motion '{id}' records no source file, so it cannot be drawn"))
    })?;
    let text = |key: &str| m.meta.get(key).and_then(|v| v.as_str());
    let mapping = m
        .meta
        .get("mapping")
        .and_then(|v| v.as_object())
        .map(|o| mocap_parse::Mapping::plain(o.iter().filter_map(|(c, s)| Some((c.as_str(), s.as_str()?)))));
    let opts = mocap_parse::ParseOptions {
        asf: text("asf").map(|a| locate(lib, Path::new(a))),
        fps: Some(m.fps),
        up: text("up").and_then(|s| s.parse().ok()),
        mapping,
        ..Default::default()
    };
    positions(lib, Path::new(src), &opts)
}

/// `retrieve render --strip`: one motion's key-frame strip (Fig. 4) as SVG.
/// With an index the motion is key-framed as its library was, else with
/// the key-frame defaults.
pub fn run_strip(index: Option<&Path>, strip: &Path, parse: &ParseSpec, output: &Path) -> Result<()> {
    let lib = index.map(Library::open).transpose()?;
    match &lib {
        Some(lib) => check_outputs(lib, [strip].into_iter().chain(parse.paths()), &[output])?,
        None => motion_model::io::check_outputs([strip].into_iter().chain(parse.paths()), [output])?,
    }
    let popts = match &lib {
        Some(lib) => parse.query_options(lib)?,
        None => parse.options()?,
    };
    let motion = mocap_parse::parse_motion(strip, &popts)?;
    let kf = match &lib {
        Some(lib) => lib.prepare_query(&motion, &strip.display().to_string())?.0,
        None => keyframe::extract(&motion, &keyframe::KeyframeParams::default())
            .map_err(|e| RetrieveError::Input(format!("{}: {e}", strip.display())))?,
    };
    let frames = positions(lib.as_ref(), strip, &popts)?;
    let keyframes = kf.get(LevelSel::Body).to_vec();
    let title = format!("{}: {} key-frames of {} frames ({})", motion.id, keyframes.len(), motion.frames, kf.method);
    let svg = render::strip_svg(&FigureRow { title, frames, keyframes }, &RenderOptions::default());
    write_text(output, &svg)
}

/// `retrieve render`: the query and its results as stick figures at their
/// key-frames (Fig. 8) as SVG. `opts.exclude` is set from the query.
pub fn run_render(index: &Path, spec: &QuerySpec, parse: &ParseSpec, opts: &QueryOptions, output: &Path) -> Result<()> {
    let body = LevelSel::Body;
    let lib = load_for(index, spec.paths().chain(parse.paths()), &[output])?;
    let (seqs, exclude, qm) = resolve_query(&lib, spec, parse)?;
    let res = lib.query(&seqs, &QueryOptions { exclude, ..opts.clone() })?;
    let mut rows = Vec::with_capacity(res.hits.len() + 1);
    match &qm {
        QueryMotion::Member(i) => {
            let m = lib.motion(*i)?;
            rows.push(FigureRow {
                title: format!("query: {} ({})", m.label.as_deref().unwrap_or("unlabelled"), m.id),
                frames: member_positions(&lib, *i)?,
                keyframes: lib.keyframes(*i)?.get(body).to_vec(),
            });
        }
        QueryMotion::Other(m, kf) => {
            let file = spec.file.as_deref().expect("a file query");
            rows.push(FigureRow {
                title: format!("query: {}", m.id),
                frames: positions(Some(&lib), file, &parse.options_for(Some(&lib))?)?,
                keyframes: kf.get(body).to_vec(),
            });
        }
    }
    for h in &res.hits {
        rows.push(FigureRow {
            title: format!(
                "{}. {} — distance {:.3} ({})",
                h.rank,
                h.label.as_deref().unwrap_or("unlabelled"),
                h.distance,
                h.id
            ),
            frames: member_positions(&lib, h.index)?,
            keyframes: lib.keyframes(h.index)?.get(body).to_vec(),
        });
    }
    let svg = render::results_svg(&rows, &RenderOptions::default());
    write_text(output, &svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn build_time_is_one_number_else_file_and_line() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("build_s.txt");
        std::fs::write(&p, " 12.5\n").unwrap();
        assert_eq!(read_build_time(&p).unwrap(), 12.5);
        std::fs::write(&p, "12 s\n").unwrap();
        let e = read_build_time(&p).unwrap_err();
        assert_eq!(e.to_string(), format!("{}:1: expected a number of seconds ≥ 0, got '12 s'", p.display()));
        for bad in ["nan", "inf", "-5", "1e999"] {
            std::fs::write(&p, bad).unwrap();
            let e = read_build_time(&p).unwrap_err();
            assert_eq!(e.to_string(), format!("{}:1: expected a number of seconds ≥ 0, got '{bad}'", p.display()));
        }
        assert_eq!(e.exit_code(), 2);
        let missing = read_build_time(&dir.path().join("none.txt")).unwrap_err();
        assert_eq!(missing.exit_code(), 2, "a missing input file is bad usage");
    }

    #[test]
    fn parse_options_read_the_mapping_file_and_name_it_on_failure() {
        assert!(ParseSpec::default().options().unwrap().mapping.is_none());
        let bad = ParseSpec { mapping: Some("/nonexistent/map.json".into()), ..Default::default() };
        assert!(bad.options().unwrap_err().to_string().contains("/nonexistent/map.json"));
    }
}
