//! Building a compressed first-move table: the state order, and the runs of
//! each source's row (its first move toward every target, the targets in
//! that order), one row at a time.

use std::collections::HashMap;
use std::path::Path;

use super::{MAX_ROWS, Order};
use crate::error::{Error, Result};
use crate::table::{NO_ACTION, Row};
use crate::world::{Layout, Model, StateId, World};

/// Sources sampled (evenly spaced) to choose between the orders.
const SAMPLED_ROWS: usize = 64;

/// The runs of every source row: `runs[offsets[s]..offsets[s + 1]]` are
/// row `s`'s, each `(first rank << 8) | action`, targets in rank order.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Runs {
    /// Where each row's runs begin in `runs`, and (last) their total.
    pub offsets: Vec<u64>,
    /// Every run of every row.
    pub runs: Vec<u32>,
}

/// The rank of each row in `order`: `rank[row]` is the row's position, as
/// a target, in every source's row.
pub fn ranks<W: Model + ?Sized>(order: Order, world: &W, ids: &[StateId]) -> Vec<u32> {
    match order {
        Order::Rows => (0..ids.len() as u32).collect(),
        Order::Dfs => dfs_ranks(world, ids),
        Order::Hilbert => hilbert_ranks(world, ids),
    }
}

/// The orders worth trying on `world`: the Hilbert curve only on grids.
pub fn candidates<W: Model + ?Sized>(world: &W) -> &'static [Order] {
    match world.layout() {
        Layout::Grid(_) => &[Order::Dfs, Order::Hilbert, Order::Rows],
        _ => &[Order::Dfs, Order::Rows],
    }
}

/// Ranks along a Hilbert curve over a grid's cells (row order elsewhere):
/// cells close in both directions get close ranks.
fn hilbert_ranks<W: Model + ?Sized>(world: &W, ids: &[StateId]) -> Vec<u32> {
    let Layout::Grid(grid) = world.layout() else {
        return (0..ids.len() as u32).collect();
    };
    let side = grid.width().max(grid.height()).next_power_of_two() as u64;
    let mut keys: Vec<(u64, Row)> = ids
        .iter()
        .enumerate()
        .map(|(row, &s)| {
            let (x, y) = grid.cell_of(s);
            (hilbert_index(side, x as u64, y as u64), row)
        })
        .collect();
    keys.sort_unstable();
    let mut rank = vec![0u32; ids.len()];
    for (r, &(_, row)) in keys.iter().enumerate() {
        rank[row] = r as u32;
    }
    rank
}

/// The position of cell (x, y) along the Hilbert curve over a `side`×`side`
/// square (`side` a power of two).
fn hilbert_index(side: u64, mut x: u64, mut y: u64) -> u64 {
    let mut d = 0;
    let mut s = side / 2;
    while s > 0 {
        let rx = u64::from(x & s > 0);
        let ry = u64::from(y & s > 0);
        d += s * s * ((3 * rx) ^ ry);
        if ry == 0 {
            if rx == 1 {
                x = side - 1 - x;
                y = side - 1 - y;
            }
            std::mem::swap(&mut x, &mut y);
        }
        s /= 2;
    }
    d
}

/// Depth-first preorder over the world's transitions between the table's
/// states, trying actions in order, from row 0 and then from each row not
/// yet reached (in row order): neighbours get nearby ranks, so a source's
/// row has long runs.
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

/// Appends the runs of one source's row (`best[t]`, its best action toward
/// each row `t`) in the order `rank`, using `scratch` (of the row's length)
/// for the reordered row.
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

/// The runs of one row in the order `rank`, counted without storing them.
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

/// What gives the rows to compress: the best action from a source row
/// toward every row, for an order of the targets.
pub trait Rows {
    /// Sources worth preparing together (a table file is read once per
    /// block of them).
    fn block(&self) -> usize {
        usize::MAX
    }
    /// Makes the rows of `sources` cheap to read next.
    ///
    /// # Errors
    /// When the table cannot be read.
    fn prepare(&mut self, _sources: &[Row]) -> Result<()> {
        Ok(())
    }
    /// Writes the best action from `s` toward every row into `out`, for
    /// the order `rank` of the targets.
    ///
    /// # Errors
    /// When the table cannot be read or holds an invalid action.
    fn row(&mut self, s: Row, rank: &[u32], out: &mut [u8]) -> Result<()>;
}

/// The order (of `candidates`) whose rows have the fewest runs on up to
/// [`SAMPLED_ROWS`] evenly spaced sources; the first candidate on a tie.
pub fn choose_order<W: Model + ?Sized>(
    world: &W,
    ids: &[StateId],
    candidates: &[Order],
    rows: &mut dyn Rows,
) -> Result<(Order, Vec<u32>)> {
    let n = ids.len();
    let sampled: Vec<Row> = (0..SAMPLED_ROWS.min(n))
        .map(|k| k * n / SAMPLED_ROWS.min(n))
        .collect();
    rows.prepare(&sampled)?;
    let mut out = vec![0u8; n];
    let mut scratch = vec![0u8; n];
    let mut best: Option<(usize, Order, Vec<u32>)> = None;
    for &order in candidates {
        let rank = ranks(order, world, ids);
        let mut runs = 0;
        for &s in &sampled {
            rows.row(s, &rank, &mut out)?;
            runs += count_runs(&out, &rank, &mut scratch);
        }
        if best.as_ref().is_none_or(|b| runs < b.0) {
            best = Some((runs, order, rank));
        }
    }
    let (_, order, rank) = best.expect("at least one candidate order");
    Ok((order, rank))
}

/// The runs of the rows `sources`, the targets in the order `rank`, block
/// by block: memory for one row besides the runs and the block.
pub fn compress_rows(sources: std::ops::Range<Row>, rank: &[u32], rows: &mut dyn Rows) -> Result<Runs> {
    let n = rank.len();
    let mut best = vec![0u8; n];
    let mut scratch = vec![0u8; n];
    let mut out = Runs {
        offsets: Vec::with_capacity(sources.len() + 1),
        runs: Vec::new(),
    };
    let block = rows.block().max(1);
    let mut first = sources.start;
    while first < sources.end {
        let end = first.saturating_add(block).min(sources.end);
        rows.prepare(&(first..end).collect::<Vec<_>>())?;
        for s in first..end {
            out.offsets.push(out.runs.len() as u64);
            rows.row(s, rank, &mut best)?;
            push_runs(&best, rank, &mut scratch, &mut out.runs);
        }
        first = end;
    }
    out.offsets.push(out.runs.len() as u64);
    Ok(out)
}
