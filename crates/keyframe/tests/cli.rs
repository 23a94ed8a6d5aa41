//! The `keyframe` binary: file shapes, determinism, bad input.

use motion_model::rng::SplitMix64;
use motion_model::{KeyframeRecord, Level, LevelSel, Motion};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

const BIN: &str = env!("CARGO_BIN_EXE_keyframe");
const DIMS: [usize; 5] = [6, 9, 15, 15, 6];

fn wander(id: &str, seed: u64, frames: usize) -> Motion {
    let mut rng = SplitMix64::new(seed);
    let mut features = BTreeMap::new();
    for l in Level::ALL {
        let d = DIMS[l.index()];
        let (mut x, mut v) = (vec![0.0; d], vec![0.0; d]);
        let mut rows = Vec::new();
        for _ in 0..frames {
            for j in 0..d {
                v[j] = 0.9 * v[j] + 0.05 * rng.normal();
                x[j] += v[j];
            }
            rows.push(x.clone());
        }
        features.insert(l, rows);
    }
    Motion {
        id: id.into(),
        label: Some("wander".into()),
        fps: 30.0,
        frames,
        features,
        source: None,
        meta: BTreeMap::new(),
        ..Default::default()
    }
}

fn write_motions(path: &Path, motions: &[Motion]) {
    let mut s = String::new();
    for m in motions {
        s.push_str(&serde_json::to_string(m).unwrap());
        s.push('\n');
    }
    std::fs::write(path, s).unwrap();
}

fn library(dir: &Path) -> PathBuf {
    let p = dir.join("motions.jsonl");
    let ms: Vec<Motion> = (0..7).map(|i| wander(&format!("m{i}.bvh"), i, 60 + 20 * i as usize)).collect();
    write_motions(&p, &ms);
    p
}

fn run(args: &[&str], envs: &[(&str, &str)]) -> Output {
    let mut c = Command::new(BIN);
    c.args(args);
    for (k, v) in envs {
        c.env(k, v);
    }
    c.output().unwrap()
}

