//! `retrieve`: query a motion index by example, evaluate it, draw results.

use clap::{Args, Parser, Subcommand, ValueEnum};
use motion_model::cli::{run, CliError};
use retrieve::eval::{self, EvalRequest};
use retrieve::query::{self, Format};
use retrieve::render::{self, FigureRow, RenderOptions};
use retrieve::{Library, QueryOptions, RetrieveError, DEFAULT_POOL};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "retrieve",
    version,
    about = "Content-based retrieval of motion-capture clips through the motion index tree (Liu et al. 2003, §5)",
    long_about = "Content-based retrieval of motion-capture clips through the motion index tree \
(Liu et al. 2003, §5): a query clip is key-framed as the library was, classified down the tree by \
kNN votes, and the motions of the leaf it reaches are ranked by full-body elastic distance.\n\n\
Examples:\n  retrieve query --index out/index.json walk.bvh\n  \
retrieve query --index out/index.json --id dataset-1_walk_normal_001.bvh --format jsonl\n  \
retrieve eval --index out/index.json --compare nc=out/dist-body-nc.csv -o out/metrics.json\n  \
retrieve render --index out/index.json --top 5 walk.bvh -o out/result.svg\n  \
retrieve render --strip walk.bvh -o out/strip.svg"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Rank the library's motions by similarity to a query clip.
    ///
    /// Example: retrieve query --index out/index.json --top 5 walk.bvh
    Query(QueryArgs),
    /// Leave-one-out evaluation of tree and brute force over the labelled library.
    ///
    /// Example: retrieve eval --index out/index.json --compare nc=out/dist-body-nc.csv --pr-svg out/pr.svg -o out/metrics.json
    Eval(EvalArgs),
    /// Stick figures at the key-frames: a query and its results (Fig. 8), or one motion's strip (Fig. 4).
    ///
    /// Example: retrieve render --index out/index.json --id walk_001.bvh -o out/result.svg
    Render(RenderArgs),
}

#[derive(Args, Clone)]
struct SearchArgs {
    /// The index tree written by `indextree` (its motions.jsonl and keyframes.jsonl are read from the paths it records).
    #[arg(long, value_name = "index.json")]
    index: PathBuf,
    /// k of the kNN vote at each inner node (default: the index's settings.k). Example: --k 3
    #[arg(long)]
    k: Option<usize>,
    /// Children followed at each level; 1 is the paper, more buys recall with time. Example: --beam 2
    #[arg(long, default_value_t = 1)]
    beam: usize,
    /// Candidate pool P: rank at least P motions by full-body distance, the reached leaf topped up with the next-best leaves in the descent's order (our addition; 0 or any P ≤ --top with --beam 1 is the paper's descent, P ≥ the library size is brute force). Example: --pool 10
    #[arg(long, default_value_t = DEFAULT_POOL)]
    pool: usize,
    /// Rank the whole library instead of walking the tree.
    #[arg(long)]
    brute: bool,
}

#[derive(Args, Clone)]
#[group(required = true, multiple = false)]
struct QuerySource {
    /// The query clip: a BVH or AMC file, parsed as mocap-parse does (an AMC's ASF is found by its naming convention unless --asf is given). Example: walk.bvh
    #[arg(value_name = "FILE")]
    file: Option<PathBuf>,
    /// A motion of the library by id; it is left out of votes and results (leave-one-out). Example: --id walk_001.bvh
    #[arg(long)]
    id: Option<String>,
    /// A motions.jsonl file whose first motion is the query (as mocap-parse wrote it); key-framed with the index's settings and not left out even if its id is in the library (use --id for that). Example: --motion q.jsonl
    #[arg(long, value_name = "line.jsonl")]
    motion: Option<PathBuf>,
}

