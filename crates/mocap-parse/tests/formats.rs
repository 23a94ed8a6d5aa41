//! Format-level tests: the real data sets parse, FK keeps bones rigid and as
//! long as the files say, FK positions equal a hand computation written out
//! here with explicit rotation matrices, and a corpus of malformed files
//! fails with errors naming file and line.

use mocap_parse::{forward_kinematics, read_clip, Clip, Fk};
use motion_model::ExitCode;
use std::path::{Path, PathBuf};

const FOLDERS: [&str; 4] = ["bandai-namco-1", "bvh-zoo", "cmu-asf-amc", "hdm05-train"];

fn mocap_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| mocap_parse::fk::is_mocap_file(p))
        .collect();
    v.sort();
    v
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-9)
}

/// Every joint's distance to its parent equals the length of its local
/// translation in every frame (FK keeps bones rigid), and for joints whose
/// translation is the rest offset, the offset's length.
fn check_rigid(path: &Path, clip: &Clip, fk: &Fk, offset_joints: &[bool]) {
    for (j, joint) in clip.skeleton.joints.iter().enumerate() {
        let Some(p) = joint.parent else { continue };
        for f in 0..clip.frames {
            let d = (fk.pos(f, j) - fk.pos(f, p)).length();
            let want = clip.local(f, j).1.length();
            assert!(
                (d - want).abs() <= 1e-6 * want.max(1e-3),
                "{} frame {f} joint {}: bone {d} vs local translation {want}",
                path.display(),
                joint.name
            );
            if offset_joints[j] {
                let o = joint.offset.length();
                assert!(
                    (d - o).abs() <= 1e-6 * o.max(1e-3),
                    "{} frame {f} joint {}: {d} vs offset {o}",
                    path.display(),
                    joint.name
                );
            }
        }
    }
}

#[test]
#[ignore = "needs MOCAP_DATA"]
fn every_real_file_parses_and_bones_keep_their_lengths() {
    let data = motion_model::testdata::need_data();
    let mut n = 0;
    for folder in FOLDERS {
        let files = mocap_files(&data.join(folder));
        assert!(!files.is_empty(), "no mocap files in {folder}");
        for path in files {
            let is_bvh = path.extension().unwrap().eq_ignore_ascii_case("bvh");
            let clip = read_clip(&path, None, None).unwrap_or_else(|e| panic!("{e}"));
            assert!(clip.frames > 0);
            assert_eq!(clip.local_rot.len(), clip.frames * clip.n_joints());
            assert!(clip.local_rot.iter().all(|q| q.is_finite() && (q.length() - 1.0).abs() < 1e-9));
            let fk = forward_kinematics(&clip);
            assert!(fk.world_pos.iter().all(|p| p.is_finite()));
            if is_bvh {
                let text = std::fs::read(&path).unwrap();
                let bvh = mocap_parse::bvh::parse_bvh_full(&text, &path).unwrap();
                // Joints without position channels must sit at their OFFSET.
                let offset_joints: Vec<bool> =
                    bvh.channels.iter().map(|c| c.iter().all(|ch| ch.is_rotation())).collect();
                check_rigid(&path, &clip, &fk, &offset_joints);
                // Joints with position channels take their bone from the
                // file in each frame (xbmg_input1's shanks vary by 0.1%), so
                // for them only the rigidity against the local translation
                // above applies.
            } else {
                check_rigid(&path, &clip, &fk, &vec![true; clip.n_joints()]);
                // Bone lengths equal the ASF lengths.
                let asf = mocap_parse::read_asf(&mocap_parse::find_asf(&path).unwrap()).unwrap();
                for bone in &asf.bones {
                    let b = clip.skeleton.index_of(&bone.name).unwrap();
                    for c in clip.skeleton.children(b) {
                        for f in [0, clip.frames / 2, clip.frames - 1] {
                            let d = (fk.pos(f, c) - fk.pos(f, b)).length();
                            assert!(
                                rel(d, bone.length) < 1e-6,
                                "{} bone {}: {d} vs {}",
                                path.display(),
                                bone.name,
                                bone.length
                            );
                        }
                    }
                }
            }
            n += 1;
        }
    }
    assert!(n > 300, "only {n} files");
}

// --- hand computation ------------------------------------------------------

type M3 = [[f64; 3]; 3];

