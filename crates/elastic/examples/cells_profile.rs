//! A fixed workload for instruction counts (callgrind), beside the timed
//! `cells_bench`: every pair i < j of the first 60 clips of a directory, once,
//! for elastic and DTW on full-body key-frames. Only `workload` is meant to
//! be counted:
//!
//! ```text
//! cargo build --release -p elastic --example cells_profile
//! valgrind --tool=callgrind --collect-atstart=no --toggle-collect='*workload*' \
//!     target/release/examples/cells_profile $MOCAP_DATA/bandai-namco-1
//! ```
//!
//! Instructions per cell = the counted Ir divided by the cells printed.
//! A third argument `dtw` counts DTW instead; `kernel` (or `kernel-sq`)
//! times the distance tiles alone, natively (fastest of 7), the bound on
//! everything else.

mod common;

use elastic::{distance, prepare, MatchParams, Metric, Seq};
use motion_model::LevelSel;

#[inline(never)]
fn workload(seqs: &[Seq], p: &MatchParams) -> f64 {
    let n = seqs.len();
    let mut s = 0.0;
    for i in 0..n {
        for j in i + 1..n {
            s += distance(&seqs[i], &seqs[j], p);
        }
    }
    s
}

#[inline(never)]
fn kernel_only(seqs: &[Seq], sqrt: bool) -> f32 {
    let mut out = vec![0.0f32; elastic::kernel::TILE * 1024];
    let mut s = 0.0;
    for (i, a) in seqs.iter().enumerate() {
        for b in &seqs[i + 1..] {
            let mut i0 = 0;
            while i0 < a.len() {
                let rows = elastic::kernel::TILE.min(a.len() - i0);
                if sqrt {
                    elastic::kernel::dists(a, i0, rows, b, &mut out);
                } else {
                    elastic::kernel::sq_dists(a, i0, rows, b, &mut out);
                }
                s += out[0];
                i0 += rows;
            }
        }
    }
    s
}

fn main() {
    let dir = common::data_dir();
    let mut files = common::bvh_files(&dir);
    let all = std::env::args().nth(3).is_some_and(|a| a == "all");
    files.truncate(if all { 16 } else { 60 });
    let frames = if all { elastic::Frames::All } else { elastic::Frames::Keyframes };
    let base = MatchParams { frames, ..MatchParams::default() };
    let seqs: Vec<Seq> = files
        .iter()
        .map(|f| {
            let (m, k) = common::motion_and_keyframes(f);
            prepare(&m, &k, LevelSel::Body, &base)
        })
        .collect();
    let n = seqs.len();
    let cells: usize =
        (0..n).flat_map(|i| (i + 1..n).map(move |j| (i, j))).map(|(i, j)| seqs[i].len() * seqs[j].len()).sum();
    let which = std::env::args().nth(2).unwrap_or_else(|| "elastic".into());
    if which == "kernel" || which == "kernel-sq" {
        // The frame-distance tiles alone, as the elastic match (or, with
        // kernel-sq, DTW) computes them: the bound on everything else.
        let sqrt = which == "kernel";
        let mut best = f64::INFINITY;
        for _ in 0..7 {
            let t = std::time::Instant::now();
            std::hint::black_box(kernel_only(&seqs, sqrt));
            best = best.min(t.elapsed().as_secs_f64());
        }
        println!("{which}: {n} sequences, {cells} cells, {:.3e} cells/s (fastest of 7)", cells as f64 / best);
        return;
    }
    let metric: Metric = which.parse().expect("metric");
    let reps: usize = std::env::var("REPS").ok().and_then(|r| r.parse().ok()).unwrap_or(1);
    let mut s = 0.0;
    for _ in 0..reps {
        s = workload(&seqs, &MatchParams { metric, ..base.clone() });
    }
    println!("{metric}: {n} sequences, {cells} cells, checksum {s:.9}");
}
