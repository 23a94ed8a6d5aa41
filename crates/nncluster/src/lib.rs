//! Nearest-Neighbour-rule dynamic clustering, after Liu, Zhuang, Wu, Pan,
//! "3D motion retrieval with motion index tree" (CVIU 2003), §4.1, steps 1–6.
//!
//! The algorithm uses the *ranks* of distances only, so any strictly
//! increasing transform of the distances gives the same clusters:
//!
//! 1. Δ is the distance (sub)matrix handed in (row-major, `n × n`).
//! 2. NN coefficients ([`nn_coefficients`]): `M[i][j]` is the rank of `j`
//!    among `i`'s neighbours, 1 = nearest. `i` itself is not ranked. Equal
//!    distances are ordered by the neighbour's index (the smaller first), so
//!    every rank is a distinct integer 1…n−1.
//! 3. NN values ([`nn_value`]): `L[i][j] = M[i][j] + M[j][i] − 2` for
//!    `i ≠ j`, and the self-connection cost `L[i][i] = 2n`.
//! 4. Every element is connected to the element of least NN value; ties are
//!    broken by the smaller distance `Δ[i][j] + Δ[j][i]`, then by the smaller
//!    index. The connected components are the initial clusters. Because the
//!    self-connection costs `2n` while every other NN value is at most
//!    `2(n−1) − 2`, no element ever connects to itself, so **no initial
//!    cluster is a singleton** (for n ≥ 2) and merging only grows clusters:
//!    the 2n self-cost of the paper is exactly what rules singletons out; no
//!    separate enforcement is needed. (n = 1 gives one cluster of one.)
//! 5. For each cluster ω_i: γ_ij is the least NN value between a member of
//!    ω_i and a member of ω_j, γ_i = min_j γ_ij, and ω_k is the cluster that
//!    attains it (ties: the smaller distance of the pair attaining γ, then the
//!    cluster with the smaller first member). ω_i and ω_k merge when γ_i is
//!    smaller than α_i,max and α_k,max, see [`MergeRule`].
//! 6. Step 5 is repeated until no cluster merges.
//!
//! ## Choices the paper leaves open
//!
//! * **Which reading of "smaller than either of α_i,max and α_k,max"**
//!   ([`MergeRule`]). Default [`MergeRule::Both`]: γ_i < α_i,max **and**
//!   γ_i < α_k,max, the English reading. [`MergeRule::Any`] (γ_i below at
//!   least one of them) is the reading often given to the textbook the
//!   paper cites; it chains clusters together: on the Bandai-Namco library it
//!   tends to merge everything into very few clusters, which leaves an index
//!   tree nothing to prune (figures in docs/nncluster.md and docs/index-tree.md).
//! * **What α_max is** ([`AlphaMax`]). Default [`AlphaMax::Spanning`]: the
//!   largest NN value over the connections that built the cluster — the
//!   step-4 connections of its members plus the γ connection of every merge
//!   that formed it (a spanning tree of the cluster). [`AlphaMax::AllPairs`]
//!   is the largest NN value over all pairs of members, which grows fast with
//!   the cluster size, so clusters keep absorbing neighbours.
//! * **How step 5 is iterated.** Synchronously: in one pass every cluster
//!   finds its ω_k in the clustering at the start of the pass, all the merges
//!   that qualify are applied together (union–find, so ω_i→ω_k and ω_k→ω_j
//!   make one cluster), α_max is brought up to date, and passes repeat until
//!   a pass merges nothing. The result does not depend on the order in which
//!   clusters are visited.
//! * **J_NN** ([`j_nn`]): L_IA is the sum, over unordered pairs `i < j` of
//!   members of the same cluster, of L_ij, plus the self-connection cost 2n
//!   for every singleton cluster (none, for n ≥ 2); L_IR = Σ_i β_i with β_i
//!   of the paper's four cases, using γ_i, ω_k and the α_max of the chosen
//!   [`AlphaMax`]. With a single cluster γ is undefined and β = 0. J_NN is
//!   reported, not minimised: the paper's iteration (steps 4–6) defines the
//!   result.
//!
//! ## Effect of the choices on real data
//!
//! On bandai-namco-1 the "any" reading merges the whole library into one
//! cluster on almost every level, leaving an index tree nothing to prune;
//! "both" with the spanning α_max gives the purest partition on every level,
//! hence the defaults. The figures, per level and option pair, and on the
//! paper's Eq. 6 sum: docs/nncluster.md.
//!
//! ```
//! use nncluster::{nn_cluster, NnOptions};
//! // Two tight pairs far apart on a line: 0, 1 | 10, 11.
//! let x = [0.0, 1.0, 10.0, 11.0_f64];
//! let dist: Vec<f64> = x.iter().flat_map(|a| x.iter().map(move |b| (a - b).abs())).collect();
//! let c = nn_cluster(4, &dist, &NnOptions::default());
//! assert_eq!(c.clusters, vec![vec![0, 1], vec![2, 3]]);
//! assert_eq!(c.alpha_max, vec![0.0, 0.0]);
//! ```
//!
//! ## Cargo features
//!
//! `cli` (default) builds the `nncluster` binary: its argument parsing (clap) and
//! its progress bars (indicatif, through motion-model's `cli`). A library
//! user leaves it out, `nncluster = { …, default-features = false }`, and
//! compiles neither: `cargo tree -p nncluster --no-default-features -e normal`
//! lists no clap and no indicatif.

