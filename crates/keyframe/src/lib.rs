//! Key-frame extraction for motion retrieval (Liu et al., CVIU 2003, §4.2
//! and §6.1).
//!
//! Elastic matching (§4.3) compares key-frame sequences, not whole motions,
//! so the key-frames decide both the cost and what the matcher sees. This
//! crate implements the paper's adaptive clustering-based extraction (ACE)
//! and its sequential baseline (CE), on one level's features, on a set of
//! levels, or on the full body.
//!
//! # ACE (§4.2, steps 1–6) — [`ace`], [`ace_with`]
//!
//! Frames arrive in order. Frame 0 founds cluster δ₁ and is its centroid.
//! Each next frame `F_i` is compared with the centroid of EVERY existing
//! cluster; `Maxsim` (Eq. 4) is the largest similarity. If `Maxsim` is below
//! the threshold, `F_i` founds a new cluster; otherwise it joins the cluster
//! of `Maxsim`, whose centroid becomes the running mean (Eq. 5,
//! `F_ck = (n F'_ck + F_i)/(n+1)`). The first frame of each cluster is its
//! key-frame, so key-frames keep temporal order. Similar frames in later
//! cycles of a periodic motion join the first cycle's clusters and, as a
//! rule (see "Choosing the default" for the exception), add no key-frames
//! (Fig. 6). Eq. 5 is evaluated as `F'_ck + (F_i − F'_ck)/(n+1)`, the same
//! value, so that a frame equal to a centroid leaves it bit-exact.
//!
//! # CE (§2.2, §6.1) — [`ce`], [`ce_with`]
//!
//! A frame becomes a key-frame when its similarity to the most recent
//! key-frame is below the threshold.
//!
//! # Choices the paper leaves open
//!
//! * **Similarity** (Eq. 3): `sim = f_d(d)` with `d` the weighted Euclidean
//!   distance; default the reciprocal `1/d` of §6.1 with `d = 0 ↦ +∞`
//!   ([`Similarity`]). Any strictly decreasing `f_d` selects the same
//!   key-frames at threshold `f_d(D)`, so thresholds are stored as the
//!   distance `D` (finite, JSON-safe) and the similarity threshold is
//!   `f_d(D)`.
//! * **Ties**: "below" is strict — a `Maxsim` (or CE similarity) equal to
//!   the threshold joins; equal similarities to several centroids go to the
//!   earliest-created cluster.
//! * **Weights** (Eq. 3 `w_k`): within one level every component weighs 1;
//!   across levels (body, level sets) the shared
//!   [`motion_model::LevelWeights`] default 1.0, 0.8, 0.6, 0.4, 0.2 (higher
//!   levels weigh more, as §4.2 asks).
//! * **Thresholds** ([`Threshold`]): the paper's similarity, a raw distance,
//!   a multiple of the median frame-to-frame distance (of each motion or of
//!   the whole library), or a target key-frame rate per second (bisection
//!   on `D`, of each motion or the library). Each resolves per level and for
//!   the body into [`KeyframeParams::distances`]; records carry both the
//!   request and the resolved values.
//! * **Default**: 3 × the motion's own median 1/30 s step
//!   ([`DEFAULT_THRESHOLD`]); see "Choosing the default" for the numbers.
//!   This is the library's default ([`KeyframeParams::default`], the
//!   paper's ACE with Eq. 7's weights, the binary's `--paper`); the binary
//!   without options keeps every frame at 10 a second with equal weights
//!   ([`Method::Uniform`]), what retrieves best (docs/retrieval.md).
//! * **Library scope**: the median is pooled over all the library's lagged
//!   steps; a rate over the library aims at `rate × total seconds`
//!   key-frames in all. Motion scope resolves inside [`extract`], so a query
//!   key-framed with a library record's params is resolved on itself.
//! * **Quality figure**: [`reconstruction_error`], the RMS over frames of
//!   the Euclidean error of linear interpolation between key-frames,
//!   holding the last key-frame to the end. It is stored per level in
//!   `record.meta["reconstruction_rms"]`. ACE's compact first-cycle sets
//!   reconstruct later cycles badly by design: the figure measures how well
//!   key-frames replay a motion *in order*, which is what CE does; ACE
//!   builds a non-redundant pose set. So a second, order-free figure,
//!   [`coverage_error`] (RMS distance of every frame to its nearest
//!   key-frame), goes into `record.meta["coverage_rms"]`.
//!
//! # Choosing the default
//!
//! The relative form is the default because it needs no knowledge of the
//! feature units and adapts to each motion, and its step is a time (1/30 s),
//! so takes at different frame rates get the same threshold. Factor 3
//! reproduces the paper's density on periodic motion (§6.1, Fig. 6: CE 7–8
//! key-frames a second, ACE 5–7 a clip) and is the largest at which
//! single-key-frame sets stay rare. The sweep it was chosen from (Bandai-Namco,
//! the synthetic library, CMU), ACE against CE at equal counts, and a case
//! where running-mean centroids leak a key-frame into a later cycle:
//! docs/keyframe.md.
//!
//! # Known limits
//!
//! * A motion-scope relative threshold follows the motion's *median* step:
//!   a clip that mostly stands still and moves fast briefly (a bow) gets a
//!   small `D`, and its fast part a key-frame on nearly every frame. Use
//!   `--scope library` (one `D` per level for the whole library) or a rate
//!   when that matters.
//! * On non-periodic motion ACE need not keep fewer key-frames than CE: on
//!   smooth random walks (the binary's tests) it keeps ~20 per 120 frames
//!   against CE's ~16 at the default. On real clips (walks, runs, CMU
//!   jumps) it kept fewer on every level in every case measured.
//!
//! # Example
//!
//! ```
//! use keyframe::{ace, ce, reconstruction_error};
//! // Two identical cycles of a 1-D "gait": ACE's clusters take in the
//! // second cycle, CE repeats itself.
//! let cycle = [0.0, 1.0, 2.0, 3.0, 2.0, 1.0];
//! let rows: Vec<Vec<f64>> = cycle.iter().chain(&cycle).map(|&x| vec![x]).collect();
//! let a = ace(&rows, 1.0 / 1.2); // new cluster when farther than 1.2
//! assert_eq!(a.keyframes, vec![0, 2]);
//! assert_eq!(ce(&rows, 1.0 / 1.2), vec![0, 2, 6, 8]);
//! assert!(reconstruction_error(&rows, &a.keyframes) > 0.0);
//! ```
//!
//! # Cargo features
//!
//! `cli` (default) builds the `keyframe` binary: its argument parsing (clap,
//! which also derives `ValueEnum` on [`Method`] and [`Scope`] for its
//! options) and its progress bars (indicatif, through motion-model's
//! `cli`). A library user leaves it out, `keyframe = { …,
//! default-features = false }`, and compiles neither: `cargo tree -p
//! keyframe --no-default-features -e normal` lists no clap and no indicatif.

