//! The exact lower bounds of the cascade (UCR Suite, Rakthanmanon et al.,
//! KDD 2012), written for multivariate frames: the cost of a banded DTW
//! path is a sum of squared Euclidean frame distances, and every bound
//! below sums cells or per-dimension terms that no path can avoid.
//!
//! * **LB_Kim** ([`lb_kim`]): every path starts at the first cells of both
//!   sequences and ends at the last ones, so `d²(q₀, w₀) + d²(q₋₁, w₋₁)`.
//! * **LB_Keogh** ([`lb_keogh`]): with a band of radius r, frame j of one
//!   sequence is only matched to frames within ±r of j of the other; the
//!   per-dimension envelope `[min, max]` of those frames ([`envelope`]) gives
//!   each dimension's least possible squared difference, and every frame j
//!   is on the path at least once. Used both ways (window against the
//!   query's envelope, and query against the window's).
//!
//! Each term is computed in f32 with the same lane structure and order as
//! the DTW's cell cost ([`crate::series::sq_dist`]), so a term is never
//! above the cell it bounds after rounding either; the sums over frames are
//! f64, as the DTW's.

/// Lanes of the f32 sums: the dimension k goes to lane k mod 8, the lanes
/// are folded in one fixed order. Both the cell cost and the bounds use it.
pub const LANES: usize = 8;

#[inline(always)]
fn fold(a: [f32; LANES]) -> f32 {
    ((a[0] + a[4]) + (a[1] + a[5])) + ((a[2] + a[6]) + (a[3] + a[7]))
}

/// `Σ_k term(k)` for k < n in f32: term k added to lane k mod [`LANES`] in
/// increasing k, the lanes folded in a fixed order. Rounding is monotone, so
/// termwise smaller terms give a sum that is no larger.
#[inline(always)]
pub fn lanes_sum(n: usize, term: impl Fn(usize) -> f32) -> f32 {
    let mut acc = [0.0f32; LANES];
    let full = n / LANES * LANES;
    let mut k = 0;
    while k < full {
        for (l, a) in acc.iter_mut().enumerate() {
            *a += term(k + l);
        }
        k += LANES;
    }
    for (l, a) in acc.iter_mut().enumerate().take(n - full) {
        *a += term(full + l);
    }
    fold(acc)
}

/// Squared distance of `x` to the box `[lo, up]`, dimension by dimension.
#[inline]
pub fn sq_dist_to_box(x: &[f32], lo: &[f32], up: &[f32]) -> f32 {
    let (lo, up) = (&lo[..x.len()], &up[..x.len()]);
    lanes_sum(x.len(), |k| {
        let above = (x[k] - up[k]).max(0.0);
        let below = (lo[k] - x[k]).max(0.0);
        above * above + below * below
    })
}

/// The envelope of `rows` (`n × dim`, row-major) with radius `r`:
/// `(lower, upper)`, each `n × dim`, `upper[j][k] = max{rows[t][k] : |t − j| ≤ r}`
/// (and min for `lower`). Monotone deques: O(n·dim) whatever r.
pub fn envelope(rows: &[f32], dim: usize, r: usize) -> (Vec<f32>, Vec<f32>) {
    let n = rows.len().checked_div(dim).unwrap_or(0);
    let mut lower = vec![0.0f32; rows.len()];
    let mut upper = vec![0.0f32; rows.len()];
    let mut dq_max = std::collections::VecDeque::with_capacity(2 * r + 2);
    let mut dq_min = std::collections::VecDeque::with_capacity(2 * r + 2);
    for k in 0..dim {
        let v = |t: usize| rows[t * dim + k];
        dq_max.clear();
        dq_min.clear();
        // Frame t enters when the centre j = t − r is reached.
        for t in 0..n + r {
            if t < n {
                while dq_max.back().is_some_and(|&b| v(b) <= v(t)) {
                    dq_max.pop_back();
                }
                dq_max.push_back(t);
                while dq_min.back().is_some_and(|&b| v(b) >= v(t)) {
                    dq_min.pop_back();
                }
                dq_min.push_back(t);
            }
            if t < r {
                continue;
            }
            let j = t - r;
            while dq_max.front().is_some_and(|&f| f + r < j) {
                dq_max.pop_front();
            }
            while dq_min.front().is_some_and(|&f| f + r < j) {
                dq_min.pop_front();
            }
            upper[j * dim + k] = v(*dq_max.front().expect("the centre itself is in the window"));
            lower[j * dim + k] = v(*dq_min.front().expect("the centre itself is in the window"));
        }
    }
    (lower, upper)
}

