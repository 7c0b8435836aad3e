//! Compressed first-move tables (`.cpd`), after Strasser, Botea and Harabor,
//! *Compressing Optimal Paths with Run Length Encoding* (JAIR 2015): what a
//! table is mostly asked after learning, "which action from `s` toward
//! `g`?", answered from run-length-encoded first moves, with the distances
//! recovered by walking the world.
//!
//! Each source row `s` holds the first move from `s` toward every target
//! (as Strasser et al. do: seen from a fixed source, the targets one move
//! serves form a few large sectors; seen from a fixed goal, the sources
//! are cut up by every obstacle next to them). The targets are put in an
//! order in which neighbours get nearby ranks ([`Order::Dfs`], depth-first
//! over the world's transitions; [`Order::Hilbert`] on grids; or the
//! table's own row order, whichever gives the fewest runs on 64 sampled
//! sources), and each row, in that order, is stored as its runs:
//! `(first rank << 8) | action`, one `u32` each. A query looks up the
//! goal's rank and binary-searches the source's runs. By default
//! ([`FirstMoves::Table`]) the actions are exactly the table's, so a walk on
//! the compressed table is the walk on the table;
//! [`FirstMoves::AnyOptimal`] stores any optimal action instead, chosen to
//! make runs long.
//!
//! It is built source row by source row, from a table in memory
//! ([`compress_table`]), a table file read through its memory map in blocks
//! of sources ([`compress_mapped`]: one pass over the file's goal slices
//! per block, a block at most 256 MiB), or a world searched forward from
//! each source's neighbours with no table at all ([`compress_world`]):
//! besides the runs, memory for a row and a block.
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
//! | `H` | header: [`CpdMeta`] as JSON (the table's [`TableMeta`], the order, which first moves, the run count `R`) |
//! | `4·N` | world state id of each row, `u32` |
//! | `4·N` | rank of each row in the order, `u32` |
//! | `8·(N+1)` | where each row's runs begin, `u64`, then `R` |
//! | `4·R` | the runs, row by row: `(first rank << 8) \| action` (255 = none) |
//! | 4 | CRC-32 of every preceding byte |
//!
//! Opening checks the framing, the header, every row id, the ranks (a
//! permutation) and the offsets (each row 1 to N runs), and by default the
//! CRC and every run ([`CompressedTable::open`]).

mod build;
mod format;
mod reader;
mod sources;
#[cfg(test)]
mod tests;
mod ties;

use std::path::Path;

pub use build::Runs;
pub use reader::CompressedTable;
pub use ties::MAX_TIE_ACTIONS;

use ties::Ties;

use crate::baseline::successors;
use crate::distance::{Distance, DistanceKind};
use crate::error::Result;
use crate::persist::mapped::MappedTable;
use crate::persist::{Method, TableMeta};
use crate::table::{AnyTable, Table};
use crate::world::{CostKind, Model, StateId, WorldSource};

/// The first 8 bytes of every `.cpd` file.
pub const CPD_MAGIC: &[u8; 8] = crate::persist::CPD_MAGIC;

/// The format version this crate writes and reads.
pub const CPD_VERSION: u32 = 1;

/// The most rows a compressed table holds: a run keeps its rank in 24 bits.
pub const MAX_ROWS: usize = 1 << 24;

/// The order of the targets within each source's row.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum Order {
    /// Depth-first preorder over the world's transitions, actions in order.
    Dfs,
    /// The table's own row order.
    Rows,
    /// Along a Hilbert curve over a grid's cells (grids only).
    Hilbert,
}

/// Which first move a compressed table stores where several are optimal.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum FirstMoves {
    /// The table's own best action: every walk is the table's walk.
    Table,
    /// Any action the table's distances say is optimal (its cost plus the
    /// distance from where it leads equals the distance, compared exactly),
    /// chosen to make runs long: walks cost what the table says, but may
    /// take other (equally short) paths than the table's.
    AnyOptimal,
}

/// The header of a `.cpd` file.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CpdMeta {
    /// Always [`CPD_VERSION`] when written by this crate.
    pub format_version: u32,
    /// The metadata of the table it compresses (its world, rows, actions).
    pub table: TableMeta,
    /// The order of the targets within each source's row.
    pub order: Order,
    /// Which first moves it stores: the table's, or any optimal one.
    pub first_moves: FirstMoves,
    /// Runs in all rows.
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
    /// The runs of every row.
    pub runs: Runs,
}

