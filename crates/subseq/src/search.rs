//! The search: every window of every take against the query at every
//! length of its speed range, through the cascade of lower bounds, then the
//! best non-overlapping windows per take (see the crate docs for the
//! definitions, and why the cascade returns what the exhaustive scan does).

use crate::bounds::{envelope, lb_kim};
use crate::cascade::{cascade, exact_cost, window_distance, Buffers, Stop};
use crate::dtw::Scratch;
use crate::lanes::{self, Job, Simd};
use crate::refine::Refine;
use crate::series::Series;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::ops::Range;

/// Default largest speed ratio between a segment and the query.
pub const DEFAULT_SPEED: f64 = 1.25;
/// Default Sakoe–Chiba band, as a share of the window length.
pub const DEFAULT_BAND: f64 = 0.1;
/// Relative slack on every pruning comparison: a bound is summed in another
/// order than the path it bounds, so it may exceed it by a few ulps.
pub(crate) const SLACK: f64 = 1e-9;
/// Tasks run together between two updates of the shared pruning threshold:
/// batches of 1, 1, 2, 4, … up to this many, a fixed schedule, so the
/// threshold each task sees (and so every prune count) does not depend on
/// the number of threads, and the first tasks seed a threshold for the rest.
const BATCH: usize = 32;
/// Seed witnesses ([`seed_tau`]) are windows starting this many rows apart.
const SEED_STRIDE: usize = 4;

/// How to search.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SearchParams {
    /// Segments returned over the whole library, best first.
    pub top: usize,
    /// At most this many segments from one take.
    pub per_take: usize,
    /// Largest speed ratio S ≥ 1: segments are m/S … m·S frames long for a
    /// query of m frames.
    pub speed: f64,
    /// Sakoe–Chiba band radius as a share of the window length (0 = no
    /// local warping).
    pub band: f64,
    /// Compute every window's full DTW (no bounds, no abandoning): the
    /// reference the cascade is tested against.
    pub exhaustive: bool,
    /// How [`crate::find()`] turns the windows into segments
    /// ([`crate::refine`]); [`search`] itself returns windows.
    #[serde(default)]
    pub refine: Refine,
}

impl Default for SearchParams {
    fn default() -> Self {
        SearchParams {
            top: 10,
            per_take: usize::MAX,
            speed: DEFAULT_SPEED,
            band: DEFAULT_BAND,
            exhaustive: false,
            refine: Refine::default(),
        }
    }
}

impl SearchParams {
    /// Segments kept from one take: `per_take`, at most `top`, at least 1.
    pub fn kept_per_take(&self) -> usize {
        self.per_take.min(self.top).max(1)
    }

    /// Checks the numbers a user can get wrong.
    pub fn validate(&self) -> Result<(), String> {
        if self.top == 0 || self.per_take == 0 {
            return Err("--top and --per-take must be at least 1".into());
        }
        if !(self.speed.is_finite() && self.speed >= 1.0 && self.speed <= 4.0) {
            return Err(format!("--speed must be a ratio between 1 and 4, got {}", self.speed));
        }
        if !(self.band.is_finite() && (0.0..=1.0).contains(&self.band)) {
            return Err(format!("--band must be a share between 0 and 1, got {}", self.band));
        }
        self.refine.validate()
    }
}

/// The window lengths searched for a query of `m` frames: `m·S^(k/n)` for
/// k = −n…n, rounded, without repeats, where n is the least number of steps
/// per side that keeps adjacent lengths within a factor `1 + max(band,
/// 0.05)` (so the band absorbs the speeds between two lengths).
pub fn window_lengths(m: usize, speed: f64, band: f64) -> Vec<usize> {
    if m <= 1 || speed <= 1.0 {
        return vec![m.max(1)];
    }
    let step = 1.0 + band.max(0.05);
    let n = (speed.ln() / step.ln()).ceil().max(1.0) as i32;
    let mut out: Vec<usize> =
        (-n..=n).map(|k| ((m as f64 * speed.powf(k as f64 / n as f64)).round() as usize).max(2)).collect();
    out.dedup();
    out
}

/// The query resampled to one window length, with its envelope.
#[derive(Clone, Debug)]
pub struct Scale {
    pub len: usize,
    /// Band radius in frames.
    pub radius: usize,
    pub rows: Series,
    /// The envelope of `rows` with radius `radius` (LB_Keogh).
    pub(crate) lower: Vec<f32>,
    pub(crate) upper: Vec<f32>,
}

/// A query prepared for the search: one [`Scale`] per window length.
#[derive(Clone, Debug)]
pub struct Query {
    pub len: usize,
    pub dim: usize,
    pub scales: Vec<Scale>,
}

