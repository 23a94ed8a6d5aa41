//! End-to-end tests live in tests/; see tests/src/lib.rs helpers.
