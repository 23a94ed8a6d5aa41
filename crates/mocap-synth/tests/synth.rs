//! The synthetic library checked from the outside: the BVH text is read
//! by a minimal reader and forward kinematics written here, independent of
//! the generator's own code (and of the crate's parser, which gets its own
//! test at the end).

use mocap_synth::{self as synth, SynthClass, SynthClip, SynthOptions};
use std::collections::BTreeMap;
use std::path::Path;

// --- an independent minimal BVH reader and FK --------------------------------

struct Joint {
    name: String,
    parent: Option<usize>,
    offset: [f64; 3],
    channels: Vec<String>,
}

struct Bvh {
    joints: Vec<Joint>,
    frame_time: f64,
    rows: Vec<Vec<f64>>,
}

/// Reads BVH text, asserting well-formedness on the way: balanced braces,
/// `Frames:` equal to the number of rows, every row as long as the sum of
/// the CHANNELS counts, every number finite.
fn read(text: &str, file: &str) -> Bvh {
    let (head, motion) = text.split_once("\nMOTION\n").unwrap_or_else(|| panic!("{file}: no MOTION"));
    let toks: Vec<&str> = head.split_whitespace().collect();
    assert_eq!(toks[0], "HIERARCHY", "{file}");
    let mut joints: Vec<Joint> = Vec::new();
    let mut stack: Vec<usize> = Vec::new();
    let mut i = 1;
    while i < toks.len() {
        match toks[i] {
            "ROOT" | "JOINT" => {
                assert_eq!(toks[i] == "ROOT", joints.is_empty(), "{file}: ROOT first and once");
                joints.push(Joint {
                    name: toks[i + 1].into(),
                    parent: stack.last().copied(),
                    offset: [0.0; 3],
                    channels: vec![],
                });
                i += 2;
            }
            "End" => {
                assert_eq!(toks[i + 1], "Site");
                let p = *stack.last().unwrap();
                joints.push(Joint {
                    name: format!("{}_End", joints[p].name),
                    parent: Some(p),
                    offset: [0.0; 3],
                    channels: vec![],
                });
                i += 2;
            }
            "{" => {
                stack.push(joints.len() - 1);
                i += 1;
            }
            "}" => {
                stack.pop().expect("balanced braces");
                i += 1;
            }
            "OFFSET" => {
                let j = joints.last_mut().unwrap();
                for k in 0..3 {
                    j.offset[k] = toks[i + 1 + k].parse().unwrap();
                }
                i += 4;
            }
            "CHANNELS" => {
                let n: usize = toks[i + 1].parse().unwrap();
                let j = joints.last_mut().unwrap();
                j.channels = toks[i + 2..i + 2 + n].iter().map(|s| s.to_string()).collect();
                i += 2 + n;
            }
            t => panic!("{file}: unexpected token {t}"),
        }
    }
    assert!(stack.is_empty(), "{file}: unbalanced braces");
    let mut lines = motion.lines();
    let frames: usize = lines.next().unwrap().strip_prefix("Frames: ").unwrap().parse().unwrap();
    let frame_time: f64 = lines.next().unwrap().strip_prefix("Frame Time: ").unwrap().parse().unwrap();
    let n_ch: usize = joints.iter().map(|j| j.channels.len()).sum();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| {
            let r: Vec<f64> = l.split(' ').map(|v| v.parse::<f64>().unwrap()).collect();
            assert_eq!(r.len(), n_ch, "{file}: row length");
            assert!(r.iter().all(|v| v.is_finite()));
            r
        })
        .collect();
    assert_eq!(rows.len(), frames, "{file}: Frames: vs rows");
    assert!(text.ends_with('\n'));
    Bvh { joints, frame_time, rows }
}

type M3 = [[f64; 3]; 3];

fn mul(a: &M3, b: &M3) -> M3 {
    let mut c = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            c[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    c
}

fn apply(a: &M3, v: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| (0..3).map(|k| a[i][k] * v[k]).sum())
}

fn axis_rot(axis: char, deg: f64) -> M3 {
    let (s, c) = deg.to_radians().sin_cos();
    match axis {
        'X' => [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]],
        'Y' => [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]],
        'Z' => [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]],
        _ => unreachable!(),
    }
}

