//! Parse throughput of the BVH and AMC readers, in MB/s of file text.
//!
//! ```text
//! cargo run --release -p mocap-parse --example parse_bench -- ../shared/data/*/
//! ```
//!
//! Every `.bvh`/`.amc` under the given folders is read into memory first, so
//! the disk is not measured; ASF skeletons are parsed once up front (they
//! are a few kB). Each pass parses every file into the clip model (Euler to
//! quaternions included); the best of several passes is reported, single
//! threaded and on all rayon threads, plus the same with forward kinematics.
//! On a shared machine wall time also counts other jobs' time slices, so the
//! single-thread figure is also given per CPU-second of the benchmark's own
//! thread (Linux schedstat), and a baseline (counting newlines) shows how
//! fast the machine walks bytes at all.
//!
//! Two modes for working on the readers:
//!
//! * `--once bvh|amc|all DIR…` parses each file of the subset once, with
//!   forward kinematics, and prints nothing else: a fixed workload for
//!   `valgrind --tool=callgrind`, whose instruction counts do not depend on
//!   the machine's load as timings do.
//! * `--digest DIR…` prints an FNV-1a hash of the bits of every clip's
//!   local rotations and translations and of the FK world transforms, per
//!   subset, so a faster reader can be checked to give bit-identical
//!   results.

use mocap_parse::{asf, bvh, forward_kinematics, Clip};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

fn walk(p: &Path, out: &mut Vec<PathBuf>) {
    if p.is_dir() {
        let mut v: Vec<PathBuf> = std::fs::read_dir(p).unwrap().map(|e| e.unwrap().path()).collect();
        v.sort();
        for q in v {
            walk(&q, out);
        }
    } else if mocap_parse::fk::is_mocap_file(p) {
        out.push(p.to_path_buf());
    }
}

struct Item {
    path: PathBuf,
    text: Vec<u8>,
    asf: Option<usize>,
}

fn parse(it: &Item, asfs: &[asf::Asf]) -> Clip {
    match it.asf {
        None => bvh::parse_bvh(&it.text, &it.path).unwrap_or_else(|e| panic!("{e}")),
        Some(k) => asf::parse_amc(&it.text, &it.path, &asfs[k], 120.0).unwrap_or_else(|e| panic!("{e}")),
    }
}

/// CPU time this thread has run, from Linux's schedstat (0 elsewhere).
fn thread_cpu_s() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next().and_then(|v| v.parse::<f64>().ok()))
        .map_or(0.0, |ns| ns * 1e-9)
}

/// Best wall time and best thread CPU time over `passes` runs of `f`.
fn best_of(passes: usize, mut f: impl FnMut() -> usize) -> (f64, f64) {
    let (mut wall, mut cpu) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..passes {
        let (t, c) = (Instant::now(), thread_cpu_s());
        std::hint::black_box(f());
        wall = wall.min(t.elapsed().as_secs_f64());
        cpu = cpu.min(thread_cpu_s() - c);
    }
    (wall, cpu)
}

/// FNV-1a over the bits of every number of a clip and its FK.
fn digest(h: &mut u64, clip: &Clip) {
    let fk = forward_kinematics(clip);
    let mut eat = |v: f64| {
        for byte in v.to_bits().to_le_bytes() {
            *h = (*h ^ byte as u64).wrapping_mul(0x100_0000_01b3);
        }
    };
    for q in clip.local_rot.iter().chain(&fk.world_rot) {
        q.to_array().into_iter().for_each(&mut eat);
    }
    for t in clip.local_trans.iter().chain(&fk.world_pos) {
        t.to_array().into_iter().for_each(&mut eat);
    }
}

enum Mode {
    Bench,
    Once(Option<bool>),
    Digest,
}

