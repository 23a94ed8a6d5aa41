//! From windows to segments: the search's windows grown over the stretch
//! their query keeps matching, and ranked by the pipeline's whole-clip
//! distance on the grown frames.
//!
//! The search ranks windows of the query's length (± the speed range). A
//! user asking where the walking is wants the whole stretch, not each
//! cycle; and the whole-clip distance, which sees how a motion starts and
//! ends, ranks cut clips better than their best windows do
//! (`docs/find.md`). So, per take, windows in result order:
//!
//! 1. a window that shares a frame with a segment kept before is dropped
//!    (greedy suppression, as the search's);
//! 2. the others **grow**: of the windows of the same length next to the
//!    segment's end (overlapping it by 0, ¼ or ½ of its length), the
//!    nearest to the query (the farthest-reaching on a tie) joins it if its
//!    distance is at most `(1 + grow)` times the first window's; again
//!    until none does, then the same at its start; never into a segment
//!    kept before or the excluded rows, never past [`MAX_GROWTH`] times
//!    the window's length. A window at distance 0 (the query itself) never
//!    grows;
//! 3. every segment is scored by the **elastic match** of `elastic` (§4.3,
//!    Eqs. 6–8, with its defaults, as `retrieve eval`'s brute force and the
//!    default pipeline compare clips) between the query and the segment's
//!    rows made as a clip of their own ([`Series::window`]);
//! 4. per take the best `per_take` by that score, over the library the
//!    best `top`; ties by take, start and length.
//!
//! Every step is a function of the windows the exact search returns and of
//! the take's rows, so the result is the same for the cascade and the
//! exhaustive scan, and for any number of threads. It is not the same for
//! shards merged by `find-merge`: each shard chooses among its own best
//! `pool × top` windows, a superset of the single search's in its takes,
//! so a merged list may hold segments a single search never considered.
//!
//! Both stages are **off by default** (`retrieve find --grow T --rerank`):
//! measured on takes joined from labelled clips they moved segment mAP by
//! −0.035 to +0.02 depending on the library (`docs/find.md`), and a default
//! must be an improvement.
//!
//! Then, **by default** ([`diffuse`], `retrieve find --diffuse R`, R =
//! [`DIFFUSE`]; `--diffuse 0` turns it off): the best R segments over the
//! library are re-ranked by diffusion (`indextree::diffusion`, as
//! whole-clip retrieval re-ranks its head) on a graph measured among them:
//! each joined to its [`DIFFUSE_K`] nearest by the elastic match of their
//! frames, the query to its nearest by the same match. Takes have no
//! stored neighbours, so the graph costs R(R − 1)/2 matches of
//! query-length windows a query (about 20 ms at R = 100), not growing with
//! the library. Measured at R = 100: segment mAP bandai-namco-1 0.602 →
//! 0.620, hdm05-train 0.945 → 0.967, synthetic 0.715 → 0.740
//! (`docs/find.md`). The search must then keep its best R windows, not
//! `top`, so the lower bounds prune less: an hour of 120 fps takes about
//! 0.9 CPU-s instead of 0.45 for a 3-second query, inside the 1 s a search
//! should take since the cascade's kernels were made faster (it was 1.5,
//! and the stage was an option).

use crate::cascade::{window_distance, Buffers};
use crate::dtw::Scratch;
use crate::search::{Hit, Query, Scale};
use crate::series::Series;
use serde::{Deserialize, Serialize};
use std::ops::Range;

/// Growth tolerance measured (`docs/find.md`): a neighbouring window joins
/// a segment when its distance is at most 1.25 times the segment's first
/// window's. Off by default: it helped on one library and hurt on another.
pub const GROW: f64 = 0.25;

/// The number of best segments re-ranked by default ([`diffuse`],
/// `--diffuse`; 0 turns it off).
pub const DIFFUSE: usize = 100;

/// Each segment of the head is joined to this many nearest of the others
/// (the head-only graph's k measured in docs/find.md's proxy: 3 lost, 9 no
/// better).
pub const DIFFUSE_K: usize = 5;

