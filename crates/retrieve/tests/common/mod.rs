//! Builds libraries in-process through the stage libraries (key-frames,
//! elastic matrices, index tree), writing the files `retrieve` reads.
#![allow(dead_code)]

use elastic::MatchParams;
use indextree::BuildOptions;
use keyframe::KeyframeParams;
use motion_model::rng::SplitMix64;
use motion_model::{DistMatrix, KeyframeRecord, Level, LevelSel, Motion};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Feature dimensions of the hand-made motions, per level.
pub const DIMS: [usize; 5] = [4, 9, 15, 15, 6];

/// A periodic motion of class `class`: per level and component a sine of
/// the class's frequency, amplitude and phase, played at a random speed
/// (±10 %) from a random start, with noise.
pub fn synth_motion(id: &str, label: &str, class: u64, rng: &mut SplitMix64) -> Motion {
    let mut crng = SplitMix64::new(1000 + class);
    let freq = 0.6 + 0.5 * class as f64;
    let frames = 60 + rng.below(30);
    let speed = rng.range(0.9, 1.1);
    let start = rng.range(0.0, 1.0);
    let mut features = BTreeMap::new();
    for l in Level::ALL {
        let d = DIMS[l.index()];
        let amp: Vec<f64> = (0..d).map(|_| crng.range(0.2, 1.0)).collect();
        let phase: Vec<f64> = (0..d).map(|_| crng.range(0.0, std::f64::consts::TAU)).collect();
        let rows = (0..frames)
            .map(|f| {
                let t = start + speed * f as f64 / 30.0;
                (0..d)
                    .map(|k| amp[k] * (std::f64::consts::TAU * freq * t + phase[k]).sin() + 0.03 * rng.normal())
                    .collect()
            })
            .collect();
        features.insert(l, rows);
    }
    Motion {
        id: id.into(),
        label: Some(label.into()),
        fps: 30.0,
        frames,
        features,
        source: None,
        meta: BTreeMap::new(),
        ..Default::default()
    }
}

/// `per_class` motions of each of `classes` classes, ids `c<class>_<i>.bvh`.
pub fn synth_library(classes: u64, per_class: usize, seed: u64) -> Vec<Motion> {
    let mut rng = SplitMix64::new(seed);
    let mut out = Vec::new();
    for c in 0..classes {
        for i in 0..per_class {
            out.push(synth_motion(&format!("c{c}_{i:02}.bvh"), &format!("class{c}"), c, &mut rng));
        }
    }
    out
}

/// Key-frames with the default (ACE) parameters.
pub fn keyframes(motions: &[Motion], params: &KeyframeParams) -> Vec<KeyframeRecord> {
    motions.iter().map(|m| keyframe::extract(m, params).expect("key-frames")).collect()
}

/// The full matrix of one level selection.
pub fn matrix(motions: &[Motion], kfs: &[KeyframeRecord], sel: LevelSel, params: &MatchParams) -> DistMatrix {
    let seqs: Vec<elastic::Seq> = motions.iter().zip(kfs).map(|(m, k)| elastic::prepare(m, k, sel, params)).collect();
    let ids = motions.iter().map(|m| m.id.clone()).collect();
    DistMatrix::square(ids, elastic::matrix(&seqs, 0..seqs.len(), params, None))
}

/// A library on disk: `dir/{motions.jsonl, keyframes.jsonl, index.json}`.
pub struct Built {
    pub index: PathBuf,
    pub body: DistMatrix,
    pub motions: Vec<Motion>,
    pub keyframes: Vec<KeyframeRecord>,
}

