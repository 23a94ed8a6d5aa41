//! The inner loop — frame distances of a few rows of one sequence against
//! every frame of another — and the CPU paths that run it.
//!
//! The columns of the other sequence are read from its transposed copy
//! (`dim × len_pad`, zero-padded to a multiple of [`PAD`]), so one row of
//! distances is a set of independent lanes and the sum over the feature
//! dimensions runs down each lane in the same order, `acc = fma(x−y, x−y,
//! acc)` for k = 0, 1, …. Vectorising across frames therefore never reorders
//! a sum: every [`Path`] — AVX-512, AVX2+FMA, NEON and the scalar loop
//! (`f32::mul_add`, a correctly rounded fused multiply-add) — gives the same
//! bits, on every machine and for every thread count (tested path against
//! path). The square roots (`dists`) are correctly rounded on every path too.
//!
//! A match is compiled once per path: `run` calls a `Job` inside a
//! function compiled with that path's target features, and the job's code
//! (the tiles and the dynamic programmes, all `#[inline(always)]`) is inlined
//! into it, so the path is chosen once per pair, not once per row.

use crate::Seq;
use std::sync::atomic::{AtomicU8, Ordering};

/// Column padding of the transposed copy. Key-frame sequences are short (16
/// frames on average on bandai-namco-1), so padding to a whole register
/// would compute up to 15 wasted columns per row; the paths finish a
/// multiple of 4 with a narrower or masked register instead.
pub const PAD: usize = 4;

/// Rows computed together (at most); they share each load of the other
/// sequence.
pub const TILE: usize = 8;

/// An implementation of the kernel (and of the elastic dynamic programme's
/// rows, which are vectorised with the same instruction set).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Path {
    /// x86_64 with AVX-512F: 16 f32 lanes, masked tails.
    Avx512,
    /// x86_64 with AVX2 and FMA: 8 f32 lanes.
    Avx2,
    /// aarch64 Advanced SIMD: 4 f32 lanes.
    Neon,
    /// Plain Rust, one lane at a time: every CPU.
    Scalar,
}

impl Path {
    /// Every path, fastest first.
    pub const ALL: [Path; 4] = [Path::Avx512, Path::Avx2, Path::Neon, Path::Scalar];

    pub fn name(self) -> &'static str {
        match self {
            Path::Avx512 => "avx512",
            Path::Avx2 => "avx2+fma",
            Path::Neon => "neon",
            Path::Scalar => "scalar",
        }
    }

    /// `None` when the path runs here, otherwise why not (for reports of
    /// what was not tested or measured).
    pub fn missing(self) -> Option<&'static str> {
        match self {
            Path::Scalar => None,
            #[cfg(all(target_arch = "x86_64", avx512_intrinsics))]
            Path::Avx512 => (!(x86::has_avx2_fma() && std::arch::is_x86_feature_detected!("avx512f")))
                .then_some("CPU lacks avx512f"),
            #[cfg(all(target_arch = "x86_64", not(avx512_intrinsics)))]
            Path::Avx512 => Some("built by a Rust older than 1.89 (no AVX-512 intrinsics)"),
            #[cfg(target_arch = "x86_64")]
            Path::Avx2 => (!x86::has_avx2_fma()).then_some("CPU lacks avx2+fma"),
            #[cfg(target_arch = "aarch64")]
            Path::Neon => None,
            #[allow(unreachable_patterns)]
            Path::Avx512 | Path::Avx2 => Some("not an x86_64 build"),
            #[allow(unreachable_patterns)]
            Path::Neon => Some("not an aarch64 build"),
        }
    }

    pub fn available(self) -> bool {
        self.missing().is_none()
    }

    /// The fastest path this CPU runs (detected once).
    pub fn best() -> Path {
        static BEST: AtomicU8 = AtomicU8::new(u8::MAX);
        let i = BEST.load(Ordering::Relaxed);
        if let Some(&p) = Path::ALL.get(i as usize) {
            return p;
        }
        let i = Path::ALL.iter().position(|p| p.available()).expect("scalar always runs");
        BEST.store(i as u8, Ordering::Relaxed);
        Path::ALL[i]
    }
}

impl std::fmt::Display for Path {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// What one path provides. The safety contract of every method: the CPU
/// has the path's features (checked by [`run`]), and the buffers are as
/// each method says.
pub(crate) trait Kern {
    /// f32 lanes of the widest register the tiles use.
    const LANES: usize;

    /// `out[r * b.len_pad + j] = Σ_k (a[i0 + r][k] − b[j][k])²` (its root
    /// with `SQRT`) for `r < rows ≤ TILE` and every padded column j
    /// (padding columns hold garbage the callers ignore).
    ///
    /// # Safety
    /// `i0 + rows ≤ a.len`, `a.dim == b.dim`, `out.len() ≥ rows * b.len_pad`.
    #[inline(always)]
    unsafe fn tile<const SQRT: bool>(a: &Seq, i0: usize, rows: usize, b: &Seq, out: &mut [f32]) {
        Self::tile_strided::<SQRT>(a, i0, rows, b, out, b.len_pad)
    }

    /// [`Kern::tile`] with rows `stride` ≥ `b.len_pad` apart in `out`.
    ///
    /// # Safety
    /// As `tile`, with `out.len() ≥ (rows − 1) * stride + b.len_pad`.
    unsafe fn tile_strided<const SQRT: bool>(a: &Seq, i0: usize, rows: usize, b: &Seq, out: &mut [f32], stride: usize);

