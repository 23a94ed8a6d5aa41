//! What the elastic examples share: the data folder from the command line,
//! its BVH files, and each clip parsed and key-framed with the default
//! parameters, so every example measures the same inputs.

// Each example uses only some of these.
#![allow(dead_code)]

use motion_model::{KeyframeRecord, Motion};
use std::path::{Path, PathBuf};

/// The folder named by the first argument (by default the bandai-namco-1
/// set beside the checkout).
pub fn data_dir() -> PathBuf {
    PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "../shared/data/bandai-namco-1".into()))
}

/// The `.bvh` files of `dir` (any case of the extension), sorted.
pub fn bvh_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x.eq_ignore_ascii_case("bvh")))
        .collect();
    files.sort();
    files
}

/// One clip parsed and key-framed with the default parameters.
pub fn motion_and_keyframes(f: &Path) -> (Motion, KeyframeRecord) {
    let m = mocap_parse::parse_motion(f, &mocap_parse::ParseOptions::default()).expect("parse");
    let k = keyframe::extract(&m, &keyframe::KeyframeParams::default()).expect("key-frames");
    (m, k)
}
