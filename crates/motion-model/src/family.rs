//! Feature families: which kinds of per-frame vectors a `motions.jsonl`
//! holds, and which of them (with what weight) a stage compares.
//!
//! `mocap-parse` can describe each canonical body part in several ways —
//! the paper's rotation vectors (§3), joint positions, their velocities,
//! bone directions, … — and writes the families asked for side by side: each
//! level's row is the concatenation of the families' vectors for that level,
//! in the order of [`FeatureSpec::families`], each taking
//! [`FamilySpec::dims`] columns. A record without a spec (format version 1)
//! holds one family, `rotation`.
//!
//! Later stages choose families with a [`FamilySel`] (`position`,
//! `position,velocity:0.5`, …) and see, through [`select`], a motion whose
//! level rows hold just those columns, each family's scaled by `√weight` —
//! so that the squared Euclidean frame distance weighs the families as
//! asked, exactly like the level weights of Eq. 7.
//!
//! ```
//! use motion_model::family::{FamilySel, FeatureSpec, FamilySpec};
//! let spec = FeatureSpec {
//!     families: vec![FamilySpec::new("position", [4, 9, 15, 15, 6]), FamilySpec::new("velocity", [4, 9, 15, 15, 6])],
//!     settings: Default::default(),
//! };
//! let sel: FamilySel = "velocity:0.25".parse().unwrap();
//! let cols = sel.columns(&spec).unwrap();
//! // L2 of the selection: the velocity columns 9..18, each scaled by √0.25.
//! assert_eq!(cols[1], vec![(9..18, 0.5)]);
//! assert!("speed".parse::<FamilySel>().unwrap().columns(&spec).is_err());
//! ```

use crate::canon::Level;
use crate::error::clipped;
use crate::motion::Motion;
use crate::weights::MAX_WEIGHT;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::BTreeMap;
use std::fmt;
use std::ops::Range;
use std::str::FromStr;

/// The family of a record written before families existed.
pub const LEGACY_FAMILY: &str = "rotation";

/// One family in a record: its name and its number of columns per level.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct FamilySpec {
    pub name: String,
    /// Columns per level, L1…L5 (0 where the family says nothing about a
    /// level, e.g. a root-only family).
    pub dims: [usize; 5],
}

impl FamilySpec {
    pub fn new(name: &str, dims: [usize; 5]) -> Self {
        FamilySpec { name: name.to_string(), dims }
    }
}

/// What a record's feature rows hold: the families in column order, and
/// the settings they were computed with (smoothing spans, …), which must
/// agree across a library.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FeatureSpec {
    pub families: Vec<FamilySpec>,
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub settings: BTreeMap<String, Value>,
}

impl FeatureSpec {
    /// The spec of a version-1 record: one `rotation` family whose widths
    /// are the record's own.
    pub fn legacy(m: &Motion) -> Self {
        let dims = Level::ALL.map(|l| m.dims(l));
        FeatureSpec { families: vec![FamilySpec::new(LEGACY_FAMILY, dims)], settings: BTreeMap::new() }
    }

    pub fn names(&self) -> Vec<&str> {
        self.families.iter().map(|f| f.name.as_str()).collect()
    }

    /// Columns of family `name` on `level`, if the record holds it.
    pub fn range(&self, name: &str, level: Level) -> Option<Range<usize>> {
        let mut start = 0;
        for f in &self.families {
            let d = f.dims[level.index()];
            if f.name == name {
                return Some(start..start + d);
            }
            start += d;
        }
        None
    }

    /// Total columns per level.
    pub fn widths(&self) -> [usize; 5] {
        Level::ALL.map(|l| self.families.iter().map(|f| f.dims[l.index()]).sum())
    }
}

impl fmt::Display for FeatureSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.names().join(","))?;
        if !self.settings.is_empty() {
            let s: Vec<String> = self.settings.iter().map(|(k, v)| format!("{k}={v}")).collect();
            write!(f, " ({})", s.join(", "))?;
        }
        Ok(())
    }
}

/// Per level (L1…L5), the column ranges to take and the factor to scale
/// each by.
pub type LevelColumns = [Vec<(Range<usize>, f64)>; 5];

/// The families a stage compares, each with a weight 0 … [`MAX_WEIGHT`]: `position`,
/// `position,velocity:0.5`. Empty means every family the records hold, with
/// weight 1 (so files of version 1 work unchanged).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FamilySel(pub Vec<(String, f64)>);

impl FamilySel {
    pub fn is_all(&self) -> bool {
        self.0.is_empty()
    }

