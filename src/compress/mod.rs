//! Compressed first-move tables (`.cpd`), after Strasser, Botea and Harabor,
//! *Compressing Optimal Paths with Run Length Encoding* (JAIR 2015): what a
//! table is mostly asked after learning, "which action from `s` toward
//! `g`?", answered from run-length-encoded first moves, with the distances
//! recovered by walking the world.
//!
//! The table is goal-major, so each goal `g` has a slice: the best action
//! of every row toward `g`. The rows are put in an order in which
//! neighbours get nearby ranks ([`Order::Dfs`], depth-first over the
//! world's transitions, or the table's own row order, whichever gives fewer
//! runs on 64 sampled goals), and each goal's slice, in that order, is
//! stored as its runs: `(first rank << 8) | action`, one `u32` each. A
//! query looks up the source's rank and binary-searches the goal's runs.
//! The actions are exactly the table's (ties are not re-broken), so a walk
//! on the compressed table is the walk on the table.
//!
//! It is built goal slice by goal slice, from a table in memory
//! ([`compress_table`]), a table file read through its memory map
//! ([`compress_mapped`]), or a world solved one goal at a time with no
//! table at all ([`compress_world`]): besides the runs, it takes memory for
//! one slice (per thread, for a world).
//!
//! # Layout (format version 1)
//!
//! All integers are little-endian.
//!
//! | bytes | content |
//! |---|---|
//! | 8 | magic `ASADCPD\n` |
//! | 4 | format version, `u32` (1) |
//! | 4 | header length `H`, `u32` |
//! | `H` | header: [`CpdMeta`] as JSON (the table's [`TableMeta`], the order, the run count `R`) |
//! | `4·N` | world state id of each row, `u32` |
//! | `4·N` | rank of each row in the order, `u32` |
//! | `8·(N+1)` | where each goal's runs begin, `u64`, then `R` |
//! | `4·R` | the runs, goal by goal: `(first rank << 8) \| action` (255 = none) |
//! | 4 | CRC-32 of every preceding byte |
//!
//! Opening checks the framing, the header, every row id, the ranks (a
//! permutation) and the offsets (each goal 1 to N runs), and by default the
//! CRC and every run ([`CompressedTable::open`]).

mod build;
mod format;
mod reader;
#[cfg(test)]
mod tests;

use std::path::Path;

pub use build::Runs;
pub use reader::CompressedTable;

use crate::baseline::{GoalSearch, successors};
use crate::distance::{Distance, DistanceKind};
use crate::error::Result;
use crate::persist::mapped::MappedTable;
use crate::persist::{Method, TableMeta};
use crate::table::{AnyTable, Row};
use crate::world::transitions::Predecessors;
use crate::world::{CostKind, Model, StateId, World, WorldSource};

/// The first 8 bytes of every `.cpd` file.
pub const CPD_MAGIC: &[u8; 8] = b"ASADCPD\n";

/// The format version this crate writes and reads.
pub const CPD_VERSION: u32 = 1;

/// The most rows a compressed table holds: a run keeps its rank in 24 bits.
pub const MAX_ROWS: usize = 1 << 24;

/// The order of the rows within each goal's slice.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum Order {
    /// Depth-first preorder over the world's transitions, actions in order.
    Dfs,
    /// The table's own row order.
    Rows,
}

/// The header of a `.cpd` file.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CpdMeta {
    /// Always [`CPD_VERSION`] when written by this crate.
    pub format_version: u32,
    /// The metadata of the table it compresses (its world, rows, actions).
    pub table: TableMeta,
    /// The order of the rows within each goal's slice.
    pub order: Order,
    /// Runs in all goal slices.
    pub runs: u64,
}

/// A compressed first-move table in memory, as written to a `.cpd` file.
#[derive(Clone, Debug, PartialEq)]
pub struct Compressed {
    /// The header.
    pub meta: CpdMeta,
    /// World state id of each row.
    pub ids: Vec<StateId>,
    /// Rank of each row in the order.
    pub rank: Vec<u32>,
    /// The runs of every goal.
    pub runs: Runs,
}

