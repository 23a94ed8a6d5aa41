//! Motions in, segments out: the search of [`crate::search()`] on
//! `motions.jsonl` records, with frames and seconds in each take's own
//! numbering.

use crate::columns::{Layout, Purpose};
use crate::refine::{self, Refined};
use crate::search::{search, suppress_overlaps, Exclude, Hit, Kept, Query, SearchParams, Stats};
use crate::series::Series;
use crate::sketch::{gaps, match_take, Sketch};
use motion_model::{FamilySel, LevelWeights, Motion};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::ops::Range;

/// The version of the segment records (`docs/formats.md`, "Segments").
pub const FORMAT_VERSION: u32 = 2;

/// Default frame rate of the comparison, frames per second: the default
/// pipeline's key-frames (`keyframe --method uniform --rate 10`).
pub const DEFAULT_RATE: f64 = 10.0;

/// Default level weights: the default pipeline's (`elastic --weights
/// 1,1,1,1,1`).
pub const DEFAULT_WEIGHTS: LevelWeights = LevelWeights([1.0; 5]);

/// Everything a search depends on besides the query and the library.
#[derive(Clone, Debug, PartialEq)]
pub struct FindOptions {
    /// Both sides are picked at this rate (`None`: the query's own rate,
    /// the library subsampled to it).
    pub rate: Option<f64>,
    /// The feature families compared, with weights (empty: all held).
    pub families: FamilySel,
    pub weights: LevelWeights,
    pub search: SearchParams,
}

impl Default for FindOptions {
    fn default() -> Self {
        FindOptions {
            rate: Some(DEFAULT_RATE),
            families: FamilySel::default(),
            weights: DEFAULT_WEIGHTS,
            search: SearchParams::default(),
        }
    }
}

/// A library ready to search: its motions, the columns compared and every
/// motion's rows in them.
pub struct Library<'a> {
    pub motions: &'a [Motion],
    pub layout: Layout,
    pub series: Vec<Series>,
}

impl<'a> Library<'a> {
    /// `motions` (one feature spec throughout) in the layout `opts` and
    /// `purpose` give, weighted by `weights`, at `rate`.
    ///
    /// # Errors
    /// Mixed feature specs, or a layout that cannot be built (see [`Layout::new`]).
    pub fn new(
        motions: &'a [Motion],
        families: &FamilySel,
        weights: &LevelWeights,
        purpose: Purpose,
        rate: Option<f64>,
    ) -> Result<Library<'a>, String> {
        let spec = motion_model::family::check_uniform(motions)?.ok_or("the library has no motions")?;
        let layout = Layout::new(&spec, families, weights, purpose)?;
        let series = motions.par_iter().map(|m| Series::from_motion(m, &layout, rate)).collect();
        Ok(Library { motions, layout, series })
    }
}

/// One found segment, as `retrieve find` writes it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    pub format_version: u32,
    pub rank: usize,
    pub id: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
    /// First and last frame of the segment (0-based, inclusive) in the
    /// take's own frames.
    pub start_frame: usize,
    pub end_frame: usize,
    /// `start_frame / fps` and `end_frame / fps`, rounded to the
    /// microsecond ([`seconds`]).
    pub start_s: f64,
    pub end_s: f64,
    /// Clip queries: the window's distance (`Hit::distance`), or with
    /// `refine.rerank` the elastic match of the query and the segment's
    /// frames ([`crate::refine`]); sketches: the key-pose match.
    pub distance: f64,
    /// Clip queries: the distance of the window the segment grew from (the
    /// search's banded DTW).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub window_distance: Option<f64>,
    /// Query duration over the duration of the window the segment grew
    /// from: above 1 the take performs the motion faster than the query.
    pub speed: f64,
    /// Index of the take in the library file (line order), for merging shards.
    pub take: usize,
    /// The take frames matched to a sketch's poses, in pose order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub keyframes: Vec<usize>,
}

impl Segment {
    /// What a merge relies on: a finite distance ≥ 0 and `end_frame` not
    /// before `start_frame` (a one-frame segment is a one-pose sketch's).
    pub fn check(&self) -> Result<(), String> {
        if !(self.distance.is_finite() && self.distance >= 0.0) {
            return Err(format!("distance {} is not a finite number ≥ 0", self.distance));
        }
        if self.end_frame < self.start_frame {
            return Err(format!("end_frame {} is before start_frame {}", self.end_frame, self.start_frame));
        }
        Ok(())
    }
}

