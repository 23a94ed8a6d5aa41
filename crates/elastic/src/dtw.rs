//! Plain DTW, the definition of dtaidistance's `dtw_ndim.distance`: the
//! square root of the least sum of squared frame differences over a path
//! from (1,1) to (N,M) with steps (1,0), (0,1), (1,1); no window, no
//! penalty, no pruning.

use crate::elastic::d64;
use crate::kernel::{self, mn, tile_cost, Job, Kern, Path, TILE};
use crate::Seq;

/// Buffers reused across the matches of one thread: a tile of squared
/// frame distances and two rows of the programme, each with a margin of
/// [`MARGIN`] infinite cells before column 0 (see [`dtw_rows`]).
#[derive(Default)]
struct Scratch {
    tile: Vec<f32>,
    prev: Vec<f64>,
    next: Vec<f64>,
}

/// Columns of infinity before (and after) each row: the skewed steps of
/// [`dtw_rows`] reach up to `TILE − 1` columns beyond either end.
const MARGIN: usize = TILE;

thread_local! {
    static SCRATCH: std::cell::RefCell<Scratch> = Default::default();
}

/// Fast DTW with exact early abandoning on the best kernel path: every path
/// crosses every row, so a row minimum whose root exceeds `bound` ends the
/// match.
#[cfg(test)]
pub(crate) fn dtw_fast(a: &Seq, b: &Seq, bound: f64) -> Option<f64> {
    dtw_on(Path::best(), a, b, bound)
}

/// [`dtw_fast`] on a given kernel path (every path gives the same bits).
pub(crate) fn dtw_on(path: Path, a: &Seq, b: &Seq, bound: f64) -> Option<f64> {
    struct J<'a>(&'a Seq, &'a Seq, f64, &'a mut Scratch);
    impl Job for J<'_> {
        type Out = Option<f64>;
        #[inline(always)]
        fn run<K: Kern>(self) -> Option<f64> {
            dtw_with::<K>(self.0, self.1, self.2, self.3)
        }
    }
    SCRATCH.with(|s| kernel::run(path, J(a, b, bound, &mut s.borrow_mut())))
}

#[inline(always)]
fn dtw_with<K: Kern>(a: &Seq, b: &Seq, bound: f64, s: &mut Scratch) -> Option<f64> {
    // DTW is symmetric bit for bit (min is exact and commutative), so the
    // tiles take the rows of whichever sequence wastes fewer vector lanes;
    // every path still crosses every row, so abandoning stays exact.
    let (a, b) = if tile_cost::<K>(b, a) < tile_cost::<K>(a, b) { (b, a) } else { (a, b) };
    let (n, m, lp) = (a.len, b.len, b.len_pad);
    // Each tile row: MARGIN cells, the lp computed ones, MARGIN more.
    let stride = lp + 2 * MARGIN;
    let inf = f64::INFINITY;
    if s.tile.len() < TILE * stride {
        s.tile.resize(TILE * stride, 0.0);
    }
    for v in [&mut s.prev, &mut s.next] {
        v.clear();
        v.resize(m + 2 * MARGIN, inf);
    }
    // Column −1 of row −1: the start of every path, D(0,0) = d(0,0).
    s.prev[MARGIN - 1] = 0.0;
    // Whole tiles of 8 rows: the skewed rows below gain more from 8 chains
    // side by side than the tiles lose on the last few rows (measured).
    let mut i0 = 0;
    while i0 < n {
        let rows = TILE.min(n - i0);
        // SAFETY: i0 + rows ≤ n, equal dimensions (checked by the caller);
        // rows of `stride` ≥ lp cells from MARGIN on.
        unsafe { K::tile_strided::<false>(a, i0, rows, b, &mut s.tile[MARGIN..], stride) };
        for r in 0..rows {
            let row = &mut s.tile[r * stride..(r + 1) * stride];
            row[..MARGIN].fill(f32::INFINITY);
            row[MARGIN + m..].fill(f32::INFINITY);
        }
        let (d, p, q) = (&s.tile[..], &s.prev[..], &mut s.next[..]);
        let lo = match rows {
            8 => dtw_rows::<8>(d, stride, m, p, q),
            7 => dtw_rows::<7>(d, stride, m, p, q),
            6 => dtw_rows::<6>(d, stride, m, p, q),
            5 => dtw_rows::<5>(d, stride, m, p, q),
            4 => dtw_rows::<4>(d, stride, m, p, q),
            3 => dtw_rows::<3>(d, stride, m, p, q),
            2 => dtw_rows::<2>(d, stride, m, p, q),
            _ => dtw_rows::<1>(d, stride, m, p, q),
        };
        std::mem::swap(&mut s.prev, &mut s.next);
        s.prev[MARGIN - 1] = inf;
        if lo.sqrt() > bound {
            return None;
        }
        i0 += rows;
    }
    Some(s.prev[MARGIN + m - 1].sqrt())
}

