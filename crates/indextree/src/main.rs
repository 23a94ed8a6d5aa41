//! `indextree`: build the §4 motion index tree (`build`) or describe one (`show`).
//! Argument parsing only; the work is in the library ([`indextree::cli`]).
use clap::{Args, Parser, Subcommand};
use indextree::cli::{run_build, run_show, BuildFiles};
use indextree::BuildOptions;
use motion_model::cli::{run, CliError};
use nncluster::{AlphaMax, MergeRule, NnOptions};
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

fn main() -> ExitCode {
    let cli = Cli::parse();
    motion_model::cli::set_max_input_mib(cli.max_input_mib);
    run("indextree", || match cli.cmd {
        Cmd::Build(a) => {
            let files = BuildFiles {
                motions: a.motions,
                keyframes: a.keyframes,
                dist_dir: a.dist_dir,
                levels: [a.l1, a.l2, a.l3, a.l4, a.l5],
                body: a.body,
            };
            let opts = BuildOptions {
                s: a.s,
                k: a.k,
                min_leaf: a.min_leaf,
                nn: NnOptions { merge_rule: a.merge_rule, alpha_max: a.alpha_max },
                min_child: a.min_child,
            };
            run_build(&files, &opts, &a.output).map_err(CliError::from)
        }
        Cmd::Show(a) => {
            let mut out = motion_model::io::Output::create("-".as_ref())?;
            run_show(&a.index, a.dot, &mut out)?;
            Ok(out.commit()?)
        }
    })
}
