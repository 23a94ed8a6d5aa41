//! The bounded tree: its fan-out bound on random matrices, and the sampled
//! build (distances on demand) against the exact one.

use indextree::dist::{Matrices, OnDemand};
use indextree::{build_tree, BuildOptions, IndexTree, SearchOptions};
use motion_model::rng::SplitMix64;
use motion_model::{DistMatrix, LevelSel};
use std::collections::BTreeMap;

/// `n` points in `dims` dimensions around `centres` random centres (some
/// far, some near), as a Euclidean matrix; a few exact duplicates so ties
/// occur.
fn clustered(n: usize, centres: usize, dims: usize, rng: &mut SplitMix64) -> DistMatrix {
    let c: Vec<Vec<f64>> = (0..centres).map(|_| (0..dims).map(|_| rng.range(0.0, 10.0)).collect()).collect();
    let mut pts: Vec<Vec<f64>> = Vec::with_capacity(n);
    for i in 0..n {
        if i > 0 && rng.below(20) == 0 {
            pts.push(pts[rng.below(i)].clone());
            continue;
        }
        let at = &c[rng.below(centres)];
        let spread = rng.range(0.1, 2.0);
        pts.push(at.iter().map(|x| x + spread * rng.normal()).collect());
    }
    let d: Vec<f64> = pts
        .iter()
        .flat_map(|a| pts.iter().map(move |b| a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>().sqrt()))
        .collect();
    DistMatrix::square((0..n).map(|i| format!("m{i:04}")).collect(), d)
}

fn bounded(m: &DistMatrix, opts: &BuildOptions) -> IndexTree {
    let by_level = BTreeMap::from([(LevelSel::Body, m)]);
    build_tree(m.cols.clone(), vec![None; m.n_cols()], &Matrices { by_level }, opts).unwrap()
}

/// Property: whatever the matrix and the options, no node has more than B
/// children or B·s samples, intermediate nodes hold the union of their
/// children, every motion is in exactly one leaf, and the lists hold G
/// nearest (plus reverse links) other motions.
#[test]
fn fan_out_bound_holds_on_every_node() {
    let mut rng = SplitMix64::new(77);
    let mut grouped = 0;
    for trial in 0..40 {
        let n = 10 + rng.below(250);
        let m = clustered(n, 1 + rng.below(12), 1 + rng.below(6), &mut rng);
        let opts = BuildOptions {
            fanout: 2 + rng.below(9),
            s: 1 + rng.below(3),
            min_leaf: 2 + rng.below(12),
            neighbours: rng.below(8),
            reverse: rng.below(4),
            ..Default::default()
        };
        let tree = bounded(&m, &opts);
        tree.check().unwrap_or_else(|e| panic!("trial {trial}: {e}"));
        for (i, nd) in tree.nodes.iter().enumerate() {
            assert!(nd.children.len() <= opts.fanout, "trial {trial}: node {i} has {} children", nd.children.len());
            assert!(nd.samples.len() <= opts.fanout * opts.s, "trial {trial}: node {i}");
            assert!(nd.children.is_empty() || nd.children.len() >= 2, "trial {trial}: node {i} has one child");
            if !nd.children.is_empty() {
                let mut union: Vec<usize> =
                    nd.children.iter().flat_map(|&c| tree.nodes[c].members.iter().copied()).collect();
                union.sort_unstable();
                assert_eq!(union, nd.members, "trial {trial}: node {i}");
            }
            grouped += nd.group as usize;
        }
        for (i, l) in tree.neighbours.iter().enumerate() {
            assert!(l.len() >= opts.neighbours.min(n - 1) && l.len() <= opts.neighbours + opts.reverse);
            assert!(!l.contains(&i), "trial {trial}: {i} lists itself");
        }
    }
    assert!(grouped > 50, "the trials should exercise intermediate nodes, got {grouped}");
}

