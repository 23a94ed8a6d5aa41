//! mocap-parse (being written)
pub mod skeleton;
pub mod synth;
