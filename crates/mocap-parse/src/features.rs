//! The paper's hierarchical motion description (§3, Eq. 1; §4.3 replaces
//! root position by velocity) as per-frame feature vectors per level.
//!
//! ## From source joints to canonical body parts
//!
//! After forward kinematics every source joint `s` has a world orientation
//! `W_s(f)` per frame. Its axes are whatever the exporter chose (BVH joints
//! aligned with the world at rest, Bandai-Namco's bones along local +X with a
//! ~90° constant baked into the channels, ASF bones with their `axis`
//! frames), so raw `W` are not comparable across skeletons. Each canonical
//! joint `c` (mapped onto source joint `s(c)`, see [`crate::mapping`]) gets
//! an *anatomical frame* `F_c(f) = W_s(c)(f) · A_c`, where the constant
//! `A_c` re-expresses the joint's axes anatomically. Each frame is built
//! from a primary direction (exact in every frame) and a secondary one
//! (which fixes the twist about the primary):
//!
//! | body part | primary | secondary (first valid wins) |
//! |---|---|---|
//! | Root (pelvis) | `X` = right hip → left hip | `Y` = root → chest at the rest pose, carried by the root joint (rigid), if the rest pose stands upright or this lies within 45° of the clip's mean spine; else root → chest |
//! | thighs, shanks | `Y` = −bone (up along the leg) | `X` = knee hinge axis, else the pelvis lateral |
//! | Chest | `Y` = bone (chest → neck) | `X` = right → left upper arm |
//! | upper arms | `X` = ±bone (left: +, right: −; both to the body's left in a T-pose) | `Y` = ∓ elbow hinge axis (up in a T-pose), else `Z` = chest forward |
//! | Neck, Head, feet, forearms, hands | `Y` (neck, head, feet) or `X` = ±bone (forearms, hands) | the rest pose (below) |
//!
//! *Bone* = joint → its canonical child (Root → Chest, Chest → Neck, Neck →
//! Head, hip → knee → ankle, shoulder → elbow → wrist); for the leaves
//! (feet, head, hands) joint → mean of the source joint's children (toe,
//! head end, fingers); when shorter than 0.1 % of the body size
//! (Bandai-Namco's `End Site` of `0 0 0`, PyMO's shared Neck/Head joint)
//! parent joint → joint. *Hinge axis* = `(hip → knee) × (knee → ankle)`,
//! resp. `(shoulder → elbow) × (elbow → wrist)`, used in frames where the
//! hinge bends by more than 6°; it points to the body's left for a knee
//! bending backwards.
//!
//! For position-defined secondaries `A_c` is the weighted mean
//! (sign-aligned, normalised quaternion sum) over the clip of
//! `W_s(c)(f)⁻¹ · G_c(f)`, `G_c(f)` the frame from the two directions,
//! weighted by sin² of their angle (and sin² of the hinge bend); frames
//! under sin 0.1 are skipped. The pelvis and chest directions are rigid in
//! the body part, and a hinge axis turns with the limb, so `A_c` is nearly
//! the same for every clip of a skeleton. *Rest* parts have no such
//! direction (a head's yaw, a forearm's pronation and a hand's twist are
//! real motion that a clip average would absorb): their frame is the
//! parent's anatomical frame at the skeleton's rest pose (all local
//! rotations identity, so joint frames coincide along the chain), swung by
//! the shortest arc onto the part's rest bone; their twist is thus the
//! source joint's own. Measured spread of `A_c` between clips of one
//! skeleton (largest angle to the mean, `examples/frame_fix_spread.rs`):
//! Bandai-Namco 174 clips ≤ 6.2°, CMU 02/09 ≤ 1.9°, HDM05 per actor bd ≤
//! 0.5°, bk ≤ 10.9°, dg ≤ 11.6° (legs of clips that hardly bend a knee;
//! three actors pooled ≤ 14.3°); a plain clip average of body axes for every
//! part gave up to 180° on forearms and hands (tested in
//! `tests/real_data.rs`).
//!
//! The pelvis's forward tilt comes from the rest spine for the same reason:
//! the mid-hip → root vector is rigid too but differs between skeletons by
//! up to 29° from the actual spine, the rest spine by ≤ 11° on walking and
//! kicking clips (≤ 28° on HDM05's crouched sneaks), and a clip's mean spine
//! moves with bending (43° spread over HDM05 clips).
//!
//! A skeleton whose joints carry other local axes (`W' = W · Q_j`) gets
//! `A' = Q_j⁻¹ · A` and the same `F` for every part with position-defined
//! axes (tested with random `Q_j`; the pelvis then falls back to the mean
//! spine, within 1° here); with one `Q` for all joints (a rest pose turned
//! as a whole, like Bandai-Namco's along +X) every part agrees exactly
//! (tested). Rest parts of skeletons whose rest poses differ in a twist
//! (T-pose palms down vs forward) differ by that constant twist.
//!
//! The axes are chosen so that a T-pose has every canonical rotation at
//! identity except the feet (≈ 90°–115° about the lateral axis), and
//! everyday poses stay far from a rotation of π, where a rotation vector's
//! sign is arbitrary.
//!
//! A canonical joint's rotation is `R_c = F_parent(c)⁻¹ · F_c`, composed from
//! world orientations, so intermediate source joints (spine links,
//! clavicles, hip links) are accounted for.
//!
//! Known data effect: some HDM05 squat, deposit and lie-down clips turn a
//! femur by 180° about its own bone within one frame (joint positions stay
//! put); the features show that turn as it is (a jump in `LHip`/`RHip`),
//! since they follow the file's orientations, not only its positions.
//!
//! ## Up axis and body size
//!
//! Up is Y or Z: the rest pose's (offsets chained without rotations) feet →
//! head direction when it lies within 25° of +Y or +Z (BVH and ASF rest
//! poses; this keeps lying-down clips right), else whichever the mean
//! head-minus-feet vector over the clip points along more (Y when neither is
//! positive; Bandai-Namco, whose rest pose is no pose).
//! [`ParseOptions::up`] overrides. Z-up clips
//! are turned to Y-up (`(x, y, z) → (x, z, −y)`, right-handed) before
//! anything else. The body size is the leg length, the mean over frames and
//! both legs of |hip → knee| + |knee → ankle| (canonical joint positions), in
//! the file's units; velocities are divided by it.
//!
//! ## Feature components
//!
//! * `L1` (6 values): `[v_left, v_up, v_forward, yaw_rate, tilt_x, tilt_z]`.
//!   `v` is the root (pelvis joint) velocity in body sizes per second,
//!   expressed in the heading frame (rotation about up by the heading `ψ`,
//!   `ψ = atan2(fwd.x, fwd.z)`, `fwd = pelvis left axis × up`: the pelvis's
//!   forward direction in the ground plane, still defined when the pelvis
//!   pitches forward or back by 90°).
//!   `yaw_rate = dψ/dt` in rad/s (ψ unwrapped). Derivatives are central
//!   differences `(x[f+1] − x[f−1]) / (2Δt)`, one-sided at the first and last
//!   frame, zero for a one-frame clip. The tilt is the rotation vector (rad)
//!   of the swing taking up onto the pelvis up axis, expressed in the heading
//!   frame; its up component is 0 by construction and left out
//!   (`tilt_x` > 0: pelvis top tilted forward, `tilt_z` > 0: tilted to the right).
//! * `L2` = LHip, RHip, Chest; `L3` = LKnee, RKnee, Neck, LShoulder,
//!   RShoulder; `L4` = LAnkle, RAnkle, Head, LElbow, RElbow; `L5` = LWrist,
//!   RWrist — 3 values per joint in CANON_JOINTS order: the rotation vector
//!   (axis × angle, rad, `2·log q`) of `R_c`, in the parent body part's
//!   anatomical frame. The quaternion hemisphere of each frame is the one
//!   closer to the previous frame's (the first frame takes `w ≥ 0`), so the
//!   track is continuous through ±180° (angles may then exceed π).
//!
//! Rotating a clip about the up axis and translating it leaves every
//! feature unchanged (tested to 1e-5).

