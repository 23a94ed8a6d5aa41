//! Retrieval on the real labelled mocap of `$MOCAP_DATA` (see
//! ../shared/data/README.md), the whole pipeline run in-process through the
//! stage libraries with their defaults.

mod common;

use elastic::{MatchParams, Metric};
use motion_model::{LevelSel, Motion};
use rayon::prelude::*;
use retrieve::eval;
use std::path::{Path, PathBuf};

/// Every labelled mocap file of a data set, parsed with the defaults, in
/// file-name order.
fn load(set: &Path) -> Vec<Motion> {
    assert!(set.is_dir(), "{} is missing from MOCAP_DATA", set.display());
    let labels = mocap_parse::read_labels(&set.join("labels.csv")).expect("labels.csv");
    let mut files: Vec<PathBuf> = std::fs::read_dir(set)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| mocap_parse::fk::is_mocap_file(p))
        .collect();
    files.sort();
    files
        .par_iter()
        .filter_map(|p| {
            let name = p.file_name()?.to_str()?.to_string();
            let label = labels.get(&name)?.clone();
            let mut m = mocap_parse::parse_motion(p, &Default::default()).unwrap_or_else(|e| panic!("{e}"));
            m.label = Some(label);
            Some(m)
        })
        .collect()
}

fn body_matrix(motions: &[Motion], kfs: &[motion_model::KeyframeRecord], metric: Metric) -> motion_model::DistMatrix {
    common::matrix(motions, kfs, LevelSel::Body, &MatchParams { metric, ..Default::default() })
}

/// Mean over queries of R / (N − 1): the mAP of a random ranking, roughly.
fn chance_map(labels: &[Option<String>]) -> f64 {
    let qs = eval::queries(labels);
    qs.iter().map(|&(_, r)| r as f64 / (labels.len() - 1) as f64).sum::<f64>() / qs.len() as f64
}

/// Paper Fig. 7: elastic match against NC and NN (and DTW) on Bandai-Namco
/// (walk, walk-back, run, … each in up to 15 acting styles), every metric
/// with the elastic crate's defaults on the ACE key-frames, full body.
///
/// The paper's claim (elastic beats NC and NN) does NOT hold with these
/// defaults (elastic and NN normalised per length): the numbers are printed
/// and reported, and the test asserts only that every metric retrieves far
/// above chance. The paper's un-normalised Eq. 6 sum is printed beside it.
#[test]
#[ignore = "needs MOCAP_DATA"]
fn bandai_elastic_against_nc_and_nn() {
    let dir = motion_model::testdata::need_data();
    let t0 = std::time::Instant::now();
    let motions = load(&dir.join("bandai-namco-1"));
    assert_eq!(motions.len(), 174);
    let kfs = common::keyframes(&motions, &keyframe::KeyframeParams::default());
    let labels: Vec<Option<String>> = motions.iter().map(|m| m.label.clone()).collect();
    let chance = chance_map(&labels);
    eprintln!(
        "bandai: {} motions parsed and key-framed in {:.1}s; chance mAP ≈ {chance:.4}",
        motions.len(),
        t0.elapsed().as_secs_f64()
    );
    // Each metric with the mAP it measures (floors 0.05 below).
    let runs = [
        ("elastic", MatchParams::default(), 0.7215),
        ("nc", MatchParams { metric: Metric::Nc, ..Default::default() }, 0.7059),
        ("nn", MatchParams { metric: Metric::Nn, ..Default::default() }, 0.7336),
        ("dtw", MatchParams { metric: Metric::Dtw, ..Default::default() }, 0.7152),
        ("elastic-paper-sum", MatchParams { normalise: false, ..Default::default() }, 0.6206),
    ];
    let mut maps = std::collections::BTreeMap::new();
    for (name, p, measured) in runs {
        let m = common::matrix(&motions, &kfs, LevelSel::Body, &p);
        let s = eval::evaluate_matrix(&m, &labels);
        eprintln!("bandai {name:>18}: mAP {:.4}  P@10 {:.4}  1-NN {:.4}", s.map, s.p_at_10, s.nn1_accuracy);
        assert!(s.map >= measured - 0.05, "{name}: mAP {}, measured {measured} (chance {chance:.4})", s.map);
        maps.insert(name, s.map);
    }
    let verdict = if maps["elastic"] > maps["nc"] && maps["elastic"] > maps["nn"] { "holds" } else { "does not hold" };
    eprintln!(
        "bandai: the Fig. 7 claim {verdict}: elastic − NC = {:+.4}, elastic − NN = {:+.4} ({:.1}s)",
        maps["elastic"] - maps["nc"],
        maps["elastic"] - maps["nn"],
        t0.elapsed().as_secs_f64()
    );
}

