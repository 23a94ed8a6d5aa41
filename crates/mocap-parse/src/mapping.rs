//! Which source joint stands for each of the 16 canonical joints
//! (DESIGN.md, "The motion model"; paper §3, Fig. 1).
//!
//! A canonical joint is mapped onto the source joint whose world
//! orientation is the orientation of the canonical body part: `LHip` → the
//! thigh joint (`LeftUpLeg`, `lfemur`, `UpperLeg_L`), `LKnee` → the shank,
//! `LAnkle` → the foot, `Chest` → the upper spine joint the neck and the
//! clavicles hang from, `LShoulder` → the upper arm (not the clavicle),
//! `LElbow` → the forearm, `LWrist` → the hand, `Root` → the pelvis (never a
//! dummy root above it). Intermediate source joints (spine links, clavicles,
//! hip links) are not mapped; their rotations still count, because the
//! canonical rotations are composed from world orientations
//! (see [`crate::features`]).
//!
//! ## Built-in tables and how one is chosen
//!
//! Names are compared after stripping a namespace prefix up to the last `:`
//! or `|` (`mixamorig:Hips`, `Armature|Hips`), ASCII case-insensitively.
//! Each table gives, per canonical joint, candidate names in priority order;
//! the first candidate present in the skeleton wins. The tables are tried
//! in the order below and the first one that maps all 16 joints is used; its
//! name goes to `meta.skeleton` of the motion:
//!
//! | table | skeletons |
//! |---|---|
//! | `bandai-namco` | Bandai-Namco motion dataset (`UpperLeg_L`, `LowerArm_R`, …, a dummy `joint_Root`) |
//! | `asf` | CMU and HDM05 ASF/AMC (`lfemur`, `ltibia`, `thorax`, `lowerneck`, `lhumerus`, `lradius`, `lwrist`, …) |
//! | `mixamo` | Mixamo (`Spine2` is the chest) |
//! | `cmu-bvh` | CMU BVH conversions and their relatives: Xia, SFU, `m21`, PyMO (`LeftUpLeg`, `LeftArm`, `Spine1`/`Spine`, `Neck`/`Neck1`) |
//! | `hip-knee-ankle` | 3ds-Max-friendly CMU conversion and XBMotionGraph (`LeftHip` is the thigh, `LeftShoulder` the upper arm, `LeftCollar` the clavicle, `Chest3`/`Chest2` the chest) |
//! | `unreal` | Unreal mannequin (`thigh_l`, `calf_l`, `spine_03`, `upperarm_l`, …) |
//!
//! Choices worth knowing:
//! * In `cmu-bvh`, `LeftShoulder` is the clavicle and never the upper arm;
//!   in `hip-knee-ankle` it is the upper arm: the tables are separate so a
//!   name means one body part per table.
//! * A skeleton without a neck joint (PyMO's `Spine → Head`) maps `Neck` to
//!   the `Head` joint as well: the whole neck-and-head motion relative to the
//!   chest then shows on `Neck` (level 3) and `Head` (level 4) is still.
//! * If no table maps all 16 joints, the missing ones are reported, together
//!   with every source joint name, as [`ParseError::Mapping`] (exit 2).
//!
//! ## Mapping files
//!
//! `--mapping map.json` holds `{"Root": "Hips", "LHip": "LeftUpLeg", …}`.
//! Its entries win over the tables; canonical joints it leaves out come from
//! the skeleton's own table if one maps all 16 joints by itself, else from
//! the first table that maps all the joints the file leaves out, else joint
//! by joint from the first table with a candidate present (`mixed`). So a
//! file only needs the joints the tables get wrong or miss. Source names
//! match exactly first, then as above (prefix-stripped, any case). A name
//! that is not a joint of the skeleton is a [`ParseError::Mapping`] too.

use crate::error::ParseError;
use crate::skeleton::Skeleton;
use motion_model::CANON_JOINTS;
use std::collections::BTreeMap;
use std::path::Path;

/// A user's mapping: canonical joint name → source joint name.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Mapping(pub BTreeMap<String, String>);

