//! End to end on the synthetic library: mocap-synth generates it into a
//! clean folder, scripts/Makefile runs every stage with the debug binaries,
//! and each stage's file is checked against docs/formats.md. The run is
//! shared by the tests of this file (one pipeline per test binary).

use motion_index_tests::*;
use serde_json::Value;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// Results drawn in result.svg (the Makefile's TOP).
const TOP: usize = 5;

struct Pipeline {
    lib: PathBuf,
    out: PathBuf,
    vars: Vec<String>,
}

fn pipeline() -> &'static Pipeline {
    static P: OnceLock<Pipeline> = OnceLock::new();
    P.get_or_init(|| {
        let root = clean_dir(&Path::new(env!("CARGO_TARGET_TMPDIR")).join("e2e-synth"));
        let lib = root.join("library");
        let out = root.join("out");
        // mocap-synth's defaults (seed 2003, 8 classes × 10 clips), spelt out
        // so a change of defaults does not silently change this test.
        run_ok(Command::new(bin("mocap-synth")).args(["--seed", "2003", "--per-class", "10", "-o"]).arg(&lib));
        let vars = vec![
            format!("DATA_DIR={}", lib.display()),
            format!("LABELS={}", lib.join("labels.csv").display()),
            format!("OUT={}", out.display()),
            format!("TOP={TOP}"),
        ];
        run_ok(&mut make(&vars, &["-j2"]));
        Pipeline { lib, out, vars }
    })
}

