//! The goal-major block of a table: `n·n` distances then `n·n` best
//! actions, both in `[goal][source]` order, decoded and checked in one place
//! for table files ([`super::decode`]) and checkpoints
//! ([`crate::train::checkpoint`], whose [`Rule::Model`](crate::learn::Rule::Model)
//! section stores the unrefreshed table the same way).

use crate::distance::Distance;
use crate::error::{Error, Result};
use crate::table::{NO_ACTION, Row, Table};
use crate::world::StateId;

/// An entry of a goal-major block that holds no valid value, in the order
/// [`decode_goal_major`] checks them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum BadEntry<D> {
    /// The distance from row `source` to row `goal` is NaN, zero or negative
    /// (unknown is [`Distance::INFINITY`], which is fine).
    Distance { distance: D, source: Row, goal: Row },
    /// The best-action byte from row `source` to row `goal` is neither
    /// [`NO_ACTION`] nor below the action count.
    Action { action: u8, source: Row, goal: Row },
}

/// Decodes and checks a goal-major block into a new table over `states`
/// (rows in that order) with `action_count` actions.
///
/// `distances` holds `n·n` values of `D::BYTES` bytes each
/// ([`Distance::read_le`]) and `actions` `n·n` bytes ([`NO_ACTION`] = none),
/// both goal-major: entry `goal·n + source` is from row `source` to row
/// `goal`, where `n = states.len()`. Entries are checked in that order, the
/// distance before the action of the same entry, and the first bad one is
/// returned as the error `bad` makes of it. Zero distances are refused like
/// negative ones.
///
/// The caller has checked what sizes the table: `states` are distinct and
/// the table's memory (`n·n·(D::BYTES + 1)` plus the row index up to the
/// largest id) is within its limit; the table is allocated without a further
/// limit.
///
/// # Errors
/// `bad(..)` for the first bad entry.
///
/// # Panics
/// When the slices are not exactly `n·n·D::BYTES` and `n·n` bytes long.
pub(crate) fn decode_goal_major<D: Distance>(
    states: &[StateId],
    action_count: usize,
    distances: &[u8],
    actions: &[u8],
    bad: impl Fn(BadEntry<D>) -> Error,
    release: &dyn Fn(&[u8]),
) -> Result<Table<D>> {
    let n = states.len();
    assert_eq!(
        distances.len(),
        n * n * D::BYTES,
        "goal-major distances of {n} rows"
    );
    assert_eq!(actions.len(), n * n, "goal-major actions of {n} rows");
    let mut table = Table::<D>::with_states(action_count, states, u128::MAX)?;
    // Every so many goal rows, the bytes decoded so far may be let go.
    let rows_per_release = ((1 << 20) / (n * (D::BYTES + 1)).max(1)).max(1);
    for goal in 0..n {
        if goal > 0 && goal % rows_per_release == 0 {
            let done = (goal - rows_per_release) * n..goal * n;
            release(&distances[done.start * D::BYTES..done.end * D::BYTES]);
            release(&actions[done]);
        }
        for source in 0..n {
            let i = goal * n + source;
            let d = D::read_le(&distances[i * D::BYTES..(i + 1) * D::BYTES]);
            let value = d.to_f64();
            if value.is_nan() || value <= 0.0 {
                return Err(bad(BadEntry::Distance {
                    distance: d,
                    source,
                    goal,
                }));
            }
            let action = match actions[i] {
                NO_ACTION => None,
                a if (a as usize) < action_count => Some(a as usize),
                a => {
                    return Err(bad(BadEntry::Action {
                        action: a,
                        source,
                        goal,
                    }));
                }
            };
            table.set(source, goal, d, action);
        }
    }
    Ok(table)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn block(dist: &[u16], best: &[u8]) -> (Vec<u8>, Vec<u8>) {
        let mut d = Vec::new();
        for &x in dist {
            x.write_le(&mut d);
        }
        (d, best.to_vec())
    }

    fn message(e: BadEntry<u16>) -> Error {
        Error::CorruptTable {
            path: "test".into(),
            message: format!("{e:?}"),
        }
    }

    #[test]
    fn decodes_goal_major_and_reports_the_first_bad_entry() {
        // Two rows: entry goal·2 + source.
        let (d, b) = block(&[1, 2, u16::MAX, 1], &[0, 1, NO_ACTION, 0]);
        let t = decode_goal_major::<u16>(&[7, 3], 2, &d, &b, message, &|_| {}).unwrap();
        assert_eq!(t.states(), &[7, 3]);
        assert_eq!((t.get(1, 0), t.best(1, 0)), (2, Some(1)));
        assert_eq!((t.get(0, 1), t.best(0, 1)), (u16::MAX, None));

        // A zero distance (source 1, goal 0) comes before a bad action later on.
        let (d, b) = block(&[1, 0, 1, 1], &[0, 0, 9, 0]);
        let e = decode_goal_major::<u16>(&[7, 3], 2, &d, &b, message, &|_| {}).unwrap_err();
        assert_eq!(
            e.to_string(),
            message(BadEntry::Distance {
                distance: 0,
                source: 1,
                goal: 0
            })
            .to_string()
        );
        let (d, b) = block(&[1, 1, 1, 1], &[0, 0, 9, 0]);
        let e = decode_goal_major::<u16>(&[7, 3], 2, &d, &b, message, &|_| {}).unwrap_err();
        assert_eq!(
            e.to_string(),
            message(BadEntry::Action {
                action: 9,
                source: 0,
                goal: 1
            })
            .to_string()
        );
    }
}