use serde::{Deserialize, Serialize};
use std::cmp::Ordering;
use std::fmt;
use std::str::FromStr;

/// The reading of step 5's "if γ_i is smaller than either of α_i,max and
/// α_k,max, merge ω_i and ω_k".
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MergeRule {
    /// γ_i < α_i,max and γ_i < α_k,max (English "smaller than either").
    #[default]
    Both,
    /// γ_i < α_i,max or γ_i < α_k,max ("smaller than any one").
    Any,
}

/// What "the maximal connection cost between samples in the cluster" is
/// taken over.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AlphaMax {
    /// The connections that built the cluster (step-4 edges and merge edges).
    #[default]
    Spanning,
    /// Every pair of members.
    AllPairs,
}

impl MergeRule {
    pub fn name(self) -> &'static str {
        match self {
            MergeRule::Both => "both",
            MergeRule::Any => "any",
        }
    }
    fn admits(self, gamma: f64, alpha_i: f64, alpha_k: f64) -> bool {
        match self {
            MergeRule::Both => gamma < alpha_i && gamma < alpha_k,
            MergeRule::Any => gamma < alpha_i || gamma < alpha_k,
        }
    }
}

impl AlphaMax {
    pub fn name(self) -> &'static str {
        match self {
            AlphaMax::Spanning => "spanning",
            AlphaMax::AllPairs => "all-pairs",
        }
    }
}

impl fmt::Display for MergeRule {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}
impl fmt::Display for AlphaMax {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}
impl FromStr for MergeRule {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "both" => Ok(MergeRule::Both),
            "any" => Ok(MergeRule::Any),
            _ => Err(format!("unknown merge rule '{s}' (expected both or any)")),
        }
    }
}
impl FromStr for AlphaMax {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "spanning" => Ok(AlphaMax::Spanning),
            "all-pairs" | "allpairs" | "all_pairs" => Ok(AlphaMax::AllPairs),
            _ => Err(format!("unknown alpha-max '{s}' (expected spanning or all-pairs)")),
        }
    }
}

/// The two open choices of §4.1; the defaults are the faithful reading.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct NnOptions {
    pub merge_rule: MergeRule,
    pub alpha_max: AlphaMax,
}

/// One merge of step 5: cluster `from` (named by its smallest member before
/// the pass) joined its nearest cluster `into`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Merge {
    /// 1-based pass of step 5.
    pub pass: usize,
    /// Smallest member of ω_i.
    pub from: usize,
    /// Smallest member of ω_k.
    pub into: usize,
    /// γ_i.
    pub gamma: f64,
    pub alpha_i: f64,
    pub alpha_k: f64,
    /// The member pair (of ω_i, of ω_k) whose NN value is γ_i: the
    /// connection the merge adds.
    pub edge: (usize, usize),
}

