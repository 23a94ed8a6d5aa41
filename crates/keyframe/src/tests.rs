//! Tests of `extract` and the parameters on constructed motions.

use super::*;
use motion_model::rng::SplitMix64;
use motion_model::{Level, LevelWeights};

/// Feature dimensions per level, as mocap-parse lays them out (root: 6
/// values; 3 per joint rotation vector).
pub(crate) const DIMS: [usize; 5] = [6, 9, 15, 15, 6];

pub(crate) fn motion_from(
    id: &str,
    fps: f64,
    frames: usize,
    mut value: impl FnMut(Level, usize, usize) -> f64,
) -> Motion {
    let mut features = BTreeMap::new();
    for l in Level::ALL {
        let rows = (0..frames).map(|f| (0..DIMS[l.index()]).map(|j| value(l, f, j)).collect()).collect();
        features.insert(l, rows);
    }
    Motion {
        id: id.into(),
        label: None,
        fps,
        frames,
        features,
        source: None,
        meta: BTreeMap::new(),
        ..Default::default()
    }
}

/// A smooth random walk: every component drifts with a random velocity.
pub(crate) fn wander(seed: u64, frames: usize) -> Motion {
    let mut rng = SplitMix64::new(seed);
    let mut state: Vec<Vec<(f64, f64)>> = DIMS.iter().map(|&d| vec![(0.0, 0.0); d]).collect();
    let mut rows: BTreeMap<(usize, usize, usize), f64> = BTreeMap::new();
    for f in 0..frames {
        for (li, comps) in state.iter_mut().enumerate() {
            for (j, (x, v)) in comps.iter_mut().enumerate() {
                *v = 0.9 * *v + 0.05 * rng.normal();
                *x += *v;
                rows.insert((li, f, j), *x);
            }
        }
    }
    motion_from(&format!("wander-{seed}"), 30.0, frames, |l, f, j| rows[&(l.index(), f, j)])
}

/// `cycles` exactly identical cycles of `period` frames of a smooth gait-like
/// signal: two harmonics per component with fixed random phases.
pub(crate) fn cyclic(period: usize, cycles: usize) -> Motion {
    let mut rng = SplitMix64::new(42);
    let coef: Vec<Vec<[f64; 4]>> = DIMS
        .iter()
        .map(|&d| {
            (0..d)
                .map(|_| [rng.range(0.2, 1.0), rng.range(0.0, 6.3), rng.range(0.0, 0.3), rng.range(0.0, 6.3)])
                .collect()
        })
        .collect();
    motion_from("cyclic", 30.0, period * cycles, |l, f, j| {
        let [a, p, b, q] = coef[l.index()][j];
        // f % period makes the cycles bit-identical, not just equal in theory.
        let th = std::f64::consts::TAU * (f % period) as f64 / period as f64;
        a * (th + p).sin() + b * (2.0 * th + q).sin()
    })
}

fn check_shape(rec: &KeyframeRecord, frames: usize) {
    rec.validate(frames).unwrap();
    for sel in LevelSel::ALL {
        let kf = rec.get(sel);
        assert_eq!(kf[0], 0, "{sel}: frame 0 is always a key-frame");
        assert!(kf.windows(2).all(|w| w[0] < w[1]), "{sel}: {kf:?}");
    }
}

#[test]
fn frame_zero_always_and_indices_increase() {
    for seed in 0..6 {
        let m = wander(seed, 150);
        for method in [Method::Ace, Method::Ce] {
            for threshold in [
                DEFAULT_THRESHOLD,
                Threshold::relative(0.5, Scope::Motion),
                Threshold::Distance { value: 0.0 },
                Threshold::Sim { value: 0.5 },
                Threshold::Rate { per_second: 3.0, scope: Scope::Motion },
            ] {
                let p = KeyframeParams { method, threshold, ..Default::default() };
                let rec = extract(&m, &p).unwrap();
                check_shape(&rec, m.frames);
                assert_eq!(rec.method, method.name());
            }
        }
    }
}

#[test]
fn distance_zero_keeps_every_changing_frame() {
    let m = wander(9, 40);
    let p = KeyframeParams { method: Method::Ce, threshold: Threshold::Distance { value: 0.0 }, ..Default::default() };
    let rec = extract(&m, &p).unwrap();
    assert_eq!(rec.get(LevelSel::Body), (0..40).collect::<Vec<_>>().as_slice());
}

