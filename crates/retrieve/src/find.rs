//! `retrieve find`: a motion inside long takes, or a few key poses, from
//! files to files. The search is the `subseq` crate's; this module reads the
//! library and the query, runs it, and writes the segments
//! (`docs/formats.md`, "Segments").
//!
//! A query by `--id` is a library motion (optionally only `--frames A:B` of
//! it, inclusive); its own frames are left out of the results, as
//! `retrieve query --id` leaves the query out.

use crate::cli::ParseSpec;
use crate::query::Format;
use crate::render::{self, FigureRow, Pose, RenderOptions};
use crate::{Result, RetrieveError};
use elastic::shard::Shard;
use motion_model::io::Output;
use motion_model::{ExitCode, Motion};
use std::io::Write;
use std::ops::Range;
use std::path::{Path, PathBuf};
use subseq::{FindOptions, Library, Purpose, Segment, Stats};

/// Where the query comes from.
#[derive(Clone, Debug)]
pub enum FindQuery {
    /// A mocap file (BVH, AMC).
    File(PathBuf),
    /// A library motion, all of it or frames `A..=B`.
    Id { id: String, frames: Option<(usize, usize)> },
    /// The first motion of a motions.jsonl file.
    Motion(PathBuf),
    /// A key-pose sketch (JSON, or a few-frame BVH/AMC).
    Sketch(PathBuf),
}

/// Everything `retrieve find` was asked.
#[derive(Clone, Debug)]
pub struct FindRequest {
    pub motions: PathBuf,
    pub query: FindQuery,
    pub parse: ParseSpec,
    pub opts: FindOptions,
    pub shard: Option<Shard>,
    pub format: Format,
    pub output: PathBuf,
    /// The cascade's counts as JSON.
    pub stats: Option<PathBuf>,
    /// Stick figures of the query and the segments (SVG).
    pub svg: Option<PathBuf>,
}

/// Reads a library: every motion validated, one feature spec throughout.
pub fn load_library(path: &Path) -> Result<Vec<Motion>> {
    let mut out: Vec<Motion> = Vec::new();
    let mut checks = motion_model::LibraryCheck::default();
    motion_model::io::for_each_jsonl(path, |line, m: Motion| {
        checks.check(line, &m)?;
        out.push(m);
        Ok(())
    })?;
    if out.is_empty() {
        return Err(motion_model::Error::format(path, 0, "no motions").into());
    }
    Ok(out)
}

/// A query or sketch whose features differ from the library's, named.
fn check_spec(m: &Motion, library: &[Motion], source: &Path) -> Result<()> {
    let (q, l) = (m.spec(), library[0].spec());
    if q != l {
        return Err(RetrieveError::Input(format!(
            "{}: the query holds features {q}, the library {l} (parse both alike)",
            source.display()
        )));
    }
    Ok(())
}

/// Runs `retrieve find`.
pub fn run(req: &FindRequest) -> Result<()> {
    req.opts.search.validate().map_err(RetrieveError::Input)?;
    if let Some(r) = req.opts.rate {
        if !(r.is_finite() && r > 0.0) {
            return Err(RetrieveError::Input(format!(
                "--rate must be a positive number of frames per second, got {r}"
            )));
        }
    }
    let query = match &req.query {
        FindQuery::File(p) | FindQuery::Motion(p) | FindQuery::Sketch(p) => Some(p),
        FindQuery::Id { .. } => None,
    };
    let read = [&req.motions].into_iter().chain(query).map(PathBuf::as_path).chain(req.parse.paths());
    let written = [&req.output].into_iter().chain(&req.stats).chain(&req.svg).map(PathBuf::as_path);
    motion_model::io::check_outputs(read, written)?;
    crate::cli::named_files_exist(query.into_iter().map(PathBuf::as_path).chain(req.parse.paths()))?;
    let library = load_library(&req.motions)?;
    let takes: Vec<usize> = match req.shard {
        Some(s) => s.rows(library.len()).collect(),
        None => (0..library.len()).collect(),
    };
    // Queries and sketches are described as the library was.
    let features = mocap_parse::FeatureOptions::from_spec(&library[0].spec())
        .map_err(|e| RetrieveError::Input(format!("{}: {e}", req.motions.display())))?;
    let parse = mocap_parse::ParseOptions { features, ..req.parse.options()? };
    let (segments, stats, query_row) = match &req.query {
        FindQuery::Sketch(path) => search_sketch(req, path, &library, &takes, &parse)?,
        q => search_clip(req, q, &library, &takes, &parse)?,
    };
    // Every output is written before any is put in place: a failure on
    // one (a bad --stats path) leaves none of them.
    let mut outputs = Vec::new();
    if let Some(p) = &req.svg {
        outputs.push(picture(p, query_row, &segments, &library)?);
    }
    outputs.push(segments_written(&req.output, &segments, req.format)?);
    if let Some(st) = stats {
        eprintln!("{}", stats_line(&st));
        if let Some(p) = &req.stats {
            outputs.push(motion_model::io::json_written(p, &st)?);
        }
    }
    Ok(motion_model::io::commit_all(outputs)?)
}

