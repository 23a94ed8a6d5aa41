//! Distance matrices as CSV (docs/formats.md): header `id,<id_1>,…,<id_N>`, then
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
//!
//! A path ending in `.npy` is the binary form instead (docs/formats.md):
//! the values as a NumPy `.npy` array of little-endian f32 (`<f4`, C order,
//! shape `(rows, cols)`; readable with `numpy.load`), its ids in the
//! sidecar `<matrix>.npy.ids.json` (`{"format_version": 1, "cols": [...],
//! "rows": [...]}`, `rows` left out when equal to `cols`), since an array
//! holds no labels. At 10k motions a matrix is 400 MB instead of about
//! 1.9 GB of text, and reads at disk speed. f32 keeps 24 bits of the
//! elastic distances, whose frame distances are f32 to begin with. The
//! reader also takes `<f8` and `.npy` versions 1–3, and refuses anything
//! else (Fortran order, other types or shapes, NaN, negative values) with
//! the file named.

use crate::error::{clipped, Error, Result};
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

    /// Writes the matrix to `path` (or stdout), atomically: `.npy` (and its
    /// ids sidecar, written first) when the path says so, CSV otherwise.
    pub fn write(&self, path: &Path) -> Result<()> {
        if is_npy(path) {
            self.write_npy_ids(path)?;
            return io::write_with(path, |out| self.write_npy(out));
        }
        io::write_with(path, |out| self.write_csv(out))
    }

    /// Writes the ids sidecar of the `.npy` matrix `path`
    /// (`<path>.ids.json`), atomically: before the array, so an array never
    /// exists without its ids.
    pub fn write_npy_ids(&self, path: &Path) -> Result<()> {
        let ids = NpyIds {
            format_version: NPY_IDS_VERSION,
            cols: self.cols.clone(),
            rows: (self.rows != self.cols).then(|| self.rows.clone()),
        };
        io::write_json(&npy_ids_path(path), &ids)
    }

    /// Writes the values as a `.npy` array of little-endian f32.
    pub fn write_npy<W: std::io::Write>(&self, mut w: W) -> std::io::Result<()> {
        w.write_all(&npy_header(self.rows.len(), self.cols.len()))?;
        let mut buf = Vec::with_capacity(4 * self.cols.len());
        for row in self.data.chunks(self.cols.len().max(1)) {
            buf.clear();
            for &v in row {
                buf.extend_from_slice(&(v as f32).to_le_bytes());
            }
            w.write_all(&buf)?;
        }
        Ok(())
    }

    /// Reads a matrix or a shard. Errors name the file and line: a header
    /// that does not start with `id`, a row of the wrong length, a value that
    /// is not a number, NaN, a negative distance, a row id not in the header.
    pub fn read(path: &Path) -> Result<DistMatrix> {
        if is_npy(path) {
            return read_npy(path);
        }
        let input = io::open_input(path)?;
        let mut rd = csv::ReaderBuilder::new().has_headers(false).flexible(true).from_reader(input);
        let mut records = rd.records();
        let header = match records.next() {
            None => return Err(Error::format(path, 1, "empty distance matrix (no header)")),
            Some(r) => r.map_err(|e| csv_err(path, e))?,
        };
        // A spreadsheet's byte-order mark must not hide the `id`.
        if header.get(0).map(|h| h.trim_start_matches('\u{feff}').trim()) != Some("id") {
            return Err(Error::format(path, 1, "header must start with 'id' (id,<id_1>,…,<id_N>)"));
        }
        let cols: Vec<String> = header.iter().skip(1).map(str::to_string).collect();
        if cols.is_empty() {
            return Err(Error::format(path, 1, "header names no motions"));
        }
        if let Some(id) = repeated_id(&cols) {
            return Err(Error::format(path, 1, format!("header repeats the id '{}'", clipped(id))));
        }
        let index: HashMap<&str, usize> = cols.iter().enumerate().map(|(i, s)| (s.as_str(), i)).collect();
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
                return Err(Error::format(path, line, format!("row id '{}' is not in the header", clipped(&id))));
            }
            for (k, field) in rec.iter().skip(1).enumerate() {
                let v: f64 = field.trim().parse().map_err(|_| {
                    let msg =
                        format!("column {} ('{}'): '{}' is not a number", k + 2, clipped(&cols[k]), clipped(field));
                    Error::format(path, line, msg)
                })?;
                if v.is_nan() || v < 0.0 {
                    return Err(Error::format(
                        path,
                        line,
                        format!("column {}: distance {} is not ≥ 0", k + 2, clipped(field)),
                    ));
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
                    clipped(&self.cols[i]),
                    fmt_f64(d)
                );
                return Err(Error::format(path, i + 2, msg));
            }
            for j in 0..i {
                let (a, b) = (self.get(i, j), self.get(j, i));
                if a != b && !(a.is_finite() && b.is_finite() && (a - b).abs() <= tol * a.max(b)) {
                    let msg = format!(
                        "d('{}', '{}') = {} but d('{1}', '{0}') = {}: a distance matrix is symmetric",
                        clipped(&self.cols[i]),
                        clipped(&self.cols[j]),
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

/// The `format_version` of the `.npy.ids.json` sidecar.
pub const NPY_IDS_VERSION: u32 = 1;

/// The ids of a `.npy` matrix (`<matrix>.npy.ids.json`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NpyIds {
    #[serde(default = "npy_ids_v1")]
    pub format_version: u32,
    pub cols: Vec<String>,
    /// Row ids; `None` (left out) when they are the columns.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rows: Option<Vec<String>>,
}

fn npy_ids_v1() -> u32 {
    1
}

/// Whether `path` names the binary form (`.npy`, any case).
pub fn is_npy(path: &Path) -> bool {
    path.extension().is_some_and(|e| e.eq_ignore_ascii_case("npy"))
}

/// `dist.npy` → `dist.npy.ids.json`.
pub fn npy_ids_path(path: &Path) -> std::path::PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(".ids.json");
    s.into()
}

/// The NPY 1.0 preamble of a C-order `<f4` array of `rows × cols`: magic,
/// version, header length, and the header dictionary padded with spaces
/// to a multiple of 64 bytes, ending in a newline (the NPY format spec).
fn npy_header(rows: usize, cols: usize) -> Vec<u8> {
    let dict = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': ({rows}, {cols}), }}");
    let unpadded = 6 + 2 + 2 + dict.len() + 1;
    let total = unpadded.div_ceil(64) * 64;
    let mut h = Vec::with_capacity(total);
    h.extend_from_slice(b"\x93NUMPY\x01\x00");
    h.extend_from_slice(&((total - 10) as u16).to_le_bytes());
    h.extend_from_slice(dict.as_bytes());
    h.resize(total - 1, b' ');
    h.push(b'\n');
    h
}

/// Element type and shape from an NPY header dictionary: exactly the keys
/// `descr`, `fortran_order` and `shape`, once each, as `numpy.load`
/// requires (it refuses other keys too).
fn parse_npy_dict(dict: &str) -> std::result::Result<(usize, usize, usize), String> {
    let items = npy_items(dict)?;
    let field = |key: &str| -> std::result::Result<&str, String> {
        let mut found = items.iter().filter(|(k, _)| *k == key);
        match (found.next(), found.next()) {
            (Some((_, v)), None) => Ok(*v),
            (Some(_), Some(_)) => Err(format!("header: '{key}' is given twice")),
            (None, _) => Err(format!("header has no '{key}'")),
        }
    };
    if let Some((k, _)) = items.iter().find(|(k, _)| !["descr", "fortran_order", "shape"].contains(k)) {
        return Err(format!("header: unknown key '{}' (an NPY header holds descr, fortran_order, shape)", clipped(k)));
    }
    let width = match field("descr")? {
        "'<f4'" | "\"<f4\"" => 4,
        "'<f8'" | "\"<f8\"" => 8,
        other => {
            return Err(format!("element type {} is not little-endian f32 ('<f4') or f64 ('<f8')", clipped(other)))
        }
    };
    if field("fortran_order")? != "False" {
        return Err("Fortran-order arrays are not read; save with numpy's default C order".into());
    }
    let shape = field("shape")?;
    let inner = shape.strip_prefix('(').and_then(|s| s.strip_suffix(')')).ok_or("header: shape is not a tuple")?;
    let dims: Vec<usize> = inner
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse().map_err(|_| format!("header: shape ({inner}) is not a tuple of integers")))
        .collect::<std::result::Result<_, _>>()?;
    match dims[..] {
        [r, c] => Ok((width, r, c)),
        _ => Err(format!("shape ({inner}) is not 2-D (rows, cols)")),
    }
}

