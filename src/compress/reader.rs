//! Reading a `.cpd` file in place: [`CompressedTable`], first moves by
//! binary search over one source's runs, and walks.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use super::CpdMeta;
use super::format::{Layout, corrupt, parse, u32_at, u64_at};
use crate::error::{Error, Result};
use crate::exploit::Path as Walk;
use crate::persist::FileBytes;
use crate::table::{NO_ACTION, Row};
use crate::world::{ActionId, Model, StateId, World};

/// A compressed first-move table opened in place: O(N) memory (row ids,
/// ranks, the offset of each row's runs); the runs stay in the file.
pub struct CompressedTable {
    path: PathBuf,
    bytes: FileBytes,
    meta: CpdMeta,
    ids: Vec<StateId>,
    rows: HashMap<StateId, Row>,
    rank: Vec<u32>,
    offsets: Vec<u64>,
    runs_at: usize,
}

impl CompressedTable {
    /// Opens the `.cpd` file at `path` (memory-mapped) and checks its
    /// framing, header, row ids, ranks and row offsets, and, with
    /// `verify_crc`, its checksum and every run. Without `verify_crc`
    /// opening costs O(header + N) and each action is still range-checked
    /// when read: a corrupted file can give a wrong answer, never a crash.
    ///
    /// # Errors
    /// [`Error::Io`] when the file cannot be read; [`Error::NotAFile`] for a
    /// device or directory; [`Error::CorruptTable`] for any damage.
    pub fn open(path: &Path, verify_crc: bool) -> Result<Self> {
        let bytes = crate::persist::open_table_file(path, crate::persist::DEFAULT_LOAD_LIMIT)?;
        Self::from_bytes(bytes, path, verify_crc)
    }

    /// [`open`](Self::open) on bytes already in memory.
    ///
    /// # Errors
    /// As [`open`](Self::open).
    pub fn from_vec(bytes: Vec<u8>, path: &Path, verify_crc: bool) -> Result<Self> {
        Self::from_bytes(bytes.into(), path, verify_crc)
    }

    fn from_bytes(bytes: FileBytes, path: &Path, verify_crc: bool) -> Result<Self> {
        let Layout {
            meta,
            ids_at,
            rank_at,
            offsets_at,
            runs_at,
        } = parse(&bytes, path, verify_crc)?;
        let n = meta.table.states.len();
        let words = |at: usize| (0..n).map(move |i| at + 4 * i);
        let ids: Vec<StateId> = words(ids_at).map(|at| u32_at(&bytes, at)).collect();
        let rows = row_index(&ids, path)?;
        let rank: Vec<u32> = words(rank_at).map(|at| u32_at(&bytes, at)).collect();
        check_permutation(&rank, path)?;
        let offsets: Vec<u64> = (0..=n).map(|i| u64_at(&bytes, offsets_at + 8 * i)).collect();
        check_offsets(&offsets, meta.runs, path)?;
        let table = CompressedTable {
            path: path.to_path_buf(),
            bytes,
            meta,
            ids,
            rows,
            rank,
            offsets,
            runs_at,
        };
        if verify_crc {
            table.check_runs()?;
        }
        Ok(table)
    }

    /// The file's header: the table's metadata, the order, the run count.
    pub fn meta(&self) -> &CpdMeta {
        &self.meta
    }

    /// Number of rows (known states).
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// Whether the table has no rows.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// World state of each row.
    pub fn states(&self) -> &[StateId] {
        &self.ids
    }

    /// The row of a world state, if the table knows it.
    pub fn row_of(&self, state: StateId) -> Option<Row> {
        self.rows.get(&state).copied()
    }

    /// Runs in all rows.
    pub fn runs(&self) -> u64 {
        self.meta.runs
    }

    /// Whether the file lives in a memory map (files under 4 KiB are read).
    pub fn is_mapped(&self) -> bool {
        matches!(self.bytes, FileBytes::Mapped(_))
    }

    /// The file's size in bytes.
    pub fn file_bytes(&self) -> usize {
        self.bytes.len()
    }

    /// Rebuilds the stored world and checks that the table belongs to it.
    ///
    /// # Errors
    /// As [`crate::persist::check_world`].
    pub fn world(&self) -> Result<Box<dyn Model + Send + Sync>> {
        crate::persist::check_world_meta(&self.meta.table, &self.ids, &self.path)
    }

    /// The best action from row `from` toward row `goal`: by binary search
    /// over the runs of `from`'s row for the goal's rank.
    ///
    /// # Errors
    /// [`Error::RowOutOfRange`] for a row beyond the table;
    /// [`Error::CorruptTable`] for an action beyond the world's.
    #[inline]
    pub fn first_move(&self, from: Row, goal: Row) -> Result<Option<ActionId>> {
        let n = self.ids.len();
        if from >= n || goal >= n {
            return Err(Error::RowOutOfRange {
                from,
                to: goal,
                rows: n,
            });
        }
        let (lo, hi) = (self.offsets[from] as usize, self.offsets[from + 1] as usize);
        let runs = &self.bytes[self.runs_at + 4 * lo..self.runs_at + 4 * hi];
        let key = (self.rank[goal] << 8) | 0xff;
        // The last run that starts at or before the rank.
        let (mut a, mut b) = (0usize, hi - lo);
        while a < b {
            let mid = (a + b) / 2;
            if u32_at(runs, 4 * mid) <= key {
                a = mid + 1;
            } else {
                b = mid;
            }
        }
        let action = if a == 0 { NO_ACTION } else { runs[4 * (a - 1)] };
        match action {
            NO_ACTION => Ok(None),
            x if (x as usize) < self.meta.table.actions.len() => Ok(Some(x as ActionId)),
            x => Err(corrupt(
                &self.path,
                format!(
                    "best action {x} from row {from} toward row {goal}: the world has {} actions",
                    self.meta.table.actions.len()
                ),
            )),
        }
    }