fn main() {
    let mut args: Vec<std::ffi::OsString> = std::env::args_os().skip(1).collect();
    let mode = match args.first().and_then(|a| a.to_str()) {
        Some("--once") => {
            let sel = match args.get(1).and_then(|a| a.to_str()) {
                Some("bvh") => Some(false),
                Some("amc") => Some(true),
                Some("all") => None,
                _ => {
                    eprintln!("usage: parse_bench --once bvh|amc|all DIR…");
                    std::process::exit(2);
                }
            };
            args.drain(..2);
            Mode::Once(sel)
        }
        Some("--digest") => {
            args.remove(0);
            Mode::Digest
        }
        _ => Mode::Bench,
    };
    let dirs: Vec<PathBuf> = args.into_iter().map(PathBuf::from).collect();
    if dirs.is_empty() {
        eprintln!("usage: parse_bench [--once bvh|amc|all | --digest] DIR…   (e.g. ../shared/data/*/)");
        std::process::exit(2);
    }
    let mut files = Vec::new();
    for d in &dirs {
        walk(d, &mut files);
    }
    let mut asf_index: BTreeMap<PathBuf, usize> = BTreeMap::new();
    let mut asfs = Vec::new();
    let mut items = Vec::new();
    for path in files {
        let text = std::fs::read(&path).unwrap();
        let is_bvh = path.extension().unwrap().eq_ignore_ascii_case("bvh");
        let asf = if is_bvh {
            None
        } else {
            let a = asf::find_asf(&path).unwrap_or_else(|| panic!("no ASF for {}", path.display()));
            Some(*asf_index.entry(a.clone()).or_insert_with(|| {
                asfs.push(asf::read_asf(&a).unwrap_or_else(|e| panic!("{e}")));
                asfs.len() - 1
            }))
        };
        items.push(Item { path, text, asf });
    }
    let in_subset = |i: &Item, sel: Option<bool>| sel.is_none_or(|amc| i.asf.is_some() == amc);
    match mode {
        Mode::Bench => {}
        Mode::Once(sel) => {
            let frames: usize =
                items.iter().filter(|i| in_subset(i, sel)).map(|i| forward_kinematics(&parse(i, &asfs)).frames()).sum();
            println!("{frames} frames");
            return;
        }
        Mode::Digest => {
            for (label, sel) in [("bvh", Some(false)), ("amc", Some(true))] {
                let mut h = 0xcbf2_9ce4_8422_2325u64;
                let mut n = 0;
                for i in items.iter().filter(|i| in_subset(i, sel)) {
                    digest(&mut h, &parse(i, &asfs));
                    n += 1;
                }
                println!("{label}: {n} files, digest {h:016x}");
            }
            return;
        }
    }
    let mb =
        |sel: &dyn Fn(&Item) -> bool| items.iter().filter(|i| sel(i)).map(|i| i.text.len()).sum::<usize>() as f64 / 1e6;
    println!(
        "parse_bench: {} files, {:.1} MB ({:.1} MB BVH, {:.1} MB AMC), {} threads",
        items.len(),
        mb(&|_| true),
        mb(&|i| i.asf.is_none()),
        mb(&|i| i.asf.is_some()),
        rayon::current_num_threads()
    );
    let passes = 3;
    // Calibration: how fast this machine merely walks the bytes. On a
    // shared or throttled machine every figure below scales with it.
    let (t1, c1) = best_of(passes, || items.iter().map(|i| i.text.iter().filter(|&&c| c == b'\n').count()).sum());
    println!(
        "baseline: counting newlines  single thread {:7.1} MB/s ({:7.1} MB per CPU-second)",
        mb(&|_| true) / t1,
        mb(&|_| true) / c1
    );
    for (label, sel) in [("bvh", Some(false)), ("amc", Some(true)), ("all", None)] {
        let subset: Vec<&Item> = items.iter().filter(|i| in_subset(i, sel)).collect();
        if subset.is_empty() {
            continue;
        }
        let bytes = subset.iter().map(|i| i.text.len()).sum::<usize>() as f64 / 1e6;
        let (t1, c1) = best_of(passes, || subset.iter().map(|i| parse(i, &asfs).frames).sum());
        let (tn, _) = best_of(passes, || subset.par_iter().map(|i| parse(i, &asfs).frames).sum());
        println!(
            "{label:>4} parse        single thread {:7.1} MB/s ({:7.1} MB per CPU-second)   all threads {:7.1} MB/s",
            bytes / t1,
            bytes / c1,
            bytes / tn
        );
        let fk = |i: &&Item| forward_kinematics(&parse(i, &asfs)).frames();
        let (t1, c1) = best_of(passes, || subset.iter().map(fk).sum());
        let (tn, _) = best_of(passes, || subset.par_iter().map(fk).sum());
        println!(
            "{label:>4} parse + FK   single thread {:7.1} MB/s ({:7.1} MB per CPU-second)   all threads {:7.1} MB/s",
            bytes / t1,
            bytes / c1,
            bytes / tn
        );
    }
}