fn labels(lib: &Path) -> Vec<(String, String)> {
    let text = std::fs::read_to_string(lib.join("labels.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let (f, l) = (
        header.iter().position(|h| *h == "file").expect("labels.csv has a file column"),
        header.iter().position(|h| *h == "label").expect("labels.csv has a label column"),
    );
    lines
        .filter(|l| !l.trim().is_empty())
        .map(|line| {
            let c: Vec<&str> = line.split(',').collect();
            (c[f].to_string(), c[l].to_string())
        })
        .collect()
}

fn ids_of(records: &[Value]) -> Vec<String> {
    records.iter().map(|r| r["id"].as_str().expect("record has a string id").to_string()).collect()
}

#[test]
fn motions_jsonl_has_the_design_shape() {
    let p = pipeline();
    let motions = read_jsonl(&p.out.join("motions.jsonl"));
    let labels = labels(&p.lib);
    assert_eq!(motions.len(), labels.len(), "one motion per labelled file");
    let want: BTreeSet<&str> = labels.iter().map(|(f, _)| f.as_str()).collect();
    let got: Vec<String> = ids_of(&motions);
    assert_eq!(got.iter().map(String::as_str).collect::<BTreeSet<_>>(), want);
    for m in &motions {
        let id = m["id"].as_str().unwrap();
        let label = &labels.iter().find(|(f, _)| f == id).unwrap().1;
        assert_eq!(m["label"].as_str(), Some(label.as_str()), "{id}");
        assert!(m["fps"].as_f64().is_some_and(|f| f > 0.0), "{id}: fps");
        let frames = m["frames"].as_u64().unwrap_or_else(|| panic!("{id}: frames")) as usize;
        assert!(frames > 1, "{id}");
        for level in ["L1", "L2", "L3", "L4", "L5"] {
            let rows = m["features"][level].as_array().unwrap_or_else(|| panic!("{id}: features.{level}"));
            assert_eq!(rows.len(), frames, "{id} {level}");
            let dim = rows[0].as_array().unwrap().len();
            assert!(dim > 0, "{id} {level}");
            assert!(rows.iter().all(|r| r.as_array().unwrap().len() == dim
                && r.as_array().unwrap().iter().all(|v| v.as_f64().is_some_and(f64::is_finite))));
        }
    }
}

#[test]
fn keyframes_jsonl_have_the_design_shape_for_ace_and_ce() {
    let p = pipeline();
    let motions = read_jsonl(&p.out.join("motions.jsonl"));
    let ids = ids_of(&motions);
    // The matcher's frames (uniform, 10 a second) and the §6.1 pair.
    for (file, method) in [("keyframes.jsonl", "uniform"), ("keyframes-ace.jsonl", "ace"), ("keyframes-ce.jsonl", "ce")]
    {
        let kfs = read_jsonl(&p.out.join(file));
        assert_eq!(ids_of(&kfs), ids, "{file}: one record per motion, in order");
        for (k, m) in kfs.iter().zip(&motions) {
            let frames = m["frames"].as_u64().unwrap();
            assert_eq!(k["method"].as_str(), Some(method), "{file}");
            assert_eq!(k["format_version"], 2, "{file}");
            for sel in ["L1", "L2", "L3", "L4", "L5", "body"] {
                let idx: Vec<u64> = k["keyframes"][sel]
                    .as_array()
                    .unwrap_or_else(|| panic!("{file}: {} lacks keyframes.{sel}", k["id"]))
                    .iter()
                    .map(|v| v.as_u64().expect("frame index"))
                    .collect();
                assert!(!idx.is_empty(), "{file} {sel}");
                assert!(idx.windows(2).all(|w| w[0] < w[1]), "{file} {sel}: increasing");
                assert!(*idx.last().unwrap() < frames, "{file} {sel}: within the motion");
            }
        }
    }
}

#[test]
fn distance_matrices_are_square_over_the_library() {
    let p = pipeline();
    let ids = ids_of(&read_jsonl(&p.out.join("motions.jsonl")));
    let n = ids.len();
    for name in ["L1", "L2", "L3", "L4", "L5", "body", "body-nc", "body-nn", "body-dtw"] {
        let path = p.out.join(format!("dist-{name}.csv"));
        let (cols, d) = read_matrix(&path);
        assert_eq!(cols, ids, "{name}: header in motions.jsonl order");
        assert!(d.iter().all(|v| *v >= 0.0), "{name}");
        assert!(p.out.join(format!("dist-{name}.csv.params.json")).is_file(), "{name}: params.json");
        if !name.contains('-') || name.ends_with("dtw") {
            // Elastic match (symmetric, §4.3) and DTW: zero on the diagonal, symmetric.
            for i in 0..n {
                assert_eq!(d[i * n + i], 0.0, "{name}: d({0},{0})", ids[i]);
                for j in 0..n {
                    let (a, b) = (d[i * n + j], d[j * n + i]);
                    assert!((a - b).abs() <= 1e-9 * a.max(b).max(1.0), "{name}: d({i},{j})={a} d({j},{i})={b}");
                }
            }
        }
    }
}

#[test]
fn clusters_json_partitions_the_library() {
    let p = pipeline();
    let ids: BTreeSet<String> = ids_of(&read_jsonl(&p.out.join("motions.jsonl"))).into_iter().collect();
    let c = read_json(&p.out.join("clusters.json"));
    assert_eq!(c["format_version"], 1);
    assert!(num(&c, "j_nn").is_finite());
    let mut seen = BTreeSet::new();
    for cluster in c["clusters"].as_array().expect("clusters is an array") {
        let members = cluster.as_array().expect("a cluster is an array of ids");
        assert!(!members.is_empty());
        for m in members {
            assert!(seen.insert(m.as_str().expect("id").to_string()), "{m} in two clusters");
        }
    }
    assert_eq!(seen, ids, "every motion in exactly one cluster");
}

#[test]
fn index_and_metrics_have_the_design_shape_and_leave_the_query_out() {
    let p = pipeline();
    let index = read_json(&p.out.join("index.json"));
    assert!(index.is_object(), "index.json is a JSON object");
    let m = read_json(&p.out.join("metrics.json"));
    assert_eq!(m["format_version"], 1);
    let n = read_jsonl(&p.out.join("motions.jsonl")).len() as f64;
    for mode in ["tree", "brute"] {
        assert_eq!(num(&m, &format!("{mode}.motions")), n);
        assert_eq!(num(&m, &format!("{mode}.queries")), n, "leave-one-out: every motion is a query");
        for k in ["map", "p_at_10", "nn1_accuracy"] {
            let v = num(&m, &format!("{mode}.{k}"));
            assert!((0.0..=1.0).contains(&v), "{mode}.{k} = {v}");
        }
        // A wall-clock figure: its value is not asserted (scripts/golden.sh
        // blanks it), only that it is a number.
        assert!(num(&m, &format!("{mode}.ms_per_query")).is_finite());
        assert!(num(&m, &format!("{mode}.distance_evals_per_query")) > 0.0);
    }
    // Leave-one-out: brute force ranks n−1 motions per query, never itself;
    // the diffusion's head may add a motion the scan abandoned that is then
    // returned (measured again), at most the top 10 of them.
    let brute_evals = num(&m, "brute.distance_evals_per_query");
    assert!(brute_evals <= n - 1.0 + 10.0, "brute force compares a query with itself: {brute_evals}");
    assert!(brute_evals >= n - 1.0, "brute force ranks every other motion: {brute_evals}");
    let overlap = num(&m, "top10_overlap");
    assert!((0.0..=1.0).contains(&overlap));
    let build_s = num(&m, "build_s");
    let recorded: f64 = std::fs::read_to_string(p.out.join("build_s.txt")).unwrap().trim().parse().unwrap();
    assert!(build_s > 0.0 && (build_s - recorded).abs() < 1e-3, "build_s {build_s} vs build_s.txt {recorded}");
    // Floors 0.05 under what the defaults measure on this library (chance,
    // a random ranking, scores about 9/79 ≈ 0.11).
    let (tree, brute) = (num(&m, "tree.map"), num(&m, "brute.map"));
    assert!(brute >= 0.81, "brute mAP {brute}, measured 0.861 (seed 2003, 80 clips)");
    assert!(tree >= 0.81, "tree mAP {tree}, measured 0.862 (seed 2003, 80 clips)");
    let pr = std::fs::read_to_string(p.out.join("pr.csv")).unwrap();
    assert!(pr.lines().count() > 1, "pr.csv has rows");
    let svg = read_svg(&p.out.join("pr.svg"));
    assert!(svg.matches("<polyline").count() >= 4, "PR plot compares elastic, nc, nn, dtw");
}

/// The floor on the synthetic library: the index tree loses at
/// most 0.05 mAP against brute force (leave-one-out, `retrieve eval`'s
/// defaults: beam 1, candidate pool 40). History: the paper's descent
/// alone missed it (20:50 UTC: tree 0.760, brute 0.826); with the pool,
/// 0.831 vs 0.826 (21:00 UTC).
#[test]
fn tree_map_is_within_0_05_of_brute_force() {
    let p = pipeline();
    let m = read_json(&p.out.join("metrics.json"));
    let (tree, brute) = (num(&m, "tree.map"), num(&m, "brute.map"));
    assert!(tree >= brute - 0.05, "tree mAP {tree} < brute mAP {brute} − 0.05");
}

/// The same floor on other seeds of the same generator, with `retrieve
/// eval`'s defaults (beam 1, candidate pool 40; `--pool 0` is the paper's
/// descent). Measured at 20:50 UTC: tree vs brute mAP 0.780/0.825 (seed
/// 1, the closest, gap 0.045), 0.844/0.833 (2), 0.845/0.830 (3),
/// 0.813/0.816 (4), 0.793/0.797 (5); 0.831/0.826 on the default seed 2003.
/// The paper's descent alone (pool 0) missed the floor on seeds 1, 2, 4
/// and 5 (gaps 0.140, 0.069, 0.063, 0.067).
#[test]
fn tree_keeps_up_with_brute_force_on_other_seeds() {
    let mut misses = Vec::new();
    for seed in 1..=5 {
        let root = clean_dir(&Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("e2e-seed-{seed}")));
        let (lib, out) = (root.join("library"), root.join("out"));
        run_ok(Command::new(bin("mocap-synth")).args(["--seed", &seed.to_string(), "-o"]).arg(&lib));
        let vars = vec![
            format!("DATA_DIR={}", lib.display()),
            format!("LABELS={}", lib.join("labels.csv").display()),
            format!("OUT={}", out.display()),
        ];
        run_ok(&mut make(&vars, &["-j2", &format!("{}/metrics.json", out.display())]));
        let m = read_json(&out.join("metrics.json"));
        let (tree, brute) = (num(&m, "tree.map"), num(&m, "brute.map"));
        if tree < brute - 0.05 {
            misses.push(format!("seed {seed}: tree {tree:.3} brute {brute:.3}"));
        }
    }
    assert!(misses.is_empty(), "tree mAP more than 0.05 below brute force: {misses:?}");
}

