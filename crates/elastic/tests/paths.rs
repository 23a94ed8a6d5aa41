//! Every kernel path this CPU runs gives the scalar path's distances bit
//! for bit, and the plain f64 references' (`elastic_match`, `dtw_reference`,
//! `nn_reference`) to 1e-5 relative, on random and real sequences; early
//! abandoning is exact on every path. A path the CPU lacks shows as
//! ignored with the reason (flags from `build.rs`).

use elastic::kernel::Path;
use elastic::{
    distance_bounded_on, dtw_reference, elastic_match, nn_reference, prepare, Batch, Frames, MatchParams, Metric, Seq,
};
use elastic::{Threshold, DEFAULT_RHO};
use motion_model::rng::SplitMix64;
use motion_model::LevelSel;

/// One test per path, named after it: a path this CPU lacks shows as
/// ignored with the reason (flags from `build.rs`); `data` tests are all
/// ignored unless the real data is there (`scripts/test.sh` runs them with
/// `--include-ignored`, and then a path the CPU lacks prints "not run").
macro_rules! per_path {
    ($check:ident) => {
        per_path!($check, cpu_lacks_avx512 "CPU lacks avx512f", cpu_lacks_avx2 "CPU lacks avx2+fma",
            cpu_lacks_neon "not an aarch64 CPU", any() "");
    };
    ($check:ident, data) => {
        per_path!($check, all() "needs MOCAP_DATA", all() "needs MOCAP_DATA", all() "needs MOCAP_DATA",
            all() "needs MOCAP_DATA");
    };
    ($check:ident, $f512:meta $w512:literal, $f256:meta $w256:literal, $fneon:meta $wneon:literal,
     $fscalar:meta $wscalar:literal) => {
        mod $check {
            use elastic::kernel::Path;
            #[test]
            #[cfg_attr($f512, ignore = $w512)]
            fn avx512() {
                super::$check(Path::Avx512)
            }
            #[test]
            #[cfg_attr($f256, ignore = $w256)]
            fn avx2() {
                super::$check(Path::Avx2)
            }
            #[test]
            #[cfg_attr($fneon, ignore = $wneon)]
            fn neon() {
                super::$check(Path::Neon)
            }
            #[test]
            #[cfg_attr($fscalar, ignore = $wscalar)]
            fn scalar() {
                super::$check(Path::Scalar)
            }
        }
    };
}

/// Whether `path` runs here; if not (a test of it run with
/// `--include-ignored`), says so.
fn runs(path: Path, what: &str) -> bool {
    match path.missing() {
        None => true,
        Some(why) => {
            println!("kernel path {path}, {what}: not run ({why})");
            eprintln!("kernel path {path}, {what}: not run ({why})");
            false
        }
    }
}

fn reference(a: &Seq, b: &Seq, p: &MatchParams, fast: f64) -> f64 {
    match p.metric {
        Metric::Elastic => elastic_match(a, b, p.threshold, p.normalise),
        Metric::Dtw => dtw_reference(a, b),
        Metric::Nn => nn_reference(a, b, p.normalise),
        // NC has no kernel: the same code on every path.
        Metric::Nc => fast,
    }
}

/// Compares `path` with the scalar path and the references over every pair
/// of `seqs`, every metric and both normalisations; returns the pairs checked.
fn compare(path: Path, seqs: &[Seq], what: &str) -> usize {
    let mut checked = 0;
    let mut worst = 0.0f64;
    for metric in Metric::ALL {
        for (normalise, threshold) in [(true, Threshold::Relative(DEFAULT_RHO)), (false, Threshold::Absolute(1.5))] {
            let p = MatchParams { metric, normalise, threshold, ..MatchParams::default() };
            for a in seqs {
                for b in seqs {
                    let d = distance_bounded_on(path, a, b, &p, f64::INFINITY).unwrap();
                    let s = distance_bounded_on(Path::Scalar, a, b, &p, f64::INFINITY).unwrap();
                    assert_eq!(d.to_bits(), s.to_bits(), "{what}, {metric}: {path} {d} vs scalar {s}");
                    let r = reference(a, b, &p, d);
                    let rel = (d - r).abs() / r.max(1e-12);
                    worst = worst.max(rel);
                    assert!(rel <= 1e-5 || (r == 0.0 && d == 0.0), "{what}, {metric}: {path} {d} vs reference {r}");
                    // Abandoning is exact on every path: a bound at or
                    // above the distance gives its bits (the bounded
                    // programme of a pair with a side over SHORT frames is
                    // other code than the unbounded one; shorter pairs,
                    // as in the 12-frame set, run unbounded and compare),
                    // any bound below abandons, wherever the rows cross it.
                    for above in [d, d * 2.0, f64::MAX] {
                        let got = distance_bounded_on(path, a, b, &p, above).map(f64::to_bits);
                        assert_eq!(got, Some(d.to_bits()), "{what}, {metric}: bound {above}");
                    }
                    if d > 0.0 {
                        for below in [d * (1.0 - 1e-12), d * 0.9, d * 0.5, d * 0.1] {
                            assert_eq!(distance_bounded_on(path, a, b, &p, below), None, "{what}, {metric}");
                        }
                    }
                    checked += 1;
                }
            }
        }
    }
    eprintln!(
        "kernel path {path}, {what}: {checked} distances, worst relative difference to the f64 references {worst:e}"
    );
    checked
}