/// The result of [`nn_cluster`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Clustering {
    /// Members sorted; clusters ordered by their smallest member.
    pub clusters: Vec<Vec<usize>>,
    /// J_NN = L_IA + L_IR of the final clustering.
    pub j_nn: f64,
    /// α_max per cluster (in the [`AlphaMax`] sense chosen).
    pub alpha_max: Vec<f64>,
    /// γ_i per cluster; `None` when there is a single cluster.
    pub gamma: Vec<Option<f64>>,
    /// Every merge of step 5, in order.
    pub merges: Vec<Merge>,
    /// L_IA of the final clustering.
    pub l_ia: f64,
    /// L_IR of the final clustering.
    pub l_ir: f64,
    /// β_i per cluster.
    pub beta: Vec<f64>,
    /// ω_k per cluster (index into `clusters`); `None` with a single cluster.
    pub nearest: Vec<Option<usize>>,
    /// Number of step-4 (initial) clusters.
    pub initial_clusters: usize,
}

/// Step 2: `M[i*n + j]` = rank of `j` among `i`'s neighbours (1 = nearest),
/// equal distances ordered by index; the diagonal is 0 (not a neighbour).
pub fn nn_coefficients(n: usize, dist: &[f64]) -> Vec<usize> {
    use rayon::prelude::*;
    assert_eq!(dist.len(), n * n, "distance matrix must be n×n");
    let mut m = vec![0usize; n * n];
    if n == 0 {
        return m;
    }
    // Rows are independent and each is written by exactly one task, so the
    // result is the same for any thread count.
    m.par_chunks_mut(n).enumerate().for_each(|(i, out)| {
        let row = &dist[i * n..(i + 1) * n];
        let mut order: Vec<usize> = (0..n).filter(|&j| j != i).collect();
        order.sort_unstable_by(|&a, &b| row[a].total_cmp(&row[b]).then(a.cmp(&b)));
        for (r, &j) in order.iter().enumerate() {
            out[j] = r + 1;
        }
    });
    m
}

/// Step 3: NN values from NN coefficients, `L[i][j] = M[i][j] + M[j][i] − 2`
/// and the self-connection cost `L[i][i] = 2n`.
pub fn nn_value(n: usize, coeff: &[usize]) -> Vec<usize> {
    assert_eq!(coeff.len(), n * n, "coefficient matrix must be n×n");
    let mut l = vec![0usize; n * n];
    for i in 0..n {
        for j in 0..n {
            l[i * n + j] = if i == j { 2 * n } else { coeff[i * n + j] + coeff[j * n + i] - 2 };
        }
    }
    l
}

/// Union–find with path halving; the representative is the smallest index,
/// so cluster identity never depends on merge order.
struct Dsu(Vec<usize>);
impl Dsu {
    fn find(&mut self, mut x: usize) -> usize {
        while self.0[x] != x {
            self.0[x] = self.0[self.0[x]];
            x = self.0[x];
        }
        x
    }
    fn union(&mut self, a: usize, b: usize) -> bool {
        let (a, b) = (self.find(a), self.find(b));
        if a == b {
            return false;
        }
        let (lo, hi) = if a < b { (a, b) } else { (b, a) };
        self.0[hi] = lo;
        true
    }
}

/// The least connection between two clusters: NN value, then pair distance,
/// then the pair's indices, so the choice is total and deterministic.
#[derive(Clone, Copy, Debug)]
struct Link {
    l: usize,
    d: f64,
    a: usize,
    b: usize,
}
impl Link {
    fn cmp_key(&self, o: &Link) -> Ordering {
        self.l
            .cmp(&o.l)
            .then(self.d.total_cmp(&o.d))
            .then(self.a.min(self.b).cmp(&o.a.min(o.b)))
            .then(self.a.max(self.b).cmp(&o.a.max(o.b)))
    }
}

/// Clusters of `label` (one per element, any ids) as sorted member lists
/// ordered by smallest member.
fn groups(label: &[usize]) -> Vec<Vec<usize>> {
    let mut by: std::collections::BTreeMap<usize, Vec<usize>> = Default::default();
    for (i, &c) in label.iter().enumerate() {
        by.entry(c).or_default().push(i);
    }
    let mut out: Vec<Vec<usize>> = by.into_values().collect();
    out.sort_by_key(|g| g[0]);
    out
}

