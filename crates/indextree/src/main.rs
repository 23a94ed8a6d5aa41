//! `indextree`: build the §4 motion index tree (`build`) or describe one (`show`).
use clap::{Args, Parser, Subcommand};
use indextree::{build, relative_path, BuildOptions, IndexTree};
use motion_model::cli::{progress, run, CliError};
use motion_model::io::{for_each_jsonl, write_json};
use motion_model::{DistMatrix, KeyframeRecord, Level};
use nncluster::{AlphaMax, MergeRule, NnOptions};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The motion index tree of Liu et al. 2003 (§4): partitions a library
/// level by level with NN-rule clustering and writes index.json.
///
/// Example: indextree build --motions motions.jsonl --keyframes keyframes.jsonl --dist-dir out -o index.json
///          indextree show index.json
#[derive(Parser, Debug)]
#[command(name = "indextree", version, about, long_about)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// Build index.json from the per-level distance matrices.
    ///
    /// Example: indextree build --motions motions.jsonl --keyframes keyframes.jsonl --dist-dir out -o out/index.json
    Build(Box<BuildArgs>),
    /// Print depth, node count, leaf sizes, sample counts and leaf label purity.
    ///
    /// Example: indextree show index.json; indextree show --dot index.json | dot -Tsvg > tree.svg
    Show(ShowArgs),
}

#[derive(Args, Debug)]
struct BuildArgs {
    /// The library's motions.jsonl (ids and labels are read from it; its path,
    /// relative to index.json's folder, is stored). Example: --motions out/motions.jsonl
    #[arg(long)]
    motions: PathBuf,
    /// The library's keyframes.jsonl (same ids, same order; the first record's
    /// `params` are stored). Example: --keyframes out/keyframes.jsonl
    #[arg(long)]
    keyframes: PathBuf,
    /// Folder holding dist-L1.csv … dist-L5.csv and dist-body.csv (the last one
    /// optional); --L1 … --body override single files. Example: --dist-dir out
    #[arg(long)]
    dist_dir: Option<PathBuf>,
    /// Level-1 (root) distance matrix. Example: --L1 out/dist-L1.csv
    #[arg(long = "L1")]
    l1: Option<PathBuf>,
    /// Level-2 distance matrix. Example: --L2 out/dist-L2.csv
    #[arg(long = "L2")]
    l2: Option<PathBuf>,
    /// Level-3 distance matrix. Example: --L3 out/dist-L3.csv
    #[arg(long = "L3")]
    l3: Option<PathBuf>,
    /// Level-4 distance matrix. Example: --L4 out/dist-L4.csv
    #[arg(long = "L4")]
    l4: Option<PathBuf>,
    /// Level-5 distance matrix. Example: --L5 out/dist-L5.csv
    #[arg(long = "L5")]
    l5: Option<PathBuf>,
    /// Full-body distance matrix (checked against the ids; its match parameters
    /// are stored for ranking leaves). Example: --body out/dist-body.csv
    #[arg(long)]
    body: Option<PathBuf>,
    /// Samples per child: the s motions nearest the child's medoid. Example: --s 3
    #[arg(long, default_value_t = indextree::DEFAULT_S)]
    s: usize,
    /// k of the kNN vote, stored for the retrieval. Example: --k 3
    #[arg(long, default_value_t = indextree::DEFAULT_K)]
    k: usize,
    /// Sub-sets with fewer members are not split further. Example: --min-leaf 10
    #[arg(long, default_value_t = indextree::DEFAULT_MIN_LEAF)]
    min_leaf: usize,
    /// Not in the paper (0 = off, default): after §4.1 partitions a node,
    /// clusters smaller than N are merged into their nearest cluster, so a
    /// node does not carry a sample set for every pair. Example: --min-child 5
    #[arg(long, default_value_t = 0)]
    min_child: usize,
    /// Step 5 of §4.1: merge when γ is below `both` α_max (default) or `any`.
    /// Example: --merge-rule any
    #[arg(long, default_value = "both", value_parser = |s: &str| s.parse::<MergeRule>())]
    merge_rule: MergeRule,
    /// α_max over the cluster's `spanning` connections (default) or `all-pairs`.
    /// Example: --alpha-max all-pairs
    #[arg(long, default_value = "spanning", value_parser = |s: &str| s.parse::<AlphaMax>())]
    alpha_max: AlphaMax,
    /// Output index.json (`-` for stdout), written atomically. Example: -o index.json
    #[arg(short, long)]
    output: PathBuf,
}

#[derive(Args, Debug)]
struct ShowArgs {
    /// Print Graphviz dot instead of the text summary. Example: --dot
    #[arg(long)]
    dot: bool,
    /// The index.json to describe. Example: index.json
    index: PathBuf,
}

#[derive(Deserialize)]
struct IdLabel {
    id: String,
    #[serde(default)]
    label: Option<String>,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    run("indextree", || match cli.cmd {
        Cmd::Build(a) => do_build(*a),
        Cmd::Show(a) => do_show(a),
    })
}

fn do_show(a: ShowArgs) -> Result<(), CliError> {
    let tree = IndexTree::load(&a.index)?;
    let text = if a.dot { indextree::show::dot(&tree) } else { indextree::show::summary(&tree) };
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes()).map_err(|e| CliError::runtime(format!("stdout: {e}")))
}