fn records(path: &Path) -> Vec<KeyframeRecord> {
    std::fs::read_to_string(path).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn writes_the_design_shape_in_input_order() {
    let dir = tempfile::tempdir().unwrap();
    let input = library(dir.path());
    for method in ["ace", "ce"] {
        let out = dir.path().join(format!("kf-{method}.jsonl"));
        let o = run(&["--method", method, "-o", s(&out), s(&input)], &[]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("mean key-frames per motion") && err.contains("body"), "{err}");
        let text = std::fs::read_to_string(&out).unwrap();
        let ids: Vec<String> = text
            .lines()
            .map(|l| {
                let v: serde_json::Value = serde_json::from_str(l).unwrap();
                assert_eq!(v["method"], method);
                for k in ["L1", "L2", "L3", "L4", "L5", "body"] {
                    let kf = v["keyframes"][k].as_array().unwrap();
                    assert_eq!(kf[0], 0, "{k}");
                }
                assert_eq!(v["params"]["method"], method);
                assert!(v["params"]["distances"]["body"].as_f64().unwrap() > 0.0);
                assert!(v["meta"]["reconstruction_rms"]["L3"].as_f64().unwrap() >= 0.0);
                v["id"].as_str().unwrap().to_string()
            })
            .collect();
        assert_eq!(ids, (0..7).map(|i| format!("m{i}.bvh")).collect::<Vec<_>>());
        let frames: Vec<usize> = (0..7).map(|i| 60 + 20 * i).collect();
        for (r, f) in records(&out).iter().zip(frames) {
            r.validate(f).unwrap();
        }
    }
}

#[test]
fn same_bytes_for_any_thread_count_and_with_stdio() {
    let dir = tempfile::tempdir().unwrap();
    let input = library(dir.path());
    for extra in [&["--method", "ace"][..], &["--method", "ce", "--rate", "4", "--scope", "library"][..]] {
        let mut outs = Vec::new();
        for threads in ["1", "2", "3"] {
            let out = dir.path().join(format!("kf-{threads}.jsonl"));
            let trace = dir.path().join(format!("tr-{threads}.csv"));
            let mut args = extra.to_vec();
            args.extend(["--trace", s(&trace), "-o", s(&out), s(&input)]);
            let o = run(&args, &[("RAYON_NUM_THREADS", threads)]);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            outs.push((std::fs::read(&out).unwrap(), std::fs::read(&trace).unwrap()));
        }
        assert!(outs.windows(2).all(|w| w[0] == w[1]));
        // stdin → stdout gives the same bytes.
        let mut args = extra.to_vec();
        args.extend(["-o", "-", "-"]);
        let mut child = Command::new(BIN).args(&args).stdin(Stdio::piped()).stdout(Stdio::piped()).spawn().unwrap();
        std::io::Write::write_all(&mut child.stdin.take().unwrap(), &std::fs::read(&input).unwrap()).unwrap();
        let o = child.wait_with_output().unwrap();
        assert!(o.status.success());
        assert_eq!(o.stdout, outs[0].0);
    }
}

/// Motions are read and key-framed a chunk at a time (64 a thread): a
/// library of several chunks gives the same bytes for any thread count,
/// and an id repeated in a later chunk is refused with both lines.
#[test]
fn a_library_of_many_chunks_is_key_framed_alike_for_any_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("motions.jsonl");
    let mut ms: Vec<Motion> = (0..150).map(|i| wander(&format!("m{i:03}.bvh"), i, 20 + (i % 9) as usize)).collect();
    write_motions(&input, &ms);
    let mut outs = Vec::new();
    for threads in ["1", "2", "3"] {
        let out = dir.path().join(format!("kf-{threads}.jsonl"));
        let o = run(&["--method", "ace", "-o", s(&out), s(&input)], &[("RAYON_NUM_THREADS", threads)]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        outs.push(std::fs::read(&out).unwrap());
    }
    assert!(outs.windows(2).all(|w| w[0] == w[1]), "the thread count changed the records");
    assert_eq!(records(&dir.path().join("kf-1.jsonl")).len(), 150);
    ms[140].id = ms[3].id.clone();
    write_motions(&input, &ms);
    let out = dir.path().join("dup.jsonl");
    let o = run(&["-o", s(&out), s(&input)], &[("RAYON_NUM_THREADS", "1")]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains(":141: motion 'm003.bvh' appears twice (first on line 4)"), "{err}");
    assert!(!out.exists(), "nothing written");
}

#[test]
fn trace_flags_are_the_records_keyframes() {
    let dir = tempfile::tempdir().unwrap();
    let input = library(dir.path());
    for (method, col) in [("ace", "maxsim"), ("ce", "sim")] {
        let out = dir.path().join("kf.jsonl");
        let trace = dir.path().join("trace.csv");
        let o = run(&["--method", method, "--trace", s(&trace), "-o", s(&out), s(&input)], &[]);
        assert!(o.status.success());
        let recs = records(&out);
        let text = std::fs::read_to_string(&trace).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next().unwrap(), format!("id,level,frame,{col},threshold,keyframe,cluster"));
        let mut flagged: BTreeMap<(String, String), Vec<usize>> = BTreeMap::new();
        let mut n = 0;
        for l in lines {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(f.len(), 7, "{l}");
            n += 1;
            if f[2] == "0" {
                assert_eq!(f[3], "", "frame 0 has no {col}");
            }
            if f[5] == "1" {
                flagged.entry((f[0].into(), f[1].into())).or_default().push(f[2].parse().unwrap());
            }
        }
        let frames: usize = (0..7).map(|i| 60 + 20 * i).sum();
        assert_eq!(n, 6 * frames);
        for r in &recs {
            for sel in LevelSel::ALL {
                assert_eq!(flagged[&(r.id.clone(), sel.name().to_string())], r.get(sel));
            }
        }
    }
}

