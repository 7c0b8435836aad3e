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
    release: &(dyn Fn(&[u8]) + Sync),
) -> Result<Table<D>> {
    let n = states.len();
    assert_eq!(
        distances.len(),
        n * n * D::BYTES,
        "goal-major distances of {n} rows"
    );
    assert_eq!(actions.len(), n * n, "goal-major actions of {n} rows");
    let mut table = Table::<D>::with_states(action_count, states, u128::MAX)?;
    if n == 0 {
        return Ok(table);
    }
    let stride = table.stride();
    let (dist, best) = table.raw_mut();
    let (dist, best) = (&mut dist[..n * stride], &mut best[..n * stride]);
    // Goal rows are independent: contiguous runs of them are decoded on
    // every core. Each run stops at its first bad entry, and the first run
    // that found one holds the first bad entry in goal-major order, so the
    // error is the one a single pass would give.
    let threads = crate::threads::for_goals(n);
    let per = n.div_ceil(threads).max(1);
    let decode_run = |run: usize, dist: &mut [D], best: &mut [u8]| {
        let first = run * per;
        let (distances, actions) = (&distances[first * n * D::BYTES..], &actions[first * n..]);
        decode_rows(
            first,
            n,
            action_count,
            stride,
            distances,
            actions,
            dist,
            best,
            release,
        )
    };
    let runs: Vec<std::result::Result<(), BadEntry<D>>> = if threads < 2 {
        vec![decode_run(0, dist, best)]
    } else {
        std::thread::scope(|scope| {
            let handles: Vec<_> = dist
                .chunks_mut(per * stride)
                .zip(best.chunks_mut(per * stride))
                .enumerate()
                .map(|(run, (dist, best))| {
                    let decode_run = &decode_run;
                    scope.spawn(move || decode_run(run, dist, best))
                })
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
                .collect()
        })
    };
    match runs.into_iter().find_map(std::result::Result::err) {
        Some(entry) => Err(bad(entry)),
        None => Ok(table),
    }
}

/// Decodes the goal rows `first..` that `dist` and `best` hold (`stride`
/// entries a row) from `distances` and `actions` (`n` entries a row, from
/// goal row `first` on), checking a whole row at a time and looking for
/// the first bad entry only in a row that has one.
#[allow(clippy::too_many_arguments)]
fn decode_rows<D: Distance>(
    first: usize,
    n: usize,
    action_count: usize,
    stride: usize,
    distances: &[u8],
    actions: &[u8],
    dist: &mut [D],
    best: &mut [u8],
    release: &(dyn Fn(&[u8]) + Sync),
) -> std::result::Result<(), BadEntry<D>> {
    // Every so many goal rows, the bytes decoded so far may be let go.
    let rows_per_release = ((1 << 20) / (n * (D::BYTES + 1)).max(1)).max(1);
    let mut released = 0;
    let rows = dist.chunks_mut(stride).zip(best.chunks_mut(stride));
    for (i, (dist, best)) in rows.enumerate() {
        if i - released >= rows_per_release {
            release(&distances[released * n * D::BYTES..i * n * D::BYTES]);
            release(&actions[released * n..i * n]);
            released = i;
        }
        let (dist, best) = (&mut dist[..n], &mut best[..n]);
        let row_distances = &distances[i * n * D::BYTES..(i + 1) * n * D::BYTES];
        let row_actions = &actions[i * n..(i + 1) * n];
        let mut not_positive = false;
        for (d, bytes) in dist.iter_mut().zip(row_distances.chunks_exact(D::BYTES)) {
            *d = D::read_le(bytes);
            not_positive |= !positive(*d);
        }
        let out_of_range = row_actions.iter().fold(false, |acc, &a| {
            acc | (a != NO_ACTION && usize::from(a) >= action_count)
        });
        if not_positive || out_of_range {
            return Err(first_bad(first + i, action_count, dist, row_actions));
        }
        best.copy_from_slice(row_actions);
    }
    Ok(())
}

/// Whether a stored distance is valid: NaN, zero and negative all fail.
#[inline(always)]
fn positive<D: Distance>(d: D) -> bool {
    d > D::ZERO
}

/// The first bad entry of a goal row known to hold one: by source, the
/// distance before the action.
fn first_bad<D: Distance>(goal: Row, action_count: usize, dist: &[D], actions: &[u8]) -> BadEntry<D> {
    dist.iter()
        .zip(actions)
        .enumerate()
        .find_map(|(source, (&distance, &action))| {
            if !positive(distance) {
                Some(BadEntry::Distance {
                    distance,
                    source,
                    goal,
                })
            } else if action != NO_ACTION && usize::from(action) >= action_count {
                Some(BadEntry::Action { action, source, goal })
            } else {
                None
            }
        })
        .expect("the row holds a bad entry")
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

    /// Large enough for the rows to be decoded on several threads (where
    /// there are cores): the table is the block, and the error is the first
    /// bad entry in goal-major order, whichever run of rows found it.
    #[test]
    fn rows_decoded_in_runs_give_the_block_and_its_first_bad_entry() {
        crate::threads::set_max_threads(2);
        let n = 600;
        let states: Vec<StateId> = (0..n as StateId).rev().collect();
        let dist: Vec<u16> = (0..n * n)
            .map(|i| {
                if i % 7 == 0 {
                    u16::MAX
                } else {
                    1 + (i % 500) as u16
                }
            })
            .collect();
        let best: Vec<u8> = (0..n * n)
            .map(|i| if i % 11 == 0 { NO_ACTION } else { (i % 4) as u8 })
            .collect();
        let (d, b) = block(&dist, &best);
        let t = decode_goal_major::<u16>(&states, 4, &d, &b, message, &|_| {}).unwrap();
        for goal in 0..n {
            for source in 0..n {
                let i = goal * n + source;
                let action = (best[i] != NO_ACTION).then_some(usize::from(best[i]));
                assert_eq!((t.get(source, goal), t.best(source, goal)), (dist[i], action));
            }
        }
        // Bad entries in the second half and a later one in the first: the
        // first half's (goal 250) is reported, then, once it is mended, the
        // second's, the action first where it comes first in its row.
        let (mut dist, mut best) = (dist, best);
        dist[500 * n + 3] = 0;
        best[500 * n + 2] = 4;
        dist[250 * n + 9] = 0;
        let decode = |dist: &[u16], best: &[u8]| {
            let (d, b) = block(dist, best);
            decode_goal_major::<u16>(&states, 4, &d, &b, message, &|_| {})
                .unwrap_err()
                .to_string()
        };
        let want = |e| message(e).to_string();
        assert_eq!(
            decode(&dist, &best),
            want(BadEntry::Distance {
                distance: 0,
                source: 9,
                goal: 250
            })
        );
        dist[250 * n + 9] = 1;
        assert_eq!(
            decode(&dist, &best),
            want(BadEntry::Action {
                action: 4,
                source: 2,
                goal: 500
            })
        );
    }
}
