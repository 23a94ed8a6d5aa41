//! The records of `motions.jsonl` and `keyframes.jsonl` (docs/formats.md). Extra fields in the files are always allowed: unknown keys are
//! ignored on reading, and each record has a free-form `meta` map for
//! stage-specific facts.

use crate::canon::{Level, LevelSel};
use crate::error::clipped;
use crate::family::FeatureSpec;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::BTreeMap;

/// The `motions.jsonl` format this crate writes: 2 added `format_version`
/// and `feature_spec` (docs/formats.md).
pub const MOTION_FORMAT_VERSION: u32 = 2;

/// The `keyframes.jsonl` format this crate writes: 2 added
/// `format_version` (docs/formats.md).
pub const KEYFRAME_FORMAT_VERSION: u32 = 2;

fn version_1() -> u32 {
    1
}

/// Reads a record's `format_version`, refusing one newer than `MAX`: the
/// JSON Lines readers of [`crate::io`] turn the refusal into an error
/// naming the file and the line.
fn version_at_most<'de, const MAX: u32, D: serde::Deserializer<'de>>(d: D) -> Result<u32, D::Error> {
    let v = u32::deserialize(d)?;
    if v > MAX {
        return Err(serde::de::Error::custom(format!("format_version {v} is newer than this build reads ({MAX})")));
    }
    Ok(v)
}

/// The frame rates a motion may have, in frames per second: from one frame
/// every 1000 s to 100 000 frames a second. Outside them a rate is a broken
/// header (`Frame Time: 1e-308`), not a recording, and it would turn
/// velocities into nonsense or overflow; every stage refuses it.
pub const FPS_RANGE: std::ops::RangeInclusive<f64> = 1e-3..=1e5;

/// The largest magnitude a feature value may have. mocap-parse's features
/// are angles in radians, velocities in body sizes per second and turning
/// rates in rad/s: the real data sets stay below 200. The matchers compute
/// in f32 and sum squares along paths; a bound of 10⁶ keeps every such sum
/// finite (and leaves room for other programs' features).
pub const FEATURE_LIMIT: f64 = 1e6;

/// One motion: the hierarchical description of paper §3 reduced to per-frame
/// feature vectors per level (see `mocap-parse` for the feature families).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Motion {
    /// 1 for records written before the field existed.
    #[serde(default = "version_1")]
    pub format_version: u32,
    /// The input file's name, e.g. `dataset-1_walk_normal_001.bvh`.
    pub id: String,
    /// Content label, when labels were given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
    pub fps: f64,
    pub frames: usize,
    /// `L1`…`L5` → `frames` rows of feature vectors.
    pub features: BTreeMap<Level, Vec<Vec<f64>>>,
    /// Path of the source file as given to mocap-parse, so later stages can
    /// go back to the skeleton (FK pictures, re-parsing a query).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
    /// Which feature families the level rows hold, in column order; `None`
    /// (version 1) means the paper's rotation family alone.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub feature_spec: Option<FeatureSpec>,
    /// Stage-specific extras (body size, up axis, skeleton, …).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub meta: BTreeMap<String, Value>,
}

impl Default for Motion {
    /// An empty motion of the current format (no frames: it does not
    /// validate until features are filled in).
    fn default() -> Self {
        Motion {
            format_version: MOTION_FORMAT_VERSION,
            id: String::new(),
            label: None,
            fps: 0.0,
            frames: 0,
            features: BTreeMap::new(),
            source: None,
            feature_spec: None,
            meta: BTreeMap::new(),
        }
    }
}

impl Motion {
    /// What the feature rows hold (the legacy rotation family for a record
    /// without a spec).
    pub fn spec(&self) -> FeatureSpec {
        self.feature_spec.clone().unwrap_or_else(|| FeatureSpec::legacy(self))
    }

    /// The feature rows of one level (empty if the level is missing; a
    /// validated motion has all five).
    pub fn level(&self, level: Level) -> &[Vec<f64>] {
        self.features.get(&level).map(Vec::as_slice).unwrap_or(&[])
    }

    /// Feature dimension of a level (0 when it has no frames).
    pub fn dims(&self, level: Level) -> usize {
        self.level(level).first().map_or(0, Vec::len)
    }

