//! The canonical motion model of motion-index and the files that carry it
//! between stages.
//!
//! Liu et al. (CVIU 2003, §3, Eq. 1) describe a motion as root translation,
//! root orientation and per-joint rotations relative to the parent, arranged
//! in a five-level joint hierarchy. Every stage of the pipeline works on that
//! description, so it lives here, once:
//!
//! * [`canon`]: the 16 canonical joints, their parents and their levels
//!   (docs/formats.md, "The canonical skeleton").
//! * [`Motion`]: one line of `motions.jsonl` — per-level, per-frame feature
//!   vectors produced by `mocap-parse`.
//! * [`KeyframeRecord`]: one line of `keyframes.jsonl`.
//! * [`DistMatrix`]: the N×N distance CSV written by `elastic` and read by
//!   `nncluster` and `indextree`.
//! * [`io`]: JSON Lines reading with file/line errors, `-` for stdin/stdout,
//!   and atomic output (temp file + rename) so a failed run never leaves a
//!   half-written file.
//! * [`family`]: the feature families a record holds and the selection a
//!   stage compares.
//! * [`weights`]: the level weights of Eq. 3 and Eq. 7 and the full-body
//!   feature row.
//! * [`testdata`]: where tests find the real data (`MOCAP_DATA`).
//! * [`cli`]: the exit-code convention (0 ok, 1 runtime, 2 bad input) every
//!   binary reports its errors with.
//! * [`progress`]: the progress of long work, drawn on stderr by the
//!   binaries (the `cli` feature; without it this crate pulls in no
//!   terminal code: `cargo tree -p motion-model -e normal` lists no
//!   indicatif).
//!
//! ```
//! use motion_model::{Level, LevelSel, Motion};
//! let line = r#"{"id":"a.bvh","fps":30.0,"frames":2,
//!   "features":{"L1":[[0.0],[1.0]],"L2":[[0.0],[0.0]],"L3":[[0.0],[0.0]],
//!               "L4":[[0.0],[0.0]],"L5":[[0.0],[0.0]]}}"#;
//! let m: Motion = serde_json::from_str(line).unwrap();
//! m.validate().unwrap();
//! assert_eq!(m.level(Level::L1)[1], vec![1.0]);
//! assert_eq!("body".parse::<LevelSel>().unwrap(), LevelSel::Body);
//! ```

pub mod canon;
pub mod cli;
pub mod error;
pub mod family;
pub mod io;
pub mod labels;
pub mod matrix;
pub mod motion;
pub mod params;
pub mod progress;
pub mod rng;
pub mod testdata;
pub mod weights;

pub use canon::{CanonJoint, Level, LevelSel, CANON_JOINTS};
pub use error::{clipped, io_exit_code, Error, ExitCode, Result, EXIT_BAD_INPUT, EXIT_RUNTIME};
pub use family::{FamilySel, FeatureSpec};
pub use matrix::DistMatrix;
pub use motion::{
    KeyframeRecord, LibraryCheck, Motion, UniqueIds, FEATURE_LIMIT, FPS_RANGE, KEYFRAME_FORMAT_VERSION,
    MOTION_FORMAT_VERSION,
};
pub use weights::{body_rows, LevelWeights, MAX_WEIGHT};
