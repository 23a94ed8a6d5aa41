//! A synthetic labelled motion library: procedurally animated BVH clips of a
//! humanoid in eight content classes, seeded and byte-for-byte
//! deterministic, with their `labels.csv`.
//!
//! It is the project's embedded default for the demo (`scripts/demo.sh`)
//! and for tests that must run without the real data in `../shared`: the
//! whole pipeline runs on it in seconds, and, unlike real data, every clip's
//! true class, speed, heading and body size are known.
//!
//! # The skeleton
//!
//! Joint names and hierarchy are exactly those of the CMU BVH conversions
//! (`bvh-zoo/xia_neutral_01_000.bvh`): `Hips` (6 channels, `Xposition
//! Yposition Zposition Zrotation Yrotation Xrotation`), `LHipJoint`,
//! `LeftUpLeg`, `LeftLeg`, `LeftFoot`, `LeftToeBase`, the right leg,
//! `LowerBack`, `Spine`, `Spine1`, `Neck`, `Neck1`, `Head`, `LeftShoulder`,
//! `LeftArm`, `LeftForeArm`, `LeftHand`, `LeftFingerBase`, `LeftHandIndex1`,
//! `LThumb`, the right arm, and End Sites (given real offsets: toe tip,
//! head top, finger and thumb tips, where the CMU conversion writes zeros); every other joint has 3 channels
//! `Zrotation Yrotation Xrotation`. So the parser's built-in CMU table maps
//! it. Y is up, the rest pose faces +Z with the character's left on +X,
//! units are centimetres. Proportions are those of a 1.70 m adult (thigh
//! 42 cm, shank 41 cm, ankle height 8 cm, upper arm 29 cm, forearm 25 cm,
//! hips 99 cm above the floor, head top 169 cm). The zero offsets of the CMU
//! conversion (`LHipJoint`, `LowerBack`, `Neck`, `LeftShoulder`,
//! `LeftFingerBase`) are kept, so the hierarchy has the same intermediate
//! joints a real CMU file has. One deliberate difference: the arms hang
//! down in the rest pose (CMU's is a T-pose); rotations are relative to
//! the rest pose either way, and a hanging rest pose keeps every limb's
//! flexion a rotation about the same lateral X axis.
//!
//! # Rotations
//!
//! Each frame's joint rotations are built as quaternions (anatomical angles
//! composed per joint), then converted exactly to the ZYX channels
//! (`R = Rz(a)·Ry(b)·Rx(c)`, the BVH reading of `Zrotation Yrotation
//! Xrotation`). Of the two Euler triples of a rotation the one nearest the
//! previous frame's is written, each angle wrapped into (-180°, 180°], so
//! channels are continuous except where an angle crosses ±180°. Angles are
//! written in degrees with six decimals (the crate's BVH reader gets the
//! generator's quaternions back within 1e-7 rad, tested), the frame time
//! with ten. The root's
//! yaw is continuous in time but its channels do cross ±180° (all `turn`
//! clips turn by more than 90°; any clip may face ±X, ZYX's gimbal-lock
//! direction for yaw): a test of the parser's continuity handling.
//!
//! # Classes and what varies
//!
//! | class | motion | distinguishing feature |
//! |---|---|---|
//! | `walk` | periodic gait, 1.1–1.5 m/s | travels along its facing direction |
//! | `run` | gait with short flight, 2.6–3.8 m/s, knees 75–100° in swing | speed, knee flexion |
//! | `walk-back` | the walking cycle played backwards, 0.5–1.0 m/s | travels opposite its facing |
//! | `turn` | walking on a circle (70 %) or stepping in place (30 %), 45–120 °/s either way | turning rate |
//! | `jump` | 1–3 two-footed jumps, 12–35 cm high, in place (50 %) or 0.2–0.8 m forward | crouch, flight |
//! | `squat` | 1–3 squats, knees to 75–125°, arms forward or kept low | deep knee and hip flexion in place |
//! | `wave` | one or both arms raised, forearm waving at 1.5–3 Hz | arm above the shoulder |
//! | `kick` | repeated front kicks, either leg, kick height ×0.7–1.3 | one thigh raised, leg extended |
//!
//! Speeds are for a body of scale 1 and multiply by the body scale (a
//! bigger body walks faster at the same cadence), so speed in body sizes
//! per second stays in the band of the class. Every clip also draws, from
//! its own seed:
//!
//! * body scale 0.80–1.25 (all offsets scaled: 1.36–2.13 m tall);
//! * a style, `normal` (50 %), `tired` (25 %: speed ×0.85, amplitudes
//!   ×0.8, arm swing ×0.5, trunk leaning forward 8–14°, head lowered) or
//!   `energetic` (25 %: speed ×1.15, amplitudes ×1.2, arm swing ×1.4,
//!   upright), written to the `style` column of `labels.csv`; so the same
//!   content comes in visibly different ways, as in the Bandai-Namco set;
//! * cadence 0.85–1.05 strides/s walking, 1.25–1.5 running, with the hip
//!   amplitude derived from stride length and leg length;
//! * heading uniform over the full circle, start position within ±2 m of
//!   the origin, a slow heading drift of up to ±3°;
//! * the phase of the cycle at the first frame, and the length: 2–5 s
//!   ([`SynthOptions::min_seconds`]–[`SynthOptions::max_seconds`]; jumps
//!   are cut to hold whole jumps);
//! * per-joint noise ([`SynthOptions::noise_deg`], default 1°): a constant
//!   posture offset (σ = 0.7·noise), two slow sinusoids (0.2–1.2 Hz and
//!   1–3 Hz, σ = noise and 0.5·noise) and white jitter (σ = 0.1·noise),
//!   about all three axes, at 0.3× on the pelvis and legs (they carry
//!   the contacts); so no two clips, even of one class and style, are
//!   alike.
//!
//! # Feet
//!
//! After posing, the root height of every frame is set so that the lowest
//! of the foot points (heel, ball and toe tip of both feet) touches y = 0,
//! plus the ballistic arc of a jump or a run's flight (airborne around the
//! swaps of support). Standing classes (`squat`, `wave`, `kick`, `jump`) pin
//! the balls of the feet (the supporting ball for `kick`) horizontally.
//! Gaits move the root so that the supporting foot's contact point stays
//! where it is: a foot supports with weight 1 on the floor (fading out by
//! 3 cm up) while it moves backwards relative to the body; whatever weight
//! is missing (a run's flight) follows the planned path. So the travel
//! speed comes out of the legs; the stride amplitude is calibrated (two
//! proportional corrections) so that it matches the planned speed within a
//! few per cent. The thigh sweeps back at a nearly even rate in stance
//! (85 % linear), so the body's speed varies by tens of per cent over a
//! step, not to zero as a sine-driven hip would make it. Measured on the
//! default library, the ball of a supporting foot moves under 10 % of the
//! body's way over the middle of a support (a root moved at constant speed
//! slid it 60 %); touch-down and lift-off still roll the ball for a few
//! frames.
//!
//! # Determinism
//!
//! Each clip's parameters come from its own [`SplitMix64`] stream seeded by
//! (seed, class, index), so adding a class or a clip does not change the
//! others. Numbers are written with `{:.6}`, files and labels in a fixed
//! order, no hash map anywhere. The only platform dependence left is the
//! last bit of `sin`/`cos`, which at six decimals essentially never shows.
//!
//! ```
//! use mocap_synth::{plan, clip_bvh_text, SynthOptions};
//! let opts = SynthOptions { per_class: 1, ..SynthOptions::default() };
//! let clips = plan(&opts).unwrap();
//! assert_eq!(clips.len(), 8);
//! let text = clip_bvh_text(&clips[0]);
//! assert!(text.starts_with("HIERARCHY\nROOT Hips\n"));
//! assert_eq!(text, clip_bvh_text(&clips[0])); // deterministic
//! ```
//!
//! # Cargo features
//!
//! `cli` (default) builds the `mocap-synth` binary: its argument parsing (clap) and
//! its progress bars (indicatif, through motion-model's `cli`). A library
//! user leaves it out, `mocap-synth = { …, default-features = false }`, and
//! compiles neither: `cargo tree -p mocap-synth --no-default-features -e normal`
//! lists no clap and no indicatif.

use glam::{DMat3, DQuat, DVec3};
use motion_model::rng::SplitMix64;
use std::f64::consts::{PI, TAU};
use std::fmt::Write as _;
use std::io::{self, Write};
use std::path::Path;

/// The content classes, in the order clips are generated and listed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum SynthClass {
    Walk,
    Run,
    WalkBack,
    Turn,
    Jump,
    Squat,
    Wave,
    Kick,
}

impl SynthClass {
    pub const ALL: [SynthClass; 8] = [
        SynthClass::Walk,
        SynthClass::Run,
        SynthClass::WalkBack,
        SynthClass::Turn,
        SynthClass::Jump,
        SynthClass::Squat,
        SynthClass::Wave,
        SynthClass::Kick,
    ];

    /// The label written to `labels.csv` and used in file names.
    pub fn name(self) -> &'static str {
        match self {
            SynthClass::Walk => "walk",
            SynthClass::Run => "run",
            SynthClass::WalkBack => "walk-back",
            SynthClass::Turn => "turn",
            SynthClass::Jump => "jump",
            SynthClass::Squat => "squat",
            SynthClass::Wave => "wave",
            SynthClass::Kick => "kick",
        }
    }

    pub fn from_name(s: &str) -> Option<SynthClass> {
        SynthClass::ALL.into_iter().find(|c| c.name() == s)
    }

    /// The classes named in `names`, all of them when it is empty; an
    /// unknown name is refused with the list of known ones.
    pub fn parse_list(names: &[String]) -> Result<Vec<SynthClass>, String> {
        if names.is_empty() {
            return Ok(SynthClass::ALL.to_vec());
        }
        names
            .iter()
            .map(|n| {
                SynthClass::from_name(n).ok_or_else(|| {
                    let all: Vec<_> = SynthClass::ALL.iter().map(|c| c.name()).collect();
                    format!("unknown class '{n}' (expected one of {})", all.join(", "))
                })
            })
            .collect()
    }

    fn index(self) -> u64 {
        self as u64
    }
}

