//! Leave-one-out evaluation (paper §6.2, Fig. 7) and the key-frame counts of
//! §6.1.
//!
//! # Rules
//!
//! * **Queries.** Every labelled motion whose label is shared by at least
//!   one other motion of the library is a query; a singleton has nothing to
//!   find and would make average precision undefined, so it only serves as a
//!   distractor. Unlabelled motions are distractors too.
//! * **Relevance.** A result is relevant when its label equals the query's.
//! * **Leave-one-out.** The query is passed as `exclude` to the search: it is
//!   neither a candidate nor a voter in the kNN classification of the tree.
//! * **Average precision** is `(1/R) Σ_k rel_k · P@k` over a ranking of
//!   the whole library (minus the query), R the number of relevant motions.
//!   Brute force ranks the library by distance. The tree's ranking is what a
//!   user paging on through its answer would see (for a bounded tree: the
//!   answers for K, 2K, 4K, …, see the crate docs; for a paper tree:)
//!   ([`QueryOptions::rank_all`]): its candidates (reached leaves plus the
//!   top-up to max(K, pool), see [`QueryOptions::pool`]) ranked by
//!   distance, then every other leaf in the
//!   descent's order of preference (siblings of the reached leaf first),
//!   each ranked within itself. So a relevant motion the classification
//!   sent elsewhere is found late, not never, and both PR curves reach
//!   recall 1. `map_returned` is the stricter figure: AP over the
//!   candidates alone, relevant motions outside them adding 0 but counting
//!   in R (for brute force the two are equal).
//! * **P@10** is the share of relevant motions among the first 10 results,
//!   always divided by 10 (a list shorter than 10 counts the missing places
//!   as misses).
//! * **1-NN accuracy**: the share of queries whose first result is relevant.
//! * **11-point interpolated precision**: at recall r = 0, 0.1, …, 1, the
//!   highest precision at any rank whose recall is ≥ r (0 if the ranking
//!   never reaches r), averaged over queries.
//! * **top10_overlap**: for each query, the share of brute force's first
//!   min(10, N−1) results that are also among the tree's first K (the
//!   `--top`, 10 by default); averaged.
//! * **ms_per_query** is the wall time of the query a user runs (`retrieve
//!   query --top K`: kNN descent, then ranking with early abandoning against
//!   the K-th best), measured on its own thread while queries run in
//!   parallel over rayon (so it includes the contention of a busy machine),
//!   averaged. The timed queries of a method run back to back, the tree's
//!   before brute force's, as a user's session of queries would: timed
//!   between the scoring runs, each query followed a whole-library ranking
//!   that left the caches cold, which made a tree query at 30 000 clips
//!   look 25× slower (20.9 against 0.81 ms median, docs/index-tree.md).
//!   The scores come from a second, untimed run that ranks every
//!   candidate; its first K hits are the timed run's (checked in debug
//!   builds). `distance_evals_per_query` counts every elastic distance
//!   evaluated by the timed run, descent votes plus ranking (an abandoned
//!   one counts as one); `candidates_per_query` the motions ranked.
//! * **compare**: each `--compare NAME=dist.csv` matrix is evaluated
//!   leave-one-out from the matrix alone (rows ranked by distance, then id,
//!   the diagonal left out). `compare.elastic` is brute force's figures
//!   unless a matrix is given under that name: brute force ranks by the same
//!   elastic full-body distance (tested equal to evaluating `dist-body.csv`)
//!   — divided by the density divisors when the index holds radii, so the
//!   Makefile passes `dist-body.csv` as `elastic` for a Fig. 7 comparison
//!   on equal terms.
//! * **Query sample** (`--max-queries N`, [`leave_one_out_of`]): on a
//!   library where every query would take too long, every ⌈Q/N⌉-th query in
//!   library order is evaluated, for the tree and for brute force alike;
//!   `settings.max_queries` records it. `ms_per_query_median` is the median
//!   of the timed queries (run with `RAYON_NUM_THREADS=1` for one core).
//! * **build_s** is not measured here: the scripts time parse → index and
//!   pass it in (`--build-s` or `--build-time FILE`); it is `null` otherwise.
//! * **Periodic clips (§6.1)**: a clip is periodic when its label, lower
//!   case, starts with one of [`PERIODIC_PREFIXES`] (walk, run, jog, dash,
//!   hop, sneak, skip, march, hurdle, power-walk, …), which covers
//!   `walk-back` (Bandai-Namco), `jogLeftCircle4StepsRstart` and
//!   `sneak2StepsLStart` (HDM05), CMU's `walk`/`run`.

use crate::query::{QueryOptions, QueryResult};
use motion_model::{DistMatrix, KeyframeRecord, LevelSel};
use rayon::prelude::*;
use serde::Serialize;
use std::collections::{BTreeMap, HashMap};

/// Recall levels of the 11-point interpolated precision.
pub const PR_POINTS: usize = 11;

