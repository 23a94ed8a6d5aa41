//! `keyframe`: motions.jsonl → keyframes.jsonl (paper §4.2). Argument
//! parsing only; the work is in the library ([`keyframe::cli`]).

use clap::{ArgGroup, Parser};
use keyframe::cli::Job;
use keyframe::{KeyframeParams, Method, Scope, Similarity, Threshold};
use motion_model::cli::{self, CliError};
use motion_model::{FamilySel, LevelWeights};
use std::path::PathBuf;
use std::process::ExitCode;

/// Extract key-frames per level (L1…L5) and for the full body from every
/// motion of a motions.jsonl, with adaptive clustering (ACE, paper §4.2) or
/// sequential comparison (CE, §6.1) — or keep frames evenly spaced in time
/// (`--method uniform --rate 10`: ten frames a second on every level).
///
/// Default: every frame at 10 a second, equal level weights (`--method
/// uniform --rate 10 --weights 1,1,1,1,1`: what retrieves best,
/// docs/retrieval.md). `--paper`: the paper's ACE at --relative 3 with
/// Eq. 7's weights 1,0.8,0.6,0.4,0.2; a threshold option (--sim,
/// --distance, --relative) without --method also selects ACE.
///
/// The threshold is a distance D in feature units per level: a frame whose
/// similarity f_d(d) to every cluster centroid (ACE) or to the last
/// key-frame (CE) is below f_d(D) becomes a key-frame. State it one way:
/// --sim (the paper's units), --distance (raw), --relative (a multiple of
/// the median frame-to-frame distance) or --rate (key-frames per second).
/// ACE's default: --relative 3 --scope motion (3 × the median distance
/// covered in 1/30 s, per level; see the crate docs for the measurements).
///
/// Examples:
///   keyframe -o keyframes.jsonl motions.jsonl
///   keyframe --paper -o keyframes.jsonl motions.jsonl
///   keyframe --method ace -o keyframes.jsonl motions.jsonl
///   keyframe --method ce --relative 3 --scope library -o kf.jsonl motions.jsonl
///   keyframe --rate 2.5 --trace trace.csv -o kf.jsonl motions.jsonl
///   keyframe --method uniform --rate 10 -o kf.jsonl motions.jsonl
///   keyframe --params-from library-keyframes.jsonl -o query-kf.jsonl query.jsonl
#[derive(Parser, Debug)]
#[command(name = "keyframe", version, verbatim_doc_comment)]
#[command(group(ArgGroup::new("thr").args(["sim", "distance", "relative", "rate", "params_from", "params"])))]
struct Args {
    /// Largest input file read whole, and longest line of one read line by
    /// line, in MiB (default 1024). Example: --max-input-mib 4096
    #[arg(long, value_name = "MIB")]
    max_input_mib: Option<u64>,

    /// Extractor: `ace` (clusters; a later cycle of a periodic motion adds
    /// no key-frames), `ce` (compare with the last key-frame) or `uniform`
    /// (exactly --rate frames a second, evenly spaced; the default, at 10
    /// a second). Example: --method ce
    #[arg(long, value_enum, conflicts_with = "params_from")]
    method: Option<Method>,

    /// The paper's key-framing (§4.2): ACE at --relative 3 with Eq. 7's
    /// level weights 1,0.8,0.6,0.4,0.2, unless other options say otherwise.
    /// Example: --paper
    #[arg(long, conflicts_with_all = ["params_from", "params"])]
    paper: bool,

    /// Similarity threshold in the paper's units (Fig. 5 uses 0.033 and
    /// 0.025); same on every level. Example: --sim 0.033
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    sim: Option<f64>,

    /// Raw distance threshold in feature units; same on every level.
    /// Example: --distance 0.25
    #[arg(long, value_name = "D", allow_negative_numbers = true)]
    distance: Option<f64>,

    /// Threshold = FACTOR × the median frame-to-frame distance, per level
    /// and for the body (see --scope, --step). Default 3. Example: --relative 2
    #[arg(long, value_name = "FACTOR", allow_negative_numbers = true)]
    relative: Option<f64>,

    /// The step --relative is measured in: the median distance the motion
    /// covers in this many seconds (a lag of round(SECONDS × fps) frames, at
    /// least 1), so takes at different frame rates get the same threshold.
    /// Default 1/30 s (one frame at 30 fps). Example: --step 0.1
    #[arg(long, value_name = "SECONDS", requires = "relative", allow_negative_numbers = true)]
    step: Option<f64>,

    /// Aim at this many key-frames per second of motion, per level (see
    /// --scope); the threshold is found by bisection. With --method uniform,
    /// exactly this many a second (above a motion's frame rate: every
    /// frame). At most 1e6. Example: --rate 2.5
    #[arg(long, value_name = "PER_S", allow_negative_numbers = true)]
    rate: Option<f64>,

    /// What --relative and --rate measure on: `motion` (each motion on its
    /// own; a query is later treated the same way) or `library` (one
    /// threshold per level for all input motions, recorded so queries reuse
    /// it). Example: --scope library
    #[arg(long, value_enum, default_value = "motion", conflicts_with = "params_from")]
    scope: Scope,

