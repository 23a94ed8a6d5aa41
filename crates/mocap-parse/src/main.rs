//! `mocap-parse`: mocap files in, `motions.jsonl` (or FK positions) out.
//! Argument parsing only; the work is in the library.

use clap::Parser;
use mocap_parse::cli::{run_motions, run_positions, MotionsJob, OnError};
use mocap_parse::features::{DEFAULT_HEADING_SMOOTHING_S, DEFAULT_VELOCITY_SMOOTHING_S};
use mocap_parse::{Family, FeatureOptions, Mapping, ParseOptions, UpAxis};
use motion_model::cli::{run, CliError};
use std::path::PathBuf;
use std::process::ExitCode;

/// Parse BVH and ASF/AMC motion capture into the canonical motion model.
///
/// Each input file is mapped onto the 16 canonical joints of Liu et al.
/// (2003) and written as one line of motions.jsonl: per-frame features for
/// levels L1 (the root) to L5 (the hands), in the feature families asked
/// for (default: joint positions, the root's trajectory, the shape of the
/// movement and whether a foot is planted; --paper: the paper's rotation
/// vectors).
///
/// Examples:
///
///   mocap-parse --labels data/labels.csv -o motions.jsonl data/
///
///   mocap-parse --mapping skeletons.json --on-error skip -o motions.jsonl mixed/
///
///   cat walk.bvh | mocap-parse -o - -
///
///   mocap-parse --fps 120 --asf 02.asf -o - 02_01.amc 02_02.amc
///
///   mocap-parse --features position,velocity -o motions.jsonl data/
///
///   mocap-parse --positions -o positions.csv walk.bvh
#[derive(Parser, Debug)]
#[command(name = "mocap-parse", version, verbatim_doc_comment)]
struct Args {
    /// Input .bvh and .amc files, or folders searched recursively in sorted
    /// order (extensions in any case); `-` reads one clip from stdin (BVH,
    /// or AMC with --asf). Outputs keep the input order.
    #[arg(required = true, value_name = "INPUT")]
    inputs: Vec<PathBuf>,

    /// Output file; `-` writes to stdout. Written atomically: a failed run
    /// leaves no file behind; a missing folder is created.
    #[arg(short, long, value_name = "FILE")]
    output: PathBuf,

    /// Labels CSV with `file` and `label` columns (others allowed), e.g.
    /// `--labels data/labels.csv`. `file` is the mocap file's name. Labels
    /// for files not among the inputs, and inputs without a label, are
    /// reported as warnings on stderr.
    #[arg(long, value_name = "CSV")]
    labels: Option<PathBuf>,

    /// ASF skeleton for every AMC input, e.g. `--asf 02.asf` (default: by
    /// naming convention beside each AMC: `02_01.amc` → `02.asf`,
    /// `HDM_bd_….amc` → `HDM_bd.asf`).
    #[arg(long, value_name = "ASF")]
    asf: Option<PathBuf>,

    /// Frame rate in frames per second, e.g. `--fps 120`. AMC files carry
    /// none (default 120); for BVH it overrides the file's Frame Time.
    #[arg(long, value_name = "FPS")]
    fps: Option<f64>,

    /// Up axis of the files, `y` or `z` (default: detected per file from
    /// the direction from the feet to the head).
    #[arg(long, value_name = "AXIS", value_parser = parse_up)]
    up: Option<UpAxis>,

    /// JSON mapping from canonical to source joint names, overriding the
    /// built-in tables, e.g. `--mapping map.json` holding
    /// `{"Root": "Hips", "LHip": "LeftUpLeg", "Chest": "Spine2"}`; joints it
    /// leaves out come from the tables. For a folder of several skeletons,
    /// name one table per skeleton: `{"robot": {"Root": "base", …},
    /// "puppet": {…}}`; each file takes the table whose joint names it has.
    #[arg(long, value_name = "JSON")]
    mapping: Option<PathBuf>,

    /// Feature families to compute, side by side, e.g. `--features
    /// position,velocity` (rotation, position, velocity, direction,
    /// trajectory, shape, support, world; see the mocap-parse crate docs).
    /// Default: position,trajectory,shape,support (measured best,
    /// docs/retrieval.md).
    #[arg(long, value_name = "LIST", value_delimiter = ',', conflicts_with = "paper")]
    features: Vec<Family>,

