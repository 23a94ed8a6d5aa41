//! Query by key poses (the paper's §7 asks for queries a user can author
//! without a captured clip): a short list of poses, with optional rough
//! timing, found in the library's frames in order, any frames between them
//! skipped — as §4.3's elastic match lets a path skip frames.
//!
//! A sketch is read from a JSON file of canonical joint positions
//! ([`SketchFile`], `docs/formats.md`, "Sketches") or from a tiny BVH or
//! ASF/AMC clip, one pose per frame. A JSON sketch is turned into a clip of
//! a canonical skeleton in a T-pose rest (the joints of the
//! `hip-knee-ankle` table, leg length 1): each body part is swung, by the
//! least rotation from its parent's frame, onto the direction its joint
//! positions give. Then `mocap-parse` computes the clip's features exactly
//! as it computed the library's (the families and settings of its
//! `feature_spec`); the bone lengths are the canonical ones (positions give
//! directions).
//!
//! The match ([`match_take`]): with pose rows p₁…p_K and take rows f_t (both
//! at the comparison rate, level weights folded in, and only the **pose
//! columns** of each family — [`crate::columns`]: a few poses have no
//! velocities, yaw rates or path), the cost of frames
//! t₁ < … < t_K is `Σ_k d²(p_k, f_{t_k})` with each gap `t_{k+1} − t_k` in a
//! range: from the timing when the poses give times (`t`, seconds), within a
//! factor [`TIMING_TOLERANCE`] either way; else 1 frame to
//! [`DEFAULT_MAX_GAP_S`]. A dynamic programme over k with a sliding minimum
//! finds the best chain ending at every frame in O(K·n). The segment is
//! `t₁ ..= t_K`, its distance `√(cost / K)`, and overlapping segments are
//! suppressed as for clip queries.

use glam::{DMat3, DQuat, DVec3};
use mocap_parse::skeleton::{Clip, Joint, Skeleton};
use motion_model::{ExitCode, LevelWeights, Motion, CANON_JOINTS};
use serde::{Deserialize, Deserializer};
use std::collections::{BTreeMap, VecDeque};
use std::path::Path;

/// A pose gap given by timing may be this many times shorter or longer.
pub const TIMING_TOLERANCE: f64 = 2.0;
/// Without timing, poses may be up to this many seconds apart.
pub const DEFAULT_MAX_GAP_S: f64 = 2.0;
/// The largest pose time `t` (either sign), seconds: a day, longer than
/// any take; far larger ones overflow the gaps in frames, so that nothing
/// would match.
pub const MAX_TIME_S: f64 = 86_400.0;
/// The newest sketch file version this reader knows.
pub const FORMAT_VERSION: u32 = 1;

/// World positions of the 16 canonical joints (CANON_JOINTS order).
pub type Pose = [[f64; 3]; 16];

/// A sketch ready to match: its poses as a motion (one frame per pose),
/// their times if given, the level weights it asks for, and the canonical
/// joint positions of each pose (for pictures).
#[derive(Clone, Debug)]
pub struct Sketch {
    pub name: String,
    pub poses: Motion,
    /// The poses mirrored left to right, when the sketch stands for either
    /// side (`"mirror": true`): a take matches the better of the two.
    pub mirrored: Option<Motion>,
    pub times: Option<Vec<f64>>,
    /// The file's own level weights, winning over the search's.
    pub weights: Option<LevelWeights>,
    pub positions: Vec<Pose>,
}

/// A joint name of the canonical skeleton; any other name is an error
/// where it stands in the file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
struct JointName(usize);

impl<'de> Deserialize<'de> for JointName {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        motion_model::canon::joint_index(&s).map(JointName).ok_or_else(|| {
            let names: Vec<&str> = CANON_JOINTS.iter().map(|j| j.name).collect();
            let s = motion_model::clipped(&s);
            serde::de::Error::custom(format!("unknown joint '{s}' (the canonical joints are {})", names.join(", ")))
        })
    }
}

/// One pose of a JSON sketch.
#[derive(Clone, Debug, Deserialize)]
struct PoseRecord {
    /// Seconds from the first pose (all poses or none).
    #[serde(default, deserialize_with = "time")]
    t: Option<f64>,
    /// Canonical joint → `[left, up, forward]` in leg lengths, the floor
    /// under the standing pelvis at the origin. Joints left out keep the
    /// standing pose ([`standing`]).
    joints: BTreeMap<JointName, [f64; 3]>,
}

