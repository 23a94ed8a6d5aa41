//! Features of clips built in code: shapes, invariances, and the
//! documented meaning of each component.

use super::rotation::{rotation_vector, swing_from_up};
use super::*;
use crate::skeleton::Joint;
use frames::PARENT;
use std::f64::consts::{FRAC_PI_2, PI, TAU};

#[test]
fn parent_table_matches_the_canonical_names() {
    for (i, j) in CANON_JOINTS.iter().enumerate() {
        assert_eq!(PARENT[i].map(|p| CANON_JOINTS[p].name), j.parent, "{}", j.name);
    }
}

#[test]
fn rotation_vector_is_axis_times_angle_and_continues_past_pi() {
    let q = DQuat::from_axis_angle(DVec3::Z, 0.5);
    assert!((rotation_vector(q) - DVec3::Z * 0.5).length() < 1e-12);
    // The other hemisphere: same rotation, angle 2π − 0.5 about the same axis.
    assert!((rotation_vector(-q) - DVec3::Z * (0.5 - TAU)).length() < 1e-12);
    let near_pi = DQuat::from_axis_angle(DVec3::X, PI - 1e-3);
    assert!((rotation_vector(near_pi).x - (PI - 1e-3)).abs() < 1e-9);
    assert_eq!(rotation_vector(DQuat::IDENTITY), DVec3::ZERO);
}

#[test]
fn tilt_is_the_swing_off_vertical() {
    let t = swing_from_up(DVec3::new(0.0, 0.5f64.sqrt(), 0.5f64.sqrt()));
    assert!((t - DVec3::X * (PI / 4.0)).length() < 1e-12, "{t}");
    assert_eq!(swing_from_up(DVec3::Y), DVec3::ZERO);
}

// ---- clips built in code -------------------------------------------

/// A CMU-BVH-like body, Y-up, facing +Z, bone lengths in `unit`s; joint
/// frames aligned with the world at rest.
pub(crate) fn body(unit: f64) -> Skeleton {
    let mut joints: Vec<Joint> = Vec::new();
    let mut add = |name: &str, parent: Option<&str>, o: [f64; 3], end: bool| {
        let parent = parent.map(|p| joints.iter().position(|j: &Joint| j.name == p).unwrap());
        joints.push(Joint { name: name.into(), parent, offset: DVec3::from_array(o) * unit, end_site: end });
    };
    add("Hips", None, [0.0, 0.0, 0.0], false);
    for (s, x) in [("Left", 1.0), ("Right", -1.0)] {
        add(&format!("{s}UpLeg"), Some("Hips"), [0.1 * x, -0.05, 0.0], false);
        add(&format!("{s}Leg"), Some(&format!("{s}UpLeg")), [0.0, -0.45, 0.0], false);
        add(&format!("{s}Foot"), Some(&format!("{s}Leg")), [0.0, -0.42, 0.0], false);
        add(&format!("{s}Toe"), Some(&format!("{s}Foot")), [0.0, -0.05, 0.12], true);
    }
    add("Spine", Some("Hips"), [0.0, 0.1, 0.0], false);
    add("Spine1", Some("Spine"), [0.0, 0.25, 0.0], false);
    add("Neck", Some("Spine1"), [0.0, 0.2, 0.0], false);
    add("Head", Some("Neck"), [0.0, 0.1, 0.0], false);
    add("Head_End", Some("Head"), [0.0, 0.15, 0.0], true);
    for (s, x) in [("Left", 1.0), ("Right", -1.0)] {
        add(&format!("{s}Shoulder"), Some("Spine1"), [0.05 * x, 0.17, 0.0], false);
        add(&format!("{s}Arm"), Some(&format!("{s}Shoulder")), [0.12 * x, 0.0, 0.0], false);
        add(&format!("{s}ForeArm"), Some(&format!("{s}Arm")), [0.28 * x, 0.0, 0.0], false);
        add(&format!("{s}Hand"), Some(&format!("{s}ForeArm")), [0.25 * x, 0.0, 0.0], false);
        add(&format!("{s}Hand_End"), Some(&format!("{s}Hand")), [0.08 * x, 0.0, 0.0], true);
    }
    Skeleton { joints }
}

