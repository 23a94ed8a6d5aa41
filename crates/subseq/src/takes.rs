//! Long takes with known content: labelled clips joined end to end with
//! short blends, and the ground-truth segment of every clip. The
//! evaluation's data (`examples/make_takes.rs`, `scripts/find-eval.sh`)
//! and the tests' known takes.
//!
//! Clips are joined as feature rows (`motions.jsonl` records), not as
//! skeletons, so clips of any skeleton can be joined: every clip's rows
//! are copied unchanged, and between two clips `blend` rows interpolate
//! linearly from the last row of one to the first row of the next (the
//! root velocity ramps, the joint positions move over). The features are
//! invariant to the heading and place of the body (`mocap-parse`), so a
//! joined take reads as one capture whose actor turns and walks between
//! takes only as the clips did. The two families that describe a motion
//! relative to all of it are made again for the take, as mocap-parse would
//! for one capture: the `trajectory` family's path since the first frame
//! is one path (each clip's continues from where the last one ended, the
//! blend rows standing still, turned by the take's heading there — the
//! integral of its yaw rate, as [`crate::Series::window`] turns it back),
//! and the `shape` family is the take's positions about the take's mean.
//! Nothing of a clip's own start or extent is left in them for a search to
//! find.

use motion_model::rng::SplitMix64;
use motion_model::{Level, Motion};
use std::collections::BTreeMap;
use std::ops::Range;

/// Where one clip lies in a take: frames `start_frame ..= end_frame`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TruthSegment {
    pub take: String,
    pub start_frame: usize,
    pub end_frame: usize,
    pub label: Option<String>,
    pub clip: String,
}

/// Joins `clips` (one frame rate, one feature shape) into one take with
/// `blend` interpolated frames between clips.
///
/// # Errors
/// When the clips differ in frame rate or feature dimensions.
pub fn concatenate(id: &str, clips: &[&Motion], blend: usize) -> Result<(Motion, Vec<TruthSegment>), String> {
    let first = clips.first().ok_or("a take needs at least one clip")?;
    let mut features: BTreeMap<Level, Vec<Vec<f64>>> = Level::ALL.iter().map(|&l| (l, Vec::new())).collect();
    let mut truth = Vec::new();
    let mut frames = 0;
    for (i, c) in clips.iter().enumerate() {
        check_alike(c, first)?;
        if i > 0 {
            push_blend(&mut features, c, blend);
            frames += blend;
        }
        for l in Level::ALL {
            features.get_mut(&l).expect("every level").extend(c.level(l).iter().cloned());
        }
        truth.push(TruthSegment {
            take: id.to_string(),
            start_frame: frames,
            end_frame: frames + c.frames - 1,
            label: c.label.clone(),
            clip: c.id.clone(),
        });
        frames += c.frames;
    }
    if let Some(c) = clips.iter().find(|c| c.feature_spec != first.feature_spec) {
        return Err(format!("clip '{}' holds other feature families than '{}'", clip_name(c), clip_name(first)));
    }
    let spec = first.spec();
    if let Some(cols) = crate::columns::path_columns(&spec) {
        join_paths(features.get_mut(&Level::L1).expect("every level"), &truth, cols, first.fps);
    }
    remake_shape(&mut features, &spec);
    let take = Motion {
        format_version: first.format_version,
        feature_spec: first.feature_spec.clone(),
        id: id.to_string(),
        label: None,
        fps: first.fps,
        frames,
        features,
        source: None,
        meta: BTreeMap::from([("clips".to_string(), serde_json::Value::from(clips.len()))]),
    };
    Ok((take, truth))
}

/// A clip's id as error messages show it.
fn clip_name(c: &Motion) -> String {
    motion_model::clipped(&c.id).into_owned()
}

/// Refuses clip `c` when its frame rate or a level's dimensions differ
/// from the `first` clip's.
fn check_alike(c: &Motion, first: &Motion) -> Result<(), String> {
    if c.fps != first.fps {
        return Err(format!("clip '{}' runs at {} fps, '{}' at {}", clip_name(c), c.fps, clip_name(first), first.fps));
    }
    if let Some(l) = Level::ALL.into_iter().find(|&l| c.dims(l) != first.dims(l)) {
        return Err(format!(
            "clip '{}' has {} {l} values per frame, '{}' {}",
            clip_name(c),
            c.dims(l),
            clip_name(first),
            first.dims(l)
        ));
    }
    Ok(())
}