/// World positions of every joint in every frame; channels compose in the
/// order listed (BVH convention), positions replace the offset.
fn fk(b: &Bvh) -> Vec<Vec<[f64; 3]>> {
    b.rows
        .iter()
        .map(|row| {
            let mut pos = vec![[0.0; 3]; b.joints.len()];
            let mut rot = vec![[[0.0; 3]; 3]; b.joints.len()];
            let mut k = 0;
            for (j, jt) in b.joints.iter().enumerate() {
                let mut r: M3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
                let mut off = jt.offset;
                for ch in &jt.channels {
                    let axis = ch.chars().next().unwrap();
                    if ch.ends_with("position") {
                        off["XYZ".find(axis).unwrap()] = row[k];
                    } else {
                        r = mul(&r, &axis_rot(axis, row[k]));
                    }
                    k += 1;
                }
                match jt.parent {
                    None => {
                        pos[j] = off;
                        rot[j] = r;
                    }
                    Some(p) => {
                        let d = apply(&rot[p], off);
                        pos[j] = [0, 1, 2].map(|i| pos[p][i] + d[i]);
                        rot[j] = mul(&rot[p], &r);
                    }
                }
            }
            pos
        })
        .collect()
}

fn idx(b: &Bvh, name: &str) -> usize {
    b.joints.iter().position(|j| j.name == name).unwrap_or_else(|| panic!("no joint {name}"))
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// What the tests measure on one clip, from its FK.
struct Measured {
    /// Leg length (thigh + shank offsets) over the base skeleton's 83 cm.
    size: f64,
    /// Lowest of the foot joints (ankle, ball, toe tip) per frame, cm.
    lowest: Vec<f64>,
    /// Ground-plane speed of the root, first to last frame, m/s.
    speed: f64,
    /// Cosine between the root's displacement and the mean facing direction.
    along_facing: f64,
    /// Unwrapped facing change from first to last frame, degrees, and the
    /// largest change between two frames.
    turn_deg: f64,
    max_step_deg: f64,
    /// Root height range, cm.
    root_min: f64,
    root_rest: f64,
    /// Highest hand over the head joint, cm.
    hand_over_head: f64,
    /// Highest ankle, cm.
    ankle_max: f64,
}

fn measure(b: &Bvh) -> Measured {
    let p = fk(b);
    let feet: Vec<usize> =
        ["LeftFoot", "LeftToeBase", "LeftToeBase_End", "RightFoot", "RightToeBase", "RightToeBase_End"]
            .iter()
            .map(|n| idx(b, n))
            .collect();
    let (lh, rh, root) = (idx(b, "LeftUpLeg"), idx(b, "RightUpLeg"), 0);
    let size = (norm(b.joints[idx(b, "LeftLeg")].offset) + norm(b.joints[idx(b, "LeftFoot")].offset)) / 83.0;
    let lowest: Vec<f64> = p.iter().map(|f| feet.iter().map(|&j| f[j][1]).fold(f64::INFINITY, f64::min)).collect();
    // Facing: left hip minus right hip, crossed with up (x, z) -> (z·1, −x) … i.e.
    // (lx, lz) × Y = (−lz, lx) with the character's left on +X facing +Z.
    let facing: Vec<[f64; 2]> = p
        .iter()
        .map(|f| {
            let l = [f[lh][0] - f[rh][0], f[lh][2] - f[rh][2]];
            let n = (l[0] * l[0] + l[1] * l[1]).sqrt();
            [-l[1] / n, l[0] / n]
        })
        .collect();
    let n = p.len();
    let disp = [p[n - 1][root][0] - p[0][root][0], p[n - 1][root][2] - p[0][root][2]];
    let dist = (disp[0] * disp[0] + disp[1] * disp[1]).sqrt();
    let secs = (n - 1) as f64 * b.frame_time;
    let mean = facing.iter().fold([0.0, 0.0], |a, f| [a[0] + f[0], a[1] + f[1]]);
    let mn = (mean[0] * mean[0] + mean[1] * mean[1]).sqrt();
    let along_facing = if dist > 1e-9 { (disp[0] * mean[0] + disp[1] * mean[1]) / dist / mn } else { 0.0 };
    let mut turn = 0.0f64;
    let mut max_step = 0.0f64;
    for w in facing.windows(2) {
        // Positive from +Z towards +X (counter-clockwise seen from above,
        // the sign of the clip's turn rate).
        let d = (w[0][1] * w[1][0] - w[0][0] * w[1][1]).atan2(w[0][0] * w[1][0] + w[0][1] * w[1][1]).to_degrees();
        turn += d;
        max_step = max_step.max(d.abs());
    }
    let head = idx(b, "Head");
    let hands = [idx(b, "LeftHand"), idx(b, "RightHand")];
    let ankles = [idx(b, "LeftFoot"), idx(b, "RightFoot")];
    Measured {
        size,
        lowest,
        speed: dist / 100.0 / secs,
        along_facing,
        turn_deg: turn,
        max_step_deg: max_step,
        root_min: p.iter().map(|f| f[root][1]).fold(f64::INFINITY, f64::min),
        root_rest: 99.0 * size,
        hand_over_head: p
            .iter()
            .map(|f| hands.iter().map(|&h| f[h][1] - f[head][1]).fold(f64::MIN, f64::max))
            .fold(f64::MIN, f64::max),
        ankle_max: p.iter().map(|f| ankles.iter().map(|&a| f[a][1]).fold(f64::MIN, f64::max)).fold(f64::MIN, f64::max),
    }
}

fn library() -> Vec<(SynthClip, String)> {
    synth::plan(&SynthOptions::default())
        .unwrap()
        .into_iter()
        .map(|c| {
            let t = synth::clip_bvh_text(&c);
            (c, t)
        })
        .collect()
}

fn tmp(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(&format!("synth-{name}-")).tempdir().unwrap()
}

fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            (p.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read(&p).unwrap())
        })
        .collect()
}