/// Segments, the cascade's counts (clip queries only) and the query's row
/// of the picture (when there is one to draw).
type Searched = (Vec<Segment>, Option<Stats>, Option<FigureRow>);

fn bad_layout(req: &FindRequest) -> impl Fn(String) -> RetrieveError + '_ {
    |e| RetrieveError::Input(format!("{}: {e}", req.motions.display()))
}

fn search_sketch(
    req: &FindRequest,
    path: &Path,
    library: &[Motion],
    takes: &[usize],
    parse: &mocap_parse::ParseOptions,
) -> Result<Searched> {
    let o = &req.opts;
    let sketch = subseq::read_sketch(path, parse)
        .map_err(|e| RetrieveError::Stage { code: e.exit_code(), msg: e.to_string() })?;
    check_spec(&sketch.poses, library, path)?;
    let weights = sketch.weights.unwrap_or(o.weights);
    let lib = Library::new(library, &o.families, &weights, Purpose::Poses, o.rate).map_err(bad_layout(req))?;
    let row = FigureRow {
        title: format!("sketch: {}", sketch.name),
        keyframes: (0..sketch.positions.len()).collect(),
        frames: sketch.positions.clone(),
    };
    Ok((subseq::find_sketch(&sketch, &lib, takes, o), None, Some(row)))
}

fn search_clip(
    req: &FindRequest,
    q: &FindQuery,
    library: &[Motion],
    takes: &[usize],
    parse: &mocap_parse::ParseOptions,
) -> Result<Searched> {
    let o = &req.opts;
    let (query, within, exclude) = resolve(q, library, parse)?;
    let rate = o.rate.or(Some(query.fps));
    let lib = Library::new(library, &o.families, &o.weights, Purpose::Clip, rate).map_err(bad_layout(req))?;
    let (segs, stats) = subseq::find(&query, within.clone(), &lib, takes, rate, &o.search, exclude);
    let frames = match (&req.svg, q) {
        (None, _) => None,
        (Some(_), FindQuery::File(file)) => Some(crate::cli::positions(None, file, parse)?),
        (Some(_), _) => drawable(&query)?,
    };
    let row = frames.map(|frames| {
        let span = within.unwrap_or(0..query.frames);
        FigureRow { title: format!("query: {}", query.id), keyframes: spread(span.start, span.end - 1), frames }
    });
    Ok((segs, Some(stats), row))
}

type Resolved = (Motion, Option<Range<usize>>, Option<(usize, Range<usize>)>);

fn resolve(q: &FindQuery, library: &[Motion], parse: &mocap_parse::ParseOptions) -> Result<Resolved> {
    match q {
        FindQuery::File(path) => {
            let m = mocap_parse::parse_motion(path, parse)?;
            // As `query` and mocap-parse do: a motion parsed is not yet one
            // every stage accepts (features bounded, fps in range).
            m.validate().map_err(|e| RetrieveError::Input(format!("{}: {e}", path.display())))?;
            check_spec(&m, library, path)?;
            Ok((m, None, None))
        }
        FindQuery::Motion(path) => {
            let m: Motion = motion_model::io::read_first_jsonl(path, |m: &Motion| m.validate())?
                .ok_or_else(|| motion_model::Error::format(path, 0, "no motion"))?;
            check_spec(&m, library, path)?;
            Ok((m, None, None))
        }
        FindQuery::Id { id, frames } => {
            let i = library
                .iter()
                .position(|m| &m.id == id)
                .ok_or_else(|| RetrieveError::Input(format!("no motion '{id}' in the library")))?;
            let m = &library[i];
            let range = match *frames {
                Some((a, b)) if a <= b && b < m.frames => a..b + 1,
                Some((a, b)) => {
                    return Err(RetrieveError::Input(format!(
                        "--frames {a}:{b} is not a range within the {} frames of '{id}'",
                        m.frames
                    )))
                }
                None => 0..m.frames,
            };
            Ok((m.clone(), Some(range.clone()), Some((i, range))))
        }
        FindQuery::Sketch(_) => unreachable!("sketches are matched by find_sketch"),
    }
}

/// Frames drawn of a segment or query without key poses.
const FIGURES: usize = 6;

/// `FIGURES` frames evenly spread over `first ..= last`.
fn spread(first: usize, last: usize) -> Vec<usize> {
    let mut v: Vec<usize> = (0..FIGURES)
        .map(|k| first + ((last - first) as f64 * k as f64 / (FIGURES - 1) as f64).round() as usize)
        .collect();
    v.dedup();
    v
}