fn matrix_path(a: &BuildArgs, given: &Option<PathBuf>, name: &str) -> Option<PathBuf> {
    given.clone().or_else(|| a.dist_dir.as_ref().map(|d| d.join(format!("dist-{name}.csv"))))
}

fn do_build(a: BuildArgs) -> Result<(), CliError> {
    let mut ids: Vec<String> = Vec::new();
    let mut labels = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for_each_jsonl(&a.motions, |_, r: IdLabel| {
        if !seen.insert(r.id.clone()) {
            return Err(format!("motion id '{}' appears twice", r.id));
        }
        ids.push(r.id);
        labels.push(r.label);
        Ok(())
    })?;
    if ids.is_empty() {
        return Err(CliError::input(format!("{}: no motions", a.motions.display())));
    }
    let mut keyframe_params = serde_json::Value::Null;
    let mut row = 0usize;
    for_each_jsonl(&a.keyframes, |_, r: KeyframeRecord| {
        match ids.get(row) {
            Some(id) if *id == r.id => {}
            Some(id) => return Err(format!("key-frames of '{}' where motions.jsonl has '{id}' (same ids, same order)", r.id)),
            None => return Err(format!("key-frames of '{}' beyond the {} motions", r.id, ids.len())),
        }
        if row == 0 {
            keyframe_params = r.params;
        }
        row += 1;
        Ok(())
    })?;
    if row != ids.len() {
        return Err(CliError::input(format!("{}: {row} records for {} motions", a.keyframes.display(), ids.len())));
    }

    let given = [&a.l1, &a.l2, &a.l3, &a.l4, &a.l5];
    let pb = progress(6, "matrices");
    let mut levels = Vec::with_capacity(5);
    let mut match_params = BTreeMap::new();
    for (l, g) in Level::ALL.iter().zip(given) {
        let p = matrix_path(&a, g, l.name())
            .ok_or_else(|| CliError::input(format!("no {l} matrix: give --dist-dir or --{l}")))?;
        levels.push(read_matrix(&p, &ids)?);
        if let Some(v) = sidecar(&p, l.name())? {
            match_params.insert(l.name().to_string(), v);
        }
        pb.inc(1);
    }
    let body_path = match (&a.body, &a.dist_dir) {
        (Some(p), _) => Some(p.clone()),
        (None, Some(d)) if d.join("dist-body.csv").exists() => Some(d.join("dist-body.csv")),
        _ => None,
    };
    let body = match &body_path {
        Some(p) => {
            if let Some(v) = sidecar(p, "body")? {
                match_params.insert("body".into(), v);
            }
            Some(read_matrix(p, &ids)?)
        }
        None => None,
    };
    pb.finish_and_clear();
    let levels: [DistMatrix; 5] = levels.try_into().expect("five levels");
    let opts = BuildOptions {
        s: a.s,
        k: a.k,
        min_leaf: a.min_leaf,
        nn: NnOptions { merge_rule: a.merge_rule, alpha_max: a.alpha_max },
        min_child: a.min_child,
    };
    let mut tree = build(ids, labels, &levels, body.as_ref(), &opts)?;
    let base = match a.output.parent() {
        _ if motion_model::io::is_stdio(&a.output) => PathBuf::from("."),
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    tree.settings.motions = relative_path(&base, &a.motions);
    tree.settings.keyframes = relative_path(&base, &a.keyframes);
    tree.settings.keyframe_params = keyframe_params;
    tree.settings.match_params = match_params;
    write_json(&a.output, &tree)?;
    Ok(())
}

/// A square matrix whose ids are the library's, in order; else exit 2
/// naming the file.
fn read_matrix(p: &Path, ids: &[String]) -> Result<DistMatrix, CliError> {
    let m = DistMatrix::read_square(p)?;
    if m.cols != ids {
        let why = if m.cols.len() != ids.len() {
            format!("{} ids, motions.jsonl has {}", m.cols.len(), ids.len())
        } else {
            let i = m.cols.iter().zip(ids).position(|(x, y)| x != y).unwrap_or(0);
            format!("column {} is '{}', motions.jsonl has '{}'", i + 2, m.cols[i], ids[i])
        };
        return Err(CliError::input(format!("{}:1: ids differ from motions.jsonl: {why}", p.display())));
    }
    Ok(m)
}

/// `dist-X.csv.params.json` beside a matrix, verbatim. A sidecar that
/// names another level (`"level": "L2"` given as `--L1`) is refused: the
/// query would be matched on the wrong joints.
fn sidecar(p: &Path, slot: &str) -> Result<Option<serde_json::Value>, CliError> {
    let mut name = p.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(".params.json");
    let sc = p.with_file_name(name);
    if !sc.exists() {
        return Ok(None);
    }
    let v: serde_json::Value = motion_model::io::read_json(&sc)?;
    if let Some(level) = v.get("level").and_then(|l| l.as_str()) {
        if !level.eq_ignore_ascii_case(slot) {
            return Err(CliError::input(format!("{}: computed on {level}, given as the {slot} matrix", sc.display())));
        }
    }
    Ok(Some(v))
}