    /// The decreasing function f_d of Eq. 3: `reciprocal` (1/d, the paper's)
    /// or `neg-exp` (exp(−d)). Same key-frames either way at the matching
    /// threshold; only the trace's numbers change. Example: --similarity neg-exp
    #[arg(long, value_enum, default_value = "reciprocal", conflicts_with = "params_from")]
    similarity: SimArg,

    /// Level weights of the full-body distance, five numbers for L1…L5
    /// (default 1,1,1,1,1; with --paper, Eq. 7's 1,0.8,0.6,0.4,0.2).
    /// Example: --weights 1,0.8,0.6,0.4,0.2
    #[arg(long, value_name = "W1,..,W5", value_parser = LevelWeights::parse, conflicts_with = "params_from")]
    weights: Option<LevelWeights>,

    /// Feature families the key-frames are chosen on, with weights, e.g.
    /// `--families position` or `position,velocity:0.5` (default: every
    /// family the motions hold, weight 1).
    #[arg(long, value_name = "LIST", conflicts_with = "params_from")]
    families: Option<FamilySel>,

    /// Take the parameters from a params file written by `tune` (its
    /// `keyframe` section). Example: --params params.json
    #[arg(long, value_name = "PARAMS_JSON", conflicts_with_all = ["method", "params_from", "families", "weights", "scope", "similarity"])]
    params: Option<PathBuf>,

    /// Reuse the parameters recorded in the first line of a keyframes.jsonl
    /// (method, thresholds, weights), e.g. to key-frame a query exactly as
    /// its library was. Excludes the other threshold options.
    /// Example: --params-from library/keyframes.jsonl
    #[arg(long, value_name = "KEYFRAMES_JSONL")]
    params_from: Option<PathBuf>,

    /// Also write a per-frame CSV (id, level, frame, maxsim or sim,
    /// threshold, keyframe, cluster): the data of the paper's Fig. 3.
    /// Example: --trace trace.csv
    #[arg(long, value_name = "CSV")]
    trace: Option<PathBuf>,

    /// Output keyframes.jsonl (`-` for stdout). Example: -o keyframes.jsonl
    #[arg(short, long, value_name = "FILE")]
    output: PathBuf,

    /// Input motions.jsonl (`-` for stdin). Example: motions.jsonl
    #[arg(value_name = "MOTIONS_JSONL")]
    input: PathBuf,
}

/// Frames a second of the default, uniform key-framing (docs/retrieval.md:
/// 5 is as good on the real sets, 10 keeps fast actions from aliasing).
const DEFAULT_RATE: f64 = 10.0;

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum SimArg {
    Reciprocal,
    NegExp,
}

fn main() -> ExitCode {
    cli::run("keyframe", || {
        let args = Args::try_parse().map_err(|e| {
            if matches!(e.kind(), clap::error::ErrorKind::DisplayHelp | clap::error::ErrorKind::DisplayVersion) {
                let _ = e.print();
                std::process::exit(0);
            }
            CliError::input(e.to_string().trim_end().trim_start_matches("error: "))
        })?;
        motion_model::cli::set_max_input_mib(args.max_input_mib);
        motion_model::cli::threads(None)?;
        body(args)
    })
}

fn request(args: &Args) -> Result<KeyframeParams, CliError> {
    if let Some(path) = &args.params_from {
        return Ok(keyframe::cli::params_from(path)?);
    }
    if let Some(path) = &args.params {
        return Ok(keyframe::cli::params_file(path)?);
    }
    let method = args.method.unwrap_or(
        if args.paper || args.sim.is_some() || args.distance.is_some() || args.relative.is_some() {
            Method::Ace
        } else {
            Method::Uniform
        },
    );
    let threshold = if let Some(value) = args.sim {
        Threshold::Sim { value }
    } else if let Some(value) = args.distance {
        Threshold::Distance { value }
    } else if let Some(factor) = args.relative {
        Threshold::Relative { factor, scope: args.scope, step_s: args.step.unwrap_or(keyframe::DEFAULT_STEP_S) }
    } else if let Some(per_second) = args.rate {
        Threshold::Rate { per_second, scope: args.scope }
    } else if method == Method::Uniform {
        Threshold::Rate { per_second: DEFAULT_RATE, scope: args.scope }
    } else {
        match keyframe::DEFAULT_THRESHOLD {
            Threshold::Relative { factor, step_s, .. } => Threshold::Relative { factor, scope: args.scope, step_s },
            t => t,
        }
    };
    let paper_or_equal = if args.paper { LevelWeights::default() } else { LevelWeights([1.0; 5]) };
    Ok(KeyframeParams {
        method,
        similarity: match args.similarity {
            SimArg::Reciprocal => Similarity::Reciprocal,
            SimArg::NegExp => Similarity::NegExp,
        },
        threshold,
        distances: Default::default(),
        weights: args.weights.unwrap_or(paper_or_equal),
        families: args.families.clone().unwrap_or_default(),
    })
}

fn body(args: Args) -> Result<(), CliError> {
    let request = request(&args)?;
    // At most one of them: clap refuses both.
    let params = args.params_from.or(args.params);
    let job = Job { input: args.input, output: args.output, trace: args.trace, params };
    let (params, results) = keyframe::cli::run(request, &job)?;
    eprintln!("{}", keyframe::cli::summary(&params, &results));
    Ok(())
}
