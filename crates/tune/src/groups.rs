//! Validation folds that keep groups apart: every clip of one actor (or
//! subject, style, take) falls in the same fold, so a fold's validation
//! mAP measures how the learned parameters do on people or styles never
//! seen while learning them.

use crate::TuneError;
use std::collections::BTreeMap;
use std::path::Path;

/// The grouping columns looked for, in order, when none is named: the
/// first that splits the library into at least two groups is used.
pub const GROUP_COLUMNS: [&str; 4] = ["actor", "subject", "style", "take"];

/// How the clips were split.
#[derive(Clone, Debug, PartialEq)]
pub struct Split {
    /// The column the groups came from; `None`: no grouping column, folds
    /// by label-stratified round robin.
    pub column: Option<String>,
    /// Each clip's group (its label-stratified slot without a column).
    pub group: Vec<String>,
    /// Each clip's fold, `0..folds`.
    pub fold: Vec<usize>,
    pub folds: usize,
}

/// Reads column `name` of a labels CSV by file name; `None` when the CSV
/// has no such column. Errors name the file and line.
pub fn read_column(path: &Path, name: &str) -> Result<Option<BTreeMap<String, String>>, TuneError> {
    let bytes = motion_model::io::read_bytes(path)?;
    Ok(motion_model::labels::column_by_file(&bytes, path, name)?)
}

/// Splits `ids` (with their `labels`) into `folds` folds. With a labels
/// CSV, groups come from `column` (or the first of [`GROUP_COLUMNS`] that
/// gives two or more groups); groups are dealt to folds largest first,
/// each to the fold with the fewest clips so far (ties: the lower fold),
/// so folds are balanced and the split is the same on every run. Without
/// groups, each label's clips are dealt round robin in id order.
pub fn split(
    ids: &[String],
    labels: &[Option<String>],
    csv: Option<&Path>,
    column: Option<&str>,
    folds: usize,
) -> Result<Split, TuneError> {
    if folds < 2 {
        return Err(TuneError::Input(format!("at least 2 folds are needed, got {folds}")));
    }
    let by_column = match csv {
        Some(p) => pick_column(p, ids, column)?,
        None if column.is_some() => {
            return Err(TuneError::Input("--group-by needs the labels CSV that holds the column (--labels)".into()))
        }
        None => None,
    };
    let Some((name, groups)) = by_column else {
        return Ok(stratified(labels, folds));
    };
    let mut sizes: BTreeMap<&str, usize> = BTreeMap::new();
    for g in &groups {
        *sizes.entry(g.as_str()).or_default() += 1;
    }
    if sizes.len() < folds {
        return Err(TuneError::Input(format!(
            "column '{name}' has {} groups, fewer than the {folds} folds asked for",
            sizes.len()
        )));
    }
    let mut order: Vec<(&str, usize)> = sizes.into_iter().collect();
    order.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(b.0)));
    let mut load = vec![0usize; folds];
    let mut fold_of: BTreeMap<&str, usize> = BTreeMap::new();
    for (g, n) in order {
        let f = (0..folds).min_by_key(|&f| (load[f], f)).expect("folds ≥ 2");
        load[f] += n;
        fold_of.insert(g, f);
    }
    let fold = groups.iter().map(|g| fold_of[g.as_str()]).collect();
    Ok(Split { column: Some(name), group: groups, fold, folds })
}

/// The grouping column and each id's group, if the CSV has one.
fn pick_column(csv: &Path, ids: &[String], column: Option<&str>) -> Result<Option<(String, Vec<String>)>, TuneError> {
    let candidates: Vec<&str> = match column {
        Some(c) => vec![c],
        None => GROUP_COLUMNS.to_vec(),
    };
    for name in candidates {
        let Some(map) = read_column(csv, name)? else {
            if column.is_some() {
                return Err(TuneError::Input(format!("{}: no column '{name}'", csv.display())));
            }
            continue;
        };
        let groups: Vec<String> = ids
            .iter()
            .map(|id| {
                let missing = || {
                    let id = motion_model::clipped(id);
                    TuneError::Input(format!("{}: motion '{id}' has no '{name}' row", csv.display()))
                };
                map.get(id).cloned().ok_or_else(missing)
            })
            .collect::<Result<_, _>>()?;
        let distinct = groups.iter().collect::<std::collections::BTreeSet<_>>().len();
        if distinct >= 2 || column.is_some() {
            return Ok(Some((name.to_string(), groups)));
        }
    }
    Ok(None)
}

