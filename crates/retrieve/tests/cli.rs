//! The `retrieve` binary as a user runs it.

mod common;

use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output};

fn retrieve(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_retrieve")).args(args).output().expect("run retrieve")
}

fn ok(out: &Output) -> String {
    assert!(out.status.success(), "exit {:?}\n{}", out.status.code(), String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout.clone()).unwrap()
}

fn fails_with(out: &Output, code: i32, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "stderr: {err}");
    assert!(err.contains(needle), "stderr lacks {needle:?}: {err}");
    assert_eq!(err.matches("error:").count(), 1, "one error line: {err}");
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// One library for all binary tests (parse + key-frames + 6 matrices +
/// tree are the slow part).
struct Fixture {
    _dir: tempfile::TempDir,
    built: common::Built,
    data: std::path::PathBuf,
}

fn fixture() -> &'static Fixture {
    static F: std::sync::OnceLock<Fixture> = std::sync::OnceLock::new();
    F.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let (built, data) = common::build_bvh(dir.path(), 3);
        Fixture { _dir: dir, built, data }
    })
}

#[test]
fn query_by_id_and_by_file_print_the_design_columns() {
    let f = fixture();
    let index = s(&f.built.index);
    let id = f.built.motions[0].id.clone();
    let csv = ok(&retrieve(&["query", "--index", index, "--top", "4", "--id", &id]));
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "rank,id,label,distance,leaf");
    assert_eq!(lines.len(), 5, "{csv}");
    assert!(lines[1].starts_with("1,"));
    assert!(lines.iter().skip(1).all(|l| !l.contains(&format!(",{id},"))), "the query is left out: {csv}");
    // The same clip given as a file finds itself first at distance 0.
    let file = f.data.join(&id);
    let jsonl = ok(&retrieve(&["query", "--index", index, "--top", "3", "--format", "jsonl", s(&file)]));
    let first: Value = serde_json::from_str(jsonl.lines().next().unwrap()).unwrap();
    assert_eq!(first["id"], id.as_str());
    assert_eq!(first["distance"], 0.0);
    for key in ["rank", "id", "label", "distance", "leaf"] {
        assert!(first.get(key).is_some(), "{key} in {first}");
    }
    assert_eq!(jsonl.lines().count(), 3);
    // --motion: a motions.jsonl line.
    let line = f.built.index.parent().unwrap().join("q.jsonl");
    motion_model::io::write_jsonl(&line, [&f.built.motions[1]]).unwrap();
    let out = ok(&retrieve(&["query", "--index", index, "--brute", "--top", "2", "--motion", s(&line), "-o", "-"]));
    assert!(out.lines().nth(1).unwrap().starts_with(&format!("1,{},", f.built.motions[1].id)), "{out}");
}

/// Several query clips in one run (the library read once): each clip's
/// rows are exactly its own run's, in turn, led by the file as given; a
/// missing one is exit 2 naming it, with nothing written.
#[test]
fn several_query_files_are_answered_in_turn_each_as_alone() {
    let f = fixture();
    let index = s(&f.built.index);
    let files: Vec<String> = f.built.motions[..3].iter().map(|m| s(&f.data.join(&m.id)).to_string()).collect();
    for format in ["csv", "jsonl"] {
        let mut args = vec!["query", "--index", index, "--top", "3", "--format", format];
        args.extend(files.iter().map(String::as_str));
        let both = ok(&retrieve(&args));
        let mut want = String::new();
        for (i, file) in files.iter().enumerate() {
            let alone = ok(&retrieve(&["query", "--index", index, "--top", "3", "--format", format, file]));
            for line in alone.lines() {
                match (format, line.starts_with("rank,")) {
                    ("csv", true) if i == 0 => want.push_str(&format!("query,{line}\n")),
                    ("csv", true) => {}
                    ("csv", false) => want.push_str(&format!("{file},{line}\n")),
                    _ => want.push_str(&format!("{{\"query\":{},{}\n", Value::from(file.as_str()), &line[1..])),
                }
            }
        }
        assert_eq!(both, want, "{format}");
    }
    let out = f.built.index.parent().unwrap().join("several.csv");
    let missing = f.data.join("typo.bvh");
    let o = retrieve(&["query", "--index", index, "-o", s(&out), &files[0], s(&missing)]);
    fails_with(&o, 2, "typo.bvh");
    assert!(!out.exists(), "nothing written");
}

