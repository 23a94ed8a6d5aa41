//! `elastic`: distance matrices between motions (elastic match, NC, NN,
//! DTW), sharded by rows, and one query against a library. The algorithms
//! live in the library and the runs in [`elastic::cli`]; this only reads
//! arguments.

use clap::{Args, Parser, Subcommand};
use elastic::cli::{self, LibFiles, ParamsSource, Query};
use elastic::shard::Shard;
use elastic::{Frames, MatchParams, Metric, Threshold};
use motion_model::cli::{run, CliError};
use motion_model::FamilySel;
use motion_model::{LevelSel, LevelWeights};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "elastic",
    version,
    about = "Distances between motions: the elastic match of Liu et al. 2003 (Eqs. 6–8), NC, NN and DTW",
    long_about = "Distances between motions: the elastic match of Liu et al. 2003 (§4.3, Eqs. 6–8) and the \
                  baselines NC, NN (§6.2) and plain DTW (as dtaidistance's dtw_ndim.distance), as N×N CSV \
                  matrices, sharded by rows for several machines.\n\n\
                  Example:\n  elastic matrix --level body --metric elastic --motions motions.jsonl \
                  --keyframes keyframes.jsonl -o dist-body.csv"
)]
struct Cli {
    /// Largest input file read whole, and longest line of one read line by
    /// line, in MiB (default 1024). Example: --max-input-mib 4096
    #[arg(long, value_name = "MIB", global = true)]
    max_input_mib: Option<u64>,

    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// The distance matrix of a library (or a block of its rows with --shard).
    ///
    /// Writes the CSV (header id,<id_1>,…,<id_N>; rows in motions.jsonl's
    /// order) and, beside it, <OUT>.params.json: the level and the resolved
    /// match parameters, which `merge` and indextree carry on.
    ///
    /// Example: elastic matrix --level L1 --metric elastic --motions motions.jsonl
    /// --keyframes keyframes.jsonl --shard 0/4 -j 8 -o dist-L1.part0.csv
    Matrix {
        #[command(flatten)]
        lib: LibArgs,
        /// Compute only block I of N (0-based I) of the rows, under the full
        /// header; join the blocks with `elastic merge`. Example: --shard 0/4.
        #[arg(long, value_name = "I/N")]
        shard: Option<Shard>,
        /// Worker threads, at most 1024 (0, the default: all cores). The output is the same for any number.
        #[arg(short = 'j', long, value_name = "N", value_parser = motion_model::cli::parse_jobs)]
        jobs: Option<usize>,
        /// Output CSV, or - for stdout (then no .params.json is written).
        #[arg(short = 'o', long, value_name = "OUT")]
        output: PathBuf,
    },
    /// Joins shards into exactly the bytes of the unsharded matrix.
    ///
    /// The shards must share one header and cover every row once; their
    /// .params.json files, when present, must agree and are merged too.
    ///
    /// Example: elastic merge -o dist-L1.csv dist-L1.part*.csv
    Merge {
        /// Output CSV, or - for stdout.
        #[arg(short = 'o', long, value_name = "OUT")]
        output: PathBuf,
        /// Shard files, in any order.
        #[arg(required = true, value_name = "SHARD")]
        shards: Vec<PathBuf>,
    },
    /// One query against a library: a one-row CSV under the library's header.
    ///
    /// Example: elastic query --level body --motions motions.jsonl --keyframes keyframes.jsonl
    /// --query-motion q.jsonl --query-keyframes q-kf.jsonl -o -
    Query {
        #[command(flatten)]
        lib: LibArgs,
        /// A motion of the library as the query (its own distance is 0).
        #[arg(long, value_name = "ID", conflicts_with = "query_motion")]
        query_id: Option<String>,
        /// A motions.jsonl file whose first motion is the query.
        #[arg(long, value_name = "FILE", required_unless_present = "query_id")]
        query_motion: Option<PathBuf>,
        /// Key-frames of the query (keyframes.jsonl form); needed with
        /// --query-motion unless --all-frames.
        #[arg(long, value_name = "FILE", requires = "query_motion")]
        query_keyframes: Option<PathBuf>,
        /// Worker threads, at most 1024 (0, the default: all cores).
        #[arg(short = 'j', long, value_name = "N", value_parser = motion_model::cli::parse_jobs)]
        jobs: Option<usize>,
        /// Output CSV, or - for stdout.
        #[arg(short = 'o', long, value_name = "OUT", default_value = "-")]
        output: PathBuf,
    },
}