// `!(x >= y)` is meant: it is also true for NaN, which must be rejected.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use crate::error::ParseError;
use crate::fk::{forward_kinematics, read_clip, Fk};
use crate::mapping::{resolve, Mapping, Resolved};
use crate::skeleton::{Clip, Skeleton};
use glam::{DMat3, DQuat, DVec3};
use motion_model::{Level, Motion, CANON_JOINTS};
use serde_json::Value;
use std::collections::BTreeMap;
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI, TAU};
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// The world's up axis in a file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UpAxis {
    Y,
    Z,
}

impl fmt::Display for UpAxis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            UpAxis::Y => "y",
            UpAxis::Z => "z",
        })
    }
}

impl FromStr for UpAxis {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "y" | "Y" => Ok(UpAxis::Y),
            "z" | "Z" => Ok(UpAxis::Z),
            _ => Err(format!("unknown up axis '{s}' (expected y or z)")),
        }
    }
}

/// How to read one file. `Default` = detect everything.
#[derive(Clone, Debug, Default)]
pub struct ParseOptions {
    /// ASF skeleton for AMC files (default: found by naming convention).
    pub asf: Option<PathBuf>,
    /// Frame rate: AMC default 120; for BVH it overrides the frame time.
    pub fps: Option<f64>,
    /// Up axis; detected when `None`.
    pub up: Option<UpAxis>,
    /// A mapping file's entries, winning over the built-in tables.
    pub mapping: Option<Mapping>,
}

/// World positions of the 16 canonical joints (CANON_JOINTS order) per
/// frame, turned to Y-up, in the file's units.
#[derive(Clone, Debug, PartialEq)]
pub struct CanonPositions {
    pub fps: f64,
    pub body_size: f64,
    pub frames: Vec<[[f64; 3]; 16]>,
}

