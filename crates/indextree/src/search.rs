//! The search of a bounded tree (the default; the paper's §5 descent is
//! [`crate::IndexTree::descend`]): best-first descent, then the candidate
//! pool grown along the stored neighbour lists.
//!
//! 1. **Best-first descent with backtracking.** A priority queue holds
//!    nodes keyed by the query's distance to their nearest sample (on the
//!    level of the parent that holds the samples); the root comes first.
//!    Popping an inner node measures its samples (at most B·s: the fan-out
//!    bound) and queues its children; popping a leaf measures its members.
//!    When the ranking level is the nodes' level (the full body, by
//!    default), every sample measured is a candidate too. The descent stops
//!    once `pool` motions have been measured on the ranking level, so a
//!    query that lands between two branches backtracks into the next-best
//!    one instead of trusting one vote.
//! 2. **Neighbour lists.** Each motion of the index carries its G nearest
//!    motions on the ranking level, computed at build. While one of the
//!    best `ef` candidates has not been expanded, the best such one is, by
//!    measuring its neighbours: the true nearest neighbours of a query are
//!    mostly neighbours of its near neighbours, so a few expansions fill
//!    in what the descent missed.
//!
//! Candidates that cannot enter the best `width` (max of `ef` and the
//! result length) are measured with that bound ([`SearchOptions::width`])
//! so the distance may abandon early (exact: a `None` is only ever above
//! the bound). Every distance is measured once.

use crate::IndexTree;
use motion_model::LevelSel;
use std::cmp::{Ordering, Reverse};
use std::collections::{BinaryHeap, HashMap};

/// How far [`IndexTree::search`] looks.
#[derive(Clone, Debug, PartialEq)]
pub struct SearchOptions {
    /// Stop the descent once this many motions are measured on the ranking
    /// level.
    pub pool: usize,
    /// Expand neighbour lists until the best `ef` candidates are expanded
    /// (0: no expansion).
    pub ef: usize,
    /// The bound for abandoning: the `width`-th best so far (at least the
    /// number of results wanted).
    pub width: usize,
    /// A library motion that is never measured (leave-one-out).
    pub exclude: Option<usize>,
    /// After the search, walk the rest of the tree best-first too, so that
    /// [`Found::leaves`] lists every leaf (paging on through the answer).
    pub all_leaves: bool,
}

/// The outcome of [`IndexTree::search`].
#[derive(Clone, Debug, PartialEq)]
pub struct Found {
    /// Every motion measured on the ranking level and not abandoned, with
    /// its distance, in the order measured.
    pub measured: Vec<(usize, f64)>,
    /// Leaves in the order the best-first walk reached them: the first
    /// `reached` during the search, the rest (with `all_leaves`) after it.
    pub leaves: Vec<usize>,
    pub reached: usize,
    /// Distance evaluations of the search (an abandoned one counts as one).
    pub evals: usize,
    /// Evaluations spent on samples of inner nodes.
    pub descent_evals: usize,
}

/// A queued node: key (nearest sample distance), then node index.
#[derive(PartialEq)]
struct Queued(f64, usize);
impl Eq for Queued {}
impl PartialOrd for Queued {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Queued {
    fn cmp(&self, o: &Self) -> Ordering {
        self.0.total_cmp(&o.0).then(self.1.cmp(&o.1))
    }
}

struct State<'a> {
    rank_level: LevelSel,
    exclude: Option<usize>,
    width: usize,
    dist: &'a mut dyn FnMut(LevelSel, usize, f64) -> Option<f64>,
    /// Ranking-level results: `Some(d)` measured, `None` abandoned.
    ranked: HashMap<usize, Option<f64>>,
    order: Vec<(usize, f64)>,
    /// Other levels' exact distances.
    other: HashMap<(LevelSel, usize), f64>,
    /// The best `width` distances so far, as a max-heap.
    best: BinaryHeap<OrdF64>,
    evals: usize,
}

