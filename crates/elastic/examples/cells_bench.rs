//! Matching speed on real features: the CPU and the kernel path chosen, the
//! distance bound of this CPU, and for each feature shape the cells per
//! second of the elastic match and of DTW (1 thread, all threads, per
//! CPU-second) beside dtaidistance 2.5.1's C DTW (`dtw_ndim.distance_matrix`,
//! one thread) timed in the same run, then the per-pair overhead. The
//! elastic match is timed pair by pair and as rows of the matrix (each
//! member against the later ones in one `Batch`, as `elastic matrix`
//! computes it).
//!
//! A cell is one frame pair (i, j) of a compared pair of sequences: N·M
//! cells per distance (the elastic match's D_L and D_R share one table of
//! frame distances). Every pair i < j of the library is compared, as a
//! distance matrix does. Rust and Python are timed in turn, twice (A B A B),
//! the wall-time figures are the best of their runs: the machine may be
//! shared, and the ratio is only meaningful within one run. The steadier
//! per-core figure is the CPU time of this thread (`clock_gettime`) per
//! serial pass, printed as the fastest and the median pass, and the share
//! of the bound compares like with like (fastest pass against the bound's
//! fastest run, median against median).
//!
//! ```text
//! cargo run --release -p elastic --example cells_bench -- $MOCAP_DATA/bandai-namco-1 [quick|overhead]
//! ```

mod common;

use elastic::kernel::Path;
use elastic::{distance_bounded_on, prepare, Batch, Frames, MatchParams, Metric, Seq};
use motion_model::{KeyframeRecord, Level, LevelSel, Motion};
use rayon::prelude::*;
use std::io::Write;
use std::process::{Command, Stdio};
use std::time::Instant;