fn rx(deg: f64) -> M3 {
    let (s, c) = deg.to_radians().sin_cos();
    [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]
}
fn ry(deg: f64) -> M3 {
    let (s, c) = deg.to_radians().sin_cos();
    [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
}
fn rz(deg: f64) -> M3 {
    let (s, c) = deg.to_radians().sin_cos();
    [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
}
fn mul(a: &M3, b: &M3) -> M3 {
    let mut r = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            r[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    r
}
fn apply(a: &M3, v: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| a[i][0] * v[0] + a[i][1] * v[1] + a[i][2] * v[2])
}
fn transpose(a: &M3) -> M3 {
    [0, 1, 2].map(|i| [a[0][i], a[1][i], a[2][i]])
}
fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
const I3: M3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

fn axis_rot(axis: char, deg: f64) -> M3 {
    match axis.to_ascii_lowercase() {
        'x' => rx(deg),
        'y' => ry(deg),
        'z' => rz(deg),
        _ => panic!("axis {axis}"),
    }
}

fn assert_close(path: &Path, what: &str, got: glam::DVec3, want: [f64; 3]) {
    let d = ((got.x - want[0]).powi(2) + (got.y - want[1]).powi(2) + (got.z - want[2]).powi(2)).sqrt();
    assert!(d < 1e-9, "{} {what}: FK {got} vs hand {want:?}", path.display());
}

#[test]
#[ignore = "needs MOCAP_DATA"]
fn bvh_positions_equal_a_hand_computation() {
    let data = motion_model::testdata::need_data();
    let path = data.join("bvh-zoo/cmu-3dsmax_131_01.bvh");
    let text = String::from_utf8(std::fs::read(&path).unwrap()).unwrap();
    // A deliberately naive reader: joint → (offset, channels with columns).
    let toks: Vec<&str> = text.split_whitespace().collect();
    // (name, offset, channels with their row columns)
    type NaiveJoint = (String, [f64; 3], Vec<(String, usize)>);
    let mut joints: Vec<NaiveJoint> = Vec::new();
    let mut col = 0;
    let mut i = 0;
    let mut in_end = false;
    while toks[i] != "MOTION" {
        match toks[i] {
            "ROOT" | "JOINT" => {
                joints.push((toks[i + 1].to_string(), [0.0; 3], vec![]));
                in_end = false;
            }
            "End" => in_end = true,
            "OFFSET" if !in_end => {
                joints.last_mut().unwrap().1 = [1, 2, 3].map(|k| toks[i + k].parse().unwrap());
            }
            "}" => in_end = false,
            "CHANNELS" => {
                let n: usize = toks[i + 1].parse().unwrap();
                for k in 0..n {
                    joints.last_mut().unwrap().2.push((toks[i + 2 + k].to_string(), col));
                    col += 1;
                }
            }
            _ => {}
        }
        i += 1;
    }
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip_while(|l| !l.starts_with("Frame Time"))
        .skip(1)
        .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
        .collect();
    let clip = read_clip(&path, None, None).unwrap();
    let fk = forward_kinematics(&clip);
    let get = |name: &str| joints.iter().find(|j| j.0 == name).unwrap().clone();
    for f in [0usize, 613] {
        let row = &rows[f];
        // The left leg chain; the first channel is the outermost rotation.
        let mut w = I3;
        let mut pos = [0.0; 3];
        for name in ["Hips", "LHipJoint", "LeftHip", "LeftKnee", "LeftAnkle", "LeftToe"] {
            let (_, offset, chans) = get(name);
            let mut t = offset;
            let mut r = I3;
            for (ch, c) in &chans {
                let a = ch.chars().next().unwrap();
                if ch.ends_with("rotation") {
                    r = mul(&r, &axis_rot(a, row[*c]));
                } else {
                    t["xyz".find(a.to_ascii_lowercase()).unwrap()] = row[*c];
                }
            }
            pos = add(pos, apply(&w, t));
            w = mul(&w, &r);
            let j = clip.skeleton.index_of(name).unwrap();
            assert_close(&path, &format!("frame {f} {name}"), fk.pos(f, j), pos);
        }
    }
}

#[test]
#[ignore = "needs MOCAP_DATA"]
fn amc_positions_equal_a_hand_computation() {
    let data = motion_model::testdata::need_data();
    let asf_path = data.join("cmu-asf-amc/02.asf");
    let amc_path = data.join("cmu-asf-amc/02_01.amc");
    let asf_text = String::from_utf8_lossy(&std::fs::read(&asf_path).unwrap()).into_owned();
    // Naive ASF reading: name → (direction, length, axis angles).
    let bone = |name: &str| {
        let block = asf_text
            .split("begin")
            .find(|b| b.contains(&format!("name {name}\n")) || b.contains(&format!("name {name}\r")))
            .unwrap();
        let field = |k: &str| -> Vec<f64> {
            let line = block.lines().find(|l| l.trim_start().starts_with(k)).unwrap();
            line.split_whitespace().skip(1).take(3).map(|v| v.parse().unwrap()).collect()
        };
        let d = field("direction");
        let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        ([d[0] / n, d[1] / n, d[2] / n], field("length")[0], [field("axis")[0], field("axis")[1], field("axis")[2]])
    };
    let amc_text = String::from_utf8_lossy(&std::fs::read(&amc_path).unwrap()).into_owned();
    let values = |frame: usize, name: &str| -> Vec<f64> {
        let mut lines = amc_text.lines().skip_while(|l| l.trim() != frame.to_string()).skip(1);
        let l = lines.find(|l| l.split_whitespace().next() == Some(name)).unwrap();
        l.split_whitespace().skip(1).map(|v| v.parse().unwrap()).collect()
    };
    let clip = read_clip(&amc_path, None, None).unwrap();
    assert_eq!(clip.fps, 120.0);
    let fk = forward_kinematics(&clip);
    // Axis "XYZ" and dof "rx ry rz": applied in the listed order, so the
    // matrix is Rz·Ry·Rx; a bone's local transform is C·M·Cᵀ.
    let c_of = |a: [f64; 3]| mul(&rz(a[2]), &mul(&ry(a[1]), &rx(a[0])));
    for frame in [1usize, 250] {
        let f = frame - 1;
        let root = values(frame, "root");
        let root_pos = [root[0], root[1], root[2]];
        let w_root = mul(&rz(root[5]), &mul(&ry(root[4]), &rx(root[3])));
        assert_close(&amc_path, "root", fk.pos(f, 0), root_pos);
        // lhipjoint: no dof, so it moves with the root.
        let (d, len, _) = bone("lhipjoint");
        let lfemur_start = add(root_pos, apply(&w_root, d.map(|x| x * len)));
        assert_close(&amc_path, "lfemur start", fk.pos(f, clip.skeleton.index_of("lfemur").unwrap()), lfemur_start);
        let (d, len, a) = bone("lfemur");
        let v = values(frame, "lfemur");
        let c = c_of(a);
        let m = mul(&rz(v[2]), &mul(&ry(v[1]), &rx(v[0])));
        let w_femur = mul(&w_root, &mul(&c, &mul(&m, &transpose(&c))));
        let ltibia_start = add(lfemur_start, apply(&w_femur, d.map(|x| x * len)));
        assert_close(&amc_path, "ltibia start", fk.pos(f, clip.skeleton.index_of("ltibia").unwrap()), ltibia_start);
        let (d, len, a) = bone("ltibia");
        let v = values(frame, "ltibia");
        let c = c_of(a);
        let w_tibia = mul(&w_femur, &mul(&c, &mul(&rx(v[0]), &transpose(&c))));
        let lfoot_start = add(ltibia_start, apply(&w_tibia, d.map(|x| x * len)));
        assert_close(&amc_path, "lfoot start", fk.pos(f, clip.skeleton.index_of("lfoot").unwrap()), lfoot_start);
    }
}

// --- malformed corpus --------------------------------------------------------

const BVH_HEAD: &str = "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n\tJOINT Leg\n\t{\n\t\tOFFSET 0 -10 0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 -10 0\n\t\t}\n\t}\n}\n";
const ROW: &str = "0 90 0 1 2 3 4 5 6";

const ASF: &str = ":version 1.10\n:name t\n:units\n  mass 1.0\n  length 0.45\n  angle deg\n:root\n  order TX TY TZ RX RY RZ\n  axis XYZ\n  position 0 0 0\n  orientation 0 0 0\n:bonedata\n  begin\n    id 1\n    name lfemur\n    direction 0 -1 0\n    length 7\n    axis 0 0 20 XYZ\n    dof rx ry rz\n    limits (-160.0 20.0)\n           (-70.0 70.0)\n           (-60.0 70.0)\n  end\n:hierarchy\n  begin\n    root lfemur\n  end\n";
const AMC_OK: &str =
    ":FULLY-SPECIFIED\n:DEGREES\n1\nroot 0 0 0 0 0 0\nlfemur 1 2 3\n2\nroot 0 0 0 0 0 0\nlfemur 1 2 3\n";

/// (file name, content, expected line, a word the message must contain).
fn corpus() -> Vec<(&'static str, String, usize, &'static str)> {
    let motion = |frames: &str, rows: &str| format!("{BVH_HEAD}MOTION\nFrames: {frames}\nFrame Time: 0.033333\n{rows}");
    vec![
        ("empty.bvh", String::new(), 1, "HIERARCHY"),
        ("truncated_header.bvh", "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0".into(), 4, "OFFSET"),
        ("missing_motion.bvh", BVH_HEAD.into(), 16, "MOTION"),
        (
            "wrong_channel_count.bvh",
            BVH_HEAD.replace("CHANNELS 3 Zrotation Xrotation Yrotation", "CHANNELS 4 Zrotation Xrotation Yrotation"),
            9,
            "CHANNELS 4",
        ),
        (
            "unknown_channel.bvh",
            BVH_HEAD.replace("Xrotation Yrotation\n\t\tEnd", "Wrotation Yrotation\n\t\tEnd"),
            9,
            "Wrotation",
        ),
        (
            "text_in_offset.bvh",
            BVH_HEAD.replace("OFFSET 0 -10 0\n\t\tCHANNELS", "OFFSET 0 ten 0\n\t\tCHANNELS"),
            8,
            "'ten'",
        ),
        ("unbalanced_brace.bvh", format!("{BVH_HEAD}}}\nMOTION\n"), 16, "'}'"),
        ("zero_frames.bvh", motion("0", ""), 17, "zero frames"),
        ("bad_frame_time.bvh", motion("1", ROW).replace("0.033333", "fast"), 18, "'fast'"),
        ("text_in_row.bvh", motion("2", &format!("{ROW}\n0 90 0 x 2 3 4 5 6\n")), 20, "'x'"),
        ("nan_in_row.bvh", motion("2", &format!("{ROW}\n0 90 0 NaN 2 3 4 5 6\n")), 20, "'NaN'"),
        ("inf_in_row.bvh", motion("1", "0 90 0 1 inf 3 4 5 6\n"), 19, "'inf'"),
        ("overflow_in_row.bvh", motion("1", "0 90 0 1 1e999 3 4 5 6\n"), 19, "range"),
        ("frame_count_short.bvh", motion("3", &format!("{ROW}\n{ROW}\n")), 21, "promises 3"),
        ("frame_count_long.bvh", motion("1", &format!("{ROW}\n{ROW}\n")), 20, "more frame rows"),
        ("short_row.bvh", motion("2", &format!("{ROW}\n0 90 0 1 2 3 4 5\n")), 20, "short row"),
        ("long_row.bvh", motion("1", &format!("{ROW} 7\n")), 19, "more than the 9"),
        ("crlf_short_row.bvh", motion("2", &format!("{ROW}\n0 90 0 1 2\n")).replace('\n', "\r\n"), 20, "short row"),
        (
            "unknown_bone.amc",
            AMC_OK.replace("2\nroot 0 0 0 0 0 0\nlfemur", "2\nroot 0 0 0 0 0 0\nrfemur"),
            8,
            "unknown bone 'rfemur'",
        ),
        ("missing_frame_number.amc", AMC_OK.replace("\n2\n", "\n3\n"), 6, "missing frame"),
        ("zero_frames.amc", ":FULLY-SPECIFIED\n:DEGREES\n".into(), 2, "zero frames"),
        ("short_bone_line.amc", AMC_OK.replace("lfemur 1 2 3\n2", "lfemur 1 2\n2"), 5, "lfemur"),
        (
            "text_in_amc.amc",
            AMC_OK.replace("root 0 0 0 0 0 0\nlfemur 1 2 3\n2", "root 0 0 zero 0 0 0\nlfemur 1 2 3\n2"),
            4,
            "'zero'",
        ),
        (
            "truncated_frame.amc",
            AMC_OK.replace("2\nroot 0 0 0 0 0 0\nlfemur 1 2 3\n", "2\nroot 0 0 0 0 0 0\n"),
            6,
            "lacks bone",
        ),
        ("data_before_frame.amc", "root 0 0 0 0 0 0\n1\n".into(), 1, "before the first frame"),
    ]
}

/// ASF cases: (asf content, expected line in the ASF, word).
fn asf_corpus() -> Vec<(&'static str, String, usize, &'static str)> {
    vec![
        (
            "no_root.asf",
            ASF.replace(":root\n  order TX TY TZ RX RY RZ\n  axis XYZ\n  position 0 0 0\n  orientation 0 0 0\n", ""),
            22,
            ":root",
        ),
        ("hierarchy_without_root.asf", ASF.replace("root lfemur", "lfemur"), 24, "root"),
        ("bad_angle_unit.asf", ASF.replace("angle deg", "angle gradians"), 6, "bad units"),
        ("bad_length_unit.asf", ASF.replace("length 0.45", "length 0"), 5, "bad units"),
        ("unknown_unit.asf", ASF.replace("mass 1.0", "time 1.0"), 4, "bad units"),
        ("unknown_bone_in_hierarchy.asf", ASF.replace("root lfemur", "root lfemur rfemur"), 26, "rfemur"),
        ("bad_axis_order.asf", ASF.replace("axis 0 0 20 XYZ", "axis 0 0 20 XYW"), 18, "XYW"),
        ("unterminated_bone.asf", ASF.replace("  end\n:hierarchy", ":hierarchy"), 23, "inside a bone"),
    ]
}

#[test]
fn malformed_inputs_fail_with_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("t.asf"), ASF).unwrap();
    // The good AMC parses, so each failure below is the one defect.
    std::fs::write(dir.path().join("ok.amc"), AMC_OK).unwrap();
    read_clip(&dir.path().join("ok.amc"), None, None).unwrap();
    let motion_ok = format!("{BVH_HEAD}MOTION\nFrames: 1\nFrame Time: 0.033333\n{ROW}");
    mocap_parse::parse_bvh(motion_ok.as_bytes(), Path::new("ok.bvh")).unwrap();
    let mut n = 0;
    for (name, content, line, word) in corpus() {
        let p = dir.path().join(name);
        std::fs::write(&p, &content).unwrap();
        let e = read_clip(&p, None, None).expect_err(name);
        let msg = e.to_string();
        assert_eq!(e.exit_code(), 2, "{name}: {msg}");
        assert!(msg.starts_with(&format!("{}:{line}: ", p.display())), "{name}: expected line {line}: {msg}");
        assert!(msg.contains(word), "{name}: expected '{word}' in: {msg}");
        n += 1;
    }
    for (name, content, line, word) in asf_corpus() {
        let sub = dir.path().join(name.trim_end_matches(".asf"));
        std::fs::create_dir(&sub).unwrap();
        let asf = sub.join(name);
        std::fs::write(&asf, &content).unwrap();
        std::fs::write(sub.join("clip.amc"), AMC_OK).unwrap();
        // Found by the single-ASF-in-the-folder rule.
        let e = read_clip(&sub.join("clip.amc"), None, None).expect_err(name);
        let msg = e.to_string();
        assert_eq!(e.exit_code(), 2, "{name}: {msg}");
        assert!(msg.starts_with(&format!("{}:{line}: ", asf.display())), "{name}: expected line {line}: {msg}");
        assert!(msg.contains(word), "{name}: expected '{word}' in: {msg}");
        n += 1;
    }
    assert!(n >= 15);
    // No ASF anywhere, and a missing file: exit 2, naming the file.
    let lone = tempfile::tempdir().unwrap();
    std::fs::write(lone.path().join("x.amc"), AMC_OK).unwrap();
    let e = read_clip(&lone.path().join("x.amc"), None, None).unwrap_err();
    assert!(e.to_string().contains("x.amc") && e.to_string().contains("--asf"), "{e}");
    assert_eq!(e.exit_code(), 2);
    let e = read_clip(&lone.path().join("missing.bvh"), None, None).unwrap_err();
    assert_eq!(e.exit_code(), 2);
    assert!(e.to_string().contains("missing.bvh"));
}