/// The JSON sketch file (`docs/formats.md`, "Sketches").
#[derive(Clone, Debug, Deserialize)]
pub struct SketchFile {
    #[serde(default = "one")]
    format_version: u32,
    #[serde(default)]
    name: Option<String>,
    /// Level weights L1…L5 of the match (default: the search's).
    #[serde(default, deserialize_with = "weights")]
    weights: Option<[f64; 5]>,
    /// Match the poses mirrored left to right too.
    #[serde(default)]
    mirror: bool,
    poses: Vec<PoseRecord>,
}

fn one() -> u32 {
    1
}

// Bounded while parsing, so that the error names the line where the
// number stands.
fn time<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
    let t = Option::<f64>::deserialize(d)?;
    if let Some(t) = t.filter(|t| t.abs() > MAX_TIME_S) {
        return Err(serde::de::Error::custom(format!("pose time {t:e} is beyond ±{MAX_TIME_S} s")));
    }
    Ok(t)
}

/// Level weights up to the stages' [`motion_model::MAX_WEIGHT`]: weights are
/// relative, and far larger ones overflow the squared distances to
/// infinity, so that nothing would match.
fn weights<'de, D: Deserializer<'de>>(d: D) -> Result<Option<[f64; 5]>, D::Error> {
    use motion_model::MAX_WEIGHT;
    let w = Option::<[f64; 5]>::deserialize(d)?;
    if let Some(x) = w.iter().flatten().find(|x| x.abs() > MAX_WEIGHT) {
        return Err(serde::de::Error::custom(format!(
            "level weight {x:e} is above {MAX_WEIGHT} (weights are relative)"
        )));
    }
    Ok(w)
}