#[derive(PartialEq)]
struct OrdF64(f64);
impl Eq for OrdF64 {}
impl PartialOrd for OrdF64 {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for OrdF64 {
    fn cmp(&self, o: &Self) -> Ordering {
        self.0.total_cmp(&o.0)
    }
}

impl State<'_> {
    fn bound(&self) -> f64 {
        if self.best.len() >= self.width {
            self.best.peek().map_or(f64::INFINITY, |b| b.0)
        } else {
            f64::INFINITY
        }
    }

    fn record(&mut self, m: usize, d: Option<f64>) {
        self.ranked.insert(m, d);
        if let Some(d) = d {
            self.order.push((m, d));
            self.best.push(OrdF64(d));
            if self.best.len() > self.width {
                self.best.pop();
            }
        }
    }

    /// A candidate on the ranking level, abandoning above the bound.
    fn candidate(&mut self, m: usize) {
        if Some(m) == self.exclude || self.ranked.contains_key(&m) {
            return;
        }
        self.evals += 1;
        let b = self.bound();
        let d = (self.dist)(self.rank_level, m, b);
        self.record(m, d);
    }

    /// The exact distance to a sample on `level`.
    fn exact(&mut self, level: LevelSel, m: usize) -> f64 {
        if level == self.rank_level {
            if let Some(Some(d)) = self.ranked.get(&m) {
                return *d;
            }
            let was_abandoned = self.ranked.contains_key(&m);
            self.evals += 1;
            let d = (self.dist)(level, m, f64::INFINITY).unwrap_or(f64::INFINITY);
            if was_abandoned {
                // Measured again in full: now a listed candidate.
                self.ranked.remove(&m);
            }
            self.record(m, Some(d));
            return d;
        }
        if let Some(&d) = self.other.get(&(level, m)) {
            return d;
        }
        self.evals += 1;
        let d = (self.dist)(level, m, f64::INFINITY).unwrap_or(f64::INFINITY);
        self.other.insert((level, m), d);
        d
    }
}

impl IndexTree {
    /// The search of a bounded tree (see the module docs). `dist(level, m,
    /// bound)` is the query's distance to library motion `m` on `level`,
    /// `None` only when it is above `bound`; `rank_level` is the level the
    /// results are ranked on (the full body).
    pub fn search(
        &self,
        opts: &SearchOptions,
        rank_level: LevelSel,
        dist: &mut dyn FnMut(LevelSel, usize, f64) -> Option<f64>,
    ) -> Found {
        let mut st = State {
            rank_level,
            exclude: opts.exclude,
            width: opts.width.max(opts.ef).max(1),
            dist,
            ranked: HashMap::new(),
            order: Vec::new(),
            other: HashMap::new(),
            best: BinaryHeap::new(),
            evals: 0,
        };
        let mut queue = BinaryHeap::from([Reverse(Queued(f64::NEG_INFINITY, 0))]);
        let mut leaves = Vec::new();
        let mut descent_evals = 0;
        let pool = opts.pool.max(1);
        while st.ranked.len() < pool {
            let Some(Reverse(Queued(_, nd))) = queue.pop() else { break };
            descent_evals += self.expand(nd, &mut st, &mut queue, &mut leaves);
        }
        if opts.ef > 0 && !self.neighbours.is_empty() {
            self.expand_neighbours(opts.ef, &mut st);
        }
        let evals = st.evals;
        let reached = leaves.len();
        if opts.all_leaves {
            while let Some(Reverse(Queued(_, nd))) = queue.pop() {
                if self.nodes[nd].children.is_empty() {
                    leaves.push(nd);
                } else {
                    self.expand(nd, &mut st, &mut queue, &mut leaves);
                }
            }
        }
        Found { measured: st.order, leaves, reached, evals, descent_evals }
    }