fn main() {
    let dir = common::data_dir();
    let mode = std::env::args().nth(2).unwrap_or_default();
    let quick = mode == "quick";
    let files = common::bvh_files(&dir);
    if mode == "overhead" {
        // Only the per-pair cost, at the dimension of the real body features.
        let (m, k) = common::motion_and_keyframes(&files[0]);
        let dim = prepare(&m, &k, LevelSel::Body, &MatchParams::default()).dim();
        println!("CPU: {}; load average {}", cpu_name(), load_average());
        println!("per-pair cost on {}, random {dim}-dim sequences, 1 thread, CPU time of the thread:", Path::best());
        return overhead(Path::best(), dim);
    }
    let t = Instant::now();
    let lib: Vec<_> = files.par_iter().map(|f| common::motion_and_keyframes(f)).collect();
    let threads = rayon::current_num_threads();
    let best = Path::best();
    println!("CPU: {}; {threads} threads; load average {} (other work shares the cores)", cpu_name(), load_average());
    let paths: Vec<String> = Path::ALL
        .iter()
        .map(|p| match p.missing() {
            None => p.name().to_string(),
            Some(why) => format!("{} (not run: {why})", p.name()),
        })
        .collect();
    println!("kernel paths: {}; chosen: {best}", paths.join(", "));
    println!(
        "{} motions from {} parsed and key-framed in {:.2} s",
        lib.len(),
        dir.display(),
        t.elapsed().as_secs_f64()
    );
    let dim = prepare(&lib[0].0, &lib[0].1, LevelSel::Body, &MatchParams::default()).dim();
    println!(
        "distance bound of this CPU at {dim} dims, per core (the measured peak rate of one subtraction and \
         one fused multiply-add per dimension, in registers):"
    );
    let mut bound = [0.0; 2];
    for path in Path::ALL.into_iter().filter(|p| p.available() && *p != Path::Scalar) {
        let b = bound_cells_per_s(path, dim);
        println!("  {path}: {:.3e} cells/s (fastest run), {:.3e} (median run)", b[0], b[1]);
        if path == best {
            bound = b;
        }
    }
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let python = python_dtai();

    let tenth: Vec<(Motion, KeyframeRecord)> = lib.iter().map(|(m, _)| (m.clone(), every_tenth_second(m))).collect();
    type Case<'a> = (&'a str, LevelSel, Frames, &'a [(Motion, KeyframeRecord)]);
    let cases: [Case; 4] = [
        ("body, key-frames", LevelSel::Body, Frames::Keyframes, &lib),
        ("body, all frames at 10 fps", LevelSel::Body, Frames::Keyframes, &tenth),
        ("body, all frames", LevelSel::Body, Frames::All, &lib[..16]),
        ("L3, key-frames", LevelSel::Level(Level::L3), Frames::Keyframes, &lib),
    ];
    for (name, sel, frames, lib) in cases {
        let base = MatchParams { frames, ..MatchParams::default() };
        let seqs: Vec<Seq> = lib.iter().map(|(m, k)| prepare(m, k, sel, &base)).collect();
        let n = seqs.len();
        let pairs: Vec<(usize, usize)> = (0..n).flat_map(|i| (i + 1..n).map(move |j| (i, j))).collect();
        let cells: f64 = pairs.iter().map(|&(i, j)| (seqs[i].len() * seqs[j].len()) as f64).sum();
        let mean_len = seqs.iter().map(Seq::len).sum::<usize>() as f64 / n as f64;
        println!(
            "\n{name}: {} features, {n} sequences of {mean_len:.1} frames on average, {} pairs, {cells:.3e} cells",
            seqs[0].dim(),
            pairs.len(),
        );
        // Per mode: the fastest wall time of 1 thread and of all, and the
        // thread CPU time of every serial pass; dtaidistance's fastest wall
        // time and CPU time of every pass.
        let mut rust = [const { (f64::INFINITY, f64::INFINITY, Vec::new()) }; 3];
        let mut dtai = (f64::INFINITY, Vec::new());
        for _round in 0..if quick { 1 } else { 2 } {
            for (mi, &(_, metric, rows)) in MODES.iter().enumerate() {
                let p = MatchParams { metric, ..base.clone() };
                let batch = Batch::new(&seqs, &p);
                let pass = |par: bool| {
                    if rows {
                        return batched_pass(&batch, &seqs, best, par);
                    }
                    let d = |&(i, j): &(usize, usize)| distance_bounded_on(best, &seqs[i], &seqs[j], &p, f64::INFINITY);
                    if par {
                        pairs.par_iter().map(d).map(Option::unwrap).sum::<f64>()
                    } else {
                        pairs.iter().map(d).map(Option::unwrap).sum::<f64>()
                    }
                };
                let r = &mut rust[mi];
                r.0 = r.0.min(one.install(|| best_of(|| pass(false))));
                r.1 = r.1.min(best_of(|| pass(true)));
                r.2.extend(cpu_passes(|| pass(false)));
            }
            if python {
                if let Some((wall, cpu)) = time_dtai(&seqs) {
                    dtai.0 = dtai.0.min(wall);
                    dtai.1.extend(cpu);
                }
            }
        }
        println!("  (per CPU-second: the fastest / the median serial pass, CPU time of the thread)");
        let dcpu = [quantile(&dtai.1, 0.0), quantile(&dtai.1, 0.5)];
        for (mi, (metric, ..)) in MODES.iter().enumerate() {
            let (t1, tn, ref passes) = rust[mi];
            let cpu = [quantile(passes, 0.0), quantile(passes, 0.5)];
            print!(
                "  {metric:>12}: {:.3e} cells/s 1 thread, {:.3e} {threads} threads (×{:.2}), {:.3e} / {:.3e} per CPU-second",
                cells / t1,
                cells / tn,
                t1 / tn,
                cells / cpu[0],
                cells / cpu[1]
            );
            if dtai.0.is_finite() {
                print!(
                    "; ×{:.1} dtaidistance (1 thread), ×{:.1} / ×{:.1} per CPU-second",
                    dtai.0 / t1,
                    dcpu[0] / cpu[0],
                    dcpu[1] / cpu[1]
                );
            }
            if sel == LevelSel::Body && bound[0] > 0.0 {
                print!(
                    "; {:.0}% / {:.0}% of the {best} bound (its fastest / median run)",
                    100.0 * cells / cpu[0] / bound[0],
                    100.0 * cells / cpu[1] / bound[1]
                );
            }
            println!();
        }
        if dtai.0.is_finite() {
            println!(
                "  dtaidistance 2.5.1 C DTW: {:.3e} cells/s 1 thread, {:.3e} / {:.3e} per CPU-second",
                cells / dtai.0,
                cells / dcpu[0],
                cells / dcpu[1]
            );
        }
    }
    if !python {
        println!("\n(dtaidistance not importable by python3: no comparison; pip install dtaidistance==2.5.1)");
    }
    println!("\nper-pair cost on {best}, random {dim}-dim sequences, 1 thread, CPU time of the thread:");
    overhead(best, dim);
    println!(
        "\nevery path on body, all frames at 10 fps (cells per CPU-second, median pass; each path gives the same bits):"
    );
    let seqs: Vec<Seq> =
        tenth.iter().take(60).map(|(m, k)| prepare(m, k, LevelSel::Body, &MatchParams::default())).collect();
    for path in Path::ALL.into_iter().filter(|p| p.available()) {
        print!("  {:>8}:", path.name());
        for metric in [Metric::Elastic, Metric::Dtw] {
            let p = MatchParams { metric, ..MatchParams::default() };
            let mut cells = 0.0;
            let passes = cpu_passes(|| {
                let mut s = 0.0;
                cells = 0.0;
                for (i, a) in seqs.iter().enumerate() {
                    for b in &seqs[i + 1..] {
                        s += distance_bounded_on(path, a, b, &p, f64::INFINITY).unwrap();
                        cells += (a.len() * b.len()) as f64;
                    }
                }
                s
            });
            print!("  {metric} {:.3e}", cells / quantile(&passes, 0.5));
        }
        println!();
    }
}

