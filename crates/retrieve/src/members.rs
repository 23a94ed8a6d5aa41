//! A library's motions as queries compare them: all read when the library
//! is loaded, or each read the first time a query measures it.
//!
//! A one-shot query on a bounded tree measures about a hundred motions
//! whatever the library's size, yet reading a whole `motions.jsonl` costs
//! seconds per ten thousand clips. An index of format 6 records where each
//! motion's records lie in `motions.jsonl` and `keyframes.jsonl`
//! (`indextree::Lines`), so [`crate::Library::open`] reads a motion's two
//! lines, checks and prepares them ([`OnDemand`]) only when the search
//! first asks for its distance. Each record is checked as the whole read
//! checks it (valid, the id the index lists at that place, the library's
//! features, key-frames that fit); a file that no longer has the size the
//! build read is not the file the spans describe, and is read whole.

use crate::{described, QuerySeqs, RetrieveError};
use elastic::MatchParams;
use indextree::{IndexTree, Lines};
use motion_model::family::SpecGuard;
use motion_model::io::{LineFile, Span};
use motion_model::{clipped, FeatureSpec, KeyframeRecord, Motion};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

/// A library motion: its description (id, label, frames, meta, source;
/// its features dropped once prepared), its key-frames and its sequences.
#[derive(Clone, Debug)]
pub struct Member {
    pub motion: Motion,
    pub keyframes: KeyframeRecord,
    pub seqs: QuerySeqs,
}

/// The motions of a library, in the index's order.
pub(crate) enum Members {
    Loaded(Vec<Member>),
    OnDemand(Box<OnDemand>),
}

impl Members {
    pub(crate) fn get(&self, i: usize) -> Result<&Member, RetrieveError> {
        match self {
            Members::Loaded(all) => Ok(&all[i]),
            Members::OnDemand(d) => d.get(i).map_err(|e| RetrieveError::Input(e.clone())),
        }
    }

    /// The first motion (in the index's order) that could not be read.
    pub(crate) fn failure(&self) -> Result<(), RetrieveError> {
        match self {
            Members::Loaded(_) => Ok(()),
            Members::OnDemand(d) => match d.slots.iter().find_map(|s| s.get()?.as_ref().err()) {
                Some(e) => Err(RetrieveError::Input(e.clone())),
                None => Ok(()),
            },
        }
    }

    /// How many motions have been read and prepared.
    pub(crate) fn read(&self) -> usize {
        match self {
            Members::Loaded(all) => all.len(),
            Members::OnDemand(d) => d.slots.iter().filter(|s| s.get().is_some()).count(),
        }
    }
}

/// Motions read one at a time at the lines the index records.
pub(crate) struct OnDemand {
    ids: Vec<String>,
    lines: Lines,
    motions: LineFile,
    keyframes: LineFile,
    params: Vec<MatchParams>,
    index: PathBuf,
    spec: Mutex<SpecGuard>,
    slots: Vec<OnceLock<Result<Member, String>>>,
}

impl OnDemand {
    /// The reader of `tree`'s motions, or `None` when they must be read
    /// whole: an index without lines (older, or built from a stream), a
    /// stream, or a file of another size than the build read. Takes the
    /// lines out of the tree.
    pub(crate) fn open(
        tree: &mut IndexTree,
        index: &Path,
        params: &[MatchParams],
    ) -> Result<Option<OnDemand>, RetrieveError> {
        let Some(lines) = tree.lines.take() else { return Ok(None) };
        let mpath = tree.resolve(index, &tree.settings.motions);
        let kpath = tree.resolve(index, &tree.settings.keyframes);
        if motion_model::io::is_stdio(&mpath) || motion_model::io::is_stdio(&kpath) {
            return Ok(None);
        }
        let Some(motions) = LineFile::open(&mpath, lines.motions.bytes)? else { return Ok(None) };
        let Some(keyframes) = LineFile::open(&kpath, lines.keyframes.bytes)? else { return Ok(None) };
        Ok(Some(OnDemand {
            ids: tree.ids.clone(),
            slots: tree.ids.iter().map(|_| OnceLock::new()).collect(),
            lines,
            motions,
            keyframes,
            params: params.to_vec(),
            index: index.to_path_buf(),
            spec: Mutex::new(SpecGuard::default()),
        }))
    }

    /// Motion `i`, read and prepared on first use; a failure is kept, so
    /// asking again gives the same error.
    pub(crate) fn get(&self, i: usize) -> Result<&Member, &String> {
        self.slots[i].get_or_init(|| self.read(i)).as_ref()
    }

    /// The library's features: those of its first motion, which every
    /// other motion read must hold too.
    pub(crate) fn spec(&self) -> Result<Option<FeatureSpec>, RetrieveError> {
        if self.ids.is_empty() {
            return Ok(None);
        }
        self.get(0).map_err(|e| RetrieveError::Input(e.clone()))?;
        Ok(self.spec.lock().unwrap_or_else(std::sync::PoisonError::into_inner).spec().cloned())
    }

    fn read(&self, i: usize) -> Result<Member, String> {
        let (ms, ks) = (self.lines.motions.spans[i], self.lines.keyframes.spans[i]);
        let m: Motion = self.motions.read(ms).map_err(|e| e.to_string())?;
        let at = |file: &LineFile, s: Span, msg: String| file.error(s, msg).to_string();
        self.same_id(&m.id, i).map_err(|e| at(&self.motions, ms, e))?;
        m.validate().map_err(|e| at(&self.motions, ms, e.to_string()))?;
        self.spec
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .check(&m)
            .map_err(|e| at(&self.motions, ms, e))?;
        let k: KeyframeRecord = self.keyframes.read(ks).map_err(|e| e.to_string())?;
        self.same_id(&k.id, i).map_err(|e| at(&self.keyframes, ks, e))?;
        k.validate(m.frames).map_err(|e| at(&self.keyframes, ks, e.to_string()))?;
        let (motion, seqs) = described(m, &k, &self.params, &self.index)?;
        Ok(Member { motion, keyframes: k, seqs })
    }

    /// A record read where the index lists motion `i` must be that motion.
    fn same_id(&self, id: &str, i: usize) -> Result<(), String> {
        if id == self.ids[i] {
            return Ok(());
        }
        Err(format!(
            "motion '{}' where the index lists '{}': the file changed since the index was built (rebuild it)",
            clipped(id),
            clipped(&self.ids[i])
        ))
    }
}