    /// Checks the invariants every stage relies on: an id, all five levels present,
    /// `frames ≥ 1` rows each, one dimension per level, finite values of at
    /// most [`FEATURE_LIMIT`], a frame rate in [`FPS_RANGE`]. Returns a
    /// message fit for a file:line error.
    pub fn validate(&self) -> Result<(), String> {
        let id = clipped(&self.id);
        // Results, matrices and key-frames name a motion by its id alone.
        if id.is_empty() {
            return Err("a motion's id is empty: every motion needs one (its file's name)".into());
        }
        if self.format_version > MOTION_FORMAT_VERSION {
            return Err(format!(
                "motion '{}' is of format version {}; this build reads up to {MOTION_FORMAT_VERSION}",
                id, self.format_version
            ));
        }
        if !FPS_RANGE.contains(&self.fps) {
            return Err(format!(
                "motion '{}': fps {:e} is outside {} … {}",
                id,
                self.fps,
                FPS_RANGE.start(),
                FPS_RANGE.end()
            ));
        }
        if self.frames == 0 {
            return Err(format!("motion '{id}' has no frames"));
        }
        for level in Level::ALL {
            let rows = self.features.get(&level).ok_or_else(|| format!("motion '{id}' has no {level} features"))?;
            if rows.len() != self.frames {
                return Err(format!("motion '{}': {level} has {} rows but frames = {}", id, rows.len(), self.frames));
            }
            let dim = rows[0].len();
            if let Some(spec) = &self.feature_spec {
                let want = spec.widths()[level.index()];
                if dim != want {
                    return Err(format!(
                        "motion '{}': {level} rows have {dim} values, its feature_spec ({spec}) says {want}",
                        id
                    ));
                }
            }
            for (f, row) in rows.iter().enumerate() {
                if row.len() != dim {
                    return Err(format!(
                        "motion '{}': {level} frame {f} has {} values, frame 0 has {dim}",
                        id,
                        row.len()
                    ));
                }
                if let Some(v) = row.iter().find(|v| v.is_nan() || v.abs() > FEATURE_LIMIT) {
                    return Err(format!(
                        "motion '{}': {level} frame {f} holds {v:e} (features must be finite, at most {FEATURE_LIMIT:e} in size)",
                        id
                    ));
                }
            }
        }
        Ok(())
    }
}

/// One line of `keyframes.jsonl`: key-frame indices per level and for the
/// full body, 0-based and strictly increasing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KeyframeRecord {
    /// 1 for records written before the field existed; a newer version
    /// than [`KEYFRAME_FORMAT_VERSION`] is refused on reading.
    #[serde(default = "version_1", deserialize_with = "version_at_most::<KEYFRAME_FORMAT_VERSION, _>")]
    pub format_version: u32,
    pub id: String,
    /// `ace` or `ce`.
    pub method: String,
    /// `L1`…`L5` and `body` → key-frame indices.
    pub keyframes: BTreeMap<LevelSel, Vec<usize>>,
    /// The parameters that produced these key-frames, so a query can be
    /// processed exactly as the library was.
    #[serde(default, skip_serializing_if = "Value::is_null")]
    pub params: Value,
    /// Stage-specific extras (e.g. reconstruction error per level).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub meta: BTreeMap<String, Value>,
}

impl KeyframeRecord {
    /// Key-frames of one level or of the body (empty if missing).
    pub fn get(&self, sel: LevelSel) -> &[usize] {
        self.keyframes.get(&sel).map(Vec::as_slice).unwrap_or(&[])
    }

    /// Checks that every level and `body` is present with strictly increasing
    /// indices below `frames`.
    pub fn validate(&self, frames: usize) -> Result<(), String> {
        let id = clipped(&self.id);
        for sel in LevelSel::ALL {
            let kf = self.keyframes.get(&sel).ok_or_else(|| format!("key-frames of '{id}' lack {sel}"))?;
            if kf.is_empty() {
                return Err(format!("key-frames of '{id}' for {sel} are empty"));
            }
            if kf.windows(2).any(|w| w[0] >= w[1]) {
                return Err(format!("key-frames of '{id}' for {sel} do not strictly increase"));
            }
            if let Some(&last) = kf.last() {
                if last >= frames {
                    return Err(format!("key-frame {last} of '{id}' for {sel} is past its {frames} frames"));
                }
            }
        }
        Ok(())
    }
}

/// Checks, motion by motion, that a library names each motion once:
/// every stage finds motions by id, so a repeated one would hide a motion
/// (or count it twice) without a word.
#[derive(Debug, Default)]
pub struct UniqueIds {
    lines: std::collections::HashMap<String, usize>,
}

impl UniqueIds {
    /// Motion `id`, read on line `line`: an error naming the line it was
    /// first read on if it was read before.
    pub fn check(&mut self, id: &str, line: usize) -> Result<(), String> {
        match self.lines.entry(id.to_string()) {
            std::collections::hash_map::Entry::Occupied(first) => {
                Err(format!("motion '{}' appears twice (first on line {})", clipped(id), first.get()))
            }
            std::collections::hash_map::Entry::Vacant(slot) => {
                slot.insert(line);
                Ok(())
            }
        }
    }

    /// Whether motion `id` was read.
    pub fn contains(&self, id: &str) -> bool {
        self.lines.contains_key(id)
    }
}

/// What a stage reading a whole library checks of each motion, in this
/// order: valid ([`Motion::validate`]), of the first motion's feature spec
/// (a library must be parsed with one set of feature options), its id not
/// read before ([`UniqueIds`]).
#[derive(Debug, Default)]
pub struct LibraryCheck {
    ids: UniqueIds,
    spec: crate::family::SpecGuard,
    count: usize,
}

