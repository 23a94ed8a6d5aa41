//! The binary on malformed input: exit code 2, one message naming the file
//! and line, no panic, and no output file (not even a temporary) left in
//! the output folder — in both the motions mode and the `--positions` mode.

use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_mocap-parse");

const HEAD: &str = "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n\tJOINT Leg\n\t{\n\t\tOFFSET 0 -10 0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 -10 0\n\t\t}\n\t}\n}\n";
const ROW: &str = "0 90 0 1 2 3 4 5 6";
const ASF: &str = ":version 1.10\n:name t\n:units\n  mass 1.0\n  length 0.45\n  angle deg\n:root\n  order TX TY TZ RX RY RZ\n  axis XYZ\n  position 0 0 0\n  orientation 0 0 0\n:bonedata\n  begin\n    id 1\n    name lfemur\n    direction 0 -1 0\n    length 7\n    axis 0 0 20 XYZ\n    dof rx ry rz\n  end\n:hierarchy\n  begin\n    root lfemur\n  end\n";
const AMC: &str = ":FULLY-SPECIFIED\n:DEGREES\n1\nroot 0 0 0 0 0 0\nlfemur 1 2 3\n2\nroot 0 0 0 0 0 0\nlfemur 1 2 3\n";

fn motion(frames: &str, rows: &str) -> String {
    format!("{HEAD}MOTION\nFrames: {frames}\nFrame Time: 0.033333\n{rows}")
}

/// (file name, content, line the message must name). AMC cases use the
/// ASF written beside them.
fn corpus() -> Vec<(&'static str, String, usize)> {
    vec![
        ("empty.bvh", String::new(), 1),
        ("truncated_header.bvh", "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0".into(), 4),
        ("missing_motion.bvh", HEAD.into(), 16),
        (
            "wrong_channel_count.bvh",
            HEAD.replace("CHANNELS 3 Zrotation Xrotation Yrotation", "CHANNELS 4 Zrotation Xrotation Yrotation"),
            9,
        ),
        ("text_in_offset.bvh", HEAD.replace("OFFSET 0 -10 0\n\t\tCHANNELS", "OFFSET 0 ten 0\n\t\tCHANNELS"), 8),
        ("zero_frames.bvh", motion("0", ""), 17),
        ("text_in_row.bvh", motion("2", &format!("{ROW}\n0 90 0 x 2 3 4 5 6\n")), 20),
        ("nan_in_row.bvh", motion("1", "0 90 0 nan 2 3 4 5 6\n"), 19),
        ("inf_in_row.bvh", motion("1", "0 90 0 1 inf 3 4 5 6\n"), 19),
        ("frame_count_mismatch.bvh", motion("3", &format!("{ROW}\n{ROW}\n")), 21),
        ("short_row.bvh", motion("2", &format!("{ROW}\n0 90 0 1 2\n")), 20),
        ("long_row.bvh", motion("1", &format!("{ROW} 1\n")), 19),
        ("unknown_bone.amc", AMC.replace("2\nroot 0 0 0 0 0 0\nlfemur", "2\nroot 0 0 0 0 0 0\nrfemur"), 8),
        ("missing_frame.amc", AMC.replace("\n2\n", "\n4\n"), 6),
        ("zero_frames.amc", ":FULLY-SPECIFIED\n:DEGREES\n".into(), 2),
        ("short_bone_line.amc", AMC.replace("lfemur 1 2 3\n2", "lfemur 1 2\n2"), 5),
    ]
}

fn run(args: &[&std::ffi::OsStr]) -> (i32, String) {
    let out = Command::new(BIN).args(args).output().expect("run mocap-parse");
    (out.status.code().expect("exit code, not a signal"), String::from_utf8_lossy(&out.stderr).into_owned())
}

fn files_in(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
    v.sort();
    v
}

