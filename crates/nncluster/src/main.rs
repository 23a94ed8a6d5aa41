//! `nncluster`: §4.1 NN-rule dynamic clustering of one distance matrix.
//! Argument parsing only; the work is in the library ([`nncluster::cli`]).
use clap::Parser;
use motion_model::cli::{run, CliError};
use nncluster::{AlphaMax, MergeRule, NnOptions};
use std::path::PathBuf;
use std::process::ExitCode;

/// Clusters the motions of a distance matrix by the Nearest-Neighbour rule
/// (Liu et al. 2003, §4.1) and writes clusters.json.
///
/// Example: nncluster -o clusters.json dist-L1.csv
#[derive(Parser, Debug)]
#[command(name = "nncluster", version, about, long_about)]
struct Args {
    /// Largest input file read whole, and longest line of one read line by
    /// line, in MiB (default 1024). Example: --max-input-mib 4096
    #[arg(long, value_name = "MIB")]
    max_input_mib: Option<u64>,

    /// How to read step 5's "γ_i smaller than either of α_i,max and α_k,max":
    /// `both` (γ below each, the English reading; default) or `any` (γ below
    /// at least one). Example: --merge-rule any
    #[arg(long, default_value = "both", value_parser = |s: &str| s.parse::<MergeRule>())]
    merge_rule: MergeRule,
    /// What α_max is taken over: `spanning` (the connections that built the
    /// cluster; default) or `all-pairs` (every pair of members).
    /// Example: --alpha-max all-pairs
    #[arg(long, default_value = "spanning", value_parser = |s: &str| s.parse::<AlphaMax>())]
    alpha_max: AlphaMax,
    /// Output JSON (`-` for stdout), written atomically. Example: -o clusters.json
    #[arg(short, long)]
    output: PathBuf,
    /// Square distance CSV (header `id,<id_1>,…`; `-` for stdin). Example: dist-L1.csv
    input: PathBuf,
}

fn main() -> ExitCode {
    let args = Args::parse();
    run("nncluster", || {
        motion_model::cli::set_max_input_mib(args.max_input_mib);
        let opts = NnOptions { merge_rule: args.merge_rule, alpha_max: args.alpha_max };
        nncluster::cli::run(&args.input, &args.output, &opts).map_err(CliError::from)
    })
}