impl LibraryCheck {
    /// Motion `m`, read on line `line`: a message fit for a file:line
    /// error when it fails a check.
    pub fn check(&mut self, line: usize, m: &Motion) -> Result<(), String> {
        m.validate()?;
        self.spec.check(m)?;
        self.ids.check(&m.id, line)?;
        self.count += 1;
        Ok(())
    }

    /// How many motions passed.
    pub fn count(&self) -> usize {
        self.count
    }

    /// The ids read so far.
    pub fn ids(&self) -> &UniqueIds {
        &self.ids
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_repeated_id_names_the_line_it_was_first_read_on() {
        let mut ids = UniqueIds::default();
        assert!(ids.check("a", 1).is_ok() && ids.check("b", 2).is_ok());
        assert_eq!(ids.check("a", 5).unwrap_err(), "motion 'a' appears twice (first on line 1)");
    }

    use super::*;
    use crate::ExitCode;

    fn motion(frames: usize) -> Motion {
        let mut features = BTreeMap::new();
        for l in Level::ALL {
            features.insert(l, vec![vec![0.5, l.number() as f64]; frames]);
        }
        Motion {
            id: "m.bvh".into(),
            label: Some("walk".into()),
            fps: 30.0,
            frames,
            features,
            source: None,
            meta: BTreeMap::new(),
            ..Default::default()
        }
    }

    #[test]
    fn motion_json_has_the_design_shape() {
        let m = motion(2);
        let v: Value = serde_json::to_value(&m).unwrap();
        assert_eq!(v["id"], "m.bvh");
        assert_eq!(v["label"], "walk");
        assert_eq!(v["frames"], 2);
        assert_eq!(v["features"]["L3"][1][1], 3.0);
        let back: Motion = serde_json::from_value(v).unwrap();
        assert_eq!(back, m);
    }

    #[test]
    fn validate_catches_what_stages_rely_on() {
        assert!(motion(3).validate().is_ok());
        let mut m = motion(3);
        m.features.get_mut(&Level::L2).unwrap().pop();
        assert!(m.validate().unwrap_err().contains("L2 has 2 rows"));
        let mut m = motion(3);
        m.features.get_mut(&Level::L4).unwrap()[1][0] = f64::NAN;
        assert!(m.validate().unwrap_err().contains("frame 1"));
        let mut m = motion(3);
        m.features.remove(&Level::L5);
        assert!(m.validate().is_err());
        let mut m = motion(3);
        m.id.clear();
        assert!(m.validate().unwrap_err().contains("id is empty"));
        // Finite but absurd: a value the f32 matchers would overflow on, a
        // frame rate from a broken header.
        let mut m = motion(3);
        m.features.get_mut(&Level::L1).unwrap()[2][1] = 1e30;
        assert!(m.validate().unwrap_err().contains("L1 frame 2 holds 1e30"));
        for fps in [0.0, -30.0, 1e308, f64::NAN, 1e-4] {
            let m = Motion { fps, ..motion(3) };
            assert!(m.validate().unwrap_err().contains("fps"), "{fps}");
        }
        assert!(Motion { fps: 0.5, ..motion(3) }.validate().is_ok());
    }

    #[test]
    fn keyframes_round_trip_and_validate() {
        let mut keyframes = BTreeMap::new();
        for sel in LevelSel::ALL {
            keyframes.insert(sel, vec![0, 4, 7]);
        }
        let r = KeyframeRecord {
            format_version: KEYFRAME_FORMAT_VERSION,
            id: "m".into(),
            method: "ace".into(),
            keyframes,
            params: Value::Null,
            meta: BTreeMap::new(),
        };
        let s = serde_json::to_string(&r).unwrap();
        assert!(s.contains(r#""body":[0,4,7]"#), "{s}");
        assert!(s.contains(r#""L1":[0,4,7]"#), "{s}");
        let back: KeyframeRecord = serde_json::from_str(&s).unwrap();
        assert_eq!(back, r);
        assert!(r.validate(8).is_ok());
        assert!(r.validate(7).is_err());
        let mut bad = r.clone();
        bad.keyframes.insert(LevelSel::Body, vec![0, 3, 3]);
        assert!(bad.validate(8).is_err());
        assert!(s.starts_with(r#"{"format_version":2,"#), "{s}");
    }

    #[test]
    fn keyframe_records_of_a_newer_format_are_refused_naming_file_and_line() {
        let v1 = r#"{"id":"a","method":"ace","keyframes":{}}"#;
        let newer = r#"{"format_version":3,"id":"b","method":"ace","keyframes":{}}"#;
        let text = format!("{v1}\n{newer}\n");
        let mut read = Vec::new();
        let e =
            crate::io::for_each_jsonl_in(text.as_bytes(), std::path::Path::new("k.jsonl"), |_, r: KeyframeRecord| {
                read.push(r.format_version);
                Ok(())
            })
            .unwrap_err();
        assert_eq!(read, [1], "a record without the field is version 1");
        let msg = e.to_string();
        assert!(msg.starts_with("k.jsonl:2: format_version 3 is newer than this build reads (2)"), "{msg}");
        assert_eq!(e.exit_code(), 2);
    }
}