/// How windows become segments. The default is the search, then the
/// diffusion of its best [`DIFFUSE`] segments (it lifted segment mAP on
/// every library measured); growth and re-ranking did not improve segment
/// mAP on every library (`docs/find.md`), so they are options.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Refine {
    /// Growth tolerance (module docs, step 2); `None`: segments are the windows.
    pub grow: Option<f64>,
    /// Score segments by the elastic match (step 3); `false`: by the window's distance.
    pub rerank: bool,
    /// The search returns `pool × top` windows (at most `pool × per_take` a
    /// take) for growth and re-ranking to choose among.
    pub pool: usize,
    /// The best this many segments are re-ranked by [`diffuse`] (0: none).
    #[serde(default)]
    pub diffuse: usize,
}

impl Default for Refine {
    fn default() -> Self {
        Refine { diffuse: DIFFUSE, ..Refine::NONE }
    }
}

impl Refine {
    /// Windows are segments, ranked by their own distance: the search alone
    /// (the default before the diffusion, `--diffuse 0`).
    pub const NONE: Refine = Refine { grow: None, rerank: false, pool: 1, diffuse: 0 };
    /// Growth and re-ranking, as measured in `docs/find.md`.
    pub const BOTH: Refine = Refine { grow: Some(GROW), rerank: true, pool: 2, diffuse: 0 };

    /// Checks the numbers a user can get wrong.
    pub fn validate(&self) -> Result<(), String> {
        if self.grow.is_some_and(|g| !(g.is_finite() && g >= 0.0)) {
            return Err(format!("--grow must be a tolerance of at least 0, got {}", self.grow.unwrap_or(0.0)));
        }
        if self.pool == 0 {
            return Err("--refine-pool must be at least 1".into());
        }
        Ok(())
    }
}

/// A segment: its rows (`hit.start .. hit.end()` of take `hit.take`, with
/// `hit.distance` its score) and the window it grew from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Refined {
    pub hit: Hit,
    pub window: Hit,
}

/// Steps 1–3 of the module docs on the windows `hits` of one take (in
/// result order, as the search returns them), the query's own rows
/// `exclude` left alone; scored against `query_seq` (the query's rows as
/// elastic's sequence) when given, else by the windows' distances. The
/// result is in no particular order.
pub fn refine_take(
    q: &Query,
    query_seq: Option<&elastic::Seq>,
    take: &Series,
    hits: &[Hit],
    r: &Refine,
    exclude: Option<Range<usize>>,
) -> Vec<Refined> {
    let mut scratch = Scratch::default();
    let mut kept: Vec<Refined> = Vec::new();
    for h in hits {
        if kept.iter().any(|k| k.hit.start < h.end() && h.start < k.hit.end()) {
            continue;
        }
        let free = free_span(&kept, exclude.as_ref(), h, take.len());
        let mut seg = *h;
        if let Some(tol) = r.grow {
            let sc = q.scales.iter().find(|s| s.len == h.len).expect("a window has a scale's length");
            seg = grow(sc, take, seg, h.distance * (1.0 + tol), free, &mut scratch);
        }
        if let Some(qs) = query_seq {
            seg.distance = whole_clip_distance(qs, &take.window(seg.start..seg.end()));
        }
        kept.push(Refined { hit: seg, window: *h });
    }
    kept
}

/// The rows `h` may grow into: up to the nearest kept segment (or the
/// excluded rows) on either side.
fn free_span(kept: &[Refined], exclude: Option<&Range<usize>>, h: &Hit, n: usize) -> Range<usize> {
    let mut free = 0..n;
    let taken = kept.iter().map(|k| k.hit.start..k.hit.end()).chain(exclude.cloned());
    for t in taken {
        if t.end <= h.start {
            free.start = free.start.max(t.end);
        } else if t.start >= h.end() {
            free.end = free.end.min(t.start);
        }
    }
    free
}

/// Overlaps (in quarters of the window) of a neighbouring window with the
/// segment, farthest-reaching first: at least half of it is new, so a
/// segment cannot creep into another motion a quarter at a time.
const OVERLAPS: [usize; 3] = [0, 1, 2];

/// A segment grows to at most this many times the length of its window.
pub const MAX_GROWTH: usize = 2;

