//! Key-frame parameters: what the user asked for and the absolute thresholds
//! it resolves to.

use crate::algo::{self, Similarity};
use crate::KeyframeError;
use motion_model::{body_rows, FamilySel, Level, LevelSel, LevelWeights, Motion};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Which extractor (§6.1 names).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Adaptive clustering-based extraction, §4.2 steps 1–6.
    #[default]
    Ace,
    /// Sequential comparison with the last key-frame (the §6.1 baseline).
    Ce,
    /// Not the paper's: frames evenly spaced in time at a fixed rate (the
    /// threshold's `Rate { per_second }`), the same on every level — for
    /// matchers that compare whole motions at one rate (docs/retrieval.md).
    Uniform,
}

impl Method {
    pub fn name(self) -> &'static str {
        match self {
            Method::Ace => "ace",
            Method::Ce => "ce",
            Method::Uniform => "uniform",
        }
    }
}

/// Whose frame-to-frame steps a relative threshold or a key-frame rate is
/// measured on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Scope {
    /// Each motion on its own; [`crate::extract`] resolves it for every
    /// motion it is given (so a query resolves on itself).
    Motion,
    /// The whole library at once ([`resolve`]); every motion, and any query
    /// key-framed with the recorded parameters, uses the same thresholds.
    Library,
}

/// How the user states the threshold. Every form resolves, per level and
/// for the body, to a distance `D`; the similarity threshold of §4.2 is
/// `f_d(D)` and a frame is "not similar" when its distance exceeds `D`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Threshold {
    /// The paper's own units: a similarity, e.g. 0.033 in Fig. 5 (with the
    /// reciprocal similarity, a distance of 1/0.033). Same on every level.
    Sim { value: f64 },
    /// A raw weighted distance in feature units. Same on every level.
    Distance { value: f64 },
    /// `D = factor × median ‖F_{i+k} − F_i‖` of the level's rows, with the
    /// lag `k = max(1, round(step_s × fps))` frames: the typical distance
    /// covered in `step_s` seconds (default 1/30 s, one frame at 30 fps), so
    /// that a 120 fps and a 30 fps take of the same motion get the same
    /// threshold.
    Relative {
        factor: f64,
        scope: Scope,
        #[serde(default = "default_step_s")]
        step_s: f64,
    },
    /// The `D` whose key-frame count comes closest to `per_second ×
    /// duration` (bisection; see [`resolve`]).
    Rate { per_second: f64, scope: Scope },
}

/// The reference span of a relative threshold's step, seconds.
pub const DEFAULT_STEP_S: f64 = 1.0 / 30.0;

fn default_step_s() -> f64 {
    DEFAULT_STEP_S
}

impl Threshold {
    /// `Relative` with the default step span.
    pub const fn relative(factor: f64, scope: Scope) -> Threshold {
        Threshold::Relative { factor, scope, step_s: DEFAULT_STEP_S }
    }
}

/// The default threshold: 3 × the motion's own median 1/30 s step. Chosen
/// by measurement (docs/keyframe.md, "Choosing the default"): on walks it gives
/// the density of the paper's Fig. 6 power-walk (CE ≈ 7–8 key-frames per
/// second, the paper's 29 in 120 frames; ACE 4–6 in all, the paper's 5).
pub const DEFAULT_THRESHOLD: Threshold = Threshold::relative(3.0, Scope::Motion);

/// The lag in frames of a relative threshold's step at `fps`.
pub fn step_lag(step_s: f64, fps: f64) -> usize {
    ((step_s * fps).round() as usize).max(1)
}

/// The largest key-frame rate, a second, [`KeyframeParams::check`] accepts:
/// above every frame rate a motion can have ([`motion_model::FPS_RANGE`]),
/// so it refuses only rates that cannot mean anything more than every frame.
pub const MAX_RATE: f64 = 1e6;