    /// One row of Eq. 8: `c[j] = d[j] + min(p[j], p[j−1], p[j−2])` for
    /// `j < m` (cells before the first are infinite), returning the row's
    /// minimum when `TRACK` (else 0). The cells from `m` to the end of the
    /// last vector are written with garbage that never reaches a cell
    /// below `m`.
    ///
    /// # Safety
    /// `p`, `c` and `d` hold at least `m` rounded up to [`DP_SLACK`] cells.
    unsafe fn dp_row<const TRACK: bool>(p: &[f64], c: &mut [f64], d: &[f32], m: usize) -> f64;

    /// [`Kern::dp_row`] on a row of at most [`SHORT`] cells held by value,
    /// for the compiler to keep in registers: a row stored and loaded back
    /// puts a store-to-load forwarding on every row's chain. Cells from `m`
    /// on are garbage that never reaches a cell below `m`.
    ///
    /// # Safety
    /// `m ≤ SHORT`; `d` holds `dp_len(m)` values.
    #[inline(always)]
    unsafe fn dp_short<const TRACK: bool>(p: [f64; SHORT], d: &[f32], m: usize) -> ([f64; SHORT], f64) {
        let mut c = [0.0; SHORT];
        let lo = Self::dp_row::<TRACK>(&p, &mut c, d, m);
        (c, lo)
    }

    /// The transpose of 8 rows: `dst[j * ds + r] = src[r * ss + j]` for
    /// `r < 8` and `j < cols`; the vector paths write whole blocks of 8
    /// columns.
    ///
    /// # Safety
    /// `src` holds 8 rows of stride `ss` ≥ `cols`, and `dst` holds
    /// `dp_len(cols)` rows of stride `ds` ≥ 8.
    #[inline(always)]
    unsafe fn transpose8(src: &[f32], ss: usize, dst: &mut [f32], ds: usize, cols: usize) {
        for r in 0..8 {
            for (j, &v) in src[r * ss..r * ss + cols].iter().enumerate() {
                dst[j * ds + r] = v;
            }
        }
    }
}

/// The longest row [`Kern::dp_short`] holds: two AVX-512 vectors of f64,
/// 16 frames (rows of up to 32 were tried and not resolved from the noise:
/// docs/elastic.md, "Per-pair cost").
pub(crate) const SHORT: usize = 16;

/// Rows per tile for a sequence of `n` rows: as even as [`TILE`] allows
/// (17 → 6, 6, 5 rather than 8, 8, 1), because a tile of few rows waits on
/// the latency of its multiply-adds instead of filling the pipes.
pub(crate) fn tile_rows(n: usize) -> usize {
    n.div_ceil(n.div_ceil(TILE).max(1))
}

/// The cost of a table with `x`'s frames as tile rows and `y`'s as lanes:
/// rows × registers per row (the last register of a row may be mostly
/// padding: 17 frames take two 16-lane registers, 16 take one).
pub(crate) fn tile_cost<K: Kern>(x: &Seq, y: &Seq) -> usize {
    x.len * y.len_pad.div_ceil(K::LANES)
}

/// The dynamic programme rows are computed a whole vector at a time: the
/// buffers they read and write are this many cells longer than a row (the
/// widest vector, 8 f64).
pub(crate) const DP_SLACK: usize = 8;

/// Rounds a row length up to whole vectors of the dynamic programme.
pub(crate) fn dp_len(m: usize) -> usize {
    m.div_ceil(DP_SLACK) * DP_SLACK
}

/// A computation to run on one path, its code compiled with the path's
/// target features. Implementations mark `run` `#[inline(always)]`.
pub(crate) trait Job {
    type Out;
    fn run<K: Kern>(self) -> Self::Out;
}

/// Runs `job` on `path`.
///
/// # Panics
/// If the CPU cannot run `path`.
#[inline]
pub(crate) fn run<J: Job>(path: Path, job: J) -> J::Out {
    if path == Path::Scalar {
        return job.run::<Scalar>();
    }
    assert!(path == Path::best() || path.available(), "kernel path {path} does not run here");
    match path {
        // SAFETY: the CPU has the path's features (checked above).
        #[cfg(all(target_arch = "x86_64", avx512_intrinsics))]
        Path::Avx512 => unsafe { x86::run_avx512(job) },
        #[cfg(target_arch = "x86_64")]
        Path::Avx2 => unsafe { x86::run_avx2(job) },
        #[cfg(target_arch = "aarch64")]
        Path::Neon => neon::run(job),
        _ => unreachable!("checked above"),
    }
}

/// Frame distances (squared, or their roots with `sqrt`) of rows `i0..i0 +
/// rows` of `a` against every padded column of `b` on `path`, into
/// `out[r * b.len_pad + j]`, checked (tests, benchmarks; padding columns
/// hold garbage).
pub fn tile_on(path: Path, sqrt: bool, a: &Seq, i0: usize, rows: usize, b: &Seq, out: &mut [f32]) {
    assert!((1..=TILE).contains(&rows) && i0 + rows <= a.len);
    assert_eq!(a.dim, b.dim);
    assert!(out.len() >= rows * b.len_pad);
    struct T<'a> {
        sqrt: bool,
        a: &'a Seq,
        i0: usize,
        rows: usize,
        b: &'a Seq,
        out: &'a mut [f32],
    }
    impl Job for T<'_> {
        type Out = ();
        #[inline(always)]
        fn run<K: Kern>(self) {
            // SAFETY: checked by tile_on.
            unsafe {
                if self.sqrt {
                    K::tile::<true>(self.a, self.i0, self.rows, self.b, self.out)
                } else {
                    K::tile::<false>(self.a, self.i0, self.rows, self.b, self.out)
                }
            }
        }
    }
    run(path, T { sqrt, a, i0, rows, b, out })
}