pub mod algo;
pub mod cli;
pub mod params;
pub mod trace;

pub use algo::{
    ace, ace_with, ce, ce_with, coverage_error, distance, lagged_steps, median_step, reconstruction_error, Ace, Ce,
    Similarity,
};
pub use params::{
    distance_for_count, level_set_rows, resolve, rows_for, step_lag, KeyframeParams, Method, Scope, Threshold,
    DEFAULT_STEP_S, DEFAULT_THRESHOLD,
};

use motion_model::{KeyframeRecord, LevelSel, Motion};
use serde_json::Value;
use std::collections::BTreeMap;

/// Why a motion could not be key-framed.
#[derive(Debug, thiserror::Error)]
pub enum KeyframeError {
    /// The motion breaks the motions.jsonl invariants.
    #[error("{msg}")]
    Motion { id: String, msg: String },
    /// Parameters out of range, or a library-scope request never resolved.
    #[error("invalid key-frame parameters: {0}")]
    Params(String),
}

/// One frame of a trace: the data of the paper's Fig. 3.
#[derive(Clone, Debug, PartialEq)]
pub struct TraceRow {
    pub sel: LevelSel,
    pub frame: usize,
    /// `Maxsim` (ACE) or the similarity to the last key-frame (CE); `None`
    /// for frame 0.
    pub value: Option<f64>,
    /// The similarity threshold in force.
    pub threshold: f64,
    pub keyframe: bool,
    /// ACE: the cluster the frame went to; CE: the index of its key-frame.
    pub cluster: usize,
}

/// Key-frames of `motion` for `L1`…`L5` and `body`.
///
/// `record.params` is `params` with its thresholds resolved, so
/// `extract(m, &serde_json::from_value(rec.params.clone())?)` reproduces
/// `rec` exactly. A motion-scope relative or rate request is resolved on
/// `motion` itself on every call; a library-scope one must have been
/// resolved by [`resolve`] (else [`KeyframeError::Params`]).
pub fn extract(motion: &Motion, params: &KeyframeParams) -> Result<KeyframeRecord, KeyframeError> {
    extract_inner(motion, params, false).map(|(r, _)| r)
}

/// [`extract`] plus the per-frame trace of every level and the body.
pub fn extract_traced(
    motion: &Motion,
    params: &KeyframeParams,
) -> Result<(KeyframeRecord, Vec<TraceRow>), KeyframeError> {
    extract_inner(motion, params, true)
}

