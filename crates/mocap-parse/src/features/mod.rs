//! The paper's hierarchical motion description (§3, Eq. 1; §4.3 replaces
//! root position by velocity) as per-frame feature vectors per level, in
//! one or more *feature families*.
//!
//! Every family gives each of the five levels (docs/formats.md: L1 the root,
//! L2 hips and chest, … L5 the hands) its vector per frame; a record holds
//! the families asked for side by side, described by its `feature_spec`
//! (`motion_model::family`). The families:
//!
//! | family | L1 | L2–L5, per canonical joint | module |
//! |---|---|---|---|
//! | `rotation` (the paper's, `--paper`) | root velocity, yaw rate, pelvis tilt (6) | rotation vector relative to the canonical parent (3) | [`rotation`] |
//! | `position` | smoothed root velocity, yaw rate (4) | position relative to the pelvis (3) | [`position`] |
//! | `velocity` | d/dt of `position`'s L1 (4) | d/dt of the position (3) | [`position`] |
//! | `direction` | pelvis up axis (3) | unit bone direction from the parent (3) | [`position`] |
//! | `trajectory` | displacement since the first frame, x and z (2) | — | [`position`] |
//! | `shape` | — | `position` about the clip's mean, over its RMS amplitude (3) | [`position`] |
//! | `support` | the lower foot's speed, log scale: planted or in flight (1) | — | [`support`] |
//! | `world` | pelvis relative to the file's root joint (3) | position relative to the file's root joint, world axes, file units (3) | [`position`] |
//!
//! All but `world` are expressed in the body's heading frame (`support`, a
//! speed, needs no frame) and divided by the body size, so the same motion
//! performed in any direction, at any place, by any body size gives the
//! same values (tested). Which families retrieve best, and why, is measured
//! in `docs/retrieval.md`.
//!
//! The anatomical frames that make rotations comparable across skeletons
//! are built in [`frames`].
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
//! ## Heading
//!
//! The heading is `ψ = atan2(fwd.x, fwd.z)` with `fwd = pelvis left axis ×
//! up`: the pelvis's forward direction in the ground plane, still defined
//! when the pelvis pitches forward or back by 90° (bowing, lying on the
//! back), unwrapped over the clip.

// `!(x >= y)` is meant: it is also true for NaN, which must be rejected.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod frames;
pub mod position;
pub mod rotation;
pub mod signal;
pub mod support;
#[cfg(test)]
mod tests;

use crate::error::ParseError;
use crate::fk::{forward_kinematics, read_clip, Fk};
use crate::mapping::{resolve, Mapping, Resolved};
use crate::skeleton::{Clip, Skeleton};
use frames::Posed;
use glam::{DQuat, DVec3};
use motion_model::family::{FamilySpec, FeatureSpec};
use motion_model::{Level, Motion, CANON_JOINTS};
use serde_json::Value;
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

pub use rotation::rotation_vector;
pub use signal::gaussian_smooth;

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

/// A feature family (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Family {
    Rotation,
    Position,
    Velocity,
    Direction,
    Trajectory,
    Shape,
    Support,
    World,
}

impl Family {
    pub const ALL: [Family; 8] = [
        Family::Rotation,
        Family::Position,
        Family::Velocity,
        Family::Direction,
        Family::Trajectory,
        Family::Shape,
        Family::Support,
        Family::World,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Family::Rotation => "rotation",
            Family::Position => "position",
            Family::Velocity => "velocity",
            Family::Direction => "direction",
            Family::Trajectory => "trajectory",
            Family::Shape => "shape",
            Family::Support => "support",
            Family::World => "world",
        }
    }

    /// Columns per level, L1…L5.
    pub fn dims(self) -> [usize; 5] {
        match self {
            Family::Rotation => position::joint_dims(6),
            Family::Position | Family::Velocity => position::joint_dims(4),
            Family::Direction | Family::World => position::joint_dims(3),
            Family::Trajectory => [2, 0, 0, 0, 0],
            Family::Shape => position::joint_dims(0),
            Family::Support => [1, 0, 0, 0, 0],
        }
    }

    /// Whether the family depends on the smoothing settings (the heading
    /// frame's, or `support`'s stride average of the velocity span).
    fn smoothed(self) -> bool {
        !matches!(self, Family::Rotation | Family::World)
    }

    fn rows(self, b: &Body) -> LevelRows {
        match self {
            Family::Rotation => rotation::rows(b),
            Family::Position => position::position(b),
            Family::Velocity => position::velocity(b),
            Family::Direction => position::direction(b),
            Family::Trajectory => position::trajectory(b),
            Family::Shape => position::shape(b),
            Family::Support => support::support(b),
            Family::World => position::world(b),
        }
    }
}