/// The index tree against brute force on Bandai-Namco, leave-one-out.
#[test]
#[ignore = "needs MOCAP_DATA"]
fn bandai_tree_against_brute_force() {
    let dir = motion_model::testdata::need_data();
    let motions = load(&dir.join("bandai-namco-1"));
    let tmp = tempfile::tempdir().unwrap();
    let built = common::build(tmp.path(), motions, &indextree::BuildOptions::default());
    let lib = retrieve::Library::load(&built.index).unwrap();
    let opts = retrieve::QueryOptions { pool: retrieve::DEFAULT_POOL, ..Default::default() };
    let loo = eval::leave_one_out(&lib, &opts, false);
    eprintln!(
        "bandai tree ({} leaves): mAP {:.4} (returned only {:.4}) P@10 {:.4} 1-NN {:.4}, {:.1} evals/query; brute: mAP {:.4} P@10 {:.4} 1-NN {:.4}, {:.1} evals/query; top-10 overlap {:.4}",
        lib.tree.leaves().len(),
        loo.tree.map,
        loo.tree.map_returned,
        loo.tree.p_at_10,
        loo.tree.nn1_accuracy,
        loo.tree.distance_evals_per_query,
        loo.brute.map,
        loo.brute.p_at_10,
        loo.brute.nn1_accuracy,
        loo.brute.distance_evals_per_query,
        loo.top10_overlap
    );
    assert_eq!(loo.brute.queries, lib.len() - 3, "the singletons dance-short, kick and respond are distractors only");
    // The point of the tree: far fewer distance evaluations per query (the
    // diffusion re-ranking's head is the pool the search measures anyway).
    assert!(
        loo.tree.distance_evals_per_query <= 0.40 * loo.brute.distance_evals_per_query,
        "tree {} vs brute {} evaluations per query, measured 58.3 vs 173",
        loo.tree.distance_evals_per_query,
        loo.brute.distance_evals_per_query
    );
    assert!(loo.brute.map - loo.tree.map <= 0.02, "tree mAP {} vs brute {}", loo.tree.map, loo.brute.map);
    // Brute force is the elastic body matrix evaluated leave-one-out, each
    // distance over the motion's density divisor, the head re-ranked by
    // diffusion (both recomputed here from the matrix alone).
    let d = lib.tree.density.clone().expect("the default index has density radii");
    let g = lib.tree.diffusion.clone().expect("the default index has a diffusion graph");
    let scores: Vec<eval::Score> = eval::queries(lib.labels())
        .into_iter()
        .map(|(q, r)| {
            let ranking = common::diffused_ranking(&built.body, q, (d.k, d.exponent), &g);
            eval::score(&eval::relevance(q, &ranking, lib.labels()), r)
        })
        .collect();
    assert_eq!(loo.brute.map, eval::summarize(&scores).map);
    let unscaled = eval::evaluate_matrix(&built.body, lib.labels()).map;
    eprintln!("bandai brute force mAP {:.4}, unscaled {unscaled:.4}", loo.brute.map);
}

/// HDM05: a query by one actor must find the same class performed by the
/// others (the README's "real test").
#[test]
#[ignore = "needs MOCAP_DATA"]
fn hdm05_cross_actor_retrieval() {
    let dir = motion_model::testdata::need_data();
    let t0 = std::time::Instant::now();
    let motions = load(&dir.join("hdm05-train"));
    let kfs = common::keyframes(&motions, &keyframe::KeyframeParams::default());
    eprintln!("hdm05: {} motions parsed and key-framed in {:.1}s", motions.len(), t0.elapsed().as_secs_f64());
    let actor = |m: &Motion| m.id.split('_').nth(1).unwrap_or("").to_string();
    let m = body_matrix(&motions, &kfs, Metric::Elastic);
    let n = motions.len();
    let mut right = 0;
    for q in 0..n {
        let row = m.row(q);
        let best = (0..n)
            .filter(|&j| actor(&motions[j]) != actor(&motions[q]))
            .min_by(|&a, &b| row[a].total_cmp(&row[b]).then(m.cols[a].cmp(&m.cols[b])))
            .unwrap();
        right += (motions[best].label == motions[q].label) as usize;
    }
    let acc = right as f64 / n as f64;
    // Chance: the share of other-actor motions with the query's label.
    let chance = (0..n)
        .map(|q| {
            let others: Vec<usize> = (0..n).filter(|&j| actor(&motions[j]) != actor(&motions[q])).collect();
            others.iter().filter(|&&j| motions[j].label == motions[q].label).count() as f64 / others.len() as f64
        })
        .sum::<f64>()
        / n as f64;
    eprintln!(
        "hdm05 cross-actor 1-NN accuracy {acc:.4} over {n} queries (chance {chance:.4}; {:.1}s)",
        t0.elapsed().as_secs_f64()
    );
    assert!(acc >= 0.95, "cross-actor 1-NN accuracy {acc}, measured 1.0 (chance {chance:.4})");
    // And the full leave-one-out ranking finds the class far above chance.
    let labels: Vec<Option<String>> = motions.iter().map(|m| m.label.clone()).collect();
    let s = eval::evaluate_matrix(&m, &labels);
    eprintln!(
        "hdm05 elastic: mAP {:.4} P@10 {:.4} 1-NN {:.4} (chance mAP ≈ {:.4})",
        s.map,
        s.p_at_10,
        s.nn1_accuracy,
        chance_map(&labels)
    );
    assert!(s.map >= 0.865, "hdm05 elastic mAP {}, measured 0.9151", s.map);
    // A library file given as a query file is parsed and key-framed exactly
    // as the library was: it finds itself at distance 0.
    let tmp = tempfile::tempdir().unwrap();
    let sample: Vec<Motion> = motions.iter().step_by(12).cloned().collect();
    let built = common::build(tmp.path(), sample, &indextree::BuildOptions::paper());
    let lib = retrieve::Library::load(&built.index).unwrap();
    for m in built.motions.iter().take(4) {
        let path = PathBuf::from(m.source.as_deref().unwrap());
        let (_, kf, seqs) = lib.prepare_file(&path, &Default::default()).unwrap();
        assert_eq!(kf.keyframes, built.keyframes[lib.position(&m.id).unwrap()].keyframes, "{}", m.id);
        let res = lib.query(&seqs, &retrieve::QueryOptions { top: 1, ..Default::default() }).unwrap();
        assert_eq!((res.hits[0].id.as_str(), res.hits[0].distance), (m.id.as_str(), 0.0));
    }
}
