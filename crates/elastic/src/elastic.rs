//! The elastic match of §4.3 (Eqs. 6–8), fast and reference.

use crate::kernel::{self, dp_len, mn, tile_cost, tile_rows, Job, Kern, Path, DP_SLACK, SHORT, TILE};
use crate::{Seq, Threshold};

/// Eq. 7 on prepared rows, in f64: the reference frame distance.
pub(crate) fn d64(x: &[f32], y: &[f32]) -> f64 {
    let mut s = 0.0f64;
    for (&p, &q) in x.iter().zip(y) {
        let d = p as f64 - q as f64;
        s += d * d;
    }
    s.sqrt()
}

/// The threshold applied to one boundary row of frame distances `row(0..len)`:
/// the absolute value, or `min + ρ·(mean − min)` of the row for the relative
/// form; never below the row's minimum, so that when no frame lies within
/// the threshold the boundary falls on the nearest frame.
#[inline]
pub(crate) fn effective_threshold(t: Threshold, len: usize, row: impl Fn(usize) -> f64) -> f64 {
    // One pass for the minimum and the sum (the sum in index order, as the
    // reference takes it).
    let (min, sum) = (0..len).map(&row).fold((f64::INFINITY, 0.0), |(m, s), x| (m.min(x), s + x));
    threshold_from(t, len, min, sum)
}

/// [`effective_threshold`] from a row's minimum and index-order sum.
#[inline(always)]
fn threshold_from(t: Threshold, len: usize, min: f64, sum: f64) -> f64 {
    let t = match t {
        Threshold::Absolute(v) => v,
        Threshold::Relative(r) => {
            let mean = sum / len as f64;
            min + r * (mean - min)
        }
    };
    t.max(min)
}

/// The minimum and the index-order sum of `R` rows of `len` frame
/// distances, the rows side by side: each sum is a chain of dependent
/// additions, and a 16-frame row alone would wait on every one of them
/// (`effective_threshold`'s bits: the minimum is exact, each sum keeps its
/// order).
#[inline(always)]
fn row_stats<const R: usize>(rows: [&[f32]; R], len: usize) -> [(f64, f64); R] {
    let rows = rows.map(|r| &r[..len]);
    let mut st = [(f64::INFINITY, 0.0f64); R];
    for j in 0..len {
        for (s, r) in st.iter_mut().zip(&rows) {
            let x = r[j] as f64;
            *s = (mn(s.0, x), s.1 + x);
        }
    }
    st
}

/// The thresholds of a side's first and last rows (`len` cells each) and b,
/// the first frame of the first row within its threshold.
#[inline(always)]
fn side_bounds(t: Threshold, first: &[f32], last: &[f32], len: usize) -> (usize, f64) {
    let [(m0, s0), (m1, s1)] = row_stats([first, last], len);
    let t0 = threshold_from(t, len, m0, s0);
    // Only NaN frame distances (from features or weights validation
    // refuses) leave no frame within: the match is then NaN, not a panic.
    let b = first[..len].iter().position(|&x| x as f64 <= t0).unwrap_or(0);
    (b, threshold_from(t, len, m1, s1))
}

/// The boundary conditions of one side: b (first frame within the threshold
/// of the first row) and the threshold of the last row, within which lie
/// the candidate ends. The path ends at the last candidate it can reach.
///
/// Both implementations place b and e by the vector kernel's f32 frame
/// distances, so that they always agree on the boundaries; a comparison
/// with the threshold never hinges on a last-bit difference between them.
#[inline]
pub(crate) fn boundaries(
    len: usize,
    first: impl Fn(usize) -> f64,
    last: impl Fn(usize) -> f64,
    t: Threshold,
) -> (usize, f64) {
    (first_frame(t, len, first), effective_threshold(t, len, last))
}

/// b: the first frame within the threshold of the first row.
#[inline]
pub(crate) fn first_frame(t: Threshold, len: usize, first: impl Fn(usize) -> f64) -> usize {
    let t1 = effective_threshold(t, len, &first);
    // As in `side_bounds`: none within only for NaN frame distances.
    (0..len).position(|j| first(j) <= t1).unwrap_or(0)
}

/// The path's cost at its end: the last candidate end (`last_d(j) ≤ tn`)
/// that is reachable (finite), or, when no candidate is reachable from b
/// (e before b, or beyond the 2(N−1) frames that N rows can advance), the
/// cheapest reachable cell of the last row — an open end, so that such pairs
/// still get a finite, comparable distance.
#[inline]
pub(crate) fn end_cost(last: &[f64], last_d: impl Fn(usize) -> f64, tn: f64) -> f64 {
    match (0..last.len()).rev().find(|&j| last[j].is_finite() && last_d(j) <= tn) {
        Some(e) => last[e],
        None => last.iter().copied().fold(f64::INFINITY, f64::min),
    }
}

/// Buffers reused across the matches of one thread.
#[derive(Default)]
struct Scratch {
    /// The table of frame distances, `n × lp` (plus slack).
    dm: Vec<f32>,
    /// Its transpose, `m × dp_len(n)` (plus slack), for D_R.
    dmt: Vec<f32>,
    /// The two halves of Eq. 6 in progress, for two pairs at once.
    sides: [(Side, Side); 2],
}

/// Grows `v` to at least `len` (never shrinks: no allocation per pair once
/// a thread has seen its longest sequences).
fn at_least<T: Copy + Default>(v: &mut Vec<T>, len: usize) {
    if v.len() < len {
        v.resize(len, T::default());
    }
}

thread_local! {
    static SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::new(Scratch::default());
}