#[test]
fn constant_motion_gives_one_keyframe() {
    let m = motion_from("still", 30.0, 50, |l, _, j| l.number() as f64 * 0.1 + j as f64);
    for method in [Method::Ace, Method::Ce] {
        for threshold in [
            DEFAULT_THRESHOLD,
            Threshold::Distance { value: 0.0 },
            Threshold::Sim { value: 1e6 },
            Threshold::Rate { per_second: 10.0, scope: Scope::Motion },
        ] {
            let p = KeyframeParams { method, threshold, ..Default::default() };
            let rec = extract(&m, &p).unwrap();
            for sel in LevelSel::ALL {
                assert_eq!(rec.get(sel), &[0], "{method:?} {threshold:?} {sel}");
            }
            let rms = &rec.meta["reconstruction_rms"];
            assert_eq!(rms["body"], 0.0);
        }
    }
}

#[test]
fn single_frame_motion() {
    let m = motion_from("one", 30.0, 1, |_, _, j| j as f64);
    for method in [Method::Ace, Method::Ce] {
        let rec = extract(&m, &KeyframeParams::new(method)).unwrap();
        check_shape(&rec, 1);
    }
}

#[test]
fn output_is_deterministic_and_params_reproduce_the_record() {
    let m = wander(3, 200);
    for method in [Method::Ace, Method::Ce] {
        for threshold in [
            DEFAULT_THRESHOLD,
            Threshold::Rate { per_second: 5.0, scope: Scope::Motion },
            Threshold::Sim { value: 3.0 },
        ] {
            let p = KeyframeParams { method, threshold, ..Default::default() };
            let a = extract(&m, &p).unwrap();
            let b = extract(&m, &p).unwrap();
            assert_eq!(serde_json::to_string(&a).unwrap(), serde_json::to_string(&b).unwrap());
            // Through JSON text, as retrieve reads it from keyframes.jsonl.
            let text = serde_json::to_string(&a).unwrap();
            let back: KeyframeRecord = serde_json::from_str(&text).unwrap();
            let p2: KeyframeParams = serde_json::from_value(back.params.clone()).unwrap();
            assert_eq!(p2.distances.len(), 6, "resolved values are recorded");
            let c = extract(&m, &p2).unwrap();
            assert_eq!(c, back);
        }
    }
}

#[test]
fn library_scope_resolves_once_for_all() {
    let lib: Vec<Motion> = (0..4).map(|s| wander(s, 120)).collect();
    let req = KeyframeParams { threshold: Threshold::relative(3.0, Scope::Library), ..Default::default() };
    let err = extract(&lib[0], &req).unwrap_err();
    assert!(err.to_string().contains("resolve"), "{err}");
    let p = resolve(&req, &lib).unwrap();
    // The pooled median, by brute force.
    let mut steps: Vec<f64> = lib
        .iter()
        .flat_map(|m| m.level(Level::L3).windows(2).map(|w| distance(&w[0], &w[1])).collect::<Vec<_>>())
        .collect();
    steps.sort_by(f64::total_cmp);
    let n = steps.len();
    let med = if n % 2 == 1 { steps[n / 2] } else { 0.5 * (steps[n / 2 - 1] + steps[n / 2]) };
    assert!((p.distances[&LevelSel::Level(Level::L3)] - 3.0 * med).abs() < 1e-12);
    // Every motion and a "query" get the same thresholds.
    for m in &lib {
        let rec = extract(m, &p).unwrap();
        let back: KeyframeParams = serde_json::from_value(rec.params).unwrap();
        assert_eq!(back, p);
    }
    // A rate over the library: total key-frames near rate × seconds.
    let req =
        KeyframeParams { threshold: Threshold::Rate { per_second: 6.0, scope: Scope::Library }, ..Default::default() };
    let p = resolve(&req, &lib).unwrap();
    let total: usize = lib.iter().map(|m| extract(m, &p).unwrap().get(LevelSel::Body).len()).sum();
    let want = 6.0 * 4.0 * 120.0 / 30.0;
    assert!((total as f64 - want).abs() <= 4.0, "{total} vs {want}");
}

#[test]
fn motion_scope_resolves_on_each_motion() {
    let a = wander(1, 100);
    let mut b = a.clone();
    b.id = "scaled".into();
    for rows in b.features.values_mut() {
        for r in rows.iter_mut() {
            for x in r.iter_mut() {
                *x *= 10.0;
            }
        }
    }
    // A relative threshold is unit-free: scaling the features changes the
    // resolved distance, not the key-frames.
    let p = KeyframeParams::default();
    let ra = extract(&a, &p).unwrap();
    let rb = extract(&b, &p).unwrap();
    assert_eq!(ra.keyframes, rb.keyframes);
    let pa: KeyframeParams = serde_json::from_value(ra.params).unwrap();
    let pb: KeyframeParams = serde_json::from_value(rb.params).unwrap();
    let (da, db) = (pa.distances[&LevelSel::Body], pb.distances[&LevelSel::Body]);
    assert!((db / da - 10.0).abs() < 1e-9, "{da} {db}");
}

