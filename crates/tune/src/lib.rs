//! # tune — learn motion-index's weights and thresholds from labels
//!
//! The paper sets the level weights of Eq. 3 and Eq. 7 "empirically" and
//! names their automatic choice as future work (§7). `tune` learns them,
//! with the weights of the feature families and the match's boundary
//! threshold and frame rate, from a labelled library, maximising
//! leave-one-out mean average precision (relevant = same label):
//!
//! 1. **Matrices once.** For each setting of the grid (frame rate × ρ of
//!    the boundary threshold) every level's matrix is computed on each
//!    feature family alone ([`matrices`]). The full-body distance for any
//!    weights is then stood in for by `√(Σ w_level u_family D²)`
//!    ([`search`]), so a weight change costs a weighted sum, not a match.
//!    Rankings are scored with the index's density scaling
//!    (`indextree::density`, [`TuneRequest::density`]) and diffusion
//!    re-ranking (`indextree::diffusion`, [`TuneRequest::diffusion`]), the
//!    radii and the graph measured among the motions being ranked, as
//!    `retrieve` ranks. The weights are searched one at a time with
//!    shrinking steps ([`search::fit`]); the grid's other settings start
//!    from the first's fitted weights, and the final fit on every clip
//!    from the best of the folds' (reusing what a fit found: the
//!    evaluations, not the matrices, are most of a large library's time).
//! 2. **Folds that keep groups apart** ([`groups`]): clips are split by
//!    actor, subject, style or take (the first such column of the labels
//!    CSV that has two or more values), never splitting a group. For each
//!    fold the weights are fitted on the other folds alone — the fold's
//!    clips are neither queries nor library members while fitting — and
//!    scored on the fold's clips as queries against the whole library: the
//!    *validation* mAP, on groups never seen in tuning.
//! 3. **The parameters file** is fitted on every clip and written as a
//!    `motion_model::params::ParamsFile` that `keyframe`, `elastic`,
//!    `indextree` and `retrieve` accept (`--params`), with the report (train
//!    and validation mAP per fold, against equal weights) inside.
//!
//! ```no_run
//! use tune::{tune, TuneRequest};
//! # let motions: Vec<motion_model::Motion> = Vec::new();
//! let split = tune::groups::split(&[], &[], None, None, 3).unwrap();
//! let out = tune(&motions, &split, &TuneRequest::default()).unwrap();
//! println!("validation mAP {:.3}", out.report.validation_map);
//! ```
//!
//! Measurements: docs/retrieval.md.
//!
//! # Cargo features
//!
//! `cli` (default) builds the `tune` binary: its argument parsing (clap) and
//! its progress bars (indicatif, through motion-model's `cli`). A library
//! user leaves it out, `tune = { …, default-features = false }`, and
//! compiles neither: `cargo tree -p tune --no-default-features -e normal`
//! lists no clap and no indicatif.

pub mod cli;
pub mod groups;
pub mod matrices;
pub mod search;

use elastic::Metric;
use groups::Split;
use matrices::Setting;
use motion_model::params::ParamsFile;
use motion_model::progress::Progress;
use motion_model::{ExitCode, FamilySel, Motion, EXIT_BAD_INPUT};
use search::{fit, map_of, Components, Ranking, Weights, FINEST, STEPS};
use serde::Serialize;

#[derive(Debug, thiserror::Error)]
pub enum TuneError {
    #[error(transparent)]
    File(#[from] motion_model::Error),
    #[error("{0}")]
    Input(String),
}

impl ExitCode for TuneError {
    fn exit_code(&self) -> u8 {
        match self {
            TuneError::File(e) => e.exit_code(),
            TuneError::Input(_) => EXIT_BAD_INPUT,
        }
    }
}

/// What to tune over.
#[derive(Clone, Debug)]
pub struct TuneRequest {
    /// Families to weigh (default: every family the motions hold).
    pub families: Option<Vec<String>>,
    /// Frame rates to try (frames a second, uniform frames).
    pub rates: Vec<f64>,
    /// ρ values of the boundary threshold to try.
    pub rhos: Vec<f64>,
    pub metric: Metric,
    pub progress: bool,
    /// Check the chosen weights with the true full-body match (one more
    /// matrix).
    pub verify: bool,
    /// Rank with the index's density scaling of this k (0: by the distance
    /// itself), as `retrieve` does ([`search::map_of`]).
    pub density: usize,
    /// Re-rank the head by the index's diffusion over a graph of this k (0:
    /// none), as `retrieve` does.
    pub diffusion: usize,
}

impl Default for TuneRequest {
    fn default() -> Self {
        TuneRequest {
            families: None,
            rates: vec![10.0],
            rhos: vec![1.0, 0.5, 2.0],
            metric: Metric::Elastic,
            progress: false,
            verify: true,
            density: search::Ranking::DEFAULT.density,
            diffusion: search::Ranking::DEFAULT.diffusion,
        }
    }
}

/// One fold's result.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FoldReport {
    pub groups: Vec<String>,
    pub clips: usize,
    pub rate: f64,
    pub rho: f64,
    pub level_weights: [f64; 5],
    pub family_weights: Vec<(String, f64)>,
    /// Fitted on the other folds: their mAP among themselves.
    pub train_map: f64,
    /// This fold's clips as queries against the whole library.
    pub validation_map: f64,
    /// The same, with equal weights at the first setting of the grid.
    pub equal_weights_validation_map: f64,
}