/// The `'key': value` items of a Python dict literal as NPY headers write
/// it (values: a quoted string, a tuple, or a bare word such as `False`),
/// each value as written.
fn npy_items(dict: &str) -> std::result::Result<Vec<(&str, &str)>, String> {
    let body = dict.trim().strip_prefix('{').and_then(|s| s.strip_suffix('}')).ok_or("header is not a {…} dict")?;
    let mut items = Vec::new();
    let mut rest = body.trim_start();
    while !rest.is_empty() {
        let (key, after) = quoted_prefix(rest).ok_or("header: a key is not a quoted string")?;
        let after = after.trim_start().strip_prefix(':').ok_or("header: no ':' after a key")?.trim_start();
        let len = match after.chars().next() {
            Some('\'' | '"') => quoted_prefix(after).map(|(v, _)| v.len() + 2),
            Some('(') => after.find(')').map(|i| i + 1),
            _ => Some(after.find(',').unwrap_or(after.len())),
        }
        .ok_or("header: a value is not closed")?;
        items.push((key, after[..len].trim_end()));
        let after = after[len..].trim_start();
        rest = match after.strip_prefix(',') {
            Some(r) => r.trim_start(),
            None if after.is_empty() => after,
            None => return Err("header: items are not separated by ','".into()),
        };
    }
    Ok(items)
}

