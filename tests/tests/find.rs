//! `retrieve find` end to end: synthetic clips parsed by mocap-parse,
//! joined into takes whose content is known, searched through the binary.

use motion_index_tests::*;
use motion_model::Motion;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

struct Takes {
    dir: PathBuf,
    lib: PathBuf,
    takes: PathBuf,
    truth: Vec<subseq::takes::TruthSegment>,
}

/// 3 clips of each class, joined 4 a take with 0.2 s blends.
fn takes() -> &'static Takes {
    static T: OnceLock<Takes> = OnceLock::new();
    T.get_or_init(|| {
        let dir = clean_dir(&Path::new(env!("CARGO_TARGET_TMPDIR")).join("e2e-find"));
        let lib = dir.join("library");
        run_ok(Command::new(bin("mocap-synth")).args(["--seed", "7", "--per-class", "3", "-o"]).arg(&lib));
        let motions = dir.join("motions.jsonl");
        run_ok(
            Command::new(bin("mocap-parse"))
                .arg("--labels")
                .arg(lib.join("labels.csv"))
                .arg("-o")
                .arg(&motions)
                .arg(&lib),
        );
        let clips: Vec<Motion> = motion_model::io::read_jsonl(&motions).unwrap();
        let (takes, truth) = subseq::takes::build_takes(&clips, 4, 0.2, 1, "take").unwrap();
        let path = dir.join("takes.jsonl");
        motion_model::io::write_jsonl(&path, &takes).unwrap();
        Takes { dir, lib, takes: path, truth }
    })
}

fn find(args: &[&str]) -> Command {
    let mut c = Command::new(bin("retrieve"));
    c.arg("find").arg("--motions").arg(&takes().takes).args(args);
    c
}

/// `find` with `args` for query `q`: the cascade's output, asserted
/// byte-identical to the exhaustive scan's.
fn cascade_as_exhaustive(args: &[&str], q: &Path) -> std::process::Output {
    let fast = run_ok(find(args).arg(q));
    let slow = run_ok(find(args).arg("--exhaustive").arg(q));
    assert_eq!(String::from_utf8_lossy(&fast.stdout), String::from_utf8_lossy(&slow.stdout));
    fast
}

fn csv_rows(out: &[u8]) -> Vec<Vec<String>> {
    String::from_utf8_lossy(out).lines().skip(1).map(|l| l.split(',').map(str::to_string).collect()).collect()
}

#[test]
fn a_clip_of_a_take_is_found_at_its_exact_frames_at_distance_zero() {
    let t = takes();
    for seg in t.truth.iter().step_by(5) {
        let file = t.lib.join(&seg.clip);
        // At the clip's own rate every frame is compared, so the copy in the take is exact.
        let out = run_ok(find(&["--rate", "native", "--top", "3"]).arg(&file));
        let rows = csv_rows(&out.stdout);
        let best = &rows[0];
        assert_eq!(best[1], seg.take, "{}: {rows:?}", seg.clip);
        assert_eq!(
            (best[3].parse::<usize>().unwrap(), best[4].parse::<usize>().unwrap()),
            (seg.start_frame, seg.end_frame)
        );
        let d: f64 = best[7].parse().unwrap();
        assert!(d < 1e-6, "{}: distance {d}", seg.clip);
    }
}

#[test]
fn the_cascade_returns_the_exhaustive_scans_segments_and_shards_merge_to_them() {
    let t = takes();
    let q = t.lib.join(&t.truth[2].clip);
    let args = ["--top", "15", "--per-take", "3", "--rate", "15", "--diffuse", "0"];
    let fast = cascade_as_exhaustive(&args, &q);
    // Every segment of one take is disjoint from the others of that take.
    let rows = csv_rows(&fast.stdout);
    for (i, a) in rows.iter().enumerate() {
        for b in &rows[i + 1..] {
            let span = |r: &Vec<String>| (r[3].parse::<usize>().unwrap(), r[4].parse::<usize>().unwrap());
            let ((a0, a1), (b0, b1)) = (span(a), span(b));
            assert!(a[1] != b[1] || a1 < b0 || b1 < a0, "{a:?} overlaps {b:?}");
        }
    }
    let mut parts = Vec::new();
    for i in 0..3 {
        let p = t.dir.join(format!("shard-{i}.jsonl"));
        run_ok(find(&args).arg(&q).args(["--format", "jsonl", "--shard", &format!("{i}/3"), "-o"]).arg(&p));
        parts.push(p);
    }
    let merged = run_ok(Command::new(bin("retrieve")).args(["find-merge", "--top", "15"]).args(&parts));
    assert_eq!(String::from_utf8_lossy(&merged.stdout), String::from_utf8_lossy(&fast.stdout));
}