/// What is timed on each shape: the elastic match pair by pair, the same
/// as rows of the matrix (one query against the library's later members,
/// packed: `Batch`, as `elastic matrix` computes it), and DTW pair by pair.
const MODES: [(&str, Metric, bool); 3] =
    [("elastic", Metric::Elastic, false), ("elastic rows", Metric::Elastic, true), ("dtw", Metric::Dtw, false)];

/// Every pair i < j as rows: member i against members i + 1 … in one batch.
fn batched_pass(batch: &Batch, seqs: &[Seq], path: Path, par: bool) -> f64 {
    let row = |i: usize| {
        let mut out = vec![0.0; seqs.len()];
        batch.row_on(path, &seqs[i], 0..i + 1, &mut out);
        out[i + 1..].iter().sum::<f64>()
    };
    if par {
        (0..seqs.len()).into_par_iter().map(row).sum()
    } else {
        (0..seqs.len()).map(row).sum()
    }
}

/// The motion's frames at about 10 per second, as key-frames: the shape of
/// the all-frames features at a fixed rate.
fn every_tenth_second(m: &Motion) -> KeyframeRecord {
    let step = (m.fps / 10.0).round().max(1.0) as usize;
    let frames: Vec<usize> = (0..m.frames).step_by(step).collect();
    let keyframes = LevelSel::ALL.into_iter().map(|s| (s, frames.clone())).collect();
    KeyframeRecord {
        format_version: motion_model::KEYFRAME_FORMAT_VERSION,
        id: m.id.clone(),
        method: "every 0.1 s".into(),
        keyframes,
        params: serde_json::Value::Null,
        meta: Default::default(),
    }
}

/// What the per-pair cost is measured on: [`MODES`], and the elastic match
/// pair by pair under a finite bound that it never reaches (the bounded
/// match of `rank` and `retrieve` when nothing is abandoned) and under
/// half the nearest distinct pair's distance (`None`), which every pair
/// but a sequence against itself exceeds: abandoned where a search would
/// abandon it.
const OVERHEAD_MODES: [(&str, Metric, bool, Option<f64>); 5] = [
    ("elastic", Metric::Elastic, false, Some(f64::INFINITY)),
    ("bounded", Metric::Elastic, false, Some(f64::MAX)),
    ("abandoned", Metric::Elastic, false, None),
    ("elastic rows", Metric::Elastic, true, Some(f64::INFINITY)),
    ("dtw", Metric::Dtw, false, Some(f64::INFINITY)),
];

