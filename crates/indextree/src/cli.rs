//! What the `indextree` binary does, as library calls: read and cross-check
//! a library's files, build the tree and write `index.json` ([`run_build`]),
//! or describe a tree ([`run_show`]).
//!
//! The files of a build must describe one library: `motions.jsonl` gives
//! the ids (no id twice) and labels; `keyframes.jsonl` must hold the same
//! ids in the same order (its first record's `params` are stored); every
//! matrix must be square with exactly those ids as columns. A mismatch is
//! bad input (exit 2) naming the file, and the line where there is one, so
//! a tree is never built from matrices of another library or order.
//!
//! ```no_run
//! use indextree::cli::{run_build, BuildFiles};
//! use indextree::BuildOptions;
//! use std::path::PathBuf;
//! let files = BuildFiles {
//!     motions: "out/motions.jsonl".into(),
//!     keyframes: "out/keyframes.jsonl".into(),
//!     dist_dir: Some(PathBuf::from("out")),
//!     levels: Default::default(),
//!     body: None,
//!     on_demand: Default::default(),
//!     params_files: vec![],
//! };
//! run_build(&files, &BuildOptions::default(), "out/index.json".as_ref()).unwrap();
//! ```

use crate::dist::{Matrices, OnDemand};
use crate::{build, build_tree, relative_path, BuildOptions, FileLines, IndexError, IndexTree, Lines};
use motion_model::io::{for_each_jsonl_span, Span};
use motion_model::progress::bar;
use motion_model::{clipped, DistMatrix, ExitCode, KeyframeRecord, Level, LevelSel};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Where a build's inputs are.
#[derive(Clone, Debug, Default)]
pub struct BuildFiles {
    pub motions: PathBuf,
    pub keyframes: PathBuf,
    /// Folder holding `dist-L1` … `dist-L5` and `dist-body`, each `.npy`
    /// (preferred when both exist) or `.csv`. Without it (and without
    /// single files) the distances are computed on demand from the motions
    /// and key-frames, with [`OnDemandParams`].
    pub dist_dir: Option<PathBuf>,
    /// Single level matrices (L1 … L5), overriding `dist_dir`.
    pub levels: [Option<PathBuf>; 5],
    /// The full-body matrix, overriding `dist_dir/dist-body.*`.
    pub body: Option<PathBuf>,
    /// Match parameters of the on-demand distances, by level (missing
    /// levels: elastic's defaults).
    pub on_demand: OnDemandParams,
    /// The files `on_demand` was read from (`--params`): inputs too, so
    /// the index may not replace one.
    pub params_files: Vec<PathBuf>,
}

/// Match parameters for distances computed on demand, by level.
pub type OnDemandParams = BTreeMap<LevelSel, elastic::MatchParams>;

/// A build's inputs, read and checked against each other.
#[derive(Debug)]
pub struct Inputs {
    pub ids: Vec<String>,
    pub labels: Vec<Option<String>>,
    /// The `params` of the first key-frame record.
    pub keyframe_params: serde_json::Value,
    /// The matrices the build reads, by level; empty when the distances
    /// are computed on demand.
    pub matrices: BTreeMap<LevelSel, DistMatrix>,
    /// On-demand distances, when no matrices were given.
    pub on_demand: Option<OnDemand>,
    /// The `.params.json` sidecars found beside the matrices (or the
    /// on-demand parameters), by slot (`L1` … `L5`, `body`).
    pub match_params: BTreeMap<String, serde_json::Value>,
    /// Where each motion's records lie in the two files (`None` when
    /// either is a stream).
    pub lines: Option<Lines>,
}

#[derive(Deserialize)]
struct IdLabel {
    id: String,
    #[serde(default)]
    label: Option<String>,
}