#[derive(Args, Clone)]
struct ParseArgs {
    /// Skeleton of an AMC query (default: found by mocap-parse's naming convention). Example: --asf 02.asf
    #[arg(long)]
    asf: Option<PathBuf>,
    /// Up axis of the query file, y or z (default: detected, as mocap-parse does). Example: --up z
    #[arg(long, value_name = "AXIS")]
    up: Option<mocap_parse::UpAxis>,
    /// JSON mapping from canonical to source joint names for the query file, as mocap-parse --mapping (give the one the library was parsed with). Example: --mapping map.json
    #[arg(long, value_name = "JSON")]
    mapping: Option<PathBuf>,
    /// Frame rate of an AMC query (AMC files carry none; mocap-parse's default is 120), or an override of a BVH's frame time. Example: --fps 120
    #[arg(long)]
    fps: Option<f64>,
}

#[derive(Clone, Copy, ValueEnum)]
enum FormatArg {
    Csv,
    Jsonl,
}

#[derive(Args)]
struct QueryArgs {
    #[command(flatten)]
    search: SearchArgs,
    #[command(flatten)]
    source: QuerySource,
    #[command(flatten)]
    parse: ParseArgs,
    /// Number of results K; a leaf holding fewer is topped up from the next-best leaves. Example: --top 5
    #[arg(long, default_value_t = 10)]
    top: usize,
    /// csv (header rank,id,label,distance,leaf) or jsonl (same keys).
    #[arg(long, value_enum, default_value = "csv")]
    format: FormatArg,
    /// Output file, `-` for stdout. Example: -o hits.csv
    #[arg(short, long, default_value = "-", value_name = "FILE")]
    output: PathBuf,
}

#[derive(Args)]
struct EvalArgs {
    /// The index tree written by `indextree`.
    #[arg(long, value_name = "index.json")]
    index: PathBuf,
    /// Results per tree query (the tree's returned list is topped up to this). Example: --top 10
    #[arg(long, default_value_t = 10)]
    top: usize,
    /// k of the kNN vote (default: the index's settings.k). Example: --k 3
    #[arg(long)]
    k: Option<usize>,
    /// Children followed at each level (1 is the paper). Example: --beam 2
    #[arg(long, default_value_t = 1)]
    beam: usize,
    /// Candidate pool P: rank at least P motions by full-body distance, the reached leaf topped up with the next-best leaves in the descent's order (our addition; 0 or any P ≤ --top with --beam 1 is the paper's descent, P ≥ the library size is brute force). Example: --pool 10
    #[arg(long, default_value_t = DEFAULT_POOL)]
    pool: usize,
    /// Another metric's full-body distance matrix, evaluated leave-one-out from the matrix alone; repeatable. Example: --compare nc=out/dist-body-nc.csv
    #[arg(long, value_name = "NAME=dist.csv", value_parser = parse_compare)]
    compare: Vec<(String, PathBuf)>,
    /// CE key-frames of the same library, for the §6.1 ACE-vs-CE counts on periodic clips. Example: --ce-keyframes out/keyframes-ce.jsonl
    #[arg(long, value_name = "keyframes-ce.jsonl")]
    ce_keyframes: Option<PathBuf>,
    /// PR curves as CSV (curve,recall,precision). Example: --pr-csv out/pr.csv
    #[arg(long, value_name = "pr.csv")]
    pr_csv: Option<PathBuf>,
    /// PR curves as an SVG plot (Fig. 7). Example: --pr-svg out/pr.svg
    #[arg(long, value_name = "pr.svg")]
    pr_svg: Option<PathBuf>,
    /// Build time parse → index in seconds, stored as build_s. Example: --build-s 12.5
    #[arg(long, conflicts_with = "build_time")]
    build_s: Option<f64>,
    /// A file holding the build time in seconds (a number, as scripts write it). Example: --build-time out/build_s.txt
    #[arg(long, value_name = "FILE")]
    build_time: Option<PathBuf>,
    /// metrics.json, `-` for stdout. Example: -o out/metrics.json
    #[arg(short, long, default_value = "-", value_name = "metrics.json")]
    output: PathBuf,
}