// --- the tests -------------------------------------------------------------

#[test]
fn same_options_give_the_same_bytes_and_another_seed_does_not() {
    let opts = SynthOptions { per_class: 2, ..SynthOptions::default() };
    let (a, b, c) = (tmp("a"), tmp("b"), tmp("c"));
    synth::generate(a.path(), &opts).unwrap();
    synth::generate(b.path(), &opts).unwrap();
    let (fa, fb) = (files(a.path()), files(b.path()));
    assert_eq!(fa.len(), 17, "16 clips and labels.csv");
    assert_eq!(fa, fb);
    // And in memory: the same text as on disk.
    let clips = synth::plan(&opts).unwrap();
    let mut buf = Vec::new();
    synth::write_bvh(&mut buf, &clips[3]).unwrap();
    assert_eq!(buf, fa[&clips[3].file]);
    assert_eq!(synth::clip_bvh_text(&clips[3]).as_bytes(), &buf[..]);

    synth::generate(c.path(), &SynthOptions { seed: opts.seed + 1, ..opts.clone() }).unwrap();
    let fc = files(c.path());
    assert_eq!(fa.keys().collect::<Vec<_>>(), fc.keys().collect::<Vec<_>>(), "same file names");
    let differ = fa.iter().filter(|(k, v)| k.ends_with(".bvh") && fc[*k] != **v).count();
    assert_eq!(differ, 16, "every clip changes with the seed");
    // No temporary files left behind by the atomic writer.
    assert!(fa.keys().all(|k| !k.starts_with('.')));
}

#[test]
fn every_class_has_per_class_clips_and_labels_csv_lists_them() {
    let opts = SynthOptions { per_class: 3, ..SynthOptions::default() };
    let dir = tmp("labels");
    let clips = synth::generate(dir.path(), &opts).unwrap();
    let mut rdr = csv::Reader::from_path(dir.path().join("labels.csv")).unwrap();
    assert_eq!(rdr.headers().unwrap().iter().collect::<Vec<_>>(), ["file", "label", "style"]);
    let rows: Vec<Vec<String>> = rdr.records().map(|r| r.unwrap().iter().map(String::from).collect()).collect();
    assert_eq!(rows.len(), 24);
    let mut per_label: BTreeMap<&str, usize> = BTreeMap::new();
    for (row, clip) in rows.iter().zip(&clips) {
        assert_eq!(row[0], clip.file);
        assert_eq!(row[1], clip.class.name());
        assert_eq!(row[2], clip.style.name());
        assert!(["normal", "tired", "energetic"].contains(&row[2].as_str()));
        assert!(row[0].starts_with(&format!("synth_{}_", row[1])) && row[0].ends_with(".bvh"));
        assert!(dir.path().join(&row[0]).is_file());
        *per_label.entry(row[1].as_str()).or_default() += 1;
    }
    let want = ["walk", "run", "walk-back", "turn", "jump", "squat", "wave", "kick"];
    assert_eq!(per_label.len(), 8);
    for l in want {
        assert_eq!(per_label[l], 3, "{l}");
    }
    // Nothing in the folder that labels.csv does not list.
    assert_eq!(files(dir.path()).len(), rows.len() + 1);
}