    /// Pops one node: a leaf's members become candidates; an inner node's
    /// samples are measured and its children queued. Returns the sample
    /// evaluations made.
    fn expand(
        &self,
        nd: usize,
        st: &mut State,
        queue: &mut BinaryHeap<Reverse<Queued>>,
        leaves: &mut Vec<usize>,
    ) -> usize {
        let node = &self.nodes[nd];
        let Some(level) = node.level else {
            leaves.push(nd);
            for &m in &node.members {
                st.candidate(m);
            }
            return 0;
        };
        let before = st.evals;
        let mut key: HashMap<usize, f64> = node.children.iter().map(|&c| (c, f64::INFINITY)).collect();
        for smp in &node.samples {
            if Some(smp.motion) == st.exclude {
                continue;
            }
            let d = st.exact(level, smp.motion);
            let k = key.get_mut(&smp.child).expect("a sample's child is a child");
            *k = k.min(d);
        }
        for &c in &node.children {
            queue.push(Reverse(Queued(key[&c], c)));
        }
        st.evals - before
    }

    /// Expands the nearest unexpanded candidate while it is among the best
    /// `ef` measured (ties by motion index), measuring its neighbours.
    fn expand_neighbours(&self, ef: usize, st: &mut State) {
        let mut unexpanded: BinaryHeap<Reverse<(OrdF64, usize)>> =
            st.order.iter().map(|&(m, d)| Reverse((OrdF64(d), m))).collect();
        // The best `ef` (distance, motion) measured so far, as a max-heap.
        let mut top: BinaryHeap<(OrdF64, usize)> = BinaryHeap::new();
        let admit = |top: &mut BinaryHeap<(OrdF64, usize)>, d: f64, m: usize| {
            top.push((OrdF64(d), m));
            if top.len() > ef {
                top.pop();
            }
        };
        for &(m, d) in &st.order {
            admit(&mut top, d, m);
        }
        while let Some(Reverse((OrdF64(d), m))) = unexpanded.pop() {
            if top.len() >= ef && top.peek().is_some_and(|w| (OrdF64(d), m) > (OrdF64(w.0 .0), w.1)) {
                break;
            }
            let before = st.order.len();
            for &nb in &self.neighbours[m] {
                st.candidate(nb);
            }
            for &(nm, nd) in &st.order[before..] {
                unexpanded.push(Reverse((OrdF64(nd), nm)));
                admit(&mut top, nd, nm);
            }
        }
    }
}

/// Each motion's `g` nearest others by `d` (ties to the smaller index),
/// nearest first, with their distances.
pub fn neighbour_lists(n: usize, d: impl Fn(usize, usize) -> f64 + Sync, g: usize) -> Vec<Vec<(usize, f64)>> {
    use rayon::prelude::*;
    (0..n)
        .into_par_iter()
        .map(|i| {
            let mut row: Vec<(usize, f64)> = (0..n).filter(|&j| j != i).map(|j| (j, d(i, j))).collect();
            nearest(&mut row, g);
            row
        })
        .collect()
}

/// Keeps the `g` nearest of `row` (ties to the smaller index), sorted.
pub fn nearest(row: &mut Vec<(usize, f64)>, g: usize) {
    let cmp = |a: &(usize, f64), b: &(usize, f64)| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0));
    let g = g.min(row.len());
    if g == 0 {
        row.clear();
        return;
    }
    if g < row.len() {
        row.select_nth_unstable_by(g - 1, cmp);
        row.truncate(g);
    }
    row.sort_by(cmp);
}

/// The neighbour lists of an index: each list's motions, then up to `r`
/// reverse links, the motions that list it and it does not list, nearest
/// first (ties to the smaller index). A directed G-nearest graph of a
/// clustered library falls apart into pieces a search cannot leave; the
/// reverse links join them (measured in docs/index-tree.md). Distances are
/// symmetric, so a reverse link's distance is the forward one's.
pub fn with_reverse_links(lists: &[Vec<(usize, f64)>], r: usize) -> Vec<Vec<usize>> {
    let mut rev: Vec<Vec<(usize, f64)>> = vec![Vec::new(); lists.len()];
    if r > 0 {
        for (i, l) in lists.iter().enumerate() {
            for &(j, d) in l {
                rev[j].push((i, d));
            }
        }
    }
    lists
        .iter()
        .zip(rev)
        .map(|(fwd, mut back)| {
            back.retain(|(i, _)| !fwd.iter().any(|(j, _)| j == i));
            nearest(&mut back, r);
            fwd.iter().chain(&back).map(|&(j, _)| j).collect()
        })
        .collect()
}
