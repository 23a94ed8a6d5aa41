//! Distance matrices as CSV (DESIGN.md): header `id,<id_1>,…,<id_N>`, then
//! one row `<id_i>,<d_i1>,…,<d_iN>` per motion. A shard holds a block of the
//! rows under the full header.
//!
//! Numbers are written in Rust's shortest round-trip form (`{}` on `f64`),
//! which is exact, locale-free and byte-identical for equal values, so the
//! same distances always give the same file; `inf` marks a pair with no
//! admissible match.
//!
//! Stages that treat a matrix as distances between motions (nncluster,
//! indextree) read it with [`DistMatrix::read_distances`], which also
//! insists on a zero diagonal and symmetry ([`SYMMETRY_TOLERANCE`]).
//! [`Checksum`] is the FNV-1a hash of a matrix file's bytes that its
//! `.params.json` sidecar carries, so a sidecar left beside another matrix
//! (a run killed between the two writes) is noticed on reading.

use crate::error::{Error, Result};
use crate::io;
use std::collections::HashMap;
use std::path::Path;

/// How far a matrix read as distances may depart from symmetry and from a
/// zero diagonal: `|d(i,j) − d(j,i)| ≤ tol · max(d(i,j), d(j,i))` and
/// `d(i,i) ≤ tol · (largest finite distance)`, with `tol = 1e-9`. `elastic`
/// writes both exactly (every distance is symmetric bit for bit); the
/// tolerance admits matrices computed elsewhere with other rounding, and
/// nothing that is not a distance.
pub const SYMMETRY_TOLERANCE: f64 = 1e-9;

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

    /// Reads a full square matrix and insists that it holds distances: a
    /// zero diagonal and symmetry, within [`SYMMETRY_TOLERANCE`].
    pub fn read_distances(path: &Path) -> Result<DistMatrix> {
        let m = DistMatrix::read_square(path)?;
        m.check_distances(path)?;
        Ok(m)
    }

    /// The check of [`DistMatrix::read_distances`] on a square matrix;
    /// `path` names it in errors, which give the row's line (rows follow
    /// the header in its order).
    pub fn check_distances(&self, path: &Path) -> Result<()> {
        let n = self.n_cols();
        let tol = SYMMETRY_TOLERANCE;
        let scale = self.data.iter().copied().filter(|v| v.is_finite()).fold(0.0f64, f64::max);
        for i in 0..n {
            let d = self.get(i, i);
            if d > tol * scale {
                let msg = format!(
                    "d('{0}', '{0}') = {1} on the diagonal: a distance matrix has zeros there",
                    self.cols[i],
                    fmt_f64(d)
                );
                return Err(Error::format(path, i + 2, msg));
            }
            for j in 0..i {
                let (a, b) = (self.get(i, j), self.get(j, i));
                if a != b && !(a.is_finite() && b.is_finite() && (a - b).abs() <= tol * a.max(b)) {
                    let msg = format!(
                        "d('{}', '{}') = {} but d('{1}', '{0}') = {}: a distance matrix is symmetric",
                        self.cols[i],
                        self.cols[j],
                        fmt_f64(a),
                        fmt_f64(b)
                    );
                    return Err(Error::format(path, i + 2, msg));
                }
            }
        }
        Ok(())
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

/// FNV-1a (64 bit) of a byte stream, written as 16 hex digits: cheap,
/// stable across platforms and Rust versions, and enough to tell one
/// matrix file from another (it guards against accidents, not attacks).
#[derive(Clone, Copy, Debug)]
pub struct Checksum(u64);

impl Default for Checksum {
    fn default() -> Self {
        Checksum(0xcbf2_9ce4_8422_2325)
    }
}

impl Checksum {
    pub fn update(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ b as u64).wrapping_mul(0x0100_0000_01b3);
        }
    }

    pub fn hex(&self) -> String {
        format!("{:016x}", self.0)
    }

    /// The checksum of a file's bytes (read in chunks; a named file must be
    /// regular).
    pub fn of_file(path: &Path) -> Result<String> {
        use std::io::Read;
        io::check_regular(path)?;
        let mut f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
        let mut sum = Checksum::default();
        let mut buf = vec![0u8; 1 << 16];
        loop {
            let n = f.read(&mut buf).map_err(|e| Error::io(path, e))?;
            if n == 0 {
                return Ok(sum.hex());
            }
            sum.update(&buf[..n]);
        }
    }
}