/// A walk-like clip on `body(unit)`: the root moves forward (+Z) at
/// `speed` units/s turning slowly, and every joint swings.
pub(crate) fn walk(unit: f64, frames: usize, speed: f64) -> Clip {
    let skeleton = body(unit);
    let nj = skeleton.joints.len();
    let fps = 30.0;
    let mut local_rot = Vec::new();
    let mut local_trans = Vec::new();
    for f in 0..frames {
        let t = f as f64 / fps;
        for (j, joint) in skeleton.joints.iter().enumerate() {
            let ph = t * 6.0 + j as f64 * 0.7;
            let (r, tr) = if j == 0 {
                let yaw = 0.3 * t;
                let r = DQuat::from_rotation_y(yaw) * DQuat::from_rotation_x(0.05 * ph.sin());
                (r, DVec3::new(0.2 * unit * t.sin(), unit * (0.95 + 0.02 * ph.cos()), speed * t))
            } else if joint.end_site {
                (DQuat::IDENTITY, joint.offset)
            } else if joint.name.ends_with("Leg") && !joint.name.ends_with("UpLeg") {
                // Knees bend one way only, as real knees do.
                (DQuat::from_rotation_x(0.5 + 0.4 * ph.sin()), joint.offset)
            } else {
                let r = DQuat::from_euler(glam::EulerRot::ZXY, 0.2 * ph.sin(), 0.4 * ph.cos(), 0.15 * (ph * 1.3).sin());
                (r, joint.offset)
            };
            local_rot.push(r);
            local_trans.push(tr);
        }
    }
    assert_eq!(local_rot.len(), frames * nj);
    Clip { skeleton, fps, frames, local_rot, local_trans }
}

fn run(clip: &Clip, up: Option<UpAxis>) -> Analysis {
    let map = resolve(&clip.skeleton, None, Path::new("t.bvh")).unwrap();
    analyse(clip, &forward_kinematics(clip), &map, up, Path::new("t.bvh")).unwrap()
}

fn max_diff(a: &Analysis, b: &Analysis) -> f64 {
    let mut m = 0.0f64;
    for l in Level::ALL {
        for (ra, rb) in a.features[&l].iter().zip(&b.features[&l]) {
            for (x, y) in ra.iter().zip(rb) {
                m = m.max((x - y).abs());
            }
        }
    }
    m
}

/// Applies a world transform (rotation `q`, translation `t`) to a clip.
fn moved(clip: &Clip, q: DQuat, t: DVec3) -> Clip {
    let mut c = clip.clone();
    let nj = c.n_joints();
    for f in 0..c.frames {
        c.local_rot[f * nj] = q * c.local_rot[f * nj];
        c.local_trans[f * nj] = q * c.local_trans[f * nj] + t;
    }
    c
}

#[test]
fn features_have_the_documented_shape() {
    let a = run(&walk(1.0, 40, 1.3), None);
    let dims: Vec<usize> = Level::ALL.iter().map(|l| a.features[l][0].len()).collect();
    assert_eq!(dims, vec![6, 9, 15, 15, 6]);
    assert!(Level::ALL.iter().all(|l| a.features[l].len() == 40));
    assert_eq!(a.up, UpAxis::Y);
    // Leg length: 0.45 + 0.42 units.
    assert!((a.body_size - 0.87).abs() < 1e-9, "{}", a.body_size);
}

#[test]
fn rotating_about_up_and_translating_changes_nothing() {
    let clip = walk(1.0, 50, 1.3);
    let a = run(&clip, None);
    for (yaw, t) in [(1.0, DVec3::new(3.0, 0.0, -7.0)), (-2.9, DVec3::new(-100.0, 0.5, 40.0)), (PI, DVec3::ZERO)] {
        let b = run(&moved(&clip, DQuat::from_rotation_y(yaw), t), None);
        let d = max_diff(&a, &b);
        assert!(d < 1e-5, "yaw {yaw}: max feature difference {d}");
    }
    // Raised off the floor: nothing changes either (only velocities enter L1).
    let b = run(&moved(&clip, DQuat::IDENTITY, DVec3::Y * 5.0), None);
    assert!(max_diff(&a, &b) < 1e-9);
}