#[test]
fn quirks_of_real_exporters_parse() {
    // Upper-case .AMC, CRLF, a non-UTF-8 comment line, --asf given
    // explicitly, radians declared by the AMC.
    let dir = tempfile::tempdir().unwrap();
    let asf = dir.path().join("skel.asf");
    std::fs::write(&asf, ASF.replace('\n', "\r\n")).unwrap();
    let mut amc = b"#!OML:ASF F\xfcr Bonn\r\n".to_vec();
    amc.extend_from_slice(AMC_OK.replace(":DEGREES", ":RADIANS").replace('\n', "\r\n").as_bytes());
    let p = dir.path().join("Take_01.AMC");
    std::fs::write(&p, &amc).unwrap();
    let clip = read_clip(&p, Some(&asf), Some(60.0)).unwrap();
    assert_eq!((clip.frames, clip.fps, clip.n_joints()), (2, 60.0, 3));
    // lfemur rx ry rz = 1 2 3 read as radians; conjugation by the axis
    // frame C leaves the rotation angle (the quaternion's w) unchanged.
    let (q, _) = clip.local(0, 1);
    let m = glam::DQuat::from_rotation_z(3.0) * glam::DQuat::from_rotation_y(2.0) * glam::DQuat::from_rotation_x(1.0);
    assert!((q.w.abs() - m.w.abs()).abs() < 1e-12);
}

