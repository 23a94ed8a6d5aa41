//! The `nncluster` binary: the docs/formats.md shape, exit codes, deterministic bytes.
use std::path::Path;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_nncluster");

fn write_matrix(path: &Path, ids: &[&str], x: &[f64]) {
    let mut s = String::from("id");
    for id in ids {
        s.push(',');
        s.push_str(id);
    }
    s.push('\n');
    for (i, id) in ids.iter().enumerate() {
        s.push_str(id);
        for j in 0..ids.len() {
            s.push_str(&format!(",{}", (x[i] - x[j]).abs()));
        }
        s.push('\n');
    }
    std::fs::write(path, s).unwrap();
}

#[test]
fn writes_the_design_shape_deterministically() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("dist.csv");
    write_matrix(&csv, &["a.bvh", "b.bvh", "c.bvh", "d.bvh", "e.bvh"], &[0.0, 1.0, 10.0, 11.0, 12.5]);
    let out1 = dir.path().join("c1.json");
    let out2 = dir.path().join("c2.json");
    for out in [&out1, &out2] {
        let st = Command::new(BIN).arg("-o").arg(out).arg(&csv).status().unwrap();
        assert!(st.success());
    }
    let b1 = std::fs::read(&out1).unwrap();
    assert_eq!(b1, std::fs::read(&out2).unwrap());
    let v: serde_json::Value = serde_json::from_slice(&b1).unwrap();
    assert_eq!(v["clusters"], serde_json::json!([["a.bvh", "b.bvh"], ["c.bvh", "d.bvh", "e.bvh"]]));
    assert!(v["j_nn"].is_number());
    assert_eq!(v["cluster_details"][1]["members"][2], "e.bvh");
    assert_eq!(v["options"]["merge_rule"], "both");
}

#[test]
fn options_reach_the_algorithm() {
    // The hand-worked chain of the unit tests: all-pairs α with "any" merges
    // everything, "both" keeps two clusters.
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("chain.csv");
    write_matrix(&csv, &["p0", "p1", "p2", "p3", "p4", "p5"], &[0.0, 1.0, 3.0, 6.5, 10.5, 15.5]);
    let out = dir.path().join("c.json");
    let count = |rule: &str| {
        let st = Command::new(BIN)
            .args(["--alpha-max", "all-pairs", "--merge-rule", rule, "-o"])
            .arg(&out)
            .arg(&csv)
            .status()
            .unwrap();
        assert!(st.success());
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
        v["clusters"].as_array().unwrap().len()
    };
    assert_eq!(count("both"), 2);
    assert_eq!(count("any"), 1);
}

#[test]
fn malformed_csv_exits_2_with_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("bad.csv");
    std::fs::write(&csv, "id,a,b\na,0,1\nb,oops,0\n").unwrap();
    let out = dir.path().join("c.json");
    let o = Command::new(BIN).arg("-o").arg(&out).arg(&csv).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("bad.csv:3:"), "{err}");
    assert!(!out.exists(), "no output on failure");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "no temporary left behind");

    let o = Command::new(BIN).arg("-o").arg(&out).arg(dir.path().join("missing.csv")).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let o = Command::new(BIN).args(["--merge-rule", "either", "-o"]).arg(&out).arg(&csv).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn help_explains_the_options() {
    let o = Command::new(BIN).arg("--help").output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    for word in ["--merge-rule", "--alpha-max", "Example", "clusters.json"] {
        assert!(text.contains(word), "{text}");
    }
}