/// Label prefixes of periodic motions (lower case).
pub const PERIODIC_PREFIXES: &[&str] =
    &["walk", "run", "jog", "dash", "hop", "sneak", "skip", "march", "hurdle", "power-walk", "powerwalk", "stair"];

/// Whether a label names a periodic (cyclic locomotion) motion.
pub fn is_periodic(label: &str) -> bool {
    let l = label.to_ascii_lowercase();
    PERIODIC_PREFIXES.iter().any(|p| l.starts_with(p))
}

/// Scores of one ranking.
#[derive(Clone, Debug, PartialEq)]
pub struct Score {
    pub ap: f64,
    pub p_at_10: f64,
    pub nn1: f64,
    pub pr11: [f64; PR_POINTS],
}

/// Average precision: `(1/R) Σ_k rel_k · P@k`. `rel` is the ranking's
/// relevance flags, best first; `total_relevant` is R (relevant motions not
/// in `rel` add nothing but count).
pub fn average_precision(rel: &[bool], total_relevant: usize) -> f64 {
    if total_relevant == 0 {
        return 0.0;
    }
    let mut hits = 0usize;
    let mut sum = 0.0;
    for (k, &r) in rel.iter().enumerate() {
        if r {
            hits += 1;
            sum += hits as f64 / (k + 1) as f64;
        }
    }
    sum / total_relevant as f64
}

/// Precision among the first `n` places (missing places count as misses).
pub fn precision_at(rel: &[bool], n: usize) -> f64 {
    if n == 0 {
        return 0.0;
    }
    rel.iter().take(n).filter(|&&r| r).count() as f64 / n as f64
}

/// 11-point interpolated precision at recall 0, 0.1, …, 1.
pub fn pr11(rel: &[bool], total_relevant: usize) -> [f64; PR_POINTS] {
    let mut out = [0.0; PR_POINTS];
    if total_relevant == 0 {
        return out;
    }
    // (recall, precision) after each rank.
    let mut hits = 0usize;
    let mut points = Vec::with_capacity(rel.len());
    for (k, &r) in rel.iter().enumerate() {
        hits += r as usize;
        points.push((hits as f64 / total_relevant as f64, hits as f64 / (k + 1) as f64));
    }
    for (i, slot) in out.iter_mut().enumerate() {
        let level = i as f64 / 10.0;
        // A tiny tolerance so that 3/10 counts as reaching recall 0.3.
        *slot = points.iter().filter(|(r, _)| *r >= level - 1e-12).map(|&(_, p)| p).fold(0.0, f64::max);
    }
    out
}

/// All scores of one ranking.
pub fn score(rel: &[bool], total_relevant: usize) -> Score {
    Score {
        ap: average_precision(rel, total_relevant),
        p_at_10: precision_at(rel, 10),
        nn1: if rel.first() == Some(&true) { 1.0 } else { 0.0 },
        pr11: pr11(rel, total_relevant),
    }
}

/// Mean scores over queries (summed in query order: deterministic).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    pub map: f64,
    pub p_at_10: f64,
    pub nn1_accuracy: f64,
    pub pr11: Vec<f64>,
}

pub fn summarize(scores: &[Score]) -> Summary {
    let n = scores.len().max(1) as f64;
    let mut pr = vec![0.0; PR_POINTS];
    for s in scores {
        for (a, b) in pr.iter_mut().zip(&s.pr11) {
            *a += b;
        }
    }
    Summary {
        map: scores.iter().map(|s| s.ap).sum::<f64>() / n,
        p_at_10: scores.iter().map(|s| s.p_at_10).sum::<f64>() / n,
        nn1_accuracy: scores.iter().map(|s| s.nn1).sum::<f64>() / n,
        pr11: pr.into_iter().map(|v| v / n).collect(),
    }
}

/// The queries of a labelled library and, for each, R: the number of other
/// motions with its label.
pub fn queries(labels: &[Option<String>]) -> Vec<(usize, usize)> {
    let mut count: HashMap<&str, usize> = HashMap::new();
    for l in labels.iter().flatten() {
        *count.entry(l.as_str()).or_default() += 1;
    }
    labels
        .iter()
        .enumerate()
        .filter_map(|(i, l)| {
            let c = count[l.as_deref()?];
            (c >= 2).then_some((i, c - 1))
        })
        .collect()
}

/// Relevance flags of a ranking of library indices for query `q`.
pub fn relevance(q: usize, ranking: &[usize], labels: &[Option<String>]) -> Vec<bool> {
    let want = labels[q].as_deref();
    ranking.iter().map(|&m| m != q && want.is_some() && labels[m].as_deref() == want).collect()
}

/// Leave-one-out ranking of one row of a full distance matrix: every other
/// motion by (distance, id).
pub fn matrix_ranking(m: &DistMatrix, q: usize) -> Vec<usize> {
    let row = m.row(q);
    let mut order: Vec<usize> = (0..m.n_cols()).filter(|&j| j != q).collect();
    order.sort_by(|&a, &b| row[a].total_cmp(&row[b]).then_with(|| m.cols[a].cmp(&m.cols[b])));
    order
}

