//! Query by example through the motion index tree (Liu et al., CVIU 2003,
//! §5), its evaluation (§6, Fig. 7) and its pictures (Fig. 4, Fig. 8).
//!
//! # Retrieval (§5)
//!
//! A [`Library`] is an `index.json` (crate `indextree`) with the
//! `motions.jsonl` and `keyframes.jsonl` it was built from. Each motion's
//! key-frame sequence for each level L1…L5 and for the full body is
//! prepared with the match parameters recorded in the index
//! ([`elastic::prepare`]), so a query costs only distances:
//! [`Library::load`] reads and prepares every motion, in parallel (what
//! `eval` needs), while [`Library::open`] (`query`, `render`) reads a
//! motion only when a search first measures it, at the line the index
//! records (format 6). At 10 000 synthetic clips (a 2.1 GB motions.jsonl)
//! a one-shot query takes 0.13 s and 26 MB instead of 7.9 s and 0.80 GB,
//! with the same answer (docs/index-tree.md).
//!
//! A query motion is key-framed exactly as the library was: with the
//! `keyframe_params` the index records ([`keyframe::extract`]; a per-motion
//! threshold is resolved on the query itself, as it was on every library
//! motion; a library-wide one uses the recorded resolved thresholds). Its
//! features must have the library's dimensions (else exit 2, naming the
//! query). A library file given as a query finds itself at distance 0
//! (tested on HDM05). Then [`query()`]:
//!
//! 1. **Classification down the tree** (§5 steps 1–3): at each inner node,
//!    the query's sequence of that node's level is matched (elastic match,
//!    §4.3) against the node's sample set, and the k nearest samples vote
//!    for the child they come from (`g_i = k_i`, the child with most votes
//!    wins). This is [`indextree::IndexTree::descend`]; its tie rule is the
//!    indextree crate's (documented there: fewer summed voter distances,
//!    then the nearer sample, then the earlier child). `--beam B` keeps the
//!    B best nodes of each round (scored by the product of their vote
//!    shares along the path) instead of one, so up to B leaves are reached
//!    and ranked (B = 1 is the paper; B ≥ the number of nodes reaches every
//!    leaf and equals brute force, tested).
//! 2. **Ranking the leaf** (§5 step 3, "select appropriate motions according
//!    to the similarity"): every motion of the reached leaves is ranked by
//!    full-body elastic distance (Eq. 6–8 on the body rows, Eq. 7 weights).
//!    Only the best K matter, so each distance is computed with exact early
//!    abandoning against the current K-th best
//!    ([`elastic::distance_bounded`]); the result is identical to sorting
//!    all exact distances ([`query::rank`]).
//! 3. **Top-up** (our choice; the paper returns the leaf, whatever its
//!    size): when the reached leaves hold fewer than K motions, whole
//!    further leaves are added in the descent's order of preference
//!    (`Descent::leaves`, best first: the next-best branches) until there
//!    are at least K candidates, and all candidates are ranked together. So
//!    a user always gets K results (fewer only if the library has fewer).
//! 4. **Order**: by distance, then by id, so results are deterministic.
//!
//! Steps 1–4 with `beam: 1, pool: 0` (any pool ≤ K) are the paper's
//! descent on a paper tree (`indextree build --paper`); that is
//! [`QueryOptions::default`], and `retrieve … --beam 1 --pool 0` on the
//! command line.
//!
//! # The bounded tree (indextree's default)
//!
//! An index built without `--paper` is searched by
//! [`indextree::IndexTree::search`] instead: best-first over the nodes by
//! the full-body distance to their samples until max(K, `pool`) motions
//! are measured, then the stored neighbour lists expanded until the best
//! `ef` candidates ([`DEFAULT_EF`], `--ef`) are; the answer is the best K
//! of everything measured, by (distance, id). Distances that cannot enter
//! the best max(K, ef) abandon early (exact: the answer is unchanged).
//! `beam` and `k` do not apply. An index that records
//! `settings.brute_force` (a library smaller than indextree's
//! `brute_below`) is ranked by brute force, and `metrics.json` says so
//! (`settings.search`). The curve behind the defaults and the scaling study
//! are in docs/index-tree.md: on 3 000 synthetic clips, 82 distances per
//! query instead of 2 999 at 0.976 top-10 overlap with brute force.
//!
//! Paging on through a bounded tree's answer (`rank_all`, what `eval`
//! scores) lists the answer for K, then what the search for 2K adds, then
//! 4K, …, each page's new motions by distance, until K covers the library.
//!
//! # Density scaling (our addition; `indextree build --density`)
//!
//! An index with density radii (`IndexTree::density`, the default for a
//! bounded tree) is ranked by each motion's body distance divided by its
//! divisor ([`indextree::IndexTree::divisor`]: its radius to the power ¼,
//! the query left out of it), by brute force and by the tree alike; the
//! bound handed to an abandoning match is scaled back, so abandoning stays
//! exact. Hits' `distance` is that quotient. A paper tree has no radii.
//!
//! # Diffusion re-ranking (our addition; `indextree build --diffusion`)
//!
//! An index with a diffusion graph (`IndexTree::diffusion`, the default for
//! a bounded tree) grows the answer's first 10 motions (its seeds) along
//! the library's nearest-neighbour graph into a head of 40 (`--shortlist
//! R`) and re-orders that head by diffusion over the graph
//! ([`indextree::diffusion`]), the query left out of it; then the best K
//! are kept, a head motion the search did not measure measured if kept.
//! Brute force and the tree alike; hits keep their distance, which is then
//! no longer monotone down the list. Measured in docs/retrieval.md
//! (bandai-namco-1 brute-force mAP 0.783 → 0.806, tree 0.775 → 0.797;
//! hdm05-train 0.986 → 0.998).
//!
//! # Candidate pool (our addition, `--pool P`)
//!
//! The paper ranks only the reached leaf. Its leaves are small (2–8 motions
//! on the synthetic library, 2–5 on the real ones: `min_leaf` 10 stops the
//! splitting early, and the NN clustering cuts finer), so a class split
//! over several leaves is mostly found by the top-up and paging, not by
//! distance. `pool: P` tops the reached leaves up, by the same rule as
//! step 3, to at least max(K, P) candidates and ranks them all by body
//! distance (still keeping the best K with early abandoning). `P ≤ K` is
//! the paper's behaviour, `P ≥ N` is brute force (both unit-tested).
//! `retrieve query`, `eval` and `render` default to [`DEFAULT_POOL`] = 40
//! (30, 3 × the default K, chosen on the paper tree, until the bounded
//! tree needed more; see its docs); `metrics.json` records it as
//! `settings.pool`.
//!
//! Pool 30 was the smallest tried that kept the paper tree within 0.05 mAP
//! of brute force on the default synthetic library and on five other seeds,
//! and it raised P@10 on both real sets at 107 (bandai-namco-1) and 154
//! (hdm05-train) distances per query against brute force's 173 and 188; a
//! wider beam barely changed anything. The table, per data set and setting,
//! and the leaf order tried and rejected: docs/retrieve.md.
//!
//! `brute` ranks the whole library with the same code (steps 2 and 4).
//! `exclude` removes one library motion from both the votes and the
//! candidates: a query by a library id (`--id`) is leave-one-out.
//!
//! The k of the vote defaults to the index's own `settings.k`.
//!
//! # Evaluation
//!
//! See [`eval`]: leave-one-out mAP, P@10, 1-NN accuracy, 11-point
//! interpolated precision–recall, time and distance evaluations per query,
//! for the tree and brute force, other metrics from their distance matrices,
//! and the ACE-vs-CE key-frame counts of §6.1. The tree is scored on the
//! list a user paging through its answer would see (its candidates, then
//! the other leaves in the descent's order); `map_returned` is the strict
//! figure on the candidates alone.
//!
//! # Example
//!
//! ```
//! use retrieve::query::{rank_leaves, LeafRef, QueryOptions};
//! // Two leaves; the descent reached the first, which holds only one motion
//! // besides the (excluded) query, so the second tops it up to K = 2.
//! let ids: Vec<String> = ["a", "b", "c", "d"].iter().map(|s| s.to_string()).collect();
//! let (l0, l1) = (vec![0, 1], vec![2, 3]);
//! let leaves = [LeafRef { path: "0", members: &l0 }, LeafRef { path: "1", members: &l1 }];
//! let dist = [0.0, 0.5, 0.2, 0.9];
//! let opts = QueryOptions { top: 2, exclude: Some(0), ..Default::default() };
//! let r = rank_leaves(&leaves, 1, &opts, &ids, &mut |m, _bound| Some(dist[m]));
//! assert_eq!(r.order, vec![(2, 0.2), (1, 0.5)]);
//! ```
//!
//! # Cargo features
//!
//! `cli` (default) builds the `retrieve` binary: its argument parsing (clap) and
//! its progress bars (indicatif, through motion-model's `cli`). A library
//! user leaves it out, `retrieve = { …, default-features = false }`, and
//! compiles neither: `cargo tree -p retrieve --no-default-features -e normal`
//! lists no clap and no indicatif.

