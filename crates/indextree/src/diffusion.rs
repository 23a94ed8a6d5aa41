//! Diffusion re-ranking of an answer's head (our addition; the paper ranks
//! by the elastic distance itself, `--paper` or `--diffusion 0` keeps that).
//!
//! A library's motions of one content form chains of near neighbours: a
//! styled walk is far from the query walk but near a plain walk that is
//! near the query. Ranking by the distance alone sees only the first link.
//! Diffusion (manifold ranking: Zhou et al., NIPS 2003; for retrieval,
//! Iscen et al., CVPR 2017) spreads the query's relevance along the library's
//! k-nearest-neighbour graph and ranks by what arrives: the scores
//! `f = (I − αS)⁻¹ y`, `y` the query's indicator, `S = D^-½ W D^-½` the
//! normalised affinities `w_ij = exp(−d_ij² / (σ_i σ_j))` of the graph
//! (edges between a motion and its k nearest, either way; `σ` its distance
//! to its 2nd nearest, a sharp kernel, so that a class of few members is
//! not drowned by the edges its members must have into other classes).
//!
//! The graph is the one the build measured anyway (the neighbour lists with
//! their body distances, stored in `index.json`). A query's head is its
//! answer's first [`Diffusion::seeds`] motions grown along that graph to
//! [`Diffusion::shortlist`] ([`Diffusion::head`]); only the head is
//! re-ranked, on the graph it induces, the query joined to its k nearest
//! seeds, so the search needs no more motions measured exactly than
//! without the re-ranking. The rest of the answer keeps its order. It
//! needs no labels.
//!
//! Measured leave-one-out (docs/retrieval.md), brute force with density
//! scaling, a head of 40 from 10 seeds: bandai-namco-1 mAP 0.783 → 0.806,
//! hdm05-train 0.986 → 0.998, the synthetic library 0.890 → 0.935 (the
//! 40 nearest as the head: 0.807, 0.994, 0.934; the 100 nearest: 0.815,
//! 0.999, 0.937). On libraries cut down to
//! 2, 3 or 8 clips a class (a head of 100) it loses at most 0.003 and gains
//! up to 0.05; a wider kernel (`σ` at the k-th nearest) or a larger α
//! gains as much on the whole libraries and loses up to 0.16 on the small
//! classes.
//!
//! A leave-one-out query is not part of the graph: when the excluded motion
//! is among a motion's k nearest, that motion's edges are its other k
//! nearest (each list stores k + 1).
//!
//! ```
//! use indextree::diffusion::Diffusion;
//! // Motions on a line at 0, 1, 2, 3 and 6; each one's others, nearest first.
//! let x = [0.0f64, 1.0, 2.0, 3.0, 6.0];
//! let lists: Vec<Vec<(usize, f64)>> = (0..5)
//!     .map(|i| {
//!         let mut l: Vec<_> = (0..5).filter(|&j| j != i).map(|j| (j, (x[i] - x[j]).abs())).collect();
//!         l.sort_by(|a, b| a.1.total_cmp(&b.1));
//!         l
//!     })
//!     .collect();
//! let d = Diffusion::from_lists(&lists, 1).unwrap();
//! // A query at 4.4, answered by distance: 3 (1.4), 4 (1.6), 2, 1, 0.
//! let head: Vec<(usize, f64)> = [3, 4, 2, 1, 0].iter().map(|&m| (m, (4.4 - x[m]).abs())).collect();
//! // Motion 2 is 3's nearest neighbour, motion 4 is far from everything:
//! // diffusion puts the chain 3, 2 first.
//! let order = d.rerank(&head, None);
//! assert_eq!((head[order[0]].0, head[order[1]].0), (3, 2));
//! ```

use serde::{Deserialize, Serialize};
use std::collections::HashSet;

/// Default k of the graph: each motion joined to its 9 nearest (the
/// default neighbour lists, G = 10, hold one more for leave-one-out).
pub const DEFAULT_DIFFUSION_K: usize = 9;

/// Default α: how far relevance spreads (0: not at all; towards 1: along
/// ever longer chains). The largest that lost nowhere measured, libraries
/// of 2 clips a class included (docs/retrieval.md).
pub const DEFAULT_ALPHA: f64 = 0.7;

/// Default scale neighbour: `σ` is the distance to the 2nd nearest, so an
/// edge much longer than a motion's nearest links weighs little (a class
/// of a few members is not drowned by its k-nearest edges into others).
pub const DEFAULT_SCALE: usize = 2;

