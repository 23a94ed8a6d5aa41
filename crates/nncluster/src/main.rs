//! `nncluster`: §4.1 NN-rule dynamic clustering of one distance matrix.
use clap::Parser;
use motion_model::cli::{progress, run, CliError};
use motion_model::DistMatrix;
use nncluster::{nn_cluster, AlphaMax, MergeRule, NnOptions};
use std::path::PathBuf;
use std::process::ExitCode;

/// Clusters the motions of a distance matrix by the Nearest-Neighbour rule
/// (Liu et al. 2003, §4.1) and writes clusters.json.
///
/// Example: nncluster -o clusters.json dist-L1.csv
#[derive(Parser, Debug)]
#[command(name = "nncluster", version, about, long_about)]
struct Args {
    /// How to read step 5's "γ_i smaller than either of α_i,max and α_k,max":
    /// `both` (γ below each, the English reading; default) or `any` (γ below
    /// at least one). Example: --merge-rule any
    #[arg(long, default_value = "both", value_parser = parse_rule)]
    merge_rule: MergeRule,
    /// What α_max is taken over: `spanning` (the connections that built the
    /// cluster; default) or `all-pairs` (every pair of members).
    /// Example: --alpha-max all-pairs
    #[arg(long, default_value = "spanning", value_parser = parse_alpha)]
    alpha_max: AlphaMax,
    /// Output JSON (`-` for stdout), written atomically. Example: -o clusters.json
    #[arg(short, long)]
    output: PathBuf,
    /// Square distance CSV (header `id,<id_1>,…`; `-` for stdin). Example: dist-L1.csv
    input: PathBuf,
}

fn parse_rule(s: &str) -> Result<MergeRule, String> {
    s.parse()
}
fn parse_alpha(s: &str) -> Result<AlphaMax, String> {
    s.parse()
}

fn main() -> ExitCode {
    let args = Args::parse();
    run("nncluster", || {
        let pb = progress(2, "nncluster");
        let m = DistMatrix::read_square(&args.input)?;
        pb.inc(1);
        let opts = NnOptions { merge_rule: args.merge_rule, alpha_max: args.alpha_max };
        let c = nn_cluster(m.n_cols(), &m.data, &opts);
        pb.finish_and_clear();
        let doc = nncluster::report(&m.cols, &c, &opts);
        motion_model::io::write_json(&args.output, &doc).map_err(CliError::from)
    })
}
