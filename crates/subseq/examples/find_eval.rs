//! The evaluation of `retrieve find` (scripts/find-eval.sh prints its rows).
//!
//! `find_eval quality MOTIONS.jsonl [key=value …]` — the labelled clips of
//! MOTIONS joined into takes of 8 clips with 0.3 s blends (seed 1,
//! `subseq::takes`); every `step`-th clip is a query, its own segment left
//! out; relevant = the other clips of its label. A segment counts when its
//! IoU with a relevant clip not yet found is ≥ 0.5 (and, for the *instance*
//! mAP, when its middle frame lies in one). The list holds as many
//! segments as the library has other clips (`top`, default N − 1), as the
//! whole-clip list does. Printed: segment mAP, instance mAP, the
//! whole-clip baselines over the same clips — the default pipeline's
//! brute-force elastic match (uniform key-frames at 10 fps, weights
//! 1,1,1,1,1, elastic defaults: `retrieve eval`'s brute mAP), plain DTW
//! on the same frames, and the elastic match with every other clip cut to
//! its middle rows of the query's length (the ranking without the clips'
//! extents, which a take does not give) — P@R, recall, the *reachable* share of relevant
//! clips (a window length of the speed range whose best IoU with the clip
//! is ≥ 0.5: an upper bound on recall), seconds, and where the cascade
//! stopped the windows. Keys: `speed`, `band`, `rate`, `top`, `step`,
//! `families`, `per_take`, `verbose` (per query on stderr); the refinement
//! (`subseq::refine`, off by default): `grow` (a tolerance; negative: off),
//! `rerank` (1: on), `pool`; `diffuse` (the segments re-ranked by
//! diffusion, default `subseq::refine::DIFFUSE`; 0: off).
//!
//! `find_eval takes MOTIONS.jsonl OUT_DIR` — the same takes written as files
//! (`takes.jsonl`, `truth.csv`).
//!
//! `find_eval speed MOTIONS.jsonl SECONDS FPS [key=value …]` — the query is
//! the first 3 s of the first clip that long; the take is the other clips
//! joined again and again, each copy resampled to FPS and played 0.85–1.15
//! times as fast, until SECONDS; one search on the current thread pool,
//! best of 5: CPU seconds, wall seconds, take-seconds per CPU-second, and
//! where the cascade stopped the windows.
//!
//! `find_eval dump MOTIONS.jsonl q=I [top=N]` — the segments found for clip
//! I, each with the clip it overlaps most.

use motion_model::{FamilySel, Motion};
use std::collections::HashMap;
use std::time::Instant;
use subseq::takes::{build_takes, TruthSegment};
use subseq::{find, FindOptions, Library, Purpose, SearchParams};

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let lib: Vec<Motion> = motion_model::io::read_jsonl(a[1].as_ref()).expect("motions");
    match a[0].as_str() {
        "quality" => quality(&lib, &Keys::parse(&a[2..])),
        "speed" => speed(&lib, a[2].parse().unwrap(), a[3].parse().unwrap(), &Keys::parse(&a[4..])),
        "takes" => write_takes(&lib, a[2].as_ref()),
        "dump" => dump(&lib, &Keys::parse(&a[2..])),
        _ => panic!("quality, speed or takes"),
    }
}

/// `key=value` options.
struct Keys(HashMap<String, String>);

impl Keys {
    fn parse(args: &[String]) -> Keys {
        Keys(args.iter().map(|a| a.split_once('=').expect("key=value")).map(|(k, v)| (k.into(), v.into())).collect())
    }
    fn get<T: std::str::FromStr>(&self, k: &str, d: T) -> T {
        self.0.get(k).map_or(d, |v| v.parse().unwrap_or_else(|_| panic!("bad {k}={v}")))
    }
    fn options(&self) -> FindOptions {
        let d = SearchParams::default();
        FindOptions {
            rate: Some(self.get("rate", subseq::find::DEFAULT_RATE)),
            families: self.0.get("families").map_or_else(FamilySel::default, |f| f.parse().expect("families")),
            search: SearchParams {
                speed: self.get("speed", d.speed),
                band: self.get("band", d.band),
                per_take: self.get("per_take", d.per_take),
                refine: subseq::Refine {
                    grow: Some(self.get("grow", -1.0)).filter(|&g| g >= 0.0),
                    rerank: self.get("rerank", 0) == 1,
                    pool: self.get("pool", d.refine.pool),
                    diffuse: self.get("diffuse", d.refine.diffuse),
                },
                ..d
            },
            ..FindOptions::default()
        }
    }
}