#[test]
fn rate_hits_its_target_per_motion() {
    let m = wander(5, 300); // 10 s
    for method in [Method::Ace, Method::Ce] {
        for rate in [1.0, 4.0, 10.0] {
            let p = KeyframeParams {
                method,
                threshold: Threshold::Rate { per_second: rate, scope: Scope::Motion },
                ..Default::default()
            };
            let rec = extract(&m, &p).unwrap();
            for sel in LevelSel::ALL {
                let n = rec.get(sel).len() as f64;
                assert!((n - rate * 10.0).abs() <= 2.0, "{method:?} {rate}/s {sel}: {n}");
            }
        }
    }
}

#[test]
fn four_identical_cycles_ace_stays_in_the_first() {
    let period = 30;
    let m = cyclic(period, 4);
    // At 1.5× and 2× the median step ACE keeps 8–12 key-frames, at 5× two or
    // three, all in cycle 1; CE repeats itself in every cycle (≈ 12, 5
    // per cycle). At 3× and 4× a level leaks one key-frame into cycle 2:
    // see `ace_centroid_drift_can_leak_into_a_later_cycle`.
    for factor in [1.5, 2.0, 5.0] {
        let threshold = Threshold::relative(factor, Scope::Motion);
        let ace_rec = extract(&m, &KeyframeParams { method: Method::Ace, threshold, ..Default::default() }).unwrap();
        let ce_rec = extract(&m, &KeyframeParams { method: Method::Ce, threshold, ..Default::default() }).unwrap();
        let ap: KeyframeParams = serde_json::from_value(ace_rec.params.clone()).unwrap();
        let cp: KeyframeParams = serde_json::from_value(ce_rec.params.clone()).unwrap();
        assert_eq!(ap.distances, cp.distances, "same threshold for both");
        for sel in LevelSel::ALL {
            let a = ace_rec.get(sel);
            let c = ce_rec.get(sel);
            assert!(a.iter().all(|&f| f < period), "factor {factor} {sel}: ACE {a:?}");
            for cycle in 0..4 {
                let r = cycle * period..(cycle + 1) * period;
                assert!(c.iter().any(|f| r.contains(f)), "factor {factor} {sel}: CE {c:?} misses cycle {cycle}");
            }
            assert!(a.len() > 1 && a.len() < c.len(), "factor {factor} {sel}: {} vs {}", a.len(), c.len());
        }
    }
}

#[test]
fn bad_params_and_motions_are_errors_not_panics() {
    let m = wander(0, 10);
    for threshold in [
        Threshold::Sim { value: 0.0 },
        Threshold::Sim { value: -1.0 },
        Threshold::Sim { value: f64::INFINITY },
        Threshold::Distance { value: f64::NAN },
        Threshold::relative(-1.0, Scope::Motion),
        Threshold::Rate { per_second: 0.0, scope: Scope::Motion },
    ] {
        let p = KeyframeParams { threshold, ..Default::default() };
        assert!(matches!(extract(&m, &p), Err(KeyframeError::Params(_))), "{threshold:?}");
    }
    let p = KeyframeParams {
        similarity: Similarity::NegExp,
        threshold: Threshold::Sim { value: 1.5 },
        ..Default::default()
    };
    assert!(extract(&m, &p).is_err());
    // A params file's family weights are not parsed from `--families`.
    let families = motion_model::FamilySel(vec![(motion_model::family::LEGACY_FAMILY.into(), -1.0)]);
    let e = extract(&m, &KeyframeParams { families, ..Default::default() }).unwrap_err();
    assert!(e.to_string().contains("family weight"), "{e}");
    let mut bad = m.clone();
    bad.features.get_mut(&Level::L2).unwrap().pop();
    let err = extract(&bad, &KeyframeParams::default()).unwrap_err();
    assert!(matches!(err, KeyframeError::Motion { .. }), "{err}");
    assert!(err.to_string().contains("L2"), "{err}");
}

