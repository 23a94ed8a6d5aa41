//! Speed figures for NN-rule clustering, tree building and descent on a
//! synthetic library (no data needed; nothing asserted):
//!
//!     cargo run --release -p indextree --example tree_bench [N …]
//!
//! For each library size N (default 250 1000 2000) it prints the wall time of
//! `nn_cluster` on one N×N matrix, of `build` on five, the tree's shape, and
//! the mean number of distance evaluations per query of `descend`
//! (beam 1 and 4) against the N of brute force; the last columns repeat
//! the build and beam-1 descent with `min_child = 5` (not in the paper).
use indextree::{build, BuildOptions};
use motion_model::rng::SplitMix64;
use motion_model::{DistMatrix, LevelSel};
use nncluster::{nn_cluster, NnOptions};
use std::time::Instant;

fn main() {
    let sizes: Vec<usize> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let sizes = if sizes.is_empty() { vec![250, 1000, 2000] } else { sizes };
    println!(
        "{:>6} {:>12} {:>10} {:>6} {:>7} {:>14} {:>14} {:>12} {:>16}",
        "N",
        "nn_cluster_s",
        "build_s",
        "leaves",
        "depth",
        "evals_beam1",
        "evals_beam4",
        "leaves_mc5",
        "evals_beam1_mc5"
    );
    for n in sizes {
        let mut rng = SplitMix64::new(n as u64);
        // Motions as points in 3-D per level around 12 class centres.
        let centres: Vec<[f64; 15]> = (0..12).map(|_| std::array::from_fn(|_| rng.range(0.0, 10.0))).collect();
        let pts: Vec<[f64; 15]> = (0..n)
            .map(|i| {
                let c = &centres[i % centres.len()];
                std::array::from_fn(|d| c[d] + rng.range(-1.5, 1.5))
            })
            .collect();
        let ids: Vec<String> = (0..n).map(|i| format!("m{i}")).collect();
        let level = |l: usize| {
            let dims = 3 * l..3 * l + 3;
            let d: Vec<f64> = pts
                .iter()
                .flat_map(|a| {
                    pts.iter()
                        .map(|b| dims.clone().map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt())
                        .collect::<Vec<_>>()
                })
                .collect();
            DistMatrix::square(ids.clone(), d)
        };
        let mats: [DistMatrix; 5] = std::array::from_fn(level);
        let t = Instant::now();
        let c = nn_cluster(n, &mats[0].data, &NnOptions::default());
        let t_nn = t.elapsed().as_secs_f64();
        std::hint::black_box(&c);
        let t = Instant::now();
        let tree = build(ids.clone(), vec![None; n], &mats, None, &BuildOptions::paper()).unwrap();
        let t_build = t.elapsed().as_secs_f64();
        let depth = tree.nodes.iter().map(|x| x.depth).max().unwrap_or(0);
        let small =
            build(ids.clone(), vec![None; n], &mats, None, &BuildOptions { min_child: 5, ..BuildOptions::paper() })
                .unwrap();
        let mut evals = [0usize; 3];
        let queries = n.min(200);
        for q in 0..queries {
            for (slot, beam) in [1usize, 4].into_iter().enumerate() {
                let got = tree.descend(3, beam, Some(q), &mut |l: LevelSel, m: usize| mats[level_index(l)].get(q, m));
                evals[slot] += got.evals;
            }
            evals[2] += small.descend(3, 1, Some(q), &mut |l: LevelSel, m: usize| mats[level_index(l)].get(q, m)).evals;
        }
        println!(
            "{n:>6} {t_nn:>12.3} {t_build:>10.3} {:>6} {depth:>7} {:>14.1} {:>14.1} {:>12} {:>16.1}",
            tree.leaves().len(),
            evals[0] as f64 / queries as f64,
            evals[1] as f64 / queries as f64,
            small.leaves().len(),
            evals[2] as f64 / queries as f64
        );
    }
}

/// Position of a paper-tree level among the five matrices.
fn level_index(l: LevelSel) -> usize {
    match l {
        LevelSel::Level(l) => l.index(),
        LevelSel::Body => unreachable!("the paper tree splits on L1…L5 only"),
    }
}