/// How a clip is performed (the `style` column of `labels.csv`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Style {
    Normal,
    Tired,
    Energetic,
}

impl Style {
    pub fn name(self) -> &'static str {
        match self {
            Style::Normal => "normal",
            Style::Tired => "tired",
            Style::Energetic => "energetic",
        }
    }
    fn speed(self) -> f64 {
        [1.0, 0.85, 1.15][self as usize]
    }
    fn amp(self) -> f64 {
        [1.0, 0.8, 1.2][self as usize]
    }
    fn arm_swing(self) -> f64 {
        [1.0, 0.5, 1.4][self as usize]
    }
    fn cadence(self) -> f64 {
        [1.0, 0.95, 1.05][self as usize]
    }
}

/// Which limb does a one-sided action (wave, kick).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    Left,
    Right,
    Both,
}

/// What to generate.
#[derive(Clone, Debug, PartialEq)]
pub struct SynthOptions {
    /// Master seed; every clip derives its own stream from (seed, class, index).
    pub seed: u64,
    /// Clips per class.
    pub per_class: usize,
    /// Frame rate of the written BVH files.
    pub fps: f64,
    /// Shortest clip, seconds.
    pub min_seconds: f64,
    /// Longest clip, seconds.
    pub max_seconds: f64,
    /// Scale of the per-joint noise, degrees (0 = noise-free clips).
    pub noise_deg: f64,
    /// Classes to generate, in this order.
    pub classes: Vec<SynthClass>,
}

impl Default for SynthOptions {
    /// The demo library: 8 classes × 10 clips of 2–5 s at 30 fps (about
    /// 280 s of motion, 8 400 frames), seed 2003, 1° noise. Big enough
    /// that retrieval has several true matches per query (P@10 is
    /// meaningful with 9 others of the class), small enough that parsing,
    /// key-framing and the N² elastic matrices take seconds.
    fn default() -> Self {
        SynthOptions {
            seed: 2003,
            per_class: 10,
            fps: 30.0,
            min_seconds: 2.0,
            max_seconds: 5.0,
            noise_deg: 1.0,
            classes: SynthClass::ALL.to_vec(),
        }
    }
}

impl SynthOptions {
    fn validate(&self) -> io::Result<()> {
        let bad = |msg: String| Err(io::Error::new(io::ErrorKind::InvalidInput, msg));
        if !(self.fps.is_finite() && self.fps >= 1.0 && self.fps <= 1000.0) {
            return bad(format!("fps must be between 1 and 1000, got {}", self.fps));
        }
        if !(self.min_seconds.is_finite() && self.min_seconds >= 0.5) {
            return bad(format!("min_seconds must be at least 0.5, got {}", self.min_seconds));
        }
        if !(self.max_seconds.is_finite() && self.max_seconds >= self.min_seconds && self.max_seconds <= 600.0) {
            return bad(format!(
                "max_seconds must be between min_seconds ({}) and 600, got {}",
                self.min_seconds, self.max_seconds
            ));
        }
        if !(self.noise_deg.is_finite() && (0.0..=10.0).contains(&self.noise_deg)) {
            return bad(format!("noise_deg must be between 0 and 10, got {}", self.noise_deg));
        }
        if self.per_class == 0 || self.per_class > 100_000 {
            return bad(format!("per_class must be between 1 and 100000, got {}", self.per_class));
        }
        if self.classes.is_empty() {
            return bad("no classes to generate".into());
        }
        Ok(())
    }
}

/// One planned clip: everything [`clip_bvh_text`] needs, drawn by [`plan`].
/// The fields that describe the motion are public so that tests can check
/// the written file against them.
#[derive(Clone, Debug, PartialEq)]
pub struct SynthClip {
    /// File name, `synth_<class>_<index>.bvh`.
    pub file: String,
    pub class: SynthClass,
    pub style: Style,
    /// 0-based index within the class.
    pub index: usize,
    /// Seed of the clip's own noise stream.
    pub seed: u64,
    pub fps: f64,
    pub frames: usize,
    /// Body scale: every offset is the base skeleton's times this.
    pub scale: f64,
    /// Facing direction at frame 0, degrees, counter-clockwise about +Y
    /// from +Z (0° faces +Z, 90° faces +X).
    pub heading_deg: f64,
    /// Root position at frame 0 on the ground plane (x, z), centimetres
    /// (before the standing classes pin the feet).
    pub start_cm: [f64; 2],
    /// Planned travel speed along the path, m/s (0 for the standing
    /// classes; `walk-back` travels backwards at this speed). Gaits get it
    /// from their legs, calibrated to within a few per cent of this.
    pub speed: f64,
    /// Turning rate, degrees per second (non-zero for `turn` only).
    pub turn_rate_deg: f64,
    /// Cycles per second of the main motion (strides, waves, squats, …).
    pub cadence_hz: f64,
    /// Amplitude multiplier of the main motion.
    pub amplitude: f64,
    /// Phase of the cycle at frame 0, radians.
    pub phase: f64,
    /// Trunk lean forward, degrees.
    pub lean_deg: f64,
    /// Arm swing multiplier (gaits) or arm style (squat: 1 = forward).
    pub arm_swing: f64,
    /// Acting limb for wave and kick.
    pub side: Side,
    /// Jump height, cm (jump), or flight lift, cm (run).
    pub height_cm: f64,
    /// Forward distance per jump, cm (jump).
    pub distance_cm: f64,
    /// Noise scale, degrees.
    pub noise_deg: f64,
}

// ---------------------------------------------------------------------------
// Skeleton

struct JointDef {
    name: &'static str,
    parent: usize,
    /// Rest offset at body scale 1, centimetres.
    offset: [f64; 3],
}

const NONE: usize = usize::MAX;

/// The CMU-conversion hierarchy in depth-first order, so the channel order
/// of a frame is this order; End Sites have an empty name.
const SKELETON: [JointDef; 38] = [
    JointDef { name: "Hips", parent: NONE, offset: [0.0, 0.0, 0.0] },
    JointDef { name: "LHipJoint", parent: 0, offset: [0.0, 0.0, 0.0] },
    JointDef { name: "LeftUpLeg", parent: 1, offset: [8.5, -8.0, 1.5] },
    JointDef { name: "LeftLeg", parent: 2, offset: [0.0, -42.0, 0.0] },
    JointDef { name: "LeftFoot", parent: 3, offset: [0.0, -41.0, 0.0] },
    JointDef { name: "LeftToeBase", parent: 4, offset: [0.0, -8.0, 13.0] },
    JointDef { name: "", parent: 5, offset: [0.0, 0.0, 6.0] },
    JointDef { name: "RHipJoint", parent: 0, offset: [0.0, 0.0, 0.0] },
    JointDef { name: "RightUpLeg", parent: 7, offset: [-8.5, -8.0, 1.5] },
    JointDef { name: "RightLeg", parent: 8, offset: [0.0, -42.0, 0.0] },
    JointDef { name: "RightFoot", parent: 9, offset: [0.0, -41.0, 0.0] },
    JointDef { name: "RightToeBase", parent: 10, offset: [0.0, -8.0, 13.0] },
    JointDef { name: "", parent: 11, offset: [0.0, 0.0, 6.0] },
    JointDef { name: "LowerBack", parent: 0, offset: [0.0, 0.0, 0.0] },
    JointDef { name: "Spine", parent: 13, offset: [0.0, 12.0, -1.0] },
    JointDef { name: "Spine1", parent: 14, offset: [0.0, 13.0, 0.0] },
    JointDef { name: "Neck", parent: 15, offset: [0.0, 0.0, 0.0] },
    JointDef { name: "Neck1", parent: 16, offset: [0.0, 20.0, 1.0] },
    JointDef { name: "Head", parent: 17, offset: [0.0, 10.0, 1.0] },
    JointDef { name: "", parent: 18, offset: [0.0, 15.0, 0.0] },
    JointDef { name: "LeftShoulder", parent: 15, offset: [0.0, 0.0, 0.0] },
    JointDef { name: "LeftArm", parent: 20, offset: [17.0, 19.0, -1.0] },
    JointDef { name: "LeftForeArm", parent: 21, offset: [0.0, -29.0, 0.0] },
    JointDef { name: "LeftHand", parent: 22, offset: [0.0, -25.0, 0.0] },
    JointDef { name: "LeftFingerBase", parent: 23, offset: [0.0, 0.0, 0.0] },
    JointDef { name: "LeftHandIndex1", parent: 24, offset: [0.0, -8.0, 0.5] },
    JointDef { name: "", parent: 25, offset: [0.0, -7.0, 0.0] },
    JointDef { name: "LThumb", parent: 23, offset: [0.0, 0.0, 0.0] },
    JointDef { name: "", parent: 27, offset: [0.0, -5.0, 3.0] },
    JointDef { name: "RightShoulder", parent: 15, offset: [0.0, 0.0, 0.0] },
    JointDef { name: "RightArm", parent: 29, offset: [-17.0, 19.0, -1.0] },
    JointDef { name: "RightForeArm", parent: 30, offset: [0.0, -29.0, 0.0] },
    JointDef { name: "RightHand", parent: 31, offset: [0.0, -25.0, 0.0] },
    JointDef { name: "RightFingerBase", parent: 32, offset: [0.0, 0.0, 0.0] },
    JointDef { name: "RightHandIndex1", parent: 33, offset: [0.0, -8.0, 0.5] },
    JointDef { name: "", parent: 34, offset: [0.0, -7.0, 0.0] },
    JointDef { name: "RThumb", parent: 32, offset: [0.0, 0.0, 0.0] },
    JointDef { name: "", parent: 36, offset: [0.0, -5.0, 3.0] },
];
const NJ: usize = SKELETON.len();

