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

/// Gaussian smoothing with standard deviation `sigma` samples, the kernel
/// cut at 4σ. Past each end the signal is continued by point reflection
/// about its end value (`x[−k] = 2·x[0] − x[k]`), so a linear trend — a
/// steady turn, a steady speed — comes out unchanged right up to the ends,
/// where holding the end value would flatten it (tested against numpy's
/// odd-reflect padding). `sigma ≤ 0` returns `x` unchanged.
pub fn gaussian_smooth<T>(x: &[T], sigma: f64) -> Vec<T>
where
    T: Copy + Add<Output = T> + Mul<f64, Output = T> + Default,
{
    if !(sigma > 0.0) || x.len() < 2 {
        return x.to_vec();
    }
    let radius = (4.0 * sigma + 0.5) as isize;
    let kernel: Vec<f64> = (-radius..=radius).map(|k| (-0.5 * (k as f64 / sigma).powi(2)).exp()).collect();
    let total: f64 = kernel.iter().sum();
    let last = x.len() as isize - 1;
    // Repeated point reflections about the two ends: exact for a line,
    // whatever the signal's length against the kernel's.
    let at = |mut i: isize| -> T {
        let (mut sign, mut off) = (1.0, T::default());
        loop {
            if i < 0 {
                off = off + x[0] * (2.0 * sign);
                i = -i;
            } else if i > last {
                off = off + x[last as usize] * (2.0 * sign);
                i = 2 * last - i;
            } else {
                return off + x[i as usize] * sign;
            }
            sign = -sign;
        }
    };
    (0..=last)
        .map(|i| {
            let mut acc = T::default();
            for (k, w) in (-radius..=radius).zip(&kernel) {
                acc = acc + at(i + k) * (w / total);
            }
            acc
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
    fn gaussian_matches_numpy_odd_reflection() {
        // k = exp(-k²/2), |k| ≤ 4, normalised; np.convolve(np.pad(x, 4,
        // mode="reflect", reflect_type="odd"), k, "valid")
        let want = [0.0000000000, 0.2379410759, 0.4125067155, 0.4176419047, 0.9559774153, 2.1165441424, 3.0000000000];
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
