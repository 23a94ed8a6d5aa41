//! P@10 of key-pose sketches on a library (scripts/find-eval.sh prints its
//! rows): `sketch_scan motions.jsonl SKETCH.json=CLASS …` — each sketch
//! searched with the defaults (one segment a take, the library's feature
//! families), P@10 = the share of the top 10 segments whose take has CLASS.

use std::path::Path;
use subseq::{find_sketch, read_sketch, FindOptions, Library, Purpose, SearchParams};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let lib: Vec<motion_model::Motion> = motion_model::io::read_jsonl(args[0].as_ref()).expect("motions");
    let features = mocap_parse::FeatureOptions::from_spec(&lib[0].spec()).expect("feature spec");
    let parse = mocap_parse::ParseOptions { features, ..Default::default() };
    let takes: Vec<usize> = (0..lib.len()).collect();
    for a in &args[1..] {
        let (file, class) = a.rsplit_once('=').expect("SKETCH=CLASS");
        let sk = read_sketch(Path::new(file), &parse).expect("sketch");
        let opts =
            FindOptions { search: SearchParams { top: 10, per_take: 1, ..Default::default() }, ..Default::default() };
        let weights = sk.weights.unwrap_or(opts.weights);
        let l = Library::new(&lib, &opts.families, &weights, Purpose::Poses, opts.rate).expect("layout");
        let segs = find_sketch(&sk, &l, &takes, &opts);
        let labels: Vec<&str> = segs.iter().map(|s| s.label.as_deref().unwrap_or("")).collect();
        let hits = labels.iter().filter(|&&l| l == class).count();
        let name = Path::new(file).file_name().map_or(file.into(), |n| n.to_string_lossy());
        println!("| {name} | {} | {class} | {:.1} | {} |", sk.positions.len(), hits as f64 / 10.0, labels.join(" "));
    }
}