#[test]
fn recorded_params_key_frame_a_query_the_same_way() {
    let dir = tempfile::tempdir().unwrap();
    let input = library(dir.path());
    let lib_out = dir.path().join("lib.jsonl");
    let o = run(&["--method", "ce", "--relative", "3", "--scope", "library", "-o", s(&lib_out), s(&input)], &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let lib = records(&lib_out);
    // One motion of the library, taken as a query, with the library's params.
    let query = dir.path().join("query.jsonl");
    write_motions(&query, &[wander("m3.bvh", 3, 120)]);
    let q_out = dir.path().join("q.jsonl");
    let o = run(&["--params-from", s(&lib_out), "-o", s(&q_out), s(&query)], &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(records(&q_out)[0], lib[3]);
    // Alone, a library-scope threshold would have resolved differently.
    let alone = dir.path().join("alone.jsonl");
    let o = run(&["--method", "ce", "--relative", "3", "--scope", "library", "-o", s(&alone), s(&query)], &[]);
    assert!(o.status.success());
    assert_ne!(records(&alone)[0].params, lib[3].params);
    // --params-from excludes the other threshold options.
    let o = run(&["--params-from", s(&lib_out), "--rate", "3", "-o", s(&q_out), s(&query)], &[]);
    assert_eq!(o.status.code(), Some(2));
}

fn assert_clean_failure(dir: &Path, o: &Output, want: &str) {
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains(want), "wanted {want:?} in {err}");
    assert!(!err.contains("panicked"), "{err}");
    let left: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n != "motions.jsonl")
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
}

#[test]
fn malformed_input_exits_2_naming_file_and_line_and_leaves_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("motions.jsonl");
    let good = serde_json::to_string(&wander("a.bvh", 1, 20)).unwrap();
    let mut short = wander("b.bvh", 2, 20);
    short.features.get_mut(&Level::L4).unwrap().pop();
    let short = serde_json::to_string(&short).unwrap();
    let out = dir.path().join("kf.jsonl");
    let trace = dir.path().join("trace.csv");
    for (text, want) in [
        (format!("{good}\n{{\"id\": \"x\", \"fps\": 30\n"), "motions.jsonl:2:"),
        (format!("{good}\n\n{short}\n"), "motions.jsonl:3:"),
        (format!("{good}\n{}\n", good.replace("\"fps\":30.0", "\"fps\":-1.0")), "motions.jsonl:2:"),
        ("not json\n".to_string(), "motions.jsonl:1:"),
    ] {
        std::fs::write(&input, &text).unwrap();
        let o = run(&["--trace", s(&trace), "-o", s(&out), s(&input)], &[]);
        assert_clean_failure(dir.path(), &o, want);
    }
    std::fs::write(&input, format!("{good}\n")).unwrap();
    for (args, want) in [
        (vec!["--rate", "0"], "rate"),
        (vec!["--sim", "-1"], "similarity"),
        (vec!["--sim", "1", "--distance", "2"], "cannot be used"),
        (vec!["--weights", "1,2"], "weights"),
        (vec!["--weights", "1e7,1,1,1,1"], "level weights must be 0 … 1e6"),
        (vec!["--method", "pca"], "pca"),
    ] {
        let mut a = args.clone();
        a.extend(["-o", s(&out), s(&input)]);
        let o = run(&a, &[]);
        assert_clean_failure(dir.path(), &o, want);
    }
    let o = run(&["-o", s(&out), s(&dir.path().join("missing.jsonl"))], &[]);
    assert_clean_failure(dir.path(), &o, "missing.jsonl");
}

#[test]
fn help_explains_every_option_with_an_example() {
    let o = run(&["--help"], &[]);
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    for opt in [
        "--method",
        "--sim",
        "--distance",
        "--relative",
        "--step",
        "--rate",
        "--scope",
        "--similarity",
        "--weights",
        "--params-from",
        "--trace",
        "--output",
    ] {
        assert!(text.contains(opt), "{opt}");
    }
    assert!(text.matches("Example").count() >= 12, "{text}");
}