#[test]
fn output_file_is_written_whole() {
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("hits.csv");
    ok(&retrieve(&["query", "--index", s(&f.built.index), "--id", &f.built.motions[2].id, "-o", s(&out)]));
    let text = std::fs::read_to_string(&out).unwrap();
    assert_eq!(text.lines().count(), 11);
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "no temporary left behind");
}

#[test]
fn malformed_query_file_is_exit_2_with_file_and_line() {
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    let good = std::fs::read_to_string(f.data.join(&f.built.motions[0].id)).unwrap();
    // Break a number in the MOTION section's third frame.
    let lines: Vec<&str> = good.lines().collect();
    let motion_at = lines.iter().position(|l| l.trim() == "MOTION").unwrap();
    let broken_line = motion_at + 5; // MOTION, Frames, Frame Time, frame 0, 1, 2
    let mut bad: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
    bad[broken_line] = bad[broken_line].replacen(' ', " x1.5q ", 1);
    let path = dir.path().join("bad.bvh");
    std::fs::write(&path, bad.join("\n") + "\n").unwrap();
    let out = retrieve(&["query", "--index", s(&f.built.index), s(&path)]);
    fails_with(&out, 2, &format!("bad.bvh:{}", broken_line + 1));
    let out = retrieve(&["render", "--index", s(&f.built.index), s(&path), "-o", s(&dir.path().join("r.svg"))]);
    fails_with(&out, 2, "bad.bvh:");
    assert!(!dir.path().join("r.svg").exists());
    // Two frames, the first 1e300 to the side: they parse, but give
    // features no stage accepts, and `find` refuses them as `query` does.
    let mut huge: Vec<String> = lines[..=motion_at + 4].iter().map(|s| s.to_string()).collect();
    huge[motion_at + 1] = "Frames: 2".into();
    let first = huge[motion_at + 3].split_whitespace().next().unwrap().to_string();
    huge[motion_at + 3] = huge[motion_at + 3].replacen(&first, "1e300", 1);
    let path = dir.path().join("huge.bvh");
    std::fs::write(&path, huge.join("\n") + "\n").unwrap();
    let motions = f.built.index.parent().unwrap().join("motions.jsonl");
    fails_with(&retrieve(&["query", "--index", s(&f.built.index), s(&path)]), 2, "huge.bvh");
    fails_with(&retrieve(&["find", "--motions", s(&motions), "--top", "3", s(&path)]), 2, "huge.bvh");
    // A malformed motions.jsonl line.
    let q = dir.path().join("q.jsonl");
    std::fs::write(&q, "{\"id\": \"x\", \"fps\": 30,\n").unwrap();
    fails_with(&retrieve(&["query", "--index", s(&f.built.index), "--motion", s(&q)]), 2, "q.jsonl:1:");
    // Missing query file, unknown id, missing index, bad usage.
    fails_with(&retrieve(&["query", "--index", s(&f.built.index), "nope.bvh"]), 2, "nope.bvh");
    fails_with(&retrieve(&["query", "--index", s(&f.built.index), "--id", "nope.bvh"]), 2, "nope.bvh");
    fails_with(&retrieve(&["query", "--index", "missing/index.json", "--id", "a"]), 2, "missing/index.json");
    assert_eq!(retrieve(&["query", "--index", s(&f.built.index)]).status.code(), Some(2));
    assert_eq!(retrieve(&["query", "--index", s(&f.built.index), "--id", "a", "x.bvh"]).status.code(), Some(2));
}