impl fmt::Display for Family {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Family {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Family::ALL.into_iter().find(|f| f.name().eq_ignore_ascii_case(s.trim())).ok_or_else(|| {
            let names: Vec<&str> = Family::ALL.iter().map(|f| f.name()).collect();
            format!("unknown feature family '{s}' (expected one of {})", names.join(", "))
        })
    }
}

/// Which families to compute, and the smoothing of the heading-frame ones.
#[derive(Clone, Debug, PartialEq)]
pub struct FeatureOptions {
    pub families: Vec<Family>,
    /// σ of the Gaussian that smooths the heading, seconds.
    pub heading_smoothing_s: f64,
    /// σ of the Gaussian that smooths the root velocity (and averages
    /// `support` over a stride), seconds.
    pub velocity_smoothing_s: f64,
}

/// The default heading smoothing, seconds: about two strides, so that the
/// pelvis's sway with every step leaves the frame (measured in
/// docs/retrieval.md).
pub const DEFAULT_HEADING_SMOOTHING_S: f64 = 2.0;
/// The default root-velocity smoothing, seconds (about one stride).
pub const DEFAULT_VELOCITY_SMOOTHING_S: f64 = 0.5;

impl Default for FeatureOptions {
    /// The project's default families, chosen on validation folds
    /// (docs/retrieval.md): `position`, `trajectory`, `shape` and `support`.
    fn default() -> Self {
        FeatureOptions::with(vec![Family::Position, Family::Trajectory, Family::Shape, Family::Support])
    }
}

impl FeatureOptions {
    /// The paper's description (§3): rotation vectors only.
    pub fn paper() -> Self {
        FeatureOptions::with(vec![Family::Rotation])
    }

    /// `families` with the default smoothing.
    pub fn with(families: Vec<Family>) -> Self {
        FeatureOptions {
            families,
            heading_smoothing_s: DEFAULT_HEADING_SMOOTHING_S,
            velocity_smoothing_s: DEFAULT_VELOCITY_SMOOTHING_S,
        }
    }

    /// Checks the list and the spans.
    pub fn validate(&self) -> Result<(), String> {
        if self.families.is_empty() {
            return Err("no feature family asked for".into());
        }
        if let Some(f) = self.families.iter().enumerate().find(|(i, f)| self.families[..*i].contains(f)) {
            return Err(format!("feature family '{}' is asked for twice", f.1));
        }
        if self.families.iter().all(|f| matches!(f, Family::Trajectory | Family::Support)) {
            return Err("the trajectory and support families give levels L2–L5 no features; add another".into());
        }
        if self.families.iter().all(|f| *f == Family::Shape) {
            return Err("the shape family alone gives level L1 no features; add another".into());
        }
        for (what, v) in [("heading", self.heading_smoothing_s), ("velocity", self.velocity_smoothing_s)] {
            if !(v.is_finite() && (0.0..=60.0).contains(&v)) {
                return Err(format!("{what} smoothing must be between 0 and 60 seconds, got {v}"));
            }
        }
        Ok(())
    }