impl Mapping {
    /// Reads a JSON mapping file (`{"Root": "Hips", …}`); unknown canonical
    /// names and non-string values are errors naming the file.
    pub fn from_file(path: &Path) -> Result<Mapping, ParseError> {
        let text = std::fs::read_to_string(path).map_err(|e| ParseError::io(path, e))?;
        Mapping::from_json(&text).map_err(|(line, msg)| ParseError::syntax(path, line, msg))
    }

    /// Parses the JSON text of a mapping file; errors carry a 1-based line.
    pub fn from_json(text: &str) -> Result<Mapping, (usize, String)> {
        let v: serde_json::Value =
            serde_json::from_str(text).map_err(|e| (e.line().max(1), format!("mapping file is not JSON: {e}")))?;
        let obj = v.as_object().ok_or((1, "mapping file must be a JSON object {\"Root\": \"Hips\", …}".to_string()))?;
        let mut map = BTreeMap::new();
        for (k, v) in obj {
            if motion_model::canon::joint_index(k).is_none() {
                let names: Vec<&str> = CANON_JOINTS.iter().map(|j| j.name).collect();
                return Err((
                    line_of(text, k),
                    format!("unknown canonical joint '{k}' (expected one of {})", names.join(", ")),
                ));
            }
            let s =
                v.as_str().ok_or((line_of(text, k), format!("'{k}' must map to a source joint name (a string)")))?;
            map.insert(k.clone(), s.to_string());
        }
        Ok(Mapping(map))
    }
}

/// 1-based line of the first occurrence of `"key"` in `text` (for messages).
fn line_of(text: &str, key: &str) -> usize {
    let pat = format!("\"{key}\"");
    text.find(&pat).map_or(1, |at| text[..at].matches('\n').count() + 1)
}

/// The result of mapping a skeleton: for each canonical joint (CANON_JOINTS
/// order) the index of its source joint, and the table that supplied it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Resolved {
    /// Built-in table name, `mapping-file`, or `<table>+mapping-file`.
    pub table: String,
    pub source: [usize; 16],
}

impl Resolved {
    /// Source joint names in CANON_JOINTS order.
    pub fn names<'a>(&self, skel: &'a Skeleton) -> Vec<&'a str> {
        self.source.iter().map(|&i| skel.joints[i].name.as_str()).collect()
    }
}

/// One built-in table: per canonical joint (CANON_JOINTS order), candidate
/// names in priority order.
pub struct Table {
    pub name: &'static str,
    pub joints: [&'static [&'static str]; 16],
}

/// The built-in tables in the order they are tried.
pub const TABLES: &[Table] = &[
    Table {
        name: "bandai-namco",
        joints: [
            &["Hips"],
            &["UpperLeg_L"],
            &["UpperLeg_R"],
            &["Chest"],
            &["LowerLeg_L"],
            &["LowerLeg_R"],
            &["Neck"],
            &["UpperArm_L"],
            &["UpperArm_R"],
            &["Foot_L"],
            &["Foot_R"],
            &["Head"],
            &["LowerArm_L"],
            &["LowerArm_R"],
            &["Hand_L"],
            &["Hand_R"],
        ],
    },
    Table {
        name: "asf",
        joints: [
            &["root"],
            &["lfemur"],
            &["rfemur"],
            &["thorax"],
            &["ltibia"],
            &["rtibia"],
            &["lowerneck"],
            &["lhumerus"],
            &["rhumerus"],
            &["lfoot"],
            &["rfoot"],
            &["head"],
            &["lradius"],
            &["rradius"],
            &["lwrist"],
            &["rwrist"],
        ],
    },
    Table {
        name: "mixamo",
        joints: [
            &["Hips"],
            &["LeftUpLeg"],
            &["RightUpLeg"],
            &["Spine2"],
            &["LeftLeg"],
            &["RightLeg"],
            &["Neck"],
            &["LeftArm"],
            &["RightArm"],
            &["LeftFoot"],
            &["RightFoot"],
            &["Head"],
            &["LeftForeArm"],
            &["RightForeArm"],
            &["LeftHand"],
            &["RightHand"],
        ],
    },
    Table {
        name: "cmu-bvh",
        joints: [
            &["Hips"],
            &["LeftUpLeg"],
            &["RightUpLeg"],
            &["Spine1", "Spine"],
            &["LeftLeg"],
            &["RightLeg"],
            &["Neck", "Neck1", "Head"],
            &["LeftArm"],
            &["RightArm"],
            &["LeftFoot"],
            &["RightFoot"],
            &["Head"],
            &["LeftForeArm"],
            &["RightForeArm"],
            &["LeftHand"],
            &["RightHand"],
        ],
    },
    Table {
        name: "hip-knee-ankle",
        joints: [
            &["Hips"],
            &["LeftHip"],
            &["RightHip"],
            &["Chest3", "Chest2", "Chest"],
            &["LeftKnee"],
            &["RightKnee"],
            &["lowerneck", "Neck"],
            &["LeftShoulder"],
            &["RightShoulder"],
            &["LeftAnkle"],
            &["RightAnkle"],
            &["Head"],
            &["LeftElbow"],
            &["RightElbow"],
            &["LeftWrist"],
            &["RightWrist"],
        ],
    },
    Table {
        name: "unreal",
        joints: [
            &["pelvis"],
            &["thigh_l"],
            &["thigh_r"],
            &["spine_03", "spine_02"],
            &["calf_l"],
            &["calf_r"],
            &["neck_01"],
            &["upperarm_l"],
            &["upperarm_r"],
            &["foot_l"],
            &["foot_r"],
            &["head"],
            &["lowerarm_l"],
            &["lowerarm_r"],
            &["hand_l"],
            &["hand_r"],
        ],
    },
];