/// Evaluates a brute-force distance matrix of some metric leave-one-out,
/// from the matrix alone (`--compare`). `labels` are those of the
/// matrix's ids, in its order.
pub fn evaluate_matrix(m: &DistMatrix, labels: &[Option<String>]) -> Summary {
    let qs = queries(labels);
    let scores: Vec<Score> =
        qs.par_iter().map(|&(q, r)| score(&relevance(q, &matrix_ranking(m, q), labels), r)).collect();
    summarize(&scores)
}

/// Anything that can answer a query about one of its own motions: the
/// [`crate::Library`], or a stand-in in tests.
pub trait Searcher: Sync {
    fn ids(&self) -> &[String];
    fn labels(&self) -> &[Option<String>];
    /// Query with library motion `q` as the example. `opts.exclude` is set
    /// by the caller.
    fn query_member(&self, q: usize, opts: &QueryOptions) -> QueryResult;
}

/// Figures of one retrieval method (tree or brute force), docs/formats.md.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MethodMetrics {
    pub motions: usize,
    pub queries: usize,
    pub map: f64,
    /// AP over the candidates only (see the module docs).
    pub map_returned: f64,
    pub p_at_10: f64,
    pub nn1_accuracy: f64,
    pub ms_per_query: f64,
    /// The median of the same times.
    pub ms_per_query_median: f64,
    pub distance_evals_per_query: f64,
    /// Motions ranked per query (reached leaves plus top-up; N − 1 for
    /// brute force).
    pub candidates_per_query: f64,
    pub pr11: Vec<f64>,
}

/// Mean key-frame counts per clip.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct KeyframeCounts {
    /// Mean over clips of the full-body key-frame count.
    pub body: f64,
    /// Mean per level.
    pub levels: BTreeMap<String, f64>,
}

/// §6.1: ACE against CE on the periodic clips.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct KeyframeComparison {
    pub rule: String,
    pub clips: usize,
    pub mean_frames: f64,
    pub ace: Option<KeyframeCounts>,
    pub ce: Option<KeyframeCounts>,
}

/// The `metrics.json` format [`Metrics`] is written in (docs/formats.md).
pub const METRICS_FORMAT_VERSION: u32 = 1;

/// `metrics.json` (docs/formats.md).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Metrics {
    pub format_version: u32,
    pub tree: MethodMetrics,
    pub brute: MethodMetrics,
    pub top10_overlap: f64,
    pub build_s: Option<f64>,
    pub compare: BTreeMap<String, Summary>,
    pub keyframes: Option<KeyframeComparison>,
    /// What was run: top, k, beam, pool.
    pub settings: BTreeMap<String, serde_json::Value>,
}

/// The result of a leave-one-out run of tree and brute force.
#[derive(Clone, Debug, PartialEq)]
pub struct LooResult {
    pub tree: MethodMetrics,
    pub brute: MethodMetrics,
    pub top10_overlap: f64,
}

struct OneQuery {
    tree: Score,
    tree_ap_returned: f64,
    brute_ap_returned: f64,
    brute: Score,
    overlap: f64,
    tree_ms: f64,
    brute_ms: f64,
    tree_evals: usize,
    brute_evals: usize,
    tree_cands: usize,
    brute_cands: usize,
}

/// Leave-one-out over every query of `lib` for the tree (with `opts`' top,
/// k, beam) and for brute force. Queries run in parallel; results are
/// collected in query order, so the figures (apart from times) are the same
/// for any thread count.
pub fn leave_one_out(lib: &dyn Searcher, opts: &QueryOptions, progress: bool) -> LooResult {
    leave_one_out_of(lib, opts, progress, None)
}

/// [`leave_one_out`] over at most `max_queries` of the queries: every
/// ⌈Q / max⌉-th in library order (a fixed sample, the same for tree and
/// brute force), for libraries where all Q would take too long.
pub fn leave_one_out_of(
    lib: &dyn Searcher,
    opts: &QueryOptions,
    progress: bool,
    max_queries: Option<usize>,
) -> LooResult {
    let mut qs = queries(lib.labels());
    if let Some(m) = max_queries {
        let step = qs.len().div_ceil(m.max(1)).max(1);
        qs = qs.into_iter().step_by(step).collect();
    }
    let timed = |brute: bool| -> Vec<Timed> { qs.par_iter().map(|&(q, _)| timed_query(lib, opts, q, brute)).collect() };
    let (tree_timed, brute_timed) = (timed(false), timed(true));
    let pb = progress.then(|| motion_model::progress::bar(qs.len() as u64, "queries"));
    let per: Vec<OneQuery> = qs
        .par_iter()
        .zip(tree_timed.par_iter().zip(&brute_timed))
        .map(|(&(q, r), timed)| {
            let one = one_query(lib, opts, q, r, timed);
            if let Some(pb) = &pb {
                pb.inc(1);
            }
            one
        })
        .collect();
    if let Some(pb) = pb {
        pb.finish_and_clear();
    }
    loo_result(lib, &per)
}