const HIPS: usize = 0;
const LUPLEG: usize = 2;
const LLEG: usize = 3;
const LFOOT: usize = 4;
const LTOE: usize = 5;
const RUPLEG: usize = 8;
const RLEG: usize = 9;
const RFOOT: usize = 10;
const RTOE: usize = 11;
const LOWERBACK: usize = 13;
const SPINE: usize = 14;
const SPINE1: usize = 15;
const NECK: usize = 16;
const NECK1: usize = 17;
const HEAD: usize = 18;
const LARM: usize = 21;
const LFOREARM: usize = 22;
const LHAND: usize = 23;
const LINDEX: usize = 25;
const LTHUMB: usize = 27;
const RARM: usize = 30;
const RFOREARM: usize = 31;
const RHAND: usize = 32;
const RINDEX: usize = 34;
const RTHUMB: usize = 36;
/// Heel below and behind the ankle, in the foot's frame, scale 1 (cm).
const HEEL: [f64; 3] = [0.0, -8.0, -5.0];

fn is_end(j: usize) -> bool {
    SKELETON[j].name.is_empty()
}

/// Names of the channelled joints, in the order of a frame's channels.
pub fn joint_names() -> Vec<&'static str> {
    SKELETON.iter().map(|j| j.name).filter(|n| !n.is_empty()).collect()
}

/// Channels per frame: 6 for the root, 3 for each other joint.
pub fn channels_per_frame() -> usize {
    6 + 3 * (joint_names().len() - 1)
}

// ---------------------------------------------------------------------------
// Planning: drawing each clip's parameters

/// The clips `opts` describes, with all their parameters drawn, in the
/// order of `opts.classes` then index. Nothing is written.
pub fn plan(opts: &SynthOptions) -> io::Result<Vec<SynthClip>> {
    opts.validate()?;
    let mut out = Vec::with_capacity(opts.classes.len() * opts.per_class);
    for &class in &opts.classes {
        for index in 0..opts.per_class {
            out.push(plan_clip(opts, class, index));
        }
    }
    Ok(out)
}

fn plan_clip(opts: &SynthOptions, class: SynthClass, index: usize) -> SynthClip {
    // One independent stream per (seed, class, index): mixing through a
    // SplitMix64 step decorrelates neighbouring seeds.
    let key = opts.seed ^ SplitMix64::new(class.index() << 40 ^ index as u64).next_u64();
    let mut r = SplitMix64::new(key);
    let (mut c, seconds) = draw_common(opts, class, index, &mut r);
    let seconds = draw_class_motion(&mut c, &mut r, seconds, opts.min_seconds);
    c.frames = ((seconds * opts.fps).round() as usize).max(2);
    c
}

/// The draws every class makes (style, body, placement, length, posture),
/// in the stream's order; the class's own fields keep neutral values.
/// Returns the clip and its drawn length in seconds.
fn draw_common(opts: &SynthOptions, class: SynthClass, index: usize, r: &mut SplitMix64) -> (SynthClip, f64) {
    let style = match r.below(4) {
        0 | 1 => Style::Normal,
        2 => Style::Tired,
        _ => Style::Energetic,
    };
    let scale = r.range(0.8, 1.25);
    let heading_deg = r.range(-180.0, 180.0);
    let start_cm = [r.range(-200.0, 200.0), r.range(-200.0, 200.0)];
    let phase = r.range(0.0, TAU);
    let seconds = r.range(opts.min_seconds, opts.max_seconds);
    let seed = r.next_u64();
    let lean_deg = match style {
        Style::Normal => r.range(1.0, 5.0),
        Style::Tired => r.range(8.0, 14.0),
        Style::Energetic => r.range(-2.0, 2.0),
    };
    let arm_swing = style.arm_swing() * r.range(0.85, 1.15);
    let amplitude = style.amp() * r.range(0.9, 1.1);
    let c = SynthClip {
        file: format!("synth_{}_{:03}.bvh", class.name(), index),
        class,
        style,
        index,
        seed,
        fps: opts.fps,
        frames: 0,
        scale,
        heading_deg,
        start_cm,
        speed: 0.0,
        turn_rate_deg: 0.0,
        cadence_hz: 1.0,
        amplitude,
        phase,
        lean_deg,
        arm_swing,
        side: Side::Left,
        height_cm: 0.0,
        distance_cm: 0.0,
        noise_deg: opts.noise_deg,
    };
    (c, seconds)
}

/// The class's own draws (speed, cadence, turn, jump, side, …); returns
/// the clip's length, which a jump rounds to whole jumps.
fn draw_class_motion(c: &mut SynthClip, r: &mut SplitMix64, seconds: f64, min_seconds: f64) -> f64 {
    let (style, scale) = (c.style, c.scale);
    let cadence_style = style.cadence();
    match c.class {
        SynthClass::Walk => {
            c.speed = r.range(1.1, 1.5) * style.speed() * scale;
            c.cadence_hz = r.range(0.85, 1.05) * cadence_style;
        }
        SynthClass::Run => {
            c.speed = r.range(2.6, 3.8) * style.speed() * scale;
            c.cadence_hz = r.range(1.25, 1.5) * cadence_style;
            c.height_cm = r.range(3.0, 7.0) * scale;
            c.lean_deg += r.range(5.0, 9.0);
        }
        SynthClass::WalkBack => {
            c.speed = r.range(0.5, 1.0) * style.speed() * scale;
            c.cadence_hz = r.range(0.8, 1.0) * cadence_style;
        }
        SynthClass::Turn => {
            let in_place = r.f64() < 0.3;
            c.speed = if in_place { r.range(0.0, 0.15) } else { r.range(0.5, 1.1) * style.speed() } * scale;
            c.cadence_hz = r.range(0.8, 1.0) * cadence_style;
            let rate = r.range(45.0, 120.0);
            c.turn_rate_deg = if r.below(2) == 0 { rate } else { -rate };
        }
        SynthClass::Jump => return draw_jumps(c, r, seconds, min_seconds),
        SynthClass::Squat => {
            c.cadence_hz = 1.0 / r.range(1.6, 3.0) * cadence_style;
            c.arm_swing = if r.below(3) == 0 { 0.0 } else { 1.0 };
        }
        SynthClass::Wave => {
            c.cadence_hz = r.range(1.5, 3.0) * cadence_style;
            c.side = match r.below(5) {
                0 | 1 => Side::Left,
                2 | 3 => Side::Right,
                _ => Side::Both,
            };
        }
        SynthClass::Kick => {
            c.cadence_hz = 1.0 / r.range(1.0, 1.8) * cadence_style;
            c.side = if r.below(2) == 0 { Side::Left } else { Side::Right };
        }
    }
    seconds
}

/// A jump's height and distance; returns the clip's length as whole jumps.
fn draw_jumps(c: &mut SynthClip, r: &mut SplitMix64, seconds: f64, min_seconds: f64) -> f64 {
    c.height_cm = r.range(12.0, 35.0) * c.scale * c.style.amp().sqrt();
    c.distance_cm = if r.below(2) == 0 { 0.0 } else { r.range(20.0, 80.0) * c.scale };
    let cycle = jump_cycle_seconds(c);
    // Whole jumps only: as many as fit, at least one, then stand
    // still to the shortest length if need be.
    let pad = r.range(0.2, 0.5);
    let n = ((seconds - pad) / cycle).floor().clamp(1.0, 3.0);
    c.cadence_hz = 1.0 / cycle;
    c.phase = 0.0;
    (n * cycle + pad).max(min_seconds)
}

/// Seconds per jump: preparation, flight (from the height, g = 9.81 m/s²),
/// landing and a pause.
fn jump_cycle_seconds(c: &SynthClip) -> f64 {
    let (prep, land, rest) = jump_timing(c);
    prep + flight_seconds(c.height_cm) + land + rest
}

/// Preparation, landing and pause of one jump, seconds: a tired jumper is
/// slower, an energetic one quicker.
fn jump_timing(c: &SynthClip) -> (f64, f64, f64) {
    let tempo = match c.style {
        Style::Normal => 1.0,
        Style::Tired => 1.2,
        Style::Energetic => 0.85,
    };
    (0.6 * tempo, 0.45 * tempo, 0.25 * tempo)
}

fn flight_seconds(height_cm: f64) -> f64 {
    2.0 * (2.0 * height_cm / 100.0 / 9.81).sqrt()
}

// ---------------------------------------------------------------------------
// Posing

/// Anatomical angles of one frame, degrees. Flexion is forward for hips,
/// trunk and shoulders, knees bend backward, ankles are positive pointing
/// the toes; abduction is away from the midline.
#[derive(Clone, Copy, Default)]
struct Body {
    /// Extra yaw, tilt forward and roll (left side up) of the pelvis.
    pelvis: [f64; 3],
    legs: [Leg; 2],
    /// Trunk lean forward, lean left, twist left, over the three spine joints,
    /// relative to the world vertical (the pelvis tilt is taken out).
    trunk: [f64; 3],
    /// Head nod down, tilt left, turn left.
    head: [f64; 3],
    arms: [Arm; 2],
}