/// Everything needed to reproduce a key-frame record; recorded in every
/// line of `keyframes.jsonl`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KeyframeParams {
    pub method: Method,
    /// `f_d` of Eq. 3.
    pub similarity: Similarity,
    /// What the user asked for.
    pub threshold: Threshold,
    /// The resolved distance thresholds `D` for `L1`…`L5` and `body`, the
    /// values actually used. Empty until resolved; for a motion-scope
    /// request [`crate::extract`] fills them per motion.
    #[serde(default)]
    pub distances: BTreeMap<LevelSel, f64>,
    /// Level weights of the full-body rows (Eq. 3 `w_k`, shared with Eq. 7).
    pub weights: LevelWeights,
    /// The feature families the rows are made of (empty: all the records
    /// hold).
    #[serde(default, skip_serializing_if = "FamilySel::is_all")]
    pub families: FamilySel,
}

impl Default for KeyframeParams {
    fn default() -> Self {
        KeyframeParams {
            method: Method::Ace,
            similarity: Similarity::Reciprocal,
            threshold: DEFAULT_THRESHOLD,
            distances: BTreeMap::new(),
            weights: LevelWeights::default(),
            families: FamilySel::default(),
        }
    }
}

impl KeyframeParams {
    /// Parameters with `method` and everything else default.
    pub fn new(method: Method) -> Self {
        KeyframeParams { method, ..Default::default() }
    }

    /// The similarity threshold of §4.2 used for `sel`, once resolved.
    pub fn sim_threshold(&self, sel: LevelSel) -> Option<f64> {
        self.distances.get(&sel).map(|&d| self.similarity.of_distance(d))
    }

    /// Checks the numbers a user can get wrong.
    pub fn check(&self) -> Result<(), KeyframeError> {
        let bad = |m: String| Err(KeyframeError::Params(m));
        if self.method == Method::Uniform && !matches!(self.threshold, Threshold::Rate { .. }) {
            return bad("the uniform method needs a rate (e.g. --rate 10): it keeps that many frames a second".into());
        }
        match self.threshold {
            // Finite only: JSON has no +∞, and the record must read back.
            Threshold::Sim { value } if !value.is_finite() || self.similarity.distance_of(value).is_none() => {
                return bad(format!(
                    "similarity threshold {value} is not a similarity of the {:?} function",
                    self.similarity
                ));
            }
            Threshold::Distance { value } if !(value.is_finite() && value >= 0.0) => {
                return bad(format!("distance threshold must be a finite number ≥ 0, got {value}"))
            }
            Threshold::Relative { factor, .. } if !(factor.is_finite() && factor >= 0.0) => {
                return bad(format!("relative threshold factor must be a finite number ≥ 0, got {factor}"))
            }
            Threshold::Relative { step_s, .. } if !(step_s.is_finite() && step_s > 0.0) => {
                return bad(format!("relative threshold step must be a positive number of seconds, got {step_s}"))
            }
            Threshold::Rate { per_second, .. } if !(per_second > 0.0 && per_second <= MAX_RATE) => {
                return bad(format!(
                    "key-frame rate must be a number per second above 0 and at most {MAX_RATE:e} (any rate above a motion's frame rate keeps every frame), got {per_second:?}"
                ))
            }
            _ => {}
        }
        for (sel, d) in &self.distances {
            if !(d.is_finite() && *d >= 0.0) {
                return bad(format!("resolved distance threshold for {sel} must be finite and ≥ 0, got {d}"));
            }
        }
        self.weights.check().map_err(KeyframeError::Params)?;
        self.families.check().map_err(KeyframeError::Params)
    }
}

/// `motion` as the key-framer sees it: the families `families` asks for.
pub(crate) fn select_families(motion: &Motion, families: &FamilySel) -> Result<Motion, KeyframeError> {
    motion_model::family::select(motion, families).map_err(KeyframeError::Params)
}

/// The rows a key-frame set of `sel` is extracted from: a level's features
/// as they are (one level: every joint weighs the same), or the full body
/// with level weights ([`motion_model::body_rows`]).
pub fn rows_for(motion: &Motion, sel: LevelSel, weights: &LevelWeights) -> Vec<Vec<f64>> {
    match sel {
        LevelSel::Level(l) => motion.level(l).to_vec(),
        LevelSel::Body => body_rows(motion, weights, None),
    }
}