#[test]
fn render_draws_one_row_per_motion_and_a_strip() {
    let p = pipeline();
    let svg = read_svg(&p.out.join("result.svg"));
    assert_eq!(svg.matches("<g class=\"row\"").count(), 1 + TOP, "query row + {TOP} results");
    let strip = read_svg(&p.out.join("strip.svg"));
    assert!(strip.matches("<g class=\"figure\"").count() >= 1);
    // Same inputs, same bytes: draw the results again to stdout.
    let query = std::fs::read_dir(&p.lib)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|f| f.extension().is_some_and(|x| x == "bvh"))
        .min()
        .unwrap();
    let again = run_ok(
        Command::new(bin("retrieve"))
            .args(["render", "--top", &TOP.to_string(), "--index"])
            .arg(p.out.join("index.json"))
            .arg(&query)
            .args(["-o", "-"]),
    );
    assert!(
        again.stdout == svg.as_bytes(),
        "render is not deterministic (or the Makefile's QUERY is not the first clip)"
    );
}

#[test]
fn a_rerun_with_nothing_changed_does_nothing() {
    let p = pipeline();
    let q = run(&mut make(&p.vars, &["-q"]));
    assert_eq!(
        q.status.code(),
        Some(0),
        "make -q says something is out of date:\n{}",
        String::from_utf8_lossy(&q.stdout)
    );
    let out = run_ok(&mut make(&p.vars, &[]));
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(said.contains("Nothing to be done"), "a re-run did work:\n{said}");
}

