//! The paper's family (§3, Eq. 1; §4.3 replaces root position by
//! velocity): root motion on L1, continuous rotation vectors of the
//! canonical joints relative to their canonical parents on L2–L5.
//!
//! * `L1` (6 values): `[v_left, v_up, v_forward, yaw_rate, tilt_x, tilt_z]`.
//!   `v` is the root (pelvis joint) velocity in body sizes per second,
//!   expressed in the heading frame (rotation about up by the heading `ψ`,
//!   see [`super::Body::heading`]). `yaw_rate = dψ/dt` in rad/s (ψ
//!   unwrapped). Derivatives are central differences `(x[f+1] − x[f−1]) /
//!   (2Δt)`, one-sided at the first and last frame, zero for a one-frame
//!   clip. The tilt is the rotation vector (rad) of the swing taking up onto
//!   the pelvis up axis, expressed in the heading frame; its up component is
//!   0 by construction and left out (`tilt_x` > 0: pelvis top tilted
//!   forward, `tilt_z` > 0: tilted to the right).
//! * `L2` = LHip, RHip, Chest; `L3` = LKnee, RKnee, Neck, LShoulder,
//!   RShoulder; `L4` = LAnkle, RAnkle, Head, LElbow, RElbow; `L5` = LWrist,
//!   RWrist — 3 values per joint in CANON_JOINTS order: the rotation vector
//!   (axis × angle, rad, `2·log q`) of `R_c = F_parent⁻¹ · F_c`, in the
//!   parent body part's anatomical frame ([`super::frames`]). The
//!   quaternion hemisphere of each frame is the one closer to the previous
//!   frame's (the first frame takes `w ≥ 0`), so the track is continuous
//!   through ±180° (angles may then exceed π).

use super::frames::PARENT;
use super::signal::derivative;
use super::{by_level, Body, LevelRows};
use glam::{DQuat, DVec3};
use std::f64::consts::PI;

pub(super) fn rows(b: &Body) -> LevelRows {
    let n = b.posed.n;
    let root: Vec<DVec3> = b.posed.canon_pos.iter().map(|p| p[0]).collect();
    let vel = derivative(&root, b.posed.fps);
    let yaw_rate = derivative(&b.heading, b.posed.fps);
    let l1: Vec<Vec<f64>> = (0..n)
        .map(|f| {
            let h_inv = DQuat::from_rotation_y(-b.heading[f]);
            let v = h_inv * vel[f] / b.posed.body_size;
            let tilt = swing_from_up(h_inv * (b.pelvis[f] * DVec3::Y));
            vec![v.x, v.y, v.z, yaw_rate[f], tilt.x, tilt.z]
        })
        .collect();
    let mut tracks: Vec<Vec<DVec3>> = vec![Vec::new(); 16];
    for (c, track) in tracks.iter_mut().enumerate().skip(1) {
        let p = PARENT[c].expect("non-root joints have a parent");
        let mut prev: Option<DQuat> = None;
        *track = (0..n)
            .map(|f| {
                let mut r = (b.anat(f, p).inverse() * b.anat(f, c)).normalize();
                match prev {
                    Some(q) if r.dot(q) < 0.0 => r = -r,
                    None if r.w < 0.0 => r = -r,
                    _ => {}
                }
                prev = Some(r);
                rotation_vector(r)
            })
            .collect();
    }
    // A joint the skeleton lacks (the wrists of a hand-less skeleton) does
    // not turn: see `crate::mapping`.
    for &c in &b.posed.map.missing {
        tracks[c].fill(DVec3::ZERO);
    }
    by_level(l1, n, |f, c| tracks[c][f].to_array().to_vec())
}

/// Rotation vector of the shortest rotation taking +Y onto `u` (unit).
pub(super) fn swing_from_up(u: DVec3) -> DVec3 {
    let axis = DVec3::Y.cross(u);
    let s = axis.length();
    let angle = s.atan2(u.y);
    if s < 1e-12 {
        // Straight up: no tilt; straight down: any horizontal axis, pick X.
        return if u.y >= 0.0 { DVec3::ZERO } else { DVec3::X * PI };
    }
    axis / s * angle
}

/// `2·log q`: axis × angle, angle in [0, 2π] (q is not forced to w ≥ 0,
/// which is what keeps a hemisphere-aligned track continuous).
pub fn rotation_vector(q: DQuat) -> DVec3 {
    let v = DVec3::new(q.x, q.y, q.z);
    let s = v.length();
    if s < 1e-12 {
        // 2·atan2(s, w)/s → 2/w as s → 0.
        return v * (2.0 / q.w);
    }
    v * (2.0 * s.atan2(q.w) / s)
}