    /// The spec a record computed with these options carries.
    pub fn spec(&self) -> FeatureSpec {
        let families = self.families.iter().map(|f| FamilySpec::new(f.name(), f.dims())).collect();
        let mut settings = BTreeMap::new();
        if self.families.iter().any(|f| f.smoothed()) {
            settings.insert("heading_smoothing_s".to_string(), Value::from(self.heading_smoothing_s));
            settings.insert("velocity_smoothing_s".to_string(), Value::from(self.velocity_smoothing_s));
        }
        FeatureSpec { families, settings }
    }

    /// The options that reproduce a library's records, so that a query file
    /// is described exactly as the library was.
    pub fn from_spec(spec: &FeatureSpec) -> Result<Self, String> {
        let families = spec.families.iter().map(|f| f.name.parse()).collect::<Result<Vec<Family>, _>>()?;
        let get = |k: &str, d: f64| spec.settings.get(k).and_then(Value::as_f64).unwrap_or(d);
        let o = FeatureOptions {
            families,
            heading_smoothing_s: get("heading_smoothing_s", DEFAULT_HEADING_SMOOTHING_S),
            velocity_smoothing_s: get("velocity_smoothing_s", DEFAULT_VELOCITY_SMOOTHING_S),
        };
        o.validate()?;
        Ok(o)
    }
}

/// How to read one file. `Default` = detect everything, default families.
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
    /// Which feature families to compute.
    pub features: FeatureOptions,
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
    /// `L1`…`L5` feature rows: the families of `spec`, side by side.
    pub features: BTreeMap<Level, Vec<Vec<f64>>>,
    pub spec: FeatureSpec,
    /// The anatomical frame corrections `A_c` (CANON_JOINTS order).
    pub frame_fix: [DQuat; 16],
}

/// The rows of one family, L1…L5.
pub(crate) type LevelRows = [Vec<Vec<f64>>; 5];

/// A posed clip with its anatomical frames and heading: what the families
/// are computed from.
pub(crate) struct Body<'a> {
    pub posed: Posed<'a>,
    fix: [DQuat; 16],
    /// The pelvis's anatomical frame per frame.
    pub pelvis: Vec<DQuat>,
    /// The heading ψ per frame (module docs), unwrapped.
    pub heading: Vec<f64>,
    /// ψ smoothed by `opts.heading_smoothing_s`.
    pub heading_smooth: Vec<f64>,
    pub opts: FeatureOptions,
}

impl<'a> Body<'a> {
    fn new(posed: Posed<'a>, opts: &FeatureOptions) -> Self {
        let fix = posed.frame_fixes();
        let pelvis: Vec<DQuat> = (0..posed.n).map(|f| posed.anat(&fix, f, 0)).collect();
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
        signal::unwrap_angles(&mut heading);
        let heading_smooth = gaussian_smooth(&heading, opts.heading_smoothing_s * posed.fps);
        Body { posed, fix, pelvis, heading, heading_smooth, opts: opts.clone() }
    }

    pub fn anat(&self, f: usize, c: usize) -> DQuat {
        self.posed.anat(&self.fix, f, c)
    }

    /// A world vector in frame `f`'s smoothed heading frame.
    pub fn to_heading(&self, f: usize, v: DVec3) -> DVec3 {
        DQuat::from_rotation_y(-self.heading_smooth[f]) * v
    }
}

/// L1 rows as given and, for L2–L5, the per-joint vectors of each level's
/// canonical joints (CANON_JOINTS order) side by side.
pub(crate) fn by_level(l1: Vec<Vec<f64>>, n: usize, joint: impl Fn(usize, usize) -> Vec<f64>) -> LevelRows {
    let mut out: LevelRows = Default::default();
    out[0] = l1;
    for level in &Level::ALL[1..] {
        let joints: Vec<usize> = (0..16).filter(|&c| CANON_JOINTS[c].level == *level).collect();
        out[level.index()] = (0..n).map(|f| joints.iter().flat_map(|&c| joint(f, c)).collect()).collect();
    }
    out
}

/// Analyses a clip whose forward kinematics is `fk` with the paper's
/// rotation family (see [`analyse_with`]).
pub fn analyse(clip: &Clip, fk: &Fk, map: &Resolved, up: Option<UpAxis>, path: &Path) -> Result<Analysis, ParseError> {
    analyse_with(clip, fk, map, up, &FeatureOptions::paper(), path)
}

