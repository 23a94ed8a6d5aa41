//! A motion's frames as the search reads them: f32 rows in a
//! [`Layout`] (the columns compared, weights folded in, as `elastic`
//! prepares its sequences), picked at a common frame rate.

use crate::columns::{turn, Layout};
use motion_model::Motion;
use std::ops::Range;

/// `len` rows of `dim` f32 values, row-major, and for each row the source
/// frame it was taken from.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub dim: usize,
    pub rows: Vec<f32>,
    /// Source frame (0-based, in the motion's own numbering) of each row.
    pub frames: Vec<usize>,
    /// The path columns, when the rows hold them: they start again at each
    /// window ([`Series::window`]).
    pub path: Option<Path>,
    /// The shape columns, when the rows hold them: made again for each
    /// window ([`Series::window`]).
    pub shape: Option<Shape>,
}

/// Where a series' path columns are, and the heading they turn by.
#[derive(Clone, Debug, PartialEq)]
pub struct Path {
    /// Row column of x; z is the next.
    pub col: usize,
    /// Per row, the heading relative to the motion's first frame (rad).
    pub heading: Vec<f64>,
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
        Series { dim, rows: flat, frames: (0..rows.len()).collect(), path: None, shape: None }
    }

    /// The rows of `motion` in `layout` at `rate` frames per second (see
    /// [`pick_frames`]).
    pub fn from_motion(motion: &Motion, layout: &Layout, rate: Option<f64>) -> Series {
        let frames = pick_frames(motion.frames, motion.fps, rate);
        let mut rows = Vec::with_capacity(frames.len() * layout.dim());
        for &f in &frames {
            layout.push_row(motion, f, &mut rows);
        }
        let path = layout.path.map(|col| {
            let h = layout.heading(motion).expect("a layout with a path has a heading");
            Path { col, heading: frames.iter().map(|&f| h[f]).collect() }
        });
        let shape = layout.shape.as_ref().map(|sl| {
            let pos = frames.iter().flat_map(|&f| sl.positions.iter().map(move |&(l, c)| motion.level(l)[f][c] as f32));
            Shape::new(sl.cols.clone(), sl.positions.len(), pos.collect())
        });
        Series { dim: layout.dim(), rows, frames, path, shape }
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

    /// Rows `range` as a series of their own, as if the motion began and
    /// ended there: the path columns (if any) re-expressed from the first of
    /// them, the shape columns (if any) made from them alone.
    pub fn window(&self, range: Range<usize>) -> Series {
        let rows = self.window_rows(range.clone());
        let path = self.path.as_ref().map(|p| Path {
            col: p.col,
            heading: p.heading[range.clone()].iter().map(|h| h - p.heading[range.start]).collect(),
        });
        let shape = self.shape.as_ref().map(|sh| sh.window(range.clone()));
        Series { dim: self.dim, rows, frames: self.frames[range].to_vec(), path, shape }
    }

    /// The rows of [`Series::window`] alone: what a window is matched on.
    pub(crate) fn window_rows(&self, range: Range<usize>) -> Vec<f32> {
        let mut rows = self.rows[range.start * self.dim..range.end * self.dim].to_vec();
        if let Some(p) = &self.path {
            p.restart(&mut rows, self.dim, &self.rows[range.start * self.dim..], p.heading[range.start]);
        }
        if let Some(sh) = &self.shape {
            sh.standardise(&mut rows, self.dim, range);
        }
        rows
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
        let mut heading = Vec::with_capacity(len);
        for i in 0..len {
            let x = if len == 1 { 0.0 } else { i as f64 * (n - 1) as f64 / (len - 1) as f64 };
            let lo = (x.floor() as usize).min(n - 1);
            let hi = (lo + 1).min(n - 1);
            let t = (x - lo as f64) as f32;
            let (a, b) = (self.row(lo), self.row(hi));
            rows.extend(a.iter().zip(b).map(|(&p, &q)| p + t * (q - p)));
            frames.push(self.frames[if t < 0.5 { lo } else { hi }]);
            if let Some(p) = &self.path {
                heading.push(p.heading[lo] + t as f64 * (p.heading[hi] - p.heading[lo]));
            }
        }
        let path = self.path.as_ref().map(|p| Path { col: p.col, heading });
        // Resampled rows are a query's scale: never windowed again.
        Series { dim: self.dim, rows, frames, path, shape: None }
    }
}

