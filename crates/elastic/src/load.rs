//! Reading a library: `motions.jsonl` + `keyframes.jsonl` → prepared
//! sequences, in the order of `motions.jsonl` (the matrix header's order).

use crate::{prepare, ElasticError, Frames, MatchParams, Seq};
use motion_model::io::{for_each_jsonl, read_first_jsonl};
use motion_model::{clipped, Error, KeyframeRecord, LevelSel, Motion};
use std::collections::BTreeMap;
use std::path::Path;

/// Prepared sequences of a library at one level.
#[derive(Clone, Debug)]
pub struct Library {
    pub ids: Vec<String>,
    pub seqs: Vec<Seq>,
}

/// Reads key-frames by id, keeping each record's line for messages.
pub fn read_keyframes(path: &Path) -> Result<BTreeMap<String, (usize, KeyframeRecord)>, ElasticError> {
    let mut out = BTreeMap::new();
    for_each_jsonl(path, |line, r: KeyframeRecord| {
        if let Some((first, _)) = out.get(&r.id) {
            return Err(format!("key-frames for '{}' again (first on line {first})", clipped(&r.id)));
        }
        out.insert(r.id.clone(), (line, r));
        Ok(())
    })?;
    Ok(out)
}

/// Loads every motion of `motions` with its key-frames from `keyframes`
/// (not needed with [`Frames::All`]). Each motion is prepared as it is read,
/// so the full frames are never all in memory. A malformed line, a
/// repeated id, a motion without key-frames or key-frames without a motion
/// are errors naming the file, the line and the id.
pub fn load_library(
    motions: &Path,
    keyframes: Option<&Path>,
    sel: LevelSel,
    params: &MatchParams,
) -> Result<Library, ElasticError> {
    let kfs = match keyframes {
        Some(p) => Some((p, read_keyframes(p)?)),
        None if params.frames == Frames::Keyframes => {
            return Err(ElasticError::Input("key-frames are needed unless all frames are matched".into()))
        }
        None => None,
    };
    let mut ids = Vec::new();
    let mut seqs = Vec::new();
    let mut checks = motion_model::LibraryCheck::default();
    let mut dim = None;
    for_each_jsonl(motions, |line, m: Motion| {
        checks.check(line, &m)?;
        let m = motion_model::family::select(&m, &params.families)?;
        let seq = prepared(&m, kfs.as_ref(), sel, params)?;
        match dim {
            None => dim = Some(seq.dim()),
            Some(d) if d != seq.dim() => {
                return Err(format!(
                    "motion '{}' has {} {sel} features per frame, the first motion {d}",
                    clipped(&m.id),
                    seq.dim()
                ))
            }
            _ => {}
        }
        ids.push(m.id);
        seqs.push(seq);
        Ok(())
    })?;
    if let Some((kp, map)) = &kfs {
        check_all_used(kp, map, checks.ids(), motions)?;
    }
    if ids.is_empty() {
        return Err(Error::format(motions, 0, "no motions").into());
    }
    Ok(Library { ids, seqs })
}

/// Key-frames by id ([`read_keyframes`]) and the file they came from.
type KeyframeFile<'a> = (&'a Path, BTreeMap<String, (usize, KeyframeRecord)>);

/// Motion `m` prepared with its key-frames from `kfs` (with none: all
/// frames are matched).
fn prepared(m: &Motion, kfs: Option<&KeyframeFile>, sel: LevelSel, params: &MatchParams) -> Result<Seq, String> {
    Ok(match kfs {
        Some((kp, map)) => {
            let Some((kline, kf)) = map.get(&m.id) else {
                return Err(format!("motion '{}' has no key-frames in {}", clipped(&m.id), kp.display()));
            };
            kf.validate(m.frames).map_err(|e| format!("{}:{kline}: {e}", kp.display()))?;
            prepare(m, kf, sel, params)
        }
        None => prepare(m, &empty_record(&m.id), sel, params),
    })
}

/// Refuses key-frames of a motion that `motions` does not hold, naming
/// the earliest such record.
fn check_all_used(
    kp: &Path,
    map: &BTreeMap<String, (usize, KeyframeRecord)>,
    seen: &motion_model::UniqueIds,
    motions: &Path,
) -> Result<(), ElasticError> {
    if let Some((id, (line, _))) = map.iter().filter(|(id, _)| !seen.contains(id)).min_by_key(|(_, (l, _))| *l) {
        return Err(Error::format(
            kp,
            *line,
            format!("key-frames for '{}', which is not in {}", clipped(id), motions.display()),
        )
        .into());
    }
    Ok(())
}

/// Loads a query: the first motion of `motions` with its key-frames from
/// `keyframes` (not needed with [`Frames::All`]), prepared as a library
/// member would be. Returns its id and sequence.
pub fn load_query(
    motions: &Path,
    keyframes: Option<&Path>,
    sel: LevelSel,
    params: &MatchParams,
) -> Result<(String, Seq), ElasticError> {
    let first: Option<Motion> = read_first_jsonl(motions, Motion::validate)?;
    let m = first.ok_or_else(|| Error::format(motions, 0, "no motion"))?;
    let m = motion_model::family::select(&m, &params.families).map_err(|e| Error::format(motions, 1, e))?;
    let kf = match (keyframes, params.frames) {
        (Some(kp), _) => {
            let map = read_keyframes(kp)?;
            let (line, kf) = map
                .get(&m.id)
                .ok_or_else(|| Error::format(kp, 0, format!("no key-frames for the query '{}'", clipped(&m.id))))?;
            kf.validate(m.frames).map_err(|e| Error::format(kp, *line, e))?;
            kf.clone()
        }
        (None, Frames::All) => empty_record(&m.id),
        (None, Frames::Keyframes) => {
            return Err(ElasticError::Input("the query needs key-frames unless all frames are matched".into()))
        }
    };
    let q = prepare(&m, &kf, sel, params);
    Ok((m.id, q))
}

fn empty_record(id: &str) -> KeyframeRecord {
    KeyframeRecord {
        format_version: motion_model::KEYFRAME_FORMAT_VERSION,
        id: id.to_string(),
        method: String::new(),
        keyframes: BTreeMap::new(),
        params: serde_json::Value::Null,
        meta: BTreeMap::new(),
    }
}
