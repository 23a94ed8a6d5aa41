//! A window of a long take is described as mocap-parse describes a clip:
//! on synthetic clips parsed with the default families, the window over all
//! of a clip's rows (at its own rate) gives back exactly the features the
//! clip was parsed with, path and shape included, also when the clip sits
//! inside a take joined from others (whose path and shape are the take's).

use mocap_synth::{clip_bvh_text, plan, SynthClass, SynthOptions};
use motion_model::Motion;
use subseq::{Layout, Purpose, Series};

fn parsed(classes: Vec<SynthClass>) -> Vec<Motion> {
    let opts = SynthOptions { per_class: 2, classes, ..SynthOptions::default() };
    let dir = tempfile::tempdir().unwrap();
    plan(&opts)
        .unwrap()
        .iter()
        .map(|c| {
            let path = dir.path().join(&c.file);
            std::fs::write(&path, clip_bvh_text(c)).unwrap();
            mocap_parse::parse_motion(&path, &Default::default()).unwrap()
        })
        .collect()
}

fn assert_close(a: &[f32], b: &[f32], what: &str) {
    let worst = a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0f32, f32::max);
    assert!(worst < 2e-5, "{what}: largest difference {worst}");
}

#[test]
fn a_window_over_a_clip_in_a_take_is_the_clip_as_parsed() {
    let clips = parsed(vec![SynthClass::Turn, SynthClass::Squat, SynthClass::Walk]);
    let spec = clips[0].spec();
    assert!(spec.names().contains(&"shape") && spec.names().contains(&"trajectory"), "{spec}");
    let refs: Vec<&Motion> = clips.iter().collect();
    let (take, truth) = subseq::takes::concatenate("take", &refs, 9).unwrap();
    let layout = Layout::of(&take, &subseq::find::DEFAULT_WEIGHTS, Purpose::Clip).unwrap();
    assert!(layout.path.is_some() && layout.shape.is_some());
    let series = Series::from_motion(&take, &layout, None);
    for (clip, seg) in clips.iter().zip(&truth) {
        let own = Series::from_motion(clip, &layout, None);
        // The clip's rows as parsed, before any window is made of them.
        let window = series.window(seg.start_frame..seg.end_frame + 1);
        assert_close(&window.rows, &own.rows, &clip.id);
        assert_close(&own.window(0..own.len()).rows, &own.rows, &clip.id);
    }
}

#[test]
fn a_joined_take_holds_the_shape_of_one_capture() {
    let clips = parsed(vec![SynthClass::Wave, SynthClass::Jump]);
    // One clip joined alone is itself, its shape made again over the same frames.
    let (alone, _) = subseq::takes::concatenate("one", &[&clips[0]], 0).unwrap();
    for l in motion_model::Level::ALL {
        for (a, b) in alone.level(l).iter().zip(clips[0].level(l)) {
            assert!(a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-9), "{l}");
        }
    }
    // Joined, the shape is the take's positions about the take's mean, all
    // over one amplitude: shape / (position − its mean) is one number.
    let refs: Vec<&Motion> = clips.iter().collect();
    let (take, _) = subseq::takes::concatenate("take", &refs, 9).unwrap();
    let spec = take.spec();
    let mut ratios = Vec::new();
    for l in &motion_model::Level::ALL[1..] {
        let (pos, shape) = (spec.range("position", *l).unwrap(), spec.range("shape", *l).unwrap());
        for (p, s) in pos.zip(shape) {
            let mean = take.level(*l).iter().map(|r| r[p]).sum::<f64>() / take.frames as f64;
            for r in take.level(*l).iter().filter(|r| (r[p] - mean).abs() > 0.05) {
                ratios.push(r[s] / (r[p] - mean));
            }
        }
    }
    let (lo, hi) = ratios.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
    assert!(ratios.len() > 1000 && hi - lo < 1e-9 * hi.abs(), "{} ratios in {lo} … {hi}", ratios.len());
}
