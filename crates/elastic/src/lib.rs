//! # elastic — the distance between two motions
//!
//! Liu, Zhuang, Wu, Pan (CVIU 2003) compare motions by their key-frame
//! sequences with an **elastic match** (§4.3):
//!
//! * Eq. 7, the frame distance `d(i,j) = √(Σ_k w_k (F1_ik − F2_jk)²)`, with
//!   the level weights of key-framing (`motion_model::LevelWeights`; the
//!   library's default is Eq. 7's 1, 0.8, 0.6, 0.4, 0.2, the binary's
//!   `--paper`, while the binary without options weighs every level 1,
//!   which retrieves better: docs/retrieval.md). A
//!   [`Seq`] folds √w into the features once, so `d` is a plain Euclidean
//!   distance. On a single level the features are used unscaled (one level,
//!   one weight: a constant factor that changes no ranking).
//! * Eq. 8, the dynamic programme
//!   `D_L(i,j) = d(i,j) + min{D_L(i−1,j), D_L(i−1,j−1), D_L(i−1,j−2)}` from
//!   `D_L(1,b) = d(1,b)`, where b is the first frame of M2 within the
//!   boundary threshold of M1's first frame and the path ends at e, the last
//!   frame within the threshold of M1's last frame.
//! * Eq. 6, `D = ½(D_L + D_R)`, D_R being D_L with the motions' roles
//!   swapped — so D is symmetric. This sum is the paper's form, kept
//!   behind `normalise: false` (the binary's `--paper-sum`). **The default
//!   divides each half by the number of frames it sums,
//!   `D = ½(D_L/N + D_R/M)`** ([`DEFAULT_NORMALISE`]), because that
//!   retrieves better on every data set measured (see **Normalisation**
//!   below).
//!
//! [`elastic_match`] is that definition written plainly in f64;
//! [`distance`] is the fast version every stage uses, tested equal to it
//! (1e-5 relative; the largest difference seen on real data is 7e-8), and
//! [`distance_bounded`] adds exact early abandoning. [`Metric`] also offers
//! the baselines of §6.2 — NC (distance of the key-frame centroids) and NN
//! (each key-frame's distance to the nearest key-frame of the other motion,
//! summed, symmetrised ½(a→b + b→a)) — and plain DTW exactly as
//! dtaidistance 2.5.1's `dtw_ndim.distance` (square root of the least sum of
//! squared frame differences, steps (1,0), (0,1), (1,1); tested against
//! vectors it produced, `testdata/`). [`matrix`], [`query_row`] and [`rank`]
//! apply a metric to a library, in parallel or with early abandoning;
//! [`Batch`] matches one query against many members at once (the rows of
//! [`matrix`]), the same bits as pair by pair.
//!
//! ## Choices where the paper is silent
//!
//! Measurements behind each choice: `docs/elastic.md`.
//!
//! * **Threshold.** [`Threshold::Relative`]`(ρ)` (the default, ρ =
//!   [`DEFAULT_RHO`]) applies to each boundary row `r = d(1,·)` (or
//!   `d(N,·)`) the threshold `min r + ρ·(mean r − min r)`: the paper's
//!   absolute threshold depends on the units and the number of dimensions
//!   of the features, a row-relative one does not, and it is still a
//!   function of the two motions only. [`Threshold::Absolute`] is the
//!   paper's literal form (the binary's `--threshold-*`). ρ = 1 ("frames
//!   nearer than average") is best or within .02 mAP of best on
//!   bandai-namco-1 and hdm05-train (`examples/threshold_scan.rs`).
//! * **No frame within the threshold**: the threshold is raised to the
//!   row's minimum, so b is the first nearest frame and the candidate ends
//!   are the nearest frames. (With the relative form this never arises.)
//! * **e before b, or e out of reach** (N rows advance at most 2(N−1)
//!   frames): the path ends at the last candidate end it can reach; if it
//!   can reach none, at the cheapest cell of the last row it can reach (an
//!   open end). Every pair thus gets a finite distance.
//! * **One-frame sequences**: the path is the single cell (1, b).
//! * **Very different lengths** need nothing special beyond the rule above:
//!   the long side repeats frames with step (i−1, j); the short side skips
//!   at most one frame per step and may end open.
//! * **Normalisation** (`normalise`, **on by default**): each half of Eq. 6
//!   divided by the number of frames it sums, `½(D_L/N + D_R/M)`; the same
//!   flag divides each half of NN by its key-frame count. The paper's raw
//!   sum grows with the number of key-frames, so it favours short
//!   key-frame sequences whatever they show; dividing raises brute-force
//!   mAP by .075–.141 on the three data sets measured.
//! * **Which frames**: the key-frames of the level (default, as the paper),
//!   or all frames ([`Frames::All`]).
//!
//! ## Speed
//!
//! The frame distances are computed in tiles of up to 8 frames of one
//! motion against every frame of the other, on the best [`kernel::Path`]
//! the CPU has — AVX-512, AVX2+FMA, NEON or scalar, chosen once at run time
//! — and every path gives the same bits (each lane sums the dimensions in
//! the same order with fused multiply-adds; tested path against path).
//! The dynamic programmes run in f64 (elastic rows vectorised, DTW's rows
//! eight at a time, skewed), nothing is allocated per pair, and early
//! abandoning is exact. On a 2-core Intel Xeon with AVX-512 (a shared
//! machine, per CPU-second, median pass) the elastic match runs at
//! 2.4e8–3.3e8 frame pairs per second on the 97-dimension full-body
//! features, 10.6–13.2× dtaidistance's C DTW, and DTW at 2.8e8–3.5e8,
//! 12.2–14.5×; the figures for every feature shape, the
//! bound each CPU family puts on them and how they were measured are in
//! `docs/elastic.md` (`scripts/bench.sh` prints them anew).
//!
//! ```
//! use elastic::{distance, MatchParams, Metric, Seq};
//! let walk = Seq::from_rows(&[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]);
//! let slow = Seq::from_rows(&[[0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [1.5, 0.0], [2.0, 0.0]]);
//! let p = MatchParams::default();
//! let d = distance(&walk, &slow, &p);
//! assert_eq!(d, distance(&slow, &walk, &p));
//! assert_eq!(distance(&walk, &walk, &p), 0.0);
//! // The default divides each half of Eq. 6 by its length; the paper's
//! // sum is one option away.
//! let paper = MatchParams { normalise: false, ..MatchParams::default() };
//! assert!(distance(&walk, &slow, &paper) > d);
//! let dtw = MatchParams { metric: Metric::Dtw, ..MatchParams::default() };
//! assert!((distance(&walk, &slow, &dtw) - 0.5f64.sqrt()).abs() < 1e-6);
//! ```
//!
//! ## Cargo features
//!
//! `cli` (default) builds the `elastic` binary: its argument parsing (clap) and
//! its progress bars (indicatif, through motion-model's `cli`). A library
//! user leaves it out, `elastic = { …, default-features = false }`, and
//! compiles neither: `cargo tree -p elastic --no-default-features -e normal`
//! lists no clap and no indicatif.

