//! Ranking a query against candidate motions (paper §5, step 3) and the
//! top-up rule that always gives the user K results.
//!
//! This module does not know how distances are computed or how the tree is
//! walked: [`rank_leaves`] takes the leaves of a descent (best first, with how
//! many of them the descent actually reached) and a bounded distance, so the
//! rule is tested here on hand-made data and reused unchanged by
//! [`crate::Library`] with elastic matching and the index tree.

use serde::Serialize;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// What a query asks for.
#[derive(Clone, Debug, PartialEq)]
pub struct QueryOptions {
    /// How many results (K). At least 1.
    pub top: usize,
    /// k of the kNN vote at each inner node (§5 step 2). `None` uses the
    /// index's own `settings.nn`-style default (see [`crate::Library::default_k`]).
    pub k: Option<usize>,
    /// Children followed at each level (B = 1 is the paper).
    pub beam: usize,
    /// Candidate pool P (our addition, not the paper's). Paper tree: the
    /// reached leaves are topped up with whole further leaves, in the
    /// descent's order of preference, until at least max(K, P) motions are
    /// ranked by full-body distance; `pool ≤ top` is the paper's leaf with
    /// the top-up to K; `pool ≥ N` ranks the whole library (brute force).
    /// Bounded tree: the best-first descent stops once max(K, P) motions
    /// are measured ([`indextree::SearchOptions::pool`]).
    pub pool: usize,
    /// Bounded tree: neighbour lists are expanded until the best `ef`
    /// candidates are ([`indextree::SearchOptions::ef`]); 0 expands none.
    pub ef: usize,
    /// An index with a diffusion graph re-ranks a head of this many
    /// motions ([`indextree::diffusion`]); `None`: the index's own
    /// shortlist; 0: none (the answer by distance).
    pub shortlist: Option<usize>,
    /// How many of the head are the answer's first motions by distance,
    /// the rest grown from them along the graph; `None`: the index's own
    /// (all of the head for a format-4 index).
    pub seeds: Option<usize>,
    /// Rank the whole library instead of walking the tree.
    pub brute: bool,
    /// A library motion that must not take part: not in the results, not in
    /// the kNN votes (leave-one-out).
    pub exclude: Option<usize>,
    /// List the whole library (used by `eval`): every candidate ranked, not
    /// only the best `top`, then every other leaf in the descent's order of
    /// preference, each ranked within itself — what a user paging on through
    /// the tree's answer would see. The first `top` hits are the same either
    /// way; [`QueryResult::candidates`] still counts only the candidates.
    pub rank_all: bool,
}

/// The candidate pool of `retrieve query`, `eval` and `render` when
/// `--pool` is not given (4 × the default K of 10). [`QueryOptions::default`]
/// keeps `pool: 0`, the paper's descent. 30 (measured on the paper tree, in
/// docs/retrieve.md) until the `support` family joined the default features:
/// then the bounded tree's top 10 equalled brute force's on 0.940 of the
/// 200 queries of `tests/library.rs` at pool 30 (ef 15 to 30 changed
/// nothing), 0.955 at pool 40 and 0.965 at pool 50, for 39.0, 46.6 and
/// 57.2 distance evaluations; on 3 000 clips pool 50 cost 5 % more than
/// pool 30 (docs/index-tree.md).
pub const DEFAULT_POOL: usize = 40;

/// The `ef` of `retrieve query`, `eval` and `render` when `--ef` is not
/// given (measured in the crate docs). [`QueryOptions::default`] keeps it
/// too: it changes nothing for a paper tree.
pub const DEFAULT_EF: usize = 15;

impl Default for QueryOptions {
    fn default() -> Self {
        QueryOptions {
            top: 10,
            k: None,
            beam: 1,
            pool: 0,
            ef: DEFAULT_EF,
            shortlist: None,
            seeds: None,
            brute: false,
            exclude: None,
            rank_all: false,
        }
    }
}

/// One result line.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Hit {
    /// 1-based.
    pub rank: usize,
    pub id: String,
    pub label: Option<String>,
    /// Full-body elastic distance to the query.
    pub distance: f64,
    /// Path of the leaf of the index tree holding this motion.
    #[serde(rename = "leaf")]
    pub leaf_path: String,
    /// Index of the motion in the library (not written to the outputs).
    #[serde(skip)]
    pub index: usize,
}