/// γ: for each cluster (index into `clusters`), its least link to another
/// cluster and which cluster that is. O(n²).
fn nearest_links(n: usize, l: &[usize], dist: &[f64], cluster_of: &[usize], c: usize) -> Vec<Option<(Link, usize)>> {
    let mut best: Vec<Option<(Link, usize)>> = vec![None; c];
    for a in 0..n {
        for b in 0..n {
            let (ca, cb) = (cluster_of[a], cluster_of[b]);
            if ca == cb {
                continue;
            }
            let link = Link { l: l[a * n + b], d: dist[a * n + b] + dist[b * n + a], a, b };
            let better = match &best[ca] {
                None => true,
                Some((cur, ck)) => match link.cmp_key(cur) {
                    Ordering::Less => true,
                    // Same pair quality can only come from the same pair (the
                    // key includes the indices), so this never ties.
                    Ordering::Equal => cb < *ck,
                    Ordering::Greater => false,
                },
            };
            if better {
                best[ca] = Some((link, cb));
            }
        }
    }
    best
}

/// α_max of every cluster under `mode`; `edges` are the connections that built
/// the clusters (used by [`AlphaMax::Spanning`]).
fn alpha_maxes(
    n: usize,
    l: &[usize],
    cluster_of: &[usize],
    c: usize,
    edges: &[(usize, usize)],
    mode: AlphaMax,
) -> Vec<usize> {
    let mut alpha = vec![0usize; c];
    match mode {
        AlphaMax::Spanning => {
            for &(a, b) in edges {
                let ca = cluster_of[a];
                debug_assert_eq!(ca, cluster_of[b]);
                alpha[ca] = alpha[ca].max(l[a * n + b]);
            }
        }
        AlphaMax::AllPairs => {
            for a in 0..n {
                for b in a + 1..n {
                    if cluster_of[a] == cluster_of[b] {
                        let ca = cluster_of[a];
                        alpha[ca] = alpha[ca].max(l[a * n + b]);
                    }
                }
            }
        }
    }
    alpha
}

/// Runs §4.1 steps 2–6 on the row-major `n × n` distance matrix `dist`.
///
/// Distances are compared with `f64::total_cmp`, so `inf` (no admissible
/// match) ranks last; callers should not pass NaN (the CSV reader rejects
/// it), and the diagonal is ignored.
pub fn nn_cluster(n: usize, dist: &[f64], opts: &NnOptions) -> Clustering {
    assert_eq!(dist.len(), n * n, "distance matrix must be n×n");
    if n == 0 {
        return Clustering {
            clusters: vec![],
            j_nn: 0.0,
            alpha_max: vec![],
            gamma: vec![],
            merges: vec![],
            l_ia: 0.0,
            l_ir: 0.0,
            beta: vec![],
            nearest: vec![],
            initial_clusters: 0,
        };
    }
    let coeff = nn_coefficients(n, dist);
    let l = nn_value(n, &coeff);
    let mut forest = initial_forest(n, &l, dist);
    let initial_clusters = forest.partition().clusters.len();

    // Steps 5–6: synchronous passes until nothing merges.
    let mut merges = Vec::new();
    let mut pass = 0;
    loop {
        let part = forest.partition();
        if part.clusters.len() < 2 {
            break;
        }
        pass += 1;
        let new_edges = merge_pass(pass, &part, &l, dist, &forest.edges, opts, &mut merges);
        if new_edges.is_empty() {
            break;
        }
        for (a, b) in new_edges {
            // Both ω_i→ω_k and ω_k→ω_i may be logged; the second adds no edge.
            forest.join(a, b);
        }
    }
    final_clustering(forest, &l, dist, opts.alpha_max, merges, initial_clusters)
}

/// The elements joined so far and the connections that joined them (the
/// spanning edges [`AlphaMax::Spanning`] reads).
struct Forest {
    n: usize,
    dsu: Dsu,
    edges: Vec<(usize, usize)>,
}

impl Forest {
    /// Joins `a` and `b`, recording the edge only when it joins two clusters.
    fn join(&mut self, a: usize, b: usize) {
        if self.dsu.union(a, b) {
            self.edges.push((a, b));
        }
    }

    fn partition(&mut self) -> Partition {
        let roots: Vec<usize> = (0..self.n).map(|i| self.dsu.find(i)).collect();
        let clusters = groups(&roots);
        let mut cluster_of = vec![0usize; self.n];
        for (ci, g) in clusters.iter().enumerate() {
            for &m in g {
                cluster_of[m] = ci;
            }
        }
        Partition { clusters, cluster_of }
    }
}