#[test]
fn styles_vary_within_classes() {
    let clips = synth::plan(&SynthOptions::default()).unwrap();
    for class in SynthClass::ALL {
        let of: Vec<_> = clips.iter().filter(|c| c.class == class).collect();
        let styles: std::collections::BTreeSet<_> = of.iter().map(|c| c.style).collect();
        assert!(styles.len() >= 2, "{class:?} has one style");
        let (lo, hi) = of.iter().fold((f64::MAX, f64::MIN), |(lo, hi), c| (lo.min(c.scale), hi.max(c.scale)));
        assert!(hi - lo > 0.15, "{class:?} body sizes {lo}..{hi}");
    }
}

#[test]
fn bvh_is_well_formed_with_the_cmu_hierarchy() {
    let cmu = [
        "Hips",
        "LHipJoint",
        "LeftUpLeg",
        "LeftLeg",
        "LeftFoot",
        "LeftToeBase",
        "LeftToeBase_End",
        "RHipJoint",
        "RightUpLeg",
        "RightLeg",
        "RightFoot",
        "RightToeBase",
        "RightToeBase_End",
        "LowerBack",
        "Spine",
        "Spine1",
        "Neck",
        "Neck1",
        "Head",
        "Head_End",
        "LeftShoulder",
        "LeftArm",
        "LeftForeArm",
        "LeftHand",
        "LeftFingerBase",
        "LeftHandIndex1",
        "LeftHandIndex1_End",
        "LThumb",
        "LThumb_End",
        "RightShoulder",
        "RightArm",
        "RightForeArm",
        "RightHand",
        "RightFingerBase",
        "RightHandIndex1",
        "RightHandIndex1_End",
        "RThumb",
        "RThumb_End",
    ];
    for (clip, text) in library() {
        let b = read(&text, &clip.file);
        let names: Vec<&str> = b.joints.iter().map(|j| j.name.as_str()).collect();
        assert_eq!(names, cmu, "{}", clip.file);
        assert_eq!(b.joints[0].channels.join(" "), "Xposition Yposition Zposition Zrotation Yrotation Xrotation");
        for j in &b.joints[1..] {
            let want = if j.name.ends_with("_End") { "" } else { "Zrotation Yrotation Xrotation" };
            assert_eq!(j.channels.join(" "), want, "{} {}", clip.file, j.name);
        }
        assert_eq!(b.rows.len(), clip.frames);
        assert!((1.0 / b.frame_time - clip.fps).abs() < 1e-6);
        let secs = clip.frames as f64 / clip.fps;
        assert!((1.9..=5.6).contains(&secs), "{} lasts {secs} s", clip.file);
        // Rotation channels are wrapped into (−180°, 180°].
        for r in &b.rows {
            assert!(r[3..].iter().all(|a| *a > -180.0 - 1e-6 && *a <= 180.0 + 1e-6));
        }
    }
}

#[test]
fn feet_stay_on_the_ground_and_jumps_leave_it() {
    for (clip, text) in library() {
        let m = measure(&read(&text, &clip.file));
        let near = m.lowest.iter().filter(|y| y.abs() < 4.0).count() as f64 / m.lowest.len() as f64;
        let below = m.lowest.iter().cloned().fold(f64::INFINITY, f64::min);
        assert!(below > -1.0, "{}: a foot {below} cm under the floor", clip.file);
        let highest = m.lowest.iter().cloned().fold(f64::MIN, f64::max);
        match clip.class {
            SynthClass::Jump => {
                assert!(near > 0.4, "{}: on the ground in {near} of the frames", clip.file);
                assert!(highest > 8.0 * m.size, "{}: both feet at most {highest} cm up", clip.file);
            }
            // A run has short flights.
            SynthClass::Run => assert!(near > 0.6, "{}: on the ground in {near} of the frames", clip.file),
            _ => {
                assert!(near > 0.95, "{}: on the ground in {near} of the frames", clip.file);
                assert!(highest < 5.0, "{}: floats {highest} cm", clip.file);
            }
        }
    }
}

