//! The evaluation of `retrieve find` (scripts/find-eval.sh prints its rows):
//!
//! `find_eval quality MOTIONS.jsonl [RATE] [QUERY_STEP]` — the labelled clips of MOTIONS joined
//! into takes of 8 clips with 0.3 s blends (seed 1); every QUERY_STEP-th clip
//! is a query, its own segment left out; relevant = the other segments of
//! its label. A result counts at IoU ≥ 0.5 with a relevant segment not yet
//! found. Lists are cut at 3× the relevant count (at least 30), and the
//! whole-clip baseline (DTW of the query against every other clip at the
//! same rate, elastic's `Metric::Dtw`) is cut the same way.
//!
//! `find_eval takes MOTIONS.jsonl OUT_DIR` — the same takes written as files.
//!
//! `find_eval speed MOTIONS.jsonl SECONDS FPS` — MOTIONS joined until SECONDS
//! of take, resampled to FPS by linear interpolation, one 3-second query
//! (a window of the take, noisy copy elsewhere not needed: the take holds
//! its own repeats), searched on the current thread pool.

use motion_model::Motion;
use std::time::Instant;
use subseq::takes::{build_takes, TruthSegment};
use subseq::{find, library_series, FindOptions, SearchParams, Series};

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let lib: Vec<Motion> = motion_model::io::read_jsonl(a[1].as_ref()).expect("motions");
    match a[0].as_str() {
        "quality" => {
            quality(&lib, a.get(2).map_or(10.0, |r| r.parse().unwrap()), a.get(3).map_or(1, |s| s.parse().unwrap()))
        }
        "speed" => speed(&lib, a[2].parse().unwrap(), a[3].parse().unwrap()),
        "takes" => write_takes(&lib, a[2].as_ref()),
        _ => panic!("quality or speed"),
    }
}

/// `find_eval takes MOTIONS OUT_DIR`: the quality run's takes as files,
/// `OUT_DIR/takes.jsonl` (motions.jsonl records) and `OUT_DIR/truth.csv`
/// (docs/formats.md, "Ground-truth segments").
fn write_takes(clips: &[Motion], dir: &std::path::Path) {
    let (takes, truth) = build_takes(clips, 8, 0.3, 1, "take").expect("takes");
    std::fs::create_dir_all(dir).expect("output folder");
    motion_model::io::write_jsonl(&dir.join("takes.jsonl"), &takes).expect("takes.jsonl");
    motion_model::io::write_with(&dir.join("truth.csv"), |out| {
        let mut w = csv::Writer::from_writer(out);
        w.write_record(["take", "start_frame", "end_frame", "label", "clip", "format_version"])?;
        for t in &truth {
            let row = [
                t.take.clone(),
                t.start_frame.to_string(),
                t.end_frame.to_string(),
                t.label.clone().unwrap_or_default(),
                t.clip.clone(),
                "1".into(),
            ];
            w.write_record(&row)?;
        }
        w.flush()
    })
    .expect("truth.csv");
}

fn iou_ok(a: (usize, usize), b: (usize, usize)) -> bool {
    let inter = (a.1.min(b.1) + 1).saturating_sub(a.0.max(b.0)) as f64;
    let union = ((a.1 - a.0 + 1) + (b.1 - b.0 + 1)) as f64 - inter;
    inter / union >= 0.5
}

/// Average precision of a ranked list of relevance flags over `relevant` items.
fn ap(flags: &[bool], relevant: usize) -> f64 {
    let mut hits = 0;
    let mut sum = 0.0;
    for (i, &f) in flags.iter().enumerate() {
        if f {
            hits += 1;
            sum += hits as f64 / (i + 1) as f64;
        }
    }
    if relevant == 0 {
        0.0
    } else {
        sum / relevant as f64
    }
}