/// The paper tree (`opts.paper`, built by `indextree::build` from all five
/// level matrices) or the bounded tree (`indextree::build_tree` from the
/// body matrix), written with its motions and key-frames.
pub fn build(dir: &Path, motions: Vec<Motion>, opts: &BuildOptions) -> Built {
    let kp = KeyframeParams::default();
    let kfs = keyframes(&motions, &kp);
    let mp = MatchParams::default();
    let body = matrix(&motions, &kfs, LevelSel::Body, &mp);
    let ids: Vec<String> = motions.iter().map(|m| m.id.clone()).collect();
    let labels = motions.iter().map(|m| m.label.clone()).collect();
    let mut tree = if opts.paper {
        let levels: [DistMatrix; 5] =
            std::array::from_fn(|i| matrix(&motions, &kfs, LevelSel::Level(Level::ALL[i]), &mp));
        indextree::build(ids, labels, &levels, Some(&body), opts).expect("tree")
    } else {
        let by_level = BTreeMap::from([(LevelSel::Body, &body)]);
        indextree::build_tree(ids, labels, &indextree::dist::Matrices { by_level }, opts).expect("tree")
    };
    tree.settings.motions = "motions.jsonl".into();
    tree.settings.keyframes = "keyframes.jsonl".into();
    // As the indextree binary records them: the params of the first
    // key-frame record (resolved on that motion; a motion-scope request is
    // resolved again on each query).
    tree.settings.keyframe_params = kfs[0].params.clone();
    for sel in LevelSel::ALL {
        tree.settings.match_params.insert(sel.name().into(), serde_json::to_value(&mp).unwrap());
    }
    motion_model::io::write_jsonl(&dir.join("motions.jsonl"), &motions).unwrap();
    motion_model::io::write_jsonl(&dir.join("keyframes.jsonl"), &kfs).unwrap();
    tree.lines = Some(indextree::Lines {
        motions: lines(&dir.join("motions.jsonl")),
        keyframes: lines(&dir.join("keyframes.jsonl")),
    });
    let index = dir.join("index.json");
    motion_model::io::write_json(&index, &tree).unwrap();
    Built { index, body, motions, keyframes: kfs }
}

/// Where each record of a JSON Lines file lies, as the indextree binary
/// records it (format 6).
pub fn lines(path: &Path) -> indextree::FileLines {
    let mut spans = Vec::new();
    motion_model::io::for_each_jsonl_span(path, |s, _: serde_json::Value| {
        spans.push(s);
        Ok(())
    })
    .unwrap();
    indextree::FileLines { bytes: std::fs::metadata(path).unwrap().len(), spans }
}

/// A paper tree with small leaves, so it has several and top-up is
/// exercised.
pub fn small_tree() -> BuildOptions {
    BuildOptions { min_leaf: 4, s: 2, k: 3, ..BuildOptions::paper() }
}

/// The synthetic BVH library of mocap-parse (`per_class` clips of each of
/// its 8 classes, short clips), parsed and built into `dir`. Returns the
/// built library and the folder of BVH files.
pub fn build_bvh(dir: &Path, per_class: usize) -> (Built, PathBuf) {
    build_bvh_with(dir, per_class, &small_tree())
}

/// [`build_bvh`] with the given tree options.
pub fn build_bvh_with(dir: &Path, per_class: usize, tree: &BuildOptions) -> (Built, PathBuf) {
    let data = dir.join("library");
    let opts = mocap_synth::SynthOptions { per_class, min_seconds: 1.5, max_seconds: 3.0, ..Default::default() };
    let clips = mocap_synth::generate(&data, &opts).expect("synthetic library");
    let motions: Vec<Motion> = clips
        .iter()
        .map(|c| {
            let mut m = mocap_parse::parse_motion(&data.join(&c.file), &Default::default()).expect("parse");
            m.label = Some(c.class.name().to_string());
            m
        })
        .collect();
    (build(dir, motions, tree), data)
}

/// Brute force's leave-one-out ranking from the body matrix alone, the
/// density scaling recomputed from it: each motion's distance over its
/// radius (its distance to its k-th nearest other motion, the query left
/// out) to the power `exponent`, ties by id.
pub fn scaled_ranking(body: &DistMatrix, q: usize, k: usize, exponent: f64) -> Vec<usize> {
    let n = body.n_cols();
    let divisor = |m: usize| {
        let mut r: Vec<f64> = (0..n).filter(|&j| j != m && j != q).map(|j| body.get(m, j)).collect();
        r.sort_by(f64::total_cmp);
        r[k - 1].max(1e-12).powf(exponent)
    };
    let score: Vec<f64> = (0..n).map(|m| body.get(q, m) / divisor(m)).collect();
    let mut order: Vec<usize> = (0..n).filter(|&j| j != q).collect();
    order.sort_by(|&a, &b| score[a].total_cmp(&score[b]).then_with(|| body.cols[a].cmp(&body.cols[b])));
    order
}