/// LB_Kim: the first and the last cell, which every path holds (one cell
/// when the sequences have one frame). `q` and `w` have `len` rows.
#[inline]
pub fn lb_kim(q: &[f32], w: &[f32], dim: usize, len: usize) -> f64 {
    let first = crate::series::sq_dist(&q[..dim], &w[..dim]) as f64;
    if len < 2 {
        return first;
    }
    let a = (len - 1) * dim;
    first + crate::series::sq_dist(&q[a..a + dim], &w[a..a + dim]) as f64
}

/// LB_Keogh of `x` (`len` rows) against the envelope `(lo, up)` (rows
/// aligned with `x`): `Σ_j d²(x_j, box_j)`. Each frame's term is written to
/// `terms` (for the cumulative bound of the DTW's early abandoning). Stops
/// and returns `None` as soon as the sum exceeds `bound`.
pub fn lb_keogh(x: &[f32], lo: &[f32], up: &[f32], dim: usize, bound: f64, terms: &mut [f64]) -> Option<f64> {
    let mut sum = 0.0f64;
    for j in 0..terms.len() {
        let a = j * dim;
        let t = sq_dist_to_box(&x[a..a + dim], &lo[a..a + dim], &up[a..a + dim]) as f64;
        terms[j] = t;
        sum += t;
        if sum > bound {
            return None;
        }
    }
    Some(sum)
}

#[cfg(test)]
mod tests {
    use super::*;
    use motion_model::rng::SplitMix64;

    #[test]
    fn envelope_equals_the_definition() {
        let mut rng = SplitMix64::new(4);
        for case in 0..50 {
            let dim = 1 + rng.below(5);
            let n = 1 + rng.below(40);
            let r = rng.below(8);
            let rows: Vec<f32> = (0..n * dim).map(|_| rng.normal() as f32).collect();
            let (lo, up) = envelope(&rows, dim, r);
            for j in 0..n {
                for k in 0..dim {
                    let win = (j.saturating_sub(r)..(j + r + 1).min(n)).map(|t| rows[t * dim + k]);
                    let (mn, mx) = win.fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
                    assert_eq!((lo[j * dim + k], up[j * dim + k]), (mn, mx), "case {case}");
                }
            }
        }
    }

    #[test]
    fn box_distance_is_zero_inside_and_per_dimension_outside() {
        let lo = [0.0, 0.0, -1.0];
        let up = [1.0, 1.0, 1.0];
        assert_eq!(sq_dist_to_box(&[0.5, 1.0, 0.0], &lo, &up), 0.0);
        assert_eq!(sq_dist_to_box(&[2.0, -3.0, 0.0], &lo, &up), 1.0 + 9.0);
        let mut terms = [0.0; 2];
        let x = [2.0, 0.0, 0.0, 0.0, 0.0, 3.0];
        let (lo2, up2) = ([lo, lo].concat(), [up, up].concat());
        assert_eq!(lb_keogh(&x, &lo2, &up2, 3, f64::INFINITY, &mut terms), Some(5.0));
        assert_eq!(terms, [1.0, 4.0]);
        assert_eq!(lb_keogh(&x, &lo2, &up2, 3, 2.0, &mut terms), None);
    }
}