/// Everything computed from one clip.
#[derive(Clone, Debug)]
pub struct Analysis {
    pub fps: f64,
    pub frames: usize,
    pub up: UpAxis,
    pub body_size: f64,
    /// `frames × 16` canonical joint positions, Y-up, file units.
    pub canon_pos: Vec<[DVec3; 16]>,
    /// `L1`…`L5` feature rows.
    pub features: BTreeMap<Level, Vec<Vec<f64>>>,
    /// The anatomical frame corrections `A_c` (CANON_JOINTS order).
    pub frame_fix: [DQuat; 16],
}

/// Index of a canonical joint's canonical child that gives its bone
/// direction; `None` for the leaves.
const TIP: [Option<usize>; 16] = [
    Some(3),  // Root → Chest
    Some(4),  // LHip → LKnee
    Some(5),  // RHip → RKnee
    Some(6),  // Chest → Neck
    Some(9),  // LKnee → LAnkle
    Some(10), // RKnee → RAnkle
    Some(11), // Neck → Head
    Some(12), // LShoulder → LElbow
    Some(13), // RShoulder → RElbow
    None,
    None,
    None,
    Some(14), // LElbow → LWrist
    Some(15), // RElbow → RWrist
    None,
    None,
];

/// A per-frame direction an anatomical frame axis is built from.
#[derive(Clone, Copy, PartialEq)]
enum Dir {
    /// The body part's bone (see the module docs).
    Bone,
    /// Right hip → left hip (thigh joints).
    PelvisLateral,
    /// Right → left upper-arm joint.
    ShoulderLateral,
    /// Shoulder lateral × chest bone.
    ChestForward,
    /// Root → chest at the rest pose (offsets chained, all local rotations
    /// identity), carried by the root joint: rigid in the pelvis.
    RestSpine,
    /// The hinge axis `(b − a) × (c − b)` of the canonical joints a, b, c
    /// (knee: hip, knee, ankle; elbow: shoulder, elbow, wrist), used in
    /// frames where the hinge is bent by more than sin⁻¹ 0.1 ≈ 6°.
    Hinge(usize, usize, usize),
    /// No direction: the body part's frame is its parent's frame at the
    /// skeleton's rest pose (all local rotations identity), swung onto the
    /// part's bone by the shortest arc. Its twist is then that of the
    /// source joint's local rotation (see the module docs).
    Rest,
}

/// Which axis of the anatomical frame a direction gives, and its sign.
#[derive(Clone, Copy)]
enum Ax {
    X(f64),
    Y(f64),
    Z(f64),
}

/// How a body part's anatomical frame is built: its primary direction and
/// axis (exact), then secondary directions in order of preference (the
/// first one valid in any frame is used). Directions rigid in the body part
/// come first, so that `A_c` does not depend on the clip; hinge axes next
/// (the knee and elbow axes turn with the limb, not with the pose); body
/// axes last. Chosen so that a T-pose has every canonical rotation at
/// identity except the feet, and everyday poses stay far from a rotation
/// of π, where a rotation vector's sign is arbitrary.
struct Recipe {
    primary: (Dir, Ax),
    secondary: &'static [(Dir, Ax)],
}

const KNEE_L: Dir = Dir::Hinge(1, 4, 9);
const KNEE_R: Dir = Dir::Hinge(2, 5, 10);
const ELBOW_L: Dir = Dir::Hinge(7, 12, 14);
const ELBOW_R: Dir = Dir::Hinge(8, 13, 15);

const RECIPES: [Recipe; 16] = {
    use Ax::*;
    use Dir::*;
    const fn r(primary: (Dir, Ax), secondary: &'static [(Dir, Ax)]) -> Recipe {
        Recipe { primary, secondary }
    }
    [
        // Root: X left (rigid: the hips), Y up.
        r((PelvisLateral, X(1.0)), &[(RestSpine, Y(1.0)), (Bone, Y(1.0))]),
        // Thighs and shanks: Y up along the bone, X the knee axis (left).
        r((Bone, Y(-1.0)), &[(KNEE_L, X(1.0)), (PelvisLateral, X(1.0))]),
        r((Bone, Y(-1.0)), &[(KNEE_R, X(1.0)), (PelvisLateral, X(1.0))]),
        // Chest: Y up, X left.
        r((Bone, Y(1.0)), &[(ShoulderLateral, X(1.0))]),
        r((Bone, Y(-1.0)), &[(KNEE_L, X(1.0)), (PelvisLateral, X(1.0))]),
        r((Bone, Y(-1.0)), &[(KNEE_R, X(1.0)), (PelvisLateral, X(1.0))]),
        // Neck: Y up, twist from the rest pose.
        r((Bone, Y(1.0)), &[(Rest, X(1.0))]),
        // Arms: X along the bone pointing to the body's left in a T-pose;
        // the elbow axis points down on the left arm, up on the right in a
        // T-pose (elbows bending forward), so Y = ∓ hinge is up on both.
        r((Bone, X(1.0)), &[(ELBOW_L, Y(-1.0)), (ChestForward, Z(1.0))]),
        r((Bone, X(-1.0)), &[(ELBOW_R, Y(1.0)), (ChestForward, Z(1.0))]),
        // Feet, head, forearms, hands: primary along the bone, twist from
        // the rest pose.
        r((Bone, Y(1.0)), &[(Rest, X(1.0))]),
        r((Bone, Y(1.0)), &[(Rest, X(1.0))]),
        r((Bone, Y(1.0)), &[(Rest, X(1.0))]),
        r((Bone, X(1.0)), &[(Rest, Y(-1.0))]),
        r((Bone, X(-1.0)), &[(Rest, Y(1.0))]),
        r((Bone, X(1.0)), &[(Rest, Y(-1.0))]),
        r((Bone, X(-1.0)), &[(Rest, Y(1.0))]),
    ]
};

