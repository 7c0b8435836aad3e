//! Distance types: how the table stores a shortest time.
//!
//! Unit- and integer-cost worlds keep compact integer distances (`u16`, `u32`);
//! worlds with fractional costs use `f64`. The learner never stores a value it
//! cannot represent: addition saturates at `INFINITY` ("unknown") rather than
//! clamping to the largest finite value, because a clamped time would not
//! belong to any walk and would break the Lyapunov property of the table.

use std::fmt::Debug;

/// A shortest-time value stored in a [`Table`](crate::Table).
///
/// `INFINITY` means "no path known". Addition saturates to `INFINITY`.
pub trait Distance: Copy + PartialOrd + PartialEq + Debug + Send + Sync + 'static {
    /// The "no path known" value; compares greater than every finite value.
    const INFINITY: Self;
    /// Zero time (a goal's distance to itself in searches; never an action cost).
    const ZERO: Self;
    /// Short name used in table files and `--json` output.
    const NAME: &'static str;
    /// Bytes per stored value.
    const BYTES: usize;

    /// Saturating addition.
    fn add(self, other: Self) -> Self;
    /// The smaller of two values.
    fn min_of(self, other: Self) -> Self;
    /// Something other than `ZERO` exactly when `cand < self`. The row
    /// kernels add these up over a block to learn whether any lane improves:
    /// for integers it is a saturating subtraction, one vector instruction,
    /// where a comparison and mask would take three.
    #[inline(always)]
    fn shortfall(self, cand: Self) -> Self {
        if cand < self { Self::INFINITY } else { Self::ZERO }
    }
    /// Combines two [`shortfall`](Self::shortfall)s: `ZERO` only if both
    /// are. (A bitwise or for integers, which LLVM vectorises as a
    /// reduction; a saturating add it would not.)
    #[inline(always)]
    fn either(self, other: Self) -> Self {
        if self == Self::ZERO { other } else { self }
    }
    /// Converts an action cost. `None` when the cost cannot be represented
    /// exactly (a fraction in an integer type, or too large).
    fn from_cost(cost: f64) -> Option<Self>;
    /// The value as `f64`; `INFINITY` becomes `f64::INFINITY`.
    fn to_f64(self) -> f64;
    /// Whether this is a known (finite) distance.
    #[inline]
    fn is_finite(self) -> bool {
        self != Self::INFINITY
    }
    /// Little-endian bytes, for table files.
    fn write_le(self, out: &mut Vec<u8>);
    /// Reads a value written by [`write_le`](Self::write_le).
    fn read_le(bytes: &[u8]) -> Self;
}

macro_rules! integer_distance {
    ($t:ty, $name:literal) => {
        impl Distance for $t {
            const INFINITY: Self = <$t>::MAX;
            const ZERO: Self = 0;
            const NAME: &'static str = $name;
            const BYTES: usize = std::mem::size_of::<$t>();

            #[inline(always)]
            fn add(self, other: Self) -> Self {
                // Saturates at MAX == INFINITY; compiles to one vector instruction.
                self.saturating_add(other)
            }
            #[inline(always)]
            fn min_of(self, other: Self) -> Self {
                Ord::min(self, other)
            }
            #[inline(always)]
            fn shortfall(self, cand: Self) -> Self {
                self.saturating_sub(cand)
            }
            #[inline(always)]
            fn either(self, other: Self) -> Self {
                self | other
            }
            fn from_cost(cost: f64) -> Option<Self> {
                if cost.fract() == 0.0 && cost >= 1.0 && cost < <$t>::MAX as f64 {
                    Some(cost as $t)
                } else {
                    None
                }
            }
            fn to_f64(self) -> f64 {
                if self == <$t>::MAX {
                    f64::INFINITY
                } else {
                    self as f64
                }
            }
            fn write_le(self, out: &mut Vec<u8>) {
                out.extend_from_slice(&self.to_le_bytes());
            }
            fn read_le(bytes: &[u8]) -> Self {
                let mut b = [0u8; std::mem::size_of::<$t>()];
                b.copy_from_slice(&bytes[..std::mem::size_of::<$t>()]);
                <$t>::from_le_bytes(b)
            }
        }
    };
}

integer_distance!(u16, "u16");
integer_distance!(u32, "u32");

impl Distance for f64 {
    const INFINITY: Self = f64::INFINITY;
    const ZERO: Self = 0.0;
    const NAME: &'static str = "f64";
    const BYTES: usize = 8;