/// Why a sketch cannot be read: always names the file (and line).
#[derive(Debug, thiserror::Error)]
pub enum SketchError {
    #[error(transparent)]
    File(#[from] motion_model::Error),
    #[error(transparent)]
    Parse(#[from] mocap_parse::ParseError),
}

impl ExitCode for SketchError {
    fn exit_code(&self) -> u8 {
        match self {
            SketchError::File(e) => e.exit_code(),
            SketchError::Parse(e) => e.exit_code(),
        }
    }
}

/// Reads a sketch: JSON by its extension (stdin, `-`, by its first
/// non-blank byte, `{`), else a mocap file (BVH, AMC) parsed with `opts`,
/// one pose per frame. Either way its features are `opts.features` (give
/// the library's, `FeatureOptions::from_spec`).
pub fn read_sketch(path: &Path, opts: &mocap_parse::ParseOptions) -> Result<Sketch, SketchError> {
    let is_json = if motion_model::io::is_stdio(path) {
        // Kept once read, so the parse below reads the same bytes.
        motion_model::io::read_bytes(path)?.iter().find(|b| !b.is_ascii_whitespace()) == Some(&b'{')
    } else {
        path.extension().is_some_and(|e| e.eq_ignore_ascii_case("json"))
    };
    if !is_json {
        let poses = mocap_parse::parse_motion(path, opts)?;
        let pos = mocap_parse::canonical_positions(path, opts)?;
        let times = Some((0..poses.frames).map(|f| f as f64 / poses.fps).collect());
        let name = poses.id.clone();
        return Ok(Sketch { name, poses, mirrored: None, times, weights: None, positions: pos.frames });
    }
    let bytes = motion_model::io::read_bytes(path)?;
    let at = |line: usize, msg: String| motion_model::Error::format(path, line, msg);
    let file: SketchFile =
        serde_json::from_slice(motion_model::io::without_bom(&bytes)).map_err(|e| at(e.line(), e.to_string()))?;
    if file.format_version > FORMAT_VERSION {
        return Err(at(
            0,
            format!("format_version {} is newer than this reader's {FORMAT_VERSION}", file.format_version),
        )
        .into());
    }
    let weights = file.weights.map(LevelWeights);
    if let Some(w) = &weights {
        w.check().map_err(|m| at(0, m))?;
    }
    let times = pose_times(&file.poses).map_err(|m| at(0, m))?;
    let positions: Vec<Pose> = file.poses.iter().map(pose_of).collect();
    let name = file.name.unwrap_or_else(|| path.display().to_string());
    let poses = analyse(&sketch_clip(&positions), &opts.features, path)?;
    let mirrored = if file.mirror {
        let m: Vec<Pose> = positions.iter().map(mirror).collect();
        Some(analyse(&sketch_clip(&m), &opts.features, path)?)
    } else {
        None
    };
    Ok(Sketch { name, poses, mirrored, times, weights, positions })
}

fn pose_times(poses: &[PoseRecord]) -> Result<Option<Vec<f64>>, String> {
    if poses.is_empty() {
        return Err("a sketch needs at least one pose".into());
    }
    let given = poses.iter().filter(|p| p.t.is_some()).count();
    if given == 0 {
        return Ok(None);
    }
    if given != poses.len() {
        return Err("give every pose a time \"t\", or none".into());
    }
    let t: Vec<f64> = poses.iter().map(|p| p.t.expect("checked")).collect();
    // Also rejects NaN, which no comparison admits.
    if t.windows(2).any(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater)) {
        return Err(format!("pose times must increase, got {t:?}"));
    }
    Ok(Some(t))
}

/// The standing pose every unspecified joint keeps: upright, arms hanging.
pub fn standing() -> Pose {
    let mut p = [[0.0; 3]; 16];
    for (c, j) in CANON_JOINTS.iter().enumerate() {
        p[c] = match j.name {
            "Root" => [0.0, 1.05, 0.0],
            "LHip" => [0.1, 1.0, 0.0],
            "RHip" => [-0.1, 1.0, 0.0],
            "Chest" => [0.0, 1.35, 0.0],
            "LKnee" => [0.1, 0.5, 0.0],
            "RKnee" => [-0.1, 0.5, 0.0],
            "Neck" => [0.0, 1.6, 0.0],
            "LShoulder" => [0.17, 1.55, 0.0],
            "RShoulder" => [-0.17, 1.55, 0.0],
            "LAnkle" => [0.1, 0.0, 0.0],
            "RAnkle" => [-0.1, 0.0, 0.0],
            "Head" => [0.0, 1.7, 0.0],
            "LElbow" => [0.2, 1.27, 0.0],
            "RElbow" => [-0.2, 1.27, 0.0],
            "LWrist" => [0.21, 1.02, 0.03],
            "RWrist" => [-0.21, 1.02, 0.03],
            other => unreachable!("canonical joint {other}"),
        };
    }
    p
}

/// The pose mirrored left to right: left and right joints swapped, the
/// left coordinate negated.
pub fn mirror(p: &Pose) -> Pose {
    let mut out = *p;
    for (c, j) in CANON_JOINTS.iter().enumerate() {
        let other = match j.name.strip_prefix('L') {
            Some(rest) => format!("R{rest}"),
            None => match j.name.strip_prefix('R') {
                Some(rest) if j.name != "Root" => format!("L{rest}"),
                _ => j.name.to_string(),
            },
        };
        let v = p[canon(&other)];
        out[c] = [-v[0], v[1], v[2]];
    }
    out
}

fn pose_of(r: &PoseRecord) -> Pose {
    let mut p = standing();
    for (j, v) in &r.joints {
        p[j.0] = *v;
    }
    p
}

/// The canonical skeleton of JSON sketches: source joint name, canonical
/// joint it maps to (or None for an end site), parent, rest offset.
/// (source name, canonical joint or None for an end site, parent, rest offset).
type SkeletonJoint = (&'static str, Option<&'static str>, Option<usize>, [f64; 3]);

const SKELETON: [SkeletonJoint; 21] = [
    ("Hips", Some("Root"), None, [0.0, 1.05, 0.0]),
    ("LeftHip", Some("LHip"), Some(0), [0.1, -0.05, 0.0]),
    ("LeftKnee", Some("LKnee"), Some(1), [0.0, -0.5, 0.0]),
    ("LeftAnkle", Some("LAnkle"), Some(2), [0.0, -0.5, 0.0]),
    ("LeftToe", None, Some(3), [0.0, -0.05, 0.15]),
    ("RightHip", Some("RHip"), Some(0), [-0.1, -0.05, 0.0]),
    ("RightKnee", Some("RKnee"), Some(5), [0.0, -0.5, 0.0]),
    ("RightAnkle", Some("RAnkle"), Some(6), [0.0, -0.5, 0.0]),
    ("RightToe", None, Some(7), [0.0, -0.05, 0.15]),
    ("Chest", Some("Chest"), Some(0), [0.0, 0.3, 0.0]),
    ("Neck", Some("Neck"), Some(9), [0.0, 0.25, 0.0]),
    ("Head", Some("Head"), Some(10), [0.0, 0.1, 0.0]),
    ("HeadTop", None, Some(11), [0.0, 0.18, 0.0]),
    ("LeftShoulder", Some("LShoulder"), Some(9), [0.17, 0.2, 0.0]),
    ("LeftElbow", Some("LElbow"), Some(13), [0.28, 0.0, 0.0]),
    ("LeftWrist", Some("LWrist"), Some(14), [0.25, 0.0, 0.0]),
    ("RightShoulder", Some("RShoulder"), Some(9), [-0.17, 0.2, 0.0]),
    ("RightElbow", Some("RElbow"), Some(16), [-0.28, 0.0, 0.0]),
    ("RightWrist", Some("RWrist"), Some(17), [-0.25, 0.0, 0.0]),
    ("LeftHand", None, Some(15), [0.08, 0.0, 0.0]),
    ("RightHand", None, Some(18), [-0.08, 0.0, 0.0]),
];

fn canon(name: &str) -> usize {
    motion_model::canon::joint_index(name).expect("canonical joint")
}

/// The least rotation taking direction `from` onto `to` (identity when
/// either is degenerate).
fn swing(from: DVec3, to: DVec3) -> DQuat {
    match (from.try_normalize(), to.try_normalize()) {
        (Some(a), Some(b)) => DQuat::from_rotation_arc(a, b),
        _ => DQuat::IDENTITY,
    }
}

/// A frame with `primary` exactly along axis `along` (X or Y) and
/// `secondary` fixing the twist; identity when degenerate.
fn frame(x: DVec3, y: DVec3, x_primary: bool) -> DQuat {
    let (Some(x), Some(y)) = (x.try_normalize(), y.try_normalize()) else { return DQuat::IDENTITY };
    let (x, y) = if x_primary {
        (x, (y - y.dot(x) * x).try_normalize())
    } else {
        ((x - x.dot(y) * y).normalize_or_zero(), Some(y))
    };
    let Some(y) = y else { return DQuat::IDENTITY };
    if x == DVec3::ZERO {
        return DQuat::IDENTITY;
    }
    DQuat::from_mat3(&DMat3::from_cols(x, y, x.cross(y))).normalize()
}

/// The world rotation of every source joint of [`SKELETON`] in pose `p`.
fn world_rotations(p: &Pose) -> Vec<DQuat> {
    let v = |name: &str| DVec3::from(p[canon(name)]);
    let mut rot = vec![DQuat::IDENTITY; SKELETON.len()];
    for (j, &(_, c, parent, _)) in SKELETON.iter().enumerate() {
        let parent_rot = parent.map_or(DQuat::IDENTITY, |q| rot[q]);
        rot[j] = match c {
            Some("Root") => frame(v("LHip") - v("RHip"), v("Chest") - v("Root"), true),
            Some("Chest") => frame(v("LShoulder") - v("RShoulder"), v("Neck") - v("Chest"), false),
            Some(name) => {
                // The body part runs to the joint's canonical child, if it has one.
                let child = CANON_JOINTS
                    .iter()
                    .position(|k| k.parent == Some(name) && !matches!(k.name, "LShoulder" | "RShoulder"));
                let child_joint = SKELETON.iter().position(|s| s.2 == Some(j) && s.1.is_some());
                match (child, child_joint) {
                    (Some(k), Some(cj)) => {
                        let rest = parent_rot * DVec3::from(SKELETON[cj].3);
                        swing(rest, DVec3::from(p[k]) - v(name)) * parent_rot
                    }
                    _ => parent_rot,
                }
            }
            None => parent_rot,
        };
    }
    rot
}

/// The clip of a list of poses (one frame each, at 1 fps: the rows are
/// poses, not samples of time).
fn sketch_clip(poses: &[Pose]) -> Clip {
    let joints = SKELETON
        .iter()
        .map(|&(name, c, parent, offset)| Joint {
            name: name.to_string(),
            parent,
            offset: DVec3::from(offset),
            end_site: c.is_none(),
        })
        .collect();
    let (mut local_rot, mut local_trans) = (Vec::new(), Vec::new());
    for p in poses {
        let world = world_rotations(p);
        for (j, &(_, _, parent, offset)) in SKELETON.iter().enumerate() {
            match parent {
                Some(q) => {
                    local_rot.push(world[q].inverse() * world[j]);
                    local_trans.push(DVec3::from(offset));
                }
                None => {
                    local_rot.push(world[j]);
                    local_trans.push(DVec3::from(p[canon("Root")]));
                }
            }
        }
    }
    Clip { skeleton: Skeleton { joints }, fps: 1.0, frames: poses.len(), local_rot, local_trans }
}

fn analyse(
    clip: &Clip,
    features: &mocap_parse::FeatureOptions,
    path: &Path,
) -> Result<Motion, mocap_parse::ParseError> {
    let map = mocap_parse::mapping::resolve(&clip.skeleton, None, path)?;
    let fk = mocap_parse::forward_kinematics(clip);
    let a = mocap_parse::features::analyse_with(clip, &fk, &map, Some(mocap_parse::UpAxis::Y), features, path)?;
    Ok(mocap_parse::features::to_motion(path, &clip.skeleton, &map, a))
}

/// Gap range (in rows at `rate`) between consecutive poses.
pub fn gaps(times: Option<&[f64]>, poses: usize, rate: f64) -> Vec<(usize, usize)> {
    match times {
        Some(t) => t
            .windows(2)
            .map(|w| {
                let d = (w[1] - w[0]) * rate;
                ((d / TIMING_TOLERANCE).floor().max(1.0) as usize, (d * TIMING_TOLERANCE).ceil().max(1.0) as usize)
            })
            .collect(),
        None => vec![(1, (DEFAULT_MAX_GAP_S * rate).ceil().max(1.0) as usize); poses.saturating_sub(1)],
    }
}

/// The best chain of frames ending at each frame of `take` (rows), as
/// `(cost, frames)`; `None` where no chain ends. `poses` are the sketch's
/// rows, `gaps` from [`gaps`].
pub fn match_take(
    poses: &crate::Series,
    gaps: &[(usize, usize)],
    take: &crate::Series,
) -> Vec<Option<(f64, Vec<usize>)>> {
    let (n, k) = (take.len(), poses.len());
    let cost_at = |i: usize, t: usize| crate::series::sq_dist(poses.row(i), take.row(t)) as f64;
    let mut cur: Vec<f64> = (0..n).map(|t| cost_at(0, t)).collect();
    let mut back: Vec<Vec<usize>> = Vec::with_capacity(k.saturating_sub(1));
    for (i, &(gmin, gmax)) in gaps.iter().enumerate() {
        let mut next = vec![f64::INFINITY; n];
        let mut from = vec![usize::MAX; n];
        let mut dq: VecDeque<usize> = VecDeque::new();
        let mut entered = 0; // frames t' < entered have been offered to the window
        for t in 0..n {
            // Window of predecessors: t − gmax ..= t − gmin.
            while entered + gmin <= t {
                while dq.back().is_some_and(|&b| cur[b] >= cur[entered]) {
                    dq.pop_back();
                }
                dq.push_back(entered);
                entered += 1;
            }
            while dq.front().is_some_and(|&f| f + gmax < t) {
                dq.pop_front();
            }
            if let Some(&best) = dq.front() {
                if cur[best].is_finite() {
                    next[t] = cur[best] + cost_at(i + 1, t);
                    from[t] = best;
                }
            }
        }
        back.push(from);
        cur = next;
    }
    (0..n)
        .map(|t| {
            if !cur[t].is_finite() {
                return None;
            }
            let mut chain = vec![t];
            for b in back.iter().rev() {
                chain.push(b[*chain.last().expect("non-empty")]);
            }
            chain.reverse();
            Some((cur[t], chain))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn huge_weights_and_times_are_refused_with_the_line() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("s.json");
        let opts = mocap_parse::ParseOptions::default();
        let pose = |t: &str| format!("{{\"t\": {t}, \"joints\": {{}}}}");
        let ok = |w: &str, t: &str| {
            format!("{{\"weights\": [{w}, 1, 1, 1, 1],\n\"poses\": [{}, \n{}]}}", pose("0"), pose(t))
        };
        std::fs::write(&p, ok("1e6", "86400")).unwrap();
        read_sketch(&p, &opts).unwrap();
        for (text, want) in [
            (ok("1e308", "1"), "s.json:1: level weight 1e308 is above 1000000"),
            (ok("1", "1e300"), "s.json:3: pose time 1e300 is beyond ±86400 s"),
            (ok("1", "-86400.5"), "s.json:3: pose time -8.64005e4"),
        ] {
            std::fs::write(&p, text).unwrap();
            let e = read_sketch(&p, &opts).unwrap_err();
            assert_eq!(e.exit_code(), 2, "{e}");
            assert!(e.to_string().contains(want), "{want}: {e}");
        }
    }
}
