//! `tune` on the synthetic library (mocap-synth): it beats equal weights on
//! groups it never saw, a validation fold cannot influence the weights
//! fitted without it, and the params file is the same bytes every run.

use motion_model::Motion;
use std::path::Path;
use tune::groups::{split, Split};
use tune::{tune, TuneRequest};

/// The default synthetic library (8 classes × 10 clips, styles as groups),
/// parsed with the default feature families.
fn library(dir: &Path) -> (Vec<Motion>, std::path::PathBuf) {
    let opts = mocap_synth::SynthOptions::default();
    mocap_synth::generate(dir, &opts).unwrap();
    let files = mocap_parse::cli::collect_inputs(&[dir.to_path_buf()]).unwrap();
    let labels = mocap_parse::read_labels(&dir.join("labels.csv")).unwrap();
    let motions = files
        .iter()
        .map(|f| {
            let mut m = mocap_parse::parse_motion(f, &Default::default()).unwrap();
            m.label = labels.get(&m.id).cloned();
            m
        })
        .collect();
    (motions, dir.join("labels.csv"))
}

fn split_of(motions: &[Motion], labels: &Path) -> Split {
    let ids: Vec<String> = motions.iter().map(|m| m.id.clone()).collect();
    let lab: Vec<Option<String>> = motions.iter().map(|m| m.label.clone()).collect();
    split(&ids, &lab, Some(labels), None, 3).unwrap()
}

fn request() -> TuneRequest {
    TuneRequest { rhos: vec![1.0, 2.0], ..Default::default() }
}

#[test]
fn tuned_weights_beat_equal_weights_on_unseen_styles_and_never_see_them() {
    let dir = tempfile::tempdir().unwrap();
    let (motions, labels) = library(dir.path());
    let s = split_of(&motions, &labels);
    assert_eq!(s.column.as_deref(), Some("style"));
    let out = tune(&motions, &s, &request()).unwrap();
    let r = &out.report;
    eprintln!(
        "synthetic: validation {:.3} vs equal weights {:.3}, train {:.3}",
        r.validation_map, r.equal_weights_validation_map, r.train_map
    );
    assert!(
        r.validation_map > r.equal_weights_validation_map,
        "validation mAP {:.3} does not beat equal weights' {:.3}",
        r.validation_map,
        r.equal_weights_validation_map
    );
    assert!(
        (r.train_map - r.validation_map).abs() < 0.05,
        "train {:.3} vs validation {:.3}",
        r.train_map,
        r.validation_map
    );

    // Leak test: scramble every motion of fold 0 (features and labels); the
    // weights fitted without fold 0 must not move.
    let mut scrambled = motions.clone();
    for (i, m) in scrambled.iter_mut().enumerate() {
        if s.fold[i] == 0 {
            for rows in m.features.values_mut() {
                rows.reverse();
                rows.iter_mut().flatten().for_each(|v| *v = -*v * 1.7 + 0.3);
            }
            m.label = Some("scrambled".into());
        }
    }
    let again = tune(&scrambled, &s, &request()).unwrap();
    let (a, b) = (&out.report.folds[0], &again.report.folds[0]);
    assert_eq!((a.level_weights, &a.family_weights, a.train_map), (b.level_weights, &b.family_weights, b.train_map));
    assert_ne!(a.validation_map, b.validation_map, "fold 0 itself did change");
}

#[test]
fn the_binary_writes_the_same_bytes_twice() {
    let dir = tempfile::tempdir().unwrap();
    let lib = dir.path().join("lib");
    std::fs::create_dir(&lib).unwrap();
    let (motions, labels) = library(&lib);
    let mpath = dir.path().join("motions.jsonl");
    let text: String = motions.iter().map(|m| serde_json::to_string(m).unwrap() + "\n").collect();
    std::fs::write(&mpath, text).unwrap();
    let run = |out: &str, threads: &str| {
        let st = std::process::Command::new(env!("CARGO_BIN_EXE_tune"))
            .args(["--labels", labels.to_str().unwrap(), "--rho", "1", "--no-verify", "-j", threads, "-o"])
            .arg(dir.path().join(out))
            .arg(&mpath)
            .output()
            .unwrap();
        assert!(st.status.success(), "{}", String::from_utf8_lossy(&st.stderr));
        std::fs::read(dir.path().join(out)).unwrap()
    };
    let (one, two) = (run("a.json", "1"), run("b.json", "2"));
    assert_eq!(one, two, "params differ between runs (1 and 2 threads)");
    let p = motion_model::params::ParamsFile::from_json(&one, "a.json".as_ref()).unwrap().unwrap();
    let kf: keyframe::KeyframeParams = serde_json::from_value(p.keyframe).unwrap();
    let mp: elastic::MatchParams = serde_json::from_value(p.match_params).unwrap();
    assert_eq!(kf.method, keyframe::Method::Uniform);
    assert!(mp.validate().is_ok() && !mp.families.is_all(), "{mp:?}");
}

#[test]
fn bad_input_is_exit_2_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let mpath = dir.path().join("motions.jsonl");
    std::fs::write(&mpath, "{\"id\": \"a\"}\n").unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_tune")).args(["-o", "-"]).arg(&mpath).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("motions.jsonl:1"), "{err}");
}
