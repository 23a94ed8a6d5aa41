//! The `support` family: whether the body is carried by a planted foot or
//! is in the air — a gait's mechanics rather than its speed.
//!
//! Style changes a gait's speed so much that the fastest walks are faster
//! than the slowest runs (docs/retrieval.md), but a walk always has a foot
//! planted and a run leaves the floor with both every stride. A planted
//! foot does not move: the *stillest point* of a foot (the least-moving of
//! the canonical ankle and every joint below it in the file's skeleton —
//! heel, toes, their tips — so a foot rolling over its toes still counts
//! as planted) has a speed near zero. The lower of the two feet's speeds
//! is near zero throughout a walk, a stand or a kick, and rises in every
//! flight phase (runs, dashes, hops, jumps).
//!
//! L1 only, one value per frame: `SCALE · ln(1 + s / S0)`, with `s` that
//! lower speed (world axes, body sizes per second; each joint's velocity
//! smoothed over [`FOOT_SMOOTHING_S`]) averaged over about a stride (the
//! Gaussian local line of `velocity_smoothing_s`). Speeds, not heights:
//! a height above the clip's floor separated walks from runs on
//! bandai-namco-1 too, but on hdm05-train a planted foot's height drifts by
//! 5–10 % of the leg length with the pose, as much as a run's flight, and
//! retrieval there lost 0.006–0.33 mAP at the scales tried
//! (docs/retrieval.md). The logarithm
//! keeps a dash from being as far from a run as a run is from a walk.

use super::signal::{derivative, gaussian_smooth};
use super::{Body, LevelRows};
use glam::DVec3;

/// σ of the Gaussian smoothing each foot joint's velocity, seconds: long
/// enough to quiet marker noise at 120 frames a second, short against a
/// run's flight (about 0.1–0.2 s).
const FOOT_SMOOTHING_S: f64 = 0.05;
/// Speeds are compared on a log scale above this, body sizes per second:
/// about where walks end and runs begin (the clip means of `s` on
/// bandai-namco-1: walks at most 0.33, runs at least 0.49).
const S0: f64 = 0.5;
/// A built-in scale, so that weight 1 beside `position` is about the weight
/// `tune` chose on the validation folds: its family weights there amount
/// to scales of 2.5–2.75 on hdm05-train and 3.3–7.1 on bandai-namco-1
/// (docs/retrieval.md).
const SCALE: f64 = 3.0;

/// The canonical ankles, LAnkle and RAnkle (`motion_model::CANON_JOINTS`).
const ANKLES: [usize; 2] = [9, 10];

/// The canonical ankle `c` and every source joint below it.
fn foot_joints(b: &Body, c: usize) -> Vec<usize> {
    let p = &b.posed;
    // Children listed once: a scan of every joint per joint is quadratic in
    // a long chain under a foot.
    let children = p.skel.children_lists();
    let mut joints = vec![p.map.source[c]];
    let mut i = 0;
    while i < joints.len() {
        joints.extend(&children[joints[i]]);
        i += 1;
    }
    joints
}

/// Per frame, the speed of the stillest point of foot `c` (canonical
/// ankle index), body sizes per second.
fn foot_speed(b: &Body, c: usize) -> Vec<f64> {
    let p = &b.posed;
    let mut still = vec![f64::INFINITY; p.n];
    for j in foot_joints(b, c) {
        let track: Vec<DVec3> = (0..p.n).map(|f| p.pos_all(f, j)).collect();
        let v = gaussian_smooth(&derivative(&track, p.fps), FOOT_SMOOTHING_S * p.fps);
        still.iter_mut().zip(v).for_each(|(s, v)| *s = s.min(v.length() / p.body_size));
    }
    still
}

pub(super) fn support(b: &Body) -> LevelRows {
    let p = &b.posed;
    let [left, right] = ANKLES.map(|c| foot_speed(b, c));
    let lower: Vec<f64> = left.iter().zip(&right).map(|(l, r)| l.min(*r)).collect();
    let s = gaussian_smooth(&lower, b.opts.velocity_smoothing_s * p.fps);
    let mut out: LevelRows = Default::default();
    // The local line can dip below zero beside a stop.
    out[0] = s.iter().map(|s| vec![SCALE * (1.0 + s.max(0.0) / S0).ln()]).collect();
    for rows in out.iter_mut().skip(1) {
        *rows = vec![Vec::new(); p.n];
    }
    out
}