/// Appends `blend` rows per level interpolated from the take's last row
/// to clip `c`'s first.
fn push_blend(features: &mut BTreeMap<Level, Vec<Vec<f64>>>, c: &Motion, blend: usize) {
    for l in Level::ALL {
        let rows = features.get_mut(&l).expect("every level");
        let (a, b) = (rows.last().expect("the previous clip").clone(), &c.level(l)[0]);
        for k in 1..=blend {
            let t = k as f64 / (blend + 1) as f64;
            rows.push(a.iter().zip(b).map(|(x, y)| x + t * (y - x)).collect());
        }
    }
}

/// Rewrites the path columns (`cols`: path x, yaw rate) of the take's L1
/// `rows` into one path: clip `k` (rows of `clips`) from the end of clip
/// `k − 1`, turned by the take's heading at its first row; blend rows keep
/// the last point.
fn join_paths(rows: &mut [Vec<f64>], clips: &[TruthSegment], (x, yaw): (usize, usize), fps: f64) {
    let heading = crate::columns::heading(&rows.iter().map(|r| r[yaw]).collect::<Vec<_>>(), fps);
    let mut origin = (0.0, 0.0);
    let mut next = 0;
    for c in clips {
        for r in &mut rows[next..c.start_frame] {
            (r[x], r[x + 1]) = origin;
        }
        let h = heading[c.start_frame];
        for r in &mut rows[c.start_frame..=c.end_frame] {
            let (dx, dz) = crate::columns::turn(r[x], r[x + 1], -h);
            (r[x], r[x + 1]) = (origin.0 + dx, origin.1 + dz);
        }
        let last = &rows[c.end_frame];
        origin = (last[x], last[x + 1]);
        next = c.end_frame + 1;
    }
}

/// The `shape` columns of L2–L5 made again from the `position` columns over
/// all `features` rows (mocap-parse's shape family of one clip), when the
/// spec holds both.
fn remake_shape(features: &mut BTreeMap<Level, Vec<Vec<f64>>>, spec: &motion_model::FeatureSpec) {
    let levels: Vec<(Level, Range<usize>, usize)> = Level::ALL[1..]
        .iter()
        .filter_map(|&l| Some((l, spec.range("position", l)?, spec.range("shape", l)?.start)))
        .collect();
    if levels.is_empty() {
        return;
    }
    let (mut sum_sq, mut count) = (0.0, 0usize);
    let mut means = Vec::new();
    for (l, pos, _) in &levels {
        let rows = &features[l];
        let m: Vec<f64> = pos.clone().map(|c| rows.iter().map(|r| r[c]).sum::<f64>() / rows.len() as f64).collect();
        sum_sq += rows.iter().flat_map(|r| pos.clone().zip(&m).map(move |(c, mu)| (r[c] - mu).powi(2))).sum::<f64>();
        count += rows.len() * pos.len();
        means.push(m);
    }
    let c = mocap_parse::features::position::shape_scale((sum_sq / count.max(1) as f64).sqrt());
    for ((l, pos, shape), m) in levels.iter().zip(&means) {
        for r in features.get_mut(l).expect("every level") {
            for (w, (p, mu)) in pos.clone().zip(m).enumerate() {
                r[shape + w] = c * (r[p] - mu);
            }
        }
    }
}

/// Takes of `per_take` clips each from `clips` in a seeded random order,
/// clips grouped by frame rate first (a take has one rate); `blend_s`
/// seconds of blend between clips. Take ids are `<prefix>-<n>` (3 digits).
pub fn build_takes(
    clips: &[Motion],
    per_take: usize,
    blend_s: f64,
    seed: u64,
    prefix: &str,
) -> Result<(Vec<Motion>, Vec<TruthSegment>), String> {
    let mut by_rate: BTreeMap<u64, Vec<&Motion>> = BTreeMap::new();
    for c in clips {
        by_rate.entry(c.fps.to_bits()).or_default().push(c);
    }
    let mut rng = SplitMix64::new(seed);
    let (mut takes, mut truth) = (Vec::new(), Vec::new());
    for group in by_rate.values_mut() {
        // Fisher–Yates with the project's own generator: the same takes on
        // every machine.
        for i in (1..group.len()).rev() {
            group.swap(i, rng.below(i + 1));
        }
        for part in group.chunks(per_take.max(1)) {
            let id = format!("{prefix}-{:03}", takes.len());
            let blend = (blend_s * part[0].fps).round() as usize;
            let (t, s) = concatenate(&id, part, blend)?;
            takes.push(t);
            truth.extend(s);
        }
    }
    Ok((takes, truth))
}

#[cfg(test)]
mod tests {
    use super::*;
    use motion_model::LevelWeights;