/// ns per pair at N × N frames for N = 1, 16 and 144: the cost a pair
/// carries besides its cells is the 1 × 1 time, and at 16 × 16 whatever
/// exceeds 256 cells at the 144 × 144 rate. Each figure is CPU time of this
/// thread (`CLOCK_THREAD_CPUTIME_ID`, which a loaded machine inflates far
/// less than wall time) over many passes of a few milliseconds, every mode
/// and size interleaved pass by pass so that a slow spell of the machine
/// falls on all of them: the minimum and the median of the passes.
fn overhead(path: Path, dim: usize) {
    let mut rng = motion_model::rng::SplitMix64::new(1);
    let mut mk = |len: usize| {
        let rows: Vec<Vec<f64>> = (0..len).map(|_| (0..dim).map(|_| rng.normal()).collect()).collect();
        Seq::from_rows(&rows)
    };
    const LENS: [usize; 3] = [1, 16, 144];
    let sets: Vec<Vec<Seq>> =
        LENS.iter().map(|&len| (0..(20_000 / (len * len)).clamp(4, 200)).map(|_| mk(len)).collect()).collect();
    let params = OVERHEAD_MODES.map(|(_, metric, ..)| MatchParams { metric, ..MatchParams::default() });
    let batches: Vec<Vec<Batch>> = params.iter().map(|p| sets.iter().map(|s| Batch::new(s, p)).collect()).collect();
    let bounds: Vec<Vec<f64>> = OVERHEAD_MODES
        .iter()
        .zip(&params)
        .map(|(&(.., bound), p)| sets.iter().map(|s| bound.unwrap_or_else(|| 0.5 * nearest(s, p))).collect())
        .collect();
    let pass = |mi: usize, k: usize| {
        let (seqs, batch, p, bound) = (&sets[k], &batches[mi][k], &params[mi], bounds[mi][k]);
        let mut out = vec![0.0; seqs.len()];
        let mut s = 0.0;
        for a in seqs {
            let (_, _, rows, _) = OVERHEAD_MODES[mi];
            if rows {
                batch.row_on(path, a, 0..0, &mut out);
                s += out.iter().sum::<f64>();
                continue;
            }
            for b in seqs {
                s += distance_bounded_on(path, a, b, p, bound).unwrap_or(0.0);
            }
        }
        s
    };
    // ns per pair of each pass, by mode and size.
    let mut ns = vec![[const { Vec::new() }; 3]; OVERHEAD_MODES.len()];
    let start = thread_cpu_ns();
    while ns[0][0].len() < 21 || (thread_cpu_ns() - start < 4e9 && ns[0][0].len() < 400) {
        for (mi, by_size) in ns.iter_mut().enumerate() {
            for (k, v) in by_size.iter_mut().enumerate() {
                let t = thread_cpu_ns();
                std::hint::black_box(pass(mi, k));
                v.push((thread_cpu_ns() - t) / (sets[k].len() * sets[k].len()) as f64);
            }
        }
    }
    // What one query would pay to match as rows: packing the library.
    let elastic = MatchParams::default();
    let packs: Vec<f64> = (0..21)
        .map(|_| {
            let t = thread_cpu_ns();
            std::hint::black_box(Batch::new(&sets[1], &elastic));
            (thread_cpu_ns() - t) / sets[1].len() as f64
        })
        .collect();
    println!(
        "  packing a library of 16-frame members for rows (Batch::new): {:.0} / {:.0} ns per member",
        quantile(&packs, 0.0),
        quantile(&packs, 0.5)
    );
    println!("  min / median of {} passes of each:", ns[0][0].len());
    for ((name, ..), by_size) in OVERHEAD_MODES.iter().zip(&ns) {
        let [min, med] = [0.0, 0.5].map(|q| by_size.each_ref().map(|v| quantile(v, q)));
        let beyond = |t: [f64; 3]| t[1] - 256.0 * t[2] / (144.0 * 144.0);
        println!(
            "  {name:>12}: {:.0} / {:.0} ns per 1×1 pair; {:.0} / {:.0} ns per 16×16 pair, {:.0} / {:.0} ns of it \
             beyond 256 cells at the 144×144 rate ({:.2} / {:.2} ns per cell)",
            min[0],
            med[0],
            min[1],
            med[1],
            beyond(min),
            beyond(med),
            min[2] / (144.0 * 144.0),
            med[2] / (144.0 * 144.0),
        );
    }
}

