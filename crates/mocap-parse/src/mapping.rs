//! Which source joint stands for each of the 16 canonical joints
//! (docs/formats.md; paper §3, Fig. 1).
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
//! or `|` (`mixamorig:Hips`, `Armature|Hips`) and Rigify's deform prefix
//! `DEF-` (`DEF-thigh.L`), ASCII case-insensitively.
//! Each table gives, per canonical joint, candidate names in priority order;
//! the first candidate present in the skeleton wins. The tables are tried
//! in the order below and the first one that maps all 16 joints is used; its
//! name goes to `meta.skeleton` of the motion:
//!
//! | table | skeletons |
//! |---|---|
//! | `bandai-namco` | Bandai-Namco motion dataset (`UpperLeg_L`, `LowerArm_R`, …, a dummy `joint_Root`) |
//! | `asf` | CMU and HDM05 ASF/AMC (`lfemur`, `ltibia`, `thorax`, `lowerneck`, `lhumerus`, `lradius`, `lwrist`, …) |
//! | `mixamo` | Mixamo (`mixamorig:Hips`, …; `Spine2` is the chest) |
//! | `cmu-bvh` | CMU BVH conversions and their relatives: Xia, SFU, `m21`, PyMO (`LeftUpLeg`, `LeftArm`, `Spine1`/`Spine`, `Neck`/`Neck1`) |
//! | `hip-knee-ankle` | 3ds-Max-friendly CMU conversion and XBMotionGraph (`LeftHip` is the thigh, `LeftShoulder` the upper arm, `LeftCollar` the clavicle, `Chest3`/`Chest2` the chest) |
//! | `unreal` | Unreal mannequin (`thigh_l`, `calf_l`, `spine_03`, `upperarm_l`, …) |
//! | `character-creator` | iClone / Character Creator 3 and 4 (`CC_Base_Hip`, `CC_Base_L_Thigh`, `CC_Base_L_Calf`, `CC_Base_Spine02`, `CC_Base_NeckTwist01`, `CC_Base_L_Upperarm`, …; `CC_Base_BoneRoot` above the hip is a dummy) |
//! | `rigify` | Blender Rigify and its metarig (`thigh.L`, `shin.L`, `foot.L`, `upper_arm.L`, `forearm.L`, `hand.L`; the spine as `spine` … `spine.006`, the hips, chest, upper neck and head being `spine`, `spine.003`, `spine.004` and `spine.006`, or the older `hips`, `chest`, `neck`, `head`) |
//!
//! Choices worth knowing:
//! * In `cmu-bvh`, `LeftShoulder` is the clavicle and never the upper arm;
//!   in `hip-knee-ankle` it is the upper arm: the tables are separate so a
//!   name means one body part per table.
//! * A skeleton without a neck joint (PyMO's `Spine → Head`) maps `Neck` to
//!   the `Head` joint as well: the whole neck-and-head motion relative to the
//!   chest then shows on `Neck` (level 3) and `Head` (level 4) is still.
//! * **A skeleton without hands** (a forearm that ends in an `End Site`, as
//!   Rigify exports often do) maps `LWrist`/`RWrist` onto that end point and
//!   marks them missing ([`Resolved::missing`], `meta.missing` in
//!   `motions.jsonl`) instead of failing. The wrist *position* is then where
//!   the forearm ends, which is where a hand's wrist joint is: the
//!   position-based families (the default ones) describe L5 as for any
//!   skeleton, and the elbow keeps its hinge. The wrist *rotation* is
//!   unknown and taken as zero (the hand in line with the forearm; an end
//!   site has no rotation of its own), so in the rotation family (`--paper`)
//!   L5 is zero in every frame: between two such motions its distance is
//!   0, and between one and a motion with hands it is how far the other's
//!   wrists turn from straight; the full-body distance weighs it by L5's
//!   level weight (0.2 by default, Eq. 7). A forearm whose child is a joint
//!   of an unknown name is not taken for hand-less: that joint may be the
//!   hand, and the mapping error asks for it.
//! * If no table maps all 16 joints, the missing ones are reported, together
//!   with every source joint name, as [`ParseError::Mapping`] (exit 2).
//!
//! ## Mapping files
//!
//! `--mapping map.json` holds either one table, `{"Root": "Hips", "LHip":
//! "LeftUpLeg", …}`, or several named ones for a library that mixes
//! skeletons, `{"robot": {"Root": "base", …}, "puppet": {"Root": "pelvis",
//! …}}`. A table applies to a skeleton when every source joint it names is
//! a joint of that skeleton (exactly, else prefix-stripped in any case as
//! above); of several that apply, the one naming the most joints wins (ties:
//! the first by name). A skeleton no table applies to is mapped by the
//! built-in tables alone, and if they fail too, the error says which joints
//! each table lacked; `mocap-parse` warns about a table that applied to no
//! input (a misspelt joint name). The applying table's entries win over
//! the built-in tables; canonical joints it leaves out come from the
//! skeleton's own table if one maps all 16 joints by itself, else from the
//! first table that maps all the joints the file leaves out, else joint by
//! joint from the first table with a candidate present (`mixed`). So a
//! table only needs the joints the built-in ones get wrong or miss.
//! `meta.skeleton` says what was used: `mapping-file` (a one-table file
//! that names all 16 joints), `mapping-file:robot`, or
//! `cmu-bvh+mapping-file:robot` when a built-in table filled in the rest.

