//! Distance types: how the table stores a shortest time.
//!
//! Unit- and integer-cost worlds keep compact integer distances (`u16`, `u32`);
//! worlds with fractional costs use `f64`. The learner never stores a value it
//! cannot represent: a walked time that does not fit is treated as "unknown"
//! rather than clamped, because a clamped time would not belong to any walk and
//! would break the Lyapunov property of the table.

use std::fmt::Debug;

/// A shortest-time value stored in a [`Table`](crate::Table).
///
/// `INFINITY` means "no path known". Addition saturates to `INFINITY`.
pub trait Distance: Copy + PartialOrd + PartialEq + Debug + Send + Sync + 'static {
    /// The "no path known" value; compares greater than every finite value.
    const INFINITY: Self;
    /// Zero time (a goal's distance to itself in searches; never an action cost).
    const ZERO: Self;
    /// The learner's clock: summed cost since the walk began.
    type Clock: Copy + PartialOrd + Debug + Send + Sync + 'static;
    /// Clock value at the start of a walk.
    const CLOCK_ZERO: Self::Clock;
    /// Stamp of a state that has not been visited in this episode.
    const NEVER: Self::Clock;
    /// Short name used in table files and `--json` output.
    const NAME: &'static str;
    /// Bytes per stored value.
    const BYTES: usize;

    /// Time elapsed from `stamp` to `now`, or `INFINITY` when it does not fit
    /// (or when `stamp` is [`NEVER`](Self::NEVER)).
    fn elapsed(now: Self::Clock, stamp: Self::Clock) -> Self;
    /// Advance the clock by one action's cost.
    fn tick(now: Self::Clock, cost: Self) -> Self::Clock;
    /// Saturating addition.
    fn add(self, other: Self) -> Self;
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
    /// Clock value as `f64` (for reports and persistence).
    fn clock_to_f64(clock: Self::Clock) -> f64;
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
            type Clock = u64;
            const CLOCK_ZERO: u64 = 0;
            // Half the range: `now - NEVER` wraps to at least 2^63 for any
            // clock below 2^63 (9.2e18 unit steps), which saturates to INFINITY.
            const NEVER: u64 = 1 << 63;
            const NAME: &'static str = $name;
            const BYTES: usize = std::mem::size_of::<$t>();

            #[inline(always)]
            fn elapsed(now: u64, stamp: u64) -> Self {
                let e = now.wrapping_sub(stamp);
                if e >= <$t>::MAX as u64 {
                    <$t>::MAX
                } else {
                    e as $t
                }
            }
            #[inline(always)]
            fn tick(now: u64, cost: Self) -> u64 {
                now + cost as u64
            }
            #[inline(always)]
            fn add(self, other: Self) -> Self {
                match self.checked_add(other) {
                    Some(v) => v,
                    None => <$t>::MAX,
                }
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
            fn clock_to_f64(clock: u64) -> f64 {
                clock as f64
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

/// The clock of `f64` tables: the summed cost as an unevaluated sum
/// `hi + lo` of two `f64`s ("double-double", kept normalised so that `lo` is
/// below half an ulp of `hi`).
///
/// A plain `f64` clock rounds every reading to an ulp of the clock itself,
/// so the time between two readings late in a long walk is off by up to
/// that ulp: at 3·10⁸ a √2 step reads 1.41421354, below √2 by 1.7·10⁻⁸ of
/// itself. The learner keeps the smallest time it ever reads, so such
/// errors pile up *below* the truth: a table, once exact, goes on
/// "improving" and drifts under it. With `hi + lo` the clock carries its
/// rounding error along, and an elapsed time is accurate to about an ulp of
/// itself (tests/worlds.rs checks both effects on an octile map).
#[derive(Clone, Copy, Debug, PartialEq, PartialOrd)]
pub struct SumClock {
    hi: f64,
    lo: f64,
}

impl SumClock {
    /// The clock's value, rounded to `f64`.
    pub fn value(self) -> f64 {
        self.hi + self.lo
    }
}

impl Distance for f64 {
    const INFINITY: Self = f64::INFINITY;
    const ZERO: Self = 0.0;
    type Clock = SumClock;
    const CLOCK_ZERO: SumClock = SumClock { hi: 0.0, lo: 0.0 };
    const NEVER: SumClock = SumClock {
        hi: f64::NEG_INFINITY,
        lo: 0.0,
    };
    const NAME: &'static str = "f64";
    const BYTES: usize = 8;

    #[inline(always)]
    fn elapsed(now: SumClock, stamp: SumClock) -> Self {
        // `now.hi - stamp.hi` is exact when the two are within a factor of
        // two, and otherwise off by half an ulp of the (large) difference;
        // `NEVER` gives +inf.
        (now.hi - stamp.hi) + (now.lo - stamp.lo)
    }
    #[inline(always)]
    fn tick(now: SumClock, cost: Self) -> SumClock {
        // Knuth's two-sum: `s + err` is exactly `now.hi + cost`.
        let s = now.hi + cost;
        let b = s - now.hi;
        let err = (now.hi - (s - b)) + (cost - b);
        let lo = now.lo + err;
        // Renormalise (fast two-sum, |s| >= |lo|).
        let hi = s + lo;
        SumClock {
            hi,
            lo: lo - (hi - s),
        }
    }
    #[inline(always)]
    fn add(self, other: Self) -> Self {
        self + other
    }
    fn from_cost(cost: f64) -> Option<Self> {
        (cost.is_finite() && cost > 0.0).then_some(cost)
    }
    fn to_f64(self) -> f64 {
        self
    }
    fn clock_to_f64(clock: SumClock) -> f64 {
        clock.value()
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

impl DistanceKind {
    /// Short name, as in [`Distance::NAME`].
    pub fn name(self) -> &'static str {
        match self {
            DistanceKind::U16 => u16::NAME,
            DistanceKind::U32 => u32::NAME,
            DistanceKind::F64 => f64::NAME,
        }
    }

    /// Parses a [`name`](Self::name).
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "u16" => Some(DistanceKind::U16),
            "u32" => Some(DistanceKind::U32),
            "f64" => Some(DistanceKind::F64),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn elapsed_saturates_instead_of_clamping() {
        assert_eq!(u16::elapsed(70_000, 0), u16::INFINITY);
        assert_eq!(u16::elapsed(65_534, 0), 65_534);
        assert_eq!(u16::elapsed(0, u16::NEVER), u16::INFINITY);
        assert_eq!(u16::elapsed(5, u16::NEVER), u16::INFINITY);
        assert_eq!(u32::elapsed(1 << 40, u32::NEVER), u32::INFINITY);
        assert_eq!(
            f64::elapsed(f64::tick(f64::CLOCK_ZERO, 5.0), f64::NEVER),
            f64::INFINITY
        );
    }

    #[test]
    fn f64_clock_reads_short_times_exactly_late_in_a_walk() {
        let root2 = std::f64::consts::SQRT_2;
        for start in [3e8, 1e12, 123_456_789.123, 7.5] {
            let t0 = f64::tick(f64::CLOCK_ZERO, start);
            let t1 = f64::tick(t0, root2);
            assert_eq!(f64::elapsed(t1, t0), root2, "after {start}");
            // A plain f64 clock would not: (3e8 + √2) - 3e8 = 1.4142135381698608.
            let t2 = f64::tick(t1, 1.0);
            assert_eq!(f64::elapsed(t2, t0), root2 + 1.0, "after {start}");
        }
        // Ten million unit and √2 steps: the reading is still the exact sum,
        // to within an ulp.
        let mut now = f64::CLOCK_ZERO;
        for i in 0..10_000_000u64 {
            now = f64::tick(now, if i % 2 == 0 { 1.0 } else { root2 });
        }
        let exact = 5e6 + 5e6 * root2;
        assert!(
            (f64::clock_to_f64(now) - exact).abs() <= exact * f64::EPSILON,
            "{now:?}"
        );
        let later = f64::tick(f64::tick(now, root2), root2);
        assert_eq!(f64::elapsed(later, now), root2 + root2);
    }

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