/// `A_c` of a [`Dir::Rest`] body part: the parent's anatomical frame `a_p`
/// as seen from the part's source joint at the rest pose (all local
/// rotations identity, so joint frames coincide along the chain), turned by
/// the shortest arc that puts the part's primary axis on its rest bone.
fn rest_frame(skel: &Skeleton, map: &Resolved, c: usize, a_p: DQuat, axis: Ax, min_bone: f64) -> DQuat {
    let s = map.source[c];
    // Rest position of joint j relative to joint `from`, an ancestor of it.
    let rel = |from: usize, j: usize| -> Option<DVec3> {
        let mut v = DVec3::ZERO;
        let mut k = j;
        while k != from {
            v += skel.joints[k].offset;
            k = skel.joints[k].parent?;
        }
        Some(v)
    };
    let kids: Vec<usize> = skel.children(s).collect();
    let tip = match TIP[c] {
        Some(t) => rel(s, map.source[t]),
        None if !kids.is_empty() => {
            Some(kids.iter().map(|&k| skel.joints[k].offset).sum::<DVec3>() / kids.len() as f64)
        }
        None => None,
    };
    let parent_src = map.source[PARENT[c].expect("non-root")];
    let bone = tip.filter(|b| b.length() > min_bone).or_else(|| rel(parent_src, s).filter(|b| b.length() > min_bone));
    let (e, sign) = match axis {
        Ax::X(g) => (DVec3::X, g),
        Ax::Y(g) => (DVec3::Y, g),
        Ax::Z(g) => (DVec3::Z, g),
    };
    match bone {
        Some(b) => (DQuat::from_rotation_arc(a_p * e, b.normalize() * sign) * a_p).normalize(),
        None => a_p,
    }
}

/// The rotation whose axes are given by a primary and a secondary
/// direction (unit, not parallel) on two different axes.
fn frame_from(p: DVec3, pa: Ax, s: DVec3, sa: Ax) -> DQuat {
    let sign = |a: Ax| match a {
        Ax::X(g) | Ax::Y(g) | Ax::Z(g) => g,
    };
    let p = p * sign(pa);
    let s = (s - p * s.dot(p)).normalize() * sign(sa);
    let m = match (pa, sa) {
        (Ax::X(_), Ax::Y(_)) => DMat3::from_cols(p, s, p.cross(s)),
        (Ax::X(_), Ax::Z(_)) => DMat3::from_cols(p, s.cross(p), s),
        (Ax::Y(_), Ax::X(_)) => DMat3::from_cols(s, p, s.cross(p)),
        (Ax::Y(_), Ax::Z(_)) => DMat3::from_cols(p.cross(s), p, s),
        (Ax::Z(_), Ax::X(_)) => DMat3::from_cols(s, p.cross(s), p),
        (Ax::Z(_), Ax::Y(_)) => DMat3::from_cols(s.cross(p), s, p),
        _ => unreachable!("primary and secondary on one axis"),
    };
    DQuat::from_mat3(&m).normalize()
}

const PARENT: [Option<usize>; 16] = {
    let mut p = [None; 16];
    let mut i = 0;
    while i < 16 {
        p[i] = match CANON_JOINTS[i].parent {
            None => None,
            Some(_) => Some(canon_parent_index(i)),
        };
        i += 1;
    }
    p
};

const fn canon_parent_index(i: usize) -> usize {
    // CANON_JOINTS parents by index (checked against the names in a test).
    [0, 0, 0, 0, 1, 2, 3, 3, 3, 4, 5, 6, 7, 8, 12, 13][i]
}

/// Frames under this sine between bone and secondary axis say nothing
/// about the twist and do not enter `A_c`.
const MIN_SINE: f64 = 0.1;
/// A bone shorter than this share of the body size has no direction.
const MIN_BONE: f64 = 1e-3;

