//! The curve the bounded tree's search defaults were chosen from: distance
//! evaluations per query against top-10 overlap with brute force, for
//! fan-out B, neighbour-list length G, descent pool P and expansion width
//! ef, from a full-body matrix alone (no elastic stage: a distance is a
//! matrix lookup, counted as one evaluation, so the figures are what
//! `retrieve` would measure, at no cost).
//!
//! ```text
//! cargo run --release -p indextree --example search_curve -- out/s3k/dist-body.npy [QUERIES]
//! ```
//!
//! Queries: every ⌈N/QUERIES⌉-th motion (default 500), leave-one-out.

use indextree::dist::Matrices;
use indextree::{build_tree, BuildOptions, IndexTree, SearchOptions};
use motion_model::{DistMatrix, LevelSel};
use std::collections::BTreeMap;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = args.get(1).expect("usage: search_curve DIST_BODY [QUERIES]");
    let want: usize = args.get(2).map_or(500, |s| s.parse().expect("QUERIES is a number"));
    let m = DistMatrix::read_square(path.as_ref()).expect("a square body matrix");
    let n = m.n_cols();
    let step = n.div_ceil(want.max(1)).max(1);
    let queries: Vec<usize> = (0..n).step_by(step).collect();
    let truth: Vec<Vec<usize>> = queries.iter().map(|&q| brute_top(&m, q, 10)).collect();
    println!("{n} motions, {} queries (every {step}th); brute force: {} evaluations per query", queries.len(), n - 1);
    println!("| B | G | R | pool | ef | evals / query | top-10 overlap | share of queries ≥ 0.9 | build s |");
    println!("|--:|--:|--:|--:|--:|--:|--:|--:|--:|");
    let grid: Vec<(usize, usize, usize)> = match std::env::var("CURVE_GRID").as_deref() {
        Ok("full") => [8, 16, 32]
            .into_iter()
            .flat_map(|b| [(0, 0), (5, 0), (10, 0), (20, 0), (5, 5), (10, 5), (10, 10)].map(|(g, r)| (b, g, r)))
            .collect(),
        _ => vec![(16, 0, 0), (16, 10, 0), (8, 10, 5), (16, 10, 5), (32, 10, 5), (16, 10, 10), (16, 20, 5)],
    };
    for (fanout, g, reverse) in grid {
        {
            let t0 = std::time::Instant::now();
            let tree = tree(&m, BuildOptions { fanout, neighbours: g, reverse, brute_below: 0, ..Default::default() });
            let secs = t0.elapsed().as_secs_f64();
            let efs: &[usize] = if g == 0 { &[0] } else { &[10, 15, 20, 30] };
            let pools: &[usize] = if g == 0 { &[30, 60, 100, 150, 200, 300] } else { &[20, 30, 50] };
            for &pool in pools {
                for &ef in efs {
                    let (evals, overlap, good) = curve_point(&tree, &m, &queries, &truth, pool, ef);
                    println!("| {fanout} | {g} | {reverse} | {pool} | {ef} | {evals:.1} | {overlap:.3} | {good:.2} | {secs:.1} |");
                }
            }
        }
    }
}

fn tree(m: &DistMatrix, opts: BuildOptions) -> IndexTree {
    let by_level = BTreeMap::from([(LevelSel::Body, m)]);
    build_tree(m.cols.clone(), vec![None; m.n_cols()], &Matrices { by_level }, &opts).expect("a tree")
}

/// Brute force's first `k` for query `q`: by distance, then id.
fn brute_top(m: &DistMatrix, q: usize, k: usize) -> Vec<usize> {
    let row = m.row(q);
    let mut order: Vec<usize> = (0..m.n_cols()).filter(|&j| j != q).collect();
    order.sort_by(|&a, &b| row[a].total_cmp(&row[b]).then_with(|| m.cols[a].cmp(&m.cols[b])));
    order.truncate(k);
    order
}

/// Mean evaluations, mean top-10 overlap and the share of queries with at
/// least 0.9 overlap.
fn curve_point(
    tree: &IndexTree,
    m: &DistMatrix,
    queries: &[usize],
    truth: &[Vec<usize>],
    pool: usize,
    ef: usize,
) -> (f64, f64, f64) {
    use rayon::prelude::*;
    let per: Vec<(usize, f64)> = queries
        .par_iter()
        .zip(truth)
        .map(|(&q, want)| {
            let opts = SearchOptions { pool: pool.max(10), ef, width: 10, exclude: Some(q), all_leaves: false };
            let row = m.row(q);
            let found = tree.search(&opts, LevelSel::Body, &mut |_, j, bound| Some(row[j]).filter(|&d| d <= bound));
            let mut got = found.measured.clone();
            got.sort_by(|a, b| a.1.total_cmp(&b.1).then_with(|| m.cols[a.0].cmp(&m.cols[b.0])));
            let top: Vec<usize> = got.iter().take(10).map(|&(j, _)| j).collect();
            let hit = want.iter().filter(|j| top.contains(j)).count();
            (found.evals, hit as f64 / want.len().max(1) as f64)
        })
        .collect();
    let k = per.len().max(1) as f64;
    (
        per.iter().map(|p| p.0 as f64).sum::<f64>() / k,
        per.iter().map(|p| p.1).sum::<f64>() / k,
        per.iter().filter(|p| p.1 >= 0.9).count() as f64 / k,
    )
}