mod baselines;
pub mod cli;
mod dtw;
mod elastic;
pub mod kernel;
pub mod load;
mod seq;
pub mod shard;

pub use baselines::nn_reference;
pub use dtw::dtw_reference;
pub use elastic::elastic_match;
pub use seq::{prepare, Seq};

use motion_model::progress::Progress;
use motion_model::{ExitCode, FamilySel, LevelSel, LevelWeights, EXIT_BAD_INPUT};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// The default ρ of [`Threshold::Relative`] (see the crate docs for how it
/// was chosen).
pub const DEFAULT_RHO: f64 = 1.0;

/// Whether [`MatchParams::default`] divides each half of Eq. 6 (and of NN)
/// by its length: yes, because `retrieve eval` finds it better on every
/// data set measured (see the crate docs); `false` is the paper's sum.
pub const DEFAULT_NORMALISE: bool = true;

/// Which distance between two frame sequences.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Metric {
    /// The elastic match of §4.3 (Eqs. 6–8).
    Elastic,
    /// Nearest centre (§6.2): distance of the key-frame centroids.
    Nc,
    /// Nearest neighbour (§6.2): summed nearest key-frame distances, symmetrised.
    Nn,
    /// Plain DTW as dtaidistance's `dtw_ndim.distance`.
    Dtw,
}