impl Query {
    /// # Panics
    /// On an empty series (callers check a query has frames).
    pub fn new(q: &Series, speed: f64, band: f64) -> Query {
        assert!(!q.is_empty(), "a query needs frames");
        // Its path starts at its first row, as a window's does.
        let q = &q.window(0..q.len());
        let scales = window_lengths(q.len(), speed, band)
            .into_iter()
            .map(|len| {
                let rows = q.resampled(len);
                let radius = (band * len as f64).floor() as usize;
                let (lower, upper) = envelope(&rows.rows, q.dim, radius);
                Scale { len, radius, rows, lower, upper }
            })
            .collect();
        Query { len: q.len(), dim: q.dim, scales }
    }
    pub(crate) fn max_len(&self) -> usize {
        self.scales.iter().map(|s| s.len).max().unwrap_or(1)
    }
    fn min_len(&self) -> usize {
        self.scales.iter().map(|s| s.len).min().unwrap_or(1)
    }
}

/// One matched window: rows `start .. start + len` of take `take`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Hit {
    pub take: usize,
    pub start: usize,
    pub len: usize,
    /// `√(cost / len)`: the root mean squared frame distance along the path,
    /// per window frame, so windows of different lengths compare.
    pub distance: f64,
}

impl Hit {
    pub fn end(&self) -> usize {
        self.start + self.len
    }
    /// The result order: distance, then take, start and length.
    pub fn order(&self, o: &Hit) -> std::cmp::Ordering {
        self.distance
            .total_cmp(&o.distance)
            .then(self.take.cmp(&o.take))
            .then(self.start.cmp(&o.start))
            .then(self.len.cmp(&o.len))
    }
}

/// Windows looked at, and where the cascade stopped them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Stats {
    pub windows: u64,
    /// Pruned by LB_Kim (first and last frames).
    pub kim: u64,
    /// Pruned by LB_Keogh of the window against the query's envelope.
    pub keogh_query: u64,
    /// DTW started and abandoned early.
    pub dtw_abandoned: u64,
    /// DTW computed to the end.
    pub dtw_full: u64,
    /// Windows matched in full before the scan to seed its threshold
    /// ([`seed_tau`]), not among `windows`.
    #[serde(default)]
    pub seeds: u64,
}

impl Stats {
    /// One window more, stopped at `stop` (`None`: its DTW ran to the end).
    fn count(&mut self, stop: Option<Stop>) {
        *match stop {
            Some(Stop::Kim) => &mut self.kim,
            Some(Stop::KeoghQuery) => &mut self.keogh_query,
            Some(Stop::Abandoned) => &mut self.dtw_abandoned,
            None => &mut self.dtw_full,
        } += 1;
    }

    pub fn add(&mut self, o: &Stats) {
        self.windows += o.windows;
        self.kim += o.kim;
        self.keogh_query += o.keogh_query;
        self.dtw_abandoned += o.dtw_abandoned;
        self.dtw_full += o.dtw_full;
        self.seeds += o.seeds;
    }
}

/// Rows of one take left out of the search (the query's own frames).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Exclude {
    pub take: usize,
    pub rows: Range<usize>,
}

/// The search's result: the best segments, best first, and the counts.
#[derive(Clone, Debug, PartialEq)]
pub struct Found {
    pub hits: Vec<Hit>,
    pub stats: Stats,
}

/// Searches takes `takes` (indices into `library`) for `query`.
pub fn search(
    query: &Query,
    library: &[Series],
    takes: &[usize],
    p: &SearchParams,
    exclude: Option<&Exclude>,
) -> Found {
    search_in(query, library, takes, p, exclude, lanes::has_avx())
}

/// [`search`] in AVX lanes or not ([`lanes::run_with`]; the same bits).
fn search_in(
    query: &Query,
    library: &[Series],
    takes: &[usize],
    p: &SearchParams,
    exclude: Option<&Exclude>,
    avx: bool,
) -> Found {
    let per_take = p.kept_per_take();
    let chunk = (4 * query.max_len()).max(1024);
    let mut tasks = Vec::new();
    for &t in takes {
        let n = library[t].len();
        if n < query.min_len() {
            continue;
        }
        let starts = n - query.min_len() + 1;
        let mut a = 0;
        while a < starts {
            let b = (a + chunk).min(starts);
            tasks.push(Task { take: t, starts: a..b, last: b == starts });
            a = b;
        }
    }
    let (seed, seeds) =
        if p.exhaustive { (f64::INFINITY, 0) } else { seed_tau(query, library, takes, p, exclude, avx) };
    let mut store = Witnesses { per_take: BTreeMap::new(), best: Vec::new(), k: p.top, m: per_take, seed };
    let mut cands: BTreeMap<usize, Vec<Hit>> = BTreeMap::new();
    let mut stats = Stats { seeds, ..Stats::default() };
    let mut next = 0;
    let mut size = 1;
    while next < tasks.len() {
        let batch = &tasks[next..(next + size).min(tasks.len())];
        next += batch.len();
        size = (2 * size).min(BATCH);
        let outs: Vec<TaskOut> = batch
            .par_iter()
            .map_init(Scratch::default, |scratch, task| {
                let bound = store.bound_for(task.take);
                let ex = exclude.filter(|e| e.take == task.take).map(|e| e.rows.clone());
                lanes::run_with(
                    avx,
                    Scan { q: query, take: &library[task.take], task, bound: &bound, p, exclude: ex, scratch },
                )
            })
            .collect();
        for (task, out) in batch.iter().zip(outs) {
            stats.add(&out.stats);
            store.add(task.take, out.witnesses);
            cands.entry(task.take).or_default().extend(out.cands);
        }
    }
    let mut hits: Vec<Hit> = cands.into_values().flat_map(|c| suppress_overlaps(c, per_take)).collect();
    hits.sort_by(Hit::order);
    hits.truncate(p.top);
    Found { hits, stats }
}