/// The fast elastic distance with exact early abandoning on the best
/// kernel path: `None` only when the distance is above `bound` (pass
/// infinity for the plain distance).
#[cfg(test)]
pub(crate) fn elastic_fast(a: &Seq, b: &Seq, t: Threshold, normalise: bool, bound: f64) -> Option<f64> {
    elastic_on(Path::best(), a, b, t, normalise, bound)
}

/// [`elastic_fast`] on a given kernel path (every path gives the same bits).
pub(crate) fn elastic_on(path: Path, a: &Seq, b: &Seq, t: Threshold, normalise: bool, bound: f64) -> Option<f64> {
    struct J<'a> {
        a: &'a Seq,
        b: &'a Seq,
        t: Threshold,
        normalise: bool,
        bound: f64,
        s: &'a mut Scratch,
    }
    impl Job for J<'_> {
        type Out = Option<f64>;
        #[inline(always)]
        fn run<K: Kern>(self) -> Option<f64> {
            elastic_with::<K>(self.a, self.b, self.t, self.normalise, self.bound, self.s)
        }
    }
    SCRATCH.with(|s| kernel::run(path, J { a, b, t, normalise, bound, s: &mut s.borrow_mut() }))
}

/// One half of Eq. 6 in progress, a row of Eq. 8's programme at a time.
trait Prog {
    /// Row 0 of a side with rows of `m` cells: only cell (0, b) is on a
    /// path. Returns its cost, the row's minimum.
    fn start(&mut self, m: usize, b: usize, d: f32) -> f64;

    /// Row `i` ≥ 1 from its `m` frame distances (after row i − 1); returns
    /// the row's minimum (with `TRACK`, else 0), a lower bound of the
    /// side's cost: every path holds one cell per row and costs are ≥ 0.
    ///
    /// # Safety
    /// After `start(m, …)`; `d` holds `dp_len(m)` values.
    unsafe fn step<K: Kern, const TRACK: bool>(&mut self, i: usize, d: &[f32], m: usize) -> f64;

    /// [`Prog::step`], tracked only when `track` (`None` otherwise).
    ///
    /// # Safety
    /// As [`Prog::step`].
    #[inline(always)]
    unsafe fn step_if<K: Kern>(&mut self, track: bool, i: usize, d: &[f32], m: usize) -> Option<f64> {
        if track {
            Some(self.step::<K, true>(i, d, m))
        } else {
            self.step::<K, false>(i, d, m);
            None
        }
    }

    /// Row `i` (the last computed).
    fn row(&self, i: usize, m: usize) -> &[f64];
}

/// A side's two rows in buffers, row i in `rows[i % 2]`: picked by parity
/// rather than swapped, because swapped in memory each row's loads waited
/// on the swap's stores.
#[derive(Default)]
struct Side {
    rows: [Vec<f64>; 2],
}

impl Prog for Side {
    #[inline(always)]
    fn start(&mut self, m: usize, b: usize, d: f32) -> f64 {
        let mp = dp_len(m);
        at_least(&mut self.rows[0], mp);
        at_least(&mut self.rows[1], mp);
        self.rows[0][..mp].fill(f64::INFINITY);
        self.rows[0][b] = d as f64;
        d as f64
    }

    #[inline(always)]
    unsafe fn step<K: Kern, const TRACK: bool>(&mut self, i: usize, d: &[f32], m: usize) -> f64 {
        let [even, odd] = &mut self.rows;
        let (p, c) = if i % 2 == 1 { (&*even, odd) } else { (&*odd, even) };
        K::dp_row::<TRACK>(p, c, d, m)
    }

    fn row(&self, i: usize, m: usize) -> &[f64] {
        &self.rows[i % 2][..m]
    }
}

/// A side whose rows have at most [`SHORT`] cells, its row held by value
/// ([`Kern::dp_short`]): in registers, each row's chain skips the store
/// and the load of a row in memory.
#[derive(Clone, Copy)]
struct Short([f64; SHORT]);

impl Short {
    const EMPTY: Short = Short([f64::INFINITY; SHORT]);
}

impl Prog for Short {
    #[inline(always)]
    fn start(&mut self, _m: usize, b: usize, d: f32) -> f64 {
        self.0 = std::array::from_fn(|j| if j == b { d as f64 } else { f64::INFINITY });
        d as f64
    }

    #[inline(always)]
    unsafe fn step<K: Kern, const TRACK: bool>(&mut self, _i: usize, d: &[f32], m: usize) -> f64 {
        let (row, lo) = K::dp_short::<TRACK>(self.0, d, m);
        self.0 = row;
        lo
    }

    fn row(&self, _i: usize, m: usize) -> &[f64] {
        &self.0[..m]
    }
}

/// A bounded programme tracks and tests every CHECK-th row only, where
/// its two sides run side by side after the table: a row's minimum costs a
/// reduction, and a side's row minima never decrease, so the test is as
/// exact a few rows later.
const CHECK: usize = 4;

