//! ACE against CE on real walks and runs ($MOCAP_DATA) and on the synthetic
//! library's: the claims of §6.1, checked and reported as measured.
//!
//! `MOCAP_DATA=/work/shared/data cargo test -p keyframe --test real_data -- --nocapture`

use keyframe::{
    ce_with, coverage_error, distance_for_count, extract, reconstruction_error, rows_for, KeyframeParams, Method,
    Similarity,
};
use motion_model::{LevelSel, LevelWeights, Motion};
use std::path::Path;

const CLIPS: [&str; 5] = [
    "bandai-namco-1/dataset-1_walk_normal_001.bvh",
    "bandai-namco-1/dataset-1_run_normal_001.bvh",
    "bandai-namco-1/dataset-1_run_happy_001.bvh",
    "cmu-asf-amc/02_01.amc",
    "cmu-asf-amc/09_01.amc",
];

use motion_model::testdata::mocap_data as data_dir;

fn parse(path: &Path) -> Motion {
    assert!(path.is_file(), "missing {}", path.display());
    // The paper's features: these tests reproduce its §6.1 claims.
    let opts = mocap_parse::ParseOptions { features: mocap_parse::FeatureOptions::paper(), ..Default::default() };
    mocap_parse::parse_motion(path, &opts).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The synthetic library's first walk and run (always available).
fn synth() -> Vec<Motion> {
    let dir = tempfile::tempdir().unwrap();
    let clips = mocap_synth::generate(dir.path(), &mocap_synth::SynthOptions::default()).unwrap();
    ["walk", "run"]
        .iter()
        .map(|class| {
            let c = clips.iter().find(|c| c.class.name() == *class).unwrap();
            parse(&dir.path().join(&c.file))
        })
        .collect()
}

fn motions() -> Vec<Motion> {
    let mut ms = synth();
    if let Some(dir) = data_dir() {
        ms.extend(CLIPS.iter().map(|c| parse(&dir.join(c))));
    }
    ms
}

#[test]
fn ace_keeps_fewer_keyframes_than_ce_at_equal_threshold() {
    let (ace_p, ce_p) = (KeyframeParams::new(Method::Ace), KeyframeParams::new(Method::Ce));
    println!("{:<34} {:>6} | ACE n / CE n per level", "clip (default threshold)", "frames");
    for m in motions() {
        let a = extract(&m, &ace_p).unwrap();
        let c = extract(&m, &ce_p).unwrap();
        // Both resolve the same thresholds from the same request.
        assert_eq!(a.params["distances"], c.params["distances"]);
        let mut line = String::new();
        for sel in LevelSel::ALL {
            let (an, cn) = (a.get(sel).len(), c.get(sel).len());
            line.push_str(&format!(" {sel} {an}/{cn}"));
            assert!(an <= cn, "{} {sel}: ACE {an} > CE {cn}", m.id);
        }
        println!("{:<34} {:>6} |{line}", m.id, m.frames);
        let (an, cn) = (a.get(LevelSel::Body).len(), c.get(LevelSel::Body).len());
        assert!(an < cn, "{}: body ACE {an} vs CE {cn}", m.id);
    }
}

#[test]
fn reconstruction_error_at_equal_keyframe_count() {
    // CE's threshold is searched so that it keeps as many body key-frames
    // as ACE does at the default (or the nearest count CE can reach); both
    // errors are reported. ACE's sets are
    // compact (later cycles reuse the first cycle's clusters), so holding
    // and interpolating them in time is expected to reconstruct worse than
    // CE's, which follow the motion in order.
    let w = LevelWeights::default();
    let (mut sum_a, mut sum_c, mut cov_a, mut cov_c, mut n) = (0.0, 0.0, 0.0, 0.0, 0);
    println!(
        "{:<34} {:>4} {:>4} {:>10} {:>10} {:>10} {:>10}",
        "clip (body)", "ACE", "CE", "ACE rms", "CE rms", "ACE cover", "CE cover"
    );
    for m in motions() {
        let rows = rows_for(&m, LevelSel::Body, &w);
        let a = extract(&m, &KeyframeParams::new(Method::Ace)).unwrap();
        let akf = a.get(LevelSel::Body);
        let d = distance_for_count(std::slice::from_ref(&rows), Method::Ce, Similarity::Reciprocal, akf.len() as f64);
        let ckf = ce_with(&rows, Similarity::Reciprocal, 1.0 / d).keyframes;
        let (ea, ec) = (reconstruction_error(&rows, akf), reconstruction_error(&rows, &ckf));
        let (ga, gc) = (coverage_error(&rows, akf), coverage_error(&rows, &ckf));
        println!("{:<34} {:>4} {:>4} {ea:>10.4} {ec:>10.4} {ga:>10.4} {gc:>10.4}", m.id, akf.len(), ckf.len());
        assert!(ga.is_finite() && gc.is_finite());
        assert_eq!(a.meta["coverage_rms"]["body"].as_f64().unwrap(), ga);
        assert!(ea.is_finite() && ec.is_finite() && ea >= 0.0 && ec >= 0.0);
        // CE cannot always reach ACE's count: on a periodic walk its count
        // jumps from 1 to about one per cycle once D drops below the
        // motion's diameter. The search must still do as well as a brute
        // scan of 400 thresholds.
        let hi = 2.0 * rows.iter().map(|r| keyframe::distance(r, &rows[0])).fold(0.0, f64::max);
        let brute = (0..=400)
            .map(|i| {
                ce_with(&rows, Similarity::Reciprocal, 1.0 / (hi * i as f64 / 400.0))
                    .keyframes
                    .len()
                    .abs_diff(akf.len())
            })
            .min()
            .unwrap();
        assert!(
            ckf.len().abs_diff(akf.len()) <= brute,
            "{}: CE count {} vs ACE {}, brute gap {brute}",
            m.id,
            ckf.len(),
            akf.len()
        );
        // The record carries the same figure.
        assert_eq!(a.meta["reconstruction_rms"]["body"].as_f64().unwrap(), ea);
        if akf.len() > 1 {
            sum_a += ea;
            sum_c += ec;
            cov_a += ga;
            cov_c += gc;
            n += 1;
        }
    }
    let k = n as f64;
    println!(
        "mean over {n} clips with > 1 key-frame: reconstruction ACE {:.4}, CE {:.4}; coverage ACE {:.4}, CE {:.4}",
        sum_a / k,
        sum_c / k,
        cov_a / k,
        cov_c / k
    );
    assert!(n >= 1);
    // The order-free figure is where ACE's clustering shows (§6.1: compact
    // and representative): at the same count its poses cover the motion
    // better on average.
    assert!(cov_a < cov_c, "coverage ACE {} vs CE {}", cov_a / k, cov_c / k);
}

#[test]
#[ignore = "needs MOCAP_DATA"]
fn ace_keyframes_of_a_real_walk_lie_in_its_first_cycle() {
    // Fig. 6 on real data: the Bandai-Namco normal walk (6.5 s, ~1.1 s
    // gait cycle) at the default threshold.
    let dir = motion_model::testdata::need_data();
    let m = parse(&dir.join(CLIPS[0]));
    let a = extract(&m, &KeyframeParams::new(Method::Ace)).unwrap();
    let c = extract(&m, &KeyframeParams::new(Method::Ce)).unwrap();
    let last = |kf: &[usize]| *kf.last().unwrap() as f64 / m.fps;
    let (la, lc) = (last(a.get(LevelSel::Body)), last(c.get(LevelSel::Body)));
    println!("{}: last body key-frame ACE {la:.2} s, CE {lc:.2} s of {:.2} s", m.id, m.frames as f64 / m.fps);
    assert!(la < 1.2, "ACE's last key-frame at {la} s");
    assert!(lc > m.frames as f64 / m.fps - 1.2, "CE's last key-frame at {lc} s");
}
