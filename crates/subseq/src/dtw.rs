//! DTW of two sequences of equal length with a Sakoe–Chiba band: the least
//! sum of squared frame distances over paths from the first cells to the
//! last with steps (1,0), (0,1), (1,1) and `|i − j| ≤ r` — elastic's DTW
//! (dtaidistance's `dtw_ndim`) before its square root, inside a band.

use crate::lanes::Simd;
use crate::series::{sq_dist, sq_dists};

/// Reusable rows of the dynamic programme, and one row's cell costs.
#[derive(Default)]
pub struct Scratch {
    prev: Vec<f64>,
    cur: Vec<f64>,
    cost: Vec<f64>,
}

/// Query frames whose cell costs against one window frame are summed
/// together ([`sq_dists`]: independent chains, the same bits).
const GROUP: usize = 4;

/// The least of two costs, which are never NaN (`f64::min`'s NaN rule
/// costs instructions in the innermost loop; the result is the same).
#[inline(always)]
fn min(a: f64, b: f64) -> f64 {
    if a < b {
        a
    } else {
        b
    }
}

/// `out[i − lo] = sq_dist(q_i, wj)` for `i` in `lo..=hi`.
#[inline(always)]
fn row_costs<V: Simd>(q: &[f32], wj: &[f32], dim: usize, lo: usize, hi: usize, out: &mut [f64]) {
    let row = |i: usize| &q[i * dim..(i + 1) * dim];
    let mut i = lo;
    while i + GROUP <= hi + 1 {
        let c = sq_dists::<V, GROUP>([row(i), row(i + 1), row(i + 2), row(i + 3)], wj);
        for (o, c) in out[i - lo..i - lo + GROUP].iter_mut().zip(c) {
            *o = c as f64;
        }
        i += GROUP;
    }
    for i in i..=hi {
        out[i - lo] = sq_dists::<V, 1>([row(i)], wj)[0] as f64;
    }
}

/// Banded DTW cost of `q` and `w` (`len` rows of `dim` each) with exact
/// early abandoning: row j (frame j of `w`) is finished, and if its least
/// cumulative cost plus `tail[j + 1]` (a lower bound on the cost of the
/// rows after it; `tail.len() == len + 1`) exceeds `bound`, `None`; so is
/// a cost above `bound` at the end. With
/// `bound = ∞` the result is the full cost, and whenever a bounded call
/// returns `Some` it is that same value, bit for bit, in any lanes `V`.
/// (Inlined so that the scan's AVX copy of it is compiled with AVX.)
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn dtw_banded<V: Simd>(
    q: &[f32],
    w: &[f32],
    dim: usize,
    len: usize,
    r: usize,
    tail: &[f64],
    bound: f64,
    s: &mut Scratch,
) -> Option<f64> {
    debug_assert!(tail.len() > len && q.len() >= len * dim && w.len() >= len * dim);
    let inf = f64::INFINITY;
    s.prev.clear();
    s.prev.resize(len, inf);
    s.cur.clear();
    s.cur.resize(len, inf);
    s.cost.resize(len.min(2 * r + 1), 0.0);
    for j in 0..len {
        let lo = j.saturating_sub(r);
        let hi = (j + r).min(len - 1);
        row_costs::<V>(q, &w[j * dim..(j + 1) * dim], dim, lo, hi, &mut s.cost);
        let (prev, cur, cost) = (&s.prev, &mut s.cur, &s.cost);
        let mut i = lo;
        let mut left = inf;
        if lo > 0 {
            // The buffer held row j − 2: its cell left of the band is stale.
            cur[lo - 1] = inf;
        } else {
            // Cell 0 has no left neighbour and one above (none on row 0).
            left = cost[0] + if j == 0 { 0.0 } else { prev[0] };
            cur[0] = left;
            i = 1;
        }
        let mut row_min = left;
        for i in i..=hi {
            left = cost[i - lo] + min(min(prev[i], prev[i - 1]), left);
            cur[i] = left;
            row_min = min(row_min, left);
        }
        if row_min + tail[j + 1] > bound {
            return None;
        }
        std::mem::swap(&mut s.prev, &mut s.cur);
    }
    let cost = s.prev[len - 1];
    (cost <= bound).then_some(cost)
}