#[test]
fn malformed_files_exit_2_name_the_line_and_leave_no_output() {
    let tmp = tempfile::tempdir().unwrap();
    let out_dir = tmp.path().join("out");
    std::fs::create_dir(&out_dir).unwrap();
    let cases = corpus();
    assert!(cases.len() >= 15);
    for (name, content, line) in cases {
        // Each case in its own folder, so AMC files find the one ASF there.
        let dir = tmp.path().join(name.replace('.', "_"));
        std::fs::create_dir(&dir).unwrap();
        std::fs::write(dir.join("skel.asf"), ASF).unwrap();
        let input = dir.join(name);
        std::fs::write(&input, &content).unwrap();
        let want = format!("{}:{line}: ", input.display());
        for (mode, out_name) in [(None, "motions.jsonl"), (Some("--positions"), "positions.csv")] {
            let out = out_dir.join(out_name);
            let mut args: Vec<&std::ffi::OsStr> = Vec::new();
            if let Some(m) = mode {
                args.push(m.as_ref());
            }
            args.extend([std::ffi::OsStr::new("-o"), out.as_os_str(), input.as_os_str()]);
            let (code, stderr) = run(&args);
            assert_eq!(code, 2, "{name} {mode:?}: {stderr}");
            assert!(stderr.contains(&want), "{name} {mode:?}: expected '{want}' in: {stderr}");
            assert!(!stderr.contains("panicked"), "{name} {mode:?}: {stderr}");
            assert_eq!(stderr.matches("error:").count(), 1, "{name}: one message: {stderr}");
            assert!(files_in(&out_dir).is_empty(), "{name} {mode:?} left {:?}", files_in(&out_dir));
        }
    }
}

/// A small CMU-named, Y-up skeleton that maps onto the 16 canonical
/// joints, standing still for `frames` frames.
fn cmu_like_bvh(frames: usize) -> String {
    // (name, parent, offset); every joint but the root has 3 channels.
    let joints: [(&str, Option<usize>, [f64; 3]); 19] = [
        ("Hips", None, [0.0, 90.0, 0.0]),
        ("LeftUpLeg", Some(0), [9.0, -5.0, 0.0]),
        ("LeftLeg", Some(1), [0.0, -40.0, 0.0]),
        ("LeftFoot", Some(2), [0.0, -40.0, 0.0]),
        ("RightUpLeg", Some(0), [-9.0, -5.0, 0.0]),
        ("RightLeg", Some(4), [0.0, -40.0, 0.0]),
        ("RightFoot", Some(5), [0.0, -40.0, 0.0]),
        ("Spine", Some(0), [0.0, 10.0, 0.0]),
        ("Spine1", Some(7), [0.0, 20.0, 0.0]),
        ("Neck", Some(8), [0.0, 20.0, 0.0]),
        ("Head", Some(9), [0.0, 10.0, 0.0]),
        ("LeftShoulder", Some(8), [5.0, 15.0, 0.0]),
        ("LeftArm", Some(11), [12.0, 0.0, 0.0]),
        ("LeftForeArm", Some(12), [28.0, 0.0, 0.0]),
        ("LeftHand", Some(13), [25.0, 0.0, 0.0]),
        ("RightShoulder", Some(8), [-5.0, 15.0, 0.0]),
        ("RightArm", Some(15), [-12.0, 0.0, 0.0]),
        ("RightForeArm", Some(16), [-28.0, 0.0, 0.0]),
        ("RightHand", Some(17), [-25.0, 0.0, 0.0]),
    ];
    fn emit(j: usize, joints: &[(&str, Option<usize>, [f64; 3])], depth: usize, out: &mut String) {
        let pad = "  ".repeat(depth);
        let (name, parent, o) = joints[j];
        let kw = if parent.is_none() { "ROOT" } else { "JOINT" };
        let ch = if parent.is_none() {
            "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"
        } else {
            "CHANNELS 3 Zrotation Xrotation Yrotation"
        };
        out.push_str(&format!("{pad}{kw} {name}\n{pad}{{\n{pad}  OFFSET {} {} {}\n{pad}  {ch}\n", o[0], o[1], o[2]));
        let kids: Vec<usize> = (0..joints.len()).filter(|&k| joints[k].1 == Some(j)).collect();
        if kids.is_empty() {
            out.push_str(&format!("{pad}  End Site\n{pad}  {{\n{pad}    OFFSET 0 -5 0\n{pad}  }}\n"));
        }
        for k in kids {
            emit(k, joints, depth + 1, out);
        }
        out.push_str(&format!("{pad}}}\n"));
    }
    let mut text = String::from("HIERARCHY\n");
    emit(0, &joints, 0, &mut text);
    let channels = 6 + 3 * 18;

    let mut text = format!("{text}MOTION\nFrames: {frames}\nFrame Time: 0.033333\n");
    for f in 0..frames {
        let mut row = vec!["0".to_string(); channels];
        row[0] = format!("{}", f as f64 * 3.0);
        row[1] = "90".into();
        text.push_str(&row.join(" "));
        text.push('\n');
    }
    text
}

