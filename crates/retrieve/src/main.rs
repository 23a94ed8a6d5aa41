//! `retrieve`: query a motion index by example, evaluate it, draw results.
//! Argument parsing only; the work is in the library ([`retrieve::cli`]).

use clap::{Args, Parser, Subcommand, ValueEnum};
use motion_model::cli::{run, CliError};
use retrieve::cli::{self, EvalFiles, ParseSpec, QuerySpec};
use retrieve::eval::EvalRequest;
use retrieve::query::Format;
use retrieve::{QueryOptions, DEFAULT_EF, DEFAULT_POOL};
use std::path::PathBuf;
use std::process::ExitCode;

mod find_args;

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
    /// Largest input file read whole, and longest line of one read line by
    /// line, in MiB (default 1024). Example: --max-input-mib 4096
    #[arg(long, value_name = "MIB", global = true)]
    max_input_mib: Option<u64>,

    /// A params file from `tune`: the index must have been built with it
    /// (its key-framing and full-body match), else exit 2 naming both.
    /// For the subcommands that read an index; `find` and `find-merge`
    /// refuse it (their weights are --weights and --families).
    /// Example: --params params.json
    #[arg(long, value_name = "params.json", global = true)]
    params: Option<PathBuf>,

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
    /// Segments of long takes that match a query clip or a key-pose sketch (subsequence DTW with lower bounds).
    ///
    /// Example: retrieve find --motions out/takes.jsonl --sketch sketches/crouch-jump.json --top 5
    Find(find_args::FindArgs),
    /// Join the JSON Lines outputs of `retrieve find --shard I/N` into one ranked list.
    ///
    /// Example: retrieve find-merge --top 10 -o hits.csv shard-0.jsonl shard-1.jsonl
    FindMerge(find_args::FindMergeArgs),
}

#[derive(Args, Clone)]
struct SearchArgs {
    /// The index tree written by `indextree` (its motions.jsonl and keyframes.jsonl are read from the paths it records).
    #[arg(long, value_name = "index.json")]
    index: PathBuf,
    #[command(flatten)]
    tree: TreeArgs,
    /// Rank the whole library instead of walking the tree.
    #[arg(long)]
    brute: bool,
}

/// How the tree is searched: declared once for query, eval and render.
#[derive(Args, Clone)]
struct TreeArgs {
    /// k of the kNN vote at each inner node (default: the index's settings.k). Example: --k 3
    #[arg(long)]
    k: Option<usize>,
    /// Children followed at each level; 1 is the paper, more buys recall with time. Example: --beam 2
    #[arg(long, default_value_t = 1)]
    beam: usize,
    /// Candidate pool P: rank at least P motions by full-body distance, the reached leaf topped up with the next-best leaves in the descent's order (our addition; 0 or any P ≤ --top with --beam 1 is the paper's descent, P ≥ the library size is brute force). Example: --pool 10
    #[arg(long, default_value_t = DEFAULT_POOL)]
    pool: usize,
    /// Bounded tree (indextree's default): expand the stored neighbour lists until the best EF candidates are expanded; 0 expands none (ignored by a paper tree). Example: --ef 15
    #[arg(long, default_value_t = DEFAULT_EF)]
    ef: usize,
    /// An index with a diffusion graph (indextree's default) re-ranks a head of R motions of every answer by diffusion: its first 10 by distance grown along the library's neighbour graph (docs/retrieval.md); default: the index's own (40); 0 keeps the answer by distance. Example: --shortlist 100
    #[arg(long, value_name = "R")]
    shortlist: Option<usize>,
    /// How many of that head are the answer's first motions by distance, the rest their neighbours in the graph; default: the index's own (10); R (or 0) re-ranks the R nearest (a format-4 index's head), which needs them all measured exactly. Example: --shortlist 100 --seeds 100
    #[arg(long, value_name = "S")]
    seeds: Option<usize>,
}

