//! On real key-frames from $MOCAP_DATA/bandai-namco-1 (parsed by
//! mocap-parse, key-framed by keyframe with their defaults): the fast
//! distances equal the f64 references, and ranking with early abandoning
//! equals ranking by the full distances.

use elastic::{distance, elastic_match, prepare, rank, MatchParams, Metric, Seq};
use motion_model::LevelSel;
use std::path::PathBuf;

fn library(dir: PathBuf, every: usize) -> Vec<(motion_model::Motion, motion_model::KeyframeRecord)> {
    let dir = dir.join("bandai-namco-1");
    assert!(dir.is_dir(), "MOCAP_DATA is set but {} is missing", dir.display());
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "bvh"))
        .collect();
    files.sort();
    assert!(files.len() > 100, "bandai-namco-1 should hold 174 clips");
    files
        .iter()
        .step_by(every)
        .map(|f| {
            let m = mocap_parse::parse_motion(f, &mocap_parse::ParseOptions::default()).unwrap();
            let k = keyframe::extract(&m, &keyframe::KeyframeParams::default()).unwrap();
            (m, k)
        })
        .collect()
}

#[test]
#[ignore = "needs MOCAP_DATA"]
fn early_abandoned_ranking_equals_full_ranking_on_real_keyframes() {
    let dir = motion_model::testdata::need_data();
    // Every 4th clip: ~44 motions of all ten contents.
    let lib = library(dir, 4);
    for sel in [LevelSel::Body, LevelSel::Level(motion_model::Level::L2)] {
        for metric in [Metric::Elastic, Metric::Dtw, Metric::Nn] {
            for normalise in [false, true] {
                let p = MatchParams { metric, normalise, ..MatchParams::default() };
                let seqs: Vec<Seq> = lib.iter().map(|(m, k)| prepare(m, k, sel, &p)).collect();
                let n = seqs.len();
                let full: Vec<Vec<f64>> =
                    (0..n).map(|i| (0..n).map(|j| distance(&seqs[i], &seqs[j], &p)).collect()).collect();
                for q in 0..n {
                    let mut want: Vec<(usize, f64)> = (0..n).filter(|&j| j != q).map(|j| (j, full[q][j])).collect();
                    want.sort_by(|x, y| x.1.total_cmp(&y.1).then(x.0.cmp(&y.0)));
                    for k in [1, 10] {
                        let got = rank(&seqs[q], &seqs, &p, k, Some(q));
                        assert_eq!(got, want[..k].to_vec(), "{sel} {metric} normalise={normalise} query {q} k={k}");
                    }
                }
            }
        }
    }
}

#[test]
#[ignore = "needs MOCAP_DATA"]
fn fast_elastic_equals_the_f64_reference_on_real_keyframes() {
    let dir = motion_model::testdata::need_data();
    let lib = library(dir, 7);
    let mut worst = 0.0f64;
    for sel in [LevelSel::Body, LevelSel::Level(motion_model::Level::L1), LevelSel::Level(motion_model::Level::L5)] {
        for normalise in [false, true] {
            let p = MatchParams { normalise, ..MatchParams::default() };
            let seqs: Vec<Seq> = lib.iter().map(|(m, k)| prepare(m, k, sel, &p)).collect();
            for a in &seqs {
                for b in &seqs {
                    let f = distance(a, b, &p);
                    let r = elastic_match(a, b, p.threshold, normalise);
                    let rel = (f - r).abs() / r.max(1e-12);
                    worst = worst.max(if r == 0.0 { f } else { rel });
                    assert!(rel <= 1e-5 || (r == 0.0 && f == 0.0), "{sel}: fast {f} vs reference {r}");
                }
            }
        }
    }
    // All frames: long sequences, where f32 frame distances are summed over
    // hundreds of rows (elastic and DTW).
    for (metric, normalise) in [(Metric::Elastic, false), (Metric::Elastic, true), (Metric::Dtw, false)] {
        let p = MatchParams { metric, normalise, frames: elastic::Frames::All, ..MatchParams::default() };
        let seqs: Vec<Seq> = lib.iter().take(5).map(|(m, k)| prepare(m, k, LevelSel::Body, &p)).collect();
        assert!(seqs.iter().all(|s| s.len() > 50));
        for a in &seqs {
            for b in &seqs {
                let f = distance(a, b, &p);
                let r = match metric {
                    Metric::Elastic => elastic_match(a, b, p.threshold, normalise),
                    _ => elastic::dtw_reference(a, b),
                };
                let rel = (f - r).abs() / r.max(1e-12);
                worst = worst.max(if r == 0.0 { f } else { rel });
                assert!(
                    rel <= 1e-5 || (r == 0.0 && f == 0.0),
                    "{metric} normalise={normalise} all frames: fast {f} vs reference {r}"
                );
            }
        }
    }
    eprintln!("worst relative difference fast vs f64 reference: {worst:e}");
}