/// Default number of motions in the re-ranked head: the candidate pool
/// `retrieve` measures anyway (its `DEFAULT_POOL`). A head of the 100
/// nearest gains a little more (bandai-namco-1 brute force 0.807 for the
/// 40 nearest, 0.815 for the 100 nearest) for 2.4× the evaluations on
/// 3 000 clips; grown from 10 seeds, a longer head gains nothing (0.805,
/// 0.803, 0.802 at 40, 60, 100 in the prototype; docs/retrieval.md); a
/// head shorter than a class leaves part of it out of the graph (0.800 at
/// 30).
pub const DEFAULT_SHORTLIST: usize = 40;

/// Default number of the head's motions taken from the answer by distance
/// (the seeds); the rest of the head are their neighbours in the stored
/// graph, breadth first ([`Diffusion::head`]). Only the seeds' distances
/// to the query enter the re-ranking, so a search keeps its K = 10 exact,
/// as without the re-ranking, instead of the whole head. Against a head of
/// the 40 nearest (docs/retrieval.md), brute force: bandai-namco-1 0.807 →
/// 0.806, hdm05-train 0.994 → 0.998, synthetic 0.934 → 0.935; within
/// 0.003 or better on the libraries cut to 3 and 8 clips a class.
pub const DEFAULT_SEEDS: usize = 10;

/// The graph of an index's motions (`index.json`'s `diffusion`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Diffusion {
    /// Each motion is joined to its k nearest other motions.
    pub k: usize,
    /// The spreading factor α of `(I − αS)⁻¹ y`, in [0, 1).
    pub alpha: f64,
    /// `σ` of a motion (and of the query) is its distance to its
    /// scale-th nearest (1 ≤ scale ≤ k).
    pub scale: usize,
    /// How many motions the re-ranked head holds.
    pub shortlist: usize,
    /// How many of the head are the answer's first motions by distance;
    /// the rest are their neighbours ([`Diffusion::head`]). 0 (an index of
    /// format version 4): the head is the answer's first `shortlist`.
    #[serde(default)]
    pub seeds: usize,
    /// Per motion, its k + 1 nearest other motions with their body
    /// distances, nearest first (finite distances only).
    pub near: Vec<Vec<(usize, f64)>>,
}

/// Sweeps stop when no score moves by more than this share of the largest
/// (about 40 sweeps at α = 0.7).
const TOLERANCE: f64 = 1e-12;

/// Distances below this count as this in `σ` (the body distances are of
/// order 0.1–10), so k exact copies do not divide by zero.
const SIGMA_FLOOR: f64 = 1e-12;

impl Diffusion {
    /// The graph from neighbour lists with distances, nearest first (each
    /// motion's own, before reverse links). `None` when `k` is 0 or no list
    /// holds a finite distance, with the default α, scale and shortlist.
    ///
    /// `k` is lowered so that every list holds k + 1 entries (one spare for
    /// leave-one-out; a library of 8 motions gets k = 6), as the density
    /// radii do.
    pub fn from_lists(lists: &[Vec<(usize, f64)>], k: usize) -> Option<Diffusion> {
        let k = k.min(lists.iter().map(Vec::len).min()?.saturating_sub(1));
        let near: Vec<Vec<(usize, f64)>> =
            lists.iter().map(|l| l.iter().copied().filter(|p| p.1.is_finite()).take(k + 1).collect()).collect();
        let (alpha, scale, shortlist, seeds) = (DEFAULT_ALPHA, DEFAULT_SCALE.min(k), DEFAULT_SHORTLIST, DEFAULT_SEEDS);
        (k > 0 && near.iter().any(|l| !l.is_empty())).then_some(Diffusion { k, alpha, scale, shortlist, seeds, near })
    }

    /// How many of a head of `len` are seeds when `asked` (or, for `None`,
    /// the graph's own [`Diffusion::seeds`]): 0 means all of it (a format-4
    /// index's head), more than `len` means `len`.
    pub fn seeds_of(&self, len: usize, asked: Option<usize>) -> usize {
        match asked.unwrap_or(self.seeds) {
            0 => len,
            s => s.min(len),
        }
    }

