//! Row shards of a distance matrix, and merging them back.
//!
//! `--shard I/N` (0-based I, as Kubernetes' completion index and
//! `seq 0 $((N-1))`) takes rows `⌊I·n/N⌋ .. ⌊(I+1)·n/N⌋` of the n motions:
//! contiguous blocks that cover every row once and differ in size by at most
//! one. A shard file holds its block under the full header, so [`merge`]
//! needs nothing but the files.

use crate::{read_sidecar, ElasticError, Sidecar};
use motion_model::{clipped, DistMatrix};
use std::fmt;
use std::ops::Range;
use std::path::PathBuf;
use std::str::FromStr;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// 0-based.
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// The rows of this shard among `n`.
    pub fn rows(&self, n: usize) -> Range<usize> {
        (self.index * n / self.count)..((self.index + 1) * n / self.count)
    }
}

impl FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("shard '{s}' must be I/N with 0 ≤ I < N (0-based), e.g. 0/4");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let index: usize = i.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// Joins shard files into the full matrix. The shards must share one
/// header, hold contiguous blocks of rows in the header's order, and cover
/// every row exactly once (in any order on the command line); their
/// sidecars, if any, must agree. Returns the matrix and the common sidecar.
pub fn merge(inputs: &[PathBuf]) -> Result<(DistMatrix, Option<Sidecar>), ElasticError> {
    if inputs.is_empty() {
        return Err(ElasticError::Input("merge needs at least one shard".into()));
    }
    let mut parts = Vec::with_capacity(inputs.len());
    for p in inputs {
        parts.push((p, DistMatrix::read(p)?));
    }
    let cols = parts[0].1.cols.clone();
    let mut blocks = row_blocks(&parts)?;
    blocks.sort();
    check_cover(&blocks, &parts, &cols)?;
    let sidecar = common_sidecar(inputs)?;
    let mut data = Vec::with_capacity(cols.len() * cols.len());
    for &(_, _, k) in &blocks {
        data.extend_from_slice(&parts[k].1.data);
    }
    Ok((DistMatrix::square(cols, data), sidecar))
}

/// Each non-empty shard's block `(first row, rows, shard)`, rows counted in
/// the header's order; refuses a shard with another header or rows out of
/// that order.
fn row_blocks(parts: &[(&PathBuf, DistMatrix)]) -> Result<Vec<(usize, usize, usize)>, ElasticError> {
    let cols = &parts[0].1.cols;
    let index = parts[0]
        .1
        .col_index()
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect::<std::collections::HashMap<_, _>>();
    let mut blocks = Vec::new();
    for (k, (p, m)) in parts.iter().enumerate() {
        if m.cols != *cols {
            return Err(ElasticError::Input(format!(
                "{}: header differs from {}'s: shards of different matrices",
                p.display(),
                parts[0].0.display()
            )));
        }
        if m.rows.is_empty() {
            continue;
        }
        let first = index[&m.rows[0]];
        for (r, id) in m.rows.iter().enumerate() {
            if index[id] != first + r {
                return Err(ElasticError::Input(format!(
                    "{}: row '{}' breaks the contiguous block of rows in header order that a shard holds",
                    p.display(),
                    clipped(id)
                )));
            }
        }
        blocks.push((first, m.rows.len(), k));
    }
    Ok(blocks)
}

/// Refuses sorted `blocks` that overlap or leave a row of `cols` out.
fn check_cover(
    blocks: &[(usize, usize, usize)],
    parts: &[(&PathBuf, DistMatrix)],
    cols: &[String],
) -> Result<(), ElasticError> {
    let mut next = 0;
    for &(first, len, k) in blocks {
        if first != next {
            let msg = if first < next {
                format!("{}: row '{}' is also in another shard", parts[k].0.display(), clipped(&cols[first]))
            } else {
                format!("rows '{}'…'{}' are in no shard", clipped(&cols[next]), clipped(&cols[first - 1]))
            };
            return Err(ElasticError::Input(msg));
        }
        next = first + len;
    }
    if next != cols.len() {
        let (a, b) = (clipped(&cols[next]), clipped(&cols[cols.len() - 1]));
        return Err(ElasticError::Input(format!("rows '{a}'…'{b}' are in no shard")));
    }
    Ok(())
}

/// The shards' common sidecar (none when they have none); refuses shards
/// whose match parameters differ, or only some of which have a sidecar.
fn common_sidecar(inputs: &[PathBuf]) -> Result<Option<Sidecar>, ElasticError> {
    let same = |a: &Option<Sidecar>, b: &Option<Sidecar>| match (a, b) {
        (Some(a), Some(b)) => a.same_match(b),
        (None, None) => true,
        _ => false,
    };
    let mut sidecar: Option<(Option<Sidecar>, &PathBuf)> = None;
    for p in inputs {
        let s = read_sidecar(p)?;
        match &sidecar {
            None => sidecar = Some((s, p)),
            Some((s0, p0)) if !same(s0, &s) => {
                return Err(ElasticError::Input(format!(
                    "{}: match parameters (.params.json) differ from {}'s",
                    p.display(),
                    p0.display()
                )))
            }
            _ => {}
        }
    }
    Ok(sidecar.and_then(|s| s.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_cover_every_row_once() {
        for n in 0..30 {
            for count in 1..8 {
                let mut next = 0;
                for index in 0..count {
                    let r = Shard { index, count }.rows(n);
                    assert_eq!(r.start, next);
                    assert!(r.len() <= n / count + 1);
                    next = r.end;
                }
                assert_eq!(next, n);
            }
        }
        assert_eq!("2/4".parse::<Shard>().unwrap(), Shard { index: 2, count: 4 });
        for bad in ["4/4", "1/0", "x/2", "3", "-1/2"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }
}