pub mod cli;
pub mod eval;
pub mod find;
mod members;
pub mod plot;
pub mod query;
pub mod render;

pub use members::Member;
pub use query::{Hit, QueryOptions, QueryResult, DEFAULT_EF, DEFAULT_POOL};

use members::{Members, OnDemand};

use elastic::{MatchParams, Seq};
use indextree::IndexTree;
use keyframe::KeyframeParams;
use motion_model::{ExitCode, FeatureSpec, KeyframeRecord, Level, LevelSel, Motion, EXIT_BAD_INPUT};
use rayon::prelude::*;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Why retrieval failed. Each message names the file (and line) at fault.
#[derive(Debug, thiserror::Error)]
pub enum RetrieveError {
    #[error(transparent)]
    File(#[from] motion_model::Error),
    /// An error of another stage (parse, key-frames, index), with its exit
    /// code.
    #[error("{msg}")]
    Stage { msg: String, code: u8 },
    /// Input that is well-formed but does not fit (unknown id, a motion the
    /// index does not list, a query with other feature dimensions).
    #[error("{0}")]
    Input(String),
}

impl ExitCode for RetrieveError {
    fn exit_code(&self) -> u8 {
        match self {
            RetrieveError::File(e) => e.exit_code(),
            RetrieveError::Stage { code, .. } => *code,
            RetrieveError::Input(_) => EXIT_BAD_INPUT,
        }
    }
}

impl From<mocap_parse::ParseError> for RetrieveError {
    fn from(e: mocap_parse::ParseError) -> Self {
        RetrieveError::Stage { code: e.exit_code(), msg: e.to_string() }
    }
}

pub type Result<T, E = RetrieveError> = std::result::Result<T, E>;

/// Position of a level selection in per-motion arrays: L1…L5, then body.
fn sel_index(sel: LevelSel) -> usize {
    match sel {
        LevelSel::Level(l) => l.index(),
        LevelSel::Body => 5,
    }
}

/// The sequences of `m` for L1…L5 and the body, each level seeing the
/// families its match parameters name (one selection per distinct set).
fn prepare_seqs(m: &Motion, k: &KeyframeRecord, params: &[MatchParams]) -> std::result::Result<QuerySeqs, String> {
    let mut views: Vec<(&motion_model::FamilySel, Motion)> = Vec::new();
    let mut seqs = Vec::with_capacity(LevelSel::ALL.len());
    for sel in LevelSel::ALL {
        let p = &params[sel_index(sel)];
        let view = match views.iter().position(|(f, _)| *f == &p.families) {
            Some(i) => i,
            None => {
                views.push((&p.families, motion_model::family::select(m, &p.families)?));
                views.len() - 1
            }
        };
        seqs.push(elastic::prepare(&views[view].1, k, sel, p));
    }
    Ok(QuerySeqs { seqs })
}

/// `m`'s sequences ([`prepare_seqs`]) with `m` kept as its description,
/// its features dropped: what a library compares is in the sequences. A
/// failure names the index, whose match parameters the sequences follow.
pub(crate) fn described(
    mut m: Motion,
    k: &KeyframeRecord,
    params: &[MatchParams],
    index: &Path,
) -> std::result::Result<(Motion, QuerySeqs), String> {
    let seqs = prepare_seqs(&m, k, params).map_err(|e| format!("{}: {e}", index.display()))?;
    m.features.clear();
    Ok((m, seqs))
}

/// The library's members in the order of the index's `ids`; an id missing
/// from either file is refused, naming that file.
fn in_index_order(
    ids: &[String],
    prepared: Prepared,
    keyframes: Vec<KeyframeRecord>,
    mpath: &Path,
    kpath: &Path,
) -> Result<Vec<Member>> {
    let mut m_by_id: HashMap<String, (Motion, QuerySeqs)> =
        prepared.members.into_iter().map(|(m, q)| (m.id.clone(), (m, q))).collect();
    let mut k_by_id: HashMap<String, KeyframeRecord> = keyframes.into_iter().map(|k| (k.id.clone(), k)).collect();
    let mut members = Vec::with_capacity(ids.len());
    for id in ids {
        let missing = |path: &Path| {
            let id = motion_model::clipped(id);
            RetrieveError::Input(format!("{}: the index lists '{id}', which is not in this file", path.display()))
        };
        if !prepared.read.contains(id) {
            return Err(missing(mpath));
        }
        let keyframes = k_by_id.remove(id).ok_or_else(|| missing(kpath))?;
        let (motion, seqs) = m_by_id.remove(id).expect("a member read with its key-frames is prepared");
        members.push(Member { motion, keyframes, seqs });
    }
    Ok(members)
}

/// A bad `settings.<what>` of the index, naming it.
fn bad_setting(index_path: &Path, what: &str, e: String) -> RetrieveError {
    RetrieveError::Input(format!("{}: settings.{what}: {e}", index_path.display()))
}

/// How queries are key-framed: the index's `keyframe_params`, else those
/// the key-frame records carry.
fn settings_keyframe_params(
    settings: &indextree::Settings,
    first: Option<&KeyframeRecord>,
    index_path: &Path,
) -> Result<KeyframeParams> {
    let bad = |e: String| bad_setting(index_path, "keyframe_params", e);
    let keyframe_params: KeyframeParams = if settings.keyframe_params.is_null() {
        // Records carry the parameters that produced them: a library-
        // scope threshold is the same in all, so any record's will do.
        match first {
            Some(k) if !k.params.is_null() => {
                serde_json::from_value(k.params.clone()).map_err(|e| bad(e.to_string()))?
            }
            _ => KeyframeParams::default(),
        }
    } else {
        serde_json::from_value(settings.keyframe_params.clone()).map_err(|e| bad(e.to_string()))?
    };
    // Refused here, naming the index, rather than at the first query.
    keyframe_params.check().map_err(|e| bad(e.to_string()))?;
    Ok(keyframe_params)
}

/// The index's match parameters for L1…L5 and the body (the default for
/// a level it does not list), each validated.
fn settings_match_params(settings: &indextree::Settings, index_path: &Path) -> Result<Vec<MatchParams>> {
    let mut params = Vec::with_capacity(6);
    for sel in LevelSel::ALL {
        let bad = |e: String| bad_setting(index_path, "match_params", format!("{sel}: {e}"));
        let p: MatchParams = match settings.match_params.get(sel.name()) {
            Some(v) => serde_json::from_value(v.clone()).map_err(|e| bad(e.to_string()))?,
            None => MatchParams::default(),
        };
        p.validate().map_err(|e| bad(e.to_string()))?;
        params.push(p);
    }
    Ok(params)
}

/// The library's motions as they are read: each one the index lists is
/// checked against its key-frame record and prepared ([`prepare_seqs`]),
/// in parallel a chunk at a time, and kept without its features, so the
/// library's features are never all in memory.
struct Preparer<'a> {
    index_ids: std::collections::HashSet<&'a str>,
    kf_by_id: HashMap<&'a str, &'a KeyframeRecord>,
    params: &'a [MatchParams],
    /// The index, the motions and the key-frames, for messages.
    paths: Paths<'a>,
    spec: motion_model::family::SpecGuard,
    chunk: Vec<Motion>,
    done: Prepared,
}

