//! Median top-10 query time of a built index, one thread, leave-one-out
//! (figures only, never asserted):
//!
//!   cargo run --release -p retrieve --example index_query_time -- index.json [QUERIES] [brute]
//!
//! For profiling the tree's query cost on large libraries (docs/index-tree.md):
//! the library is loaded once, then every ⌈n/QUERIES⌉-th motion is a query,
//! answered by each way of ranking in turn, each first in turn (so a slow
//! spell of a shared machine, or cold caches, fall on all of them): the default, `--shortlist 0` (no
//! diffusion re-ranking) and the head of format 4 (the answer's first 40
//! instead of 10 seeds grown along the graph); with `brute`, brute force
//! too. Time is the thread's CPU time, which a loaded machine inflates far
//! less than wall time.

use retrieve::{Library, QueryOptions, DEFAULT_EF, DEFAULT_POOL};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let lib = Library::load(args[0].as_ref()).unwrap_or_else(|e| panic!("{e}"));
    let queries: usize = args.get(1).map_or(100, |s| s.parse().expect("QUERIES"));
    let step = lib.len().div_ceil(queries).max(1);
    let base = QueryOptions { top: 10, pool: DEFAULT_POOL, ef: DEFAULT_EF, ..Default::default() };
    let mut ways = vec![
        ("default", base.clone()),
        ("--shortlist 0", QueryOptions { shortlist: Some(0), ..base.clone() }),
        ("--seeds 0 (format-4 head)", QueryOptions { seeds: Some(0), ..base.clone() }),
    ];
    if args.get(2).is_some_and(|a| a == "brute") {
        ways.push(("brute", QueryOptions { brute: true, ..base.clone() }));
    }
    let mut ms = vec![Vec::new(); ways.len()];
    let mut evals = vec![0; ways.len()];
    for (i, q) in (0..lib.len()).step_by(step).enumerate() {
        // Each way first in turn: the first to run a query meets its
        // motions outside the caches.
        for w in (0..ways.len()).map(|w| (w + i) % ways.len()) {
            let opts = &ways[w].1;
            let t = thread_cpu_ms();
            evals[w] += lib.query_id(q, opts).unwrap().evals;
            ms[w].push(thread_cpu_ms() - t);
        }
    }
    for (w, (name, _)) in ways.iter().enumerate() {
        let n = ms[w].len();
        ms[w].sort_by(f64::total_cmp);
        println!(
            "{name}: {n} queries, median {:.3} ms, {:.1} evaluations a query",
            ms[w][n / 2],
            evals[w] as f64 / n as f64
        );
    }
}

fn thread_cpu_ms() -> f64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: a valid clock id and a pointer to a timespec.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID)");
    ts.tv_sec as f64 * 1e3 + ts.tv_nsec as f64 * 1e-6
}