/// A joint name without its namespace prefix (`mixamorig:Hips` → `Hips`,
/// `Armature|Hips` → `Hips`).
pub fn strip_namespace(name: &str) -> &str {
    match name.rfind([':', '|']) {
        Some(i) => &name[i + 1..],
        None => name,
    }
}

/// Index of the first joint whose prefix-stripped name equals `want`, any
/// ASCII case. End sites never match: they have no rotation of their own.
fn find(skel: &Skeleton, want: &str) -> Option<usize> {
    skel.joints.iter().position(|j| !j.end_site && strip_namespace(&j.name).eq_ignore_ascii_case(want))
}

fn first_candidate(skel: &Skeleton, cands: &[&str]) -> Option<usize> {
    cands.iter().find_map(|c| find(skel, c))
}

/// Maps `skel` onto the canonical joints: the mapping file's entries first,
/// then the built-in tables (see the module docs). `path` names the clip in
/// errors.
pub fn resolve(skel: &Skeleton, user: Option<&Mapping>, path: &Path) -> Result<Resolved, ParseError> {
    let mut source: [Option<usize>; 16] = [None; 16];
    let mut bad_user = Vec::new();
    if let Some(m) = user {
        for (canon, src) in &m.0 {
            let Some(c) = motion_model::canon::joint_index(canon) else {
                bad_user.push(format!("unknown canonical joint '{canon}'"));
                continue;
            };
            let hit = skel.index_of(src).or_else(|| find(skel, strip_namespace(src)));
            match hit {
                Some(i) => source[c] = Some(i),
                None => bad_user.push(format!("{canon} → '{src}' is not a joint of this skeleton")),
            }
        }
    }
    if !bad_user.is_empty() {
        return Err(ParseError::mapping(
            path,
            format!("mapping file: {}; source joints: {}", bad_user.join("; "), joint_list(skel)),
        ));
    }
    let from_user = source.iter().filter(|s| s.is_some()).count();

    // A whole table first, so that one skeleton's names never mix with
    // another's meaning of the same name (LeftShoulder: clavicle or upper arm).
    // The skeleton's own table is found without the user's entries, so that
    // overriding a joint does not switch to a table that differs only there.
    let fill = |s: [Option<usize>; 16], t: &Table| -> Option<[Option<usize>; 16]> {
        let mut s = s;
        for (c, cands) in t.joints.iter().enumerate() {
            if s[c].is_none() {
                s[c] = Some(first_candidate(skel, cands)?);
            }
        }
        Some(s)
    };
    let own = TABLES.iter().find(|t| fill([None; 16], t).is_some());
    let whole = own
        .map(|t| (t.name, fill(source, t).expect("a full table fills any subset")))
        .or_else(|| TABLES.iter().find_map(|t| Some((t.name, fill(source, t)?))));
    let (table, filled) = match whole {
        Some((name, s)) => (name.to_string(), s),
        None => {
            let mut s = source;
            for (c, slot) in s.iter_mut().enumerate() {
                if slot.is_none() {
                    *slot = TABLES.iter().find_map(|t| first_candidate(skel, t.joints[c]));
                }
            }
            ("mixed".to_string(), s)
        }
    };
    let missing: Vec<&str> =
        CANON_JOINTS.iter().zip(filled.iter()).filter(|(_, s)| s.is_none()).map(|(j, _)| j.name).collect();
    if !missing.is_empty() {
        return Err(ParseError::mapping(
            path,
            format!(
                "cannot map the skeleton onto the canonical joints: missing {}; source joints: {}; \
                 give a mapping file (--mapping map.json) such as {{\"{}\": \"<source joint>\"}}",
                missing.join(", "),
                joint_list(skel),
                missing[0]
            ),
        ));
    }
    let table = match (from_user, table.as_str()) {
        (0, _) => table,
        (16, _) => "mapping-file".to_string(),
        (_, t) => format!("{t}+mapping-file"),
    };
    let mut out = [0usize; 16];
    for (o, s) in out.iter_mut().zip(filled.iter()) {
        *o = s.expect("checked above");
    }
    Ok(Resolved { table, source: out })
}