#[derive(Clone, Copy)]
struct Paths<'a> {
    index: &'a Path,
    motions: &'a Path,
    keyframes: &'a Path,
}

/// What a [`Preparer`] made: the members it prepared and every id it read.
#[derive(Default)]
struct Prepared {
    members: Vec<(Motion, QuerySeqs)>,
    read: std::collections::HashSet<String>,
}

impl<'a> Preparer<'a> {
    fn new(ids: &'a [String], kfs: &'a [KeyframeRecord], params: &'a [MatchParams], paths: Paths<'a>) -> Self {
        Preparer {
            index_ids: ids.iter().map(String::as_str).collect(),
            kf_by_id: kfs.iter().map(|k| (k.id.as_str(), k)).collect(),
            params,
            paths,
            spec: Default::default(),
            chunk: Vec::new(),
            done: Prepared::default(),
        }
    }

    /// One motion read (a motion the index does not list is not kept; one
    /// without a key-frame record is left to [`in_index_order`] to name).
    fn add(&mut self, m: Motion) -> Result<()> {
        self.done.read.insert(m.id.clone());
        if !self.index_ids.contains(m.id.as_str()) {
            return Ok(());
        }
        self.spec.check(&m).map_err(|e| RetrieveError::Input(format!("{}: {e}", self.paths.motions.display())))?;
        let Some(k) = self.kf_by_id.get(m.id.as_str()) else { return Ok(()) };
        k.validate(m.frames).map_err(|e| RetrieveError::Input(format!("{}: {e}", self.paths.keyframes.display())))?;
        self.chunk.push(m);
        // 256 a thread: a query on 10 000 clips as fast as preparing them
        // all at once (7.0 s; 64 a thread 7.7 s), 0.79 GB where holding
        // them took 1.95 GB.
        if self.chunk.len() == 256 * rayon::current_num_threads() {
            self.flush()?;
        }
        Ok(())
    }

