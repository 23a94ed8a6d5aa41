//! The `mocap-parse` binary: folders in sorted order, labels, thread-count
//! independent bytes, stdout, the positions mode, mapping files and the
//! errors users meet (exit 2, file and line, no output file left).
//! Runs on small BVH files written here, and on the real data when
//! $MOCAP_DATA is set.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_mocap-parse");

fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A CMU-BVH-like skeleton, DFS order: (name, parent, offset in cm).
fn skeleton(rename: &[(&str, &str)], drop: &[&str]) -> Vec<(String, Option<usize>, [f64; 3])> {
    let raw: &[(&str, Option<&str>, [f64; 3])] = &[
        ("Hips", None, [0.0, 95.0, 0.0]),
        ("LeftUpLeg", Some("Hips"), [10.0, -5.0, 0.0]),
        ("LeftLeg", Some("LeftUpLeg"), [0.0, -45.0, 0.0]),
        ("LeftFoot", Some("LeftLeg"), [0.0, -42.0, 0.0]),
        ("RightUpLeg", Some("Hips"), [-10.0, -5.0, 0.0]),
        ("RightLeg", Some("RightUpLeg"), [0.0, -45.0, 0.0]),
        ("RightFoot", Some("RightLeg"), [0.0, -42.0, 0.0]),
        ("Spine", Some("Hips"), [0.0, 10.0, 0.0]),
        ("Spine1", Some("Spine"), [0.0, 25.0, 0.0]),
        ("Neck", Some("Spine1"), [0.0, 20.0, 0.0]),
        ("Head", Some("Neck"), [0.0, 10.0, 0.0]),
        ("LeftShoulder", Some("Spine1"), [5.0, 17.0, 0.0]),
        ("LeftArm", Some("LeftShoulder"), [12.0, 0.0, 0.0]),
        ("LeftForeArm", Some("LeftArm"), [28.0, 0.0, 0.0]),
        ("LeftHand", Some("LeftForeArm"), [25.0, 0.0, 0.0]),
        ("RightShoulder", Some("Spine1"), [-5.0, 17.0, 0.0]),
        ("RightArm", Some("RightShoulder"), [-12.0, 0.0, 0.0]),
        ("RightForeArm", Some("RightArm"), [-28.0, 0.0, 0.0]),
        ("RightHand", Some("RightForeArm"), [-25.0, 0.0, 0.0]),
    ];
    let name = |n: &str| rename.iter().find(|(a, _)| *a == n).map_or(n.to_string(), |(_, b)| b.to_string());
    let kept: Vec<_> = raw.iter().filter(|(n, _, _)| !drop.iter().any(|d| n.starts_with(d))).collect();
    kept.iter()
        .map(|(n, p, o)| {
            let parent = p.map(|p| kept.iter().position(|(k, _, _)| *k == p).expect("parent kept"));
            (name(n), parent, *o)
        })
        .collect()
}

/// Writes a walking-like BVH clip: the root moves along `dir` (unit, in the
/// ground plane) facing it; every joint swings.
fn write_bvh(path: &Path, skel: &[(String, Option<usize>, [f64; 3])], frames: usize, dir: f64) {
    fn joint(out: &mut String, skel: &[(String, Option<usize>, [f64; 3])], j: usize, depth: usize) {
        let pad = "  ".repeat(depth);
        let (name, parent, o) = &skel[j];
        let kind = if parent.is_none() { "ROOT" } else { "JOINT" };
        let _ = writeln!(out, "{pad}{kind} {name}\n{pad}{{\n{pad}  OFFSET {} {} {}", o[0], o[1], o[2]);
        if parent.is_none() {
            let _ = writeln!(out, "{pad}  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation");
        } else {
            let _ = writeln!(out, "{pad}  CHANNELS 3 Zrotation Xrotation Yrotation");
        }
        let kids: Vec<usize> = (0..skel.len()).filter(|&k| skel[k].1 == Some(j)).collect();
        if kids.is_empty() {
            let _ = writeln!(out, "{pad}  End Site\n{pad}  {{\n{pad}    OFFSET 0 -5 5\n{pad}  }}");
        }
        for k in kids {
            joint(out, skel, k, depth + 1);
        }
        let _ = writeln!(out, "{pad}}}");
    }
    let mut out = String::from("HIERARCHY\n");
    joint(&mut out, skel, 0, 0);
    let _ = writeln!(out, "MOTION\nFrames: {frames}\nFrame Time: 0.0333333");
    let yaw = dir.to_degrees();
    for f in 0..frames {
        let t = f as f64 / 30.0;
        let (x, z) = (dir.sin() * 130.0 * t, dir.cos() * 130.0 * t);
        let _ = write!(out, "{x:.5} 95 {z:.5} 0 0 {yaw:.5}");
        for j in 1..skel.len() {
            let ph = t * 6.0 + j as f64;
            let _ = write!(out, " {:.4} {:.4} {:.4}", 5.0 * ph.sin(), 20.0 * ph.cos(), 3.0 * ph.sin());
        }
        out.push('\n');
    }
    std::fs::write(path, out).unwrap();
}

