//! `nncluster`: §4.1 NN-rule dynamic clustering of one distance matrix.
//! Argument parsing only; the work is in the library ([`nncluster::cli`]).
use clap::Parser;
use motion_model::cli::{run, CliError};
use nncluster::cli::NnArgs;
use nncluster::NnOptions;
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

    #[command(flatten)]
    nn: NnArgs,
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
        motion_model::cli::threads(None)?;
        let opts = NnOptions::from(&args.nn);
        nncluster::cli::run(&args.input, &args.output, &opts).map_err(CliError::from)
    })
}