impl Metric {
    pub const ALL: [Metric; 4] = [Metric::Elastic, Metric::Nc, Metric::Nn, Metric::Dtw];
    pub fn name(self) -> &'static str {
        match self {
            Metric::Elastic => "elastic",
            Metric::Nc => "nc",
            Metric::Nn => "nn",
            Metric::Dtw => "dtw",
        }
    }
}

impl fmt::Display for Metric {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Metric {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Metric::ALL
            .into_iter()
            .find(|m| m.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| format!("unknown metric '{}' (expected elastic, nc, nn or dtw)", motion_model::clipped(s)))
    }
}

/// The boundary threshold of §4.3 that places b and e.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Threshold {
    /// The paper's form: a frame distance, in the units of the features.
    Absolute(f64),
    /// `min + ρ·(mean − min)` of each boundary row of frame distances.
    Relative(f64),
}

/// Which frames of a motion are matched.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Frames {
    /// The key-frames of the level (or of the body), as in the paper.
    Keyframes,
    /// Every frame.
    All,
}

/// Everything a distance depends on besides the two motions. Stored beside
/// every matrix (`<csv>.params.json`) so a query is matched exactly as the
/// library was.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MatchParams {
    pub metric: Metric,
    /// Level weights of the full-body frame distance (Eq. 7); unused on a
    /// single level.
    pub weights: LevelWeights,
    /// Boundary threshold (elastic only).
    pub threshold: Threshold,
    /// Divide each half of Eq. 6 (and of NN) by its number of frames:
    /// `½(D_L/N + D_R/M)`. On by default (measured, see the crate docs);
    /// `false` is the paper's Eq. 6 as written, `½(D_L + D_R)`.
    pub normalise: bool,
    pub frames: Frames,
    /// The feature families compared, with weights (empty: every family
    /// the motions hold, weight 1). A motion lacking one is an error.
    #[serde(default, skip_serializing_if = "FamilySel::is_all")]
    pub families: FamilySel,
}

impl Default for MatchParams {
    /// Elastic match, default level weights (1, 0.8, 0.6, 0.4, 0.2),
    /// relative threshold ρ = [`DEFAULT_RHO`], per-length normalisation
    /// ([`DEFAULT_NORMALISE`]; `normalise: false` is the paper's sum),
    /// key-frames.
    fn default() -> Self {
        MatchParams {
            metric: Metric::Elastic,
            weights: LevelWeights::default(),
            threshold: Threshold::Relative(DEFAULT_RHO),
            normalise: DEFAULT_NORMALISE,
            frames: Frames::Keyframes,
            families: FamilySel::default(),
        }
    }
}

impl MatchParams {
    /// Checks the numbers a user can get wrong.
    pub fn validate(&self) -> Result<(), String> {
        match self.threshold {
            Threshold::Absolute(t) if !(t.is_finite() && t >= 0.0) => {
                return Err(format!("absolute threshold must be a finite number ≥ 0, got {t}"))
            }
            Threshold::Relative(r) if !(r.is_finite() && r >= 0.0) => {
                return Err(format!("relative threshold must be a finite number ≥ 0, got {r}"))
            }
            _ => {}
        }
        self.weights.check()?;
        self.families.check()
    }
}