/// Searches `takes` of `lib` for `query` (rows `within` of it, in its own
/// frames, or all of it), picked at `rate` (the library's). `exclude`
/// leaves frames of one take out (the query's own, for a query taken from
/// the library), in that take's frames. Returns the segments, best first,
/// and the cascade's counts.
pub fn find(
    query: &Motion,
    within: Option<Range<usize>>,
    lib: &Library,
    takes: &[usize],
    rate: Option<f64>,
    search_params: &SearchParams,
    exclude: Option<(usize, Range<usize>)>,
) -> (Vec<Segment>, Stats) {
    let mut q = Series::from_motion(query, &lib.layout, rate);
    if let Some(w) = within {
        q = q.window(q.frames.partition_point(|&f| f < w.start)..q.frames.partition_point(|&f| f < w.end));
    }
    if q.is_empty() {
        return (Vec::new(), Stats::default());
    }
    let prepared = Query::new(&q, search_params.speed, search_params.band);
    let ex = exclude.map(|(take, frames)| {
        let f = &lib.series[take].frames;
        Exclude { take, rows: f.partition_point(|&x| x < frames.start)..f.partition_point(|&x| x < frames.end) }
    });
    let r = &search_params.refine;
    // The diffusion re-ranks a head of at least `r.diffuse`, then the best
    // `top` of it are kept.
    let wide = SearchParams { top: search_params.top.max(r.diffuse), ..search_params.clone() };
    let pool = SearchParams {
        top: wide.top.saturating_mul(r.pool),
        per_take: search_params.per_take.saturating_mul(r.pool),
        ..search_params.clone()
    };
    let found = search(&prepared, &lib.series, takes, &pool, ex.as_ref());
    let mut refined = refine_hits(&prepared, &q, lib, &found.hits, &wide, ex.as_ref());
    refine::diffuse(&q, &lib.series, &mut refined, r.diffuse);
    refined.truncate(search_params.top);
    let qdur = q.len() as f64;
    let segs = refined
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let (m, s) = (&lib.motions[r.hit.take], &lib.series[r.hit.take]);
            let mut seg = segment(i + 1, &r.hit, m, s, qdur / r.window.len as f64, Vec::new());
            seg.window_distance = Some(r.window.distance);
            seg
        })
        .collect();
    (segs, found.stats)
}

/// The windows `hits` (result order) made segments take by take
/// ([`crate::refine`]), the best `per_take` of a take and `top` in all, in
/// the result order of their scores.
fn refine_hits(
    q: &Query,
    rows: &Series,
    lib: &Library,
    hits: &[Hit],
    p: &SearchParams,
    exclude: Option<&Exclude>,
) -> Vec<Refined> {
    let mut by_take: BTreeMap<usize, Vec<Hit>> = BTreeMap::new();
    for h in hits {
        by_take.entry(h.take).or_default().push(*h);
    }
    let seq = p.refine.rerank.then(|| refine::to_seq(&rows.window(0..rows.len())));
    let per_take = p.kept_per_take();
    let groups: Vec<(usize, Vec<Hit>)> = by_take.into_iter().collect();
    let mut out: Vec<Refined> = groups
        .par_iter()
        .flat_map_iter(|(t, hits)| {
            let ex = exclude.filter(|e| e.take == *t).map(|e| e.rows.clone());
            let mut segs = refine::refine_take(q, seq.as_ref(), &lib.series[*t], hits, &p.refine, ex);
            segs.sort_by(|a, b| a.hit.order(&b.hit));
            segs.truncate(per_take);
            segs
        })
        .collect();
    out.sort_by(|a, b| a.hit.order(&b.hit));
    out.truncate(p.top);
    out
}

/// Searches `takes` of `lib` (built for [`Purpose::Poses`]) for the poses
/// of `sketch`, in order, frames between them skipped (module
/// [`crate::sketch`]). Segments run from the frame of the first pose to
/// that of the last; `keyframes` lists the frame of each pose.
pub fn find_sketch(sketch: &Sketch, lib: &Library, takes: &[usize], opts: &FindOptions) -> Vec<Segment> {
    let variants: Vec<Series> = std::iter::once(&sketch.poses)
        .chain(sketch.mirrored.as_ref())
        .map(|m| Series::from_motion(m, &lib.layout, None))
        .collect();
    let k = variants[0].len();
    let per_take = opts.search.kept_per_take();
    let rate_of = |t: usize| opts.rate.map_or(lib.motions[t].fps, |r| r.min(lib.motions[t].fps));
    let mut found: Vec<(Hit, Vec<usize>)> = takes
        .par_iter()
        .flat_map_iter(|&t| {
            let g = gaps(sketch.times.as_deref(), k, rate_of(t));
            let take = &lib.series[t];
            // The better variant at each end frame (the first on a tie).
            let mut best: Vec<Option<(f64, Vec<usize>)>> = vec![None; take.len()];
            for v in &variants {
                for (b, c) in best.iter_mut().zip(match_take(v, &g, take)) {
                    if c.as_ref().is_some_and(|c| b.as_ref().is_none_or(|b| c.0 < b.0)) {
                        *b = c;
                    }
                }
            }
            let mut by_end: HashMap<usize, Vec<usize>> = HashMap::new();
            let mut hits = Vec::new();
            for (end, c) in best.into_iter().enumerate() {
                if let Some((cost, chain)) = c {
                    let distance = (cost / k as f64).sqrt();
                    hits.push(Hit { take: t, start: chain[0], len: end - chain[0] + 1, distance });
                    by_end.insert(end, chain);
                }
            }
            suppress_overlaps(hits, per_take).into_iter().map(move |h| {
                let chain = by_end.remove(&(h.end() - 1)).expect("every hit has its chain");
                (h, chain)
            })
        })
        .collect();
    found.sort_by(|a, b| a.0.order(&b.0));
    found.truncate(opts.search.top);
    found
        .into_iter()
        .enumerate()
        .map(|(i, (h, chain))| {
            let s = &lib.series[h.take];
            let kf = chain.iter().map(|&r| s.frames[r]).collect();
            // Sketch duration over segment duration, when the sketch is timed.
            let speed = match &sketch.times {
                Some(t) if h.len > 1 => (t[t.len() - 1] - t[0]) * rate_of(h.take) / (h.len - 1) as f64,
                _ => 1.0,
            };
            segment(i + 1, &h, &lib.motions[h.take], s, speed, kf)
        })
        .collect()
}

