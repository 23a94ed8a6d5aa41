//! Real libraries as users have them, end to end (issue 12): a library of a
//! skeleton no built-in table knows, parsed with a mapping file through
//! scripts/Makefile and drawn; option changes; outputs into folders that do
//! not exist; readers that go away; kill -9 in the middle of a write;
//! inputs that are not files or not sane. Each failure the issue lists has
//! its regression test here or beside the stage it concerns.

use motion_index_tests::*;
use motion_model::matrix::Checksum;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// The synthetic library with every joint renamed `robot_<name>`: no
/// built-in table maps it, `robot.json` does.
struct Robot {
    lib: PathBuf,
    map: PathBuf,
    out: PathBuf,
    vars: Vec<String>,
}

/// The canonical joints onto the synthetic skeleton's names (its cmu-bvh
/// mapping).
const ROBOT_TABLE: [(&str, &str); 16] = [
    ("Root", "Hips"),
    ("LHip", "LeftUpLeg"),
    ("RHip", "RightUpLeg"),
    ("Chest", "Spine1"),
    ("LKnee", "LeftLeg"),
    ("RKnee", "RightLeg"),
    ("Neck", "Neck"),
    ("LShoulder", "LeftArm"),
    ("RShoulder", "RightArm"),
    ("LAnkle", "LeftFoot"),
    ("RAnkle", "RightFoot"),
    ("Head", "Head"),
    ("LElbow", "LeftForeArm"),
    ("RElbow", "RightForeArm"),
    ("LWrist", "LeftHand"),
    ("RWrist", "RightHand"),
];

/// A BVH text with every `ROOT`/`JOINT` name prefixed by `robot_`.
fn robot_names(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + 1024);
    for line in text.lines() {
        let t = line.trim_start();
        match t.split_once(' ') {
            Some((kw @ ("ROOT" | "JOINT"), name)) => {
                out.push_str(&line[..line.len() - t.len()]);
                out.push_str(&format!("{kw} robot_{name}"));
            }
            _ => out.push_str(line),
        }
        out.push('\n');
    }
    out
}

fn robot() -> &'static Robot {
    static R: OnceLock<Robot> = OnceLock::new();
    R.get_or_init(|| {
        let root = clean_dir(&Path::new(env!("CARGO_TARGET_TMPDIR")).join("e2e-robot"));
        let synth = root.join("synth");
        run_ok(Command::new(bin("mocap-synth")).args(["--seed", "12", "--per-class", "2", "-o"]).arg(&synth));
        let lib = root.join("library");
        std::fs::create_dir_all(&lib).unwrap();
        for e in std::fs::read_dir(&synth).unwrap() {
            let p = e.unwrap().path();
            let name = p.file_name().unwrap();
            match p.extension().and_then(|x| x.to_str()) {
                Some("bvh") => std::fs::write(lib.join(name), robot_names(&std::fs::read_to_string(&p).unwrap())),
                _ => std::fs::copy(&p, lib.join(name)).map(|_| ()),
            }
            .unwrap();
        }
        let table: serde_json::Map<String, serde_json::Value> =
            ROBOT_TABLE.iter().map(|(c, s)| (c.to_string(), format!("robot_{s}").into())).collect();
        let map = root.join("robot.json");
        std::fs::write(&map, serde_json::json!({ "robot": table }).to_string()).unwrap();
        let out = root.join("out");
        let vars = vec![
            format!("DATA_DIR={}", lib.display()),
            format!("LABELS={}", lib.join("labels.csv").display()),
            format!("OUT={}", out.display()),
            format!("PARSE_OPTS=--mapping {}", map.display()),
            "TOP=4".to_string(),
        ];
        run_ok(&mut make(&vars, &["-j2"]));
        Robot { lib, map, out, vars }
    })
}

fn first_clip(lib: &Path) -> PathBuf {
    let mut clips: Vec<PathBuf> = std::fs::read_dir(lib)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "bvh"))
        .collect();
    clips.sort();
    clips.remove(0)
}