impl Path {
    /// Writes into `out` (rows of `dim`, row-major) the path of `src`'s rows
    /// (the same rows, same layout) relative to the first of them, whose
    /// heading is `h0`: translated to start at 0, turned by `-h0`.
    #[inline]
    pub fn restart(&self, out: &mut [f32], dim: usize, src: &[f32], h0: f64) {
        let (x0, z0) = (src[self.col] as f64, src[self.col + 1] as f64);
        for (o, s) in out.chunks_exact_mut(dim).zip(src.chunks_exact(dim)) {
            let (x, z) = turn(s[self.col] as f64 - x0, s[self.col + 1] as f64 - z0, h0);
            o[self.col] = x as f32;
            o[self.col + 1] = z as f32;
        }
    }
}

/// A window's shape columns as `a·p − b` of its positions, per column
/// ([`Shape::affine`]).
#[derive(Clone, Debug, Default)]
pub struct Coef {
    a: Vec<f32>,
    b: Vec<f32>,
}

/// The unweighted joint positions a series' shape columns are made from,
/// with their running sums, so that a window's mean and amplitude cost
/// O(positions) whatever its length.
#[derive(Clone, Debug, PartialEq)]
pub struct Shape {
    /// (row column, position index, scale) of each shape column.
    cols: Vec<(usize, usize, f64)>,
    /// Positions per row.
    k: usize,
    /// `rows × k`.
    pos: Vec<f32>,
    /// `(rows + 1) × k` running sums of `pos`, and `rows + 1` of its squares
    /// summed over a row.
    sum: Vec<f64>,
    sum_sq: Vec<f64>,
    /// `cols` as runs (first index, length) of adjacent row columns made
    /// from adjacent positions.
    runs: Vec<(usize, usize)>,
}

impl Shape {
    pub(crate) fn new(cols: Vec<(usize, usize, f64)>, k: usize, pos: Vec<f32>) -> Shape {
        let n = pos.len().checked_div(k).unwrap_or(0);
        let mut sum = vec![0.0; (n + 1) * k];
        let mut sum_sq = vec![0.0; n + 1];
        for t in 0..n {
            let row = &pos[t * k..(t + 1) * k];
            for (j, &p) in row.iter().enumerate() {
                sum[(t + 1) * k + j] = sum[t * k + j] + p as f64;
            }
            sum_sq[t + 1] = sum_sq[t] + row.iter().map(|&p| p as f64 * p as f64).sum::<f64>();
        }
        let mut runs: Vec<(usize, usize)> = Vec::new();
        for (i, c) in cols.iter().enumerate() {
            match runs.last_mut() {
                Some((f, n)) if cols[*f].0 + *n == c.0 && cols[*f].1 + *n == c.1 => *n += 1,
                _ => runs.push((i, 1)),
            }
        }
        Shape { cols, k, pos, sum, sum_sq, runs }
    }

    fn window(&self, range: Range<usize>) -> Shape {
        Shape::new(self.cols.clone(), self.k, self.pos[range.start * self.k..range.end * self.k].to_vec())
    }

    /// The shape of rows `range` as a clip of their own, as mocap-parse
    /// makes it: each position about its mean over the rows, times
    /// `shape_scale` of their RMS amplitude, times the column's scale —
    /// `value = a·p − b` per shape column, into `coef`.
    pub fn affine(&self, range: Range<usize>, coef: &mut Coef) {
        let (k, len) = (self.k, range.len() as f64);
        let (lo, hi) = (range.start * k, range.end * k);
        let mean = |j: usize| (self.sum[hi + j] - self.sum[lo + j]) / len;
        let centred =
            self.sum_sq[range.end] - self.sum_sq[range.start] - len * (0..k).map(|j| mean(j).powi(2)).sum::<f64>();
        let c = mocap_parse::features::position::shape_scale((centred.max(0.0) / (len * k as f64)).sqrt());
        coef.a.clear();
        coef.a.extend(self.cols.iter().map(|&(_, _, scale)| (scale * c) as f32));
        coef.b.clear();
        coef.b.extend(self.cols.iter().map(|&(_, j, scale)| (scale * c * mean(j)) as f32));
    }

    /// Writes the shape columns of rows `rows` into `out` (those rows,
    /// `dim` values each) by the `coef` of [`Shape::affine`].
    #[inline]
    pub fn write(&self, out: &mut [f32], dim: usize, rows: Range<usize>, coef: &Coef) {
        self.write_rows(out, dim, rows, coef)
    }

