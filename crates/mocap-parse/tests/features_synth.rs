//! Features of the synthetic library (src/synth.rs), whose true speed,
//! turning rate and body size are known: root speed in body sizes per
//! second and yaw rate come out as planned, whatever the heading and scale.
//! Needs no external data.

use mocap_parse::{parse_motion, ParseOptions};
use mocap_synth::{clip_bvh_text, plan, SynthClass, SynthOptions};
use motion_model::Level;

fn mean(rows: &[Vec<f64>], f: impl Fn(&[f64]) -> f64) -> f64 {
    rows.iter().map(|r| f(r)).sum::<f64>() / rows.len() as f64
}

#[test]
fn synthetic_gaits_move_at_their_planned_speed_and_turns_at_their_rate() {
    let opts = SynthOptions {
        per_class: 6,
        classes: vec![SynthClass::Walk, SynthClass::WalkBack, SynthClass::Run, SynthClass::Turn],
        ..SynthOptions::default()
    };
    let clips = plan(&opts).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut walk_speeds = Vec::new();
    for c in &clips {
        let path = dir.path().join(&c.file);
        std::fs::write(&path, clip_bvh_text(c)).unwrap();
        let m = parse_motion(&path, &ParseOptions::default()).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(m.meta["skeleton"], "cmu-bvh");
        let l1 = m.level(Level::L1);
        let speed = mean(l1, |r| r[0].hypot(r[2]));
        let forward = mean(l1, |r| r[2]);
        let yaw_rate = mean(l1, |r| r[3]);
        // Leg length of the synthetic body: thigh 42 cm + shank 41 cm, scaled.
        let legs = 83.0 * c.scale;
        let body_size = m.meta["body_size"].as_f64().unwrap();
        assert!((body_size / legs - 1.0).abs() < 0.02, "{}: body size {body_size} vs {legs}", c.file);
        let planned = c.speed * 100.0 / legs;
        match c.class {
            SynthClass::Walk | SynthClass::WalkBack | SynthClass::Run => {
                assert!((speed / planned - 1.0).abs() < 0.2, "{}: {speed:.3} vs planned {planned:.3}", c.file);
                if c.class == SynthClass::WalkBack {
                    assert!(forward < -0.8 * speed, "{}: forward {forward:.3}", c.file);
                } else {
                    assert!(forward > 0.8 * speed, "{}: forward {forward:.3}", c.file);
                }
                if c.class == SynthClass::Walk {
                    // The band of tests/real_data.rs.
                    assert!(speed > 0.4 && speed < 2.6, "{}: {speed:.3}", c.file);
                    walk_speeds.push(speed);
                }
            }
            SynthClass::Turn => {
                let want = c.turn_rate_deg.to_radians();
                assert!(
                    (yaw_rate - want).abs() < 0.15 * want.abs() + 0.05,
                    "{}: yaw rate {yaw_rate:.3} vs {want:.3}",
                    c.file
                );
            }
            _ => unreachable!(),
        }
    }
    eprintln!("synthetic walk speeds, body sizes/s: {walk_speeds:.2?}");
    assert_eq!(walk_speeds.len(), 6);
}