#[test]
fn travel_speed_and_direction_fit_the_class() {
    let mut walk_max = 0.0f64;
    let mut run_min = f64::MAX;
    for (clip, text) in library() {
        let m = measure(&read(&text, &clip.file));
        let v = m.speed / m.size;
        assert!((m.size - clip.scale).abs() < 1e-6);
        match clip.class {
            SynthClass::Walk => {
                assert!((0.8..=2.0).contains(&v), "{}: walks {v} m/s per body size", clip.file);
                assert!(m.along_facing > 0.95, "{}: walks {} off its facing", clip.file, m.along_facing);
                walk_max = walk_max.max(v);
            }
            SynthClass::Run => {
                assert!(v > 2.0 && v < 5.0, "{}: runs {v} m/s per body size", clip.file);
                assert!(m.along_facing > 0.95, "{}", clip.file);
                run_min = run_min.min(v);
            }
            SynthClass::WalkBack => {
                assert!((0.3..=1.3).contains(&v), "{}: walks back {v}", clip.file);
                assert!(m.along_facing < -0.95, "{}: travels {} along its facing", clip.file, m.along_facing);
            }
            SynthClass::Turn => {
                let rate = m.turn_deg.abs() / ((clip.frames - 1) as f64 / clip.fps);
                assert!((35.0..=135.0).contains(&rate), "{}: turns {rate} °/s", clip.file);
                assert!(m.turn_deg.signum() == clip.turn_rate_deg.signum());
            }
            SynthClass::Jump => assert!(v < 0.6, "{}", clip.file),
            SynthClass::Squat | SynthClass::Wave | SynthClass::Kick => {
                assert!(m.speed < 0.1, "{}: a standing clip drifts {} m/s", clip.file, m.speed)
            }
        }
        if !matches!(clip.class, SynthClass::Turn) {
            assert!(m.turn_deg.abs() < 30.0, "{}: turns {}°", clip.file, m.turn_deg);
        }
        // Continuous in time: the body never snaps round between frames.
        assert!(m.max_step_deg < 15.0, "{}: facing jumps {}° in a frame", clip.file, m.max_step_deg);
    }
    assert!(run_min > walk_max, "slowest run {run_min} vs fastest walk {walk_max}");
}