/// What a tuning run measured (written into the params file).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    pub clips: usize,
    pub group_by: Option<String>,
    pub folds: Vec<FoldReport>,
    /// Means over the folds.
    pub train_map: f64,
    pub validation_map: f64,
    pub equal_weights_validation_map: f64,
    /// The final fit on every clip (in-sample, stand-in distance).
    pub map: f64,
    /// The final parameters' true full-body match, leave-one-out (in-sample).
    pub body_map: Option<f64>,
    pub evaluations: usize,
    /// The density scaling's k every mAP here was scored with (0: none).
    pub density: usize,
    /// The diffusion graph's k every mAP here was re-ranked with (0: none).
    pub diffusion: usize,
}

pub struct TuneOutput {
    pub params: ParamsFile,
    pub report: Report,
}

/// Tunes on `motions` split by `split` (see the crate docs).
pub fn tune(motions: &[Motion], split: &Split, req: &TuneRequest) -> Result<TuneOutput, TuneError> {
    if motions.len() < 4 {
        return Err(TuneError::Input(format!("tuning needs at least 4 labelled motions, got {}", motions.len())));
    }
    let families = families_of(motions, req)?;
    let labels: Vec<Option<String>> = motions.iter().map(|m| m.label.clone()).collect();
    let settings = settings_of(req)?;
    let comps: Vec<Components> =
        settings.iter().map(|s| matrices::components(motions, &families, s, req.progress)).collect::<Result<_, _>>()?;
    let all: Vec<usize> = (0..motions.len()).collect();
    let equal = Weights::equal(&families);
    let ranking = Ranking { density: req.density, diffusion: req.diffusion };
    // The fits after the matrices take minutes on thousands of clips.
    let pb = req.progress.then(|| motion_model::progress::bar(((split.folds + 1) * comps.len()) as u64, "fits"));
    let fits =
        Fits { comps: &comps, labels: &labels, all: &all, ranking, progress: pb.as_ref().map(|p| p as &dyn Progress) };
    let mut evaluations = 0;
    let mut folds = Vec::with_capacity(split.folds);
    let mut fold_fits = Vec::with_capacity(split.folds);
    for f in 0..split.folds {
        let (report, fold_fit, fold_evaluations) = fits.fold(split, f, &settings, &equal);
        evaluations += fold_evaluations;
        folds.push(report);
        fold_fits.push(fold_fit);
    }
    let (start, scored) = best_start(&comps, &labels, &all, &fold_fits, ranking);
    let (si, fitted) = best_fit(&comps, &labels, &all, (start.0, &start.1), FINEST, ranking, fits.progress);
    evaluations += scored + fitted.evaluations;
    if let Some(pb) = pb {
        pb.finish_and_clear();
    }
    let weights = fitted.weights.normalised();
    let setting = settings[si];
    let sel = FamilySel(weights.families.clone());
    let match_params = setting.match_params(sel, weights.levels);
    let body_map = if req.verify { body_map(motions, &setting, &match_params, &labels, &all, ranking)? } else { None };
    let mean = |f: fn(&FoldReport) -> f64| folds.iter().map(f).sum::<f64>() / folds.len() as f64;
    let report = Report {
        clips: motions.len(),
        group_by: split.column.clone(),
        train_map: mean(|f| f.train_map),
        validation_map: mean(|f| f.validation_map),
        equal_weights_validation_map: mean(|f| f.equal_weights_validation_map),
        folds,
        map: fitted.map,
        body_map,
        evaluations,
        density: req.density,
        diffusion: req.diffusion,
    };
    let params = ParamsFile::new(json(&setting.keyframe_params())?, json(&match_params)?, json(&report)?);
    Ok(TuneOutput { params, report })
}

/// The grid of settings to try: every rate with every ρ, rates outer.
fn settings_of(req: &TuneRequest) -> Result<Vec<Setting>, TuneError> {
    let settings: Vec<Setting> = req
        .rates
        .iter()
        .flat_map(|&rate| req.rhos.iter().map(move |&rho| Setting { rate, rho, metric: req.metric }))
        .collect();
    if settings.is_empty() {
        return Err(TuneError::Input("no setting to try (empty rate or ρ list)".into()));
    }
    Ok(settings)
}

/// What every fit of one run reads: each setting's matrices, the labels,
/// every motion's index, the ranking and the progress bar.
struct Fits<'a> {
    comps: &'a [Components],
    labels: &'a [Option<String>],
    all: &'a [usize],
    ranking: Ranking,
    progress: Option<&'a dyn Progress>,
}

