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

/// `Σ_k term(a_k, b_k, c_k)` over the dimensions of `a` in f32: term k added
/// to lane k mod [`LANES`] in increasing k, the lanes folded in a fixed
/// order. Rounding is monotone, so termwise smaller terms give a sum that
/// is no larger. Whole chunks of 8 values at a time, which the compiler
/// turns into vector instructions (one 256-bit register, or two 128-bit
/// ones) without changing the order of any sum.
#[inline(always)]
pub fn lanes_sum(a: &[f32], b: &[f32], c: &[f32], term: impl Fn(f32, f32, f32) -> f32) -> f32 {
    let (b, c) = (&b[..a.len()], &c[..a.len()]);
    let mut acc = [0.0f32; LANES];
    let (ca, cb, cc) = (a.chunks_exact(LANES), b.chunks_exact(LANES), c.chunks_exact(LANES));
    let (ra, rb, rc) = (ca.remainder(), cb.remainder(), cc.remainder());
    for ((x, y), z) in ca.zip(cb).zip(cc) {
        for l in 0..LANES {
            acc[l] += term(x[l], y[l], z[l]);
        }
    }
    for (l, ((&x, &y), &z)) in ra.iter().zip(rb).zip(rc).enumerate() {
        acc[l] += term(x, y, z);
    }
    fold(acc)
}

/// Squared distance of `x` to the box `[lo, up]`, dimension by dimension
/// (at most one side is outside, so one square per dimension; written with
/// comparisons rather than `f32::max`, whose NaN rule keeps it scalar).
#[inline(always)]
pub fn sq_dist_to_box(x: &[f32], lo: &[f32], up: &[f32]) -> f32 {
    lanes_sum(x, lo, up, |x, lo, up| {
        let (above, below) = (x - up, lo - x);
        let d = if above > below { above } else { below };
        let d = if d > 0.0 { d } else { 0.0 };
        d * d
    })
}

/// The envelope of `rows` (`n × dim`, row-major) with radius `r`:
/// `(lower, upper)`, each `n × dim`, `upper[j][k] = max{rows[t][k] : |t − j| ≤ r}`
/// (and min for `lower`). Two windows of radius a ≥ r/2 centred r − a
/// before and after j cover the one of radius r around j (clamped at the
/// ends, each stays inside it), so radius r comes from radius ⌈r/2⌉ in one
/// pass: O(n·dim·log r), whole rows at a time.
pub fn envelope(rows: &[f32], dim: usize, r: usize) -> (Vec<f32>, Vec<f32>) {
    let n = rows.len().checked_div(dim).unwrap_or(0);
    if r == 0 || n <= 1 {
        return (rows.to_vec(), rows.to_vec());
    }
    let (shift, (lo, up)) =
        if r == 1 { (1, (rows.to_vec(), rows.to_vec())) } else { (r / 2, envelope(rows, dim, r - r / 2)) };
    // r == 1: the rows themselves (radius 0) one before and after, and the row itself.
    let mut lower = lo.clone();
    let mut upper = up.clone();
    for j in 0..n {
        let out = j * dim..(j + 1) * dim;
        for c in [j.saturating_sub(shift), (j + shift).min(n - 1)] {
            let src = c * dim..(c + 1) * dim;
            for ((l, u), (&a, &b)) in
                lower[out.clone()].iter_mut().zip(&mut upper[out.clone()]).zip(lo[src.clone()].iter().zip(&up[src]))
            {
                *l = l.min(a);
                *u = u.max(b);
            }
        }
    }
    (lower, upper)
}

/// LB_Kim: the first and the last cell, which every path holds (one cell
/// when the sequences have one frame). `q` and `w` have `len` rows.
#[inline(always)]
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
#[inline(always)]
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
        for case in 0..200 {
            let dim = 1 + rng.below(5);
            let n = 1 + rng.below(40);
            let r = if case % 5 == 0 { rng.below(60) } else { rng.below(8) };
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
