//! The baselines of §6.2: Nearest Centre (NC) and Nearest Neighbour (NN).
//! Both ignore the temporal order of the key-frames, which is why the paper
//! finds elastic match better.

use crate::elastic::d64;
use crate::kernel::{self, tile_rows, Job, Kern, Path, TILE};
use crate::Seq;

/// Mean of the rows, in f64.
fn centroid(s: &Seq) -> Vec<f64> {
    let mut c = vec![0.0f64; s.dim];
    for i in 0..s.len {
        for (acc, &v) in c.iter_mut().zip(s.row(i)) {
            *acc += v as f64;
        }
    }
    c.iter_mut().for_each(|v| *v /= s.len as f64);
    c
}

/// NC: the (weighted, Eq. 7) Euclidean distance of the key-frame centroids.
pub(crate) fn nc(a: &Seq, b: &Seq) -> f64 {
    let (ca, cb) = (centroid(a), centroid(b));
    ca.iter().zip(&cb).map(|(x, y)| (x - y) * (x - y)).sum::<f64>().sqrt()
}

/// NN: each key-frame's distance to the most similar key-frame of the other
/// motion, summed, symmetrised as ½(a→b + b→a) like Eq. 6 (with
/// `normalise`, each sum divided by its number of key-frames).
pub(crate) fn nn_on(path: Path, a: &Seq, b: &Seq, normalise: bool) -> f64 {
    struct J<'a>(&'a Seq, &'a Seq, bool, &'a mut (Vec<f32>, Vec<f32>));
    impl Job for J<'_> {
        type Out = f64;
        #[inline(always)]
        fn run<K: Kern>(self) -> f64 {
            nn_with::<K>(self.0, self.1, self.2, self.3)
        }
    }
    thread_local! {
        static SCRATCH: std::cell::RefCell<(Vec<f32>, Vec<f32>)> = Default::default();
    }
    SCRATCH.with(|s| kernel::run(path, J(a, b, normalise, &mut s.borrow_mut())))
}

#[inline(always)]
fn nn_with<K: Kern>(a: &Seq, b: &Seq, normalise: bool, s: &mut (Vec<f32>, Vec<f32>)) -> f64 {
    let (n, m, lp) = (a.len, b.len, b.len_pad);
    let (tile, col_min) = s;
    if tile.len() < TILE * lp {
        tile.resize(TILE * lp, 0.0);
    }
    col_min.clear();
    col_min.resize(m, f32::INFINITY);
    let mut sum_a = 0.0f64;
    let step = tile_rows(n);
    let mut i0 = 0;
    while i0 < n {
        let rows = step.min(n - i0);
        // SAFETY: i0 + rows ≤ n, equal dimensions (checked by the caller),
        // and the tile holds TILE × lp cells.
        unsafe { K::tile::<false>(a, i0, rows, b, tile) };
        for r in 0..rows {
            let d = &tile[r * lp..r * lp + m];
            let mut row_min = f32::INFINITY;
            for (cm, &v) in col_min.iter_mut().zip(d) {
                row_min = row_min.min(v);
                *cm = cm.min(v);
            }
            sum_a += row_min.sqrt() as f64;
        }
        i0 += rows;
    }
    let sum_b = col_min.iter().fold(0.0f64, |s, v| s + v.sqrt() as f64);
    let (sa, sb) = if normalise { (n as f64, m as f64) } else { (1.0, 1.0) };
    0.5 * (sum_a / sa + sum_b / sb)
}

/// NN written plainly in f64: the reference for tests.
pub fn nn_reference(a: &Seq, b: &Seq, normalise: bool) -> f64 {
    let one_way = |x: &Seq, y: &Seq| -> f64 {
        (0..x.len).map(|i| (0..y.len).map(|j| d64(x.row(i), y.row(j))).fold(f64::INFINITY, f64::min)).sum()
    };
    let (sa, sb) = if normalise { (a.len as f64, b.len as f64) } else { (1.0, 1.0) };
    0.5 * (one_way(a, b) / sa + one_way(b, a) / sb)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed() {
        let a = Seq::from_rows(&[[0.0, 0.0], [2.0, 0.0]]);
        let b = Seq::from_rows(&[[0.0, 3.0], [2.0, 3.0], [4.0, 3.0]]);
        // Centroids (1,0) and (2,3): √(1 + 9).
        assert!((nc(&a, &b) - 10f64.sqrt()).abs() < 1e-12);
        // a→b: 3 + 3; b→a: 3 + 3 + √(4+9).
        let want = 0.5 * (6.0 + 6.0 + 13f64.sqrt());
        assert!((nn_on(Path::best(), &a, &b, false) - want).abs() < 1e-6);
        assert!((nn_reference(&a, &b, false) - want).abs() < 1e-12);
        let want_n = 0.5 * (6.0 / 2.0 + (6.0 + 13f64.sqrt()) / 3.0);
        assert!((nn_on(Path::best(), &a, &b, true) - want_n).abs() < 1e-6);
        assert_eq!(nn_on(Path::best(), &a, &b, false).to_bits(), nn_on(Path::best(), &b, &a, false).to_bits());
        assert_eq!(nc(&a, &a), 0.0);
        assert_eq!(nn_on(Path::best(), &b, &b, true), 0.0);
    }
}