    /// An answer (`answer`: motions by distance, nearest first) with its
    /// head re-ranked: its first `seeds` grown along the graph into a head
    /// of `len` ([`Diffusion::head`]), that head in the order of
    /// [`Diffusion::rerank`], the seeds joined to the query by
    /// `distance(i)`, the body distance of `answer[i]` (asked for `i <
    /// seeds` only); then the rest of `answer` in its order. Head motions
    /// that are not in `answer` come back too, for the caller to measure.
    pub fn rerank_answer(
        &self,
        answer: &[usize],
        distance: impl Fn(usize) -> f64,
        seeds: usize,
        len: usize,
        exclude: Option<usize>,
    ) -> Vec<usize> {
        let seeds = seeds.min(answer.len());
        let mut order = self.rerank_head(&answer[..seeds], distance, len, exclude);
        // A sorted head rather than a hash set: the answer may be a whole
        // library (`tune` ranks every motion), the head is short.
        let mut in_head = order.clone();
        in_head.sort_unstable();
        order.extend(answer.iter().copied().filter(|m| in_head.binary_search(m).is_err()));
        order
    }

    /// The head of [`Diffusion::rerank_answer`] alone: `seeds` grown into
    /// a head of `len` and re-ranked, `distance(i)` the body distance of
    /// `seeds[i]`.
    pub fn rerank_head(
        &self,
        seeds: &[usize],
        distance: impl Fn(usize) -> f64,
        len: usize,
        exclude: Option<usize>,
    ) -> Vec<usize> {
        let head = self.head(seeds, len, exclude);
        let measured: Vec<(usize, f64)> = head
            .iter()
            .enumerate()
            .map(|(i, &m)| (m, if i < seeds.len() { distance(i) } else { f64::INFINITY }))
            .collect();
        self.rerank(&measured, exclude).into_iter().map(|i| head[i]).collect()
    }

    /// The head to re-rank for an answer whose first motions by distance
    /// are `seeds`: the seeds in their order, then their neighbours in the
    /// graph (each motion's k nearest without `exclude`), breadth first in
    /// list order, until `len` motions or no more are reached. A motion
    /// comes once; `exclude` never.
    pub fn head(&self, seeds: &[usize], len: usize, exclude: Option<usize>) -> Vec<usize> {
        let mut head: Vec<usize> = Vec::with_capacity(len);
        let mut seen = HashSet::with_capacity(2 * len);
        seen.extend(exclude);
        head.extend(seeds.iter().copied().filter(|&m| seen.insert(m)).take(len));
        let mut next = 0;
        while head.len() < len && next < head.len() {
            for &(m, _) in self.edges(head[next], exclude) {
                if head.len() < len && seen.insert(m) {
                    head.push(m);
                }
            }
            next += 1;
        }
        head
    }

    /// Motion `m`'s edges: its k nearest without `exclude`.
    fn edges(&self, m: usize, exclude: Option<usize>) -> impl Iterator<Item = &(usize, f64)> {
        self.near[m].iter().filter(move |p| Some(p.0) != exclude).take(self.k)
    }

    /// Motion `m`'s `σ`: its distance to its scale-th nearest (the last
    /// of its edges when it has fewer).
    fn sigma(&self, m: usize, exclude: Option<usize>) -> f64 {
        self.edges(m, exclude).take(self.scale).last().map_or(1.0, |p| p.1).max(SIGMA_FLOOR)
    }

    /// The re-ranked order of an answer's head: `head` holds its motions
    /// with their body distances to the query (the distance itself, not a
    /// scaled one), in the answer's order; the result is a permutation of
    /// `0..head.len()`, by diffusion score, highest first. Motions the
    /// query's relevance does not reach (no path in the head's graph) and
    /// ties keep the answer's order, after the reached ones. A motion whose
    /// distance is not known (infinite: a neighbour [`Diffusion::head`]
    /// added) is not joined to the query; the graph reaches it or not.
    pub fn rerank(&self, head: &[(usize, f64)], exclude: Option<usize>) -> Vec<usize> {
        let w = self.affinities(head, exclude);
        let f = spread(&w, self.alpha);
        let mut order: Vec<usize> = (0..head.len()).collect();
        // A stable sort: equal scores (and the unreached, all 0) keep the
        // answer's order.
        order.sort_by(|&a, &b| f[b].total_cmp(&f[a]));
        order
    }