fn write_takes(clips: &[Motion], dir: &std::path::Path) {
    let (takes, truth) = build_takes(clips, 8, 0.3, 1, "take").expect("takes");
    std::fs::create_dir_all(dir).expect("output folder");
    motion_model::io::write_jsonl(&dir.join("takes.jsonl"), &takes).expect("takes.jsonl");
    motion_model::io::write_with(&dir.join("truth.csv"), |out| {
        let mut w = csv::Writer::from_writer(out);
        w.write_record(["take", "start_frame", "end_frame", "label", "clip", "format_version"])?;
        for t in &truth {
            let (s, e) = (t.start_frame.to_string(), t.end_frame.to_string());
            w.write_record([&t.take, &s, &e, t.label.as_deref().unwrap_or(""), &t.clip, "1"])?;
        }
        w.flush()
    })
    .expect("truth.csv");
}

fn iou(a: (usize, usize), b: (usize, usize)) -> f64 {
    let inter = (a.1.min(b.1) + 1).saturating_sub(a.0.max(b.0)) as f64;
    inter / (((a.1 - a.0 + 1) + (b.1 - b.0 + 1)) as f64 - inter)
}

/// Average precision of a ranked list of relevance flags over `relevant` items.
fn ap(flags: &[bool], relevant: usize) -> f64 {
    let mut hits = 0;
    let mut sum = 0.0;
    for (i, _) in flags.iter().enumerate().filter(|(_, &f)| f) {
        hits += 1;
        sum += hits as f64 / (i + 1) as f64;
    }
    sum / relevant.max(1) as f64
}

/// Means of the per-query figures.
#[derive(Default)]
struct Sums {
    n: usize,
    ap: f64,
    p_at_r: f64,
    recall: f64,
    reachable: f64,
    ap_elastic: f64,
    ap_dtw: f64,
    ap_instance: f64,
    ap_clips: f64,
    ap_cropped: f64,
}

/// Per segment of `segs`, whether it is a hit: `hit` with a relevant clip
/// of its take not yet found (greedy, in rank order); and which were found.
fn matches(
    segs: &[subseq::Segment],
    rel: &[&TruthSegment],
    hit: impl Fn(&subseq::Segment, &TruthSegment) -> bool,
) -> (Vec<bool>, Vec<bool>) {
    let mut used = vec![false; rel.len()];
    let flags = segs
        .iter()
        .map(|s| {
            let i = (0..rel.len()).find(|&i| !used[i] && rel[i].take == s.id && hit(s, rel[i]));
            i.inspect(|&i| used[i] = true).is_some()
        })
        .collect();
    (flags, used)
}

/// The whole-clip rankings of the default pipeline: elastic match (and
/// plain DTW) on every clip's uniform 10 fps frames, weights 1,1,1,1,1.
fn whole_clip_aps(clips: &[Motion], qi: usize, label: &str, relevant: usize, seqs: &[elastic::Seq]) -> (f64, f64) {
    let weights = subseq::find::DEFAULT_WEIGHTS;
    let mut out = [0.0; 2];
    for (o, metric) in out.iter_mut().zip([elastic::Metric::Elastic, elastic::Metric::Dtw]) {
        let p = elastic::MatchParams { metric, weights, frames: elastic::Frames::All, ..Default::default() };
        let mut d: Vec<(f64, usize)> =
            (0..clips.len()).filter(|&j| j != qi).map(|j| (elastic::distance(&seqs[qi], &seqs[j], &p), j)).collect();
        d.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let flags: Vec<bool> = d.iter().map(|&(_, j)| clips[j].label.as_deref() == Some(label)).collect();
        *o = ap(&flags, relevant);
    }
    (out[0], out[1])
}