impl TreeArgs {
    /// The query options of these settings, for `top` results.
    fn options(&self, top: usize, brute: bool) -> QueryOptions {
        let (k, beam, pool, ef, shortlist, seeds) = (self.k, self.beam, self.pool, self.ef, self.shortlist, self.seeds);
        QueryOptions { top, k, beam, pool, ef, shortlist, seeds, brute, exclude: None, rank_all: false }
    }
}

/// The query of `query` and `find` (`find` adds `--sketch` to the group).
#[derive(Args, Clone)]
#[group(id = "query_source", required = true, multiple = false)]
struct QuerySource {
    /// The query clip: a BVH or AMC file, parsed as mocap-parse does (an AMC's ASF is found by its naming convention unless --asf is given). Example: walk.bvh
    #[arg(value_name = "FILE")]
    file: Option<PathBuf>,
    /// A motion of the library by id; it is left out of votes and results (leave-one-out; `find` leaves out its frames). Example: --id walk_001.bvh
    #[arg(long)]
    id: Option<String>,
    /// A motions.jsonl file whose first motion is the query (as mocap-parse wrote it); compared at the library's settings (the index's key-frames, find's --rate) and not left out even if its id is in the library (use --id for that). Example: --motion q.jsonl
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
    #[arg(long, default_value_t = 10, value_parser = motion_model::cli::parse_count)]
    top: usize,
    /// csv (header rank,id,label,distance,leaf) or jsonl (same keys).
    #[arg(long, value_enum, default_value = "csv")]
    format: FormatArg,
    /// Output file, `-` for stdout. Example: -o hits.csv
    #[arg(short, long, default_value = "-", value_name = "FILE")]
    output: PathBuf,
    /// More query clips, answered in one run (the library is read once):
    /// each clip's results in turn, led by a `query` column, the file as
    /// given. Example: walk.bvh run.bvh jump.bvh
    #[arg(value_name = "MORE", requires = "file")]
    more: Vec<PathBuf>,
}

#[derive(Args)]
struct EvalArgs {
    /// The index tree written by `indextree`.
    #[arg(long, value_name = "index.json")]
    index: PathBuf,
    /// Results per tree query (the tree's returned list is topped up to this). Example: --top 10
    #[arg(long, default_value_t = 10, value_parser = motion_model::cli::parse_count)]
    top: usize,
    #[command(flatten)]
    tree: TreeArgs,
    /// Evaluate only N queries, every ⌈Q/N⌉-th in library order (the same sample for tree and brute force), where all Q would take too long; recorded as settings.max_queries. Example: --max-queries 500
    #[arg(long, value_name = "N")]
    max_queries: Option<usize>,
    /// Another metric's full-body distance matrix, evaluated leave-one-out from the matrix alone; repeatable. Example: --compare nc=out/dist-body-nc.csv
    #[arg(long, value_name = "NAME=dist.csv", value_parser = parse_compare)]
    compare: Vec<(String, PathBuf)>,
    /// ACE key-frames of the same library for the §6.1 counts, when the index was built on other frames (default: the index's own key-frames). Example: --ace-keyframes out/keyframes-ace.jsonl
    #[arg(long, value_name = "keyframes-ace.jsonl")]
    ace_keyframes: Option<PathBuf>,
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
    #[arg(long, default_value_t = 5, value_parser = motion_model::cli::parse_count)]
    top: usize,
    #[command(flatten)]
    tree: TreeArgs,
    /// Rank the whole library instead of walking the tree.
    #[arg(long)]
    brute: bool,
    #[command(flatten)]
    parse: ParseArgs,
    /// The SVG file, `-` for stdout. Example: -o out/result.svg
    #[arg(short, long, default_value = "-", value_name = "FILE")]
    output: PathBuf,
}

impl Cmd {
    /// The index a subcommand reads, if any.
    fn index(&self) -> Option<&std::path::Path> {
        match self {
            Cmd::Query(a) => Some(&a.search.index),
            Cmd::Eval(a) => Some(&a.index),
            Cmd::Render(a) => a.index.as_deref(),
            Cmd::Find(_) | Cmd::FindMerge(_) => None,
        }
    }