/// The text inside a leading `'…'` or `"…"` and what follows it.
fn quoted_prefix(s: &str) -> Option<(&str, &str)> {
    let q = s.chars().next().filter(|&c| c == '\'' || c == '"')?;
    let end = s[1..].find(q)? + 1;
    Some((&s[1..end], &s[end + 1..]))
}

/// Reads a `.npy` matrix and its ids sidecar.
fn read_npy(path: &Path) -> Result<DistMatrix> {
    let ids_path = npy_ids_path(path);
    let ids: NpyIds = io::read_json(&ids_path)?;
    if ids.format_version > NPY_IDS_VERSION {
        return Err(Error::format(
            &ids_path,
            1,
            format!("format_version {} is newer than this reader's {NPY_IDS_VERSION}", ids.format_version),
        ));
    }
    let bytes = io::read_bytes(path)?;
    let bad = |msg: String| Error::format(path, 0, msg);
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(bad("not a .npy file (no \\x93NUMPY magic)".into()));
    }
    let (hlen, start) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => (u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize, 12),
        v => return Err(bad(format!(".npy version {v} is not read (1, 2 or 3)"))),
    };
    let dict = bytes
        .get(start..start + hlen)
        .and_then(|h| std::str::from_utf8(h).ok())
        .ok_or_else(|| bad("truncated or non-text .npy header".into()))?;
    let (width, r, c) = parse_npy_dict(dict).map_err(bad)?;
    let data_bytes = &bytes[start + hlen..];
    if Some(data_bytes.len()) != r.checked_mul(c).and_then(|x| x.checked_mul(width)) {
        return Err(bad(format!("{} data bytes for a {r}×{c} array of {width}-byte values", data_bytes.len())));
    }
    let rows = ids.rows.unwrap_or_else(|| ids.cols.clone());
    if rows.len() != r || ids.cols.len() != c {
        return Err(Error::format(
            &ids_path,
            1,
            format!("{} row and {} column ids for a {r}×{c} array in {}", rows.len(), ids.cols.len(), path.display()),
        ));
    }
    // An id twice would make two motions one (nncluster would list it twice
    // in a cluster), as the CSV header refuses.
    for (key, list) in [("cols", &ids.cols), ("rows", &rows)] {
        if let Some(id) = repeated_id(list) {
            return Err(Error::format(&ids_path, 1, format!("{key} repeats the id '{}'", clipped(id))));
        }
    }
    let data: Vec<f64> = if width == 4 {
        data_bytes.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64).collect()
    } else {
        data_bytes.chunks_exact(8).map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes"))).collect()
    };
    if let Some(k) = data.iter().position(|v| v.is_nan() || *v < 0.0) {
        return Err(bad(format!(
            "row {}, column {}: distance {} is not ≥ 0",
            k / c.max(1) + 1,
            k % c.max(1) + 1,
            data[k]
        )));
    }
    Ok(DistMatrix { cols: ids.cols, rows, data })
}