    /// Weights 0 … [`MAX_WEIGHT`], not all zero, no name twice: what
    /// parsing enforces, for selections read from files.
    pub fn check(&self) -> Result<(), String> {
        for (i, (name, w)) in self.0.iter().enumerate() {
            if !(w.is_finite() && (0.0..=MAX_WEIGHT).contains(w)) {
                let name = clipped(name);
                return Err(format!("family weight of '{name}' must be a number 0 … {MAX_WEIGHT:e}, got {w:?}"));
            }
            if self.0[..i].iter().any(|(n, _)| n == name) {
                return Err(format!("family '{}' is named twice", clipped(name)));
            }
        }
        if !self.is_all() && self.0.iter().all(|(_, w)| *w == 0.0) {
            return Err("family weights are all zero".into());
        }
        Ok(())
    }

    /// Per level, the column ranges of `spec` to take and the factor
    /// (`√weight`) to scale them by; an error names a family `spec` lacks.
    pub fn columns(&self, spec: &FeatureSpec) -> Result<LevelColumns, String> {
        let chosen: Vec<(String, f64)> =
            if self.is_all() { spec.families.iter().map(|f| (f.name.clone(), 1.0)).collect() } else { self.0.clone() };
        let mut out: LevelColumns = Default::default();
        for (name, w) in &chosen {
            if spec.range(name, Level::L1).is_none() {
                return Err(format!("the features hold the families {spec}, not '{}'", clipped(name)));
            }
            for l in Level::ALL {
                let r = spec.range(name, l).expect("checked above");
                if !r.is_empty() {
                    out[l.index()].push((r, w.sqrt()));
                }
            }
        }
        if let Some(l) = Level::ALL.into_iter().find(|l| out[l.index()].is_empty()) {
            return Err(format!("the families {self} give level {l} no features"));
        }
        Ok(out)
    }
}

impl fmt::Display for FamilySel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_all() {
            return f.write_str("(all held)");
        }
        let parts: Vec<String> =
            self.0.iter().map(|(n, w)| if *w == 1.0 { n.clone() } else { format!("{n}:{w}") }).collect();
        f.write_str(&parts.join(","))
    }
}

impl FromStr for FamilySel {
    type Err = String;
    /// `name[:weight],…`; as [`FamilySel::check`] requires.
    fn from_str(s: &str) -> Result<Self, String> {
        let mut out: Vec<(String, f64)> = Vec::new();
        for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let (name, w) = match part.split_once(':') {
                Some((n, w)) => {
                    let w: f64 = w.trim().parse().map_err(|_| format!("family weight '{w}' is not a number"))?;
                    (n.trim(), w)
                }
                None => (part, 1.0),
            };
            if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_') {
                return Err(format!("'{name}' is not a family name"));
            }
            out.push((name.to_string(), w));
        }
        if out.is_empty() {
            return Err("no family named (e.g. position or position,velocity:0.5)".into());
        }
        let sel = FamilySel(out);
        sel.check()?;
        Ok(sel)
    }
}

/// The motion `m` as `sel` sees it: each level's rows cut to the selected
/// families' columns, scaled by `√weight`. The result records the selected
/// families as its spec.
pub fn select(m: &Motion, sel: &FamilySel) -> Result<Motion, String> {
    let spec = m.spec();
    if sel.is_all() {
        return Ok(m.clone());
    }
    let cols = sel.columns(&spec).map_err(|e| format!("motion '{}': {e}", clipped(&m.id)))?;
    let mut out = m.clone();
    for l in Level::ALL {
        let take = &cols[l.index()];
        let rows = out.features.get_mut(&l).expect("a validated motion has every level");
        for row in rows.iter_mut() {
            *row = take.iter().flat_map(|(r, s)| row[r.clone()].iter().map(move |v| v * s)).collect();
        }
    }
    let families = sel
        .0
        .iter()
        .map(|(n, _)| {
            let f = spec.families.iter().find(|f| &f.name == n).expect("checked by columns");
            f.clone()
        })
        .collect();
    out.feature_spec = Some(FeatureSpec { families, settings: spec.settings.clone() });
    Ok(out)
}

/// Checks, motion by motion, that a library holds one set of families
/// computed alike; the message names the first motion that differs.
#[derive(Debug, Default)]
pub struct SpecGuard {
    first: Option<(String, FeatureSpec)>,
}

impl SpecGuard {
    pub fn check(&mut self, m: &Motion) -> Result<(), String> {
        let spec = m.spec();
        match &self.first {
            None => self.first = Some((m.id.clone(), spec)),
            Some((id, s)) if *s != spec => {
                return Err(format!(
                    "motion '{}' holds features {spec}, but '{}' holds {s}: a library must be parsed with one \
                     set of feature options",
                    clipped(&m.id),
                    clipped(id)
                ))
            }
            _ => {}
        }
        Ok(())
    }

