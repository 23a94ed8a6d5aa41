//! The labels CSV (docs/formats.md): a header with a `file` column and
//! any others (`label`, `actor`, `style`, …), one row per mocap file.
//! `mocap-parse` reads its `label` column, `tune` a grouping column; both
//! read it here, so a file means the same to both.

use crate::{clipped, Error};
use std::collections::BTreeMap;
use std::path::Path;

/// Column `name` of a labels CSV (its bytes; `path` names it in errors) by
/// file: `None` when the header has no such column. Header names match
/// without case and past a spreadsheet's UTF-8 byte-order mark. Refused,
/// naming the line: no `file` column, `file` or `name` named twice in the
/// header, a row of another length than the header, an empty file or
/// value, a file listed twice.
pub fn column_by_file(bytes: &[u8], path: &Path, name: &str) -> Result<Option<BTreeMap<String, String>>, Error> {
    let mut rdr = csv::ReaderBuilder::new().flexible(false).trim(csv::Trim::All).from_reader(bytes);
    let header = rdr.headers().map_err(|e| csv_error(path, &e))?.clone();
    let Some(fc) = column(&header, "file", path)? else {
        let got = clipped(&header.iter().collect::<Vec<_>>().join(",")).into_owned();
        return Err(Error::format(path, 1, format!("the header has no 'file' column: '{got}'")));
    };
    let Some(vc) = column(&header, name, path)? else { return Ok(None) };
    let mut out = BTreeMap::new();
    let mut first_line: BTreeMap<String, u64> = BTreeMap::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| csv_error(path, &e))?;
        let line = rec.position().map_or(0, |p| p.line());
        let (file, value) = (rec.get(fc).unwrap_or(""), rec.get(vc).unwrap_or(""));
        if file.is_empty() || value.is_empty() {
            return Err(Error::format(path, line as usize, format!("empty 'file' or '{name}'")));
        }
        // A file listed twice would take its last row's value without a word.
        if let Some(first) = first_line.insert(file.to_string(), line) {
            let msg = format!("'{}' is listed twice (first at line {first})", clipped(file));
            return Err(Error::format(path, line as usize, msg));
        }
        out.insert(file.to_string(), value.to_string());
    }
    Ok(Some(out))
}

/// The index of the header's column `name`; a name given to two columns is
/// refused (which one the user meant cannot be told).
fn column(header: &csv::StringRecord, name: &str, path: &Path) -> Result<Option<usize>, Error> {
    let mut found =
        header.iter().enumerate().filter(|(_, h)| h.trim_start_matches('\u{feff}').eq_ignore_ascii_case(name));
    match (found.next(), found.next()) {
        (Some((a, _)), Some((b, _))) => Err(Error::format(
            path,
            1,
            format!("the header names '{}' twice (columns {} and {})", clipped(name), a + 1, b + 1),
        )),
        (first, _) => Ok(first.map(|(i, _)| i)),
    }
}

fn csv_error(path: &Path, e: &csv::Error) -> Error {
    let line = e.position().map_or(1, |p| p.line() as usize);
    let msg = match e.kind() {
        csv::ErrorKind::UnequalLengths { expected_len, len, .. } => {
            format!("row has {len} fields, the header has {expected_len}")
        }
        csv::ErrorKind::Utf8 { .. } => "not UTF-8".to_string(),
        _ => e.to_string(),
    };
    Error::format(path, line, msg)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(text: &str, name: &str) -> Result<Option<BTreeMap<String, String>>, String> {
        column_by_file(text.as_bytes(), Path::new("labels.csv"), name).map_err(|e| e.to_string())
    }

    #[test]
    fn a_column_is_read_by_file_and_errors_name_the_line() {
        let l = read("take,file,label\n1,a.bvh,walk\n2,\"b,c.bvh\",run\n", "label").unwrap().unwrap();
        assert_eq!((l.len(), l["b,c.bvh"].as_str()), (2, "run"));
        assert_eq!(read("file,label\na.bvh,walk\n", "actor").unwrap(), None);
        assert_eq!(read("\u{feff}FILE,Label\r\nc.bvh,jump\r\n", "label").unwrap().unwrap()["c.bvh"], "jump");
        let e = read("file,label\na.bvh,walk\nb.bvh\n", "label").unwrap_err();
        assert!(e.starts_with("labels.csv:3: row has 1 fields, the header has 2"), "{e}");
        let e = read("name,label\na.bvh,walk\n", "label").unwrap_err();
        assert!(e.starts_with("labels.csv:1: the header has no 'file' column"), "{e}");
        let e = read("file,label\na.bvh,walk\na.bvh,run\n", "label").unwrap_err();
        assert_eq!(e, "labels.csv:3: 'a.bvh' is listed twice (first at line 2)");
        let e = read("file,label\na.bvh,\n", "label").unwrap_err();
        assert_eq!(e, "labels.csv:2: empty 'file' or 'label'");
    }

    #[test]
    fn a_column_named_twice_is_refused() {
        let e = read("file,file,label\na.bvh,b.bvh,walk\n", "label").unwrap_err();
        assert_eq!(e, "labels.csv:1: the header names 'file' twice (columns 1 and 2)");
        let e = read("file,label,Label\na.bvh,walk,run\n", "label").unwrap_err();
        assert_eq!(e, "labels.csv:1: the header names 'label' twice (columns 2 and 3)");
        // A column not asked for may repeat: it is not read.
        assert!(read("file,label,x,x\na.bvh,walk,1,2\n", "label").is_ok());
    }
}
