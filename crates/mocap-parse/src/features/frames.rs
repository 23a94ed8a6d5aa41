//! Anatomical frames: from source joints to canonical body parts.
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
// `!(x >= y)` is meant: it is also true for NaN, which must be rejected.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::{rest_up, UpAxis};
use crate::error::ParseError;
use crate::fk::Fk;
use crate::mapping::Resolved;
use crate::skeleton::{Clip, Skeleton};
use glam::{DMat3, DQuat, DVec3};
use motion_model::CANON_JOINTS;
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};
use std::path::Path;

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

pub(crate) const PARENT: [Option<usize>; 16] = {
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

/// Whether canonical joint `c`'s frame comes from the rest pose (no
/// direction of its own fixes its twist).
#[cfg(test)]
pub(crate) fn is_rest_part(c: usize) -> bool {
    RECIPES[c].secondary.first().map(|d| d.0) == Some(Dir::Rest)
}

/// A clip after forward kinematics, turned to Y-up, with its canonical
/// joints' positions and the body size: what every feature family reads.
pub(crate) struct Posed<'a> {
    pub skel: &'a Skeleton,
    pub fk: &'a Fk,
    pub map: &'a Resolved,
    to_y_up: DQuat,
    pub n: usize,
    pub fps: f64,
    pub canon_pos: Vec<[DVec3; 16]>,
    pub body_size: f64,
    /// Source children of each canonical joint (the leaves' tips).
    children: Vec<Vec<usize>>,
}

impl<'a> Posed<'a> {
    pub fn new(clip: &'a Clip, fk: &'a Fk, map: &'a Resolved, up: UpAxis, path: &Path) -> Result<Self, ParseError> {
        let to_y_up = match up {
            UpAxis::Y => DQuat::IDENTITY,
            UpAxis::Z => DQuat::from_rotation_x(-FRAC_PI_2),
        };
        let n = clip.frames;
        let nj = fk.joints;
        let canon_pos: Vec<[DVec3; 16]> =
            (0..n).map(|f| std::array::from_fn(|c| to_y_up * fk.world_pos[f * nj + map.source[c]])).collect();
        let body_size = super::leg_length(&canon_pos);
        if !(body_size.is_finite() && body_size > 0.0) {
            return Err(ParseError::invalid(
                path,
                format!("leg length (hip → knee → ankle) is {body_size}: cannot scale features (check the mapping)"),
            ));
        }
        let children = (0..16).map(|c| clip.skeleton.children(map.source[c]).collect()).collect();
        Ok(Posed { skel: &clip.skeleton, fk, map, to_y_up, n, fps: clip.fps, canon_pos, body_size, children })
    }

    /// World position of source joint `j` in frame `f`, Y-up.
    pub fn pos_all(&self, f: usize, j: usize) -> DVec3 {
        self.to_y_up * self.fk.world_pos[f * self.fk.joints + j]
    }

    /// World orientation of source joint `j` in frame `f`, Y-up.
    pub fn rot_all(&self, f: usize, j: usize) -> DQuat {
        self.to_y_up * self.fk.world_rot[f * self.fk.joints + j]
    }

    fn min_bone(&self) -> f64 {
        MIN_BONE * self.body_size
    }

    /// The bone of canonical joint `c` in frame `f` (module docs, *Bone*).
    fn bone(&self, f: usize, c: usize) -> Option<DVec3> {
        let p = self.canon_pos[f][c];
        let kids = &self.children[c];
        let tip = match TIP[c] {
            Some(t) => Some(self.canon_pos[f][t]),
            None if !kids.is_empty() => {
                Some(kids.iter().map(|&k| self.pos_all(f, k)).sum::<DVec3>() / kids.len() as f64)
            }
            None => None,
        };
        if let Some(t) = tip {
            if (t - p).length() > self.min_bone() {
                return Some(t - p);
            }
        }
        // Continue the parent's direction (zero-length end sites, shared joints).
        let mut c2 = c;
        while let Some(pc) = PARENT[c2] {
            let d = self.canon_pos[f][c2] - self.canon_pos[f][pc];
            if d.length() > self.min_bone() {
                return Some(d);
            }
            c2 = pc;
        }
        None
    }

