//! mocap-parse (to be written)
pub mod synth;