fn extract_inner(
    motion: &Motion,
    params: &KeyframeParams,
    trace: bool,
) -> Result<(KeyframeRecord, Vec<TraceRow>), KeyframeError> {
    params.check()?;
    motion.validate().map_err(|msg| KeyframeError::Motion { id: motion.id.clone(), msg })?;
    if params.method == Method::Uniform {
        return uniform_record(motion, params).map(|r| (r, Vec::new()));
    }
    let selected = params::select_families(motion, &params.families)?;
    let motion = &selected;
    let resolved = resolved_for(motion, params)?;
    let mut keyframes = BTreeMap::new();
    let mut rms = serde_json::Map::new();
    let mut cov = serde_json::Map::new();
    let mut rows_trace = Vec::new();
    for sel in LevelSel::ALL {
        let rows = rows_for(motion, sel, &resolved.weights);
        let kf = level_keyframes(&rows, sel, &resolved, trace.then_some(&mut rows_trace));
        rms.insert(sel.name().to_string(), Value::from(reconstruction_error(&rows, &kf)));
        cov.insert(sel.name().to_string(), Value::from(coverage_error(&rows, &kf)));
        keyframes.insert(sel, kf);
    }
    let mut meta = BTreeMap::new();
    meta.insert("reconstruction_rms".to_string(), Value::Object(rms));
    meta.insert("coverage_rms".to_string(), Value::Object(cov));
    let params_value = serde_json::to_value(&resolved).map_err(|e| KeyframeError::Params(e.to_string()))?;
    let record = KeyframeRecord {
        format_version: motion_model::KEYFRAME_FORMAT_VERSION,
        id: motion.id.clone(),
        method: resolved.method.name().into(),
        keyframes,
        params: params_value,
        meta,
    };
    Ok((record, rows_trace))
}

/// The parameters with every level's threshold resolved to a distance: a
/// per-motion threshold on `motion` itself, a fixed one directly; a
/// library-scope one must have been resolved already (by [`resolve`] over
/// the library).
fn resolved_for(motion: &Motion, params: &KeyframeParams) -> Result<KeyframeParams, KeyframeError> {
    Ok(match params.threshold {
        Threshold::Relative { scope: Scope::Motion, .. } | Threshold::Rate { scope: Scope::Motion, .. } => {
            resolve(params, std::slice::from_ref(motion))?
        }
        Threshold::Sim { .. } | Threshold::Distance { .. } if params.distances.is_empty() => resolve(params, &[])?,
        _ => {
            if let Some(sel) = LevelSel::ALL.iter().find(|s| !params.distances.contains_key(s)) {
                return Err(KeyframeError::Params(format!(
                    "no resolved threshold for {sel}: a library-scope request must go through keyframe::resolve first"
                )));
            }
            params.clone()
        }
    })
}

/// The key-frames of one level's `rows` under the resolved method; with
/// `trace`, each frame's row of the trace is appended to it.
fn level_keyframes(
    rows: &[Vec<f64>],
    sel: LevelSel,
    resolved: &KeyframeParams,
    trace: Option<&mut Vec<TraceRow>>,
) -> Vec<usize> {
    let d = resolved.distances[&sel];
    let t = resolved.similarity.of_distance(d);
    match resolved.method {
        Method::Ace => {
            let a = ace_with(rows, resolved.similarity, t);
            if let Some(rows_trace) = trace {
                for f in 0..rows.len() {
                    rows_trace.push(TraceRow {
                        sel,
                        frame: f,
                        value: a.maxsim[f],
                        threshold: t,
                        keyframe: a.keyframes.binary_search(&f).is_ok(),
                        cluster: a.cluster_of[f],
                    });
                }
            }
            a.keyframes
        }
        Method::Ce => {
            let c = ce_with(rows, resolved.similarity, t);
            if let Some(rows_trace) = trace {
                let mut k = 0;
                for f in 0..rows.len() {
                    let is_kf = c.keyframes.get(k + 1) == Some(&f);
                    if is_kf {
                        k += 1;
                    }
                    rows_trace.push(TraceRow {
                        sel,
                        frame: f,
                        value: c.sim[f],
                        threshold: t,
                        keyframe: f == 0 || is_kf,
                        cluster: k,
                    });
                }
            }
            c.keyframes
        }
        Method::Uniform => unreachable!("handled before thresholds are resolved"),
    }
}

/// The record of [`Method::Uniform`]: the same evenly spaced frames on
/// every level and the body.
fn uniform_record(motion: &Motion, params: &KeyframeParams) -> Result<KeyframeRecord, KeyframeError> {
    let Threshold::Rate { per_second, .. } = params.threshold else {
        unreachable!("KeyframeParams::check asks the uniform method for a rate")
    };
    let frames = params::uniform_frames(motion.frames, motion.fps, per_second);
    let selected = params::select_families(motion, &params.families)?;
    let (mut rms, mut cov) = (serde_json::Map::new(), serde_json::Map::new());
    for sel in LevelSel::ALL {
        let rows = rows_for(&selected, sel, &params.weights);
        rms.insert(sel.name().to_string(), Value::from(reconstruction_error(&rows, &frames)));
        cov.insert(sel.name().to_string(), Value::from(coverage_error(&rows, &frames)));
    }
    let mut meta = BTreeMap::new();
    meta.insert("reconstruction_rms".to_string(), Value::Object(rms));
    meta.insert("coverage_rms".to_string(), Value::Object(cov));
    let params_value = serde_json::to_value(params).map_err(|e| KeyframeError::Params(e.to_string()))?;
    Ok(KeyframeRecord {
        format_version: motion_model::KEYFRAME_FORMAT_VERSION,
        id: motion.id.clone(),
        method: Method::Uniform.name().into(),
        keyframes: LevelSel::ALL.into_iter().map(|sel| (sel, frames.clone())).collect(),
        params: params_value,
        meta,
    })
}

#[cfg(test)]
mod tests;
