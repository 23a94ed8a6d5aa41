//! The labels CSV (docs/formats.md): which content each mocap file shows.

use crate::error::ParseError;
use motion_model::clipped;
use std::collections::BTreeMap;
use std::path::Path;

/// Reads a labels CSV: a header with `file` and `label` columns (others
/// allowed), one row per file. Errors name the file and 1-based line; a file
/// listed twice is an error.
pub fn read_labels(path: &Path) -> Result<BTreeMap<String, String>, ParseError> {
    parse_labels(&crate::error::read_input(path)?, path)
}

/// [`read_labels`] on the file's bytes; `path` names it in errors.
pub fn parse_labels(bytes: &[u8], path: &Path) -> Result<BTreeMap<String, String>, ParseError> {
    let mut rdr = csv::ReaderBuilder::new().flexible(false).trim(csv::Trim::All).from_reader(bytes);
    let header = rdr.headers().map_err(|e| csv_error(path, &e))?.clone();
    // A spreadsheet's UTF-8 byte-order mark must not hide the first column.
    let col = |name: &str| header.iter().position(|h| h.trim_start_matches('\u{feff}').eq_ignore_ascii_case(name));
    let (Some(fc), Some(lc)) = (col("file"), col("label")) else {
        return Err(ParseError::syntax(
            path,
            1,
            format!(
                "labels header must contain 'file' and 'label' columns, got '{}'",
                clipped(&header.iter().collect::<Vec<_>>().join(","))
            ),
        ));
    };
    let mut out = BTreeMap::new();
    let mut first_line: BTreeMap<String, u64> = BTreeMap::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| csv_error(path, &e))?;
        let line = rec.position().map_or(0, |p| p.line()) as usize;
        let (file, label) = (rec.get(fc).unwrap_or(""), rec.get(lc).unwrap_or(""));
        if file.is_empty() || label.is_empty() {
            return Err(ParseError::syntax(path, line, "empty 'file' or 'label'"));
        }
        if let Some(first) = first_line.insert(file.to_string(), line as u64) {
            let msg = format!("'{}' is labelled twice (first at line {first})", clipped(file));
            return Err(ParseError::syntax(path, line, msg));
        }
        out.insert(file.to_string(), label.to_string());
    }
    Ok(out)
}

fn csv_error(path: &Path, e: &csv::Error) -> ParseError {
    let line = e.position().map_or(1, |p| p.line() as usize);
    let msg = match e.kind() {
        csv::ErrorKind::UnequalLengths { expected_len, len, .. } => {
            format!("row has {len} fields, the header has {expected_len}")
        }
        csv::ErrorKind::Utf8 { .. } => "not UTF-8".to_string(),
        _ => e.to_string(),
    };
    ParseError::syntax(path, line, msg)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn labels_file(text: &str) -> (tempfile::TempDir, PathBuf) {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("labels.csv");
        std::fs::write(&p, text).unwrap();
        (d, p)
    }

    #[test]
    fn labels_read_with_extra_columns_and_errors_name_the_line() {
        let (_d, p) = labels_file("take,file,label\n1,a.bvh,walk\n2,\"b,c.bvh\",run\n");
        let l = read_labels(&p).unwrap();
        assert_eq!(l.len(), 2);
        assert_eq!(l["b,c.bvh"], "run");
        let (_d, p) = labels_file("file,label\na.bvh,walk\nb.bvh\n");
        let e = read_labels(&p).unwrap_err().to_string();
        assert!(e.contains("labels.csv:3:"), "{e}");
        let (_d, p) = labels_file("name,label\na.bvh,walk\n");
        assert!(read_labels(&p).unwrap_err().to_string().contains("labels.csv:1:"));
        let (_d, p) = labels_file("\u{feff}file,label\r\nc.bvh,jump\r\n");
        assert_eq!(read_labels(&p).unwrap()["c.bvh"], "jump");
        let (_d, p) = labels_file("file,label\na.bvh,walk\na.bvh,run\n");
        let e = read_labels(&p).unwrap_err().to_string();
        assert!(e.contains(":3:") && e.contains("first at line 2"), "{e}");
    }
}