/// The user's top-K query of one method (with early abandoning), timed.
struct Timed {
    ms: f64,
    evals: usize,
    hits: Vec<crate::Hit>,
}

fn timed_query(lib: &dyn Searcher, opts: &QueryOptions, q: usize, brute: bool) -> Timed {
    let user = QueryOptions { exclude: Some(q), brute, rank_all: false, ..opts.clone() };
    let t0 = std::time::Instant::now();
    let top_k = lib.query_member(q, &user);
    Timed { ms: t0.elapsed().as_secs_f64() * 1e3, evals: top_k.evals, hits: top_k.hits }
}

/// Library member `q` (with `r` other members of its label) as a query of
/// the tree and of brute force, scored on the whole candidate list; the
/// timed top-K queries are `timed` (tree, brute force), whose hits are the
/// first K of the lists, as exact abandoning promises.
fn one_query(lib: &dyn Searcher, opts: &QueryOptions, q: usize, r: usize, timed: (&Timed, &Timed)) -> OneQuery {
    let labels = lib.labels();
    let run = |brute: bool, t: &Timed| {
        let user = QueryOptions { exclude: Some(q), brute, rank_all: true, ..opts.clone() };
        let all = lib.query_member(q, &user);
        debug_assert_eq!(t.hits[..], all.hits[..t.hits.len()]);
        (all, t.ms, t.evals)
    };
    let (tree, tree_ms, tree_evals) = run(false, timed.0);
    let (brute, brute_ms, brute_evals) = run(true, timed.1);
    let tree_rank: Vec<usize> = tree.hits.iter().map(|h| h.index).collect();
    let brute_rank: Vec<usize> = brute.hits.iter().map(|h| h.index).collect();
    let b10 = &brute_rank[..brute_rank.len().min(10)];
    // What `retrieve query --top K` would return.
    let t10 = &tree_rank[..tree_rank.len().min(opts.top.max(1))];
    let overlap =
        if b10.is_empty() { 1.0 } else { b10.iter().filter(|m| t10.contains(m)).count() as f64 / b10.len() as f64 };
    let tree_rel = relevance(q, &tree_rank, labels);
    let brute_rel = relevance(q, &brute_rank, labels);
    OneQuery {
        tree_ap_returned: average_precision(&tree_rel[..tree.candidates.min(tree_rel.len())], r),
        brute_ap_returned: average_precision(&brute_rel[..brute.candidates.min(brute_rel.len())], r),
        tree: score(&tree_rel, r),
        brute: score(&brute_rel, r),
        overlap,
        tree_ms,
        brute_ms,
        tree_evals,
        brute_evals,
        tree_cands: tree.candidates,
        brute_cands: brute.candidates,
    }
}

/// The queries' figures summed up per method: means over the queries, and
/// the median time.
fn loo_result(lib: &dyn Searcher, per: &[OneQuery]) -> LooResult {
    let n = per.len().max(1) as f64;
    let median = |mut t: Vec<f64>| {
        t.sort_by(f64::total_cmp);
        match t.len() {
            0 => 0.0,
            k if k % 2 == 1 => t[k / 2],
            k => 0.5 * (t[k / 2 - 1] + t[k / 2]),
        }
    };
    let method = |s: Vec<Score>, ap_returned: f64, times: Vec<f64>, evals: usize, cands: usize| {
        let sum = summarize(&s);
        let ms: f64 = times.iter().sum();
        MethodMetrics {
            motions: lib.ids().len(),
            queries: per.len(),
            map: sum.map,
            map_returned: ap_returned / n,
            p_at_10: sum.p_at_10,
            nn1_accuracy: sum.nn1_accuracy,
            ms_per_query: ms / n,
            ms_per_query_median: median(times),
            distance_evals_per_query: evals as f64 / n,
            candidates_per_query: cands as f64 / n,
            pr11: sum.pr11,
        }
    };
    LooResult {
        tree: method(
            per.iter().map(|p| p.tree.clone()).collect(),
            per.iter().map(|p| p.tree_ap_returned).sum(),
            per.iter().map(|p| p.tree_ms).collect(),
            per.iter().map(|p| p.tree_evals).sum(),
            per.iter().map(|p| p.tree_cands).sum(),
        ),
        brute: method(
            per.iter().map(|p| p.brute.clone()).collect(),
            per.iter().map(|p| p.brute_ap_returned).sum(),
            per.iter().map(|p| p.brute_ms).collect(),
            per.iter().map(|p| p.brute_evals).sum(),
            per.iter().map(|p| p.brute_cands).sum(),
        ),
        top10_overlap: per.iter().map(|p| p.overlap).sum::<f64>() / n,
    }
}