#[test]
fn supporting_feet_do_not_slide() {
    // Gaits: while a foot's ball stays on the floor (under 1.5 cm) it
    // carries the body, so over the middle of the stretch it moves a small fraction of what the body moves. A
    // root moved at constant speed over sine-driven legs slid its stance
    // feet at 60 % of its speed.
    // Standing classes: the supporting balls stay within 5 cm of where
    // they started, all clip long.
    let dist = |a: &[f64; 3], b: &[f64; 3]| ((a[0] - b[0]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
    for (clip, text) in library() {
        let b = read(&text, &clip.file);
        let p = fk(&b);
        let balls = [idx(&b, "LeftToeBase"), idx(&b, "RightToeBase")];
        match clip.class {
            SynthClass::Walk | SynthClass::WalkBack | SynthClass::Run | SynthClass::Turn => {
                // The middle of the support: touch-down and lift-off roll
                // the ball for up to 4 frames (a run's stance is short).
                let (min_len, trim) = if clip.class == SynthClass::Run { (5, 1) } else { (12, 4) };
                let mut ratios = Vec::new();
                let mut on_floor = 0;
                for j in balls {
                    let mut f = 0;
                    while f < p.len() {
                        if p[f][j][1] >= 1.5 {
                            f += 1;
                            continue;
                        }
                        let s = f;
                        while f < p.len() && p[f][j][1] < 1.5 {
                            f += 1;
                        }
                        on_floor += f - s;
                        if f - s >= min_len {
                            let (a, e) = (s + trim, f - 1 - trim);
                            let body = dist(&p[e][0], &p[a][0]);
                            if body > 5.0 {
                                ratios.push(dist(&p[e][j], &p[a][j]) / body);
                            }
                        }
                    }
                }
                // Runs fly and land on the heel: fewer frames on the ball.
                let share = if clip.class == SynthClass::Run { 5 } else { 2 };
                assert!(on_floor > b.rows.len() / share, "{}: feet rarely on the floor", clip.file);
                if clip.speed < 0.3 {
                    continue; // turning on the spot: the body hardly moves
                }
                assert!(!ratios.is_empty(), "{}: no support of {min_len} frames", clip.file);
                ratios.sort_by(f64::total_cmp);
                let median = ratios[ratios.len() / 2];
                // A turning foot pivots about its contact, which is not
                // exactly the ball.
                let limit = if clip.class == SynthClass::Turn { 0.25 } else { 0.1 };
                assert!(median < limit, "{}: the supporting foot moves {median} of the body's way", clip.file);
            }
            SynthClass::Squat | SynthClass::Wave | SynthClass::Kick => {
                let support: Vec<usize> = match clip.class {
                    SynthClass::Kick => balls.into_iter().filter(|&j| p.iter().all(|f| f[j][1] < 3.0)).collect(),
                    _ => balls.to_vec(),
                };
                assert!(!support.is_empty(), "{}: no foot stays down", clip.file);
                for j in support {
                    let worst = p.iter().map(|f| dist(&f[j], &p[0][j])).fold(0.0, f64::max);
                    assert!(worst < 5.0, "{}: a standing foot wanders {worst} cm", clip.file);
                }
            }
            SynthClass::Jump => {}
        }
    }
}

#[test]
fn standing_classes_show_their_action() {
    for (clip, text) in library() {
        let m = measure(&read(&text, &clip.file));
        match clip.class {
            SynthClass::Squat => {
                assert!(m.root_min < 0.8 * m.root_rest, "{}: hips down to {} of {}", clip.file, m.root_min, m.root_rest)
            }
            SynthClass::Wave => {
                assert!(m.hand_over_head > 0.0, "{}: hand {} cm over the head", clip.file, m.hand_over_head)
            }
            SynthClass::Kick => assert!(m.ankle_max > 45.0 * m.size, "{}: ankle up to {}", clip.file, m.ankle_max),
            SynthClass::Walk => {
                assert!(m.hand_over_head < -20.0, "{}: hand {}", clip.file, m.hand_over_head);
                assert!(m.ankle_max < 35.0 * m.size, "{}: ankle {}", clip.file, m.ankle_max);
                assert!(m.root_min > 0.85 * m.root_rest, "{}: root {} of {}", clip.file, m.root_min, m.root_rest);
            }
            _ => {}
        }
    }
}

#[test]
fn root_channels_cross_180_degrees_while_the_motion_stays_continuous() {
    let mut crossing = 0;
    for (clip, text) in library() {
        let b = read(&text, &clip.file);
        let wraps = b.rows.windows(2).any(|w| (3..6).any(|k| (w[1][k] - w[0][k]).abs() > 180.0));
        if wraps {
            crossing += 1;
        }
        // Between wraps, channels move smoothly: no jump of 60°–300°
        // (which would be a switch of Euler solution), except near gimbal
        // lock (the middle Y angle near ±90°), where Z and X legitimately
        // spin fast.
        for w in b.rows.windows(2) {
            for k in 3..w[0].len() {
                let y = 3 + (k - 3) / 3 * 3 + 1;
                if w[0][y].abs() > 75.0 || w[1][y].abs() > 75.0 {
                    continue;
                }
                let d = (w[1][k] - w[0][k]).abs();
                assert!(!(60.0..300.0).contains(&d), "{}: channel {k} jumps {d}°", clip.file);
            }
        }
    }
    assert!(crossing >= 3, "only {crossing} clips cross ±180°");
}

#[test]
fn every_clip_parses_and_maps_with_features_that_fit_the_class() {
    let dir = tmp("parse");
    let clips = synth::generate(dir.path(), &SynthOptions::default()).unwrap();
    let opts = mocap_parse::ParseOptions::default();
    let mut mean_fwd: BTreeMap<SynthClass, Vec<f64>> = BTreeMap::new();
    for c in &clips {
        let m =
            mocap_parse::parse_motion(&dir.path().join(&c.file), &opts).unwrap_or_else(|e| panic!("{}: {e}", c.file));
        assert_eq!(m.id, c.file);
        assert_eq!(m.frames, c.frames);
        assert!((m.fps - c.fps).abs() < 1e-6);
        m.validate().unwrap();
        // Mapped by the built-in table of the CMU conversions, onto all 16
        // canonical joints (a missing one is an error above).
        assert_eq!(m.meta["skeleton"], "cmu-bvh", "{}", c.file);
        for level in motion_model::Level::ALL {
            assert_eq!(
                m.level(level)[0].len(),
                // position + trajectory + shape + support (the default families).
                if level == motion_model::Level::L1 { 7 } else { 6 * level.joints().count() }
            );
        }
        let l1 = m.level(motion_model::Level::L1);
        let n = l1.len() as f64;
        let fwd = l1.iter().map(|r| r[2]).sum::<f64>() / n;
        let yaw = l1.iter().map(|r| r[3]).sum::<f64>() / n;
        if c.class == SynthClass::Turn {
            assert!(yaw.abs() > 0.6 && yaw.signum() == c.turn_rate_deg.signum(), "{}: yaw rate {yaw}", c.file);
        } else {
            assert!(yaw.abs() < 0.3, "{}: yaw rate {yaw}", c.file);
        }
        mean_fwd.entry(c.class).or_default().push(fwd);
    }
    let range = |k: SynthClass| {
        let v = &mean_fwd[&k];
        (v.iter().cloned().fold(f64::MAX, f64::min), v.iter().cloned().fold(f64::MIN, f64::max))
    };
    // In body sizes per second, in the root's heading frame.
    let (walk, run, back) = (range(SynthClass::Walk), range(SynthClass::Run), range(SynthClass::WalkBack));
    assert!(walk.0 > 0.8 && walk.1 < 2.5, "walk {walk:?}");
    assert!(run.0 > walk.1, "run {run:?} vs walk {walk:?}");
    assert!(back.1 < -0.3, "walk-back {back:?}");
}

#[test]
#[ignore = "needs MOCAP_DATA"]
fn the_hierarchy_is_that_of_the_cmu_conversion_on_disk() {
    let dir = motion_model::testdata::need_data_set("bvh-zoo");
    let path = dir.join("xia_neutral_01_000.bvh");
    assert!(path.is_file(), "MOCAP_DATA is set but {} is missing", path.display());
    let real = std::fs::read_to_string(&path).unwrap();
    // The real file's header only: its motion rows are read by the parser tests.
    let head = &real[..real.find("MOTION").unwrap()];
    let real = read(&format!("{head}MOTION\nFrames: 0\nFrame Time: 0.1\n"), "xia");
    let clip = &synth::plan(&SynthOptions { per_class: 1, ..SynthOptions::default() }).unwrap()[0];
    let ours = read(&synth::clip_bvh_text(clip), &clip.file);
    let shape = |b: &Bvh| -> Vec<(String, Option<String>, String)> {
        b.joints
            .iter()
            .map(|j| (j.name.clone(), j.parent.map(|p| b.joints[p].name.clone()), j.channels.join(" ")))
            .collect()
    };
    assert_eq!(shape(&ours), shape(&real));
    // Zero offsets where the CMU conversion has them (its intermediate joints).
    for (o, r) in ours.joints.iter().zip(&real.joints) {
        if !o.name.ends_with("_End") && r.offset == [0.0; 3] {
            assert_eq!(o.offset, [0.0; 3], "{}", o.name);
        }
    }
}

#[test]
fn the_parser_reads_back_the_generated_rotations() {
    // The Euler conversion is exact up to the six written decimals: the
    // crate's BVH reader must return the generator's quaternions and root
    // positions, including where channels wrap at ±180° or sit near gimbal
    // lock.
    let opts = SynthOptions { per_class: 2, ..SynthOptions::default() };
    let names = synth::joint_names();
    let mut worst = 0.0f64;
    for c in synth::plan(&opts).unwrap() {
        let text = synth::clip_bvh_text(&c);
        let clip = mocap_parse::parse_bvh(text.as_bytes(), Path::new(&c.file)).unwrap();
        let truth = synth::clip_frames(&c);
        assert_eq!((clip.frames, truth.len()), (c.frames, c.frames));
        let cols: Vec<usize> = names.iter().map(|n| clip.skeleton.index_of(n).unwrap()).collect();
        for (f, t) in truth.iter().enumerate() {
            for (k, &j) in cols.iter().enumerate() {
                let (q, p) = clip.local(f, j);
                let angle = 2.0 * q.dot(t.rotations[k]).abs().min(1.0).acos();
                worst = worst.max(angle);
                assert!(angle < 1e-6, "{} frame {f} {}: off by {angle} rad", c.file, names[k]);
                if k == 0 {
                    assert!((p - t.root_pos).length() < 1e-5, "{} frame {f}: root {p} vs {}", c.file, t.root_pos);
                }
            }
        }
    }
    eprintln!("largest rotation error {worst:e} rad");
}