#[test]
fn units_and_z_up_do_not_change_features() {
    let a = run(&walk(1.0, 40, 1.3), None);
    // Centimetres (bones and speed ×100) give the same body-size features.
    let b = run(&walk(100.0, 40, 130.0), None);
    assert!(max_diff(&a, &b) < 1e-6, "{}", max_diff(&a, &b));
    assert!((b.body_size - 87.0).abs() < 1e-6);
    // The same clip stored Z-up (offsets and motion) is detected from
    // its rest pose and turned back.
    let z_up = z_up_version(&walk(1.0, 40, 1.3));
    let c = run(&z_up, None);
    assert_eq!(c.up, UpAxis::Z);
    assert!(max_diff(&a, &c) < 1e-6, "{}", max_diff(&a, &c));
    // Forcing the wrong axis does change them (the override is honoured).
    let d = run(&z_up, Some(UpAxis::Y));
    assert!(max_diff(&a, &d) > 0.1);
    // A rest pose that says nothing (turned as a whole, like
    // Bandai-Namco's): the motion decides.
    let garbled = moved(&re_axed_with(&walk(1.0, 40, 1.3), 3, true), DQuat::from_rotation_x(FRAC_PI_2), DVec3::ZERO);
    assert_eq!(rest_up(&garbled.skeleton, &resolve(&garbled.skeleton, None, Path::new("t")).unwrap()), None);
    let e = run(&garbled, None);
    assert_eq!(e.up, UpAxis::Z);
    assert!(max_diff(&a, &e) < 1e-6, "{}", max_diff(&a, &e));
    // Lying down on a Y-up skeleton stays Y-up (the motion alone would say Z).
    let lying = moved(&walk(1.0, 40, 0.0), DQuat::from_rotation_x(FRAC_PI_2), DVec3::ZERO);
    assert_eq!(run(&lying, None).up, UpAxis::Y);
}

/// The clip as a Z-up exporter writes it: offsets and motion turned by
/// +90° about X (Y → Z).
fn z_up_version(clip: &Clip) -> Clip {
    let q = DQuat::from_rotation_x(FRAC_PI_2);
    let mut c = clip.clone();
    for j in c.skeleton.joints.iter_mut() {
        j.offset = q * j.offset;
    }
    for (r, t) in c.local_rot.iter_mut().zip(c.local_trans.iter_mut()) {
        *r = q * *r * q.inverse();
        *t = q * *t;
    }
    c
}

#[test]
fn root_velocity_is_in_the_heading_frame_in_body_sizes() {
    let fps = 30.0;
    let skeleton = body(2.0);
    let nj = skeleton.joints.len();
    let frames = 20;
    // Walks along world +X at 3 units/s, facing +X (yaw +90°), no limb motion.
    let mut c = Clip { skeleton, fps, frames, local_rot: vec![], local_trans: vec![] };
    for f in 0..frames {
        for (j, joint) in c.skeleton.joints.iter().enumerate() {
            if j == 0 {
                c.local_rot.push(DQuat::from_rotation_y(FRAC_PI_2));
                c.local_trans.push(DVec3::new(3.0 * f as f64 / fps, 2.0, 0.0));
            } else {
                c.local_rot.push(DQuat::IDENTITY);
                c.local_trans.push(joint.offset);
            }
        }
    }
    assert_eq!(c.local_rot.len(), frames * nj);
    let a = run(&c, None);
    let body_size = 2.0 * 0.87;
    for row in &a.features[&Level::L1] {
        assert!(row[0].abs() < 1e-9 && row[1].abs() < 1e-9, "{row:?}");
        assert!((row[2] - 3.0 / body_size).abs() < 1e-9, "{row:?}");
        assert!(row[3].abs() < 1e-9 && row[4].abs() < 1e-9 && row[5].abs() < 1e-9, "{row:?}");
    }
    // Standing still in a T-pose: every joint rotation is zero but the
    // feet's, which turn from the shank (up) to the toe direction, 112.6°
    // about the lateral axis.
    let toe = DVec3::new(0.0, -0.05, 0.12).normalize();
    let foot = DVec3::X * toe.dot(DVec3::Y).acos();
    for l in &Level::ALL[1..] {
        for row in &a.features[l] {
            for (k, c) in (0..16).filter(|&c| CANON_JOINTS[c].level == *l).enumerate() {
                let v = DVec3::new(row[3 * k], row[3 * k + 1], row[3 * k + 2]);
                let want = if c == 9 || c == 10 { foot } else { DVec3::ZERO };
                assert!((v - want).length() < 1e-9, "{}: {v}", CANON_JOINTS[c].name);
            }
        }
    }
}

