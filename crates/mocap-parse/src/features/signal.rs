//! Per-frame signal helpers shared by the feature families.

use std::f64::consts::TAU;
use std::ops::{Add, Mul, Sub};

/// Central differences `(x[f+1] − x[f−1]) · rate / 2`, one-sided at the
/// ends, zero for one sample.
pub fn derivative<T>(x: &[T], rate: f64) -> Vec<T>
where
    T: Copy + Sub<Output = T> + Mul<f64, Output = T> + Default,
{
    let n = x.len();
    (0..n)
        .map(|f| {
            if n < 2 {
                T::default()
            } else if f == 0 {
                (x[1] - x[0]) * rate
            } else if f == n - 1 {
                (x[n - 1] - x[n - 2]) * rate
            } else {
                (x[f + 1] - x[f - 1]) * (rate * 0.5)
            }
        })
        .collect()
}

/// Removes 2π jumps so consecutive angles differ by less than π.
pub fn unwrap_angles(a: &mut [f64]) {
    for i in 1..a.len() {
        let mut d = a[i] - a[i - 1];
        d -= TAU * (d / TAU).round();
        a[i] = a[i - 1] + d;
    }
}

/// Gaussian-weighted local linear smoothing: each sample is replaced by
/// the value at its own time of the straight line fitted, by least squares
/// with Gaussian weights of standard deviation `sigma` samples (cut at 4σ),
/// to the samples around it. Inside the signal this is a Gaussian blur with
/// the trend kept; near the ends the fit simply has fewer samples, so a
/// steady turn or a steady speed comes out unchanged right up to the ends
/// (a blur that holds the end value flattens it there, one that reflects
/// the signal about its end value doubles the end sample's noise; measured
/// in docs/retrieval.md). `sigma ≤ 0` returns `x` unchanged.
pub fn gaussian_smooth<T>(x: &[T], sigma: f64) -> Vec<T>
where
    T: Copy + Add<Output = T> + Mul<f64, Output = T> + Default,
{
    if !(sigma > 0.0) || x.len() < 2 {
        return x.to_vec();
    }
    let radius = (4.0 * sigma + 0.5) as isize;
    let weight: Vec<f64> = (-radius..=radius).map(|k| (-0.5 * (k as f64 / sigma).powi(2)).exp()).collect();
    let last = x.len() as isize - 1;
    (0..=last)
        .map(|i| {
            let (mut s0, mut s1, mut s2) = (0.0, 0.0, 0.0);
            let (mut t0, mut t1) = (T::default(), T::default());
            for k in (-radius).max(-i)..=radius.min(last - i) {
                let (w, t, v) = (weight[(k + radius) as usize], k as f64, x[(i + k) as usize]);
                s0 += w;
                s1 += w * t;
                s2 += w * t * t;
                t0 = t0 + v * w;
                t1 = t1 + v * (w * t);
            }
            // The line's value at t = 0; a single sample in reach (det = 0)
            // leaves the weighted mean.
            let det = s0 * s2 - s1 * s1;
            if det > 1e-12 * s0 * s0 {
                t0 * (s2 / det) + t1 * (-s1 / det)
            } else {
                t0 * (1.0 / s0)
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_are_central_inside_and_one_sided_at_the_ends() {
        let d = derivative(&[0.0, 1.0, 4.0, 9.0], 2.0);
        assert_eq!(d, vec![2.0, 4.0, 8.0, 10.0]);
        assert_eq!(derivative(&[3.0], 30.0), vec![0.0]);
    }

    #[test]
    fn gaussian_matches_a_weighted_least_squares_line() {
        // For each i: numpy.polyfit over |t| ≤ 4 with weights
        // sqrt(exp(-t²/2)), evaluated at t = 0.
        let want = [-0.0565330105, 0.2196354609, 0.4140143833, 0.4173521218, 0.9600534614, 2.2184500641, 3.2069477125];
        let got = gaussian_smooth(&[0.0, 0.0, 1.0, 0.0, 0.0, 3.0, 3.0], 1.0);
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() < 1e-7, "{got:?}");
        }
        // A line stays the line, even where the kernel passes the ends and
        // the signal is shorter than the kernel; σ = 0 is the identity.
        let line: Vec<f64> = (0..5).map(|i| 1.0 + 0.5 * i as f64).collect();
        let got = gaussian_smooth(&line, 3.0);
        assert!(got.iter().zip(&line).all(|(g, l)| (g - l).abs() < 1e-12), "{got:?}");
        assert_eq!(gaussian_smooth(&[1.0, 5.0], 0.0), vec![1.0, 5.0]);
    }

    #[test]
    fn unwrapping_removes_full_turns() {
        let mut a = vec![3.0, -3.0, 3.1, -3.1];
        unwrap_angles(&mut a);
        assert!(a.windows(2).all(|w| (w[1] - w[0]).abs() < 1.0), "{a:?}");
    }
}
