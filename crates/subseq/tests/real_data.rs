//! On real clips from $MOCAP_DATA (HDM05 and Bandai-Namco, parsed with the
//! default feature families, joined into takes): every lower bound of the
//! cascade is below the exact cost of real windows, the cascade returns
//! exactly the exhaustive scan's segments, and a clip is found where it
//! lies in its take.

use motion_model::rng::SplitMix64;
use motion_model::Motion;
use std::path::Path;
use subseq::search::{search, Query, SearchParams};
use subseq::takes::build_takes;
use subseq::{find, window_bounds, Library, Purpose};

/// Every `step`-th mocap file of a data set, parsed.
fn clips(set: &Path, step: usize) -> Vec<Motion> {
    let files = mocap_parse::cli::collect_inputs(&[set.to_path_buf()]).unwrap();
    assert!(files.len() > 100, "{} should hold the whole set", set.display());
    files.iter().step_by(step).map(|f| mocap_parse::parse_motion(f, &Default::default()).unwrap()).collect()
}

fn takes_of(clips: &[Motion]) -> (Vec<Motion>, Vec<subseq::takes::TruthSegment>) {
    build_takes(clips, 4, 0.3, 2, "take").unwrap()
}

#[test]
#[ignore = "needs MOCAP_DATA"]
fn bounds_hold_and_the_cascade_is_exact_on_real_takes() {
    let data = motion_model::testdata::need_data();
    for (set, step) in [("hdm05-train", 16), ("bandai-namco-1", 15)] {
        let clips = clips(&data.join(set), step);
        let (takes, _) = takes_of(&clips);
        let w = subseq::find::DEFAULT_WEIGHTS;
        let lib = Library::new(&takes, &Default::default(), &w, Purpose::Clip, Some(10.0)).unwrap();
        let mut rng = SplitMix64::new(11);
        for (qi, q) in clips.iter().enumerate() {
            let qs = subseq::Series::from_motion(q, &lib.layout, Some(10.0));
            if qs.len() < 3 {
                continue;
            }
            let query = Query::new(&qs, 1.25, 0.1);
            for _ in 0..20 {
                let t = &lib.series[rng.below(lib.series.len())];
                let si = rng.below(query.scales.len());
                let len = query.scales[si].len;
                if t.len() < len {
                    continue;
                }
                let s = rng.below(t.len() - len + 1);
                let b = window_bounds(&query, t, si, s);
                assert!(b.kim <= b.cost && b.keogh_query <= b.cost, "{set} {qi}: {b:?}");
            }
            if qi % 3 == 0 {
                let takes_all: Vec<usize> = (0..lib.series.len()).collect();
                let p = SearchParams { top: 5, ..SearchParams::default() };
                let fast = search(&query, &lib.series, &takes_all, &p, None);
                let slow = search(&query, &lib.series, &takes_all, &SearchParams { exhaustive: true, ..p }, None);
                assert_eq!(fast.hits, slow.hits, "{set}: query {}", q.id);
            }
        }
    }
}

#[test]
#[ignore = "needs MOCAP_DATA"]
fn a_real_clip_is_found_at_its_frames_in_its_take() {
    let data = motion_model::testdata::need_data();
    let clips = clips(&data.join("bandai-namco-1"), 12);
    let (takes, truth) = takes_of(&clips);
    let w = subseq::find::DEFAULT_WEIGHTS;
    // At the clips' own rate every frame is compared, so the copy is exact.
    let lib = Library::new(&takes, &Default::default(), &w, Purpose::Clip, None).unwrap();
    let all: Vec<usize> = (0..takes.len()).collect();
    for seg in truth.iter().step_by(3) {
        let q = clips.iter().find(|c| c.id == seg.clip).unwrap();
        let p = SearchParams { top: 1, ..SearchParams::default() };
        let (found, _) = find(q, None, &lib, &all, None, &p, None);
        let f = &found[0];
        assert_eq!((f.id.as_str(), f.start_frame, f.end_frame), (seg.take.as_str(), seg.start_frame, seg.end_frame));
        assert!(f.distance < 1e-4, "{}: distance {}", seg.clip, f.distance);
    }
}