/// Squared frame distances of rows `i0..i0 + rows` of `a` against every
/// padded column of `b` on the best path (see [`tile_on`]).
pub fn sq_dists(a: &Seq, i0: usize, rows: usize, b: &Seq, out: &mut [f32]) {
    tile_on(Path::best(), false, a, i0, rows, b, out)
}

/// [`sq_dists`] with the square root taken in the tile: the frame
/// distances of Eq. 7.
pub fn dists(a: &Seq, i0: usize, rows: usize, b: &Seq, out: &mut [f32]) {
    tile_on(Path::best(), true, a, i0, rows, b, out)
}

/// Smaller of two costs; costs are never NaN, so a compare-and-select does
/// (it vectorises where `f64::min`'s NaN rule does not), and every path's
/// vector minimum gives the same bits.
#[inline(always)]
pub(crate) fn mn(a: f64, b: f64) -> f64 {
    if b < a {
        b
    } else {
        a
    }
}

/// The reference order of operations, one lane at a time.
pub(crate) struct Scalar;

impl Kern for Scalar {
    const LANES: usize = 1;
    #[inline(always)]
    unsafe fn tile_strided<const SQRT: bool>(a: &Seq, i0: usize, rows: usize, b: &Seq, out: &mut [f32], stride: usize) {
        let lp = b.len_pad;
        for r in 0..rows {
            let x = a.row(i0 + r);
            let o = &mut out[r * stride..r * stride + lp];
            o.fill(0.0);
            for (k, &xk) in x.iter().enumerate() {
                let col = &b.cols[k * lp..(k + 1) * lp];
                for (acc, &y) in o.iter_mut().zip(col) {
                    let d = xk - y;
                    *acc = d.mul_add(d, *acc);
                }
            }
            if SQRT {
                o.iter_mut().for_each(|v| *v = v.sqrt());
            }
        }
    }

