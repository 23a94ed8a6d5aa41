//! Cells per second of the elastic match and of DTW on real key-frame
//! features, one thread and all threads, and — when Python's dtaidistance
//! is importable — the same DTW pairs timed with its C implementation
//! (`dtw_ndim.distance_matrix`, serial and parallel), printed as a ratio.
//!
//! A cell is one frame pair (i, j) of a compared pair of sequences: N·M
//! cells per distance (the elastic match's D_L and D_R share one table of
//! frame distances). Every pair i < j of the library is compared, as a
//! distance matrix does: on key-frames (full body and level 3) and, to show
//! the kernel on long sequences, on all frames of 16 clips. Wall times are
//! the fastest of several runs; on a shared machine the CPU-seconds of a
//! serial pass (Linux /proc) are the steadier per-core figure.
//!
//! ```text
//! cargo run --release -p elastic --example cells_bench -- $MOCAP_DATA/bandai-namco-1
//! ```

mod common;

use elastic::{distance, prepare, Frames, MatchParams, Metric, Seq};
use motion_model::{Level, LevelSel};
use rayon::prelude::*;
use std::io::Write;
use std::process::{Command, Stdio};
use std::time::Instant;

fn main() {
    let dir = common::data_dir();
    let files = common::bvh_files(&dir);
    let t = Instant::now();
    let lib: Vec<_> = files.par_iter().map(|f| common::motion_and_keyframes(f)).collect();
    let threads = rayon::current_num_threads();
    println!(
        "{} motions from {} parsed and key-framed in {:.2} s; kernel {}; {threads} threads",
        lib.len(),
        dir.display(),
        t.elapsed().as_secs_f64(),
        elastic::kernel::simd_name()
    );
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let python = python_dtai();

    let cases = [
        (LevelSel::Body, Frames::Keyframes, lib.len()),
        (LevelSel::Level(Level::L3), Frames::Keyframes, lib.len()),
        (LevelSel::Body, Frames::All, 16),
    ];
    for (sel, frames, count) in cases {
        let base = MatchParams { frames, ..MatchParams::default() };
        let lib = &lib[..count];
        let seqs: Vec<Seq> = lib.iter().map(|(m, k)| prepare(m, k, sel, &base)).collect();
        let n = seqs.len();
        let pairs: Vec<(usize, usize)> = (0..n).flat_map(|i| (i + 1..n).map(move |j| (i, j))).collect();
        let cells: f64 = pairs.iter().map(|&(i, j)| (seqs[i].len() * seqs[j].len()) as f64).sum();
        let mean_len = seqs.iter().map(Seq::len).sum::<usize>() as f64 / n as f64;
        println!(
            "\n{sel}, {}: {} features, {n} sequences of {mean_len:.1} frames on average, {} pairs, {:.3e} cells",
            if frames == Frames::All { "all frames" } else { "key-frames" },
            seqs[0].dim(),
            pairs.len(),
            cells
        );
        let mut dtw_times = (0.0, 0.0, 0.0);
        for metric in [Metric::Elastic, Metric::Dtw] {
            let p = MatchParams { metric, ..base.clone() };
            let run = || -> (f64, f64) {
                best_of(|| pairs.par_iter().map(|&(i, j)| distance(&seqs[i], &seqs[j], &p)).sum::<f64>())
            };
            let (t1, _) = one.install(run);
            let (tn, _) = run();
            let cpu = cpu_time_per_pass(|| pairs.iter().map(|&(i, j)| distance(&seqs[i], &seqs[j], &p)).sum::<f64>());
            println!(
                "  {metric:>7}: 1 thread {:.3e} cells/s ({:.3} s){}   {threads} threads {:.3e} cells/s ({:.3} s, ×{:.2})",
                cells / t1,
                t1,
                cpu.map_or(String::new(), |c| format!(", {:.3e} cells per CPU-second", cells / c)),
                cells / tn,
                tn,
                t1 / tn
            );
            if metric == Metric::Dtw {
                dtw_times = (t1, tn, cpu.unwrap_or(f64::NAN));
            }
        }
        if python {
            match time_dtai(&seqs) {
                Some((s1, sn, sc)) => println!(
                    "  dtaidistance 2.5.1 C: 1 thread {:.3e} cells/s ({s1:.3} s), {:.3e} cells per CPU-second   parallel {:.3e} cells/s ({sn:.3} s)\n  \
                     → elastic's DTW is ×{:.1} dtaidistance (1 thread, wall), ×{:.1} (per CPU-second), ×{:.1} (all threads)",
                    cells / s1,
                    cells / sc,
                    cells / sn,
                    s1 / dtw_times.0,
                    sc / dtw_times.2,
                    sn / dtw_times.1
                ),
                None => println!("  dtaidistance: timing failed"),
            }
        }
    }
    if !python {
        println!("\n(dtaidistance not importable by python3: no comparison; pip install dtaidistance==2.5.1)");
    }
}