    /// [`Shape::write`] compiled with AVX (its blocks of 8 one register).
    ///
    /// # Safety
    /// The CPU has AVX.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    pub(crate) unsafe fn write_avx(&self, out: &mut [f32], dim: usize, rows: Range<usize>, coef: &Coef) {
        self.write_rows(out, dim, rows, coef)
    }

    #[inline(always)]
    fn write_rows(&self, out: &mut [f32], dim: usize, rows: Range<usize>, coef: &Coef) {
        for (t, o) in rows.zip(out.chunks_exact_mut(dim)) {
            let p = &self.pos[t * self.k..(t + 1) * self.k];
            for &(i, n) in &self.runs {
                let (col, j, _) = self.cols[i];
                affine_run(&mut o[col..col + n], &p[j..j + n], &coef.a[i..i + n], &coef.b[i..i + n]);
            }
        }
    }

    /// [`Shape::affine`] of `range`, written into its rows in `out`.
    pub fn standardise(&self, out: &mut [f32], dim: usize, range: Range<usize>) {
        let mut coef = Coef::default();
        self.affine(range.clone(), &mut coef);
        self.write(out, dim, range, &coef);
    }
}

/// `dst[m] = a[m]·p[m] − b[m]`, in blocks of 8 or 4 values, the last block
/// overlapping the one before (its values are made again, the same bits).
/// A run is 6 to 15 values; one at a time, or all positions into a buffer
/// and the runs copied out of it, the shape columns took a fifth of a
/// search (the copies are `memmove` calls of a length known at run time,
/// and read back values just stored at other offsets).
#[inline(always)]
fn affine_run(dst: &mut [f32], p: &[f32], a: &[f32], b: &[f32]) {
    #[inline(always)]
    fn blocks<const B: usize>(dst: &mut [f32], p: &[f32], a: &[f32], b: &[f32]) {
        let n = dst.len();
        let mut k = 0;
        loop {
            let at = k.min(n - B);
            let d: &mut [f32; B] = (&mut dst[at..at + B]).try_into().expect("a block");
            let (p, a, b): (&[f32; B], &[f32; B], &[f32; B]) = (
                p[at..at + B].try_into().expect("a block"),
                a[at..at + B].try_into().expect("a block"),
                b[at..at + B].try_into().expect("a block"),
            );
            for m in 0..B {
                d[m] = a[m] * p[m] - b[m];
            }
            if at + B == n {
                return;
            }
            k += B;
        }
    }
    let n = dst.len();
    assert!(p.len() == n && a.len() == n && b.len() == n, "a run and its coefficients");
    match n {
        8.. => blocks::<8>(dst, p, a, b),
        4.. => blocks::<4>(dst, p, a, b),
        _ => (0..n).for_each(|m| dst[m] = a[m] * p[m] - b[m]),
    }
}

/// The source frames kept at `rate` frames per second: the key-frames of
/// `keyframe --method uniform --rate R` (`round(k·fps/rate)`, k = 0, 1, …).
/// `None`, or a rate at or above the motion's own, keeps every frame (the
/// search never invents frames).
pub fn pick_frames(frames: usize, fps: f64, rate: Option<f64>) -> Vec<usize> {
    match rate {
        Some(r) if r < fps => keyframe::params::uniform_frames(frames, fps, r),
        _ => (0..frames).collect(),
    }
}

/// Squared Euclidean distance of two rows in f32: the cell cost of the DTW
/// and of the sketch match, summed as every lower bound sums its terms
/// ([`crate::bounds::lanes_sum`]), so a bound and the cell it bounds round
/// alike.
#[inline(always)]
pub fn sq_dist(a: &[f32], b: &[f32]) -> f32 {
    sq_dists::<crate::lanes::F8, 1>([a], b)[0]
}

/// [`sq_dist`] of each of `a` to `b`, the same bits, computed together
/// ([`crate::bounds::lanes_sums`]) in lanes `V`.
#[inline(always)]
pub fn sq_dists<V: crate::lanes::Simd, const R: usize>(a: [&[f32]; R], b: &[f32]) -> [f32; R] {
    crate::bounds::lanes_sums::<V, R, SqTerm>(a, [b; R], [b; R])
}

