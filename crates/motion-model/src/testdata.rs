//! Where the real mocap data for tests and benchmarks is (DESIGN.md,
//! "Data"): the folder named by `MOCAP_DATA`, read in place because its
//! licence forbids copying it into the project.
//!
//! Unset means "no real data here": a test skips, saying so. Set but
//! missing is a broken set-up (CI sets it), so it fails loudly instead of
//! passing by skipping.

use std::path::PathBuf;

/// The variable that points at the data folder.
pub const VAR: &str = "MOCAP_DATA";

/// The data folder, or `None` (with a note on stderr) when `MOCAP_DATA` is
/// unset. Panics when it is set but not a folder.
pub fn mocap_data() -> Option<PathBuf> {
    let Some(dir) = std::env::var_os(VAR) else {
        eprintln!("{VAR} unset: skipping");
        return None;
    };
    let dir = PathBuf::from(dir);
    assert!(dir.is_dir(), "{VAR}={} is set but is not a folder", dir.display());
    Some(dir)
}

/// One data set inside the data folder (e.g. `bandai-namco-1`), or `None`
/// when `MOCAP_DATA` is unset. Panics when it is set but the set is missing.
pub fn mocap_data_set(name: &str) -> Option<PathBuf> {
    let dir = mocap_data()?.join(name);
    assert!(dir.is_dir(), "{VAR} is set but {} is missing", dir.display());
    Some(dir)
}