use crate::error::ParseError;
use crate::skeleton::Skeleton;
use motion_model::{clipped, CANON_JOINTS};
use std::collections::BTreeMap;
use std::path::Path;

/// (canonical joint, source joint) index pairs.
type Hits = Vec<(usize, usize)>;

/// One table of a mapping file: canonical joint name → source joint name.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct MappingTable {
    /// `None` for a file that is one plain table.
    pub name: Option<String>,
    pub joints: BTreeMap<String, String>,
}

impl MappingTable {
    /// How `meta.skeleton` names it: `mapping-file` or `mapping-file:NAME`.
    pub fn label(&self) -> String {
        match &self.name {
            None => "mapping-file".into(),
            Some(n) => format!("mapping-file:{}", clipped(n)),
        }
    }

    /// The source joints of `skel` its entries name, by canonical index, or
    /// the names that are not joints of `skel`.
    fn lookup(&self, skel: &Skeleton) -> Result<Hits, Vec<String>> {
        let mut hits = Vec::with_capacity(self.joints.len());
        let mut lacking = Vec::new();
        for (canon, src) in &self.joints {
            let c = motion_model::canon::joint_index(canon).expect("checked when the file was read");
            match skel.index_of(src).or_else(|| find(skel, strip_namespace(src))) {
                Some(i) => hits.push((c, i)),
                None => lacking.push(format!("'{}'", clipped(src))),
            }
        }
        if lacking.is_empty() {
            Ok(hits)
        } else {
            Err(lacking)
        }
    }
}

/// A user's mapping file: one plain table or several named ones (see the
/// module docs), in the order of their names.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Mapping {
    pub tables: Vec<MappingTable>,
}