/// Analyses a clip whose forward kinematics is `fk` (see the module docs).
pub fn analyse(clip: &Clip, fk: &Fk, map: &Resolved, up: Option<UpAxis>, path: &Path) -> Result<Analysis, ParseError> {
    let n = clip.frames;
    let nj = fk.joints;
    if n == 0 {
        return Err(ParseError::invalid(path, "the clip has no frames"));
    }
    if !(clip.fps.is_finite() && clip.fps > 0.0) {
        return Err(ParseError::invalid(path, format!("frame rate must be positive, got {}", clip.fps)));
    }
    let raw_pos = |f: usize, c: usize| fk.world_pos[f * nj + map.source[c]];

    let up = up.unwrap_or_else(|| rest_up(&clip.skeleton, map).unwrap_or_else(|| detect_up(n, &raw_pos)));
    let to_y_up = match up {
        UpAxis::Y => DQuat::IDENTITY,
        UpAxis::Z => DQuat::from_rotation_x(-FRAC_PI_2),
    };
    let pos_all = |f: usize, j: usize| to_y_up * fk.world_pos[f * nj + j];
    let rot_all = |f: usize, j: usize| to_y_up * fk.world_rot[f * nj + j];

    let canon_pos: Vec<[DVec3; 16]> = (0..n).map(|f| std::array::from_fn(|c| pos_all(f, map.source[c]))).collect();
    let body_size = leg_length(&canon_pos);
    if !(body_size.is_finite() && body_size > 0.0) {
        return Err(ParseError::invalid(
            path,
            format!("leg length (hip → knee → ankle) is {body_size}: cannot scale features (check the mapping)"),
        ));
    }

    // Positions of each canonical joint's "tip" for leaves: the mean of the
    // source joint's children (end sites included).
    let children: Vec<Vec<usize>> = (0..16).map(|c| clip.skeleton.children(map.source[c]).collect()).collect();
    let min_bone = MIN_BONE * body_size;
    let bone = |f: usize, c: usize| -> Option<DVec3> {
        let p = canon_pos[f][c];
        let tip = match TIP[c] {
            Some(t) => Some(canon_pos[f][t]),
            None if !children[c].is_empty() => {
                Some(children[c].iter().map(|&k| pos_all(f, k)).sum::<DVec3>() / children[c].len() as f64)
            }
            None => None,
        };
        if let Some(t) = tip {
            if (t - p).length() > min_bone {
                return Some(t - p);
            }
        }
        // Continue the parent's direction (zero-length end sites, shared joints).
        let mut c2 = c;
        while let Some(pc) = PARENT[c2] {
            let d = canon_pos[f][c2] - canon_pos[f][pc];
            if d.length() > min_bone {
                return Some(d);
            }
            c2 = pc;
        }
        None
    };
    let rest_spine = {
        let mut v = DVec3::ZERO;
        let mut k = Some(map.source[3]);
        while let Some(j) = k.filter(|&j| j != map.source[0]) {
            v += clip.skeleton.joints[j].offset;
            k = clip.skeleton.joints[j].parent;
        }
        // Trusted when the rest pose is a pose (its feet → head is up, see
        // `rest_up`), or else lies within 45° of the clip's mean spine (in
        // the root's frame; Bandai-Namco: ≤ 1.3°); otherwise Bone takes over.
        let mut mean = DVec3::ZERO;
        for f in 0..n {
            let d = canon_pos[f][3] - canon_pos[f][0];
            if d.length() > min_bone {
                mean += rot_all(f, map.source[0]).inverse() * d.normalize();
            }
        }
        let pose_like = rest_up(&clip.skeleton, map).is_some();
        let ok = k.is_some()
            && v.length() > min_bone
            && (pose_like || (mean.length() > 0.0 && v.angle_between(mean) < FRAC_PI_4));
        if ok {
            v
        } else {
            DVec3::ZERO
        }
    };
    // A direction in frame f with its weight (hinges: sin² of the bend).
    let dir = |f: usize, c: usize, d: Dir| -> Option<(DVec3, f64)> {
        let p = &canon_pos[f];
        let v = match d {
            Dir::Bone => bone(f, c)?,
            Dir::PelvisLateral => p[1] - p[2],
            Dir::ShoulderLateral => p[7] - p[8],
            Dir::ChestForward => (p[7] - p[8]).cross(bone(f, 3)?),
            Dir::RestSpine => rot_all(f, map.source[0]) * rest_spine,
            Dir::Hinge(a, b, c2) => {
                let (u, w) = (p[b] - p[a], p[c2] - p[b]);
                let n = u.cross(w);
                let sine = n.length() / (u.length() * w.length());
                if !(sine >= MIN_SINE) {
                    return None;
                }
                return Some((n.normalize(), sine * sine));
            }
            Dir::Rest => return None,
        };
        (v.length() > min_bone).then(|| (v.normalize(), 1.0))
    };

    // A_c: the constant change from joint axes to anatomical axes.
    let mut frame_fix = [DQuat::IDENTITY; 16];
    for c in 0..16 {
        let s = map.source[c];
        let recipe = &RECIPES[c];
        if recipe.secondary.first().map(|d| d.0) == Some(Dir::Rest) {
            let p = PARENT[c].expect("the root has directions of its own");
            frame_fix[c] = rest_frame(&clip.skeleton, map, c, frame_fix[p], recipe.primary.1, min_bone);
            continue;
        }
        let fix = &mut frame_fix[c];
        for &(sd, sa) in recipe.secondary {
            let mut sum = glam::DVec4::ZERO;
            let mut reference: Option<DQuat> = None;
            for f in 0..n {
                let Some((pv, _)) = dir(f, c, recipe.primary.0) else { continue };
                let Some((sv, hinge_w)) = dir(f, c, sd) else { continue };
                let sine = pv.cross(sv).length();
                if !(sine >= MIN_SINE) {
                    continue;
                }
                let g = frame_from(pv, recipe.primary.1, sv, sa);
                let mut a = rot_all(f, s).inverse() * g;
                let r = *reference.get_or_insert(a);
                if a.dot(r) < 0.0 {
                    a = -a;
                }
                sum += glam::DVec4::from(a) * (sine * sine * hinge_w);
            }
            if sum.length() > 0.0 {
                *fix = DQuat::from_vec4(sum.normalize());
                break;
            }
        }
    }

    let anat = |f: usize, c: usize| (rot_all(f, map.source[c]) * frame_fix[c]).normalize();

    // L1: root velocity and turning in the heading frame, pelvis tilt.
    let root: Vec<DVec3> = canon_pos.iter().map(|p| p[0]).collect();
    let pelvis: Vec<DQuat> = (0..n).map(|f| anat(f, 0)).collect();
    let mut heading: Vec<f64> = pelvis
        .iter()
        .map(|q| {
            // Forward = left × up: the hip-to-hip axis stays horizontal when
            // the pelvis pitches (bowing, squatting, lying on the back), where
            // the pelvis's own forward axis turns vertical and its yaw is noise.
            let fwd = (*q * DVec3::X).cross(DVec3::Y);
            fwd.x.atan2(fwd.z)
        })
        .collect();
    unwrap_angles(&mut heading);
    let dt_inv = clip.fps;
    let vel = derivative(&root, dt_inv);
    let yaw_rate = derivative(&heading, dt_inv);
    let l1: Vec<Vec<f64>> = (0..n)
        .map(|f| {
            let h_inv = DQuat::from_rotation_y(-heading[f]);
            let v = h_inv * vel[f] / body_size;
            let u = h_inv * (pelvis[f] * DVec3::Y);
            let tilt = swing_from_up(u);
            vec![v.x, v.y, v.z, yaw_rate[f], tilt.x, tilt.z]
        })
        .collect();

    // L2–L5: continuous rotation vectors of R_c = F_parent⁻¹ · F_c.
    let mut tracks: Vec<Vec<DVec3>> = (0..16).map(|_| Vec::with_capacity(n)).collect();
    for c in 1..16 {
        let p = PARENT[c].expect("non-root joints have a parent");
        let mut prev: Option<DQuat> = None;
        for f in 0..n {
            let mut r = (anat(f, p).inverse() * anat(f, c)).normalize();
            match prev {
                Some(q) if r.dot(q) < 0.0 => r = -r,
                None if r.w < 0.0 => r = -r,
                _ => {}
            }
            prev = Some(r);
            tracks[c].push(rotation_vector(r));
        }
    }
    let mut features = BTreeMap::new();
    features.insert(Level::L1, l1);
    for level in &Level::ALL[1..] {
        let joints: Vec<usize> = (0..16).filter(|&c| CANON_JOINTS[c].level == *level).collect();
        let rows = (0..n).map(|f| joints.iter().flat_map(|&c| tracks[c][f].to_array()).collect()).collect();
        features.insert(*level, rows);
    }
    if let Some((level, f)) = features
        .iter()
        .find_map(|(l, rows)| rows.iter().position(|r| r.iter().any(|v| !v.is_finite())).map(|f| (*l, f)))
    {
        return Err(ParseError::invalid(
            path,
            format!("{level} features of frame {f} are not finite (degenerate pose?)"),
        ));
    }
    Ok(Analysis { fps: clip.fps, frames: n, up, body_size, canon_pos, features, frame_fix })
}