// --- robustness ----------------------------------------------------------------

/// Every error's line lies within the text (or just past its end).
fn check_outcome<T>(r: Result<T, mocap_parse::ParseError>, text: &[u8], what: &str) {
    if let Err(e) = r {
        let lines = text.split(|&b| b == b'\n').count();
        if let Some(l) = e.line() {
            assert!(l >= 1 && l <= lines + 1, "{what}: line {l} of {lines}: {e}");
        }
        assert_eq!(e.exit_code(), 2, "{what}: {e}");
    }
}

#[test]
fn truncated_and_mutated_files_never_panic() {
    let bvh = format!("{BVH_HEAD}MOTION\nFrames: 2\nFrame Time: 0.033333\n{ROW}\n{ROW}\n").into_bytes();
    let asf = ASF.as_bytes().to_vec();
    let amc = AMC_OK.as_bytes().to_vec();
    let good_asf = mocap_parse::asf::parse_asf(&asf, Path::new("t.asf")).unwrap();
    let p = Path::new("f");
    for k in 0..=bvh.len() {
        check_outcome(mocap_parse::parse_bvh(&bvh[..k], p), &bvh[..k], "bvh prefix");
    }
    for k in 0..=asf.len() {
        check_outcome(mocap_parse::asf::parse_asf(&asf[..k], p), &asf[..k], "asf prefix");
    }
    for k in 0..=amc.len() {
        check_outcome(mocap_parse::asf::parse_amc(&amc[..k], p, &good_asf, 120.0), &amc[..k], "amc prefix");
    }
    let alphabet = b"0123456789-+.eE \t\r\n{}:#()xX\xff\x00";
    let mut rng = motion_model::rng::SplitMix64::new(2003);
    for round in 0..3000 {
        let (mut text, kind) = match round % 3 {
            0 => (bvh.clone(), "bvh"),
            1 => (asf.clone(), "asf"),
            _ => (amc.clone(), "amc"),
        };
        for _ in 0..1 + rng.below(3) {
            let at = rng.below(text.len());
            match rng.below(3) {
                0 => text[at] = alphabet[rng.below(alphabet.len())],
                1 => {
                    text.remove(at);
                }
                _ => text.insert(at, alphabet[rng.below(alphabet.len())]),
            }
        }
        match kind {
            "bvh" => check_outcome(mocap_parse::parse_bvh(&text, p), &text, "bvh mutant"),
            "asf" => check_outcome(mocap_parse::asf::parse_asf(&text, p), &text, "asf mutant"),
            _ => check_outcome(mocap_parse::asf::parse_amc(&text, p, &good_asf, 120.0), &text, "amc mutant"),
        }
    }
}