    /// The affinity lists of the head's graph plus the query (the last
    /// node): library edges between head motions, and the query joined to
    /// its k nearest in the head.
    fn affinities(&self, head: &[(usize, f64)], exclude: Option<usize>) -> Vec<Vec<(usize, f64)>> {
        let n = head.len();
        let mut pos: Vec<(usize, usize)> = head.iter().enumerate().map(|(i, p)| (p.0, i)).collect();
        pos.sort_unstable();
        let at = |m: usize| pos.binary_search_by_key(&m, |p| p.0).ok().map(|i| pos[i].1);
        let sigma: Vec<f64> = head.iter().map(|p| self.sigma(p.0, exclude)).collect();
        let mut w: Vec<Vec<(usize, f64)>> = (0..=n).map(|_| Vec::with_capacity(2 * self.k)).collect();
        let mut join = |i: usize, j: usize, a: f64| {
            // An edge listed both ways is one edge (the same distance).
            if !w[i].iter().any(|e: &(usize, f64)| e.0 == j) {
                w[i].push((j, a));
                w[j].push((i, a));
            }
        };
        for (i, &(m, _)) in head.iter().enumerate() {
            for &(other, d) in self.edges(m, exclude) {
                if let Some(j) = at(other).filter(|&j| j != i) {
                    join(i, j, (-d * d / (sigma[i] * sigma[j])).exp());
                }
            }
        }
        let mut by_distance: Vec<usize> = (0..n).filter(|&i| head[i].1.is_finite()).collect();
        by_distance.sort_by(|&a, &b| head[a].1.total_cmp(&head[b].1).then(a.cmp(&b)));
        by_distance.truncate(self.k);
        let sq = by_distance[..self.scale.min(by_distance.len())].last().map_or(1.0, |&i| head[i].1).max(SIGMA_FLOOR);
        for &i in &by_distance {
            join(n, i, (-head[i].1 * head[i].1 / (sq * sigma[i])).exp());
        }
        w
    }

    /// Invariants a query relies on: one list per motion of `n`, motions in
    /// range and not the motion itself, distances finite, non-negative and
    /// nearest first, `α` in [0, 1), k at most `n` (a query reserves room
    /// for k edges a node).
    pub fn check(&self, n: usize) -> Result<(), String> {
        if self.near.len() != n {
            return Err(format!("diffusion: {} neighbour lists for {n} motions", self.near.len()));
        }
        if !(1..=n).contains(&self.k) || !(1..=self.k).contains(&self.scale) || !(0.0..1.0).contains(&self.alpha) {
            return Err(format!(
                "diffusion: k {}, scale {} and alpha {} (1 ≤ scale ≤ k ≤ {n} motions, 0 ≤ alpha < 1)",
                self.k, self.scale, self.alpha
            ));
        }
        let bad = |m: usize, l: &[(usize, f64)]| {
            l.iter().any(|&(j, d)| j >= n || j == m || !(d.is_finite() && d >= 0.0))
                || l.windows(2).any(|p| p[1].1 < p[0].1)
        };
        match self.near.iter().enumerate().position(|(m, l)| bad(m, l)) {
            Some(m) => Err(format!("diffusion: the neighbour list of motion {m} is out of range or out of order")),
            None => Ok(()),
        }
    }
}