    fn flush(&mut self) -> Result<()> {
        let (kf_by_id, params, index) = (&self.kf_by_id, self.params, self.paths.index);
        let members = std::mem::take(&mut self.chunk)
            .into_par_iter()
            .map(|m| {
                let k = kf_by_id[m.id.as_str()];
                described(m, k, params, index)
            })
            .collect::<std::result::Result<Vec<_>, String>>()
            .map_err(RetrieveError::Input)?;
        self.done.members.extend(members);
        Ok(())
    }

    /// The members and ids read, and the library's feature spec.
    fn finish(mut self) -> Result<(Prepared, Option<FeatureSpec>)> {
        self.flush()?;
        let spec = self.spec.spec().cloned();
        Ok((self.done, spec))
    }
}

/// The index at `path`, read and checked.
fn load_tree(path: &Path) -> Result<IndexTree> {
    IndexTree::load(path).map_err(|e| RetrieveError::Stage { code: e.exit_code(), msg: e.to_string() })
}

/// Each motion's leaf path, and the leaf nodes in tree order.
fn leaves_of(tree: &IndexTree) -> (Vec<String>, Vec<usize>) {
    let mut leaf_of = vec![String::new(); tree.ids.len()];
    let mut leaves = Vec::new();
    for (i, node) in tree.nodes.iter().enumerate() {
        if node.children.is_empty() {
            leaves.push(i);
            for &m in &node.members {
                leaf_of[m] = node.path.clone();
            }
        }
    }
    (leaf_of, leaves)
}

/// A query prepared for matching: its sequences for L1…L5 and the body.
#[derive(Clone, Debug)]
pub struct QuerySeqs {
    pub seqs: Vec<Seq>,
}

impl QuerySeqs {
    pub fn get(&self, sel: LevelSel) -> &Seq {
        &self.seqs[sel_index(sel)]
    }
}

