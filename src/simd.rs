//! Run-time dispatch of the vectorised kernels: each is compiled twice,
//! for AVX2 and portable, and the AVX2 copy runs where the processor has it
//! unless [`set_portable_only`] says otherwise.

use std::sync::atomic::{AtomicBool, Ordering};

static PORTABLE_ONLY: AtomicBool = AtomicBool::new(false);

/// Makes every kernel run its portable copy even where the processor has
/// AVX2 (`true`), or go back to choosing by the processor (`false`). For
/// tests and benchmarks that compare the two copies; results are the same
/// either way.
pub fn set_portable_only(on: bool) {
    PORTABLE_ONLY.store(on, Ordering::Relaxed);
}

/// Whether the kernels run their AVX2 copies now: the processor has AVX2,
/// and [`set_portable_only`] is off.
pub fn avx2_in_use() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        !PORTABLE_ONLY.load(Ordering::Relaxed) && std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Defines `$name`, which runs the `#[inline(always)]` function `$portable`
/// compiled for AVX2 where the processor has it (checked at run time), and
/// as it is otherwise: the same code, compiled twice. Generic parameters go
/// in brackets. The portable body must not hide its loops in closures:
/// closures do not inherit `target_feature`.
macro_rules! avx2_dispatch {
    (
        $(#[$attr:meta])*
        $vis:vis fn $name:ident [$($gen:tt)*] ($($arg:ident: $ty:ty),* $(,)?) -> $ret:ty
            => $portable:ident $(::<$($targ:tt),*>)?;
    ) => {
        $(#[$attr])*
        #[inline(always)]
        $vis fn $name<$($gen)*>($($arg: $ty),*) -> $ret {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2")]
                #[allow(clippy::too_many_arguments)]
                fn avx2<$($gen)*>($($arg: $ty),*) -> $ret {
                    $portable $(::<$($targ),*>)? ($($arg),*)
                }
                if $crate::simd::avx2_in_use() {
                    // SAFETY: the processor supports AVX2, checked just above.
                    return unsafe { avx2 $(::<$($targ),*>)? ($($arg),*) };
                }
            }
            $portable $(::<$($targ),*>)? ($($arg),*)
        }
    };
}