#[test]
fn empty_input_and_repeated_ids_are_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("motions.jsonl");
    std::fs::write(&input, "\n").unwrap();
    let out = dir.path().join("kf.jsonl");
    for extra in [&[][..], &["--relative", "2", "--scope", "library"][..]] {
        let mut args = extra.to_vec();
        args.extend(["-o", s(&out), s(&input)]);
        let o = run(&args, &[]);
        assert_clean_failure(dir.path(), &o, "motions.jsonl: no motions");
    }
}

#[test]
fn a_library_mixing_feature_options_is_refused_at_the_first_that_differs() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("motions.jsonl");
    let mut ms: Vec<Motion> = (0..3).map(|i| wander(&format!("m{i}.bvh"), i, 40)).collect();
    let mut spec = motion_model::family::FeatureSpec::legacy(&ms[1]);
    spec.settings.insert("heading_smoothing_s".into(), serde_json::json!(3.0));
    ms[1].feature_spec = Some(spec);
    write_motions(&input, &ms);
    let out = dir.path().join("kf.jsonl");
    let o = run(&["-o", s(&out), s(&input)], &[]);
    assert_clean_failure(dir.path(), &o, "motions.jsonl:2: motion 'm1.bvh' holds features");
}

/// Without options the binary key-frames as the pipeline measured best:
/// every frame at 10 a second with equal level weights; `--paper` is §4.2's
/// ACE at --relative 3 with Eq. 7's weights, and a threshold option alone
/// selects ACE too.
#[test]
fn defaults_are_the_measured_ones_and_paper_is_one_flag_away() {
    let dir = tempfile::tempdir().unwrap();
    let input = library(dir.path());
    let params = |name: &str, extra: &[&str]| -> serde_json::Value {
        let out = dir.path().join(name);
        let mut args = extra.to_vec();
        args.extend(["-o", s(&out), s(&input)]);
        let o = run(&args, &[]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let first = std::fs::read_to_string(&out).unwrap();
        let v: serde_json::Value = serde_json::from_str(first.lines().next().unwrap()).unwrap();
        v["params"].clone()
    };
    let d = params("default.jsonl", &[]);
    assert_eq!((d["method"].as_str(), d["threshold"]["kind"].as_str()), (Some("uniform"), Some("rate")));
    assert_eq!(d["threshold"]["per_second"], 10.0);
    assert_eq!(d["weights"], serde_json::json!([1.0, 1.0, 1.0, 1.0, 1.0]));
    let p = params("paper.jsonl", &["--paper"]);
    assert_eq!((p["method"].as_str(), p["threshold"]["kind"].as_str()), (Some("ace"), Some("relative")));
    assert_eq!(p["threshold"]["factor"], 3.0);
    assert_eq!(p["weights"], serde_json::json!([1.0, 0.8, 0.6, 0.4, 0.2]));
    assert_eq!(params("ce.jsonl", &["--paper", "--method", "ce"])["method"], "ce");
    let r = params("relative.jsonl", &["--relative", "2"]);
    assert_eq!((r["method"].as_str(), r["weights"][4].as_f64()), (Some("ace"), Some(1.0)));
    assert_eq!(params("rate.jsonl", &["--rate", "5"])["method"], "uniform");
}

#[test]
fn an_output_that_is_an_input_or_another_output_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let input = library(dir.path());
    let before = std::fs::read(&input).unwrap();
    let o = run(&["-o", s(&input), s(&input)], &[]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains(&format!("{}: the output is also an input", input.display())), "{err}");
    assert_eq!(std::fs::read(&input).unwrap(), before);
    let out = dir.path().join("kf.jsonl");
    let o = run(&["--trace", s(&out), "-o", s(&out), s(&input)], &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("named for two outputs"));
    assert!(!out.exists());
}
