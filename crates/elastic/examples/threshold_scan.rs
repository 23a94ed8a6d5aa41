//! The measurement behind the elastic defaults: leave-one-out retrieval on
//! a labelled folder (mAP, precision at 10, 1-NN accuracy; relevant = same
//! label) for the relative boundary threshold ρ, the absolute threshold,
//! normalisation on and off, and the baselines NC, NN and DTW, on the full
//! body and on level 1.
//!
//! ```text
//! cargo run --release -p elastic --example threshold_scan -- $MOCAP_DATA/bandai-namco-1
//! ```

mod common;

use elastic::{matrix, prepare, MatchParams, Metric, Seq, Threshold};
use motion_model::{Level, LevelSel};
use rayon::prelude::*;
use std::collections::HashMap;
use std::path::PathBuf;

fn main() {
    let dir = common::data_dir();
    let labels: HashMap<String, String> = std::fs::read_to_string(dir.join("labels.csv"))
        .expect("labels.csv")
        .lines()
        .skip(1)
        .filter_map(|l| {
            let mut it = l.split(',');
            Some((it.next()?.to_string(), it.next()?.to_string()))
        })
        .collect();
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().and_then(|n| n.to_str()).is_some_and(|n| labels.contains_key(n)))
        .collect();
    files.sort();
    let lib: Vec<_> = files.par_iter().map(|f| common::motion_and_keyframes(f)).collect();
    let label: Vec<&str> = files.iter().map(|f| labels[f.file_name().unwrap().to_str().unwrap()].as_str()).collect();
    println!("{} labelled motions from {}", lib.len(), dir.display());

    let mut configs: Vec<(String, MatchParams)> = Vec::new();
    for normalise in [false, true] {
        for rho in [0.0, 0.1, 0.25, 0.5, 1.0, 2.0] {
            configs.push((
                format!("elastic rel ρ={rho:<4} norm={normalise}"),
                MatchParams { threshold: Threshold::Relative(rho), normalise, ..MatchParams::default() },
            ));
        }
        configs.push((
            format!("elastic abs ∞      norm={normalise}"),
            MatchParams { threshold: Threshold::Absolute(1e300), normalise, ..MatchParams::default() },
        ));
        configs.push((
            format!("nn                 norm={normalise}"),
            MatchParams { metric: Metric::Nn, normalise, ..MatchParams::default() },
        ));
    }
    configs.push(("nc".into(), MatchParams { metric: Metric::Nc, ..MatchParams::default() }));
    configs.push(("dtw".into(), MatchParams { metric: Metric::Dtw, ..MatchParams::default() }));

    for sel in [LevelSel::Body, LevelSel::Level(Level::L1)] {
        println!("\n{sel}:  {:<34} {:>6} {:>6} {:>6}", "distance", "mAP", "P@10", "1-NN");
        for (name, p) in &configs {
            let seqs: Vec<Seq> = lib.iter().map(|(m, k)| prepare(m, k, sel, p)).collect();
            let n = seqs.len();
            let d = matrix(&seqs, 0..n, p, None);
            let (map, p10, nn1) = loo(&d, n, &label);
            println!("       {name:<34} {map:>6.3} {p10:>6.3} {nn1:>6.3}");
        }
    }
}

/// Leave-one-out mean average precision, precision at 10 and 1-NN accuracy
/// over the queries whose label has at least one other member.
fn loo(d: &[f64], n: usize, label: &[&str]) -> (f64, f64, f64) {
    let (mut map, mut p10, mut nn1, mut q) = (0.0, 0.0, 0.0, 0.0);
    for i in 0..n {
        let rel_total = (0..n).filter(|&j| j != i && label[j] == label[i]).count();
        if rel_total == 0 {
            continue;
        }
        let mut order: Vec<usize> = (0..n).filter(|&j| j != i).collect();
        order.sort_by(|&a, &b| d[i * n + a].total_cmp(&d[i * n + b]).then(a.cmp(&b)));
        let (mut hits, mut ap) = (0.0, 0.0);
        for (r, &j) in order.iter().enumerate() {
            if label[j] == label[i] {
                hits += 1.0;
                ap += hits / (r + 1) as f64;
            }
        }
        map += ap / rel_total as f64;
        p10 += order.iter().take(10).filter(|&&j| label[j] == label[i]).count() as f64 / 10.0;
        nn1 += (label[order[0]] == label[i]) as u8 as f64;
        q += 1.0;
    }
    (map / q, p10 / q, nn1 / q)
}
