//! mocap-parse: real motion-capture files in, the hierarchical motion
//! description of Liu, Zhuang, Wu and Pan, "3D motion retrieval with motion
//! index tree" (CVIU 2003) out.
//!
//! The paper (§3, Eq. 1) describes a motion by root translation, root
//! orientation and joint rotations relative to the parent, arranged in a
//! joint hierarchy of five levels; §4.3 compares motions level by level, and
//! uses root velocity rather than position. This crate turns BVH and
//! ASF/AMC files from many exporters into that description:
//!
//! 1. **Reading** ([`bvh`], [`asf`], [`fk::read_clip`]): every format is
//!    read into one model, [`skeleton::Clip`] — a joint tree and per-frame
//!    local rotations and translations.
//! 2. **Forward kinematics** ([`fk::forward_kinematics`]): world position
//!    and orientation of every joint per frame; [`fk::write_positions_csv`]
//!    writes the positions (`mocap-parse --positions`).
//! 3. **Mapping** ([`mapping`]): the source skeleton onto the 16 canonical
//!    joints of docs/formats.md (`motion_model::CANON_JOINTS`), by built-in name
//!    tables chosen by which names exist, or a JSON mapping file.
//! 4. **Features** ([`features`]): an anatomical frame per canonical body
//!    part, independent of the exporter's joint axes and rest pose; up-axis
//!    detection (Y or Z) and the leg length as body size; per frame, level
//!    L1 = root velocity in the heading frame in body sizes per second,
//!    turning rate and pelvis tilt, levels L2–L5 = continuous rotation
//!    vectors of the canonical joints relative to their canonical parents.
//!    [`parse_motion`] gives one `motions.jsonl` record
//!    ([`motion_model::Motion`]); [`canonical_positions`] the canonical
//!    joints' world positions (for stick figures).
//! 5. **The binary** ([`cli`]): files and folders in, `motions.jsonl` out,
//!    labels attached, parsed in parallel with output bytes independent of
//!    the thread count.
//!
//! Every error names the file, and for text formats the line
//! ([`ParseError`]); bad input is exit code 2. The measurements behind the
//! hand-written parts (the BVH reader's number scanner) are in
//! docs/mocap-parse.md.
//!
//! ```
//! use mocap_synth::{clip_bvh_text, plan, SynthClass, SynthOptions};
//! use mocap_parse::{canonical_positions, parse_motion, ParseOptions};
//! use motion_model::Level;
//!
//! // One synthetic walk, written as a BVH file.
//! let opts = SynthOptions { per_class: 1, classes: vec![SynthClass::Walk], ..Default::default() };
//! let clip = &plan(&opts).unwrap()[0];
//! let dir = std::env::temp_dir().join(format!("mocap-parse-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let path = dir.join(&clip.file);
//! std::fs::write(&path, clip_bvh_text(clip)).unwrap();
//!
//! let m = parse_motion(&path, &ParseOptions::default()).unwrap();
//! m.validate().unwrap();
//! assert_eq!(m.id, clip.file);
//! assert_eq!(m.meta["skeleton"], "cmu-bvh");
//! // The default families: L1 holds 4 root values (velocity, yaw rate),
//! // the 2 of the trajectory and the 1 of the support; L2 LHip, RHip,
//! // Chest, 3 each for the positions and 3 each for the shape.
//! assert_eq!(m.spec().names(), ["position", "trajectory", "shape", "support"]);
//! assert_eq!((m.dims(Level::L1), m.dims(Level::L2)), (7, 18));
//! // Walking forwards: positive forward velocity, in leg lengths per second.
//! let fwd: f64 = m.level(Level::L1).iter().map(|r| r[2]).sum::<f64>() / m.frames as f64;
//! assert!(fwd > 0.5 && fwd < 2.5, "{fwd}");
//!
//! let pos = canonical_positions(&path, &ParseOptions::default()).unwrap();
//! assert_eq!(pos.frames.len(), m.frames);
//! std::fs::remove_dir_all(&dir).unwrap();
//! ```
//!
//! # Cargo features
//!
//! `cli` (default) builds the `mocap-parse` binary: its argument parsing (clap) and
//! its progress bars (indicatif, through motion-model's `cli`). A library
//! user leaves it out, `mocap-parse = { …, default-features = false }`, and
//! compiles neither: `cargo tree -p mocap-parse --no-default-features -e normal`
//! lists no clap and no indicatif.
pub mod asf;
pub mod bvh;
pub mod cli;
pub mod error;
pub mod features;
pub mod fk;
pub mod labels;
pub mod mapping;
pub mod skeleton;

pub use asf::{find_asf, read_amc, read_asf, Asf};
pub use bvh::{parse_bvh, read_bvh};
pub use error::ParseError;
pub use features::{canonical_positions, parse_motion, CanonPositions, Family, FeatureOptions, ParseOptions, UpAxis};
pub use fk::{forward_kinematics, read_clip, write_positions_csv, Fk};
pub use labels::read_labels;
pub use mapping::Mapping;
pub use skeleton::{Clip, Joint, Skeleton};
