//! Where the real mocap data for tests and benchmarks is (the data
//! folder's README): the folder named by `MOCAP_DATA`, read in place because its
//! licence forbids copying it into the project.
//!
//! A test that needs the data is marked `#[ignore = "needs MOCAP_DATA"]`,
//! so `cargo test` lists it as ignored instead of passing it unseen, and
//! calls [`need_data`]; `scripts/test.sh` runs the ignored tests too when
//! `MOCAP_DATA` is set (CI sets it). Run without it, such a test fails: it
//! was asked for and cannot run. Set but missing is a broken set-up, so it
//! fails loudly too. [`mocap_data`] is for tests that use the data when it
//! is there and run on synthetic data without it.
//!
//! A relative `MOCAP_DATA` is taken from the workspace root, wherever the
//! test runs (cargo runs each package's tests in its own folder).

use std::path::{Path, PathBuf};

/// The names of the entries of `dir`, sorted: what a test sees of the
/// files a run left behind (temporaries included). Panics on an I/O error.
pub fn file_names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

/// The variable that points at the data folder.
pub const VAR: &str = "MOCAP_DATA";

/// The data folder, or `None` (with a note on stderr) when `MOCAP_DATA` is
/// unset. Panics when it is set but not a folder.
pub fn mocap_data() -> Option<PathBuf> {
    let Some(dir) = std::env::var_os(VAR) else {
        eprintln!("{VAR} unset: skipping");
        return None;
    };
    let dir = from_root(dir.into());
    assert!(dir.is_dir(), "{VAR}={} is set but is not a folder", dir.display());
    Some(dir)
}

/// `dir`, a relative one taken from the workspace root.
fn from_root(dir: PathBuf) -> PathBuf {
    if dir.is_absolute() {
        return dir;
    }
    // This crate lives in `<root>/crates/motion-model`.
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(dir)
}

/// The data folder for a test that needs it (marked `#[ignore = "needs
/// MOCAP_DATA"]`); panics, naming the variable, when it is unset or not a
/// folder.
pub fn need_data() -> PathBuf {
    let Some(dir) = std::env::var_os(VAR) else {
        panic!("this test needs the real data: set {VAR} (scripts/test.sh runs it when {VAR} is set)");
    };
    let dir = from_root(dir.into());
    assert!(dir.is_dir(), "{VAR}={} is set but is not a folder", dir.display());
    dir
}

/// One data set inside the data folder, for a test that needs it (see
/// [`need_data`]).
pub fn need_data_set(name: &str) -> PathBuf {
    let dir = need_data().join(name);
    assert!(dir.is_dir(), "{VAR} is set but {} is missing", dir.display());
    dir
}

/// One data set inside the data folder (e.g. `bandai-namco-1`), or `None`
/// when `MOCAP_DATA` is unset. Panics when it is set but the set is missing.
pub fn mocap_data_set(name: &str) -> Option<PathBuf> {
    let dir = mocap_data()?.join(name);
    assert!(dir.is_dir(), "{VAR} is set but {} is missing", dir.display());
    Some(dir)
}