/// Whole-clip elastic retrieval with every other clip cut to its middle
/// rows of the query's length (when longer): the ranking without the
/// clips' extents, which a take does not give.
fn cropped_ap(clips: &[Motion], qi: usize, label: &str, relevant: usize, lib: &Library) -> f64 {
    let q = &lib.series[qi];
    let qs = subseq::refine::to_seq(&q.window(0..q.len()));
    let mut d: Vec<(f64, usize)> = (0..clips.len())
        .filter(|&j| j != qi)
        .map(|j| {
            let s = &lib.series[j];
            let n = q.len().min(s.len());
            let a = (s.len() - n) / 2;
            (subseq::refine::whole_clip_distance(&qs, &s.window(a..a + n)), j)
        })
        .collect();
    d.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let flags: Vec<bool> = d.iter().map(|&(_, j)| clips[j].label.as_deref() == Some(label)).collect();
    ap(&flags, relevant)
}

/// Whether some window length of `lengths` can overlap a clip of `c` rows
/// with IoU ≥ 0.5 (at best one inside the other: min / max).
fn reachable(lengths: &[usize], c: usize) -> bool {
    lengths.iter().any(|&l| 2 * l.min(c) >= l.max(c))
}

fn quality(clips: &[Motion], keys: &Keys) {
    let opts = keys.options();
    let step: usize = keys.get("step", 1);
    let (takes, truth) = build_takes(clips, 8, 0.3, 1, "take").expect("takes");
    let by_clip: HashMap<&str, &TruthSegment> = truth.iter().map(|t| (t.clip.as_str(), t)).collect();
    let take_idx: HashMap<&str, usize> = takes.iter().enumerate().map(|(i, t)| (t.id.as_str(), i)).collect();
    let lib = Library::new(&takes, &opts.families, &opts.weights, Purpose::Clip, opts.rate).expect("layout");
    let rows_of = |m: &Motion| subseq::series::pick_frames(m.frames, m.fps, opts.rate).len();
    let seqs: Vec<elastic::Seq> = clips
        .iter()
        .map(|c| {
            let frames = subseq::series::pick_frames(c.frames, c.fps, opts.rate);
            let m = motion_model::family::select(c, &opts.families).expect("families");
            elastic::Seq::from_rows(&motion_model::body_rows(&m, &opts.weights, Some(&frames)))
        })
        .collect();
    let all_takes: Vec<usize> = (0..takes.len()).collect();
    let cropped = Library::new(clips, &opts.families, &opts.weights, Purpose::Clip, opts.rate).expect("layout");
    let mut sums = Sums::default();
    let mut stats = subseq::Stats::default();
    let t0 = Instant::now();
    for (qi, q) in clips.iter().enumerate().step_by(step.max(1)) {
        let Some(label) = &q.label else { continue };
        let own = by_clip[q.id.as_str()];
        let rel: Vec<&TruthSegment> =
            truth.iter().filter(|t| t.label.as_ref() == Some(label) && t.clip != q.id).collect();
        if rel.is_empty() {
            continue;
        }
        // Three lists' worth, so that the clip ranking reaches every clip;
        // the segment lists are the first `top`.
        let top = keys.get("top", clips.len() - 1);
        let sp = SearchParams { top: 3 * top, per_take: opts.search.per_take.min(3 * top), ..opts.search.clone() };
        let ex = Some((take_idx[own.take.as_str()], own.start_frame..own.end_frame + 1));
        let (long, st) = find(q, None, &lib, &all_takes, opts.rate, &sp, ex);
        let segs = &long[..top.min(long.len())];
        stats.add(&st);
        let (flags, used) =
            matches(segs, &rel, |s, r| iou((s.start_frame, s.end_frame), (r.start_frame, r.end_frame)) >= 0.5);
        let (inst, _) = matches(segs, &rel, |s, r| {
            let mid = (s.start_frame + s.end_frame) / 2;
            r.start_frame <= mid && mid <= r.end_frame
        });
        sums.ap_instance += ap(&inst, rel.len());
        // Clips in the order of their first segment (the clip under its middle).
        let mut seen = std::collections::HashSet::new();
        let clip_flags: Vec<bool> = long
            .iter()
            .filter_map(|s| {
                let mid = (s.start_frame + s.end_frame) / 2;
                let under = truth.iter().find(|t| t.take == s.id && t.start_frame <= mid && mid <= t.end_frame)?;
                seen.insert(under.clip.as_str()).then(|| under.label.as_ref() == Some(label))
            })
            .collect();
        sums.ap_clips += ap(&clip_flags, rel.len());
        let lengths = subseq::window_lengths(rows_of(q), sp.speed, sp.band);
        let by_id: HashMap<&str, &Motion> = clips.iter().map(|c| (c.id.as_str(), c)).collect();
        sums.reachable += rel.iter().filter(|r| reachable(&lengths, rows_of(by_id[r.clip.as_str()]))).count() as f64
            / rel.len() as f64;
        sums.ap += ap(&flags, rel.len());
        let r = rel.len().min(flags.len());
        sums.p_at_r += flags[..r].iter().filter(|&&f| f).count() as f64 / rel.len() as f64;
        sums.recall += used.iter().filter(|&&u| u).count() as f64 / rel.len() as f64;
        let (e, d) = whole_clip_aps(clips, qi, label, rel.len(), &seqs);
        sums.ap_cropped += cropped_ap(clips, qi, label, rel.len(), &cropped);
        if keys.get("verbose", 0) > 0 {
            eprintln!("{label} {} seg {:.3} elastic {e:.3} dtw {d:.3}", q.id, ap(&flags, rel.len()));
        }
        sums.ap_elastic += e;
        sums.ap_dtw += d;
        sums.n += 1;
    }
    let secs = t0.elapsed().as_secs_f64();
    let n = sums.n.max(1) as f64;
    println!(
        "| {} | {} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.0} | {} |",
        clips.len(),
        takes.len(),
        sums.n,
        sums.ap / n,
        sums.ap_instance / n,
        sums.ap_clips / n,
        sums.ap_elastic / n,
        sums.ap_dtw / n,
        sums.ap_cropped / n,
        sums.p_at_r / n,
        sums.recall / n,
        sums.reachable / n,
        secs,
        prune_cells(&stats),
    );
}