/// The up axis of the rest pose (joint offsets chained without rotations),
/// when the feet → head vector lies within 25° of +Y or +Z; `None` when the
/// rest pose says nothing (Bandai-Namco's bones all run along local +X).
fn rest_up(skel: &Skeleton, map: &Resolved) -> Option<UpAxis> {
    let mut rest = vec![DVec3::ZERO; skel.joints.len()];
    for (j, joint) in skel.joints.iter().enumerate() {
        rest[j] = joint.parent.map_or(DVec3::ZERO, |p| rest[p]) + joint.offset;
    }
    let d = rest[map.source[11]] - (rest[map.source[9]] + rest[map.source[10]]) * 0.5;
    let l = d.length();
    if !(l > 0.0) {
        return None;
    }
    let cos_min = 25f64.to_radians().cos();
    if d.y >= cos_min * l {
        Some(UpAxis::Y)
    } else if d.z >= cos_min * l {
        Some(UpAxis::Z)
    } else {
        None
    }
}

/// Y or Z, whichever the mean head-minus-feet vector over the clip points
/// along more (Y when neither is positive).
fn detect_up(n: usize, raw_pos: &dyn Fn(usize, usize) -> DVec3) -> UpAxis {
    let mut d = DVec3::ZERO;
    for f in 0..n {
        d += raw_pos(f, 11) - (raw_pos(f, 9) + raw_pos(f, 10)) * 0.5;
    }
    if d.z > d.y && d.z > 0.0 {
        UpAxis::Z
    } else {
        UpAxis::Y
    }
}

