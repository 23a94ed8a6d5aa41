//! Query speed of the index tree against brute force (figures only, never
//! asserted):
//!
//!   cargo run --release -p retrieve --example query_bench -- [DATA_SET_DIR]
//!
//! DATA_SET_DIR is a folder of labelled mocap files with `labels.csv` (e.g.
//! ../shared/data/bandai-namco-1); without it, the synthetic library of
//! mocap-parse (8 classes × 10 clips) is generated in a temporary folder.
//! The library is built in-process with every stage's defaults; then every
//! labelled motion is a leave-one-out query, one thread, top 10.

#[path = "../tests/common/mod.rs"]
mod common;

use retrieve::{Library, QueryOptions};
use std::path::PathBuf;
use std::time::Instant;

fn main() {
    let tmp = tempfile::tempdir().expect("temporary folder");
    let t0 = Instant::now();
    let motions = match std::env::args().nth(1) {
        Some(dir) => {
            let dir = PathBuf::from(dir);
            let labels = mocap_parse::read_labels(&dir.join("labels.csv")).unwrap_or_default();
            let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
                .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
                .map(|e| e.unwrap().path())
                .filter(|p| mocap_parse::fk::is_mocap_file(p))
                .collect();
            files.sort();
            files
                .iter()
                .map(|p| {
                    let mut m = mocap_parse::parse_motion(p, &Default::default()).unwrap_or_else(|e| panic!("{e}"));
                    m.label = labels.get(m.id.as_str()).cloned();
                    m
                })
                .collect()
        }
        None => {
            let data = tmp.path().join("synth");
            let clips = mocap_synth::generate(&data, &Default::default()).expect("synthetic library");
            clips
                .iter()
                .map(|c| {
                    let mut m = mocap_parse::parse_motion(&data.join(&c.file), &Default::default()).unwrap();
                    m.label = Some(c.class.name().to_string());
                    m
                })
                .collect::<Vec<_>>()
        }
    };
    let parse_s = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    // The paper tree: this bench measures its beam (the bounded tree's
    // curve is scripts/scale.sh).
    let built = common::build(tmp.path(), motions, &indextree::BuildOptions::paper());
    let build_s = t1.elapsed().as_secs_f64();
    let t2 = Instant::now();
    let lib = Library::load(&built.index).expect("library");
    let load_s = t2.elapsed().as_secs_f64();
    let n = lib.len();
    println!(
        "library: {n} motions, {} leaves; parse {parse_s:.2}s, key-frames + matrices + tree {build_s:.2}s, load {load_s:.3}s",
        lib.tree.leaves().len()
    );
    let queries: Vec<usize> = retrieve::eval::queries(lib.labels()).into_iter().map(|(q, _)| q).collect();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let time = |name: &str, opts: QueryOptions| {
        pool.install(|| {
            let t = Instant::now();
            let mut evals = 0;
            let mut cands = 0;
            for &q in &queries {
                let r = lib.query_id(q, &opts).unwrap();
                evals += r.evals;
                cands += r.candidates;
            }
            let ms = t.elapsed().as_secs_f64() * 1e3 / queries.len() as f64;
            let nq = queries.len() as f64;
            println!(
                "{name:>28}: {ms:8.3} ms/query  {:7.1} distance evals/query  {:7.1} ranked/query",
                evals as f64 / nq,
                cands as f64 / nq
            );
        })
    };
    println!("{} leave-one-out queries, 1 thread, top 10:", queries.len());
    time("tree (B=1, bounded)", QueryOptions::default());
    time("tree (B=2, bounded)", QueryOptions { beam: 2, ..Default::default() });
    time("brute (bounded)", QueryOptions { brute: true, ..Default::default() });
    time("brute (no abandoning)", QueryOptions { brute: true, rank_all: true, ..Default::default() });
    println!("leave-one-out quality (all threads), top 10:");
    for beam in [1, 2, 4, 8] {
        let t = Instant::now();
        let loo = retrieve::eval::leave_one_out(&lib, &QueryOptions { beam, ..Default::default() }, false);
        println!(
            "  tree B={beam}: mAP {:.4} P@10 {:.4} 1-NN {:.4} top-10 overlap {:.4} evals/query {:.1} | brute mAP {:.4} P@10 {:.4} 1-NN {:.4} ({:.2}s)",
            loo.tree.map,
            loo.tree.p_at_10,
            loo.tree.nn1_accuracy,
            loo.top10_overlap,
            loo.tree.distance_evals_per_query,
            loo.brute.map,
            loo.brute.p_at_10,
            loo.brute.nn1_accuracy,
            t.elapsed().as_secs_f64()
        );
    }
}