/// `seg` grown within `free` by neighbouring windows of scale `sc` at
/// distance ≤ `thr` (module docs, step 2), first at its end, then at its
/// start, to at most [`MAX_GROWTH`] times its length.
fn grow(sc: &Scale, take: &Series, mut seg: Hit, thr: f64, free: Range<usize>, scratch: &mut Scratch) -> Hit {
    let len = sc.len;
    let cap = MAX_GROWTH * len;
    let mut buf = Buffers::new(len);
    let mut dist = |s: usize| window_distance::<crate::lanes::F8>(sc, take, s, &mut buf, scratch);
    loop {
        let ends = OVERLAPS.map(|k| seg.end() + len - k * len / 4).into_iter();
        let fits = |e: &usize| *e > seg.end() && *e <= free.end && *e - seg.start <= cap;
        match nearest(ends.filter(fits).map(|e| (dist(e - len), e))) {
            Some((d, e)) if d <= thr => seg.len = e - seg.start,
            _ => break,
        }
    }
    loop {
        let starts = OVERLAPS.map(|k| (seg.start + k * len / 4).checked_sub(len)).into_iter().flatten();
        let fits = |s: &usize| *s < seg.start && *s >= free.start && seg.end() - *s <= cap;
        match nearest(starts.filter(fits).map(|s| (dist(s), s))) {
            Some((d, s)) if d <= thr => (seg.len, seg.start) = (seg.end() - s, s),
            _ => break,
        }
    }
    seg
}

/// The least distance of `(distance, position)` pairs, the first on a tie.
fn nearest(c: impl Iterator<Item = (f64, usize)>) -> Option<(f64, usize)> {
    c.fold(None, |best, x| match best {
        Some(b) if b.0 <= x.0 => Some(b),
        _ => Some(x),
    })
}

/// The series as elastic's sequence (its rows already weighted as
/// elastic weights a body sequence).
pub fn to_seq(s: &Series) -> elastic::Seq {
    let rows: Vec<Vec<f64>> = s.rows.chunks_exact(s.dim).map(|r| r.iter().map(|&v| v as f64).collect()).collect();
    elastic::Seq::from_rows(&rows)
}

/// The default pipeline's whole-clip distance: elastic's defaults on every row.
pub fn whole_clip_distance(query: &elastic::Seq, segment: &Series) -> f64 {
    elastic::distance(query, &to_seq(segment), &whole_clip())
}

/// Elastic's defaults on every row (the default pipeline's frames are the
/// rows already).
fn whole_clip() -> elastic::MatchParams {
    elastic::MatchParams { frames: elastic::Frames::All, ..Default::default() }
}