/// `n` random frame sequences in `classes` classes (a class's frames drift
/// around its own random walk), prepared for the elastic match.
fn sequences(n: usize, classes: usize, rng: &mut SplitMix64) -> Vec<elastic::Seq> {
    let dims = 6;
    let walks: Vec<Vec<Vec<f64>>> = (0..classes)
        .map(|_| {
            let mut x: Vec<f64> = (0..dims).map(|_| rng.range(-3.0, 3.0)).collect();
            (0..40)
                .map(|_| {
                    for v in &mut x {
                        *v += 0.3 * rng.normal();
                    }
                    x.clone()
                })
                .collect()
        })
        .collect();
    (0..n)
        .map(|_| {
            let w = &walks[rng.below(classes)];
            let start = rng.below(10);
            let len = 8 + rng.below(20);
            let noise = rng.range(0.05, 0.4);
            let rows: Vec<Vec<f64>> =
                (0..len).map(|f| w[(start + f).min(39)].iter().map(|v| v + noise * rng.normal()).collect()).collect();
            elastic::Seq::from_rows(&rows)
        })
        .collect()
}

/// The sampled build (a quarter of the library as sample, the rest assigned
/// and refined, lists by NN-descent) against the exact build from all
/// pairs: for every motion as a leave-one-out query, the first leaf each
/// search reaches, and the top 10 of each against brute force.
#[test]
fn sampled_build_agrees_with_the_exact_one() {
    let mut rng = SplitMix64::new(5);
    let n = 600;
    let seqs = sequences(n, 9, &mut rng);
    let params = elastic::MatchParams::default();
    let full = elastic::matrix(&seqs, 0..n, &params, None);
    let m = DistMatrix::square((0..n).map(|i| format!("m{i:04}")).collect(), full);
    let opts = BuildOptions { sample: 150, ..Default::default() };
    let exact = bounded(&m, &opts);
    let od = OnDemand::new(BTreeMap::from([(LevelSel::Body, (seqs, params))]));
    let sampled = build_tree(m.cols.clone(), vec![None; n], &od, &opts).unwrap();
    sampled.check().unwrap();
    let spent = od.evals.load(std::sync::atomic::Ordering::Relaxed);
    assert!(spent < (n * (n - 1) / 2) as u64, "the sampled build measured {spent} pairs, all pairs are fewer");
    assert!(sampled.settings.distances.as_deref().unwrap().starts_with("on demand, sampled (150 of 600)"));

    let (mut same_leaf, mut overlap_exact, mut overlap_sampled) = (0, 0.0, 0.0);
    for q in 0..n {
        let row = m.row(q);
        let so = SearchOptions { pool: 30, ef: 15, width: 10, exclude: Some(q), all_leaves: false };
        let mut dist = |_: LevelSel, j: usize, _: f64| Some(row[j]);
        let (a, b) = (exact.search(&so, LevelSel::Body, &mut dist), sampled.search(&so, LevelSel::Body, &mut dist));
        let members = |t: &IndexTree, leaf: usize| -> Vec<usize> {
            t.nodes[leaf].members.iter().copied().filter(|&x| x != q).collect()
        };
        let (la, lb) = (members(&exact, a.leaves[0]), members(&sampled, b.leaves[0]));
        same_leaf += la.iter().any(|x| lb.contains(x)) as usize;
        let mut brute: Vec<usize> = (0..n).filter(|&j| j != q).collect();
        brute.sort_by(|&x, &y| row[x].total_cmp(&row[y]).then(x.cmp(&y)));
        let top = |f: &indextree::Found| {
            let mut v = f.measured.clone();
            v.sort_by(|x, y| x.1.total_cmp(&y.1).then(x.0.cmp(&y.0)));
            v.into_iter().take(10).map(|(j, _)| j).collect::<Vec<_>>()
        };
        let ov = |t: Vec<usize>| brute[..10].iter().filter(|j| t.contains(j)).count() as f64 / 10.0;
        overlap_exact += ov(top(&a));
        overlap_sampled += ov(top(&b));
    }
    let share = same_leaf as f64 / n as f64;
    let (oe, os) = (overlap_exact / n as f64, overlap_sampled / n as f64);
    eprintln!("reached leaves share a motion: {share:.3}; top-10 overlap exact {oe:.3}, sampled {os:.3}");
    // Measured 2026-12-14: 0.88 of the queries reach a leaf sharing a
    // motion with the exact tree's; top-10 overlap .965 exact, .985 sampled.
    assert!(
        share >= 0.8,
        "the sampled tree reaches a leaf sharing a motion with the exact one's for {share:.3} of the queries (measured 0.88)"
    );
    assert!(os >= oe - 0.05, "sampled top-10 overlap {os:.3} against exact {oe:.3}");
}
