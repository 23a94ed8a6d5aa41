//! The position-based families: where the limbs go rather than how each
//! joint turns (measured in docs/retrieval.md: on bandai-namco-1 joint
//! positions retrieve far better than the rotation vectors of §3, whose
//! values vary with style and skeleton).
//!
//! All of them are expressed in the *smoothed heading frame*: the heading ψ
//! (see [`super::Body::heading`]) smoothed by a Gaussian of
//! `heading_smoothing_s` seconds, because the pelvis yaws back and forth
//! with every step and an unsmoothed frame carries that sway into every
//! joint. Lengths are divided by the body size (leg length), so a clip
//! scaled ×2 gives the same values.
//!
//! * `position` — L1 `[v_left, v_up, v_forward, yaw_rate]`: the root
//!   velocity smoothed by a Gaussian of `velocity_smoothing_s`, in body
//!   sizes per second, and the smoothed heading's rate (rad/s); L2–L5 each
//!   joint's position relative to the pelvis (3 values per joint).
//! * `velocity` — the time derivative (central differences, per second) of
//!   every `position` row, level by level.
//! * `direction` — L1 the pelvis's up axis; L2–L5 the unit direction of each
//!   joint's bone from its canonical parent (ignores bone lengths).
//! * `shape` — L2–L5 only: the `position` rows of the clip about their
//!   mean over the clip, all divided by one number, the clip's RMS
//!   amplitude (plus 0.05 body sizes, so a still clip stays small), times
//!   √0.1 (so that weight 1 beside `position` is the weight measured
//!   best): the pattern of the movement whatever its size and resting
//!   posture (a small wave and a big one alike). A whole-clip statistic,
//!   so not for searching inside long takes.
//! * `trajectory` — L1 only, `[x, z]`: the root's displacement since the
//!   clip's first frame, in the first frame's smoothed heading frame: where
//!   the motion went (forward, sideways, back; curving left or right).
//! * `world` — the peer baseline's view: every canonical joint relative to
//!   the file's own root joint, in world axes (Y up) and the file's units,
//!   with no heading alignment and no scaling (what a user would compute by
//!   hand from FK positions).

use super::signal::{derivative, gaussian_smooth};
use super::{by_level, Body, LevelRows};
use glam::{DQuat, DVec3};
use motion_model::Level;

pub(super) fn position(b: &Body) -> LevelRows {
    let p = &b.posed;
    let root: Vec<DVec3> = p.canon_pos.iter().map(|j| j[0]).collect();
    let vel = gaussian_smooth(&derivative(&root, p.fps), b.opts.velocity_smoothing_s * p.fps);
    let yaw_rate = derivative(&b.heading_smooth, p.fps);
    let l1 = (0..p.n)
        .map(|f| {
            let v = b.to_heading(f, vel[f]) / p.body_size;
            vec![v.x, v.y, v.z, yaw_rate[f]]
        })
        .collect();
    by_level(l1, p.n, |f, c| (b.to_heading(f, p.canon_pos[f][c] - root[f]) / p.body_size).to_array().to_vec())
}

pub(super) fn velocity(b: &Body) -> LevelRows {
    position(b).map(|rows| derivative_rows(&rows, b.posed.fps))
}

pub(super) fn direction(b: &Body) -> LevelRows {
    let p = &b.posed;
    let l1 = (0..p.n).map(|f| b.to_heading(f, b.pelvis[f] * DVec3::Y).to_array().to_vec()).collect();
    by_level(l1, p.n, |f, c| {
        let parent = super::frames::PARENT[c].expect("non-root joints have a parent");
        let d = b.to_heading(f, p.canon_pos[f][c] - p.canon_pos[f][parent]);
        // A zero-length link (a shared joint) has no direction.
        let u = if d.length() > 1e-9 * p.body_size { d.normalize() } else { DVec3::ZERO };
        u.to_array().to_vec()
    })
}

pub(super) fn trajectory(b: &Body) -> LevelRows {
    let p = &b.posed;
    let start = p.canon_pos[0][0];
    let h0 = DQuat::from_rotation_y(-b.heading_smooth[0]);
    let l1 = (0..p.n)
        .map(|f| {
            let d = h0 * (p.canon_pos[f][0] - start) / p.body_size;
            vec![d.x, d.z]
        })
        .collect();
    let mut out: LevelRows = Default::default();
    out[0] = l1;
    for rows in out.iter_mut().skip(1) {
        *rows = vec![Vec::new(); p.n];
    }
    out
}

pub(super) fn world(b: &Body) -> LevelRows {
    let p = &b.posed;
    let file_root = p.skel.joints.iter().position(|j| j.parent.is_none()).unwrap_or(0);
    let rel = |f: usize, c: usize| (p.canon_pos[f][c] - p.pos_all(f, file_root)).to_array().to_vec();
    let l1 = (0..p.n).map(|f| rel(f, 0)).collect();
    by_level(l1, p.n, rel)
}

/// Below this RMS amplitude (body sizes) a clip is treated as still: its
/// shape is not blown up from noise.
const SHAPE_FLOOR: f64 = 0.05;
/// The shape rows are scaled by √0.1, so that at weight 1 beside
/// `position` a shape difference counts a tenth as much as a position
/// difference of the same size: the weight `tune` chose on every
/// validation fold of bandai-namco-1 and hdm05-train (0.07–0.15;
/// docs/retrieval.md).
const SHAPE_SCALE: f64 = 0.316_227_766_016_837_94;

/// The factor of the `shape` family for centred positions of RMS
/// amplitude `rms` (body sizes): what `retrieve find` applies to each
/// window of a long take, which is a clip of its own.
pub fn shape_scale(rms: f64) -> f64 {
    SHAPE_SCALE / (rms + SHAPE_FLOOR)
}

pub(super) fn shape(b: &Body) -> LevelRows {
    let mut rows = position(b);
    let n = b.posed.n as f64;
    // Each column about its mean over the clip, then one scale for all.
    let mut sum_sq = 0.0;
    let mut count = 0usize;
    for level in rows.iter_mut().skip(1) {
        let dim = level.first().map_or(0, Vec::len);
        for k in 0..dim {
            let mean = level.iter().map(|r| r[k]).sum::<f64>() / n;
            for r in level.iter_mut() {
                r[k] -= mean;
                sum_sq += r[k] * r[k];
            }
        }
        count += dim * level.len();
    }
    let scale = shape_scale((sum_sq / count.max(1) as f64).sqrt());
    rows.iter_mut().skip(1).flatten().flatten().for_each(|v| *v *= scale);
    rows[0] = vec![Vec::new(); b.posed.n];
    rows
}

/// Central differences of every column of a level's rows.
fn derivative_rows(rows: &[Vec<f64>], rate: f64) -> Vec<Vec<f64>> {
    let dim = rows.first().map_or(0, Vec::len);
    let cols: Vec<Vec<f64>> =
        (0..dim).map(|k| derivative(&rows.iter().map(|r| r[k]).collect::<Vec<_>>(), rate)).collect();
    (0..rows.len()).map(|f| cols.iter().map(|c| c[f]).collect()).collect()
}

/// Widths per level of a family built by [`by_level`] with 3 values per
/// joint and `l1` values on L1.
pub(super) fn joint_dims(l1: usize) -> [usize; 5] {
    Level::ALL.map(|l| if l == Level::L1 { l1 } else { 3 * l.joints().count() })
}