/// Reads and cross-checks everything a build with `opts` needs: the
/// matrices of the levels it reads (all of L1…L5 and, when present, the
/// body for the paper tree), or, with no matrix given at all, the motions'
/// sequences of those levels for on-demand distances.
pub fn load_inputs(files: &BuildFiles, opts: &BuildOptions) -> Result<Inputs, IndexError> {
    let (ids, labels, motion_spans) = read_ids(&files.motions)?;
    let (keyframe_params, keyframe_spans) = check_keyframes(&files.keyframes, &ids)?;
    let lines = match (file_lines(&files.motions, motion_spans)?, file_lines(&files.keyframes, keyframe_spans)?) {
        (Some(motions), Some(keyframes)) => Some(Lines { motions, keyframes }),
        _ => None,
    };
    let given = files.dist_dir.is_some() || files.body.is_some() || files.levels.iter().any(Option::is_some);
    let mut matrices = BTreeMap::new();
    let mut match_params = BTreeMap::new();
    if !given {
        let on_demand = load_on_demand(files, opts, &ids)?;
        for (&level, (_, params)) in &on_demand.by_level {
            // Recorded as a matrix's sidecar would be.
            let sidecar = elastic::Sidecar {
                format_version: elastic::SIDECAR_VERSION,
                level,
                params: params.clone(),
                matrix_fnv1a64: None,
            };
            match_params.insert(level.name().to_string(), serde_json::to_value(sidecar).expect("parameters serialise"));
        }
        return Ok(Inputs { ids, labels, keyframe_params, matrices, on_demand: Some(on_demand), match_params, lines });
    }
    let wanted = matrix_files(files, opts);
    let pb = bar(wanted.len() as u64, "matrices");
    for (sel, p) in wanted {
        let p = p.ok_or_else(|| match sel {
            LevelSel::Level(l) => IndexError::Mismatch(format!("no {l} matrix: give --dist-dir or --{l}")),
            LevelSel::Body => {
                IndexError::Mismatch("no body matrix: give --dist-dir with dist-body.npy or .csv, or --body".into())
            }
        })?;
        if let Some(v) = sidecar(&p, sel.name())? {
            check_given_params(&p, sel, &v, files.on_demand.get(&sel))?;
            match_params.insert(sel.name().to_string(), v);
        }
        matrices.insert(sel, read_matrix(&p, &ids)?);
        pb.inc(1);
    }
    pb.finish_and_clear();
    Ok(Inputs { ids, labels, keyframe_params, matrices, on_demand: None, match_params, lines })
}

/// The matrices a build with `opts` reads, by level, each one's file if
/// it was given (alone or in `dist_dir`).
fn matrix_files(files: &BuildFiles, opts: &BuildOptions) -> Vec<(LevelSel, Option<PathBuf>)> {
    let mut wanted = opts.levels_needed();
    if !wanted.contains(&LevelSel::Body) && body_path(files).is_some() {
        // The body's match parameters rank the leaves: read it when present.
        wanted.push(LevelSel::Body);
    }
    let file = |sel: LevelSel| match sel {
        LevelSel::Level(l) => {
            files.levels[l.index()].clone().or_else(|| files.dist_dir.as_ref().map(|d| matrix_in(d, sel.name())))
        }
        LevelSel::Body => body_path(files),
    };
    wanted.into_iter().map(|sel| (sel, file(sel))).collect()
}

/// Every file a build reads: motions, key-frames, the params files, and
/// each matrix with the sidecars beside it (`.params.json`, an `.npy`'s
/// `.ids.json`).
fn files_read(files: &BuildFiles, opts: &BuildOptions) -> Vec<PathBuf> {
    let mut read = vec![files.motions.clone(), files.keyframes.clone()];
    read.extend(files.params_files.iter().cloned());
    for (_, p) in matrix_files(files, opts) {
        let Some(p) = p else { continue };
        read.push(elastic::sidecar_path(&p));
        if motion_model::matrix::is_npy(&p) {
            read.push(motion_model::matrix::npy_ids_path(&p));
        }
        read.push(p);
    }
    read
}

/// With matrices, match parameters given on the command line (a `tune`
/// params file, say) only say what the matrices must have been computed
/// with: a sidecar that disagrees is refused, naming both.
fn check_given_params(
    matrix: &Path,
    sel: LevelSel,
    sidecar: &serde_json::Value,
    given: Option<&elastic::MatchParams>,
) -> Result<(), IndexError> {
    let Some(given) = given else { return Ok(()) };
    let found: elastic::Sidecar = serde_json::from_value(sidecar.clone())
        .map_err(|e| IndexError::Mismatch(format!("{}: sidecar: {e}", matrix.display())))?;
    // One level's matrix does not depend on the level weights.
    let same = |a: &elastic::MatchParams, b: &elastic::MatchParams| match sel {
        LevelSel::Body => a == b,
        LevelSel::Level(_) => elastic::MatchParams { weights: b.weights, ..a.clone() } == *b,
    };
    if !same(&found.params, given) {
        return Err(IndexError::Mismatch(format!(
            "{} was computed with {}, but the parameters given say {}",
            matrix.display(),
            serde_json::to_string(&found.params).unwrap_or_default(),
            serde_json::to_string(given).unwrap_or_default()
        )));
    }
    Ok(())
}