    /// The best action from state `from` toward state `goal`.
    ///
    /// # Errors
    /// [`Error::UnknownState`] for a state the table does not know; as
    /// [`first_move`](Self::first_move).
    pub fn next_action(&self, from: StateId, goal: StateId) -> Result<Option<ActionId>> {
        let row = |s: StateId| self.row_of(s).ok_or_else(|| Error::UnknownState(s.to_string()));
        self.first_move(row(from)?, row(goal)?)
    }

    /// Follows first moves in `world` from `from` until `goal` (the shortest
    /// cycle for `from == goal`), the cost summed along the way: the walk
    /// [`crate::exploit::walk`] takes on the uncompressed table.
    ///
    /// # Errors
    /// [`Error::UnknownState`] for a state the table does not know;
    /// [`Error::NoPath`] when no first move is known on the way;
    /// [`Error::CorruptTable`] when the moves do not reach the goal within
    /// as many steps as the table has rows.
    pub fn walk<W: World + ?Sized>(&self, world: &W, from: StateId, goal: StateId) -> Result<Walk> {
        let label = |s: StateId| world.state_label(s).into_owned();
        let unknown = |s: StateId| Error::UnknownState(label(s));
        let g = self.row_of(goal).ok_or_else(|| unknown(goal))?;
        let mut row = self.row_of(from).ok_or_else(|| unknown(from))?;
        let mut path = Walk {
            states: vec![from],
            actions: Vec::new(),
            cost: 0.0,
        };
        let mut state = from;
        loop {
            let action = self.first_move(row, g)?.ok_or_else(|| Error::NoPath {
                from: label(state),
                to: label(goal),
            })?;
            let step = world.step(state, action);
            path.actions.push(action);
            path.states.push(step.to);
            path.cost += step.cost;
            if step.to == goal {
                return Ok(path);
            }
            if path.actions.len() >= self.len() {
                return Err(corrupt(
                    &self.path,
                    format!(
                        "its first moves from '{}' do not reach '{}' within {} steps: it does not belong to this world",
                        label(from),
                        label(goal),
                        self.len()
                    ),
                ));
            }
            row = self.row_of(step.to).ok_or_else(|| unknown(step.to))?;
            state = step.to;
        }
    }

    /// Checks every row's runs: the first starts at rank 0, starts rise
    /// and stay below N, and each action is one of the world's (or none).
    fn check_runs(&self) -> Result<()> {
        let (n, actions) = (self.ids.len() as u32, self.meta.table.actions.len());
        for g in 0..self.ids.len() {
            let (lo, hi) = (self.offsets[g] as usize, self.offsets[g + 1] as usize);
            let mut previous: Option<u32> = None;
            for i in lo..hi {
                let run = u32_at(&self.bytes, self.runs_at + 4 * i);
                let (start, action) = (run >> 8, (run & 0xff) as u8);
                let fine = match previous {
                    None => start == 0,
                    Some(p) => start > p,
                } && start < n
                    && (action == NO_ACTION || (action as usize) < actions);
                if !fine {
                    return Err(corrupt(
                        &self.path,
                        format!(
                            "run {} of row {g} (start {start}, action {action}) is invalid",
                            i - lo
                        ),
                    ));
                }
                previous = Some(start);
            }
        }
        Ok(())
    }
}

/// The row of each state id; refuses the reserved id and duplicates.
fn row_index(ids: &[StateId], path: &Path) -> Result<HashMap<StateId, Row>> {
    let mut rows = HashMap::with_capacity(ids.len());
    for (row, &id) in ids.iter().enumerate() {
        if id == StateId::MAX {
            return Err(corrupt(path, format!("state id {id} is reserved")));
        }
        if let Some(first) = rows.insert(id, row) {
            return Err(corrupt(
                path,
                format!("rows {first} and {row} are both state id {id}"),
            ));
        }
    }
    Ok(rows)
}

/// Checks that `rank` orders the rows: each rank below N, none twice.
fn check_permutation(rank: &[u32], path: &Path) -> Result<()> {
    let mut seen = vec![false; rank.len()];
    for (row, &r) in rank.iter().enumerate() {
        match seen.get_mut(r as usize) {
            Some(s) if !*s => *s = true,
            _ => {
                return Err(corrupt(
                    path,
                    format!("row {row} has rank {r}: ranks must order the {} rows", rank.len()),
                ));
            }
        }
    }
    Ok(())
}

/// Checks the rows' run offsets: from 0 to the header's run count, each
/// row with 1 to N runs.
fn check_offsets(offsets: &[u64], runs: u64, path: &Path) -> Result<()> {
    let n = offsets.len() as u64 - 1;
    if offsets[0] != 0 || offsets[n as usize] != runs {
        return Err(corrupt(
            path,
            format!(
                "the rows' runs span {}..{}, but the header says {runs} runs",
                offsets[0], offsets[n as usize]
            ),
        ));
    }
    match offsets.windows(2).position(|w| w[1] <= w[0] || w[1] - w[0] > n) {
        None => Ok(()),
        Some(g) => Err(corrupt(
            path,
            format!(
                "row {g} has {} runs; a row has 1 to {n}",
                offsets[g + 1].wrapping_sub(offsets[g]) as i64
            ),
        )),
    }
}