/// An index tree with its motions, key-frames and prepared sequences.
pub struct Library {
    pub index_path: PathBuf,
    /// The feature families of the library's motions (`None`: no motions).
    pub spec: Option<FeatureSpec>,
    pub tree: IndexTree,
    /// How queries are key-framed (the index's `keyframe_params`).
    pub keyframe_params: KeyframeParams,
    /// Match parameters for L1…L5 and body (index's `match_params`).
    pub params: Vec<MatchParams>,
    members: Members,
    ids: Vec<String>,
    labels: Vec<Option<String>>,
    leaf_of: Vec<String>,
    /// Leaf node indices in tree order.
    leaves: Vec<usize>,
    by_id: HashMap<String, usize>,
}

impl Library {
    /// Reads `index.json` and the motions and key-frames it names (paths
    /// relative to the index file), checks that they cover the index's ids,
    /// and prepares every sequence as its motion is read.
    pub fn load(index_path: &Path) -> Result<Library> {
        Library::read_whole(load_tree(index_path)?, index_path)
    }

    /// Reads `index.json` and, when it records where each motion lies in
    /// its files (format 6), nothing else: each motion is read and prepared
    /// when a query first measures it (`members` module), so a query reads
    /// only the motions it measures. Otherwise as [`Library::load`]. A
    /// motion that cannot be read makes the query that measured it fail,
    /// naming the file and line.
    pub fn open(index_path: &Path) -> Result<Library> {
        let mut tree = load_tree(index_path)?;
        let params = settings_match_params(&tree.settings, index_path)?;
        let Some(on_demand) = OnDemand::open(&mut tree, index_path, &params)? else {
            return Library::read_whole(tree, index_path);
        };
        let spec = on_demand.spec()?;
        let members = Members::OnDemand(Box::new(on_demand));
        let first = if tree.ids.is_empty() { None } else { Some(&members.get(0)?.keyframes) };
        let keyframe_params = settings_keyframe_params(&tree.settings, first, index_path)?;
        let labels = tree.labels.clone();
        Ok(Library::with_members(index_path, tree, spec, members, labels, keyframe_params, params))
    }

    fn read_whole(tree: IndexTree, index_path: &Path) -> Result<Library> {
        let mpath = tree.resolve(index_path, &tree.settings.motions);
        let kpath = tree.resolve(index_path, &tree.settings.keyframes);
        // The key-frames first (the small file), so that each motion is
        // prepared as it is read; a motions file that cannot be read is
        // still the first error, as when it was read first.
        if !motion_model::io::is_stdio(&mpath) {
            motion_model::io::check_regular(&mpath)?;
        }
        let kfs: Vec<KeyframeRecord> = motion_model::io::read_jsonl(&kpath)?;
        let params = settings_match_params(&tree.settings, index_path)?;
        let paths = Paths { index: index_path, motions: &mpath, keyframes: &kpath };
        let mut prep = Preparer::new(&tree.ids, &kfs, &params, paths);
        let mut ids = motion_model::UniqueIds::default();
        let mut failed = None;
        let pb = motion_model::progress::counter("motions");
        let read = motion_model::io::for_each_jsonl(&mpath, |line, m: Motion| {
            m.validate()?;
            ids.check(&m.id, line)?;
            pb.inc(1);
            prep.add(m).map_err(|e| failed.insert(e).to_string())
        });
        pb.finish_and_clear();
        if let Some(e) = failed {
            return Err(e);
        }
        read?;
        let prepared = prep.finish()?;
        Library::assemble(paths, tree, prepared, params, kfs)
    }

    /// A library from parts already in memory (tests, in-process pipelines).
    /// `mpath`/`kpath` only name the sources in error messages.
    pub fn from_parts(
        index_path: &Path,
        tree: IndexTree,
        motions: Vec<Motion>,
        keyframes: Vec<KeyframeRecord>,
        mpath: &Path,
        kpath: &Path,
    ) -> Result<Library> {
        let params = settings_match_params(&tree.settings, index_path)?;
        let paths = Paths { index: index_path, motions: mpath, keyframes: kpath };
        let mut prep = Preparer::new(&tree.ids, &keyframes, &params, paths);
        for m in motions {
            prep.add(m)?;
        }
        let prepared = prep.finish()?;
        Library::assemble(paths, tree, prepared, params, keyframes)
    }

    /// The library of the prepared members, in the index's order. Their
    /// motions keep their description (id, label, frames, meta) but not
    /// their features: what the library compares is in the sequences.
    fn assemble(
        paths: Paths,
        tree: IndexTree,
        (prepared, spec): (Prepared, Option<FeatureSpec>),
        params: Vec<MatchParams>,
        keyframes: Vec<KeyframeRecord>,
    ) -> Result<Library> {
        let index_path = paths.index;
        let members = in_index_order(&tree.ids, prepared, keyframes, paths.motions, paths.keyframes)?;
        let first = members.first().map(|m| &m.keyframes);
        let keyframe_params = settings_keyframe_params(&tree.settings, first, index_path)?;
        let labels: Vec<Option<String>> = members.iter().map(|m| m.motion.label.clone()).collect();
        let members = Members::Loaded(members);
        Ok(Library::with_members(index_path, tree, spec, members, labels, keyframe_params, params))
    }