#[test]
fn a_malformed_query_file_exits_2_naming_file_and_line() {
    let p = pipeline();
    let dir = p.out.join("bad-query");
    clean_dir(&dir);
    // A valid BVH from the library, broken on one motion line.
    let good = std::fs::read_dir(&p.lib)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|f| f.extension().is_some_and(|x| x.eq_ignore_ascii_case("bvh")))
        .min()
        .expect("the synthetic library holds BVH files");
    let text = std::fs::read_to_string(&good).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let motion =
        lines.iter().position(|l| l.trim_start().starts_with("Frame Time")).expect("BVH has a Frame Time line");
    let bad_line = motion + 3; // 0-based index of the second frame line
    assert!(bad_line < lines.len());
    lines[bad_line] = "0.0 oops 1.0".to_string();
    let bad = dir.join("broken.bvh");
    std::fs::write(&bad, lines.join("\n") + "\n").unwrap();
    let index = p.out.join("index.json");
    let out = run(Command::new(bin("retrieve")).arg("query").arg("--index").arg(&index).arg(&bad));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {err}");
    assert!(err.contains("broken.bvh"), "names the file: {err}");
    assert!(err.contains(&format!("{}", bad_line + 1)), "names line {}: {err}", bad_line + 1);
    assert!(!err.contains("panicked"), "{err}");
    // A malformed motions.jsonl as the query (--motion).
    let jl = dir.join("query.jsonl");
    std::fs::write(&jl, "{\"id\": \"x\", \"fps\": 30,\n").unwrap();
    let out = run(Command::new(bin("retrieve")).arg("query").arg("--index").arg(&index).arg("--motion").arg(&jl));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {err}");
    assert!(err.contains("query.jsonl:1"), "names file and line: {err}");
}

#[test]
fn a_library_member_queried_by_id_is_left_out_of_its_results() {
    let p = pipeline();
    let ids = ids_of(&read_jsonl(&p.out.join("motions.jsonl")));
    let index = p.out.join("index.json");
    for id in [&ids[0], &ids[ids.len() / 2]] {
        for mode in [&["--brute"][..], &[][..]] {
            let out = run_ok(
                Command::new(bin("retrieve"))
                    .args(["query", "--top", "1000", "--id", id.as_str()])
                    .args(mode)
                    .arg("--index")
                    .arg(&index),
            );
            let text = String::from_utf8_lossy(&out.stdout);
            let got: Vec<&str> = text.lines().skip(1).map(|l| l.split(',').nth(1).unwrap()).collect();
            assert!(!got.contains(&id.as_str()), "{id} {mode:?} is among its own results");
            assert_eq!(got.len(), ids.len() - 1, "{id} {mode:?}: every other motion, topped up");
            assert_eq!(got.iter().collect::<BTreeSet<_>>().len(), got.len(), "{id} {mode:?}: no repeats");
        }
    }
}

/// The diffusion re-ranking's options reorder the head only: every other
/// motion is still listed once, by distance after the head of 40 (and
/// everywhere with `--shortlist 0`); `--seeds 0` is the head of the first
/// 40, as `--seeds 40` is.
#[test]
fn the_re_ranking_options_reorder_the_head_only() {
    let p = pipeline();
    let ids = ids_of(&read_jsonl(&p.out.join("motions.jsonl")));
    let index = p.out.join("index.json");
    let query = |opts: &[&str]| -> Vec<(String, f64)> {
        let out = run_ok(
            Command::new(bin("retrieve"))
                .args(["query", "--brute", "--top", "1000", "--id", ids[3].as_str()])
                .args(opts)
                .arg("--index")
                .arg(&index),
        );
        let text = String::from_utf8_lossy(&out.stdout).into_owned();
        text.lines()
            .skip(1)
            .map(|l| l.split(',').collect::<Vec<_>>())
            .map(|c| (c[1].into(), c[3].parse().unwrap()))
            .collect()
    };
    let increasing = |h: &[(String, f64)]| h.windows(2).all(|w| w[0].1 <= w[1].1);
    let runs: Vec<Vec<(String, f64)>> =
        [&[][..], &["--seeds", "0"], &["--seeds", "40"], &["--seeds", "3"], &["--shortlist", "0"]].map(query).into();
    for (i, h) in runs.iter().enumerate() {
        let set: BTreeSet<&String> = h.iter().map(|r| &r.0).collect();
        assert_eq!((h.len(), set.len()), (ids.len() - 1, ids.len() - 1), "run {i}: every other motion once");
        assert!(increasing(&h[40.min(h.len())..]), "run {i}: by distance after the head");
    }
    assert_eq!(runs[1], runs[2], "--seeds 0 is the head of the first 40");
    assert!(increasing(&runs[4]), "--shortlist 0 is the answer by distance");
}

