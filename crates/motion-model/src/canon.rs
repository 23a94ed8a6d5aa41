//! The paper's canonical 16-joint hierarchy in five levels (§3, Fig. 1;
//! docs/formats.md, "The canonical skeleton"). Every source skeleton is mapped onto it by
//! `mocap-parse`.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// A level of the joint hierarchy. Level 1 is the root (pelvis motion);
/// level 5 the hands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Level {
    L1,
    L2,
    L3,
    L4,
    L5,
}

impl Level {
    pub const ALL: [Level; 5] = [Level::L1, Level::L2, Level::L3, Level::L4, Level::L5];

    /// 0-based index (L1 → 0).
    pub fn index(self) -> usize {
        self as usize
    }
    /// 1-based number as in the paper (L1 → 1).
    pub fn number(self) -> usize {
        self as usize + 1
    }
    pub fn from_number(n: usize) -> Option<Level> {
        Level::ALL.get(n.checked_sub(1)?).copied()
    }
    pub fn name(self) -> &'static str {
        ["L1", "L2", "L3", "L4", "L5"][self.index()]
    }
    /// The canonical joints of this level, in table order.
    pub fn joints(self) -> impl Iterator<Item = &'static CanonJoint> {
        CANON_JOINTS.iter().filter(move |j| j.level == self)
    }
}

impl fmt::Display for Level {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Level {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "L1" | "l1" | "1" => Ok(Level::L1),
            "L2" | "l2" | "2" => Ok(Level::L2),
            "L3" | "l3" | "3" => Ok(Level::L3),
            "L4" | "l4" | "4" => Ok(Level::L4),
            "L5" | "l5" | "5" => Ok(Level::L5),
            _ => Err(format!("unknown level '{}' (expected L1, L2, L3, L4, L5)", crate::error::clipped(s))),
        }
    }
}

/// What a distance or a key-frame set is computed on: one level, or the full
/// body (all levels, weighted).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum LevelSel {
    Level(Level),
    Body,
}

impl LevelSel {
    pub const ALL: [LevelSel; 6] = [
        LevelSel::Level(Level::L1),
        LevelSel::Level(Level::L2),
        LevelSel::Level(Level::L3),
        LevelSel::Level(Level::L4),
        LevelSel::Level(Level::L5),
        LevelSel::Body,
    ];
    pub fn name(self) -> &'static str {
        match self {
            LevelSel::Level(l) => l.name(),
            LevelSel::Body => "body",
        }
    }
}

impl fmt::Display for LevelSel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for LevelSel {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if s.eq_ignore_ascii_case("body") {
            return Ok(LevelSel::Body);
        }
        s.parse::<Level>()
            .map(LevelSel::Level)
            .map_err(|_| format!("unknown level '{}' (expected L1, L2, L3, L4, L5 or body)", crate::error::clipped(s)))
    }
}

impl Serialize for LevelSel {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for LevelSel {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

/// One canonical joint: its name, its canonical parent (None for Root) and
/// its level.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CanonJoint {
    pub name: &'static str,
    pub parent: Option<&'static str>,
    pub level: Level,
}

const fn cj(name: &'static str, parent: Option<&'static str>, level: Level) -> CanonJoint {
    CanonJoint { name, parent, level }
}

/// The 16 canonical joints, level by level (docs/formats.md). The rotation
/// of a joint is that of its body part relative to its parent's body part.
pub const CANON_JOINTS: [CanonJoint; 16] = [
    cj("Root", None, Level::L1),
    cj("LHip", Some("Root"), Level::L2),
    cj("RHip", Some("Root"), Level::L2),
    cj("Chest", Some("Root"), Level::L2),
    cj("LKnee", Some("LHip"), Level::L3),
    cj("RKnee", Some("RHip"), Level::L3),
    cj("Neck", Some("Chest"), Level::L3),
    cj("LShoulder", Some("Chest"), Level::L3),
    cj("RShoulder", Some("Chest"), Level::L3),
    cj("LAnkle", Some("LKnee"), Level::L4),
    cj("RAnkle", Some("RKnee"), Level::L4),
    cj("Head", Some("Neck"), Level::L4),
    cj("LElbow", Some("LShoulder"), Level::L4),
    cj("RElbow", Some("RShoulder"), Level::L4),
    cj("LWrist", Some("LElbow"), Level::L5),
    cj("RWrist", Some("RElbow"), Level::L5),
];

/// Index of a canonical joint by name.
pub fn joint_index(name: &str) -> Option<usize> {
    CANON_JOINTS.iter().position(|j| j.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_hold_the_design_table() {
        let counts: Vec<usize> = Level::ALL.iter().map(|l| l.joints().count()).collect();
        assert_eq!(counts, vec![1, 3, 5, 5, 2]);
        for j in &CANON_JOINTS {
            if let Some(p) = j.parent {
                let p = &CANON_JOINTS[joint_index(p).unwrap()];
                assert_eq!(p.level.number() + 1, j.level.number(), "{}", j.name);
            }
        }
    }

    #[test]
    fn level_names_round_trip() {
        for sel in LevelSel::ALL {
            assert_eq!(sel.name().parse::<LevelSel>().unwrap(), sel);
            let js = serde_json::to_string(&sel).unwrap();
            assert_eq!(serde_json::from_str::<LevelSel>(&js).unwrap(), sel);
        }
        assert!("L6".parse::<LevelSel>().is_err());
        assert_eq!(Level::from_number(3), Some(Level::L3));
        assert_eq!(Level::from_number(0), None);
    }
}
