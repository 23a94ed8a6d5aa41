//! Where a build's distances come from: the tree is generic over "the
//! distance between library motions `i` and `j` on a level (or the body)",
//! so the same build runs from stored matrices ([`Matrices`], CSV or npy)
//! or computes each pair when it is needed from the motions and their
//! key-frames ([`OnDemand`], the elastic match of §4.3), which is what lets
//! a large library be indexed without all n² pairs.

use motion_model::{DistMatrix, LevelSel};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};

/// Distances between the motions `0..len()` of a library.
pub trait Distances: Sync {
    fn len(&self) -> usize;
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// The distance of motions `i` and `j` on `level`.
    fn dist(&self, level: LevelSel, i: usize, j: usize) -> f64;
    /// The square matrix over `members` on `level`, row-major, in the
    /// order given. The default computes each unordered pair once (in
    /// parallel) and mirrors it, as the elastic distances are symmetric
    /// bit for bit; the diagonal is 0.
    fn submatrix(&self, level: LevelSel, members: &[usize]) -> Vec<f64> {
        let k = members.len();
        let mut out = vec![0.0; k * k];
        out.par_chunks_mut(k.max(1)).enumerate().for_each(|(a, row)| {
            for b in a + 1..k {
                row[b] = self.dist(level, members[a], members[b]);
            }
        });
        for a in 0..k {
            for b in 0..a {
                out[a * k + b] = out[b * k + a];
            }
        }
        out
    }
    /// Distance evaluations so far (0 when the distances are stored).
    fn evaluations(&self) -> u64 {
        0
    }
    /// Whether each distance is computed when asked for (so that a build
    /// should ask for as few as it can).
    fn on_demand(&self) -> bool {
        false
    }
}

/// On-demand distances with the square block over some members on one
/// level computed once (in parallel) and kept; everything else is passed
/// through. Stored distances are not copied.
pub struct Cached<'a> {
    inner: &'a dyn Distances,
    level: LevelSel,
    /// Library index → position in the block (`usize::MAX`: not in it).
    pos: Vec<usize>,
    k: usize,
    block: Vec<f64>,
}

impl<'a> Cached<'a> {
    pub fn new(inner: &'a dyn Distances, level: LevelSel, members: &[usize], enable: bool) -> Cached<'a> {
        let enable = enable && inner.on_demand();
        let mut pos = vec![usize::MAX; if enable { inner.len() } else { 0 }];
        let block = if enable {
            for (p, &m) in members.iter().enumerate() {
                pos[m] = p;
            }
            inner.submatrix(level, members)
        } else {
            vec![]
        };
        Cached { inner, level, pos, k: members.len(), block }
    }

    fn local(&self, level: LevelSel, i: usize) -> Option<usize> {
        (level == self.level).then(|| self.pos.get(i).copied()).flatten().filter(|&p| p != usize::MAX)
    }
}

impl Distances for Cached<'_> {
    fn len(&self) -> usize {
        self.inner.len()
    }
    fn dist(&self, level: LevelSel, i: usize, j: usize) -> f64 {
        match (self.local(level, i), self.local(level, j)) {
            (Some(a), Some(b)) => self.block[a * self.k + b],
            _ => self.inner.dist(level, i, j),
        }
    }
    fn submatrix(&self, level: LevelSel, members: &[usize]) -> Vec<f64> {
        if !members.is_empty() && members.iter().all(|&m| self.local(level, m).is_some()) {
            let p: Vec<usize> = members.iter().map(|&m| self.local(level, m).expect("checked")).collect();
            return p.iter().flat_map(|&a| p.iter().map(move |&b| self.block[a * self.k + b])).collect();
        }
        self.inner.submatrix(level, members)
    }
    fn evaluations(&self) -> u64 {
        self.inner.evaluations()
    }
    fn on_demand(&self) -> bool {
        self.inner.on_demand()
    }
}

/// Stored square matrices, by level; every matrix has the library's ids.
pub struct Matrices<'a> {
    pub by_level: BTreeMap<LevelSel, &'a DistMatrix>,
}

impl Matrices<'_> {
    fn get(&self, level: LevelSel) -> &DistMatrix {
        self.by_level.get(&level).unwrap_or_else(|| panic!("no {level} matrix was loaded for this build"))
    }
}

impl Distances for Matrices<'_> {
    fn len(&self) -> usize {
        self.by_level.values().next().map_or(0, |m| m.n_cols())
    }
    fn dist(&self, level: LevelSel, i: usize, j: usize) -> f64 {
        self.get(level).get(i, j)
    }
    /// The stored values as they are (a matrix need not be symmetric).
    fn submatrix(&self, level: LevelSel, members: &[usize]) -> Vec<f64> {
        self.get(level).submatrix(members)
    }
}

/// Distances computed when asked for, with the match parameters of each
/// level, from prepared sequences (`elastic::load::load_library`). Counts
/// its evaluations.
#[derive(Debug)]
pub struct OnDemand {
    pub by_level: BTreeMap<LevelSel, (Vec<elastic::Seq>, elastic::MatchParams)>,
    pub evals: AtomicU64,
}

impl OnDemand {
    pub fn new(by_level: BTreeMap<LevelSel, (Vec<elastic::Seq>, elastic::MatchParams)>) -> OnDemand {
        OnDemand { by_level, evals: AtomicU64::new(0) }
    }
}

impl Distances for OnDemand {
    fn len(&self) -> usize {
        self.by_level.values().next().map_or(0, |(s, _)| s.len())
    }
    fn dist(&self, level: LevelSel, i: usize, j: usize) -> f64 {
        if i == j {
            return 0.0;
        }
        let (seqs, params) =
            self.by_level.get(&level).unwrap_or_else(|| panic!("no {level} sequences were loaded for this build"));
        self.evals.fetch_add(1, Ordering::Relaxed);
        elastic::distance(&seqs[i], &seqs[j], params)
    }
    fn evaluations(&self) -> u64 {
        self.evals.load(Ordering::Relaxed)
    }
    fn on_demand(&self) -> bool {
        true
    }
}
