//! mocap-parse (being written)
pub mod asf;
pub mod bvh;
pub mod cli;
pub mod error;
pub mod features;
pub mod fk;
pub mod mapping;
pub mod skeleton;
pub mod synth;

pub use asf::{find_asf, read_amc, read_asf, Asf};
pub use bvh::{parse_bvh, read_bvh};
pub use error::ParseError;
pub use features::{canonical_positions, parse_motion, read_labels, CanonPositions, ParseOptions, UpAxis};
pub use fk::{forward_kinematics, read_clip, write_positions_csv, Fk};
pub use mapping::Mapping;
pub use skeleton::{Clip, Joint, Skeleton};
