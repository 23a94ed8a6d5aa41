//! The per-level, per-family matrices a tuning run reuses: computed once
//! per match setting, whatever the weights.

use crate::search::{Component, Components};
use crate::TuneError;
use elastic::{MatchParams, Metric, Seq, Threshold};
use keyframe::{KeyframeParams, Method, Scope};
use motion_model::progress::Progress;
use motion_model::{FamilySel, KeyframeRecord, Level, LevelSel, Motion};
use rayon::prelude::*;

/// What the matrices depend on besides the motions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setting {
    /// Frames compared per second (uniform frames).
    pub rate: f64,
    /// ρ of the boundary threshold (§4.3; elastic only).
    pub rho: f64,
    pub metric: Metric,
}

impl Setting {
    /// The key-frame parameters of this setting.
    pub fn keyframe_params(&self) -> KeyframeParams {
        KeyframeParams {
            method: Method::Uniform,
            threshold: keyframe::Threshold::Rate { per_second: self.rate, scope: Scope::Motion },
            ..Default::default()
        }
    }

    /// The match parameters of this setting with `families` and level
    /// weights `levels` (the full-body match).
    pub fn match_params(&self, families: FamilySel, levels: [f64; 5]) -> MatchParams {
        MatchParams {
            metric: self.metric,
            weights: motion_model::LevelWeights(levels),
            threshold: Threshold::Relative(self.rho),
            families,
            ..Default::default()
        }
    }
}

/// The frames of every motion under `setting`.
pub fn keyframes(motions: &[Motion], setting: &Setting) -> Result<Vec<KeyframeRecord>, TuneError> {
    let p = setting.keyframe_params();
    motions
        .par_iter()
        .map(|m| {
            keyframe::extract(m, &p)
                .map_err(|e| TuneError::Input(format!("motion '{}': {e}", motion_model::clipped(&m.id))))
        })
        .collect()
}

/// One component per level and family that has columns there: the elastic
/// (or other metric's) matrix of that level on that family alone, squared.
pub fn components(
    motions: &[Motion],
    families: &[String],
    setting: &Setting,
    progress: bool,
) -> Result<Components, TuneError> {
    let kfs = keyframes(motions, setting)?;
    let n = motions.len();
    let spec = motions.first().map(Motion::spec).unwrap_or_default();
    let work: Vec<(Level, &String)> = families
        .iter()
        .flat_map(|f| Level::ALL.into_iter().map(move |l| (l, f)))
        .filter(|(l, f)| spec.range(f, *l).is_some_and(|r| !r.is_empty()))
        .collect();
    let pb = progress.then(|| motion_model::progress::bar((work.len() * n) as u64, "matrices"));
    let mut comps = Vec::with_capacity(work.len());
    for (level, family) in work {
        let params = setting.match_params(FamilySel::default(), [1.0; 5]);
        let seqs: Vec<Seq> = motions
            .par_iter()
            .zip(&kfs)
            .map(|(m, k)| {
                let cols = m.spec().range(family, level).expect("every motion holds the library's spec");
                let rows = m.level(level);
                let picked: Vec<&[f64]> =
                    k.get(LevelSel::Level(level)).iter().map(|&f| &rows[f][cols.clone()]).collect();
                Seq::from_rows(&picked)
            })
            .collect();
        let d = elastic::matrix(&seqs, 0..n, &params, pb.as_ref().map(|p| p as &dyn Progress));
        comps.push(Component { level, family: family.clone(), sq: d.iter().map(|v| (v * v) as f32).collect() });
    }
    if let Some(pb) = pb {
        pb.finish_and_clear();
    }
    Ok(Components { n, comps })
}

/// The full-body matrix of `params` itself (one path per pair, Eq. 7),
/// to check the stand-in the weights were fitted on.
pub fn body_matrix(motions: &[Motion], setting: &Setting, params: &MatchParams) -> Result<Vec<f64>, TuneError> {
    let kfs = keyframes(motions, setting)?;
    let seqs = motions
        .par_iter()
        .zip(&kfs)
        .map(|(m, k)| {
            let view = motion_model::family::select(m, &params.families).map_err(TuneError::Input)?;
            Ok(elastic::prepare(&view, k, LevelSel::Body, params))
        })
        .collect::<Result<Vec<_>, TuneError>>()?;
    Ok(elastic::matrix(&seqs, 0..motions.len(), params, None))
}
