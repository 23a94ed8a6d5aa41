//! A motion's frames prepared once for many matches.

use crate::kernel::PAD;
use crate::{Frames, MatchParams};
use motion_model::{body_rows, KeyframeRecord, LevelSel, Motion};

/// The frames of one motion at one level (or the full body), as the
/// distance functions read them: `len` rows of `dim` f32 values, row-major,
/// plus a transposed copy (`dim × len_pad`, zero-padded) for the vector
/// kernel. For the body the level weights are folded in once (each level's
/// values scaled by √w, `motion_model::body_rows`), so Eq. 7 becomes a plain
/// Euclidean distance. For a single level the features are used as they are:
/// one level has one weight, which would only scale every distance of that
/// level by the same factor and change no ranking — and it keeps `--metric
/// dtw` on a level equal to dtaidistance on the same rows.
#[derive(Clone, Debug, PartialEq)]
pub struct Seq {
    pub(crate) len: usize,
    pub(crate) dim: usize,
    pub(crate) len_pad: usize,
    pub(crate) rows: Vec<f32>,
    pub(crate) cols: Vec<f32>,
}

impl Seq {
    /// A sequence from feature rows (all of one length; at least one row).
    ///
    /// # Panics
    /// On no rows or ragged rows: inputs are validated before this point.
    pub fn from_rows<R: AsRef<[f64]>>(rows: &[R]) -> Seq {
        assert!(!rows.is_empty(), "a sequence needs at least one frame");
        let dim = rows[0].as_ref().len();
        let len = rows.len();
        let len_pad = len.div_ceil(PAD) * PAD;
        let mut flat = Vec::with_capacity(len * dim);
        let mut cols = vec![0.0f32; dim * len_pad];
        for (j, r) in rows.iter().enumerate() {
            let r = r.as_ref();
            assert_eq!(r.len(), dim, "ragged feature rows");
            for (k, &v) in r.iter().enumerate() {
                flat.push(v as f32);
                cols[k * len_pad + j] = v as f32;
            }
        }
        Seq { len, dim, len_pad, rows: flat, cols }
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.len
    }
    /// Always false: a sequence has at least one frame.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// Feature dimension.
    pub fn dim(&self) -> usize {
        self.dim
    }
    /// Frame `i` (weights folded in).
    pub fn row(&self, i: usize) -> &[f32] {
        &self.rows[i * self.dim..(i + 1) * self.dim]
    }
}

/// Prepares the frames of `motion` that `params.frames` selects (its
/// key-frames for `sel` by default, or all frames) at level `sel`.
///
/// # Panics
/// If the motion or the key-frames are invalid (`Motion::validate`,
/// `KeyframeRecord::validate`); the loaders check both first.
pub fn prepare(motion: &Motion, kf: &KeyframeRecord, sel: LevelSel, params: &MatchParams) -> Seq {
    let all: Vec<usize>;
    let frames: &[usize] = match params.frames {
        Frames::Keyframes => kf.get(sel),
        Frames::All => {
            all = (0..motion.frames).collect();
            &all
        }
    };
    match sel {
        LevelSel::Body => Seq::from_rows(&body_rows(motion, &params.weights, Some(frames))),
        LevelSel::Level(l) => {
            let feats = motion.level(l);
            let rows: Vec<&[f64]> = frames.iter().map(|&f| feats[f].as_slice()).collect();
            Seq::from_rows(&rows)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transposed_copy_matches_rows_and_pads_with_zero() {
        let s = Seq::from_rows(&[vec![1.0, 2.0], vec![3.0, 4.0], vec![5.0, 6.0]]);
        assert_eq!((s.len(), s.dim(), s.len_pad), (3, 2, PAD));
        assert_eq!(s.row(1), &[3.0, 4.0]);
        assert_eq!(&s.cols[..3], &[1.0, 3.0, 5.0]);
        assert_eq!(&s.cols[PAD..PAD + 3], &[2.0, 4.0, 6.0]);
        assert!(s.cols[3..PAD].iter().all(|&v| v == 0.0));
    }
}
