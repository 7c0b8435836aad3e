//! How a life's table stands against the current truth: the check a life
//! makes every `check_every` steps while its table is not exact.
//!
//! It compares every pair of present states reachable from the agent, so it
//! is a pass over the whole table; a life makes hundreds of them. The pass
//! is one goal row at a time, the learned row copied once into a buffer that
//! the sources index directly (an unknown source reads the buffer's last
//! slot, `INFINITY`), and the goals are split over the cores.

use std::ops::Range;

use crate::distance::Distance;
use crate::eval::same_distance;
use crate::table::Table;
use crate::world::StateId;

/// How a table stands against the current truth.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) struct Standing {
    /// Pairs with a finite true distance.
    pub(super) pairs: u64,
    /// Of those, the ones the table has exactly.
    pub(super) exact: u64,
    /// Pairs the table has below the truth: shorter than any path, or a
    /// path where there is none.
    pub(super) below: u64,
}

impl Standing {
    pub(super) fn is_exact(&self) -> bool {
        self.exact == self.pairs && self.below == 0
    }

    pub(super) fn fraction(&self) -> f64 {
        if self.pairs == 0 {
            1.0
        } else {
            self.exact as f64 / self.pairs as f64
        }
    }

    fn add(mut self, other: Standing) -> Standing {
        self.pairs += other.pairs;
        self.exact += other.exact;
        self.below += other.below;
        self
    }

    /// A pair whose learned distance `l` differs from the true `t`.
    #[cold]
    fn count_differing<D: Distance>(&mut self, l: D, t: D) {
        let (l, t) = (l.to_f64(), t.to_f64());
        if !t.is_finite() {
            // No path at all, and the table claims one.
            self.below += u64::from(l.is_finite());
            return;
        }
        self.pairs += 1;
        let same = same_distance(l, t);
        self.exact += u64::from(same);
        self.below += u64::from(l < t && !same);
    }
}

/// Distances for which two different values are never the
/// [`same_distance`]: integers under 65,536, whose gaps (1 or more) exceed
/// its tolerance (a billionth of the truth). Their pairs are counted by
/// comparing the values alone.
const fn small_integers<D: Distance>() -> bool {
    D::INTEGER && D::BYTES <= 2
}

/// `learned` against `truth` over every pair of the states `reachable`
/// (each a row of `truth`; a state the table has not met counts as
/// unknown in the table).
///
/// # Complexity
/// O(R²) for R reachable states, over the cores; O(R) memory besides.
pub(super) fn standing<D: Distance>(learned: &Table<D>, truth: &Table<D>, reachable: &[StateId]) -> Standing {
    let unknown = learned.len() as u32;
    let truth_rows: Vec<u32> = reachable
        .iter()
        .map(|&x| truth.row_of(x).expect("truth has every state") as u32)
        .collect();
    let learned_rows: Vec<u32> = reachable
        .iter()
        .map(|&x| learned.row_of(x).map_or(unknown, |r| r as u32))
        .collect();
    let count = |goals: Range<usize>| -> Standing {
        let mut s = Standing::default();
        let mut row = vec![D::INFINITY; learned.len() + 1];
        for gi in goals {
            let (truth_row, _) = truth.goal_row(truth_rows[gi] as usize);
            match learned_rows[gi] {
                r if r == unknown => row.fill(D::INFINITY),
                r => row[..learned.len()].copy_from_slice(learned.goal_row(r as usize).0),
            }
            let pairs = truth_rows.iter().zip(&learned_rows);
            if small_integers::<D>() {
                // Without branches: while a table is far from exact about
                // half its entries differ, and a branch on that costs more
                // than the rest of the pair.
                for (&tr, &lr) in pairs {
                    let (t, l) = (truth_row[tr as usize], row[lr as usize]);
                    let known = t.is_finite();
                    s.pairs += u64::from(known);
                    s.exact += u64::from(known & (l == t));
                    s.below += u64::from(l < t);
                }
                continue;
            }
            for (&tr, &lr) in pairs {
                let (t, l) = (truth_row[tr as usize], row[lr as usize]);
                if l == t {
                    let known = u64::from(t.is_finite());
                    s.pairs += known;
                    s.exact += known;
                } else {
                    s.count_differing(l, t);
                }
            }
        }
        s
    };
    crate::threads::map_runs(reachable.len(), count)
        .into_iter()
        .fold(Standing::default(), Standing::add)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A table over `states` whose goal rows are `rows[g][x]` (None: unknown).
    fn table<D: Distance>(states: &[StateId], rows: &[&[Option<u16>]]) -> Table<D> {
        let mut t = Table::<D>::new(1);
        for &s in states {
            t.insert(s);
        }
        for (g, row) in rows.iter().enumerate() {
            for (x, d) in row.iter().enumerate() {
                if let Some(d) = *d {
                    let d = match d {
                        0 => D::ZERO,
                        d => D::from_cost(f64::from(d)).expect("a cost"),
                    };
                    t.set(x, g, d, if x == g { None } else { Some(0) });
                }
            }
        }
        t
    }

    /// Truth over states 0, 1, 2, where 2 cannot reach 0 (a one-way
    /// world), and a table that met 2 and 0 (not 1): toward goal 0, 0
    /// exact and 2 imagining a path; toward goal 2, both exact.
    fn one_way<D: Distance>() -> Standing {
        let truth = table::<D>(
            &[0, 1, 2],
            &[
                &[Some(0), Some(1), None],
                &[Some(1), Some(0), Some(1)],
                &[Some(2), Some(1), Some(0)],
            ],
        );
        let learned = table::<D>(&[2, 0], &[&[Some(0), Some(2)], &[Some(1), Some(0)]]);
        assert_eq!(
            standing(&truth, &truth, &[0, 1, 2]),
            Standing {
                pairs: 8,
                exact: 8,
                below: 0
            }
        );
        standing(&learned, &truth, &[0, 1, 2])
    }

    #[test]
    fn counts_exact_wrong_unknown_and_imagined_pairs() {
        // Finite truths: (0,0) (1,0) (0,1) (1,1) (2,1) (0,2) (1,2) (2,2).
        // Exact: (0,0) (0,2) (2,2); the table does not know 1, so not its pairs.
        // Below: (2,0), a path where none is.
        let s = one_way::<u16>();
        assert_eq!(
            s,
            Standing {
                pairs: 8,
                exact: 3,
                below: 1
            }
        );
        assert!(!s.is_exact());
        // The types counted without comparing as reals count the same.
        assert_eq!(one_way::<u32>(), s);
        assert_eq!(one_way::<f64>(), s);
    }

    #[test]
    fn a_distance_below_the_truth_is_counted_as_below() {
        fn below<D: Distance>() -> Standing {
            let truth = table::<D>(&[0, 1], &[&[Some(0), Some(3)], &[Some(3), Some(0)]]);
            let learned = table::<D>(&[0, 1], &[&[Some(0), Some(2)], &[Some(4), Some(0)]]);
            standing(&learned, &truth, &[0, 1])
        }
        let s = below::<u16>();
        assert_eq!(
            s,
            Standing {
                pairs: 4,
                exact: 2,
                below: 1
            }
        );
        assert_eq!(below::<f64>(), s);
    }
}
