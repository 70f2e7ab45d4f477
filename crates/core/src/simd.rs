//! Runtime selection of wider vector instructions.
//!
//! The crate is built for the baseline x86-64 (SSE2: two `f64` lanes) so that one binary runs
//! everywhere; the few loops where lanes are the limit are compiled a second time with AVX2
//! (four lanes) and chosen at run time. Both copies are the same Rust code, so they give
//! bit-identical results: no fused multiply-add is formed without an explicit `mul_add` (the
//! secular kernel fuses on purpose, with the same choice for all its paths on one processor).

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
/// - `fn name(args) => body`: `body` with AVX2 when the processor has it, for the baseline
///   otherwise;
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
