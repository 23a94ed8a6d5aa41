//! What the `elastic` binary does once its arguments are read: resolve the
//! match parameters (from the options or a `.params.json`), and compute a
//! library's matrix (or a shard of its rows), merge shards, or match one
//! query against a library.
//!
//! Every function returns the library's typed [`ElasticError`]; the binary
//! turns it into its exit code once, at the top.
//!
//! A matrix and its sidecar are two files, and no file system renames two
//! at once: [`write_matrix`] computes the CSV into its temporary, writes
//! the sidecar carrying the CSV's checksum, then renames the CSV into
//! place. Killed in between, the run leaves a new sidecar beside the old
//! matrix (or none); readers compare the checksum and refuse the pair
//! ([`crate::read_sidecar`], indextree), and `make` runs elastic again, the
//! matrix being its target. So a matrix is never used with parameters it
//! was not computed with (indextree copies them into index.json, and a
//! query must be matched exactly as its library was).

use crate::load::{load_library, load_query};
use crate::shard::{merge, Shard};
use crate::{matrix, query_row, read_sidecar_file, write_sidecar, ElasticError, MatchParams, Metric, Sidecar};
use motion_model::io::Output;
use motion_model::matrix::{Checksum, Summed};
use motion_model::{DistMatrix, LevelSel};
use std::path::{Path, PathBuf};

/// Where the match parameters come from.
pub enum ParamsSource {
    /// Given as options; checked with [`MatchParams::validate`].
    Given(MatchParams),
    /// A `.params.json` written by `elastic matrix`, which must be for the
    /// requested level, or a params file written by `tune` (its `match`
    /// section, for any level); with a metric that replaces the file's.
    File(PathBuf, Option<Metric>),
}

/// The level and match parameters of a run.
pub fn resolve_params(level: LevelSel, source: &ParamsSource) -> Result<(LevelSel, MatchParams), ElasticError> {
    match source {
        ParamsSource::File(p, metric) => {
            let (sel, mut params) = read_params_file(p, level)?;
            if let Some(m) = metric {
                params.metric = *m;
            }
            Ok((sel, params))
        }
        ParamsSource::Given(params) => {
            params.validate().map_err(ElasticError::Input)?;
            Ok((level, params.clone()))
        }
    }
}

/// The match parameters of a sidecar (which must be for `level`) or of a
/// params file from `tune` (one match for every level).
fn read_params_file(p: &Path, level: LevelSel) -> Result<(LevelSel, MatchParams), ElasticError> {
    if let Some(file) = motion_model::params::ParamsFile::read(p)? {
        let params: MatchParams = serde_json::from_value(file.match_params)
            .map_err(|e| ElasticError::Input(format!("{}: match: {e}", p.display())))?;
        params.validate().map_err(|m| ElasticError::Input(format!("{}: {m}", p.display())))?;
        return Ok((level, params));
    }
    let s = read_sidecar_file(p)?;
    if s.level != level {
        return Err(ElasticError::Input(format!(
            "{}: parameters are for level {}, not {}",
            p.display(),
            s.level,
            level
        )));
    }
    Ok((s.level, s.params))
}

/// A library's files: motions.jsonl and (unless every frame is matched)
/// keyframes.jsonl, and the params file the match parameters were read
/// from ([`ParamsSource::File`]), if any.
pub struct LibFiles {
    pub motions: PathBuf,
    pub keyframes: Option<PathBuf>,
    pub params: Option<PathBuf>,
}

impl LibFiles {
    /// Every file of the run's library, the params file too: it was read,
    /// so no output (a matrix's sidecar included) may replace it.
    fn paths(&self) -> impl Iterator<Item = &Path> {
        [&self.motions].into_iter().chain(&self.keyframes).chain(&self.params).map(PathBuf::as_path)
    }
}

/// The query of `elastic query`.
pub enum Query {
    /// A motion of the library by id (its own distance is 0).
    Id(String),
    /// The first motion of a motions.jsonl file, with its key-frames.
    Motion { motions: PathBuf, keyframes: Option<PathBuf> },
}

/// Writes the CSV and, when given, its sidecar (see the module docs).
pub fn write_matrix(path: &Path, m: &DistMatrix, sidecar: Option<Sidecar>) -> Result<(), ElasticError> {
    write_matrix_then(path, m, sidecar, || Ok(()))
}

/// [`write_matrix`] with `between` run after the sidecar is in place and
/// before the matrix is: the moment a kill would part them (the tests
/// inject a failure there).
pub fn write_matrix_then(
    path: &Path,
    m: &DistMatrix,
    sidecar: Option<Sidecar>,
    between: impl FnOnce() -> Result<(), ElasticError>,
) -> Result<(), ElasticError> {
    let mut out = Output::create(path)?;
    let mut summed = Summed { inner: &mut out, sum: Checksum::default() };
    // `.npy`: the binary form (docs/formats.md), its ids sidecar first.
    let npy = motion_model::matrix::is_npy(path) && !motion_model::io::is_stdio(path);
    if npy {
        m.write_npy_ids(path)?;
    }
    let written = if npy { m.write_npy(&mut summed) } else { m.write_csv(&mut summed) };
    written.map_err(|e| motion_model::Error::io(path, e))?;
    let sum = summed.sum;
    if let Some(mut s) = sidecar {
        s.format_version = crate::SIDECAR_VERSION;
        s.matrix_fnv1a64 = Some(sum.hex());
        write_sidecar(path, &s)?;
    }
    between()?;
    out.commit()?;
    Ok(())
}