/// The current clusters (as [`groups`] orders them) and each element's
/// index into them.
struct Partition {
    clusters: Vec<Vec<usize>>,
    cluster_of: Vec<usize>,
}

/// Step 4: each element to its least-NN-value partner.
fn initial_forest(n: usize, l: &[usize], dist: &[f64]) -> Forest {
    let mut forest = Forest { n, dsu: Dsu((0..n).collect()), edges: Vec::with_capacity(n) };
    for i in 0..n {
        let best = (0..n)
            .filter(|&j| j != i)
            .map(|j| Link { l: l[i * n + j], d: dist[i * n + j] + dist[j * n + i], a: i, b: j })
            .min_by(|x, y| x.l.cmp(&y.l).then(x.d.total_cmp(&y.d)).then(x.b.cmp(&y.b)));
        if let Some(b) = best {
            // Unlike a step-5 link, every step-4 choice is kept as an edge
            // (the spanning α_max reads it even when the pair is already joined).
            forest.edges.push((i, b.b));
            forest.dsu.union(i, b.b);
        }
    }
    forest
}

/// One synchronous pass of step 5 over `part` (at least two clusters): logs
/// every admitted merge in `merges` and returns the links they add, none
/// when nothing merges.
fn merge_pass(
    pass: usize,
    part: &Partition,
    l: &[usize],
    dist: &[f64],
    edges: &[(usize, usize)],
    opts: &NnOptions,
    merges: &mut Vec<Merge>,
) -> Vec<(usize, usize)> {
    let (n, c) = (part.cluster_of.len(), part.clusters.len());
    let alpha = alpha_maxes(n, l, &part.cluster_of, c, edges, opts.alpha_max);
    let near = nearest_links(n, l, dist, &part.cluster_of, c);
    let mut new_edges = Vec::new();
    for ci in 0..c {
        let (link, ck) = near[ci].expect("c ≥ 2 gives every cluster a neighbour");
        let gamma = link.l as f64;
        let (ai, ak) = (alpha[ci] as f64, alpha[ck] as f64);
        if opts.merge_rule.admits(gamma, ai, ak) {
            merges.push(Merge {
                pass,
                from: part.clusters[ci][0],
                into: part.clusters[ck][0],
                gamma,
                alpha_i: ai,
                alpha_k: ak,
                edge: (link.a, link.b),
            });
            new_edges.push((link.a, link.b));
        }
    }
    new_edges
}

/// α_max, γ, ω_k and J_NN of the clusters the passes left.
fn final_clustering(
    mut forest: Forest,
    l: &[usize],
    dist: &[f64],
    mode: AlphaMax,
    merges: Vec<Merge>,
    initial_clusters: usize,
) -> Clustering {
    let n = forest.n;
    let Partition { clusters, cluster_of } = forest.partition();
    let c = clusters.len();
    let alpha: Vec<f64> =
        alpha_maxes(n, l, &cluster_of, c, &forest.edges, mode).into_iter().map(|a| a as f64).collect();
    let near = if c >= 2 { nearest_links(n, l, dist, &cluster_of, c) } else { vec![None; c] };
    let gamma: Vec<Option<f64>> = near.iter().map(|x| x.map(|(link, _)| link.l as f64)).collect();
    let nearest: Vec<Option<usize>> = near.iter().map(|x| x.map(|(_, k)| k)).collect();
    let (l_ia, l_ir, beta) = j_nn_parts(n, l, &clusters, &alpha, &gamma, &nearest);
    Clustering {
        clusters,
        j_nn: l_ia + l_ir,
        alpha_max: alpha,
        gamma,
        merges,
        l_ia,
        l_ir,
        beta,
        nearest,
        initial_clusters,
    }
}

/// β_i of the paper's four cases.
pub fn beta(gamma: f64, alpha_i: f64, alpha_k: f64) -> f64 {
    match (gamma > alpha_i, gamma > alpha_k) {
        (true, true) => -((gamma - alpha_i) + (gamma - alpha_k)),
        (false, true) => gamma + alpha_i,
        (true, false) => gamma + alpha_k,
        (false, false) => gamma + alpha_k + alpha_i,
    }
}