impl Compressed {
    fn new(table: TableMeta, ids: Vec<StateId>, order: Order, rank: Vec<u32>, runs: Runs) -> Self {
        Compressed {
            meta: CpdMeta {
                format_version: CPD_VERSION,
                table,
                order,
                runs: runs.runs.len() as u64,
            },
            ids,
            rank,
            runs,
        }
    }

    /// Bytes of the `.cpd` file.
    pub fn file_bytes(&self) -> Result<u64> {
        let n = self.ids.len() as u64;
        Ok(16 + format::header(&self.meta)?.len() as u64 + 16 * n + 8 + 4 * self.meta.runs + 4)
    }

    /// The `.cpd` file's bytes.
    ///
    /// # Errors
    /// [`Error::Encode`](crate::Error::Encode) or
    /// [`Error::HeaderTooLarge`](crate::Error::HeaderTooLarge) for a header
    /// that cannot be written.
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        let header = format::header(&self.meta)?;
        let mut out = Vec::new();
        format::write_to(&self.parts(), &header, &mut out).expect("writing to memory");
        Ok(out)
    }

    /// Writes the `.cpd` file atomically ([`crate::atomic_file::write_with`]);
    /// returns its size in bytes.
    ///
    /// # Errors
    /// As [`to_bytes`](Self::to_bytes); [`Error::Io`](crate::Error::Io)
    /// naming `path`.
    pub fn save(&self, path: &Path) -> Result<u64> {
        let header = format::header(&self.meta)?;
        let parts = self.parts();
        crate::atomic_file::write_with(path, |w| format::write_to(&parts, &header, w))
    }

    fn parts(&self) -> format::Parts<'_> {
        format::Parts {
            ids: &self.ids,
            rank: &self.rank,
            runs: &self.runs,
        }
    }
}

/// The orders tried, best first on a tie.
const CANDIDATES: &[Order] = &[Order::Dfs, Order::Rows];

/// Compresses a table in memory (`meta` its metadata, `world` its world).
///
/// # Errors
/// [`Error::TooManyRowsToCompress`](crate::Error::TooManyRowsToCompress)
/// beyond [`MAX_ROWS`].
pub fn compress_table<W: World + ?Sized>(table: &AnyTable, meta: TableMeta, world: &W) -> Result<Compressed> {
    build::check_rows(table.len())?;
    let ids = table.states().to_vec();
    let mut slice = |g: Row, out: &mut [u8]| -> Result<()> {
        crate::with_table!(table, t => out.copy_from_slice(t.goal_row(g).1));
        Ok(())
    };
    let (order, rank) = build::choose_order(world, &ids, CANDIDATES, &mut slice)?;
    let runs = build::compress_goals(0..ids.len(), &rank, &mut slice)?;
    Ok(Compressed::new(meta, ids, order, rank, runs))
}

/// Compresses a table file read in place, one goal slice at a time (its
/// pages are read once, in file order). Every action is checked.
///
/// # Errors
/// [`Error::CorruptTable`](crate::Error::CorruptTable) for an action beyond
/// the world's; as [`compress_table`].
pub fn compress_mapped<W: World + ?Sized>(table: &MappedTable, world: &W, path: &Path) -> Result<Compressed> {
    build::check_rows(table.len())?;
    let ids = table.states().to_vec();
    let actions = table.meta().actions.len();
    let mut slice = |g: Row, out: &mut [u8]| -> Result<()> {
        let best = table.goal_actions(g)?;
        build::check_slice(best, actions, g, path)?;
        out.copy_from_slice(best);
        Ok(())
    };
    let (order, rank) = build::choose_order(world, &ids, CANDIDATES, &mut slice)?;
    let runs = build::compress_goals(0..ids.len(), &rank, &mut slice)?;
    Ok(Compressed::new(table.meta().clone(), ids, order, rank, runs))
}