/// The elastic match on kernel `K`: both halves of Eq. 6 share one table of
/// frame distances; D_R reads its transpose, written as the tiles come.
/// With a finite bound and a side of more than [`SHORT`] frames, D_L
/// follows the tiles row by row, so that an abandoned pair skips the rest
/// of its table; otherwise the tiles take the rows of whichever sequence
/// wastes fewer lanes (the distances are the same bits either way), and
/// D_L and D_R run side by side once the table is complete: two
/// independent chains where one row of a short programme would otherwise
/// wait for the last.
#[inline(always)]
fn elastic_with<K: Kern>(a: &Seq, b: &Seq, t: Threshold, normalise: bool, bound: f64, s: &mut Scratch) -> Option<f64> {
    let (n, m) = (a.len, b.len);
    let (sl, sr) = if normalise { (n as f64, m as f64) } else { (1.0, 1.0) };
    // A pair of short sides runs as if unbounded, the bound left to the
    // caller's test of the exact distance: tracked, it could be abandoned
    // before its last tile only on D_L's first cell, and its tracking cost
    // more than abandoning in its programmes saved (16 × 16 pairs:
    // 0.88–0.95× the time under a bound never reached, 0.93–1.00× under
    // half the nearest pair's distance; only a bound below one cell's
    // share, as 0, lost).
    let track = bound.is_finite() && !(n <= SHORT && m <= SHORT);
    let swap = !track && tile_cost::<K>(b, a) < tile_cost::<K>(a, b);
    let (x, y) = if swap { (b, a) } else { (a, b) };
    // Strides of the table (x's rows) and of its transpose (y's rows). The
    // transpose takes 8 rows from each tile's first: up to 7 beyond x's
    // last in both (garbage that the next tile overwrites, or that lies past
    // the last frame).
    let (xs, ts) = (y.len_pad, dp_len(x.len) + TILE);
    at_least(&mut s.dm, ts * xs + DP_SLACK);
    at_least(&mut s.dmt, dp_len(y.len) * ts + DP_SLACK);
    const _: () = assert!(TILE == 8, "the transpose takes 8 rows");
    let step = tile_rows(x.len);
    // Bounded: the next row of D_L and the minimum of its last row.
    let (mut next_l, mut lo_l) = (1, 0.0);
    let mut i0 = 0;
    while i0 < x.len {
        let rows = step.min(x.len - i0);
        // SAFETY: i0 + rows ≤ x.len, equal dimensions (checked by the
        // caller), and the table holds ts ≥ i0 + 8 rows of xs cells (plus
        // slack, for the rows of the programme).
        unsafe {
            K::tile::<true>(x, i0, rows, y, &mut s.dm[i0 * xs..]);
            K::transpose8(&s.dm[i0 * xs..], xs, &mut s.dmt[i0..], ts, y.len);
        }
        if track {
            // Not swapped: the table's rows are a's.
            let dm = &s.dm[..];
            if i0 == 0 {
                let bl = first_frame(t, m, |j| dm[j] as f64);
                lo_l = s.sides[0].0.start(m, bl, dm[bl]);
            }
            // The last tile's rows wait for D_R, to run beside it. The
            // minima of a side's rows never decrease (costs are ≥ 0), so
            // only a tile's last row is tracked: the others' reductions
            // cost more than the rows they could save, and filled the
            // window that the next tile's work should overlap them in.
            let end = i0 + rows;
            if end < x.len {
                if 0.5 * (lo_l / sl) > bound {
                    return None;
                }
                let l = &mut s.sides[0].0;
                // SAFETY: started; the rows have xs cells and slack after.
                for i in next_l..end - 1 {
                    unsafe { l.step::<K, false>(i, &dm[i * xs..], m) };
                }
                lo_l = unsafe { l.step::<K, true>(end - 1, &dm[(end - 1) * xs..], m) };
                next_l = end;
            }
        }
        i0 += rows;
    }
    // a's rows (m frame distances each, stride sa) and b's (n, stride sb).
    let (ra, sa, rb, sb) = if swap { (&s.dmt[..], ts, &s.dm[..], xs) } else { (&s.dm[..], xs, &s.dmt[..], ts) };
    let table = Table { ra, sa, rb, sb, n, m };
    if !track {
        // SAFETY: rows with dp_len cells readable after their start
        // (strides or slack).
        return Some(unsafe { table.both_sides::<K>(t, (sl, sr), &mut s.sides[0]) });
    }
    let (br, tm) = side_bounds(t, rb, &rb[(m - 1) * sb..], n);
    let tn = effective_threshold(t, m, |j| ra[(n - 1) * sa + j] as f64);
    let (l, r) = &mut s.sides[0];
    let ends = (tn, tm);
    let lo_r = r.start(n, br, rb[br]);
    // SAFETY: rows with dp_len cells readable after their start.
    unsafe { table.rest_bounded::<K>((l, r), (next_l, lo_l, lo_r), ends, (sl, sr), bound) }
}

/// A complete table of frame distances of a (n frames) and b (m frames):
/// a's rows, `m` distances each, `sa` apart in `ra`, and b's, `n` each,
/// `sb` apart in `rb`.
#[derive(Clone, Copy)]
struct Table<'a> {
    ra: &'a [f32],
    sa: usize,
    rb: &'a [f32],
    sb: usize,
    n: usize,
    m: usize,
}

