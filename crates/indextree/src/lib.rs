//! The motion index tree of Liu, Zhuang, Wu, Pan, "3D motion retrieval with
//! motion index tree" (CVIU 2003): building it (§4, steps 1–4) and
//! classifying a query down it by the k-Nearest-Neighbour vote (§5) — the
//! **paper tree**, [`build`], `indextree build --paper` — and the
//! **bounded tree**, the default, which keeps the paper's NN-rule
//! partitions but bounds what a node costs and searches so that a query
//! finds what brute force finds at a few percent of its distances.
//!
//! ## The bounded tree (the default; [`build_tree`])
//!
//! * **Fan-out ≤ B** ([`BuildOptions::fanout`], default
//!   [`DEFAULT_FANOUT`] = 16). A node is partitioned by the NN rule of §4.1
//!   on its level's distances as in the paper; when that yields more than
//!   B clusters they are grouped under intermediate nodes by the NN rule on
//!   the clusters' medoids (same level), recursively, so no node compares a
//!   query with more than B·s samples and the depth grows like log_B
//!   ([`bounded`]). By default the level is the full body alone
//!   (`levels: [body]`, split again while a node holds `min_leaf` motions):
//!   every sample a query meets is then also a candidate answer.
//! * **Search** ([`IndexTree::search`], module [`search`]): best-first over
//!   the nodes by the distance to their nearest sample (backtracking into
//!   the next-best branch), until `pool` motions are measured; then the
//!   stored **neighbour lists** (each motion's G = [`DEFAULT_NEIGHBOURS`]
//!   nearest plus up to R = [`DEFAULT_REVERSE`] reverse links) are expanded
//!   from the best candidates until the best `ef` are all expanded.
//! * **Density scaling** ([`BuildOptions::density`], module [`density`]):
//!   the build stores each motion's radius, its distance to its k-th
//!   nearest other motion (from the neighbour lists it computes anyway),
//!   and queries rank by the distance over the radius to the power ¼, so
//!   motions of dense neighbourhoods stop crowding every answer:
//!   brute-force mAP +0.02 on bandai-namco-1, +0.015 on hdm05-train
//!   (docs/retrieval.md). `--density 0` ranks by the distance itself.
//! * **Diffusion re-ranking** ([`BuildOptions::diffusion`], module
//!   [`diffusion`]): the build stores each motion's k + 1 nearest with
//!   their distances, and a query's first 10 motions, grown along these
//!   lists into a head of 40, are re-ranked by diffusion over the graph the
//!   head induces (relevance spreads along chains of near neighbours):
//!   brute-force mAP +0.023 on bandai-namco-1, +0.012 on hdm05-train,
//!   +0.045 on the synthetic library, at under one extra distance
//!   evaluation a query. `--diffusion 0` keeps the answer's order.
//! * **Brute force for small libraries**: below
//!   [`BuildOptions::brute_below`] motions ([`DEFAULT_BRUTE_BELOW`]) the
//!   tree is still built, but `settings.brute_force` says why queries rank
//!   the whole library instead.
//! * **Distances** come through the [`Distances`] trait: stored matrices
//!   ([`dist::Matrices`], CSV or `.npy`) or computed on demand from the
//!   motions and key-frames ([`dist::OnDemand`]); with the latter a library
//!   larger than [`BuildOptions::sample`] is built from a sample without
//!   all n² pairs ([`sampled`]).
//!
//! Measured (docs/index-tree.md, `examples/search_curve.rs`,
//! `scripts/scale.sh`; Intel Xeon, 2 shared cores): on a 3 000-clip
//! synthetic library the defaults measure 82 distances per query instead
//! of 2 999 (37×) at 0.976 top-10 overlap with brute force and mAP within
//! 0.001; 98 of 9 999 at 10 000 clips (0.938 overlap), built from a sample
//! of 2 000 in 68 s of CPU and 0.9 GB. The same page holds the curve of
//! evaluations against overlap the defaults were chosen from, and the
//! sampled build against the exact one.
//!
//! ## The paper tree (`--paper`)
//!
//! ### Building (§4)
//!
//! [`build`] takes one distance matrix per level of the joint hierarchy
//! (L1 = root … L5 = hands; `elastic` writes them) and partitions the
//! library level by level:
//!
//! 1. The root's members (the whole library) are partitioned with
//!    [`nncluster::nn_cluster`] on the **L1** distances.
//! 2. Each resulting sub-set is partitioned on the **L2** distances
//!    *restricted to its members* — the NN ranks are recomputed inside the
//!    sub-set, as §4.1 defines them on "the library" being partitioned — and
//!    so on down to **L5** (steps 2–3).
//! 3. The sub-sets left after L5 are the leaves (step 4).
//!
//! Choices the paper leaves open, and what this crate does:
//!
//! * **Pass-through.** When a level yields a single cluster for a sub-set,
//!   the sub-set is not given a one-child node: the same node tries the next
//!   level. [`Node::level`] is the level that actually split the node, so
//!   levels strictly increase along every path but may skip.
//! * **Minimum leaf size** ([`BuildOptions::min_leaf`], default
//!   [`DEFAULT_MIN_LEAF`] = 10, a result list's length): a sub-set with fewer
//!   members is not split further and becomes a leaf, because a leaf that
//!   cannot fill a result list forces the retrieval to top up from other
//!   leaves anyway. Children of a split may be smaller (§4.1 only guarantees
//!   clusters of ≥ 2).
//! * **The "centroid" of a set of sequences** does not exist, so the centre of
//!   a child is its **medoid**: the member with the least summed distance to
//!   the other members, on the distances of the level that split the parent
//!   (the distances a query will be compared with at that node); ties go to
//!   the smaller motion index. The child's samples are its `s` members
//!   nearest the medoid (the medoid first; ties by index), or all of them
//!   when it has fewer than `s` ([`BuildOptions::s`], default
//!   [`DEFAULT_S`] = 3).
//! * **k** of the kNN vote ([`BuildOptions::k`], default [`DEFAULT_K`] = 3) is
//!   stored in `index.json` for the retrieval.
//! * **Node order**: breadth-first, `nodes[0]` is the root; children are
//!   ordered by their smallest member; `path` is `0.i.j…`, child positions.
//!
//! ### Classifying a query (§5)
//!
//! [`IndexTree::descend`] starts at the root; at a node split on level `l`
//! it measures the query against every sample (`dist(l, motion)`), takes the
//! `k` nearest (ties: smaller distance, then smaller motion index), and
//! counts how many belong to each child (the decision function g_i = k_i).
//! The child with most votes wins. **Vote ties** go to the child whose
//! voters have the smaller summed distance, then to the child whose nearest
//! sample (voter or not) is nearer, then to the earlier child. A motion
//! passed as `exclude` (leave-one-out) is never measured and never votes.
//!
//! `beam = 1` is the paper. A wider beam keeps the `beam` best nodes per
//! round, scored by the product of their vote shares along the path (ties:
//! the parent's rank in the beam, then the child's rank in its parent's
//! vote), until all are leaves. Every leaf then appears once in
//! [`Descent::leaves`]: the beam's leaves first, then the others in
//! **backtracking order** — a depth-first walk from the root that visits the
//! children of every node already voted on in vote order (others in child
//! order), so the siblings of the reached leaf come first, then its parent's
//! siblings, and so on, using only votes already computed.
//!
//! ## `index.json` (docs/formats.md, `format_version` [`FORMAT_VERSION`])
//!
//! [`IndexTree`] serialised: ids, labels (from `motions.jsonl`), the nodes,
//! the neighbour lists of a bounded tree, and [`Settings`]: the build
//! options, `s`, `k`, `min_leaf`, the [`nncluster::NnOptions`], the
//! key-frame parameters (the `params` of the first `keyframes.jsonl`
//! record), the match parameters per level (the JSON of each
//! `dist-*.csv.params.json` sidecar that `elastic` writes, verbatim; the
//! binary refuses a sidecar whose `level` is not the slot it is given for), and the
//! paths of `motions.jsonl` and `keyframes.jsonl` — **relative to the folder
//! holding `index.json`** (absolute when no relative path exists), resolved
//! with [`IndexTree::resolve`]. The library's motions are not embedded;
//! the binary records where each one's record lies in the two files
//! ([`Lines`], format 6), so that a query can read only the motions it
//! measures.
//!
//! ### On real data (paper tree)
//!
//! On bandai-namco-1 the paper tree with the default options measures about
//! 66 of 173 distances per query (beam 1) and reaches a leaf holding another
//! clip of the query's label for two queries in three; the figures for every
//! option pair, `min_child`, `s`, `k` and `min_leaf`, and on synthetic
//! classes: docs/index-tree.md, "The paper tree on real data".
//!
//! ```
//! use indextree::{build, BuildOptions};
//! use motion_model::{DistMatrix, LevelSel};
//! // Four motions: {0,1} and {2,3} far apart on every level.
//! let x = [0.0, 1.0, 10.0, 11.5_f64];
//! let ids: Vec<String> = (0..4).map(|i| format!("m{i}")).collect();
//! let d: Vec<f64> = x.iter().flat_map(|a| x.iter().map(move |b| (a - b).abs())).collect();
//! let m = DistMatrix::square(ids.clone(), d.clone());
//! let levels = [m.clone(), m.clone(), m.clone(), m.clone(), m];
//! let opts = BuildOptions { min_leaf: 2, s: 1, k: 1, ..BuildOptions::paper() };
//! let tree = build(ids, vec![None; 4], &levels, None, &opts).unwrap();
//! assert_eq!(tree.nodes[0].children.len(), 2);
//! // A query at 10.2 is nearest the sample of the second child.
//! let got = tree.descend(1, 1, None, &mut |_level: LevelSel, j: usize| (10.2 - x[j]).abs());
//! assert_eq!(tree.nodes[got.reached[0]].members, vec![2, 3]);
//! ```
//!
//! ## Cargo features
//!
//! `cli` (default) builds the `indextree` binary: its argument parsing (clap) and
//! its progress bars (indicatif, through motion-model's `cli`). A library
//! user leaves it out, `indextree = { …, default-features = false }`, and
//! compiles neither: `cargo tree -p indextree --no-default-features -e normal`
//! lists no clap and no indicatif.