    fn with_members(
        index_path: &Path,
        tree: IndexTree,
        spec: Option<FeatureSpec>,
        members: Members,
        labels: Vec<Option<String>>,
        keyframe_params: KeyframeParams,
        params: Vec<MatchParams>,
    ) -> Library {
        let ids = tree.ids.clone();
        let (leaf_of, leaves) = leaves_of(&tree);
        let by_id = ids.iter().enumerate().map(|(i, s)| (s.clone(), i)).collect();
        Library {
            index_path: index_path.to_path_buf(),
            spec,
            tree,
            keyframe_params,
            params,
            members,
            ids,
            labels,
            leaf_of,
            leaves,
            by_id,
        }
    }

    pub fn len(&self) -> usize {
        self.ids.len()
    }
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }
    pub fn ids(&self) -> &[String] {
        &self.ids
    }
    pub fn labels(&self) -> &[Option<String>] {
        &self.labels
    }
    /// Index of a library id.
    pub fn position(&self, id: &str) -> Option<usize> {
        self.by_id.get(id).copied()
    }
    /// Library motion `i` (read now if the library reads on demand).
    pub fn member(&self, i: usize) -> Result<&Member> {
        self.members.get(i)
    }
    /// The prepared sequences of library motion `i`.
    pub fn seqs(&self, i: usize) -> Result<&QuerySeqs> {
        Ok(&self.member(i)?.seqs)
    }
    /// Library motion `i`'s description (without its features).
    pub fn motion(&self, i: usize) -> Result<&Motion> {
        Ok(&self.member(i)?.motion)
    }
    /// Library motion `i`'s key-frames.
    pub fn keyframes(&self, i: usize) -> Result<&KeyframeRecord> {
        Ok(&self.member(i)?.keyframes)
    }
    /// How many motions have been read: all for a library loaded whole,
    /// those the queries so far measured for one read on demand.
    pub fn members_read(&self) -> usize {
        self.members.read()
    }
    /// The first motion, in the index's order, that a query so far could
    /// not read (always `Ok` for a library loaded whole).
    pub fn failure(&self) -> Result<()> {
        self.members.failure()
    }
    /// What a search compares with motion `i`: `None` when it cannot be
    /// read, which [`Library::query`] then reports.
    fn compared(&self, i: usize) -> Option<&QuerySeqs> {
        self.members.get(i).ok().map(|m| &m.seqs)
    }
    /// The leaf path of library motion `i`.
    pub fn leaf_of(&self, i: usize) -> &str {
        &self.leaf_of[i]
    }
    /// k of the kNN vote when a query does not say.
    pub fn default_k(&self) -> usize {
        self.tree.settings.build.k.max(1)
    }

    /// Key-frames a query motion as the library was, after checking that it
    /// holds the library's feature families, computed alike. `source`
    /// names the query in errors.
    pub fn prepare_query(&self, motion: &Motion, source: &str) -> Result<(KeyframeRecord, QuerySeqs)> {
        motion.validate().map_err(|e| RetrieveError::Input(format!("{source}: {e}")))?;
        if let Some(spec) = &self.spec {
            let q = motion.spec();
            let (qw, lw) = (q.widths(), spec.widths());
            if let Some(level) = Level::ALL.into_iter().find(|l| qw[l.index()] != lw[l.index()]) {
                return Err(RetrieveError::Input(format!(
                    "{source}: {level} features have {} values per frame, the library's have {}",
                    qw[level.index()],
                    lw[level.index()]
                )));
            }
            if q != *spec {
                return Err(RetrieveError::Input(format!(
                    "{source}: the query holds features {q}, the library {spec} ({})",
                    self.index_path.display()
                )));
            }
        }
        let kf = keyframe::extract(motion, &self.keyframe_params)
            .map_err(|e| RetrieveError::Input(format!("{source}: {e}")))?;
        let seqs = self.seqs_of(motion, &kf).map_err(|e| RetrieveError::Input(format!("{source}: {e}")))?;
        Ok((kf, seqs))
    }

    /// Sequences of a motion with given key-frames.
    pub fn seqs_of(&self, motion: &Motion, kf: &KeyframeRecord) -> std::result::Result<QuerySeqs, String> {
        prepare_seqs(motion, kf, &self.params)
    }

    /// The parse options' feature part that reproduces the library's
    /// motions (so a query file is described as they are).
    pub fn feature_options(&self) -> Result<mocap_parse::FeatureOptions> {
        match &self.spec {
            Some(spec) => mocap_parse::FeatureOptions::from_spec(spec)
                .map_err(|e| RetrieveError::Input(format!("{}: {e}", self.index_path.display()))),
            None => Ok(mocap_parse::FeatureOptions::default()),
        }
    }

    /// Parses a mocap file (BVH, ASF/AMC) and prepares it as a query.
    pub fn prepare_file(
        &self,
        path: &Path,
        opts: &mocap_parse::ParseOptions,
    ) -> Result<(Motion, KeyframeRecord, QuerySeqs)> {
        let motion = mocap_parse::parse_motion(path, opts)?;
        let (kf, seqs) = self.prepare_query(&motion, &path.display().to_string())?;
        Ok((motion, kf, seqs))
    }

    /// The query of §5 (see the crate docs); fails when a motion it
    /// measured could not be read.
    pub fn query(&self, q: &QuerySeqs, opts: &QueryOptions) -> Result<QueryResult> {
        let r = query(self, q, opts);
        self.failure()?;
        Ok(r)
    }

    /// How many of an answer's first motions `opts` re-ranks by diffusion
    /// (0 for an index without a diffusion graph).
    pub fn shortlist(&self, opts: &QueryOptions) -> usize {
        self.tree.diffusion.as_ref().map_or(0, |d| opts.shortlist.unwrap_or(d.shortlist).min(self.len()))
    }

    /// How many of the head `opts` takes from the answer by distance (the
    /// rest grown along the graph): at most the shortlist; a format-4
    /// index's head is all seeds.
    pub fn seeds(&self, opts: &QueryOptions) -> usize {
        self.tree.diffusion.as_ref().map_or(0, |d| d.seeds_of(self.shortlist(opts), opts.seeds))
    }

    /// Leave-one-out query by library motion `i` (excluded from votes and
    /// results whatever `opts.exclude` says).
    pub fn query_id(&self, i: usize, opts: &QueryOptions) -> Result<QueryResult> {
        let opts = QueryOptions { exclude: Some(i), ..opts.clone() };
        self.query(self.seqs(i)?, &opts)
    }
}