#[test]
fn a_broken_library_file_stops_make_and_leaves_no_half_output() {
    let p = pipeline();
    let root = clean_dir(&p.out.join("broken-library"));
    let (lib, out) = (root.join("lib"), root.join("out"));
    std::fs::create_dir_all(&lib).unwrap();
    let mut clips: Vec<PathBuf> = std::fs::read_dir(&p.lib)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|f| f.extension().is_some_and(|x| x == "bvh"))
        .collect();
    clips.sort();
    for c in &clips[..2] {
        std::fs::copy(c, lib.join(c.file_name().unwrap())).unwrap();
    }
    std::fs::write(lib.join("zz_broken.bvh"), "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 zero\n").unwrap();
    let vars = vec![format!("DATA_DIR={}", lib.display()), "LABELS=".to_string(), format!("OUT={}", out.display())];
    let res = run(&mut make(&vars, &[]));
    let err = String::from_utf8_lossy(&res.stderr);
    assert!(!res.status.success(), "make succeeded on a broken library");
    assert!(err.contains("zz_broken.bvh:4"), "the error names file and line: {err}");
    let left: Vec<_> = std::fs::read_dir(&out).map(|d| d.map(|e| e.unwrap().file_name()).collect()).unwrap_or_default();
    // The run's times and option stamps are make's bookkeeping, not outputs.
    let bookkeeping = |n: &std::ffi::OsString| n == "times" || n == ".options";
    assert!(left.iter().all(bookkeeping), "a failed parse left files behind: {left:?}");
}

/// A `tune` params file holding exactly what the pipeline was run with, and
/// one whose level weights differ.
fn params_files(p: &Pipeline, dir: &Path) -> (PathBuf, PathBuf) {
    let settings = &read_json(&p.out.join("index.json"))["settings"];
    let params = |weights: Option<[f64; 5]>| {
        let mut m = settings["match_params"]["body"].clone();
        if let Some(w) = weights {
            m["weights"] = serde_json::json!(w);
        }
        serde_json::json!({"format_version": 1, "kind": "motion-index/params",
                           "keyframe": settings["keyframe_params"], "match": m})
    };
    let (good, bad) = (dir.join("good.json"), dir.join("bad.json"));
    std::fs::write(&good, params(None).to_string()).unwrap();
    std::fs::write(&bad, params(Some([5.0, 1.0, 1.0, 1.0, 1.0])).to_string()).unwrap();
    (good, bad)
}

#[test]
fn indextree_and_retrieve_refuse_a_params_file_the_library_was_not_built_with() {
    let p = pipeline();
    let dir = clean_dir(&Path::new(env!("CARGO_TARGET_TMPDIR")).join("e2e-params"));
    let (good, bad) = params_files(p, &dir);
    let index = p.out.join("index.json");
    let build = |params: &Path, out: &Path| {
        run(Command::new(bin("indextree"))
            .arg("build")
            .arg("--params")
            .arg(params)
            .arg("--motions")
            .arg(p.out.join("motions.jsonl"))
            .arg("--keyframes")
            .arg(p.out.join("keyframes.jsonl"))
            .arg("--dist-dir")
            .arg(&p.out)
            .arg("-o")
            .arg(out))
    };
    let rebuilt = dir.join("index.json");
    assert!(build(&good, &rebuilt).status.success());
    let out = build(&bad, &dir.join("refused.json"));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("dist-body") && err.contains("weights"), "names the matrix and what differs: {err}");
    assert!(!dir.join("refused.json").exists(), "no output on refusal");

    let id = ids_of(&read_jsonl(&p.out.join("motions.jsonl")))[0].clone();
    let query = |params: &Path| {
        run(Command::new(bin("retrieve"))
            .arg("--params")
            .arg(params)
            .args(["query", "--id", id.as_str()])
            .arg("--index")
            .arg(&index))
    };
    assert!(query(&good).status.success());
    let out = query(&bad);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("index.json") && err.contains("bad.json"), "names both files: {err}");
}