/// The fastest of several runs (at least 3, about 1 s in all): the machine
/// is shared, and the minimum is the least disturbed measurement.
fn best_of(mut f: impl FnMut() -> f64) -> (f64, f64) {
    let start = Instant::now();
    let mut best = f64::INFINITY;
    let mut sum = 0.0;
    let mut reps = 0;
    while reps < 3 || (start.elapsed().as_secs_f64() < 1.0 && reps < 50) {
        let t = Instant::now();
        sum = f();
        best = best.min(t.elapsed().as_secs_f64());
        reps += 1;
    }
    (best, sum)
}

/// CPU seconds of this thread (Linux: /proc/thread-self/stat, 100 ticks
/// per second), which a loaded machine does not inflate as it does wall time.
fn thread_cpu() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/thread-self/stat").ok()?;
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

/// CPU time of one serial pass on this thread, over ≥ 2 CPU-seconds.
fn cpu_time_per_pass(mut f: impl FnMut() -> f64) -> Option<f64> {
    let c0 = thread_cpu()?;
    let mut reps = 0;
    let mut sink = 0.0;
    while reps < 3 || thread_cpu()? - c0 < 2.0 {
        sink += f();
        reps += 1;
    }
    std::hint::black_box(sink);
    Some((thread_cpu()? - c0) / reps as f64)
}

fn python_dtai() -> bool {
    Command::new("python3")
        .args(["-c", "import dtaidistance.dtw_ndim"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// Times dtaidistance's C DTW on the same sequences (the f32 values the
/// Rust side uses, widened to f64) over the same pairs i < j.
fn time_dtai(seqs: &[Seq]) -> Option<(f64, f64, f64)> {
    let data: Vec<Vec<Vec<f32>>> = seqs.iter().map(|s| (0..s.len()).map(|i| s.row(i).to_vec()).collect()).collect();
    let script = r#"
import json, sys, time
import numpy as np
from dtaidistance import dtw_ndim
series = [np.asarray(s, dtype=np.double) for s in json.load(sys.stdin)]
def timed(parallel):
    # Fastest of several runs, as on the Rust side.
    reps, best, t0 = 0, float("inf"), time.perf_counter()
    while reps < 3 or (time.perf_counter() - t0 < 1.0 and reps < 50):
        t = time.perf_counter()
        dtw_ndim.distance_matrix(series, use_c=True, parallel=parallel, compact=True)
        best = min(best, time.perf_counter() - t)
        reps += 1
    return best
def cpu(reps=0):
    # CPU-seconds of this thread per serial pass, as on the Rust side.
    c0 = time.thread_time()
    while reps < 3 or time.thread_time() - c0 < 2.0:
        dtw_ndim.distance_matrix(series, use_c=True, parallel=False, compact=True)
        reps += 1
    return (time.thread_time() - c0) / reps
print(timed(False), timed(True), cpu())
"#;
    let mut child = Command::new("python3")
        .args(["-c", script])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .ok()?;
    child.stdin.take()?.write_all(serde_json::to_string(&data).ok()?.as_bytes()).ok()?;
    let out = child.wait_with_output().ok()?;
    let text = String::from_utf8(out.stdout).ok()?;
    let mut it = text.split_whitespace().filter_map(|x| x.parse::<f64>().ok());
    Some((it.next()?, it.next()?, it.next()?))
}