/// `(x − y)²`, lane by lane.
struct SqTerm;
impl crate::lanes::Term for SqTerm {
    #[inline(always)]
    fn at<T: crate::lanes::Lane>(x: T, y: T, _: T) -> T {
        let d = x - y;
        d * d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Shape columns are `(scale·c)·p − scale·c·mean` in f32, as the
    /// per-column formula gives them.
    #[test]
    fn shape_columns_are_the_formula_for_runs_of_every_length() {
        let mut rng = motion_model::rng::SplitMix64::new(4);
        let (k, rows, dim) = (36, 9, 44);
        let pos: Vec<f32> = (0..k * rows).map(|_| rng.normal() as f32).collect();
        // One to one (runs of 6, 1, 5, 9 and 15 positions: `affine_run`'s
        // blocks of 8 and 4 and its scalar loop), and a position used twice.
        let mut one: Vec<(usize, usize, f64)> = Vec::new();
        let mut at = (0, 0);
        for (gap, n) in [(2, 3), (0, 3), (1, 1), (1, 5), (2, 9), (1, 15)] {
            at.0 += gap;
            one.extend((0..n).map(|i| (at.0 + i, at.1 + i, 0.5 + (at.1 + i) as f64)));
            at = (at.0 + n, at.1 + n);
        }
        assert!(at.0 <= dim && at.1 == k);
        let twice: Vec<(usize, usize, f64)> = one.iter().copied().chain([(dim - 1, 0, 3.0)]).collect();
        for cols in [one, twice] {
            let sh = Shape::new(cols.clone(), k, pos.clone());
            let range = 2..8;
            let mut out = vec![0f32; range.len() * dim];
            sh.standardise(&mut out, dim, range.clone());
            let n = range.len() as f64;
            let mean = |j: usize| range.clone().map(|t| pos[t * k + j] as f64).sum::<f64>() / n;
            let centred: f64 = range
                .clone()
                .flat_map(|t| (0..k).map(move |j| (t, j)))
                .map(|(t, j)| (pos[t * k + j] as f64 - mean(j)).powi(2))
                .sum();
            let c = mocap_parse::features::position::shape_scale((centred / (n * k as f64)).sqrt());
            for (r, t) in range.clone().enumerate() {
                for &(col, j, scale) in &cols {
                    let want = (scale * c) as f32 * pos[t * k + j] - (scale * c * mean(j)) as f32;
                    assert!(
                        (out[r * dim + col] - want).abs() <= 1e-5 * want.abs().max(1.0),
                        "{cols:?} row {t} col {col}"
                    );
                }
            }
        }
    }

    #[test]
    fn runs_are_made_whole_at_every_length() {
        let v = |f: fn(usize) -> f32| (0..40).map(f).collect::<Vec<f32>>();
        let (p, a, b) = (v(|i| i as f32 + 0.5), v(|i| 1.0 - i as f32 / 7.0), v(|i| (i * i) as f32 / 3.0));
        for n in 0..=40 {
            let mut dst = vec![f32::NAN; n];
            affine_run(&mut dst, &p[..n], &a[..n], &b[..n]);
            let want: Vec<f32> = (0..n).map(|m| a[m] * p[m] - b[m]).collect();
            assert_eq!(dst, want, "{n}");
        }
    }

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

    #[test]
    fn a_window_restarts_the_path_where_it_begins() {
        // A steady left turn at 1 rad/s, 1 unit/s forward, 10 rows a second:
        // the path from any row on is the path from row 0 (columns 1, 2; column
        // 0 is a pose value and stays).
        let at = |t: f64| [t, (1.0 - t.cos()), t.sin()];
        let rows: Vec<[f64; 3]> = (0..40).map(|f| at(f as f64 / 10.0)).collect();
        let mut s = Series::from_rows(&rows);
        s.path = Some(Path { col: 1, heading: (0..40).map(|f| f as f64 / 10.0).collect() });
        let w = s.window(13..33);
        for (i, r) in w.rows.chunks(3).enumerate() {
            let want = at(i as f64 / 10.0);
            assert_eq!(r[0], rows[13 + i][0] as f32);
            assert!((r[1] as f64 - want[1]).abs() < 1e-5 && (r[2] as f64 - want[2]).abs() < 1e-5, "{i}: {r:?}");
        }
        assert_eq!(w.frames, (13..33).collect::<Vec<_>>());
        assert!(w.path.unwrap().heading[0] == 0.0);
    }
}