    #[inline(always)]
    unsafe fn dp_row<const TRACK: bool>(p: &[f64], c: &mut [f64], d: &[f32], m: usize) -> f64 {
        let (p, c, d) = (&p[..m], &mut c[..m], &d[..m]);
        let inf = f64::INFINITY;
        let mut lo = inf;
        let (mut p2, mut p1) = (inf, inf);
        for j in 0..m {
            let v = d[j] as f64 + mn(mn(p[j], p1), p2);
            c[j] = v;
            if TRACK {
                lo = mn(lo, v);
            }
            (p2, p1) = (p1, p[j]);
        }
        if TRACK {
            lo
        } else {
            0.0
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{mn, Job, Kern, Seq, PAD, SHORT};
    use std::arch::x86_64::*;

    pub(super) fn has_avx2_fma() -> bool {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }

    #[cfg(avx512_intrinsics)]
    #[allow(clippy::incompatible_msrv)] // only built by Rust ≥ 1.89 (build.rs)
    #[target_feature(enable = "avx512f,avx2,fma")]
    pub(super) unsafe fn run_avx512<J: Job>(job: J) -> J::Out {
        job.run::<Avx512>()
    }

    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn run_avx2<J: Job>(job: J) -> J::Out {
        job.run::<Avx2>()
    }

    #[cfg(avx512_intrinsics)]
    pub(crate) struct Avx512;
    pub(crate) struct Avx2;

    /// The square root of the fused variant, written inline at each store.
    macro_rules! fin {
        ($sqrt:expr, $f:ident, $v:expr) => {
            if $sqrt {
                $f($v)
            } else {
                $v
            }
        };
    }

    #[cfg(avx512_intrinsics)]
    #[allow(clippy::incompatible_msrv)] // only built by Rust ≥ 1.89 (build.rs)
    impl Kern for Avx512 {
        const LANES: usize = 16;
        #[inline(always)]
        unsafe fn tile_strided<const SQRT: bool>(
            a: &Seq,
            i0: usize,
            rows: usize,
            b: &Seq,
            out: &mut [f32],
            stride: usize,
        ) {
            match rows {
                8 => tile512::<8, SQRT>(a, i0, b, out, stride),
                7 => tile512::<7, SQRT>(a, i0, b, out, stride),
                6 => tile512::<6, SQRT>(a, i0, b, out, stride),
                5 => tile512::<5, SQRT>(a, i0, b, out, stride),
                4 => tile512::<4, SQRT>(a, i0, b, out, stride),
                3 => tile512::<3, SQRT>(a, i0, b, out, stride),
                2 => tile512::<2, SQRT>(a, i0, b, out, stride),
                _ => tile512::<1, SQRT>(a, i0, b, out, stride),
            }
        }

        /// Eight cells at a time. Each vector of the previous row is loaded
        /// exactly as it was stored (same address, same width), so the CPU
        /// forwards it from the store; the predecessors j−1 and j−2 are
        /// made by shifting in the end of the vector before (`valignq`).
        /// Loads across the previous row's stores would make each row wait
        /// until the last reached the cache.
        #[inline(always)]
        unsafe fn dp_row<const TRACK: bool>(p: &[f64], c: &mut [f64], d: &[f32], m: usize) -> f64 {
            let (pp, cp, dp) = (p.as_ptr(), c.as_mut_ptr(), d.as_ptr());
            let mut lo = _mm512_set1_pd(f64::INFINITY);
            let mut back = lo;
            let mut j = 0;
            while j < m {
                let here = _mm512_loadu_pd(pp.add(j));
                let v = cell512(here, back, dp.add(j));
                _mm512_storeu_pd(cp.add(j), v);
                if TRACK {
                    // Only the cells below m count.
                    lo = _mm512_mask_min_pd(lo, mask8(m - j), lo, v);
                }
                back = here;
                j += 8;
            }
            if TRACK {
                _mm512_reduce_min_pd(lo)
            } else {
                0.0
            }
        }

        /// The row in one or two registers, each cell as `dp_row` computes
        /// it (the same shifts, minima and addition).
        #[inline(always)]
        unsafe fn dp_short<const TRACK: bool>(p: [f64; SHORT], d: &[f32], m: usize) -> ([f64; SHORT], f64) {
            let inf = _mm512_set1_pd(f64::INFINITY);
            let (pp, dp) = (p.as_ptr(), d.as_ptr());
            let p0 = _mm512_loadu_pd(pp);
            let c0 = cell512(p0, inf, dp);
            let mut c = [0.0; SHORT];
            _mm512_storeu_pd(c.as_mut_ptr(), c0);
            let mut lo = if TRACK { _mm512_mask_min_pd(inf, mask8(m), inf, c0) } else { inf };
            if m > 8 {
                let c1 = cell512(_mm512_loadu_pd(pp.add(8)), p0, dp.add(8));
                _mm512_storeu_pd(c.as_mut_ptr().add(8), c1);
                if TRACK {
                    lo = _mm512_mask_min_pd(lo, mask8(m - 8), lo, c1);
                }
            }
            (c, if TRACK { _mm512_reduce_min_pd(lo) } else { 0.0 })
        }

        #[inline(always)]
        unsafe fn transpose8(src: &[f32], ss: usize, dst: &mut [f32], ds: usize, cols: usize) {
            transpose8x8(src, ss, dst, ds, cols)
        }
    }

    /// Eight cells of an elastic row, `d + min(p[j], p[j−1], p[j−2])`,
    /// `[j−2, j−1]` shifted in from the vector before (`back`).
    #[cfg(avx512_intrinsics)]
    #[allow(clippy::incompatible_msrv)] // only built by Rust ≥ 1.89 (build.rs)
    #[inline(always)]
    unsafe fn cell512(here: __m512d, back: __m512d, d: *const f32) -> __m512d {
        let (h, b) = (_mm512_castpd_si512(here), _mm512_castpd_si512(back));
        let one = _mm512_castsi512_pd(_mm512_alignr_epi64::<7>(h, b));
        let two = _mm512_castsi512_pd(_mm512_alignr_epi64::<6>(h, b));
        let best = _mm512_min_pd(_mm512_min_pd(here, one), two);
        _mm512_add_pd(_mm512_cvtps_pd(_mm256_loadu_ps(d)), best)
    }

    /// The first `k` of 8 lanes (all from 8 on).
    #[cfg(avx512_intrinsics)]
    #[allow(clippy::incompatible_msrv)] // only built by Rust ≥ 1.89 (build.rs)
    #[inline(always)]
    fn mask8(k: usize) -> __mmask8 {
        if k >= 8 {
            0xff
        } else {
            (1u8 << k) - 1
        }
    }

    /// 8 × 8 blocks transposed in registers (unpack, shuffle, lane swap).
    #[inline(always)]
    unsafe fn transpose8x8(src: &[f32], ss: usize, dst: &mut [f32], ds: usize, cols: usize) {
        let (s, d) = (src.as_ptr(), dst.as_mut_ptr());
        let mut j = 0;
        while j < cols {
            let r: [__m256; 8] = std::array::from_fn(|k| _mm256_loadu_ps(s.add(k * ss + j)));
            let t0 = _mm256_unpacklo_ps(r[0], r[1]);
            let t1 = _mm256_unpackhi_ps(r[0], r[1]);
            let t2 = _mm256_unpacklo_ps(r[2], r[3]);
            let t3 = _mm256_unpackhi_ps(r[2], r[3]);
            let t4 = _mm256_unpacklo_ps(r[4], r[5]);
            let t5 = _mm256_unpackhi_ps(r[4], r[5]);
            let t6 = _mm256_unpacklo_ps(r[6], r[7]);
            let t7 = _mm256_unpackhi_ps(r[6], r[7]);
            let u0 = _mm256_shuffle_ps::<0x44>(t0, t2);
            let u1 = _mm256_shuffle_ps::<0xee>(t0, t2);
            let u2 = _mm256_shuffle_ps::<0x44>(t1, t3);
            let u3 = _mm256_shuffle_ps::<0xee>(t1, t3);
            let u4 = _mm256_shuffle_ps::<0x44>(t4, t6);
            let u5 = _mm256_shuffle_ps::<0xee>(t4, t6);
            let u6 = _mm256_shuffle_ps::<0x44>(t5, t7);
            let u7 = _mm256_shuffle_ps::<0xee>(t5, t7);
            let out = [
                _mm256_permute2f128_ps::<0x20>(u0, u4),
                _mm256_permute2f128_ps::<0x20>(u1, u5),
                _mm256_permute2f128_ps::<0x20>(u2, u6),
                _mm256_permute2f128_ps::<0x20>(u3, u7),
                _mm256_permute2f128_ps::<0x31>(u0, u4),
                _mm256_permute2f128_ps::<0x31>(u1, u5),
                _mm256_permute2f128_ps::<0x31>(u2, u6),
                _mm256_permute2f128_ps::<0x31>(u3, u7),
            ];
            for (k, &v) in out.iter().enumerate() {
                _mm256_storeu_ps(d.add((j + k) * ds), v);
            }
            j += 8;
        }
    }

    /// R rows × 32, then 16, columns of accumulators (up to 16 registers)
    /// hide the FMA latency; each column load is shared by the R rows. The
    /// last 4, 8 or 12 columns use one masked register.
    #[cfg(avx512_intrinsics)]
    #[allow(clippy::incompatible_msrv)] // only built by Rust ≥ 1.89 (build.rs)
    #[inline(always)]
    unsafe fn tile512<const R: usize, const SQRT: bool>(a: &Seq, i0: usize, b: &Seq, out: &mut [f32], stride: usize) {
        let lp = b.len_pad;
        let dim = a.dim;
        let cols = b.cols.as_ptr();
        let arow: [*const f32; R] = std::array::from_fn(|r| a.rows.as_ptr().add((i0 + r) * dim));
        let o = out.as_mut_ptr();
        let mut j = 0;
        while j + 32 <= lp {
            let mut lo = [_mm512_setzero_ps(); R];
            let mut hi = [_mm512_setzero_ps(); R];
            for k in 0..dim {
                let c = cols.add(k * lp + j);
                let y0 = _mm512_loadu_ps(c);
                let y1 = _mm512_loadu_ps(c.add(16));
                for r in 0..R {
                    let x = _mm512_set1_ps(*arow[r].add(k));
                    let d0 = _mm512_sub_ps(x, y0);
                    let d1 = _mm512_sub_ps(x, y1);
                    lo[r] = _mm512_fmadd_ps(d0, d0, lo[r]);
                    hi[r] = _mm512_fmadd_ps(d1, d1, hi[r]);
                }
            }
            for r in 0..R {
                _mm512_storeu_ps(o.add(r * stride + j), fin!(SQRT, _mm512_sqrt_ps, lo[r]));
                _mm512_storeu_ps(o.add(r * stride + j + 16), fin!(SQRT, _mm512_sqrt_ps, hi[r]));
            }
            j += 32;
        }
        while j < lp {
            // 16 columns, or the last 4, 8 or 12 (lp is a multiple of PAD).
            const _: () = assert!(PAD == 4);
            let k: __mmask16 = if lp - j >= 16 { 0xffff } else { (1u16 << (lp - j)) - 1 };
            let mut acc = [_mm512_setzero_ps(); R];
            for kk in 0..dim {
                let y = _mm512_maskz_loadu_ps(k, cols.add(kk * lp + j));
                for r in 0..R {
                    let x = _mm512_set1_ps(*arow[r].add(kk));
                    let d = _mm512_sub_ps(x, y);
                    acc[r] = _mm512_fmadd_ps(d, d, acc[r]);
                }
            }
            for (r, &v) in acc.iter().enumerate() {
                _mm512_mask_storeu_ps(o.add(r * stride + j), k, fin!(SQRT, _mm512_sqrt_ps, v));
            }
            j += 16;
        }
    }

    impl Kern for Avx2 {
        const LANES: usize = 8;
        #[inline(always)]
        unsafe fn tile_strided<const SQRT: bool>(
            a: &Seq,
            i0: usize,
            rows: usize,
            b: &Seq,
            out: &mut [f32],
            stride: usize,
        ) {
            // Two tiles of 4 rows: 8 accumulators each already fill the
            // two FMA pipes.
            let mut r0 = 0;
            while r0 < rows {
                let o = &mut out[r0 * stride..];
                match rows - r0 {
                    1 => tile256::<1, SQRT>(a, i0 + r0, b, o, stride),
                    2 => tile256::<2, SQRT>(a, i0 + r0, b, o, stride),
                    3 => tile256::<3, SQRT>(a, i0 + r0, b, o, stride),
                    _ => tile256::<4, SQRT>(a, i0 + r0, b, o, stride),
                }
                r0 += 4;
            }
        }

        /// Four cells at a time, the previous row loaded as it was stored
        /// (see the AVX-512 row).
        #[inline(always)]
        unsafe fn dp_row<const TRACK: bool>(p: &[f64], c: &mut [f64], d: &[f32], m: usize) -> f64 {
            let (pp, cp, dp) = (p.as_ptr(), c.as_mut_ptr(), d.as_ptr());
            let mut lo = _mm256_set1_pd(f64::INFINITY);
            let mut back = lo;
            let mut j = 0;
            while j + 4 <= m {
                let v = row4(pp.add(j), &mut back, dp.add(j));
                _mm256_storeu_pd(cp.add(j), v);
                if TRACK {
                    lo = _mm256_min_pd(lo, v);
                }
                j += 4;
            }
            let mut low = f64::INFINITY;
            if TRACK {
                let l = _mm_min_pd(_mm256_castpd256_pd128(lo), _mm256_extractf128_pd::<1>(lo));
                low = mn(_mm_cvtsd_f64(l), _mm_cvtsd_f64(_mm_unpackhi_pd(l, l)));
            }
            if j < m {
                // The last 1–3 cells, from a whole vector (the buffers have
                // slack), counted one by one.
                let v = row4(pp.add(j), &mut back, dp.add(j));
                _mm256_storeu_pd(cp.add(j), v);
                if TRACK {
                    let mut t = [0.0f64; 4];
                    _mm256_storeu_pd(t.as_mut_ptr(), v);
                    t[..m - j].iter().for_each(|&x| low = mn(low, x));
                }
            }
            if TRACK {
                low
            } else {
                0.0
            }
        }

        #[inline(always)]
        unsafe fn transpose8(src: &[f32], ss: usize, dst: &mut [f32], ds: usize, cols: usize) {
            transpose8x8(src, ss, dst, ds, cols)
        }
    }

    /// Four cells of an elastic row: `[j−2, j−1]` shifted in from `back`.
    #[inline(always)]
    unsafe fn row4(p: *const f64, back: &mut __m256d, d: *const f32) -> __m256d {
        let here = _mm256_loadu_pd(p);
        let two = _mm256_permute2f128_pd::<0x21>(*back, here); // j−2, j−1, j, j+1
        let one = _mm256_shuffle_pd::<0b0101>(two, here); // j−1, j, j+1, j+2
        *back = here;
        let best = _mm256_min_pd(_mm256_min_pd(here, one), two);
        _mm256_add_pd(_mm256_cvtps_pd(_mm_loadu_ps(d)), best)
    }

    /// R rows × 16 columns of accumulators (up to 8 registers); the odd last
    /// 8 and 4 columns with one 256-bit and one 128-bit register.
    #[inline(always)]
    unsafe fn tile256<const R: usize, const SQRT: bool>(a: &Seq, i0: usize, b: &Seq, out: &mut [f32], stride: usize) {
        let lp = b.len_pad;
        let dim = a.dim;
        let cols = b.cols.as_ptr();
        let arow: [*const f32; R] = std::array::from_fn(|r| a.rows.as_ptr().add((i0 + r) * dim));
        let o = out.as_mut_ptr();
        let mut j = 0;
        while j + 16 <= lp {
            let mut lo = [_mm256_setzero_ps(); R];
            let mut hi = [_mm256_setzero_ps(); R];
            for k in 0..dim {
                let c = cols.add(k * lp + j);
                let y0 = _mm256_loadu_ps(c);
                let y1 = _mm256_loadu_ps(c.add(8));
                for r in 0..R {
                    let x = _mm256_broadcast_ss(&*arow[r].add(k));
                    let d0 = _mm256_sub_ps(x, y0);
                    let d1 = _mm256_sub_ps(x, y1);
                    lo[r] = _mm256_fmadd_ps(d0, d0, lo[r]);
                    hi[r] = _mm256_fmadd_ps(d1, d1, hi[r]);
                }
            }
            for r in 0..R {
                _mm256_storeu_ps(o.add(r * stride + j), fin!(SQRT, _mm256_sqrt_ps, lo[r]));
                _mm256_storeu_ps(o.add(r * stride + j + 8), fin!(SQRT, _mm256_sqrt_ps, hi[r]));
            }
            j += 16;
        }
        if j + 8 <= lp {
            let mut acc = [_mm256_setzero_ps(); R];
            for k in 0..dim {
                let y = _mm256_loadu_ps(cols.add(k * lp + j));
                for r in 0..R {
                    let x = _mm256_broadcast_ss(&*arow[r].add(k));
                    let d = _mm256_sub_ps(x, y);
                    acc[r] = _mm256_fmadd_ps(d, d, acc[r]);
                }
            }
            for (r, &v) in acc.iter().enumerate() {
                _mm256_storeu_ps(o.add(r * stride + j), fin!(SQRT, _mm256_sqrt_ps, v));
            }
            j += 8;
        }
        if j < lp {
            const _: () = assert!(PAD == 4);
            let mut acc = [_mm_setzero_ps(); R];
            for k in 0..dim {
                let y = _mm_loadu_ps(cols.add(k * lp + j));
                for r in 0..R {
                    let x = _mm_broadcast_ss(&*arow[r].add(k));
                    let d = _mm_sub_ps(x, y);
                    acc[r] = _mm_fmadd_ps(d, d, acc[r]);
                }
            }
            for (r, &v) in acc.iter().enumerate() {
                _mm_storeu_ps(o.add(r * stride + j), fin!(SQRT, _mm_sqrt_ps, v));
            }
        }
    }
}

#[cfg(target_arch = "aarch64")]
mod neon {
    use super::{mn, Job, Kern, Seq, PAD};
    use std::arch::aarch64::*;

    /// NEON is part of every aarch64 target, so its code needs no wrapper
    /// with extra target features.
    #[inline(always)]
    pub(super) fn run<J: Job>(job: J) -> J::Out {
        job.run::<Neon>()
    }

    pub(crate) struct Neon;

    impl Kern for Neon {
        const LANES: usize = 4;
        #[inline(always)]
        unsafe fn tile_strided<const SQRT: bool>(
            a: &Seq,
            i0: usize,
            rows: usize,
            b: &Seq,
            out: &mut [f32],
            stride: usize,
        ) {
            let mut r0 = 0;
            while r0 < rows {
                let o = &mut out[r0 * stride..];
                match rows - r0 {
                    1 => tile128::<1, SQRT>(a, i0 + r0, b, o, stride),
                    2 => tile128::<2, SQRT>(a, i0 + r0, b, o, stride),
                    3 => tile128::<3, SQRT>(a, i0 + r0, b, o, stride),
                    _ => tile128::<4, SQRT>(a, i0 + r0, b, o, stride),
                }
                r0 += 4;
            }
        }

        /// Two cells at a time, the previous row loaded as it was stored.
        #[inline(always)]
        unsafe fn dp_row<const TRACK: bool>(p: &[f64], c: &mut [f64], d: &[f32], m: usize) -> f64 {
            let (pp, cp, dp) = (p.as_ptr(), c.as_mut_ptr(), d.as_ptr());
            let mut lo = vdupq_n_f64(f64::INFINITY);
            let mut back = lo;
            let mut j = 0;
            while j < m {
                let here = vld1q_f64(pp.add(j));
                let one = vextq_f64::<1>(back, here); // j−1, j
                let best = vminq_f64(vminq_f64(here, one), back);
                let v = vaddq_f64(vcvt_f64_f32(vld1_f32(dp.add(j))), best);
                vst1q_f64(cp.add(j), v);
                if TRACK {
                    lo = if m - j >= 2 { vminq_f64(lo, v) } else { vminq_f64(lo, vdupq_laneq_f64::<0>(v)) };
                }
                back = here;
                j += 2;
            }
            if TRACK {
                mn(vgetq_lane_f64::<0>(lo), vgetq_lane_f64::<1>(lo))
            } else {
                0.0
            }
        }
    }

    /// R rows × 16 columns of accumulators (up to 16 registers), then 4
    /// columns at a time.
    #[inline(always)]
    unsafe fn tile128<const R: usize, const SQRT: bool>(a: &Seq, i0: usize, b: &Seq, out: &mut [f32], stride: usize) {
        const _: () = assert!(PAD == 4);
        let lp = b.len_pad;
        let dim = a.dim;
        let cols = b.cols.as_ptr();
        let arow: [*const f32; R] = std::array::from_fn(|r| a.rows.as_ptr().add((i0 + r) * dim));
        let o = out.as_mut_ptr();
        let fin = |v: float32x4_t| if SQRT { vsqrtq_f32(v) } else { v };
        let mut j = 0;
        while j + 16 <= lp {
            let mut acc = [[vdupq_n_f32(0.0); 4]; R];
            for k in 0..dim {
                let c = cols.add(k * lp + j);
                let y = [vld1q_f32(c), vld1q_f32(c.add(4)), vld1q_f32(c.add(8)), vld1q_f32(c.add(12))];
                for r in 0..R {
                    let x = vdupq_n_f32(*arow[r].add(k));
                    for q in 0..4 {
                        let d = vsubq_f32(x, y[q]);
                        acc[r][q] = vfmaq_f32(acc[r][q], d, d);
                    }
                }
            }
            for r in 0..R {
                for q in 0..4 {
                    vst1q_f32(o.add(r * stride + j + 4 * q), fin(acc[r][q]));
                }
            }
            j += 16;
        }
        while j < lp {
            let mut acc = [vdupq_n_f32(0.0); R];
            for k in 0..dim {
                let y = vld1q_f32(cols.add(k * lp + j));
                for r in 0..R {
                    let d = vsubq_f32(vdupq_n_f32(*arow[r].add(k)), y);
                    acc[r] = vfmaq_f32(acc[r], d, d);
                }
            }
            for (r, &v) in acc.iter().enumerate() {
                vst1q_f32(o.add(r * stride + j), fin(v));
            }
            j += 4;
        }
    }
}

/// One test per path, named after it; a path this CPU lacks shows as
/// ignored with the reason (flags from `build.rs`), never as passed.
#[cfg(test)]
macro_rules! per_path {
    ($check:ident) => {
        mod $check {
            use $crate::kernel::Path;
            #[test]
            #[cfg_attr(cpu_lacks_avx512, ignore = "CPU lacks avx512f")]
            fn avx512() {
                super::$check(Path::Avx512)
            }
            #[test]
            #[cfg_attr(cpu_lacks_avx2, ignore = "CPU lacks avx2+fma")]
            fn avx2() {
                super::$check(Path::Avx2)
            }
            #[test]
            #[cfg_attr(cpu_lacks_neon, ignore = "not an aarch64 CPU")]
            fn neon() {
                super::$check(Path::Neon)
            }
            #[test]
            fn scalar() {
                super::$check(Path::Scalar)
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;
    use motion_model::rng::SplitMix64;

    fn random_seq(rng: &mut SplitMix64, len: usize, dim: usize) -> Seq {
        let rows: Vec<Vec<f64>> = (0..len).map(|_| (0..dim).map(|_| rng.normal()).collect()).collect();
        Seq::from_rows(&rows)
    }

    fn bits32(v: &[f32]) -> Vec<u32> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    /// Whether `path` runs here; if not (a test of it run with
    /// `--include-ignored`), says so.
    fn ready(path: Path) -> bool {
        match path.missing() {
            None => true,
            Some(why) => {
                println!("kernel path {path}: not run ({why})");
                eprintln!("kernel path {path}: not run ({why})");
                false
            }
        }
    }

    /// Every tile shape (1–8 rows; 4 to 44 padded columns, so every
    /// register width and mask), plain and with the root, in rows of the
    /// padded width and strided, equals the scalar path bit for bit.
    fn tile_equals_scalar(path: Path) {
        if !ready(path) {
            return;
        }
        let mut rng = SplitMix64::new(17);
        for dim in [1, 3, 9, 15, 45, 51, 60] {
            let a = random_seq(&mut rng, 11, dim);
            for len in 1..=44 {
                let b = random_seq(&mut rng, len, dim);
                for rows in 1..=TILE {
                    for (sqrt, stride) in [(false, b.len_pad), (true, b.len_pad), (true, b.len_pad + 3)] {
                        let size = (rows - 1) * stride + b.len_pad;
                        let (mut x, mut y) = (vec![-1.0f32; size], vec![-2.0f32; size]);
                        let t = |p: Path, out: &mut [f32]| {
                            struct T<'a>(&'a Seq, usize, &'a Seq, &'a mut [f32], usize, bool);
                            impl Job for T<'_> {
                                type Out = ();
                                #[inline(always)]
                                fn run<K: Kern>(self) {
                                    // SAFETY: sizes as the contract asks.
                                    unsafe {
                                        if self.5 {
                                            K::tile_strided::<true>(self.0, 2, self.1, self.2, self.3, self.4)
                                        } else {
                                            K::tile_strided::<false>(self.0, 2, self.1, self.2, self.3, self.4)
                                        }
                                    }
                                }
                            }
                            run(p, T(&a, rows, &b, out, stride, sqrt))
                        };
                        t(path, &mut x);
                        t(Path::Scalar, &mut y);
                        for r in 0..rows {
                            let row = r * stride..r * stride + b.len_pad;
                            assert_eq!(
                                bits32(&x[row.clone()]),
                                bits32(&y[row]),
                                "{path} dim {dim} len {len} rows {rows}"
                            );
                        }
                    }
                }
            }
        }
    }
    per_path!(tile_equals_scalar);

    /// Eq. 8's row as the crate wrote it before the paths: two leading
    /// infinite cells, `c[j] = d[j] + mn(mn(p[j+2], p[j+1]), p[j])`.
    fn plain_row(p: &[f64], d: &[f32]) -> (Vec<f64>, f64) {
        let mut q = vec![f64::INFINITY; 2];
        q.extend_from_slice(p);
        let c: Vec<f64> = (0..d.len()).map(|j| d[j] as f64 + mn(mn(q[j + 2], q[j + 1]), q[j])).collect();
        let lo = c.iter().copied().fold(f64::INFINITY, mn);
        (c, lo)
    }

    fn dp_row_equals_the_plain_row(path: Path) {
        if !ready(path) {
            return;
        }
        let mut rng = SplitMix64::new(13);
        for case in 0..2000 {
            let m = 1 + rng.below(40);
            let len = dp_len(m);
            // Infinite cells (unreachable) and ties (zero distances)
            // included; the slack holds garbage that must not matter.
            let mut p: Vec<f64> =
                (0..len).map(|_| if rng.below(4) == 0 { f64::INFINITY } else { rng.range(0.0, 3.0) }).collect();
            let mut d: Vec<f32> =
                (0..len).map(|_| if rng.below(5) == 0 { 0.0 } else { rng.range(0.0, 2.0) as f32 }).collect();
            for j in m..len {
                p[j] = -1.0;
                d[j] = -7.0;
            }
            let (want, want_lo) = plain_row(&p[..m], &d[..m]);
            for track in [true, false] {
                struct R<'a>(&'a [f64], &'a mut [f64], &'a [f32], usize, bool);
                impl Job for R<'_> {
                    type Out = f64;
                    #[inline(always)]
                    fn run<K: Kern>(self) -> f64 {
                        // SAFETY: the buffers hold dp_len(m) cells.
                        unsafe {
                            if self.4 {
                                K::dp_row::<true>(self.0, self.1, self.2, self.3)
                            } else {
                                K::dp_row::<false>(self.0, self.1, self.2, self.3)
                            }
                        }
                    }
                }
                let mut c = vec![5.0; len];
                let lo = run(path, R(&p, &mut c, &d, m, track));
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&c[..m]), bits(&want), "{path} case {case} m {m}");
                if track {
                    assert_eq!(lo.to_bits(), want_lo.to_bits(), "{path} case {case} m {m}");
                }
                if m > SHORT {
                    continue;
                }
                // The row held by value: the same cells, garbage after m.
                struct S([f64; SHORT], Vec<f32>, usize, bool);
                impl Job for S {
                    type Out = ([f64; SHORT], f64);
                    #[inline(always)]
                    fn run<K: Kern>(self) -> ([f64; SHORT], f64) {
                        // SAFETY: m ≤ SHORT, d holds dp_len(m) values.
                        unsafe {
                            if self.3 {
                                K::dp_short::<true>(self.0, &self.1, self.2)
                            } else {
                                K::dp_short::<false>(self.0, &self.1, self.2)
                            }
                        }
                    }
                }
                let mut short = [-3.0; SHORT];
                short[..len.min(SHORT)].copy_from_slice(&p[..len.min(SHORT)]);
                let (c, lo) = run(path, S(short, d.clone(), m, track));
                assert_eq!(bits(&c[..m]), bits(&want), "{path} short, case {case} m {m}");
                if track {
                    assert_eq!(lo.to_bits(), want_lo.to_bits(), "{path} short, case {case} m {m}");
                }
            }
        }
    }
    per_path!(dp_row_equals_the_plain_row);

    fn transpose_equals_the_plain_one(path: Path) {
        if !ready(path) {
            return;
        }
        let mut rng = SplitMix64::new(5);
        for cols in 1..=40usize {
            let ss = cols.div_ceil(4) * 4 + rng.below(3);
            let src: Vec<f32> = (0..8 * ss + 8).map(|_| rng.normal() as f32).collect();
            let ds = 8 + 8 * rng.below(3);
            let mut dst = vec![0.0f32; dp_len(cols) * ds];
            struct T<'a>(&'a [f32], usize, &'a mut [f32], usize, usize);
            impl Job for T<'_> {
                type Out = ();
                #[inline(always)]
                fn run<K: Kern>(self) {
                    // SAFETY: 8 rows of ss ≥ cols, dp_len(cols) rows of ds ≥ 8.
                    unsafe { K::transpose8(self.0, self.1, self.2, self.3, self.4) }
                }
            }
            run(path, T(&src, ss, &mut dst, ds, cols));
            for r in 0..8 {
                for j in 0..cols {
                    assert_eq!(dst[j * ds + r].to_bits(), src[r * ss + j].to_bits(), "{path} cols {cols}");
                }
            }
        }
    }
    per_path!(transpose_equals_the_plain_one);

    #[test]
    fn the_best_path_runs_and_is_the_first_available() {
        let best = Path::best();
        assert!(best.available());
        assert_eq!(Some(best), Path::ALL.into_iter().find(|p| p.available()));
        assert!(Path::Scalar.available());
        eprintln!("best kernel path here: {best}");
    }
}