#[derive(Clone, Copy, Default)]
struct Leg {
    /// Thigh forward of the vertical (pelvis tilt is taken out).
    flex: f64,
    abd: f64,
    rot: f64,
    knee: f64,
    /// Relative to a foot kept parallel to the ground: positive points the toes.
    ankle: f64,
    /// Toes bent up.
    toe: f64,
}

#[derive(Clone, Copy, Default)]
struct Arm {
    flex: f64,
    abd: f64,
    rot: f64,
    elbow: f64,
    /// Forearm raised sideways in the plane of the upper arm's abduction.
    elbow_side: f64,
    wrist: f64,
    wrist_side: f64,
}

fn rx(d: f64) -> DQuat {
    DQuat::from_rotation_x(d.to_radians())
}
fn ry(d: f64) -> DQuat {
    DQuat::from_rotation_y(d.to_radians())
}
fn rz(d: f64) -> DQuat {
    DQuat::from_rotation_z(d.to_radians())
}

/// Local joint rotations of a body pose (index 0: the pelvis relative to
/// the heading frame). Signs follow the rest pose: +X is the character's
/// left, so a rotation about +X swings a downward limb backward.
fn body_to_local(b: &Body) -> [DQuat; NJ] {
    let mut q = [DQuat::IDENTITY; NJ];
    let tilt = b.pelvis[1];
    q[HIPS] = ry(b.pelvis[0]) * rx(tilt) * rz(b.pelvis[2]);
    // Leg angles are relative to the heading frame turned by the pelvis
    // yaw: the hips take back the pelvis tilt and roll, as a stance leg
    // does (otherwise a pelvis roll of 3° would swing the feet sideways).
    let upright = (rx(tilt) * rz(b.pelvis[2])).inverse();
    for (k, (up, leg, foot, toe)) in [(LUPLEG, LLEG, LFOOT, LTOE), (RUPLEG, RLEG, RFOOT, RTOE)].into_iter().enumerate()
    {
        let l = &b.legs[k];
        let s = if k == 0 { 1.0 } else { -1.0 };
        q[up] = upright * rx(-l.flex) * rz(s * l.abd) * ry(s * l.rot);
        q[leg] = rx(l.knee);
        // Keeps the foot level when `ankle` is 0: the foot's pitch is the
        // sum of the X rotations down the chain.
        q[foot] = rx(l.flex - l.knee + l.ankle);
        q[toe] = rx(-l.toe);
    }
    let lean = b.trunk[0] - tilt;
    for j in [LOWERBACK, SPINE, SPINE1] {
        q[j] = rx(lean / 3.0) * rz(-b.trunk[1] / 3.0) * ry(b.trunk[2] / 3.0);
    }
    // The head keeps looking ahead: the neck takes back most of the lean.
    q[NECK] = rx(-0.6 * b.trunk[0]);
    q[NECK1] = rx(b.head[0] * 0.5) * rz(-b.head[1] * 0.5) * ry(b.head[2] * 0.5);
    q[HEAD] = rx(b.head[0] * 0.5) * rz(-b.head[1] * 0.5) * ry(b.head[2] * 0.5);
    for (k, (arm, fore, hand, index, thumb)) in
        [(LARM, LFOREARM, LHAND, LINDEX, LTHUMB), (RARM, RFOREARM, RHAND, RINDEX, RTHUMB)].into_iter().enumerate()
    {
        let a = &b.arms[k];
        let s = if k == 0 { 1.0 } else { -1.0 };
        q[arm] = rx(-a.flex) * rz(s * a.abd) * ry(s * a.rot);
        q[fore] = rz(s * a.elbow_side) * rx(-a.elbow);
        q[hand] = rx(-a.wrist) * rz(s * a.wrist_side);
        q[index] = rx(-15.0);
        q[thumb] = rz(s * 10.0);
    }
    q
}

/// A relaxed standing pose, the base of the standing classes.
fn stand(c: &SynthClip) -> Body {
    let mut b = Body::default();
    // No hip abduction: an abducted leg's ankle moves sideways as the knee
    // bends, and the feet of a crouch must stay put (the stance width comes
    // from the hip joints, 17 cm × body scale apart).
    for l in &mut b.legs {
        l.knee = 4.0;
        l.flex = 2.0;
    }
    for a in &mut b.arms {
        a.abd = 7.0;
        a.elbow = 12.0;
        a.flex = 3.0;
    }
    b.trunk[0] = c.lean_deg;
    b.head[0] = if c.style == Style::Tired { 10.0 } else { 0.0 };
    b
}

/// Gait parameters shared by walk, run, walk-back and turn.
struct Gait {
    hip_amp: f64,
    hip_off: f64,
    knee_stance: f64,
    knee_swing: f64,
    push: f64,
    arm_amp: f64,
    arm_off: f64,
    elbow: f64,
    elbow_amp: f64,
    pelvis_yaw: f64,
    pelvis_roll: f64,
}

fn gait_params(c: &SynthClip) -> Gait {
    let leg_m = 0.91 * c.scale;
    let stride_m = (c.speed / c.cadence_hz).max(0.0);
    let geometric = (stride_m / (4.0 * leg_m)).clamp(0.0, 0.6).asin().to_degrees();
    let a = c.amplitude;
    match c.class {
        SynthClass::Run => Gait {
            hip_amp: (0.8 * geometric).clamp(28.0, 42.0) * a.sqrt(),
            hip_off: 10.0,
            knee_stance: 25.0,
            knee_swing: 85.0 * a,
            push: 25.0,
            arm_amp: 40.0 * c.arm_swing,
            arm_off: 10.0,
            elbow: 85.0,
            elbow_amp: 15.0,
            pelvis_yaw: 7.0,
            pelvis_roll: 3.0,
        },
        _ => {
            // Stepping in place (slow turns) still lifts the knees.
            let hip_amp = (geometric * a.sqrt()).max(8.0);
            Gait {
                hip_amp,
                hip_off: 2.0 + 0.2 * hip_amp,
                knee_stance: 6.0,
                // Real walking peaks at 60–70° of knee flexion in swing.
                knee_swing: ((40.0 + 0.8 * hip_amp) * a.sqrt()).min(68.0),
                push: 15.0 * a,
                arm_amp: 18.0 * c.arm_swing,
                arm_off: 2.0,
                elbow: 15.0,
                elbow_amp: 12.0 * c.arm_swing,
                pelvis_yaw: 5.0 * a,
                pelvis_roll: 3.0,
            }
        }
    }
}

/// Wraps an angle into (-π, π].
fn wrap(a: f64) -> f64 {
    let w = a.rem_euclid(TAU);
    if w > PI {
        w - TAU
    } else {
        w
    }
}

/// A smooth bump of width `w` (radians) centred on phase `c`.
fn bump(p: f64, c: f64, w: f64) -> f64 {
    let d = wrap(p - c);
    (-(d * d) / (2.0 * w * w)).exp()
}

