//! How much the anatomical frame correction `A_c` (see `features` docs)
//! varies between clips of one skeleton: per canonical joint, the largest
//! angle between a clip's `A_c` and the folder's mean, in degrees.
//!
//! cargo run --release -p mocap-parse --example frame_fix_spread -- DIR…
use glam::{DQuat, DVec4};
use mocap_parse::features::{analyse_file, ParseOptions};
use motion_model::CANON_JOINTS;
use rayon::prelude::*;

fn main() {
    for dir in std::env::args().skip(1) {
        let files = mocap_parse::cli::collect_inputs(&[dir.clone().into()]).expect("inputs");
        let fixes: Vec<(String, [DQuat; 16])> = files
            .par_iter()
            .map(|f| {
                let (clip, _, a) = analyse_file(f, &ParseOptions::default()).expect("parses");
                (clip.skeleton.joints.len().to_string(), a.frame_fix)
            })
            .collect();
        // One skeleton per joint count (enough to separate the data sets).
        let mut groups: std::collections::BTreeMap<String, Vec<[DQuat; 16]>> = Default::default();
        for (k, f) in fixes {
            groups.entry(k).or_default().push(f);
        }
        for (k, g) in groups {
            if g.len() < 2 {
                continue;
            }
            let mut line = format!("{dir} ({k} joints, {} clips):", g.len());
            for c in 0..16 {
                let r = g[0][c];
                let mut sum = DVec4::ZERO;
                for f in &g {
                    let q = if f[c].dot(r) < 0.0 { -f[c] } else { f[c] };
                    sum += DVec4::from(q);
                }
                let mean = DQuat::from_vec4(sum.normalize());
                let worst = g.iter().map(|f| f[c].angle_between(mean).to_degrees()).fold(0.0, f64::max);
                line += &format!(" {}={worst:.1}", CANON_JOINTS[c].name);
            }
            println!("{line}");
        }
    }
}
