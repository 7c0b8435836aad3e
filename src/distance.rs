//! Distance types: how the table stores a shortest time.
//!
//! Unit- and integer-cost worlds keep compact integer distances (`u16`, `u32`);
//! worlds whose every cost is 1 or √2 (octile grids) use [`Octile`], which
//! holds `a + b·√2` exactly as the pair `(a, b)`; other fractional costs use
//! `f64`. The learner never stores a value it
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
    /// Sums are exact, so the same path summed in any order gives the same
    /// value: true for the integer types and `Octile`, false for `f64`.
    /// Work that splits or shares sums (threads, shared walks, a settled
    /// table) is done only where this holds, so that results stay the same.
    const EXACT_SUMS: bool = true;
    /// Every value is an integer ([`integer`](Self::integer) is exact): the
    /// integer types.
    const INTEGER: bool = false;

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
    /// A finite value as an integer, exact where [`INTEGER`](Self::INTEGER)
    /// holds (otherwise truncated).
    #[inline(always)]
    fn integer(self) -> i64 {
        self.to_f64() as i64
    }
    /// A finite value as `(a, b)` meaning `a + b·√2`, where the type holds
    /// exactly that (integers: `(v, 0)`; [`Octile`]); `None` for `f64`.
    /// Sums of these are exact, so a sum of many values (an evaluation's
    /// excesses) is the same in any order and on any number of threads.
    #[inline(always)]
    fn parts(self) -> Option<(i64, i64)> {
        Self::INTEGER.then(|| (self.integer(), 0))
    }
    /// Little-endian bytes, for table files.
    fn write_le(self, out: &mut Vec<u8>);
    /// Appends every value of `values` as [`write_le`](Self::write_le)
    /// would one by one. Saving a table is mostly this; the numeric types
    /// write a row in one pass the compiler turns into plain copies on a
    /// little-endian machine.
    fn write_le_all(values: &[Self], out: &mut Vec<u8>) {
        out.reserve(values.len() * Self::BYTES);
        for &v in values {
            v.write_le(out);
        }
    }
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
            const INTEGER: bool = true;

            #[inline(always)]
            fn integer(self) -> i64 {
                i64::from(self)
            }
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
            fn write_le_all(values: &[Self], out: &mut Vec<u8>) {
                let start = out.len();
                out.resize(start + values.len() * Self::BYTES, 0);
                for (bytes, v) in out[start..].chunks_exact_mut(Self::BYTES).zip(values) {
                    bytes.copy_from_slice(&v.to_le_bytes());
                }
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
    const EXACT_SUMS: bool = false;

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
    fn write_le_all(values: &[Self], out: &mut Vec<u8>) {
        let start = out.len();
        out.resize(start + values.len() * Self::BYTES, 0);
        for (bytes, v) in out[start..].chunks_exact_mut(Self::BYTES).zip(values) {
            bytes.copy_from_slice(&v.to_le_bytes());
        }
    }
    fn read_le(bytes: &[u8]) -> Self {
        let mut b = [0u8; 8];
        b.copy_from_slice(&bytes[..8]);
        f64::from_le_bytes(b)
    }
}

/// An octile distance `a + b·√2` held exactly as the pair `(a, b)`: `a`
/// orthogonal and `b` diagonal moves of an 8-connected grid, in 4 bytes.
///
/// Values are ordered by their real value. The order is exact, not rounded:
/// √2 is irrational, so two different pairs are never equal in value, and
/// they differ by at least `1 / (65534·(1 + √2)) > 6·10⁻⁶` (for integers
/// `x = a - c`, `y = d - b`, not both zero, `|x² - 2y²| ≥ 1`, so
/// `|x - y√2| ≥ 1 / |x + y√2|`). The comparison computes `a + b·√2` in `f64`,
/// whose error is below `10⁻¹⁰` for components below 65535, so it can never
/// swap or merge two values. Sums are exact too (integer additions), so a
/// table of `Octile`s does not depend on the order a walk added its costs
/// in, as an `f64` table does in its last bits.
///
/// `INFINITY` is `(65535, 65535)`; an addition whose either component
/// reaches 65535 saturates to it.
///
/// # Examples
/// ```
/// use asad::{Distance, distance::Octile};
/// let (one, root2) = (Octile::from_cost(1.0).unwrap(), Octile::from_cost(std::f64::consts::SQRT_2).unwrap());
/// let d = one.add(root2).add(root2); // 1 + 2·√2
/// assert_eq!((d.straight(), d.diagonal()), (1, 2));
/// assert!(Octile::new(3, 0) < d && d < Octile::new(4, 0)); // 3 < 3.83 < 4
/// assert_eq!(d.to_f64(), 1.0 + 2.0 * std::f64::consts::SQRT_2);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(C)]
pub struct Octile {
    straight: u16,
    diagonal: u16,
}