#[test]
fn diffused_segments_are_the_same_for_the_cascade_and_the_exhaustive_scan_and_come_from_the_head() {
    let t = takes();
    let q = t.lib.join(&t.truth[2].clip);
    let args = ["--top", "15", "--per-take", "3", "--rate", "15", "--diffuse", "100"];
    let fast = cascade_as_exhaustive(&args, &q);
    // It is the default.
    let default = run_ok(find(&args[..6]).arg(&q));
    assert_eq!(String::from_utf8_lossy(&default.stdout), String::from_utf8_lossy(&fast.stdout));
    // The re-ranking chooses among the search's best 100 segments, and
    // changes their order.
    let alone = ["--top", "100", "--per-take", "3", "--rate", "15", "--diffuse", "0"];
    let head = csv_rows(&run_ok(find(&alone).arg(&q)).stdout);
    let rows = csv_rows(&fast.stdout);
    let span = |r: &Vec<String>| (r[1].clone(), r[3].clone(), r[4].clone());
    for r in &rows {
        assert!(head.iter().any(|h| span(h) == span(r)), "{r:?} is not among the search's best 100");
    }
    assert_ne!(rows.iter().map(span).collect::<Vec<_>>(), head[..rows.len()].iter().map(span).collect::<Vec<_>>());
    // A shard cannot diffuse, by default or when asked: it is told to turn it off.
    for a in [&args[..], &args[..6]] {
        let refused = find(a).arg(&q).args(["--shard", "0/3"]).output().unwrap();
        assert_eq!(refused.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&refused.stderr).contains("--diffuse 0"));
    }
    // Sketches are not diffused, so their shards need no flag.
    let sketch = repo_root().join("sketches/front-kick.json");
    run_ok(find(&["--top", "2", "--shard", "0/3", "--sketch"]).arg(&sketch));
}

#[test]
fn grown_and_reranked_segments_are_the_same_for_the_cascade_and_the_exhaustive_scan() {
    let t = takes();
    let q = t.lib.join(&t.truth[2].clip);
    let args = [
        "--top",
        "8",
        "--per-take",
        "2",
        "--rate",
        "15",
        "--grow",
        "0.25",
        "--rerank",
        "--refine-pool",
        "2",
        "--diffuse",
        "0",
    ];
    let fast = cascade_as_exhaustive(&args, &q);
    let rows = csv_rows(&fast.stdout);
    assert_eq!(rows.len(), 8);
    // Ranked by the elastic distance (column 7); the window distance (column 8) is on every row.
    let d: Vec<f64> = rows.iter().map(|r| r[7].parse().unwrap()).collect();
    assert!(d.windows(2).all(|w| w[0] <= w[1]), "{d:?}");
    assert!(rows.iter().all(|r| r[8].parse::<f64>().is_ok()), "a window distance on every row");
}

#[test]
fn a_library_id_leaves_its_own_frames_out() {
    let t = takes();
    let seg = &t.truth[1];
    let frames = format!("{}:{}", seg.start_frame, seg.end_frame);
    let out = run_ok(&mut find(&["--id", &seg.take, "--frames", &frames, "--top", "5"]));
    for r in csv_rows(&out.stdout) {
        let (a, b): (usize, usize) = (r[3].parse().unwrap(), r[4].parse().unwrap());
        assert!(r[1] != seg.take || b < seg.start_frame || a > seg.end_frame, "{r:?} overlaps the query");
    }
}

#[test]

fn the_example_sketches_find_their_class() {
    for (file, label) in [("arm-raise-lower.json", "wave"), ("crouch-jump.json", "jump"), ("front-kick.json", "kick")] {
        let sketch = repo_root().join("sketches").join(file);
        // The two best segments (the library holds 3 clips of each class).
        let out = run_ok(find(&["--top", "2", "--per-take", "1", "--format", "jsonl", "--sketch"]).arg(&sketch));
        let hits: Vec<serde_json::Value> =
            String::from_utf8_lossy(&out.stdout).lines().map(|l| serde_json::from_str(l).unwrap()).collect();
        let t = takes();
        for h in &hits {
            // The truth segment under the hit's middle frame has the sketch's class.
            let mid = (h["start_frame"].as_u64().unwrap() + h["end_frame"].as_u64().unwrap()) as usize / 2;
            let under = t.truth.iter().find(|s| s.take == h["id"] && s.start_frame <= mid && mid <= s.end_frame);
            assert_eq!(under.and_then(|s| s.label.as_deref()), Some(label), "{file}: {h}");
            assert!(!h["keyframes"].as_array().unwrap().is_empty());
        }
    }
}