impl eval::Searcher for Library {
    fn ids(&self) -> &[String] {
        &self.ids
    }
    fn labels(&self) -> &[Option<String>] {
        &self.labels
    }
    fn query_member(&self, q: usize, opts: &QueryOptions) -> QueryResult {
        // The evaluation reads its library whole (`Library::load`), so
        // every member is at hand.
        query(self, self.compared(q).expect("an evaluated library is loaded whole"), opts)
    }
}

/// The bound on a distance whose quotient by `div` is bounded by `bound`,
/// rounded up by a few ulps: abandoning at a looser bound is always exact,
/// while `bound · div` rounded down could abandon a tie.
fn unscaled_bound(bound: f64, div: f64) -> f64 {
    bound * div * (1.0 + 4.0 * f64::EPSILON)
}

/// The search of a bounded tree (`indextree::search`): best-first descent
/// until max(K, pool) motions are measured, neighbour lists expanded to
/// `ef`, then the best K of everything measured. Distances that cannot
/// enter the best max(K, ef) abandon early.
///
/// `rank_all` lists the whole library as a user paging on would see it:
/// the answer for K, then what the search for 2K adds, then 4K, … (each
/// page's new motions by distance), until K covers the library. The
/// figures (`evals`, `candidates`) are the first search's.
fn search_bounded(lib: &Library, q: &QuerySeqs, opts: &QueryOptions) -> QueryResult {
    let top = opts.top.max(1);
    let mut cache: HashMap<(usize, usize), f64> = HashMap::new();
    let mut first: Option<(usize, usize, usize, Vec<String>)> = None;
    let mut order: Vec<(usize, f64)> = Vec::new();
    let mut listed: std::collections::HashSet<usize> = opts.exclude.into_iter().collect();
    let mut k = top;
    loop {
        let sopts = indextree::SearchOptions {
            pool: opts.pool.max(k),
            ef: if first.is_none() { opts.ef } else { opts.ef.max(k) },
            width: k,
            exclude: opts.exclude,
            all_leaves: false,
        };
        let paging = opts.rank_all;
        let found = lib.tree.search(&sopts, LevelSel::Body, &mut |level, m, bound| {
            let s = sel_index(level);
            // The search ranks and bounds by the body distance over the
            // motion's density divisor (1 without radii), so the bound is
            // scaled back for the abandoning match.
            let div = if level == LevelSel::Body { lib.tree.divisor(m, opts.exclude) } else { 1.0 };
            if paging {
                let d = *cache.entry((s, m)).or_insert_with(|| match lib.compared(m) {
                    Some(x) => elastic::distance(&q.seqs[s], &x.seqs[s], &lib.params[s]) / div,
                    None => f64::INFINITY,
                });
                return Some(d);
            }
            let x = lib.compared(m)?;
            elastic::distance_bounded(&q.seqs[s], &x.seqs[s], &lib.params[s], unscaled_bound(bound, div))
                .map(|d| d / div)
        });
        let r = query::rank_measured(&found.measured, k, &lib.ids);
        if first.is_none() {
            let reached = found.leaves.iter().map(|&l| lib.tree.nodes[l].path.clone()).collect();
            first = Some((found.evals, found.descent_evals, found.measured.len(), reached));
        }
        order.extend(r.order.into_iter().filter(|&(m, _)| listed.insert(m)));
        if !opts.rank_all || k >= lib.len() {
            break;
        }
        k = (2 * k).min(lib.len());
    }
    let (evals, descent_evals, candidates, reached) = first.expect("one search ran");
    QueryResult {
        hits: query::hits(&order, &lib.ids, &lib.labels, &lib.leaf_of),
        evals,
        descent_evals,
        reached,
        candidates,
    }
}