/// R rows of the programme at once, skewed: at step t row r computes column
/// t − r, so the R rows' serial chains (each cell waits for its left
/// neighbour) run side by side instead of one after the other. Row r of
/// the tile `d` is `d[r * stride + MARGIN + j]`, `prev` the row above
/// (`prev[MARGIN + j]`, `prev[MARGIN − 1]` column −1), `next` receives the
/// last row. Cells outside `0..m` are infinite in `d`, so the steps before
/// a row starts and after it ends compute infinity and need no test. The
/// arithmetic per cell is the plain row's, `d + min(min(up, diag), left)`
/// in f64, so the order of the rows changes no bit. Returns the largest of
/// the R row minima (each a lower bound of the distance²).
#[inline(always)]
fn dtw_rows<const R: usize>(d: &[f32], stride: usize, m: usize, prev: &[f64], next: &mut [f64]) -> f64 {
    assert!(R <= MARGIN && d.len() >= R * stride && stride >= m + 2 * MARGIN);
    assert!(prev.len() >= m + 2 * MARGIN && next.len() >= m + 2 * MARGIN);
    let inf = f64::INFINITY;
    // Each row's cells at its last two columns, and its minimum.
    let (mut cur, mut old, mut lo) = ([inf; R], [inf; R], [inf; R]);
    for t in 0..m + R - 1 {
        // Column t − r of row r is index c − r of its row, c ≥ r: every
        // index below lies in the margins or the row (asserted above).
        let c = MARGIN + t;
        for r in (0..R).rev() {
            // SAFETY: c − r ≥ MARGIN − R + 1 ≥ 1 and c − r < m + MARGIN.
            let (up, diag, x) = unsafe {
                let (up, diag) = if r == 0 {
                    (*prev.get_unchecked(c), *prev.get_unchecked(c - 1))
                } else {
                    (cur[r - 1], old[r - 1])
                };
                (up, diag, *d.get_unchecked(r * stride + c - r))
            };
            let v = x as f64 + mn(mn(up, diag), cur[r]);
            old[r] = cur[r];
            cur[r] = v;
            lo[r] = mn(lo[r], v);
            if r == R - 1 {
                // SAFETY: as above.
                unsafe { *next.get_unchecked_mut(c - r) = v };
            }
        }
    }
    lo.into_iter().fold(0.0, f64::max)
}

/// DTW written plainly in f64 over the full table: the reference for tests.
pub fn dtw_reference(a: &Seq, b: &Seq) -> f64 {
    let (n, m) = (a.len, b.len);
    let inf = f64::INFINITY;
    let mut t = vec![vec![inf; m + 1]; n + 1];
    t[0][0] = 0.0;
    for i in 1..=n {
        for j in 1..=m {
            let d = d64(a.row(i - 1), b.row(j - 1));
            t[i][j] = d * d + t[i - 1][j].min(t[i][j - 1]).min(t[i - 1][j - 1]);
        }
    }
    t[n][m].sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use motion_model::rng::SplitMix64;

    fn brute(a: &Seq, b: &Seq) -> f64 {
        fn walk(a: &Seq, b: &Seq, i: usize, j: usize, acc: f64, best: &mut f64) {
            let d = d64(a.row(i), b.row(j));
            let acc = acc + d * d;
            if i + 1 == a.len && j + 1 == b.len {
                *best = best.min(acc);
                return;
            }
            if i + 1 < a.len {
                walk(a, b, i + 1, j, acc, best);
            }
            if j + 1 < b.len {
                walk(a, b, i, j + 1, acc, best);
            }
            if i + 1 < a.len && j + 1 < b.len {
                walk(a, b, i + 1, j + 1, acc, best);
            }
        }
        let mut best = f64::INFINITY;
        walk(a, b, 0, 0, 0.0, &mut best);
        best.sqrt()
    }

    #[test]
    fn dp_equals_exhaustive_enumeration_of_paths() {
        let mut rng = SplitMix64::new(3);
        for case in 0..300 {
            let dim = 1 + rng.below(4);
            let mk = |rng: &mut SplitMix64| {
                let len = 1 + rng.below(6);
                Seq::from_rows(
                    &(0..len).map(|_| (0..dim).map(|_| rng.range(-2.0, 2.0)).collect::<Vec<f64>>()).collect::<Vec<_>>(),
                )
            };
            let (a, b) = (mk(&mut rng), mk(&mut rng));
            let want = brute(&a, &b);
            let r = dtw_reference(&a, &b);
            let f = dtw_fast(&a, &b, f64::INFINITY).unwrap();
            assert!((r - want).abs() <= 1e-12 * want.max(1.0), "case {case}: {r} vs {want}");
            assert!((f - want).abs() <= 1e-5 * want.max(1e-12), "case {case}: {f} vs {want}");
        }
    }

    #[test]
    fn hand_computed() {
        // a = 0,1,2 ; b = 0,2: best path (1,1),(2,1)|(2,2),(3,2): 0 + 1 + 0 → √1.
        let a = Seq::from_rows(&[[0.0], [1.0], [2.0]]);
        let b = Seq::from_rows(&[[0.0], [2.0]]);
        assert_eq!(dtw_fast(&a, &b, f64::INFINITY), Some(1.0));
        assert_eq!(dtw_reference(&a, &b), 1.0);
        // Two dimensions, one frame each: √(3² + 4²).
        let c = Seq::from_rows(&[[0.0, 0.0]]);
        let d = Seq::from_rows(&[[3.0, 4.0]]);
        assert_eq!(dtw_fast(&c, &d, f64::INFINITY), Some(5.0));
        // Abandoning is exact: None just below the distance, Some at it.
        assert_eq!(dtw_fast(&c, &d, 4.999), None);
        assert_eq!(dtw_fast(&c, &d, 5.0), Some(5.0));
    }
}