#[test]
fn turning_rate_is_the_yaw_rate() {
    let mut c = walk(1.0, 30, 0.0);
    let nj = c.n_joints();
    for f in 0..c.frames {
        c.local_rot[f * nj] = DQuat::from_rotation_y(0.8 * f as f64 / c.fps);
    }
    let a = run(&c, None);
    for row in &a.features[&Level::L1] {
        assert!((row[3] - 0.8).abs() < 1e-9, "{row:?}");
    }
}

/// Re-expresses a clip with different joint axes: joint j's frame turned
/// by a constant `q_j` (W' = W·q_j), children's offsets and all local
/// rotations adapted, so the world positions stay the same. This is what
/// another exporter (another rest convention) would have written.
/// `global`: one rotation for all joints (a rest pose turned as a whole).
fn re_axed_with(clip: &Clip, seed: u64, global: bool) -> Clip {
    let mut rng = motion_model::rng::SplitMix64::new(seed);
    let nj = clip.n_joints();
    let mut draw = || {
        let axis = DVec3::new(rng.normal(), rng.normal(), rng.normal()).normalize();
        DQuat::from_axis_angle(axis, rng.range(-PI, PI))
    };
    let q: Vec<DQuat> = if global { vec![draw(); nj] } else { (0..nj).map(|_| draw()).collect() };
    clip.re_axed(&q)
}

fn re_axed(clip: &Clip, seed: u64) -> Clip {
    re_axed_with(clip, seed, false)
}

#[test]
fn other_rest_conventions_give_the_same_features() {
    let clip = walk(1.0, 60, 1.3);
    let a = run(&clip, None);
    // A rest pose turned as a whole (Bandai-Namco's lies along +X):
    // every feature agrees, the rest-pose parts included.
    let turned = run(&re_axed_with(&clip, 11, true), None);
    let d = max_diff(&a, &turned);
    assert!(d < 1e-6, "max feature difference {d}");
    // Each joint with axes of its own: every part with position-defined
    // axes agrees (the rest-pose parts keep their bones but may differ
    // in twist, see the module docs).
    let other = re_axed(&clip, 7);
    // Same positions...
    let (fa, fb) = (forward_kinematics(&clip), forward_kinematics(&other));
    let dp = fa.world_pos.iter().zip(&fb.world_pos).map(|(x, y)| (*x - *y).length()).fold(0.0, f64::max);
    assert!(dp < 1e-9, "{dp}");
    // ...but joint axes far from the original ones.
    assert!(fa.world_rot.iter().zip(&fb.world_rot).any(|(x, y)| x.angle_between(*y) > 1.0));
    let b = run(&other, None);
    let mut worst = 0.0f64;
    for l in Level::ALL {
        let joints: Vec<usize> = (0..16).filter(|&c| CANON_JOINTS[c].level == l).collect();
        for (ra, rb) in a.features[&l].iter().zip(&b.features[&l]) {
            for (k, (x, y)) in ra.iter().zip(rb).enumerate() {
                let rest_part = l != Level::L1 && frames::is_rest_part(joints[k / 3]);
                if !rest_part {
                    worst = worst.max((x - y).abs());
                }
            }
        }
    }
    // Not exact: the original's pelvis pitch comes from its rest spine,
    // the re-axed one's (rest pose no pose) from the clip's mean spine,
    // which the swaying spine of this clip tilts by under a degree.
    assert!(worst < 0.02, "max feature difference {worst}");
    // Raw parent⁻¹·child rotations would differ a lot: the test can fail.
    let raw = |fk: &Fk, f: usize| {
        let (p, c) = (clip.skeleton.index_of("LeftUpLeg").unwrap(), clip.skeleton.index_of("LeftLeg").unwrap());
        rotation_vector(fk.rot(f, p).inverse() * fk.rot(f, c))
    };
    assert!((raw(&fa, 10) - raw(&fb, 10)).length() > 0.1);
}