    #[inline(always)]
    fn add(self, other: Self) -> Self {
        self + other
    }
    #[inline(always)]
    fn min_of(self, other: Self) -> Self {
        f64::min(self, other)
    }
    fn from_cost(cost: f64) -> Option<Self> {
        (cost.is_finite() && cost > 0.0).then_some(cost)
    }
    fn to_f64(self) -> f64 {
        self
    }
    fn write_le(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
    fn read_le(bytes: &[u8]) -> Self {
        let mut b = [0u8; 8];
        b.copy_from_slice(&bytes[..8]);
        f64::from_le_bytes(b)
    }
}

/// Which [`Distance`] type a table uses; chosen from the world's costs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DistanceKind {
    /// 2 bytes; integer costs, distances below 65535.
    U16,
    /// 4 bytes; integer costs.
    U32,
    /// 8 bytes; fractional costs.
    F64,
}

named_enum!(DistanceKind {
    U16 => "u16",
    U32 => "u32",
    F64 => "f64",
});

/// Runs `$body` with `$d` a type alias for the distance type `$kind` (a
/// [`DistanceKind`]) names: the one place where a run-time distance type
/// becomes a compile-time one.
///
/// # Examples
/// ```
/// use asad::{Distance, DistanceKind, with_distance};
/// let kind = DistanceKind::U32;
/// assert_eq!(with_distance!(kind, D => D::BYTES), 4);
/// ```
#[macro_export]
macro_rules! with_distance {
    ($kind:expr, $d:ident => $body:expr) => {
        match $kind {
            $crate::DistanceKind::U16 => {
                type $d = u16;
                $body
            }
            $crate::DistanceKind::U32 => {
                type $d = u32;
                $body
            }
            $crate::DistanceKind::F64 => {
                type $d = f64;
                $body
            }
        }
    };
}

/// Declares an enum holding a `$ty<D>` of any distance type `D` (one
/// variant per [`DistanceKind`]), with `kind()`, `into_typed::<D>()` and a
/// `From<$ty<D>>` for each type: the one written form of the "any distance
/// type" enums ([`AnyTable`](crate::table::AnyTable), the checkpoint's, the
/// Python learner's). Match one with [`with_any!`](crate::with_any).
#[macro_export]
macro_rules! by_distance_enum {
    ($(#[$attr:meta])* $vis:vis enum $name:ident = $ty:ident;) => {
        $(#[$attr])*
        $vis enum $name {
            /// `u16` distances.
            U16($ty<u16>),
            /// `u32` distances.
            U32($ty<u32>),
            /// `f64` distances.
            F64($ty<f64>),
        }

        impl $name {
            /// The distance type.
            #[allow(dead_code)]
            $vis fn kind(&self) -> $crate::DistanceKind {
                match self {
                    $name::U16(_) => $crate::DistanceKind::U16,
                    $name::U32(_) => $crate::DistanceKind::U32,
                    $name::F64(_) => $crate::DistanceKind::F64,
                }
            }

            /// The value inside, if its distances are `D`.
            #[allow(dead_code)]
            $vis fn into_typed<D: $crate::Distance>(self) -> Option<$ty<D>> {
                let boxed: Box<dyn std::any::Any> = match self {
                    $name::U16(x) => Box::new(x),
                    $name::U32(x) => Box::new(x),
                    $name::F64(x) => Box::new(x),
                };
                boxed.downcast::<$ty<D>>().ok().map(|b| *b)
            }
        }

        impl From<$ty<u16>> for $name {
            fn from(x: $ty<u16>) -> Self {
                $name::U16(x)
            }
        }
        impl From<$ty<u32>> for $name {
            fn from(x: $ty<u32>) -> Self {
                $name::U32(x)
            }
        }
        impl From<$ty<f64>> for $name {
            fn from(x: $ty<f64>) -> Self {
                $name::F64(x)
            }
        }
    };
}

/// Runs `$body` with `$x` bound to the value inside an enum of
/// [`by_distance_enum!`](crate::by_distance_enum) (named by its path), by
/// value, reference or mutable reference as `$any` is.
#[macro_export]
macro_rules! with_any {
    ($($enum:ident)::+, $any:expr, $x:ident => $body:expr) => {
        match $any {
            $($enum)::+::U16($x) => $body,
            $($enum)::+::U32($x) => $body,
            $($enum)::+::F64($x) => $body,
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn add_saturates() {
        assert_eq!(60_000u16.add(10_000), u16::INFINITY);
        assert_eq!(u16::INFINITY.add(1), u16::INFINITY);
        assert_eq!(2u32.add(3), 5);
    }

    #[test]
    fn from_cost_rejects_unrepresentable() {
        assert_eq!(u16::from_cost(1.5), None);
        assert_eq!(u16::from_cost(0.0), None);
        assert_eq!(u16::from_cost(70_000.0), None);
        assert_eq!(u32::from_cost(3.0), Some(3));
        assert_eq!(f64::from_cost(-1.0), None);
    }
}