#[derive(Args)]
struct LibArgs {
    /// Level to compare: L1 … L5 (one level's features, unweighted) or body
    /// (all levels, weighted by --weights). Example: --level body.
    #[arg(long, value_name = "LEVEL")]
    level: LevelSel,
    /// elastic (§4.3, the default), nc (nearest centre), nn (nearest
    /// neighbour) or dtw (as dtaidistance's dtw_ndim.distance); with
    /// --params it replaces the file's metric (for the Fig. 7 baselines).
    /// Example: --metric dtw.
    #[arg(long, value_name = "METRIC")]
    metric: Option<Metric>,
    /// motions.jsonl (one motion per line, from mocap-parse).
    #[arg(long, value_name = "FILE")]
    motions: PathBuf,
    /// keyframes.jsonl (from keyframe); not needed with --all-frames.
    #[arg(long, value_name = "FILE", required_unless_present = "all_frames")]
    keyframes: Option<PathBuf>,
    /// Boundary threshold relative to each boundary row of frame distances:
    /// min + R·(mean − min). Default 1 (the row's mean). Example: --threshold-rel 0.5.
    #[arg(long, value_name = "R", conflicts_with = "threshold_abs")]
    threshold_rel: Option<f64>,
    /// Absolute boundary threshold (the paper's form), in feature units.
    /// Example: --threshold-abs 0.3.
    #[arg(long, value_name = "T")]
    threshold_abs: Option<f64>,
    /// Divide each half of the distance by its number of frames
    /// (½(D_L/N + D_R/M)); elastic and nn only. This is the default (it
    /// retrieves better on every data set measured); the option is accepted
    /// to say so explicitly.
    #[arg(long)]
    normalise: bool,
    /// The paper's Eq. 6 as written, ½(D_L + D_R): no division by the
    /// lengths (elastic and nn). Example: --paper-sum.
    #[arg(long, visible_alias = "no-normalise", conflicts_with = "normalise")]
    paper_sum: bool,
    /// Level weights w1,…,w5 of the full-body distance (Eq. 7).
    /// Default 1,1,1,1,1 (measured: docs/retrieval.md); with --paper, Eq.
    /// 7's 1,0.8,0.6,0.4,0.2. Example: --weights 1,0.8,0.6,0.4,0.2.
    #[arg(long, value_name = "W1,…,W5", value_parser = LevelWeights::parse)]
    weights: Option<LevelWeights>,
    /// The paper's Eq. 6–7 as written: Eq. 7's level weights
    /// 1,0.8,0.6,0.4,0.2 and the sum without division by the lengths
    /// (--paper-sum), unless --weights says otherwise. Example: --paper.
    #[arg(long, conflicts_with = "normalise")]
    paper: bool,
    /// Match every frame instead of the key-frames.
    #[arg(long)]
    all_frames: bool,
    /// Feature families to compare, with weights, e.g. `--families position`
    /// or `position,velocity:0.5` (default: every family the motions hold,
    /// weight 1).
    #[arg(long, value_name = "LIST")]
    families: Option<FamilySel>,
    /// Take all match parameters from a .params.json written by `elastic
    /// matrix` (instead of the options above), so a query is matched exactly
    /// as the library was, or from a params file written by `tune`.
    /// Example: --params dist-body.csv.params.json.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["threshold_rel", "threshold_abs", "normalise", "paper_sum", "paper", "weights", "all_frames", "families"])]
    params: Option<PathBuf>,
}

impl LibArgs {
    /// The match parameters the options ask for (read by
    /// [`cli::resolve_params`]).
    fn params_source(&self) -> ParamsSource {
        if let Some(p) = &self.params {
            return ParamsSource::File(p.clone(), self.metric);
        }
        let d = MatchParams::default();
        let weights = if self.paper { d.weights } else { LevelWeights([1.0; 5]) };
        ParamsSource::Given(MatchParams {
            metric: self.metric.unwrap_or(d.metric),
            weights: self.weights.unwrap_or(weights),
            threshold: match (self.threshold_abs, self.threshold_rel) {
                (Some(t), _) => Threshold::Absolute(t),
                (None, Some(r)) => Threshold::Relative(r),
                (None, None) => d.threshold,
            },
            normalise: if self.paper_sum || self.paper { false } else { self.normalise || d.normalise },
            frames: if self.all_frames { Frames::All } else { Frames::Keyframes },
            families: self.families.clone().unwrap_or_default(),
        })
    }

    fn files(&self) -> LibFiles {
        LibFiles { motions: self.motions.clone(), keyframes: self.keyframes.clone(), params: self.params.clone() }
    }
}

impl Cmd {
    fn jobs(&self) -> Option<usize> {
        match self {
            Cmd::Matrix { jobs, .. } | Cmd::Query { jobs, .. } => *jobs,
            Cmd::Merge { .. } => None,
        }
    }
}

fn main() -> ExitCode {
    let args = Cli::parse();
    motion_model::cli::set_max_input_mib(args.max_input_mib);
    run("elastic", || {
        motion_model::cli::threads(args.cmd.jobs())?;
        match args.cmd {
            Cmd::Matrix { lib, shard, output, .. } => {
                let (level, params) = cli::resolve_params(lib.level, &lib.params_source())?;
                cli::run_matrix(&lib.files(), level, params, shard, &output).map_err(CliError::from)
            }
            Cmd::Merge { output, shards } => cli::run_merge(&shards, &output).map_err(CliError::from),
            Cmd::Query { lib, query_id, query_motion, query_keyframes, output, .. } => {
                let (level, params) = cli::resolve_params(lib.level, &lib.params_source())?;
                let query = match (query_id, query_motion) {
                    (Some(id), _) => Query::Id(id),
                    (None, Some(motions)) => Query::Motion { motions, keyframes: query_keyframes },
                    (None, None) => return Err(CliError::input("give --query-id or --query-motion")),
                };
                cli::run_query(&lib.files(), level, &params, query, &output).map_err(CliError::from)
            }
        }
    })
}