/// Greedy non-maximum suppression within one take: windows in result
/// order, each kept unless it shares a frame with one kept before, until
/// `max` are kept. The result is in result order.
pub fn suppress_overlaps(mut cands: Vec<Hit>, max: usize) -> Vec<Hit> {
    cands.sort_by(Hit::order);
    let mut kept = Kept::default();
    let mut out = Vec::new();
    for h in cands {
        if out.len() >= max {
            break;
        }
        if kept.keep(h.start..h.end()) {
            out.push(h);
        }
    }
    out
}

/// The frames of the segments kept so far in one take, for the greedy
/// suppression of [`suppress_overlaps`] (and of [`crate::merge`]).
#[derive(Debug, Default)]
pub struct Kept(BTreeMap<usize, usize>); // start → end

impl Kept {
    /// Keeps `span` unless it shares a frame with a span kept before;
    /// returns whether it was kept.
    pub fn keep(&mut self, span: Range<usize>) -> bool {
        // Kept spans are disjoint, so only the last one starting before
        // `span` ends can reach into it.
        let before = self.0.range(..span.end).next_back();
        if before.is_some_and(|(_, &e)| e > span.start) {
            return false;
        }
        self.0.insert(span.start, span.end);
        true
    }
}

struct Task {
    take: usize,
    /// Window starts of this task.
    starts: Range<usize>,
    /// The take's last task (its windows may run to the take's end).
    last: bool,
}

struct TaskOut {
    cands: Vec<Hit>,
    witnesses: Vec<f64>,
    stats: Stats,
}

/// Witnesses: windows whose exact distances are known and no two of which
/// one kept segment can both overlap (gaps of at least the longest window
/// between them). K of them, at most M per take, bound the K-th final
/// segment's distance (crate docs).
struct Witnesses {
    per_take: BTreeMap<usize, Vec<f64>>,
    /// The K + M smallest witness distances overall, with their takes.
    best: Vec<(f64, usize)>,
    k: usize,
    m: usize,
    /// The threshold of the seed witnesses, a set of their own ([`seed_tau`]).
    seed: f64,
}

/// What one task sees of the other tasks' witnesses.
struct Bound {
    others: Vec<f64>,
    own: Vec<f64>,
    k: usize,
    m: usize,
    seed: f64,
}

impl Witnesses {
    fn bound_for(&self, take: usize) -> Bound {
        let others = self.best.iter().filter(|(_, t)| *t != take).map(|(d, _)| *d).take(self.k).collect();
        let own = self.per_take.get(&take).cloned().unwrap_or_default();
        Bound { others, own, k: self.k, m: self.m, seed: self.seed }
    }
    fn add(&mut self, take: usize, found: Vec<f64>) {
        if found.is_empty() {
            return;
        }
        let own = self.per_take.entry(take).or_default();
        own.extend(found);
        own.sort_by(f64::total_cmp);
        own.truncate(self.m);
        self.best.retain(|(_, t)| *t != take);
        self.best.extend(own.iter().map(|&d| (d, take)));
        self.best.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        // Saturating: `--top` may be as large as usize (every segment), and
        // a wrapped sum would keep too few witnesses, or none.
        self.best.truncate(self.k.saturating_add(self.m));
    }
}

impl Bound {
    /// The K-th smallest distance of a valid witness set: the others', and
    /// the M smallest of this take's earlier and new ones.
    fn tau(&self, local: &[f64]) -> f64 {
        let mut own: Vec<f64> = self.own.iter().chain(local).copied().collect();
        own.sort_by(f64::total_cmp);
        own.truncate(self.m);
        let mut all: Vec<f64> = self.others.iter().copied().chain(own).collect();
        all.sort_by(f64::total_cmp);
        all.get(self.k - 1).map_or(self.seed, |&d| d.min(self.seed))
    }
}

/// A take's separated seeds `(distance, take, start)`, and how many
/// windows were matched to find them.
type TakeSeeds = (Vec<(f64, usize, usize)>, u64);