/// Analyses a clip whose forward kinematics is `fk`: up axis, canonical
/// positions, body size, anatomical frames, and the families of `features`.
pub fn analyse_with(
    clip: &Clip,
    fk: &Fk,
    map: &Resolved,
    up: Option<UpAxis>,
    features: &FeatureOptions,
    path: &Path,
) -> Result<Analysis, ParseError> {
    let n = clip.frames;
    if n == 0 {
        return Err(ParseError::invalid(path, "the clip has no frames"));
    }
    if !(clip.fps.is_finite() && clip.fps > 0.0) {
        return Err(ParseError::invalid(path, format!("frame rate must be positive, got {}", clip.fps)));
    }
    features.validate().map_err(|e| ParseError::invalid(path, e))?;
    let raw_pos = |f: usize, c: usize| fk.world_pos[f * fk.joints + map.source[c]];
    let up = up.unwrap_or_else(|| rest_up(&clip.skeleton, map).unwrap_or_else(|| detect_up(n, &raw_pos)));
    let body = Body::new(Posed::new(clip, fk, map, up, path)?, features);
    let mut levels: LevelRows = Default::default();
    for fam in &features.families {
        for (rows, more) in levels.iter_mut().zip(fam.rows(&body)) {
            if rows.is_empty() {
                *rows = more;
            } else {
                rows.iter_mut().zip(more).for_each(|(r, m)| r.extend(m));
            }
        }
    }
    let features_map: BTreeMap<Level, Vec<Vec<f64>>> = Level::ALL.into_iter().zip(levels).collect();
    if let Some((level, f)) = features_map
        .iter()
        .find_map(|(l, rows)| rows.iter().position(|r| r.iter().any(|v| !v.is_finite())).map(|f| (*l, f)))
    {
        return Err(ParseError::invalid(
            path,
            format!("{level} features of frame {f} are not finite (degenerate pose?)"),
        ));
    }
    let Body { posed, fix, .. } = body;
    Ok(Analysis {
        fps: clip.fps,
        frames: n,
        up,
        body_size: posed.body_size,
        canon_pos: posed.canon_pos,
        features: features_map,
        spec: features.spec(),
        frame_fix: fix,
    })
}

/// The up axis of the rest pose (joint offsets chained without rotations),
/// when the feet → head vector lies within 25° of +Y or +Z; `None` when the
/// rest pose says nothing (Bandai-Namco's bones all run along local +X).
pub(crate) fn rest_up(skel: &Skeleton, map: &Resolved) -> Option<UpAxis> {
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
pub(crate) fn leg_length(canon_pos: &[[DVec3; 16]]) -> f64 {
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

/// Reads, maps and analyses one file.
pub fn analyse_file(path: &Path, opts: &ParseOptions) -> Result<(Clip, Resolved, Analysis), ParseError> {
    let clip = read_clip(path, opts.asf.as_deref(), opts.fps)?;
    let map = resolve(&clip.skeleton, opts.mapping.as_ref(), path)?;
    let fk = forward_kinematics(&clip);
    let a = analyse_with(&clip, &fk, &map, opts.up, &opts.features, path)?;
    Ok((clip, map, a))
}

/// The motion of one file: `id` = file name, `source` = `path` as given,
/// `meta` = `body_size`, `up`, `skeleton` (mapping table), `mapping`
/// (canonical → source joint) and, when the skeleton lacks some, `missing`
/// (canonical joints standing on an end point, see `crate::mapping`).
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
    if !map.missing.is_empty() {
        let missing = map.missing.iter().map(|&c| Value::from(CANON_JOINTS[c].name)).collect();
        meta.insert("missing".to_string(), Value::Array(missing));
    }
    Motion {
        id,
        fps: a.fps,
        frames: a.frames,
        features: a.features,
        source: Some(path.display().to_string()),
        feature_spec: Some(a.spec),
        meta,
        ..Default::default()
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
