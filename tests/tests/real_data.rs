//! The pipeline on real data when MOCAP_DATA is set (skipped otherwise):
//! CMU ASF/AMC, two subjects' skeletons, 8 clips — small enough for the
//! debug binaries, and it exercises the ASF-by-convention lookup and the
//! frame rate from labels.csv.

use motion_index_tests::*;
use std::path::Path;

#[test]
#[ignore = "needs MOCAP_DATA"]
fn cmu_asf_amc_runs_through_the_whole_pipeline() {
    let data = need_data();
    let lib = data.join("cmu-asf-amc");
    assert!(lib.is_dir(), "{} missing", lib.display());
    let out = clean_dir(&Path::new(env!("CARGO_TARGET_TMPDIR")).join("e2e-cmu"));
    let vars = vec![
        format!("DATA_DIR={}", lib.display()),
        format!("LABELS={}", lib.join("labels.csv").display()),
        format!("OUT={}", out.display()),
        "TOP=3".to_string(),
    ];
    run_ok(&mut make(&vars, &["-j2"]));
    let motions = read_jsonl(&out.join("motions.jsonl"));
    assert_eq!(motions.len(), 8);
    for m in &motions {
        assert!(m["label"].is_string(), "{}: label from labels.csv", m["id"]);
    }
    let m = read_json(&out.join("metrics.json"));
    for mode in ["tree", "brute"] {
        assert_eq!(num(&m, &format!("{mode}.motions")), 8.0);
        assert!((0.0..=1.0).contains(&num(&m, &format!("{mode}.map"))));
    }
    let svg = read_svg(&out.join("result.svg"));
    assert_eq!(svg.matches("<g class=\"row\"").count(), 4);
    assert_eq!(run(&mut make(&vars, &["-q"])).status.code(), Some(0), "make -q after a run");
}