/// The K-th smallest distance of seed witnesses, found before the scan so
/// that its first tasks are pruned too (else they run unbounded until K
/// witnesses are known, and loosely bounded after). Per take, the windows
/// of the query's own length starting every [`SEED_STRIDE`] rows; best
/// first, each kept if it is far enough from every one kept before (at
/// most M a take); then the best 2K over the library are moved to the
/// best start within R = [`SEED_STRIDE`]/2 rows at any length. Kept that
/// far apart they stay a longest window apart: a witness set of its own
/// (crate docs), so the threshold is the lesser of its and the scan's.
/// Chosen best first, the seeds are the take's best separated windows,
/// which the scan's witnesses (one in each stretch as it goes) are not.
/// Their distances are computed as the scan computes them: the same bits.
/// Returns the threshold and the number of windows matched.
fn seed_tau(
    query: &Query,
    library: &[Series],
    takes: &[usize],
    p: &SearchParams,
    exclude: Option<&Exclude>,
    avx: bool,
) -> (f64, u64) {
    let (lmax, r) = (query.max_len(), SEED_STRIDE / 2);
    let Some(sc) = query.scales.iter().find(|s| s.len == query.len).or(query.scales.first()) else {
        return (f64::INFINITY, 0);
    };
    let per_take = p.kept_per_take();
    // Windows `len + gap` apart: fewer than K seeds in all bound nothing.
    let gap = 2 * lmax - sc.len + 2 * r;
    let most: usize = takes.iter().map(|&t| library[t].len().div_ceil(sc.len + gap).min(per_take)).sum();
    if most < p.top {
        return (f64::INFINITY, 0);
    }
    let scan = SeedScan { query, library, sc, exclude, lmax, avx };
    let per: Vec<TakeSeeds> = takes.par_iter().map(|&t| scan.of_take(t, gap, per_take)).collect();
    let mut matched: u64 = per.iter().map(|p| p.1).sum();
    let mut seeds: Vec<(f64, usize, usize)> = per.into_iter().flat_map(|p| p.0).collect();
    seeds.sort_by(|a, b| a.0.total_cmp(&b.0).then((a.1, a.2).cmp(&(b.1, b.2))));
    let best = seeds.len().min(2 * p.top);
    let moved: Vec<(f64, u64)> = seeds[..best]
        .par_iter()
        .map_init(
            || (Buffers::new(lmax), Scratch::default()),
            |(buf, scratch), &seed| scan.moved(seed, r, buf, scratch),
        )
        .collect();
    matched += moved.iter().map(|m| m.1).sum::<u64>();
    let mut all: Vec<f64> = moved.into_iter().map(|m| m.0).chain(seeds[best..].iter().map(|x| x.0)).collect();
    all.sort_by(f64::total_cmp);
    (all.get(p.top - 1).copied().unwrap_or(f64::INFINITY), matched)
}

/// What [`seed_tau`]'s two steps share: the query, its seed scale `sc`
/// and the windows they may not use.
struct SeedScan<'a> {
    query: &'a Query,
    library: &'a [Series],
    sc: &'a Scale,
    exclude: Option<&'a Exclude>,
    lmax: usize,
    avx: bool,
}

impl SeedScan<'_> {
    /// Whether the window `[s, s + len)` of take `t` lies in the take and
    /// outside the excluded rows.
    fn fits(&self, t: usize, s: usize, len: usize) -> bool {
        s + len <= self.library[t].len()
            && !self.exclude.is_some_and(|e| e.take == t && e.rows.start < s + len && s < e.rows.end)
    }

    /// Take `t`'s separated seeds: its windows of the seed length every
    /// [`SEED_STRIDE`] rows, best first, at most `per_take` kept `gap` apart.
    fn of_take(&self, t: usize, gap: usize, per_take: usize) -> TakeSeeds {
        let (library, sc) = (self.library, self.sc);
        let starts: Vec<usize> =
            (0..library[t].len()).step_by(SEED_STRIDE).filter(|&s| self.fits(t, s, sc.len)).collect();
        let (mut buf, mut scratch) = (Buffers::new(self.lmax), Scratch::default());
        let windows = starts.iter().map(|&s| (sc, s));
        let d =
            lanes::run_with(self.avx, Distances { take: &library[t], windows, buf: &mut buf, scratch: &mut scratch });
        let mut cands: Vec<(f64, usize)> = d.into_iter().zip(starts).collect();
        cands.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        // Each may move by R rows and take any length.
        let kept = separated(&cands, sc.len, gap, per_take).into_iter().map(|(d, s)| (d, t, s)).collect();
        (kept, cands.len() as u64)
    }

    /// A seed `(distance, take, start)` moved to its best window starting
    /// within `r` rows, at any of the query's lengths; with the number of
    /// windows matched.
    fn moved(
        &self,
        (d_seed, t, s): (f64, usize, usize),
        r: usize,
        buf: &mut Buffers,
        scratch: &mut Scratch,
    ) -> (f64, u64) {
        let near = self.query.scales.iter().flat_map(|sc| (s.saturating_sub(r)..s + r + 1).map(move |s| (sc, s)));
        let windows = near.filter(|&(sc, s)| self.fits(t, s, sc.len));
        let d = lanes::run_with(self.avx, Distances { take: &self.library[t], windows, buf, scratch });
        (d.iter().fold(d_seed, |best, &x| best.min(x)), d.len() as u64)
    }
}