/// The answer to a query.
#[derive(Clone, Debug, PartialEq)]
pub struct QueryResult {
    /// Best first: by distance, then by id.
    pub hits: Vec<Hit>,
    /// Distance evaluations in all: the kNN votes of the descent plus the
    /// ranking (an abandoned evaluation counts as one).
    pub evals: usize,
    /// Of which spent in the descent.
    pub descent_evals: usize,
    /// Paths of the leaves the descent reached (all leaves for brute force).
    pub reached: Vec<String>,
    /// Motions ranked (reached leaves plus top-up, minus the excluded one).
    pub candidates: usize,
}

/// One leaf as the ranking sees it.
#[derive(Clone, Debug, PartialEq)]
pub struct LeafRef<'a> {
    pub path: &'a str,
    pub members: &'a [usize],
}

/// The outcome of [`rank_leaves`]: `(motion, distance)` best first.
#[derive(Clone, Debug, PartialEq)]
pub struct Ranked {
    pub order: Vec<(usize, f64)>,
    pub evals: usize,
    pub candidates: usize,
}

/// The candidate set of a query: the first `reached` leaves (those the
/// descent arrived at), then, while they hold fewer than `top` motions other
/// than `exclude`, whole further leaves in the given order (next-best
/// branches first). Whole leaves are added so that the set does not depend
/// on the order of members inside a leaf. Motions are listed once, in leaf
/// order.
pub fn candidates(leaves: &[LeafRef], reached: usize, top: usize, exclude: Option<usize>) -> Vec<usize> {
    let mut out = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for (i, leaf) in leaves.iter().enumerate() {
        if i >= reached && out.len() >= top {
            break;
        }
        for &m in leaf.members {
            if Some(m) != exclude && seen.insert(m) {
                out.push(m);
            }
        }
    }
    out
}

/// A result in the heap: ordered by distance, then id (the public order),
/// so the heap's maximum is the current K-th best.
struct Entry<'a> {
    d: f64,
    id: &'a str,
    m: usize,
}

impl Entry<'_> {
    fn key_cmp(&self, other: &Self) -> Ordering {
        self.d.total_cmp(&other.d).then_with(|| self.id.cmp(other.id)).then(self.m.cmp(&other.m))
    }
}
impl PartialEq for Entry<'_> {
    fn eq(&self, o: &Self) -> bool {
        self.key_cmp(o) == Ordering::Equal
    }
}
impl Eq for Entry<'_> {}
impl PartialOrd for Entry<'_> {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Entry<'_> {
    fn cmp(&self, o: &Self) -> Ordering {
        self.key_cmp(o)
    }
}

/// The smallest float above `b`: passed as the abandoning bound so that a
/// candidate exactly as far as the current K-th best is still evaluated in
/// full (it may win the tie on its id), whichever way the distance treats
/// `d == bound`.
fn bound_above(b: f64) -> f64 {
    if b.is_finite() && b >= 0.0 {
        f64::from_bits(b.to_bits() + 1)
    } else {
        b
    }
}

/// Ranks `cands` by `dist`, keeping the best `keep` by (distance, id).
///
/// `dist(m, bound)` returns the distance to motion `m`, or `None` when it is
/// certainly above `bound` (exact early abandoning, elastic's
/// `distance_bounded`). The bound handed over is the current K-th best once
/// K candidates are known (infinity before), so abandoning never changes
/// the result: the output equals sorting all exact distances.
pub fn rank(cands: &[usize], keep: usize, ids: &[String], dist: &mut dyn FnMut(usize, f64) -> Option<f64>) -> Ranked {
    let keep = keep.max(1);
    let mut heap: BinaryHeap<Entry> = BinaryHeap::with_capacity(keep.min(cands.len()) + 1);
    let mut evals = 0;
    for &m in cands {
        let bound = if heap.len() >= keep { heap.peek().map_or(f64::INFINITY, |e| e.d) } else { f64::INFINITY };
        evals += 1;
        let Some(d) = dist(m, bound_above(bound)) else {
            continue;
        };
        // NaN would break the order; a distance function never returns it,
        // but if one did, treat it as "no admissible match".
        let d = if d.is_nan() { f64::INFINITY } else { d };
        let e = Entry { d, id: &ids[m], m };
        if heap.len() < keep {
            heap.push(e);
        } else if let Some(worst) = heap.peek() {
            if e < *worst {
                heap.pop();
                heap.push(e);
            }
        }
    }
    let order = heap.into_sorted_vec().into_iter().map(|e| (e.m, e.d)).collect();
    Ranked { order, evals, candidates: cands.len() }
}

