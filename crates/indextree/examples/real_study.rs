//! The effect of the two open choices of §4.1 (merge rule, α_max) on real
//! data, for docs/nncluster.md and docs/index-tree.md (nothing asserted):
//!
//!     cargo run --release -p indextree --example real_study -- /work/shared/data/bandai-namco-1 [s k min_leaf min_child]
//!
//! Matrices come from mocap-parse → keyframe → elastic with default
//! parameters. For each option pair it prints, per level, the number of
//! clusters NN-rule clustering makes of the whole library and their label
//! purity; then the tree's shape, leaf purity, and a leave-one-out descent
//! (beam 1): distance evaluations per query (samples on the path + the
//! leaf's members) and how often the reached leaf holds a motion of the
//! query's label.
#[path = "../tests/real/mod.rs"]
mod real;

use indextree::{build, BuildOptions};
use motion_model::{Level, LevelSel};
use nncluster::{nn_cluster, AlphaMax, MergeRule, NnOptions};
use std::path::PathBuf;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let dir = PathBuf::from(args.first().expect("usage: real_study DIR [s k min_leaf min_child]"));
    let num = |i: usize, d: usize| args.get(i).and_then(|a| a.parse().ok()).unwrap_or(d);
    let (s, k, min_leaf, min_child) =
        (num(1, indextree::DEFAULT_S), num(2, indextree::DEFAULT_K), num(3, indextree::DEFAULT_MIN_LEAF), num(4, 0));
    let t = Instant::now();
    let lib = real::load(&dir);
    let n = lib.ids.len();
    println!(
        "{n} motions; matrices in {:.1} s; s={s} k={k} min_leaf={min_leaf} min_child={min_child}",
        t.elapsed().as_secs_f64()
    );
    for rule in [MergeRule::Both, MergeRule::Any] {
        for alpha in [AlphaMax::Spanning, AlphaMax::AllPairs] {
            let nn = NnOptions { merge_rule: rule, alpha_max: alpha };
            print!("{rule:>4} {alpha:>9}:");
            for l in Level::ALL {
                let c = nn_cluster(n, &lib.levels[l.index()].data, &nn);
                print!("  {l} {:>3} cl p={:.2}", c.clusters.len(), real::purity(&lib.labels, &c.clusters));
            }
            let cb = nn_cluster(n, &lib.body.data, &nn);
            println!("  body {:>3} cl p={:.2}", cb.clusters.len(), real::purity(&lib.labels, &cb.clusters));
            let opts = BuildOptions { s, k, min_leaf, nn, min_child, ..BuildOptions::paper() };
            let tree = build(lib.ids.clone(), lib.labels.clone(), &lib.levels, Some(&lib.body), &opts).unwrap();
            let leaves = tree.leaves();
            let depth = tree.nodes.iter().map(|x| x.depth).max().unwrap_or(0);
            let (mut evals, mut hit) = (0usize, 0usize);
            for q in 0..n {
                let got =
                    tree.descend(k, 1, Some(q), &mut |l: LevelSel, m: usize| lib.levels[level_index(l)].get(q, m));
                let leaf = &tree.nodes[got.reached[0]].members;
                evals += got.evals + leaf.iter().filter(|&&m| m != q).count();
                if leaf.iter().any(|&m| m != q && lib.labels[m].is_some() && lib.labels[m] == lib.labels[q]) {
                    hit += 1;
                }
            }
            println!(
                "      tree: root children {}, nodes {}, leaves {}, depth {depth}, leaf purity {:.3}, evals/query {:.1} (brute {}), leaf holds query label {:.3}",
                tree.nodes[0].children.len(),
                tree.nodes.len(),
                leaves.len(),
                indextree::show::leaf_purity(&tree).unwrap_or(f64::NAN),
                evals as f64 / n as f64,
                n - 1,
                hit as f64 / n as f64
            );
        }
    }
}

/// Position of a paper-tree level among the five matrices.
fn level_index(l: LevelSel) -> usize {
    match l {
        LevelSel::Level(l) => l.index(),
        LevelSel::Body => unreachable!("the paper tree splits on L1…L5 only"),
    }
}
