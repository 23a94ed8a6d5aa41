//! The `indextree` binary: build from files, show, bad input.
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_indextree");

fn indextree(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// 12 motions in two far groups on L1 (labels walk / run), written as a
/// pipeline would leave them: inputs in `in/`, matrices in `dist/`.
fn library(root: &Path) -> (PathBuf, PathBuf, PathBuf) {
    let inp = root.join("in");
    let dist = root.join("dist");
    std::fs::create_dir_all(&inp).unwrap();
    std::fs::create_dir_all(&dist).unwrap();
    let n = 12;
    let ids: Vec<String> = (0..n).map(|i| format!("clip_{i:02}.bvh")).collect();
    let mut motions = String::new();
    let mut keyframes = String::new();
    for (i, id) in ids.iter().enumerate() {
        let label = if i < 6 { "walk" } else { "run" };
        motions.push_str(&format!(
            "{{\"id\":\"{id}\",\"label\":\"{label}\",\"fps\":30.0,\"frames\":1,\"features\":{{\"L1\":[[0.0]],\"L2\":[[0.0]],\"L3\":[[0.0]],\"L4\":[[0.0]],\"L5\":[[0.0]]}}}}\n"
        ));
        keyframes.push_str(&format!(
            "{{\"id\":\"{id}\",\"method\":\"ace\",\"keyframes\":{{\"L1\":[0],\"L2\":[0],\"L3\":[0],\"L4\":[0],\"L5\":[0],\"body\":[0]}},\"params\":{{\"threshold\":0.5}}}}\n"
        ));
    }
    std::fs::write(inp.join("motions.jsonl"), motions).unwrap();
    std::fs::write(inp.join("keyframes.jsonl"), keyframes).unwrap();
    for (li, name) in ["L1", "L2", "L3", "L4", "L5", "body"].iter().enumerate() {
        let x: Vec<f64> =
            (0..n).map(|i| (i as f64) * (1.0 + 0.1 * li as f64) + if i < 6 { 0.0 } else { 100.0 }).collect();
        let mut csv = format!("id,{}\n", ids.join(","));
        for i in 0..n {
            csv.push_str(&ids[i]);
            for j in 0..n {
                csv.push_str(&format!(",{}", ((x[i] - x[j]) * (x[i] - x[j])).sqrt()));
            }
            csv.push('\n');
        }
        std::fs::write(dist.join(format!("dist-{name}.csv")), csv).unwrap();
        std::fs::write(
            dist.join(format!("dist-{name}.csv.params.json")),
            format!("{{\"metric\":\"elastic\",\"level\":\"{name}\"}}"),
        )
        .unwrap();
    }
    (inp.join("motions.jsonl"), inp.join("keyframes.jsonl"), dist)
}

#[test]
fn build_then_show() {
    let dir = tempfile::tempdir().unwrap();
    let (motions, keyframes, dist) = library(dir.path());
    let out_dir = dir.path().join("out");
    std::fs::create_dir_all(&out_dir).unwrap();
    let idx = out_dir.join("index.json");
    let args = [
        "build",
        "--paper",
        "--motions",
        s(&motions),
        "--keyframes",
        s(&keyframes),
        "--dist-dir",
        s(&dist),
        "--min-leaf",
        "4",
        "-o",
        s(&idx),
    ];
    let o = indextree(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let first = std::fs::read(&idx).unwrap();
    let o = indextree(&args);
    assert!(o.status.success());
    assert_eq!(std::fs::read(&idx).unwrap(), first, "deterministic bytes");

    let v: serde_json::Value = serde_json::from_slice(&first).unwrap();
    assert_eq!(v["settings"]["motions"], "../in/motions.jsonl");
    assert_eq!(v["settings"]["keyframes"], "../in/keyframes.jsonl");
    assert_eq!(v["settings"]["keyframe_params"], serde_json::json!({"threshold": 0.5}));
    assert_eq!(v["settings"]["match_params"]["L3"], serde_json::json!({"metric": "elastic", "level": "L3"}));
    assert_eq!(v["settings"]["match_params"]["body"]["level"], "body");
    assert_eq!(v["settings"]["min_leaf"], 4);
    assert_eq!(v["settings"]["nn"]["merge_rule"], "both");
    assert_eq!(v["labels"][7], "run");
    let tree = indextree::IndexTree::load(&idx).unwrap();
    assert!(tree.nodes[0].children.len() >= 2);
    assert_eq!(tree.resolve(&idx, &tree.settings.motions).canonicalize().unwrap(), motions.canonicalize().unwrap());

    let o = indextree(&["show", s(&idx)]);
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("leaf purity: 1.000"), "{text}");
    assert!(text.contains("motions: 12"), "{text}");
    let o = indextree(&["show", "--dot", s(&idx)]);
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("digraph"));

    // Single files override the folder: L1 from a copy of the L2 matrix
    // without a sidecar, so no L1 match parameters are recorded.
    let idx2 = out_dir.join("index2.json");
    let other = dir.path().join("other-L1.csv");
    std::fs::copy(dist.join("dist-L2.csv"), &other).unwrap();
    let o = indextree(&[
        "build",
        "--paper",
        "--motions",
        s(&motions),
        "--keyframes",
        s(&keyframes),
        "--dist-dir",
        s(&dist),
        "--L1",
        s(&other),
        "--s",
        "1",
        "-o",
        s(&idx2),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v2: serde_json::Value = serde_json::from_slice(&std::fs::read(&idx2).unwrap()).unwrap();
    assert!(v2["settings"]["match_params"].get("L1").is_none());
    assert_eq!(v2["settings"]["match_params"]["L2"]["level"], "L2");
    assert_eq!(v2["settings"]["s"], 1);
    // --min-child reaches the tree: no child below 5 members.
    let o = indextree(&[
        "build",
        "--paper",
        "--motions",
        s(&motions),
        "--keyframes",
        s(&keyframes),
        "--dist-dir",
        s(&dist),
        "--min-leaf",
        "2",
        "--min-child",
        "5",
        "-o",
        s(&idx2),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let t = indextree::IndexTree::load(&idx2).unwrap();
    assert_eq!(t.settings.build.min_child, 5);
    assert!(t.nodes.iter().skip(1).all(|n| n.members.len() >= 5));
    // A matrix whose sidecar names another level is refused.
    let o = indextree(&[
        "build",
        "--paper",
        "--motions",
        s(&motions),
        "--keyframes",
        s(&keyframes),
        "--dist-dir",
        s(&dist),
        "--L1",
        s(&dist.join("dist-L2.csv")),
        "-o",
        s(&idx2),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("dist-L2.csv.params.json") && err.contains("L1"), "{err}");
}

#[test]
fn bad_inputs_exit_2_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let (motions, keyframes, dist) = library(dir.path());
    let idx = dir.path().join("index.json");
    let run = |extra: &[&str]| {
        let mut args = vec![
            "build",
            "--paper",
            "--motions",
            s(&motions),
            "--keyframes",
            s(&keyframes),
            "--dist-dir",
            s(&dist),
            "-o",
            s(&idx),
        ];
        args.extend_from_slice(extra);
        indextree(&args)
    };
    // A matrix over other ids.
    let l3 = dist.join("dist-L3.csv");
    let good = std::fs::read_to_string(&l3).unwrap();
    std::fs::write(&l3, good.replace("clip_03.bvh", "other.bvh")).unwrap();
    let o = run(&[]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("dist-L3.csv:1:") && err.contains("other.bvh"), "{err}");
    // A malformed number.
    std::fs::write(&l3, good.replacen(",0,", ",zero,", 1)).unwrap();
    let o = run(&[]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("dist-L3.csv:2:"), "{err}");
    // Not distances: asymmetric, or a nonzero diagonal.
    let rows: Vec<&str> = good.lines().collect();
    let mut cells: Vec<String> = rows[2].split(',').map(String::from).collect();
    cells[1] = "0.5".into();
    let mut asym: Vec<String> = rows.iter().map(|r| r.to_string()).collect();
    asym[2] = cells.join(",");
    std::fs::write(&l3, asym.join("\n")).unwrap();
    let err = String::from_utf8_lossy(&run(&[]).stderr).into_owned();
    assert!(err.contains("dist-L3.csv:3: d('clip_01.bvh', 'clip_00.bvh') = 0.5 but"), "{err}");
    let mut cells: Vec<String> = rows[1].split(',').map(String::from).collect();
    cells[1] = "0.5".into();
    let mut diag: Vec<String> = rows.iter().map(|r| r.to_string()).collect();
    diag[1] = cells.join(",");
    std::fs::write(&l3, diag.join("\n")).unwrap();
    let o = run(&[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr)
        .contains("dist-L3.csv:2: d('clip_00.bvh', 'clip_00.bvh') = 0.5 on the diagonal"));
    std::fs::write(&l3, &good).unwrap();
    // A sidecar whose checksum is another matrix's (a kill between elastic's
    // two writes).
    let side = dist.join("dist-L3.csv.params.json");
    let side_good = std::fs::read_to_string(&side).unwrap();
    std::fs::write(&side, "{\"metric\":\"elastic\",\"level\":\"L3\",\"matrix_fnv1a64\":\"0123456789abcdef\"}").unwrap();
    let o = run(&[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("dist-L3.csv.params.json: describes another matrix"));
    std::fs::write(&side, side_good).unwrap();
    // Key-frames out of order.
    let kf = std::fs::read_to_string(&keyframes).unwrap();
    let mut lines: Vec<&str> = kf.lines().collect();
    lines.swap(2, 3);
    std::fs::write(&keyframes, lines.join("\n")).unwrap();
    let o = run(&[]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("keyframes.jsonl:3:"), "{err}");
    std::fs::write(&keyframes, &kf).unwrap();
    // Broken JSON in motions.jsonl.
    let m = std::fs::read_to_string(&motions).unwrap();
    std::fs::write(&motions, format!("{m}{{oops\n")).unwrap();
    let o = run(&[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("motions.jsonl:13:"));
    std::fs::write(&motions, &m).unwrap();
    // A missing level.
    std::fs::remove_file(dist.join("dist-L5.csv")).unwrap();
    let o = run(&[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("dist-L5.csv"));
    assert!(!idx.exists(), "no output on failure");
    // show on a file that is not a tree.
    let junk = dir.path().join("junk.json");
    std::fs::write(&junk, "{\"ids\": []}").unwrap();
    assert_eq!(indextree(&["show", s(&junk)]).status.code(), Some(2));
}

#[test]
fn help_explains_every_option() {
    let o = indextree(&["build", "--help"]);
    let text = String::from_utf8_lossy(&o.stdout);
    for opt in [
        "--motions",
        "--keyframes",
        "--dist-dir",
        "--L1",
        "--body",
        "--s",
        "--k",
        "--min-leaf",
        "--min-child",
        "--merge-rule",
        "--alpha-max",
        "Example",
    ] {
        assert!(text.contains(opt), "{opt} missing: {text}");
    }
}

/// The same distances as CSV and as `.npy` (values f32 holds exactly, as
/// the `.npy` stores them) give the same tree, paper and bounded, nodes
/// and neighbour lists alike.
#[test]
fn npy_and_csv_give_the_same_tree() {
    use motion_model::DistMatrix;
    let dir = tempfile::tempdir().unwrap();
    let (motions, keyframes, _) = library(dir.path());
    // 12 motions are few; the bounded tree still splits them (brute force
    // is only a query-time setting).
    let ids: Vec<String> = (0..12).map(|i| format!("clip_{i:02}.bvh")).collect();
    let (csv, npy) = (dir.path().join("csv"), dir.path().join("npy"));
    std::fs::create_dir_all(&csv).unwrap();
    std::fs::create_dir_all(&npy).unwrap();
    let mut rng = motion_model::rng::SplitMix64::new(3);
    for name in ["L1", "L2", "L3", "L4", "L5", "body"] {
        let x: Vec<f64> = (0..12).map(|i| (i / 4) as f64 * 20.0 + rng.range(0.0, 5.0)).collect();
        let d: Vec<f64> = x.iter().flat_map(|a| x.iter().map(move |b| ((a - b).abs() as f32) as f64)).collect();
        let m = DistMatrix::square(ids.clone(), d);
        m.write(&csv.join(format!("dist-{name}.csv"))).unwrap();
        m.write(&npy.join(format!("dist-{name}.npy"))).unwrap();
    }
    let build = |dist: &Path, extra: &[&str]| {
        let out = dist.join("index.json");
        let mut args = vec!["build", "--motions", s(&motions), "--keyframes", s(&keyframes), "--dist-dir", s(dist)];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["--min-leaf", "3", "-o", s(&out)]);
        let o = indextree(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
        (v["nodes"].clone(), v["neighbours"].clone())
    };
    for extra in [&[][..], &["--paper"][..], &["--fanout", "2"][..]] {
        let (a, b) = (build(&csv, extra), build(&npy, extra));
        assert!(a.0.as_array().unwrap().len() > 2, "{extra:?}: the tree should split");
        assert_eq!(a, b, "{extra:?}");
    }
}