/// Of windows `(distance, start)` of length `len`, best first, those kept
/// greedily at least `gap` rows from every window kept before, up to `max`.
fn separated(cands: &[(f64, usize)], len: usize, gap: usize, max: usize) -> Vec<(f64, usize)> {
    let mut kept: BTreeMap<usize, f64> = BTreeMap::new();
    for &(d, s) in cands {
        if kept.len() >= max {
            break;
        }
        // Starts closer than `len + gap` on either side share a gap.
        if kept.range(s.saturating_sub(len + gap - 1)..s + len + gap).next().is_none() {
            kept.insert(s, d);
        }
    }
    kept.into_iter().map(|(s, d)| (d, s)).collect()
}

/// [`cascade::window_distance`] of each window `(scale, start)` of `take`,
/// in order.
struct Distances<'a, I> {
    take: &'a Series,
    windows: I,
    buf: &'a mut Buffers,
    scratch: &'a mut Scratch,
}

impl<'a, I: Iterator<Item = (&'a Scale, usize)>> Job for Distances<'a, I> {
    type Out = Vec<f64>;
    #[inline(always)]
    fn run<V: Simd>(self) -> Vec<f64> {
        let Distances { take, windows, buf, scratch } = self;
        // A loop, not `map`: the closure of a `map` is not inlined here.
        let mut out = Vec::new();
        for (sc, s) in windows {
            out.push(window_distance::<V>(sc, take, s, buf, scratch));
        }
        out
    }
}

/// One task's windows through the cascade.
struct Scan<'a> {
    q: &'a Query,
    take: &'a Series,
    task: &'a Task,
    bound: &'a Bound,
    p: &'a SearchParams,
    exclude: Option<Range<usize>>,
    scratch: &'a mut Scratch,
}

impl Job for Scan<'_> {
    type Out = TaskOut;
    #[inline(always)]
    fn run<V: Simd>(self) -> TaskOut {
        let Scan { q, take, task, bound, p, exclude, scratch } = self;
        run_task::<V>(q, take, task, bound, p, exclude, scratch)
    }
}

/// Inlined into [`Scan::run`], so compiled with the lanes' target features.
#[inline(always)]
fn run_task<V: Simd>(
    q: &Query,
    take: &Series,
    task: &Task,
    bound: &Bound,
    p: &SearchParams,
    exclude: Option<Range<usize>>,
    scratch: &mut Scratch,
) -> TaskOut {
    let (n, dim) = (take.len(), q.dim);
    let lmax = q.max_len();
    let mut tau = if p.exhaustive { f64::INFINITY } else { bound.tau(&[]) };
    let mut wit: Vec<(usize, usize, f64)> = Vec::new();
    let mut out = TaskOut { cands: Vec::new(), witnesses: Vec::new(), stats: Stats::default() };
    let mut buf = Buffers::new(lmax);
    // With a path or a shape, the task's rows are copied once; each start
    // rewrites the path columns of the rows after it, each window its shape
    // columns.
    let from = task.starts.start;
    let mut coef = crate::series::Coef::default();
    let mut local = (take.path.is_some() || take.shape.is_some())
        .then(|| take.rows[from * dim..(task.starts.end + lmax).min(n) * dim].to_vec());
    for s in task.starts.clone() {
        if let (Some(buf), Some(path)) = (&mut local, &take.path) {
            let end = (s + lmax).min(n);
            path.restart(
                &mut buf[(s - from) * dim..(end - from) * dim],
                dim,
                &take.rows[s * dim..end * dim],
                path.heading[s],
            );
        }
        for sc in &q.scales {
            let len = sc.len;
            if s + len > n || exclude.as_ref().is_some_and(|e| e.start < s + len && s < e.end) {
                continue;
            }
            out.stats.windows += 1;
            if let (Some(buf), Some(shape)) = (&mut local, &take.shape) {
                // The first and last rows for LB_Kim, the others only if it passes.
                let w = &mut buf[(s - from) * dim..(s + len - from) * dim];
                shape.affine(s..s + len, &mut coef);
                V::write_shape(shape, w, dim, s..s + 1, &coef);
                V::write_shape(shape, &mut w[(len - 1) * dim..], dim, s + len - 1..s + len, &coef);
                let thr = tau * tau * len as f64 * (1.0 + SLACK);
                if !p.exhaustive && lb_kim::<V>(&sc.rows.rows, w, dim, len) > thr {
                    out.stats.count(Some(Stop::Kim));
                    continue;
                }
                V::write_shape(shape, &mut w[dim..], dim, s + 1..s + len - 1, &coef);
            }
            let w = match &local {
                Some(buf) => &buf[(s - from) * dim..(s + len - from) * dim],
                None => &take.rows[s * dim..(s + len) * dim],
            };
            let cost = if p.exhaustive {
                Ok(exact_cost::<V>(sc, w, dim, &mut buf, scratch))
            } else {
                let thr = tau * tau * len as f64 * (1.0 + SLACK);
                cascade::<V>(sc, w, dim, thr, &mut buf, scratch)
            };
            let cost = match cost {
                Ok(c) => {
                    out.stats.count(None);
                    c
                }
                Err(stop) => {
                    out.stats.count(Some(stop));
                    continue;
                }
            };
            let d = (cost / len as f64).sqrt();
            if d > tau {
                continue;
            }
            out.cands.push(Hit { take: task.take, start: s, len, distance: d });
            let eligible =
                (task.starts.start == 0 || s >= task.starts.start + lmax) && (task.last || s + len <= task.starts.end);
            if eligible && add_witness(&mut wit, s, s + len, d, lmax) && !p.exhaustive {
                let local: Vec<f64> = wit.iter().map(|w| w.2).collect();
                tau = tau.min(bound.tau(&local));
            }
        }
    }
    out.witnesses = wit.into_iter().map(|w| w.2).collect();
    out
}