/// `dir/dist-NAME.npy` when it exists, else `dir/dist-NAME.csv`.
fn matrix_in(dir: &Path, name: &str) -> PathBuf {
    let npy = dir.join(format!("dist-{name}.npy"));
    if npy.exists() {
        npy
    } else {
        dir.join(format!("dist-{name}.csv"))
    }
}

fn body_path(files: &BuildFiles) -> Option<PathBuf> {
    match (&files.body, &files.dist_dir) {
        (Some(p), _) => Some(p.clone()),
        (None, Some(d)) => Some(matrix_in(d, "body")).filter(|p| p.exists()),
        _ => None,
    }
}

type IdsLabelsSpans = (Vec<String>, Vec<Option<String>>, Vec<Span>);

/// Ids (no id twice), labels and lines of motions.jsonl.
fn read_ids(motions: &Path) -> Result<IdsLabelsSpans, IndexError> {
    let (mut ids, mut labels, mut spans) = (Vec::new(), Vec::new(), Vec::new());
    let mut seen = motion_model::UniqueIds::default();
    for_each_jsonl_span(motions, |span, r: IdLabel| {
        seen.check(&r.id, span.line)?;
        ids.push(r.id);
        labels.push(r.label);
        spans.push(span);
        Ok(())
    })?;
    if ids.is_empty() {
        return Err(IndexError::Mismatch(format!("{}: no motions", motions.display())));
    }
    Ok((ids, labels, spans))
}

/// The lines of a file read whole, with its size; none for a stream, which
/// cannot be read again.
fn file_lines(path: &Path, spans: Vec<Span>) -> Result<Option<FileLines>, IndexError> {
    if motion_model::io::is_stdio(path) {
        return Ok(None);
    }
    Ok(Some(FileLines { bytes: motion_model::io::check_regular(path)?, spans }))
}

/// keyframes.jsonl must hold `ids` in order; returns its first `params`
/// and its lines.
fn check_keyframes(path: &Path, ids: &[String]) -> Result<(serde_json::Value, Vec<Span>), IndexError> {
    let mut keyframe_params = serde_json::Value::Null;
    let mut spans = Vec::with_capacity(ids.len());
    for_each_jsonl_span(path, |span, r: KeyframeRecord| {
        let row = spans.len();
        match ids.get(row) {
            Some(id) if *id == r.id => {}
            Some(id) => {
                let (got, id) = (clipped(&r.id), clipped(id));
                return Err(format!("key-frames of '{got}' where motions.jsonl has '{id}' (same ids, same order)"));
            }
            None => return Err(format!("key-frames of '{}' beyond the {} motions", clipped(&r.id), ids.len())),
        }
        if row == 0 {
            keyframe_params = r.params;
        }
        spans.push(span);
        Ok(())
    })?;
    if spans.len() != ids.len() {
        let row = spans.len();
        return Err(IndexError::Mismatch(format!("{}: {row} records for {} motions", path.display(), ids.len())));
    }
    Ok((keyframe_params, spans))
}

/// The match parameters of on-demand distances when none are given:
/// `elastic matrix`'s defaults, equal level weights (Eq. 7's with
/// `--paper`).
fn default_on_demand(opts: &BuildOptions) -> elastic::MatchParams {
    let d = elastic::MatchParams::default();
    if opts.paper {
        d
    } else {
        elastic::MatchParams { weights: motion_model::LevelWeights([1.0; 5]), ..d }
    }
}

/// The sequences of every level the build reads, prepared as `elastic`
/// would for its matrices.
fn load_on_demand(files: &BuildFiles, opts: &BuildOptions, ids: &[String]) -> Result<OnDemand, IndexError> {
    let mut by_level = BTreeMap::new();
    for sel in opts.levels_needed() {
        let params = files.on_demand.get(&sel).cloned().unwrap_or_else(|| default_on_demand(opts));
        params.validate().map_err(|e| IndexError::Mismatch(format!("{sel} match parameters: {e}")))?;
        let lib = elastic::load::load_library(&files.motions, Some(&files.keyframes), sel, &params)
            .map_err(|e| IndexError::Stage { code: e.exit_code(), msg: e.to_string() })?;
        debug_assert_eq!(lib.ids, ids);
        by_level.insert(sel, (lib.seqs, params));
    }
    Ok(OnDemand::new(by_level))
}