impl Table<'_> {
    /// Eq. 6 unbounded: D_L and D_R side by side, two independent chains
    /// where one row of a short programme would otherwise wait for the last;
    /// `sl`, `sr` the divisors of the halves.
    ///
    /// # Safety
    /// Every row is readable for `dp_len` cells from its start.
    #[inline(always)]
    unsafe fn both_sides<K: Kern>(&self, t: Threshold, div: (f64, f64), sides: &mut (Side, Side)) -> f64 {
        let [d] = together::<K, 1>([*self], t, [div], std::slice::from_mut(sides));
        d
    }

    /// Eq. 6 under `bound`: the rest of D_L, from row `next` (`lo_l` the
    /// minimum of its last row), and all of D_R (started, `lo_r` its first
    /// row) side by side: two chains, where one after the other a short
    /// pair waited on both. Each row's minimum is a lower bound of its
    /// side's cost, the end cost once a side is done.
    ///
    /// # Safety
    /// As [`Table::both_sides`].
    #[inline(always)]
    unsafe fn rest_bounded<K: Kern>(
        &self,
        (l, r): (&mut Side, &mut Side),
        (next, mut lo_l, mut lo_r): (usize, f64, f64),
        (tn, tm): (f64, f64),
        (sl, sr): (f64, f64),
        bound: f64,
    ) -> Option<f64> {
        let Table { ra, sa, rb, sb, n, m } = *self;
        let (last, lastc) = ((n - 1) * sa, (m - 1) * sb);
        let (rem_l, rem_r) = (n - next, m - 1);
        if rem_l == 0 {
            lo_l = end_cost(l.row(n - 1, m), |j| ra[last + j] as f64, tn);
        }
        for k in 0..rem_l.max(rem_r) {
            // Every CHECK-th row is tracked and tested (minima never decrease).
            let check = k % CHECK == CHECK - 1;
            if k < rem_l {
                let i = next + k;
                lo_l = l.step_if::<K>(check, i, &ra[i * sa..], m).unwrap_or(lo_l);
                if k + 1 == rem_l {
                    lo_l = end_cost(l.row(n - 1, m), |j| ra[last + j] as f64, tn);
                }
            }
            if k < rem_r {
                lo_r = r.step_if::<K>(check, k + 1, &rb[(k + 1) * sb..], n).unwrap_or(lo_r);
            }
            if check && 0.5 * (lo_l / sl + lo_r / sr) > bound {
                return None;
            }
        }
        let dr = end_cost(r.row(m - 1, n), |i| rb[lastc + i] as f64, tm);
        Some(0.5 * (lo_l / sl + dr / sr))
    }
}

/// Eq. 6 unbounded on `P` tables at once, their 2P programmes side by side
/// (`sides` holds at least P pairs; `divs` the divisors of each table's
/// halves); rows of at most [`SHORT`] cells in registers.
///
/// # Safety
/// Every row of every table is readable for `dp_len` cells from its start.
#[inline(always)]
unsafe fn together<K: Kern, const P: usize>(
    tables: [Table; P],
    t: Threshold,
    divs: [(f64, f64); P],
    sides: &mut [(Side, Side)],
) -> [f64; P] {
    if tables.iter().all(|x| x.n <= SHORT && x.m <= SHORT) {
        let mut short = [(Short::EMPTY, Short::EMPTY); P];
        return programmes::<K, P, Short>(tables, t, divs, &mut short);
    }
    programmes::<K, P, Side>(tables, t, divs, sides)
}

/// [`together`] on programmes of kind `L`.
///
/// # Safety
/// As [`together`].
#[inline(always)]
unsafe fn programmes<K: Kern, const P: usize, L: Prog>(
    tables: [Table; P],
    t: Threshold,
    divs: [(f64, f64); P],
    progs: &mut [(L, L)],
) -> [f64; P] {
    let mut ends = [(0.0, 0.0); P];
    for (x, ((l, r), e)) in tables.iter().zip(progs.iter_mut().zip(&mut ends)) {
        let Table { ra, sa, rb, sb, n, m } = *x;
        let (bl, tn) = side_bounds(t, ra, &ra[(n - 1) * sa..], m);
        let (br, tm) = side_bounds(t, rb, &rb[(m - 1) * sb..], n);
        l.start(m, bl, ra[bl]);
        r.start(n, br, rb[br]);
        *e = (tn, tm);
    }
    let steps = tables.iter().map(|x| x.n.max(x.m)).max().unwrap_or(0);
    for k in 1..steps {
        for (x, (l, r)) in tables.iter().zip(progs.iter_mut()) {
            if k < x.n {
                l.step::<K, false>(k, &x.ra[k * x.sa..], x.m);
            }
            if k < x.m {
                r.step::<K, false>(k, &x.rb[k * x.sb..], x.n);
            }
        }
    }
    std::array::from_fn(|p| {
        let (Table { ra, sa, rb, sb, n, m }, (l, r), (tn, tm)) = (tables[p], &progs[p], ends[p]);
        let (last, lastc) = ((n - 1) * sa, (m - 1) * sb);
        let dl = end_cost(l.row(n - 1, m), |j| ra[last + j] as f64, tn);
        let dr = end_cost(r.row(m - 1, n), |i| rb[lastc + i] as f64, tm);
        0.5 * (dl / divs[p].0 + dr / divs[p].1)
    })
}

/// Columns of one group's stream at most: enough for 8 members of 16
/// key-frames to share the query's tiles, few enough that its two tables (a
/// query's frames against the stream, and the transpose) fit a 48 KiB L1
/// for queries of about 32 frames, as one pair's do (256 measured the
/// same at 16 × 16 and no faster on real key-frames, within the noise of a
/// shared machine).
pub(crate) const GROUP_COLS: usize = 128;

/// Consecutive members of a library whose frames are packed side by side
/// into one stream of tile columns, so that a query's tiles run across
/// them all at once: a short member stops wasting the lanes of its last
/// register on padding (each keeps only its own padding to [`PAD`]
/// frames), and the query's rows are broadcast once per 32 columns of
/// the stream rather than once per member.
///
pub(crate) struct Group {
    /// The index of the first member in the library.
    pub(crate) first: usize,
    /// The stream (`len == len_pad`, no rows); `None` for a member alone,
    /// which is matched pair by pair.
    lanes: Option<Seq>,
    /// Each member's first column in the stream and its frames.
    members: Vec<(usize, usize)>,
}

impl Group {
    /// The members' indices in the library.
    pub(crate) fn range(&self) -> std::ops::Range<usize> {
        self.first..self.first + self.members.len()
    }

    /// Whether the group is matched as one stream against a query of `n`
    /// frames: packed, and its two tables within a 48 KiB L1, as one pair's
    /// are. Beyond that the stream measured slower than pair by pair (at
    /// 10 fps, 61 frames a clip: 0.85–0.89× the cells per CPU-second in
    /// two runs), its tables read back from L2.
    pub(crate) fn packed_for(&self, n: usize) -> bool {
        const L1_CELLS: usize = 48 * 1024 / 4 / 2;
        self.lanes.as_ref().is_some_and(|l| l.len_pad * (dp_len(n) + TILE) <= L1_CELLS)
    }

