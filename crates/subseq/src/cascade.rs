//! One window through the cascade of lower bounds ([`crate::bounds`]) and
//! the abandoning DTW ([`crate::dtw`]), and the same stages computed in
//! full for tests and studies ([`window_bounds`]).

use crate::bounds::{envelope, lb_keogh, lb_kim};
use crate::dtw::{dtw_banded, dtw_reference, Scratch};
use crate::search::{Query, Scale};
use crate::series::Series;
use std::ops::Range;

/// Where the cascade stopped a window.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    Kim,
    KeoghQuery,
    KeoghWindow,
    Abandoned,
}

/// Per-frame bound terms and the DTW's tail bound, reused across windows.
pub(crate) struct Buffers {
    query_env: Vec<f64>,
    window_env: Vec<f64>,
    tail: Vec<f64>,
}

impl Buffers {
    pub(crate) fn new(max_len: usize) -> Self {
        Buffers { query_env: vec![0.0; max_len], window_env: vec![0.0; max_len], tail: vec![0.0; max_len + 1] }
    }
}

/// The envelope of a take's rows over a span, for one band radius: the
/// window side of LB_Keogh. The path and shape columns are made again for
/// every window, so the take bounds them nowhere (±∞: a zero term).
pub(crate) struct TakeEnvelope {
    from: usize,
    lower: Vec<f32>,
    upper: Vec<f32>,
}

impl TakeEnvelope {
    pub(crate) fn new(take: &Series, span: Range<usize>, radius: usize) -> Self {
        let dim = take.dim;
        let (mut lower, mut upper) = envelope(&take.rows[span.start * dim..span.end * dim], dim, radius);
        let mut free: Vec<usize> = take.path.as_ref().map_or(vec![], |p| vec![p.col, p.col + 1]);
        free.extend(take.shape.iter().flat_map(|s| s.columns()));
        for (lo, up) in lower.chunks_exact_mut(dim).zip(upper.chunks_exact_mut(dim)) {
            for &c in &free {
                (lo[c], up[c]) = (f32::NEG_INFINITY, f32::INFINITY);
            }
        }
        TakeEnvelope { from: span.start, lower, upper }
    }

    /// The envelope rows of the window of `len` rows at take row `s`.
    fn rows(&self, s: usize, len: usize, dim: usize) -> (&[f32], &[f32]) {
        let span = (s - self.from) * dim..(s - self.from + len) * dim;
        (&self.lower[span.clone()], &self.upper[span])
    }
}

/// The cascade for window `w` (rows of take row `s` on, restarted) against
/// scale `sc`: the exact banded DTW cost, or where a bound (or the
/// abandoning DTW) showed it is above `thr`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn cascade(
    sc: &Scale,
    w: &[f32],
    dim: usize,
    thr: f64,
    env: &TakeEnvelope,
    s: usize,
    buf: &mut Buffers,
    scratch: &mut Scratch,
) -> Result<f64, Stop> {
    let len = sc.len;
    let q = &sc.rows.rows;
    if lb_kim(q, w, dim, len) > thr {
        return Err(Stop::Kim);
    }
    let eq = &mut buf.query_env[..len];
    lb_keogh(w, &sc.lower, &sc.upper, dim, thr, eq).ok_or(Stop::KeoghQuery)?;
    let (lo, up) = env.rows(s, len, dim);
    let ec = &mut buf.window_env[..len];
    lb_keogh(q, lo, up, dim, thr, ec).ok_or(Stop::KeoghWindow)?;
    // Rows ≥ j cost at least the window frames ≥ j against the query's
    // envelope, and the query frames ≥ j + r (no row before j reaches them)
    // against the window's.
    let tail = &mut buf.tail[..=len];
    let (mut a, mut b) = (0.0f64, 0.0f64);
    tail[len] = 0.0;
    for j in (0..len).rev() {
        a += eq[j];
        if j + sc.radius < len {
            b += ec[j + sc.radius];
        }
        tail[j] = a.max(b);
    }
    dtw_banded(q, w, dim, len, sc.radius, tail, thr, scratch).ok_or(Stop::Abandoned)
}

/// The full banded DTW cost of window `w` against `sc`, no bounds.
pub(crate) fn exact_cost(sc: &Scale, w: &[f32], dim: usize, buf: &mut Buffers, scratch: &mut Scratch) -> f64 {
    let tail = &mut buf.tail[..=sc.len];
    tail.fill(0.0);
    dtw_banded(&sc.rows.rows, w, dim, sc.len, sc.radius, tail, f64::INFINITY, scratch)
        .expect("an unbounded DTW is never abandoned")
}

/// Every stage of the cascade computed in full for one window, as the
/// search computes it: the lower bounds and the exact cost (by the plain
/// f64 table, [`dtw_reference`]). Each bound must be ≤ `cost`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WindowBounds {
    pub kim: f64,
    pub keogh_query: f64,
    pub keogh_window: f64,
    pub cost: f64,
}

/// [`WindowBounds`] of the window of take rows `start ..` at the length of
/// `query.scales[scale]`; the take's envelope is taken over `span` (which
/// holds the window and its band), as a search task takes it over its own.
///
/// # Panics
/// When the window does not fit in the take or in `span`.
pub fn window_bounds(query: &Query, take: &Series, scale: usize, start: usize, span: Range<usize>) -> WindowBounds {
    let sc = &query.scales[scale];
    let (len, dim) = (sc.len, take.dim);
    let w = take.window(start..start + len);
    let q = &sc.rows.rows;
    let mut terms = vec![0.0; len];
    let unbounded = f64::INFINITY;
    let keogh_query = lb_keogh(&w.rows, &sc.lower, &sc.upper, dim, unbounded, &mut terms).expect("unbounded");
    let env = TakeEnvelope::new(take, span, sc.radius);
    let (lo, up) = env.rows(start, len, dim);
    let keogh_window = lb_keogh(q, lo, up, dim, unbounded, &mut terms).expect("unbounded");
    WindowBounds {
        kim: lb_kim(q, &w.rows, dim, len),
        keogh_query,
        keogh_window,
        cost: dtw_reference(q, &w.rows, dim, len, sc.radius),
    }
}