/// The frames of a motion parsed again from its source file; `None` (with
/// a note) for one that has none, such as a take joined from clips.
fn drawable(m: &Motion) -> Result<Option<Vec<Pose>>> {
    if m.source.is_none() {
        eprintln!("find: '{}' records no source file, so it is not drawn", motion_model::clipped(&m.id));
        return Ok(None);
    }
    crate::cli::motion_positions(m, None).map(Some)
}

/// The query (or sketch) and every drawable segment as stick figures at
/// the segment's key poses (or frames spread over it), one row each,
/// written but not committed.
fn picture(path: &Path, query: Option<FigureRow>, segs: &[Segment], library: &[Motion]) -> Result<Output> {
    let mut rows: Vec<FigureRow> = query.into_iter().collect();
    let mut cache: std::collections::HashMap<usize, Option<Vec<Pose>>> = Default::default();
    for s in segs {
        if let std::collections::hash_map::Entry::Vacant(e) = cache.entry(s.take) {
            e.insert(drawable(&library[s.take])?);
        }
        let Some(frames) = &cache[&s.take] else { continue };
        let keyframes = if s.keyframes.is_empty() { spread(s.start_frame, s.end_frame) } else { s.keyframes.clone() };
        let title = format!(
            "{}. {} — distance {:.3} ({}, frames {}–{})",
            s.rank,
            s.label.as_deref().unwrap_or("unlabelled"),
            s.distance,
            s.id,
            s.start_frame,
            s.end_frame
        );
        rows.push(FigureRow { title, frames: frames.clone(), keyframes });
    }
    let svg = render::results_svg(&rows, &RenderOptions::default());
    Ok(motion_model::io::written(path, |w| w.write_all(svg.as_bytes()))?)
}

/// One line for stderr: windows and the share each stage of the cascade stopped.
pub fn stats_line(s: &Stats) -> String {
    let pct = |x: u64| if s.windows == 0 { 0.0 } else { 100.0 * x as f64 / s.windows as f64 };
    format!(
        "find: {} windows; pruned by LB_Kim {:.1}%, LB_Keogh {:.1}%, abandoned DTW {:.1}%; full DTW {:.1}%; \
         {} more matched first to seed the threshold",
        s.windows,
        pct(s.kim),
        pct(s.keogh_query),
        pct(s.dtw_abandoned),
        pct(s.dtw_full),
        s.seeds
    )
}

/// Writes segments as CSV (header below) or JSON Lines, atomically.
pub fn write_segments(path: &Path, segs: &[Segment], format: Format) -> Result<()> {
    Ok(segments_written(path, segs, format)?.commit()?)
}

/// [`write_segments`] without the commit.
fn segments_written(path: &Path, segs: &[Segment], format: Format) -> Result<Output> {
    let written = motion_model::io::written(path, |out| match format {
        Format::Jsonl => {
            for s in segs {
                serde_json::to_writer(&mut *out, s)?;
                out.write_all(b"\n")?;
            }
            Ok(())
        }
        Format::Csv => {
            let mut w = csv::Writer::from_writer(out);
            w.write_record([
                "rank",
                "id",
                "label",
                "start_frame",
                "end_frame",
                "start_s",
                "end_s",
                "distance",
                "window_distance",
                "speed",
                "take",
                "format_version",
            ])?;
            for s in segs {
                w.write_record([
                    s.rank.to_string(),
                    s.id.clone(),
                    s.label.clone().unwrap_or_default(),
                    s.start_frame.to_string(),
                    s.end_frame.to_string(),
                    s.start_s.to_string(),
                    s.end_s.to_string(),
                    s.distance.to_string(),
                    s.window_distance.map_or(String::new(), |d| d.to_string()),
                    s.speed.to_string(),
                    s.take.to_string(),
                    s.format_version.to_string(),
                ])?;
            }
            w.flush()
        }
    })?;
    Ok(written)
}

/// `retrieve find-merge`: shard outputs (JSON Lines) into one list of the
/// best `top` (0 writes an empty list; the binary refuses `--top 0`).
pub fn run_merge(inputs: &[PathBuf], top: usize, format: Format, output: &Path) -> Result<()> {
    motion_model::io::check_outputs(inputs.iter().map(PathBuf::as_path), [output])?;
    let mut all = Vec::new();
    for p in inputs {
        motion_model::io::for_each_jsonl(p, |_, s: Segment| {
            if s.format_version > subseq::find::FORMAT_VERSION {
                return Err(format!(
                    "format_version {} is newer than this reader's {}",
                    s.format_version,
                    subseq::find::FORMAT_VERSION
                ));
            }
            s.check()?;
            all.push(s);
            Ok(())
        })?;
    }
    write_segments(output, &subseq::merge(all, top), format)
}