impl Fits<'_> {
    /// Fold `f` of the cross-validation: fitted on the other folds, scored
    /// on it. Returns its report, its fit (setting index and weights) and
    /// the evaluations the fit took.
    fn fold(
        &self,
        split: &Split,
        f: usize,
        settings: &[Setting],
        equal: &Weights,
    ) -> (FoldReport, (usize, Weights), usize) {
        let (comps, labels, all, ranking) = (self.comps, self.labels, self.all, self.ranking);
        let (val, train): (Vec<usize>, Vec<usize>) = all.iter().partition(|&&i| split.fold[i] == f);
        let (si, fitted) = best_fit(comps, labels, &train, (0, equal), &STEPS, ranking, self.progress);
        let validation = map_of(&comps[si], &fitted.weights, labels, &val, all, ranking).unwrap_or(0.0);
        let equal_val = map_of(&comps[0], equal, labels, &val, all, ranking).unwrap_or(0.0);
        let mut groups: Vec<String> = val.iter().map(|&i| split.group[i].clone()).collect();
        groups.sort();
        groups.dedup();
        let weights = fitted.weights.normalised();
        let report = FoldReport {
            groups,
            clips: val.len(),
            rate: settings[si].rate,
            rho: settings[si].rho,
            level_weights: weights.levels,
            family_weights: weights.families,
            train_map: fitted.map,
            validation_map: validation,
            equal_weights_validation_map: equal_val,
        };
        (report, (si, fitted.weights), fitted.evaluations)
    }
}

/// `--verify`: the mAP over every motion of the full-body matrix the
/// chosen parameters give.
fn body_map(
    motions: &[Motion],
    setting: &Setting,
    match_params: &elastic::MatchParams,
    labels: &[Option<String>],
    all: &[usize],
    ranking: Ranking,
) -> Result<Option<f64>, TuneError> {
    let d = matrices::body_matrix(motions, setting, match_params)?;
    let sq = d.iter().map(|v| (v * v) as f32).collect();
    let body = Components {
        n: motions.len(),
        comps: vec![search::Component { level: motion_model::Level::L1, family: "body".into(), sq }],
    };
    Ok(map_of(&body, &Weights::equal(&["body".into()]), labels, all, all, ranking))
}

/// The setting (index) and weights with the best training mAP: the
/// setting `start.0` fitted from weights `start.1` with `steps`, then the
/// others from its weights with the finest step alone (their matrices
/// differ only by the match's threshold or rate; from equal weights each
/// cost a whole fit). Measured in docs/retrieval.md.
fn best_fit(
    comps: &[Components],
    labels: &[Option<String>],
    train: &[usize],
    start: (usize, &Weights),
    steps: &[f64],
    ranking: Ranking,
    progress: Option<&dyn Progress>,
) -> (usize, search::Fit) {
    let tick = || {
        if let Some(p) = progress {
            p.inc(1)
        }
    };
    let first = fit(&comps[start.0], labels, train, start.1, ranking, steps);
    tick();
    let fits: Vec<search::Fit> = (0..comps.len())
        .map(|i| {
            if i == start.0 {
                return first.clone();
            }
            let f = fit(&comps[i], labels, train, &first.weights, ranking, FINEST);
            tick();
            f
        })
        .collect();
    let evaluations = fits.iter().map(|f| f.evaluations).sum();
    // Earliest setting wins ties, so the grid's order is the preference.
    let (si, best) = fits
        .into_iter()
        .enumerate()
        .fold(None, |acc: Option<(usize, search::Fit)>, (i, f)| match acc {
            Some((j, b)) if b.map >= f.map => Some((j, b)),
            _ => Some((i, f)),
        })
        .expect("at least one setting");
    (si, search::Fit { evaluations, ..best })
}

/// Where the final fit on every motion starts: the fold fit (setting and
/// weights) with the best mAP on every motion (the earliest fold on a
/// tie), and the evaluations that took. The folds have found the region
/// already, and a fit on every motion has the costliest evaluations.
fn best_start(
    comps: &[Components],
    labels: &[Option<String>],
    all: &[usize],
    fold_fits: &[(usize, Weights)],
    ranking: Ranking,
) -> ((usize, Weights), usize) {
    let scored: Vec<f64> =
        fold_fits.iter().map(|(si, w)| map_of(&comps[*si], w, labels, all, all, ranking).unwrap_or(0.0)).collect();
    let best = (0..fold_fits.len()).fold(0, |b, i| if scored[i] > scored[b] { i } else { b });
    (fold_fits[best].clone(), fold_fits.len())
}

/// The families to weigh: those asked for, which every motion must hold,
/// or all the motions hold.
fn families_of(motions: &[Motion], req: &TuneRequest) -> Result<Vec<String>, TuneError> {
    let spec = motion_model::family::check_uniform(motions).map_err(TuneError::Input)?.unwrap_or_default();
    let held: Vec<String> = spec.names().into_iter().map(String::from).collect();
    match &req.families {
        None => Ok(held),
        Some(fs) => {
            if let Some(f) = fs.iter().find(|f| !held.contains(f)) {
                return Err(TuneError::Input(format!("the motions hold the families {spec}, not '{f}'")));
            }
            Ok(fs.clone())
        }
    }
}

fn json<T: Serialize>(v: &T) -> Result<serde_json::Value, TuneError> {
    serde_json::to_value(v).map_err(|e| TuneError::Input(e.to_string()))
}
