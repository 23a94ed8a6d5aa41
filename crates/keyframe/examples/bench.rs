//! Key-frame stage speed: frames per second through `keyframe::extract`
//! (L1–L5 and body, default threshold, quality figures included), 1 thread
//! and all threads, over every mocap file in the given folders or files.
//!
//! cargo run --release -p keyframe --example bench -- DATA_DIR/bandai-namco-1

use keyframe::{extract, KeyframeParams, Method};
use motion_model::Motion;
use rayon::prelude::*;
use std::path::PathBuf;
use std::time::Instant;

fn main() {
    let mut files: Vec<PathBuf> = Vec::new();
    for a in std::env::args().skip(1) {
        let p = PathBuf::from(a);
        if p.is_dir() {
            let mut v: Vec<PathBuf> = std::fs::read_dir(&p)
                .expect("read dir")
                .map(|e| e.unwrap().path())
                .filter(|f| mocap_parse::fk::is_mocap_file(f))
                .collect();
            v.sort();
            files.extend(v);
        } else {
            files.push(p);
        }
    }
    let motions: Vec<Motion> =
        files.iter().filter_map(|f| mocap_parse::parse_motion(f, &Default::default()).ok()).collect();
    let frames: usize = motions.iter().map(|m| m.frames).sum();
    if motions.is_empty() {
        eprintln!("bench: no motions parsed (give folders of .bvh/.amc files)");
        std::process::exit(2);
    }
    println!("keyframe bench: {} motions, {frames} frames", motions.len());
    let all = rayon::current_num_threads();
    for threads in [1, all] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        for method in [Method::Ace, Method::Ce] {
            let p = KeyframeParams::new(method);
            let (t, mut reps) = (Instant::now(), 0usize);
            while reps == 0 || t.elapsed().as_secs_f64() < 2.0 {
                pool.install(|| {
                    let out: Vec<_> = motions.par_iter().map(|m| extract(m, &p).unwrap()).collect();
                    std::hint::black_box(out);
                });
                reps += 1;
            }
            let s = t.elapsed().as_secs_f64();
            println!(
                "{:>3}: {threads} thread(s): {:>9.0} frames/s, {:.2} ms per clip; a 1,000-clip library of 200-frame clips ≈ {:.2} s",
                method.name(),
                (reps * frames) as f64 / s,
                1e3 * s / (reps * motions.len()) as f64,
                200_000.0 * s / (reps * frames) as f64
            );
        }
    }
}