impl Mapping {
    /// One plain table from (canonical, source) pairs.
    pub fn plain<'a>(pairs: impl IntoIterator<Item = (&'a str, &'a str)>) -> Mapping {
        let joints = pairs.into_iter().map(|(c, s)| (c.to_string(), s.to_string())).collect();
        Mapping { tables: vec![MappingTable { name: None, joints }] }
    }

    /// Reads a JSON mapping file; unknown canonical names, non-string
    /// values and a mix of plain entries and named tables are errors naming
    /// the file and line.
    pub fn from_file(path: &Path) -> Result<Mapping, ParseError> {
        let bytes = crate::error::read_input(path)?;
        let text = String::from_utf8(bytes).map_err(|_| ParseError::invalid(path, "mapping file is not UTF-8"))?;
        Mapping::from_json(&text).map_err(|(line, msg)| ParseError::syntax(path, line, msg))
    }

    /// Parses the JSON text of a mapping file; errors carry a 1-based line.
    pub fn from_json(text: &str) -> Result<Mapping, (usize, String)> {
        let v: serde_json::Value =
            serde_json::from_str(text).map_err(|e| (e.line().max(1), format!("mapping file is not JSON: {e}")))?;
        let obj = v.as_object().ok_or((1, "mapping file must be a JSON object {\"Root\": \"Hips\", …}".to_string()))?;
        if !obj.is_empty() && obj.values().all(|v| v.is_object()) {
            let mut tables = Vec::with_capacity(obj.len());
            for (name, t) in obj {
                let joints = table_entries(text, t.as_object().expect("checked"))?;
                tables.push(MappingTable { name: Some(name.clone()), joints });
            }
            return Ok(Mapping { tables });
        }
        if let Some((k, _)) = obj.iter().find(|(_, v)| v.is_object()) {
            return Err((
                line_of(text, k),
                format!(
                    "'{}' is a named table among plain entries: give either one table or only named tables",
                    clipped(k)
                ),
            ));
        }
        Ok(Mapping { tables: vec![MappingTable { name: None, joints: table_entries(text, obj)? }] })
    }

    /// The file's tables as JSON, in the shape [`Mapping::from_json`] reads.
    pub fn to_value(&self) -> serde_json::Value {
        let table = |t: &MappingTable| serde_json::to_value(&t.joints).expect("strings serialise");
        match self.tables.as_slice() {
            [t] if t.name.is_none() => table(t),
            ts => ts.iter().map(|t| (t.name.clone().unwrap_or_default(), table(t))).collect(),
        }
    }

    /// The table that applies to `skel` and its entries, or, when none
    /// does, what each table lacked (for the message).
    fn choose(&self, skel: &Skeleton) -> Result<(&MappingTable, Hits), Vec<String>> {
        let mut best: Option<(&MappingTable, Hits)> = None;
        let mut why = Vec::new();
        for t in &self.tables {
            match t.lookup(skel) {
                Ok(hits) if best.as_ref().is_none_or(|(_, b)| hits.len() > b.len()) => best = Some((t, hits)),
                Ok(_) => {}
                Err(lacking) => why.push(format!("{} lacks {}", t.label(), lacking.join(", "))),
            }
        }
        best.ok_or(why)
    }
}

/// The entries of one table, canonical names checked.
fn table_entries(
    text: &str,
    obj: &serde_json::Map<String, serde_json::Value>,
) -> Result<BTreeMap<String, String>, (usize, String)> {
    let mut map = BTreeMap::new();
    for (k, v) in obj {
        if motion_model::canon::joint_index(k).is_none() {
            let names: Vec<&str> = CANON_JOINTS.iter().map(|j| j.name).collect();
            return Err((
                line_of(text, k),
                format!("unknown canonical joint '{}' (expected one of {})", clipped(k), names.join(", ")),
            ));
        }
        let s = v.as_str().ok_or_else(|| {
            (line_of(text, k), format!("'{}' must map to a source joint name (a string)", clipped(k)))
        })?;
        map.insert(k.clone(), s.to_string());
    }
    Ok(map)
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
    /// Built-in table name, a mapping file's table (`mapping-file`,
    /// `mapping-file:NAME`) or `<table>+<mapping file's table>`.
    pub table: String,
    pub source: [usize; 16],
    /// Canonical joints (indices) the skeleton lacks and that stand on an
    /// end point instead: the wrists of a skeleton without hands (see the
    /// module docs). Their rotation is zero.
    pub missing: Vec<usize>,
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
    Table {
        name: "character-creator",
        joints: [
            &["CC_Base_Hip"],
            &["CC_Base_L_Thigh"],
            &["CC_Base_R_Thigh"],
            &["CC_Base_Spine02"],
            &["CC_Base_L_Calf"],
            &["CC_Base_R_Calf"],
            &["CC_Base_NeckTwist01", "CC_Base_Head"],
            &["CC_Base_L_Upperarm"],
            &["CC_Base_R_Upperarm"],
            &["CC_Base_L_Foot"],
            &["CC_Base_R_Foot"],
            &["CC_Base_Head"],
            &["CC_Base_L_Forearm"],
            &["CC_Base_R_Forearm"],
            &["CC_Base_L_Hand"],
            &["CC_Base_R_Hand"],
        ],
    },
    Table {
        name: "rigify",
        joints: [
            &["hips", "spine"],
            &["thigh.L"],
            &["thigh.R"],
            &["spine.003", "chest", "spine.002"],
            &["shin.L"],
            &["shin.R"],
            &["spine.004", "neck", "spine.006", "head"],
            &["upper_arm.L"],
            &["upper_arm.R"],
            &["foot.L"],
            &["foot.R"],
            &["spine.006", "head", "spine.005"],
            &["forearm.L"],
            &["forearm.R"],
            &["hand.L"],
            &["hand.R"],
        ],
    },
];

