//! Helpers for the end-to-end tests in `tests/tests/`: they drive the stage
//! binaries as a user would (built by `cargo build --workspace --bins`,
//! which `scripts/test.sh` runs before `cargo test --workspace`), through
//! `scripts/Makefile`, and check the files against docs/formats.md.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The workspace root.
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("tests/ has a parent").to_path_buf()
}

/// The folder holding the built binaries: the test executable lives in
/// `target/<profile>/deps/`, the binaries one level up.
pub fn bin_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("current test executable");
    let deps = exe.parent().expect("deps folder");
    deps.parent().expect("profile folder").to_path_buf()
}

/// Path of a stage binary; panics with the command that builds it.
pub fn bin(name: &str) -> PathBuf {
    let p = bin_dir().join(format!("{name}{}", std::env::consts::EXE_SUFFIX));
    assert!(
        p.is_file(),
        "{} is missing: the end-to-end tests drive the built binaries; run `cargo build --workspace --bins` \
         first (scripts/test.sh does)",
        p.display()
    );
    p
}

/// Runs a command, returning its output; panics only if it cannot start.
pub fn run(cmd: &mut Command) -> Output {
    cmd.output().unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e}"))
}

/// Runs a command and insists on exit 0, showing its stderr otherwise.
pub fn run_ok(cmd: &mut Command) -> Output {
    let out = run(cmd);
    assert!(
        out.status.success(),
        "{cmd:?} failed ({}):\n--- stdout\n{}\n--- stderr\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// `make -f scripts/Makefile` with the debug binaries and the given
/// variables (`NAME=value`), run from the repository root.
pub fn make(vars: &[String], extra: &[&str]) -> Command {
    let mut cmd = Command::new("make");
    cmd.current_dir(repo_root())
        .arg("-f")
        .arg("scripts/Makefile")
        .arg(format!("BIN={}", bin_dir().display()))
        .args(vars)
        .args(extra);
    cmd
}

/// The real-data folder for a test that needs it, marked `#[ignore =
/// "needs MOCAP_DATA"]`: the one helper of every crate's tests.
pub use motion_model::testdata::need_data;

/// A fresh, empty folder under the target dir (CI lays ../shared read-only;
/// the target dir is always writable).
pub fn clean_dir(dir: &Path) -> PathBuf {
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).unwrap_or_else(|e| panic!("cannot create {}: {e}", dir.display()));
    dir.to_path_buf()
}

/// Reads a JSON Lines file into values, naming the line that fails.
pub fn read_jsonl(path: &Path) -> Vec<Value> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| serde_json::from_str(l).unwrap_or_else(|e| panic!("{}:{}: {e}", path.display(), i + 1)))
        .collect()
}

/// Reads one JSON document.
pub fn read_json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A distance matrix CSV in the docs/formats.md shape: header `id,<ids…>`, one
/// row per id in the header's order. Returns (ids, row-major values).
pub fn read_matrix(path: &Path) -> (Vec<String>, Vec<f64>) {
    let m = motion_model::DistMatrix::read_square(path).unwrap_or_else(|e| panic!("{e}"));
    (m.cols, m.data)
}

/// Checks that `s` is well-formed XML (roxmltree parses it: one root
/// element, balanced tags, quoted attributes, known entities) whose root is
/// `<svg>`. Returns the element names in document order.
pub fn check_xml(s: &str) -> Result<Vec<String>, String> {
    let doc = roxmltree::Document::parse(s).map_err(|e| e.to_string())?;
    if doc.root_element().tag_name().name() != "svg" {
        return Err("root element is not <svg>".into());
    }
    Ok(doc.descendants().filter(|n| n.is_element()).map(|n| n.tag_name().name().to_string()).collect())
}

/// Reads an SVG file and checks it; returns its text.
pub fn read_svg(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    if let Err(e) = check_xml(&text) {
        panic!("{} is not well-formed SVG: {e}", path.display());
    }
    text
}

/// A JSON number at `path` (`a.b.c`), or a panic naming what is missing.
pub fn num(v: &Value, path: &str) -> f64 {
    let mut cur = v;
    for k in path.split('.') {
        cur = cur.get(k).unwrap_or_else(|| panic!("missing key '{path}' in {v}"));
    }
    cur.as_f64().unwrap_or_else(|| panic!("'{path}' is not a number: {cur}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xml_checker_accepts_good_and_rejects_bad() {
        assert!(check_xml(r#"<?xml version="1.0"?><svg a="1"><!-- c --><g><text>a &amp; b</text></g></svg>"#).is_ok());
        for bad in
            ["<svg><g></svg>", "<svg>a & b</svg>", "<svg><line x=1/></svg>", "<svg/><svg/>", "<g/>", "<svg>", "x<svg/>"]
        {
            assert!(check_xml(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn the_binaries_folder_is_the_profile_folder() {
        let d = bin_dir();
        assert!(d.join("deps").is_dir(), "{}", d.display());
    }
}