/// Mean key-frame counts of `records` restricted to `ids`.
pub fn keyframe_counts(records: &[KeyframeRecord], ids: &[&str]) -> Option<KeyframeCounts> {
    let by_id: HashMap<&str, &KeyframeRecord> = records.iter().map(|r| (r.id.as_str(), r)).collect();
    let picked: Vec<&KeyframeRecord> = ids.iter().filter_map(|id| by_id.get(id).copied()).collect();
    if picked.is_empty() {
        return None;
    }
    let n = picked.len() as f64;
    let mean = |sel: LevelSel| picked.iter().map(|r| r.get(sel).len() as f64).sum::<f64>() / n;
    let levels =
        LevelSel::ALL.iter().filter(|&&s| s != LevelSel::Body).map(|&s| (s.name().to_string(), mean(s))).collect();
    Some(KeyframeCounts { body: mean(LevelSel::Body), levels })
}

/// §6.1 on the periodic clips of a library: `ids`, `labels`, `frames` are
/// the library's; `ace` its key-frames, `ce` those of the CE baseline.
pub fn keyframe_comparison(
    ids: &[String],
    labels: &[Option<String>],
    frames: &[usize],
    ace: &[KeyframeRecord],
    ce: Option<&[KeyframeRecord]>,
) -> KeyframeComparison {
    let periodic: Vec<usize> = (0..ids.len()).filter(|&i| labels[i].as_deref().is_some_and(is_periodic)).collect();
    let pids: Vec<&str> = periodic.iter().map(|&i| ids[i].as_str()).collect();
    let mean_frames = if periodic.is_empty() {
        0.0
    } else {
        periodic.iter().map(|&i| frames[i] as f64).sum::<f64>() / periodic.len() as f64
    };
    KeyframeComparison {
        rule: format!("label (lower case) starts with one of: {}", PERIODIC_PREFIXES.join(", ")),
        clips: periodic.len(),
        mean_frames,
        ace: keyframe_counts(ace, &pids),
        ce: ce.and_then(|ce| keyframe_counts(ce, &pids)),
    }
}

/// The PR curves as CSV rows `curve,recall,precision`.
pub fn pr_csv(curves: &[(String, Vec<f64>)]) -> String {
    use motion_model::matrix::fmt_f64;
    let mut w = csv::Writer::from_writer(Vec::new());
    let in_memory = "a CSV in memory cannot fail to write";
    w.write_record(["curve", "recall", "precision"]).expect(in_memory);
    for (name, pr) in curves {
        for (i, p) in pr.iter().enumerate() {
            w.write_record([name.as_str(), &fmt_f64(i as f64 / 10.0), &fmt_f64(*p)]).expect(in_memory);
        }
    }
    String::from_utf8(w.into_inner().expect(in_memory)).expect("the fields are UTF-8")
}

/// What `retrieve eval` runs.
#[derive(Clone, Debug, Default)]
pub struct EvalRequest {
    /// top, k, beam and pool of the tree queries (`exclude` is set per query).
    pub query: QueryOptions,
    /// Other metrics' brute-force body matrices, by name (`elastic`, `nc`, …).
    pub compare: Vec<(String, std::path::PathBuf)>,
    /// ACE key-frames of the same motions for the §6.1 counts, when the
    /// library's own key-frames are not ACE's (default: the library's).
    pub ace_keyframes: Option<std::path::PathBuf>,
    /// CE key-frames of the same motions (§6.1 counts).
    pub ce_keyframes: Option<std::path::PathBuf>,
    /// Wall seconds parse → index, measured by the caller.
    pub build_s: Option<f64>,
    /// Draw a progress bar.
    pub progress: bool,
    /// Evaluate at most this many queries (a fixed sample, see
    /// [`leave_one_out_of`]); all when `None`.
    pub max_queries: Option<usize>,
}

/// Metrics and the PR curves behind them (`tree`, `brute`, then each
/// compared metric), each 11 precisions at recall 0, 0.1, …, 1.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    pub metrics: Metrics,
    pub curves: Vec<(String, Vec<f64>)>,
}

/// What the tree queries of a library do: `"paper tree"`, `"bounded tree"`,
/// or `"brute force: <why>"` for a library too small for the tree.
pub fn search_kind(tree: &indextree::IndexTree) -> String {
    match (&tree.settings.brute_force, tree.settings.build.paper) {
        (Some(why), _) => format!("brute force: {why}"),
        (None, true) => "paper tree".into(),
        (None, false) => "bounded tree".into(),
    }
}