/// A joint name without its namespace prefix and Rigify's deform prefix
/// (`mixamorig:Hips` → `Hips`, `Armature|Hips` → `Hips`, `DEF-thigh.L` →
/// `thigh.L`).
pub fn strip_namespace(name: &str) -> &str {
    let name = match name.rfind([':', '|']) {
        Some(i) => &name[i + 1..],
        None => name,
    };
    name.strip_prefix("DEF-").unwrap_or(name)
}

/// Index of the first joint whose prefix-stripped name equals `want`, any
/// ASCII case. End sites never match: they have no rotation of their own.
fn find(skel: &Skeleton, want: &str) -> Option<usize> {
    skel.joints.iter().position(|j| !j.end_site && strip_namespace(&j.name).eq_ignore_ascii_case(want))
}

fn first_candidate(skel: &Skeleton, cands: &[&str]) -> Option<usize> {
    cands.iter().find_map(|c| find(skel, c))
}

/// (wrist, elbow) canonical indices.
const WRISTS: [(usize, usize); 2] = [(14, 12), (15, 13)];

/// Puts an unmapped wrist on the end site its forearm ends in, when the
/// forearm has no other child: a skeleton without hands (module docs).
fn stand_in_wrists(skel: &Skeleton, s: &mut [Option<usize>; 16]) {
    for (w, e) in WRISTS {
        if let (None, Some(elbow)) = (s[w], s[e]) {
            let mut kids = skel.children(elbow);
            if let (Some(k), None) = (kids.next(), kids.next()) {
                if skel.joints[k].end_site {
                    s[w] = Some(k);
                }
            }
        }
    }
}

/// Maps `skel` onto the canonical joints: the mapping file's table that
/// applies first, then the built-in tables (see the module docs). `path`
/// names the clip in errors.
pub fn resolve(skel: &Skeleton, user: Option<&Mapping>, path: &Path) -> Result<Resolved, ParseError> {
    let mut source: [Option<usize>; 16] = [None; 16];
    let (chosen, not_applied) = match user.map(|m| m.choose(skel)) {
        None => (None, Vec::new()),
        Some(Ok((t, hits))) => {
            for (c, i) in hits {
                source[c] = Some(i);
            }
            (Some(t), Vec::new())
        }
        Some(Err(why)) => (None, why),
    };
    let from_user = source.iter().filter(|s| s.is_some()).count();
    let (table, filled) = fill_from_tables(skel, source);
    let missing: Vec<&str> =
        CANON_JOINTS.iter().zip(filled.iter()).filter(|(_, s)| s.is_none()).map(|(j, _)| j.name).collect();
    if !missing.is_empty() {
        return Err(unmappable(skel, path, &missing, &not_applied));
    }
    let table = match (chosen, from_user) {
        (Some(t), 16) => t.label(),
        (Some(t), _) => format!("{table}+{}", t.label()),
        (None, _) => table,
    };
    let source: [usize; 16] = std::array::from_fn(|c| filled[c].expect("checked above"));
    let missing = (0..16).filter(|&c| skel.joints[source[c]].end_site).collect();
    Ok(Resolved { table, source, missing })
}

