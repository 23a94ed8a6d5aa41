//! Median top-10 query time of a built index, tree against brute force,
//! one thread, leave-one-out (figures only, never asserted):
//!
//!   cargo run --release -p retrieve --example index_query_time -- index.json [QUERIES]
//!
//! For profiling the tree's query cost on large libraries (docs/index-tree.md):
//! the library is loaded once, then every ⌈n/QUERIES⌉-th motion is a query.

use retrieve::{Library, QueryOptions, DEFAULT_EF, DEFAULT_POOL};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let lib = Library::load(args[0].as_ref()).unwrap_or_else(|e| panic!("{e}"));
    let queries: usize = args.get(1).map_or(100, |s| s.parse().expect("QUERIES"));
    let step = lib.len().div_ceil(queries).max(1);
    for brute in [false, true] {
        let opts = QueryOptions { top: 10, pool: DEFAULT_POOL, ef: DEFAULT_EF, brute, ..Default::default() };
        let (mut ms, mut evals) = (Vec::new(), 0);
        for q in (0..lib.len()).step_by(step) {
            let t = Instant::now();
            evals += lib.query_id(q, &opts).evals;
            ms.push(t.elapsed().as_secs_f64() * 1e3);
        }
        let n = ms.len();
        ms.sort_by(f64::total_cmp);
        println!(
            "{}: {n} queries, median {:.3} ms, {:.1} evaluations a query",
            if brute { "brute" } else { "tree" },
            ms[n / 2],
            evals as f64 / n as f64
        );
    }
}