    /// The library's spec, once a motion was checked.
    pub fn spec(&self) -> Option<&FeatureSpec> {
        self.first.as_ref().map(|(_, s)| s)
    }
}

/// [`SpecGuard`] over a whole library.
pub fn check_uniform<'a>(motions: impl IntoIterator<Item = &'a Motion>) -> Result<Option<FeatureSpec>, String> {
    let mut g = SpecGuard::default();
    for m in motions {
        g.check(m)?;
    }
    Ok(g.spec().cloned())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn motion(spec: Option<FeatureSpec>) -> Motion {
        let mut features = BTreeMap::new();
        for l in Level::ALL {
            // Two families: a = 1.0 per column, b = 2.0, widths 1 and 2.
            features.insert(l, vec![vec![1.0, 2.0, 2.0]; 2]);
        }
        Motion {
            format_version: crate::motion::MOTION_FORMAT_VERSION,
            id: "m".into(),
            label: None,
            fps: 10.0,
            frames: 2,
            features,
            source: None,
            feature_spec: spec,
            meta: BTreeMap::new(),
        }
    }

    fn two() -> FeatureSpec {
        FeatureSpec {
            families: vec![FamilySpec::new("a", [1; 5]), FamilySpec::new("b", [2; 5])],
            settings: BTreeMap::new(),
        }
    }

    #[test]
    fn selection_cuts_and_weights_the_columns() {
        let m = motion(Some(two()));
        let s = select(&m, &"b:4".parse().unwrap()).unwrap();
        assert_eq!(s.level(Level::L3)[1], vec![4.0, 4.0]);
        assert_eq!(s.spec().names(), vec!["b"]);
        let s = select(&m, &"b,a:0.25".parse().unwrap()).unwrap();
        assert_eq!(s.level(Level::L1)[0], vec![2.0, 2.0, 0.5]);
        let e = select(&m, &"c".parse().unwrap()).unwrap_err();
        assert!(e.contains("'c'") && e.contains("a,b"), "{e}");
    }

    #[test]
    fn legacy_records_hold_rotation() {
        let m = motion(None);
        assert_eq!(m.spec().names(), vec![LEGACY_FAMILY]);
        assert_eq!(select(&m, &"rotation".parse().unwrap()).unwrap().level(Level::L2)[0].len(), 3);
        assert!(select(&m, &"position".parse().unwrap()).is_err());
    }

    #[test]
    fn a_level_without_columns_is_refused() {
        let mut spec = two();
        spec.families[1].dims = [2, 0, 0, 0, 0];
        let e = "b".parse::<FamilySel>().unwrap().columns(&spec).unwrap_err();
        assert!(e.contains("L2"), "{e}");
    }

    #[test]
    fn parse_rejects_what_a_user_can_get_wrong() {
        assert!("".parse::<FamilySel>().is_err());
        assert!("a:x".parse::<FamilySel>().is_err());
        assert!("a:-1".parse::<FamilySel>().is_err());
        assert!("a,a".parse::<FamilySel>().is_err());
        assert!("a:0".parse::<FamilySel>().is_err());
        assert!("a:1e155".parse::<FamilySel>().is_err());
        assert!("a:1e6".parse::<FamilySel>().is_ok());
        assert_eq!("a, b:0.5".parse::<FamilySel>().unwrap().to_string(), "a,b:0.5");
    }

    #[test]
    fn check_bounds_selections_read_from_files() {
        let sel = |v: Vec<(&str, f64)>| FamilySel(v.into_iter().map(|(n, w)| (n.to_string(), w)).collect());
        assert!(sel(vec![]).check().is_ok());
        assert!(sel(vec![("a", 1.0), ("b", 0.0)]).check().is_ok());
        for w in [-1.0, 1e155, f64::NAN] {
            let e = sel(vec![("a", w)]).check().unwrap_err();
            assert!(e.contains("'a'"), "{e}");
        }
        assert!(sel(vec![("a", 0.0)]).check().is_err());
        assert!(sel(vec![("a", 1.0), ("a", 2.0)]).check().is_err());
    }

    #[test]
    fn mixed_libraries_are_named() {
        let a = motion(Some(two()));
        let mut b = motion(None);
        b.id = "other".into();
        let e = check_uniform([&a, &b]).unwrap_err();
        assert!(e.contains("'other'") && e.contains("rotation") && e.contains("a,b"), "{e}");
        assert!(check_uniform([&a, &a.clone()]).unwrap().is_some());
    }
}
