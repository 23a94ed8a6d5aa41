//! Eight f32 lanes, the unit of every sum of the cell costs and the bounds
//! ([`crate::bounds::lanes_sums`]): [`F8`], two SSE registers on x86_64
//! (whose baseline has SSE2) and a plain array elsewhere, and `Avx8`, one
//! AVX register, which the search's scan uses when the CPU has AVX
//! (`search::run_task`). Each operation is the IEEE operation lane by lane
//! (no fused multiply-add), so all give the same bits. Written out because
//! the compiler, left to vectorise an array of 8 lanes by itself, shuffled
//! lanes between registers and spilled them (compiled with AVX too: the
//! hour took 1.08 CPU-s against `Avx8`'s 0.77, docs/find.md).

use crate::series::{Coef, Shape};
#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;
use std::ops::Range;

/// Lanes per value.
pub const LANES: usize = 8;

#[derive(Clone, Copy)]
pub struct F8(#[cfg(target_arch = "x86_64")] [__m128; 2], #[cfg(not(target_arch = "x86_64"))] [f32; LANES]);

#[cfg(target_arch = "x86_64")]
impl F8 {
    #[inline(always)]
    pub fn zero() -> F8 {
        // SAFETY: SSE2 is part of the x86_64 baseline.
        unsafe { F8([_mm_setzero_ps(); 2]) }
    }
    /// The first 8 values of `v`.
    #[inline(always)]
    pub fn load(v: &[f32]) -> F8 {
        let v = &v[..LANES];
        // SAFETY: SSE2 is baseline; `v` holds 8 values (unaligned loads).
        unsafe { F8([_mm_loadu_ps(v.as_ptr()), _mm_loadu_ps(v.as_ptr().add(4))]) }
    }
    /// Values `k .. k + 8` of `v`.
    ///
    /// # Safety
    /// `k + 8 ≤ v.len()`.
    #[inline(always)]
    pub unsafe fn load_at(v: &[f32], k: usize) -> F8 {
        debug_assert!(k + LANES <= v.len());
        let p = v.as_ptr().add(k);
        F8([_mm_loadu_ps(p), _mm_loadu_ps(p.add(4))])
    }
    #[inline(always)]
    fn map2(self, o: F8, f: impl Fn(__m128, __m128) -> __m128) -> F8 {
        F8([f(self.0[0], o.0[0]), f(self.0[1], o.0[1])])
    }
    /// Lane by lane `if self > o { self } else { o }`.
    #[inline(always)]
    pub fn max(self, o: F8) -> F8 {
        // SAFETY: SSE2 is baseline. `maxps a, b` is `a > b ? a : b`.
        self.map2(o, |a, b| unsafe { _mm_max_ps(a, b) })
    }
    #[inline(always)]
    pub fn lanes(self) -> [f32; LANES] {
        let mut out = [0.0; LANES];
        // SAFETY: SSE2 is baseline; `out` holds 8 values.
        unsafe {
            _mm_storeu_ps(out.as_mut_ptr(), self.0[0]);
            _mm_storeu_ps(out.as_mut_ptr().add(4), self.0[1]);
        }
        out
    }
}

#[cfg(not(target_arch = "x86_64"))]
impl F8 {
    #[inline(always)]
    pub fn zero() -> F8 {
        F8([0.0; LANES])
    }
    #[inline(always)]
    pub fn load(v: &[f32]) -> F8 {
        F8(v[..LANES].try_into().expect("8 values"))
    }
    /// # Safety
    /// `k + 8 ≤ v.len()` (checked here all the same).
    #[inline(always)]
    pub unsafe fn load_at(v: &[f32], k: usize) -> F8 {
        F8::load(&v[k..])
    }
    #[inline(always)]
    fn map2(self, o: F8, f: impl Fn(f32, f32) -> f32) -> F8 {
        F8(std::array::from_fn(|l| f(self.0[l], o.0[l])))
    }
    #[inline(always)]
    pub fn max(self, o: F8) -> F8 {
        self.map2(o, |a, b| if a > b { a } else { b })
    }
    #[inline(always)]
    pub fn lanes(self) -> [f32; LANES] {
        self.0
    }
}

impl F8 {
    /// The lanes summed in one fixed order: [`fold`].
    #[inline(always)]
    pub fn fold(self) -> f32 {
        fold(self.lanes())
    }
}

/// `((a0 + a4) + (a1 + a5)) + ((a2 + a6) + (a3 + a7))`.
#[inline(always)]
pub fn fold(a: [f32; LANES]) -> f32 {
    ((a[0] + a[4]) + (a[1] + a[5])) + ((a[2] + a[6]) + (a[3] + a[7]))
}

/// What a term of a sum is computed with: eight lanes, or one.
pub trait Lane:
    Copy + std::ops::Add<Output = Self> + std::ops::Sub<Output = Self> + std::ops::Mul<Output = Self>
{
    fn zero() -> Self;
    /// `if self > o { self } else { o }`.
    fn max(self, o: Self) -> Self;
}

impl Lane for F8 {
    #[inline(always)]
    fn zero() -> F8 {
        F8::zero()
    }
    #[inline(always)]
    fn max(self, o: F8) -> F8 {
        F8::max(self, o)
    }
}

impl Lane for f32 {
    #[inline(always)]
    fn zero() -> f32 {
        0.0
    }
    #[inline(always)]
    fn max(self, o: f32) -> f32 {
        if self > o {
            self
        } else {
            o
        }
    }
}

/// Eight lanes loaded from and stored to memory: [`F8`] or `Avx8`.
pub trait Simd: Lane {
    /// Values `k .. k + 8` of `v`.
    ///
    /// # Safety
    /// `k + 8 ≤ v.len()`.
    unsafe fn load_at(v: &[f32], k: usize) -> Self;
    fn lanes(self) -> [f32; LANES];
    /// [`Shape::write`], compiled for these lanes' CPU.
    #[inline(always)]
    fn write_shape(shape: &Shape, out: &mut [f32], dim: usize, rows: Range<usize>, coef: &Coef) {
        shape.write(out, dim, rows, coef)
    }
}

impl Simd for F8 {
    #[inline(always)]
    unsafe fn load_at(v: &[f32], k: usize) -> F8 {
        F8::load_at(v, k)
    }
    #[inline(always)]
    fn lanes(self) -> [f32; LANES] {
        F8::lanes(self)
    }
}

/// Eight lanes in one AVX register, for the search's scan (`Shape::write`
/// and the DTW's cells and LB_Keogh's terms then take half the
/// instructions; docs/find.md has the measurement).
///
/// Only made on a CPU with AVX: the type is the crate's own, and only
/// `run_avx` (entered from [`run_with`] after `is_x86_feature_detected!`,
/// and compiled with AVX so that these calls inline) instantiates code with
/// it. That is the safety argument of every `unsafe` below.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub(crate) struct Avx8(__m256);

#[cfg(target_arch = "x86_64")]
impl Lane for Avx8 {
    #[inline(always)]
    fn zero() -> Avx8 {
        // SAFETY: an Avx8 is only made on a CPU with AVX (above).
        unsafe { Avx8(_mm256_setzero_ps()) }
    }
    #[inline(always)]
    fn max(self, o: Avx8) -> Avx8 {
        // SAFETY: as above. `vmaxps a, b` is `a > b ? a : b`, as `maxps`.
        unsafe { Avx8(_mm256_max_ps(self.0, o.0)) }
    }
}

#[cfg(target_arch = "x86_64")]
impl Simd for Avx8 {
    #[inline(always)]
    unsafe fn load_at(v: &[f32], k: usize) -> Avx8 {
        debug_assert!(k + LANES <= v.len());
        Avx8(_mm256_loadu_ps(v.as_ptr().add(k)))
    }
    #[inline(always)]
    fn lanes(self) -> [f32; LANES] {
        let mut out = [0.0; LANES];
        // SAFETY: as above; `out` holds 8 values.
        unsafe { _mm256_storeu_ps(out.as_mut_ptr(), self.0) };
        out
    }
    #[inline(always)]
    fn write_shape(shape: &Shape, out: &mut [f32], dim: usize, rows: Range<usize>, coef: &Coef) {
        // SAFETY: as above.
        unsafe { shape.write_avx(out, dim, rows, coef) }
    }
}

/// A computation to run in the lanes the CPU does best, its code compiled
/// with their target features. Implementations mark `run`
/// `#[inline(always)]`, and so must everything it calls with `V` (else
/// that part is compiled without AVX, and each lane operation is a call).
pub(crate) trait Job {
    type Out;
    fn run<V: Simd>(self) -> Self::Out;
}

/// Whether this CPU has AVX (the search then runs in `Avx8`).
pub(crate) fn has_avx() -> bool {
    #[cfg(target_arch = "x86_64")]
    return std::arch::is_x86_feature_detected!("avx");
    #[cfg(not(target_arch = "x86_64"))]
    return false;
}

/// Runs `job` in `Avx8` (`avx`) or in [`F8`]: the same bits either way.
///
/// # Panics
/// When `avx` is asked for on a CPU without it.
#[inline]
pub(crate) fn run_with<J: Job>(avx: bool, job: J) -> J::Out {
    if !avx {
        return job.run::<F8>();
    }
    assert!(has_avx(), "AVX asked for on a CPU without it");
    #[cfg(target_arch = "x86_64")]
    // SAFETY: the CPU has AVX (asserted).
    return unsafe { run_avx(job) };
    #[cfg(not(target_arch = "x86_64"))]
    unreachable!("has_avx is false here")
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn run_avx<J: Job>(job: J) -> J::Out {
    job.run::<Avx8>()
}

/// The term of a lane sum, for eight lanes at once or for one.
pub trait Term {
    fn at<T: Lane>(x: T, y: T, z: T) -> T;
}

macro_rules! lanewise {
    ($tr:ident, $f:ident, $op:tt, $sse:ident) => {
        impl std::ops::$tr for F8 {
            type Output = F8;
            #[inline(always)]
            fn $f(self, o: F8) -> F8 {
                #[cfg(target_arch = "x86_64")]
                // SAFETY: SSE2 is baseline.
                return self.map2(o, |a, b| unsafe { $sse(a, b) });
                #[cfg(not(target_arch = "x86_64"))]
                return self.map2(o, |a, b| a $op b);
            }
        }
    };
}
lanewise!(Add, add, +, _mm_add_ps);
lanewise!(Sub, sub, -, _mm_sub_ps);
lanewise!(Mul, mul, *, _mm_mul_ps);

#[cfg(target_arch = "x86_64")]
macro_rules! avx_lanewise {
    ($tr:ident, $f:ident, $avx:ident) => {
        impl std::ops::$tr for Avx8 {
            type Output = Avx8;
            #[inline(always)]
            fn $f(self, o: Avx8) -> Avx8 {
                // SAFETY: an Avx8 is only made on a CPU with AVX ([`Avx8`]).
                unsafe { Avx8($avx(self.0, o.0)) }
            }
        }
    };
}
#[cfg(target_arch = "x86_64")]
avx_lanewise!(Add, add, _mm256_add_ps);
#[cfg(target_arch = "x86_64")]
avx_lanewise!(Sub, sub, _mm256_sub_ps);
#[cfg(target_arch = "x86_64")]
avx_lanewise!(Mul, mul, _mm256_mul_ps);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_are_the_scalar_operations() {
        let a: Vec<f32> = (0..8).map(|i| (i as f32 - 3.3) * 1.7e-3).collect();
        let b: Vec<f32> = (0..8).map(|i| (5.1 - i as f32) * 2.9e2).collect();
        let (x, y) = (F8::load(&a), F8::load(&b));
        for l in 0..LANES {
            assert_eq!((x + y).lanes()[l].to_bits(), (a[l] + b[l]).to_bits());
            assert_eq!((x - y).lanes()[l].to_bits(), (a[l] - b[l]).to_bits());
            assert_eq!((x * y).lanes()[l].to_bits(), (a[l] * b[l]).to_bits());
            assert_eq!(x.max(y).lanes()[l], if a[l] > b[l] { a[l] } else { b[l] });
        }
        let f = x.fold();
        assert_eq!(f.to_bits(), (((a[0] + a[4]) + (a[1] + a[5])) + ((a[2] + a[6]) + (a[3] + a[7]))).to_bits());
    }
}
