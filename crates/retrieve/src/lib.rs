//! retrieve: query by example (paper §5), evaluation (§6).
pub mod eval;
pub mod query;