/// A writer that passes bytes on and adds them to a [`Checksum`].
pub struct Summed<W> {
    pub inner: W,
    pub sum: Checksum,
}

impl<W: std::io::Write> std::io::Write for Summed<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.sum.update(&buf[..n]);
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// Checks that `matrix` is the file whose checksum the sidecar `sidecar`
/// records (`want`): a kill between the two writes of `elastic matrix`
/// leaves them apart, and the sidecar's parameters must not be taken for
/// the matrix's.
pub fn verify_checksum(matrix: &Path, want: &str, sidecar: &Path) -> Result<()> {
    let got = Checksum::of_file(matrix)?;
    if got != want {
        return Err(Error::format(
            sidecar,
            0,
            format!(
                "describes another matrix than {} (checksum {want}, the file has {got}): a run was interrupted \
                 between writing the two; compute the matrix again",
                matrix.display()
            ),
        ));
    }
    Ok(())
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
    fn distances_are_symmetric_with_a_zero_diagonal() {
        let ids: Vec<String> = ["a", "b", "c"].iter().map(|s| s.to_string()).collect();
        let p = Path::new("d.csv");
        let ok = DistMatrix::square(ids.clone(), vec![0.0, 1.0, 2.0, 1.0, 0.0, f64::INFINITY, 2.0, f64::INFINITY, 0.0]);
        ok.check_distances(p).unwrap();
        // Rounding within the tolerance passes.
        let mut near = ok.clone();
        near.data[1] = 1.0 + 1e-12;
        near.data[4] = 1e-12;
        near.check_distances(p).unwrap();
        let mut asym = ok.clone();
        asym.data[3] = 1.5;
        let e = asym.check_distances(p).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        assert_eq!(e.to_string(), "d.csv:3: d('b', 'a') = 1.5 but d('a', 'b') = 1: a distance matrix is symmetric");
        let mut diag = ok.clone();
        diag.data[8] = 0.5;
        let e = diag.check_distances(p).unwrap_err().to_string();
        assert!(e.starts_with("d.csv:4: d('c', 'c') = 0.5 on the diagonal"), "{e}");
        let mut inf = ok;
        inf.data[5] = 7.0;
        assert!(inf.check_distances(p).is_err(), "inf against a finite distance is asymmetric");
    }

    #[test]
    fn checksum_is_fnv1a_and_tells_files_apart() {
        // The published FNV-1a 64 test vectors.
        let mut c = Checksum::default();
        assert_eq!(c.hex(), "cbf29ce484222325");
        c.update(b"a");
        assert_eq!(c.hex(), "af63dc4c8601ec8c");
        let mut c = Checksum::default();
        c.update(b"foobar");
        assert_eq!(c.hex(), "85944171f73967e8");
        let d = tempfile::tempdir().unwrap();
        let (m, sc) = (d.path().join("m.csv"), d.path().join("m.csv.params.json"));
        let mut w = Summed { inner: Vec::new(), sum: Checksum::default() };
        std::io::Write::write_all(&mut w, b"id,a\na,0\n").unwrap();
        std::fs::write(&m, &w.inner).unwrap();
        verify_checksum(&m, &w.sum.hex(), &sc).unwrap();
        std::fs::write(&m, "id,a\na,1\n").unwrap();
        let e = verify_checksum(&m, &w.sum.hex(), &sc).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        assert!(e.to_string().starts_with(&format!("{}: describes another matrix", sc.display())), "{e}");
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