#[test]
fn euler_channels_crossing_180_give_a_continuous_track() {
    // The left hip's X channel (flexion about the lateral axis) runs
    // 150° → 210°, written as Euler angles wrapped into (−180°, 180°], as
    // exporters do; the knee bends the natural way throughout.
    let mut c = walk(1.0, 61, 1.0);
    let nj = c.n_joints();
    let hip = c.skeleton.index_of("LeftUpLeg").unwrap();
    let knee = c.skeleton.index_of("LeftLeg").unwrap();
    let mut wrapped = Vec::new();
    for f in 0..c.frames {
        let mut deg = 150.0 + f as f64;
        if deg > 180.0 {
            deg -= 360.0;
        }
        wrapped.push(deg);
        c.local_rot[f * nj + hip] = DQuat::from_euler(glam::EulerRot::ZXY, 0.1, deg.to_radians(), 0.2);
        c.local_rot[f * nj + knee] = DQuat::from_rotation_x(0.3 + 0.2 * (f as f64 * 0.2).sin());
    }
    assert!(wrapped.windows(2).any(|w| (w[1] - w[0]).abs() > 300.0), "the channel does jump");
    let a = run(&c, None);
    let k = 0; // LHip is the first joint of L2
    let track: Vec<DVec3> =
        a.features[&Level::L2].iter().map(|r| DVec3::new(r[3 * k], r[3 * k + 1], r[3 * k + 2])).collect();
    let max_step = track.windows(2).map(|w| (w[1] - w[0]).length()).fold(0.0, f64::max);
    assert!(max_step < 0.1, "largest frame-to-frame step {max_step} rad");
    // And the angle really went past π.
    assert!(track.iter().any(|v| v.length() > PI + 0.1), "{:?}", track.last());
}

// ---- the position-based families ---------------------------------------

/// Every family that must not see where, which way and how big the body
/// is (all but `rotation`, tested elsewhere, and `world`).
const HEADING_FAMILIES: [Family; 6] =
    [Family::Position, Family::Velocity, Family::Direction, Family::Trajectory, Family::Shape, Family::Support];

fn run_with(clip: &Clip, families: &[Family]) -> Analysis {
    let map = resolve(&clip.skeleton, None, Path::new("t.bvh")).unwrap();
    let opts = FeatureOptions::with(families.to_vec());
    analyse_with(clip, &forward_kinematics(clip), &map, None, &opts, Path::new("t.bvh")).unwrap()
}

#[test]
fn families_sit_side_by_side_as_the_spec_says() {
    let a = run_with(&walk(1.0, 30, 1.3), &[Family::Position, Family::Trajectory, Family::World]);
    let widths = a.spec.widths();
    assert_eq!(widths, [4 + 2 + 3, 9 + 9, 15 + 15, 15 + 15, 6 + 6]);
    for l in Level::ALL {
        assert!(a.features[&l].iter().all(|r| r.len() == widths[l.index()]), "{l}");
    }
    assert_eq!(a.spec.range("world", Level::L1), Some(6..9));
    assert!(a.spec.settings.contains_key("heading_smoothing_s"));
    // The paper's family alone records no smoothing: it uses none.
    assert!(run_with(&walk(1.0, 30, 1.3), &[Family::Rotation]).spec.settings.is_empty());
}

#[test]
fn heading_families_ignore_turning_and_moving_the_clip() {
    let clip = walk(1.0, 50, 1.3);
    let a = run_with(&clip, &HEADING_FAMILIES);
    for (yaw, t) in [(1.0, DVec3::new(3.0, 0.0, -7.0)), (-2.9, DVec3::new(-100.0, 0.5, 40.0)), (PI, DVec3::ZERO)] {
        let b = run_with(&moved(&clip, DQuat::from_rotation_y(yaw), t), &HEADING_FAMILIES);
        let d = max_diff(&a, &b);
        assert!(d < 1e-5, "yaw {yaw}: max feature difference {d}");
    }
    // The world family is not invariant, by design: it is the peer's view.
    let w = |c: &Clip| run_with(c, &[Family::World]);
    assert!(max_diff(&w(&clip), &w(&moved(&clip, DQuat::from_rotation_y(1.0), DVec3::ZERO))) > 0.1);
}

