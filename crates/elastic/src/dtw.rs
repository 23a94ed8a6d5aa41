//! Plain DTW, the definition of dtaidistance's `dtw_ndim.distance`: the
//! square root of the least sum of squared frame differences over a path
//! from (1,1) to (N,M) with steps (1,0), (0,1), (1,1); no window, no
//! penalty, no pruning.

use crate::elastic::d64;
use crate::kernel::{sq_dists, TILE};
use crate::Seq;

thread_local! {
    static SCRATCH: std::cell::RefCell<(Vec<f32>, Vec<f64>, Vec<f64>)> = Default::default();
}

/// Smaller of two costs (never NaN).
#[inline(always)]
fn mn(a: f64, b: f64) -> f64 {
    if b < a {
        b
    } else {
        a
    }
}

/// Fast DTW with exact early abandoning: every path crosses every row, so a
/// row minimum whose root exceeds `bound` ends the match.
pub(crate) fn dtw_fast(a: &Seq, b: &Seq, bound: f64) -> Option<f64> {
    SCRATCH.with(|s| {
        let (tile, prev, cur) = &mut *s.borrow_mut();
        let (n, m) = (a.len, b.len);
        let lp = b.len_pad;
        tile.resize(TILE * lp, 0.0);
        prev.clear();
        prev.resize(m, f64::INFINITY);
        cur.clear();
        cur.resize(m, 0.0);
        let mut i0 = 0;
        while i0 < n {
            let rows = TILE.min(n - i0);
            sq_dists(a, i0, rows, b, tile);
            for r in 0..rows {
                let d = &tile[r * lp..r * lp + m];
                if i0 + r == 0 {
                    let mut acc = 0.0f64;
                    for (c, &x) in cur.iter_mut().zip(d) {
                        acc += x as f64;
                        *c = acc;
                    }
                } else {
                    // One scalar pass: every load of `prev` reads back exactly
                    // one earlier scalar store, which the CPU forwards, so the
                    // next row can start while this one finishes. (Splitting
                    // off steps (1,0) and (1,1) into a vectorised loop made
                    // its wide loads straddle those stores and stall.)
                    // Only the scan of step (0,1) is serial.
                    // Slices of length m let the compiler drop the bounds checks.
                    let (p, c) = (&prev[..m], &mut cur[..m]);
                    let mut left = d[0] as f64 + p[0];
                    c[0] = left;
                    let mut diag = p[0];
                    let mut lo = left;
                    for j in 1..m {
                        let up = p[j];
                        left = d[j] as f64 + mn(mn(up, diag), left);
                        c[j] = left;
                        diag = up;
                        lo = mn(lo, left);
                    }
                    std::mem::swap(prev, cur);
                    if lo.sqrt() > bound {
                        return None;
                    }
                    continue;
                }
                std::mem::swap(prev, cur);
                let lo = prev.iter().copied().fold(f64::INFINITY, f64::min);
                if lo.sqrt() > bound {
                    return None;
                }
            }
            i0 += rows;
        }
        Some(prev[m - 1].sqrt())
    })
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