/// Smoothstep from 0 at `a` to 1 at `b`.
fn smooth(x: f64, a: f64, b: f64) -> f64 {
    let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// The thigh's swing over a gait cycle, ±1 at heel strike (p = π/2) and
/// toe-off (3π/2). In stance the thigh sweeps back at a nearly even rate
/// (85 % linear, 15 % cosine), so the body, carried by the stance foot,
/// moves at a nearly even speed (±12 %) as in real gait; a sine would stop
/// the body at every step. The swing is a cubic Hermite curve whose end
/// slopes continue the stance sweep: the thigh goes on extending a little
/// after toe-off and retracts before heel strike, as real thighs do.
fn thigh(p: f64) -> f64 {
    const LIN: f64 = 0.85;
    let x = (p - PI / 2.0).rem_euclid(TAU) / PI; // 0..1 stance, 1..2 swing
    if x < 1.0 {
        (1.0 - LIN) * (PI * x).cos() + LIN * (1.0 - 2.0 * x)
    } else {
        let v = x - 1.0;
        let m = -2.0 * LIN; // d/dv at both ends (stance slope, per half cycle)
        let (v2, v3) = (v * v, v * v * v);
        let h00 = 2.0 * v3 - 3.0 * v2 + 1.0;
        let h10 = v3 - 2.0 * v2 + v;
        let h01 = -2.0 * v3 + 3.0 * v2;
        let h11 = v3 - v2;
        -h00 + h10 * m + h01 + h11 * m
    }
}

/// The gait pose at phase `p` of the left leg (the right is half a cycle
/// on). The thigh swings forward while cos p > 0; heel strike is at
/// p = π/2, toe-off at 3π/2.
fn gait_body(c: &SynthClip, g: &Gait, p: f64) -> Body {
    let mut b = Body::default();
    for k in 0..2 {
        let q = p + k as f64 * PI;
        let swing = q.cos().max(0.0).powf(1.5);
        let l = &mut b.legs[k];
        l.flex = g.hip_off + g.hip_amp * thigh(q);
        l.knee =
            g.knee_stance + g.knee_swing * (q - 0.35).cos().max(0.0).powf(1.5) + 10.0 * bump(q, PI / 2.0 + 0.5, 0.35);
        l.ankle = g.push * bump(q, 1.5 * PI - 0.25, 0.35) - 10.0 * bump(q, PI / 2.0, 0.35) - 5.0 * swing;
        l.toe = 0.8 * g.push * bump(q, 1.5 * PI - 0.3, 0.3);
        l.abd = 3.0;
        // Arms swing against the leg on their own side.
        let a = &mut b.arms[k];
        a.flex = g.arm_off - g.arm_amp * q.sin();
        a.abd = 8.0;
        a.elbow = g.elbow + g.elbow_amp * (-q.sin()).max(0.0);
    }
    b.pelvis = [-g.pelvis_yaw * p.sin(), 0.0, g.pelvis_roll * (2.0 * p).cos()];
    b.trunk = [c.lean_deg, 0.0, 1.5 * g.pelvis_yaw * p.sin()];
    b.head = [if c.style == Style::Tired { 10.0 } else { 0.0 }, 0.0, -g.pelvis_yaw * p.sin()];
    b
}

/// One frame before feet and noise: the pose, the heading (degrees), the
/// root's ground-plane position (cm, used by the gait classes), where the
/// feet are pinned (standing classes) and how high the body is lifted
/// above the ground contact (jump flight, run flight).
struct Frame {
    body: Body,
    heading: f64,
    root_xz: [f64; 2],
    pin: Pin,
    lift: f64,
}

#[derive(Clone, Copy)]
enum Pin {
    /// The root moves along `root_xz`.
    Free,
    /// The midpoint of both balls of the feet stays at this (x, z), cm.
    Feet([f64; 2]),
    /// The given foot's ball (LTOE or RTOE) stays at this (x, z), cm.
    Foot(usize, [f64; 2]),
}

fn heading_dir(deg: f64) -> [f64; 2] {
    let r = deg.to_radians();
    [r.sin(), r.cos()]
}

/// Per-clip smooth noise: a constant offset and two sinusoids per joint
/// and axis, plus white jitter drawn frame by frame.
struct Noise {
    offset: Vec<[f64; 3]>,
    waves: Vec<[[f64; 6]; 3]>,
    jitter: f64,
    rng: SplitMix64,
}

impl Noise {
    fn new(c: &SynthClip) -> Noise {
        let mut r = SplitMix64::new(c.seed);
        let n = c.noise_deg;
        let mut offset = Vec::with_capacity(NJ);
        let mut waves = Vec::with_capacity(NJ);
        for j in 0..NJ {
            // The legs carry the contacts: less noise keeps the feet planted.
            let k = if (LUPLEG..=RTOE).contains(&j) || j == HIPS { 0.3 } else { 1.0 };
            let mut o = [0.0; 3];
            let mut w = [[0.0; 6]; 3];
            for ax in 0..3 {
                o[ax] = 0.7 * n * k * r.normal();
                w[ax] = [
                    n * k * r.normal(),
                    r.range(0.2, 1.2),
                    r.range(0.0, TAU),
                    0.5 * n * k * r.normal(),
                    r.range(1.0, 3.0),
                    r.range(0.0, TAU),
                ];
            }
            offset.push(o);
            waves.push(w);
        }
        Noise { offset, waves, jitter: 0.1 * n, rng: r }
    }

    /// Applies the noise of time `t` to every channelled joint.
    fn apply(&mut self, q: &mut [DQuat; NJ], t: f64) {
        for j in 0..NJ {
            if is_end(j) {
                continue;
            }
            let mut v = [0.0; 3];
            for ax in 0..3 {
                let w = &self.waves[j][ax];
                v[ax] = self.offset[j][ax]
                    + w[0] * (TAU * w[1] * t + w[2]).sin()
                    + w[3] * (TAU * w[4] * t + w[5]).sin()
                    + self.jitter * self.rng.normal();
            }
            let v = DVec3::new(v[0], v[1], v[2]) * (PI / 180.0);
            q[j] *= DQuat::from_scaled_axis(v);
        }
    }
}

/// World positions and orientations of all joints.
fn fk(q: &[DQuat; NJ], root_pos: DVec3, scale: f64) -> ([DVec3; NJ], [DQuat; NJ]) {
    let mut pos = [DVec3::ZERO; NJ];
    let mut rot = [DQuat::IDENTITY; NJ];
    for j in 0..NJ {
        let p = SKELETON[j].parent;
        if p == NONE {
            pos[j] = root_pos;
            rot[j] = q[j];
        } else {
            pos[j] = pos[p] + rot[p] * (DVec3::from(SKELETON[j].offset) * scale);
            rot[j] = rot[p] * q[j];
        }
    }
    (pos, rot)
}

/// Heel, ball and toe tip of both feet.
fn foot_points(pos: &[DVec3; NJ], rot: &[DQuat; NJ], scale: f64) -> [DVec3; 6] {
    let heel = DVec3::from(HEEL) * scale;
    [pos[LFOOT] + rot[LFOOT] * heel, pos[LTOE], pos[LTOE + 1], pos[RFOOT] + rot[RFOOT] * heel, pos[RTOE], pos[RTOE + 1]]
}

/// The clip's frames as (root position, local rotations with the root's
/// world rotation at index 0).
///
/// Gaits are calibrated: the root of a gait follows the supporting foot
/// (see [`place_roots`]), so the travel speed comes out of the legs; the
/// stride amplitude is corrected twice by the ratio of planned to obtained
/// speed, which brings the speed within a few per cent of the plan.
fn animate(c: &SynthClip) -> Vec<(DVec3, [DQuat; NJ])> {
    let gait = matches!(c.class, SynthClass::Walk | SynthClass::Run | SynthClass::WalkBack | SynthClass::Turn);
    let mut gain = 1.0;
    if gait && c.speed > 0.3 * c.scale && c.frames > 2 {
        for _ in 0..2 {
            let got = path_speed(&place_roots(c, gain), c.fps);
            if got > 1e-6 {
                gain = (gain * c.speed * 100.0 / got).clamp(0.5, 2.0);
            }
        }
    }
    place_roots(c, gain)
}

/// Mean speed along the root's ground path, cm/s.
fn path_speed(frames: &[(DVec3, [DQuat; NJ])], fps: f64) -> f64 {
    let len: f64 = frames.windows(2).map(|w| (w[1].0 - w[0].0).with_y(0.0).length()).sum();
    len / (frames.len() - 1) as f64 * fps
}

/// Poses every frame (noise included), sets the root height from the
/// ground contact, and the root's ground position: pinned feet for the
/// standing classes; for gaits, the root moves so that the supporting
/// foot's contact point stays where it is. A foot supports with weight 1
/// on the ground, fading to 0 at 3 cm up; whatever weight is missing
/// (a run's flight) moves along the planned path instead.
fn place_roots(c: &SynthClip, gain: f64) -> Vec<(DVec3, [DQuat; NJ])> {
    let frames = plan_frames(c, gain);
    let mut noise = Noise::new(c);
    let mut out = Vec::with_capacity(frames.len());
    let mut prev_feet: Option<([DVec3; 6], f64)> = None;
    let mut xz = frames.first().map_or([0.0; 2], |f| f.root_xz);
    for (f, fr) in frames.iter().enumerate() {
        let t = f as f64 / c.fps;
        let mut q = body_to_local(&fr.body);
        q[HIPS] = ry(fr.heading) * q[HIPS];
        noise.apply(&mut q, t);
        let (pos, rot) = fk(&q, DVec3::ZERO, c.scale);
        let feet = foot_points(&pos, &rot, c.scale);
        let ground = feet.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
        let y = -ground + fr.lift;
        let root = match fr.pin {
            Pin::Free => {
                if let Some((before, lift_before)) = prev_feet {
                    let (lock, weight) = support_lock(c, fr.heading, &before, lift_before, &feet);
                    let planned = [fr.root_xz[0] - frames[f - 1].root_xz[0], fr.root_xz[1] - frames[f - 1].root_xz[1]];
                    xz = [xz[0] + lock.x + (1.0 - weight) * planned[0], xz[1] + lock.z + (1.0 - weight) * planned[1]];
                }
                prev_feet = Some((feet, fr.lift));
                DVec3::new(xz[0], y, xz[1])
            }
            // The balls of the feet are pinned: they stay put when the heels
            // rise (push-off, landing) as well as with flat feet.
            Pin::Feet(at) => {
                let mid = (pos[LTOE] + pos[RTOE]) * 0.5;
                DVec3::new(at[0] - mid.x, y, at[1] - mid.z)
            }
            Pin::Foot(j, at) => DVec3::new(at[0] - pos[j].x, y, at[1] - pos[j].z),
        };
        out.push((root, q));
    }
    out
}

/// How far the supporting feet moved the root since the frame before
/// (`before`, lifted `lift_before`), and the support's weight (at most 1).
fn support_lock(c: &SynthClip, heading: f64, before: &[DVec3; 6], lift_before: f64, feet: &[DVec3; 6]) -> (DVec3, f64) {
    let sign = if c.class == SynthClass::WalkBack { -1.0 } else { 1.0 };
    let h = heading_dir(heading);
    let travel = [sign * h[0], sign * h[1]];
    let lowest_all = before.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
    let mut lock = DVec3::ZERO;
    let mut weight = 0.0;
    for k in 0..2 {
        let (a, b) = (&before[3 * k..3 * k + 3], &feet[3 * k..3 * k + 3]);
        // The contact point: a soft minimum over heel, ball
        // and toe (weights of the earlier frame, so one
        // material point of the foot is followed).
        let low = a.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
        let ws: Vec<f64> = a.iter().map(|p| (-(p.y - low) / 1.0).exp()).collect();
        let sum: f64 = ws.iter().sum();
        let moved: DVec3 = (0..3).map(|i| (b[i] - a[i]) * (ws[i] / sum)).sum();
        // A foot that still swings ahead (relative to the
        // body, in the direction of travel) touching the
        // floor is landing, not yet carrying the body.
        let back_speed = -(moved.x * travel[0] + moved.z * travel[1]) * c.fps;
        let w = (1.0 - smooth(low - lowest_all + lift_before, 0.5, 3.0)) * smooth(back_speed, 0.0, 15.0);
        lock -= moved * w;
        weight += w;
    }
    if weight > 1.0 {
        lock /= weight;
        weight = 1.0;
    }
    (lock, weight)
}

/// The per-frame poses and paths of a clip, before noise and feet; `gain`
/// scales the gait's stride amplitude.
fn plan_frames(c: &SynthClip, gain: f64) -> Vec<Frame> {
    match c.class {
        SynthClass::Walk | SynthClass::Run | SynthClass::WalkBack | SynthClass::Turn => gait_frames(c, gain),
        SynthClass::Jump => jump_frames(c),
        SynthClass::Squat => squat_frames(c),
        SynthClass::Wave => wave_frames(c),
        SynthClass::Kick => kick_frames(c),
    }
}

/// A slow drift of the heading, degrees at `t` seconds: nobody walks a
/// ruler-straight line.
fn heading_drift(c: &SynthClip, t: f64) -> f64 {
    let amp = 3.0 * ((c.seed >> 7) % 1000) as f64 / 1000.0;
    let phase = ((c.seed >> 20) % 6283) as f64 / 1000.0;
    amp * (TAU * 0.2 * t + phase).sin()
}

/// The frames of the gaits (walk, run, walk-back, turn): the cycle played
/// along a path advanced at mid-step, the pelvis surging, a run airborne
/// around the swaps of support.
fn gait_frames(c: &SynthClip, gain: f64) -> Vec<Frame> {
    let n = c.frames;
    let dt = 1.0 / c.fps;
    let start = c.start_cm;
    let drift = |t: f64| heading_drift(c, t);
    let mut out = Vec::with_capacity(n);
    let mut g = gait_params(c);
    g.hip_amp = (g.hip_amp * gain).min(50.0);
    let back = c.class == SynthClass::WalkBack;
    let mut xz = start;
    for f in 0..n {
        let t = f as f64 * dt;
        let heading = c.heading_deg + c.turn_rate_deg * t + drift(t);
        // Walking backwards plays the walking cycle in reverse.
        let cyc = TAU * c.cadence_hz * t;
        let p = c.phase + if back { -cyc } else { cyc };
        let mut body = gait_body(c, &g, p);
        // Lean into a turn (centripetal), up to a few degrees.
        let centripetal = c.speed * c.turn_rate_deg.to_radians() / 9.81;
        body.pelvis[2] += (-centripetal.atan().to_degrees()).clamp(-8.0, 8.0);
        let lift = if c.class == SynthClass::Run {
            // Airborne around the swaps of support (p ≈ π/2, 3π/2),
            // on the ground at mid-stance (p = 0, π).
            c.height_cm * (2.0 * p - PI - 0.4).cos().max(0.0).powi(2)
        } else {
            0.0
        };
        out.push(Frame { body, heading, root_xz: xz, pin: Pin::Free, lift });
        // Advance along the heading at mid-step (exact for the drift-free line).
        let hm = c.heading_deg + c.turn_rate_deg * (t + 0.5 * dt) + drift(t + 0.5 * dt);
        let d = heading_dir(hm);
        // The pelvis is slowest at mid-stance (p = 0, π), where it
        // vaults over the supporting leg, and fastest between:
        // ±8 % walking, ±5 % running, as measured in real gait.
        let surge = if c.class == SynthClass::Run { 0.05 } else { 0.08 };
        let cyc_mid = TAU * c.cadence_hz * (t + 0.5 * dt);
        let p_mid = c.phase + if back { -cyc_mid } else { cyc_mid };
        let v = c.speed * (1.0 - surge * (2.0 * p_mid).cos());
        let step = v * 100.0 * dt * if back { -1.0 } else { 1.0 };
        xz = [xz[0] + step * d[0], xz[1] + step * d[1]];
    }
    out
}

/// The frames of jumps: crouch, take-off, flight and landing per cycle, the
/// feet pinned where the jump has carried them.
fn jump_frames(c: &SynthClip) -> Vec<Frame> {
    let dt = 1.0 / c.fps;
    let start = c.start_cm;
    let jump = JumpCycle::new(c);
    let dir = heading_dir(c.heading_deg);
    let mut out = Vec::with_capacity(c.frames);
    for f in 0..c.frames {
        let t = f as f64 * dt;
        let k = (t / jump.cycle).floor();
        let u = t - k * jump.cycle;
        let body = jump.body(c, u);
        // Forward jumps cover their distance in the air only.
        let done = k + smooth(u, jump.prep, jump.prep + jump.flight);
        let at = [start[0] + dir[0] * c.distance_cm * done, start[1] + dir[1] * c.distance_cm * done];
        let lift = if jump.airborne(u) {
            let x = (u - jump.prep) / jump.flight;
            4.0 * c.height_cm * x * (1.0 - x)
        } else {
            0.0
        };
        let heading = c.heading_deg + heading_drift(c, t);
        out.push(Frame { body, heading, root_xz: start, pin: Pin::Feet(at), lift });
    }
    out
}

/// The phases of one jump, seconds: preparation, flight, landing and the
/// whole cycle (pause included).
struct JumpCycle {
    prep: f64,
    flight: f64,
    land: f64,
    cycle: f64,
}

impl JumpCycle {
    fn new(c: &SynthClip) -> JumpCycle {
        let (prep, land, _rest) = jump_timing(c);
        JumpCycle { prep, flight: flight_seconds(c.height_cm), land, cycle: 1.0 / c.cadence_hz }
    }

    fn airborne(&self, u: f64) -> bool {
        u >= self.prep && u <= self.prep + self.flight
    }

    /// The pose `u` seconds into a jump.
    fn body(&self, c: &SynthClip, u: f64) -> Body {
        let (prep, flight, land) = (self.prep, self.flight, self.land);
        let a = c.amplitude;
        let mut b = stand(c);
        // Crouch, then extend fast into the take-off; after landing
        // absorb with a shallower crouch.
        let crouch = if u < prep {
            smooth(u, 0.0, 0.75 * prep) * (1.0 - smooth(u, 0.75 * prep, prep))
        } else if u > prep + flight {
            let x = (u - prep - flight) / land;
            0.6 * (PI * x.min(1.0)).sin().max(0.0) * (1.0 - smooth(x, 0.5, 1.0)).max(0.0).sqrt()
        } else {
            0.0
        };
        let airborne = self.airborne(u);
        let tuck = if airborne { (PI * (u - prep) / flight).sin() } else { 0.0 };
        for l in &mut b.legs {
            l.flex = 80.0 * a * crouch + 25.0 * tuck;
            l.knee = 4.0 + 110.0 * a * crouch + 45.0 * tuck;
            // Toes point through the push-off and the flight.
            l.ankle = if airborne {
                30.0 * (1.0 - tuck)
            } else if u < prep {
                25.0 * smooth(u, 0.85 * prep, prep)
            } else {
                0.0
            };
        }
        b.trunk[0] = c.lean_deg + 40.0 * a * crouch;
        // Arms swing back in the crouch, forward and up into the
        // flight (about 200° in a third of a second, as people do),
        // and down again on landing.
        let top = 150.0 * c.arm_swing.min(1.1);
        let swing_up = smooth(u, 0.6 * prep, prep + 0.4 * flight);
        let swing_down = smooth(u, prep + flight - 0.05, prep + flight + 0.8 * land);
        let flex = (-45.0 * smooth(u, 0.0, 0.6 * prep)) * (1.0 - swing_up) + top * swing_up;
        for arm in &mut b.arms {
            arm.flex = flex * (1.0 - swing_down) + 3.0 * swing_down;
            arm.elbow = 15.0 + 20.0 * crouch;
        }
        b
    }
}

/// A frame of a motion done on the spot (squat, wave, kick): the body
/// pinned at the clip's start, its heading drifting as the clip's does.
fn in_place(c: &SynthClip, body: Body, t: f64, pin: Pin) -> Frame {
    Frame { body, heading: c.heading_deg + heading_drift(c, t), root_xz: c.start_cm, pin, lift: 0.0 }
}

/// The frames of squats: knees, hips and trunk flexed together on the
/// cadence, feet pinned.
fn squat_frames(c: &SynthClip) -> Vec<Frame> {
    let n = c.frames;
    let dt = 1.0 / c.fps;
    let start = c.start_cm;
    let mut out = Vec::with_capacity(n);
    let depth = 0.6 + 0.4 * (c.amplitude - 0.7).clamp(0.0, 0.6) / 0.6;
    for f in 0..n {
        let t = f as f64 * dt;
        let d = depth * 0.5 * (1.0 - (TAU * c.cadence_hz * t + c.phase).cos());
        let mut b = stand(c);
        for l in &mut b.legs {
            l.flex = 2.0 + 95.0 * d;
            l.knee = 4.0 + 120.0 * d;
        }
        b.trunk[0] = c.lean_deg + 40.0 * d;
        for a in &mut b.arms {
            if c.arm_swing > 0.5 {
                a.flex = 3.0 + 85.0 * d;
            } else {
                a.flex = 3.0 + 25.0 * d;
                a.elbow = 12.0 + 60.0 * d;
            }
        }
        out.push(in_place(c, b, t, Pin::Feet(start)));
    }
    out
}

/// The frames of waves: the arm(s) raised, waved at the elbow and lowered,
/// weight on one leg.
fn wave_frames(c: &SynthClip) -> Vec<Frame> {
    let n = c.frames;
    let dt = 1.0 / c.fps;
    let start = c.start_cm;
    let mut out = Vec::with_capacity(n);
    let total = n as f64 * dt;
    let t_up = 0.1 + 0.3 * ((c.seed >> 33) % 1000) as f64 / 1000.0;
    let abd = 100.0 + 45.0 * (c.amplitude - 0.72).clamp(0.0, 0.6) / 0.6;
    let swing = 25.0 * c.amplitude;
    for f in 0..n {
        let t = f as f64 * dt;
        let raise = smooth(t, t_up, t_up + 0.6) * (1.0 - smooth(t, total - 0.7, total - 0.1));
        let w = (TAU * c.cadence_hz * t + c.phase).sin();
        let mut b = stand(c);
        let sides: &[usize] = match c.side {
            Side::Left => &[0],
            Side::Right => &[1],
            Side::Both => &[0, 1],
        };
        for &k in sides {
            let a = &mut b.arms[k];
            a.abd = 7.0 + (abd - 7.0) * raise;
            a.flex = 3.0 + 20.0 * raise;
            a.elbow_side = raise * (45.0 + swing * w);
            a.elbow = 12.0 + 10.0 * raise;
            a.wrist_side = raise * 12.0 * (TAU * c.cadence_hz * t + c.phase + 0.6).sin();
        }
        // Weight on one leg, trunk leaning away from the raised arm.
        let away = match c.side {
            Side::Left => -1.0,
            Side::Right => 1.0,
            Side::Both => 0.0,
        };
        let sway = (TAU * 0.3 * t + c.phase).sin();
        b.trunk[1] = 3.0 * away * raise + 1.5 * sway;
        b.pelvis[2] = 1.5 * sway;
        b.head[2] = -8.0 * away * raise;
        out.push(in_place(c, b, t, Pin::Feet(start)));
    }
    out
}

/// The frames of kicks: the kicking leg lifted and extended once a cycle,
/// the support foot pinned.
fn kick_frames(c: &SynthClip) -> Vec<Frame> {
    let n = c.frames;
    let dt = 1.0 / c.fps;
    let start = c.start_cm;
    let mut out = Vec::with_capacity(n);
    let (kick, support, support_joint) = match c.side {
        Side::Right => (1, 0, LTOE),
        _ => (0, 1, RTOE),
    };
    let a = c.amplitude;
    for f in 0..n {
        let t = f as f64 * dt;
        let u = (c.cadence_hz * t + c.phase / TAU).fract();
        let lift = smooth(u, 0.05, 0.3) * (1.0 - smooth(u, 0.6, 0.85));
        let ext = smooth(u, 0.3, 0.42) * (1.0 - smooth(u, 0.5, 0.62));
        let mut b = stand(c);
        {
            let l = &mut b.legs[kick];
            l.flex = 60.0 * a * lift + 25.0 * a * ext;
            l.knee = 5.0 + 95.0 * lift * (1.0 - ext);
            l.ankle = 20.0 * ext;
        }
        b.legs[support].knee = 8.0 + 8.0 * lift;
        b.trunk[0] = c.lean_deg - 15.0 * a * lift;
        for (k, arm) in b.arms.iter_mut().enumerate() {
            arm.abd = 7.0 + 35.0 * lift;
            arm.flex = if k == kick { -20.0 * lift } else { 25.0 * lift };
            arm.elbow = 12.0 + 40.0 * lift;
        }
        out.push(in_place(c, b, t, Pin::Foot(support_joint, start)));
    }
    out
}

// ---------------------------------------------------------------------------
// Euler channels

/// ZYX Euler angles (radians) of `q`, i.e. `q = Rz(a)·Ry(b)·Rx(c)`, the
/// solution nearest `prev` (each angle wrapped into (-π, π]).
pub fn zyx_euler(q: DQuat, prev: [f64; 3]) -> [f64; 3] {
    let m = DMat3::from_quat(q.normalize());
    // m.col(c)[r] is R[r][c].
    let r20 = m.x_axis.z;
    let b = (-r20).clamp(-1.0, 1.0).asin();
    let first = if r20.abs() < 1.0 - 1e-12 {
        [m.x_axis.y.atan2(m.x_axis.x), b, m.y_axis.z.atan2(m.z_axis.z)]
    } else {
        // Gimbal lock: only a − c (b = +90°) or a + c (b = −90°) is
        // determined; keep a from the previous frame.
        let a = prev[0];
        let (r01, r11) = (m.y_axis.x, m.y_axis.y);
        let c = if r20 < 0.0 { a + r01.atan2(r11) } else { (-r01).atan2(r11) - a };
        [a, b, c]
    };
    let first = first.map(wrap);
    let second = [wrap(first[0] + PI), wrap(PI - first[1]), wrap(first[2] + PI)];
    let dist = |e: &[f64; 3]| -> f64 { (0..3).map(|i| wrap(e[i] - prev[i]).powi(2)).sum() };
    if dist(&second) < dist(&first) {
        second
    } else {
        first
    }
}

// ---------------------------------------------------------------------------
// Writing

fn push_num(out: &mut String, v: f64) {
    let start = out.len();
    let _ = write!(out, "{v:.6}");
    // "-0.000000" and "0.000000" are the same number; write one of them.
    if &out[start..] == "-0.000000" {
        out.replace_range(start..start + 1, "");
    }
}

fn write_hierarchy(out: &mut String, scale: f64) {
    fn rec(out: &mut String, j: usize, depth: usize, scale: f64) {
        let ind = "\t".repeat(depth);
        let def = &SKELETON[j];
        if def.parent == NONE {
            let _ = writeln!(out, "ROOT {}", def.name);
        } else if is_end(j) {
            let _ = writeln!(out, "{ind}End Site");
        } else {
            let _ = writeln!(out, "{ind}JOINT {}", def.name);
        }
        let _ = writeln!(out, "{ind}{{");
        let _ = write!(out, "{ind}\tOFFSET");
        for v in def.offset {
            out.push(' ');
            push_num(out, v * scale);
        }
        out.push('\n');
        if def.parent == NONE {
            let _ = writeln!(out, "{ind}\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation");
        } else if !is_end(j) {
            let _ = writeln!(out, "{ind}\tCHANNELS 3 Zrotation Yrotation Xrotation");
        }
        for c in 0..NJ {
            if SKELETON[c].parent == j {
                rec(out, c, depth + 1, scale);
            }
        }
        let _ = writeln!(out, "{ind}}}");
    }
    out.push_str("HIERARCHY\n");
    rec(out, 0, 0, scale);
}

/// One frame as the generator built it, before the Euler conversion: the
/// ground truth a parser's reading of the file must give back.
#[derive(Clone, Debug, PartialEq)]
pub struct SynthFrame {
    /// Root (`Hips`) position, cm.
    pub root_pos: DVec3,
    /// Local rotation of each channelled joint, in [`joint_names`] order
    /// (the root's is its world rotation).
    pub rotations: Vec<DQuat>,
}

/// The frames of a planned clip as exact quaternions.
pub fn clip_frames(clip: &SynthClip) -> Vec<SynthFrame> {
    animate(clip)
        .into_iter()
        .map(|(root_pos, q)| SynthFrame {
            root_pos,
            rotations: (0..NJ).filter(|&j| !is_end(j)).map(|j| q[j]).collect(),
        })
        .collect()
}

/// The whole BVH file of a planned clip.
pub fn clip_bvh_text(clip: &SynthClip) -> String {
    let frames = animate(clip);
    let mut out = String::with_capacity(2048 + frames.len() * channels_per_frame() * 11);
    write_hierarchy(&mut out, clip.scale);
    let _ = writeln!(out, "MOTION\nFrames: {}\nFrame Time: {:.10}", frames.len(), 1.0 / clip.fps);
    let mut prev = [[0.0f64; 3]; NJ];
    for (root, q) in &frames {
        for (i, v) in root.to_array().into_iter().enumerate() {
            if i > 0 {
                out.push(' ');
            }
            push_num(&mut out, v);
        }
        for j in 0..NJ {
            if is_end(j) {
                continue;
            }
            let e = zyx_euler(q[j], prev[j]);
            prev[j] = e;
            for a in e {
                out.push(' ');
                push_num(&mut out, a.to_degrees());
            }
        }
        out.push('\n');
    }
    out
}

/// Writes a planned clip's BVH file to `w`.
pub fn write_bvh(w: &mut impl Write, clip: &SynthClip) -> io::Result<()> {
    w.write_all(clip_bvh_text(clip).as_bytes())
}

/// `labels.csv` of the clips: header `file,label,style`, one row per clip
/// in the given order.
pub fn labels_csv(clips: &[SynthClip]) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    let rows = std::iter::once(["file", "label", "style"])
        .chain(clips.iter().map(|c| [c.file.as_str(), c.class.name(), c.style.name()]));
    for row in rows {
        w.write_record(row).expect("writing CSV to memory cannot fail");
    }
    String::from_utf8(w.into_inner().expect("in-memory writer")).expect("CSV of UTF-8 fields is UTF-8")
}

