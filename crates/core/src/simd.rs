//! Runtime selection of wider vector instructions.
//!
//! The crate is built for the baseline x86-64 (SSE2: two `f64` lanes) so that one binary runs
//! everywhere; the few loops where lanes are the limit are compiled a second time with AVX2
//! (four lanes) and chosen at run time. Both copies are the same Rust code, so they give
//! bit-identical results: no fused multiply-add is formed without an explicit `mul_add` (the
//! secular kernel fuses on purpose, with the same choice for all its paths on one processor).
//!
//! The secular kernel's lanes are written once against [`Lanes`], implemented for one `f64` and
//! for four AVX2 lanes ([`F64x4`], intrinsics): left to the auto-vectoriser, the same kernel
//! spent a third of its instructions packing per-lane flags and choosing per-lane pointers.

/// Whether this processor has AVX2 (cached by the standard library after the first call).
#[inline]
pub(crate) fn avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Whether this processor has AVX2 and fused multiply-add.
#[inline]
pub(crate) fn avx2_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Defines `$name` calling an `#[inline(always)]` body with the same arguments, compiled a
/// second time with wider instructions and chosen at run time:
///
/// - `fn name(args) => body` or `fn name(args) -> R => body`: `body` with AVX2 when the
///   processor has it, for the baseline otherwise;
/// - `fn name(args) -> R => fma body`: `body::<true>` (fused multiply-adds) with AVX2 and FMA,
///   `body::<false>` otherwise.
macro_rules! dispatch {
    ($(#[$m:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) => $body:ident) => {
        $crate::simd::dispatch!(@emit [$(#[$m])*] [$vis] $name ($($arg: $ty),*) -> (),
            "avx2", $crate::simd::avx2, [$body], [$body]);
    };
    ($(#[$m:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) -> $ret:ty => fma $body:ident) => {
        $crate::simd::dispatch!(@emit [$(#[$m])*] [$vis] $name ($($arg: $ty),*) -> $ret,
            "avx2,fma", $crate::simd::avx2_fma, [$body::<true>], [$body::<false>]);
    };
    ($(#[$m:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) -> $ret:ty => $body:ident) => {
        $crate::simd::dispatch!(@emit [$(#[$m])*] [$vis] $name ($($arg: $ty),*) -> $ret,
            "avx2", $crate::simd::avx2, [$body], [$body]);
    };
    (@emit [$($m:tt)*] [$($vis:tt)*] $name:ident ($($arg:ident: $ty:ty),*) -> $ret:ty,
        $feat:literal, $check:path, [$($wide:tt)*], [$($base:tt)*]) => {
        $($m)*
        #[allow(clippy::unused_unit)]
        $($vis)* fn $name($($arg: $ty),*) -> $ret {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = $feat)]
                #[allow(clippy::unused_unit)]
                unsafe fn wide($($arg: $ty),*) -> $ret {
                    $($wide)*($($arg),*)
                }
                if $check() {
                    // SAFETY: the processor has the features (checked just above).
                    return unsafe { wide($($arg),*) };
                }
            }
            $($base)*($($arg),*)
        }
    };
}
pub(crate) use dispatch;

/// The arithmetic of one SIMD lane, for kernels written once and run either on one `f64` (the
/// portable path and single cells) or on four lanes of an AVX2 register.
///
/// Every operation is the same IEEE operation in both, so a lane gives bit-identical results
/// either way: `fma` is fused in both or in neither, `max_num(a, b)` is `if a > b { a } else
/// { b }` (exactly `maxpd`'s rule, NaN and ±0 included), `min_num` likewise with `<`.
pub(crate) trait Lanes: Copy {
    /// A per-lane condition.
    type Mask: Copy;
    fn splat(v: f64) -> Self;
    fn add(self, o: Self) -> Self;
    fn sub(self, o: Self) -> Self;
    fn mul(self, o: Self) -> Self;
    fn div(self, o: Self) -> Self;
    /// `a·b + c`, fused when `F`.
    fn fma<const F: bool>(a: Self, b: Self, c: Self) -> Self;
    fn sqrt(self) -> Self;
    fn abs(self) -> Self;
    fn neg(self) -> Self;
    /// `|self|` with the sign of `s`.
    fn copysign(self, s: Self) -> Self;
    fn max_num(self, o: Self) -> Self;
    fn min_num(self, o: Self) -> Self;
    fn lt(self, o: Self) -> Self::Mask;
    fn le(self, o: Self) -> Self::Mask;
    fn eq(self, o: Self) -> Self::Mask;
    fn is_finite(self) -> Self::Mask;
    /// `a` where `m`, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    fn and(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    fn or(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    fn not(a: Self::Mask) -> Self::Mask;
    fn all(m: Self::Mask) -> bool;
}

impl Lanes for f64 {
    type Mask = bool;
    #[inline(always)]
    fn splat(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        self + o
    }
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        self - o
    }
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        self * o
    }
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        self / o
    }
    #[inline(always)]
    fn fma<const F: bool>(a: Self, b: Self, c: Self) -> Self {
        if F {
            a.mul_add(b, c)
        } else {
            a * b + c
        }
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn neg(self) -> Self {
        -self
    }
    #[inline(always)]
    fn copysign(self, s: Self) -> Self {
        f64::copysign(self, s)
    }
    #[inline(always)]
    fn max_num(self, o: Self) -> Self {
        if self > o {
            self
        } else {
            o
        }
    }
    #[inline(always)]
    fn min_num(self, o: Self) -> Self {
        if self < o {
            self
        } else {
            o
        }
    }
    #[inline(always)]
    fn lt(self, o: Self) -> bool {
        self < o
    }
    #[inline(always)]
    fn le(self, o: Self) -> bool {
        self <= o
    }
    #[inline(always)]
    fn eq(self, o: Self) -> bool {
        self == o
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        f64::is_finite(self)
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn and(a: bool, b: bool) -> bool {
        a & b
    }
    #[inline(always)]
    fn or(a: bool, b: bool) -> bool {
        a | b
    }
    #[inline(always)]
    fn not(a: bool) -> bool {
        !a
    }
    #[inline(always)]
    fn all(m: bool) -> bool {
        m
    }
}

/// Four `f64` lanes in an AVX2 register.
///
/// Only for code compiled with AVX2 and FMA enabled and reached after [`avx2_fma`] said yes
/// (the kernels' dispatched bodies): its operations are those instructions.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub(crate) struct F64x4(pub(crate) std::arch::x86_64::__m256d);

#[cfg(target_arch = "x86_64")]
mod x4 {
    // SAFETY (every block below): `F64x4` is only used in bodies compiled with AVX2 and FMA
    // and run after the processor was checked for them (see its documentation).
    use super::{F64x4, Lanes};
    use std::arch::x86_64::*;

    impl F64x4 {
        /// Four consecutive values from `s[0..4]`.
        #[inline(always)]
        pub(crate) fn load(s: &[f64]) -> Self {
            assert!(s.len() >= 4);
            F64x4(unsafe { _mm256_loadu_pd(s.as_ptr()) })
        }
        /// Writes the four lanes to `out[0..4]`.
        #[inline(always)]
        pub(crate) fn store(self, out: &mut [f64]) {
            assert!(out.len() >= 4);
            unsafe { _mm256_storeu_pd(out.as_mut_ptr(), self.0) }
        }
        /// Lane `l`'s condition, from a mask.
        #[inline(always)]
        pub(crate) fn lanes(m: __m256d) -> [bool; 4] {
            let bits = unsafe { _mm256_movemask_pd(m) };
            std::array::from_fn(|l| bits & (1 << l) != 0)
        }
    }

    impl Lanes for F64x4 {
        type Mask = __m256d;
        #[inline(always)]
        fn splat(v: f64) -> Self {
            F64x4(unsafe { _mm256_set1_pd(v) })
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            F64x4(unsafe { _mm256_add_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            F64x4(unsafe { _mm256_sub_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn mul(self, o: Self) -> Self {
            F64x4(unsafe { _mm256_mul_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn div(self, o: Self) -> Self {
            F64x4(unsafe { _mm256_div_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn fma<const F: bool>(a: Self, b: Self, c: Self) -> Self {
            if F {
                F64x4(unsafe { _mm256_fmadd_pd(a.0, b.0, c.0) })
            } else {
                a.mul(b).add(c)
            }
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            F64x4(unsafe { _mm256_sqrt_pd(self.0) })
        }
        #[inline(always)]
        fn abs(self) -> Self {
            F64x4(unsafe { _mm256_andnot_pd(_mm256_set1_pd(-0.0), self.0) })
        }
        #[inline(always)]
        fn neg(self) -> Self {
            F64x4(unsafe { _mm256_xor_pd(_mm256_set1_pd(-0.0), self.0) })
        }
        #[inline(always)]
        fn copysign(self, s: Self) -> Self {
            unsafe {
                let sign = _mm256_set1_pd(-0.0);
                F64x4(_mm256_or_pd(_mm256_andnot_pd(sign, self.0), _mm256_and_pd(sign, s.0)))
            }
        }
        #[inline(always)]
        fn max_num(self, o: Self) -> Self {
            // maxpd returns the second operand unless the first is greater.
            F64x4(unsafe { _mm256_max_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn min_num(self, o: Self) -> Self {
            F64x4(unsafe { _mm256_min_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn lt(self, o: Self) -> __m256d {
            unsafe { _mm256_cmp_pd::<_CMP_LT_OQ>(self.0, o.0) }
        }
        #[inline(always)]
        fn le(self, o: Self) -> __m256d {
            unsafe { _mm256_cmp_pd::<_CMP_LE_OQ>(self.0, o.0) }
        }
        #[inline(always)]
        fn eq(self, o: Self) -> __m256d {
            unsafe { _mm256_cmp_pd::<_CMP_EQ_OQ>(self.0, o.0) }
        }
        #[inline(always)]
        fn is_finite(self) -> __m256d {
            self.abs().lt(Self::splat(f64::INFINITY))
        }
        #[inline(always)]
        fn select(m: __m256d, a: Self, b: Self) -> Self {
            F64x4(unsafe { _mm256_blendv_pd(b.0, a.0, m) })
        }
        #[inline(always)]
        fn and(a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_and_pd(a, b) }
        }
        #[inline(always)]
        fn or(a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_or_pd(a, b) }
        }
        #[inline(always)]
        fn not(a: __m256d) -> __m256d {
            unsafe { _mm256_xor_pd(a, _mm256_castsi256_pd(_mm256_set1_epi64x(-1))) }
        }
        #[inline(always)]
        fn all(m: __m256d) -> bool {
            unsafe { _mm256_movemask_pd(m) == 0b1111 }
        }
    }
}
