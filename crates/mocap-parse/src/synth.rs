//! Synthetic labelled library generator (to be written).