    fn pack(first: usize, seqs: &[Seq]) -> Group {
        let mut members = Vec::with_capacity(seqs.len());
        let mut total = 0;
        for s in seqs {
            members.push((total, s.len));
            total += s.len_pad;
        }
        // Not widened off multiples of 16 frames (for the L1's sets): at
        // 16 × 16 the 4 extra columns cost a whole masked register per row
        // of every tile; without them 0.92× the CPU time there, 0.89× on the
        // real key-frames (docs/elastic.md).
        let lanes = (seqs.len() > 1).then(|| {
            let dim = seqs[0].dim;
            let mut cols = vec![0.0f32; dim * total];
            for (s, &(off, _)) in seqs.iter().zip(&members) {
                for k in 0..dim {
                    cols[k * total + off..][..s.len_pad].copy_from_slice(&s.cols[k * s.len_pad..][..s.len_pad]);
                }
            }
            Seq { len: total, dim, len_pad: total, rows: Vec::new(), cols }
        });
        Group { first, lanes, members }
    }
}

/// The library in groups of consecutive members of one dimension, each
/// up to [`GROUP_COLS`] columns (or one longer member alone).
pub(crate) fn groups(seqs: &[Seq]) -> Vec<Group> {
    let mut out = Vec::new();
    let mut first = 0;
    while first < seqs.len() {
        let (mut end, mut cols) = (first + 1, seqs[first].len_pad);
        while end < seqs.len() && seqs[end].dim == seqs[first].dim && cols + seqs[end].len_pad <= GROUP_COLS {
            cols += seqs[end].len_pad;
            end += 1;
        }
        out.push(Group::pack(first, &seqs[first..end]));
        first = end;
    }
    out
}

/// The unbounded elastic distances of `q` to every member of a packed
/// group, on `path`, into `out` (one per member): the same bits as
/// [`elastic_on`] pair by pair (the table holds the same frame distances,
/// and its programmes are the same code).
///
/// # Panics
/// If the group is not packed, `out` is not one per member, or the
/// dimensions differ.
pub(crate) fn group_on(path: Path, q: &Seq, g: &Group, t: Threshold, normalise: bool, out: &mut [f64]) {
    let lanes = g.lanes.as_ref().expect("a packed group");
    assert_eq!(q.dim, lanes.dim, "sequences of different feature dimensions");
    assert_eq!(out.len(), g.members.len());
    struct J<'a> {
        q: &'a Seq,
        lanes: &'a Seq,
        members: &'a [(usize, usize)],
        t: Threshold,
        normalise: bool,
        s: &'a mut Scratch,
        out: &'a mut [f64],
    }
    impl Job for J<'_> {
        type Out = ();
        #[inline(always)]
        fn run<K: Kern>(self) {
            group_with::<K>(self.q, self.lanes, self.members, (self.t, self.normalise), self.s, self.out)
        }
    }
    let members = &g.members[..];
    SCRATCH.with(|s| kernel::run(path, J { q, lanes, members, t, normalise, s: &mut s.borrow_mut(), out }))
}

/// [`group_on`] on kernel `K`: the query's frames are the tile rows over
/// the whole stream, then each member's programmes read its columns of the
/// table and its rows of the transpose.
#[inline(always)]
fn group_with<K: Kern>(
    q: &Seq,
    lanes: &Seq,
    members: &[(usize, usize)],
    (t, normalise): (Threshold, bool),
    s: &mut Scratch,
    out: &mut [f64],
) {
    let n = q.len;
    // As in elastic_with: the transpose takes 8 rows from each tile's first.
    let (xs, ts) = (lanes.len_pad, dp_len(n) + TILE);
    at_least(&mut s.dm, ts * xs + DP_SLACK);
    at_least(&mut s.dmt, dp_len(xs) * ts + DP_SLACK);
    let step = tile_rows(n);
    let mut i0 = 0;
    while i0 < n {
        let rows = step.min(n - i0);
        // SAFETY: i0 + rows ≤ n, equal dimensions (checked by group_on); the
        // table holds ts ≥ i0 + 8 rows of xs cells, the transpose dp_len(xs)
        // rows of ts ≥ i0 + 8 (plus slack).
        unsafe {
            K::tile::<true>(q, i0, rows, lanes, &mut s.dm[i0 * xs..]);
            K::transpose8(&s.dm[i0 * xs..], xs, &mut s.dmt[i0..], ts, xs);
        }
        i0 += rows;
    }
    let table = |&(off, m): &(usize, usize)| Table { ra: &s.dm[off..], sa: xs, rb: &s.dmt[off * ts..], sb: ts, n, m };
    let div = |&(_, m): &(usize, usize)| if normalise { (n as f64, m as f64) } else { (1.0, 1.0) };
    // SAFETY (both calls): a member's row of the table runs on into the
    // next member's columns or the next row (or the slack after the last);
    // its rows of the transpose have ts ≥ dp_len(n) cells.
    let mut outs = out.chunks_exact_mut(2);
    let mut pairs = members.chunks_exact(2);
    for (o, p) in (&mut outs).zip(&mut pairs) {
        let ([x, y], [dx, dy]) = ([table(&p[0]), table(&p[1])], [div(&p[0]), div(&p[1])]);
        o.copy_from_slice(&unsafe { together::<K, 2>([x, y], t, [dx, dy], &mut s.sides) });
    }
    if let (Some(o), Some(p)) = (outs.into_remainder().first_mut(), pairs.remainder().first()) {
        *o = unsafe { table(p).both_sides::<K>(t, div(p), &mut s.sides[0]) };
    }
}