/// The smallest distance of two different members of `seqs`.
fn nearest(seqs: &[Seq], p: &MatchParams) -> f64 {
    let pairs = seqs.iter().enumerate().flat_map(|(i, a)| seqs[i + 1..].iter().map(move |b| (a, b)));
    pairs.map(|(a, b)| elastic::distance(a, b, p)).fold(f64::INFINITY, f64::min)
}

/// The `q` quantile of `v` (0 the minimum, 0.5 the median); NaN for none
/// (dtaidistance not installed).
fn quantile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// CPU time of this thread in ns, exact to the nanosecond (the kernel
/// brings a running thread's time up to date when asked through this
/// clock, unlike /proc's figures).
fn thread_cpu_ns() -> f64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: a valid clock id and a pointer to a timespec.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID)");
    ts.tv_sec as f64 * 1e9 + ts.tv_nsec as f64
}

/// The distance bound of this CPU on `path`, in cells per second of one
/// core: each cell needs one subtraction and one fused multiply-add per
/// dimension, so the bound is the measured rate of that pair of vector
/// operations (16 independent chains, no loads) times the lanes, over
/// `dim`. From the fastest and the median of many short runs (thread CPU
/// time): on a shared machine the least disturbed one is the CPU's own
/// rate, and the median is measured as the matches' medians are.
fn bound_cells_per_s(path: Path, dim: usize) -> [f64; 2] {
    let iters = 20_000u64;
    let (t, lanes) = match path {
        #[cfg(all(target_arch = "x86_64", avx512_intrinsics))]
        Path::Avx512 => (runs(|| unsafe { peak::avx512(iters) }), 16.0),
        #[cfg(target_arch = "x86_64")]
        Path::Avx2 => (runs(|| unsafe { peak::avx2(iters) }), 8.0),
        _ => (runs(|| peak::scalar(iters)), 1.0),
    };
    // 16 chains × (1 sub + 1 fma) per iteration, `lanes` cells-dimensions each.
    let lane_dims = iters as f64 * 16.0 * lanes;
    [0.0, 0.5].map(|q| lane_dims / quantile(&t, q) / dim as f64)
}

/// The thread CPU time of each run of `f` in one CPU-second.
fn runs(mut f: impl FnMut() -> f64) -> Vec<f64> {
    let start = thread_cpu_ns();
    let mut t = Vec::new();
    while thread_cpu_ns() - start < 1e9 {
        let t0 = thread_cpu_ns();
        std::hint::black_box(f());
        t.push((thread_cpu_ns() - t0) * 1e-9);
    }
    t
}

mod peak {
    use std::hint::black_box;

    macro_rules! chains {
        ($zero:expr, $sub:ident, $fma:ident, $n:expr, $c:expr) => {{
            let c = $c;
            let mut acc = [$zero; 16];
            for _ in 0..$n {
                for a in acc.iter_mut() {
                    let d = $sub(*a, c);
                    *a = $fma(d, d, *a);
                }
            }
            acc
        }};
    }