#[derive(Args)]
struct RenderArgs {
    /// The index tree (required for a results picture; for --strip it gives the key-frame settings).
    #[arg(long, value_name = "index.json")]
    index: Option<PathBuf>,
    /// The query clip (BVH or AMC).
    #[arg(value_name = "FILE", conflicts_with = "strip")]
    file: Option<PathBuf>,
    /// A library motion by id as the query (left out of its own results).
    #[arg(long, conflicts_with = "strip")]
    id: Option<String>,
    /// Draw one motion's key-frame strip (Fig. 4) instead of results. Example: --strip walk.bvh
    #[arg(long, value_name = "FILE")]
    strip: Option<PathBuf>,
    /// Results drawn below the query. Example: --top 5
    #[arg(long, default_value_t = 5)]
    top: usize,
    /// k of the kNN vote (default: the index's settings.k).
    #[arg(long)]
    k: Option<usize>,
    /// Children followed at each level.
    #[arg(long, default_value_t = 1)]
    beam: usize,
    /// Candidate pool P: rank at least P motions by full-body distance, the reached leaf topped up with the next-best leaves in the descent's order (our addition; 0 or any P ≤ --top with --beam 1 is the paper's descent, P ≥ the library size is brute force). Example: --pool 10
    #[arg(long, default_value_t = DEFAULT_POOL)]
    pool: usize,
    /// Rank the whole library instead of walking the tree.
    #[arg(long)]
    brute: bool,
    #[command(flatten)]
    parse: ParseArgs,
    /// The SVG file, `-` for stdout. Example: -o out/result.svg
    #[arg(short, long, default_value = "-", value_name = "FILE")]
    output: PathBuf,
}