/// [`candidates`] then [`rank`]: the retrieval step of §5 once the descent
/// has ranked the leaves. The candidate set is topped up to
/// max(K, [`QueryOptions::pool`]) motions; the best K are kept. `rank_all`
/// lists the whole library (see [`QueryOptions::rank_all`]).
pub fn rank_leaves(
    leaves: &[LeafRef],
    reached: usize,
    opts: &QueryOptions,
    ids: &[String],
    dist: &mut dyn FnMut(usize, f64) -> Option<f64>,
) -> Ranked {
    let top = opts.top.max(1);
    let cands = candidates(leaves, reached, top.max(opts.pool), opts.exclude);
    if !opts.rank_all {
        return rank(&cands, top, ids, dist);
    }
    let mut out = rank(&cands, cands.len(), ids, dist);
    let mut seen: std::collections::HashSet<usize> = cands.iter().copied().collect();
    if let Some(x) = opts.exclude {
        seen.insert(x);
    }
    for leaf in leaves {
        let rest: Vec<usize> = leaf.members.iter().copied().filter(|m| seen.insert(*m)).collect();
        if rest.is_empty() {
            continue;
        }
        let r = rank(&rest, rest.len(), ids, dist);
        out.evals += r.evals;
        out.order.extend(r.order);
    }
    out
}

/// The best `keep` of a bounded tree's measured motions (exact
/// distances), by (distance, id): the public order of [`rank`].
pub fn rank_measured(measured: &[(usize, f64)], keep: usize, ids: &[String]) -> Ranked {
    let cands: Vec<usize> = measured.iter().map(|&(m, _)| m).collect();
    let known: std::collections::HashMap<usize, f64> = measured.iter().copied().collect();
    let mut out = rank(&cands, keep, ids, &mut |m, _| known.get(&m).copied());
    out.evals = 0;
    out
}

/// Turns a ranking into numbered hits.
pub fn hits(order: &[(usize, f64)], ids: &[String], labels: &[Option<String>], leaf_of: &[String]) -> Vec<Hit> {
    order
        .iter()
        .enumerate()
        .map(|(r, &(m, d))| Hit {
            rank: r + 1,
            id: ids[m].clone(),
            label: labels[m].clone(),
            distance: d,
            leaf_path: leaf_of[m].clone(),
            index: m,
        })
        .collect()
}

/// Output formats of `retrieve query`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Header `rank,id,label,distance,leaf`.
    Csv,
    /// One object per hit with the same keys.
    Jsonl,
}

/// Writes hits as CSV (`rank,id,label,distance,leaf`; distances in the
/// project's float format, `inf` for no admissible match, empty label when
/// unlabelled).
pub fn write_csv(hits: &[Hit], w: &mut dyn std::io::Write) -> std::io::Result<()> {
    let mut out = csv::Writer::from_writer(w);
    out.write_record(CSV_HEADER)?;
    for h in hits {
        out.write_record(csv_fields(h))?;
    }
    out.flush()
}

const CSV_HEADER: [&str; 5] = ["rank", "id", "label", "distance", "leaf"];

/// A hit's CSV fields, in [`CSV_HEADER`]'s order.
fn csv_fields(h: &Hit) -> [String; 5] {
    let label = h.label.clone().unwrap_or_default();
    [h.rank.to_string(), h.id.clone(), label, motion_model::matrix::fmt_f64(h.distance), h.leaf_path.clone()]
}

/// Writes hits as JSON Lines with the keys of the CSV (`distance` is
/// `null` when infinite, JSON having no infinity).
pub fn write_jsonl(hits: &[Hit], w: &mut dyn std::io::Write) -> std::io::Result<()> {
    for h in hits {
        serde_json::to_writer(&mut *w, h)?;
        writeln!(w)?;
    }
    Ok(())
}

pub fn write_hits(hits: &[Hit], format: Format, w: &mut dyn std::io::Write) -> std::io::Result<()> {
    match format {
        Format::Csv => write_csv(hits, w),
        Format::Jsonl => write_jsonl(hits, w),
    }
}

