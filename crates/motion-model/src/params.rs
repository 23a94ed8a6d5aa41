//! The pipeline parameters file (`params.json`, written by `tune`): one
//! document that `keyframe`, `elastic`, `indextree` and `retrieve` accept
//! with `--params`, each taking its own section, so that a library is
//! key-framed, matched and queried with the parameters learned for it.
//!
//! The sections are kept as JSON values here because their types belong to
//! the stages (`keyframe::KeyframeParams`, `elastic::MatchParams`); each
//! stage reads and checks its own.
//!
//! ```
//! use motion_model::params::ParamsFile;
//! let text = r#"{"format_version": 1, "kind": "motion-index/params",
//!                "keyframe": {"method": "uniform"}, "match": {"metric": "elastic"}}"#;
//! let p = ParamsFile::from_json(text.as_bytes(), "params.json".as_ref()).unwrap().unwrap();
//! assert_eq!(p.keyframe["method"], "uniform");
//! // Another JSON document is not a params file.
//! assert!(ParamsFile::from_json(br#"{"level": "L1"}"#, "x.json".as_ref()).unwrap().is_none());
//! ```

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::path::Path;

/// The `kind` that marks a params file.
pub const PARAMS_KIND: &str = "motion-index/params";
/// The version this build writes and reads.
pub const PARAMS_FORMAT_VERSION: u32 = 1;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParamsFile {
    pub format_version: u32,
    pub kind: String,
    /// `keyframe::KeyframeParams`.
    pub keyframe: Value,
    /// `elastic::MatchParams` of the full-body match (the levels use the
    /// same, their weights unused).
    #[serde(rename = "match")]
    pub match_params: Value,
    /// What `tune` measured (folds, groups, train and validation mAP).
    #[serde(default, skip_serializing_if = "Value::is_null")]
    pub tuned: Value,
}

impl ParamsFile {
    pub fn new(keyframe: Value, match_params: Value, tuned: Value) -> Self {
        ParamsFile {
            format_version: PARAMS_FORMAT_VERSION,
            kind: PARAMS_KIND.to_string(),
            keyframe,
            match_params,
            tuned,
        }
    }

    /// Reads a params file; `Ok(None)` when the JSON document is of another
    /// kind (a matrix sidecar, say), an error when it is this kind but of a
    /// newer version or malformed.
    pub fn read(path: &Path) -> Result<Option<ParamsFile>> {
        let bytes = crate::io::read_bytes(path)?;
        ParamsFile::from_json(&bytes, path)
    }

    /// [`ParamsFile::read`] of bytes already read; `path` names them.
    pub fn from_json(bytes: &[u8], path: &Path) -> Result<Option<ParamsFile>> {
        let v: Value = serde_json::from_slice(crate::io::without_bom(bytes))
            .map_err(|e| Error::format(path, e.line(), e.to_string()))?;
        if v.get("kind").and_then(Value::as_str) != Some(PARAMS_KIND) {
            return Ok(None);
        }
        let p: ParamsFile = serde_json::from_value(v).map_err(|e| Error::format(path, 1, e.to_string()))?;
        if p.format_version > PARAMS_FORMAT_VERSION {
            return Err(Error::format(
                path,
                1,
                format!(
                    "params file of format version {}; this build reads up to {PARAMS_FORMAT_VERSION}",
                    p.format_version
                ),
            ));
        }
        Ok(Some(p))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn newer_versions_and_broken_files_are_named() {
        let newer = br#"{"format_version": 9, "kind": "motion-index/params", "keyframe": {}, "match": {}}"#;
        let e = ParamsFile::from_json(newer, "p.json".as_ref()).unwrap_err().to_string();
        assert!(e.contains("p.json") && e.contains("version 9"), "{e}");
        let e = ParamsFile::from_json(b"{", "p.json".as_ref()).unwrap_err().to_string();
        assert!(e.contains("p.json:1"), "{e}");
        let no_match = br#"{"format_version": 1, "kind": "motion-index/params", "keyframe": {}}"#;
        assert!(ParamsFile::from_json(no_match, "p.json".as_ref()).is_err());
    }

    #[test]
    fn round_trip() {
        let p = ParamsFile::new(serde_json::json!({"a": 1}), serde_json::json!({"b": 2}), Value::Null);
        let s = serde_json::to_vec(&p).unwrap();
        assert_eq!(ParamsFile::from_json(&s, "p".as_ref()).unwrap(), Some(p));
    }
}
