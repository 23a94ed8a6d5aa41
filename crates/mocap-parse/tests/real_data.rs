//! The canonical model on the real data ($MOCAP_DATA): every file maps onto
//! all 16 canonical joints with finite features; walking clips of every
//! skeleton, unit and direction move at a common speed in body sizes per
//! second; features are invariant to where and which way a real clip is
//! played; a mapping file overrides the tables on a real skeleton.

use glam::{DQuat, DVec3};
use mocap_parse::features::{analyse, ParseOptions};
use mocap_parse::mapping::{resolve, Mapping};
use mocap_parse::{forward_kinematics, parse_motion, read_clip, Clip};
use motion_model::{Level, Motion};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

const FOLDERS: [&str; 4] = ["bandai-namco-1", "bvh-zoo", "cmu-asf-amc", "hdm05-train"];

fn motions(dir: &Path) -> Vec<(PathBuf, Motion)> {
    let files = mocap_parse::cli::collect_inputs(&[dir.to_path_buf()]).unwrap();
    files
        .par_iter()
        .map(|f| {
            let m = parse_motion(f, &ParseOptions::default()).unwrap_or_else(|e| panic!("{e}"));
            (f.clone(), m)
        })
        .collect()
}

/// Mean horizontal root speed and mean forward velocity, body sizes / s.
fn speeds(m: &Motion) -> (f64, f64) {
    let l1 = m.level(Level::L1);
    let n = l1.len() as f64;
    (l1.iter().map(|r| r[0].hypot(r[2])).sum::<f64>() / n, l1.iter().map(|r| r[2]).sum::<f64>() / n)
}

#[test]
#[ignore = "needs MOCAP_DATA"]
fn every_file_maps_all_16_joints_with_finite_features() {
    let data = motion_model::testdata::need_data();
    let expect = [
        ("bandai-namco-1", 174, &["bandai-namco"][..]),
        ("hdm05-train", 189, &["asf"][..]),
        ("cmu-asf-amc", 0, &["asf"][..]),
        ("bvh-zoo", 10, &["cmu-bvh", "hip-knee-ankle"][..]),
    ];
    for (folder, count, tables) in expect {
        let ms = motions(&data.join(folder));
        if count > 0 {
            assert_eq!(ms.len(), count, "{folder}");
        }
        assert!(!ms.is_empty(), "{folder}");
        for (path, m) in &ms {
            m.validate().unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            let dims: Vec<usize> = Level::ALL.iter().map(|&l| m.dims(l)).collect();
            // The default families: position (4 + 3 a joint), trajectory (2),
            // shape (3 a joint, none on L1), support (1, L1 only).
            assert_eq!(dims, vec![7, 18, 30, 30, 12], "{}", path.display());
            let mapping = m.meta["mapping"].as_object().unwrap();
            assert_eq!(mapping.len(), 16, "{}", path.display());
            let table = m.meta["skeleton"].as_str().unwrap();
            assert!(tables.contains(&table), "{}: table {table}", path.display());
            assert_eq!(m.meta["up"], "y", "{}: every file in the data is Y-up", path.display());
            // Root is the pelvis, never Bandai-Namco's dummy joint_Root.
            assert_ne!(mapping["Root"], "joint_Root");
            assert!(m.meta["body_size"].as_f64().unwrap() > 0.0);
        }
    }
}

