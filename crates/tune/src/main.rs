//! `tune`: a labelled motions.jsonl in, a params file out. Argument
//! parsing only; the work is in the library ([`tune::cli`]).

use clap::Parser;
use elastic::Metric;
use motion_model::cli::{run, CliError};
use std::path::PathBuf;
use std::process::ExitCode;
use tune::cli::TuneJob;
use tune::TuneRequest;

/// Learn the level weights (Eq. 3 and 7), the feature-family weights and
/// the boundary threshold of the elastic match from a labelled library,
/// maximising leave-one-out mAP, with validation folds that keep actors
/// (or subjects, styles, takes) apart. Writes a params file that keyframe,
/// elastic, indextree and retrieve accept with --params, and prints train
/// and validation mAP per fold.
///
/// Examples:
///
///   tune --labels data/labels.csv -o params.json motions.jsonl
///
///   tune --labels labels.csv --group-by actor --folds 3 --rho 1 -o p.json motions.jsonl
#[derive(Parser, Debug)]
#[command(name = "tune", version, verbatim_doc_comment)]
struct Args {
    /// motions.jsonl from mocap-parse, with labels (`-` for stdin).
    #[arg(value_name = "MOTIONS_JSONL")]
    motions: PathBuf,
    /// The labels CSV, read for its grouping column, e.g. `--labels
    /// labels.csv` (without it, folds are label-stratified slots).
    #[arg(long, value_name = "CSV")]
    labels: Option<PathBuf>,
    /// The column that groups clips, e.g. `--group-by actor` (default: the
    /// first of actor, subject, style, take with two or more values).
    #[arg(long, value_name = "COLUMN")]
    group_by: Option<String>,
    /// Number of validation folds, e.g. `--folds 5`.
    #[arg(long, default_value_t = 3)]
    folds: usize,
    /// Tune on at most this many motions, evenly spaced in file order (the
    /// matrices grow with the square of the count; 0 = all).
    #[arg(long, value_name = "N", default_value_t = 2000)]
    max_clips: usize,
    /// Families to weigh, e.g. `--families position,trajectory` (default:
    /// every family the motions hold).
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    families: Option<Vec<String>>,
    /// Frame rates to try, frames a second, e.g. `--rates 5,10`.
    #[arg(long, value_name = "LIST", value_delimiter = ',', default_value = "10")]
    rates: Vec<f64>,
    /// ρ of the boundary threshold to try (min + ρ·(mean − min) of each
    /// boundary row), e.g. `--rho 1,0.5,2` (the first is the default setting equal weights are measured at, and wins ties).
    #[arg(long, value_name = "LIST", value_delimiter = ',', default_value = "1,0.5,2")]
    rho: Vec<f64>,
    /// Distance: elastic (§4.3) or dtw, e.g. `--metric dtw`.
    #[arg(long, default_value = "elastic")]
    metric: Metric,
    /// Score rankings with the index's density scaling of this k (0: by
    /// the distance itself), as `indextree build --density` ranks; give
    /// both the same value. Example: --density 0
    #[arg(long, value_name = "K", default_value_t = indextree::density::DEFAULT_DENSITY_K)]
    density: usize,
    /// Re-rank each ranking's head by the index's diffusion over a graph
    /// of this k (0: none), as `indextree build --diffusion` and `retrieve`
    /// do; give both the same value. Example: --diffusion 0
    #[arg(long, value_name = "K", default_value_t = indextree::diffusion::DEFAULT_DIFFUSION_K)]
    diffusion: usize,
    /// Skip the final check with the true full-body match (one matrix).
    #[arg(long)]
    no_verify: bool,
    /// Threads, at most 1024, e.g. `-j 2` (0, the default: all cores). The output does not
    /// depend on it.
    #[arg(short = 'j', long = "jobs", value_name = "N", value_parser = motion_model::cli::parse_jobs)]
    jobs: Option<usize>,
    /// Output params file (`-` for stdout), e.g. `-o params.json`.
    #[arg(short, long, value_name = "FILE")]
    output: PathBuf,
}

fn main() -> ExitCode {
    run("tune", || {
        let a = Args::parse();
        motion_model::cli::threads(a.jobs)?;
        let bad = |v: &[f64], what: &str| {
            v.iter()
                .any(|x| !(x.is_finite() && *x > 0.0))
                .then(|| CliError::input(format!("{what} must be positive numbers")))
        };
        if let Some(e) = bad(&a.rates, "--rates").or_else(|| bad(&a.rho, "--rho")) {
            return Err(e);
        }
        let request = TuneRequest {
            families: a.families,
            rates: a.rates,
            rhos: a.rho,
            metric: a.metric,
            progress: true,
            verify: !a.no_verify,
            density: a.density,
            diffusion: a.diffusion,
        };
        let job = TuneJob {
            motions: a.motions,
            labels: a.labels,
            group_by: a.group_by,
            folds: a.folds,
            max_clips: (a.max_clips > 0).then_some(a.max_clips),
            output: a.output,
            request,
        };
        let (report, warning) = tune::cli::run(&job)?;
        if let Some(w) = warning {
            eprintln!("tune: warning: {w}");
        }
        eprintln!("{}", tune::cli::summary(&report));
        Ok(())
    })
}