/// The scores `f = (I − αS)⁻¹ y` of the affinity lists `w` (symmetric),
/// `y` the last node's indicator, by Gauss–Seidel sweeps `f_i ← Σ_j αS_ij
/// f_j + y_i`, each using the scores already updated in it (`I − αS` is
/// symmetric positive definite, so they converge; in about half the sweeps
/// of the plain iteration `f ← αSf + y`): every term is non-negative, so a
/// node the last one has no path to scores exactly 0.
fn spread(w: &[Vec<(usize, f64)>], alpha: f64) -> Vec<f64> {
    let n = w.len();
    let scale: Vec<f64> = w
        .iter()
        .map(|l| {
            let deg: f64 = l.iter().map(|e| e.1).sum();
            if deg > 0.0 {
                1.0 / deg.sqrt()
            } else {
                0.0
            }
        })
        .collect();
    // αS once, row after row in one buffer: a sweep is then one
    // multiply-add an edge.
    let mut start = Vec::with_capacity(n + 1);
    let mut s: Vec<(usize, f64)> = Vec::with_capacity(w.iter().map(Vec::len).sum());
    for (i, l) in w.iter().enumerate() {
        start.push(s.len());
        s.extend(l.iter().map(|&(j, a)| (j, alpha * scale[i] * a * scale[j])));
    }
    start.push(s.len());
    let mut f = vec![0.0; n];
    for _ in 0..10_000 {
        let (mut top, mut moved) = (0.0f64, 0.0f64);
        for i in 0..n {
            let y = if i == n - 1 { 1.0 } else { 0.0 };
            let x = s[start[i]..start[i + 1]].iter().map(|&(j, a)| a * f[j]).sum::<f64>() + y;
            top = top.max(x);
            moved = moved.max((x - f[i]).abs());
            f[i] = x;
        }
        if moved <= TOLERANCE * top {
            break;
        }
    }
    f.truncate(n - 1);
    f
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Motions on a line at `x`: each one's others, nearest first.
    fn lists(x: &[f64]) -> Vec<Vec<(usize, f64)>> {
        (0..x.len())
            .map(|i| {
                let mut l: Vec<(usize, f64)> =
                    (0..x.len()).filter(|&j| j != i).map(|j| (j, (x[i] - x[j]).abs())).collect();
                l.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
                l
            })
            .collect()
    }

    fn head(x: &[f64], q: f64, order: &[usize]) -> Vec<(usize, f64)> {
        order.iter().map(|&m| (m, (q - x[m]).abs())).collect()
    }

    /// The scores by a dense solve of `(I − αS) f = y` (Gaussian
    /// elimination): an independent check of the iteration.
    fn solved(w: &[Vec<(usize, f64)>], alpha: f64) -> Vec<f64> {
        let n = w.len();
        let deg: Vec<f64> = w.iter().map(|l| l.iter().map(|e| e.1).sum()).collect();
        let mut a = vec![vec![0.0; n + 1]; n];
        for i in 0..n {
            a[i][i] = 1.0;
            for &(j, v) in &w[i] {
                a[i][j] -= alpha * v / (deg[i] * deg[j]).sqrt();
            }
        }
        a[n - 1][n] = 1.0;
        for c in 0..n {
            let p = (c..n).max_by(|&r, &s| a[r][c].abs().total_cmp(&a[s][c].abs())).unwrap();
            a.swap(c, p);
            for r in 0..n {
                if r != c {
                    let k = a[r][c] / a[c][c];
                    for j in c..=n {
                        a[r][j] -= k * a[c][j];
                    }
                }
            }
        }
        (0..n - 1).map(|i| a[i][n] / a[i][i]).collect()
    }

    #[test]
    fn the_head_is_the_seeds_then_their_neighbours_breadth_first() {
        // A line at 0 … 7; k = 2: 0–1, 0–2; 3 joins 2 and 4; …
        let x: Vec<f64> = (0..8).map(f64::from).collect();
        let d = Diffusion::from_lists(&lists(&x), 2).unwrap();
        // Seeds 4 then 0: 4's nearest (3, 5), then 0's (1, 2), then 3's new one (none: 2 is in).
        assert_eq!(d.head(&[4, 0], 6, None), vec![4, 0, 3, 5, 1, 2]);
        assert_eq!(d.head(&[4, 0], 3, None), vec![4, 0, 3]);
        // Without 3 (left out), 4's nearest are 5 and the spare, 2 (tied
        // with 6, lower index first); 0's add 1; then 5's add 6.
        assert_eq!(d.head(&[4, 0], 6, Some(3)), vec![4, 0, 5, 2, 1, 6]);
        // A seed that repeats, or is the excluded motion, comes once or not at all.
        assert_eq!(d.head(&[4, 4, 3], 2, Some(3)), vec![4, 5]);
        // Everything reached before the head is full: the head is shorter.
        assert_eq!(d.head(&[0], 20, None).len(), 8);
        // seeds == len: the seeds alone.
        assert_eq!(d.head(&[7, 6, 5], 3, None), vec![7, 6, 5]);
        // The seeds asked for (0: the whole head), within the head.
        assert_eq!((d.seeds_of(40, None), d.seeds_of(40, Some(0)), d.seeds_of(5, Some(8))), (DEFAULT_SEEDS, 40, 5));
    }

    #[test]
    fn a_version_4_graph_has_no_seeds() {
        let d = Diffusion::from_lists(&lists(&[0.0, 1.0, 3.0]), 1).unwrap();
        let mut doc = serde_json::to_value(&d).unwrap();
        assert_eq!(doc["seeds"], serde_json::json!(DEFAULT_SEEDS));
        doc.as_object_mut().unwrap().remove("seeds");
        let old: Diffusion = serde_json::from_value(doc).unwrap();
        assert_eq!(old, Diffusion { seeds: 0, ..d });
    }

    #[test]
    fn the_iteration_equals_a_dense_solve() {
        let x = [0.0, 0.4, 1.1, 1.5, 2.6, 3.0, 7.0, 7.2, 8.1];
        let d = Diffusion::from_lists(&lists(&x), 3).unwrap();
        let h = head(&x, 1.3, &[3, 2, 1, 0, 4, 5, 6, 7, 8]);
        let w = d.affinities(&h, None);
        let (f, g) = (spread(&w, 0.9), solved(&w, 0.9));
        for (a, b) in f.iter().zip(&g) {
            assert!((a - b).abs() <= 1e-9 * g[0].abs(), "{f:?} vs {g:?}");
        }
    }

    #[test]
    fn unreached_motions_keep_their_order_after_the_reached() {
        // Two groups, 0–3 and 4–7; the head holds 4 and 5 but not 6 and 7,
        // so 4 and 5 join only each other, and the query at 2.6 joins its
        // k = 3 nearest: 3, 2, 1. 4 and 5 are unreached.
        let x = [0.0, 1.0, 2.0, 3.0, 50.0, 51.0, 52.0, 53.0];
        let d = Diffusion::from_lists(&lists(&x), 3).unwrap();
        let h = head(&x, 2.6, &[3, 2, 1, 0, 4, 5]);
        let motions: Vec<usize> = d.rerank(&h, None).iter().map(|&i| h[i].0).collect();
        assert_eq!(&motions[4..], &[4, 5]);
        assert_eq!(spread(&d.affinities(&h, None), 0.9)[4..], [0.0, 0.0]);
        // α = 0 spreads nothing: every motion scores 0, the answer's order
        // stands.
        let still = Diffusion { alpha: 0.0, ..d.clone() };
        assert_eq!(still.rerank(&h, None), (0..6).collect::<Vec<_>>());
    }

    #[test]
    fn an_excluded_motion_is_not_in_the_graph() {
        let x = [0.0, 1.0, 2.0, 3.0, 4.0];
        let d = Diffusion::from_lists(&lists(&x), 2).unwrap();
        // Leaving out motion 2 gives the graph of the library without it.
        let without: Vec<f64> = vec![0.0, 1.0, 3.0, 4.0];
        let d2 = Diffusion::from_lists(&lists(&without), 2).unwrap();
        let h = head(&x, 0.2, &[0, 1, 3, 4]);
        let h2 = head(&without, 0.2, &[0, 1, 2, 3]);
        let (w, w2) = (d.affinities(&h, Some(2)), d2.affinities(&h2, None));
        let sorted = |w: Vec<Vec<(usize, f64)>>| {
            w.into_iter()
                .map(|mut l| {
                    l.sort_by_key(|e| e.0);
                    l
                })
                .collect::<Vec<_>>()
        };
        assert_eq!(sorted(w), sorted(w2));
    }

    #[test]
    fn check_names_what_is_wrong() {
        let x = [0.0, 1.0, 3.0];
        let d = Diffusion::from_lists(&lists(&x), 1).unwrap();
        d.check(3).unwrap();
        assert!(d.check(4).unwrap_err().contains("3 neighbour lists for 4"));
        let mut bad = d.clone();
        bad.near[1] = vec![(1, 0.5)];
        assert!(bad.check(3).unwrap_err().contains("motion 1"));
        assert!(Diffusion { alpha: 1.0, ..d.clone() }.check(3).is_err());
        let e = Diffusion { k: 1_000_000_000_000, ..d.clone() }.check(3).unwrap_err();
        assert!(e.contains("k 1000000000000") && e.contains("3 motions"), "{e}");
        assert_eq!(Diffusion::from_lists(&lists(&x), 0), None);
        // k is lowered to keep a spare: 3 motions, lists of 2, k = 1.
        assert_eq!(Diffusion::from_lists(&lists(&x), 9).unwrap().k, 1);
        // Infinite distances are left out of the lists.
        let mut l = lists(&x);
        l[2][1].1 = f64::INFINITY;
        assert_eq!(Diffusion::from_lists(&l, 1).unwrap().near[2], vec![(1, 2.0)]);
    }
}