/// Frame distances of frame `i` of `a` to every frame of `b` as the fast
/// kernel computes them (f32), for placing the boundaries.
fn kernel_row(a: &Seq, i: usize, b: &Seq) -> Vec<f64> {
    let mut out = vec![0.0f32; b.len_pad];
    kernel::tile_on(Path::Scalar, true, a, i, 1, b, &mut out);
    out[..b.len].iter().map(|&v| v as f64).collect()
}

/// One half of Eq. 6 by Eq. 8, written plainly in f64 over a full table
/// `d`; `first` and `last` are the boundary rows (see [`boundaries`]).
fn side_reference(d: &[Vec<f64>], first: &[f64], last: &[f64], t: Threshold) -> f64 {
    let (n, m) = (d.len(), d[0].len());
    let (b, tn) = boundaries(m, |j| first[j], |j| last[j], t);
    let inf = f64::INFINITY;
    let mut dl = vec![vec![inf; m]; n];
    dl[0][b] = d[0][b];
    for i in 1..n {
        for j in 0..m {
            let mut best = dl[i - 1][j];
            if j >= 1 {
                best = best.min(dl[i - 1][j - 1]);
            }
            if j >= 2 {
                best = best.min(dl[i - 1][j - 2]);
            }
            dl[i][j] = d[i][j] + best;
        }
    }
    end_cost(&dl[n - 1], |j| last[j], tn)
}

/// The elastic match of §4.3 as the paper writes it, in f64 throughout:
/// D = ½(D_L + D_R) (Eq. 6), d(i,j) the weighted Euclidean frame distance
/// (Eq. 7, weights already folded into the sequences), D_L by the
/// recursion of Eq. 8 from D_L(1,b) = d(1,b) with steps (i−1,j),
/// (i−1,j−1), (i−1,j−2), D_R the same with the roles of the motions
/// swapped. With `normalise`, each half is divided by the number of frames
/// it sums (D_L/N, D_R/M). b and e are placed by the f32 frame distances of
/// the fast kernel, so that the two implementations take the same
/// boundaries. The boundary rules for the cases the paper leaves
/// open are those of the crate documentation. This is the reference the fast
/// [`crate::distance`] is tested against.
///
/// ```
/// use elastic::{elastic_match, Seq, Threshold};
/// let a = Seq::from_rows(&[[0.0], [1.0], [2.0]]);
/// let b = Seq::from_rows(&[[0.0], [2.0]]);
/// // D_L: 0 + |1−2| + 0 (frame 2 of b serves frames 2 and 3 of a);
/// // D_R: 0 + 0 (b's frames match a's frames 1 and 3, skipping 2).
/// assert_eq!(elastic_match(&a, &b, Threshold::Absolute(0.5), false), 0.5);
/// ```
pub fn elastic_match(a: &Seq, b: &Seq, threshold: Threshold, normalise: bool) -> f64 {
    let d: Vec<Vec<f64>> = (0..a.len).map(|i| (0..b.len).map(|j| d64(a.row(i), b.row(j))).collect()).collect();
    let dt: Vec<Vec<f64>> = (0..b.len).map(|j| (0..a.len).map(|i| d[i][j]).collect()).collect();
    let (sl, sr) = if normalise { (a.len as f64, b.len as f64) } else { (1.0, 1.0) };
    let (a1, an) = (kernel_row(a, 0, b), kernel_row(a, a.len - 1, b));
    let (b1, bm) = (kernel_row(b, 0, a), kernel_row(b, b.len - 1, a));
    0.5 * (side_reference(&d, &a1, &an, threshold) / sl + side_reference(&dt, &b1, &bm, threshold) / sr)
}

#[cfg(test)]
mod tests {
    use super::*;
    use motion_model::rng::SplitMix64;

    fn seq(v: &[f64]) -> Seq {
        let rows: Vec<[f64; 1]> = v.iter().map(|&x| [x]).collect();
        Seq::from_rows(&rows)
    }

    fn both(a: &Seq, b: &Seq, t: Threshold, norm: bool) -> f64 {
        let r = elastic_match(a, b, t, norm);
        let f = elastic_fast(a, b, t, norm, f64::INFINITY).unwrap();
        assert!((r - f).abs() <= 1e-5 * r.max(1e-12), "reference {r} vs fast {f}");
        r
    }