    #[cfg(all(target_arch = "x86_64", avx512_intrinsics))]
    #[allow(clippy::incompatible_msrv)] // only built by Rust ≥ 1.89 (build.rs)
    #[target_feature(enable = "avx512f")]
    pub unsafe fn avx512(n: u64) -> f64 {
        use std::arch::x86_64::*;
        let acc = chains!(_mm512_setzero_ps(), _mm512_sub_ps, _mm512_fmadd_ps, n, _mm512_set1_ps(black_box(0.0)));
        let mut s = [0.0f32; 16];
        _mm512_storeu_ps(s.as_mut_ptr(), acc.iter().fold(_mm512_setzero_ps(), |x, &y| _mm512_add_ps(x, y)));
        s[0] as f64
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    pub unsafe fn avx2(n: u64) -> f64 {
        use std::arch::x86_64::*;
        let acc = chains!(_mm256_setzero_ps(), _mm256_sub_ps, _mm256_fmadd_ps, n, _mm256_set1_ps(black_box(0.0)));
        let mut s = [0.0f32; 8];
        _mm256_storeu_ps(s.as_mut_ptr(), acc.iter().fold(_mm256_setzero_ps(), |x, &y| _mm256_add_ps(x, y)));
        s[0] as f64
    }

    pub fn scalar(n: u64) -> f64 {
        let sub = |a: f32, b: f32| a - b;
        let fma = |a: f32, b: f32, c: f32| a.mul_add(b, c);
        chains!(0.0f32, sub, fma, n, black_box(0.0f32)).iter().sum::<f32>() as f64
    }
}

fn load_average() -> String {
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    load.split_whitespace().next().unwrap_or("?").to_string()
}

fn cpu_name() -> String {
    let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let field = |k: &str| {
        info.lines().find(|l| l.starts_with(k)).and_then(|l| l.split(':').nth(1)).map(|v| v.trim().to_string())
    };
    let name = field("model name").unwrap_or_else(|| std::env::consts::ARCH.to_string());
    match (field("cpu family"), field("model\t")) {
        (Some(f), Some(m)) => format!("{name} (family {f}, model {m})"),
        _ => name,
    }
}

/// The fastest of several runs (at least 3, about 1 s in all): the machine
/// is shared, and the minimum is the least disturbed measurement.
fn best_of(mut f: impl FnMut() -> f64) -> f64 {
    let start = Instant::now();
    let mut best = f64::INFINITY;
    let mut reps = 0;
    while reps < 3 || (start.elapsed().as_secs_f64() < 1.0 && reps < 50) {
        let t = Instant::now();
        std::hint::black_box(f());
        best = best.min(t.elapsed().as_secs_f64());
        reps += 1;
    }
    best
}

/// Thread CPU time of each serial pass, at least 5 passes and 1.5
/// CPU-seconds in all.
fn cpu_passes(mut f: impl FnMut() -> f64) -> Vec<f64> {
    let start = thread_cpu_ns();
    let mut t = Vec::new();
    while t.len() < 5 || (thread_cpu_ns() - start < 1.5e9 && t.len() < 200) {
        let t0 = thread_cpu_ns();
        std::hint::black_box(f());
        t.push((thread_cpu_ns() - t0) * 1e-9);
    }
    t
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
/// Rust side uses, widened to f64) over the same pairs i < j, one thread:
/// the fastest wall time and the thread CPU time of each of several passes.
fn time_dtai(seqs: &[Seq]) -> Option<(f64, Vec<f64>)> {
    let data: Vec<Vec<Vec<f32>>> = seqs.iter().map(|s| (0..s.len()).map(|i| s.row(i).to_vec()).collect()).collect();
    let script = r#"
import json, sys, time
import numpy as np
from dtaidistance import dtw_ndim
series = [np.asarray(s, dtype=np.double) for s in json.load(sys.stdin)]
def run():
    dtw_ndim.distance_matrix(series, use_c=True, parallel=False, compact=True)
reps, best, t0 = 0, float("inf"), time.perf_counter()
while reps < 3 or (time.perf_counter() - t0 < 1.0 and reps < 50):
    t = time.perf_counter()
    run()
    best = min(best, time.perf_counter() - t)
    reps += 1
cpu, c0 = [], time.thread_time()
while len(cpu) < 5 or (time.thread_time() - c0 < 1.5 and len(cpu) < 200):
    t = time.thread_time()
    run()
    cpu.append(time.thread_time() - t)
print(best, *cpu)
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
    let wall = it.next()?;
    let cpu: Vec<f64> = it.collect();
    (!cpu.is_empty()).then_some((wall, cpu))
}
