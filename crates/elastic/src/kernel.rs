//! The inner loop: squared frame distances of a few rows of one sequence
//! against every frame of another.
//!
//! The columns of the other sequence are read from its transposed copy
//! (`dim × len_pad`, zero-padded to a multiple of [`PAD`]), so one row of
//! distances is a set of independent lanes and the sum over the feature
//! dimensions runs down each lane in the same order, `acc = fma(x−y, x−y,
//! acc)` for k = 0, 1, …. Vectorising across frames therefore never reorders
//! a sum: the AVX2+FMA path and the scalar fallback (`f32::mul_add`, a
//! correctly rounded fused multiply-add) give the same bits, on every machine
//! and for every thread count.

use crate::Seq;

/// Column padding of the transposed copy: one AVX register of f32 (the
/// kernel takes two registers at a time and one for an odd tail).
pub const LANES: usize = 8;

/// Column padding of the transposed copy: half an AVX register. Key-frame
/// sequences are short (16 frames on average on bandai-namco-1), so padding
/// to 8 computed up to 7 wasted columns per row (17 frames → 24 columns);
/// the kernel finishes a multiple of 4 with one 128-bit register, which
/// costs half a 256-bit one on Zen 1.
pub const PAD: usize = 4;

/// Rows computed together; they share each load of the other sequence.
pub const TILE: usize = 4;

/// `out[r * b.len_pad + j] = Σ_k (a[i0 + r][k] − b[j][k])²` for
/// `r < rows ≤ TILE` and every padded column j (padding columns hold
/// garbage the callers ignore).
pub fn sq_dists(a: &Seq, i0: usize, rows: usize, b: &Seq, out: &mut [f32]) {
    tile_dispatch::<false>(a, i0, rows, b, out)
}

/// [`sq_dists`] followed by a square root of every value, fused into the
/// tile (`_mm256_sqrt_ps` before the store): the frame distances of Eq. 7.
/// Both square roots are correctly rounded (IEEE 754), so the vector and
/// scalar paths still agree bit for bit.
pub fn dists(a: &Seq, i0: usize, rows: usize, b: &Seq, out: &mut [f32]) {
    tile_dispatch::<true>(a, i0, rows, b, out)
}

#[inline(always)]
fn tile_dispatch<const SQRT: bool>(a: &Seq, i0: usize, rows: usize, b: &Seq, out: &mut [f32]) {
    // Real checks, not debug ones: the vector path writes through raw
    // pointers, and these few compares per tile cost nothing measurable.
    assert!((1..=TILE).contains(&rows) && i0 + rows <= a.len);
    assert_eq!(a.dim, b.dim);
    assert!(out.len() >= rows * b.len_pad);
    #[cfg(target_arch = "x86_64")]
    {
        if has_avx2_fma() {
            // SAFETY: the CPU supports the features the function is compiled for.
            unsafe { avx2::sq_dists::<SQRT>(a, i0, rows, b, out) };
            return;
        }
    }
    scalar_tile::<SQRT>(a, i0, rows, b, out);
}

/// Whether the vector path runs here (reported by the benchmark).
pub fn simd_name() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if has_avx2_fma() {
            return "avx2+fma";
        }
    }
    "scalar"
}

#[cfg(target_arch = "x86_64")]
fn has_avx2_fma() -> bool {
    use std::sync::OnceLock;
    static HAS: OnceLock<bool> = OnceLock::new();
    *HAS.get_or_init(|| is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma"))
}

/// The reference order of operations; the vector path must equal it bit for
/// bit (tested).
pub fn scalar_sq_dists(a: &Seq, i0: usize, rows: usize, b: &Seq, out: &mut [f32]) {
    scalar_tile::<false>(a, i0, rows, b, out)
}

/// The reference of [`dists`].
pub fn scalar_dists(a: &Seq, i0: usize, rows: usize, b: &Seq, out: &mut [f32]) {
    scalar_tile::<true>(a, i0, rows, b, out)
}

fn scalar_tile<const SQRT: bool>(a: &Seq, i0: usize, rows: usize, b: &Seq, out: &mut [f32]) {
    let lp = b.len_pad;
    for r in 0..rows {
        let x = a.row(i0 + r);
        let o = &mut out[r * lp..(r + 1) * lp];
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

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{Seq, LANES, TILE};
    use std::arch::x86_64::*;

    #[target_feature(enable = "avx2,fma")]
    pub unsafe fn sq_dists<const SQRT: bool>(a: &Seq, i0: usize, rows: usize, b: &Seq, out: &mut [f32]) {
        match rows {
            4 => tile::<4, SQRT>(a, i0, b, out),
            3 => tile::<3, SQRT>(a, i0, b, out),
            2 => tile::<2, SQRT>(a, i0, b, out),
            _ => tile::<1, SQRT>(a, i0, b, out),
        }
    }

    /// The square root of the fused variant, written inline at each store
    /// so that it is compiled with the tile's target features.
    macro_rules! fin {
        ($sqrt:expr, $v:expr) => {
            if $sqrt {
                _mm256_sqrt_ps($v)
            } else {
                $v
            }
        };
    }

    /// R rows × 16 columns of accumulators (up to 8 registers) hide the FMA
    /// latency; each column load is shared by the R rows.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    unsafe fn tile<const R: usize, const SQRT: bool>(a: &Seq, i0: usize, b: &Seq, out: &mut [f32]) {
        const _: () = assert!(LANES == 8);
        debug_assert!(R <= TILE);
        let lp = b.len_pad;
        let dim = a.dim;
        let cols = b.cols.as_ptr();
        let arow: [*const f32; R] = std::array::from_fn(|r| a.rows.as_ptr().add((i0 + r) * dim));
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
                let o = out.as_mut_ptr().add(r * lp + j);
                _mm256_storeu_ps(o, fin!(SQRT, lo[r]));
                _mm256_storeu_ps(o.add(8), fin!(SQRT, hi[r]));
            }
            j += 16;
        }
        if j + 8 <= lp {
            // The odd last 8 columns.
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
                _mm256_storeu_ps(out.as_mut_ptr().add(r * lp + j), fin!(SQRT, v));
            }
            j += 8;
        }
        if j < lp {
            // The last 4 columns (lp is a multiple of PAD = 4), same order of
            // operations per lane.
            const _: () = assert!(super::PAD == 4);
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
                let v = if SQRT { _mm_sqrt_ps(v) } else { v };
                _mm_storeu_ps(out.as_mut_ptr().add(r * lp + j), v);
            }
        }
    }
}