    /// The paper's description (§3): the rotation family alone, as
    /// `--features rotation`.
    #[arg(long)]
    paper: bool,

    /// σ of the Gaussian smoothing the heading, seconds, e.g.
    /// `--heading-smoothing 1` (default 2; heading-frame families only).
    #[arg(long, value_name = "S", default_value_t = DEFAULT_HEADING_SMOOTHING_S)]
    heading_smoothing: f64,

    /// σ of the Gaussian smoothing the root velocity and averaging the
    /// support family over a stride, seconds (default 0.5).
    #[arg(long, value_name = "S", default_value_t = DEFAULT_VELOCITY_SMOOTHING_S)]
    velocity_smoothing: f64,

    /// What to do with an input that cannot be used: `skip-unmapped` (the
    /// default: skip and report files whose skeleton does not map, then exit
    /// 1; stop at a broken file), `fail` (stop at either, exit 2, nothing
    /// written) or `skip` (skip and report both, exit 0).
    /// Example: --on-error skip
    #[arg(long, value_name = "WHAT", default_value = "skip-unmapped", value_parser = |s: &str| s.parse::<OnError>())]
    on_error: OnError,

    /// Largest input file read whole, in MiB (default 1024); it also bounds
    /// a clip's frames × joints to one per 16 bytes of it (2^26 by
    /// default). Example: --max-input-mib 4096
    #[arg(long, value_name = "MIB")]
    max_input_mib: Option<u64>,

    /// Number of parsing threads, at most 1024, e.g. `-j 4` (0, the default: all cores). The
    /// output bytes do not depend on it.
    #[arg(short = 'j', long = "jobs", value_name = "N", value_parser = motion_model::cli::parse_jobs)]
    jobs: Option<usize>,

    /// Instead of motions, write the forward-kinematics world positions of
    /// every source joint of one FILE as CSV `frame,joint,x,y,z` (file units
    /// and axes), e.g. `mocap-parse --positions -o positions.csv walk.bvh`.
    #[arg(long)]
    positions: bool,
}

fn parse_up(s: &str) -> Result<UpAxis, String> {
    s.parse()
}

fn feature_options(args: &Args) -> Result<FeatureOptions, CliError> {
    let mut f = match (args.paper, args.features.is_empty()) {
        (true, _) => FeatureOptions::paper(),
        (false, true) => FeatureOptions::default(),
        (false, false) => FeatureOptions::with(args.features.clone()),
    };
    f.heading_smoothing_s = args.heading_smoothing;
    f.velocity_smoothing_s = args.velocity_smoothing;
    f.validate().map_err(CliError::input)?;
    Ok(f)
}

fn main() -> ExitCode {
    run("mocap-parse", || {
        let args = Args::parse();
        motion_model::cli::set_max_input_mib(args.max_input_mib);
        motion_model::cli::threads(args.jobs)?;
        let stdin_uses = args.inputs.iter().chain(&args.labels).chain(&args.asf).chain(&args.mapping);
        if stdin_uses.filter(|p| motion_model::io::is_stdio(p)).count() > 1 {
            return Err(CliError::input("only one input can be `-` (stdin)"));
        }
        let mapping = match &args.mapping {
            Some(p) => Some(Mapping::from_file(p).map_err(CliError::from)?),
            None => None,
        };
        let features = feature_options(&args)?;
        let opts = ParseOptions { asf: args.asf, fps: args.fps, up: args.up, mapping, features };
        if args.positions {
            if args.inputs.len() != 1 || args.labels.is_some() {
                return Err(CliError::input("--positions takes exactly one FILE and no --labels"));
            }
            return run_positions(&args.inputs[0], &opts, &args.output).map_err(CliError::from);
        }
        let job =
            MotionsJob { inputs: args.inputs, output: args.output, labels: args.labels, opts, on_error: args.on_error };
        let report = run_motions(&job).map_err(CliError::from)?;
        for w in &report.warnings {
            motion_model::cli::warn("mocap-parse", w);
        }
        let skipped = report.skipped_summary(&job.output);
        match job.on_error {
            _ if skipped.is_empty() => Ok(()),
            OnError::Skip => {
                motion_model::cli::warn("mocap-parse", &skipped);
                Ok(())
            }
            _ => Err(CliError::runtime(skipped)),
        }
    })
}