/// Builds the tree of `files` whose `index.json` will live in the folder
/// `base`: the settings record the key-frame and match parameters and the
/// paths of `motions.jsonl` and `keyframes.jsonl` relative to `base`.
pub fn build_from_files(files: &BuildFiles, opts: &BuildOptions, base: &Path) -> Result<IndexTree, IndexError> {
    let inputs = load_inputs(files, opts)?;
    let mut tree = if opts.paper {
        let m = &inputs.matrices;
        let level = |l: Level| {
            m.get(&LevelSel::Level(l)).cloned().ok_or_else(|| {
                IndexError::Mismatch(format!("the paper tree needs the {l} matrix (--dist-dir or --{l})"))
            })
        };
        let levels = [level(Level::L1)?, level(Level::L2)?, level(Level::L3)?, level(Level::L4)?, level(Level::L5)?];
        build(inputs.ids, inputs.labels, &levels, m.get(&LevelSel::Body), opts)?
    } else if let Some(od) = &inputs.on_demand {
        build_tree(inputs.ids, inputs.labels, od, opts)?
    } else {
        let by_level = inputs.matrices.iter().map(|(&l, m)| (l, m)).collect();
        build_tree(inputs.ids, inputs.labels, &Matrices { by_level }, opts)?
    };
    tree.settings.motions = relative_path(base, &files.motions);
    tree.settings.keyframes = relative_path(base, &files.keyframes);
    tree.settings.keyframe_params = inputs.keyframe_params;
    tree.settings.match_params = inputs.match_params;
    tree.lines = inputs.lines;
    Ok(tree)
}

