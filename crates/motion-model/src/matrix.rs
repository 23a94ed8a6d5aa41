//! Distance matrices as CSV (DESIGN.md): header `id,<id_1>,…,<id_N>`, then
//! one row `<id_i>,<d_i1>,…,<d_iN>` per motion. A shard holds a block of the
//! rows under the full header.
//!
//! Numbers are written in Rust's shortest round-trip form (`{}` on `f64`),
//! which is exact, locale-free and byte-identical for equal values, so the
//! same distances always give the same file; `inf` marks a pair with no
//! admissible match.

use crate::error::{Error, Result};
use crate::io;
use std::collections::HashMap;
use std::path::Path;

#[derive(Clone, Debug, PartialEq)]
pub struct DistMatrix {
    /// Column ids: the whole library, in the header's order.
    pub cols: Vec<String>,
    /// Row ids: equal to `cols` for a full matrix, a contiguous block of it
    /// for a shard.
    pub rows: Vec<String>,
    /// Row-major, `rows.len() × cols.len()`.
    pub data: Vec<f64>,
}

/// Formats a distance the way every matrix and table of the project does.
pub fn fmt_f64(v: f64) -> String {
    if v.is_infinite() {
        if v > 0.0 {
            "inf".into()
        } else {
            "-inf".into()
        }
    } else {
        format!("{v}")
    }
}

impl DistMatrix {
    /// A full square matrix over `ids`.
    pub fn square(ids: Vec<String>, data: Vec<f64>) -> Self {
        assert_eq!(data.len(), ids.len() * ids.len(), "square matrix needs N² values");
        DistMatrix { rows: ids.clone(), cols: ids, data }
    }

    pub fn n_rows(&self) -> usize {
        self.rows.len()
    }
    pub fn n_cols(&self) -> usize {
        self.cols.len()
    }
    pub fn is_square(&self) -> bool {
        self.rows == self.cols
    }
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.data[i * self.cols.len() + j]
    }
    pub fn row(&self, i: usize) -> &[f64] {
        let n = self.cols.len();
        &self.data[i * n..(i + 1) * n]
    }

    /// Column index of each id.
    pub fn col_index(&self) -> HashMap<&str, usize> {
        self.cols.iter().enumerate().map(|(i, s)| (s.as_str(), i)).collect()
    }

    /// The square sub-matrix over `members` (indices into a square matrix),
    /// row-major, in the order given.
    pub fn submatrix(&self, members: &[usize]) -> Vec<f64> {
        let mut out = Vec::with_capacity(members.len() * members.len());
        for &i in members {
            let row = self.row(i);
            out.extend(members.iter().map(|&j| row[j]));
        }
        out
    }

    /// Writes the CSV text of the matrix.
    pub fn write_csv<W: std::io::Write>(&self, w: W) -> std::io::Result<()> {
        let mut wr = csv::WriterBuilder::new().terminator(csv::Terminator::Any(b'\n')).from_writer(w);
        let header = std::iter::once("id").chain(self.cols.iter().map(String::as_str));
        wr.write_record(header).map_err(csv_io)?;
        let mut rec: Vec<String> = Vec::with_capacity(self.cols.len() + 1);
        for (i, id) in self.rows.iter().enumerate() {
            rec.clear();
            rec.push(id.clone());
            rec.extend(self.row(i).iter().map(|&v| fmt_f64(v)));
            wr.write_record(&rec).map_err(csv_io)?;
        }
        wr.flush()
    }

    /// Writes the matrix to `path` (or stdout), atomically.
    pub fn write(&self, path: &Path) -> Result<()> {
        io::write_with(path, |out| self.write_csv(out))
    }

    /// Reads a matrix or a shard. Errors name the file and line: a header
    /// that does not start with `id`, a row of the wrong length, a value that
    /// is not a number, NaN, a negative distance, a row id not in the header.
    pub fn read(path: &Path) -> Result<DistMatrix> {
        let input = io::open_input(path)?;
        let mut rd = csv::ReaderBuilder::new().has_headers(false).flexible(true).from_reader(input);
        let mut records = rd.records();
        let header = match records.next() {
            None => return Err(Error::format(path, 1, "empty distance matrix (no header)")),
            Some(r) => r.map_err(|e| csv_err(path, e))?,
        };
        if header.get(0).map(str::trim) != Some("id") {
            return Err(Error::format(path, 1, "header must start with 'id' (id,<id_1>,…,<id_N>)"));
        }
        let cols: Vec<String> = header.iter().skip(1).map(str::to_string).collect();
        if cols.is_empty() {
            return Err(Error::format(path, 1, "header names no motions"));
        }
        let index: HashMap<&str, usize> = cols.iter().enumerate().map(|(i, s)| (s.as_str(), i)).collect();
        if index.len() != cols.len() {
            return Err(Error::format(path, 1, "header repeats an id"));
        }
        let mut rows = Vec::new();
        let mut data = Vec::new();
        for rec in records {
            let rec = rec.map_err(|e| csv_err(path, e))?;
            let line = rec.position().map_or(0, |p| p.line() as usize);
            if rec.len() == 1 && rec.get(0).is_some_and(|s| s.trim().is_empty()) {
                continue;
            }
            if rec.len() != cols.len() + 1 {
                return Err(Error::format(
                    path,
                    line,
                    format!("row has {} distances, header has {} ids", rec.len().saturating_sub(1), cols.len()),
                ));
            }
            let id = rec.get(0).unwrap_or_default().to_string();
            if !index.contains_key(id.as_str()) {
                return Err(Error::format(path, line, format!("row id '{id}' is not in the header")));
            }
            for (k, field) in rec.iter().skip(1).enumerate() {
                let v: f64 = field.trim().parse().map_err(|_| {
                    Error::format(path, line, format!("column {} ('{}'): '{field}' is not a number", k + 2, cols[k]))
                })?;
                if v.is_nan() || v < 0.0 {
                    return Err(Error::format(path, line, format!("column {}: distance {field} is not ≥ 0", k + 2)));
                }
                data.push(v);
            }
            rows.push(id);
        }
        Ok(DistMatrix { cols, rows, data })
    }

    /// Reads a matrix and insists on the full square form.
    pub fn read_square(path: &Path) -> Result<DistMatrix> {
        let m = DistMatrix::read(path)?;
        if !m.is_square() {
            return Err(Error::format(
                path,
                0,
                format!(
                    "expected a full {n}×{n} matrix with rows in the header's order, got {} rows",
                    m.n_rows(),
                    n = m.n_cols()
                ),
            ));
        }
        Ok(m)
    }
}