fn joint_list(skel: &Skeleton) -> String {
    skel.joints.iter().filter(|j| !j.end_site).map(|j| j.name.as_str()).collect::<Vec<_>>().join(", ")
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::skeleton::Joint;
    use glam::DVec3;

    /// A skeleton from (name, parent name) pairs; offsets do not matter here.
    pub(crate) fn skel(pairs: &[(&str, Option<&str>)]) -> Skeleton {
        let mut joints: Vec<Joint> = Vec::new();
        for (name, parent) in pairs {
            let parent = parent.map(|p| joints.iter().position(|j| j.name == p).expect("parent first"));
            joints.push(Joint { name: name.to_string(), parent, offset: DVec3::X, end_site: false });
        }
        Skeleton { joints }
    }

    fn names(pairs: &[(&str, Option<&str>)], user: Option<&Mapping>) -> Result<(String, Vec<String>), ParseError> {
        let s = skel(pairs);
        let r = resolve(&s, user, Path::new("clip.bvh"))?;
        Ok((r.table.clone(), r.names(&s).into_iter().map(String::from).collect()))
    }

    const XIA: &[(&str, Option<&str>)] = &[
        ("Hips", None),
        ("LHipJoint", Some("Hips")),
        ("LeftUpLeg", Some("LHipJoint")),
        ("LeftLeg", Some("LeftUpLeg")),
        ("LeftFoot", Some("LeftLeg")),
        ("RHipJoint", Some("Hips")),
        ("RightUpLeg", Some("RHipJoint")),
        ("RightLeg", Some("RightUpLeg")),
        ("RightFoot", Some("RightLeg")),
        ("LowerBack", Some("Hips")),
        ("Spine", Some("LowerBack")),
        ("Spine1", Some("Spine")),
        ("Neck", Some("Spine1")),
        ("Neck1", Some("Neck")),
        ("Head", Some("Neck1")),
        ("LeftShoulder", Some("Spine1")),
        ("LeftArm", Some("LeftShoulder")),
        ("LeftForeArm", Some("LeftArm")),
        ("LeftHand", Some("LeftForeArm")),
        ("RightShoulder", Some("Spine1")),
        ("RightArm", Some("RightShoulder")),
        ("RightForeArm", Some("RightArm")),
        ("RightHand", Some("RightForeArm")),
    ];

    #[test]
    fn cmu_bvh_takes_the_upper_arm_not_the_clavicle() {
        let (t, n) = names(XIA, None).unwrap();
        assert_eq!(t, "cmu-bvh");
        assert_eq!(n[motion_model::canon::joint_index("LShoulder").unwrap()], "LeftArm");
        assert_eq!(n[motion_model::canon::joint_index("LHip").unwrap()], "LeftUpLeg");
        assert_eq!(n[motion_model::canon::joint_index("Chest").unwrap()], "Spine1");
        assert_eq!(n[0], "Hips");
    }

    #[test]
    fn mixamo_prefixes_are_stripped_and_spine2_is_the_chest() {
        let pairs: Vec<(String, Option<String>)> = XIA
            .iter()
            .map(|(n, p)| {
                let n = if *n == "Spine1" { "Spine2" } else { n };
                let p = p.map(|p| if p == "Spine1" { "Spine2" } else { p });
                (format!("mixamorig:{n}"), p.map(|p| format!("mixamorig:{p}")))
            })
            .collect();
        let pairs: Vec<(&str, Option<&str>)> = pairs.iter().map(|(n, p)| (n.as_str(), p.as_deref())).collect();
        let (t, n) = names(&pairs, None).unwrap();
        assert_eq!(t, "mixamo");
        assert_eq!(n[3], "mixamorig:Spine2");
    }

    #[test]
    fn three_ds_max_names_map_shoulder_to_upper_arm() {
        let pairs = [
            ("Hips", None),
            ("LHipJoint", Some("Hips")),
            ("LeftHip", Some("LHipJoint")),
            ("LeftKnee", Some("LeftHip")),
            ("LeftAnkle", Some("LeftKnee")),
            ("RHipJoint", Some("Hips")),
            ("RightHip", Some("RHipJoint")),
            ("RightKnee", Some("RightHip")),
            ("RightAnkle", Some("RightKnee")),
            ("lowerback", Some("Hips")),
            ("Chest", Some("lowerback")),
            ("Chest2", Some("Chest")),
            ("lowerneck", Some("Chest2")),
            ("Neck", Some("lowerneck")),
            ("Head", Some("Neck")),
            ("LeftCollar", Some("Chest2")),
            ("LeftShoulder", Some("LeftCollar")),
            ("LeftElbow", Some("LeftShoulder")),
            ("LeftWrist", Some("LeftElbow")),
            ("RightCollar", Some("Chest2")),
            ("RightShoulder", Some("RightCollar")),
            ("RightElbow", Some("RightShoulder")),
            ("RightWrist", Some("RightElbow")),
        ];
        let (t, n) = names(&pairs, None).unwrap();
        assert_eq!(t, "hip-knee-ankle");
        assert_eq!(n[3], "Chest2");
        assert_eq!(n[6], "lowerneck");
        assert_eq!(n[7], "LeftShoulder");
    }

    #[test]
    fn mapping_file_overrides_and_fills_the_rest() {
        let m = Mapping::from_json(r#"{"Chest": "Spine", "LShoulder": "LeftShoulder"}"#).unwrap();
        let (t, n) = names(XIA, Some(&m)).unwrap();
        assert_eq!(t, "cmu-bvh+mapping-file");
        assert_eq!(n[3], "Spine");
        assert_eq!(n[7], "LeftShoulder");
        assert_eq!(n[8], "RightArm");
    }

    #[test]
    fn unmapped_joints_list_missing_and_source_names() {
        let mut pairs: Vec<(&str, Option<&str>)> = XIA.to_vec();
        pairs.retain(|(n, _)| !n.starts_with("Right"));
        let err = names(&pairs, None).unwrap_err();
        assert_eq!(err.exit_code(), 2);
        let msg = err.to_string();
        assert!(matches!(err, ParseError::Mapping { .. }));
        assert!(msg.starts_with("clip.bvh: "), "{msg}");
        assert!(msg.contains("missing RHip, RKnee, RShoulder, RAnkle, RElbow, RWrist"), "{msg}");
        assert!(msg.contains("source joints: Hips, LHipJoint, LeftUpLeg"), "{msg}");
        // A mapping file that names a joint the skeleton lacks is the same kind of error.
        let m = Mapping::from_json(r#"{"RHip": "NoSuchJoint"}"#).unwrap();
        let err = names(XIA, Some(&m)).unwrap_err();
        assert!(err.to_string().contains("'NoSuchJoint' is not a joint"), "{err}");
    }

    #[test]
    fn bad_mapping_json_names_the_line() {
        let (line, msg) = Mapping::from_json("{\n \"Root\": \"Hips\",\n \"Pelvis\": \"Hips\"\n}").unwrap_err();
        assert_eq!(line, 3);
        assert!(msg.contains("unknown canonical joint 'Pelvis'"), "{msg}");
        assert!(Mapping::from_json("{\"Root\": 3}").is_err());
        assert!(Mapping::from_json("[1]").is_err());
        assert!(Mapping::from_json("{\"Root\": ").is_err());
    }
}
