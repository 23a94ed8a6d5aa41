//! The labels CSV (docs/formats.md): which content each mocap file shows.

use crate::error::ParseError;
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
    motion_model::labels::column_by_file(bytes, path, "label")?.ok_or_else(|| {
        ParseError::syntax(path, 1, "labels header must contain 'file' and 'label' columns, it has no 'label'")
    })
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
    fn labels_are_the_label_column_and_a_missing_one_is_named() {
        // The CSV rules themselves are motion_model::labels's, tested there.
        let (_d, p) = labels_file("take,file,label\n1,a.bvh,walk\n2,\"b,c.bvh\",run\n");
        let l = read_labels(&p).unwrap();
        assert_eq!((l.len(), l["b,c.bvh"].as_str()), (2, "run"));
        let (_d, p) = labels_file("file,style\na.bvh,sad\n");
        let e = read_labels(&p).unwrap_err().to_string();
        assert!(e.contains("labels.csv:1:") && e.contains("no 'label'"), "{e}");
        let (_d, p) = labels_file("file,label\na.bvh,walk\na.bvh,run\n");
        let e = read_labels(&p).unwrap_err().to_string();
        assert!(e.contains(":3:") && e.contains("first at line 2"), "{e}");
    }
}