fn quality(clips: &[Motion], rate: f64, step: usize) {
    let (takes, truth) = build_takes(clips, 8, 0.3, 1, "take").expect("takes");
    let by_clip: std::collections::HashMap<&str, &TruthSegment> = truth.iter().map(|t| (t.clip.as_str(), t)).collect();
    let take_idx: std::collections::HashMap<&str, usize> =
        takes.iter().enumerate().map(|(i, t)| (t.id.as_str(), i)).collect();
    let opts0 = FindOptions { rate: Some(rate), ..Default::default() };
    let series = library_series(&takes, &opts0.weights, opts0.rate);
    let clip_seqs: Vec<elastic::Seq> = clips
        .iter()
        .map(|c| {
            let s = Series::from_motion(c, &opts0.weights, Some(rate));
            elastic::Seq::from_rows(
                &(0..s.len()).map(|i| s.row(i).iter().map(|&v| v as f64).collect::<Vec<_>>()).collect::<Vec<_>>(),
            )
        })
        .collect();
    let dtw = elastic::MatchParams { metric: elastic::Metric::Dtw, frames: elastic::Frames::All, ..Default::default() };
    let all_takes: Vec<usize> = (0..takes.len()).collect();
    let (mut sum_ap, mut sum_ap_clip, mut sum_p, mut sum_r, mut n) = (0.0, 0.0, 0.0, 0.0, 0);
    let mut stats = subseq::Stats::default();
    let mut take_s = 0.0;
    let t0 = Instant::now();
    for (qi, q) in clips.iter().enumerate().step_by(step.max(1)) {
        let Some(label) = &q.label else { continue };
        let own = by_clip[q.id.as_str()];
        let rel: Vec<&TruthSegment> =
            truth.iter().filter(|t| t.label.as_ref() == Some(label) && t.clip != q.id).collect();
        if rel.is_empty() {
            continue;
        }
        let cut = (3 * rel.len()).max(30);
        let opts = FindOptions { search: SearchParams { top: cut, ..Default::default() }, ..opts0.clone() };
        let ex = Some((take_idx[own.take.as_str()], own.start_frame..own.end_frame + 1));
        let (segs, st) = find(q, None, &takes, &series, &all_takes, &opts, ex);
        for (k, v) in [
            (&mut stats.windows, st.windows),
            (&mut stats.kim, st.kim),
            (&mut stats.keogh_query, st.keogh_query),
            (&mut stats.keogh_window, st.keogh_window),
            (&mut stats.dtw_abandoned, st.dtw_abandoned),
            (&mut stats.dtw_full, st.dtw_full),
        ] {
            *k += v;
        }
        take_s += takes.iter().map(|t| t.frames as f64 / t.fps).sum::<f64>();
        let mut used = vec![false; rel.len()];
        let flags: Vec<bool> = segs
            .iter()
            .map(|s| {
                let hit = rel.iter().enumerate().position(|(i, r)| {
                    !used[i] && r.take == s.id && iou_ok((s.start_frame, s.end_frame), (r.start_frame, r.end_frame))
                });
                if let Some(i) = hit {
                    used[i] = true;
                }
                hit.is_some()
            })
            .collect();
        sum_ap += ap(&flags, rel.len());
        let r = rel.len().min(flags.len());
        sum_p += flags[..r].iter().filter(|&&f| f).count() as f64 / r.max(1) as f64;
        sum_r += used.iter().filter(|&&u| u).count() as f64 / rel.len() as f64;
        // Whole clips: DTW of the query clip against every other clip.
        let mut d: Vec<(f64, usize)> = (0..clips.len())
            .filter(|&j| j != qi)
            .map(|j| (elastic::distance(&clip_seqs[qi], &clip_seqs[j], &dtw), j))
            .collect();
        d.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let cf: Vec<bool> = d.iter().take(cut).map(|&(_, j)| clips[j].label.as_ref() == Some(label)).collect();
        sum_ap_clip += ap(&cf, rel.len());
        n += 1;
    }
    let secs = t0.elapsed().as_secs_f64();
    let w = stats.windows.max(1) as f64;
    println!(
        "| {} | {} | {n} | {:.3} | {:.3} | {:.3} | {:.3} | {:.0} | {:.1} / {:.1} / {:.1} / {:.1} / {:.1} |",
        clips.len(),
        takes.len(),
        sum_ap / n as f64,
        sum_ap_clip / n as f64,
        sum_p / n as f64,
        sum_r / n as f64,
        take_s / secs,
        100.0 * stats.kim as f64 / w,
        100.0 * stats.keogh_query as f64 / w,
        100.0 * stats.keogh_window as f64 / w,
        100.0 * stats.dtw_abandoned as f64 / w,
        100.0 * stats.dtw_full as f64 / w,
    );
}

fn speed(clips: &[Motion], seconds: f64, fps: f64) {
    // Clips joined again and again until the take lasts `seconds`.
    let mut parts = Vec::new();
    let mut dur = 0.0;
    while dur < seconds {
        for c in clips {
            if dur >= seconds {
                break;
            }
            parts.push(c.clone());
            dur += c.frames as f64 / c.fps;
        }
    }
    let refs: Vec<&Motion> = parts.iter().collect();
    let (mut take, _) = subseq::takes::concatenate("hour", &refs, 3).expect("one rate");
    // Linear interpolation to `fps`.
    let n = ((take.frames - 1) as f64 * fps / take.fps) as usize + 1;
    for rows in take.features.values_mut() {
        let src = std::mem::take(rows);
        *rows = (0..n)
            .map(|i| {
                let x = i as f64 * take.fps / fps;
                let lo = (x.floor() as usize).min(src.len() - 1);
                let hi = (lo + 1).min(src.len() - 1);
                let t = x - lo as f64;
                src[lo].iter().zip(&src[hi]).map(|(a, b)| a + t * (b - a)).collect()
            })
            .collect();
    }
    take.frames = n;
    take.fps = fps;
    let q_frames = (3.0 * fps) as usize;
    let q0 = n / 3;
    let lib = vec![take];
    for rate in [Some(10.0), Some(30.0)] {
        let opts = FindOptions { rate, ..Default::default() };
        let series = library_series(&lib, &opts.weights, rate.or(Some(fps)));
        let t0 = Instant::now();
        let (segs, st) =
            find(&lib[0], Some(q0..q0 + q_frames), &lib, &series, &[0], &opts, Some((0, q0..q0 + q_frames)));
        let secs = t0.elapsed().as_secs_f64();
        let w = st.windows.max(1) as f64;
        println!(
            "| {:.0} s at {fps} fps | {} | {} | {:.3} | {:.1} / {:.1} / {:.1} / {:.1} / {:.1} | {:.3} |",
            seconds,
            rate.map_or("native".to_string(), |r| format!("{r}")),
            st.windows,
            secs,
            100.0 * st.kim as f64 / w,
            100.0 * st.keogh_query as f64 / w,
            100.0 * st.keogh_window as f64 / w,
            100.0 * st.dtw_abandoned as f64 / w,
            100.0 * st.dtw_full as f64 / w,
            segs.first().map_or(f64::NAN, |s| s.distance),
        );
    }
}
