//! The `elastic` binary on constructed libraries: shards merge into the
//! unsharded bytes, thread counts do not change a byte, bad input exits 2
//! with file:line and leaves no output.

use motion_model::rng::SplitMix64;
use motion_model::{Level, LevelSel};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_elastic");
const DIMS: [usize; 5] = [4, 9, 15, 15, 6];

/// `n` random-walk motions with key-frames every 2–4 frames.
fn write_library(dir: &Path, n: usize, seed: u64) -> (PathBuf, PathBuf) {
    let mut rng = SplitMix64::new(seed);
    let mut motions = String::new();
    let mut keyframes = String::new();
    for m in 0..n {
        let frames = 15 + rng.below(40);
        let mut features = serde_json::Map::new();
        for l in Level::ALL {
            let dim = DIMS[l.index()];
            let mut x: Vec<f64> = (0..dim).map(|_| rng.normal()).collect();
            let rows: Vec<Vec<f64>> = (0..frames)
                .map(|_| {
                    x.iter_mut().for_each(|v| *v += 0.3 * rng.normal());
                    x.clone()
                })
                .collect();
            features.insert(l.name().into(), json!(rows));
        }
        let id = format!("clip-{m:02}.bvh");
        motions.push_str(&json!({"id": id, "fps": 30.0, "frames": frames, "features": features}).to_string());
        motions.push('\n');
        let mut kf = serde_json::Map::new();
        for sel in LevelSel::ALL {
            let mut f = 0;
            let mut v = Vec::new();
            while f < frames {
                v.push(f);
                f += 2 + rng.below(3);
            }
            kf.insert(sel.name().into(), json!(v));
        }
        keyframes.push_str(&json!({"id": id, "method": "ace", "keyframes": kf}).to_string());
        keyframes.push('\n');
    }
    let (mp, kp) = (dir.join("motions.jsonl"), dir.join("keyframes.jsonl"));
    std::fs::write(&mp, motions).unwrap();
    std::fs::write(&kp, keyframes).unwrap();
    (mp, kp)
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("elastic runs")
}

fn ok(args: &[&str]) -> Output {
    let o = run(args);
    assert!(o.status.success(), "elastic {args:?}: {}", String::from_utf8_lossy(&o.stderr));
    o
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn shards_merge_into_the_unsharded_bytes_for_every_metric_and_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let (mp, kp) = write_library(dir.path(), 11, 1);
    for (metric, level) in [("elastic", "body"), ("dtw", "L3"), ("nn", "L1"), ("nc", "body")] {
        let full = dir.path().join(format!("{metric}.csv"));
        let base = ["matrix", "--level", level, "--metric", metric, "--motions", s(&mp), "--keyframes", s(&kp)];
        let with = |extra: &[&str]| -> Vec<String> { base.iter().chain(extra).map(|x| x.to_string()).collect() };
        let args = with(&["-j", "1", "-o", s(&full)]);
        ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
        let bytes = std::fs::read(&full).unwrap();
        let text = String::from_utf8(bytes.clone()).unwrap();
        assert_eq!(text.lines().count(), 12, "{text}");
        assert!(text.starts_with("id,clip-00.bvh,clip-01.bvh,"));
        let side: Value =
            serde_json::from_slice(&std::fs::read(dir.path().join(format!("{metric}.csv.params.json"))).unwrap())
                .unwrap();
        assert_eq!(side["metric"], metric);
        assert_eq!(side["level"], level);

        let many = dir.path().join(format!("{metric}-j3.csv"));
        let args = with(&["-j", "3", "-o", s(&many)]);
        ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
        assert_eq!(std::fs::read(&many).unwrap(), bytes, "{metric}: -j 3 differs from -j 1");

        let mut shards = Vec::new();
        for i in [2, 0, 3, 1] {
            let p = dir.path().join(format!("{metric}.part{i}.csv"));
            let sh = format!("{i}/4");
            let args = with(&["--shard", &sh, "-j", "2", "-o", s(&p)]);
            ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
            let t = std::fs::read_to_string(&p).unwrap();
            assert_eq!(t.lines().next(), text.lines().next(), "a shard carries the full header");
            shards.push(p);
        }
        let merged = dir.path().join(format!("{metric}-merged.csv"));
        let mut args = vec!["merge", "-o", s(&merged)];
        args.extend(shards.iter().map(|p| s(p)));
        ok(&args);
        assert_eq!(std::fs::read(&merged).unwrap(), bytes, "{metric}: merged shards differ from the unsharded matrix");
        assert_eq!(
            std::fs::read(dir.path().join(format!("{metric}-merged.csv.params.json"))).unwrap(),
            std::fs::read(dir.path().join(format!("{metric}.csv.params.json"))).unwrap()
        );
        // The matrix reads back as a valid square matrix with a zero diagonal.
        let m = motion_model::DistMatrix::read_square(&full).unwrap();
        assert!((0..11).all(|i| m.get(i, i) == 0.0));
        assert!((0..11).all(|i| (0..11).all(|j| m.get(i, j) == m.get(j, i))));
    }
}