/// The retrieval of §5: classification down the tree by the kNN vote, then
/// the reached leaves (topped up to max(K, pool)) ranked by full-body elastic distance
/// with exact early abandoning; or, with `opts.brute`, the whole library.
/// An index with a diffusion graph answers for at least its seeds, grows
/// them into the head along the graph and re-ranks that head
/// ([`indextree::diffusion`]) before keeping the best K; a head motion the
/// answer did not measure is measured if it is kept.
pub fn query(lib: &Library, q: &QuerySeqs, opts: &QueryOptions) -> QueryResult {
    let len = lib.shortlist(opts);
    let Some(diffusion) = lib.tree.diffusion.as_ref().filter(|_| len > 0) else { return ranked(lib, q, opts) };
    let seeds = lib.seeds(opts);
    let mut r = ranked(lib, q, &QueryOptions { top: opts.top.max(seeds), ..opts.clone() });
    let answer: Vec<usize> = r.hits.iter().map(|h| h.index).collect();
    let raw = |i: usize| r.hits[i].distance * lib.tree.divisor(answer[i], opts.exclude);
    let order = diffusion.rerank_answer(&answer, raw, seeds, len, opts.exclude);
    let mut answered: HashMap<usize, query::Hit> = r.hits.drain(..).map(|h| (h.index, h)).collect();
    let keep = if opts.rank_all { usize::MAX } else { opts.top.max(1) };
    let mut hits = Vec::new();
    for m in order.into_iter().take(keep) {
        hits.push(answered.remove(&m).unwrap_or_else(|| {
            r.evals += 1;
            measure(lib, q, m, opts.exclude)
        }));
    }
    r.hits = hits;
    for (i, h) in r.hits.iter_mut().enumerate() {
        h.rank = i + 1;
    }
    r
}

/// The hit of motion `m` by its full-body distance (over its density
/// divisor), measured without a bound.
fn measure(lib: &Library, q: &QuerySeqs, m: usize, exclude: Option<usize>) -> query::Hit {
    let body = sel_index(LevelSel::Body);
    let d = match lib.compared(m) {
        Some(x) => elastic::distance(&q.seqs[body], &x.seqs[body], &lib.params[body]) / lib.tree.divisor(m, exclude),
        None => f64::INFINITY,
    };
    query::hits(&[(m, d)], &lib.ids, &lib.labels, &lib.leaf_of).remove(0)
}

/// [`query`] without the diffusion re-ranking: the answer by distance.
fn ranked(lib: &Library, q: &QuerySeqs, opts: &QueryOptions) -> QueryResult {
    let body = sel_index(LevelSel::Body);
    let mut dist = |m: usize, bound: f64| {
        let s = lib.tree.divisor(m, opts.exclude);
        let x = lib.compared(m)?;
        elastic::distance_bounded(&q.seqs[body], &x.seqs[body], &lib.params[body], unscaled_bound(bound, s))
            .map(|d| d / s)
    };
    if opts.brute || lib.tree.settings.brute_force.is_some() {
        let all: Vec<usize> = (0..lib.len()).collect();
        let leaf = [query::LeafRef { path: "", members: &all }];
        let r = query::rank_leaves(&leaf, 1, opts, &lib.ids, &mut dist);
        return QueryResult {
            hits: query::hits(&r.order, &lib.ids, &lib.labels, &lib.leaf_of),
            evals: r.evals,
            descent_evals: 0,
            reached: lib.leaves.iter().map(|&l| lib.tree.nodes[l].path.clone()).collect(),
            candidates: r.candidates,
        };
    }
    if !lib.tree.settings.build.paper {
        return search_bounded(lib, q, opts);
    }
    let k = opts.k.unwrap_or_else(|| lib.default_k()).max(1);
    let beam = opts.beam.max(1);
    let descent = lib.tree.descend(k, beam, opts.exclude, &mut |level: LevelSel, j: usize| {
        let s = sel_index(level);
        lib.compared(j).map_or(f64::INFINITY, |x| elastic::distance(&q.seqs[s], &x.seqs[s], &lib.params[s]))
    });
    let paths: Vec<&str> = descent.leaves.iter().map(|&l| lib.tree.nodes[l].path.as_str()).collect();
    let leaves: Vec<query::LeafRef> = descent
        .leaves
        .iter()
        .zip(&paths)
        .map(|(&l, p)| query::LeafRef { path: p, members: &lib.tree.nodes[l].members })
        .collect();
    let reached = descent.reached.len();
    let r = query::rank_leaves(&leaves, reached, opts, &lib.ids, &mut dist);
    QueryResult {
        hits: query::hits(&r.order, &lib.ids, &lib.labels, &lib.leaf_of),
        evals: descent.evals + r.evals,
        descent_evals: descent.evals,
        reached: paths[..reached.min(paths.len())].iter().map(|p| p.to_string()).collect(),
        candidates: r.candidates,
    }
}
