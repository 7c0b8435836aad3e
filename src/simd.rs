//! Run-time dispatch of the vectorised kernels.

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
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the processor supports AVX2, checked just above.
                    return unsafe { avx2 $(::<$($targ),*>)? ($($arg),*) };
                }
            }
            $portable $(::<$($targ),*>)? ($($arg),*)
        }
    };
}