#[test]
fn params_serialise_in_the_documented_shape() {
    let v = serde_json::to_value(KeyframeParams::new(Method::Ce)).unwrap();
    assert_eq!(v["method"], "ce");
    assert_eq!(v["similarity"], "reciprocal");
    assert_eq!(v["threshold"]["kind"], "relative");
    assert_eq!(v["threshold"]["scope"], "motion");
    assert_eq!(v["threshold"]["factor"], 3.0);
    assert_eq!(v["threshold"]["step_s"], 1.0 / 30.0);
    // step_s may be left out of hand-written params.
    let t: Threshold = serde_json::from_str(r#"{"kind":"relative","factor":2,"scope":"library"}"#).unwrap();
    assert_eq!(t, Threshold::relative(2.0, Scope::Library));
    assert_eq!(serde_json::to_value(Method::Ace).unwrap(), "ace");
}

#[test]
fn trace_matches_the_record() {
    let m = wander(2, 90);
    for method in [Method::Ace, Method::Ce] {
        let (rec, trace) = extract_traced(&m, &KeyframeParams::new(method)).unwrap();
        assert_eq!(rec, extract(&m, &KeyframeParams::new(method)).unwrap());
        assert_eq!(trace.len(), 6 * 90);
        for sel in LevelSel::ALL {
            let rows: Vec<&TraceRow> = trace.iter().filter(|r| r.sel == sel).collect();
            let flagged: Vec<usize> = rows.iter().filter(|r| r.keyframe).map(|r| r.frame).collect();
            assert_eq!(flagged, rec.get(sel), "{method:?} {sel}");
            for r in &rows[1..] {
                // The threshold rule, read back from the trace.
                assert_eq!(r.keyframe, r.value.unwrap() < r.threshold, "{method:?} {sel} frame {}", r.frame);
            }
            assert_eq!(rows[0].value, None);
        }
    }
}

/// The paper's compactness claim (§6.1) is not a theorem: running-mean
/// centroids (Eq. 5) move away from the frame that founded them, so the
/// same pose one cycle later can be farther than D from every centroid.
/// On the 4-cycle motion at 4× the median step, L1's cluster founded by
/// frame 12 has drifted by more than D by the time frame 42 (= frame 12)
/// comes, and ACE founds a new cluster there.
#[test]
fn ace_centroid_drift_can_leak_into_a_later_cycle() {
    let m = cyclic(30, 4);
    let rows = m.level(Level::L1);
    assert_eq!(rows[42], rows[12], "bit-identical cycles");
    let d = 4.0 * median_step(rows);
    let a = ace(rows, 1.0 / d);
    assert_eq!(a.keyframes, vec![0, 12, 27, 42]);
    // Replay to frame 42: its founder's cluster is out of reach.
    let before = ace(&rows[..42], 1.0 / d);
    let k = before.cluster_of[12];
    assert_eq!(before.keyframes[k], 12);
    assert!(distance(&rows[12], &before.centroids[k]) > d);
    assert!(before.centroids.iter().all(|c| distance(&rows[42], c) > d));
}

#[test]
fn relative_threshold_does_not_depend_on_the_frame_rate() {
    // The same motion at 30 fps and upsampled ×4 to 120 fps (linear
    // interpolation): the 1/30 s step is the same, the frame step is not.
    let m30 = wander(4, 121);
    let m120 = motion_from("m120", 120.0, 481, |l, f, j| {
        let rows = m30.level(l);
        let (a, r) = (f / 4, (f % 4) as f64 / 4.0);
        let b = (a + 1).min(120);
        rows[a][j] + r * (rows[b][j] - rows[a][j])
    });
    let p = KeyframeParams::default();
    let d = |m: &Motion, p: &KeyframeParams| -> f64 {
        let r = extract(m, p).unwrap();
        serde_json::from_value::<KeyframeParams>(r.params).unwrap().distances[&LevelSel::Body]
    };
    let (d30, d120) = (d(&m30, &p), d(&m120, &p));
    assert!((d120 / d30 - 1.0).abs() < 0.1, "{d30} vs {d120}");
    let frame_step = KeyframeParams {
        threshold: Threshold::Relative { factor: 3.0, scope: Scope::Motion, step_s: 1.0 / 120.0 },
        ..p.clone()
    };
    let ratio = d(&m120, &frame_step) / d30;
    assert!((ratio - 0.25).abs() < 0.03, "{ratio}");
    assert_eq!(step_lag(1.0 / 30.0, 120.0), 4);
    assert_eq!(step_lag(1.0 / 30.0, 15.0), 1);
}

#[test]
fn count_search_hits_every_target_count() {
    // Brute force over targets: the search must land on the target or next
    // to it (CE counts can jump by 2 where a key-frame moves).
    let m = wander(7, 150);
    let rows = rows_for(&m, LevelSel::Body, &Default::default());
    for method in [Method::Ace, Method::Ce] {
        let mut exact = 0;
        for target in 1..=40 {
            let d = distance_for_count(std::slice::from_ref(&rows), method, Similarity::Reciprocal, target as f64);
            let n = params::run(&rows, method, Similarity::Reciprocal, d).len();
            assert!(n.abs_diff(target) <= 1, "{method:?} target {target}: got {n} at D={d}");
            exact += (n == target) as usize;
        }
        assert!(exact >= 36, "{method:?}: only {exact}/40 exact");
    }
}

#[test]
fn level_sets_weigh_levels_like_the_body() {
    let m = wander(11, 30);
    let w = LevelWeights::default();
    assert_eq!(level_set_rows(&m, &Level::ALL, &w), motion_model::body_rows(&m, &w, None));
    let set = level_set_rows(&m, &[Level::L2, Level::L3], &w);
    let (l2, l3) = (m.level(Level::L2), m.level(Level::L3));
    for f in 1..30 {
        let want = (w.get(Level::L2) * distance(&l2[f], &l2[0]).powi(2)
            + w.get(Level::L3) * distance(&l3[f], &l3[0]).powi(2))
        .sqrt();
        assert!((distance(&set[f], &set[0]) - want).abs() < 1e-12);
    }
    // ACE runs on a level set like on any rows.
    let a = ace(&set, 1.0 / (3.0 * median_step(&set)));
    assert_eq!(a.keyframes[0], 0);
    assert!(a.keyframes.len() > 1);
}

#[test]
fn uniform_keeps_evenly_spaced_frames_on_every_level() {
    let p = KeyframeParams {
        method: Method::Uniform,
        threshold: Threshold::Rate { per_second: 10.0, scope: Scope::Motion },
        ..Default::default()
    };
    let rec = extract(&wander(1, 31), &p).unwrap();
    for sel in LevelSel::ALL {
        assert_eq!(rec.get(sel), &[0, 3, 6, 9, 12, 15, 18, 21, 24, 27, 30], "{sel}");
    }
    assert_eq!(rec.method, "uniform");
    // The record reproduces itself, and 120 fps keeps every 12th frame.
    let back: KeyframeParams = serde_json::from_value(rec.params.clone()).unwrap();
    assert_eq!(extract(&wander(1, 31), &back).unwrap(), rec);
    assert_eq!(params::uniform_frames(40, 120.0, 10.0), vec![0, 12, 24, 36]);
    // A rate above the frame rate keeps every frame once, in as many steps
    // as frames however high the rate; past params::MAX_RATE it is refused.
    for per_second in [params::MAX_RATE * 2.0, 1e300, f64::NAN] {
        let huge = KeyframeParams { threshold: Threshold::Rate { per_second, scope: Scope::Motion }, ..p.clone() };
        assert!(extract(&wander(1, 31), &huge).unwrap_err().to_string().contains("rate"), "{per_second}");
    }
    assert_eq!(params::uniform_frames(4, 30.0, 100.0), vec![0, 1, 2, 3]);
    assert_eq!(params::uniform_frames(4, 30.0, 1e300), vec![0, 1, 2, 3]);
    let no_rate = KeyframeParams { method: Method::Uniform, ..Default::default() };
    assert!(extract(&wander(1, 31), &no_rate).unwrap_err().to_string().contains("rate"));
}

#[test]
fn families_choose_the_columns_key_frames_see() {
    use motion_model::family::{FamilySpec, FeatureSpec};
    // The same walk twice side by side with a constant family: selecting
    // the walk gives the walk's own key-frames.
    let walk = wander(3, 60);
    let mut both = walk.clone();
    for l in Level::ALL {
        for row in both.features.get_mut(&l).unwrap() {
            row.extend(std::iter::repeat_n(7.0, 2));
        }
    }
    let dims = DIMS.map(|d| d);
    both.feature_spec = Some(FeatureSpec {
        families: vec![FamilySpec::new("walk", dims), FamilySpec::new("still", [2; 5])],
        settings: Default::default(),
    });
    let p = KeyframeParams { families: "walk".parse().unwrap(), ..Default::default() };
    let plain = extract(&walk, &KeyframeParams::default()).unwrap();
    assert_eq!(extract(&both, &p).unwrap().keyframes, plain.keyframes);
    let missing = KeyframeParams { families: "speed".parse().unwrap(), ..Default::default() };
    let e = extract(&both, &missing).unwrap_err().to_string();
    assert!(e.contains("speed") && e.contains("walk,still"), "{e}");
}
