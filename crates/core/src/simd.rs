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

/// Defines `$name` calling the `#[inline(always)]` function `$body` with the same arguments,
/// compiled with AVX2 when the processor has it and for the baseline otherwise.
macro_rules! dispatch {
    ($(#[$m:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) => $body:ident) => {
        $(#[$m])*
        $vis fn $name($($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2")]
                unsafe fn wide($($arg: $ty),*) {
                    $body($($arg),*)
                }
                if $crate::simd::avx2() {
                    // SAFETY: the processor has AVX2 (checked just above).
                    return unsafe { wide($($arg),*) };
                }
            }
            $body($($arg),*)
        }
    };
}
pub(crate) use dispatch;
