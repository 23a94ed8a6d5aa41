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
//!   is on the path at least once. The cascade bounds the window against
//!   the query's envelope.
//!
//! Each term is computed in f32 with the same lane structure and order as
//! the DTW's cell cost ([`crate::series::sq_dist`]), so a term is never
//! above the cell it bounds after rounding either; the sums over frames are
//! f64, as the DTW's.

/// Lanes of the f32 sums: the dimension k goes to lane k mod 8, the lanes
/// are folded in one fixed order. Both the cell cost and the bounds use it.
pub use crate::lanes::LANES;
use crate::lanes::{Lane, Simd, Term, F8};

/// `Σ_k term(a_k, b_k, c_k)` over the dimensions of `a` in f32: term k added
/// to lane k mod [`LANES`] in increasing k, the lanes folded in a fixed
/// order ([`F8::fold`]). Rounding is monotone, so termwise smaller terms
/// give a sum that is no larger.
#[inline(always)]
pub fn lanes_sum<T: Term>(a: &[f32], b: &[f32], c: &[f32]) -> f32 {
    lanes_sums::<F8, 1, T>([a], [b], [c])[0]
}

/// `R` sums of [`lanes_sum`] at once, each in its own order: the same bits
/// as `R` calls. One sum is a chain of dependent additions (one a chunk);
/// `R` independent chains let the CPU overlap them, which one call at a
/// time does not (the DTW's cells and the bounds' frames were bound by that
/// latency). Any [`Simd`] gives the same bits.
#[inline(always)]
pub fn lanes_sums<V: Simd, const R: usize, T: Term>(a: [&[f32]; R], b: [&[f32]; R], c: [&[f32]; R]) -> [f32; R] {
    let n = a[0].len();
    for r in 0..R {
        assert!(a[r].len() == n && b[r].len() >= n && c[r].len() >= n, "rows of one length");
    }
    let whole = n - n % LANES;
    let mut acc = [V::zero(); R];
    let mut k = 0;
    while k < whole {
        for r in 0..R {
            // SAFETY: k + 8 ≤ whole ≤ n ≤ every row's length (asserted).
            let (x, y, z) = unsafe { (V::load_at(a[r], k), V::load_at(b[r], k), V::load_at(c[r], k)) };
            acc[r] = acc[r] + T::at(x, y, z);
        }
        k += LANES;
    }
    let mut out = [0.0; R];
    for r in 0..R {
        // The last values one lane at a time (loading them padded costs more).
        let mut lanes = acc[r].lanes();
        for l in 0..n - whole {
            let k = whole + l;
            lanes[l] += T::at(a[r][k], b[r][k], c[r][k]);
        }
        out[r] = crate::lanes::fold(lanes);
    }
    out
}

/// Squared distance of `x` to the box `[lo, up]`, dimension by dimension
/// (at most one side is outside, so one square per dimension; written with
/// comparisons rather than `f32::max`, whose NaN rule keeps it scalar).
#[inline(always)]
pub fn sq_dist_to_box(x: &[f32], lo: &[f32], up: &[f32]) -> f32 {
    lanes_sum::<BoxTerm>(x, lo, up)
}