/// Mean over frames and both legs of |hip → knee| + |knee → ankle|.
fn leg_length(canon_pos: &[[DVec3; 16]]) -> f64 {
    let total: f64 = canon_pos
        .iter()
        .map(|p| {
            let l = (p[4] - p[1]).length() + (p[9] - p[4]).length();
            let r = (p[5] - p[2]).length() + (p[10] - p[5]).length();
            (l + r) * 0.5
        })
        .sum();
    total / canon_pos.len() as f64
}

/// Central differences, one-sided at the ends, zero for one sample.
fn derivative<T>(x: &[T], rate: f64) -> Vec<T>
where
    T: Copy + std::ops::Sub<Output = T> + std::ops::Mul<f64, Output = T> + Default,
{
    let n = x.len();
    (0..n)
        .map(|f| {
            if n < 2 {
                T::default()
            } else if f == 0 {
                (x[1] - x[0]) * rate
            } else if f == n - 1 {
                (x[n - 1] - x[n - 2]) * rate
            } else {
                (x[f + 1] - x[f - 1]) * (rate * 0.5)
            }
        })
        .collect()
}

/// Removes 2π jumps so consecutive angles differ by less than π.
fn unwrap_angles(a: &mut [f64]) {
    for i in 1..a.len() {
        let mut d = a[i] - a[i - 1];
        d -= TAU * (d / TAU).round();
        a[i] = a[i - 1] + d;
    }
}

/// Rotation vector of the shortest rotation taking +Y onto `u` (unit).
fn swing_from_up(u: DVec3) -> DVec3 {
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

/// Reads, maps and analyses one file.
pub fn analyse_file(path: &Path, opts: &ParseOptions) -> Result<(Clip, Resolved, Analysis), ParseError> {
    let clip = read_clip(path, opts.asf.as_deref(), opts.fps)?;
    let map = resolve(&clip.skeleton, opts.mapping.as_ref(), path)?;
    let fk = forward_kinematics(&clip);
    let a = analyse(&clip, &fk, &map, opts.up, path)?;
    Ok((clip, map, a))
}

/// The motion of one file: `id` = file name, `source` = `path` as given,
/// `meta` = `body_size`, `up`, `skeleton` (mapping table) and `mapping`
/// (canonical → source joint).
pub fn parse_motion(path: &Path, opts: &ParseOptions) -> Result<Motion, ParseError> {
    let (clip, map, a) = analyse_file(path, opts)?;
    Ok(to_motion(path, &clip.skeleton, &map, a))
}

/// Builds the `motions.jsonl` record of an analysed clip.
pub fn to_motion(path: &Path, skel: &Skeleton, map: &Resolved, a: Analysis) -> Motion {
    let id = path.file_name().map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned());
    let mut meta = BTreeMap::new();
    meta.insert("body_size".to_string(), Value::from(a.body_size));
    meta.insert("up".to_string(), Value::from(a.up.to_string()));
    meta.insert("skeleton".to_string(), Value::from(map.table.clone()));
    let mapping: serde_json::Map<String, Value> =
        CANON_JOINTS.iter().zip(map.names(skel)).map(|(c, s)| (c.name.to_string(), Value::from(s))).collect();
    meta.insert("mapping".to_string(), Value::Object(mapping));
    Motion {
        id,
        label: None,
        fps: a.fps,
        frames: a.frames,
        features: a.features,
        source: Some(path.display().to_string()),
        meta,
    }
}

/// World positions of the 16 canonical joints per frame, Y-up, file units.
pub fn canonical_positions(path: &Path, opts: &ParseOptions) -> Result<CanonPositions, ParseError> {
    let (_, _, a) = analyse_file(path, opts)?;
    Ok(CanonPositions {
        fps: a.fps,
        body_size: a.body_size,
        frames: a.canon_pos.iter().map(|p| std::array::from_fn(|c| p[c].to_array())).collect(),
    })
}