    /// Root → chest at the rest pose, when it can be trusted as rigid in the
    /// pelvis; zero otherwise (then [`Dir::Bone`] takes over).
    fn rest_spine(&self) -> DVec3 {
        let (skel, map) = (self.skel, self.map);
        let mut v = DVec3::ZERO;
        let mut k = Some(map.source[3]);
        while let Some(j) = k.filter(|&j| j != map.source[0]) {
            v += skel.joints[j].offset;
            k = skel.joints[j].parent;
        }
        // Trusted when the rest pose is a pose (its feet → head is up, see
        // `rest_up`), or else lies within 45° of the clip's mean spine (in
        // the root's frame; Bandai-Namco: ≤ 1.3°).
        let mut mean = DVec3::ZERO;
        for f in 0..self.n {
            let d = self.canon_pos[f][3] - self.canon_pos[f][0];
            if d.length() > self.min_bone() {
                mean += self.rot_all(f, map.source[0]).inverse() * d.normalize();
            }
        }
        let pose_like = rest_up(skel, map).is_some();
        let ok = k.is_some()
            && v.length() > self.min_bone()
            && (pose_like || (mean.length() > 0.0 && v.angle_between(mean) < FRAC_PI_4));
        if ok {
            v
        } else {
            DVec3::ZERO
        }
    }

    /// A direction in frame `f` with its weight (hinges: sin² of the bend).
    fn dir(&self, f: usize, c: usize, d: Dir, rest_spine: DVec3) -> Option<(DVec3, f64)> {
        let p = &self.canon_pos[f];
        let v = match d {
            Dir::Bone => self.bone(f, c)?,
            Dir::PelvisLateral => p[1] - p[2],
            Dir::ShoulderLateral => p[7] - p[8],
            Dir::ChestForward => (p[7] - p[8]).cross(self.bone(f, 3)?),
            Dir::RestSpine => self.rot_all(f, self.map.source[0]) * rest_spine,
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
        (v.length() > self.min_bone()).then(|| (v.normalize(), 1.0))
    }

    /// `A_c` of every canonical joint: the constant change from joint axes
    /// to anatomical axes (module docs).
    pub fn frame_fixes(&self) -> [DQuat; 16] {
        let rest_spine = self.rest_spine();
        let mut frame_fix = [DQuat::IDENTITY; 16];
        for c in 0..16 {
            let recipe = &RECIPES[c];
            if recipe.secondary.first().map(|d| d.0) == Some(Dir::Rest) {
                let p = PARENT[c].expect("the root has directions of its own");
                frame_fix[c] = rest_frame(self.skel, self.map, c, frame_fix[p], recipe.primary.1, self.min_bone());
                continue;
            }
            for &(sd, sa) in recipe.secondary {
                if let Some(q) = self.mean_fix(c, recipe.primary, (sd, sa), rest_spine) {
                    frame_fix[c] = q;
                    break;
                }
            }
        }
        frame_fix
    }

    /// The weighted mean of `W⁻¹ · G` over the frames where the primary and
    /// this secondary direction are both valid and far enough from parallel.
    fn mean_fix(&self, c: usize, (pd, pa): (Dir, Ax), (sd, sa): (Dir, Ax), rest_spine: DVec3) -> Option<DQuat> {
        let s = self.map.source[c];
        let mut sum = glam::DVec4::ZERO;
        let mut reference: Option<DQuat> = None;
        for f in 0..self.n {
            let Some((pv, _)) = self.dir(f, c, pd, rest_spine) else { continue };
            let Some((sv, hinge_w)) = self.dir(f, c, sd, rest_spine) else { continue };
            let sine = pv.cross(sv).length();
            if !(sine >= MIN_SINE) {
                continue;
            }
            let g = frame_from(pv, pa, sv, sa);
            let mut a = self.rot_all(f, s).inverse() * g;
            let r = *reference.get_or_insert(a);
            if a.dot(r) < 0.0 {
                a = -a;
            }
            sum += glam::DVec4::from(a) * (sine * sine * hinge_w);
        }
        (sum.length() > 0.0).then(|| DQuat::from_vec4(sum.normalize()))
    }

    /// The anatomical frame `F_c(f) = W_s(c)(f) · A_c`.
    pub fn anat(&self, fix: &[DQuat; 16], f: usize, c: usize) -> DQuat {
        (self.rot_all(f, self.map.source[c]) * fix[c]).normalize()
    }
}
