//! The arguments of `retrieve find` and `retrieve find-merge` (parsing only;
//! the work is in [`retrieve::find`]).

use clap::Args;
use motion_model::cli::CliError;
use motion_model::{FamilySel, LevelWeights};
use retrieve::find::{FindQuery, FindRequest};
use retrieve::query::Format;
use std::path::PathBuf;
use subseq::{FindOptions, SearchParams};

#[derive(Args, Clone)]
pub struct FindSource {
    #[command(flatten)]
    query: crate::QuerySource,
    /// A key-pose sketch: JSON of canonical joint positions (docs/formats.md, "Sketches") or a BVH/AMC of a few frames, one pose each. Example: --sketch sketches/crouch-jump.json
    #[arg(long, value_name = "sketch.json", group = "query_source")]
    sketch: Option<PathBuf>,
}

#[derive(Args)]
pub struct FindArgs {
    /// The library: motions.jsonl as mocap-parse writes it, motions of any length. Example: --motions out/takes.jsonl
    #[arg(long, value_name = "motions.jsonl")]
    motions: PathBuf,
    #[command(flatten)]
    source: FindSource,
    /// With --id: only frames START..=END of that motion (0-based, inclusive, as find's output). Example: --frames 120:480
    #[arg(long, value_name = "START:END", requires = "id", value_parser = parse_frames)]
    frames: Option<(usize, usize)>,
    /// Segments returned over the whole library, best first. Example: --top 20
    #[arg(long, default_value_t = 10, value_parser = motion_model::cli::parse_count)]
    top: usize,
    /// At most this many segments from one take (default: --top). Example: --per-take 1
    #[arg(long)]
    per_take: Option<usize>,
    /// Frames per second both sides are compared at (the library is subsampled; `native` keeps the query's own rate). Example: --rate 30
    #[arg(long, default_value = "10", value_parser = parse_rate)]
    rate: RateArg,
    /// Largest speed ratio S between a segment and the query: segments are m/S … m·S frames long. Example: --speed 1.5
    #[arg(long, default_value_t = subseq::search::DEFAULT_SPEED)]
    speed: f64,
    /// Sakoe–Chiba band radius as a share of the window length. Example: --band 0.2
    #[arg(long, default_value_t = subseq::search::DEFAULT_BAND)]
    band: f64,
    /// Level weights w1,…,w5 of the frame distance (Eq. 7; default 1,1,1,1,1 as the default pipeline's elastic; a sketch's own weights win). Example: --weights 1,0.8,0.6,0.4,0.2
    #[arg(long, value_parser = LevelWeights::parse)]
    weights: Option<LevelWeights>,
    /// Feature families compared, with weights (default: every family the motions hold, as elastic). Example: --families position
    #[arg(long, value_name = "NAME[:W],…")]
    families: Option<FamilySel>,
    /// Compute every window's full DTW, without lower bounds (the reference; slow).
    #[arg(long)]
    exhaustive: bool,
    /// Grow each segment while a neighbouring window of its length matches within (1 + T) times its first window's distance (docs/find.md; off by default). Example: --grow 0.25
    #[arg(long, value_name = "T")]
    grow: Option<f64>,
    /// Rank segments by the elastic match of their frames to the query (the default pipeline's whole-clip distance), not by their window's distance (docs/find.md).
    #[arg(long)]
    rerank: bool,
    /// Windows searched per segment returned: the candidates --grow and --rerank choose among. Example: --refine-pool 2
    #[arg(long, value_name = "N", default_value_t = 1)]
    refine_pool: usize,
    /// Re-rank the best R segments by diffusion on a graph of their elastic matches to each other (docs/find.md; clip queries). It needs every take's segments at once, so a --shard must turn it off; 0: the search's own order. Example: --diffuse 0
    #[arg(long, value_name = "R", default_value_t = subseq::refine::DIFFUSE)]
    diffuse: usize,
    /// Search only shard I of N of the takes (0-based, contiguous blocks); join the shards with find-merge. Example: --shard 0/4
    #[arg(long, value_name = "I/N")]
    shard: Option<elastic::shard::Shard>,
    #[command(flatten)]
    parse: crate::ParseArgs,
    /// csv (header rank,id,label,start_frame,end_frame,start_s,end_s,distance,window_distance,speed,take,format_version) or jsonl.
    #[arg(long, value_enum, default_value = "csv")]
    format: crate::FormatArg,
    /// The cascade's counts (windows, pruned per stage) as JSON. Example: --stats out/find-stats.json
    #[arg(long, value_name = "FILE")]
    stats: Option<PathBuf>,
    /// Stick figures (SVG) of the query or sketch and of every segment whose motion records a source file, at the sketch's poses or frames spread over the segment. Example: --svg out/kick.svg
    #[arg(long, value_name = "FILE")]
    svg: Option<PathBuf>,
    /// Output file, `-` for stdout. Example: -o hits.csv
    #[arg(short, long, default_value = "-", value_name = "FILE")]
    output: PathBuf,
}

