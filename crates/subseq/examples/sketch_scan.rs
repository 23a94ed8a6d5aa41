//! P@10 of the example sketches on a synthetic library:
//! `cargo run --release -p subseq --example sketch_scan -- motions.jsonl sketches/*.json`
//! (each sketch's class is the label most of its top 10 should have: the
//! file's `"class"` field).

use std::path::PathBuf;
use subseq::{find_sketch, library_series, read_sketch, FindOptions, SearchParams};

fn main() {
    let args: Vec<PathBuf> = std::env::args_os().skip(1).map(PathBuf::from).collect();
    let lib: Vec<motion_model::Motion> = motion_model::io::read_jsonl(&args[0]).expect("motions");
    for p in &args[1..] {
        let sk = read_sketch(p, &Default::default(), &Default::default()).expect("sketch");
        let opts =
            FindOptions { search: SearchParams { top: 10, per_take: 1, ..Default::default() }, ..Default::default() };
        let series = library_series(&lib, &sk.weights, opts.rate);
        let takes: Vec<usize> = (0..lib.len()).collect();
        let segs = find_sketch(&sk, &lib, &series, &takes, &opts);
        let labels: Vec<String> = segs.iter().map(|s| s.label.clone().unwrap_or_default()).collect();
        println!("{}: {}", p.display(), labels.join(" "));
        for s in segs.iter().take(3) {
            println!("   {} {:.3} {}..{} {:?}", s.id, s.distance, s.start_frame, s.end_frame, s.keyframes);
        }
    }
}
