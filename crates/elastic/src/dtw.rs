//! Plain DTW, the definition of dtaidistance's `dtw_ndim.distance`: the
//! square root of the least sum of squared frame differences over a path
//! from (1,1) to (N,M) with steps (1,0), (0,1), (1,1); no window, no
//! penalty, no pruning.

use crate::elastic::d64;
use crate::kernel::{self, mn, Job, Kern, Path, TILE};
use crate::Seq;

/// Buffers reused across the matches of one thread: a tile of squared
/// frame distances and two rows of the programme, each with one leading
/// cell for column −1.
#[derive(Default)]
struct Scratch {
    tile: Vec<f32>,
    prev: Vec<f64>,
    next: Vec<f64>,
}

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
    let (n, m, lp) = (a.len, b.len, b.len_pad);
    if s.tile.len() < TILE * lp {
        s.tile.resize(TILE * lp, 0.0);
    }
    for v in [&mut s.prev, &mut s.next] {
        v.clear();
        v.resize(m + 1, f64::INFINITY);
    }
    // Column −1 of row −1: the start of every path, D(0,0) = d(0,0).
    s.prev[0] = 0.0;
    let mut i0 = 0;
    while i0 < n {
        let rows = TILE.min(n - i0);
        // SAFETY: i0 + rows ≤ n, equal dimensions (checked by the caller),
        // and the tile holds TILE × lp cells.
        unsafe { K::tile::<false>(a, i0, rows, b, &mut s.tile) };
        let (d, p, q) = (&s.tile[..], &s.prev[..], &mut s.next[..]);
        let lo = match rows {
            8 => dtw_rows::<8>(d, lp, m, p, q),
            7 => dtw_rows::<7>(d, lp, m, p, q),
            6 => dtw_rows::<6>(d, lp, m, p, q),
            5 => dtw_rows::<5>(d, lp, m, p, q),
            4 => dtw_rows::<4>(d, lp, m, p, q),
            3 => dtw_rows::<3>(d, lp, m, p, q),
            2 => dtw_rows::<2>(d, lp, m, p, q),
            _ => dtw_rows::<1>(d, lp, m, p, q),
        };
        std::mem::swap(&mut s.prev, &mut s.next);
        s.prev[0] = f64::INFINITY;
        if lo.sqrt() > bound {
            return None;
        }
        i0 += rows;
    }
    Some(s.prev[m].sqrt())
}

/// R rows of the programme at once, skewed: at step t row r computes column
/// t − r, so the R rows' serial chains (each cell waits for its left
/// neighbour) run side by side instead of one after the other. `prev` is the
/// row above (`prev[1 + j]`, `prev[0]` column −1), `next` receives the last
/// row. The arithmetic per cell is the plain row's, `d + min(min(up, diag),
/// left)` in f64, so the order of the rows changes no bit. Returns the
/// largest of the R row minima (each a lower bound of the distance²).
#[inline(always)]
fn dtw_rows<const R: usize>(d: &[f32], lp: usize, m: usize, prev: &[f64], next: &mut [f64]) -> f64 {
    assert!(d.len() >= R * lp && lp >= m && prev.len() > m && next.len() > m);
    let inf = f64::INFINITY;
    let mut rows = Rows { cur: [inf; R], old: [inf; R], lo: [inf; R] };
    let head = (R - 1).min(m + R - 1);
    for t in 0..head {
        rows.step::<true>(t, d, lp, m, prev, next);
    }
    for t in R - 1..m {
        rows.step::<false>(t, d, lp, m, prev, next);
    }
    for t in m.max(R - 1)..m + R - 1 {
        rows.step::<true>(t, d, lp, m, prev, next);
    }
    rows.lo.into_iter().fold(0.0, f64::max)
}

/// The state of [`dtw_rows`]: each row's cells at its last two columns, and
/// its minimum (registers, once inlined).
struct Rows<const R: usize> {
    cur: [f64; R],
    old: [f64; R],
    lo: [f64; R],
}

impl<const R: usize> Rows<R> {
    /// Step t: row r computes column t − r (only rows in range with `CHECK`;
    /// without, every row is, t ∈ [R−1, m)). Rows go last to first, so that
    /// each reads the row above as it was after step t − 1.
    #[inline(always)]
    fn step<const CHECK: bool>(&mut self, t: usize, d: &[f32], lp: usize, m: usize, prev: &[f64], next: &mut [f64]) {
        for r in (0..R).rev() {
            if CHECK && !(r <= t && t - r < m) {
                continue;
            }
            let j = t - r;
            // SAFETY: j < m ≤ lp and r < R; the lengths are asserted by
            // dtw_rows.
            let (up, diag, x) = unsafe {
                let (up, diag) = if r == 0 {
                    (*prev.get_unchecked(j + 1), *prev.get_unchecked(j))
                } else {
                    (self.cur[r - 1], self.old[r - 1])
                };
                (up, diag, *d.get_unchecked(r * lp + j))
            };
            let v = x as f64 + mn(mn(up, diag), self.cur[r]);
            self.old[r] = self.cur[r];
            self.cur[r] = v;
            self.lo[r] = mn(self.lo[r], v);
            if r == R - 1 {
                // SAFETY: j < m < next.len().
                unsafe { *next.get_unchecked_mut(j + 1) = v };
            }
        }
    }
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