#[test]
fn heading_families_ignore_the_body_size() {
    let a = run_with(&walk(1.0, 40, 1.3), &HEADING_FAMILIES);
    let b = run_with(&walk(2.0, 40, 2.6), &HEADING_FAMILIES);
    assert!(max_diff(&a, &b) < 1e-6, "{}", max_diff(&a, &b));
    // World positions are in the file's units: they double.
    let (wa, wb) = (run_with(&walk(1.0, 40, 1.3), &[Family::World]), run_with(&walk(2.0, 40, 2.6), &[Family::World]));
    let (ra, rb) = (&wa.features[&Level::L4][7], &wb.features[&Level::L4][7]);
    assert!(ra.iter().zip(rb).all(|(x, y)| (2.0 * x - y).abs() < 1e-9), "{ra:?} {rb:?}");
}

#[test]
fn velocities_are_the_finite_differences_of_positions() {
    let clip = walk(1.0, 40, 1.3);
    let a = run_with(&clip, &[Family::Position, Family::Velocity]);
    let fps = clip.fps;
    for l in Level::ALL {
        let pos = a.spec.range("position", l).unwrap();
        let vel = a.spec.range("velocity", l).unwrap();
        let rows = &a.features[&l];
        for f in 1..rows.len() - 1 {
            for (p, v) in pos.clone().zip(vel.clone()) {
                let want = (rows[f + 1][p] - rows[f - 1][p]) * fps / 2.0;
                assert!((rows[f][v] - want).abs() < 1e-9, "{l} frame {f}: {} vs {want}", rows[f][v]);
            }
        }
    }
}

#[test]
fn positions_are_pelvis_offsets_in_the_heading_frame() {
    // Walking along −X (turned by −90°): in the heading frame forward is +z
    // and the left hip lies on +x, whatever the world direction.
    let clip = moved(&walk(1.0, 40, 1.3), DQuat::from_rotation_y(-FRAC_PI_2), DVec3::ZERO);
    let a = run_with(&clip, &[Family::Position, Family::Trajectory]);
    let fwd = a.features[&Level::L1].iter().map(|r| r[2]).sum::<f64>() / 40.0;
    assert!((fwd - 1.3 / 0.87).abs() < 0.15, "forward speed {fwd}");
    let lhip = &a.features[&Level::L2][20][0..3];
    assert!(lhip[0] > 0.05 && lhip[1].abs() < 0.2, "{lhip:?}");
    // The trajectory ends ahead of where it started, by speed × duration,
    // and curves to the left (+x) as the walk turns left (yaw rate > 0).
    let end = a.features[&Level::L1].last().unwrap();
    let want = 1.3 * 39.0 / clip.fps / 0.87;
    assert!(end[3] > 0.0 && end[4] > 0.0 && end[4] < want / 3.0, "{end:?}");
    assert!((end[5] - want).abs() < 0.1 * want, "{end:?} vs {want}");
}

#[test]
fn shape_is_the_movement_about_its_mean_at_one_scale() {
    let a = run_with(&walk(1.0, 40, 1.3), &[Family::Position, Family::Shape]);
    let mut sum_sq = 0.0;
    let mut count = 0;
    for l in &Level::ALL[1..] {
        let pos = a.spec.range("position", *l).unwrap();
        let shape = a.spec.range("shape", *l).unwrap();
        let rows = &a.features[l];
        for (p, k) in pos.zip(shape) {
            let mean = rows.iter().map(|r| r[k]).sum::<f64>() / rows.len() as f64;
            assert!(mean.abs() < 1e-12, "{l}: column mean {mean}");
            // The same movement as the position column, at one common scale.
            let (p0, k0) = (rows[0][p] - rows[20][p], rows[0][k] - rows[20][k]);
            if p0.abs() > 1e-6 {
                let ratio = k0 / p0;
                assert!(ratio > 0.0, "{l}: {ratio}");
            }
            sum_sq += rows.iter().map(|r| r[k] * r[k]).sum::<f64>();
            count += rows.len();
        }
    }
    let rms = (sum_sq / count as f64).sqrt();
    assert!(rms > 0.0 && rms < 0.1f64.sqrt(), "rms {rms}");
    assert!(a.spec.range("shape", Level::L1).unwrap().is_empty());
}

