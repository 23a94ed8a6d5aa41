//! Threshold sweep on real clips: key-frame counts and reconstruction RMS of
//! ACE and CE at equal threshold, and CE at ACE's key-frame count. The
//! numbers behind the default threshold (docs/keyframe.md, "Choosing the
//! default"), and a speed figure.
//!
//! cargo run --release -p keyframe --example sweep -- [--synth] FILE…
//! (`--synth` adds the synthetic library's walk and run clips.)

use keyframe::{extract, rows_for, KeyframeParams, Method, Scope, Threshold};
use motion_model::{LevelSel, LevelWeights, Motion};
use std::path::PathBuf;
use std::time::Instant;

fn main() {
    let mut files: Vec<PathBuf> = Vec::new();
    let mut motions: Vec<Motion> = Vec::new();
    let mut synth_dir = None;
    for a in std::env::args().skip(1) {
        if a == "--synth" {
            let dir = std::env::temp_dir().join(format!("keyframe-sweep-{}", std::process::id()));
            let clips = mocap_synth::generate(&dir, &mocap_synth::SynthOptions::default()).expect("synth");
            for c in clips.iter().filter(|c| c.index < 3 && matches!(c.class.name(), "walk" | "run")) {
                files.push(dir.join(&c.file));
            }
            synth_dir = Some(dir);
        } else {
            files.push(a.into());
        }
    }
    for f in &files {
        match mocap_parse::parse_motion(f, &Default::default()) {
            Ok(m) => motions.push(m),
            Err(e) => eprintln!("skip {}: {e}", f.display()),
        }
    }
    if let Some(d) = synth_dir {
        let _ = std::fs::remove_dir_all(d);
    }
    let w = LevelWeights::default();
    summary(&motions, &w);
    println!("clip,frames,fps,factor,sel,ace_n,ce_n,ace_per_s,ce_per_s,ace_rms,ce_rms,ce_at_ace_n,ce_rms_at_ace_n,ace_last_kf_s");
    for m in &motions {
        for factor in [1.0, 2.0, 3.0, 4.0, 6.0, 8.0] {
            let threshold = Threshold::relative(factor, Scope::Motion);
            let a = extract(m, &KeyframeParams { method: Method::Ace, threshold, ..Default::default() }).unwrap();
            let c = extract(m, &KeyframeParams { method: Method::Ce, threshold, ..Default::default() }).unwrap();
            for sel in [
                LevelSel::Level(motion_model::Level::L1),
                LevelSel::Level(motion_model::Level::L2),
                LevelSel::Level(motion_model::Level::L3),
                LevelSel::Body,
            ] {
                let rows = rows_for(m, sel, &w);
                let (an, cn) = (a.get(sel).len(), c.get(sel).len());
                let d = keyframe::distance_for_count(
                    std::slice::from_ref(&rows),
                    Method::Ce,
                    Default::default(),
                    an as f64,
                );
                let ce_eq = keyframe::ce_with(&rows, Default::default(), 1.0 / d).keyframes;
                let secs = m.frames as f64 / m.fps;
                println!(
                    "{},{},{},{factor},{sel},{an},{cn},{:.2},{:.2},{:.4},{:.4},{},{:.4},{:.2}",
                    m.id,
                    m.frames,
                    m.fps,
                    an as f64 / secs,
                    cn as f64 / secs,
                    a.meta["reconstruction_rms"][sel.name()].as_f64().unwrap(),
                    c.meta["reconstruction_rms"][sel.name()].as_f64().unwrap(),
                    ce_eq.len(),
                    keyframe::reconstruction_error(&rows, &ce_eq),
                    *a.get(sel).last().unwrap() as f64 / m.fps,
                );
            }
        }
    }
    // Speed: default parameters, all levels and the body, one thread.
    let frames: usize = motions.iter().map(|m| m.frames).sum();
    for method in [Method::Ace, Method::Ce] {
        let p = KeyframeParams::new(method);
        let t = Instant::now();
        let mut n = 0;
        while t.elapsed().as_secs_f64() < 1.0 {
            for m in &motions {
                std::hint::black_box(extract(m, &p).unwrap());
            }
            n += 1;
        }
        let fps = (n * frames) as f64 / t.elapsed().as_secs_f64();
        eprintln!("keyframe {}: {:.0} frames/s (L1–L5 + body, default threshold, 1 thread)", method.name(), fps);
    }
}

/// Per factor, over all clips (body rows): the figures that chose the
/// default threshold.
fn summary(motions: &[Motion], w: &LevelWeights) {
    eprintln!("{} clips", motions.len());
    eprintln!("factor | CE kf/s | ACE kf/clip | ACE kf/s | ACE=1 share | ACE last kf ≤ 1.2 s | coverage ACE / CE-at-ACE-count");
    for factor in [1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0] {
        let threshold = Threshold::relative(factor, Scope::Motion);
        let (mut ce_rate, mut ace_n, mut ace_rate, mut single, mut early, mut cov_a, mut cov_c) =
            (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        for m in motions {
            let a = extract(m, &KeyframeParams { method: Method::Ace, threshold, ..Default::default() }).unwrap();
            let c = extract(m, &KeyframeParams { method: Method::Ce, threshold, ..Default::default() }).unwrap();
            let secs = m.frames as f64 / m.fps;
            let (ak, ck) = (a.get(LevelSel::Body), c.get(LevelSel::Body));
            ce_rate += ck.len() as f64 / secs;
            ace_n += ak.len() as f64;
            ace_rate += ak.len() as f64 / secs;
            single += (ak.len() == 1) as u8 as f64;
            early += (*ak.last().unwrap() as f64 / m.fps <= 1.2) as u8 as f64;
            let rows = rows_for(m, LevelSel::Body, w);
            let d = keyframe::distance_for_count(
                std::slice::from_ref(&rows),
                Method::Ce,
                Default::default(),
                ak.len() as f64,
            );
            let ce_eq = keyframe::ce_with(&rows, Default::default(), 1.0 / d).keyframes;
            cov_a += keyframe::coverage_error(&rows, ak);
            cov_c += keyframe::coverage_error(&rows, &ce_eq);
        }
        let n = motions.len() as f64;
        eprintln!(
            "{factor:>6} | {:>7.2} | {:>11.2} | {:>8.2} | {:>11.2} | {:>19.2} | {:.3} / {:.3}",
            ce_rate / n,
            ace_n / n,
            ace_rate / n,
            single / n,
            early / n,
            cov_a / n,
            cov_c / n
        );
    }
}