fn library() -> (tempfile::TempDir, PathBuf) {
    let d = tempfile::tempdir().unwrap();
    let lib = d.path().join("lib");
    std::fs::create_dir_all(lib.join("sub")).unwrap();
    let s = skeleton(&[], &[]);
    write_bvh(&lib.join("b_walk.bvh"), &s, 40, 0.3);
    write_bvh(&lib.join("a_walk.bvh"), &s, 30, 2.0);
    write_bvh(&lib.join("sub/c_walk.BVH"), &s, 25, -1.0);
    std::fs::write(lib.join("notes.txt"), "not mocap").unwrap();
    (d, lib)
}

fn lines(path: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(path).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

use motion_model::testdata::file_names as only_file;

#[test]
fn folders_in_sorted_order_with_labels_and_warnings() {
    let (d, lib) = library();
    let labels = d.path().join("labels.csv");
    std::fs::write(&labels, "file,label,style\nb_walk.bvh,walk,x\na_walk.bvh,walk-fast,y\nghost.bvh,run,z\n").unwrap();
    let out = d.path().join("motions.jsonl");
    let o = run(&["--labels", labels.to_str().unwrap(), "-o", out.to_str().unwrap(), lib.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let ms = lines(&out);
    let ids: Vec<&str> = ms.iter().map(|m| m["id"].as_str().unwrap()).collect();
    assert_eq!(ids, ["a_walk.bvh", "b_walk.bvh", "c_walk.BVH"]);
    assert_eq!(ms[0]["label"], "walk-fast");
    assert_eq!(ms[1]["label"], "walk");
    assert!(ms[2].get("label").is_none());
    assert_eq!(ms[0]["frames"], 30);
    assert_eq!(ms[0]["features"]["L1"].as_array().unwrap().len(), 30);
    assert_eq!(ms[0]["source"], lib.join("a_walk.bvh").to_str().unwrap());
    assert_eq!(ms[0]["meta"]["skeleton"], "cmu-bvh");
    // Walking 130 cm/s with 87 cm legs, whichever way the clip faces.
    for m in &ms {
        let l1 = m["features"]["L1"].as_array().unwrap();
        let fwd = l1.iter().map(|r| r[2].as_f64().unwrap()).sum::<f64>() / l1.len() as f64;
        assert!((fwd - 130.0 / 87.0).abs() < 0.05, "{}: {fwd}", m["id"]);
    }
    let err = stderr(&o);
    assert!(err.contains("warning") && err.contains("no label for 'c_walk.BVH'"), "{err}");
    assert!(err.contains("1 labelled file(s) not among the inputs (ghost.bvh)"), "{err}");
    // Without --labels there is no label and no warning.
    let o = run(&["-o", out.to_str().unwrap(), lib.join("b_walk.bvh").to_str().unwrap()]);
    assert!(o.status.success() && stderr(&o).is_empty(), "{}", stderr(&o));
    assert!(lines(&out)[0].get("label").is_none());
}

use motion_model::testdata::mocap_data as data_dir;

#[test]
fn output_bytes_do_not_depend_on_threads_or_stdout() {
    let (d, lib) = library();
    let mut inputs = vec![lib.to_str().unwrap().to_string()];
    if let Some(data) = data_dir() {
        for f in ["bvh-zoo", "cmu-asf-amc"] {
            inputs.push(data.join(f).to_str().unwrap().to_string());
        }
    }
    let mut outs = Vec::new();
    for j in ["1", "2"] {
        let out = d.path().join(format!("m{j}.jsonl"));
        let mut args = vec!["-j", j, "-o", out.to_str().unwrap()];
        args.extend(inputs.iter().map(String::as_str));
        let o = run(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        outs.push(std::fs::read(&out).unwrap());
    }
    assert!(!outs[0].is_empty());
    assert!(outs[0] == outs[1], "-j 1 and -j 2 differ");
    let mut args = vec!["-o", "-"];
    args.extend(inputs.iter().map(String::as_str));
    let o = run(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(o.stdout == outs[0], "stdout differs from the file");
}

/// Inputs are parsed a chunk at a time (64 a thread), each chunk written
/// before the next is read, so no library is held whole: a library of
/// several chunks gives the same bytes and the same report for any thread
/// count, and a name repeated across a chunk boundary is still refused.
#[test]
fn a_library_of_many_chunks_is_parsed_alike_for_any_thread_count() {
    let d = tempfile::tempdir().unwrap();
    let lib = d.path().join("lib");
    std::fs::create_dir_all(&lib).unwrap();
    let s = skeleton(&[], &[]);
    for i in 0..150 {
        write_bvh(&lib.join(format!("c{i:03}.bvh")), &s, 10, i as f64 * 0.01);
    }
    let labels = d.path().join("labels.csv");
    let rows: String = (0..150).filter(|i| i % 7 != 0).map(|i| format!("c{i:03}.bvh,walk\n")).collect();
    std::fs::write(&labels, format!("file,label\n{rows}ghost.bvh,run\n")).unwrap();
    let (l, lib_s) = (labels.to_str().unwrap(), lib.to_str().unwrap());
    let mut seen = Vec::new();
    for j in ["1", "2", "3"] {
        let out = d.path().join(format!("m{j}.jsonl"));
        let o = run(&["-j", j, "--labels", l, "-o", out.to_str().unwrap(), lib_s]);
        assert!(o.status.success(), "-j {j}: {}", stderr(&o));
        seen.push((std::fs::read(&out).unwrap(), stderr(&o)));
    }
    assert_eq!(lines(&d.path().join("m1.jsonl")).len(), 150);
    assert!(seen.iter().all(|x| x == &seen[0]), "the thread count changed the output or the report");
    let report = &seen[0].1;
    assert!(report.contains("no label for 'c140.bvh'") && report.contains("(ghost.bvh)"), "{report}");
    assert_eq!(report.matches("no label for").count(), 22, "{report}");
    let other = d.path().join("other");
    std::fs::create_dir(&other).unwrap();
    std::fs::copy(lib.join("c000.bvh"), other.join("c000.bvh")).unwrap();
    let out = d.path().join("dup.jsonl");
    let o = run(&["-j", "1", "-o", out.to_str().unwrap(), lib_s, other.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("other/c000.bvh: same id 'c000.bvh' as"), "{}", stderr(&o));
    assert!(!out.exists(), "nothing written");
    // Even to a pipe: two chunks parsed before a broken last input write
    // nothing to stdout.
    std::fs::write(other.join("c000.bvh"), "HIERARCHY\nbroken\n").unwrap();
    let o = run(&["-j", "1", "-o", "-", lib_s, other.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("other/c000.bvh:2:"), "{}", stderr(&o));
    assert!(o.stdout.is_empty(), "{} bytes on stdout", o.stdout.len());
}

#[test]
fn malformed_input_is_exit_2_with_file_and_line_and_no_output() {
    let (d, lib) = library();
    let bad = lib.join("broken.bvh");
    let text = std::fs::read_to_string(lib.join("a_walk.bvh")).unwrap();
    // A number replaced by text in the third frame row.
    let mut rows: Vec<String> = text.lines().map(String::from).collect();
    let motion = rows.iter().position(|l| l == "MOTION").unwrap();
    let row = motion + 5;
    rows[row] = rows[row].replacen("95", "ninety-five", 1);
    std::fs::write(&bad, rows.join("\n")).unwrap();
    let out_dir = d.path().join("out");
    std::fs::create_dir_all(&out_dir).unwrap();
    let out = out_dir.join("motions.jsonl");
    let o = run(&["-o", out.to_str().unwrap(), lib.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains(&format!("broken.bvh:{}:", row + 1)), "{err}");
    assert!(only_file(&out_dir).is_empty(), "left behind: {:?}", only_file(&out_dir));
    // A missing input is bad usage too.
    let o = run(&["-o", out.to_str().unwrap(), d.path().join("nope.bvh").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("nope.bvh"));
    // A folder without mocap files.
    let o = run(&["-o", out.to_str().unwrap(), out_dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(only_file(&out_dir).is_empty());
}

#[test]
fn unmapped_joints_are_exit_2_and_a_mapping_file_fixes_them() {
    let d = tempfile::tempdir().unwrap();
    let clip = d.path().join("odd.bvh");
    // No right arm at all, and the chest is called "Torso".
    write_bvh(
        &clip,
        &skeleton(&[("Spine1", "Torso")], &["RightShoulder", "RightArm", "RightForeArm", "RightHand"]),
        10,
        0.0,
    );
    let out = d.path().join("m.jsonl");
    let o = run(&["-o", out.to_str().unwrap(), clip.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(err.contains("odd.bvh: cannot map"), "{err}");
    // The chest falls back to `Spine` (cmu-bvh's second choice); the right arm cannot.
    assert!(err.contains("missing RShoulder, RElbow, RWrist;"), "{err}");
    assert!(err.contains("source joints: Hips, LeftUpLeg, LeftLeg, LeftFoot, RightUpLeg"), "{err}");
    assert!(!out.exists());

    let map = d.path().join("map.json");
    std::fs::write(
        &map,
        r#"{"Chest": "Torso", "RShoulder": "LeftArm", "RElbow": "LeftForeArm", "RWrist": "LeftHand"}"#,
    )
    .unwrap();
    let o = run(&["--mapping", map.to_str().unwrap(), "-o", out.to_str().unwrap(), clip.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let m = &lines(&out)[0];
    assert_eq!(m["meta"]["mapping"]["Chest"], "Torso");
    // The joints the file leaves out come from the first table that has them all.
    assert!(m["meta"]["skeleton"].as_str().unwrap().ends_with("+mapping-file"), "{}", m["meta"]["skeleton"]);

    std::fs::write(&map, "{\n  \"Chest\": \"Torso\",\n  \"Belly\": \"Spine\"\n}\n").unwrap();
    let o = run(&["--mapping", map.to_str().unwrap(), "-o", out.to_str().unwrap(), clip.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("map.json:3:") && stderr(&o).contains("Belly"), "{}", stderr(&o));
}

#[test]
fn positions_mode_writes_fk_csv() {
    let (d, lib) = library();
    let out = d.path().join("pos.csv");
    let o = run(&["--positions", "-o", out.to_str().unwrap(), lib.join("a_walk.bvh").to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    let rows: Vec<&str> = text.lines().collect();
    assert_eq!(rows[0], "frame,joint,x,y,z");
    // 19 joints + 5 end sites (feet, head, hands), 30 frames.
    assert_eq!(rows.len(), 1 + 30 * 24);
    assert!(rows[1].starts_with("0,Hips,"), "{}", rows[1]);
    let o = run(&["--positions", "-o", out.to_str().unwrap(), lib.to_str().unwrap(), lib.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn help_explains_every_option_and_bad_usage_is_exit_2() {
    let o = run(&["--help"]);
    assert!(o.status.success());
    let help = String::from_utf8_lossy(&o.stdout);
    for opt in [
        "--output",
        "--labels",
        "--asf",
        "--fps",
        "--up",
        "--mapping",
        "--on-error",
        "--max-input-mib",
        "--jobs",
        "--positions",
        "Examples",
    ] {
        assert!(help.contains(opt), "--help lacks {opt}");
    }
    assert_eq!(run(&["--up", "x", "-o", "-", "a.bvh"]).status.code(), Some(2));
    assert_eq!(run(&["a.bvh"]).status.code(), Some(2));
}

/// Renames for the CMU-like skeleton of [`skeleton`]: (left side, with
/// `{s}`/`{S}` standing for the side letter in lower/upper case).
fn sided(pairs: &[(&str, &str)]) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for (from, to) in pairs {
        if from.contains("{Side}") {
            for (side, s, big) in [("Left", "l", "L"), ("Right", "r", "R")] {
                out.push((from.replace("{Side}", side), to.replace("{s}", s).replace("{S}", big)));
            }
        } else {
            out.push((from.to_string(), to.to_string()));
        }
    }
    out
}

fn renamed(pairs: &[(String, String)], drop: &[&str]) -> Vec<(String, Option<usize>, [f64; 3])> {
    let r: Vec<(&str, &str)> = pairs.iter().map(|(a, b)| (a.as_str(), b.as_str())).collect();
    skeleton(&r, drop)
}

/// Three skeleton families of real exporters, written by hand from the
/// CMU-like skeleton above: iClone / Character Creator, Rigify (deform
/// bones, no hands) and Mixamo; plus a robot no built-in table knows.
fn mixed_folder(dir: &Path) {
    let cc = sided(&[
        ("Hips", "CC_Base_Hip"),
        ("{Side}UpLeg", "CC_Base_{S}_Thigh"),
        ("{Side}Leg", "CC_Base_{S}_Calf"),
        ("{Side}Foot", "CC_Base_{S}_Foot"),
        ("Spine", "CC_Base_Spine01"),
        ("Spine1", "CC_Base_Spine02"),
        ("Neck", "CC_Base_NeckTwist01"),
        ("Head", "CC_Base_Head"),
        ("{Side}Shoulder", "CC_Base_{S}_Clavicle"),
        ("{Side}Arm", "CC_Base_{S}_Upperarm"),
        ("{Side}ForeArm", "CC_Base_{S}_Forearm"),
        ("{Side}Hand", "CC_Base_{S}_Hand"),
    ]);
    let rigify = sided(&[
        ("Hips", "DEF-spine"),
        ("{Side}UpLeg", "DEF-thigh.{S}"),
        ("{Side}Leg", "DEF-shin.{S}"),
        ("{Side}Foot", "DEF-foot.{S}"),
        ("Spine", "DEF-spine.001"),
        ("Spine1", "DEF-spine.003"),
        ("Neck", "DEF-spine.004"),
        ("Head", "DEF-spine.006"),
        ("{Side}Shoulder", "DEF-shoulder.{S}"),
        ("{Side}Arm", "DEF-upper_arm.{S}"),
        ("{Side}ForeArm", "DEF-forearm.{S}"),
    ]);
    let names = ["Hips", "Spine", "Spine1", "Neck", "Head"];
    let sides = ["UpLeg", "Leg", "Foot", "Shoulder", "Arm", "ForeArm", "Hand"];
    let mut mixamo: Vec<(String, String)> = names.iter().map(|n| (n.to_string(), format!("mixamorig:{n}"))).collect();
    mixamo[2].1 = "mixamorig:Spine2".into();
    for side in ["Left", "Right"] {
        mixamo.extend(sides.iter().map(|n| (format!("{side}{n}"), format!("mixamorig:{side}{n}"))));
    }
    let robot: Vec<(String, String)> =
        mixamo.iter().enumerate().map(|(i, (from, _))| (from.clone(), format!("link_{i:02}"))).collect();
    write_bvh(&dir.join("cc_walk.bvh"), &renamed(&cc, &[]), 30, 0.5);
    write_bvh(&dir.join("mixamo_walk.bvh"), &renamed(&mixamo, &[]), 30, -0.5);
    write_bvh(&dir.join("rigify_walk.bvh"), &renamed(&rigify, &["LeftHand", "RightHand"]), 30, 1.0);
    write_bvh(&dir.join("robot_walk.bvh"), &renamed(&robot, &[]), 30, 2.0);
}

#[test]
fn a_folder_of_mixed_skeletons_parses_with_one_command() {
    let d = tempfile::tempdir().unwrap();
    let lib = d.path().join("mixed");
    std::fs::create_dir(&lib).unwrap();
    mixed_folder(&lib);
    let out = d.path().join("out/motions.jsonl");
    let (o_s, lib_s) = (out.to_str().unwrap(), lib.to_str().unwrap());
    // Default: the robot is skipped and reported, the rest written, exit 1.
    let o = run(&["-o", o_s, lib_s]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("skipped 1 of 4 inputs; the other 3 are in"), "{err}");
    assert!(err.contains("robot_walk.bvh: cannot map the skeleton"), "{err}");
    let ms = lines(&out);
    let tables: Vec<&str> = ms.iter().map(|m| m["meta"]["skeleton"].as_str().unwrap()).collect();
    assert_eq!(tables, ["character-creator", "mixamo", "rigify"]);
    // Rigify has no hands: the motion says so, its wrists stand where the
    // forearms end, and their rotations (the paper's L5) are zero.
    let rig = &ms[2];
    assert_eq!(rig["meta"]["missing"], serde_json::json!(["LWrist", "RWrist"]));
    assert_eq!(rig["meta"]["mapping"]["LWrist"], "DEF-forearm.L_End");
    let paper = d.path().join("paper.jsonl");
    let o = run(&["--paper", "-o", paper.to_str().unwrap(), lib.join("rigify_walk.bvh").to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let l5 = lines(&paper)[0]["features"]["L5"].as_array().unwrap().clone();
    assert!(l5.iter().all(|r| r.as_array().unwrap().iter().all(|v| v.as_f64() == Some(0.0))));
    assert!(ms[0]["features"]["L5"][3].as_array().unwrap().iter().any(|v| v.as_f64() != Some(0.0)));
    // The same motion on every skeleton: the hips' features agree (the
    // joints after the dropped hands swing differently: `write_bvh` phases
    // each joint by its index).
    let l2 = |m: &serde_json::Value| -> Vec<f64> {
        m["features"]["L2"][10].as_array().unwrap()[..6].iter().map(|v| v.as_f64().unwrap()).collect()
    };
    for m in &ms[1..] {
        let worst = l2(&ms[0]).iter().zip(l2(m)).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(worst < 1e-6, "{}: L2 differs by {worst}", m["id"]);
    }
    // --on-error skip: the same file, reported as a warning, exit 0.
    let o = run(&["--on-error", "skip", "-o", o_s, lib_s]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("warning: skipped 1 of 4 inputs"), "{}", stderr(&o));
    // --on-error fail: nothing written.
    std::fs::remove_file(&out).unwrap();
    let o = run(&["--on-error", "fail", "-o", o_s, lib_s]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("robot_walk.bvh: cannot map"), "{}", stderr(&o));
    assert!(!out.exists());
    // A mapping file with a table for the robot: every file, exit 0; the
    // other skeletons keep their tables, and the options are recorded.
    let map = d.path().join("skeletons.json");
    let canon = [
        ("Root", 0),
        ("LHip", 5),
        ("RHip", 12),
        ("Chest", 2),
        ("LKnee", 6),
        ("RKnee", 13),
        ("Neck", 3),
        ("LShoulder", 9),
        ("RShoulder", 16),
        ("LAnkle", 7),
        ("RAnkle", 14),
        ("Head", 4),
        ("LElbow", 10),
        ("RElbow", 17),
        ("LWrist", 11),
        ("RWrist", 18),
    ];
    let table: serde_json::Map<String, serde_json::Value> =
        canon.iter().map(|(c, i)| (c.to_string(), format!("link_{i:02}").into())).collect();
    std::fs::write(&map, serde_json::json!({"robot": table, "unused": {"Root": "nobody"}}).to_string()).unwrap();
    let o = run(&["--mapping", map.to_str().unwrap(), "-o", o_s, lib_s]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("mapping-file:unused applied to no input"), "{}", stderr(&o));
    let ms = lines(&out);
    let tables: Vec<&str> = ms.iter().map(|m| m["meta"]["skeleton"].as_str().unwrap()).collect();
    assert_eq!(tables, ["character-creator", "mixamo", "rigify", "mapping-file:robot"]);
    assert_eq!(ms[3]["meta"]["parse"]["mapping"]["robot"]["Chest"], "link_02");
    let worst = l2(&ms[0]).iter().zip(l2(&ms[3])).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(worst < 1e-6, "robot: L2 differs by {worst}");
}

#[test]
fn stdin_is_an_input_and_only_once() {
    let (d, lib) = library();
    let clip = std::fs::read(lib.join("a_walk.bvh")).unwrap();
    let mut child = Command::new(BIN)
        .args(["-o", "-", "-"])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::io::Write::write_all(&mut child.stdin.take().unwrap(), &clip).unwrap();
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let m: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!((m["id"].as_str(), m["frames"].as_u64()), (Some("-"), Some(30)));
    assert!(m.get("source").is_none(), "stdin cannot be parsed again");
    let labels = d.path().join("labels.csv");
    let o = run(&["--labels", "-", "-o", "-", "-"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("only one input can be `-`"), "{}", stderr(&o));
    drop(labels);
}

#[test]
fn piping_into_head_ends_quietly() {
    let (_d, lib) = library();
    // Enough output to fill the pipe: the writer is still writing when the
    // reader goes.
    for k in 0..12 {
        write_bvh(&lib.join(format!("more_{k:02}.bvh")), &skeleton(&[], &[]), 200, k as f64);
    }
    let mut child = Command::new(BIN)
        .args(["-o", "-", lib.to_str().unwrap()])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = String::new();
    std::io::BufRead::read_line(&mut std::io::BufReader::new(child.stdout.take().unwrap()), &mut first).unwrap();
    assert!(first.starts_with('{') && first.contains("\"id\":\"a_walk.bvh\""), "{}", &first[..100]);
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(o.stderr.is_empty(), "{}", stderr(&o));
}

#[test]
fn absurd_numbers_non_regular_files_and_echoed_bytes() {
    let (d, lib) = library();
    let text = std::fs::read_to_string(lib.join("a_walk.bvh")).unwrap();
    let out = d.path().join("o.jsonl");
    let o_s = out.to_str().unwrap();
    let bad = d.path().join("tiny_frame_time.bvh");
    std::fs::write(&bad, text.replace("Frame Time: 0.0333333", "Frame Time: 1e-308")).unwrap();
    let line = text.lines().position(|l| l.starts_with("Frame Time")).unwrap() + 1;
    let o = run(&["-o", o_s, bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains(&format!("tiny_frame_time.bvh:{line}: frame time 1e-308 s")), "{}", stderr(&o));
    // A huge but finite root position: features beyond any recording.
    let mut rows: Vec<String> = text.lines().map(String::from).collect();
    let row = line + 3;
    let mut cells: Vec<&str> = rows[row].split(' ').collect();
    cells[0] = "1e30";
    rows[row] = cells.join(" ");
    let bad = d.path().join("huge.bvh");
    std::fs::write(&bad, rows.join("\n")).unwrap();
    let o = run(&["-o", o_s, bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("huge.bvh: motion 'huge.bvh': L1 frame"), "{}", stderr(&o));
    // A device behind a .bvh name, a FIFO: refused at once, no hang.
    #[cfg(unix)]
    {
        let zero = d.path().join("zero.bvh");
        std::os::unix::fs::symlink("/dev/zero", &zero).unwrap();
        let o = run(&["-o", o_s, zero.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2));
        assert!(stderr(&o).contains("zero.bvh: not a regular file"), "{}", stderr(&o));
        let fifo = d.path().join("f.bvh");
        if Command::new("mkfifo").arg(&fifo).status().is_ok_and(|s| s.success()) {
            let o = run(&["-o", o_s, fifo.to_str().unwrap()]);
            assert_eq!(o.status.code(), Some(2));
            assert!(stderr(&o).contains("f.bvh: not a regular file"), "{}", stderr(&o));
        }
    }
    // Control characters from the file are escaped, not sent to the terminal.
    let bin = d.path().join("passwd.bvh");
    std::fs::write(&bin, "\u{1b}[2Jroot:x:0:0:root:/root:/bin/bash\n").unwrap();
    let o = run(&["-o", o_s, bin.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!o.stderr.contains(&0x1b), "{:?}", stderr(&o));
    assert!(
        stderr(&o).contains("expected HIERARCHY, found '\\u{1b}[2Jroot:x:0:0:root:/root:/bin/bash'"),
        "{}",
        stderr(&o)
    );
    // Over the input limit (raised or lowered by --max-input-mib).
    let o = run(&["--max-input-mib", "0", "-o", o_s, lib.join("a_walk.bvh").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("a_walk.bvh: file larger than the input limit"), "{}", stderr(&o));
    assert!(!out.exists());
}

#[test]
fn two_inputs_of_one_name_are_an_error_and_missing_output_folders_are_made() {
    let (d, lib) = library();
    let other = d.path().join("other");
    std::fs::create_dir(&other).unwrap();
    std::fs::copy(lib.join("a_walk.bvh"), other.join("a_walk.bvh")).unwrap();
    let out = d.path().join("new/folder/m.jsonl");
    let o = run(&["-o", out.to_str().unwrap(), lib.to_str().unwrap(), other.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(err.contains("other/a_walk.bvh: same id 'a_walk.bvh' as") && err.contains("lib/a_walk.bvh"), "{err}");
    assert!(!out.exists());
    let o = run(&["-o", out.to_str().unwrap(), lib.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(lines(&out).len(), 3);
}

#[test]
fn many_channel_less_joints_are_bounded_by_the_input_limit() {
    // 1 001 joints × 100 frames in a few kB, over the 65 536 joint poses
    // one MiB of input limit allows: refused before memory is reserved.
    let d = tempfile::tempdir().unwrap();
    let n = 1000;
    let mut bvh = String::from("HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 1 Zrotation\n");
    for i in 0..n {
        write!(bvh, "JOINT j{i}\n{{\nOFFSET 0 1 0\n").unwrap();
    }
    bvh.push_str(&"}\n".repeat(n + 1));
    bvh.push_str("MOTION\nFrames: 100\nFrame Time: 0.03\n");
    bvh.push_str(&"0\n".repeat(100));
    let path = d.path().join("many.bvh");
    std::fs::write(&path, bvh).unwrap();
    let out = d.path().join("m.jsonl");
    let o = run(&["--max-input-mib", "1", "-o", out.to_str().unwrap(), path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let line = 5 + 3 * n + (n + 1) + 2; // the `Frames:` line
    let want = format!("many.bvh:{line}: 100 frames × 1001 joints is over the limit of 65536 joint poses");
    assert!(stderr(&o).contains(&want) && stderr(&o).contains("--max-input-mib"), "{}", stderr(&o));
    // The same in ASF/AMC: bones without dof, frames of the root alone.
    let mut asf = String::from(
        ":version 1.10\n:name x\n:units\n  mass 1.0\n  length 0.45\n  angle deg\n:root\n  order TX TY TZ RX RY RZ\n  axis XYZ\n  position 0 0 0\n  orientation 0 0 0\n:bonedata\n",
    );
    for i in 0..n {
        write!(
            asf,
            "  begin\n    id {}\n    name b{i}\n    direction 0 1 0\n    length 1\n    axis 0 0 0 XYZ\n  end\n",
            i + 1
        )
        .unwrap();
    }
    let bones: Vec<String> = (0..n).map(|i| format!("b{i}")).collect();
    write!(asf, ":hierarchy\n  begin\n    root {}\n  end\n", bones.join(" ")).unwrap();
    let mut amc = String::from(":FULLY-SPECIFIED\n:DEGREES\n");
    for f in 1..=100 {
        write!(amc, "{f}\nroot 0 0 0 0 0 0\n").unwrap();
    }
    std::fs::write(d.path().join("many.asf"), asf).unwrap();
    std::fs::write(d.path().join("many.amc"), amc).unwrap();
    let (asf, amc) = (d.path().join("many.asf"), d.path().join("many.amc"));
    let o = run(&[
        "--max-input-mib",
        "1",
        "--asf",
        asf.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        amc.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("many.amc:") && stderr(&o).contains("joint poses"), "{}", stderr(&o));
    assert!(!out.exists());
}

#[test]
fn an_output_that_is_an_input_is_refused_and_left_as_it_was() {
    let (_d, lib) = library();
    let clip = lib.join("a_walk.bvh");
    let before = std::fs::read(&clip).unwrap();
    let refused = |args: &[&str]| {
        let o = run(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(&format!("{}: the output is also an input", clip.display())), "{}", stderr(&o));
    };
    refused(&["-o", clip.to_str().unwrap(), clip.to_str().unwrap()]);
    // Found in a folder searched, or read for its positions.
    refused(&["-o", clip.to_str().unwrap(), lib.to_str().unwrap()]);
    refused(&["--positions", "-o", clip.to_str().unwrap(), clip.to_str().unwrap()]);
    assert_eq!(std::fs::read(&clip).unwrap(), before);
}