use motion_model::{clipped, DistMatrix, ExitCode, Level, LevelSel, EXIT_BAD_INPUT};
use nncluster::{nn_cluster, NnOptions};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::{Path, PathBuf};

pub mod bounded;
pub mod cli;
pub mod density;
pub mod diffusion;
pub mod dist;
pub mod search;
pub mod show;

pub use dist::Distances;
pub use search::{Found, SearchOptions};

/// Default samples per child.
pub const DEFAULT_S: usize = 3;
/// Default k of the kNN vote.
pub const DEFAULT_K: usize = 3;
/// Default minimum size of a sub-set that is still split.
pub const DEFAULT_MIN_LEAF: usize = 10;
/// Default fan-out bound B of the bounded tree.
pub const DEFAULT_FANOUT: usize = 16;
/// Default length G of each motion's neighbour list.
pub const DEFAULT_NEIGHBOURS: usize = 10;
/// Default number of reverse links added to a neighbour list.
pub const DEFAULT_REVERSE: usize = 5;
/// Default sample size of the build that computes distances on demand.
pub const DEFAULT_SAMPLE: usize = 2000;
/// The `format_version` of `index.json` this crate writes (docs/formats.md).
pub const FORMAT_VERSION: u32 = 6;

#[derive(Debug, thiserror::Error)]
pub enum IndexError {
    #[error(transparent)]
    Model(#[from] motion_model::Error),
    /// Inputs that do not fit together (ids, sizes); the message names the
    /// file where there is one.
    #[error("{0}")]
    Mismatch(String),
    /// An `index.json` that is not a valid tree.
    #[error("{path}: {msg}")]
    Invalid { path: PathBuf, msg: String },
    /// An error of another stage (reading the motions for on-demand
    /// distances), with its exit code.
    #[error("{msg}")]
    Stage { msg: String, code: u8 },
}

impl ExitCode for IndexError {
    fn exit_code(&self) -> u8 {
        match self {
            IndexError::Model(e) => e.exit_code(),
            IndexError::Mismatch(_) | IndexError::Invalid { .. } => EXIT_BAD_INPUT,
            IndexError::Stage { code, .. } => *code,
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct IndexTree {
    /// [`FORMAT_VERSION`]; a file without it is version 1 (a paper tree).
    #[serde(default = "version_1")]
    pub format_version: u32,
    pub ids: Vec<String>,
    pub labels: Vec<Option<String>>,
    /// `nodes[0]` is the root; breadth-first.
    pub nodes: Vec<Node>,
    pub settings: Settings,
    /// Bounded trees: each motion's nearest motions on the ranking level
    /// (the body), nearest first ([`search`]); empty for a paper tree.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub neighbours: Vec<Vec<usize>>,
    /// Bounded trees built with [`BuildOptions::density`]: the radii that
    /// scale the ranking distance ([`density`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density: Option<density::Density>,
    /// Bounded trees built with [`BuildOptions::diffusion`]: the graph that
    /// re-ranks an answer's head ([`diffusion`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub diffusion: Option<diffusion::Diffusion>,
    /// Format 6: where each motion's records lie in `motions.jsonl` and
    /// `keyframes.jsonl` (in `ids` order), so that a query reads only the
    /// motions it measures. `None` when either was read from a stream.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lines: Option<Lines>,
}

/// The records of each motion in the files the index was built from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Lines {
    pub motions: FileLines,
    pub keyframes: FileLines,
}

/// One JSON Lines file as the build read it: its size in bytes (a file of
/// another size is not that file) and each motion's record in it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FileLines {
    pub bytes: u64,
    pub spans: Vec<motion_model::io::Span>,
}

impl FileLines {
    /// One span a motion, each inside the file and after the one before.
    fn check(&self, n: usize, what: &str) -> Result<(), String> {
        if self.spans.len() != n {
            return Err(format!("lines.{what}: {} spans for {n} motions", self.spans.len()));
        }
        let mut next = (1, 0u64);
        for (i, s) in self.spans.iter().enumerate() {
            let end = s.offset.checked_add(s.len).filter(|&e| e <= self.bytes);
            if s.line < next.0 || s.offset < next.1 || end.is_none() {
                return Err(format!("lines.{what}: span {i} overlaps the one before it or lies outside the file"));
            }
            next = (s.line + 1, end.expect("checked") + 1);
        }
        Ok(())
    }
}

fn version_1() -> u32 {
    1
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Node {
    pub depth: usize,
    /// The level whose distances split this node and classify a query at it;
    /// `None` for a leaf.
    pub level: Option<LevelSel>,
    /// Motion indices, sorted.
    pub members: Vec<usize>,
    /// Node indices.
    pub children: Vec<usize>,
    pub samples: Vec<Sample>,
    /// e.g. `"0.2.1"`: the root, its third child, that one's second child.
    pub path: String,
    /// An intermediate node of a bounded tree: it groups clusters of its
    /// parent's partition (no NN-rule split of its own).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub group: bool,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Sample {
    pub motion: usize,
    /// Node index of the child it represents.
    pub child: usize,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Settings {
    /// `motions.jsonl`, relative to the folder of `index.json`.
    pub motions: String,
    /// `keyframes.jsonl`, relative to the folder of `index.json`.
    pub keyframes: String,
    pub keyframe_params: serde_json::Value,
    /// `"L1"`…`"L5"`, `"body"` → the matrix's sidecar parameters.
    pub match_params: BTreeMap<String, serde_json::Value>,
    /// The options the tree was built with (s, k, min_leaf, nn, min_child,
    /// paper, fanout, levels, …), stored as fields of `settings` in
    /// index.json.
    #[serde(flatten)]
    pub build: BuildOptions,
    /// Why queries rank the whole library instead of searching the tree
    /// (a library too small for the tree to win), or `None`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub brute_force: Option<String>,
    /// How the distances of the build were obtained: `"matrices"`, or
    /// `"on demand, exact"` / `"on demand, sampled (S of N)"`, with the
    /// number of distance evaluations.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distances: Option<String>,
}

/// What [`build`] needs besides the matrices.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BuildOptions {
    pub s: usize,
    pub k: usize,
    pub min_leaf: usize,
    pub nn: NnOptions,
    /// An improvement beside the paper, off by default (0): after §4.1 has
    /// partitioned a node, the smallest cluster with fewer than `min_child`
    /// members is merged into its nearest cluster (least NN value between
    /// members, then distance, then index), repeatedly, while two or more
    /// clusters remain. The faithful "both" rule leaves many pairs, each
    /// costing a sample set at its parent; see [`absorb_small`].
    #[serde(default)]
    pub min_child: usize,
    /// The paper's flat tree ([`build`], §4 as written), not the bounded
    /// one. An `index.json` without the field is a paper tree.
    #[serde(default = "yes")]
    pub paper: bool,
    /// Bounded tree: at most this many children per node (B); more
    /// clusters are grouped under intermediate nodes. 0: unbounded.
    #[serde(default)]
    pub fanout: usize,
    /// Bounded tree: the levels that split successive depths (the paper's
    /// L1…L5 order, or the body alone, the default).
    #[serde(default = "paper_levels")]
    pub levels: Vec<LevelSel>,
    /// Bounded tree: the last level splits again any node still holding
    /// `min_leaf` motions or more.
    #[serde(default)]
    pub repeat_last: bool,
    /// Bounded tree: length G of each motion's neighbour list (0: none).
    #[serde(default)]
    pub neighbours: usize,
    /// Bounded tree: reverse links added to each neighbour list, at most
    /// this many ([`search::with_reverse_links`]).
    #[serde(default)]
    pub reverse: usize,
    /// Distances on demand: libraries larger than this are built from a
    /// sample of this size (see [`sampled`]); 0 always builds exactly.
    #[serde(default)]
    pub sample: usize,
    /// Queries rank the whole library by brute force when it holds fewer
    /// motions than this (the tree cannot win there; measured in
    /// docs/index-tree.md).
    #[serde(default)]
    pub brute_below: usize,
    /// Bounded tree: rank by the distance over each motion's radius, the
    /// distance to its k-th nearest other motion, to the power ¼
    /// ([`density`]); this is k (0: rank by the distance itself, as the
    /// paper does; an index without the field has 0).
    #[serde(default)]
    pub density: usize,
    /// Bounded tree: re-rank the head of every answer by diffusion over the
    /// graph joining each motion to its k nearest ([`diffusion`]); this is
    /// k (0: the answer's order stands, as in the paper; an index without
    /// the field has 0).
    #[serde(default)]
    pub diffusion: usize,
}

fn yes() -> bool {
    true
}

fn paper_levels() -> Vec<LevelSel> {
    Level::ALL.iter().map(|&l| LevelSel::Level(l)).collect()
}

/// Default of [`BuildOptions::brute_below`]: a search measures its pool
/// (30) and the neighbour expansions (about 15 more) whatever the library,
/// so below about 50 motions it measures nearly all of them; at 80 it
/// already wins (45.5 of 79 evaluations, top-10 overlap 1.0, 80-clip
/// synthetic library, docs/index-tree.md).
pub const DEFAULT_BRUTE_BELOW: usize = 50;

impl Default for BuildOptions {
    /// The bounded tree on the full body.
    fn default() -> Self {
        BuildOptions {
            s: 1,
            k: DEFAULT_K,
            min_leaf: DEFAULT_MIN_LEAF,
            nn: NnOptions::default(),
            min_child: 0,
            paper: false,
            fanout: DEFAULT_FANOUT,
            levels: vec![LevelSel::Body],
            repeat_last: true,
            neighbours: DEFAULT_NEIGHBOURS,
            reverse: DEFAULT_REVERSE,
            sample: DEFAULT_SAMPLE,
            brute_below: DEFAULT_BRUTE_BELOW,
            density: density::DEFAULT_DENSITY_K,
            diffusion: diffusion::DEFAULT_DIFFUSION_K,
        }
    }
}

impl BuildOptions {
    /// The paper's flat tree (§4) with its defaults: s = [`DEFAULT_S`],
    /// levels L1…L5, no fan-out bound, no neighbour lists.
    pub fn paper() -> Self {
        BuildOptions {
            s: DEFAULT_S,
            paper: true,
            fanout: 0,
            levels: paper_levels(),
            repeat_last: false,
            neighbours: 0,
            reverse: 0,
            sample: 0,
            brute_below: 0,
            density: 0,
            diffusion: 0,
            ..Default::default()
        }
    }

    /// The levels whose distances a build with these options reads.
    pub fn levels_needed(&self) -> Vec<LevelSel> {
        if self.paper {
            return paper_levels();
        }
        let mut v = self.levels.clone();
        if self.neighbours > 0 && !v.contains(&LevelSel::Body) {
            v.push(LevelSel::Body);
        }
        v
    }
}

/// Merges small clusters of a partition of the `n × n` matrix `dist` into
/// their nearest clusters until every cluster has at least `min_size`
/// members or one cluster is left: the smallest (ties: smallest first
/// member) goes into the cluster holding its least-NN-value partner (ties:
/// smaller distance, then smaller partner index). Members stay sorted and
/// clusters ordered by smallest member.
pub fn absorb_small(n: usize, dist: &[f64], clusters: Vec<Vec<usize>>, min_size: usize) -> Vec<Vec<usize>> {
    let l = nncluster::nn_value(n, &nncluster::nn_coefficients(n, dist));
    let mut clusters = clusters;
    loop {
        if clusters.len() < 2 {
            return clusters;
        }
        let Some(small) = (0..clusters.len())
            .filter(|&c| clusters[c].len() < min_size)
            .min_by_key(|&c| (clusters[c].len(), clusters[c][0]))
        else {
            return clusters;
        };
        let mut best: Option<(usize, f64, usize, usize)> = None; // (L, d, partner, cluster)
        for (c, other) in clusters.iter().enumerate() {
            if c == small {
                continue;
            }
            for &a in &clusters[small] {
                for &b in other {
                    let key = (l[a * n + b], dist[a * n + b] + dist[b * n + a], b, c);
                    let better = match best {
                        None => true,
                        Some(bk) => key.0.cmp(&bk.0).then(key.1.total_cmp(&bk.1)).then(key.2.cmp(&bk.2)).is_lt(),
                    };
                    if better {
                        best = Some(key);
                    }
                }
            }
        }
        let target = best.expect("two clusters").3;
        let moved = std::mem::take(&mut clusters[small]);
        clusters[target].extend(moved);
        clusters[target].sort_unstable();
        clusters.retain(|c| !c.is_empty());
        clusters.sort_by_key(|c| c[0]);
    }
}

/// The result of [`IndexTree::descend`].
#[derive(Clone, Debug, PartialEq)]
pub struct Descent {
    /// Every leaf exactly once, best first: the beam's leaves in vote order,
    /// then the rest in backtracking order (see the crate docs).
    pub leaves: Vec<usize>,
    /// Number of `dist()` calls.
    pub evals: usize,
    /// The beam's leaves.
    pub reached: Vec<usize>,
}

/// Builds the tree of §4 (see the crate docs). `levels[i]` is the square
/// matrix of level L(i+1); all matrices (and `body`, checked only) must have
/// `ids` as rows and columns, in that order. The returned settings carry
/// empty paths and null parameters: the caller (the binary) fills them in.
pub fn build(
    ids: Vec<String>,
    labels: Vec<Option<String>>,
    levels: &[DistMatrix; 5],
    body: Option<&DistMatrix>,
    opts: &BuildOptions,
) -> Result<IndexTree, IndexError> {
    let n = ids.len();
    check_build_inputs(n, labels.len(), opts)?;
    check_matrix_ids(&ids, levels, body)?;
    let mut nodes = vec![Node::leaf(0, (0..n).collect(), "0".into())];
    // (node, first level index to try), breadth-first.
    let mut queue = std::collections::VecDeque::from([(0usize, 0usize)]);
    while let Some((id, first)) = queue.pop_front() {
        let members = nodes[id].members.clone();
        if members.len() < opts.min_leaf.max(2) {
            continue;
        }
        let Some((li, clusters)) = first_split(&members, levels, first, opts) else {
            continue;
        };
        nodes[id].level = Some(LevelSel::Level(Level::ALL[li]));
        for (pos, cl) in clusters.iter().enumerate() {
            let child_members: Vec<usize> = cl.iter().map(|&i| members[i]).collect();
            let child = add_child(&mut nodes, id, pos, child_members, &levels[li], opts.s);
            queue.push_back((child, li + 1));
        }
    }
    let settings = Settings { build: BuildOptions { paper: true, ..opts.clone() }, ..Settings::empty() };
    Ok(IndexTree::bare(ids, labels, nodes, settings))
}

/// Refuses a level matrix (or `body`) that is not square over `ids`.
fn check_matrix_ids(ids: &[String], levels: &[DistMatrix; 5], body: Option<&DistMatrix>) -> Result<(), IndexError> {
    let named = levels.iter().zip(Level::ALL.iter().map(|l| l.name())).chain(body.map(|b| (b, "body")));
    for (m, name) in named {
        if !m.is_square() || m.cols != ids {
            return Err(IndexError::Mismatch(format!(
                "the {name} matrix's ids differ from the library's ({})",
                first_diff(&m.cols, ids)
            )));
        }
    }
    Ok(())
}

/// §4.2's split of a node: the first level from `first` on whose NN
/// clustering of `members` (small clusters absorbed when asked) gives at
/// least two clusters, with those clusters (indices into `members`).
fn first_split(
    members: &[usize],
    levels: &[DistMatrix; 5],
    first: usize,
    opts: &BuildOptions,
) -> Option<(usize, Vec<Vec<usize>>)> {
    for (li, m) in levels.iter().enumerate().skip(first) {
        let sub = m.submatrix(members);
        let mut clusters = nn_cluster(members.len(), &sub, &opts.nn).clusters;
        if opts.min_child > 0 {
            clusters = absorb_small(members.len(), &sub, clusters, opts.min_child);
        }
        if clusters.len() >= 2 {
            return Some((li, clusters));
        }
    }
    None
}

/// Adds child `pos` of node `parent` holding `members`, with its `s`
/// centre samples on the parent's level matrix `m`; returns its index.
fn add_child(nodes: &mut Vec<Node>, parent: usize, pos: usize, members: Vec<usize>, m: &DistMatrix, s: usize) -> usize {
    let child = nodes.len();
    let samples = centre_samples(m, &members, s);
    nodes[parent].samples.extend(samples.into_iter().map(|motion| Sample { motion, child }));
    nodes[parent].children.push(child);
    let path = format!("{}.{pos}", nodes[parent].path);
    nodes.push(Node::leaf(nodes[parent].depth + 1, members, path));
    child
}

impl Node {
    /// A node without children (until it is split).
    fn leaf(depth: usize, members: Vec<usize>, path: String) -> Node {
        Node { depth, level: None, members, children: vec![], samples: vec![], path, group: false }
    }
}

impl Settings {
    /// Settings with empty paths and null parameters (the binary fills
    /// them in) and default build options.
    fn empty() -> Settings {
        Settings {
            motions: String::new(),
            keyframes: String::new(),
            keyframe_params: serde_json::Value::Null,
            match_params: BTreeMap::new(),
            build: BuildOptions::default(),
            brute_force: None,
            distances: None,
        }
    }
}

/// Builds the tree `opts` asks for from distances `d` over the library
/// `ids`: the paper's flat tree ([`build`]; `d` must then be
/// [`dist::Matrices`] holding L1…L5) or the bounded tree with its
/// neighbour lists, exactly from all pairs or, for an on-demand library
/// larger than [`BuildOptions::sample`], from a sample ([`sampled`]).
pub fn build_tree(
    ids: Vec<String>,
    labels: Vec<Option<String>>,
    d: &dyn Distances,
    opts: &BuildOptions,
) -> Result<IndexTree, IndexError> {
    let n = ids.len();
    check_build_inputs(n, labels.len(), opts)?;
    if d.len() != n {
        return Err(IndexError::Mismatch(format!("distances for {} motions, the library has {n}", d.len())));
    }
    if opts.levels.is_empty() {
        return Err(IndexError::Mismatch("the bounded tree needs at least one level".into()));
    }
    // The sampled build assigns motions by the body search, so it needs a
    // tree on the body alone; other level lists are built exactly.
    let sampled = opts.sample > 0 && n > opts.sample && d.on_demand() && opts.levels == [LevelSel::Body];
    let (nodes, lists) = if sampled { sampled::build(d, opts) } else { exact_bounded(d, n, opts) };
    let density = density::Density::from_lists(&lists, opts.density);
    let diffusion = diffusion::Diffusion::from_lists(&lists, opts.diffusion);
    let neighbours = search::with_reverse_links(&lists, opts.reverse);
    let brute_force = (n < opts.brute_below).then(|| {
        format!("the library holds {n} motions, fewer than brute_below = {}: brute force is cheaper", opts.brute_below)
    });
    let distances = Some(if sampled {
        format!("on demand, sampled ({} of {n}), {} evaluations", opts.sample, d.evaluations())
    } else if d.on_demand() {
        format!("on demand, exact, {} evaluations", d.evaluations())
    } else {
        "matrices".to_string()
    });
    let settings = Settings { build: opts.clone(), brute_force, distances, ..Settings::empty() };
    Ok(IndexTree { neighbours, density, diffusion, ..IndexTree::bare(ids, labels, nodes, settings) })
}

/// The bounded tree over the whole library from all pairs, and the exact
/// neighbour lists with their distances, before reverse links (on the
/// body, from the same pairs when the tree is built on the body alone).
fn exact_bounded(d: &dyn Distances, n: usize, opts: &BuildOptions) -> (Vec<Node>, Vec<Vec<(usize, f64)>>) {
    let all: Vec<usize> = (0..n).collect();
    let cached =
        dist::Cached::new(d, LevelSel::Body, &all, opts.neighbours > 0 || opts.levels.contains(&LevelSel::Body));
    let nodes = bounded::bounded_nodes(&cached, all, opts);
    let lists = if opts.neighbours > 0 {
        search::neighbour_lists(n, |i, j| cached.dist(LevelSel::Body, i, j), opts.neighbours)
    } else {
        vec![]
    };
    (nodes, lists)
}

fn check_build_inputs(n: usize, labels: usize, opts: &BuildOptions) -> Result<(), IndexError> {
    if labels != n {
        return Err(IndexError::Mismatch(format!("{labels} labels for {n} motions")));
    }
    if n == 0 {
        return Err(IndexError::Mismatch("the library is empty".into()));
    }
    if opts.s == 0 || opts.k == 0 {
        return Err(IndexError::Mismatch("s and k must be at least 1".into()));
    }
    Ok(())
}

fn first_diff(a: &[String], b: &[String]) -> String {
    if a.len() != b.len() {
        return format!("{} ids vs {}", a.len(), b.len());
    }
    match a.iter().zip(b).position(|(x, y)| x != y) {
        Some(i) => format!("position {}: '{}' vs '{}'", i + 1, clipped(&a[i]), clipped(&b[i])),
        None => "rows are not in the header's order".into(),
    }
}

/// The medoid of `members` on `m` and the `s` members nearest it (medoid
/// first).
pub fn centre_samples(m: &DistMatrix, members: &[usize], s: usize) -> Vec<usize> {
    let medoid = medoid(m, members);
    let mut rest: Vec<usize> = members.iter().copied().filter(|&j| j != medoid).collect();
    rest.sort_by(|&a, &b| m.get(medoid, a).total_cmp(&m.get(medoid, b)).then(a.cmp(&b)));
    std::iter::once(medoid).chain(rest).take(s).collect()
}

/// The member with the least summed distance to the others (ties: smaller
/// index).
pub fn medoid(m: &DistMatrix, members: &[usize]) -> usize {
    let cost = |i: usize| -> f64 { members.iter().filter(|&&j| j != i).map(|&j| m.get(i, j)).sum() };
    let mut best = members[0];
    let mut best_cost = cost(best);
    for &i in &members[1..] {
        let c = cost(i);
        if c.total_cmp(&best_cost).is_lt() {
            best = i;
            best_cost = c;
        }
    }
    best
}

/// One child's standing in a node's vote.
#[derive(Clone, Debug, PartialEq)]
pub struct ChildVote {
    pub child: usize,
    pub votes: usize,
    /// Sum of the distances of this child's voters.
    pub voter_sum: f64,
    /// Distance to this child's nearest sample (∞ when none was measured).
    pub nearest: f64,
}

impl IndexTree {
    /// A tree of this version without neighbour lists, radii, graph or
    /// lines.
    pub fn bare(ids: Vec<String>, labels: Vec<Option<String>>, nodes: Vec<Node>, settings: Settings) -> IndexTree {
        let (neighbours, density, diffusion, lines) = (Vec::new(), None, None, None);
        IndexTree {
            format_version: FORMAT_VERSION,
            ids,
            labels,
            nodes,
            settings,
            neighbours,
            density,
            diffusion,
            lines,
        }
    }

    /// Reads and checks an `index.json`.
    pub fn load(path: &Path) -> Result<IndexTree, IndexError> {
        let tree: IndexTree = motion_model::io::read_json(path)?;
        if tree.format_version > FORMAT_VERSION {
            return Err(IndexError::Invalid {
                path: path.to_path_buf(),
                msg: format!(
                    "format_version {} is newer than this reader's {FORMAT_VERSION}: rebuild the index or update",
                    tree.format_version
                ),
            });
        }
        tree.check().map_err(|msg| IndexError::Invalid { path: path.to_path_buf(), msg })?;
        Ok(tree)
    }

    /// Structural invariants a query relies on: indices in range, children
    /// after their parents, samples from the child they name, every motion
    /// in exactly one leaf.
    pub fn check(&self) -> Result<(), String> {
        let n = self.ids.len();
        if self.labels.len() != n {
            return Err(format!("{} labels for {n} ids", self.labels.len()));
        }
        // Motions are looked up by id: a repeated one would otherwise be
        // reported later as missing from motions.jsonl, which it is not.
        let mut first = HashMap::with_capacity(n);
        for (i, id) in self.ids.iter().enumerate() {
            if let Some(j) = first.insert(id.as_str(), i) {
                let id = clipped(id);
                return Err(format!("ids[{i}] repeats the motion id '{id}' of ids[{j}]: every id must be unique"));
            }
        }
        self.check_nodes()?;
        let b = self.settings.build.fanout;
        if let Some(i) =
            (0..self.nodes.len()).find(|&i| b > 0 && !self.settings.build.paper && self.nodes[i].children.len() > b)
        {
            return Err(format!("node {i} has {} children, more than the fan-out {b}", self.nodes[i].children.len()));
        }
        self.check_extras()
    }

    /// The nodes' indices, levels and samples, and every motion in exactly
    /// one leaf.
    fn check_nodes(&self) -> Result<(), String> {
        let n = self.ids.len();
        if self.nodes.is_empty() {
            return Err("the tree has no nodes".into());
        }
        if self.nodes[0].depth != 0 {
            return Err(format!("the root has depth {}, not 0", self.nodes[0].depth));
        }
        let mut in_leaf = vec![0usize; n];
        // Each node but the root is one node's child, at one more depth: a
        // node shared by two parents makes the descents exponential in the
        // node count (a hand-made index of 80 nodes hung every query), and
        // `show` indents by the depth it reads.
        let mut parent: Vec<Option<usize>> = vec![None; self.nodes.len()];
        for (i, node) in self.nodes.iter().enumerate() {
            if node.members.iter().any(|&m| m >= n) {
                return Err(format!("node {i} has a member out of range"));
            }
            if node.children.iter().any(|&c| c <= i || c >= self.nodes.len()) {
                return Err(format!("node {i} has a child index out of order or range"));
            }
            if i > 0 && parent[i].is_none() {
                return Err(format!("node {i} is no node's child"));
            }
            for &c in &node.children {
                if let Some(p) = parent[c].replace(i) {
                    return Err(format!("node {c} is a child of both node {p} and node {i}"));
                }
                // Children come after their parents, so `node.depth` was
                // checked against its own parent's already.
                if self.nodes[c].depth != node.depth + 1 {
                    return Err(format!(
                        "node {c} has depth {}, but its parent node {i} has depth {}",
                        self.nodes[c].depth, node.depth
                    ));
                }
            }
            if node.children.is_empty() != node.level.is_none() {
                return Err(format!("node {i}: a level is given exactly to inner nodes"));
            }
            for smp in &node.samples {
                if !node.children.contains(&smp.child)
                    || self.nodes[smp.child].members.binary_search(&smp.motion).is_err()
                {
                    return Err(format!("node {i}: sample {} does not belong to child {}", smp.motion, smp.child));
                }
            }
            if node.children.is_empty() {
                for &m in &node.members {
                    in_leaf[m] += 1;
                }
            }
        }
        if let Some(m) = in_leaf.iter().position(|&c| c != 1) {
            return Err(format!("motion {m} is in {} leaves", in_leaf[m]));
        }
        Ok(())
    }

    /// The neighbour lists, density radii and diffusion data, when present.
    fn check_extras(&self) -> Result<(), String> {
        let n = self.ids.len();
        if !self.neighbours.is_empty() && self.neighbours.len() != n {
            return Err(format!("{} neighbour lists for {n} motions", self.neighbours.len()));
        }
        if let Some(i) = self.neighbours.iter().position(|l| l.iter().any(|&j| j >= n)) {
            return Err(format!("the neighbour list of motion {i} has a motion out of range"));
        }
        if let Some(d) = &self.density {
            // The leave-one-out radius reads the neighbour lists.
            if self.neighbours.is_empty() {
                return Err("density radii without neighbour lists".into());
            }
            d.check(n)?;
        }
        if let Some(d) = &self.diffusion {
            d.check(n)?;
        }
        if let Some(l) = &self.lines {
            l.motions.check(n, "motions")?;
            l.keyframes.check(n, "keyframes")?;
        }
        Ok(())
    }

    /// The divisor of the ranking distance to motion `m` for a query that
    /// leaves out `exclude` ([`density`]; 1 for an index without radii).
    pub fn divisor(&self, m: usize, exclude: Option<usize>) -> f64 {
        match &self.density {
            Some(d) => d.divisor(m, &self.neighbours[m], exclude),
            None => 1.0,
        }
    }

    /// A path from `Settings` (`motions`, `keyframes`), which is relative to
    /// the folder of `index.json`, as a path usable from here.
    pub fn resolve(&self, index_path: &Path, rel: &str) -> PathBuf {
        let p = Path::new(rel);
        if p.is_absolute() || rel == "-" {
            return p.to_path_buf();
        }
        match index_path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.join(p),
            _ => p.to_path_buf(),
        }
    }

    /// Leaf node indices, in node order.
    pub fn leaves(&self) -> Vec<usize> {
        (0..self.nodes.len()).filter(|&i| self.nodes[i].children.is_empty()).collect()
    }

    /// The §5 vote at an inner node, children best first. `dist` is called
    /// through `measure`, which caches and counts.
    pub fn vote(
        &self,
        node: usize,
        k: usize,
        exclude: Option<usize>,
        measure: &mut dyn FnMut(LevelSel, usize) -> f64,
    ) -> Vec<ChildVote> {
        let nd = &self.nodes[node];
        let Some(level) = nd.level else { return vec![] };
        let mut voters: Vec<(f64, usize, usize)> = nd
            .samples
            .iter()
            .filter(|s| Some(s.motion) != exclude)
            .map(|s| (measure(level, s.motion), s.motion, s.child))
            .collect();
        let mut standing: Vec<ChildVote> = nd
            .children
            .iter()
            .map(|&c| ChildVote { child: c, votes: 0, voter_sum: 0.0, nearest: f64::INFINITY })
            .collect();
        let pos = |c: usize| nd.children.iter().position(|&x| x == c).expect("sample child is a child");
        for &(d, _, c) in &voters {
            let s = &mut standing[pos(c)];
            if d.total_cmp(&s.nearest).is_lt() {
                s.nearest = d;
            }
        }
        voters.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for &(d, _, c) in voters.iter().take(k) {
            let s = &mut standing[pos(c)];
            s.votes += 1;
            s.voter_sum += d;
        }
        // Stable sort: the last tie-break is the child order.
        standing.sort_by(|a, b| {
            b.votes.cmp(&a.votes).then(a.voter_sum.total_cmp(&b.voter_sum)).then(a.nearest.total_cmp(&b.nearest))
        });
        standing
    }

    /// §5: classify down the tree by the kNN vote among each node's samples,
    /// `dist(level, motion)` giving the query's distance to a library motion
    /// on that level; `exclude` (leave-one-out) is never a voter. `beam = 1`
    /// is the paper (a `beam` or `k` of 0 is taken as 1).
    pub fn descend(
        &self,
        k: usize,
        beam: usize,
        exclude: Option<usize>,
        dist: &mut dyn FnMut(LevelSel, usize) -> f64,
    ) -> Descent {
        let beam = beam.max(1);
        let k = k.max(1);
        let mut cache: BTreeMap<(LevelSel, usize), f64> = BTreeMap::new();
        // Every (level, motion) is measured once, so `evals` is the number of
        // dist() calls even if a motion were sampled at two nodes.
        let mut measure = |l: LevelSel, m: usize| *cache.entry((l, m)).or_insert_with(|| dist(l, m));
        let mut voted: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
        // (score, node), in beam order.
        let mut frontier: Vec<(f64, usize)> = vec![(1.0, 0)];
        while frontier.iter().any(|&(_, nd)| !self.nodes[nd].children.is_empty()) {
            // (score, parent rank, child rank, node)
            let mut cand: Vec<(f64, usize, usize, usize)> = Vec::new();
            for (r, &(score, nd)) in frontier.iter().enumerate() {
                if self.nodes[nd].children.is_empty() {
                    cand.push((score, r, 0, nd));
                    continue;
                }
                let standing = self.vote(nd, k, exclude, &mut measure);
                let total: usize = standing.iter().map(|s| s.votes).sum();
                for (q, s) in standing.iter().enumerate() {
                    let share = if total == 0 { 0.0 } else { s.votes as f64 / total as f64 };
                    cand.push((score * share, r, q, s.child));
                }
                voted.insert(nd, standing.into_iter().map(|s| s.child).collect());
            }
            cand.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
            cand.truncate(beam);
            frontier = cand.into_iter().map(|(s, _, _, nd)| (s, nd)).collect();
        }
        let reached: Vec<usize> = frontier.iter().map(|&(_, nd)| nd).collect();
        let mut leaves = reached.clone();
        let seen: BTreeSet<usize> = reached.iter().copied().collect();
        let mut stack = vec![0usize];
        while let Some(nd) = stack.pop() {
            let node = &self.nodes[nd];
            if node.children.is_empty() {
                if !seen.contains(&nd) {
                    leaves.push(nd);
                }
                continue;
            }
            let order = voted.get(&nd).unwrap_or(&node.children);
            stack.extend(order.iter().rev());
        }
        Descent { leaves, evals: cache.len(), reached }
    }
}

/// `target` relative to the folder `base` (both made absolute first), or
/// `target` as given when that is not possible (e.g. `-`, another drive).
pub fn relative_path(base: &Path, target: &Path) -> String {
    if motion_model::io::is_stdio(target) {
        return "-".into();
    }
    let (Ok(b), Ok(t)) = (std::fs::canonicalize(base), std::fs::canonicalize(target)) else {
        return target.to_string_lossy().into_owned();
    };
    let bc: Vec<_> = b.components().collect();
    let tc: Vec<_> = t.components().collect();
    let common = bc.iter().zip(&tc).take_while(|(x, y)| x == y).count();
    if common == 0 {
        return t.to_string_lossy().into_owned();
    }
    let mut rel = PathBuf::new();
    for _ in common..bc.len() {
        rel.push("..");
    }
    for c in &tc[common..] {
        rel.push(c);
    }
    rel.to_string_lossy().into_owned()
}

pub mod sampled;

#[cfg(test)]
mod tests;
