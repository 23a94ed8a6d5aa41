//! `indextree`: build the §4 motion index tree (`build`) or describe one (`show`).
//! Argument parsing only; the work is in the library ([`indextree::cli`]).
use clap::{Args, Parser, Subcommand};
use indextree::cli::{run_build, run_show, BuildFiles};
use indextree::BuildOptions;
use motion_model::cli::{run, CliError};
use motion_model::LevelSel;
use nncluster::cli::NnArgs;
use nncluster::NnOptions;
use std::path::PathBuf;
use std::process::ExitCode;

/// The motion index tree of Liu et al. 2003 (§4): partitions a library
/// level by level with NN-rule clustering and writes index.json.
///
/// Examples:
///
///   indextree build --motions motions.jsonl --keyframes keyframes.jsonl --dist-dir out -o index.json
///
///   indextree show index.json
#[derive(Parser, Debug)]
#[command(name = "indextree", version, about, long_about)]
struct Cli {
    /// Largest input file read whole, and longest line of one read line by
    /// line, in MiB (default 1024). Example: --max-input-mib 4096
    #[arg(long, value_name = "MIB", global = true)]
    max_input_mib: Option<u64>,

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
    /// The paper's flat tree (§4 as written: L1 partitions the library, L2
    /// each part, … L5; no fan-out bound, no neighbour lists), from the
    /// matrices of --dist-dir. Example: --paper
    #[arg(long)]
    paper: bool,
    /// Bounded tree: at most B children per node; the NN rule's clusters
    /// beyond B are grouped under intermediate nodes. 0: unbounded. Example: --fanout 16
    #[arg(long, default_value_t = indextree::DEFAULT_FANOUT)]
    fanout: usize,
    /// Bounded tree: the levels that split successive depths, the last one
    /// splitting again while a node holds --min-leaf motions or more.
    /// Example: --levels L1,L2,L3,L4,L5 (default: body)
    #[arg(long, value_delimiter = ',', default_value = "body")]
    levels: Vec<LevelSel>,
    /// Bounded tree: each motion's G nearest on the body, stored for the
    /// search's candidate pool. Example: --neighbours 10
    #[arg(long, default_value_t = indextree::DEFAULT_NEIGHBOURS)]
    neighbours: usize,
    /// Bounded tree: up to R reverse links (motions whose lists hold this
    /// one) added to each neighbour list. Example: --reverse 5
    #[arg(long, default_value_t = indextree::DEFAULT_REVERSE)]
    reverse: usize,
    /// Bounded tree: rank by the distance over each motion's radius (its
    /// distance to its K-th nearest other motion) to the power 1/4, which
    /// keeps motions of dense neighbourhoods from crowding every answer
    /// (docs/retrieval.md); 0 ranks by the distance itself, as the paper
    /// does. K is at most --neighbours − 1. Example: --density 0
    #[arg(long, value_name = "K", default_value_t = indextree::density::DEFAULT_DENSITY_K)]
    density: usize,
    /// Bounded tree: re-rank the first 40 motions of every answer by
    /// diffusion over the graph joining each motion to its K nearest
    /// (manifold ranking: relevance spreads along chains of near
    /// neighbours; docs/retrieval.md); 0 keeps the answer's order, as the
    /// paper does. K is at most --neighbours − 1. Example: --diffusion 0
    #[arg(long, value_name = "K", default_value_t = indextree::diffusion::DEFAULT_DIFFUSION_K)]
    diffusion: usize,
    /// Without matrices (distances computed on demand from --motions and
    /// --keyframes): libraries larger than S are built from a sample of S
    /// motions, the rest assigned to it and refined; 0 always builds from all
    /// pairs. Example: --sample 2000
    #[arg(long, default_value_t = indextree::DEFAULT_SAMPLE)]
    sample: usize,
    /// Queries rank the whole library by brute force when it holds fewer
    /// motions than N (recorded in index.json). Example: --brute-below 100
    #[arg(long, default_value_t = indextree::DEFAULT_BRUTE_BELOW)]
    brute_below: usize,
    /// Match parameters of a level for on-demand distances, as a
    /// .params.json written by `elastic matrix` (default: elastic's
    /// defaults), or a `tune` params file for every level (no LEVEL=). With
    /// matrices, the matrices' sidecars must agree with them. Example:
    /// --params body=out/dist-body.csv.params.json; --params params.json
    #[arg(long, value_name = "LEVEL=FILE")]
    params: Vec<String>,
    /// Level weights w1,…,w5 of the on-demand full-body distance (Eq. 7), as
    /// `elastic matrix --weights` (default, as elastic's: 1,1,1,1,1; with
    /// --paper, Eq. 7's 1,0.8,0.6,0.4,0.2). Example: --weights 1,0.8,0.6,0.4,0.2
    #[arg(long, value_name = "W1,…,W5", value_parser = motion_model::LevelWeights::parse)]
    weights: Option<motion_model::LevelWeights>,
    /// Samples per child: the s motions nearest the child's medoid (default:
    /// 1, or 3 with --paper). Example: --s 3
    #[arg(long)]
    s: Option<usize>,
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
    #[command(flatten)]
    nn: NnArgs,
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

/// `LEVEL=FILE` pairs read as elastic sidecars (which must be for LEVEL)
/// or `tune` params files, after the body weights of `--weights`; and the
/// files read.
fn on_demand_params(
    pairs: &[String],
    weights: Option<motion_model::LevelWeights>,
) -> Result<(indextree::cli::OnDemandParams, Vec<PathBuf>), CliError> {
    let mut out = indextree::cli::OnDemandParams::new();
    let mut files = Vec::new();
    if let Some(weights) = weights {
        out.insert(LevelSel::Body, elastic::MatchParams { weights, ..Default::default() });
    }
    for pair in pairs {
        let (levels, file) = match pair.split_once('=') {
            Some((level, file)) => (vec![level.parse().map_err(CliError::input)?], file),
            // A tune params file: the same match on every level.
            None => (LevelSel::ALL.to_vec(), pair.as_str()),
        };
        for level in levels {
            let source = elastic::cli::ParamsSource::File(file.into(), None);
            let (_, params) = elastic::cli::resolve_params(level, &source)?;
            out.insert(level, params);
        }
        files.push(PathBuf::from(file));
    }
    Ok((out, files))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    motion_model::cli::set_max_input_mib(cli.max_input_mib);
    run("indextree", || {
        motion_model::cli::threads(None)?;
        match cli.cmd {
            Cmd::Build(a) => {
                let (on_demand, params_files) = on_demand_params(&a.params, a.weights)?;
                let files = BuildFiles {
                    motions: a.motions,
                    keyframes: a.keyframes,
                    dist_dir: a.dist_dir,
                    levels: [a.l1, a.l2, a.l3, a.l4, a.l5],
                    body: a.body,
                    on_demand,
                    params_files,
                };
                let base = if a.paper { BuildOptions::paper() } else { BuildOptions::default() };
                let opts = BuildOptions {
                    s: a.s.unwrap_or(base.s),
                    k: a.k,
                    min_leaf: a.min_leaf,
                    nn: NnOptions::from(&a.nn),
                    min_child: a.min_child,
                    fanout: if a.paper { 0 } else { a.fanout },
                    levels: if a.paper { base.levels } else { a.levels },
                    neighbours: if a.paper { 0 } else { a.neighbours },
                    reverse: if a.paper { 0 } else { a.reverse },
                    sample: if a.paper { 0 } else { a.sample },
                    brute_below: if a.paper { 0 } else { a.brute_below },
                    density: if a.paper { 0 } else { a.density },
                    diffusion: if a.paper { 0 } else { a.diffusion },
                    ..base
                };
                run_build(&files, &opts, &a.output).map_err(CliError::from)
            }
            Cmd::Show(a) => {
                let mut out = motion_model::io::Output::create("-".as_ref())?;
                run_show(&a.index, a.dot, &mut out)?;
                Ok(out.commit()?)
            }
        }
    })
}
