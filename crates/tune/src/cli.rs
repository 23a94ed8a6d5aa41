//! What the `tune` binary does, as library calls: read the library, split
//! it, tune, write the params file atomically, summarise.

use crate::{groups, tune, Report, TuneError, TuneRequest};
use motion_model::Motion;
use std::path::PathBuf;

/// One run of the binary.
#[derive(Clone, Debug)]
pub struct TuneJob {
    pub motions: PathBuf,
    /// The labels CSV, for its grouping column.
    pub labels: Option<PathBuf>,
    pub group_by: Option<String>,
    pub folds: usize,
    /// Tune on at most this many motions, evenly spaced in file order
    /// (matrices grow with the square of the count).
    pub max_clips: Option<usize>,
    pub output: PathBuf,
    pub request: TuneRequest,
}

/// Reads the labelled motions of a motions.jsonl (unlabelled ones cannot
/// score and are left out; the count is returned).
pub fn read_labelled(path: &std::path::Path) -> Result<(Vec<Motion>, usize), TuneError> {
    let mut motions = Vec::new();
    let mut seen = motion_model::UniqueIds::default();
    let mut unlabelled = 0;
    motion_model::io::for_each_jsonl(path, |line, m: Motion| {
        m.validate()?;
        seen.check(&m.id, line)?;
        if m.label.is_some() {
            motions.push(m);
        } else {
            unlabelled += 1;
        }
        Ok(())
    })?;
    Ok((motions, unlabelled))
}

/// Runs `job` and returns the report and a warning line (if any).
pub fn run(job: &TuneJob) -> Result<(Report, Option<String>), TuneError> {
    let read = [job.motions.as_path()].into_iter().chain(job.labels.as_deref());
    motion_model::io::check_outputs(read, [job.output.as_path()])?;
    let (mut motions, unlabelled) = read_labelled(&job.motions)?;
    let total = motions.len();
    if let Some(max) = job.max_clips.filter(|&m| m < total) {
        motions = evenly_spaced(motions, max);
    }
    let ids: Vec<String> = motions.iter().map(|m| m.id.clone()).collect();
    let labels: Vec<Option<String>> = motions.iter().map(|m| m.label.clone()).collect();
    let split = groups::split(&ids, &labels, job.labels.as_deref(), job.group_by.as_deref(), job.folds)?;
    let out = tune(&motions, &split, &job.request)?;
    motion_model::io::write_json(&job.output, &out.params)?;
    let mut warnings = Vec::new();
    if unlabelled > 0 {
        warnings.push(format!("{unlabelled} unlabelled motions left out of tuning"));
    }
    if motions.len() < total {
        warnings.push(format!("tuned on {} of the {total} labelled motions (--max-clips)", motions.len()));
    }
    Ok((out.report, (!warnings.is_empty()).then(|| warnings.join("; "))))
}

/// `max` of `items`, evenly spaced in their order (the first kept).
fn evenly_spaced<T>(items: Vec<T>, max: usize) -> Vec<T> {
    let n = items.len();
    items.into_iter().enumerate().filter(|(j, _)| (j * max) % n < max).map(|(_, m)| m).collect()
}

/// The lines the binary prints on stderr.
pub fn summary(r: &Report) -> String {
    let mut s = format!(
        "tune: {} clips, {} folds by {}\n",
        r.clips,
        r.folds.len(),
        r.group_by.as_deref().unwrap_or("label-stratified slots")
    );
    for (i, f) in r.folds.iter().enumerate() {
        s.push_str(&format!(
            "  fold {i} ({} clips, {} groups): train {:.3}, validation {:.3} (equal weights {:.3}), rate {}, rho {}\n",
            f.clips,
            f.groups.len(),
            f.train_map,
            f.validation_map,
            f.equal_weights_validation_map,
            f.rate,
            f.rho
        ));
    }
    s.push_str(&format!(
        "  mean: train {:.3}, validation {:.3}, equal weights {:.3}; final fit {:.3}",
        r.train_map, r.validation_map, r.equal_weights_validation_map, r.map
    ));
    if let Some(b) = r.body_map {
        s.push_str(&format!(", its full-body match {b:.3}"));
    }
    s
}