#[test]
#[ignore = "needs MOCAP_DATA"]
fn walking_clips_share_a_speed_band_in_body_sizes_per_second() {
    let data = motion_model::testdata::need_data();
    // Band for walking, sneaking and jogging, in leg lengths per second.
    // Measured (mean horizontal speed): Bandai-Namco walk 0.60–2.36 (30
    // clips, cm), walk-back 0.57–1.49; CMU 02_01 1.41 (ASF, inches / 0.45);
    // HDM05 sneak 0.50–1.15, jog 1.36–2.36 (ASF, 0.45 m units); Xia walk
    // 1.19 and m21 walk 1.19 (BVH, other units); synthetic walk in
    // tests/features_synth.rs.
    const BAND: (f64, f64) = (0.4, 2.6);
    let mut checked = Vec::new();
    let bn = motions(&data.join("bandai-namco-1"));
    let hdm = motions(&data.join("hdm05-train"));
    let cmu = motions(&data.join("cmu-asf-amc"));
    let zoo = motions(&data.join("bvh-zoo"));
    for (_, m) in bn.iter().chain(&hdm).chain(&cmu).chain(&zoo) {
        let id = m.id.as_str();
        let walk_like = id.starts_with("dataset-1_walk_")
            || id.starts_with("dataset-1_walk-back_")
            || id.contains("_sneak2Steps")
            || id.contains("_jogLeftCircle")
            || id == "02_01.amc"
            || id == "xia_neutral_01_000.bvh"
            || id == "m21_walk.bvh";
        if !walk_like {
            continue;
        }
        let (speed, forward) = speeds(m);
        assert!(speed > BAND.0 && speed < BAND.1, "{id}: {speed:.3} body sizes/s");
        // Walking forwards is along the pelvis heading, backwards against it,
        // whatever the direction in the file.
        if id.starts_with("dataset-1_walk-back_") {
            assert!(forward < -0.8 * speed, "{id}: forward {forward:.3} of {speed:.3}");
        } else {
            assert!(forward > 0.8 * speed, "{id}: forward {forward:.3} of {speed:.3}");
        }
        checked.push(id.to_string());
    }
    assert_eq!(checked.len(), 30 + 15 + 10 + 10 + 3, "{checked:?}");
    // The same content is about as fast in every data set (units differ by
    // 100× between Bandai-Namco cm and ASF units): medians within ×2.
    let median = |prefix: &str, list: &[(PathBuf, Motion)]| {
        let mut v: Vec<f64> = list.iter().filter(|(_, m)| m.id.starts_with(prefix)).map(|(_, m)| speeds(m).0).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let bn_walk = median("dataset-1_walk_", &bn);
    let cmu_walk = speeds(&cmu.iter().find(|(_, m)| m.id == "02_01.amc").unwrap().1).0;
    assert!((bn_walk / cmu_walk - 1.0).abs() < 0.5, "Bandai-Namco {bn_walk:.2}, CMU {cmu_walk:.2}");
}

fn features_of(clip: &Clip, path: &Path) -> std::collections::BTreeMap<Level, Vec<Vec<f64>>> {
    let map = resolve(&clip.skeleton, None, path).unwrap();
    analyse(clip, &forward_kinematics(clip), &map, None, path).unwrap().features
}

/// Plays the clip elsewhere: the root turned by `yaw` about up (Y) and moved.
fn moved(clip: &Clip, yaw: f64, t: DVec3) -> Clip {
    let q = DQuat::from_rotation_y(yaw);
    let mut c = clip.clone();
    let nj = c.n_joints();
    let root = c.skeleton.joints.iter().position(|j| j.parent.is_none()).unwrap();
    for f in 0..c.frames {
        let k = f * nj + root;
        c.local_rot[k] = q * c.local_rot[k];
        c.local_trans[k] = q * c.local_trans[k] + t;
    }
    c
}

#[test]
#[ignore = "needs MOCAP_DATA"]
fn real_clips_turned_about_up_and_moved_give_the_same_features() {
    let data = motion_model::testdata::need_data();
    for rel in [
        "bandai-namco-1/dataset-1_walk-left_normal_001.bvh",
        "cmu-asf-amc/02_01.amc",
        "hdm05-train/HDM_bk_jogLeftCircle4StepsRstart_003_120.amc",
        "bvh-zoo/cmu-3dsmax_131_01.bvh",
    ] {
        let path = data.join(rel);
        let clip = read_clip(&path, None, None).unwrap();
        let a = features_of(&clip, &path);
        for (yaw, t) in [(2.0, DVec3::new(120.0, 3.0, -45.0)), (-1.0, DVec3::new(-9.0, 0.0, 700.0))] {
            let b = features_of(&moved(&clip, yaw, t), &path);
            let mut worst = 0.0f64;
            for l in Level::ALL {
                for (ra, rb) in a[&l].iter().zip(&b[&l]) {
                    for (x, y) in ra.iter().zip(rb) {
                        worst = worst.max((x - y).abs());
                    }
                }
            }
            assert!(worst < 1e-5, "{rel}: yaw {yaw}: max difference {worst}");
        }
    }
}

#[test]
#[ignore = "needs MOCAP_DATA"]
fn a_mapping_file_overrides_the_table_on_a_real_skeleton() {
    let data = motion_model::testdata::need_data();
    let path = data.join("bvh-zoo/xia_neutral_01_000.bvh");
    let default = parse_motion(&path, &ParseOptions::default()).unwrap();
    assert_eq!(default.meta["mapping"]["Chest"], "Spine1");
    let m = Mapping::from_json(r#"{"Chest": "Spine", "Neck": "Neck1"}"#).unwrap();
    let opts = ParseOptions { mapping: Some(m), ..Default::default() };
    let over = parse_motion(&path, &opts).unwrap();
    assert_eq!(over.meta["mapping"]["Chest"], "Spine");
    assert_eq!(over.meta["mapping"]["Neck"], "Neck1");
    assert_eq!(over.meta["skeleton"], "cmu-bvh+mapping-file");
    assert_ne!(over.level(Level::L2), default.level(Level::L2), "Chest moved, so its features did");
    // A table of Bandai-Namco joint names does not apply to a CMU skeleton,
    // which keeps its own table; it applies to a Bandai-Namco clip.
    let m =
        Mapping::from_json(r#"{"bandai": {"Chest": "Spine"}, "xia": {"Chest": "Spine", "Neck": "Neck1"}}"#).unwrap();
    let opts = ParseOptions { mapping: Some(m), ..Default::default() };
    let xia = parse_motion(&path, &opts).unwrap();
    assert_eq!(xia.meta["skeleton"], "cmu-bvh+mapping-file:xia");
    assert_eq!(xia.level(Level::L3), over.level(Level::L3));
    let bandai = parse_motion(&data.join("bandai-namco-1/dataset-1_walk_normal_001.bvh"), &opts).unwrap();
    assert_eq!(bandai.meta["skeleton"], "bandai-namco+mapping-file:bandai");
    assert_eq!(bandai.meta["mapping"]["Chest"], "Spine");
}

#[test]
#[ignore = "needs MOCAP_DATA"]
fn the_up_override_is_honoured() {
    let data = motion_model::testdata::need_data();
    let path = data.join("bandai-namco-1/dataset-1_walk_normal_001.bvh");
    let y = parse_motion(&path, &paper()).unwrap();
    let z = parse_motion(&path, &ParseOptions { up: Some(mocap_parse::UpAxis::Z), ..paper() }).unwrap();
    assert_eq!(y.meta["up"], "y");
    assert_eq!(z.meta["up"], "z");
    // Read as Z-up, the upright pelvis lies on its side or back: the tilt
    // (rotation off vertical) is about 90° instead of a few degrees.
    let tilt = |m: &Motion| {
        let l1 = m.level(Level::L1);
        l1.iter().map(|r| r[4].hypot(r[5])).sum::<f64>() / l1.len() as f64
    };
    assert!(tilt(&y) < 0.3 && tilt(&z) > 1.2, "{} {}", tilt(&y), tilt(&z));
}

/// Largest angle (degrees) between any clip's anatomical frame correction
/// and the mean over the clips, per canonical joint.
fn frame_fix_spread(files: &[PathBuf]) -> [f64; 16] {
    let fixes: Vec<[DQuat; 16]> = files
        .par_iter()
        .map(|f| mocap_parse::features::analyse_file(f, &ParseOptions::default()).unwrap().2.frame_fix)
        .collect();
    std::array::from_fn(|c| {
        let r = fixes[0][c];
        let sum = fixes
            .iter()
            .map(|f| if f[c].dot(r) < 0.0 { -f[c] } else { f[c] })
            .fold(glam::DVec4::ZERO, |s, q| s + glam::DVec4::from(q));
        let mean = DQuat::from_vec4(sum.normalize());
        fixes.iter().map(|f| f[c].angle_between(mean).to_degrees()).fold(0.0, f64::max)
    })
}

#[test]
#[ignore = "needs MOCAP_DATA"]
fn anatomical_frames_barely_depend_on_the_clip() {
    let data = motion_model::testdata::need_data();
    // One skeleton, many clips: the estimated change of axes A_c must be
    // (nearly) the same, or the same pose would read differently per clip.
    // Measured: Bandai-Namco ≤ 6.2° over 174 clips, CMU subject 02 ≤ 1.9°.
    let bn = mocap_parse::cli::collect_inputs(&[data.join("bandai-namco-1")]).unwrap();
    let spread = frame_fix_spread(&bn);
    assert!(spread.iter().all(|&d| d < 10.0), "Bandai-Namco: {spread:.1?}");
    let cmu02: Vec<PathBuf> = mocap_parse::cli::collect_inputs(&[data.join("cmu-asf-amc")])
        .unwrap()
        .into_iter()
        .filter(|p| p.file_name().unwrap().to_string_lossy().starts_with("02_"))
        .collect();
    assert!(cmu02.len() >= 2);
    let spread = frame_fix_spread(&cmu02);
    assert!(spread.iter().all(|&d| d < 5.0), "CMU 02: {spread:.1?}");
    for actor in ["bd", "bk", "dg"] {
        let files: Vec<PathBuf> = mocap_parse::cli::collect_inputs(&[data.join("hdm05-train")])
            .unwrap()
            .into_iter()
            .filter(|p| p.file_name().unwrap().to_string_lossy().starts_with(&format!("HDM_{actor}_")))
            .collect();
        let spread = frame_fix_spread(&files);
        eprintln!("HDM05 {actor}: {} clips, A_c spread {spread:.1?}", files.len());
        // Measured: bd ≤ 0.5°, bk ≤ 10.9° (right leg), dg ≤ 11.6° (legs: the
        // knee hinge of a clip that hardly bends a knee).
        assert!(spread.iter().all(|&d| d < 15.0), "HDM05 {actor}: {spread:.1?}");
    }
}

#[test]
#[ignore = "needs MOCAP_DATA"]
fn rotation_tracks_are_continuous_wherever_the_data_is() {
    let data = motion_model::testdata::need_data();
    // Between two frames, R_c = F_parent⁻¹ · F_c turns by at most the sum
    // δ of the steps of the two source joints' world orientations, and its
    // rotation vector (angle θ) then moves by at most δ·(θ/2)/sin(θ/2)
    // (checked for θ < 2π − 0.5). A hemisphere flip or an Euler wrap
    // leaking through would move it by about 2π − 2θ with δ ≈ 0. Fast
    // motions at 30 fps (punches: > 1 rad a frame) and data glitches (HDM05
    // squats twist a femur by 180° in one frame) are allowed: δ is large.
    let files = mocap_parse::cli::collect_inputs(&FOLDERS.map(|f| data.join(f))).unwrap();
    let worst: Vec<(f64, String)> = files
        .par_iter()
        .map(|path| {
            let (clip, map, a) = mocap_parse::features::analyse_file(path, &paper()).unwrap();
            let fk = forward_kinematics(&clip);
            let mut worst = (0.0f64, String::new());
            for l in &Level::ALL[1..] {
                let joints: Vec<usize> = (0..16).filter(|&c| motion_model::CANON_JOINTS[c].level == *l).collect();
                let rows = &a.features[l];
                for f in 1..clip.frames {
                    for (k, &c) in joints.iter().enumerate() {
                        let p =
                            motion_model::canon::joint_index(motion_model::CANON_JOINTS[c].parent.unwrap()).unwrap();
                        let step = |j: usize| fk.rot(f, map.source[j]).angle_between(fk.rot(f - 1, map.source[j]));
                        let delta = step(c) + step(p);
                        let v = |r: &[f64]| DVec3::new(r[3 * k], r[3 * k + 1], r[3 * k + 2]);
                        let (a0, a1) = (v(&rows[f - 1]), v(&rows[f]));
                        if a0.length().max(a1.length()) > std::f64::consts::TAU - 0.5 {
                            continue;
                        }
                        // |d log| ≤ (θ/2)/sin(θ/2) · δ (the inverse SO(3) Jacobian's largest
                        // singular value), θ the largest angle along the step.
                        let theta = (a0.length().max(a1.length()) + delta).min(std::f64::consts::TAU - 0.5);
                        let gain = if theta < 1e-6 { 1.0 } else { (theta / 2.0) / (theta / 2.0).sin() };
                        let ratio = (a1 - a0).length() / (gain * delta + 1e-6);
                        if ratio > worst.0 {
                            worst =
                                (ratio, format!("{} frame {f} {}", path.display(), motion_model::CANON_JOINTS[c].name));
                        }
                    }
                }
            }
            worst
        })
        .collect();
    let (ratio, at) = worst.into_iter().fold((0.0, String::new()), |a, b| if b.0 > a.0 { b } else { a });
    assert!(ratio <= 1.0, "{at}: rotation vector moved {ratio:.2}× its bound");
    eprintln!("largest step relative to its bound: {ratio:.3} at {at}");
}

#[test]
#[ignore = "needs MOCAP_DATA"]
fn real_clips_with_other_joint_axes_give_the_same_features() {
    let data = motion_model::testdata::need_data();
    let mut rng = motion_model::rng::SplitMix64::new(5);
    for rel in
        ["bandai-namco-1/dataset-1_walk_normal_001.bvh", "cmu-asf-amc/02_01.amc", "bvh-zoo/xia_neutral_01_000.bvh"]
    {
        let path = data.join(rel);
        let clip = read_clip(&path, None, None).unwrap();
        let a = features_of(&clip, &path);
        // One turn for every joint: the whole rest pose turned (as
        // Bandai-Namco's lies along +X while CMU's stands).
        let axis = DVec3::new(rng.normal(), rng.normal(), rng.normal()).normalize();
        let q = vec![DQuat::from_axis_angle(axis, rng.range(0.5, 3.0)); clip.n_joints()];
        let b = features_of(&clip.re_axed(&q), &path);
        let mut worst = 0.0f64;
        for l in Level::ALL {
            for (ra, rb) in a[&l].iter().zip(&b[&l]) {
                for (x, y) in ra.iter().zip(rb) {
                    worst = worst.max((x - y).abs());
                }
            }
        }
        assert!(worst < 1e-6, "{rel}: max difference {worst}");
    }
}

/// The options of the paper's rotation family, which these tests are about.
fn paper() -> ParseOptions {
    ParseOptions { features: mocap_parse::FeatureOptions::paper(), ..Default::default() }
}