fn parse_compare(s: &str) -> Result<(String, PathBuf), String> {
    match s.split_once('=') {
        Some((name, path)) if !name.is_empty() && !path.is_empty() => Ok((name.to_string(), PathBuf::from(path))),
        _ => Err(format!("expected NAME=dist.csv, got '{s}'")),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    run("retrieve", || match cli.cmd {
        Cmd::Query(a) => cmd_query(a),
        Cmd::Eval(a) => cmd_eval(a),
        Cmd::Render(a) => cmd_render(a),
    })
}

fn err(e: RetrieveError) -> CliError {
    CliError {
        code: e.exit_code(),
        msg: e.to_string(),
    }
}

fn parse_options(p: &ParseArgs) -> Result<mocap_parse::ParseOptions, CliError> {
    let mapping = match &p.mapping {
        Some(path) => Some(mocap_parse::Mapping::from_file(path).map_err(|e| err(e.into()))?),
        None => None,
    };
    Ok(mocap_parse::ParseOptions {
        asf: p.asf.clone(),
        fps: p.fps,
        up: p.up,
        mapping,
    })
}

/// The query's sequences, the motion and its key-frames, and the library
/// motion to leave out.
fn resolve_query(
    lib: &Library,
    file: Option<&Path>,
    id: Option<&str>,
    motion: Option<&Path>,
    parse: &ParseArgs,
) -> Result<(retrieve::QuerySeqs, Option<usize>, QueryMotion), CliError> {
    if let Some(id) = id {
        let i = lib
            .position(id)
            .ok_or_else(|| CliError::input(format!("{}: no motion with id '{id}'", lib.index_path.display())))?;
        return Ok((lib.seqs(i).clone(), Some(i), QueryMotion::Member(i)));
    }
    if let Some(path) = motion {
        let mut first = None;
        motion_model::io::for_each_jsonl(path, |_, m: motion_model::Motion| {
            if first.is_none() {
                first = Some(m);
            }
            Ok(())
        })
        .map_err(CliError::from)?;
        let m = first.ok_or_else(|| CliError::input(format!("{}: no motion in this file", path.display())))?;
        let (kf, seqs) = lib.prepare_query(&m, &format!("{}:1", path.display())).map_err(err)?;
        return Ok((seqs, None, QueryMotion::Other(Box::new(m), kf)));
    }
    let path = file.ok_or_else(|| CliError::input("give a query FILE, --id or --motion"))?;
    let (m, kf, seqs) = lib.prepare_file(path, &parse_options(parse)?).map_err(err)?;
    Ok((seqs, None, QueryMotion::Other(Box::new(m), kf)))
}

enum QueryMotion {
    Member(usize),
    Other(Box<motion_model::Motion>, motion_model::KeyframeRecord),
}

fn cmd_query(a: QueryArgs) -> Result<(), CliError> {
    let lib = Library::load(&a.search.index).map_err(err)?;
    let (seqs, exclude, _) = resolve_query(
        &lib,
        a.source.file.as_deref(),
        a.source.id.as_deref(),
        a.source.motion.as_deref(),
        &a.parse,
    )?;
    let opts = QueryOptions {
        top: a.top.max(1),
        k: a.search.k,
        beam: a.search.beam,
        pool: a.search.pool,
        brute: a.search.brute,
        exclude,
        rank_all: false,
    };
    let res = lib.query(&seqs, &opts);
    let format = match a.format {
        FormatArg::Csv => Format::Csv,
        FormatArg::Jsonl => Format::Jsonl,
    };
    motion_model::io::write_with(&a.output, |w| query::write_hits(&res.hits, format, w)).map_err(CliError::from)
}

fn cmd_eval(a: EvalArgs) -> Result<(), CliError> {
    let build_s = match (&a.build_s, &a.build_time) {
        (Some(s), _) => Some(*s),
        (None, Some(p)) => {
            let text = std::fs::read_to_string(p).map_err(|e| CliError::from(motion_model::Error::io(p, e)))?;
            let v: f64 = text.trim().parse().map_err(|_| {
                CliError::input(format!(
                    "{}:1: expected a number of seconds, got '{}'",
                    p.display(),
                    text.trim()
                ))
            })?;
            Some(v)
        }
        _ => None,
    };
    let lib = Library::load(&a.index).map_err(err)?;
    let req = EvalRequest {
        query: QueryOptions {
            top: a.top.max(1),
            k: a.k,
            beam: a.beam,
            pool: a.pool,
            ..Default::default()
        },
        compare: a.compare.clone(),
        ce_keyframes: a.ce_keyframes.clone(),
        build_s,
        progress: true,
    };
    let ev = eval::evaluate(&lib, &req).map_err(err)?;
    if let Some(p) = &a.pr_csv {
        let text = eval::pr_csv(&ev.curves);
        motion_model::io::write_with(p, |w| w.write_all(text.as_bytes())).map_err(CliError::from)?;
    }
    if let Some(p) = &a.pr_svg {
        let curves: Vec<(String, Vec<(f64, f64)>)> = ev
            .curves
            .iter()
            .map(|(n, pr)| {
                (
                    n.clone(),
                    pr.iter().enumerate().map(|(i, &p)| (i as f64 / 10.0, p)).collect(),
                )
            })
            .collect();
        let title = format!(
            "11-point interpolated precision–recall, {} queries",
            ev.metrics.tree.queries
        );
        let svg = retrieve::plot::pr_svg(&curves, &title);
        motion_model::io::write_with(p, |w| w.write_all(svg.as_bytes())).map_err(CliError::from)?;
    }
    motion_model::io::write_json(&a.output, &ev.metrics).map_err(CliError::from)
}

/// Frames of a motion for drawing: parsed again from its source file.
fn positions(
    lib: Option<&Library>,
    source: &Path,
    parse: &mocap_parse::ParseOptions,
) -> Result<Vec<render::Pose>, CliError> {
    let mut path = source.to_path_buf();
    if !path.exists() && path.is_relative() {
        if let Some(dir) = lib.and_then(|l| l.index_path.parent()) {
            let alt = dir.join(source);
            if alt.exists() {
                path = alt;
            }
        }
    }
    let pos = mocap_parse::canonical_positions(&path, parse).map_err(|e| err(e.into()))?;
    Ok(pos.frames)
}

fn member_positions(lib: &Library, i: usize) -> Result<Vec<render::Pose>, CliError> {
    let m = &lib.motions[i];
    let src = m.source.as_deref().ok_or_else(|| {
        CliError::input(format!(
            "motion '{}' records no source file, so it cannot be drawn",
            m.id
        ))
    })?;
    // An AMC carries no frame rate: reuse the one the library was parsed
    // with (its skeleton is found by mocap-parse's naming convention).
    let is_amc = Path::new(src)
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("amc"));
    // The up axis mocap-parse detected (or was told) when it built the library.
    let up = m.meta.get("up").and_then(|v| v.as_str()).and_then(|s| s.parse().ok());
    let opts = mocap_parse::ParseOptions {
        fps: is_amc.then_some(m.fps),
        up,
        ..Default::default()
    };
    positions(Some(lib), Path::new(src), &opts)
}