/// Reads a labels CSV: a header with `file` and `label` columns (others
/// allowed), one row per file. Errors name the file and 1-based line; a file
/// listed twice is an error.
pub fn read_labels(path: &Path) -> Result<BTreeMap<String, String>, ParseError> {
    let bytes = std::fs::read(path).map_err(|e| ParseError::io(path, e))?;
    let mut rdr = csv::ReaderBuilder::new().flexible(false).trim(csv::Trim::All).from_reader(bytes.as_slice());
    let header = rdr.headers().map_err(|e| csv_error(path, &e))?.clone();
    // A spreadsheet's UTF-8 byte-order mark must not hide the first column.
    let col = |name: &str| header.iter().position(|h| h.trim_start_matches('\u{feff}').eq_ignore_ascii_case(name));
    let (Some(fc), Some(lc)) = (col("file"), col("label")) else {
        return Err(ParseError::syntax(
            path,
            1,
            format!(
                "labels header must contain 'file' and 'label' columns, got '{}'",
                header.iter().collect::<Vec<_>>().join(",")
            ),
        ));
    };
    let mut out = BTreeMap::new();
    let mut first_line: BTreeMap<String, u64> = BTreeMap::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| csv_error(path, &e))?;
        let line = rec.position().map_or(0, |p| p.line()) as usize;
        let (file, label) = (rec.get(fc).unwrap_or(""), rec.get(lc).unwrap_or(""));
        if file.is_empty() || label.is_empty() {
            return Err(ParseError::syntax(path, line, "empty 'file' or 'label'"));
        }
        if let Some(first) = first_line.insert(file.to_string(), line as u64) {
            return Err(ParseError::syntax(path, line, format!("'{file}' is labelled twice (first at line {first})")));
        }
        out.insert(file.to_string(), label.to_string());
    }
    Ok(out)
}

fn csv_error(path: &Path, e: &csv::Error) -> ParseError {
    let line = e.position().map_or(1, |p| p.line() as usize);
    let msg = match e.kind() {
        csv::ErrorKind::UnequalLengths { expected_len, len, .. } => {
            format!("row has {len} fields, the header has {expected_len}")
        }
        csv::ErrorKind::Utf8 { .. } => "not UTF-8".to_string(),
        _ => e.to_string(),
    };
    ParseError::syntax(path, line, msg)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::Joint;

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
    fn derivatives_are_central_inside_and_one_sided_at_the_ends() {
        let x = [0.0, 1.0, 4.0, 9.0];
        assert_eq!(derivative(&x, 10.0), vec![10.0, 20.0, 40.0, 50.0]);
        assert_eq!(derivative(&[3.0], 10.0), vec![0.0]);
        let mut a = [3.0, -3.0, 3.1];
        unwrap_angles(&mut a);
        assert!((a[1] - (TAU - 3.0)).abs() < 1e-12 && (a[2] - 3.1).abs() < 1e-12);
    }

    #[test]
    fn tilt_is_the_swing_off_vertical() {
        let t = swing_from_up(DVec3::new(0.0, 0.5f64.sqrt(), 0.5f64.sqrt()));
        assert!((t - DVec3::X * (PI / 4.0)).length() < 1e-12, "{t}");
        assert_eq!(swing_from_up(DVec3::Y), DVec3::ZERO);
    }

    fn labels_file(text: &str) -> (tempfile::TempDir, PathBuf) {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("labels.csv");
        std::fs::write(&p, text).unwrap();
        (d, p)
    }

    #[test]
    fn labels_read_with_extra_columns_and_errors_name_the_line() {
        let (_d, p) = labels_file("take,file,label\n1,a.bvh,walk\n2,\"b,c.bvh\",run\n");
        let l = read_labels(&p).unwrap();
        assert_eq!(l.len(), 2);
        assert_eq!(l["b,c.bvh"], "run");
        let (_d, p) = labels_file("file,label\na.bvh,walk\nb.bvh\n");
        let e = read_labels(&p).unwrap_err().to_string();
        assert!(e.contains("labels.csv:3:"), "{e}");
        let (_d, p) = labels_file("name,label\na.bvh,walk\n");
        assert!(read_labels(&p).unwrap_err().to_string().contains("labels.csv:1:"));
        let (_d, p) = labels_file("\u{feff}file,label\r\nc.bvh,jump\r\n");
        assert_eq!(read_labels(&p).unwrap()["c.bvh"], "jump");
        let (_d, p) = labels_file("file,label\na.bvh,walk\na.bvh,run\n");
        let e = read_labels(&p).unwrap_err().to_string();
        assert!(e.contains(":3:") && e.contains("first at line 2"), "{e}");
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
                    let r =
                        DQuat::from_euler(glam::EulerRot::ZXY, 0.2 * ph.sin(), 0.4 * ph.cos(), 0.15 * (ph * 1.3).sin());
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
        let garbled =
            moved(&re_axed_with(&walk(1.0, 40, 1.3), 3, true), DQuat::from_rotation_x(FRAC_PI_2), DVec3::ZERO);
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
                    let rest_part =
                        l != Level::L1 && RECIPES[joints[k / 3]].secondary.first().map(|d| d.0) == Some(Dir::Rest);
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
}
