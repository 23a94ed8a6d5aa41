//! The in-memory form every source format is read into: a joint tree and,
//! per frame, each joint's local rotation and translation relative to its
//! parent. BVH and ASF/AMC differ in how they describe a skeleton (BVH:
//! offsets and Euler channels per joint; ASF: bones with a direction, a
//! length and a local `axis` frame, AMC: per-bone dof values), but both reduce
//! to this one model, so forward kinematics, skeleton mapping and features
//! are written once.
//!
//! Convention (the contract between the format readers and everything
//! after them): for joint `j` with parent `p`, in frame `f`,
//!
//! ```text
//! world_rot[j] = world_rot[p] * local_rot[f][j]
//! world_pos[j] = world_pos[p] + world_rot[p] * local_trans[f][j]
//! ```
//!
//! and for the root `world_rot = local_rot`, `world_pos = local_trans`.
//! A joint sits where its body part begins (BVH: the joint itself; ASF: the
//! start of the bone, i.e. the end of its parent bone), so `world_rot[j]` is
//! the orientation of the body part that starts at `j`. Leaf end points
//! (BVH `End Site`, the tip of a leaf ASF bone) are joints too, flagged
//! `end_site`, with no channels. Positions are in the file's own units, in
//! the file's own axes (up-axis detection happens later).

use glam::{DQuat, DVec3};

/// One joint of a source skeleton.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// The name as written in the file (End Sites get `<parent>_End`).
    pub name: String,
    /// Index of the parent joint; parents always come before children.
    pub parent: Option<usize>,
    /// Rest translation relative to the parent, in the parent's frame and
    /// the file's units (BVH OFFSET; ASF parent's direction × length).
    pub offset: DVec3,
    /// True for BVH `End Site` and ASF bone tips: no channels, no rotation.
    pub end_site: bool,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Skeleton {
    pub joints: Vec<Joint>,
}

impl Skeleton {
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }
    /// Joint `j`'s children, in index order, by a scan of every joint: for
    /// the children of many joints, [`Skeleton::children_lists`].
    pub fn children(&self, j: usize) -> impl Iterator<Item = usize> + '_ {
        self.joints.iter().enumerate().filter(move |(_, c)| c.parent == Some(j)).map(|(i, _)| i)
    }
    /// Every joint's [`Skeleton::children`], in one scan.
    pub fn children_lists(&self) -> Vec<Vec<usize>> {
        let mut out = vec![Vec::new(); self.joints.len()];
        for (i, j) in self.joints.iter().enumerate() {
            if let Some(p) = j.parent {
                out[p].push(i);
            }
        }
        out
    }
}

/// Bytes of the input limit a joint pose (one joint in one frame) takes:
/// real files spend more text on each (three angles at least), but joints
/// without channels spend none, and every pose costs about 112 bytes in
/// memory (local and world rotation and translation).
const BYTES_PER_POSE: u64 = 16;

/// The most joint poses (frames × joints) a clip may hold: one per
/// [`BYTES_PER_POSE`] bytes of the input limit
/// ([`motion_model::io::max_input`]), so that a small file of many
/// channel-less joints cannot ask for memory without bound.
pub fn max_poses() -> usize {
    usize::try_from(motion_model::io::max_input() / BYTES_PER_POSE).unwrap_or(usize::MAX)
}

/// Refuses a clip of `frames` × `joints` poses over `limit` (for
/// [`max_poses`]), with a message saying how to raise it.
pub fn check_poses(frames: usize, joints: usize, limit: usize) -> Result<(), String> {
    if frames.saturating_mul(joints) <= limit {
        return Ok(());
    }
    Err(format!(
        "{frames} frames × {joints} joints is over the limit of {limit} joint poses (one per {BYTES_PER_POSE} bytes of the input limit; raise it with --max-input-mib)"
    ))
}

/// A parsed clip in the common model. `local_rot` and `local_trans` are
/// `frames × joints`, row-major by frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Clip {
    pub skeleton: Skeleton,
    pub fps: f64,
    pub frames: usize,
    pub local_rot: Vec<DQuat>,
    pub local_trans: Vec<DVec3>,
}

impl Clip {
    pub fn n_joints(&self) -> usize {
        self.skeleton.joints.len()
    }
    pub fn local(&self, frame: usize, joint: usize) -> (DQuat, DVec3) {
        let k = frame * self.n_joints() + joint;
        (self.local_rot[k], self.local_trans[k])
    }

    /// The clip as an exporter with other joint axes would write it: joint
    /// j's frame turned by `q[j]` (W' = W·q_j), children's offsets and all
    /// local rotations and translations adapted, so every world position
    /// stays the same. `q` holds one rotation per joint. The features must
    /// not depend on such a choice of axes; this is the transform their unit
    /// tests and the real-data tests (`tests/real_data.rs`) check that with.
    pub fn re_axed(&self, q: &[DQuat]) -> Clip {
        let nj = self.n_joints();
        let mut c = self.clone();
        for joint in c.skeleton.joints.iter_mut() {
            if let Some(p) = joint.parent {
                joint.offset = q[p].inverse() * joint.offset;
            }
        }
        for f in 0..c.frames {
            for j in 0..nj {
                let k = f * nj + j;
                match self.skeleton.joints[j].parent {
                    Some(p) => {
                        c.local_rot[k] = q[p].inverse() * self.local_rot[k] * q[j];
                        c.local_trans[k] = q[p].inverse() * self.local_trans[k];
                    }
                    None => c.local_rot[k] = self.local_rot[k] * q[j],
                }
            }
        }
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn poses_are_bounded_without_overflow() {
        assert!(check_poses(10, 10, 100).is_ok());
        let e = check_poses(10, 11, 100).unwrap_err();
        assert!(e.contains("10 frames × 11 joints") && e.contains("--max-input-mib"), "{e}");
        assert!(check_poses(usize::MAX, 2, usize::MAX - 1).is_err());
        // The default input limit of 1 GiB allows 2^26 poses.
        assert_eq!(max_poses(), 1 << 26);
    }
}