/// Compresses the exact table of `world` (what [`crate::baseline::all_pairs_bfs`]
/// computes, with distances of type `kind`) without ever holding it: each
/// goal's slice is solved by a backward search, compressed and dropped,
/// the goals split over the threads ([`crate::threads`]). Memory: the
/// world's transitions, a slice and a search per thread, and the runs.
///
/// # Errors
/// [`Error::TransitionCostNotStorable`](crate::Error::TransitionCostNotStorable)
/// when a cost does not fit `kind`; as [`compress_table`].
pub fn compress_world(world: &dyn Model, source: WorldSource, kind: DistanceKind) -> Result<Compressed> {
    crate::with_distance!(kind, D => compress_world_as::<D>(world, source, kind))
}

fn compress_world_as<D: Distance>(world: &dyn Model, source: WorldSource, kind: DistanceKind) -> Result<Compressed> {
    let n = world.state_count();
    build::check_rows(n)?;
    let a_count = world.action_count();
    let succ = successors::<D, _>(world)?;
    let pred = Predecessors::new(&succ, n, a_count);
    let unit = world.cost_kind() == CostKind::Unit;
    let ids: Vec<StateId> = (0..n as StateId).collect();
    let solve = |search: &mut GoalSearch<'_, D>, dist: &mut Vec<D>, g: Row, out: &mut [u8]| {
        search.goal_row(g, dist, out);
    };
    let (order, rank) = {
        let mut search = GoalSearch::new(&succ, &pred, n, a_count, unit);
        let mut dist = vec![D::INFINITY; n];
        let mut slice = |g: Row, out: &mut [u8]| -> Result<()> {
            solve(&mut search, &mut dist, g, out);
            Ok(())
        };
        build::choose_order(world, &ids, CANDIDATES, &mut slice)?
    };
    let threads = crate::threads::for_goals(n).max(1);
    let per = n.div_ceil(threads).max(1);
    let parts: Vec<Result<Runs>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..n.div_ceil(per))
            .map(|k| {
                let (succ, pred, rank, solve) = (&succ, &pred, &rank, &solve);
                scope.spawn(move || {
                    let mut search = GoalSearch::new(succ, pred, n, a_count, unit);
                    let mut dist = vec![D::INFINITY; n];
                    let mut slice = |g: Row, out: &mut [u8]| -> Result<()> {
                        solve(&mut search, &mut dist, g, out);
                        Ok(())
                    };
                    build::compress_goals(k * per..((k + 1) * per).min(n), rank, &mut slice)
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
            .collect()
    });
    let mut runs = Runs {
        offsets: vec![],
        runs: vec![],
    };
    for part in parts {
        let part = part?;
        let base = runs.runs.len() as u64;
        runs.offsets.extend(part.offsets[..part.offsets.len() - 1].iter().map(|o| o + base));
        runs.runs.extend_from_slice(&part.runs);
    }
    runs.offsets.push(runs.runs.len() as u64);
    let meta = TableMeta {
        format_version: crate::persist::FORMAT_VERSION,
        world: source,
        method: Method::Bfs,
        rule: None,
        explorer: None,
        seed: None,
        steps: None,
        start: None,
        asad_version: env!("CARGO_PKG_VERSION").to_string(),
        states: ids.iter().map(|&s| world.state_label(s).into_owned()).collect(),
        actions: (0..a_count).map(|a| world.action_label(a).into_owned()).collect(),
        distance: kind,
    };
    Ok(Compressed::new(meta, ids, order, rank, runs))
}

/// Whether the file at `path` starts with the `.cpd` magic (a regular file
/// only; anything unreadable is not one).
pub fn is_cpd(path: &Path) -> bool {
    use std::io::Read;
    if !std::fs::metadata(path).is_ok_and(|m| m.is_file()) {
        return false;
    }
    let mut magic = [0u8; 8];
    std::fs::File::open(path)
        .and_then(|mut f| f.read_exact(&mut magic))
        .is_ok_and(|()| &magic == CPD_MAGIC)
}
