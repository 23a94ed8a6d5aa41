//! `mocap-synth`: writes the synthetic labelled BVH library (see
//! the `mocap_synth` library).

use clap::Parser;
use mocap_synth::{self as synth, SynthClass, SynthOptions};
use motion_model::cli::{self, CliError};
use std::path::PathBuf;
use std::process::ExitCode;

/// Generate a synthetic labelled motion library: one BVH file per clip
/// (CMU-style skeleton, Y up, centimetres) in eight classes (walk, run,
/// walk-back, turn, jump, squat, wave, kick), each clip varied in speed,
/// amplitude, style, heading, start position, body size, length and noise,
/// plus labels.csv (file,label,style). The same options always give the
/// same bytes.
///
/// Example: mocap-synth --seed 7 --per-class 10 -o out/library
#[derive(Parser, Debug)]
#[command(name = "mocap-synth", version, verbatim_doc_comment)]
struct Args {
    /// Master seed; each clip derives its own stream from (seed, class, index).
    #[arg(long, default_value_t = SynthOptions::default().seed)]
    seed: u64,
    /// Clips per class.
    #[arg(long, default_value_t = SynthOptions::default().per_class)]
    per_class: usize,
    /// Frame rate of the written BVH files (1 to 1000).
    #[arg(long, default_value_t = SynthOptions::default().fps)]
    fps: f64,
    /// Shortest clip in seconds (at least 0.5).
    #[arg(long, default_value_t = SynthOptions::default().min_seconds)]
    min_seconds: f64,
    /// Longest clip in seconds (jumps are cut to whole jumps).
    #[arg(long, default_value_t = SynthOptions::default().max_seconds)]
    max_seconds: f64,
    /// Scale of the per-joint noise in degrees, 0 to 10 (0: clean clips).
    #[arg(long, default_value_t = SynthOptions::default().noise_deg)]
    noise: f64,
    /// Only these classes, comma-separated (e.g. walk,run,kick).
    #[arg(long, value_delimiter = ',')]
    classes: Vec<String>,
    /// Output folder, created if missing. Files of the same names are
    /// replaced and older synth_*.bvh files not in this library removed;
    /// nothing else there is touched.
    #[arg(short, long)]
    output: PathBuf,
}

fn main() -> ExitCode {
    // clap exits 2 on a usage error and 0 for --help, as docs/formats.md says.
    let args = Args::parse();
    cli::run("mocap-synth", || {
        cli::threads(None)?;
        if motion_model::io::is_stdio(&args.output) {
            return Err(CliError::input(
                "-o names a folder (one BVH file per clip and labels.csv), so it cannot be - (stdout)",
            ));
        }
        let classes = SynthClass::parse_list(&args.classes).map_err(CliError::input)?;
        let opts = SynthOptions {
            seed: args.seed,
            per_class: args.per_class,
            fps: args.fps,
            min_seconds: args.min_seconds,
            max_seconds: args.max_seconds,
            noise_deg: args.noise,
            classes,
        };
        let total = opts.per_class * opts.classes.len();
        let pb = motion_model::progress::bar(total as u64, "synthesise");
        let started = std::time::Instant::now();
        let clips = synth::generate_with(&args.output, &opts, |_| pb.inc(1))
            .map_err(|e| CliError { code: motion_model::io_exit_code(&e), msg: e.to_string() })?;
        pb.finish_and_clear();
        eprintln!("mocap-synth: {}", synth::summary(&clips, &opts, &args.output, started.elapsed().as_secs_f64()));
        Ok(())
    })
}
