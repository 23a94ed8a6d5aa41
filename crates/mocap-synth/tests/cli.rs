//! The `mocap-synth` binary: what it writes, what it says, how it fails.

use std::path::Path;
use std::process::{Command, Output};

fn synth(args: &[&str], out: Option<&Path>) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_mocap-synth"));
    c.args(args);
    if let Some(o) = out {
        c.arg("-o").arg(o);
    }
    c.output().unwrap()
}

fn tmp() -> tempfile::TempDir {
    tempfile::Builder::new().prefix("synth-cli-").tempdir().unwrap()
}

#[test]
fn writes_the_library_into_a_new_folder_and_says_so() {
    let t = tmp();
    let dir = t.path().join("lib/nested");
    let out = synth(&["--seed", "7", "--per-class", "2", "--fps", "24"], Some(&dir));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(out.stdout.is_empty(), "stdout stays clean");
    assert!(err.contains("16 clips") && err.contains("labels.csv"), "{err}");
    let labels = std::fs::read_to_string(dir.join("labels.csv")).unwrap();
    assert_eq!(labels.lines().count(), 17);
    assert!(labels.starts_with("file,label,style\nsynth_walk_000.bvh,walk,"));
    let bvh = std::fs::read_to_string(dir.join("synth_kick_001.bvh")).unwrap();
    assert!(bvh.contains("\nFrame Time: 0.0416666667\n"), "24 fps");
    // The binary writes what the library writes.
    let opts = mocap_synth::SynthOptions { seed: 7, per_class: 2, fps: 24.0, ..Default::default() };
    let clips = mocap_synth::plan(&opts).unwrap();
    let kick = clips.iter().find(|c| c.file == "synth_kick_001.bvh").unwrap();
    assert_eq!(bvh, mocap_synth::clip_bvh_text(kick));
}

#[test]
fn classes_can_be_chosen() {
    let t = tmp();
    let out = synth(&["--per-class", "1", "--classes", "wave,jump"], Some(t.path()));
    assert_eq!(out.status.code(), Some(0));
    let labels = std::fs::read_to_string(t.path().join("labels.csv")).unwrap();
    assert!(labels.starts_with("file,label,style\n"));
    let got: Vec<&str> = labels.lines().skip(1).map(|l| l.split(',').nth(1).unwrap()).collect();
    assert_eq!(got, ["wave", "jump"]);
}

#[test]
fn help_explains_every_option_with_an_example() {
    let out = synth(&["--help"], None);
    assert_eq!(out.status.code(), Some(0));
    let help = String::from_utf8_lossy(&out.stdout);
    for opt in [
        "--seed",
        "--per-class",
        "--fps",
        "--min-seconds",
        "--max-seconds",
        "--noise",
        "--classes",
        "--output",
        "Example: mocap-synth",
    ] {
        assert!(help.contains(opt), "--help lacks {opt}:\n{help}");
    }
}

#[test]
fn bad_options_exit_2_and_write_nothing() {
    for args in [
        vec!["--fps", "0"],
        vec!["--per-class", "0"],
        vec!["--min-seconds", "4", "--max-seconds", "3"],
        vec!["--noise", "nan"],
        vec!["--classes", "walk,moonwalk"],
        vec!["--seed", "minus-one"],
        vec!["--frobnicate"],
    ] {
        let t = tmp();
        let dir = t.path().join("out");
        let out = synth(&args, Some(&dir));
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(!dir.exists(), "{args:?} created the output folder");
    }
    let out = synth(&["--classes", "moonwalk"], Some(Path::new("x")));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("mocap-synth: error: unknown class 'moonwalk'") && err.contains("walk-back"), "{err}");
    // Missing -o is a usage error too.
    assert_eq!(synth(&[], None).status.code(), Some(2));
}

/// A file where the output folder's parent should be is the user's to fix,
/// as it is for every stage's output file (motion_model::io_exit_code).
#[test]
fn an_output_folder_under_a_file_is_bad_input() {
    let t = tmp();
    let file = t.path().join("a-file");
    std::fs::write(&file, "not a folder").unwrap();
    let out = synth(&["--per-class", "1"], Some(&file.join("sub")));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("a-file"), "names the path: {err}");
}

#[test]
fn regenerating_with_fewer_clips_removes_the_stale_ones_only() {
    let t = tmp();
    assert_eq!(synth(&["--per-class", "3"], Some(t.path())).status.code(), Some(0));
    std::fs::write(t.path().join("mine.bvh"), "keep me").unwrap();
    assert_eq!(synth(&["--per-class", "1"], Some(t.path())).status.code(), Some(0));
    let mut names: Vec<String> =
        std::fs::read_dir(t.path()).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    let labels = std::fs::read_to_string(t.path().join("labels.csv")).unwrap();
    let mut listed: Vec<String> = labels.lines().skip(1).map(|l| l.split(',').next().unwrap().to_string()).collect();
    listed.extend(["labels.csv".to_string(), "mine.bvh".to_string()]);
    listed.sort();
    assert_eq!(names, listed);
}

#[test]
fn the_bytes_do_not_depend_on_the_thread_count() {
    let (a, b) = (tmp(), tmp());
    for (dir, threads) in [(&a, "1"), (&b, "4")] {
        let out = Command::new(env!("CARGO_BIN_EXE_mocap-synth"))
            .args(["--per-class", "5", "-o"])
            .arg(dir.path())
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(0));
    }
    let read = |d: &Path| -> Vec<(String, Vec<u8>)> {
        let mut v: Vec<_> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| {
                let p = e.unwrap().path();
                (p.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read(&p).unwrap())
            })
            .collect();
        v.sort();
        v
    };
    let (fa, fb) = (read(a.path()), read(b.path()));
    assert_eq!(fa.len(), 41);
    assert!(fa == fb, "outputs differ between 1 and 4 threads");
}