impl Compressed {
    fn new(
        table: TableMeta,
        ids: Vec<StateId>,
        order: Order,
        moves: FirstMoves,
        rank: Vec<u32>,
        runs: Runs,
    ) -> Self {
        Compressed {
            meta: CpdMeta {
                format_version: CPD_VERSION,
                table,
                order,
                first_moves: moves,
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

/// Compresses a table in memory (`meta` its metadata, `world` its world).
///
/// # Errors
/// [`Error::TooManyRowsToCompress`](crate::Error::TooManyRowsToCompress)
/// beyond [`MAX_ROWS`];
/// [`Error::TooManyActionsForTies`](crate::Error::TooManyActionsForTies)
/// for [`FirstMoves::AnyOptimal`] in a world of more than 63 actions.
pub fn compress_table<W: Model + ?Sized>(
    table: &AnyTable,
    meta: TableMeta,
    world: &W,
    moves: FirstMoves,
) -> Result<Compressed> {
    crate::with_table!(table, t => compress_typed(t, meta, world, moves))
}

fn compress_typed<D: Distance, W: Model + ?Sized>(
    table: &Table<D>,
    meta: TableMeta,
    world: &W,
    moves: FirstMoves,
) -> Result<Compressed> {
    let ids = table.states().to_vec();
    build::check_rows(ids.len())?;
    let succ = successors_for::<D, W>(moves, world, &ids)?;
    let mut rows = sources::TableRows {
        table,
        ties: (moves == FirstMoves::AnyOptimal).then(|| Ties::new(&succ, world.action_count(), ids.len())),
        succ: &succ,
        actions: world.action_count(),
        columns: Vec::new(),
    };
    finish(meta, ids, moves, world, &mut rows)
}

/// The order and the runs of every row, and the file's contents.
fn finish<W: Model + ?Sized>(
    meta: TableMeta,
    ids: Vec<StateId>,
    moves: FirstMoves,
    world: &W,
    rows: &mut dyn build::Rows,
) -> Result<Compressed> {
    let (order, rank) = build::choose_order(world, &ids, build::candidates(world), rows)?;
    let runs = build::compress_rows(0..ids.len(), &rank, rows)?;
    Ok(Compressed::new(meta, ids, order, moves, rank, runs))
}

/// The row transitions [`FirstMoves::AnyOptimal`] needs (none otherwise).
fn successors_for<D: Distance, W: Model + ?Sized>(
    moves: FirstMoves,
    world: &W,
    ids: &[StateId],
) -> Result<Vec<(u32, D)>> {
    Ok(match moves {
        FirstMoves::Table => Vec::new(),
        FirstMoves::AnyOptimal => {
            ties::check_actions(world.action_count())?;
            ties::row_successors::<D, W>(world, ids)
        }
    })
}

/// Compresses a table file read in place: blocks of sources, each gathered
/// in one pass over the file's goal slices, so memory stays at a block
/// (256 MiB at most) besides the runs. Every action is checked.
///
/// # Errors
/// [`Error::CorruptTable`](crate::Error::CorruptTable) for an action beyond
/// the world's; as [`compress_table`].
pub fn compress_mapped<W: Model + ?Sized>(
    table: &MappedTable,
    world: &W,
    path: &Path,
    moves: FirstMoves,
) -> Result<Compressed> {
    crate::with_distance!(table.meta().distance, D => compress_mapped_as::<D, W>(table, world, path, moves))
}

fn compress_mapped_as<D: Distance, W: Model + ?Sized>(
    table: &MappedTable,
    world: &W,
    path: &Path,
    moves: FirstMoves,
) -> Result<Compressed> {
    let ids = table.states().to_vec();
    build::check_rows(ids.len())?;
    let succ = successors_for::<D, W>(moves, world, &ids)?;
    let ties = (moves == FirstMoves::AnyOptimal).then(|| Ties::new(&succ, world.action_count(), ids.len()));
    let mut rows = sources::MappedRows::new(table, path, ties, &succ, world.action_count());
    finish(table.meta().clone(), ids, moves, world, &mut rows)
}

/// Compresses the exact table of `world` (what [`crate::baseline::all_pairs_bfs`]
/// computes, with distances of type `kind`) without ever holding it: each
/// source's row comes from forward searches from where its actions lead
/// (cached, as neighbouring sources share them), the sources split over
/// the threads ([`crate::threads`]). Memory: the world's transitions, and
/// per thread a row and the cached searches (256 MiB at most), and the runs.
///
/// # Errors
/// [`Error::TransitionCostNotStorable`](crate::Error::TransitionCostNotStorable)
/// when a cost does not fit `kind`; as [`compress_table`].
pub fn compress_world(
    world: &dyn Model,
    source: WorldSource,
    kind: DistanceKind,
    moves: FirstMoves,
) -> Result<Compressed> {
    crate::with_distance!(kind, D => compress_world_as::<D>(world, source, kind, moves))
}

fn compress_world_as<D: Distance>(
    world: &dyn Model,
    source: WorldSource,
    kind: DistanceKind,
    moves: FirstMoves,
) -> Result<Compressed> {
    let n = world.state_count();
    build::check_rows(n)?;
    if moves == FirstMoves::AnyOptimal {
        ties::check_actions(world.action_count())?;
    }
    let a_count = world.action_count();
    let succ = successors::<D, _>(world)?;
    let unit = world.cost_kind() == CostKind::Unit;
    let ids: Vec<StateId> = (0..n as StateId).collect();
    let threads = crate::threads::for_goals(n).max(1);
    let budget = CACHE_BYTES / threads;
    let rows = || sources::WorldRows::new(&succ, a_count, unit, moves, budget);
    let (order, rank) = build::choose_order(world, &ids, build::candidates(world), &mut rows())?;
    let per = n.div_ceil(threads).max(1);
    let parts: Vec<Result<Runs>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..n.div_ceil(per))
            .map(|k| {
                let (rank, rows) = (&rank, &rows);
                scope.spawn(move || build::compress_rows(k * per..((k + 1) * per).min(n), rank, &mut rows()))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
            .collect()
    });
    let mut runs = Runs::default();
    for part in parts {
        let part = part?;
        let base = runs.runs.len() as u64;
        runs.offsets
            .extend(part.offsets[..part.offsets.len() - 1].iter().map(|o| o + base));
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
    Ok(Compressed::new(meta, ids, order, moves, rank, runs))
}

/// Memory the cached forward searches of [`compress_world`] take, over all
/// threads.
const CACHE_BYTES: usize = 256 << 20;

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