    /// Every admissible warping path of one side, enumerated, and the rule
    /// for its end applied to the set of paths — independently of the DP.
    fn side_brute(d: &[Vec<f64>], first: &[f64], last: &[f64], t: Threshold) -> f64 {
        let (b, tn) = boundaries(first.len(), |j| first[j], |j| last[j], t);
        let ends: Vec<bool> = last.iter().map(|&x| x <= tn).collect();
        let mut paths: Vec<(usize, f64)> = Vec::new();
        fn walk(d: &[Vec<f64>], i: usize, j: usize, cost: f64, out: &mut Vec<(usize, f64)>) {
            let cost = cost + d[i][j];
            if i + 1 == d.len() {
                out.push((j, cost));
                return;
            }
            for s in 0..3 {
                if j + s < d[0].len() {
                    walk(d, i + 1, j + s, cost, out);
                }
            }
        }
        walk(d, 0, b, 0.0, &mut paths);
        let reachable_end = paths.iter().map(|p| p.0).filter(|&j| ends[j]).max();
        paths.iter().filter(|p| reachable_end.is_none_or(|e| p.0 == e)).map(|p| p.1).fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn dp_equals_exhaustive_enumeration_of_paths() {
        let mut rng = SplitMix64::new(42);
        for case in 0..400 {
            let n = 1 + rng.below(6);
            let m = 1 + rng.below(6);
            let dim = 1 + rng.below(3);
            let mk = |rng: &mut SplitMix64, len: usize| {
                Seq::from_rows(
                    &(0..len).map(|_| (0..dim).map(|_| rng.range(-1.0, 1.0)).collect::<Vec<f64>>()).collect::<Vec<_>>(),
                )
            };
            let a = mk(&mut rng, n);
            let b = mk(&mut rng, m);
            let t = match case % 3 {
                0 => Threshold::Absolute(rng.range(0.0, 1.5)),
                1 => Threshold::Relative(rng.range(0.0, 1.0)),
                _ => Threshold::Absolute(0.0),
            };
            let d: Vec<Vec<f64>> = (0..n).map(|i| (0..m).map(|j| d64(a.row(i), b.row(j))).collect()).collect();
            let dt: Vec<Vec<f64>> = (0..m).map(|j| (0..n).map(|i| d[i][j]).collect()).collect();
            let (a1, an) = (kernel_row(&a, 0, &b), kernel_row(&a, n - 1, &b));
            let (b1, bm) = (kernel_row(&b, 0, &a), kernel_row(&b, m - 1, &a));
            let want = 0.5 * (side_brute(&d, &a1, &an, t) + side_brute(&dt, &b1, &bm, t));
            let got = both(&a, &b, t, false);
            assert!((got - want).abs() <= 1e-12 * want.max(1.0), "case {case}: dp {got} vs paths {want}");
        }
    }

    #[test]
    fn hand_computed_regular_case() {
        // a = 0,1,2,3 ; b = 0,2,3 ; threshold 0.5 (absolute).
        // D_L: b = frame 1 (d=0), e = frame 3 (d(4,3)=0).
        //   path 1→1, 2→1 or 2 (cost 1 either way), 3→2 (0), 4→3 (0) → 1.
        // D_R: b = frame 1, e = frame 4; path 1→1, 2→3 (skip a's 2nd), 3→4 → 0.
        let a = seq(&[0.0, 1.0, 2.0, 3.0]);
        let b = seq(&[0.0, 2.0, 3.0]);
        assert_eq!(both(&a, &b, Threshold::Absolute(0.5), false), 0.5);
        // Normalised: ½(1/4 + 0/3).
        assert_eq!(both(&a, &b, Threshold::Absolute(0.5), true), 0.125);
    }

    #[test]
    fn boundary_b_is_the_first_frame_within_the_threshold() {
        // a = 5,6 ; b = 0,5,5,6. d(1,·) = 5,0,0,1 → b = 2nd frame (first ≤ 0.5);
        // D_L = d(1,2) + min over j∈{2,3,4} reachable of d(2,j) with e: d(2,·) = 6,1,1,0,
        // e = 4th frame (only one ≤ 0.5), reachable from 2 in one step of +2 → 0 + 0 = 0.
        // D_R: rows are b's frames: d(·,1) of a = 5,6 → nothing within 0.5 →
        // b' = nearest = a's 1st; e': d(a_i, b_4=6) = 1,0 → a's 2nd.
        //   path: b1→a1 (5), b2→a1 (0) or a2(1), b3→a1 (0), b4→a2 (0) → 5.
        let a = seq(&[5.0, 6.0]);
        let b = seq(&[0.0, 5.0, 5.0, 6.0]);
        assert_eq!(both(&a, &b, Threshold::Absolute(0.5), false), 2.5);
    }

    #[test]
    fn no_frame_within_the_threshold_falls_back_to_the_nearest() {
        // Threshold 0: b and e are the nearest frames (first and last argmin).
        // a = 0,10 ; b = 1,9,9. D_L: b = 1st (d=1), e: d(2,·)=9,1,1 → last argmin = 3rd,
        //   path 1→1 (1), 2→3 (1) = 2.
        // D_R: b' from d(·, b1=1) = 1,9 → a1; e' from d(·, b3=9) = 9,1 → a2.
        //   path b1→a1 (1), b2→a2 (1), b3→a2 (1) = 3.
        let a = seq(&[0.0, 10.0]);
        let b = seq(&[1.0, 9.0, 9.0]);
        assert_eq!(both(&a, &b, Threshold::Absolute(0.0), false), 2.5);
        // A huge threshold instead: every frame qualifies: b = first, e = last reachable.
        // D_L: 1→1 (1), 2→3 (1) = 2; D_R: b1→a1 (1), b2→a2 (1), b3→a2 (1) = 3.
        assert_eq!(both(&a, &b, Threshold::Absolute(100.0), false), 2.5);
    }

    #[test]
    fn e_before_b_gives_an_open_end() {
        // a = 0,5 against b = 5,5,0: first frame of a matches only b's 3rd,
        // last frame of a matches only b's 1st/2nd: e < b.
        // D_L: b = 3rd, no candidate end reachable (ends are 1st, 2nd) → open end:
        //   the only reachable cell of row 2 is column 3: d(2,3) = 5 → D_L = 0 + 5 = 5.
        // D_R (rows b): b' from d(·, b1=5) = 5,0 → a2; e' from d(·, b3=0) = 0,5 → a1 < b'.
        //   path b1→a2 (0), b2→a2 (0), b3→a2 (5) = 5 (open end, a2 only reachable).
        let a = seq(&[0.0, 5.0]);
        let b = seq(&[5.0, 5.0, 0.0]);
        assert_eq!(both(&a, &b, Threshold::Absolute(0.5), false), 5.0);
    }

    #[test]
    fn e_beyond_reach_takes_the_last_reachable_candidate_or_opens() {
        // a has 2 frames, b has 5: from b = 1st frame the path can reach the 3rd at most.
        // a = 0,4 ; b = 0,1,2,3,4 ; threshold 1.5: candidates for e: d(2,·) = 4,3,2,1,0
        //   → 4th, 5th (≤1.5) are both out of reach → open end: min(d(2,1..3)) = 2 → D_L = 2.
        // D_R: rows b (5) over a (2): b' = a1 (d = 0), e' = a2 (d(a_i, 4) = 4, 0):
        //   b1→a1 0, b2→a1 1, b3→a1 2 or a2 2, b4→a2 1, b5→a2 0 → 4. D = ½(2 + 4).
        // With threshold 2.5 the 3rd frame (d = 2) is a reachable candidate → D_L = 2.
        let a = seq(&[0.0, 4.0]);
        let b = seq(&[0.0, 1.0, 2.0, 3.0, 4.0]);
        assert_eq!(both(&a, &b, Threshold::Absolute(1.5), false), 3.0);
        assert_eq!(both(&a, &b, Threshold::Absolute(2.5), false), 3.0);
        // Threshold 3.5: the 2nd and 3rd frames are reachable candidates; the
        // last one (3rd, d = 2) ends the path → D_L = 2; D_R unchanged.
        assert_eq!(both(&a, &b, Threshold::Absolute(3.5), false), 3.0);
    }

    #[test]
    fn one_frame_sequences() {
        // N = 1: the path is the single cell (1, b).
        // a = 2 ; b = 0,2,2,5 ; threshold 0.5 → b = 2nd → D_L = 0.
        // D_R: rows b (4) over a (1): every cell is column 1: 2+0+0+3 = 5.
        let a = seq(&[2.0]);
        let b = seq(&[0.0, 2.0, 2.0, 5.0]);
        assert_eq!(both(&a, &b, Threshold::Absolute(0.5), false), 2.5);
        assert_eq!(both(&a, &a, Threshold::Absolute(0.5), false), 0.0);
        let c = seq(&[7.0]);
        assert_eq!(both(&a, &c, Threshold::Relative(0.3), false), 5.0);
    }

    #[test]
    fn very_different_lengths() {
        // A 2-frame motion against a 40-frame ramp: finite, symmetric, and
        // with normalisation comparable to an equal-length match.
        let long: Vec<f64> = (0..40).map(|i| i as f64 / 39.0).collect();
        let a = seq(&[0.0, 1.0]);
        let b = seq(&long);
        let d1 = both(&a, &b, Threshold::Relative(0.25), false);
        let d2 = both(&b, &a, Threshold::Relative(0.25), false);
        assert_eq!(d1, d2);
        assert!(d1.is_finite() && d1 > 0.0);
        // D_L: b = 1st frame (d = 0); the candidate ends (x ≥ 0.875, threshold
        // 0 + 0.25·(0.5 − 0)) lie beyond the 3 frames two rows can reach →
        // open end at the 3rd frame: 1 − 2/39. D_R: b's 40 frames each take
        // the nearer of 0 and 1 along a monotone path: 2·Σ_{i<20} i/39 = 380/39.
        let want = 0.5 * (37.0 / 39.0 + 380.0 / 39.0);
        assert!((d1 - want).abs() < 1e-6, "{d1} vs {want}");
        let n = both(&a, &b, Threshold::Relative(0.25), true);
        let want = 0.5 * (37.0 / 39.0 / 2.0 + 380.0 / 39.0 / 40.0);
        assert!((n - want).abs() < 1e-6, "{n} vs {want}");
    }

    #[test]
    fn relative_threshold_takes_the_row_minimum_plus_a_share_of_the_spread() {
        let row = [4.0, 1.0, 3.0, 2.0];
        let r = |j: usize| row[j];
        assert_eq!(effective_threshold(Threshold::Relative(0.0), 4, r), 1.0);
        assert_eq!(effective_threshold(Threshold::Relative(1.0), 4, r), 2.5);
        assert_eq!(effective_threshold(Threshold::Relative(0.5), 4, r), 1.75);
        assert_eq!(effective_threshold(Threshold::Absolute(0.2), 4, r), 1.0);
        assert_eq!(effective_threshold(Threshold::Absolute(3.2), 4, r), 3.2);
        assert_eq!(boundaries(4, r, r, Threshold::Absolute(3.2)), (1, 3.2));
    }

    #[test]
    fn identity_symmetry_and_sign_on_random_sequences() {
        let mut rng = SplitMix64::new(7);
        for _ in 0..50 {
            let dim = 1 + rng.below(50);
            let mk = |rng: &mut SplitMix64| {
                let len = 1 + rng.below(40);
                Seq::from_rows(
                    &(0..len).map(|_| (0..dim).map(|_| rng.normal()).collect::<Vec<f64>>()).collect::<Vec<_>>(),
                )
            };
            let (a, b) = (mk(&mut rng), mk(&mut rng));
            for t in [Threshold::Relative(0.25), Threshold::Absolute(2.0)] {
                for norm in [false, true] {
                    assert_eq!(elastic_fast(&a, &a, t, norm, f64::INFINITY), Some(0.0));
                    let ab = both(&a, &b, t, norm);
                    let ba = both(&b, &a, t, norm);
                    assert!(ab >= 0.0);
                    let fab = elastic_fast(&a, &b, t, norm, f64::INFINITY).unwrap();
                    let fba = elastic_fast(&b, &a, t, norm, f64::INFINITY).unwrap();
                    assert_eq!(fab.to_bits(), fba.to_bits(), "fast distance must be symmetric bit for bit");
                    assert_eq!(ab.to_bits(), ba.to_bits());
                }
            }
        }
    }
}