    fn clip(id: &str, frames: usize, v: f64) -> Motion {
        let features = Level::ALL.iter().map(|&l| (l, (0..frames).map(|f| vec![v + f as f64; 2]).collect())).collect();
        Motion {
            format_version: 1,
            feature_spec: None,
            id: id.into(),
            label: Some(format!("label-{id}")),
            fps: 30.0,
            frames,
            features,
            source: None,
            meta: BTreeMap::new(),
        }
    }

    #[test]
    fn clips_are_copied_with_blends_between() {
        let (a, b) = (clip("a", 3, 0.0), clip("b", 2, 10.0));
        let (t, truth) = concatenate("take", &[&a, &b], 2).unwrap();
        t.validate().unwrap();
        assert_eq!(t.frames, 7);
        let l1: Vec<f64> = t.level(Level::L1).iter().map(|r| r[0]).collect();
        // a = 0,1,2 ; two blend rows a third and two thirds from 2 to 10 ; b = 10,11.
        assert_eq!(l1, vec![0.0, 1.0, 2.0, 2.0 + 8.0 / 3.0, 2.0 + 16.0 / 3.0, 10.0, 11.0]);
        assert_eq!((truth[0].start_frame, truth[0].end_frame), (0, 2));
        assert_eq!((truth[1].start_frame, truth[1].end_frame, truth[1].label.as_deref()), (5, 6, Some("label-b")));
        let mut c = clip("c", 2, 0.0);
        c.fps = 120.0;
        assert!(concatenate("x", &[&a, &c], 0).unwrap_err().contains("fps"));
    }

    /// A clip of the default families walking a circle: L1 `[v (3), yaw
    /// rate, path x, z]` at 1 rad/s, one pose column elsewhere.
    fn turning(id: &str, frames: usize, phase: f64) -> Motion {
        use motion_model::family::{FamilySpec, FeatureSpec};
        let fps = 10.0;
        let mut m = clip(id, frames, 0.0);
        m.fps = fps;
        m.feature_spec = Some(FeatureSpec {
            families: vec![
                FamilySpec::new("position", [4, 1, 1, 1, 1]),
                FamilySpec::new("trajectory", [2, 0, 0, 0, 0]),
            ],
            settings: Default::default(),
        });
        for (f, r) in m.features.get_mut(&Level::L1).unwrap().iter_mut().enumerate() {
            let t = f as f64 / fps;
            *r = vec![0.0, 0.0, 1.0, 1.0, 1.0 - t.cos(), t.sin()];
        }
        for l in &Level::ALL[1..] {
            m.features.insert(*l, (0..frames).map(|f| vec![phase + f as f64]).collect());
        }
        m
    }

    #[test]
    fn a_window_at_a_clip_of_a_take_sees_the_clips_own_path() {
        let (a, b) = (turning("a", 17, 0.0), turning("b", 12, 100.0));
        let (t, truth) = concatenate("take", &[&a, &b], 3).unwrap();
        t.validate().unwrap();
        let layout = crate::Layout::of(&t, &LevelWeights([1.0; 5]), crate::Purpose::Clip).unwrap();
        let (take, own) =
            (crate::Series::from_motion(&t, &layout, None), crate::Series::from_motion(&b, &layout, None));
        let s = truth[1].start_frame;
        let w = take.window(s..s + b.frames);
        for (x, y) in w.rows.iter().zip(&own.rows) {
            assert!((x - y).abs() < 1e-5, "{:?} vs {:?}", w.rows, own.rows);
        }
        // The path goes on from the end of clip a, through the standing blend.
        let l1 = t.level(Level::L1);
        assert_eq!(l1[16][4..], l1[17][4..]);
        assert_eq!(l1[19][4..], l1[20][4..]);
    }

    #[test]
    fn takes_are_seeded_and_hold_every_clip_once() {
        let clips: Vec<Motion> = (0..7).map(|i| clip(&format!("c{i}"), 4, i as f64)).collect();
        let (takes, truth) = build_takes(&clips, 3, 0.1, 1, "t").unwrap();
        assert_eq!(takes.iter().map(|t| t.id.as_str()).collect::<Vec<_>>(), ["t-000", "t-001", "t-002"]);
        let mut seen: Vec<&str> = truth.iter().map(|s| s.clip.as_str()).collect();
        seen.sort();
        assert_eq!(seen, ["c0", "c1", "c2", "c3", "c4", "c5", "c6"]);
        assert_eq!(build_takes(&clips, 3, 0.1, 1, "t").unwrap().1, truth);
        assert_ne!(build_takes(&clips, 3, 0.1, 2, "t").unwrap().1, truth);
    }
}