/// The body of [`body`] standing straight and gliding along +Z at `speed`
/// units/s, with the left leg (hip down) `planted`: held where it stood.
fn glide(unit: f64, frames: usize, speed: f64, planted: bool) -> Clip {
    let skeleton = body(unit);
    let nj = skeleton.joints.len();
    let fps = 30.0;
    let lhip = skeleton.joints.iter().position(|j| j.name == "LeftUpLeg").unwrap();
    let mut local_trans = Vec::new();
    for f in 0..frames {
        let d = DVec3::Z * speed * f as f64 / fps;
        for (j, joint) in skeleton.joints.iter().enumerate() {
            local_trans.push(match j {
                0 => DVec3::Y * 0.92 * unit + d,
                _ if j == lhip && planted => joint.offset - d,
                _ => joint.offset,
            });
        }
    }
    Clip { skeleton, fps, frames, local_rot: vec![DQuat::IDENTITY; frames * nj], local_trans }
}

#[test]
fn support_is_zero_on_a_planted_foot_and_the_feet_speed_in_flight() {
    let support = |c: &Clip| -> Vec<f64> {
        let a = run_with(c, &[Family::Position, Family::Support]);
        let col = a.spec.range("support", Level::L1).unwrap();
        assert_eq!(col.len(), 1);
        assert!(a.spec.range("support", Level::L2).unwrap().is_empty());
        a.features[&Level::L1].iter().map(|r| r[col.start]).collect()
    };
    // Both feet moving with the body at 1.3 leg lengths (0.87 units) a
    // second: 3 ln(1 + 1.3 / 0.5) in every frame, the same at twice the size.
    let want = 3.0 * (1.0f64 + 1.3 / 0.5).ln();
    for unit in [1.0, 2.0] {
        let flight = support(&glide(unit, 40, 1.3 * 0.87 * unit, false));
        assert!(flight.iter().all(|v| (v - want).abs() < 1e-9), "unit {unit}: {flight:?} vs {want}");
    }
    // The same glide on a planted foot, or no motion at all: zero.
    for clip in [glide(1.0, 40, 1.3 * 0.87, true), glide(1.0, 40, 0.0, false)] {
        let s = support(&clip);
        assert!(s.iter().all(|v| v.abs() < 1e-9), "{s:?}");
    }
    // A walk-like clip with every joint swinging is neither.
    let w = support(&walk(1.0, 40, 1.3));
    assert!(w.iter().all(|v| *v > 0.01) && w.iter().any(|v| (v - w[0]).abs() > 1e-3), "{w:?}");
}

#[test]
fn a_long_chain_under_a_foot_is_walked_once() {
    // 20 000 joints hung under the planted left foot, each where the foot
    // is: the stillest point is still the foot (support 0). Children
    // listed once, this is quick; scanned per joint, seconds.
    let mut clip = glide(1.0, 10, 1.3 * 0.87, true);
    let n = 20_000;
    let foot = clip.skeleton.index_of("LeftFoot").unwrap();
    let nj = clip.n_joints();
    for k in 0..n {
        let parent = if k == 0 { foot } else { nj + k - 1 };
        clip.skeleton.joints.push(Joint {
            name: format!("t{k}"),
            parent: Some(parent),
            offset: DVec3::ZERO,
            end_site: false,
        });
    }
    let (rot, trans) = (clip.local_rot.clone(), clip.local_trans.clone());
    (clip.local_rot, clip.local_trans) = (Vec::new(), Vec::new());
    for f in 0..clip.frames {
        clip.local_rot.extend(&rot[f * nj..(f + 1) * nj]);
        clip.local_rot.extend(std::iter::repeat_n(DQuat::IDENTITY, n));
        clip.local_trans.extend(&trans[f * nj..(f + 1) * nj]);
        clip.local_trans.extend(std::iter::repeat_n(DVec3::ZERO, n));
    }
    let a = run_with(&clip, &[Family::Position, Family::Support]);
    let col = a.spec.range("support", Level::L1).unwrap().start;
    assert!(a.features[&Level::L1].iter().all(|r| r[col].abs() < 1e-9));
}