#[test]
fn merge_rejects_gaps_overlaps_and_foreign_shards() {
    let dir = tempfile::tempdir().unwrap();
    let (mp, kp) = write_library(dir.path(), 6, 2);
    let part = |i: usize, n: usize, name: &str| -> PathBuf {
        let p = dir.path().join(name);
        let sh = format!("{i}/{n}");
        ok(&["matrix", "--level", "L2", "--motions", s(&mp), "--keyframes", s(&kp), "--shard", &sh, "-o", s(&p)]);
        p
    };
    let (a, b, c) = (part(0, 3, "a.csv"), part(1, 3, "b.csv"), part(2, 3, "c.csv"));
    let out = dir.path().join("out.csv");
    for (shards, want) in
        [(vec![&a, &c], "in no shard"), (vec![&a, &b, &b, &c], "also in another shard"), (vec![&a, &b], "in no shard")]
    {
        let mut args = vec!["merge", "-o", s(&out)];
        args.extend(shards.iter().map(|p| s(p)));
        let o = run(&args);
        assert_eq!(o.status.code(), Some(2));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(want), "{err}");
        assert!(!out.exists());
    }
    // A shard of another library (different header).
    let other = tempfile::tempdir().unwrap();
    let (mp2, kp2) = write_library(other.path(), 5, 3);
    let x = other.path().join("x.csv");
    ok(&["matrix", "--level", "L2", "--motions", s(&mp2), "--keyframes", s(&kp2), "--shard", "1/3", "-o", s(&x)]);
    let o = run(&["merge", "-o", s(&out), s(&a), s(&x), s(&c)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("header differs"));
    // Shards computed with different parameters (the paper's sum against the
    // normalised default).
    let d = dir.path().join("d.csv");
    ok(&[
        "matrix",
        "--level",
        "L2",
        "--motions",
        s(&mp),
        "--keyframes",
        s(&kp),
        "--shard",
        "1/3",
        "--paper-sum",
        "-o",
        s(&d),
    ]);
    let o = run(&["merge", "-o", s(&out), s(&a), s(&d), s(&c)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("differ"));
    assert!(!out.exists());
}

fn expect_input_error(args: &[&str], out: &Path, wants: &[&str]) {
    let o = run(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    for w in wants {
        assert!(err.contains(w), "{args:?}: '{w}' not in: {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
    assert!(!out.exists(), "no output after an error");
    let dir = out.parent().unwrap();
    let leftovers: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp") || n.starts_with("out"))
        .collect();
    assert!(leftovers.is_empty(), "left behind: {leftovers:?}");
}

#[test]
fn bad_input_exits_2_naming_file_line_and_id() {
    let dir = tempfile::tempdir().unwrap();
    let (mp, kp) = write_library(dir.path(), 4, 4);
    let out = dir.path().join("out.csv");
    let matrix = |m: &Path, k: &Path| -> Vec<String> {
        ["matrix", "--level", "body", "--motions", s(m), "--keyframes", s(k), "-o", s(&out)]
            .iter()
            .map(|x| x.to_string())
            .collect()
    };
    let call = |m: &Path, k: &Path, wants: &[&str]| {
        let a = matrix(m, k);
        expect_input_error(&a.iter().map(String::as_str).collect::<Vec<_>>(), &out, wants)
    };
    let motions = std::fs::read_to_string(&mp).unwrap();
    let keyframes = std::fs::read_to_string(&kp).unwrap();
    let lines: Vec<&str> = motions.lines().collect();
    let klines: Vec<&str> = keyframes.lines().collect();

    let bad = dir.path().join("bad.jsonl");
    std::fs::write(&bad, format!("{}\n{}\n{{\"id\": oops\n", lines[0], lines[1])).unwrap();
    call(&bad, &kp, &["bad.jsonl:3:"]);

    // Key-frames for a motion that is not in motions.jsonl.
    std::fs::write(&bad, format!("{}\n{}\n{}\n", lines[0], lines[1], lines[2])).unwrap();
    call(&bad, &kp, &["keyframes.jsonl:4:", "clip-03.bvh"]);

    // A motion without key-frames.
    let badk = dir.path().join("badk.jsonl");
    std::fs::write(&badk, format!("{}\n{}\n{}\n", klines[0], klines[2], klines[3])).unwrap();
    call(&mp, &badk, &["motions.jsonl:2:", "clip-01.bvh", "no key-frames"]);

    // A key-frame past the end of its motion.
    let v: Value = serde_json::from_str(klines[1]).unwrap();
    let mut v2 = v.clone();
    v2["keyframes"]["L3"] = json!([0, 1, 100000]);
    std::fs::write(&badk, format!("{}\n{}\n{}\n{}\n", klines[0], v2, klines[2], klines[3])).unwrap();
    call(&mp, &badk, &["badk.jsonl:2:", "clip-01.bvh"]);

    // A motion with a NaN-free but ragged level.
    let mut m1: Value = serde_json::from_str(lines[1]).unwrap();
    m1["features"]["L2"][0] = json!([1.0]);
    std::fs::write(&bad, format!("{}\n{}\n", lines[0], m1)).unwrap();
    call(&bad, &kp, &["bad.jsonl:2:", "clip-01.bvh"]);

    // Repeated ids.
    std::fs::write(&bad, format!("{}\n{}\n", lines[0], lines[0])).unwrap();
    call(&bad, &kp, &["bad.jsonl:2:", "twice"]);

    // Finite but absurd: a feature the f32 matchers overflowed to inf (a
    // panic for elastic and dtw, `inf` distances for retrieve), and a
    // frame rate from `Frame Time: 1e-308`; every metric refuses them.
    let mut huge: Value = serde_json::from_str(lines[1]).unwrap();
    huge["features"]["L1"][2][0] = json!(1e300);
    let mut fast: Value = serde_json::from_str(lines[1]).unwrap();
    fast["fps"] = json!(1e308);
    for (case, want) in [(huge, "L1 frame 2 holds"), (fast, "fps 1e308")] {
        std::fs::write(&bad, format!("{}\n{case}\n", lines[0])).unwrap();
        for metric in ["elastic", "dtw", "nc", "nn"] {
            let mut a = matrix(&bad, &kp);
            a.extend(["--metric".into(), metric.into()]);
            let a: Vec<&str> = a.iter().map(String::as_str).collect();
            expect_input_error(&a, &out, &["bad.jsonl:2:", "clip-01.bvh", want]);
        }
    }
    let base = matrix(&mp, &kp);
    let mut args: Vec<&str> = base.iter().map(String::as_str).collect();
    args.extend(["--weights", "1e30,1,1,1,1"]);
    expect_input_error(&args, &out, &["level weights must be 0 … 1e6"]);

    // Missing files and bad options.
    call(&dir.path().join("nope.jsonl"), &kp, &["nope.jsonl"]);
    let base = matrix(&mp, &kp);
    let mut args: Vec<&str> = base.iter().map(String::as_str).collect();
    args.extend(["--shard", "4/4"]);
    expect_input_error(&args, &out, &["shard"]);
    let mut args: Vec<&str> = base.iter().map(String::as_str).collect();
    args.push("--threshold-rel=-1");
    expect_input_error(&args, &out, &["threshold"]);
    let mut args: Vec<&str> = base.iter().map(String::as_str).collect();
    args.extend(["--metric", "cosine"]);
    expect_input_error(&args, &out, &["cosine"]);
    let bad_csv = dir.path().join("bad.csv");
    std::fs::write(&bad_csv, "id,a,b\na,0,1\nb,x,0\n").unwrap();
    expect_input_error(&["merge", "-o", s(&out), s(&bad_csv)], &out, &["bad.csv:3:"]);
}

#[test]
fn query_row_equals_the_matrix_row() {
    let dir = tempfile::tempdir().unwrap();
    let (mp, kp) = write_library(dir.path(), 7, 5);
    let full = dir.path().join("full.csv");
    // A non-default setting, so that --params has to carry it to the query.
    ok(&["matrix", "--level", "L4", "--motions", s(&mp), "--keyframes", s(&kp), "--paper-sum", "-o", s(&full)]);
    let text = std::fs::read_to_string(&full).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let params = format!("{}.params.json", s(&full));
    let o = ok(&[
        "query",
        "--level",
        "L4",
        "--motions",
        s(&mp),
        "--keyframes",
        s(&kp),
        "--params",
        &params,
        "--query-id",
        "clip-03.bvh",
    ]);
    assert_eq!(String::from_utf8(o.stdout).unwrap(), format!("{}\n{}\n", lines[0], lines[4]));

    // The same motion given as a separate file.
    let q = dir.path().join("q.jsonl");
    let qk = dir.path().join("qk.jsonl");
    std::fs::write(&q, std::fs::read_to_string(&mp).unwrap().lines().nth(3).unwrap()).unwrap();
    std::fs::write(&qk, std::fs::read_to_string(&kp).unwrap().lines().nth(3).unwrap()).unwrap();
    let o = ok(&[
        "query",
        "--level",
        "L4",
        "--motions",
        s(&mp),
        "--keyframes",
        s(&kp),
        "--paper-sum",
        "--query-motion",
        s(&q),
        "--query-keyframes",
        s(&qk),
    ]);
    assert_eq!(String::from_utf8(o.stdout).unwrap(), format!("{}\n{}\n", lines[0], lines[4]));
    // Without it the query is matched normalised and the row differs.
    let o = ok(&["query", "--level", "L4", "--motions", s(&mp), "--keyframes", s(&kp), "--query-id", "clip-03.bvh"]);
    assert_ne!(String::from_utf8(o.stdout).unwrap(), format!("{}\n{}\n", lines[0], lines[4]));

    // --params excludes the options it replaces (only --metric may replace
    // the file's metric, for the Fig. 7 baselines).
    let o = run(&[
        "query",
        "--level",
        "L4",
        "--motions",
        s(&mp),
        "--keyframes",
        s(&kp),
        "--params",
        &params,
        "--threshold-rel",
        "2",
        "--query-id",
        "clip-03.bvh",
    ]);
    assert_eq!(o.status.code(), Some(2));
    // Parameters for another level are refused.
    let o = run(&[
        "query",
        "--level",
        "L2",
        "--motions",
        s(&mp),
        "--keyframes",
        s(&kp),
        "--params",
        &params,
        "--query-id",
        "clip-03.bvh",
    ]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn all_frames_needs_no_keyframes_and_help_gives_examples() {
    let dir = tempfile::tempdir().unwrap();
    let (mp, _) = write_library(dir.path(), 3, 6);
    let out = dir.path().join("all.csv");
    ok(&["matrix", "--level", "L1", "--metric", "dtw", "--all-frames", "--motions", s(&mp), "-o", s(&out)]);
    let side: Value =
        serde_json::from_str(&std::fs::read_to_string(format!("{}.params.json", s(&out))).unwrap()).unwrap();
    assert_eq!(side["frames"], "all");
    for sub in ["matrix", "merge", "query"] {
        let o = ok(&[sub, "--help"]);
        let h = String::from_utf8(o.stdout).unwrap();
        assert!(h.contains("Example"), "{sub} --help: {h}");
    }
    let h = String::from_utf8(ok(&["matrix", "--help"]).stdout).unwrap();
    for opt in [
        "--level",
        "--metric",
        "--shard",
        "--threshold-rel",
        "--threshold-abs",
        "--normalise",
        "--paper-sum",
        "--no-normalise",
        "--weights",
        "--all-frames",
        "--params",
        "-j",
    ] {
        assert!(h.contains(opt), "matrix --help lacks {opt}");
    }
}

#[test]
fn normalised_by_default_paper_sum_on_request() {
    let dir = tempfile::tempdir().unwrap();
    let (mp, kp) = write_library(dir.path(), 5, 8);
    let side = |name: &str, extra: &[&str]| -> (Value, Vec<u8>) {
        let out = dir.path().join(name);
        let mut args = vec!["matrix", "--level", "body", "--motions", s(&mp), "--keyframes", s(&kp), "-o", s(&out)];
        args.extend_from_slice(extra);
        ok(&args);
        let v = serde_json::from_str(&std::fs::read_to_string(format!("{}.params.json", s(&out))).unwrap()).unwrap();
        (v, std::fs::read(&out).unwrap())
    };
    let (default, d_bytes) = side("default.csv", &[]);
    let (explicit, e_bytes) = side("explicit.csv", &["--normalise"]);
    let (paper, p_bytes) = side("paper.csv", &["--paper-sum"]);
    let (alias, a_bytes) = side("alias.csv", &["--no-normalise"]);
    assert_eq!(default["normalise"], true);
    assert_eq!(explicit, default);
    assert_eq!(e_bytes, d_bytes);
    assert_eq!(paper["normalise"], false);
    assert_eq!(alias, paper);
    assert_eq!(a_bytes, p_bytes);
    assert_ne!(p_bytes, d_bytes, "the paper's sum gives other distances");
    let out = dir.path().join("both.csv");
    let o = run(&[
        "matrix",
        "--level",
        "body",
        "--motions",
        s(&mp),
        "--keyframes",
        s(&kp),
        "--normalise",
        "--paper-sum",
        "-o",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(2), "--normalise and --paper-sum contradict each other");
    assert!(!out.exists());
    // The default weights are the measured equal ones; --paper is Eq. 6–7
    // as written: Eq. 7's weights and the sum, each overridable.
    assert_eq!(default["weights"], serde_json::json!([1.0, 1.0, 1.0, 1.0, 1.0]));
    let (whole, w_bytes) = side("whole-paper.csv", &["--paper"]);
    assert_eq!(whole["weights"], serde_json::json!([1.0, 0.8, 0.6, 0.4, 0.2]));
    assert_eq!(whole["normalise"], false);
    let (eq7, eq7_bytes) = side("eq7.csv", &["--paper-sum", "--weights", "1,0.8,0.6,0.4,0.2"]);
    assert_eq!((whole.clone(), w_bytes), (eq7, eq7_bytes));
    let (paper_eq, _) = side("paper-equal.csv", &["--paper", "--weights", "1,1,1,1,1"]);
    assert_eq!(paper_eq["weights"], default["weights"]);
}

#[test]
fn families_the_motions_do_not_hold_are_named_with_what_they_hold() {
    let dir = tempfile::tempdir().unwrap();
    let (mp, kp) = write_library(dir.path(), 3, 9);
    let out = dir.path().join("d.csv");
    // These records predate families: they hold the paper's rotation family.
    let args =
        ["matrix", "--level", "body", "--families", "position", "--motions", s(&mp), "--keyframes", s(&kp), "-o"];
    expect_input_error(&[&args[..], &[s(&out)]].concat(), &out, &["'position'", "rotation"]);
    // A params file naming another family is refused the same way.
    let params = dir.path().join("params.json");
    let file = json!({"format_version": 1, "kind": "motion-index/params", "keyframe": {},
        "match": {"metric": "elastic", "weights": [1, 1, 1, 1, 1], "threshold": {"relative": 1.0},
                  "normalise": true, "frames": "keyframes", "families": [["velocity", 1.0]]}});
    std::fs::write(&params, file.to_string()).unwrap();
    let args = ["matrix", "--level", "L2", "--params", s(&params), "--motions", s(&mp), "--keyframes", s(&kp), "-o"];
    expect_input_error(&[&args[..], &[s(&out)]].concat(), &out, &["'velocity'", "rotation"]);
}