fn stderr_of(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Asserts that run `what` was refused as bad input: exit 2, `want` in its
/// message, no panic. Returns the message for further checks.
fn assert_refused(o: &std::process::Output, what: &str, want: &str) -> String {
    let err = stderr_of(o);
    assert_eq!(o.status.code(), Some(2), "{what}: {err}");
    assert!(err.contains(want), "{what}: '{want}' not in: {err}");
    assert!(!err.contains("panicked"), "{what}: {err}");
    err
}

#[test]
fn a_library_built_with_a_mapping_file_renders_and_queries() {
    let r = robot();
    let motions = read_jsonl(&r.out.join("motions.jsonl"));
    assert_eq!(motions.len(), 16);
    assert!(motions.iter().all(|m| m["meta"]["skeleton"] == "mapping-file:robot"));
    // Without the mapping the skeleton does not map: the file is skipped.
    let plain = run(Command::new(bin("mocap-parse")).arg("-o").arg(r.out.join("plain.jsonl")).arg(first_clip(&r.lib)));
    assert_eq!(plain.status.code(), Some(2), "{}", stderr_of(&plain));
    assert!(stderr_of(&plain).contains("cannot map the skeleton"));
    // The Makefile drew the query (a robot file, parsed with the recorded
    // mapping) and its results (re-read with theirs).
    let svg = read_svg(&r.out.join("result.svg"));
    assert_eq!(svg.matches("<g class=\"row\"").count(), 1 + 4);
    read_svg(&r.out.join("strip.svg"));
    let index = r.out.join("index.json");
    let query = first_clip(&r.lib);
    let q = run_ok(Command::new(bin("retrieve")).args(["query", "--top", "3", "--index"]).arg(&index).arg(&query));
    let text = String::from_utf8_lossy(&q.stdout);
    let top = text.lines().nth(1).expect("a result");
    assert!(top.contains(&format!(",{},", query.file_name().unwrap().to_string_lossy())), "{text}");
    let id = query.file_name().unwrap().to_str().unwrap();
    run_ok(Command::new(bin("retrieve")).args(["render", "--id", id, "--index"]).arg(&index).args(["-o", "-"]));
    // A query from stdin, parsed with the library's options.
    let q2 = run_ok(
        Command::new(bin("retrieve"))
            .args(["query", "--top", "3", "--index"])
            .arg(&index)
            .arg("-")
            .stdin(std::fs::File::open(&query).unwrap()),
    );
    assert_eq!(q2.stdout, q.stdout);
    assert!(r.map.is_file());
}

#[test]
fn an_option_change_redoes_exactly_its_stage() {
    let r = robot();
    // A copy of the pipeline's outputs, so the other tests keep theirs.
    let out = clean_dir(&r.out.with_file_name("out-options"));
    for e in std::fs::read_dir(&r.out).unwrap() {
        let p = e.unwrap().path();
        if p.is_file() {
            std::fs::copy(&p, out.join(p.file_name().unwrap())).unwrap();
        }
    }
    let with_out = |extra: &[&str]| -> Vec<String> {
        let mut v: Vec<String> =
            r.vars.iter().filter(|v| !v.starts_with("OUT=") && !v.starts_with("TOP=")).cloned().collect();
        v.push(format!("OUT={}", out.display()));
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    // The copies are newer than their inputs but have no option stamps yet:
    // a first run records them and redoes every stage once.
    run_ok(&mut make(&with_out(&["TOP=4"]), &["-j2"]));
    assert_eq!(run(&mut make(&with_out(&["TOP=4"]), &["-q"])).status.code(), Some(0));
    let mtime = |f: &str| std::fs::metadata(out.join(f)).unwrap().modified().unwrap();
    let before: Vec<_> =
        ["motions.jsonl", "dist-body.csv", "index.json", "metrics.json", "result.svg"].map(mtime).into();
    assert_eq!(run(&mut make(&with_out(&["TOP=2"]), &["-q"])).status.code(), Some(1), "TOP changed: out of date");
    let said = String::from_utf8_lossy(&run_ok(&mut make(&with_out(&["TOP=2"]), &[])).stdout).into_owned();
    assert_eq!(said.lines().filter(|l| l.contains("/retrieve' render")).count(), 1, "{said}");
    assert!(!said.contains("mocap-parse") && !said.contains("elastic"), "{said}");
    let after: Vec<_> =
        ["motions.jsonl", "dist-body.csv", "index.json", "metrics.json", "result.svg"].map(mtime).into();
    assert_eq!(before[..4], after[..4]);
    assert!(after[4] > before[4], "result.svg redrawn");
    assert_eq!(read_svg(&out.join("result.svg")).matches("<g class=\"row\"").count(), 1 + 2);
    // A match option changes every matrix and what follows, not the parse.
    let e = with_out(&["TOP=2", "ELASTIC_OPTS=--weights 1,1,1,1,1"]);
    let said = String::from_utf8_lossy(&run_ok(&mut make(&e, &["-n"])).stdout).into_owned();
    assert_eq!(said.lines().filter(|l| l.contains("/elastic' matrix")).count(), 9, "{said}");
    assert!(!said.contains("/mocap-parse'") && !said.contains("/keyframe' --method"), "{said}");
}

#[test]
fn the_readme_walkthrough_needs_no_output_folder_and_errors_name_real_paths() {
    let r = robot();
    let root = clean_dir(&r.out.with_file_name("walkthrough"));
    let out = root.join("out");
    let parse = |o: &Path| {
        run(Command::new(bin("mocap-parse")).arg("--mapping").arg(&r.map).arg("-o").arg(o).arg(first_clip(&r.lib)))
    };
    let ok = parse(&out.join("motions.jsonl"));
    assert!(ok.status.success(), "{}", stderr_of(&ok));
    assert_eq!(read_jsonl(&out.join("motions.jsonl")).len(), 1);
    // An output folder that cannot exist (a file is in the way): the error
    // names the folder the user gave, never a hidden temporary.
    std::fs::write(root.join("blocker"), "").unwrap();
    let bad = parse(&root.join("blocker/motions.jsonl"));
    assert_eq!(bad.status.code(), Some(2), "{}", stderr_of(&bad));
    let err = stderr_of(&bad);
    assert!(err.contains("blocker: is not a folder") && !err.contains(".tmp"), "{err}");
}

/// Runs a stage with its stdout closed before it writes: the reader went
/// away (`… | head -1`). It must end with 0 and say nothing.
fn quiet_when_the_reader_goes(args: &[&str], cmd: &mut Command) {
    let mut child = cmd.args(args).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{args:?}: {}", stderr_of(&o));
    assert!(o.stderr.is_empty(), "{args:?}: {}", stderr_of(&o));
}

#[test]
fn piping_into_head_ends_quietly_for_every_stage() {
    let r = robot();
    let o = |f: &str| r.out.join(f).to_str().unwrap().to_string();
    let (motions, keyframes, index, body) =
        (o("motions.jsonl"), o("keyframes.jsonl"), o("index.json"), o("dist-body.csv"));
    let map = r.map.to_str().unwrap();
    let lib = r.lib.to_str().unwrap();
    let query = first_clip(&r.lib);
    let query = query.to_str().unwrap();
    let cases: Vec<(&str, Vec<&str>)> = vec![
        ("mocap-parse", vec!["--mapping", map, "-o", "-", lib]),
        ("keyframe", vec!["-o", "-", &motions]),
        ("elastic", vec!["matrix", "--level", "body", "--motions", &motions, "--keyframes", &keyframes, "-o", "-"]),
        ("nncluster", vec!["-o", "-", &body]),
        ("indextree", vec!["show", &index]),
        ("retrieve", vec!["query", "--index", &index, "--top", "100", query]),
        ("retrieve", vec!["render", "--index", &index, query, "-o", "-"]),
    ];
    for (stage, args) in cases {
        quiet_when_the_reader_goes(&args, &mut Command::new(bin(stage)));
    }
}

/// kill -9 at random moments of `elastic matrix`, over a matrix and sidecar
/// of an earlier run with other parameters: whatever is left, a sidecar is
/// either its matrix's (checksums agree) or refused by the readers; the
/// temporaries of the killed runs go with the next complete run.
#[test]
fn kill_9_of_elastic_never_leaves_a_sidecar_taken_for_another_matrix() {
    let r = robot();
    let dir = clean_dir(&r.out.with_file_name("kill"));
    let out = dir.join("dist-body.csv");
    let side = dir.join("dist-body.csv.params.json");
    let elastic = |metric: &str| {
        let mut c = Command::new(bin("elastic"));
        c.args(["matrix", "--level", "body", "--metric", metric, "--all-frames", "-j", "1", "--motions"])
            .arg(r.out.join("motions.jsonl"))
            .arg("-o")
            .arg(&out);
        c
    };
    // The shortest of two complete runs: the kills below must strike while
    // elastic runs, however loaded the machine is.
    let full = (0..2)
        .map(|_| {
            let started = Instant::now();
            run_ok(&mut elastic("elastic"));
            started.elapsed()
        })
        .min()
        .unwrap();
    run_ok(&mut elastic("nc"));
    let mut rng = motion_model::rng::SplitMix64::new(12);
    let (mut parted, mut mid_run) = (0, 0);
    for _ in 0..10 {
        let mut child = elastic("elastic").stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
        std::thread::sleep(full.mul_f64(rng.f64() * 0.8));
        mid_run += child.try_wait().unwrap().is_none() as usize;
        let _ = child.kill();
        let _ = child.wait();
        let s: serde_json::Value = serde_json::from_slice(&std::fs::read(&side).unwrap()).unwrap();
        let want = s["matrix_fnv1a64"].as_str().expect("the sidecar carries its matrix's checksum");
        if Checksum::of_file(&out).unwrap() != want {
            parted += 1;
            // Both readers of sidecars refuse the pair.
            let merge = run(Command::new(bin("elastic")).arg("merge").arg("-o").arg(dir.join("m.csv")).arg(&out));
            assert_eq!(merge.status.code(), Some(2), "{}", stderr_of(&merge));
            assert!(stderr_of(&merge).contains("describes another matrix"), "{}", stderr_of(&merge));
        }
    }
    // The window between the two renames is short; the unit test of
    // elastic's write_matrix_then injects a failure right there.
    eprintln!("{mid_run} of 10 kills struck a running elastic, {parted} parted a sidecar from its matrix");
    assert!(mid_run >= 3, "only {mid_run} kills struck a running elastic");
    run_ok(&mut elastic("elastic"));
    let mut left: Vec<String> =
        std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    left.sort();
    assert_eq!(left, ["dist-body.csv", "dist-body.csv.params.json"], "temporaries of killed runs stay");
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(&side).unwrap()).unwrap();
    assert_eq!(s["matrix_fnv1a64"].as_str().unwrap(), Checksum::of_file(&out).unwrap());
}

/// Runs a command that must end within 20 s (a FIFO must not hang it).
fn run_bounded(cmd: &mut Command) -> std::process::Output {
    let mut child = cmd.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    let t = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t.elapsed() > Duration::from_secs(20) {
            let _ = child.kill();
            panic!("{cmd:?} hangs");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

#[test]
fn devices_fifos_and_absurd_inputs_are_refused_at_the_first_stage_that_sees_them() {
    let r = robot();
    let dir = clean_dir(&r.out.with_file_name("refused"));
    let refused = |o: std::process::Output, want: &str| {
        assert_refused(&o, "", want);
    };
    // /dev/zero as motions, directly and through an index.json.
    if Path::new("/dev/zero").exists() {
        refused(
            run_bounded(Command::new(bin("keyframe")).args(["-o"]).arg(dir.join("k.jsonl")).arg("/dev/zero")),
            "/dev/zero: not a regular file",
        );
        let mut idx = read_json(&r.out.join("index.json"));
        idx["settings"]["motions"] = "/dev/zero".into();
        let bad_index = dir.join("index.json");
        std::fs::write(&bad_index, idx.to_string()).unwrap();
        refused(
            run_bounded(Command::new(bin("retrieve")).args(["query", "--id", "x", "--index"]).arg(&bad_index)),
            "/dev/zero: not a regular file",
        );
    }
    #[cfg(unix)]
    {
        let fifo = dir.join("dist.csv");
        if Command::new("mkfifo").arg(&fifo).status().is_ok_and(|s| s.success()) {
            refused(
                run_bounded(Command::new(bin("nncluster")).arg("-o").arg(dir.join("c.json")).arg(&fifo)),
                "dist.csv: not a regular file",
            );
            // A side input read whole, as every input is: it hung here.
            let mut eval = Command::new(bin("retrieve"));
            eval.args(["eval", "--index"])
                .arg(r.out.join("index.json"))
                .arg("--build-time")
                .arg(&fifo)
                .arg("-o")
                .arg(dir.join("metrics.json"));
            refused(run_bounded(&mut eval), "dist.csv: not a regular file");
            // The motions of an index that records their lines, a FIFO now:
            // refused before a line is read at its offset.
            let mut idx = read_json(&r.out.join("index.json"));
            assert!(idx["lines"]["motions"]["spans"].is_array(), "indextree records the lines");
            idx["settings"]["motions"] = fifo.to_str().unwrap().into();
            let fifo_index = dir.join("fifo-index.json");
            std::fs::write(&fifo_index, idx.to_string()).unwrap();
            let query =
                run_bounded(Command::new(bin("retrieve")).args(["query", "--id", "x", "--index"]).arg(&fifo_index));
            refused(query, "dist.csv: not a regular file");
        }
    }
    // A motion whose features overflow the matchers (a MOTION value of
    // 1e30): refused by every later stage too, where elastic panicked and
    // retrieve answered `inf`.
    let motions = std::fs::read_to_string(r.out.join("motions.jsonl")).unwrap();
    let mut m: serde_json::Value = serde_json::from_str(motions.lines().next().unwrap()).unwrap();
    m["features"]["L1"][1][0] = 1e30.into();
    let huge = dir.join("huge.jsonl");
    std::fs::write(&huge, format!("{m}\n")).unwrap();
    refused(run(Command::new(bin("keyframe")).arg("-o").arg(dir.join("k.jsonl")).arg(&huge)), "huge.jsonl:1:");
    let q = Command::new(bin("retrieve"))
        .args(["query", "--index"])
        .arg(r.out.join("index.json"))
        .arg("--motion")
        .arg(&huge)
        .output()
        .unwrap();
    refused(q, "holds 1e30");
    // Frame Time: 1e-308 stops at mocap-parse.
    let text = std::fs::read_to_string(first_clip(&r.lib)).unwrap();
    let line = text.lines().position(|l| l.starts_with("Frame Time")).unwrap() + 1;
    let fast: Vec<String> = text
        .lines()
        .map(|l| if l.starts_with("Frame Time") { "Frame Time: 1e-308".into() } else { l.into() })
        .collect();
    let bvh = dir.join("fast.bvh");
    std::fs::write(&bvh, fast.join("\n")).unwrap();
    refused(
        run(Command::new(bin("mocap-parse")).arg("--mapping").arg(&r.map).arg("-o").arg(dir.join("m.jsonl")).arg(&bvh)),
        &format!("fast.bvh:{line}: frame time 1e-308 s"),
    );
    // mocap-synth writes a folder: `-o -` is refused, not a folder named `-`.
    let o = run(Command::new(bin("mocap-synth")).args(["-o", "-"]).current_dir(&dir));
    refused(o, "cannot be - (stdout)");
    assert!(!dir.join("-").exists());
}

/// A path through a file (`motions.jsonl/x`: "not a directory") names an
/// input no one could read, as a missing file does: the user's to fix
/// (exit 2, naming the path), not a runtime failure, at every stage.
#[test]
fn an_input_path_that_cannot_be_opened_is_bad_input_at_every_stage() {
    let r = robot();
    let dir = clean_dir(&r.out.with_file_name("unopenable"));
    let o = |f: &str| r.out.join(f).to_str().unwrap().to_string();
    let (motions, keyframes, index) = (o("motions.jsonl"), o("keyframes.jsonl"), o("index.json"));
    let through = format!("{motions}/x");
    let out = dir.join("out").to_str().unwrap().to_string();
    let cases: Vec<(&str, Vec<&str>)> = vec![
        ("mocap-parse", vec!["-o", &out, &through]),
        ("keyframe", vec!["-o", &out, &through]),
        ("elastic", vec!["matrix", "--level", "body", "--motions", &through, "--keyframes", &keyframes, "-o", &out]),
        ("nncluster", vec!["-o", &out, &through]),
        ("indextree", vec!["build", "--motions", &motions, "--keyframes", &keyframes, "--body", &through, "-o", &out]),
        ("indextree", vec!["show", &through]),
        ("retrieve", vec!["query", "--index", &index, "--motion", &through]),
        ("retrieve", vec!["eval", "--index", &index, "--build-time", &through, "-o", &out]),
        ("tune", vec!["-o", &out, &through]),
    ];
    for (stage, args) in cases {
        let got = run(Command::new(bin(stage)).args(&args));
        let err = stderr_of(&got);
        assert_eq!(got.status.code(), Some(2), "{stage} {args:?}: {err}");
        assert!(err.contains(&format!("{through}: Not a directory")), "{stage} {args:?}: {err}");
    }
    assert!(std::fs::read_dir(&dir).unwrap().next().is_none(), "nothing written");
}

/// Params files and the matrices of `--dist-dir` are inputs like any
/// other: an output naming one is refused (exit 2) and the file is left
/// as it was, at every stage that reads them.
#[test]
fn an_output_naming_a_params_file_or_a_matrix_is_refused() {
    let r = robot();
    let dir = clean_dir(&r.out.with_file_name("params-outputs"));
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let params = dir.join("params.json");
    run_ok(
        Command::new(bin("tune"))
            .args(["--folds", "2", "--rho", "1", "--labels"])
            .arg(r.lib.join("labels.csv"))
            .arg("-o")
            .arg(&params)
            .arg(r.out.join("motions.jsonl")),
    );
    let keyframes = dir.join("keyframes.jsonl");
    std::fs::copy(r.out.join("keyframes.jsonl"), &keyframes).unwrap();
    let matrices = dir.join("matrices");
    std::fs::create_dir(&matrices).unwrap();
    for e in std::fs::read_dir(&r.out).unwrap() {
        let p = e.unwrap().path();
        if p.file_name().unwrap().to_str().unwrap().starts_with("dist-") {
            std::fs::copy(&p, matrices.join(p.file_name().unwrap())).unwrap();
        }
    }
    let sidecar = dir.join("dist-body.csv.params.json");
    std::fs::copy(r.out.join("dist-body.csv.params.json"), &sidecar).unwrap();
    let (p, kf, sc, m) = (s(&params), s(&keyframes), s(&sidecar), s(&matrices));
    let (motions, index) = (s(&r.out.join("motions.jsonl")), s(&r.out.join("index.json")));
    // The one matrix the default (bounded) tree reads.
    let body = s(&matrices.join("dist-body.csv"));
    let matrix_beside_sidecar = s(&dir.join("dist-body.csv"));
    let id = first_clip(&r.lib).file_name().unwrap().to_str().unwrap().to_string();
    let lib = ["--motions", &motions, "--keyframes", &kf];
    let body_params = format!("body={sc}");
    let cases: Vec<(&str, Vec<&str>, &str)> = vec![
        ("keyframe", vec!["--params", &p, "-o", &p, &motions], &p),
        ("keyframe", vec!["--params-from", &kf, "-o", &kf, &motions], &kf),
        ("elastic", [&["matrix", "--level", "body", "--params", &p][..], &lib, &["-o", &p]].concat(), &p),
        // The sidecar written beside the matrix is the params file read.
        (
            "elastic",
            [&["matrix", "--level", "body", "--params", &sc][..], &lib, &["-o", &matrix_beside_sidecar]].concat(),
            &sc,
        ),
        (
            "elastic",
            [&["query", "--level", "body", "--params", &p, "--query-id", &id][..], &lib, &["-o", &p]].concat(),
            &p,
        ),
        ("indextree", [&["build", "--dist-dir", &m][..], &lib, &["-o", &body]].concat(), &body),
        ("indextree", [&["build", "--params", &p][..], &lib, &["-o", &p]].concat(), &p),
        ("indextree", [&["build", "--params", &body_params][..], &lib, &["-o", &sc]].concat(), &sc),
        ("retrieve", vec!["query", "--params", &p, "--index", &index, "--id", &id, "-o", &p], &p),
        ("retrieve", vec!["eval", "--params", &p, "--index", &index, "--pr-csv", &p, "-o", "-"], &p),
    ];
    // Every case is run and the failures reported together.
    let mut failed = Vec::new();
    for (stage, args, input) in cases {
        let before = std::fs::read(input).unwrap();
        let got = run(Command::new(bin(stage)).args(&args));
        let err = stderr_of(&got);
        if got.status.code() != Some(2) || !err.contains("the output is also an input") {
            failed.push(format!("{stage} {args:?}: {} {err}", got.status));
        }
        if std::fs::read(input).unwrap() != before {
            failed.push(format!("{stage} {args:?} replaced {input}"));
            std::fs::write(input, before).unwrap();
        }
    }
    assert!(failed.is_empty(), "{}", failed.join("\n"));
}

/// A string from a file that a message quotes (a file name in labels.csv,
/// a motion id) is clipped to its first 200 characters and its length: a
/// 30 MB name does not become a 30 MB warning or error.
#[test]
fn long_strings_from_files_are_clipped_in_messages() {
    let r = robot();
    let dir = clean_dir(&r.out.with_file_name("clipped"));
    let clipped = |o: &std::process::Output, len: usize| {
        let err = stderr_of(o);
        assert!(err.len() < 2000, "{} bytes of stderr: {}…", err.len(), &err[..300.min(err.len())]);
        assert!(err.contains(&format!("{}… ({len} bytes)", "a".repeat(190))), "{err}");
    };
    let name = format!("{}.bvh", "a".repeat(30_000_000));
    let labels = dir.join("labels.csv");
    let mut text = std::fs::read_to_string(r.lib.join("labels.csv")).unwrap();
    text.push_str(&format!("{name},walk,normal\n"));
    std::fs::write(&labels, text).unwrap();
    let parse = run_ok(
        Command::new(bin("mocap-parse"))
            .arg("--mapping")
            .arg(&r.map)
            .arg("--labels")
            .arg(&labels)
            .arg("-o")
            .arg(dir.join("m.jsonl"))
            .arg(first_clip(&r.lib)),
    );
    clipped(&parse, name.len());
    assert!(stderr_of(&parse).contains("labelled file(s) not among the inputs"), "{}", stderr_of(&parse));

    // A motion with a 1 MB id and no frames, refused by every stage that reads it.
    let line = std::fs::read_to_string(r.out.join("motions.jsonl")).unwrap().lines().next().unwrap().to_string();
    let mut m: serde_json::Value = serde_json::from_str(&line).unwrap();
    let id = "a".repeat(1 << 20);
    m["id"] = id.clone().into();
    m["frames"] = 0.into();
    let motions = dir.join("motions.jsonl");
    std::fs::write(&motions, format!("{m}\n")).unwrap();
    let out = dir.join("out");
    let cases: Vec<(&str, Vec<&std::ffi::OsStr>)> = vec![
        ("keyframe", vec!["-o".as_ref(), out.as_os_str(), motions.as_os_str()]),
        (
            "elastic",
            vec![
                "matrix".as_ref(),
                "--level".as_ref(),
                "body".as_ref(),
                "--all-frames".as_ref(),
                "--motions".as_ref(),
                motions.as_os_str(),
                "-o".as_ref(),
                out.as_os_str(),
            ],
        ),
        ("tune", vec!["-o".as_ref(), out.as_os_str(), motions.as_os_str()]),
    ];
    for (stage, args) in cases {
        let o = run(Command::new(bin(stage)).args(&args));
        assert_eq!(o.status.code(), Some(2), "{stage}: {}", &stderr_of(&o)[..300.min(stderr_of(&o).len())]);
        clipped(&o, id.len());
    }
}

/// A motions.jsonl naming one motion twice: refused by every stage that
/// reads it, naming the line and the line of the first, where `retrieve`
/// (an index over it) and `retrieve find` (a library of takes) used to
/// keep the last copy without a word.
#[test]
fn a_repeated_motion_id_is_refused_naming_both_lines() {
    let r = robot();
    let dir = clean_dir(&r.out.with_file_name("repeated"));
    for f in ["index.json", "keyframes.jsonl"] {
        std::fs::copy(r.out.join(f), dir.join(f)).unwrap();
    }
    let text = std::fs::read_to_string(r.out.join("motions.jsonl")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let motions = dir.join("motions.jsonl");
    std::fs::write(&motions, format!("{text}{}\n", lines[0])).unwrap();
    let want = format!("motions.jsonl:{}: motion '", lines.len() + 1);
    let id = serde_json::from_str::<serde_json::Value>(lines[1]).unwrap()["id"].as_str().unwrap().to_string();
    let (index, keyframes) = (dir.join("index.json"), dir.join("keyframes.jsonl"));
    let out = dir.join("out");
    let cases: Vec<(&str, Vec<&std::ffi::OsStr>)> = vec![
        ("retrieve", vec!["query".as_ref(), "--index".as_ref(), index.as_os_str(), "--id".as_ref(), id.as_ref()]),
        ("retrieve", vec!["find".as_ref(), "--motions".as_ref(), motions.as_os_str(), "--id".as_ref(), id.as_ref()]),
        (
            "indextree",
            vec![
                "build".as_ref(),
                "--motions".as_ref(),
                motions.as_os_str(),
                "--keyframes".as_ref(),
                keyframes.as_os_str(),
                "-o".as_ref(),
                out.as_os_str(),
            ],
        ),
        ("tune", vec!["-o".as_ref(), out.as_os_str(), motions.as_os_str()]),
    ];
    for (stage, args) in cases {
        let o = run(Command::new(bin(stage)).args(&args));
        let err = assert_refused(&o, &format!("{stage} {:?}", args.first()), &want);
        assert!(err.contains("appears twice (first on line 1)"), "{stage}: {err}");
        assert!(o.stdout.is_empty() && !out.exists(), "{stage}: no output");
    }
}

/// An index.json edited by hand into something that is not a tree: nodes
/// shared by two parents (a descent then visits each node once per path,
/// 2^40 here: every query, `eval`, `render` and `show` hung), a root at
/// depth 10^18 (`show` indents by it: an allocation of 2·10^18 bytes
/// aborted), or a density exponent that sends the radii's powers out of the
/// f64 range (NaN distances: `eval` of the 80-clip synthetic library
/// panicked on its own consistency check).
/// Each is refused when the index is read, exit 2 naming the file.
#[test]
fn an_index_that_is_not_a_tree_or_whose_density_overflows_is_refused() {
    let r = robot();
    let dir = clean_dir(&r.out.with_file_name("not-a-tree"));
    for f in ["motions.jsonl", "keyframes.jsonl"] {
        std::fs::copy(r.out.join(f), dir.join(f)).unwrap();
    }
    let good = read_json(&r.out.join("index.json"));
    let n = good["ids"].as_array().unwrap().len();
    let all: Vec<usize> = (0..n).collect();
    // 40 layers of two nodes, each node a child of both nodes above it,
    // depths consistent; the last layer two leaves splitting the motions.
    let mut nodes = vec![serde_json::json!({"depth": 0, "level": "body", "members": all, "children": [1, 2],
        "samples": [], "path": "0"})];
    let layers = 40;
    for layer in 1..=layers {
        for k in 0..2 {
            let id = 2 * layer - 1 + k;
            let leaf = layer == layers;
            let members: Vec<usize> =
                if leaf { all.iter().copied().filter(|m| m % 2 == k).collect() } else { all.clone() };
            nodes.push(serde_json::json!({"depth": layer, "level": if leaf { None } else { Some("body") },
                "members": members, "children": if leaf { vec![] } else { vec![id + 2 - k, id + 3 - k] },
                "samples": [], "path": format!("{id}")}));
        }
    }
    let mut dag = good.clone();
    dag["nodes"] = nodes.into();
    dag["settings"]["fanout"] = 0.into();
    dag["settings"].as_object_mut().unwrap().remove("brute_force");
    let mut deep = good.clone();
    deep["nodes"][0]["depth"] = 1_000_000_000_000_000_000u64.into();
    let mut steep = good.clone();
    steep["density"]["exponent"] = 1e308.into();
    let cases = [(dag, "is a child of both node"), (deep, "the root has depth"), (steep, "density: k")];
    let id = first_clip(&r.lib).file_name().unwrap().to_str().unwrap().to_string();
    for (k, (index, want)) in cases.into_iter().enumerate() {
        let path = dir.join(format!("index-{k}.json"));
        std::fs::write(&path, index.to_string()).unwrap();
        let p = path.to_str().unwrap();
        let runs: [&[&str]; 4] = [
            &["indextree", "show", p],
            &["retrieve", "query", "--index", p, "--id", &id],
            &["retrieve", "eval", "--index", p, "-o", "-"],
            &["retrieve", "render", "--index", p, "--id", &id, "-o", "-"],
        ];
        for args in runs {
            let o = run_bounded(Command::new(bin(args[0])).args(&args[1..]));
            let err = assert_refused(&o, &format!("{args:?}"), want);
            assert!(err.contains(&format!("{p}: ")), "{args:?}: {err}");
            assert!(o.stdout.is_empty(), "{args:?}: no output");
        }
    }
}

/// `-j 100000`: every thread was started, and on a 2-core machine the
/// run crawled for minutes (a hang to its user). Refused instead, exit 2,
/// by every binary with `-j`.
#[test]
fn a_thread_count_beyond_any_machine_is_refused() {
    let r = robot();
    let dir = clean_dir(&r.out.with_file_name("threads"));
    let (motions, out) = (r.out.join("motions.jsonl"), dir.join("out"));
    let mut parse = Command::new(bin("mocap-parse"));
    parse.args(["-j", "100000", "--mapping"]).arg(&r.map).arg("-o").arg(&out).arg(&r.lib);
    let mut elastic = Command::new(bin("elastic"));
    elastic.args(["matrix", "-j", "100000", "--level", "body", "--all-frames", "--motions"]).arg(&motions);
    elastic.arg("-o").arg(&out);
    let mut tune = Command::new(bin("tune"));
    tune.args(["-j", "100000", "--folds", "2", "--rho", "1", "-o"]).arg(&out).arg(&motions);
    for cmd in [&mut parse, &mut elastic, &mut tune] {
        let o = run_bounded(cmd);
        assert_refused(&o, &format!("{cmd:?}"), "at most 1024 threads, got 100000");
        assert!(!out.exists(), "{cmd:?}: no output");
    }
    // Without -j, rayon reads RAYON_NUM_THREADS itself: bounded alike.
    let mut keyframe = Command::new(bin("keyframe"));
    keyframe.arg(&motions).arg("-o").arg(&out);
    let mut parse = Command::new(bin("mocap-parse"));
    parse.arg("--mapping").arg(&r.map).arg("-o").arg(&out).arg(&r.lib);
    for cmd in [&mut keyframe, &mut parse] {
        let o = run_bounded(cmd.env("RAYON_NUM_THREADS", "100000"));
        assert_refused(&o, &format!("{cmd:?}"), "RAYON_NUM_THREADS=100000: at most 1024 threads");
        assert!(!out.exists(), "{cmd:?}: no output");
    }
    // `-j N` overrides the variable; `-j 0` is the default (all cores, or
    // the variable), in every binary alike (elastic once refused 0 and tune
    // read it as 1).
    for (j, env) in [("2", "100000"), ("0", "2")] {
        let mut elastic = Command::new(bin("elastic"));
        elastic.args(["matrix", "-j", j, "--level", "body", "--all-frames", "--motions"]).arg(&motions);
        let o = run_bounded(elastic.arg("-o").arg(&out).env("RAYON_NUM_THREADS", env));
        assert!(o.status.success() && out.exists(), "-j {j}: {}", String::from_utf8_lossy(&o.stderr));
        std::fs::remove_file(&out).unwrap();
    }
}

/// A labels.csv listing one file twice with two styles: `tune` put the clip
/// in the fold of the last row without a word, where mocap-parse refuses
/// the same file. Refused alike, exit 2 naming both lines.
#[test]
fn tune_refuses_a_labels_csv_that_lists_a_file_twice() {
    let r = robot();
    let dir = clean_dir(&r.out.with_file_name("tune-labels"));
    let text = std::fs::read_to_string(r.lib.join("labels.csv")).unwrap();
    let first = text.lines().nth(1).unwrap();
    let (file, _) = first.split_once(',').unwrap();
    let labels = dir.join("labels.csv");
    std::fs::write(&labels, format!("{text}{file},walk,another-style\n")).unwrap();
    let out = dir.join("params.json");
    let o = run(Command::new(bin("tune"))
        .args(["--folds", "2", "--rho", "1", "--group-by", "style", "--labels"])
        .arg(&labels)
        .arg("-o")
        .arg(&out)
        .arg(r.out.join("motions.jsonl")));
    let line = text.lines().count() + 1;
    assert_refused(&o, "tune", &format!("labels.csv:{line}: '{file}' is listed twice (first at line 2)"));
    assert!(!out.exists());
}

/// Two symlinks pointing at each other (ELOOP) name an input no one could
/// read, like a missing file: bad input (exit 2) at every stage, where it
/// was a runtime failure (exit 1).
#[cfg(unix)]
#[test]
fn a_symlink_loop_is_bad_input() {
    let r = robot();
    let dir = clean_dir(&r.out.with_file_name("symlink-loop"));
    let (a, b) = (dir.join("a.jsonl"), dir.join("b.jsonl"));
    std::os::unix::fs::symlink(&b, &a).unwrap();
    std::os::unix::fs::symlink(&a, &b).unwrap();
    let lp = dir.join("loop.bvh");
    std::os::unix::fs::symlink(&lp, &lp).unwrap();
    let out = dir.join("out").to_str().unwrap().to_string();
    let (a, lp) = (a.to_str().unwrap(), lp.to_str().unwrap());
    let index = r.out.join("index.json");
    let cases: Vec<(&str, Vec<&str>)> = vec![
        ("mocap-parse", vec!["-o", &out, lp]),
        ("keyframe", vec!["-o", &out, a]),
        ("nncluster", vec!["-o", &out, a]),
        ("indextree", vec!["show", a]),
        ("retrieve", vec!["query", "--index", index.to_str().unwrap(), lp]),
        ("tune", vec!["-o", &out, a]),
    ];
    for (stage, args) in cases {
        let o = run(Command::new(bin(stage)).args(&args));
        assert_refused(&o, &format!("{stage} {args:?}"), "symbolic links");
        assert!(!Path::new(&out).exists(), "{stage}: no output");
    }
}

/// A build time that is no number of seconds (`nan`, `inf`, `-5`), in a
/// `--build-time` file or as `--build-s`: `retrieve eval` wrote it as
/// `"build_s": null` or a negative time without a word. Refused, exit 2.
#[test]
fn a_build_time_that_is_not_a_duration_is_refused() {
    let r = robot();
    let dir = clean_dir(&r.out.with_file_name("build-time"));
    let out = dir.join("metrics.json");
    let eval = |extra: &[&std::ffi::OsStr]| {
        let mut c = Command::new(bin("retrieve"));
        c.args(["eval", "--index"]).arg(r.out.join("index.json")).args(extra).arg("-o").arg(&out);
        run(&mut c)
    };
    let file = dir.join("build_s.txt");
    for bad in ["nan", "inf", "-5"] {
        std::fs::write(&file, format!("{bad}\n")).unwrap();
        let o = eval(&["--build-time".as_ref(), file.as_os_str()]);
        assert_refused(&o, bad, &format!("build_s.txt:1: expected a number of seconds ≥ 0, got '{bad}'"));
        let o = eval(&[format!("--build-s={bad}").as_ref()]);
        assert_refused(&o, &format!("--build-s {bad}"), "--build-s must be a number of seconds ≥ 0");
        assert!(!out.exists(), "{bad}: no metrics.json");
    }
}

/// `--top 0` asks for no results: refused by every subcommand that takes
/// it, before any file is read (query, eval, render and find-merge read it
/// as 1; find refused it).
#[test]
fn a_top_of_zero_is_refused_by_every_subcommand() {
    let runs: [&[&str]; 5] = [
        &["query", "--index", "none.json", "--top", "0", "none.bvh"],
        &["eval", "--index", "none.json", "--top", "0"],
        &["render", "--index", "none.json", "--top", "0", "none.bvh"],
        &["find", "--motions", "none.jsonl", "--id", "x", "--top", "0"],
        &["find-merge", "--top", "0", "none.jsonl"],
    ];
    for args in runs {
        let o = run_bounded(Command::new(bin("retrieve")).args(args));
        assert_refused(&o, &format!("{args:?}"), "'--top <TOP>': at least 1, got 0");
        assert!(o.stdout.is_empty(), "{args:?}");
    }
}