/// [`scaled_ranking`] with its head re-ranked by diffusion, recomputed
/// from the body matrix alone and solved densely (indextree iterates). The
/// head: the first `seeds` of the scaled ranking (all `shortlist` when
/// `seeds` is 0), then, hop by hop, the motions these are joined to, until
/// it holds `shortlist`; the rest follow in the scaled order. The graph
/// joins each head motion to its `k` nearest other motions of the library
/// without `q` (ties by index), and the query to its `k` nearest seeds;
/// affinities `exp(−d² / (σ_a σ_b))`, `σ` the distance to the `scale`-th
/// nearest; scores `(I − αS)⁻¹ y`, highest first, ties and unreached
/// motions in the head's order.
pub fn diffused_ranking(
    body: &DistMatrix,
    q: usize,
    density: (usize, f64),
    g: &indextree::diffusion::Diffusion,
) -> Vec<usize> {
    let (k, scale, alpha, shortlist) = (g.k, g.scale, g.alpha, g.shortlist);
    let n = body.n_cols();
    let scaled = scaled_ranking(body, q, density.0, density.1);
    let nearest = |m: usize| {
        let mut r: Vec<usize> = (0..n).filter(|&j| j != m && j != q).collect();
        r.sort_by(|&a, &b| body.get(m, a).total_cmp(&body.get(m, b)).then(a.cmp(&b)));
        r.truncate(k);
        r
    };
    let len = shortlist.min(scaled.len());
    let seeds = if g.seeds == 0 { len } else { g.seeds.min(len) };
    let mut head: Vec<usize> = scaled[..seeds].to_vec();
    let mut hop = head.clone();
    while head.len() < len && !hop.is_empty() {
        let reached: Vec<usize> = hop.iter().flat_map(|&m| nearest(m)).collect();
        hop.clear();
        for m in reached {
            if head.len() < len && !head.contains(&m) {
                head.push(m);
                hop.push(m);
            }
        }
    }
    let mut order = head.clone();
    order.extend(scaled.iter().filter(|m| !head.contains(m)));
    let h = head.len();
    let lists: Vec<Vec<usize>> = head.iter().map(|&m| nearest(m)).collect();
    let sigma: Vec<f64> = head.iter().zip(&lists).map(|(&m, l)| body.get(m, l[scale - 1]).max(1e-12)).collect();
    let mut w = vec![vec![0.0; h + 1]; h + 1];
    for a in 0..h {
        for b in 0..h {
            if a != b && (lists[a].contains(&head[b]) || lists[b].contains(&head[a])) {
                let d = body.get(head[a], head[b]);
                w[a][b] = (-d * d / (sigma[a] * sigma[b])).exp();
            }
        }
    }
    let mut by_distance: Vec<usize> = (0..seeds).collect();
    by_distance.sort_by(|&a, &b| body.get(q, head[a]).total_cmp(&body.get(q, head[b])).then(a.cmp(&b)));
    by_distance.truncate(k);
    let sq = body.get(q, head[by_distance[scale - 1]]).max(1e-12);
    for &a in &by_distance {
        let d = body.get(q, head[a]);
        w[a][h] = (-d * d / (sq * sigma[a])).exp();
        w[h][a] = w[a][h];
    }
    let f = solve_scores(&w, alpha);
    let mut pos: Vec<usize> = (0..h).collect();
    pos.sort_by(|&a, &b| f[b].total_cmp(&f[a]));
    for (i, p) in pos.into_iter().enumerate() {
        order[i] = head[p];
    }
    order
}

/// `(I − αS) f = y` by Gaussian elimination with partial pivoting, `S` the
/// symmetric normalisation of `w`, `y` the last node's indicator; the
/// scores of the other nodes.
fn solve_scores(w: &[Vec<f64>], alpha: f64) -> Vec<f64> {
    let n = w.len();
    let deg: Vec<f64> = w.iter().map(|r| r.iter().sum::<f64>()).collect();
    let mut a: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            let mut row: Vec<f64> = (0..n)
                .map(|j| {
                    let s = if deg[i] > 0.0 && deg[j] > 0.0 { w[i][j] / (deg[i] * deg[j]).sqrt() } else { 0.0 };
                    (i == j) as u8 as f64 - alpha * s
                })
                .collect();
            row.push((i == n - 1) as u8 as f64);
            row
        })
        .collect();
    for c in 0..n {
        let p = (c..n).max_by(|&r, &s| a[r][c].abs().total_cmp(&a[s][c].abs())).unwrap();
        a.swap(c, p);
        for r in (0..n).filter(|&r| r != c) {
            let k = a[r][c] / a[c][c];
            for j in c..=n {
                a[r][j] -= k * a[c][j];
            }
        }
    }
    (0..n - 1).map(|i| a[i][n] / a[i][i]).collect()
}