/// The largest level (and family) weight [`MatchParams::validate`] accepts.
pub use motion_model::MAX_WEIGHT;

/// The distance of `a` and `b` under `params.metric`.
///
/// # Panics
/// If the sequences differ in dimension (they come from different levels).
pub fn distance(a: &Seq, b: &Seq, params: &MatchParams) -> f64 {
    distance_bounded(a, b, params, f64::INFINITY).expect("an unbounded distance is never abandoned")
}

/// [`distance`] with exact early abandoning: `None` only when the distance
/// is above `bound`; otherwise `Some` of exactly [`distance`]'s value.
pub fn distance_bounded(a: &Seq, b: &Seq, params: &MatchParams, bound: f64) -> Option<f64> {
    distance_bounded_on(kernel::Path::best(), a, b, params, bound)
}

/// [`distance_bounded`] on a given kernel path, for tests and benchmarks:
/// every path gives the same bits.
///
/// # Panics
/// If the CPU cannot run `path`, or the sequences differ in dimension.
pub fn distance_bounded_on(path: kernel::Path, a: &Seq, b: &Seq, params: &MatchParams, bound: f64) -> Option<f64> {
    assert_eq!(a.dim(), b.dim(), "sequences of different feature dimensions");
    // A NaN distance (from input validation refuses) is not above any
    // bound, so it comes back rather than as "abandoned".
    let within = |d: f64| (d <= bound || d.is_nan()).then_some(d);
    // The abandoning tests inside the matches are lower bounds; the final
    // comparison makes `None` exactly "above the bound".
    match params.metric {
        Metric::Elastic => elastic::elastic_on(path, a, b, params.threshold, params.normalise, bound).and_then(within),
        Metric::Dtw => dtw::dtw_on(path, a, b, bound).and_then(within),
        Metric::Nc => within(baselines::nc(a, b)),
        Metric::Nn => within(baselines::nn_on(path, a, b, params.normalise)),
    }
}

/// A library prepared for matching one query against many members at
/// once (a row of the matrix): for the elastic match, consecutive short
/// members are packed into one stream of tile columns (up to 128 frames),
/// so the query's tiles run across them together and no member wastes the
/// lanes of its last register on padding. Every distance has the same bits
/// as [`distance`]; other metrics, members too long to share a stream,
/// and queries whose tables against a stream would not fit the L1 cache
/// (more than about 32 frames) are matched pair by pair. Built once per
/// library (it copies the packed members' frames), never per pair.
pub struct Batch<'a> {
    seqs: &'a [Seq],
    params: MatchParams,
    groups: Vec<elastic::Group>,
}