/// Generates the library into `dir` (created if missing): one BVH per clip
/// and `labels.csv`, each written atomically (temp file + rename). Returns
/// the clips in file order.
pub fn generate(dir: &Path, opts: &SynthOptions) -> io::Result<Vec<SynthClip>> {
    generate_with(dir, opts, |_| {})
}

/// The one-line report of a library written to `dir` in `secs` seconds
/// (it doubles as the benchmark: clips and MB a second).
pub fn summary(clips: &[SynthClip], opts: &SynthOptions, dir: &Path, secs: f64) -> String {
    let frames: usize = clips.iter().map(|c| c.frames).sum();
    let bytes: u64 = clips.iter().filter_map(|c| std::fs::metadata(dir.join(&c.file)).ok()).map(|m| m.len()).sum();
    format!(
        "wrote {} clips ({} classes × {}, {} frames, {:.1} s of motion at {} fps) and labels.csv to {} in {:.2} s \
         ({:.0} clips/s, {:.1} MB/s)",
        clips.len(),
        opts.classes.len(),
        opts.per_class,
        frames,
        frames as f64 / opts.fps,
        opts.fps,
        dir.display(),
        secs,
        clips.len() as f64 / secs.max(1e-9),
        bytes as f64 / 1e6 / secs.max(1e-9),
    )
}

