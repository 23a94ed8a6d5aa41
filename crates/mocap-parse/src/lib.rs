//! mocap-parse (to be written)