/// Re-orders the first `r` of `segs` (best first, each with its take's
/// rows in `takes`) by diffusion from `query` (module docs): the graph
/// joins each to its [`DIFFUSE_K`] nearest of the others and the query to
/// its nearest, by the elastic match of their rows made clips of their
/// own. The rest keep their places.
pub fn diffuse(query: &Series, takes: &[Series], segs: &mut [Refined], r: usize) {
    use rayon::prelude::*;
    let n = r.min(segs.len());
    if n < 2 {
        return;
    }
    let seqs: Vec<elastic::Seq> =
        segs[..n].iter().map(|s| to_seq(&takes[s.hit.take].window(s.hit.start..s.hit.end()))).collect();
    let q = to_seq(&query.window(0..query.len()));
    let p = whole_clip();
    let head: Vec<(usize, f64)> = seqs.par_iter().map(|s| elastic::distance(&q, s, &p)).enumerate().collect();
    let between: Vec<Vec<f64>> =
        (0..n).into_par_iter().map(|i| (0..i).map(|j| elastic::distance(&seqs[i], &seqs[j], &p)).collect()).collect();
    let d = |i: usize, j: usize| if i > j { between[i][j] } else { between[j][i] };
    let lists: Vec<Vec<(usize, f64)>> = (0..n)
        .map(|i| {
            let mut l: Vec<(usize, f64)> = (0..n).filter(|&j| j != i).map(|j| (j, d(i, j))).collect();
            indextree::search::nearest(&mut l, DIFFUSE_K + 1);
            l
        })
        .collect();
    let Some(graph) = indextree::diffusion::Diffusion::from_lists(&lists, DIFFUSE_K) else { return };
    let order = graph.rerank(&head, None);
    let reordered: Vec<Refined> = order.iter().map(|&i| segs[i]).collect();
    segs[..n].copy_from_slice(&reordered);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::search::{search, SearchParams};
    use motion_model::rng::SplitMix64;

    const DIM: usize = 3;

    /// `n` rows of a smooth random walk: stretches unlike any cycle.
    fn walk(rng: &mut SplitMix64, n: usize) -> Vec<[f64; DIM]> {
        let mut x = [0.0; DIM];
        (0..n)
            .map(|_| {
                x.iter_mut().for_each(|v| *v += 0.5 * rng.normal());
                x
            })
            .collect()
    }

    /// One cycle of 20 rows (a quarter is 5: growth can reach every cycle end).
    fn cycle() -> Vec<[f64; DIM]> {
        (0..20)
            .map(|i| {
                let t = i as f64 * std::f64::consts::TAU / 20.0;
                [3.0 * t.sin(), 3.0 * t.cos(), 1.5 * (2.0 * t).sin()]
            })
            .collect()
    }

    fn noisy(rows: &[[f64; DIM]], rng: &mut SplitMix64, s: f64) -> Vec<[f64; DIM]> {
        rows.iter().map(|r| r.map(|v| v + s * rng.normal())).collect()
    }

    /// The windows of `take` found for `q` (speed 1: one window length), made
    /// segments by `r`, best first.
    fn segments(q: &Series, take: &Series, r: &Refine) -> Vec<Refined> {
        let p = SearchParams { top: 4, speed: 1.0, ..SearchParams::default() };
        let query = Query::new(q, p.speed, p.band);
        let hits = search(&query, std::slice::from_ref(take), &[0], &p, None).hits;
        let seq = r.rerank.then(|| to_seq(q));
        let mut out = refine_take(&query, seq.as_ref(), take, &hits, r, None);
        out.sort_by(|a, b| a.hit.order(&b.hit));
        out
    }

    /// Walk, `cycles` cycles (each a little noisy), walk; and a noisy cycle as the query.
    fn take_of_cycles(cycles: usize, seed: u64) -> (Series, Series) {
        let mut rng = SplitMix64::new(seed);
        let mut rows = walk(&mut rng, 40);
        for _ in 0..cycles {
            rows.extend(noisy(&cycle(), &mut rng, 0.05));
        }
        rows.extend(walk(&mut rng, 40).iter().map(|r| r.map(|v| v + 20.0)));
        let q = noisy(&cycle(), &mut rng, 0.1);
        (Series::from_rows(&rows), Series::from_rows(&q))
    }

    #[test]
    fn two_cycles_of_one_motion_become_one_segment() {
        let (take, q) = take_of_cycles(2, 1);
        let windows = segments(&q, &take, &Refine::NONE);
        let spans = |s: &[Refined]| s.iter().take(2).map(|r| (r.hit.start, r.hit.end())).collect::<Vec<_>>();
        // Alone, the search finds each cycle as a segment of its own …
        let mut each = spans(&windows);
        each.sort();
        assert_eq!(each, vec![(40, 60), (60, 80)], "{windows:?}");
        // … grown, the best cycle takes in the other.
        let grown = segments(&q, &take, &Refine { rerank: false, ..Refine::BOTH });
        assert_eq!((grown[0].hit.start, grown[0].hit.end()), (40, 80), "{grown:?}");
        assert_eq!(grown[0].hit.distance, grown[0].window.distance);
        assert!(grown[1..].iter().all(|r| r.hit.end() <= 40 || r.hit.start >= 80), "{grown:?}");
    }

    #[test]
    fn a_segment_grows_to_the_extent_of_the_motion_up_to_twice_its_window() {
        let grow = Refine { rerank: false, ..Refine::BOTH };
        for seed in 0..4 {
            // Two cycles: whichever is found first takes in the other, to the left or right.
            let (take, q) = take_of_cycles(2, 10 + seed);
            let grown = segments(&q, &take, &grow);
            assert_eq!((grown[0].hit.start, grown[0].hit.end()), (40, 80), "seed {seed}: {grown:?}");
            // Four: no segment is longer than twice its window, and the
            // cycles are covered by two segments of two.
            let (take, q) = take_of_cycles(4, 20 + seed);
            let grown = segments(&q, &take, &grow);
            let mut spans: Vec<(usize, usize)> =
                grown.iter().filter(|r| r.hit.len > 20).map(|r| (r.hit.start, r.hit.end())).collect();
            spans.sort();
            assert!(grown.iter().all(|r| r.hit.len <= MAX_GROWTH * r.window.len), "seed {seed}: {grown:?}");
            assert_eq!(spans, vec![(40, 80), (80, 120)], "seed {seed}: {grown:?}");
        }
    }

    #[test]
    fn a_window_at_distance_zero_does_not_grow() {
        let (take, _) = take_of_cycles(3, 4);
        let q = take.window(60..80);
        let grown = segments(&q, &take, &Refine::BOTH);
        assert_eq!((grown[0].hit.start, grown[0].hit.len, grown[0].window.distance), (60, 20, 0.0));
    }

    /// A noisy cycle as the query and 12 takes as long as it, cycles and
    /// random walks in turn, ever noisier; the search's one window of each
    /// (the whole take), with the query as `Query`.
    fn whole_takes(seed: u64) -> (Series, Query, Vec<Series>, Vec<Hit>) {
        let mut rng = SplitMix64::new(seed);
        let q = Series::from_rows(&noisy(&cycle(), &mut rng, 0.3));
        let lib: Vec<Series> = (0..12)
            .map(|i| {
                let base = if i % 2 == 0 { cycle() } else { walk(&mut rng, 20) };
                Series::from_rows(&noisy(&base, &mut rng, 0.2 + 0.1 * i as f64))
            })
            .collect();
        let p = SearchParams { top: 12, speed: 1.0, ..SearchParams::default() };
        let query = Query::new(&q, p.speed, p.band);
        let takes: Vec<usize> = (0..lib.len()).collect();
        let hits = search(&query, &lib, &takes, &p, None).hits;
        assert_eq!(hits.len(), 12);
        (q, query, lib, hits)
    }

    #[test]
    fn reranked_segments_that_are_whole_takes_are_ranked_as_whole_clip_retrieval_ranks_them() {
        // Takes as long as the query: the one window of each is the whole take,
        // so the ranking must be the brute-force elastic ranking of the takes.
        let (q, query, lib, hits) = whole_takes(3);
        let mut found: Vec<Refined> = hits
            .iter()
            .flat_map(|h| refine_take(&query, Some(&to_seq(&q)), &lib[h.take], &[*h], &Refine::BOTH, None))
            .collect();
        found.sort_by(|a, b| a.hit.order(&b.hit));
        let params = elastic::MatchParams { frames: elastic::Frames::All, ..Default::default() };
        let seq = |s: &Series| {
            let rows: Vec<Vec<f64>> = s.rows.chunks(DIM).map(|r| r.iter().map(|&v| v as f64).collect()).collect();
            elastic::Seq::from_rows(&rows)
        };
        let mut brute: Vec<(f64, usize)> =
            lib.iter().enumerate().map(|(t, s)| (elastic::distance(&seq(&q), &seq(s), &params), t)).collect();
        brute.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let got: Vec<(f64, usize)> = found.iter().map(|r| (r.hit.distance, r.window.take)).collect();
        assert_eq!(got, brute);
        // And the windows' own order is not that one (else the test shows nothing).
        assert_ne!(hits.iter().map(|h| h.take).collect::<Vec<_>>(), brute.iter().map(|b| b.1).collect::<Vec<_>>());
    }

    #[test]
    fn diffusion_reorders_the_head_only() {
        let (q, _, lib, hits) = whole_takes(5);
        let found: Vec<Refined> = hits.iter().map(|&h| Refined { hit: h, window: h }).collect();
        let spans = |s: &[Refined]| s.iter().map(|r| (r.hit.take, r.hit.start)).collect::<Vec<_>>();
        for r in [0, 1] {
            let mut same = found.clone();
            diffuse(&q, &lib, &mut same, r);
            assert_eq!(same, found, "a head of {r} is left alone");
        }
        let mut head = found.clone();
        diffuse(&q, &lib, &mut head, 8);
        assert_eq!(head[8..], found[8..], "the rest keep their places");
        let (mut a, mut b) = (spans(&head[..8]), spans(&found[..8]));
        a.sort();
        b.sort();
        assert_eq!(a, b, "the head is a permutation of itself");
        let mut again = found.clone();
        diffuse(&q, &lib, &mut again, 8);
        assert_eq!(again, head);
    }
}