/// [`generate`], calling `on_clip` after each file is written (for a
/// progress bar). Files named like this generator's (`synth_*.bvh`) that
/// are not part of this library are removed, so that a folder regenerated
/// with fewer clips holds exactly what `labels.csv` lists (a pipeline that
/// reads every BVH in the folder would otherwise pick up stale clips);
/// nothing else in the folder is touched.
pub fn generate_with(
    dir: &Path,
    opts: &SynthOptions,
    mut on_clip: impl FnMut(&SynthClip),
) -> io::Result<Vec<SynthClip>> {
    let clips = plan(opts)?;
    std::fs::create_dir_all(dir).map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", dir.display())))?;
    let to_io = |e: motion_model::Error| io::Error::other(e.to_string());
    // Clips are independent: render a batch in parallel, write it in
    // order. The bytes do not depend on the thread count.
    use rayon::prelude::*;
    for batch in clips.chunks(32) {
        let texts: Vec<String> = batch.par_iter().map(clip_bvh_text).collect();
        for (c, text) in batch.iter().zip(texts) {
            motion_model::io::write_with(&dir.join(&c.file), |o| o.write_all(text.as_bytes())).map_err(to_io)?;
            on_clip(c);
        }
    }
    let labels = labels_csv(&clips);
    motion_model::io::write_with(&dir.join("labels.csv"), |o| o.write_all(labels.as_bytes())).map_err(to_io)?;
    let ours: std::collections::BTreeSet<&str> = clips.iter().map(|c| c.file.as_str()).collect();
    let listing = std::fs::read_dir(dir).map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", dir.display())))?;
    for entry in listing {
        let entry = entry?;
        let name = entry.file_name();
        let Some(name) = name.to_str() else { continue };
        if name.starts_with("synth_") && name.ends_with(".bvh") && !ours.contains(name) && entry.file_type()?.is_file()
        {
            std::fs::remove_file(entry.path())
                .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", entry.path().display())))?;
        }
    }
    Ok(clips)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn euler_quat(e: [f64; 3]) -> DQuat {
        DQuat::from_rotation_z(e[0]) * DQuat::from_rotation_y(e[1]) * DQuat::from_rotation_x(e[2])
    }

    #[test]
    fn euler_round_trips_including_gimbal_lock() {
        let mut r = SplitMix64::new(5);
        let mut cases: Vec<DQuat> =
            (0..2000).map(|_| DQuat::from_xyzw(r.normal(), r.normal(), r.normal(), r.normal()).normalize()).collect();
        cases.push(euler_quat([0.3, PI / 2.0, -0.2]));
        cases.push(euler_quat([0.3, -PI / 2.0, 1.2]));
        cases.push(ry(180.0));
        cases.push(ry(90.0));
        for q in cases {
            let prev = [r.range(-PI, PI), r.range(-PI, PI), r.range(-PI, PI)];
            let e = zyx_euler(q, prev);
            for a in e {
                assert!(a > -PI - 1e-12 && a <= PI + 1e-12, "{e:?}");
            }
            let back = euler_quat(e);
            assert!(back.dot(q).abs() > 1.0 - 1e-12, "{q:?} -> {e:?} -> {back:?}");
        }
    }

    #[test]
    fn euler_picks_the_solution_nearest_the_previous_frame() {
        // Yaw of 100° about Y: the principal triple is (180°, 80°, 180°); from
        // a previous frame at yaw 95° = (0°, 95°, 0°) the near triple is
        // (0°, 100°, 0°).
        let q = ry(100.0);
        let e = zyx_euler(q, [0.0, 95f64.to_radians(), 0.0]);
        assert!((e[1].to_degrees() - 100.0).abs() < 1e-9 && e[0].abs() < 1e-9 && e[2].abs() < 1e-9, "{e:?}");
        let e = zyx_euler(q, [PI, 85f64.to_radians(), PI]);
        assert!((e[1].to_degrees() - 80.0).abs() < 1e-9 && (e[0].abs() - PI).abs() < 1e-9, "{e:?}");
    }

    #[test]
    fn skeleton_is_depth_first_and_cmu_named() {
        for (j, d) in SKELETON.iter().enumerate() {
            assert!(d.parent == NONE && j == 0 || d.parent < j);
            // Depth-first: a joint's parent is the latest earlier joint that is
            // one of its ancestors' subtrees' roots; equivalently no joint
            // after the parent's subtree closed.
            if j > 0 {
                let p = d.parent;
                for k in p + 1..j {
                    let mut a = k;
                    while a != NONE && a != p {
                        a = SKELETON[a].parent;
                    }
                    assert_eq!(a, p, "joint {j} not depth-first after {k}");
                }
            }
        }
        assert_eq!(joint_names().len(), 31);
        assert_eq!(channels_per_frame(), 96);
        assert!(joint_names().contains(&"RightHandIndex1"));
    }

    #[test]
    fn rest_pose_stands_on_the_ground_facing_z() {
        let q = [DQuat::IDENTITY; NJ];
        let (pos, rot) = fk(&q, DVec3::new(0.0, 99.0, 0.0), 1.0);
        for p in foot_points(&pos, &rot, 1.0) {
            assert!(p.y.abs() < 1e-9, "{p}");
        }
        // Toes ahead (+Z), left leg on +X, head top at 169 cm.
        assert!(pos[LTOE + 1].z > pos[LFOOT].z);
        assert!(pos[LUPLEG].x > 0.0 && pos[RUPLEG].x < 0.0);
        assert!((pos[HEAD + 1].y - 169.0).abs() < 1e-9);
    }

    #[test]
    fn anatomical_signs_move_limbs_the_right_way() {
        let mut b = Body::default();
        b.legs[0].flex = 90.0; // left thigh forward
        b.arms[1].abd = 90.0; // right arm out sideways
        b.arms[0].flex = 90.0;
        b.arms[0].elbow = 90.0;
        let q = body_to_local(&b);
        let (pos, _) = fk(&q, DVec3::ZERO, 1.0);
        let thigh = pos[LLEG] - pos[LUPLEG];
        assert!(thigh.z > 41.0 && thigh.y.abs() < 1e-6, "{thigh}");
        let rarm = pos[RFOREARM] - pos[RARM];
        assert!(rarm.x < -28.0, "{rarm}");
        // Left arm forward, forearm then points up.
        let fore = pos[LHAND] - pos[LFOREARM];
        assert!(fore.y > 24.0, "{fore}");
        // Knee bends backward.
        let mut b = Body::default();
        b.legs[0].knee = 90.0;
        let (pos, rot) = fk(&body_to_local(&b), DVec3::ZERO, 1.0);
        assert!((pos[LFOOT] - pos[LLEG]).z < -40.0);
        // ...with the foot kept level.
        let toe = rot[LFOOT] * DVec3::Z;
        assert!(toe.y.abs() < 1e-9);
    }

    #[test]
    fn plan_is_deterministic_and_independent_per_clip() {
        let a = plan(&SynthOptions::default()).unwrap();
        let b = plan(&SynthOptions::default()).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.len(), 80);
        // Dropping a class leaves the other clips as they were.
        let fewer = SynthOptions { classes: vec![SynthClass::Kick], ..SynthOptions::default() };
        let k = plan(&fewer).unwrap();
        assert_eq!(k[..], a[70..]);
        for c in &a {
            assert!((0.8..1.25).contains(&c.scale));
            let secs = c.frames as f64 / c.fps;
            assert!((1.9..5.6).contains(&secs), "{} {secs}", c.file);
        }
    }

    #[test]
    fn bad_options_are_invalid_input() {
        for o in [
            SynthOptions { fps: 0.0, ..SynthOptions::default() },
            SynthOptions { per_class: 0, ..SynthOptions::default() },
            SynthOptions { min_seconds: 3.0, max_seconds: 2.0, ..SynthOptions::default() },
            SynthOptions { noise_deg: f64::NAN, ..SynthOptions::default() },
            SynthOptions { classes: vec![], ..SynthOptions::default() },
        ] {
            assert_eq!(plan(&o).unwrap_err().kind(), io::ErrorKind::InvalidInput);
        }
    }

    #[test]
    fn thigh_profile_is_continuous_and_sweeps_evenly_in_stance() {
        let n = 3600;
        let vals: Vec<f64> = (0..=n).map(|i| thigh(TAU * i as f64 / n as f64)).collect();
        for w in vals.windows(2) {
            assert!((w[1] - w[0]).abs() < 0.01, "jump {w:?}");
        }
        assert!((thigh(PI / 2.0) - 1.0).abs() < 1e-12 && (thigh(1.5 * PI) + 1.0).abs() < 1e-12);
        // In stance the sweep rate stays within ±15 % of its mean.
        let rate = |p: f64| (thigh(p + 1e-6) - thigh(p - 1e-6)) / 2e-6;
        let mean = -2.0 / PI;
        for i in 1..100 {
            let r = rate(PI / 2.0 + PI * i as f64 / 100.0);
            assert!((r / mean - 1.0).abs() < 0.15, "{r} vs {mean}");
        }
    }

    #[test]
    fn class_names_round_trip() {
        for c in SynthClass::ALL {
            assert_eq!(SynthClass::from_name(c.name()), Some(c));
        }
        assert_eq!(SynthClass::from_name("moonwalk"), None);
    }

    #[test]
    fn numbers_have_no_negative_zero() {
        let mut s = String::new();
        push_num(&mut s, -1e-9);
        s.push(' ');
        push_num(&mut s, -0.5);
        assert_eq!(s, "0.000000 -0.500000");
    }
}