/// The canonical joints the user's entries (`source`) leave open, filled
/// from the built-in tables: the name of the table used (`"mixed"` when no
/// one table fills them all) and every joint's source, `None` where none
/// is found.
fn fill_from_tables(skel: &Skeleton, source: [Option<usize>; 16]) -> (String, [Option<usize>; 16]) {
    // A whole table first, so that one skeleton's names never mix with
    // another's meaning of the same name (LeftShoulder: clavicle or upper arm).
    // The skeleton's own table is found without the user's entries, so that
    // overriding a joint does not switch to a table that differs only there.
    let fill = |s: [Option<usize>; 16], t: &Table| -> Option<[Option<usize>; 16]> {
        let mut s = s;
        for (c, cands) in t.joints.iter().enumerate() {
            if s[c].is_none() {
                s[c] = first_candidate(skel, cands);
            }
        }
        stand_in_wrists(skel, &mut s);
        s.iter().all(Option::is_some).then_some(s)
    };
    let own = TABLES.iter().find(|t| fill([None; 16], t).is_some());
    let whole = own
        .map(|t| (t.name, fill(source, t).expect("a full table fills any subset")))
        .or_else(|| TABLES.iter().find_map(|t| Some((t.name, fill(source, t)?))));
    if let Some((name, s)) = whole {
        return (name.to_string(), s);
    }
    let mut s = source;
    for (c, slot) in s.iter_mut().enumerate() {
        if slot.is_none() {
            *slot = TABLES.iter().find_map(|t| first_candidate(skel, t.joints[c]));
        }
    }
    stand_in_wrists(skel, &mut s);
    ("mixed".to_string(), s)
}

/// The error of a skeleton whose `missing` canonical joints no table
/// finds, naming the source joints and how to map them.
fn unmappable(skel: &Skeleton, path: &Path, missing: &[&str], not_applied: &[String]) -> ParseError {
    let tables = if not_applied.is_empty() {
        String::new()
    } else {
        format!("; no table of the mapping file applies ({})", not_applied.join("; "))
    };
    ParseError::mapping(
        path,
        format!(
            "cannot map the skeleton onto the canonical joints: missing {}; source joints: {}{tables}; \
             give a mapping file (--mapping map.json) such as {{\"{}\": \"<source joint>\"}}",
            missing.join(", "),
            joint_list(skel),
            missing[0]
        ),
    )
}