#[test]
#[ignore = "needs MOCAP_DATA"]
fn asf_length_unit_reading_gives_human_sizes() {
    // Under the documented reading (file value / `length` = inches), thighs
    // are 0.3–0.55 m and a walker's pelvis 0.7–1.2 m above the floor.
    let data = motion_model::testdata::need_data();
    for asf in [
        "cmu-asf-amc/02.asf",
        "cmu-asf-amc/09.asf",
        "hdm05-train/HDM_bd.asf",
        "hdm05-train/HDM_bk.asf",
        "hdm05-train/HDM_dg.asf",
    ] {
        let a = mocap_parse::read_asf(&data.join(asf)).unwrap();
        let femur = a.bones[a.bone_index("lfemur").unwrap()].length * a.metres_per_unit();
        assert!((0.3..0.55).contains(&femur), "{asf}: femur {femur} m");
    }
    let p = data.join("cmu-asf-amc/02_01.amc");
    let clip = read_clip(&p, None, None).unwrap();
    let a = mocap_parse::read_asf(&data.join("cmu-asf-amc/02.asf")).unwrap();
    let fk = forward_kinematics(&clip);
    let lowest = (0..clip.n_joints()).map(|j| fk.pos(0, j).y).fold(f64::INFINITY, f64::min);
    let pelvis = (fk.pos(0, 0).y - lowest) * a.metres_per_unit();
    assert!((0.7..1.2).contains(&pelvis), "pelvis {pelvis} m above the feet");
}
