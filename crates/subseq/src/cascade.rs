//! One window through the cascade of lower bounds ([`crate::bounds`]) and
//! the abandoning DTW ([`crate::dtw`]), and the same stages computed in
//! full for tests and studies ([`window_bounds`]).

use crate::bounds::{lb_keogh, lb_kim};
use crate::dtw::{dtw_banded, dtw_reference, Scratch};
use crate::lanes::{Simd, F8};
use crate::search::{Query, Scale};
use crate::series::Series;

/// Where the cascade stopped a window.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    Kim,
    KeoghQuery,
    Abandoned,
}

/// Per-frame bound terms and the DTW's tail bound, reused across windows.
pub(crate) struct Buffers {
    query_env: Vec<f64>,
    tail: Vec<f64>,
}

impl Buffers {
    pub(crate) fn new(max_len: usize) -> Self {
        Buffers { query_env: vec![0.0; max_len], tail: vec![0.0; max_len + 1] }
    }
}

/// The cascade for window `w` (rows of a take, restarted) against scale
/// `sc`: the exact banded DTW cost, or where a bound (or the abandoning
/// DTW) showed it is above `thr`.
///
/// LB_Keogh the other way (the query against the window's envelope, the
/// take's envelope cut to the window) was a stage until it was measured:
/// it pruned 0.0–0.1 % of the windows and its terms made the DTW abandon
/// no earlier, for 7 % (top 10) to 13 % (top 100) of the search's time.
#[inline(always)]
pub(crate) fn cascade<V: Simd>(
    sc: &Scale,
    w: &[f32],
    dim: usize,
    thr: f64,
    buf: &mut Buffers,
    scratch: &mut Scratch,
) -> Result<f64, Stop> {
    let len = sc.len;
    let q = &sc.rows.rows;
    if lb_kim::<V>(q, w, dim, len) > thr {
        return Err(Stop::Kim);
    }
    let eq = &mut buf.query_env[..len];
    lb_keogh::<V>(w, &sc.lower, &sc.upper, dim, thr, eq).ok_or(Stop::KeoghQuery)?;
    // Rows ≥ j cost at least the window frames ≥ j against the query's
    // envelope.
    let tail = &mut buf.tail[..=len];
    tail[len] = 0.0;
    for j in (0..len).rev() {
        tail[j] = tail[j + 1] + eq[j];
    }
    dtw_banded::<V>(q, w, dim, len, sc.radius, tail, thr, scratch).ok_or(Stop::Abandoned)
}

/// The search's distance of the window of `take` at `start`, made a clip
/// of its own ([`Series::window_rows`]), against `sc`: as the scan makes and
/// matches it, the same bits.
#[inline(always)]
pub(crate) fn window_distance<V: Simd>(
    sc: &Scale,
    take: &Series,
    start: usize,
    buf: &mut Buffers,
    scratch: &mut Scratch,
) -> f64 {
    let w = take.window_rows(start..start + sc.len);
    (exact_cost::<V>(sc, &w, take.dim, buf, scratch) / sc.len as f64).sqrt()
}

/// The full banded DTW cost of window `w` against `sc`, no bounds.
#[inline(always)]
pub(crate) fn exact_cost<V: Simd>(sc: &Scale, w: &[f32], dim: usize, buf: &mut Buffers, scratch: &mut Scratch) -> f64 {
    let tail = &mut buf.tail[..=sc.len];
    tail.fill(0.0);
    dtw_banded::<V>(&sc.rows.rows, w, dim, sc.len, sc.radius, tail, f64::INFINITY, scratch)
        .expect("an unbounded DTW is never abandoned")
}

/// Every stage of the cascade computed in full for one window, as the
/// search computes it: the lower bounds and the exact cost (by the plain
/// f64 table, [`dtw_reference`]). Each bound must be ≤ `cost`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WindowBounds {
    pub kim: f64,
    pub keogh_query: f64,
    pub cost: f64,
}

/// [`WindowBounds`] of the window of take rows `start ..` at the length of
/// `query.scales[scale]`.
///
/// # Panics
/// When the window does not fit in the take.
pub fn window_bounds(query: &Query, take: &Series, scale: usize, start: usize) -> WindowBounds {
    let sc = &query.scales[scale];
    let (len, dim) = (sc.len, take.dim);
    let w = take.window(start..start + len);
    let q = &sc.rows.rows;
    let mut terms = vec![0.0; len];
    let keogh_query = lb_keogh::<F8>(&w.rows, &sc.lower, &sc.upper, dim, f64::INFINITY, &mut terms).expect("unbounded");
    WindowBounds {
        kim: lb_kim::<F8>(q, &w.rows, dim, len),
        keogh_query,
        cost: dtw_reference(q, &w.rows, dim, len, sc.radius),
    }
}