/// Runs everything of `metrics.json` on a library.
pub fn evaluate(lib: &crate::Library, req: &EvalRequest) -> crate::Result<Evaluation> {
    let (mut compare, compare_curves) = compare_matrices(lib, &req.compare)?;
    let (ace, ce) = (read_keyframes(&req.ace_keyframes)?, read_keyframes(&req.ce_keyframes)?);
    let loo = leave_one_out_of(lib, &req.query, req.progress, req.max_queries);
    let frames: Vec<usize> = (0..lib.len()).map(|i| Ok(lib.motion(i)?.frames)).collect::<crate::Result<_>>()?;
    let own: Vec<KeyframeRecord>;
    let ace = match ace.as_deref() {
        Some(ace) => ace,
        None => {
            own = (0..lib.len()).map(|i| lib.keyframes(i).cloned()).collect::<crate::Result<_>>()?;
            &own
        }
    };
    let keyframes = keyframe_comparison(lib.ids(), lib.labels(), &frames, ace, ce.as_deref());
    let settings = run_settings(lib, req);
    // Brute force *is* the leave-one-out evaluation of the elastic body
    // matrix (tested equal; density-scaled when the index has radii), so
    // `compare.elastic` is filled from it unless a matrix was given under
    // that name.
    if !compare.contains_key("elastic") {
        compare.insert(
            "elastic".to_string(),
            Summary {
                map: loo.brute.map,
                p_at_10: loo.brute.p_at_10,
                nn1_accuracy: loo.brute.nn1_accuracy,
                pr11: loo.brute.pr11.clone(),
            },
        );
    }
    let mut curves = vec![
        ("elastic, tree".to_string(), loo.tree.pr11.clone()),
        ("elastic, brute force".to_string(), loo.brute.pr11.clone()),
    ];
    curves.extend(compare_curves);
    Ok(Evaluation {
        metrics: Metrics {
            format_version: METRICS_FORMAT_VERSION,
            tree: loo.tree,
            brute: loo.brute,
            top10_overlap: loo.top10_overlap,
            build_s: req.build_s,
            compare,
            keyframes: Some(keyframes),
            settings,
        },
        curves,
    })
}

/// The `--compare` matrices' summaries by name, and their PR curves in
/// the order given.
type Compared = (BTreeMap<String, Summary>, Vec<(String, Vec<f64>)>);

/// Each `--compare` matrix evaluated leave-one-out from the matrix alone,
/// its ids labelled from the library.
fn compare_matrices(lib: &crate::Library, matrices: &[(String, std::path::PathBuf)]) -> crate::Result<Compared> {
    let mut compare = BTreeMap::new();
    let mut curves = Vec::new();
    for (name, path) in matrices {
        let m = DistMatrix::read_square(path)?;
        let mut labels = Vec::with_capacity(m.n_cols());
        for id in &m.cols {
            let i = lib.position(id).ok_or_else(|| {
                let id = motion_model::clipped(id);
                crate::RetrieveError::Input(format!("{}:1: id '{id}' is not a motion of the index", path.display()))
            })?;
            labels.push(lib.labels()[i].clone());
        }
        let s = evaluate_matrix(&m, &labels);
        curves.push((name.clone(), s.pr11.clone()));
        compare.insert(name.clone(), s);
    }
    Ok((compare, curves))
}

fn read_keyframes(p: &Option<std::path::PathBuf>) -> crate::Result<Option<Vec<KeyframeRecord>>> {
    Ok(match p {
        Some(p) => Some(motion_model::io::read_jsonl(p)?),
        None => None,
    })
}