#[derive(Args)]
pub struct FindMergeArgs {
    /// Shard outputs of `retrieve find --format jsonl --shard I/N`. Example: shard-0.jsonl shard-1.jsonl
    #[arg(required = true, value_name = "SHARD")]
    inputs: Vec<PathBuf>,
    /// Segments kept (give the shards' --top). Example: --top 20
    #[arg(long, default_value_t = 10, value_parser = motion_model::cli::parse_count)]
    top: usize,
    #[arg(long, value_enum, default_value = "csv")]
    format: crate::FormatArg,
    /// Output file, `-` for stdout.
    #[arg(short, long, default_value = "-", value_name = "FILE")]
    output: PathBuf,
}

#[derive(Clone, Copy)]
pub enum RateArg {
    Native,
    Hz(f64),
}

fn parse_rate(s: &str) -> Result<RateArg, String> {
    if s.eq_ignore_ascii_case("native") {
        return Ok(RateArg::Native);
    }
    match s.parse::<f64>() {
        Ok(r) if r.is_finite() && r > 0.0 => Ok(RateArg::Hz(r)),
        _ => Err(format!("expected frames per second or 'native', got '{s}'")),
    }
}

fn parse_frames(s: &str) -> Result<(usize, usize), String> {
    let bad = || format!("expected START:END (0-based frames, inclusive), got '{s}'");
    let (a, b) = s.split_once(':').ok_or_else(bad)?;
    Ok((a.trim().parse().map_err(|_| bad())?, b.trim().parse().map_err(|_| bad())?))
}

pub fn cmd_find(a: FindArgs) -> Result<(), CliError> {
    let (q, sketch) = (a.source.query, a.source.sketch);
    let query = match (q.file, q.id, q.motion, sketch) {
        (Some(f), ..) => FindQuery::File(f),
        (_, Some(id), ..) => FindQuery::Id { id, frames: a.frames },
        (_, _, Some(m), _) => FindQuery::Motion(m),
        (.., Some(k)) => FindQuery::Sketch(k),
        _ => return Err(CliError::input("give a query: FILE, --id, --motion or --sketch")),
    };
    let diffuse = a.diffuse;
    if diffuse > 0 && a.shard.is_some() && !matches!(query, FindQuery::Sketch(_)) {
        return Err(CliError::input(format!(
            "--shard: the diffusion (--diffuse {diffuse}, the default) re-ranks the whole library's best segments, \
             which a shard does not see; give --diffuse 0 to every shard (merged, they equal one search with --diffuse 0)"
        )));
    }
    let opts = FindOptions {
        rate: match a.rate {
            RateArg::Native => None,
            RateArg::Hz(r) => Some(r),
        },
        families: a.families.unwrap_or_default(),
        weights: a.weights.unwrap_or(subseq::find::DEFAULT_WEIGHTS),
        search: SearchParams {
            top: a.top,
            per_take: a.per_take.unwrap_or(a.top),
            speed: a.speed,
            band: a.band,
            exhaustive: a.exhaustive,
            refine: subseq::Refine { grow: a.grow, rerank: a.rerank, pool: a.refine_pool, diffuse },
        },
    };
    let req = FindRequest {
        motions: a.motions,
        query,
        parse: crate::parse_spec(a.parse),
        opts,
        shard: a.shard,
        format: a.format.into(),
        output: a.output,
        stats: a.stats,
        svg: a.svg,
    };
    Ok(retrieve::find::run(&req)?)
}

pub fn cmd_find_merge(a: FindMergeArgs) -> Result<(), CliError> {
    Ok(retrieve::find::run_merge(&a.inputs, a.top, a.format.into(), &a.output)?)
}

impl From<crate::FormatArg> for Format {
    fn from(f: crate::FormatArg) -> Format {
        match f {
            crate::FormatArg::Csv => Format::Csv,
            crate::FormatArg::Jsonl => Format::Jsonl,
        }
    }
}