fn cmd_render(a: RenderArgs) -> Result<(), CliError> {
    let ropts = RenderOptions::default();
    let body = motion_model::LevelSel::Body;
    if let Some(strip) = &a.strip {
        let lib = match &a.index {
            Some(p) => Some(Library::load(p).map_err(err)?),
            None => None,
        };
        let popts = parse_options(&a.parse)?;
        let motion = mocap_parse::parse_motion(strip, &popts).map_err(|e| err(e.into()))?;
        let kf = match &lib {
            Some(lib) => lib.prepare_query(&motion, &strip.display().to_string()).map_err(err)?.0,
            None => keyframe::extract(&motion, &keyframe::KeyframeParams::default())
                .map_err(|e| CliError::input(format!("{}: {e}", strip.display())))?,
        };
        let frames = positions(lib.as_ref(), strip, &popts)?;
        let keyframes = kf.get(body).to_vec();
        let title = format!(
            "{}: {} key-frames of {} frames ({})",
            motion.id,
            keyframes.len(),
            motion.frames,
            kf.method
        );
        let svg = render::strip_svg(
            &FigureRow {
                title,
                frames,
                keyframes,
            },
            &ropts,
        );
        return motion_model::io::write_with(&a.output, |w| w.write_all(svg.as_bytes())).map_err(CliError::from);
    }
    let index = a
        .index
        .as_ref()
        .ok_or_else(|| CliError::input("a results picture needs --index (or use --strip FILE)"))?;
    let lib = Library::load(index).map_err(err)?;
    let (seqs, exclude, qm) = resolve_query(&lib, a.file.as_deref(), a.id.as_deref(), None, &a.parse)?;
    let opts = QueryOptions {
        top: a.top.max(1),
        k: a.k,
        beam: a.beam,
        pool: a.pool,
        brute: a.brute,
        exclude,
        rank_all: false,
    };
    let res = lib.query(&seqs, &opts);
    let mut rows = Vec::with_capacity(res.hits.len() + 1);
    match &qm {
        QueryMotion::Member(i) => {
            let m = &lib.motions[*i];
            rows.push(FigureRow {
                title: format!("query: {} ({})", m.label.as_deref().unwrap_or("unlabelled"), m.id),
                frames: member_positions(&lib, *i)?,
                keyframes: lib.keyframes[*i].get(body).to_vec(),
            });
        }
        QueryMotion::Other(m, kf) => {
            let file = a.file.as_deref().expect("a file query");
            rows.push(FigureRow {
                title: format!("query: {}", m.id),
                frames: positions(Some(&lib), file, &parse_options(&a.parse)?)?,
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
            keyframes: lib.keyframes[h.index].get(body).to_vec(),
        });
    }
    let svg = render::results_svg(&rows, &ropts);
    motion_model::io::write_with(&a.output, |w| w.write_all(svg.as_bytes())).map_err(CliError::from)
}