/// Lane by lane, the squared distance to the box's side (0 inside).
struct BoxTerm;
impl Term for BoxTerm {
    #[inline(always)]
    fn at<T: Lane>(x: T, lo: T, up: T) -> T {
        let d = (x - up).max(lo - x).max(T::zero());
        d * d
    }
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
pub fn lb_kim<V: Simd>(q: &[f32], w: &[f32], dim: usize, len: usize) -> f64 {
    let first = crate::series::sq_dists::<V, 1>([&q[..dim]], &w[..dim])[0] as f64;
    if len < 2 {
        return first;
    }
    let a = (len - 1) * dim;
    first + crate::series::sq_dists::<V, 1>([&q[a..a + dim]], &w[a..a + dim])[0] as f64
}

/// LB_Keogh of `x` (`len` rows) against the envelope `(lo, up)` (rows
/// aligned with `x`): `Σ_j d²(x_j, box_j)`. Each frame's term is written to
/// `terms` (for the cumulative bound of the DTW's early abandoning). Stops
/// and returns `None` as soon as the sum exceeds `bound`.
#[inline(always)]
pub fn lb_keogh<V: Simd>(x: &[f32], lo: &[f32], up: &[f32], dim: usize, bound: f64, terms: &mut [f64]) -> Option<f64> {
    /// Frames whose terms are summed together (independent chains).
    const GROUP: usize = 4;
    let n = terms.len();
    fn row(v: &[f32], j: usize, dim: usize) -> &[f32] {
        &v[j * dim..(j + 1) * dim]
    }
    let mut sum = 0.0f64;
    let mut j = 0;
    while j + GROUP <= n {
        let rows = |v| [row(v, j, dim), row(v, j + 1, dim), row(v, j + 2, dim), row(v, j + 3, dim)];
        let t = lanes_sums::<V, GROUP, BoxTerm>(rows(x), rows(lo), rows(up));
        // Terms are ≥ 0: a sum past `bound` after a group was past it after
        // one of its frames, so checking per group returns the same.
        for (g, &t) in t.iter().enumerate() {
            terms[j + g] = t as f64;
            sum += t as f64;
        }
        if sum > bound {
            return None;
        }
        j += GROUP;
    }
    for j in j..n {
        let t = lanes_sums::<V, 1, BoxTerm>([row(x, j, dim)], [row(lo, j, dim)], [row(up, j, dim)])[0] as f64;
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
    fn grouped_sums_and_bounds_equal_one_at_a_time() {
        let mut rng = SplitMix64::new(11);
        for case in 0..200 {
            let dim = 1 + rng.below(40);
            let n = 1 + rng.below(13);
            let v = |rng: &mut SplitMix64| -> Vec<f32> { (0..n * dim).map(|_| rng.normal() as f32).collect() };
            let (x, a, b) = (v(&mut rng), v(&mut rng), v(&mut rng));
            let (lo, up): (Vec<f32>, Vec<f32>) = a.iter().zip(&b).map(|(&p, &q)| (p.min(q), p.max(q))).unzip();
            let row = |v: &[f32], j: usize| v[j * dim..(j + 1) * dim].to_vec();
            // Each frame's term, and the sum in frame order, by the one-row functions.
            let want: Vec<f64> =
                (0..n).map(|j| sq_dist_to_box(&row(&x, j), &row(&lo, j), &row(&up, j)) as f64).collect();
            let total = want.iter().fold(0.0, |s, t| s + t);
            let mut terms = vec![0.0; n];
            assert_eq!(
                lb_keogh::<F8>(&x, &lo, &up, dim, f64::INFINITY, &mut terms).map(f64::to_bits),
                Some(total.to_bits())
            );
            assert_eq!(terms, want, "case {case}");
            assert_eq!(lb_keogh::<F8>(&x, &lo, &up, dim, total * (1.0 - 1e-6), &mut terms), None, "case {case}");
            // Four squared distances at once are the four one at a time.
            let rows = [row(&x, 0), row(&a, 0), row(&b, 0), row(&lo, 0)];
            let four = crate::series::sq_dists::<F8, 4>([&rows[0], &rows[1], &rows[2], &rows[3]], &row(&up, 0));
            for (r, got) in rows.iter().zip(four) {
                assert_eq!(got.to_bits(), crate::series::sq_dist(r, &row(&up, 0)).to_bits(), "case {case}");
            }
        }
    }

    /// Lane k mod 8 in increasing k, folded as documented: the order the
    /// bounds rely on, written out plainly.
    #[test]
    fn a_lane_sum_is_the_documented_order() {
        let mut rng = SplitMix64::new(12);
        for _ in 0..100 {
            let dim = 1 + rng.below(30);
            let a: Vec<f32> = (0..dim).map(|_| rng.normal() as f32).collect();
            let b: Vec<f32> = (0..dim).map(|_| rng.normal() as f32).collect();
            let mut lanes = [0.0f32; LANES];
            for k in 0..dim {
                lanes[k % LANES] += (a[k] - b[k]) * (a[k] - b[k]);
            }
            let l = lanes;
            let want = ((l[0] + l[4]) + (l[1] + l[5])) + ((l[2] + l[6]) + (l[3] + l[7]));
            assert_eq!(crate::series::sq_dist(&a, &b).to_bits(), want.to_bits());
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
        assert_eq!(lb_keogh::<F8>(&x, &lo2, &up2, 3, f64::INFINITY, &mut terms), Some(5.0));
        assert_eq!(terms, [1.0, 4.0]);
        assert_eq!(lb_keogh::<F8>(&x, &lo2, &up2, 3, 2.0, &mut terms), None);
    }
}