fn j_nn_parts(
    n: usize,
    l: &[usize],
    clusters: &[Vec<usize>],
    alpha: &[f64],
    gamma: &[Option<f64>],
    nearest: &[Option<usize>],
) -> (f64, f64, Vec<f64>) {
    let mut l_ia = 0usize;
    for g in clusters {
        if g.len() == 1 {
            l_ia += 2 * n;
        }
        for (x, &a) in g.iter().enumerate() {
            for &b in &g[x + 1..] {
                l_ia += l[a * n + b];
            }
        }
    }
    let betas: Vec<f64> = (0..clusters.len())
        .map(|i| match (gamma[i], nearest[i]) {
            (Some(g), Some(k)) => beta(g, alpha[i], alpha[k]),
            _ => 0.0,
        })
        .collect();
    // Integers throughout, so the sum is exact and order-free.
    (l_ia as f64, betas.iter().sum(), betas)
}

/// J_NN of any clustering of the `n × n` matrix `dist` (clusters as member
/// lists covering 0..n) with α_max taken over all member pairs — the
/// objective of §4.1 for a partition that carries no construction history.
/// [`nn_cluster`] reports J_NN with its own α_max (which for
/// [`AlphaMax::AllPairs`] equals this).
pub fn j_nn(n: usize, dist: &[f64], clusters: &[Vec<usize>]) -> f64 {
    let l = nn_value(n, &nn_coefficients(n, dist));
    let mut cluster_of = vec![usize::MAX; n];
    for (ci, g) in clusters.iter().enumerate() {
        for &m in g {
            cluster_of[m] = ci;
        }
    }
    assert!(cluster_of.iter().all(|&c| c != usize::MAX), "clusters must cover 0..n");
    let c = clusters.len();
    let alpha: Vec<f64> =
        alpha_maxes(n, &l, &cluster_of, c, &[], AlphaMax::AllPairs).into_iter().map(|a| a as f64).collect();
    let near = if c >= 2 { nearest_links(n, &l, dist, &cluster_of, c) } else { vec![None; c] };
    let gamma: Vec<Option<f64>> = near.iter().map(|x| x.map(|(link, _)| link.l as f64)).collect();
    let nearest: Vec<Option<usize>> = near.iter().map(|x| x.map(|(_, k)| k)).collect();
    let (a, r, _) = j_nn_parts(n, &l, clusters, &alpha, &gamma, &nearest);
    a + r
}

#[cfg(test)]
mod tests;

pub mod cli;

/// The `clusters.json` format [`report`] writes (docs/formats.md).
pub const CLUSTERS_FORMAT_VERSION: u32 = 1;

/// The `clusters.json` document (docs/formats.md: `{"format_version": 1,
/// "clusters": [[id, …], …], "j_nn": x}` plus details): `clusters` as id lists, then per cluster its
/// members, α_max, γ, β and nearest cluster, the options, L_IA, L_IR, the
/// number of initial clusters and the merge log with ids. Keys are ordered,
/// so equal inputs give equal bytes.
pub fn report(ids: &[String], c: &Clustering, opts: &NnOptions) -> serde_json::Value {
    use serde_json::json;
    let name = |i: usize| ids[i].clone();
    let clusters: Vec<Vec<String>> = c.clusters.iter().map(|g| g.iter().map(|&i| name(i)).collect()).collect();
    let details: Vec<serde_json::Value> = (0..c.clusters.len())
        .map(|i| {
            json!({
                "members": clusters[i],
                "size": c.clusters[i].len(),
                "alpha_max": c.alpha_max[i],
                "gamma": c.gamma[i],
                "beta": c.beta[i],
                "nearest": c.nearest[i],
            })
        })
        .collect();
    let merges: Vec<serde_json::Value> = c
        .merges
        .iter()
        .map(|m| {
            json!({
                "pass": m.pass,
                "from": name(m.from),
                "into": name(m.into),
                "gamma": m.gamma,
                "alpha_i": m.alpha_i,
                "alpha_k": m.alpha_k,
                "edge": [name(m.edge.0), name(m.edge.1)],
            })
        })
        .collect();
    json!({
        "format_version": CLUSTERS_FORMAT_VERSION,
        "clusters": clusters,
        "j_nn": c.j_nn,
        "l_ia": c.l_ia,
        "l_ir": c.l_ir,
        "options": opts,
        "initial_clusters": c.initial_clusters,
        "cluster_details": details,
        "merges": merges,
    })
}
