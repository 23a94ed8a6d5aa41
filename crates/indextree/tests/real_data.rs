//! The index tree on real, labelled mocap (bandai-namco-1 under
//! $MOCAP_DATA): matrices from mocap-parse → keyframe → elastic with default
//! parameters, then the tree through the library and through the binary.
mod real;

use indextree::{build, BuildOptions, IndexTree};
use motion_model::{Level, LevelSel};
use std::io::Write;
use std::process::Command;

#[test]
#[ignore = "needs MOCAP_DATA"]
fn bandai_namco_tree() {
    let dir = motion_model::testdata::need_data_set("bandai-namco-1");
    let lib = real::load(&dir);
    let n = lib.ids.len();
    assert_eq!(n, 174);

    let tree =
        build(lib.ids.clone(), lib.labels.clone(), &lib.levels, Some(&lib.body), &BuildOptions::paper()).unwrap();
    tree.check().unwrap();
    let root = &tree.nodes[0];
    assert_eq!(root.level, Some(LevelSel::Level(Level::L1)));
    assert!(root.children.len() >= 2, "the root must partition the library: {} children", root.children.len());
    let purity = indextree::show::leaf_purity(&tree).unwrap();
    // Leaves hold clips of few contents: far above the 0.17 of one leaf
    // (walk, the largest class, is 30 of 174); the floor is 0.05 under the
    // measured figure.
    assert!(purity >= 0.72, "leaf purity {purity}, measured 0.776");

    // Leave-one-out descent: every leaf once, fewer distance evaluations
    // than brute force.
    let mut evals = 0;
    for q in 0..n {
        let got = tree.descend(3, 1, Some(q), &mut |l, m| {
            assert_ne!(m, q);
            lib.levels[level_index(l)].get(q, m)
        });
        assert_eq!(got.leaves.len(), tree.leaves().len());
        evals += got.evals + tree.nodes[got.reached[0]].members.len();
    }
    assert!(evals < n * (n - 1), "the tree must prune: {evals} evaluations");

    // The binary on the same matrices.
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    for (i, m) in lib.levels.iter().enumerate() {
        m.write(&d.join(format!("dist-L{}.csv", i + 1))).unwrap();
    }
    lib.body.write(&d.join("dist-body.csv")).unwrap();
    std::fs::write(d.join("dist-body.csv.params.json"), serde_json::to_vec(&lib.match_params).unwrap()).unwrap();
    let mut motions = std::fs::File::create(d.join("motions.jsonl")).unwrap();
    let mut keyframes = std::fs::File::create(d.join("keyframes.jsonl")).unwrap();
    for (id, label) in lib.ids.iter().zip(&lib.labels) {
        writeln!(motions, "{}", serde_json::json!({"id": id, "label": label})).unwrap();
        let kf = serde_json::json!({"id": id, "method": "ace", "keyframes": {"L1": [0], "L2": [0], "L3": [0], "L4": [0], "L5": [0], "body": [0]}, "params": lib.keyframe_params});
        writeln!(keyframes, "{kf}").unwrap();
    }
    drop((motions, keyframes));
    let bin = env!("CARGO_BIN_EXE_indextree");
    let idx = d.join("index.json");
    let o = Command::new(bin)
        .args(["build", "--paper", "--motions"])
        .arg(d.join("motions.jsonl"))
        .arg("--keyframes")
        .arg(d.join("keyframes.jsonl"))
        .arg("--dist-dir")
        .arg(d)
        .arg("-o")
        .arg(&idx)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let loaded = IndexTree::load(&idx).unwrap();
    assert_eq!(serde_json::to_value(&loaded.nodes).unwrap(), serde_json::to_value(&tree.nodes).unwrap());
    assert_eq!(loaded.settings.motions, "motions.jsonl");
    assert_eq!(loaded.settings.match_params["body"], lib.match_params);
    assert_eq!(loaded.settings.keyframe_params, lib.keyframe_params);
    let o = Command::new(bin).arg("show").arg(&idx).output().unwrap();
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    eprintln!("{text}");
    let line = text.lines().find(|l| l.starts_with("leaf purity: ")).expect("show reports leaf purity");
    let shown: f64 = line["leaf purity: ".len()..].trim().parse().unwrap();
    assert!((shown - purity).abs() < 1e-3, "{line} vs {purity}");
    assert!(text.contains(&format!("motions: {n}")));
}

/// Position of a paper-tree level among the five matrices.
fn level_index(l: LevelSel) -> usize {
    match l {
        LevelSel::Level(l) => l.index(),
        LevelSel::Body => unreachable!("the paper tree splits on L1…L5 only"),
    }
}
