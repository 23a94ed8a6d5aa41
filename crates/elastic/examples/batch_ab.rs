//! A/B of the elastic match on real body key-frames, every pair i < j,
//! pair by pair against rows of the matrix (`Batch`), alternated, CPU time
//! of this thread (`batch_ab DIR [kf|tenth|all|l3] [rounds] [pairs|rows]`; with the last
//! argument, only that side, `rounds` passes).

mod common;

use elastic::{distance, prepare, Batch, Frames, MatchParams, Seq};
use motion_model::LevelSel;

fn cpu() -> f64 {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").unwrap();
    s.split_whitespace().next().unwrap().parse::<f64>().unwrap() * 1e-9
}

fn main() {
    let dir = common::data_dir();
    let files = common::bvh_files(&dir);
    let arg = std::env::args().nth(2).unwrap_or_default();
    let rounds: usize = std::env::args().nth(3).and_then(|r| r.parse().ok()).unwrap_or(5);
    let p =
        MatchParams { frames: if arg == "all" { Frames::All } else { Frames::Keyframes }, ..MatchParams::default() };
    let sel = if arg == "l3" { LevelSel::Level(motion_model::Level::L3) } else { LevelSel::Body };
    let take = if arg == "all" { 16 } else { files.len() };
    let seqs: Vec<Seq> = files
        .iter()
        .take(take)
        .map(|f| {
            let (m, mut k) = common::motion_and_keyframes(f);
            if arg == "tenth" {
                // Every frame at about 10 per second, as key-frames.
                let step = (m.fps / 10.0).round().max(1.0) as usize;
                let frames: Vec<usize> = (0..m.frames).step_by(step).collect();
                k.keyframes = LevelSel::ALL.into_iter().map(|s| (s, frames.clone())).collect();
            }
            prepare(&m, &k, sel, &p)
        })
        .collect();
    let n = seqs.len();
    let cells: f64 = (0..n).map(|i| (i + 1..n).map(|j| (seqs[i].len() * seqs[j].len()) as f64).sum::<f64>()).sum();
    let batch = Batch::new(&seqs, &p);
    let pairs = || {
        let mut s = 0.0;
        for i in 0..n {
            s += (i + 1..n).map(|j| distance(&seqs[i], &seqs[j], &p)).sum::<f64>();
        }
        s
    };
    let rows = || {
        let mut s = 0.0;
        let mut out = vec![0.0; n];
        for i in 0..n {
            batch.row(&seqs[i], 0..i + 1, &mut out);
            s += out[i + 1..].iter().sum::<f64>();
        }
        s
    };
    let time = |f: &dyn Fn() -> f64| {
        let c0 = cpu();
        let mut reps = 0;
        let mut s = 0.0;
        while reps < 2 || cpu() - c0 < 1.0 {
            s = f();
            reps += 1;
        }
        ((cpu() - c0) / reps as f64, s)
    };
    // One side alone, a fixed number of passes: for timing whole processes.
    if let Some(mode) = std::env::args().nth(4) {
        let f: &dyn Fn() -> f64 = if mode == "rows" { &rows } else { &pairs };
        let s: f64 = (0..rounds).map(|_| f()).sum();
        println!("{mode}: {rounds} passes of {cells:.3e} cells, checksum {s}");
        return;
    }
    let (mut a, mut b) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..rounds {
        let (ta, sa) = time(&pairs);
        let (tb, sb) = time(&rows);
        assert_eq!(sa.to_bits(), sb.to_bits());
        a = a.min(ta);
        b = b.min(tb);
        println!("pairs {:.3e} rows {:.3e} cells per CPU-s (rows/pairs {:.3})", cells / ta, cells / tb, ta / tb);
    }
    println!("best: pairs {:.3e} rows {:.3e}, rows ×{:.3}", cells / a, cells / b, a / b);
}