/// Rows of a set of levels (§4.2: "multiple level joints"): each level's
/// vector scaled by `√w_level`, concatenated in the given order, so the
/// Euclidean distance is Eq. 3 with level weights over those levels only.
pub fn level_set_rows(motion: &Motion, levels: &[Level], weights: &LevelWeights) -> Vec<Vec<f64>> {
    (0..motion.frames)
        .map(|f| {
            let mut row = Vec::new();
            for &l in levels {
                let s = weights.get(l).sqrt();
                row.extend(motion.level(l)[f].iter().map(|v| v * s));
            }
            row
        })
        .collect()
}

/// Frames `round(k·fps/rate)`, k = 0, 1, …, within the motion: evenly
/// spaced at `rate` a second, the first frame always kept.
pub fn uniform_frames(frames: usize, fps: f64, rate: f64) -> Vec<usize> {
    // A rate above the frame rate keeps every frame; a step under one frame
    // would only revisit frames, ever longer as the rate grows.
    let step = (fps / rate).max(1.0);
    let mut out: Vec<usize> = Vec::new();
    for k in 0.. {
        let f = (k as f64 * step).round() as usize;
        if f >= frames {
            break;
        }
        if out.last() != Some(&f) {
            out.push(f);
        }
    }
    out
}

/// Runs one extractor at distance threshold `d` and returns the key-frames.
pub(crate) fn run(rows: &[Vec<f64>], method: Method, sim: Similarity, d: f64) -> Vec<usize> {
    let t = sim.of_distance(d);
    match method {
        Method::Ace => algo::ace_with(rows, sim, t).keyframes,
        Method::Ce => algo::ce_with(rows, sim, t).keyframes,
        // Thresholds do not enter: uniform frames are placed by time.
        Method::Uniform => (0..rows.len()).collect(),
    }
}

/// Log-spaced probes of a count search: D from 2·max distance down by
/// factors of 2^(−5/6) to ~2⁻²⁰ of it (D = 0 probed too), then bisection
/// inside the first bracket that crosses the target.
const GRID: usize = 24;
const BISECTIONS: usize = 24;

