//! The build that does not need all n² pairs: for a library of n motions
//! with distances computed on demand and more motions than
//! [`BuildOptions::sample`] = S.
//!
//! 1. **Sample.** The motions at positions ⌊i·n/S⌋, i < S (spread over the
//!    library's order, deterministic). Their S × S block is computed once
//!    and the exact bounded build runs on it, with the sample's own
//!    neighbour lists.
//! 2. **Assign.** Every other motion is searched for in the sample's tree
//!    (the query search: best-first descent, neighbour expansion) and joins
//!    the leaf of its nearest sample motion, and every node above it.
//! 3. **Refine.** A leaf that now holds `min_leaf` motions or more is split
//!    as the exact build would split it, on its own block of distances.
//! 4. **Neighbour lists** of all n motions by NN-descent (Dong, Charikar,
//!    Li, WWW 2011): each list starts from the motion's nearest measured
//!    during assignment and its final leaf's members, then, in rounds, from
//!    its neighbours' neighbours and reverse neighbours, keeping the G
//!    nearest, until a round changes fewer than 1 in 1000 entries (at most
//!    [`MAX_ROUNDS`]). Rounds update every list from the previous round's
//!    lists, so the result does not depend on the thread count. Then
//!    [`SEARCH_PASSES`] passes search every motion in the finished tree
//!    and merge what each search measured into its list: NN-descent alone
//!    left lists holding 0.934 of the true ten nearest on 3 000 synthetic
//!    clips (sample 1 000), one pass 0.946, two 0.971.
//!
//! Cost in distance evaluations: S²/2 + (n − S) × (one search) + Σ leaf² +
//! the NN-descent rounds (up to n·(G + R)² each, fewer as pairs repeat) +
//! n searches per pass, against n²/2 for the exact build (3 000 clips,
//! S = 1 000: 1.5 M against 4.5 M). How its trees compare with the exact one's: docs/index-tree.md.

use crate::dist::{Cached, Distances};
use crate::search::{nearest, with_reverse_links};
use crate::{bounded, BuildOptions, IndexTree, Node, SearchOptions, Settings};
use motion_model::LevelSel;
use rayon::prelude::*;
use std::collections::{HashMap, HashSet};

/// A neighbour list with the distances.
type Neighbours = Vec<(usize, f64)>;

/// NN-descent rounds at most.
pub const MAX_ROUNDS: usize = 8;

/// Descent pool and expansion width of the assignment searches (what
/// `retrieve` queried with when the sampled build was measured; a larger
/// pool only slows the build).
const ASSIGN: (usize, usize) = (30, 15);

pub(crate) fn build(d: &dyn Distances, opts: &BuildOptions) -> (Vec<Node>, Vec<Neighbours>) {
    let n = d.len();
    let level = opts.levels[0];
    let (sample, mut nodes, sample_tree) = sample_tree(d, opts);

    // 2. Assign the others to the leaf of their nearest sample motion.
    let in_sample: HashSet<usize> = sample.iter().copied().collect();
    let others: Vec<usize> = (0..n).filter(|m| !in_sample.contains(m)).collect();
    let found: Vec<(usize, Vec<(usize, f64)>)> = others
        .par_iter()
        .map(|&x| {
            let f = sample_tree.search(&search_options(None), level, &mut |l, m, _| Some(d.dist(l, x, m)));
            let mut measured = f.measured;
            nearest(&mut measured, opts.neighbours.max(1));
            (x, measured)
        })
        .collect();
    let known = join_nearest_leaves(&mut nodes, found, n);

    // 3. Refine the leaves that grew.
    let leaves: Vec<usize> = (0..nodes.len()).filter(|&i| nodes[i].children.is_empty()).collect();
    for leaf in leaves {
        if nodes[leaf].members.len() >= opts.min_leaf.max(2) {
            bounded::split_leaf(d, &mut nodes, leaf, 0, opts);
        }
    }

    // 4. Neighbour lists of everyone.
    if opts.neighbours == 0 {
        return (nodes, vec![]);
    }
    let mut lists = nn_descent(d, level, &nodes, known, opts.neighbours);
    for _ in 0..SEARCH_PASSES {
        lists = search_pass(d, level, &nodes, lists, opts);
    }
    (nodes, lists)
}

