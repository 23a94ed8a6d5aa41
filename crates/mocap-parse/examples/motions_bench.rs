//! Throughput of the whole `mocap-parse` motions path (read + FK + mapping +
//! features, i.e. `parse_motion`) and of the features stage alone, in MB of
//! file text per second and frames per second, single threaded and on all
//! rayon threads. Best of 3 passes; files come from the OS cache after the
//! first pass.
//!
//! ```text
//! cargo run --release -p mocap-parse --example motions_bench -- ../shared/data/*/
//! ```

use mocap_parse::features::{analyse, ParseOptions};
use mocap_parse::mapping::resolve;
use mocap_parse::{forward_kinematics, parse_motion, read_clip};
use rayon::prelude::*;
use std::path::PathBuf;
use std::time::Instant;

fn best(passes: usize, mut f: impl FnMut() -> usize) -> f64 {
    (0..passes)
        .map(|_| {
            let t = Instant::now();
            std::hint::black_box(f());
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() {
    let dirs: Vec<PathBuf> = std::env::args().skip(1).map(PathBuf::from).collect();
    if dirs.is_empty() {
        eprintln!("usage: motions_bench DIR_OR_FILE…");
        std::process::exit(2);
    }
    let files = mocap_parse::cli::collect_inputs(&dirs).unwrap_or_else(|e| panic!("{e}"));
    let bytes: u64 = files.iter().map(|f| std::fs::metadata(f).unwrap().len()).sum();
    let mb = bytes as f64 / 1e6;
    let opts = ParseOptions::default();
    let clips: Vec<_> = files
        .par_iter()
        .map(|f| {
            let c = read_clip(f, None, None).unwrap_or_else(|e| panic!("{e}"));
            let fk = forward_kinematics(&c);
            let map = resolve(&c.skeleton, None, f).unwrap();
            (c, fk, map, f.clone())
        })
        .collect();
    let frames: usize = clips.iter().map(|c| c.0.frames).sum();
    println!("{} files, {mb:.1} MB, {frames} frames, {} threads", files.len(), rayon::current_num_threads());

    let one = |f: &PathBuf| parse_motion(f, &opts).unwrap().frames;
    let t1 = best(3, || files.iter().map(one).sum());
    let tn = best(3, || files.par_iter().map(one).sum());
    println!(
        "parse_motion:  1 thread {:7.1} MB/s {:9.0} frames/s | all threads {:7.1} MB/s {:9.0} frames/s",
        mb / t1,
        frames as f64 / t1,
        mb / tn,
        frames as f64 / tn
    );
    let feat = |(c, fk, map, f): &(mocap_parse::Clip, mocap_parse::Fk, mocap_parse::mapping::Resolved, PathBuf)| {
        analyse(c, fk, map, None, f).unwrap().frames
    };
    let t1 = best(3, || clips.iter().map(feat).sum());
    let tn = best(3, || clips.par_iter().map(feat).sum());
    println!(
        "features only: 1 thread {:9.0} frames/s | all threads {:9.0} frames/s",
        frames as f64 / t1,
        frames as f64 / tn
    );
}