#[test]
fn eval_writes_metrics_in_the_design_shape() {
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    let p = |n: &str| dir.path().join(n);
    // An NC matrix for --compare, as `elastic matrix --metric nc` writes it.
    let nc = elastic::MatchParams { metric: elastic::Metric::Nc, ..Default::default() };
    let m = common::matrix(&f.built.motions, &f.built.keyframes, motion_model::LevelSel::Body, &nc);
    m.write(&p("dist-body-nc.csv")).unwrap();
    let ce_params = keyframe::KeyframeParams::new(keyframe::Method::Ce);
    let ce = common::keyframes(&f.built.motions, &ce_params);
    motion_model::io::write_jsonl(&p("keyframes-ce.jsonl"), &ce).unwrap();
    std::fs::write(p("build_s.txt"), "12.5\n").unwrap();
    let nc_arg = format!("nc={}", s(&p("dist-body-nc.csv")));
    ok(&retrieve(&[
        "eval",
        "--index",
        s(&f.built.index),
        "--compare",
        &nc_arg,
        "--ce-keyframes",
        s(&p("keyframes-ce.jsonl")),
        "--build-time",
        s(&p("build_s.txt")),
        "--pr-csv",
        s(&p("pr.csv")),
        "--pr-svg",
        s(&p("pr.svg")),
        "-o",
        s(&p("metrics.json")),
    ]));
    let v: Value = serde_json::from_slice(&std::fs::read(p("metrics.json")).unwrap()).unwrap();
    let n = f.built.motions.len() as u64;
    for method in ["tree", "brute"] {
        let m = &v[method];
        assert_eq!(m["motions"], n);
        assert_eq!(m["queries"], n, "every synthetic class has 3 clips");
        for key in ["map", "p_at_10", "nn1_accuracy", "ms_per_query", "distance_evals_per_query"] {
            let x = m[key].as_f64().unwrap_or_else(|| panic!("{method}.{key} in {m}"));
            assert!(x >= 0.0);
        }
        assert_eq!(m["pr11"].as_array().unwrap().len(), 11);
    }
    assert_eq!(v["brute"]["distance_evals_per_query"], (n - 1) as f64);
    assert!((0.0..=1.0).contains(&v["top10_overlap"].as_f64().unwrap()));
    assert_eq!(v["build_s"], 12.5);
    for name in ["elastic", "nc"] {
        let c = &v["compare"][name];
        assert!(c["map"].is_f64() && c["p_at_10"].is_f64() && c["nn1_accuracy"].is_f64(), "{name}: {c}");
    }
    assert_eq!(v["compare"]["elastic"]["map"], v["brute"]["map"]);
    let kf = &v["keyframes"];
    // Synthetic walk, run and walk-back are periodic: 9 clips.
    assert_eq!(kf["clips"], 9, "{kf}");
    assert!(kf["ace"]["body"].as_f64().unwrap() >= 1.0 && kf["ce"]["body"].as_f64().unwrap() >= 1.0, "{kf}");
    let pr = std::fs::read_to_string(p("pr.csv")).unwrap();
    assert_eq!(pr.lines().next(), Some("curve,recall,precision"));
    // tree, brute (= elastic) and nc.
    assert_eq!(pr.lines().count(), 1 + 11 * 3, "{pr}");
    let svg = std::fs::read_to_string(p("pr.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.matches("<polyline").count() == 3, "tree, brute, nc");
    // Same inputs, same metrics apart from the times.
    ok(&retrieve(&[
        "eval",
        "--index",
        s(&f.built.index),
        "--compare",
        &nc_arg,
        "--build-s",
        "12.5",
        "-o",
        s(&p("again.json")),
    ]));
    let w: Value = serde_json::from_slice(&std::fs::read(p("again.json")).unwrap()).unwrap();
    for method in ["tree", "brute"] {
        assert_eq!(v[method]["map"], w[method]["map"]);
        assert_eq!(v[method]["pr11"], w[method]["pr11"]);
    }
    // A compared matrix over other ids is refused, naming the file.
    let other = motion_model::DistMatrix::square(vec!["zz.bvh".into()], vec![0.0]);
    other.write(&p("other.csv")).unwrap();
    let bad = format!("x={}", s(&p("other.csv")));
    fails_with(
        &retrieve(&["eval", "--index", s(&f.built.index), "--compare", &bad, "-o", s(&p("m2.json"))]),
        2,
        "other.csv",
    );
    assert!(!p("m2.json").exists());
    fails_with(&retrieve(&["eval", "--index", s(&f.built.index), "--compare", "nc", "-o", "-"]), 2, "NAME=dist.csv");
}

#[test]
fn render_draws_the_query_and_its_results() {
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("result.svg");
    let id = &f.built.motions[4].id;
    ok(&retrieve(&["render", "--index", s(&f.built.index), "--top", "3", "--id", id, "-o", s(&out)]));
    let svg = std::fs::read_to_string(&out).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    assert_eq!(svg.matches("<g class=\"row\"").count(), 4, "query + 3 results");
    assert!(svg.contains("distance"));
    let strip = dir.path().join("strip.svg");
    ok(&retrieve(&["render", "--strip", s(&f.data.join(id)), "--index", s(&f.built.index), "-o", s(&strip)]));
    let svg = std::fs::read_to_string(&strip).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("key-frames"));
    fails_with(&retrieve(&["render", "--id", id, "-o", "-"]), 2, "--index");
}

#[test]
fn broken_libraries_are_exit_2_naming_the_file() {
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    let src = f.built.index.parent().unwrap();
    for name in ["motions.jsonl", "keyframes.jsonl"] {
        std::fs::copy(src.join(name), dir.path().join(name)).unwrap();
    }
    let index = dir.path().join("index.json");
    let id = &f.built.motions[0].id;
    // Malformed JSON.
    std::fs::write(&index, "{\n  \"ids\": [\n").unwrap();
    fails_with(&retrieve(&["query", "--index", s(&index), "--id", id]), 2, "index.json");
    // An index listing a motion the motions file lacks.
    let mut tree: Value = serde_json::from_slice(&std::fs::read(&f.built.index).unwrap()).unwrap();
    tree["ids"][0] = Value::from("ghost.bvh");
    std::fs::write(&index, serde_json::to_vec(&tree).unwrap()).unwrap();
    fails_with(&retrieve(&["query", "--index", s(&index), "--id", &f.built.motions[1].id]), 2, "ghost.bvh");
    // Match parameters whose family weight validation would refuse.
    let mut tree: Value = serde_json::from_slice(&std::fs::read(&f.built.index).unwrap()).unwrap();
    let body = &mut tree["settings"]["match_params"]["body"];
    assert!(body.is_object(), "the fixture records its body match");
    body["families"] = serde_json::json!([["position", -1.0]]);
    std::fs::write(&index, serde_json::to_vec(&tree).unwrap()).unwrap();
    fails_with(&retrieve(&["query", "--index", s(&index), "--id", id]), 2, "family weight");
    // Key-frame parameters check refuses, even for a query that needs none.
    let mut tree: Value = serde_json::from_slice(&std::fs::read(&f.built.index).unwrap()).unwrap();
    let per_second = keyframe::Threshold::Rate { per_second: 1e300, scope: keyframe::Scope::Motion };
    let kf =
        keyframe::KeyframeParams { method: keyframe::Method::Uniform, threshold: per_second, ..Default::default() };
    tree["settings"]["keyframe_params"] = serde_json::to_value(kf).unwrap();
    std::fs::write(&index, serde_json::to_vec(&tree).unwrap()).unwrap();
    fails_with(&retrieve(&["query", "--index", s(&index), "--id", id]), 2, "settings.keyframe_params");
    // A key-frame line that does not parse.
    std::fs::copy(&f.built.index, &index).unwrap();
    let mut kf = std::fs::read_to_string(dir.path().join("keyframes.jsonl")).unwrap();
    kf.push_str("{\"id\": 3}\n");
    std::fs::write(dir.path().join("keyframes.jsonl"), kf).unwrap();
    let line = f.built.motions.len() + 1;
    fails_with(&retrieve(&["eval", "--index", s(&index), "-o", "-"]), 2, &format!("keyframes.jsonl:{line}:"));
    // A query file that does not exist is named before the library is
    // read (here a library whose index does not parse).
    std::fs::write(&index, "{\n  \"ids\": [\n").unwrap();
    let missing = dir.path().join("typo.bvh");
    for cmd in ["query", "render"] {
        fails_with(&retrieve(&[cmd, "--index", s(&index), "-o", "-", s(&missing)]), 2, "typo.bvh");
    }
    fails_with(&retrieve(&["find", "--motions", s(&index), s(&missing)]), 2, "typo.bvh");
    std::fs::copy(&f.built.index, &index).unwrap();
    // A build-time file that holds no number.
    std::fs::copy(src.join("keyframes.jsonl"), dir.path().join("keyframes.jsonl")).unwrap();
    std::fs::write(dir.path().join("t.txt"), "soon\n").unwrap();
    let out = retrieve(&["eval", "--index", s(&index), "--build-time", s(&dir.path().join("t.txt")), "-o", "-"]);
    fails_with(&out, 2, "t.txt:1:");
}

/// `query` reads only the motions it measures (the index's lines): its
/// answers are those of the library read whole (here a motions file of
/// another size, which is read whole), and a motions file changed in place
/// since the build fails the query, exit 2, naming the file and line,
/// with nothing written.
#[test]
fn a_query_reads_its_library_on_demand_as_whole() {
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    let src = f.built.index.parent().unwrap();
    for name in ["index.json", "motions.jsonl", "keyframes.jsonl"] {
        std::fs::copy(src.join(name), dir.path().join(name)).unwrap();
    }
    let (index, motions) = (dir.path().join("index.json"), dir.path().join("motions.jsonl"));
    let file = f.data.join(&f.built.motions[2].id);
    let run = |extra: &[&str]| {
        let mut args = vec!["query", "--index", s(&index), "--top", "5"];
        args.extend(extra);
        retrieve(&args)
    };
    let queries: [&[&str]; 3] = [&["--id", &f.built.motions[4].id], &[s(&file)], &["--brute", s(&file)]];
    let on_demand: Vec<String> = queries.iter().map(|q| ok(&run(q))).collect();
    let text = std::fs::read_to_string(&motions).unwrap();
    std::fs::write(&motions, format!("{text}\n")).unwrap();
    for (q, want) in queries.iter().zip(&on_demand) {
        assert_eq!(&ok(&run(q)), want, "{q:?}");
    }
    let (a, b) = (&f.built.motions[3].id, &f.built.motions[1].id);
    std::fs::write(&motions, text.replacen(&format!("\"{a}\""), &format!("\"{b}\""), 1)).unwrap();
    let out = dir.path().join("hits.csv");
    fails_with(&run(&["--brute", "-o", s(&out), s(&file)]), 2, "motions.jsonl:4: motion");
    let several = run(&["--brute", "-o", s(&out), s(&file), s(&f.data.join(&f.built.motions[5].id))]);
    fails_with(&several, 2, "motions.jsonl:4: motion");
    assert!(!out.exists(), "nothing written");
}

#[test]
fn output_bytes_do_not_depend_on_the_thread_count() {
    let f = fixture();
    let run = |threads: &str, args: &[&str]| {
        let out =
            Command::new(env!("CARGO_BIN_EXE_retrieve")).env("RAYON_NUM_THREADS", threads).args(args).output().unwrap();
        ok(&out)
    };
    let id = &f.built.motions[5].id;
    let q = ["query", "--index", s(&f.built.index), "--top", "8", "--beam", "2", "--id", id];
    assert_eq!(run("1", &q), run("2", &q));
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.csv"), dir.path().join("b.csv"));
    run("1", &["eval", "--index", s(&f.built.index), "--pr-csv", s(&a), "-o", "-"]);
    run("2", &["eval", "--index", s(&f.built.index), "--pr-csv", s(&b), "-o", "-"]);
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

/// `--pool` defaults to retrieve::DEFAULT_POOL and is recorded; a pool as
/// large as the library makes the tree's figures brute force's, and
/// `--pool 0` (the paper's descent) ranks fewer candidates.
#[test]
fn eval_records_the_pool_and_the_paper_setting_stays_available() {
    let f = fixture();
    let n = f.built.motions.len();
    let eval = |extra: &[&str]| -> Value {
        let mut args = vec!["eval", "--index", s(&f.built.index)];
        args.extend_from_slice(extra);
        args.extend(["-o", "-"]);
        serde_json::from_str(&ok(&retrieve(&args))).unwrap()
    };
    let default = eval(&[]);
    assert_eq!(default["settings"]["pool"], retrieve::DEFAULT_POOL as u64);
    let all = n.to_string();
    let whole = eval(&["--pool", &all]);
    assert_eq!(whole["settings"]["pool"], n as u64);
    for key in ["map", "map_returned", "p_at_10", "nn1_accuracy", "candidates_per_query"] {
        assert_eq!(whole["tree"][key], whole["brute"][key], "{key}");
    }
    let paper = eval(&["--beam", "1", "--pool", "0"]);
    assert_eq!(paper["settings"]["pool"], 0);
    assert_eq!(paper["settings"]["beam"], 1);
    let cands = paper["tree"]["candidates_per_query"].as_f64().unwrap();
    assert!(cands < (n - 1) as f64, "the paper's descent ranks {cands} of {}", n - 1);
}

#[test]
fn a_run_that_fails_on_one_output_leaves_none_of_them() {
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    let [plain, csv, svg, metrics, pr] = ["plain", "f.csv", "f.svg", "m.json", "pr.csv"].map(|n| dir.path().join(n));
    // A path under a plain file cannot be created: the last output fails.
    std::fs::write(&plain, "").unwrap();
    let bad = plain.join("x");
    let motions = f.built.index.with_file_name("motions.jsonl");
    let id = &f.built.motions[0].id;
    let find = ["find", "--motions", s(&motions), "--id", id, "--top", "2", "-o", s(&csv)];
    fails_with(&retrieve(&[&find[..], &["--svg", s(&svg), "--stats", s(&bad)]].concat()), 2, "plain");
    let eval = ["eval", "--index", s(&f.built.index), "-o", s(&metrics), "--pr-csv", s(&pr)];
    fails_with(&retrieve(&[&eval[..], &["--pr-svg", s(&bad)]].concat()), 2, "plain");
    assert_eq!(motion_model::testdata::file_names(dir.path()), ["plain"], "nothing written, no temporary left");
}

#[test]
fn an_output_that_is_an_input_is_refused_and_left_as_it_was() {
    let f = fixture();
    let index = s(&f.built.index);
    let motions = f.built.index.with_file_name("motions.jsonl");
    let before = [std::fs::read(&f.built.index).unwrap(), std::fs::read(&motions).unwrap()];
    let id = &f.built.motions[0].id;
    fails_with(&retrieve(&["eval", "--index", index, "-o", index]), 2, "the output is also an input");
    // A file the index names is an input too.
    fails_with(&retrieve(&["query", "--index", index, "--id", id, "-o", s(&motions)]), 2, "is also an input");
    let find = ["find", "--motions", s(&motions), "--id", id, "--top", "2"];
    fails_with(&retrieve(&[&find[..], &["-o", s(&motions)]].concat()), 2, "is also an input");
    assert_eq!([std::fs::read(&f.built.index).unwrap(), std::fs::read(&motions).unwrap()], before);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("f.csv");
    fails_with(&retrieve(&[&find[..], &["-o", s(&out), "--svg", s(&out)]].concat()), 2, "named for two outputs");
    assert!(motion_model::testdata::file_names(dir.path()).is_empty());
}

/// `retrieve` with `stdin` on its standard input.
fn retrieve_fed(args: &[&str], stdin: &Path) -> Output {
    let file = std::fs::File::open(stdin).unwrap();
    Command::new(env!("CARGO_BIN_EXE_retrieve")).args(args).stdin(file).output().expect("run retrieve")
}

#[test]
fn stdin_read_twice_gives_the_same_bytes_and_a_json_sketch_is_told_by_its_brace() {
    let f = fixture();
    let index = s(&f.built.index);
    let motions = f.built.index.with_file_name("motions.jsonl");
    let clip = f.data.join(&f.built.motions[0].id);
    let sketch = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../sketches/front-kick.json");
    let find = ["find", "--motions", s(&motions), "--top", "2"];
    // A sketch (BVH, then JSON) is read to match and again to draw or
    // analyse: from stdin as from the file.
    for q in [&clip, &sketch] {
        let fed = ok(&retrieve_fed(&[&find[..], &["--sketch", "-"]].concat(), q));
        assert_eq!(fed, ok(&retrieve(&[&find[..], &["--sketch", s(q)]].concat())), "{}", q.display());
    }
    let dir = tempfile::tempdir().unwrap();
    let svg = dir.path().join("f.svg");
    ok(&retrieve_fed(&[&find[..], &["--svg", s(&svg), "-"]].concat(), &clip));
    assert_eq!(std::fs::read_to_string(&svg).unwrap().matches("<g class=\"row\"").count(), 3, "query + 2 segments");
    let strip = dir.path().join("strip.svg");
    ok(&retrieve_fed(&["render", "--strip", "-", "--index", index, "-o", s(&strip)], &clip));
    assert!(std::fs::read_to_string(&strip).unwrap().contains("key-frames"));
    let result = dir.path().join("result.svg");
    ok(&retrieve_fed(&["render", "--index", index, "--top", "2", "-o", s(&result), "-"], &clip));
    assert_eq!(std::fs::read_to_string(&result).unwrap().matches("<g class=\"row\"").count(), 3);
}

#[test]
fn find_merge_of_a_shard_given_twice_lists_each_segment_once_and_refuses_bad_segments() {
    let dir = tempfile::tempdir().unwrap();
    let seg = |take: usize, a: usize, b: usize, d: &str| {
        format!(
            r#"{{"format_version":2,"rank":1,"id":"t{take}","start_frame":{a},"end_frame":{b},"start_s":0,"end_s":0,"distance":{d},"speed":1,"take":{take}}}"#
        )
    };
    let shard = dir.path().join("shard.jsonl");
    std::fs::write(&shard, format!("{}\n{}\n", seg(0, 0, 9, "0.2"), seg(1, 5, 14, "0.3"))).unwrap();
    let once = ok(&retrieve(&["find-merge", "--format", "jsonl", s(&shard)]));
    assert_eq!(once.lines().count(), 2, "{once}");
    assert_eq!(ok(&retrieve(&["find-merge", "--format", "jsonl", s(&shard), s(&shard)])), once);
    let bad = dir.path().join("bad.jsonl");
    for (line, want) in [(seg(0, 20, 29, "-1"), "distance -1"), (seg(0, 29, 20, "0.5"), "end_frame 20 is before")] {
        std::fs::write(&bad, format!("{}\n{line}\n", seg(0, 0, 9, "0.2"))).unwrap();
        fails_with(&retrieve(&["find-merge", s(&shard), s(&bad)]), 2, &format!("bad.jsonl:2: {want}"));
    }
}