/// Step 1: the sample's motions, the exact bounded build's nodes on their
/// block and a tree to search them in, with the sample's own neighbour
/// lists.
fn sample_tree(d: &dyn Distances, opts: &BuildOptions) -> (Vec<usize>, Vec<Node>, IndexTree) {
    let n = d.len();
    let s = opts.sample.clamp(2, n);
    let level = opts.levels[0];
    let sample: Vec<usize> = (0..s).map(|i| i * n / s).collect();
    let cached = Cached::new(d, level, &sample, true);
    let nodes = bounded::bounded_nodes(&cached, sample.clone(), opts);
    let local = crate::search::neighbour_lists(s, |a, b| cached.dist(level, sample[a], sample[b]), opts.neighbours);
    let mut sample_lists: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (a, l) in with_reverse_links(&local, opts.reverse).into_iter().enumerate() {
        sample_lists[sample[a]] = l.into_iter().map(|b| sample[b]).collect();
    }
    let tree = search_tree(n, nodes.clone(), sample_lists);
    (sample, nodes, tree)
}

/// A tree of `nodes` over `n` unnamed motions, only to be searched.
fn search_tree(n: usize, nodes: Vec<Node>, neighbours: Vec<Vec<usize>>) -> IndexTree {
    IndexTree { neighbours, ..IndexTree::bare(vec![String::new(); n], vec![None; n], nodes, Settings::empty()) }
}

/// The assignment searches' options (see [`ASSIGN`]).
fn search_options(exclude: Option<usize>) -> SearchOptions {
    SearchOptions { pool: ASSIGN.0, ef: ASSIGN.1, width: ASSIGN.1, exclude, all_leaves: false }
}

/// Adds each searched motion to the leaf of its nearest sample motion and
/// to every node above it; returns what each search measured, by motion.
fn join_nearest_leaves(nodes: &mut [Node], found: Vec<(usize, Vec<(usize, f64)>)>, n: usize) -> Vec<Vec<(usize, f64)>> {
    let leaf_of = leaf_index(nodes);
    let parent = parents(nodes);
    let mut known: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
    for (x, measured) in found {
        let leaf = leaf_of[&measured[0].0];
        let mut at = Some(leaf);
        while let Some(nd) = at {
            nodes[nd].members.push(x);
            at = parent[nd];
        }
        known[x] = measured;
    }
    for nd in nodes.iter_mut() {
        nd.members.sort_unstable();
    }
    known
}

/// Passes after NN-descent in which every motion is searched for in the
/// finished tree and what the search measures joins its list.
pub const SEARCH_PASSES: usize = 2;

/// Each motion searched for in the finished tree with the current lists
/// (the query search, leaving itself out); what it measures joins its
/// list, the G nearest kept. NN-descent alone leaves lists that hold about
/// 0.93 of the true ten nearest (3 000 synthetic clips); the search finds
/// most of the rest (docs/index-tree.md).
fn search_pass(
    d: &dyn Distances,
    level: LevelSel,
    nodes: &[Node],
    lists: Vec<Vec<(usize, f64)>>,
    opts: &BuildOptions,
) -> Vec<Vec<(usize, f64)>> {
    let n = d.len();
    let tree = search_tree(n, nodes.to_vec(), with_reverse_links(&lists, opts.reverse));
    (0..n)
        .into_par_iter()
        .map(|x| {
            let f = tree.search(&search_options(Some(x)), level, &mut |l, m, _| Some(d.dist(l, x, m)));
            let mut row = lists[x].clone();
            row.extend(f.measured.into_iter().filter(|(m, _)| !lists[x].iter().any(|(y, _)| y == m)));
            nearest(&mut row, opts.neighbours);
            row
        })
        .collect()
}

