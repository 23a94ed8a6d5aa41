//! Real per-level distance matrices of a labelled folder of mocap files,
//! computed with the project's own stages (mocap-parse → keyframe →
//! elastic, default parameters), shared by the real-data test and the
//! `real_study` example.
#![allow(dead_code)]

use elastic::{matrix, prepare, MatchParams};
use keyframe::KeyframeParams;
use mocap_parse::{parse_motion, read_labels, ParseOptions};
use motion_model::{DistMatrix, Level, LevelSel};
use rayon::prelude::*;
use std::path::Path;

pub struct Library {
    pub ids: Vec<String>,
    pub labels: Vec<Option<String>>,
    pub levels: [DistMatrix; 5],
    pub body: DistMatrix,
    pub keyframe_params: serde_json::Value,
    pub match_params: serde_json::Value,
}

/// Every `.bvh` of `dir` (sorted by name), labels from `dir/labels.csv`.
pub fn load(dir: &Path) -> Library {
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x.eq_ignore_ascii_case("bvh")))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no BVH files in {}", dir.display());
    let labels = read_labels(&dir.join("labels.csv")).unwrap();
    let kp = KeyframeParams::default();
    let motions: Vec<_> = files
        .par_iter()
        .map(|p| {
            let m = parse_motion(p, &ParseOptions::default()).unwrap_or_else(|e| panic!("{e}"));
            let kf = keyframe::extract(&m, &kp).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            (m, kf)
        })
        .collect();
    let ids: Vec<String> = motions.iter().map(|(m, _)| m.id.clone()).collect();
    let labs: Vec<Option<String>> = ids.iter().map(|id| labels.get(id).cloned()).collect();
    let mp = MatchParams::default();
    let mat = |sel: LevelSel| {
        let seqs: Vec<_> = motions.iter().map(|(m, kf)| prepare(m, kf, sel, &mp)).collect();
        DistMatrix::square(ids.clone(), matrix(&seqs, 0..seqs.len(), &mp, None))
    };
    let levels: [DistMatrix; 5] = std::array::from_fn(|i| mat(LevelSel::Level(Level::ALL[i])));
    let body = mat(LevelSel::Body);
    Library {
        ids,
        labels: labs,
        levels,
        body,
        keyframe_params: motions[0].1.params.clone(),
        match_params: serde_json::to_value(&mp).unwrap(),
    }
}

/// Label purity of a partition: Σ majority-label counts / labelled members.
pub fn purity(labels: &[Option<String>], clusters: &[Vec<usize>]) -> f64 {
    let mut top = 0;
    let mut all = 0;
    for c in clusters {
        let mut count = std::collections::BTreeMap::new();
        for &m in c {
            if let Some(l) = &labels[m] {
                *count.entry(l.as_str()).or_insert(0usize) += 1;
                all += 1;
            }
        }
        top += count.values().max().copied().unwrap_or(0);
    }
    top as f64 / all.max(1) as f64
}