/// The hits of several queries (each named as the user gave it), in turn:
/// the columns (keys) of [`write_hits`] led by `query`.
pub fn write_answers(
    answers: &[(String, Vec<Hit>)],
    format: Format,
    w: &mut dyn std::io::Write,
) -> std::io::Result<()> {
    #[derive(Serialize)]
    struct Answer<'a> {
        query: &'a str,
        #[serde(flatten)]
        hit: &'a Hit,
    }
    let all = answers.iter().flat_map(|(q, hits)| hits.iter().map(move |hit| Answer { query: q, hit }));
    match format {
        Format::Csv => {
            let mut out = csv::Writer::from_writer(w);
            out.write_record(std::iter::once("query").chain(CSV_HEADER))?;
            for a in all {
                out.write_record(std::iter::once(a.query.to_string()).chain(csv_fields(a.hit)))?;
            }
            out.flush()
        }
        Format::Jsonl => {
            for a in all {
                serde_json::to_writer(&mut *w, &a)?;
                writeln!(w)?;
            }
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use motion_model::rng::SplitMix64;

    fn ids(n: usize) -> Vec<String> {
        (0..n).map(|i| format!("m{i:02}")).collect()
    }

    #[test]
    fn rank_sorts_by_distance_then_id() {
        let ids = ids(5);
        let d = [3.0, 1.0, 2.0, 1.0, f64::INFINITY];
        let r = rank(&[4, 3, 2, 1, 0], 10, &ids, &mut |m, _| Some(d[m]));
        assert_eq!(r.order, vec![(1, 1.0), (3, 1.0), (2, 2.0), (0, 3.0), (4, f64::INFINITY)]);
        assert_eq!(r.evals, 5);
    }

    /// Early abandoning with the K-th best as bound gives exactly the top K
    /// of the full sort, ties included, for a distance that abandons at
    /// `d >= bound` (the stricter of the two conventions).
    #[test]
    fn bounded_ranking_equals_full_sort() {
        let mut rng = SplitMix64::new(11);
        for trial in 0..200 {
            let n = 1 + rng.below(40);
            let ids = ids(n);
            // Few distinct values, so ties are common.
            let d: Vec<f64> = (0..n).map(|_| rng.below(6) as f64 * 0.5).collect();
            let mut cands: Vec<usize> = (0..n).collect();
            for i in (1..n).rev() {
                cands.swap(i, rng.below(i + 1));
            }
            let keep = 1 + rng.below(n + 2);
            let mut abandoned = 0;
            let r = rank(&cands, keep, &ids, &mut |m, bound| {
                if d[m] >= bound {
                    abandoned += 1;
                    None
                } else {
                    Some(d[m])
                }
            });
            let mut want: Vec<(usize, f64)> = (0..n).map(|m| (m, d[m])).collect();
            want.sort_by(|a, b| a.1.total_cmp(&b.1).then(ids[a.0].cmp(&ids[b.0])));
            want.truncate(keep);
            assert_eq!(r.order, want, "trial {trial}");
            assert_eq!(r.evals, n);
            let _ = abandoned;
        }
    }

    fn leaves<'a>(members: &'a [Vec<usize>], paths: &'a [String]) -> Vec<LeafRef<'a>> {
        members.iter().zip(paths).map(|(m, p)| LeafRef { path: p, members: m }).collect()
    }

    #[test]
    fn small_leaf_is_topped_up_from_the_next_leaves_in_order() {
        let members = vec![vec![0, 1], vec![5, 6, 7], vec![2, 3, 4]];
        let paths: Vec<String> = ["0/1", "1/0", "0/0"].iter().map(|s| s.to_string()).collect();
        let ls = leaves(&members, &paths);
        // Reached leaf holds 2, one of which is excluded: add whole leaves.
        assert_eq!(candidates(&ls, 1, 4, Some(1)), vec![0, 5, 6, 7]);
        assert_eq!(candidates(&ls, 1, 5, Some(1)), vec![0, 5, 6, 7, 2, 3, 4]);
        // A big enough leaf is not topped up.
        assert_eq!(candidates(&ls, 1, 2, None), vec![0, 1]);
        // Beam: every reached leaf is ranked even when K is small.
        assert_eq!(candidates(&ls, 2, 1, None), vec![0, 1, 5, 6, 7]);
        // More than the library asks for: everything there is.
        assert_eq!(candidates(&ls, 1, 100, Some(3)), vec![0, 1, 5, 6, 7, 2, 4]);
    }

    #[test]
    fn top_up_always_gives_k_results() {
        let mut rng = SplitMix64::new(5);
        for _ in 0..100 {
            let n = 2 + rng.below(30);
            let ids = ids(n);
            // Random partition into leaves.
            let n_leaves = 1 + rng.below(n);
            let mut members = vec![Vec::new(); n_leaves];
            for m in 0..n {
                members[if m < n_leaves { m } else { rng.below(n_leaves) }].push(m);
            }
            let paths: Vec<String> = (0..n_leaves).map(|i| i.to_string()).collect();
            let ls = leaves(&members, &paths);
            let exclude = Some(rng.below(n));
            let top = 1 + rng.below(n);
            let opts = QueryOptions { top, exclude, ..Default::default() };
            let d: Vec<f64> = (0..n).map(|_| rng.f64()).collect();
            let r = rank_leaves(&ls, 1, &opts, &ids, &mut |m, _| Some(d[m]));
            assert_eq!(r.order.len(), top.min(n - 1));
            assert!(r.order.iter().all(|&(m, _)| Some(m) != exclude));
        }
    }

    #[test]
    fn rank_all_pages_on_leaf_by_leaf() {
        let members = vec![vec![0, 1], vec![5, 6], vec![2, 3, 4]];
        let paths: Vec<String> = ["a", "b", "c"].iter().map(|s| s.to_string()).collect();
        let ls = leaves(&members, &paths);
        let ids = ids(7);
        let d = [0.9, 0.8, 0.1, 0.3, 0.2, 0.5, 0.4];
        // K = 3 tops the reached leaf (0, 1; 1 excluded) up with leaf b;
        // leaf c follows, ranked within itself, though nearer.
        let opts = QueryOptions { top: 3, exclude: Some(1), rank_all: true, ..Default::default() };
        let r = rank_leaves(&ls, 1, &opts, &ids, &mut |m, _| Some(d[m]));
        let order: Vec<usize> = r.order.iter().map(|&(m, _)| m).collect();
        assert_eq!(order, vec![6, 5, 0, 2, 4, 3]);
        assert_eq!(r.candidates, 3);
        let user = rank_leaves(&ls, 1, &QueryOptions { rank_all: false, ..opts }, &ids, &mut |m, _| Some(d[m]));
        assert_eq!(user.order[..], r.order[..3]);
    }

    #[test]
    fn all_leaves_reached_is_brute_force() {
        let members = vec![vec![3, 0], vec![4], vec![1, 2]];
        let paths: Vec<String> = ["a", "b", "c"].iter().map(|s| s.to_string()).collect();
        let ls = leaves(&members, &paths);
        let ids = ids(5);
        let d = [0.4, 0.1, 0.3, 0.2, 0.0];
        let opts = QueryOptions { top: 3, exclude: Some(4), ..Default::default() };
        let tree = rank_leaves(&ls, 3, &opts, &ids, &mut |m, _| Some(d[m]));
        let brute = rank(&[0, 1, 2, 3], 3, &ids, &mut |m, _| Some(d[m]));
        assert_eq!(tree.order, brute.order);
        assert_eq!(tree.order, vec![(1, 0.1), (3, 0.2), (2, 0.3)]);
    }

    #[test]
    fn output_formats() {
        let h = vec![
            Hit {
                rank: 1,
                id: "a,1.bvh".into(),
                label: Some("walk".into()),
                distance: 0.25,
                leaf_path: "0/1".into(),
                index: 3,
            },
            Hit { rank: 2, id: "b.bvh".into(), label: None, distance: f64::INFINITY, leaf_path: "1".into(), index: 0 },
            Hit { rank: 3, id: "c\"d\r.bvh".into(), label: None, distance: 1.0, leaf_path: "2".into(), index: 1 },
        ];
        let mut buf = Vec::new();
        write_hits(&h, Format::Csv, &mut buf).unwrap();
        assert_eq!(
            String::from_utf8(buf).unwrap(),
            "rank,id,label,distance,leaf\n1,\"a,1.bvh\",walk,0.25,0/1\n2,b.bvh,,inf,1\n3,\"c\"\"d\r.bvh\",,1,2\n"
        );
        let mut buf = Vec::new();
        write_hits(&h, Format::Jsonl, &mut buf).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let first: serde_json::Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
        assert_eq!(
            first,
            serde_json::json!({"rank": 1, "id": "a,1.bvh", "label": "walk", "distance": 0.25, "leaf": "0/1"})
        );
        assert!(text.lines().nth(1).unwrap().contains("\"distance\":null"));
        assert_eq!(text.lines().count(), 3);
    }

    /// Random leaves, reached count, exclusion and distances (few distinct
    /// values, so ties matter).
    /// Leaves' members and paths, leaves reached, the excluded motion, and
    /// the distances.
    type Case = (Vec<Vec<usize>>, Vec<String>, usize, Option<usize>, Vec<f64>);

    fn random_case(rng: &mut SplitMix64) -> Case {
        let n = 2 + rng.below(30);
        let n_leaves = 1 + rng.below(n);
        let mut members = vec![Vec::new(); n_leaves];
        for m in 0..n {
            members[if m < n_leaves { m } else { rng.below(n_leaves) }].push(m);
        }
        let paths: Vec<String> = (0..n_leaves).map(|i| i.to_string()).collect();
        let reached = 1 + rng.below(n_leaves);
        let exclude = (rng.below(2) == 0).then(|| rng.below(n));
        let d: Vec<f64> = (0..n).map(|_| rng.below(5) as f64 * 0.25).collect();
        (members, paths, reached, exclude, d)
    }

    /// A pool no larger than K is the paper's descent with the top-up to K:
    /// same candidates, same hits, same evaluations, same paged list.
    #[test]
    fn pool_up_to_k_is_the_old_behaviour() {
        let mut rng = SplitMix64::new(21);
        for trial in 0..300 {
            let (members, paths, reached, exclude, d) = random_case(&mut rng);
            let ls = leaves(&members, &paths);
            let ids = ids(d.len());
            let top = 1 + rng.below(d.len() + 1);
            let rank_all = rng.below(2) == 0;
            let old = QueryOptions { top, exclude, rank_all, ..Default::default() };
            let pooled = QueryOptions { pool: rng.below(top + 1), ..old.clone() };
            let a = rank_leaves(&ls, reached, &old, &ids, &mut |m, _| Some(d[m]));
            let b = rank_leaves(&ls, reached, &pooled, &ids, &mut |m, _| Some(d[m]));
            assert_eq!(a, b, "trial {trial}");
        }
    }

    /// A pool as large as the library ranks everything together: exactly
    /// brute force's ranking, whichever leaf the descent reached.
    #[test]
    fn pool_of_the_whole_library_is_brute_force() {
        let mut rng = SplitMix64::new(22);
        for trial in 0..300 {
            let (members, paths, reached, exclude, d) = random_case(&mut rng);
            let ls = leaves(&members, &paths);
            let n = d.len();
            let ids = ids(n);
            let all: Vec<usize> = (0..n).filter(|&m| Some(m) != exclude).collect();
            for rank_all in [false, true] {
                let top = if rank_all { 1 } else { 1 + rng.below(n) };
                let opts = QueryOptions { top, pool: n + rng.below(3), exclude, rank_all, ..Default::default() };
                let tree = rank_leaves(&ls, reached, &opts, &ids, &mut |m, _| Some(d[m]));
                let keep = if rank_all { all.len() } else { top };
                let brute = rank(&all, keep, &ids, &mut |m, _| Some(d[m]));
                assert_eq!(tree.order, brute.order, "trial {trial}");
                assert_eq!(tree.candidates, all.len());
            }
        }
    }

    #[test]
    fn pool_tops_up_whole_leaves_in_descent_order() {
        let members = vec![vec![0, 1], vec![5, 6, 7], vec![2, 3, 4]];
        let paths: Vec<String> = ["0/1", "1/0", "0/0"].iter().map(|s| s.to_string()).collect();
        let ls = leaves(&members, &paths);
        let ids = ids(8);
        let d = [0.9, 0.8, 0.1, 0.3, 0.2, 0.5, 0.4, 0.6];
        // K = 2 alone ranks the reached leaf {0, 1}; a pool of 3 adds the
        // whole next leaf {5, 6, 7}, but not {2, 3, 4}, though nearer.
        let opts = QueryOptions { top: 2, pool: 3, ..Default::default() };
        let r = rank_leaves(&ls, 1, &opts, &ids, &mut |m, _| Some(d[m]));
        assert_eq!(r.order, vec![(6, 0.4), (5, 0.5)]);
        assert_eq!((r.candidates, r.evals), (5, 5));
        let paper = rank_leaves(&ls, 1, &QueryOptions { pool: 0, ..opts.clone() }, &ids, &mut |m, _| Some(d[m]));
        assert_eq!(paper.order, vec![(1, 0.8), (0, 0.9)]);
        // A pool of 6 reaches the third leaf.
        let r = rank_leaves(&ls, 1, &QueryOptions { pool: 6, ..opts }, &ids, &mut |m, _| Some(d[m]));
        assert_eq!(r.order, vec![(2, 0.1), (4, 0.2)]);
    }

    #[test]
    fn bound_above_is_the_next_float() {
        assert!(bound_above(1.0) > 1.0);
        assert_eq!(bound_above(f64::INFINITY), f64::INFINITY);
        assert_eq!(bound_above(0.0), f64::from_bits(1));
    }
}