impl Octile {
    /// `straight + diagonal·√2`; `INFINITY` when either is 65535 or more.
    #[inline(always)]
    pub const fn new(straight: u16, diagonal: u16) -> Self {
        if straight == u16::MAX || diagonal == u16::MAX {
            Self::INFINITY
        } else {
            Octile { straight, diagonal }
        }
    }

    /// The number of orthogonal (cost 1) moves.
    #[inline(always)]
    pub const fn straight(self) -> u16 {
        self.straight
    }

    /// The number of diagonal (cost √2) moves.
    #[inline(always)]
    pub const fn diagonal(self) -> u16 {
        self.diagonal
    }

    /// The real value, exact to within 10⁻¹⁰ (see the type's documentation).
    #[inline(always)]
    fn value(self) -> f64 {
        f64::from(self.straight) + f64::from(self.diagonal) * std::f64::consts::SQRT_2
    }
}

impl PartialOrd for Octile {
    #[inline(always)]
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
    #[inline(always)]
    fn lt(&self, other: &Self) -> bool {
        self.value() < other.value()
    }
    #[inline(always)]
    fn le(&self, other: &Self) -> bool {
        self.value() <= other.value()
    }
    #[inline(always)]
    fn gt(&self, other: &Self) -> bool {
        self.value() > other.value()
    }
    #[inline(always)]
    fn ge(&self, other: &Self) -> bool {
        self.value() >= other.value()
    }
}

impl Ord for Octile {
    #[inline(always)]
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        // Equal values are equal pairs (see the type's documentation), so
        // this agrees with the derived `Eq`.
        let (x, y) = (self.value(), other.value());
        if x < y {
            std::cmp::Ordering::Less
        } else if x > y {
            std::cmp::Ordering::Greater
        } else {
            std::cmp::Ordering::Equal
        }
    }
}

impl Distance for Octile {
    const INFINITY: Self = Octile {
        straight: u16::MAX,
        diagonal: u16::MAX,
    };
    const ZERO: Self = Octile {
        straight: 0,
        diagonal: 0,
    };
    const NAME: &'static str = "octile";
    const BYTES: usize = 4;

    #[inline(always)]
    fn add(self, other: Self) -> Self {
        let straight = self.straight.saturating_add(other.straight);
        let diagonal = self.diagonal.saturating_add(other.diagonal);
        // Branch-free, so that the row kernels stay loops of selects.
        let inf = (straight == u16::MAX) | (diagonal == u16::MAX);
        Octile {
            straight: if inf { u16::MAX } else { straight },
            diagonal: if inf { u16::MAX } else { diagonal },
        }
    }
    #[inline(always)]
    fn min_of(self, other: Self) -> Self {
        if other.value() < self.value() { other } else { self }
    }
    /// A flag, not a distance: only whether it is `ZERO` is read.
    #[inline(always)]
    fn shortfall(self, cand: Self) -> Self {
        Octile {
            straight: u16::from(cand.value() < self.value()),
            diagonal: 0,
        }
    }
    #[inline(always)]
    fn either(self, other: Self) -> Self {
        Octile {
            straight: self.straight | other.straight,
            diagonal: self.diagonal | other.diagonal,
        }
    }
    /// Whole costs are `(n, 0)`, whole multiples of √2 (as `n · SQRT_2`
    /// rounds them) are `(0, n)`; anything else, such as `1 + √2` as one
    /// cost, is not an octile move.
    fn from_cost(cost: f64) -> Option<Self> {
        let whole = |x: f64| (x.fract() == 0.0 && x >= 1.0 && x < f64::from(u16::MAX)).then_some(x as u16);
        if let Some(n) = whole(cost) {
            return Some(Octile::new(n, 0));
        }
        let n = whole((cost / std::f64::consts::SQRT_2).round())?;
        (f64::from(n) * std::f64::consts::SQRT_2 == cost).then_some(Octile::new(0, n))
    }
    fn to_f64(self) -> f64 {
        if self == Self::INFINITY {
            f64::INFINITY
        } else {
            self.value()
        }
    }
    fn parts(self) -> Option<(i64, i64)> {
        Some((i64::from(self.straight), i64::from(self.diagonal)))
    }
    fn write_le(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.straight.to_le_bytes());
        out.extend_from_slice(&self.diagonal.to_le_bytes());
    }
    /// Any bytes read back as a valid value: a component of 65535 makes it
    /// `INFINITY`, so a damaged file cannot hold a half-infinite distance.
    fn read_le(bytes: &[u8]) -> Self {
        Octile::new(
            u16::from_le_bytes([bytes[0], bytes[1]]),
            u16::from_le_bytes([bytes[2], bytes[3]]),
        )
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
    /// 4 bytes; costs of 1 and √2 (octile grids), exactly: [`Octile`].
    Octile,
}

