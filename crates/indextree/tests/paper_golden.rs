//! `--paper` builds exactly the tree of §4 as it was built before bounded
//! fan-out existed: the nodes of `data/paper-golden.json` were written by
//! the paper build of commit 4a05629 (the last one without the bounded
//! tree) from the matrices this file generates, and every later paper
//! build of the same matrices must give the same nodes, byte for byte.
//!
//! Regenerate (only when the paper build is meant to change, which it is
//! not): `INDEXTREE_WRITE_GOLDEN=1 cargo test -p indextree --test paper_golden`.

use indextree::{build, BuildOptions};
use motion_model::rng::SplitMix64;
use motion_model::DistMatrix;
use nncluster::{AlphaMax, MergeRule, NnOptions};

/// Random symmetric matrices with some structure: motions are points in
/// `dims` dimensions around a few centres per level, distances Euclidean
/// plus a little asymmetric-free noise, so the NN rule finds real clusters
/// and also has ties to break.
fn matrices(n: usize, seed: u64) -> (Vec<String>, [DistMatrix; 5]) {
    let mut rng = SplitMix64::new(seed);
    let ids: Vec<String> = (0..n).map(|i| format!("m{i:03}")).collect();
    let mats: Vec<DistMatrix> = (0..5)
        .map(|_| {
            let centres: Vec<[f64; 3]> =
                (0..2 + rng.below(5)).map(|_| std::array::from_fn(|_| rng.range(0.0, 20.0))).collect();
            let pts: Vec<[f64; 3]> = (0..n)
                .map(|_| {
                    let c = centres[rng.below(centres.len())];
                    std::array::from_fn(|k| c[k] + rng.normal())
                })
                .collect();
            let mut d = vec![0.0; n * n];
            for i in 0..n {
                for j in i + 1..n {
                    let e: f64 = (0..3).map(|k| (pts[i][k] - pts[j][k]).powi(2)).sum::<f64>().sqrt();
                    // Rounded to 2 decimals: equal distances occur.
                    let v = (e * 100.0).round() / 100.0;
                    d[i * n + j] = v;
                    d[j * n + i] = v;
                }
            }
            DistMatrix::square(ids.clone(), d)
        })
        .collect();
    (ids, mats.try_into().unwrap())
}

fn cases() -> Vec<(usize, u64, BuildOptions)> {
    let d = BuildOptions::paper();
    vec![
        (60, 1, d.clone()),
        (90, 2, d.clone()),
        (90, 3, BuildOptions { min_child: 5, ..d.clone() }),
        (70, 4, BuildOptions { s: 1, k: 1, min_leaf: 4, ..d.clone() }),
        (
            80,
            5,
            BuildOptions { nn: NnOptions { merge_rule: MergeRule::Any, alpha_max: AlphaMax::AllPairs }, ..d.clone() },
        ),
        (120, 6, BuildOptions { s: 5, k: 5, min_leaf: 20, ..d }),
    ]
}

#[test]
fn paper_build_gives_the_nodes_it_always_gave() {
    let mut got = Vec::new();
    for (n, seed, opts) in cases() {
        let (ids, mats) = matrices(n, seed);
        let tree = build(ids, vec![None; n], &mats, None, &opts).unwrap();
        got.push(serde_json::to_value(&tree.nodes).unwrap());
    }
    let got = serde_json::Value::Array(got);
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/paper-golden.json");
    if std::env::var_os("INDEXTREE_WRITE_GOLDEN").is_some() {
        std::fs::write(&path, serde_json::to_string(&got).unwrap() + "\n").unwrap();
        return;
    }
    let want: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let (got, want) = (got.as_array().unwrap(), want.as_array().unwrap());
    assert_eq!(got.len(), want.len());
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(w.as_array().unwrap().len() > 3, "case {i}: the golden tree should have split");
        assert_eq!(g, w, "case {i}: the paper build changed");
    }
}
