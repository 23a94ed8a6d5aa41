//! A motion's frames as the search reads them: f32 rows with the level
//! weights folded in (`motion_model::body_rows`, as `elastic` prepares its
//! sequences), picked at a common frame rate.

use motion_model::{body_rows, LevelWeights, Motion};

/// `len` rows of `dim` f32 values, row-major, and for each row the source
/// frame it was taken from.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub dim: usize,
    pub rows: Vec<f32>,
    /// Source frame (0-based, in the motion's own numbering) of each row.
    pub frames: Vec<usize>,
}

impl Series {
    /// Rows as given, one per source frame (tests, hand-built series).
    ///
    /// # Panics
    /// On ragged rows.
    pub fn from_rows<R: AsRef<[f64]>>(rows: &[R]) -> Series {
        let dim = rows.first().map_or(0, |r| r.as_ref().len());
        let mut flat = Vec::with_capacity(rows.len() * dim);
        for r in rows {
            assert_eq!(r.as_ref().len(), dim, "ragged feature rows");
            flat.extend(r.as_ref().iter().map(|&v| v as f32));
        }
        Series { dim, rows: flat, frames: (0..rows.len()).collect() }
    }

    /// The full-body rows of `motion` (each level scaled by √w) at `rate`
    /// frames per second (see [`pick_frames`]).
    pub fn from_motion(motion: &Motion, weights: &LevelWeights, rate: Option<f64>) -> Series {
        let frames = pick_frames(motion.frames, motion.fps, rate);
        let mut s = Series::from_rows(&body_rows(motion, weights, Some(&frames)));
        s.frames = frames;
        s
    }

    pub fn len(&self) -> usize {
        self.frames.len()
    }
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }
    pub fn row(&self, i: usize) -> &[f32] {
        &self.rows[i * self.dim..(i + 1) * self.dim]
    }

    /// `len` rows resampled evenly from this series by linear interpolation
    /// (row `i` at position `i·(n−1)/(len−1)`); the same series for `len = n`.
    /// The frames of the result are those of the nearest source rows.
    pub fn resampled(&self, len: usize) -> Series {
        let n = self.len();
        if len == n || n == 0 {
            return self.clone();
        }
        let mut rows = Vec::with_capacity(len * self.dim);
        let mut frames = Vec::with_capacity(len);
        for i in 0..len {
            let x = if len == 1 { 0.0 } else { i as f64 * (n - 1) as f64 / (len - 1) as f64 };
            let lo = (x.floor() as usize).min(n - 1);
            let hi = (lo + 1).min(n - 1);
            let t = (x - lo as f64) as f32;
            let (a, b) = (self.row(lo), self.row(hi));
            rows.extend(a.iter().zip(b).map(|(&p, &q)| p + t * (q - p)));
            frames.push(self.frames[if t < 0.5 { lo } else { hi }]);
        }
        Series { dim: self.dim, rows, frames }
    }
}

/// The source frames kept at `rate` frames per second: frame `round(k·fps/rate)`
/// for k = 0, 1, … up to the last frame. `None`, or a rate at or above the
/// motion's own, keeps every frame (the search never invents frames).
pub fn pick_frames(frames: usize, fps: f64, rate: Option<f64>) -> Vec<usize> {
    match rate {
        Some(r) if r < fps && frames > 0 => {
            let step = fps / r;
            let last = ((frames - 1) as f64 / step + 1e-9).floor() as usize;
            (0..=last).map(|k| ((k as f64 * step).round() as usize).min(frames - 1)).collect()
        }
        _ => (0..frames).collect(),
    }
}

/// Squared Euclidean distance of two rows in f32: the cell cost of the DTW
/// and of the sketch match. Dimension k is summed in lane k mod 8, the lanes
/// folded in one fixed order ([`crate::bounds::lanes_sum`]), as every lower
/// bound sums its terms, so a bound and the cell it bounds round alike.
#[inline]
pub fn sq_dist(a: &[f32], b: &[f32]) -> f32 {
    let b = &b[..a.len()];
    crate::bounds::lanes_sum(a.len(), |k| {
        let d = a[k] - b[k];
        d * d
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_are_picked_at_the_rate_and_never_invented() {
        assert_eq!(pick_frames(25, 120.0, Some(10.0)), vec![0, 12, 24]);
        assert_eq!(pick_frames(24, 120.0, Some(10.0)), vec![0, 12]);
        assert_eq!(pick_frames(4, 30.0, Some(60.0)), vec![0, 1, 2, 3]);
        assert_eq!(pick_frames(4, 30.0, None), vec![0, 1, 2, 3]);
        assert_eq!(pick_frames(7, 25.0, Some(10.0)), vec![0, 3, 5]);
        assert_eq!(pick_frames(1, 120.0, Some(10.0)), vec![0]);
    }

    #[test]
    fn resampling_interpolates_and_keeps_the_ends() {
        let s = Series::from_rows(&[[0.0], [1.0], [2.0]]);
        let r = s.resampled(5);
        assert_eq!(r.rows, vec![0.0, 0.5, 1.0, 1.5, 2.0]);
        assert_eq!(r.frames, vec![0, 1, 1, 2, 2]);
        assert_eq!(s.resampled(3), s);
        assert_eq!(s.resampled(2).rows, vec![0.0, 2.0]);
    }
}
