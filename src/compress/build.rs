//! Building a compressed first-move table: the state order, and the runs of
//! each goal's slice in that order, one goal at a time.

use std::collections::HashMap;
use std::path::Path;

use super::{MAX_ROWS, Order};
use crate::error::{Error, Result};
use crate::table::{NO_ACTION, Row};
use crate::world::{StateId, World};

/// Goals sampled (evenly spaced) to choose between the orders.
const SAMPLED_GOALS: usize = 64;

/// The runs of every goal slice: `runs[offsets[g]..offsets[g + 1]]` are
/// goal `g`'s, each `(first rank << 8) | action`, in rank order.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Runs {
    /// Where each goal's runs begin in `runs`, and (last) their total.
    pub offsets: Vec<u64>,
    /// Every run of every goal.
    pub runs: Vec<u32>,
}

/// The rank of each row in `order`: `rank[row]` is the row's position in
/// the goal slices.
pub fn ranks<W: World + ?Sized>(order: Order, world: &W, ids: &[StateId]) -> Vec<u32> {
    match order {
        Order::Rows => (0..ids.len() as u32).collect(),
        Order::Dfs => dfs_ranks(world, ids),
    }
}

/// Depth-first preorder over the world's transitions between the table's
/// states, trying actions in order, from row 0 and then from each row not
/// yet reached (in row order): neighbours get nearby ranks, so a goal's
/// slice has long runs.
fn dfs_ranks<W: World + ?Sized>(world: &W, ids: &[StateId]) -> Vec<u32> {
    let n = ids.len();
    let rows: HashMap<StateId, Row> = ids.iter().enumerate().map(|(r, &s)| (s, r)).collect();
    let actions = world.action_count();
    let mut rank = vec![u32::MAX; n];
    let mut next = 0u32;
    let mut stack: Vec<(Row, usize)> = Vec::new();
    for root in 0..n {
        if rank[root] != u32::MAX {
            continue;
        }
        rank[root] = next;
        next += 1;
        stack.push((root, 0));
        while let Some(top) = stack.last_mut() {
            let (row, a) = *top;
            if a == actions {
                stack.pop();
                continue;
            }
            top.1 += 1;
            let to = world.step(ids[row], a).to;
            if let Some(&r) = rows.get(&to)
                && rank[r] == u32::MAX
            {
                rank[r] = next;
                next += 1;
                stack.push((r, 0));
            }
        }
    }
    rank
}

/// Appends the runs of one goal's slice (`best[row]`, the best action of
/// each row toward the goal) in the order `rank`, using `scratch` (of the
/// slice's length) for the reordered slice.
pub fn push_runs(best: &[u8], rank: &[u32], scratch: &mut [u8], runs: &mut Vec<u32>) {
    for (&a, &r) in best.iter().zip(rank) {
        scratch[r as usize] = a;
    }
    let mut last = None;
    for (r, &a) in scratch.iter().enumerate() {
        if last != Some(a) {
            runs.push(((r as u32) << 8) | u32::from(a));
            last = Some(a);
        }
    }
}

/// The runs of one slice in the order `rank`, counted without storing them.
fn count_runs(best: &[u8], rank: &[u32], scratch: &mut [u8]) -> usize {
    for (&a, &r) in best.iter().zip(rank) {
        scratch[r as usize] = a;
    }
    1 + scratch.windows(2).filter(|w| w[0] != w[1]).count()
}

/// Checks that every action of a slice of the table file at `path` is one
/// of the world's (or none).
pub fn check_slice(best: &[u8], actions: usize, goal: Row, path: &Path) -> Result<()> {
    match best.iter().position(|&a| a != NO_ACTION && a as usize >= actions) {
        None => Ok(()),
        Some(row) => Err(Error::CorruptTable {
            path: path.to_path_buf(),
            message: format!(
                "best action {} from row {row} toward row {goal}, but the world has {actions} actions",
                best[row]
            ),
        }),
    }
}

/// Checks that a table of `n` rows can be compressed (its ranks fit the
/// 24 bits of a run).
pub fn check_rows(n: usize) -> Result<()> {
    if n > MAX_ROWS {
        return Err(Error::TooManyRowsToCompress {
            rows: n,
            max: MAX_ROWS,
        });
    }
    Ok(())
}

/// The order (of `candidates`) whose slices have the fewest runs on up to
/// [`SAMPLED_GOALS`] evenly spaced goals; the first candidate on a tie.
/// `slice(goal, out)` writes a goal's slice.
pub fn choose_order<W: World + ?Sized>(
    world: &W,
    ids: &[StateId],
    candidates: &[Order],
    slice: &mut dyn FnMut(Row, &mut [u8]) -> Result<()>,
) -> Result<(Order, Vec<u32>)> {
    let n = ids.len();
    let goals: Vec<Row> = (0..SAMPLED_GOALS.min(n)).map(|k| k * n / SAMPLED_GOALS.min(n)).collect();
    let mut slices = vec![0u8; n * goals.len()];
    for (&g, out) in goals.iter().zip(slices.chunks_mut(n.max(1))) {
        slice(g, out)?;
    }
    let mut scratch = vec![0u8; n];
    let mut best: Option<(usize, Order, Vec<u32>)> = None;
    for &order in candidates {
        let rank = ranks(order, world, ids);
        let runs: usize = slices
            .chunks(n.max(1))
            .take(goals.len())
            .map(|s| count_runs(s, &rank, &mut scratch))
            .sum();
        if best.as_ref().is_none_or(|b| runs < b.0) {
            best = Some((runs, order, rank));
        }
    }
    let (_, order, rank) = best.expect("at least one candidate order");
    Ok((order, rank))
}

/// The runs of goals `goals` (every goal slice through `slice`), in the
/// order `rank`: memory for one slice besides the runs.
pub fn compress_goals(
    goals: std::ops::Range<Row>,
    rank: &[u32],
    slice: &mut dyn FnMut(Row, &mut [u8]) -> Result<()>,
) -> Result<Runs> {
    let n = rank.len();
    let mut best = vec![0u8; n];
    let mut scratch = vec![0u8; n];
    let mut out = Runs {
        offsets: Vec::with_capacity(goals.len() + 1),
        runs: Vec::new(),
    };
    for g in goals {
        out.offsets.push(out.runs.len() as u64);
        slice(g, &mut best)?;
        push_runs(&best, rank, &mut scratch, &mut out.runs);
    }
    out.offsets.push(out.runs.len() as u64);
    Ok(out)
}