/// The first id of `ids` that appeared before it.
fn repeated_id(ids: &[String]) -> Option<&str> {
    let mut seen = std::collections::HashSet::new();
    ids.iter().find(|id| !seen.insert(id.as_str())).map(String::as_str)
}

fn csv_io(e: csv::Error) -> std::io::Error {
    std::io::Error::other(e)
}

fn csv_err(path: &Path, e: csv::Error) -> Error {
    let line = e.position().map_or(0, |p| p.line() as usize);
    match e.into_kind() {
        csv::ErrorKind::Io(ioe) => Error::io(path, ioe),
        // Its Debug form is a dump of positions; the line is already named.
        csv::ErrorKind::Utf8 { err, .. } => {
            Error::format(path, line, format!("field {} is not UTF-8 text", err.field() + 1))
        }
        kind => Error::format(path, line, format!("{kind:?}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ExitCode;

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
        // Saved again by a spreadsheet, with a byte-order mark.
        std::fs::write(&p, format!("\u{feff}{text}")).unwrap();
        assert_eq!(DistMatrix::read_square(&p).unwrap(), m);
    }

    /// Values that f32 holds exactly come back bit for bit; the header is
    /// the NPY 1.0 one numpy writes for the same array (64-byte aligned).
    #[test]
    fn npy_round_trip_and_header() {
        let dir = std::env::temp_dir().join(format!("mm-npy-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let ids: Vec<String> = ["a.bvh", "b,c.bvh", "d"].iter().map(|s| s.to_string()).collect();
        let data = vec![0.0, 0.5, 0.25, 0.5, 0.0, f64::INFINITY, 0.25, 1.0 / 1024.0, 0.0];
        let m = DistMatrix::square(ids.clone(), data);
        let p = dir.join("m.npy");
        m.write(&p).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        assert_eq!(bytes.len(), 128 + 9 * 4);
        let header = std::str::from_utf8(&bytes[10..128]).unwrap();
        assert!(header.starts_with("{'descr': '<f4', 'fortran_order': False, 'shape': (3, 3), }"), "{header}");
        assert!(header.ends_with(" \n"));
        assert_eq!(DistMatrix::read_square(&p).unwrap(), m);
        let side: serde_json::Value = serde_json::from_slice(&std::fs::read(npy_ids_path(&p)).unwrap()).unwrap();
        assert_eq!(side, serde_json::json!({"format_version": 1, "cols": ids}));
        // A shard: its rows are listed.
        let shard = DistMatrix { rows: vec!["d".into()], cols: ids.clone(), data: vec![0.25, 0.125, 0.0] };
        shard.write(&p).unwrap();
        assert_eq!(DistMatrix::read(&p).unwrap(), shard);
        // f64 values are rounded to f32.
        let m = DistMatrix::square(vec!["x".into()], vec![0.1]);
        m.write(&p).unwrap();
        assert_eq!(DistMatrix::read(&p).unwrap().data, vec![0.1f32 as f64]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_npy_files_are_named() {
        let dir = std::env::temp_dir().join(format!("mm-npy-bad-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("m.npy");
        let m = DistMatrix::square(vec!["a".into(), "b".into()], vec![0.0, 1.0, 1.0, 0.0]);
        m.write(&p).unwrap();
        let good = std::fs::read(&p).unwrap();
        let header_with = |from: &str, to: &str| {
            let mut b = good.clone();
            let h = String::from_utf8(b[10..128].to_vec()).unwrap().replace(from, to);
            b.splice(10..128, h.into_bytes());
            b
        };
        let mut negative = good.clone();
        let at = negative.len() - 4;
        negative[at..].copy_from_slice(&(-1.0f32).to_le_bytes());
        for (bytes, want) in [
            (b"not numpy".to_vec(), "magic"),
            (good[..good.len() - 1].to_vec(), "data bytes"),
            (header_with("<f4", ">f4"), "element type"),
            (header_with("False", "True "), "Fortran"),
            (header_with("(2, 2)", "(4,)  "), "2-D"),
            (header_with("'shape': (2, 2), ", "'shape': (2, 2), 'x': 1, "), "unknown key 'x'"),
            (
                header_with("'fortran_order': False, ", "'shape': (3, 3), 'fortran_order': False, "),
                "'shape' is given twice",
            ),
            (header_with("'descr': '<f4', ", "'descr': '<f4'; "), "separated by ','"),
            (negative, "row 2, column 2"),
        ] {
            std::fs::write(&p, &bytes).unwrap();
            let e = DistMatrix::read(&p).expect_err(want);
            assert_eq!(e.exit_code(), 2, "{e}");
            assert!(e.to_string().contains(want) && e.to_string().contains("m.npy"), "{want}: {e}");
        }
        std::fs::write(&p, &good).unwrap();
        std::fs::write(npy_ids_path(&p), r#"{"format_version": 1, "cols": ["a", "b", "c"]}"#).unwrap();
        let e = DistMatrix::read(&p).unwrap_err().to_string();
        assert!(e.contains("m.npy.ids.json:1: 3 row and 3 column ids for a 2×2 array"), "{e}");
        std::fs::write(npy_ids_path(&p), r#"{"format_version": 1, "cols": ["a", "a"]}"#).unwrap();
        let e = DistMatrix::read(&p).unwrap_err();
        assert_eq!(e.exit_code(), 2, "{e}");
        assert!(e.to_string().contains("m.npy.ids.json:1: cols repeats the id 'a'"), "{e}");
        std::fs::write(npy_ids_path(&p), r#"{"format_version": 1, "cols": ["a", "b"], "rows": ["b", "b"]}"#).unwrap();
        assert!(DistMatrix::read(&p).unwrap_err().to_string().contains("rows repeats the id 'b'"));
        std::fs::write(npy_ids_path(&p), r#"{"format_version": 9, "cols": ["a", "b"]}"#).unwrap();
        assert!(DistMatrix::read(&p).unwrap_err().to_string().contains("format_version 9 is newer"));
        std::fs::remove_dir_all(&dir).unwrap();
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
        std::fs::write(&p, b"id,a,b\na,0,1\nb,1,\xff0\n").unwrap();
        let err = DistMatrix::read(&p).unwrap_err();
        assert_eq!(err.exit_code(), 2);
        assert!(err.to_string().ends_with(".csv:3: field 3 is not UTF-8 text"), "{err}");
    }
}