impl<'a> Batch<'a> {
    /// `seqs` prepared for matching under `params`.
    pub fn new(seqs: &'a [Seq], params: &MatchParams) -> Batch<'a> {
        let groups = if params.metric == Metric::Elastic { elastic::groups(seqs) } else { Vec::new() };
        Batch { seqs, params: params.clone(), groups }
    }

    /// `out[j]` = [`distance`] of `query` and member j for every j outside
    /// `skip` (those are left as they are), on the best kernel path.
    ///
    /// # Panics
    /// If `out` is not one per member, or the dimensions differ.
    pub fn row(&self, query: &Seq, skip: std::ops::Range<usize>, out: &mut [f64]) {
        self.row_on(kernel::Path::best(), query, skip, out)
    }

    /// [`Batch::row`] on a given kernel path (every path gives the same bits).
    ///
    /// # Panics
    /// As [`Batch::row`], and if the CPU cannot run `path`.
    pub fn row_on(&self, path: kernel::Path, query: &Seq, skip: std::ops::Range<usize>, out: &mut [f64]) {
        assert_eq!(out.len(), self.seqs.len(), "one distance per member");
        let p = &self.params;
        let pairwise = |js: std::ops::Range<usize>, out: &mut [f64]| {
            for j in js.filter(|j| !skip.contains(j)) {
                out[j] = distance_bounded_on(path, query, &self.seqs[j], p, f64::INFINITY)
                    .expect("an unbounded distance is never abandoned");
            }
        };
        if self.groups.is_empty() {
            return pairwise(0..self.seqs.len(), out);
        }
        for g in &self.groups {
            let r = g.range();
            // A group the skipped members cut is matched pair by pair: the
            // stream is computed whole or not at all.
            if g.packed_for(query.len()) && (r.end <= skip.start || r.start >= skip.end) {
                elastic::group_on(path, query, g, p.threshold, p.normalise, &mut out[r]);
            } else {
                pairwise(r, out);
            }
        }
    }
}

/// Rows `rows` of the distance matrix of `seqs`, row-major
/// (`rows.len() × seqs.len()`), in parallel. Pairs with both ends inside
/// `rows` are computed once and mirrored; every distance is symmetric bit
/// for bit, so a block of rows equals the same rows of the full matrix and
/// the result is the same for any thread count. `progress` advances by one
/// per row (a [`motion_model::progress::Bar`], or the caller's own counter).
pub fn matrix(
    seqs: &[Seq],
    rows: std::ops::Range<usize>,
    params: &MatchParams,
    progress: Option<&dyn Progress>,
) -> Vec<f64> {
    let n = seqs.len();
    assert!(rows.end <= n, "rows beyond the library");
    let r0 = rows.start;
    let mut out = vec![0.0f64; rows.len() * n];
    if n == 0 {
        return out;
    }
    let batch = Batch::new(seqs, params);
    out.par_chunks_mut(n).enumerate().for_each(|(bi, row)| {
        let i = r0 + bi;
        // The lower triangle of the block is mirrored below.
        batch.row(&seqs[i], r0..i, row);
        if let Some(p) = progress {
            p.inc(1);
        }
    });
    for i in rows.clone() {
        for j in r0..i {
            out[(i - r0) * n + j] = out[(j - r0) * n + i];
        }
    }
    out
}

/// One query against a library, in parallel: the query's row.
pub fn query_row(query: &Seq, library: &[Seq], params: &MatchParams) -> Vec<f64> {
    library.par_iter().map(|s| distance(query, s, params)).collect()
}

/// The `k` nearest members of `library` to `query`, nearest first, ties by
/// index, with exact early abandoning against the k-th best so far: the
/// same list as sorting every [`distance`]. `skip` leaves one member out
/// (leave-one-out). Sequential, so that it can run inside a parallel loop
/// over queries.
pub fn rank(query: &Seq, library: &[Seq], params: &MatchParams, k: usize, skip: Option<usize>) -> Vec<(usize, f64)> {
    let mut best: Vec<(usize, f64)> = Vec::with_capacity(k + 1);
    if k == 0 {
        return best;
    }
    for (j, s) in library.iter().enumerate() {
        if Some(j) == skip {
            continue;
        }
        let bound = if best.len() == k { best[k - 1].1 } else { f64::INFINITY };
        if let Some(d) = distance_bounded(query, s, params, bound) {
            let pos = best.partition_point(|&(bj, bd)| bd < d || (bd == d && bj < j));
            if pos < k {
                best.insert(pos, (j, d));
                best.truncate(k);
            }
        }
    }
    best
}

/// Errors of the library and the binary. Each names the file (and line)
/// it concerns.
#[derive(Debug, thiserror::Error)]
pub enum ElasticError {
    #[error(transparent)]
    File(#[from] motion_model::Error),
    /// Inputs that disagree with each other or bad usage (exit 2).
    #[error("{0}")]
    Input(String),
}

impl ExitCode for ElasticError {
    fn exit_code(&self) -> u8 {
        match self {
            ElasticError::File(e) => e.exit_code(),
            ElasticError::Input(_) => EXIT_BAD_INPUT,
        }
    }
}

/// What `elastic matrix` writes beside its CSV: the level and the resolved
/// parameters, copied into index.json by indextree, and the checksum of the
/// CSV's bytes, so that a sidecar is never taken for a matrix it does not
/// describe (a run killed between the two writes; see [`cli::write_matrix`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sidecar {
    /// 2 since the checksum (docs/formats.md); a sidecar without the field
    /// is version 1.
    #[serde(default = "version_1")]
    pub format_version: u32,
    pub level: LevelSel,
    #[serde(flatten)]
    pub params: MatchParams,
    /// FNV-1a 64 of the matrix file ([`motion_model::matrix::Checksum`]);
    /// absent in version 1 and for a matrix written to stdout.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub matrix_fnv1a64: Option<String>,
}

/// The sidecar version this crate writes.
pub const SIDECAR_VERSION: u32 = 2;

fn version_1() -> u32 {
    1
}

impl Sidecar {
    /// The sidecar of a matrix not yet written (its checksum comes with it).
    pub fn new(level: LevelSel, params: MatchParams) -> Sidecar {
        Sidecar { format_version: SIDECAR_VERSION, level, params, matrix_fnv1a64: None }
    }