/// The same cost over the full table in f64 cells, written plainly: the
/// reference for tests.
pub fn dtw_reference(q: &[f32], w: &[f32], dim: usize, len: usize, r: usize) -> f64 {
    let inf = f64::INFINITY;
    let mut t = vec![vec![inf; len + 1]; len + 1];
    t[0][0] = 0.0;
    for j in 1..=len {
        for i in 1..=len {
            if i.abs_diff(j) > r {
                continue;
            }
            let c = sq_dist(&q[(i - 1) * dim..i * dim], &w[(j - 1) * dim..j * dim]) as f64;
            t[j][i] = c + t[j - 1][i].min(t[j - 1][i - 1]).min(t[j][i - 1]);
        }
    }
    t[len][len]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lanes::F8;
    use motion_model::rng::SplitMix64;

    fn random(rng: &mut SplitMix64, n: usize) -> Vec<f32> {
        (0..n).map(|_| rng.range(-2.0, 2.0) as f32).collect()
    }

    #[test]
    fn banded_equals_the_plain_table_and_abandons_exactly() {
        let mut rng = SplitMix64::new(8);
        let mut s = Scratch::default();
        for case in 0..400 {
            let dim = 1 + rng.below(11);
            let len = 1 + rng.below(20);
            let r = rng.below(len + 2);
            let (q, w) = (random(&mut rng, len * dim), random(&mut rng, len * dim));
            let zero = vec![0.0; len + 1];
            let want = dtw_reference(&q, &w, dim, len, r);
            let got = dtw_banded::<F8>(&q, &w, dim, len, r, &zero, f64::INFINITY, &mut s).unwrap();
            assert_eq!(got.to_bits(), want.to_bits(), "case {case}");
            assert_eq!(dtw_banded::<F8>(&q, &w, dim, len, r, &zero, want, &mut s), Some(want));
            if want > 0.0 {
                assert_eq!(dtw_banded::<F8>(&q, &w, dim, len, r, &zero, want * (1.0 - 1e-9), &mut s), None);
            }
        }
    }

    #[test]
    fn hand_computed() {
        // q = 0,1,2 ; w = 0,0,2: path (0,0),(1,0)|(1,1),(2,2): 0 + 1 + 0.
        let q = [0.0, 1.0, 2.0];
        let w = [0.0, 0.0, 2.0];
        let zero = [0.0; 4];
        let mut s = Scratch::default();
        assert_eq!(dtw_banded::<F8>(&q, &w, 1, 3, 1, &zero, f64::INFINITY, &mut s), Some(1.0));
        // Without warping (r = 0) the cost is the Euclidean one: 0 + 1 + 0.
        assert_eq!(dtw_banded::<F8>(&q, &w, 1, 3, 0, &zero, f64::INFINITY, &mut s), Some(1.0));
        // q = 0,1,2,2 ; w = 0,2,1,2: lockstep (r = 0) pays 0 + 1 + 1 + 0; with
        // r = 1 the path (q0,w0) (q1,w1) (q1,w2) (q2,w3) (q3,w3) pays 0 + 1 + 0 + 0 + 0.
        let (q3, w3) = ([0.0, 1.0, 2.0, 2.0], [0.0, 2.0, 1.0, 2.0]);
        assert_eq!(dtw_banded::<F8>(&q3, &w3, 1, 4, 0, &[0.0; 5], f64::INFINITY, &mut s), Some(2.0));
        assert_eq!(dtw_reference(&q3, &w3, 1, 4, 1), 1.0);
        assert_eq!(dtw_banded::<F8>(&q3, &w3, 1, 4, 1, &[0.0; 5], f64::INFINITY, &mut s), Some(1.0));
    }
}