/// Sample motion → its leaf.
fn leaf_index(nodes: &[Node]) -> HashMap<usize, usize> {
    let mut out = HashMap::new();
    for (i, nd) in nodes.iter().enumerate() {
        if nd.children.is_empty() {
            for &m in &nd.members {
                out.insert(m, i);
            }
        }
    }
    out
}

fn parents(nodes: &[Node]) -> Vec<Option<usize>> {
    let mut p = vec![None; nodes.len()];
    for (i, nd) in nodes.iter().enumerate() {
        for &c in &nd.children {
            p[c] = Some(i);
        }
    }
    p
}

/// NN-descent from the known distances plus each motion's leaf-mates
/// (see the module docs).
fn nn_descent(
    d: &dyn Distances,
    level: LevelSel,
    nodes: &[Node],
    mut known: Vec<Vec<(usize, f64)>>,
    g: usize,
) -> Vec<Vec<(usize, f64)>> {
    let n = d.len();
    add_leaf_mates(d, level, nodes, &mut known);
    let mut lists: Vec<Vec<(usize, f64)>> = known
        .into_par_iter()
        .map(|mut row| {
            nearest(&mut row, g);
            row
        })
        .collect();
    let mut evaluated: Vec<HashSet<usize>> = lists.iter().map(|l| l.iter().map(|&(j, _)| j).collect()).collect();
    for _ in 0..MAX_ROUNDS {
        let mut reverse: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (i, l) in lists.iter().enumerate() {
            for &(j, _) in l {
                reverse[j].push(i);
            }
        }
        // Per motion: its new list and the motions measured for it.
        let next: Vec<(Neighbours, Vec<usize>)> = (0..n)
            .into_par_iter()
            .map(|x| {
                let cands = candidates(x, &lists, &reverse, &evaluated[x]);
                let mut row = lists[x].clone();
                row.extend(cands.iter().map(|&z| (z, d.dist(level, x, z))));
                nearest(&mut row, g);
                (row, cands)
            })
            .collect();
        let mut changed = 0usize;
        for (x, (row, cands)) in next.into_iter().enumerate() {
            changed += row.iter().filter(|e| !lists[x].contains(e)).count();
            evaluated[x].extend(cands);
            lists[x] = row;
        }
        if changed * 1000 < n * g {
            break;
        }
    }
    lists
}

/// Adds to each motion's known distances those to its leaf-mates it
/// lacks, from one block per leaf.
fn add_leaf_mates(d: &dyn Distances, level: LevelSel, nodes: &[Node], known: &mut [Vec<(usize, f64)>]) {
    for nd in nodes.iter().filter(|nd| nd.children.is_empty()) {
        let block = d.submatrix(level, &nd.members);
        let k = nd.members.len();
        for (a, &x) in nd.members.iter().enumerate() {
            for (b, &y) in nd.members.iter().enumerate() {
                if a != b && !known[x].iter().any(|&(z, _)| z == y) {
                    known[x].push((y, block[a * k + b]));
                }
            }
        }
    }
}

/// A round's candidates for `x`: the neighbours and reverse neighbours of
/// its neighbours and reverse neighbours, sorted, without `x` and those
/// already measured for it.
fn candidates(x: usize, lists: &[Neighbours], reverse: &[Vec<usize>], evaluated: &HashSet<usize>) -> Vec<usize> {
    let mut cands: Vec<usize> = Vec::new();
    let near = lists[x].iter().map(|&(y, _)| y).chain(reverse[x].iter().copied());
    for y in near {
        cands.extend(lists[y].iter().map(|&(z, _)| z));
        cands.extend(reverse[y].iter().copied());
    }
    cands.sort_unstable();
    cands.dedup();
    cands.retain(|&z| z != x && !evaluated.contains(&z));
    cands
}