/// `Kim / Keogh / abandoned / full` as percentages of the windows.
fn prune_cells(st: &subseq::Stats) -> String {
    let w = st.windows.max(1) as f64;
    let parts = [st.kim, st.keogh_query, st.dtw_abandoned, st.dtw_full];
    parts.map(|x| format!("{:.1}", 100.0 * x as f64 / w)).join(" / ")
}

/// `m` resampled by linear interpolation to `fps`, played `factor` times
/// faster.
fn resample(m: &Motion, fps: f64, factor: f64) -> Motion {
    let step = m.fps * factor / fps; // source frames per output frame
    let n = ((m.frames - 1) as f64 / step).floor() as usize + 1;
    let mut out = m.clone();
    for rows in out.features.values_mut() {
        let src = std::mem::take(rows);
        *rows = (0..n)
            .map(|i| {
                let x = i as f64 * step;
                let lo = (x.floor() as usize).min(src.len() - 1);
                let hi = (lo + 1).min(src.len() - 1);
                let t = x - lo as f64;
                src[lo].iter().zip(&src[hi]).map(|(a, b)| a + t * (b - a)).collect()
            })
            .collect();
    }
    (out.frames, out.fps) = (n, fps);
    out
}

fn speed(clips: &[Motion], seconds: f64, fps: f64, keys: &Keys) {
    // The query: the first 3 s of the first clip that long, left out of the
    // take; the take: the other clips again and again, each copy played
    // 0.85–1.15 times as fast (seeded), so no two copies are alike.
    let qc = clips.iter().position(|c| c.frames as f64 >= 3.0 * c.fps).expect("a clip of 3 s");
    let query = resample(&clips[qc], fps, 1.0);
    let mut rng = motion_model::rng::SplitMix64::new(3);
    let mut parts = Vec::new();
    let mut dur = 0.0;
    while dur < seconds {
        for (i, c) in clips.iter().enumerate() {
            if i == qc || dur >= seconds {
                continue;
            }
            let copy = resample(c, fps, rng.range(0.85, 1.15));
            dur += copy.frames as f64 / fps;
            parts.push(copy);
        }
    }
    let refs: Vec<&Motion> = parts.iter().collect();
    let (take, _) = subseq::takes::concatenate("hour", &refs, (0.1 * fps) as usize).expect("one rate");
    drop(parts);
    let q_frames = (3.0 * fps) as usize;
    let takes = vec![take];
    let opts = keys.options();
    let lib = Library::new(&takes, &opts.families, &opts.weights, Purpose::Clip, opts.rate).expect("layout");
    let (mut best, mut best_cpu) = (f64::INFINITY, f64::INFINITY);
    let mut result = None;
    for _ in 0..5 {
        let (t0, c0) = (Instant::now(), cpu_seconds());
        let r = find(&query, Some(0..q_frames), &lib, &[0], opts.rate, &opts.search, None);
        best = best.min(t0.elapsed().as_secs_f64());
        best_cpu = best_cpu.min(cpu_seconds() - c0);
        result = Some(r);
    }
    let (segs, st) = result.expect("three runs");
    println!(
        "| {:.0} s at {fps} fps | {} | {} | {} | {} | {} | {:.3} | {:.3} | {:.0} | {} | {:.3} |",
        takes[0].frames as f64 / fps,
        query.id,
        opts.rate.map_or("native".to_string(), |r| format!("{r}")),
        lib.layout.dim(),
        st.windows,
        st.seeds,
        best_cpu,
        best,
        takes[0].frames as f64 / fps / best_cpu,
        prune_cells(&st),
        segs.first().map_or(f64::NAN, |s| s.distance),
    );
}