    /// Same level and parameters (the checksums of two shards differ).
    pub fn same_match(&self, other: &Sidecar) -> bool {
        self.level == other.level && self.params == other.params
    }
}

/// `dist.csv` → `dist.csv.params.json`.
pub fn sidecar_path(csv: &Path) -> PathBuf {
    let mut s = csv.as_os_str().to_owned();
    s.push(".params.json");
    PathBuf::from(s)
}

/// Reads the sidecar of a matrix, checked against the matrix file when it
/// carries a checksum; `None` when there is none.
pub fn read_sidecar(csv: &Path) -> Result<Option<Sidecar>, ElasticError> {
    let p = sidecar_path(csv);
    if !p.exists() {
        return Ok(None);
    }
    let s = read_sidecar_file(&p)?;
    if let Some(want) = &s.matrix_fnv1a64 {
        motion_model::matrix::verify_checksum(csv, want, &p)?;
    }
    Ok(Some(s))
}

/// Reads and checks a `.params.json` file itself (its parameters; the
/// matrix beside it is not looked at).
pub fn read_sidecar_file(path: &Path) -> Result<Sidecar, ElasticError> {
    let s: Sidecar = motion_model::io::read_json(path)?;
    if s.format_version > SIDECAR_VERSION {
        return Err(ElasticError::Input(format!(
            "{}: format_version {} is newer than this elastic reads ({SIDECAR_VERSION})",
            path.display(),
            s.format_version
        )));
    }
    s.params.validate().map_err(|m| ElasticError::Input(format!("{}: {m}", path.display())))?;
    Ok(s)
}

/// The parameters a matrix was computed with, from its sidecar; `None` when
/// there is none.
pub fn read_params_sidecar(csv: &Path) -> Result<Option<MatchParams>, ElasticError> {
    Ok(read_sidecar(csv)?.map(|s| s.params))
}

/// Writes the sidecar of `csv` atomically (nothing for stdout).
pub fn write_sidecar(csv: &Path, sidecar: &Sidecar) -> Result<(), ElasticError> {
    if motion_model::io::is_stdio(csv) {
        return Ok(());
    }
    Ok(motion_model::io::write_json(&sidecar_path(csv), sidecar)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use motion_model::rng::SplitMix64;

    fn random_seqs(seed: u64, count: usize, dim: usize) -> Vec<Seq> {
        let mut rng = SplitMix64::new(seed);
        (0..count)
            .map(|_| {
                let len = 1 + rng.below(30);
                let rows: Vec<Vec<f64>> = (0..len).map(|_| (0..dim).map(|_| rng.normal()).collect()).collect();
                Seq::from_rows(&rows)
            })
            .collect()
    }

    #[test]
    fn nan_features_give_no_finite_distance_and_no_panic() {
        let a = Seq::from_rows(&[vec![f64::NAN, 0.0], vec![f64::NAN, 1.0]]);
        let b = Seq::from_rows(&[vec![0.0, 0.0], vec![1.0, 1.0], vec![2.0, 0.0]]);
        for metric in Metric::ALL {
            let p = MatchParams { metric, ..MatchParams::default() };
            assert!(!distance(&a, &b, &p).is_finite(), "{metric}");
            let members = [b.clone(), a.clone()];
            let batch = Batch::new(&members, &p);
            let mut out = [0.0; 2];
            batch.row(&a, 0..0, &mut out);
            assert!(out.iter().all(|d| !d.is_finite()), "{metric}: {out:?}");
        }
    }

    #[test]
    fn params_serde_names_and_round_trip() {
        let p = MatchParams::default();
        let v = serde_json::to_value(&p).unwrap();
        assert_eq!(v["metric"], "elastic");
        assert_eq!(v["threshold"]["relative"], DEFAULT_RHO);
        assert_eq!(v["frames"], "keyframes");
        let s = Sidecar::new(LevelSel::Body, MatchParams { metric: Metric::Dtw, ..p });
        let js = serde_json::to_string(&s).unwrap();
        assert!(js.contains(r#""level":"body""#) && js.contains(r#""metric":"dtw""#), "{js}");
        assert_eq!(serde_json::from_str::<Sidecar>(&js).unwrap(), s);
        // indextree copies the sidecar verbatim and retrieve reads it as
        // MatchParams: the extra "level" must be ignored.
        assert_eq!(serde_json::from_str::<MatchParams>(&js).unwrap(), s.params);
        for m in Metric::ALL {
            assert_eq!(m.name().parse::<Metric>().unwrap(), m);
            assert_eq!(serde_json::to_value(m).unwrap(), m.name());
        }
        assert!("euclid".parse::<Metric>().is_err());
        assert!(MatchParams { threshold: Threshold::Relative(-1.0), ..MatchParams::default() }.validate().is_err());
        let huge = LevelWeights([1e30, 1.0, 1.0, 1.0, 1.0]);
        assert!(MatchParams { weights: huge, ..MatchParams::default() }.validate().is_err());
        // Family weights scale the features as level weights do: bounded alike.
        for w in [-1.0, 1e155] {
            let families = motion_model::FamilySel(vec![("position".into(), w)]);
            let e = MatchParams { families, ..MatchParams::default() }.validate().unwrap_err();
            assert!(e.contains("'position'"), "{e}");
        }
        // A version-1 sidecar (no format_version, no checksum) still reads.
        let v1: Sidecar = serde_json::from_str(r#"{"level":"L1","metric":"nc","weights":[1,1,1,1,1],"threshold":{"relative":1.0},"normalise":true,"frames":"keyframes"}"#).unwrap();
        assert_eq!((v1.format_version, v1.matrix_fnv1a64), (1, None));
    }

    #[test]
    fn every_metric_is_a_semimetric_and_the_fast_paths_equal_the_references() {
        let seqs = random_seqs(11, 12, 9);
        for metric in Metric::ALL {
            for normalise in [false, true] {
                let p = MatchParams { metric, normalise, ..MatchParams::default() };
                for a in &seqs {
                    assert_eq!(distance(a, a, &p), 0.0, "{metric}");
                    for b in &seqs {
                        let d = distance(a, b, &p);
                        assert!(d >= 0.0 && d.is_finite());
                        assert_eq!(d.to_bits(), distance(b, a, &p).to_bits(), "{metric} not symmetric");
                        let r = match metric {
                            Metric::Elastic => elastic_match(a, b, p.threshold, normalise),
                            Metric::Dtw => dtw_reference(a, b),
                            Metric::Nn => nn_reference(a, b, normalise),
                            Metric::Nc => d,
                        };
                        assert!((d - r).abs() <= 1e-5 * r.max(1e-9), "{metric}: fast {d} vs reference {r}");
                    }
                }
            }
        }
    }

    #[test]
    fn the_default_is_the_normalised_form_and_the_paper_sum_is_one_field_away() {
        // a = 0,1,2,3 ; b = 0,2,3 ; absolute threshold 0.5 (elastic.rs works
        // the paths by hand): D_L = 1 over 4 frames, D_R = 0 over 3 frames.
        let a = Seq::from_rows(&[[0.0], [1.0], [2.0], [3.0]]);
        let b = Seq::from_rows(&[[0.0], [2.0], [3.0]]);
        let d = MatchParams { threshold: Threshold::Absolute(0.5), ..MatchParams::default() };
        assert!(d.normalise && DEFAULT_NORMALISE);
        assert_eq!(distance(&a, &b, &d), 0.5 * (1.0 / 4.0 + 0.0 / 3.0));
        let paper = MatchParams { normalise: false, ..d.clone() };
        assert_eq!(distance(&a, &b, &paper), 0.5 * (1.0 + 0.0));
        // NN follows the same flag: a→b nearest distances 0,1,0,0 (sum 1),
        // b→a 0,0,0 (sum 0).
        let nn = MatchParams { metric: Metric::Nn, ..d };
        assert_eq!(distance(&a, &b, &nn), 0.5 * (1.0 / 4.0));
        assert_eq!(distance(&a, &b, &MatchParams { normalise: false, ..nn }), 0.5);
        // The sidecar spells the setting out, so an old matrix keeps its meaning.
        let v = serde_json::to_value(MatchParams::default()).unwrap();
        assert_eq!(v["normalise"], true);
    }

    #[test]
    fn bounded_is_exact() {
        let seqs = random_seqs(5, 10, 20);
        for (metric, normalise) in Metric::ALL.into_iter().flat_map(|m| [(m, false), (m, true)]) {
            let p = MatchParams { metric, normalise, ..MatchParams::default() };
            for a in &seqs {
                for b in &seqs {
                    let d = distance(a, b, &p);
                    assert_eq!(distance_bounded(a, b, &p, d), Some(d));
                    assert_eq!(distance_bounded(a, b, &p, f64::INFINITY), Some(d));
                    if d > 0.0 {
                        let below = d * (1.0 - 1e-12);
                        assert_eq!(distance_bounded(a, b, &p, below), None, "{metric}");
                        assert_eq!(distance_bounded(a, b, &p, d * 0.5), None, "{metric}");
                    }
                }
            }
        }
    }

    #[test]
    fn matrix_blocks_equal_the_full_matrix_and_rank_equals_sorting() {
        let seqs = random_seqs(9, 17, 6);
        let p = MatchParams::default();
        let n = seqs.len();
        let full = matrix(&seqs, 0..n, &p, None);
        for i in 0..n {
            for j in 0..n {
                assert_eq!(full[i * n + j].to_bits(), distance(&seqs[i], &seqs[j], &p).to_bits());
            }
        }
        let mut blocks = matrix(&seqs, 0..5, &p, None);
        blocks.extend(matrix(&seqs, 5..6, &p, None));
        blocks.extend(matrix(&seqs, 6..n, &p, None));
        assert_eq!(blocks, full);
        assert_eq!(query_row(&seqs[3], &seqs, &p), full[3 * n..4 * n].to_vec());
        for q in 0..n {
            let mut all: Vec<(usize, f64)> = (0..n).filter(|&j| j != q).map(|j| (j, full[q * n + j])).collect();
            all.sort_by(|x, y| x.1.total_cmp(&y.1).then(x.0.cmp(&y.0)));
            for k in [1, 3, n] {
                let want: Vec<_> = all.iter().copied().take(k).collect();
                assert_eq!(rank(&seqs[q], &seqs, &p, k, Some(q)), want);
            }
        }
    }
}