/// The segment of hit `h` (rows of `s`, the rows of motion `m`).
pub fn segment(rank: usize, h: &Hit, m: &Motion, s: &Series, speed: f64, keyframes: Vec<usize>) -> Segment {
    let (a, b) = (s.frames[h.start], s.frames[h.end() - 1]);
    Segment {
        format_version: FORMAT_VERSION,
        rank,
        id: m.id.clone(),
        label: m.label.clone(),
        start_frame: a,
        end_frame: b,
        start_s: seconds(a, m.fps),
        end_s: seconds(b, m.fps),
        distance: h.distance,
        window_distance: None,
        speed,
        take: h.take,
        keyframes,
    }
}

/// Frame `f` in seconds at `fps`, rounded to the microsecond: `f / fps`
/// printed in full shows 0.3999999996 for frame 12 at 1/0.0333333333 fps,
/// and no capture rate resolves time finer than a microsecond.
pub fn seconds(f: usize, fps: f64) -> f64 {
    (f as f64 / fps * 1e6).round() / 1e6
}

/// Joins the segment lists of shards over disjoint takes: the best `top`
/// in the result order (distance, take, start frame, end frame), ranked
/// anew. Equal to one search over all the takes. Segments of one take that
/// share a frame are suppressed as the search suppresses them, best first.
pub fn merge(mut parts: Vec<Segment>, top: usize) -> Vec<Segment> {
    parts.sort_by(|a, b| {
        a.distance
            .total_cmp(&b.distance)
            .then(a.take.cmp(&b.take))
            .then(a.start_frame.cmp(&b.start_frame))
            .then(a.end_frame.cmp(&b.end_frame))
    });
    // Disjoint shards never overlap; the same shard given twice, or shards
    // of two different splits, would repeat segments (the extreme overlap)
    // and break "segments of one take never share a frame".
    let mut kept: HashMap<usize, Kept> = HashMap::new();
    parts.retain(|s| kept.entry(s.take).or_default().keep(s.start_frame..s.end_frame + 1));
    parts.truncate(top);
    for (i, s) in parts.iter_mut().enumerate() {
        s.rank = i + 1;
    }
    parts
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seg(take: usize, start_frame: usize, end_frame: usize, distance: f64) -> Segment {
        Segment {
            format_version: FORMAT_VERSION,
            rank: 0,
            id: format!("t{take}"),
            label: None,
            start_frame,
            end_frame,
            start_s: 0.0,
            end_s: 0.0,
            distance,
            window_distance: None,
            speed: 1.0,
            take,
            keyframes: Vec::new(),
        }
    }

    #[test]
    fn merge_suppresses_repeated_and_overlapping_segments() {
        let shard = vec![seg(0, 0, 9, 0.2), seg(0, 20, 29, 0.5), seg(1, 5, 14, 0.3)];
        let twice = merge([shard.clone(), shard.clone()].concat(), 10);
        assert_eq!(twice, merge(shard, 10));
        // Frame 9 is shared (inclusive ends): the worse one goes.
        let m = merge(vec![seg(0, 9, 12, 0.4), seg(0, 0, 9, 0.2), seg(0, 10, 12, 0.6)], 10);
        assert_eq!(m.iter().map(|s| (s.start_frame, s.rank)).collect::<Vec<_>>(), vec![(0, 1), (10, 2)]);
    }

    #[test]
    fn segments_with_bad_distances_or_reversed_frames_are_refused() {
        seg(0, 3, 3, 0.0).check().unwrap();
        for (s, want) in [
            (seg(0, 0, 9, -0.1), "distance -0.1"),
            (seg(0, 0, 9, f64::NAN), "distance NaN"),
            (seg(0, 0, 9, f64::INFINITY), "distance inf"),
            (seg(0, 9, 3, 0.1), "end_frame 3 is before start_frame 9"),
        ] {
            let e = s.check().unwrap_err();
            assert!(e.contains(want), "{e}");
        }
    }

    #[test]
    fn seconds_are_rounded_to_the_microsecond() {
        let fps = 1.0 / 0.0333333333;
        assert_ne!(12.0 / fps, 0.4);
        assert_eq!(seconds(12, fps), 0.4);
        assert_eq!(seconds(12, fps).to_string(), "0.4");
        assert_eq!(seconds(1, 120.0), 0.008333);
        assert_eq!(seconds(0, 30.0), 0.0);
    }
}