/// `elastic matrix`: the rows of `shard` (all rows without one) of the
/// library's matrix under the full header, with its sidecar.
pub fn run_matrix(
    lib: &LibFiles,
    level: LevelSel,
    params: MatchParams,
    shard: Option<Shard>,
    output: &Path,
) -> Result<(), ElasticError> {
    check_outputs(lib.paths(), output)?;
    let l = load_library(&lib.motions, lib.keyframes.as_deref(), level, &params)?;
    let n = l.ids.len();
    let rows = shard.map_or(0..n, |s| s.rows(n));
    let pb = motion_model::progress::bar(rows.len() as u64, &format!("{level} {}", params.metric));
    let data = matrix(&l.seqs, rows.clone(), &params, Some(&pb));
    pb.finish_and_clear();
    let m = DistMatrix { rows: l.ids[rows].to_vec(), cols: l.ids, data };
    write_matrix(output, &m, Some(Sidecar::new(level, params)))
}

/// Refuses an output, or its sidecar, that is one of `inputs`
/// (`motion_model::io::check_outputs`).
fn check_outputs<'a>(inputs: impl IntoIterator<Item = &'a Path>, output: &Path) -> Result<(), ElasticError> {
    let sidecar = (!motion_model::io::is_stdio(output)).then(|| crate::sidecar_path(output));
    Ok(motion_model::io::check_outputs(inputs, [output].into_iter().chain(sidecar.as_deref()))?)
}

/// `elastic merge`: the shards joined into the unsharded matrix's bytes.
pub fn run_merge(shards: &[PathBuf], output: &Path) -> Result<(), ElasticError> {
    check_outputs(shards.iter().map(PathBuf::as_path), output)?;
    let (m, sidecar) = merge(shards)?;
    write_matrix(output, &m, sidecar)
}

/// `elastic query`: a one-row CSV of the query's distances under the
/// library's header. A query from outside the library must have the
/// library's number of features per frame.
pub fn run_query(
    lib: &LibFiles,
    level: LevelSel,
    params: &MatchParams,
    query: Query,
    output: &Path,
) -> Result<(), ElasticError> {
    let query_files = match &query {
        Query::Id(_) => vec![],
        Query::Motion { motions, keyframes } => [Some(motions), keyframes.as_ref()].into_iter().flatten().collect(),
    };
    check_outputs(lib.paths().chain(query_files.into_iter().map(PathBuf::as_path)), output)?;
    let l = load_library(&lib.motions, lib.keyframes.as_deref(), level, params)?;
    let (qid, q) = match query {
        Query::Id(id) => {
            let i =
                l.ids.iter().position(|x| *x == id).ok_or_else(|| {
                    ElasticError::Input(format!("query id '{id}' is not in {}", lib.motions.display()))
                })?;
            (id, l.seqs[i].clone())
        }
        Query::Motion { motions: qm, keyframes } => {
            let (id, q) = load_query(&qm, keyframes.as_deref(), level, params)?;
            if q.dim() != l.seqs[0].dim() {
                return Err(ElasticError::Input(format!(
                    "{}: query has {} {level} features per frame, the library {}",
                    qm.display(),
                    q.dim(),
                    l.seqs[0].dim()
                )));
            }
            (id, q)
        }
    };
    let data = query_row(&q, &l.seqs, params);
    let m = DistMatrix { rows: vec![qid], cols: l.ids, data };
    write_matrix(output, &m, None)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Metric;
    use motion_model::testdata::file_names as names_in;
    use motion_model::ExitCode;

    /// A failure between the two writes (where a kill -9 would strike)
    /// leaves the new sidecar beside the old matrix: reading the pair
    /// refuses it instead of taking the new parameters for the old
    /// distances; the next complete run makes them agree again.
    #[test]
    fn a_sidecar_parted_from_its_matrix_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("dist-L1.csv");
        let ids = vec!["a".to_string(), "b".to_string()];
        let old = DistMatrix::square(ids.clone(), vec![0.0, 1.0, 1.0, 0.0]);
        let new = DistMatrix::square(ids, vec![0.0, 2.0, 2.0, 0.0]);
        let nc = MatchParams { metric: Metric::Nc, ..MatchParams::default() };
        let level = LevelSel::Level(motion_model::Level::L1);
        write_matrix(&path, &old, Some(Sidecar::new(level, MatchParams::default()))).unwrap();
        let read = crate::read_sidecar(&path).unwrap().unwrap();
        assert_eq!((read.params.metric, read.format_version), (Metric::Elastic, crate::SIDECAR_VERSION));

        let killed = || Err(ElasticError::Input("killed".into()));
        let e = write_matrix_then(&path, &new, Some(Sidecar::new(level, nc.clone())), killed).unwrap_err();
        assert_eq!(e.to_string(), "killed");
        assert_eq!(DistMatrix::read(&path).unwrap(), old, "the matrix is the old one");
        assert_eq!(names_in(dir.path()), ["dist-L1.csv", "dist-L1.csv.params.json"], "no temporary left");
        let e = crate::read_sidecar(&path).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        assert!(e.to_string().contains("describes another matrix than"), "{e}");

        write_matrix(&path, &new, Some(Sidecar::new(level, nc))).unwrap();
        assert_eq!(crate::read_sidecar(&path).unwrap().unwrap().params.metric, Metric::Nc);
        assert_eq!(DistMatrix::read(&path).unwrap(), new);
    }
}
