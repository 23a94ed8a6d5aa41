//! CPU time of one `search::Objective::map` (the objective `tune` evaluates
//! a few hundred times a setting) on synthetic components, every motion a query
//! against the others, as a fit's training fold ranks (figures only):
//!
//!   cargo run --release -p tune --example map_bench -- [N] [COMPONENTS] [REPEATS]
//!
//! The components are random points in a few dimensions per class, so the
//! rankings are neither trivial nor noise; the time does not depend on
//! their values beyond the sort.

use motion_model::rng::SplitMix64;
use motion_model::Level;
use tune::search::{Component, Components, Objective, Ranking, Weights};

fn main() {
    let arg = |i: usize, d: usize| std::env::args().nth(i).map_or(d, |s| s.parse().expect("a count"));
    let (n, comps, repeats) = (arg(1, 3000), arg(2, 16), arg(3, 3));
    let mut rng = SplitMix64::new(7);
    let labels: Vec<Option<String>> = (0..n).map(|i| Some(format!("c{}", i % 8))).collect();
    let families: Vec<String> = (0..comps.div_ceil(5)).map(|f| format!("f{f}")).collect();
    let components = (0..comps)
        .map(|k| {
            let x: Vec<[f64; 3]> =
                (0..n).map(|i| std::array::from_fn(|d| ((i % 8) * (d + 1)) as f64 * 0.3 + rng.normal())).collect();
            let sq = (0..n * n)
                .map(|e| x[e / n].iter().zip(&x[e % n]).map(|(a, b)| (a - b) * (a - b)).sum::<f64>() as f32)
                .collect();
            Component { level: Level::ALL[k % 5], family: families[k / 5].clone(), sq }
        })
        .collect();
    let c = Components { n, comps: components };
    let w = Weights::equal(&families);
    let all: Vec<usize> = (0..n).collect();
    let mut objective = Objective::new(&c, &labels, &all, &all, Ranking::DEFAULT);
    for _ in 0..repeats {
        let t = cpu_seconds();
        let m = objective.map(&w);
        println!(
            "n {n}, {comps} components: one objective {:.3} CPU-s, mAP {:.6}",
            cpu_seconds() - t,
            m.unwrap_or(0.0)
        );
    }
}

/// The process's CPU time (all threads), which a shared machine inflates
/// less than wall time.
fn cpu_seconds() -> f64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: a valid clock id and a pointer to a timespec.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_PROCESS_CPUTIME_ID)");
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}