#[test]
fn the_picture_draws_the_sketch_and_every_segment_with_a_source() {
    let t = takes();
    let sketch = repo_root().join("sketches/front-kick.json");
    // The clips themselves record their BVH files; joined takes do not.
    for (motions, rows) in [(t.dir.join("motions.jsonl"), 1 + 3), (t.takes.clone(), 1)] {
        let svg = t.dir.join("sketch.svg");
        let out = run_ok(
            Command::new(bin("retrieve"))
                .args(["find", "--top", "3", "--per-take", "1", "--motions"])
                .arg(&motions)
                .arg("--sketch")
                .arg(&sketch)
                .arg("--svg")
                .arg(&svg),
        );
        let text = std::fs::read_to_string(&svg).unwrap();
        assert_eq!(text.matches("<g class=\"row\"").count(), rows, "{}", motions.display());
        assert!(text.contains("sketch: standing, then a front kick"));
        assert_eq!(csv_rows(&out.stdout).len(), 3);
    }
}

#[test]
fn a_sketch_with_a_bad_pose_exits_2_naming_file_and_line() {
    let dir = &takes().dir;
    let cases = [
        (
            "unknown.json",
            "{\"poses\": [\n  {\"joints\": {}},\n  {\"joints\": {\"RElbw\": [0, 1, 0]}}\n]}\n",
            3,
            "RElbw",
        ),
        ("nan.json", "{\"poses\": [\n  {\"joints\": {\"Head\": [0, NaN, 0]}}\n]}\n", 2, ""),
        ("huge.json", "{\"poses\": [\n  {\"joints\": {}},\n\n  {\"joints\": {\"Head\": [0, 1e999, 0]}}\n]}\n", 4, ""),
    ];
    for (name, text, line, word) in cases {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        let out = run(find(&["--sketch"]).arg(&p));
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(&format!("{}:{line}:", p.display())) && err.contains(word), "{name}: {err}");
        assert!(out.stdout.is_empty(), "{name}: no half output");
    }
}

/// `--params` is global, but `find` and `find-merge` read no index to check
/// it against and have their own weights: refused, not ignored.
#[test]
fn a_params_file_given_to_find_is_refused_not_ignored() {
    let t = takes();
    let params = t.dir.join("params.json");
    std::fs::write(&params, "{}").unwrap();
    let query = t.lib.join(&t.truth[0].clip);
    for out in [
        run(find(&["--params"]).arg(&params).arg(&query)),
        run(Command::new(bin("retrieve")).args(["find-merge", "--params"]).arg(&params).arg(&query)),
    ] {
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains("params.json: --params checks an index") && err.contains("--weights"), "{err}");
        assert!(err.contains("; this subcommand reads no index:"), "one space at the line break: {err}");
        assert!(out.stdout.is_empty());
    }
}

/// `--top` (and `--refine-pool`, `--diffuse`) as large as a usize, "every
/// segment": the search's witness store added it to `--per-take` and
/// overflowed (a panic in a debug build; a release build wrapped to a
/// store of none). The list is the one a merely large `--top` gives.
#[test]
fn a_top_as_large_as_a_usize_lists_every_segment() {
    let t = takes();
    let query = t.lib.join(&t.truth[0].clip);
    let max = usize::MAX.to_string();
    for (flag, sane) in [("--top", "100000"), ("--refine-pool", "100000"), ("--diffuse", "100000")] {
        let top = |n: &str| {
            if flag == "--top" {
                vec![flag.to_string(), n.to_string()]
            } else {
                vec![flag.to_string(), n.to_string(), "--top".into(), "20".into()]
            }
        };
        let huge = run(find(&[]).args(top(&max)).arg(&query));
        let err = String::from_utf8_lossy(&huge.stderr);
        assert_eq!(huge.status.code(), Some(0), "{flag} {max}: {err}");
        let big = run_ok(find(&[]).args(top(sane)).arg(&query));
        assert_eq!(String::from_utf8_lossy(&huge.stdout), String::from_utf8_lossy(&big.stdout), "{flag}");
        assert!(csv_rows(&huge.stdout).len() > 1, "{flag}");
    }
}