fn random_seqs(rng: &mut SplitMix64, count: usize, dim: usize, max_len: usize) -> Vec<Seq> {
    (0..count)
        .map(|_| {
            let len = 1 + rng.below(max_len);
            let rows: Vec<Vec<f64>> = (0..len).map(|_| (0..dim).map(|_| rng.normal()).collect()).collect();
            Seq::from_rows(&rows)
        })
        .collect()
}

fn random_sequences(path: Path) {
    if !runs(path, "random sequences") {
        return;
    }
    let mut rng = SplitMix64::new(2026);
    for (dim, count, max_len) in [(1, 8, 12), (9, 8, 40), (51, 7, 70), (60, 5, 150)] {
        let seqs = random_seqs(&mut rng, count, dim, max_len);
        assert!(compare(path, &seqs, &format!("random, {dim} dims")) > 0);
    }
}
per_path!(random_sequences);

fn real_sequences(path: Path) {
    let dir = motion_model::testdata::need_data_set("bandai-namco-1");
    if !runs(path, "real sequences") {
        return;
    }
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "bvh"))
        .collect();
    files.sort();
    let lib: Vec<_> = files
        .iter()
        .step_by(29)
        .map(|f| {
            let m = mocap_parse::parse_motion(f, &mocap_parse::ParseOptions::default()).unwrap();
            let k = keyframe::extract(&m, &keyframe::KeyframeParams::default()).unwrap();
            (m, k)
        })
        .collect();
    assert!(lib.len() >= 6);
    for (sel, frames, count) in [
        (LevelSel::Body, Frames::Keyframes, lib.len()),
        (LevelSel::Level(motion_model::Level::L3), Frames::Keyframes, lib.len()),
        (LevelSel::Body, Frames::All, 3),
    ] {
        let p = MatchParams { frames, ..MatchParams::default() };
        let seqs: Vec<Seq> = lib.iter().take(count).map(|(m, k)| prepare(m, k, sel, &p)).collect();
        compare(path, &seqs, &format!("real {sel} {frames:?}"));
    }
}
per_path!(real_sequences, data);

/// One query against the whole library at once (`Batch`, members packed
/// into one stream of tile columns) gives the per-pair distances bit for
/// bit and the f64 reference's to 1e-5, every member outside the skipped
/// range computed and every one inside it left untouched; returns the
/// distances checked.
fn compare_batch(path: Path, seqs: &[Seq], what: &str) -> usize {
    let mut checked = 0;
    let n = seqs.len();
    for metric in [Metric::Elastic, Metric::Dtw] {
        for (normalise, threshold) in [(true, Threshold::Relative(DEFAULT_RHO)), (false, Threshold::Absolute(1.5))] {
            let p = MatchParams { metric, normalise, threshold, ..MatchParams::default() };
            let batch = Batch::new(seqs, &p);
            for (i, q) in seqs.iter().enumerate() {
                // No skip, the lower triangle (as `matrix` asks), a cut inside.
                for skip in [0..0, 0..i, i / 3..i + 1] {
                    let mut row = vec![-1.0; n];
                    batch.row_on(path, q, skip.clone(), &mut row);
                    for (j, &d) in row.iter().enumerate() {
                        if skip.contains(&j) {
                            assert_eq!(d, -1.0, "{what}: {path} wrote skipped member {j}");
                            continue;
                        }
                        let s = distance_bounded_on(Path::Scalar, q, &seqs[j], &p, f64::INFINITY).unwrap();
                        assert_eq!(d.to_bits(), s.to_bits(), "{what}, {metric}, {i}→{j}: batched {path} {d} vs {s}");
                        let r = reference(q, &seqs[j], &p, d);
                        assert!((d - r).abs() <= 1e-5 * r.max(1e-12), "{what}, {metric}: batched {d} vs reference {r}");
                        checked += 1;
                    }
                }
            }
        }
    }
    eprintln!("kernel path {path}, batched rows, {what}: {checked} distances equal the per-pair ones");
    checked
}

fn batched_rows_on_random_sequences(path: Path) {
    if !runs(path, "batched rows, random sequences") {
        return;
    }
    let mut rng = SplitMix64::new(2027);
    // Short members (many to a stream, every padding), long ones (alone or
    // two to a stream) and a mixture.
    for (dim, count, max_len) in [(1, 12, 12), (9, 20, 40), (51, 14, 70), (15, 6, 200)] {
        let seqs = random_seqs(&mut rng, count, dim, max_len);
        assert!(compare_batch(path, &seqs, &format!("random, {dim} dims")) > 0);
    }
}
per_path!(batched_rows_on_random_sequences);

fn batched_rows_on_real_sequences(path: Path) {
    let dir = motion_model::testdata::need_data_set("bandai-namco-1");
    if !runs(path, "batched rows, real sequences") {
        return;
    }
    let files = motion_model::testdata::file_names(&dir);
    let lib: Vec<_> = files
        .iter()
        .filter(|f| f.ends_with(".bvh"))
        .step_by(11)
        .map(|f| {
            let m = mocap_parse::parse_motion(&dir.join(f), &mocap_parse::ParseOptions::default()).unwrap();
            let k = keyframe::extract(&m, &keyframe::KeyframeParams::default()).unwrap();
            (m, k)
        })
        .collect();
    assert!(lib.len() >= 12);
    for sel in [LevelSel::Body, LevelSel::Level(motion_model::Level::L3)] {
        let p = MatchParams::default();
        let seqs: Vec<Seq> = lib.iter().map(|(m, k)| prepare(m, k, sel, &p)).collect();
        compare_batch(path, &seqs, &format!("real {sel} key-frames"));
    }
}
per_path!(batched_rows_on_real_sequences, data);