/// `indextree build`: builds the tree of `files` and writes it to `output`
/// (atomically; `-` = stdout, paths then relative to the working folder).
pub fn run_build(files: &BuildFiles, opts: &BuildOptions, output: &Path) -> Result<(), IndexError> {
    let base = match output.parent() {
        _ if motion_model::io::is_stdio(output) => PathBuf::from("."),
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let read = files_read(files, opts);
    motion_model::io::check_outputs(read.iter().map(PathBuf::as_path), [output])?;
    let tree = build_from_files(files, opts, &base)?;
    motion_model::io::write_json(output, &tree)?;
    Ok(())
}

/// `indextree show`: the text summary (or Graphviz dot) of the tree in
/// `index` written to `out`.
pub fn run_show(index: &Path, dot: bool, out: &mut dyn Write) -> Result<(), IndexError> {
    let tree = IndexTree::load(index)?;
    let text = if dot { crate::show::dot(&tree) } else { crate::show::summary(&tree) };
    out.write_all(text.as_bytes()).map_err(|e| motion_model::Error::io("stdout", e))?;
    Ok(())
}

/// A square matrix whose ids are the library's, in order; else bad input
/// naming the file.
fn read_matrix(p: &Path, ids: &[String]) -> Result<DistMatrix, IndexError> {
    let m = DistMatrix::read_distances(p)?;
    if m.cols != ids {
        let why = if m.cols.len() != ids.len() {
            format!("{} ids, motions.jsonl has {}", m.cols.len(), ids.len())
        } else {
            let i = m.cols.iter().zip(ids).position(|(x, y)| x != y).unwrap_or(0);
            format!("column {} is '{}', motions.jsonl has '{}'", i + 2, clipped(&m.cols[i]), clipped(&ids[i]))
        };
        return Err(IndexError::Mismatch(format!("{}:1: ids differ from motions.jsonl: {why}", p.display())));
    }
    Ok(m)
}

/// `dist-X.csv.params.json` beside a matrix, verbatim. A sidecar that
/// names another level (`"level": "L2"` given as `--L1`) is refused: the
/// query would be matched on the wrong joints; so is one whose checksum
/// (`matrix_fnv1a64`, written by elastic) is not the matrix's: a run killed
/// between writing the two left them apart.
fn sidecar(p: &Path, slot: &str) -> Result<Option<serde_json::Value>, IndexError> {
    let sc = elastic::sidecar_path(p);
    if !sc.exists() {
        return Ok(None);
    }
    let v: serde_json::Value = motion_model::io::read_json(&sc)?;
    if let Some(want) = v.get("matrix_fnv1a64").and_then(|c| c.as_str()) {
        motion_model::matrix::verify_checksum(p, want, &sc)?;
    }
    if let Some(level) = v.get("level").and_then(|l| l.as_str()) {
        if !level.eq_ignore_ascii_case(slot) {
            return Err(IndexError::Mismatch(format!(
                "{}: computed on {level}, given as the {slot} matrix",
                sc.display()
            )));
        }
    }
    Ok(Some(v))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three motions a, b, c with keyframes and the five level matrices in
    /// `dir`; `kf_order` is the id order of keyframes.jsonl.
    fn files(dir: &Path, kf_order: &[&str]) -> BuildFiles {
        let ids = ["a", "b", "c"];
        let motions: String = ids.iter().map(|id| format!("{{\"id\":\"{id}\",\"label\":\"x\"}}\n")).collect();
        let kf: String = kf_order
            .iter()
            .map(|id| format!("{{\"id\":\"{id}\",\"method\":\"ace\",\"keyframes\":{{}},\"params\":{{\"t\":1}}}}\n"))
            .collect();
        std::fs::write(dir.join("motions.jsonl"), motions).unwrap();
        std::fs::write(dir.join("keyframes.jsonl"), kf).unwrap();
        let d = vec![0.0, 1.0, 5.0, 1.0, 0.0, 4.0, 5.0, 4.0, 0.0];
        let m = DistMatrix::square(ids.iter().map(|s| s.to_string()).collect(), d);
        for l in Level::ALL {
            m.write(&dir.join(format!("dist-{}.csv", l.name()))).unwrap();
        }
        BuildFiles {
            motions: dir.join("motions.jsonl"),
            keyframes: dir.join("keyframes.jsonl"),
            dist_dir: Some(dir.to_path_buf()),
            ..Default::default()
        }
    }

    #[test]
    fn inputs_are_read_and_cross_checked() {
        let dir = tempfile::tempdir().unwrap();
        let f = files(dir.path(), &["a", "b", "c"]);
        let paper = BuildOptions::paper();
        let got = load_inputs(&f, &paper).unwrap();
        assert_eq!(got.ids, ["a", "b", "c"]);
        assert_eq!(got.keyframe_params, serde_json::json!({"t": 1}));
        assert!(!got.matrices.contains_key(&LevelSel::Body) && got.match_params.is_empty());
        assert_eq!(got.matrices.len(), 5);

        // Key-frames in another order: the line of the first misfit.
        let f = files(dir.path(), &["a", "c", "b"]);
        let e = load_inputs(&f, &paper).unwrap_err();
        assert!(e.to_string().contains("keyframes.jsonl:2: key-frames of 'c' where motions.jsonl has 'b'"), "{e}");
        assert_eq!(e.exit_code(), 2);

        // A sidecar of another level given for L3.
        let f = files(dir.path(), &["a", "b", "c"]);
        std::fs::write(dir.path().join("dist-L3.csv.params.json"), "{\"level\":\"L2\"}").unwrap();
        let e = load_inputs(&f, &paper).unwrap_err().to_string();
        assert!(e.ends_with("dist-L3.csv.params.json: computed on L2, given as the L3 matrix"), "{e}");
        std::fs::remove_file(dir.path().join("dist-L3.csv.params.json")).unwrap();

        // No folder and no single files: usage, exit 2.
        let e = load_inputs(
            &BuildFiles { dist_dir: None, levels: [Some(dir.path().join("dist-L1.csv")), None, None, None, None], ..f },
            &paper,
        )
        .unwrap_err();
        assert_eq!(e.to_string(), "no L2 matrix: give --dist-dir or --L2");
        assert_eq!(e.exit_code(), 2);
    }

    #[test]
    fn build_records_paths_relative_to_the_index_folder() {
        let dir = tempfile::tempdir().unwrap();
        let f = files(dir.path(), &["a", "b", "c"]);
        let out = dir.path().join("idx").join("index.json");
        std::fs::create_dir(out.parent().unwrap()).unwrap();
        let opts = BuildOptions { min_leaf: 2, ..BuildOptions::paper() };
        run_build(&f, &opts, &out).unwrap();
        let tree = IndexTree::load(&out).unwrap();
        assert_eq!(tree.settings.motions, Path::new("..").join("motions.jsonl").to_string_lossy());
        assert_eq!(
            tree.resolve(&out, &tree.settings.keyframes).canonicalize().unwrap(),
            f.keyframes.canonicalize().unwrap()
        );
        let mut text = Vec::new();
        run_show(&out, false, &mut text).unwrap();
        assert!(!text.is_empty());
    }
}