/// Adds window `[s, e)` at distance `d` to the task's witnesses if it keeps
/// them at least `gap` frames apart (replacing the last one when it
/// conflicts only with it and is nearer). Returns whether they changed.
fn add_witness(wit: &mut Vec<(usize, usize, f64)>, s: usize, e: usize, d: f64, gap: usize) -> bool {
    match wit.last() {
        None => {
            wit.push((s, e, d));
            true
        }
        Some(&(_, le, _)) if s >= le + gap => {
            wit.push((s, e, d));
            true
        }
        Some(&(_, _, ld)) if d < ld => {
            let n = wit.len();
            if n >= 2 && s < wit[n - 2].1 + gap {
                return false;
            }
            wit[n - 1] = (s, e, d);
            true
        }
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cascade::window_bounds;
    use motion_model::rng::SplitMix64;

    /// A smooth random walk of `n` frames (so windows resemble each other,
    /// as motion does, and the bounds are tested where they are tight).
    fn walk(rng: &mut SplitMix64, n: usize, dim: usize) -> Series {
        let mut x = vec![0.0f64; dim];
        let mut v = vec![0.0f64; dim];
        let rows: Vec<Vec<f64>> = (0..n)
            .map(|_| {
                for k in 0..dim {
                    v[k] = 0.9 * v[k] + 0.1 * rng.normal();
                    x[k] += v[k];
                }
                x.clone()
            })
            .collect();
        Series::from_rows(&rows)
    }

    #[test]
    fn window_lengths_cover_the_speed_range() {
        assert_eq!(window_lengths(30, 1.25, 0.1), vec![24, 26, 28, 30, 32, 35, 38]);
        assert_eq!(window_lengths(30, 1.0, 0.1), vec![30]);
        assert_eq!(window_lengths(1, 2.0, 0.1), vec![1]);
        let l = window_lengths(100, 2.0, 0.2);
        assert_eq!((l[0], *l.last().unwrap()), (50, 200));
        assert!(l.windows(2).all(|w| w[1] as f64 <= w[0] as f64 * 1.2 + 1.0));
    }

    /// `s` with a path in its columns 0 and 1 (when it has two), turned by
    /// a wandering heading.
    fn with_path(mut s: Series, rng: &mut SplitMix64) -> Series {
        if s.dim >= 2 {
            let mut h = 0.0f64;
            let heading = (0..s.len())
                .map(|_| {
                    h += 0.1 * rng.normal();
                    h
                })
                .collect();
            s.path = Some(crate::series::Path { col: 0, heading });
        }
        s
    }

    /// `s` with shape columns 2.. (when it has more than three), made from
    /// positions that wander on their own.
    fn with_shape(mut s: Series, rng: &mut SplitMix64) -> Series {
        if s.dim > 3 {
            let k = s.dim - 2;
            let cols = (0..k).map(|j| (2 + j, j, 1.0 + j as f64 / k as f64)).collect();
            let pos = walk(rng, s.len(), k).rows;
            s.shape = Some(crate::series::Shape::new(cols, k, pos));
        }
        s
    }

    #[test]
    fn every_bound_is_below_the_banded_dtw() {
        let mut rng = SplitMix64::new(21);
        for case in 0..300 {
            let dim = 1 + rng.below(9);
            let mut take = walk(&mut rng, 200, dim);
            if case % 2 == 1 {
                take = with_path(take, &mut rng);
            }
            if case % 3 == 1 {
                take = with_shape(take, &mut rng);
            }
            let qlen = 2 + rng.below(40);
            let qs = rng.below(200 - qlen);
            // The query: a window of the take, noisy (so some bounds are tight),
            // or an unrelated walk.
            let src = if rng.below(2) == 0 { take.clone() } else { with_path(walk(&mut rng, 200, dim), &mut rng) };
            let mut q = src.window(qs..qs + qlen);
            q.rows.iter_mut().for_each(|v| *v += 0.05 * rng.normal() as f32);
            let band = [0.0, 0.1, 0.3, 1.0][rng.below(4)];
            let query = Query::new(&q, 1.3, band);
            for (si, sc) in query.scales.iter().enumerate() {
                let s = rng.below(200 - sc.len + 1);
                let b = window_bounds(&query, &take, si, s);
                assert!(b.kim <= b.cost, "case {case}: {b:?}");
                assert!(b.keogh_query <= b.cost, "case {case}: {b:?}");
            }
        }
    }

    /// Random-walk takes of `lens` rows, with a path on odd cases and shape
    /// columns on cases not divisible by 3.
    fn takes_of(rng: &mut SplitMix64, lens: &[usize], dim: usize, case: usize) -> Vec<Series> {
        let mut lib: Vec<Series> = lens.iter().map(|&n| walk(rng, n, dim)).collect();
        if case % 2 == 1 {
            lib = lib.into_iter().map(|t| with_path(t, rng)).collect();
        }
        if case % 3 != 0 {
            lib = lib.into_iter().map(|t| with_shape(t, rng)).collect();
        }
        lib
    }

    #[test]
    fn separated_windows_are_kept_best_first_a_gap_apart() {
        // Windows of 10 rows, gap 5: a start within 15 of a kept one is dropped.
        let cands = [(0.1, 50), (0.2, 60), (0.3, 35), (0.4, 34), (0.5, 66), (0.6, 0), (0.7, 100)];
        // 60 and 34 are too near 50 and 35; [35, 45) and [50, 60) are 5 apart.
        assert_eq!(separated(&cands, 10, 5, 3), vec![(0.3, 35), (0.1, 50), (0.5, 66)]);
        assert_eq!(separated(&cands, 10, 5, 9), vec![(0.6, 0), (0.3, 35), (0.1, 50), (0.5, 66), (0.7, 100)]);
    }

    #[test]
    fn the_seed_threshold_bounds_the_kth_segment_and_prunes() {
        let mut rng = SplitMix64::new(8);
        let mut bounded = 0;
        for case in 0..24 {
            let dim = 1 + rng.below(6);
            let short = 30 + rng.below(60);
            let lib = takes_of(&mut rng, &[1500, 200, short], dim, case);
            let qlen = 8 + rng.below(30);
            let qs = rng.below(lib[0].len() - qlen);
            let mut q = lib[0].window(qs..qs + qlen);
            q.rows.iter_mut().for_each(|v| *v += 0.1 * rng.normal() as f32);
            let top = [1, 4, 12, 30][case % 4];
            let per_take = [usize::MAX, 1, 3][case % 3];
            let p = SearchParams { top, per_take, exhaustive: true, ..SearchParams::default() };
            let query = Query::new(&q, p.speed, p.band);
            let takes: Vec<usize> = (0..lib.len()).collect();
            let ex = (case % 4 == 1).then_some(Exclude { take: 0, rows: qs..qs + qlen });
            let (seed, matched) = seed_tau(&query, &lib, &takes, &p, ex.as_ref(), crate::lanes::has_avx());
            assert_eq!(seed.is_finite(), matched > 0, "case {case}");
            let all = search(&query, &lib, &takes, &p, ex.as_ref()).hits;
            // The K-th best segment of the exhaustive scan is at or below the seeds' K-th.
            if let Some(kth) = all.get(top - 1) {
                assert!(kth.distance <= seed, "case {case}: K-th segment {kth:?} above the seed {seed}");
            }
            bounded += usize::from(seed.is_finite());
        }
        // The seeds bound most searches (else the test above shows nothing).
        assert!(bounded >= 12, "only {bounded} of 24 seeded");
    }

    #[test]
    fn the_cascade_returns_what_the_exhaustive_scan_returns() {
        let mut rng = SplitMix64::new(5);
        for case in 0..12 {
            let dim = 1 + rng.below(6);
            // Several takes, one longer than a task, so chunk borders are crossed.
            let lib = takes_of(&mut rng, &[2600, 300, 40, 900], dim, case);
            let qlen = 10 + rng.below(30);
            let src = &lib[rng.below(2)];
            let qs = rng.below(src.len() - qlen);
            let mut q = src.window(qs..qs + qlen);
            q.rows.iter_mut().for_each(|v| *v += 0.1 * rng.normal() as f32);
            let top = [1, 3, 10, 40][case % 4];
            let per_take = [usize::MAX, 1, 2, 5][(case / 4) % 4];
            let base = SearchParams { top, per_take, speed: 1.2, band: 0.1, ..SearchParams::default() };
            let query = Query::new(&q, base.speed, base.band);
            let takes: Vec<usize> = (0..lib.len()).collect();
            let ex = (case % 3 == 0).then_some(Exclude { take: 0, rows: 100..400 });
            let fast = search(&query, &lib, &takes, &base, ex.as_ref());
            let slow = search(&query, &lib, &takes, &SearchParams { exhaustive: true, ..base.clone() }, ex.as_ref());
            assert_eq!(fast.hits, slow.hits, "case {case}");
            // Each distance is that of the window made on its own.
            for h in &fast.hits {
                let si = query.scales.iter().position(|sc| sc.len == h.len).unwrap();
                let t = &lib[h.take];
                let b = window_bounds(&query, t, si, h.start);
                assert!((b.cost / h.len as f64).sqrt() == h.distance, "case {case}: {h:?} vs {b:?}");
            }
            assert_eq!(fast.stats.windows, slow.stats.windows);
            assert!(fast.hits.len() == top.min(slow.hits.len()));
            let pruned = fast.stats.kim + fast.stats.keogh_query + fast.stats.dtw_abandoned;
            eprintln!(
                "case {case}: top {top}, per take {per_take}: pruned {pruned} of {} ({:?})",
                fast.stats.windows, fast.stats
            );
            if top == 1 {
                assert!(pruned > fast.stats.windows / 2, "case {case}: the cascade pruned only {pruned}");
            }
            // Sharding over takes and merging gives the same list.
            let mut merged: Vec<Hit> =
                takes.chunks(2).flat_map(|part| search(&query, &lib, part, &base, ex.as_ref()).hits).collect();
            merged.sort_by(Hit::order);
            merged.truncate(top);
            assert_eq!(merged, fast.hits, "case {case}: shards");
        }
    }

    #[test]
    #[cfg_attr(cpu_lacks_avx, ignore = "CPU lacks avx")]
    fn avx_lanes_give_the_same_bits_as_sse() {
        let mut rng = SplitMix64::new(12);
        for case in 0..8 {
            // One whole chunk of the lanes' 8 and every tail length 1–7, 0.
            let dim = 9 + case;
            let lib = takes_of(&mut rng, &[1500, 200, 700], dim, case);
            let qlen = 10 + rng.below(30);
            let qs = rng.below(lib[0].len() - qlen);
            let mut q = lib[0].window(qs..qs + qlen);
            q.rows.iter_mut().for_each(|v| *v += 0.1 * rng.normal() as f32);
            let p = SearchParams { top: [1, 5, 20, 60][case % 4], per_take: usize::MAX, ..SearchParams::default() };
            let query = Query::new(&q, p.speed, p.band);
            let takes: Vec<usize> = (0..lib.len()).collect();
            let sse = search_in(&query, &lib, &takes, &p, None, false);
            let avx = search_in(&query, &lib, &takes, &p, None, true);
            assert_eq!(sse, avx, "case {case}");
            // The seeds ran too (for 60 they may not fit).
            assert!(sse.stats.seeds > 0 || p.top == 60, "case {case}");
        }
    }

    #[test]
    fn a_window_of_the_take_is_found_at_distance_zero_where_it_is() {
        let mut rng = SplitMix64::new(9);
        let take = walk(&mut rng, 500, 3);
        let q = take.window(120..170);
        let p = SearchParams { top: 3, ..SearchParams::default() };
        let f = search(&Query::new(&q, p.speed, p.band), &[take], &[0], &p, None);
        assert_eq!((f.hits[0].start, f.hits[0].len, f.hits[0].distance), (120, 50, 0.0));
        // The other segments do not share a frame with it or with each other.
        for (i, a) in f.hits.iter().enumerate() {
            for b in &f.hits[i + 1..] {
                assert!(a.end() <= b.start || b.end() <= a.start, "{a:?} overlaps {b:?}");
            }
        }
    }

    #[test]
    fn overlapping_windows_are_suppressed_best_first() {
        let h = |start, len, distance| Hit { take: 0, start, len, distance };
        let c = vec![h(10, 10, 0.5), h(0, 10, 0.2), h(5, 10, 0.1), h(15, 10, 0.3), h(30, 5, 0.9), h(25, 5, 0.4)];
        // 5..15 first; 0..10 and 10..20 share frames with it; 15..25 does not;
        // 25..30 touches 15..25 without sharing a frame.
        assert_eq!(suppress_overlaps(c.clone(), 10), vec![h(5, 10, 0.1), h(15, 10, 0.3), h(25, 5, 0.4), h(30, 5, 0.9)]);
        assert_eq!(suppress_overlaps(c, 2), vec![h(5, 10, 0.1), h(15, 10, 0.3)]);
    }
}
