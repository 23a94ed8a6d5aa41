//! The labels of the example sketches' top 10 on a library:
//! `cargo run --release -p subseq --example sketch_scan -- motions.jsonl sketches/*.json`
//! (the library's feature families are the sketches' too).

use std::path::PathBuf;
use subseq::{find_sketch, read_sketch, FindOptions, Library, Purpose, SearchParams};

fn main() {
    let args: Vec<PathBuf> = std::env::args_os().skip(1).map(PathBuf::from).collect();
    let lib: Vec<motion_model::Motion> = motion_model::io::read_jsonl(&args[0]).expect("motions");
    let features = mocap_parse::FeatureOptions::from_spec(&lib[0].spec()).expect("feature spec");
    let parse = mocap_parse::ParseOptions { features, ..Default::default() };
    for p in &args[1..] {
        let sk = read_sketch(p, &parse).expect("sketch");
        let opts =
            FindOptions { search: SearchParams { top: 10, per_take: 1, ..Default::default() }, ..Default::default() };
        let weights = sk.weights.unwrap_or(opts.weights);
        let l = Library::new(&lib, &opts.families, &weights, Purpose::Poses, opts.rate).expect("layout");
        let takes: Vec<usize> = (0..lib.len()).collect();
        let segs = find_sketch(&sk, &l, &takes, &opts);
        let labels: Vec<String> = segs.iter().map(|s| s.label.clone().unwrap_or_default()).collect();
        println!("{}: {}", p.display(), labels.join(" "));
        for s in segs.iter().take(3) {
            println!("   {} {:.3} {}..{} {:?}", s.id, s.distance, s.start_frame, s.end_frame, s.keyframes);
        }
    }
}