/// The skeleton's joint names for a message: all of a real skeleton's, the
/// first 100 of a larger one.
fn joint_list(skel: &Skeleton) -> String {
    const SHOWN: usize = 100;
    let names: Vec<_> = skel.joints.iter().filter(|j| !j.end_site).map(|j| clipped(&j.name)).collect();
    let mut s = names[..names.len().min(SHOWN)].join(", ");
    if names.len() > SHOWN {
        s.push_str(&format!(", … ({} in all)", names.len()));
    }
    s
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::skeleton::Joint;
    use glam::DVec3;
    use motion_model::ExitCode;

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
        // A table naming a joint the skeleton lacks does not apply to it: the
        // built-in tables map a skeleton they know, and where they cannot,
        // the error says what the table lacked.
        let m = Mapping::from_json(r#"{"RHip": "NoSuchJoint"}"#).unwrap();
        assert_eq!(names(XIA, Some(&m)).unwrap().0, "cmu-bvh");
        let err = names(&pairs, Some(&m)).unwrap_err().to_string();
        assert!(err.contains("no table of the mapping file applies (mapping-file lacks 'NoSuchJoint')"), "{err}");
    }

    /// A hand-made skeleton from `(name, parent)` pairs where the last joint
    /// of every chain gets an end site (as BVH writes them).
    fn with_end_sites(pairs: &[(&str, Option<&str>)]) -> Skeleton {
        let mut s = skel(pairs);
        let leaves: Vec<usize> = (0..s.joints.len()).filter(|&j| s.children(j).next().is_none()).collect();
        for j in leaves {
            let name = format!("{}_End", s.joints[j].name);
            s.joints.push(Joint { name, parent: Some(j), offset: DVec3::Y, end_site: true });
        }
        s
    }

    const CC: &[(&str, Option<&str>)] = &[
        ("CC_Base_BoneRoot", None),
        ("CC_Base_Hip", Some("CC_Base_BoneRoot")),
        ("CC_Base_Pelvis", Some("CC_Base_Hip")),
        ("CC_Base_L_Thigh", Some("CC_Base_Pelvis")),
        ("CC_Base_L_Calf", Some("CC_Base_L_Thigh")),
        ("CC_Base_L_Foot", Some("CC_Base_L_Calf")),
        ("CC_Base_R_Thigh", Some("CC_Base_Pelvis")),
        ("CC_Base_R_Calf", Some("CC_Base_R_Thigh")),
        ("CC_Base_R_Foot", Some("CC_Base_R_Calf")),
        ("CC_Base_Waist", Some("CC_Base_Hip")),
        ("CC_Base_Spine01", Some("CC_Base_Waist")),
        ("CC_Base_Spine02", Some("CC_Base_Spine01")),
        ("CC_Base_NeckTwist01", Some("CC_Base_Spine02")),
        ("CC_Base_NeckTwist02", Some("CC_Base_NeckTwist01")),
        ("CC_Base_Head", Some("CC_Base_NeckTwist02")),
        ("CC_Base_L_Clavicle", Some("CC_Base_Spine02")),
        ("CC_Base_L_Upperarm", Some("CC_Base_L_Clavicle")),
        ("CC_Base_L_Forearm", Some("CC_Base_L_Upperarm")),
        ("CC_Base_L_Hand", Some("CC_Base_L_Forearm")),
        ("CC_Base_R_Clavicle", Some("CC_Base_Spine02")),
        ("CC_Base_R_Upperarm", Some("CC_Base_R_Clavicle")),
        ("CC_Base_R_Forearm", Some("CC_Base_R_Upperarm")),
        ("CC_Base_R_Hand", Some("CC_Base_R_Forearm")),
    ];

    /// Rigify's deform bones, without hands.
    const RIGIFY: &[(&str, Option<&str>)] = &[
        ("DEF-spine", None),
        ("DEF-thigh.L", Some("DEF-spine")),
        ("DEF-shin.L", Some("DEF-thigh.L")),
        ("DEF-foot.L", Some("DEF-shin.L")),
        ("DEF-thigh.R", Some("DEF-spine")),
        ("DEF-shin.R", Some("DEF-thigh.R")),
        ("DEF-foot.R", Some("DEF-shin.R")),
        ("DEF-spine.001", Some("DEF-spine")),
        ("DEF-spine.002", Some("DEF-spine.001")),
        ("DEF-spine.003", Some("DEF-spine.002")),
        ("DEF-spine.004", Some("DEF-spine.003")),
        ("DEF-spine.005", Some("DEF-spine.004")),
        ("DEF-spine.006", Some("DEF-spine.005")),
        ("DEF-shoulder.L", Some("DEF-spine.003")),
        ("DEF-upper_arm.L", Some("DEF-shoulder.L")),
        ("DEF-forearm.L", Some("DEF-upper_arm.L")),
        ("DEF-shoulder.R", Some("DEF-spine.003")),
        ("DEF-upper_arm.R", Some("DEF-shoulder.R")),
        ("DEF-forearm.R", Some("DEF-upper_arm.R")),
    ];

    fn resolved(s: &Skeleton, user: Option<&Mapping>) -> (String, Vec<String>, Vec<usize>) {
        let r = resolve(s, user, Path::new("clip.bvh")).unwrap();
        (r.table.clone(), r.names(s).into_iter().map(String::from).collect(), r.missing)
    }

    #[test]
    fn character_creator_and_rigify_have_tables() {
        let (t, n, missing) = resolved(&with_end_sites(CC), None);
        assert_eq!(t, "character-creator");
        assert_eq!(
            (n[0].as_str(), n[3].as_str(), n[6].as_str(), n[14].as_str()),
            ("CC_Base_Hip", "CC_Base_Spine02", "CC_Base_NeckTwist01", "CC_Base_L_Hand")
        );
        assert!(missing.is_empty());
        // Rigify without hands: the wrists stand on the forearms' end
        // points and are marked missing.
        let (t, n, missing) = resolved(&with_end_sites(RIGIFY), None);
        assert_eq!(t, "rigify");
        assert_eq!(
            (n[0].as_str(), n[3].as_str(), n[6].as_str(), n[11].as_str()),
            ("DEF-spine", "DEF-spine.003", "DEF-spine.004", "DEF-spine.006")
        );
        assert_eq!(
            (n[12].as_str(), n[14].as_str(), n[15].as_str()),
            ("DEF-forearm.L", "DEF-forearm.L_End", "DEF-forearm.R_End")
        );
        assert_eq!(missing, [14, 15]);
    }

    #[test]
    fn a_forearm_with_an_unknown_child_is_not_taken_for_handless() {
        let mut pairs = RIGIFY.to_vec();
        pairs.push(("palm.L", Some("DEF-forearm.L")));
        let err = resolve(&with_end_sites(&pairs), None, Path::new("clip.bvh")).unwrap_err().to_string();
        assert!(err.contains("missing LWrist;"), "{err}");
    }

    #[test]
    fn named_tables_are_chosen_by_joint_names() {
        let m = Mapping::from_json(
            r#"{"xia": {"Chest": "Spine", "LShoulder": "LeftShoulder"},
                "broad": {"Chest": "Spine"},
                "cc": {"Neck": "CC_Base_NeckTwist02"}}"#,
        )
        .unwrap();
        assert_eq!(m.tables.iter().map(|t| t.name.as_deref().unwrap()).collect::<Vec<_>>(), ["broad", "cc", "xia"]);
        // Both "broad" and "xia" apply to Xia's skeleton; "xia" names more joints.
        let (t, n) = names(XIA, Some(&m)).unwrap();
        assert_eq!(t, "cmu-bvh+mapping-file:xia");
        assert_eq!((n[3].as_str(), n[7].as_str()), ("Spine", "LeftShoulder"));
        let (t, n, _) = resolved(&with_end_sites(CC), Some(&m));
        assert_eq!(t, "character-creator+mapping-file:cc");
        assert_eq!(n[6], "CC_Base_NeckTwist02");
        // A table that maps all 16 joints by itself is named alone.
        let all: Vec<(&str, &str)> = motion_model::CANON_JOINTS.iter().map(|j| j.name).zip(XIA_NAMES).collect();
        let full = Mapping::plain(all);
        assert_eq!(names(XIA, Some(&full)).unwrap().0, "mapping-file");
        // What meta.parse records reads back as the same mapping.
        assert_eq!(Mapping::from_json(&m.to_value().to_string()).unwrap(), m);
        assert_eq!(Mapping::from_json(&full.to_value().to_string()).unwrap(), full);
        // Plain entries and named tables do not mix.
        let (line, msg) = Mapping::from_json("{\"Root\": \"Hips\",\n \"x\": {\"Chest\": \"Spine\"}}").unwrap_err();
        assert_eq!(line, 2);
        assert!(msg.contains("'x' is a named table among plain entries"), "{msg}");
    }

    /// XIA's cmu-bvh mapping, in CANON_JOINTS order.
    const XIA_NAMES: [&str; 16] = [
        "Hips",
        "LeftUpLeg",
        "RightUpLeg",
        "Spine1",
        "LeftLeg",
        "RightLeg",
        "Neck",
        "LeftArm",
        "RightArm",
        "LeftFoot",
        "RightFoot",
        "Head",
        "LeftForeArm",
        "RightForeArm",
        "LeftHand",
        "RightHand",
    ];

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