    /// The files a subcommand with an index writes.
    fn outputs(&self) -> Vec<&std::path::Path> {
        match self {
            Cmd::Query(a) => vec![&a.output],
            Cmd::Eval(a) => [&a.output].into_iter().chain(&a.pr_csv).chain(&a.pr_svg).map(PathBuf::as_path).collect(),
            Cmd::Render(a) => vec![&a.output],
            Cmd::Find(_) | Cmd::FindMerge(_) => vec![],
        }
    }
}

fn parse_compare(s: &str) -> Result<(String, PathBuf), String> {
    match s.split_once('=') {
        Some((name, path)) if !name.is_empty() && !path.is_empty() => Ok((name.to_string(), PathBuf::from(path))),
        _ => Err(format!("expected NAME=dist.csv, got '{s}'")),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    motion_model::cli::set_max_input_mib(cli.max_input_mib);
    run("retrieve", || {
        motion_model::cli::threads(None)?;
        match (&cli.params, cli.cmd.index()) {
            (Some(params), Some(index)) => cli::check_params(index, params, &cli.cmd.outputs())?,
            // Ignoring it would search with other weights than the user
            // asked for, without a word.
            (Some(params), None) => {
                return Err(CliError::input(format!(
                    "{}: --params checks an index against a params file (query, eval, render --index); this \
                     subcommand reads no index: give its weights with --weights and --families",
                    params.display()
                )))
            }
            (None, _) => {}
        }
        match cli.cmd {
            Cmd::Query(a) => cmd_query(a),
            Cmd::Eval(a) => cmd_eval(a),
            Cmd::Render(a) => cmd_render(a),
            Cmd::Find(a) => find_args::cmd_find(a),
            Cmd::FindMerge(a) => find_args::cmd_find_merge(a),
        }
    })
}

fn parse_spec(p: ParseArgs) -> ParseSpec {
    ParseSpec { asf: p.asf, up: p.up, mapping: p.mapping, fps: p.fps }
}

fn cmd_query(a: QueryArgs) -> Result<(), CliError> {
    let opts = a.search.tree.options(a.top, a.search.brute);
    let format = match a.format {
        FormatArg::Csv => Format::Csv,
        FormatArg::Jsonl => Format::Jsonl,
    };
    if !a.more.is_empty() {
        // clap gives MORE only after a FILE.
        let files: Vec<PathBuf> = a.source.file.into_iter().chain(a.more).collect();
        return Ok(cli::run_queries(&a.search.index, &files, &parse_spec(a.parse), &opts, format, &a.output)?);
    }
    let spec = QuerySpec { file: a.source.file, id: a.source.id, motion: a.source.motion };
    Ok(cli::run_query(&a.search.index, &spec, &parse_spec(a.parse), &opts, format, &a.output)?)
}

fn cmd_eval(a: EvalArgs) -> Result<(), CliError> {
    let files =
        EvalFiles { index: a.index, build_time: a.build_time, pr_csv: a.pr_csv, pr_svg: a.pr_svg, output: a.output };
    let req = EvalRequest {
        query: a.tree.options(a.top, false),
        compare: a.compare,
        ace_keyframes: a.ace_keyframes,
        ce_keyframes: a.ce_keyframes,
        build_s: a.build_s,
        progress: true,
        max_queries: a.max_queries,
    };
    Ok(cli::run_eval(&files, &req)?)
}

fn cmd_render(a: RenderArgs) -> Result<(), CliError> {
    let parse = parse_spec(a.parse);
    if let Some(strip) = &a.strip {
        return Ok(cli::run_strip(a.index.as_deref(), strip, &parse, &a.output)?);
    }
    let index =
        a.index.as_ref().ok_or_else(|| CliError::input("a results picture needs --index (or use --strip FILE)"))?;
    let spec = QuerySpec { file: a.file, id: a.id, motion: None };
    let opts = a.tree.options(a.top, a.brute);
    Ok(cli::run_render(index, &spec, &parse, &opts, &a.output)?)
}