fn csv_io(e: csv::Error) -> std::io::Error {
    std::io::Error::other(e)
}

fn csv_err(path: &Path, e: csv::Error) -> Error {
    let line = e.position().map_or(0, |p| p.line() as usize);
    match e.into_kind() {
        csv::ErrorKind::Io(ioe) => Error::io(path, ioe),
        kind => Error::format(path, line, format!("{kind:?}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_round_trip_is_exact() {
        let ids: Vec<String> = ["a.bvh", "b,c.bvh", "d"].iter().map(|s| s.to_string()).collect();
        let data = vec![0.0, 0.1, 1.0 / 3.0, 0.1, 0.0, f64::INFINITY, 1.0 / 3.0, 2.5e-12, 0.0];
        let m = DistMatrix::square(ids, data);
        let mut buf = Vec::new();
        m.write_csv(&mut buf).unwrap();
        let text = String::from_utf8(buf).unwrap();
        assert!(text.starts_with("id,a.bvh,\"b,c.bvh\",d\n"), "{text}");
        let p = std::env::temp_dir().join(format!("mm-matrix-{}.csv", std::process::id()));
        std::fs::write(&p, &text).unwrap();
        let back = DistMatrix::read_square(&p).unwrap();
        assert_eq!(back, m);
        assert_eq!(back.submatrix(&[2, 0]), vec![0.0, 1.0 / 3.0, 1.0 / 3.0, 0.0]);
    }

    #[test]
    fn bad_matrices_name_the_line() {
        let p = std::env::temp_dir().join(format!("mm-bad-{}.csv", std::process::id()));
        for (text, want) in [
            ("id,a,b\na,0,1\nb,1\n", ":3:"),
            ("id,a,b\na,0,x\nb,1,0\n", ":2:"),
            ("id,a,b\na,0,-1\nb,1,0\n", ":2:"),
            ("id,a,b\na,0,NaN\nb,1,0\n", ":2:"),
            ("x,a,b\na,0,1\n", ":1:"),
            ("id,a,b\nz,0,1\n", ":2:"),
            ("", ":1:"),
        ] {
            std::fs::write(&p, text).unwrap();
            let err = DistMatrix::read(&p).unwrap_err();
            assert_eq!(err.exit_code(), 2);
            assert!(err.to_string().contains(want), "{text:?} → {err}");
        }
    }
}