#[test]
fn one_bad_file_in_a_folder_fails_the_whole_run() {
    let tmp = tempfile::tempdir().unwrap();
    let lib = tmp.path().join("lib");
    std::fs::create_dir(&lib).unwrap();
    std::fs::write(lib.join("a_good.bvh"), cmu_like_bvh(10)).unwrap();
    let out = tmp.path().join("motions.jsonl");
    // The good file alone goes through: the failure below is the bad one's.
    let (code, stderr) = run(&["-o".as_ref(), out.as_os_str(), lib.as_os_str()]);
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(std::fs::read_to_string(&out).unwrap().lines().count(), 1);
    std::fs::remove_file(&out).unwrap();
    let mut bad = cmu_like_bvh(10);
    bad.truncate(bad.len() - 30);
    std::fs::write(lib.join("b_bad.bvh"), bad).unwrap();
    let (code, stderr) = run(&["-o".as_ref(), out.as_os_str(), lib.as_os_str()]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("b_bad.bvh:"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(files_in(tmp.path()), vec![lib]);
}

#[test]
fn missing_input_is_exit_2_and_a_good_file_still_works() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("positions.csv");
    let missing = tmp.path().join("nope.bvh");
    let (code, stderr) = run(&["--positions".as_ref(), "-o".as_ref(), out.as_os_str(), missing.as_os_str()]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("nope.bvh"), "{stderr}");
    assert!(!out.exists());
    // The same small skeleton, well formed: the positions mode writes
    // header + frames × joints rows (Hips, Leg, Leg_End).
    let good = tmp.path().join("good.bvh");
    std::fs::write(&good, motion("2", &format!("{ROW}\n{ROW}"))).unwrap();
    let (code, stderr) = run(&["--positions".as_ref(), "-o".as_ref(), out.as_os_str(), good.as_os_str()]);
    assert_eq!(code, 0, "{stderr}");
    let text = std::fs::read_to_string(&out).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "frame,joint,x,y,z");
    assert_eq!(lines.len(), 1 + 2 * 3);
    assert_eq!(lines[1], "0,Hips,0,90,0");
}

/// An ASF whose bones form one chain 20 000 deep (the recursive layout
/// overflowed the stack and aborted the process): now read, and refused
/// only because no table maps a chain (exit 2, the file named).
#[test]
fn a_20000_bone_chain_is_read_without_overflowing_the_stack() {
    let tmp = tempfile::tempdir().unwrap();
    let n = 20_000;
    let mut asf = String::from(":units\n angle deg\n:root\n order TX TY TZ RX RY RZ\n axis XYZ\n:bonedata\n");
    for i in 0..n {
        asf.push_str(&format!(" begin\n name b{i}\n direction 0 1 0\n length 1\n dof rx\n end\n"));
    }
    asf.push_str(":hierarchy\n begin\n root b0\n");
    for i in 1..n {
        asf.push_str(&format!(" b{} b{i}\n", i - 1));
    }
    asf.push_str(" end\n");
    std::fs::write(tmp.path().join("chain.asf"), asf).unwrap();
    let mut amc = String::from("1\nroot 0 0 0 0 0 0\n");
    for i in 0..n {
        amc.push_str(&format!("b{i} 1\n"));
    }
    let input = tmp.path().join("chain.amc");
    std::fs::write(&input, amc).unwrap();
    let out = tmp.path().join("m.jsonl");
    let (code, stderr) = run(&["-o".as_ref(), out.as_os_str(), input.as_os_str()]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("chain.amc: cannot map the skeleton"), "{stderr}");
    assert!(stderr.contains("b98, … (20001 in all)") && stderr.len() < 4000, "{stderr}");
}