/// The distance threshold at which `method` keeps a total key-frame count
/// closest to `target` over `rows_set`. Key-frame counts fall as `D`
/// grows, but not strictly monotonically (a larger `D` can move a CE
/// key-frame and so open room for another), so plain bisection can get
/// stuck: a log-spaced grid first finds the first bracket, scanning down
/// from the largest `D`, whose counts straddle the target, then bisection
/// refines inside it. Among all probes the count closest to `target` wins;
/// ties go to the larger `D` (fewer key-frames). Deterministic: the probes
/// depend on the data only and the parallel count is an integer sum.
pub fn distance_for_count(rows_set: &[Vec<Vec<f64>>], method: Method, sim: Similarity, target: f64) -> f64 {
    // Beyond the diameter of every motion nothing is new; the diameter is at
    // most twice the largest distance to the first frame.
    let hi0 =
        rows_set.iter().flat_map(|rows| rows.iter().map(move |r| algo::distance(r, &rows[0]))).fold(0.0, f64::max)
            * 2.0;
    let count = |d: f64| -> usize { rows_set.par_iter().map(|rows| run(rows, method, sim, d).len()).sum() };
    let mut best = (f64::INFINITY, hi0);
    let consider = |d: f64, n: usize, best: &mut (f64, f64)| {
        let err = (n as f64 - target).abs();
        if err < best.0 || (err == best.0 && d > best.1) {
            *best = (err, d);
        }
    };
    let mut grid: Vec<f64> = (0..GRID).map(|g| hi0 * 2f64.powf(-(g as f64) * 20.0 / (GRID - 1) as f64)).collect();
    grid.push(0.0);
    let mut bracket = None;
    let mut prev: Option<(f64, usize)> = None;
    for &d in &grid {
        let n = count(d);
        consider(d, n, &mut best);
        if best.0 == 0.0 {
            return best.1;
        }
        if let Some((pd, pn)) = prev {
            if bracket.is_none() && (pn as f64) < target && (n as f64) > target {
                bracket = Some((d, pd));
            }
        }
        prev = Some((d, n));
        if (n as f64) > target && bracket.is_some() {
            break;
        }
    }
    if let Some((mut lo, mut hi)) = bracket {
        for _ in 0..BISECTIONS {
            let mid = 0.5 * (lo + hi);
            if !(mid > lo && mid < hi) {
                break;
            }
            let n = count(mid);
            consider(mid, n, &mut best);
            if best.0 == 0.0 {
                break;
            }
            if (n as f64) > target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
    }
    best.1
}

/// Resolves a request into absolute distance thresholds for `L1`…`L5` and
/// `body` over `motions` (one motion for a motion-scope request, the library
/// for a library-scope one). Raw forms need no motions.
///
/// * Relative: `D = factor × median` of the lagged step distances
///   `‖F_{i+k} − F_i‖` of all the motions' rows of that level, pooled (`k`
///   from each motion's own fps, [`step_lag`]; a motion shorter than `k+1`
///   frames uses its longest lag).
/// * Rate: `D` from [`distance_for_count`] with target `per_second ×` the
///   total duration in seconds (`frames / fps`, summed).
pub fn resolve(request: &KeyframeParams, motions: &[Motion]) -> Result<KeyframeParams, KeyframeError> {
    request.check()?;
    let mut p = request.clone();
    p.distances.clear();
    if p.method == Method::Uniform {
        return Ok(p);
    }
    let selected: Vec<Motion> = motions.iter().map(|m| select_families(m, &p.families)).collect::<Result<_, _>>()?;
    let motions = selected.as_slice();
    let sim = p.similarity;
    let needs_motions = matches!(p.threshold, Threshold::Relative { .. } | Threshold::Rate { .. });
    if needs_motions && motions.is_empty() {
        return Err(KeyframeError::Params("a relative threshold or a key-frame rate needs at least one motion".into()));
    }
    for m in motions {
        m.validate().map_err(|msg| KeyframeError::Motion { id: m.id.clone(), msg })?;
    }
    for sel in LevelSel::ALL {
        let d = match p.threshold {
            Threshold::Sim { value } => sim.distance_of(value).expect("checked"),
            Threshold::Distance { value } => value,
            Threshold::Relative { factor, step_s, .. } => {
                let mut steps: Vec<f64> = motions
                    .par_iter()
                    .map(|m| {
                        let rows = rows_for(m, sel, &p.weights);
                        let k = step_lag(step_s, m.fps).min(rows.len().saturating_sub(1)).max(1);
                        algo::lagged_steps(&rows, k)
                    })
                    .flatten()
                    .collect();
                factor * algo::median(&mut steps)
            }
            Threshold::Rate { per_second, .. } => {
                let seconds: f64 = motions.iter().map(|m| m.frames as f64 / m.fps).sum();
                let rows: Vec<Vec<Vec<f64>>> = motions.par_iter().map(|m| rows_for(m, sel, &p.weights)).collect();
                distance_for_count(&rows, p.method, sim, per_second * seconds)
            }
        };
        p.distances.insert(sel, d);
    }
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A params file's level weights get the stages' one bound, as the
    /// command line's do (1.7e308 used to pass and overflow the
    /// full-body distances to a reconstruction error of 0).
    #[test]
    fn level_weights_above_the_bound_are_refused() {
        let ok = KeyframeParams::default();
        assert!(ok.check().is_ok());
        let huge = KeyframeParams { weights: LevelWeights([1.7e308, 1.0, 1.0, 1.0, 1.0]), ..ok };
        let err = huge.check().unwrap_err().to_string();
        assert!(err.contains("level weights must be 0 … 1e6"), "{err}");
    }
}