/// `find_eval dump MOTIONS q=I [top=N]`: the segments found for clip I of
/// MOTIONS, each with the clip it overlaps most and the IoU.
fn dump(clips: &[Motion], keys: &Keys) {
    let opts = keys.options();
    let (takes, truth) = build_takes(clips, 8, 0.3, 1, "take").expect("takes");
    let by_clip: HashMap<&str, &TruthSegment> = truth.iter().map(|t| (t.clip.as_str(), t)).collect();
    let take_idx: HashMap<&str, usize> = takes.iter().enumerate().map(|(i, t)| (t.id.as_str(), i)).collect();
    let lib = Library::new(&takes, &opts.families, &opts.weights, Purpose::Clip, opts.rate).expect("layout");
    let all_takes: Vec<usize> = (0..takes.len()).collect();
    let qi: usize = keys.get("q", 0);
    let q = &clips[qi];
    let own = by_clip[q.id.as_str()];
    let sp = SearchParams { top: keys.get("top", 20), ..opts.search.clone() };
    let ex = Some((take_idx[own.take.as_str()], own.start_frame..own.end_frame + 1));
    let (segs, _) = find(q, None, &lib, &all_takes, opts.rate, &sp, ex);
    println!("query {} {:?} frames {}", q.id, q.label, q.frames);
    for s in segs {
        let best = truth
            .iter()
            .filter(|t| t.take == s.id)
            .map(|t| (iou((s.start_frame, s.end_frame), (t.start_frame, t.end_frame)), t))
            .max_by(|a, b| a.0.total_cmp(&b.0))
            .unwrap();
        println!(
            "{:3} {} {:5}..{:5} d {:.3} speed {:.2} | {:.2} {} {} ({}..{})",
            s.rank,
            s.id,
            s.start_frame,
            s.end_frame,
            s.distance,
            s.speed,
            best.0,
            best.1.label.as_deref().unwrap_or(""),
            best.1.clip,
            best.1.start_frame,
            best.1.end_frame
        );
    }
}

/// CPU seconds used so far by every thread of this process (Linux
/// schedstat, nanoseconds; the search's own time on a shared machine,
/// where wall time includes waiting for a core), or wall-clock seconds
/// elsewhere.
fn cpu_seconds() -> f64 {
    let ns: Option<u64> = std::fs::read_dir("/proc/self/task").ok().map(|tasks| {
        tasks
            .filter_map(|t| std::fs::read_to_string(t.ok()?.path().join("schedstat")).ok())
            .filter_map(|s| s.split_whitespace().next()?.parse::<u64>().ok())
            .sum()
    });
    match ns {
        Some(ns) if ns > 0 => ns as f64 * 1e-9,
        _ => std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0.0, |d| d.as_secs_f64()),
    }
}
