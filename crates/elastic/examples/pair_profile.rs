//! Profiling aid: many N × N pairs of random sequences (`pair_profile N
//! METRIC REPS [pairs|bounded|batch] [DIM]`, 97 dimensions unless DIM, the real body
//! features'), to look at the per-pair cost with perf; `bounded` matches
//! pair by pair under a finite bound never reached, `batch` each query
//! against the 64 members as one row (`Batch`).
use elastic::{distance_bounded, Batch, MatchParams, Seq};
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let len: usize = a[1].parse().unwrap();
    let metric = a[2].parse().unwrap();
    let reps: usize = a[3].parse().unwrap();
    let dim: usize = a.get(5).map_or(97, |d| d.parse().unwrap());
    let mut rng = motion_model::rng::SplitMix64::new(1);
    let nseq = 64;
    let seqs: Vec<Seq> = (0..nseq)
        .map(|_| {
            Seq::from_rows(&(0..len).map(|_| (0..dim).map(|_| rng.normal()).collect::<Vec<f64>>()).collect::<Vec<_>>())
        })
        .collect();
    let p = MatchParams { metric, ..MatchParams::default() };
    let cpu = || -> f64 {
        let s = std::fs::read_to_string("/proc/thread-self/schedstat").unwrap();
        s.split_whitespace().next().unwrap().parse::<f64>().unwrap() * 1e-9
    };
    let t = std::time::Instant::now();
    let c0 = cpu();
    let batched = a.get(4).is_some_and(|b| b == "batch");
    let bound = if a.get(4).is_some_and(|b| b == "bounded") { f64::MAX } else { f64::INFINITY };
    let batch = Batch::new(&seqs, &p);
    let mut row = vec![0.0; seqs.len()];
    let mut s = 0.0;
    for _ in 0..reps {
        for x in &seqs {
            if batched {
                batch.row(x, 0..0, &mut row);
                s += row.iter().sum::<f64>();
                continue;
            }
            for y in &seqs {
                s += distance_bounded(x, y, &p, bound).unwrap();
            }
        }
    }
    let pairs = (reps * nseq * nseq) as f64;
    println!(
        "{:.1} ns per pair wall, {:.1} CPU ({s})",
        t.elapsed().as_secs_f64() * 1e9 / pairs,
        (cpu() - c0) * 1e9 / pairs
    );
}