named_enum!(DistanceKind {
    U16 => "u16",
    U32 => "u32",
    F64 => "f64",
    Octile => "octile",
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
            $crate::DistanceKind::Octile => {
                type $d = $crate::distance::Octile;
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
            /// Exact octile distances ([`Octile`](crate::distance::Octile)).
            Octile($ty<$crate::distance::Octile>),
        }

        impl $name {
            /// The distance type.
            #[allow(dead_code)]
            $vis fn kind(&self) -> $crate::DistanceKind {
                match self {
                    $name::U16(_) => $crate::DistanceKind::U16,
                    $name::U32(_) => $crate::DistanceKind::U32,
                    $name::F64(_) => $crate::DistanceKind::F64,
                    $name::Octile(_) => $crate::DistanceKind::Octile,
                }
            }

            /// The value inside, if its distances are `D`.
            #[allow(dead_code)]
            $vis fn into_typed<D: $crate::Distance>(self) -> Option<$ty<D>> {
                let boxed: Box<dyn std::any::Any> = match self {
                    $name::U16(x) => Box::new(x),
                    $name::U32(x) => Box::new(x),
                    $name::F64(x) => Box::new(x),
                    $name::Octile(x) => Box::new(x),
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
        impl From<$ty<$crate::distance::Octile>> for $name {
            fn from(x: $ty<$crate::distance::Octile>) -> Self {
                $name::Octile(x)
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
            $($enum)::+::Octile($x) => $body,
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

    /// A table file is written with `write_le_all` and read back with
    /// `read_le`, so the two must agree with `write_le`, after bytes already
    /// in the buffer, on every kind of value (`INFINITY` and `-0.0` too).
    fn writes_like_one_by_one<D: Distance + std::fmt::Debug>(values: &[D]) {
        let mut one_by_one = vec![7u8, 7];
        for &v in values {
            v.write_le(&mut one_by_one);
        }
        let mut all = vec![7u8, 7];
        D::write_le_all(values, &mut all);
        assert_eq!(all, one_by_one, "{}", D::NAME);
        for (bytes, &v) in all[2..].chunks_exact(D::BYTES).zip(values) {
            assert_eq!(D::read_le(bytes).to_f64().to_bits(), v.to_f64().to_bits());
        }
    }

    #[test]
    fn write_le_all_is_write_le_one_by_one() {
        writes_like_one_by_one::<u16>(&[0, 1, 258, u16::INFINITY]);
        writes_like_one_by_one::<u32>(&[0, 1, 0x0102_0304, u32::INFINITY]);
        writes_like_one_by_one::<f64>(&[0.0, -0.0, 1.5, 1e300, f64::INFINITY]);
        writes_like_one_by_one::<Octile>(&[Octile::new(3, 4), Octile::new(258, 0), Octile::INFINITY]);
        writes_like_one_by_one::<u16>(&[]);
    }

    #[test]
    fn from_cost_rejects_unrepresentable() {
        assert_eq!(u16::from_cost(1.5), None);
        assert_eq!(u16::from_cost(0.0), None);
        assert_eq!(u16::from_cost(70_000.0), None);
        assert_eq!(u32::from_cost(3.0), Some(3));
        assert_eq!(f64::from_cost(-1.0), None);
        assert_eq!(Octile::from_cost(1.0), Some(Octile::new(1, 0)));
        assert_eq!(
            Octile::from_cost(std::f64::consts::SQRT_2),
            Some(Octile::new(0, 1))
        );
        assert_eq!(
            Octile::from_cost(3.0 * std::f64::consts::SQRT_2),
            Some(Octile::new(0, 3))
        );
        assert_eq!(Octile::from_cost(1.0 + std::f64::consts::SQRT_2), None);
        assert_eq!(Octile::from_cost(1.5), None);
        assert_eq!(Octile::from_cost(0.0), None);
        assert_eq!(Octile::from_cost(-std::f64::consts::SQRT_2), None);
        assert_eq!(Octile::from_cost(f64::NAN), None);
        assert_eq!(Octile::from_cost(70_000.0), None);
    }

    /// `a + b·√2` against `c + d·√2` in integers only: the sign of
    /// `x - y·√2` with `x = a - c`, `y = d - b`.
    fn exact_cmp(p: Octile, q: Octile) -> std::cmp::Ordering {
        use std::cmp::Ordering::*;
        let x = i64::from(p.straight()) - i64::from(q.straight());
        let y = i64::from(q.diagonal()) - i64::from(p.diagonal());
        match (x.signum(), y.signum()) {
            (0, 0) => Equal,
            (sx, sy) if sx >= 0 && sy <= 0 => Greater,
            (sx, sy) if sx <= 0 && sy >= 0 => Less,
            (1, _) => (x * x).cmp(&(2 * y * y)),
            _ => (2 * y * y).cmp(&(x * x)),
        }
    }

    proptest::proptest! {
        #[test]
        fn octile_order_is_exact(a in 0u16..65535, b in 0u16..65535, c in 0u16..65535, d in 0u16..65535) {
            let (p, q) = (Octile::new(a, b), Octile::new(c, d));
            proptest::prop_assert_eq!(p.cmp(&q), exact_cmp(p, q));
            proptest::prop_assert_eq!(p < q, exact_cmp(p, q).is_lt());
            proptest::prop_assert_eq!(p <= q, exact_cmp(p, q).is_le());
            proptest::prop_assert_eq!(p.min_of(q), if exact_cmp(p, q).is_le() { p } else { q });
            proptest::prop_assert!(p < Octile::INFINITY);
        }

        #[test]
        fn octile_near_ties_are_exact(b in 1u16..46000, up in proptest::bool::ANY) {
            // The closest approaches of a to b·√2: the continued fraction's
            // convergents come within 10⁻⁵ and must still order correctly.
            let a = (f64::from(b) * std::f64::consts::SQRT_2).round() as u16;
            let a = if up { a } else { a.saturating_sub(1) };
            let (p, q) = (Octile::new(a, 0), Octile::new(0, b));
            proptest::prop_assert_eq!(p.cmp(&q), exact_cmp(p, q));
        }

        #[test]
        fn octile_add_is_componentwise(a in 0u16..40000, b in 0u16..40000, c in 0u16..40000, d in 0u16..40000) {
            let sum = Octile::new(a, b).add(Octile::new(c, d));
            if u32::from(a) + u32::from(c) >= 65535 || u32::from(b) + u32::from(d) >= 65535 {
                proptest::prop_assert_eq!(sum, Octile::INFINITY);
            } else {
                proptest::prop_assert_eq!(sum, Octile::new(a + c, b + d));
            }
            let mut bytes = Vec::new();
            sum.write_le(&mut bytes);
            proptest::prop_assert_eq!(Octile::read_le(&bytes), sum);
        }
    }

    #[test]
    fn octile_infinity_saturates_and_converts() {
        assert_eq!(Octile::INFINITY.add(Octile::new(1, 0)), Octile::INFINITY);
        assert_eq!(Octile::new(65534, 0).add(Octile::new(1, 0)), Octile::INFINITY);
        assert_eq!(
            Octile::new(65534, 3).add(Octile::new(0, 1)),
            Octile::new(65534, 4)
        );
        assert_eq!(Octile::INFINITY.to_f64(), f64::INFINITY);
        assert!(!Octile::INFINITY.is_finite());
        assert_eq!(Octile::new(u16::MAX, 0), Octile::INFINITY);
        assert_eq!(Octile::read_le(&[0xff, 0xff, 1, 0]), Octile::INFINITY);
        // The nearest approach of whole numbers to multiples of √2 below
        // 65535: 47321 against 33461·√2 = 47321.0000106.
        assert!(Octile::new(47321, 0) < Octile::new(0, 33461));
        assert_eq!(
            exact_cmp(Octile::new(47321, 0), Octile::new(0, 33461)),
            std::cmp::Ordering::Less
        );
    }
}