/// `metrics.json`'s `settings`: what the tree queries were run with.
fn run_settings(lib: &crate::Library, req: &EvalRequest) -> BTreeMap<String, serde_json::Value> {
    let mut settings = BTreeMap::new();
    settings.insert("top".to_string(), serde_json::json!(req.query.top));
    settings.insert("k".to_string(), serde_json::json!(req.query.k.unwrap_or_else(|| lib.default_k())));
    settings.insert("beam".to_string(), serde_json::json!(req.query.beam.max(1)));
    settings.insert("pool".to_string(), serde_json::json!(req.query.pool));
    settings.insert("ef".to_string(), serde_json::json!(req.query.ef));
    settings.insert("shortlist".to_string(), serde_json::json!(lib.shortlist(&req.query)));
    settings.insert("seeds".to_string(), serde_json::json!(lib.seeds(&req.query)));
    settings.insert("search".to_string(), serde_json::json!(search_kind(&lib.tree)));
    if let Some(m) = req.max_queries {
        settings.insert("max_queries".to_string(), serde_json::json!(m));
    }
    settings
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::query::{self, Hit, LeafRef};

    const T: bool = true;
    const F: bool = false;

    #[test]
    fn average_precision_by_hand() {
        // Relevant at ranks 1, 3, 6 of R = 3: (1/1 + 2/3 + 3/6) / 3.
        let rel = [T, F, T, F, F, T];
        let want = (1.0 + 2.0 / 3.0 + 0.5) / 3.0;
        assert!((average_precision(&rel, 3) - want).abs() < 1e-15);
        // Same list, but a fourth relevant motion was never returned.
        assert!((average_precision(&rel, 4) - want * 3.0 / 4.0).abs() < 1e-15);
        assert_eq!(average_precision(&[T, T], 2), 1.0);
        assert_eq!(average_precision(&[F, F], 2), 0.0);
        assert_eq!(average_precision(&[], 0), 0.0);
    }

    #[test]
    fn precision_at_10_by_hand() {
        let rel = [T, F, T, F, F, T, F, F, F, T, T, T];
        assert_eq!(precision_at(&rel, 10), 0.4);
        assert_eq!(precision_at(&[T, T, T], 10), 0.3);
        assert_eq!(precision_at(&rel, 1), 1.0);
    }

    #[test]
    fn eleven_point_interpolation_by_hand() {
        // R = 2, relevant at ranks 2 and 4: (recall, precision) =
        // (0, 0), (.5, .5), (.5, 1/3), (1, .5). Interpolated: recall ≤ .5
        // takes max(.5, .5) = .5, recall > .5 takes .5 (rank 4).
        let p = pr11(&[F, T, F, T], 2);
        assert_eq!(p, [0.5; 11]);
        // R = 3, relevant at ranks 1, 3; third never found.
        let p = pr11(&[T, F, T, F], 3);
        let mut want = [0.0; 11];
        for (i, w) in want.iter_mut().enumerate() {
            *w = if i <= 3 {
                1.0
            } else if i <= 6 {
                2.0 / 3.0
            } else {
                0.0
            };
        }
        assert_eq!(p, want);
        // Recall 0.3 is reached exactly at 3 of 10 relevant.
        let mut rel = vec![T, T, T];
        rel.extend([F; 7]);
        let p = pr11(&rel, 10);
        assert_eq!(p[3], 1.0);
        assert_eq!(p[4], 0.0);
    }

    #[test]
    fn queries_skip_singletons_and_unlabelled() {
        let labels: Vec<Option<String>> = [Some("walk"), Some("run"), None, Some("walk"), Some("kick"), Some("walk")]
            .iter()
            .map(|l| l.map(String::from))
            .collect();
        assert_eq!(queries(&labels), vec![(0, 2), (3, 2), (5, 2)]);
        assert_eq!(relevance(0, &[3, 1, 2, 5, 0], &labels), vec![T, F, F, T, F]);
    }

    #[test]
    fn matrix_evaluation_by_hand() {
        // a, b walk; c, d run. a's nearest is c (wrong), b's is a, c's d, d's c.
        let ids: Vec<String> = ["a", "b", "c", "d"].iter().map(|s| s.to_string()).collect();
        #[rustfmt::skip]
        let data = vec![
            0.0, 2.0, 1.0, 3.0,
            2.0, 0.0, 3.0, 3.0,
            1.0, 3.0, 0.0, 0.5,
            3.0, 3.0, 0.5, 0.0,
        ];
        let m = DistMatrix::square(ids, data);
        assert_eq!(matrix_ranking(&m, 1), vec![0, 2, 3]);
        // Tie 3.0 between c and d for b is broken by id.
        let labels: Vec<Option<String>> = ["walk", "walk", "run", "run"].iter().map(|s| Some(s.to_string())).collect();
        let s = evaluate_matrix(&m, &labels);
        // APs: a 1/2, b 1, c 1, d 1.
        assert!((s.map - 3.5 / 4.0).abs() < 1e-15);
        assert_eq!(s.nn1_accuracy, 0.75);
        assert!((s.p_at_10 - 0.1).abs() < 1e-15);
    }

    /// A searcher over a distance matrix with a fixed partition into
    /// leaves; the leaf of the query is chosen by a 1-NN vote among the
    /// other motions (so it votes only when `exclude` is honoured).
    struct Fake {
        m: DistMatrix,
        labels: Vec<Option<String>>,
        leaves: Vec<Vec<usize>>,
        honour_exclude: bool,
    }

    impl Searcher for Fake {
        fn ids(&self) -> &[String] {
            &self.m.cols
        }
        fn labels(&self) -> &[Option<String>] {
            &self.labels
        }
        fn query_member(&self, q: usize, opts: &QueryOptions) -> QueryResult {
            let exclude = if self.honour_exclude { opts.exclude } else { None };
            let row = self.m.row(q);
            let paths: Vec<String> = (0..self.leaves.len()).map(|i| i.to_string()).collect();
            let voter =
                (0..row.len()).filter(|&j| Some(j) != exclude).min_by(|&a, &b| row[a].total_cmp(&row[b])).unwrap();
            let mut order: Vec<usize> = (0..self.leaves.len()).collect();
            order.sort_by_key(|&l| !self.leaves[l].contains(&voter));
            let ls: Vec<LeafRef> =
                order.iter().map(|&l| LeafRef { path: &paths[l], members: &self.leaves[l] }).collect();
            let reached = if opts.brute { ls.len() } else { 1 };
            let o = QueryOptions { exclude, ..opts.clone() };
            let r = query::rank_leaves(&ls, reached, &o, &self.m.cols, &mut |j, _| Some(row[j]));
            let leaf_of = vec![String::new(); row.len()];
            let hits: Vec<Hit> = query::hits(&r.order, &self.m.cols, &self.labels, &leaf_of);
            QueryResult { hits, evals: r.evals, descent_evals: 0, reached: vec![], candidates: r.candidates }
        }
    }

    fn duplicated_library(honour_exclude: bool) -> Fake {
        // Two classes of 3; every motion's nearest other motion is of the
        // other class, and each motion is at distance 0 from itself.
        let ids: Vec<String> = (0..6).map(|i| format!("m{i}")).collect();
        let labels = (0..6).map(|i| Some(if i < 3 { "a" } else { "b" }.to_string())).collect();
        let mut data = vec![0.0; 36];
        for i in 0..6 {
            for j in 0..6 {
                data[i * 6 + j] = if i == j {
                    0.0
                } else if (i < 3) == (j < 3) {
                    2.0
                } else if j == (i + 3) % 6 {
                    1.0
                } else {
                    3.0
                };
            }
        }
        Fake { m: DistMatrix::square(ids, data), labels, leaves: vec![vec![0, 1, 2], vec![3, 4, 5]], honour_exclude }
    }

    #[test]
    fn leave_one_out_leaves_the_query_out() {
        let opts = QueryOptions { top: 2, ..Default::default() };
        let honest = leave_one_out(&duplicated_library(true), &opts, false);
        // The 1-NN of every query is its twin of the other class.
        assert_eq!(honest.brute.nn1_accuracy, 0.0);
        assert_eq!(honest.tree.nn1_accuracy, 0.0);
        // The twin votes the query into the other class's leaf, which holds
        // none of its 2 relevant motions (3 ≥ top 2: no top-up); paging on,
        // they come at ranks 4 and 5 of the tree's list.
        assert_eq!(honest.tree.map_returned, 0.0);
        assert!((honest.tree.map - (1.0 / 4.0 + 2.0 / 5.0) / 2.0).abs() < 1e-12);
        assert_eq!(honest.brute.map_returned, honest.brute.map);
        // Brute force: relevant at ranks 2, 3 of R = 2: (1/2 + 2/3) / 2.
        assert!((honest.brute.map - (0.5 + 2.0 / 3.0) / 2.0).abs() < 1e-12);
        assert_eq!(honest.brute.queries, 6);
        // A searcher that lets the query vote for (and find) itself scores
        // differently, so the figures above prove it is left out: brute force
        // pushes the relevant ones to ranks 3, 4; the tree is voted into the
        // right leaf by the query itself.
        let cheat = leave_one_out(&duplicated_library(false), &opts, false);
        assert!((cheat.brute.map - (1.0 / 3.0 + 0.5) / 2.0).abs() < 1e-12);
        assert!((cheat.tree.map - (0.5 + 2.0 / 3.0) / 2.0).abs() < 1e-12);
    }

    #[test]
    fn pr_csv_has_eleven_rows_per_curve() {
        let s = pr_csv(&[("tree".into(), vec![1.0; 11]), ("a,b".into(), vec![0.5; 11])]);
        let lines: Vec<&str> = s.lines().collect();
        assert_eq!(lines.len(), 23);
        assert_eq!(lines[0], "curve,recall,precision");
        assert_eq!(lines[1], "tree,0,1");
        assert_eq!(lines[11], "tree,1,1");
        assert_eq!(lines[12], "\"a,b\",0,0.5");
    }

    #[test]
    fn keyframe_counts_by_hand() {
        let rec = |id: &str, n: usize| {
            let keyframes = LevelSel::ALL.iter().map(|&s| (s, (0..n).collect())).collect();
            KeyframeRecord {
                format_version: motion_model::KEYFRAME_FORMAT_VERSION,
                id: id.into(),
                method: "x".into(),
                keyframes,
                params: serde_json::Value::Null,
                meta: BTreeMap::new(),
            }
        };
        let ids: Vec<String> = ["w1", "w2", "bow", "run"].iter().map(|s| s.to_string()).collect();
        let labels: Vec<Option<String>> =
            ["walk", "walk-back", "bow", "run"].iter().map(|s| Some(s.to_string())).collect();
        let ace = [rec("w1", 2), rec("w2", 4), rec("bow", 9), rec("run", 3)];
        let ce = [rec("w1", 10), rec("w2", 20), rec("bow", 1)];
        let c = keyframe_comparison(&ids, &labels, &[100, 200, 50, 30], &ace, Some(&ce));
        assert_eq!(c.clips, 3);
        assert_eq!(c.mean_frames, 110.0);
        assert_eq!(c.ace.as_ref().unwrap().body, 3.0);
        assert_eq!(c.ace.as_ref().unwrap().levels["L4"], 3.0);
        // CE lacks "run": the mean is over the periodic clips it has.
        assert_eq!(c.ce.as_ref().unwrap().body, 15.0);
        assert!(keyframe_comparison(&ids, &labels, &[1; 4], &ace, None).ce.is_none());
    }

    #[test]
    fn periodic_rule() {
        for l in
            ["walk", "walk-back", "run", "jogLeftCircle4StepsRstart", "sneak2StepsLStart", "dash", "hopBothLegs1hops"]
        {
            assert!(is_periodic(l), "{l}");
        }
        for l in ["bow", "kickLFront1Reps", "squat1Reps", "rotateArmsBothBackward1Reps", "guide"] {
            assert!(!is_periodic(l), "{l}");
        }
    }
}