fn stratified(labels: &[Option<String>], folds: usize) -> Split {
    let mut seen: BTreeMap<&str, usize> = BTreeMap::new();
    let fold: Vec<usize> = labels
        .iter()
        .map(|l| {
            let n = seen.entry(l.as_deref().unwrap_or("")).or_default();
            *n += 1;
            (*n - 1) % folds
        })
        .collect();
    let group = fold.iter().map(|f| format!("slot {f}")).collect();
    Split { column: None, group, fold, folds }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn csv(text: &str) -> (tempfile::TempDir, std::path::PathBuf) {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("labels.csv");
        std::fs::write(&p, text).unwrap();
        (d, p)
    }

    fn ids(n: usize) -> Vec<String> {
        (0..n).map(|i| format!("m{i}.bvh")).collect()
    }

    #[test]
    fn groups_stay_in_one_fold_and_folds_balance() {
        let mut text = String::from("file,label,actor\n");
        let actors = ["a", "a", "a", "b", "b", "c", "c", "d", "e", "e"];
        for (i, a) in actors.iter().enumerate() {
            text.push_str(&format!("m{i}.bvh,walk,{a}\n"));
        }
        let (_d, p) = csv(&text);
        let s = split(&ids(10), &vec![Some("walk".into()); 10], Some(&p), None, 3).unwrap();
        assert_eq!(s.column.as_deref(), Some("actor"));
        for i in 0..10 {
            for j in 0..10 {
                if actors[i] == actors[j] {
                    assert_eq!(s.fold[i], s.fold[j]);
                }
            }
        }
        let mut load = [0; 3];
        s.fold.iter().for_each(|&f| load[f] += 1);
        assert_eq!(load, [3, 4, 3], "a to 0; b, c to 1, 2; d to 0… : {:?}", s.fold);
    }

    #[test]
    fn the_first_column_that_splits_is_used() {
        // 'take' is the same everywhere; 'style' splits.
        let (_d, p) = csv("file,label,style,take\nm0.bvh,w,x,1\nm1.bvh,w,y,1\nm2.bvh,w,z,1\n");
        let s = split(&ids(3), &vec![None; 3], Some(&p), None, 2).unwrap();
        assert_eq!(s.column.as_deref(), Some("style"));
        let (_d, p) = csv("file,label\nm0.bvh,w\nm1.bvh,w\nm2.bvh,r\nm3.bvh,w\n");
        let labels: Vec<Option<String>> = ["w", "w", "r", "w"].iter().map(|l| Some(l.to_string())).collect();
        let s = split(&ids(4), &labels, Some(&p), None, 2).unwrap();
        assert_eq!((s.column.clone(), s.fold), (None, vec![0, 1, 0, 0]));
    }

    #[test]
    fn bad_requests_are_named() {
        let (_d, p) = csv("file,label,actor\nm0.bvh,w,a\nm1.bvh,w,a\n");
        let e = split(&ids(2), &vec![None; 2], Some(&p), Some("actor"), 2).unwrap_err().to_string();
        assert!(e.contains("1 groups"), "{e}");
        let e = split(&ids(3), &vec![None; 3], Some(&p), Some("actor"), 2).unwrap_err().to_string();
        assert!(e.contains("m2.bvh"), "{e}");
        assert!(split(&ids(2), &vec![None; 2], Some(&p), Some("nope"), 2).unwrap_err().to_string().contains("nope"));
        assert!(split(&ids(2), &vec![None; 2], None, None, 1).is_err());
    }
}
