//! Table files read in place through a memory map, for look-ups that need
//! a few entries of a large table ([`MappedTable`]).
//!
//! Opening checks the framing, the header and every row id, and by default
//! the CRC. The CRC check reads the whole file once (through the page
//! cache, with no copy on the heap); skipping it ([`MappedTable::open`] with
//! `verify_crc = false`) makes opening cost O(header + N) instead, and each
//! value is still range-checked when it is read, so a corrupted file can give
//! a wrong answer but never a crash or an out-of-range action.
//!
//! A map is only as stable as its file: asad replaces table files by
//! renaming a new file over them ([`crate::atomic_file::write`]), which leaves
//! a map of the old one intact; a program that truncates a mapped file in
//! place can still make the reader fail with SIGBUS.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use super::TableMeta;
use super::layout::{Layout, distance_bytes, parse_layout};
use super::world::check_world_of;
use crate::distance::Distance;
use crate::error::{Error, Result};
use crate::exploit::Path as Walk;
use crate::table::{NO_ACTION, Row};
use crate::world::{ActionId, Model, StateId, World};

/// A table file opened in place: entries are read from the mapped file on
/// demand, so opening a table of N states takes O(N) memory, not O(N²).
pub struct MappedTable {
    path: PathBuf,
    bytes: super::FileBytes,
    meta: TableMeta,
    n: usize,
    width: usize,
    dist_at: usize,
    best_at: usize,
    ids: Vec<StateId>,
    rows: HashMap<StateId, Row>,
}

impl MappedTable {
    /// Maps the table file at `path` and checks its framing, its header and
    /// its row ids, and, if `verify_crc`, its checksum (see the
    /// [module docs](self) for the trade-off). Checkpoints open as their table.
    ///
    /// # Errors
    /// [`Error::Io`] when the file cannot be opened or mapped;
    /// [`Error::NotAFile`] for a device, socket or directory;
    /// [`Error::CorruptTable`] as [`super::decode`].
    pub fn open(path: &Path, verify_crc: bool) -> Result<Self> {
        // Only a regular file is mapped; a pipe is read with a bound, and a
        // device is refused before it is opened.
        let bytes = super::open_table_file(path, super::DEFAULT_LOAD_LIMIT)?;
        let Layout { meta, payload, .. } = parse_layout(&bytes, path, verify_crc)?;
        let n = meta.states.len();
        let width = distance_bytes(meta.distance);
        let dist_at = payload.start;
        let best_at = dist_at + n * n * width;
        let ids_at = best_at + n * n;
        let ids: Vec<StateId> = bytes[ids_at..ids_at + 4 * n]
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        let mut rows = HashMap::with_capacity(n);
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
        Ok(MappedTable {
            path: path.to_path_buf(),
            bytes,
            meta,
            n,
            width,
            dist_at,
            best_at,
            ids,
            rows,
        })
    }

    /// The file's metadata.
    pub fn meta(&self) -> &TableMeta {
        &self.meta
    }

    /// Number of rows (known states).
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether the table has no rows.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// World state of each row.
    pub fn states(&self) -> &[StateId] {
        &self.ids
    }

    /// The row of a world state, if the table knows it.
    pub fn row_of(&self, state: StateId) -> Option<Row> {
        self.rows.get(&state).copied()
    }

    /// Whether the file lives in a memory map (rather than having been read,
    /// as files under 4 KiB are).
    pub fn is_mapped(&self) -> bool {
        matches!(self.bytes, super::FileBytes::Mapped(_))
    }

    /// Rebuilds the stored world and checks that the table belongs to it
    /// (as [`super::load_with_world`] does).
    ///
    /// # Errors
    /// As [`super::check_world`].
    pub fn world(&self) -> Result<Box<dyn Model + Send + Sync>> {
        check_world_of(&self.meta, &self.ids, &self.path)
    }

    /// The distance from row `from` to row `to` as `f64` (`INFINITY` if
    /// unknown).
    ///
    /// # Errors
    /// [`Error::CorruptTable`] if the stored value is not a valid distance;
    /// [`Error::RowOutOfRange`] if a row is out of range.
    pub fn get_f64(&self, from: Row, to: Row) -> Result<f64> {
        let i = self.index(from, to)?;
        let at = self.dist_at + i * self.width;
        let b = &self.bytes[at..at + self.width];
        let d = crate::with_distance!(self.meta.distance, D => D::read_le(b).to_f64());
        if d.is_nan() || d <= 0.0 {
            return Err(corrupt(
                &self.path,
                format!("distance {d} from row {from} to row {to}: distances are positive"),
            ));
        }
        Ok(d)
    }

    /// The best action from row `from` toward row `to`.
    ///
    /// # Errors
    /// As [`get_f64`](Self::get_f64), for an action beyond the world's.
    pub fn best(&self, from: Row, to: Row) -> Result<Option<ActionId>> {
        let i = self.index(from, to)?;
        match self.bytes[self.best_at + i] {
            NO_ACTION => Ok(None),
            a if (a as usize) < self.meta.actions.len() => Ok(Some(a as ActionId)),
            a => Err(corrupt(
                &self.path,
                format!(
                    "best action {a} from row {from} to row {to}: the world has {} actions",
                    self.meta.actions.len()
                ),
            )),
        }
    }

    /// The best actions of every row toward row `goal`, as stored (one byte
    /// each, 255 for none; not range-checked): the goal's contiguous slice
    /// of the file.
    ///
    /// # Errors
    /// [`Error::RowOutOfRange`] if `goal` is out of range.
    pub fn goal_actions(&self, goal: Row) -> Result<&[u8]> {
        if goal >= self.n {
            return Err(Error::RowOutOfRange {
                from: 0,
                to: goal,
                rows: self.n,
            });
        }
        let at = self.best_at + goal * self.n;
        Ok(&self.bytes[at..at + self.n])
    }

    /// The distances of every row to row `goal`, as stored (the width of
    /// the header's distance type each, not checked): the goal's contiguous
    /// slice of the file.
    ///
    /// # Errors
    /// [`Error::RowOutOfRange`] if `goal` is out of range.
    pub fn goal_distances(&self, goal: Row) -> Result<&[u8]> {
        if goal >= self.n {
            return Err(Error::RowOutOfRange {
                from: 0,
                to: goal,
                rows: self.n,
            });
        }
        let at = self.dist_at + goal * self.n * self.width;
        Ok(&self.bytes[at..at + self.n * self.width])
    }

    fn index(&self, from: Row, to: Row) -> Result<usize> {
        if from >= self.n || to >= self.n {
            return Err(Error::RowOutOfRange {
                from,
                to,
                rows: self.n,
            });
        }
        Ok(to * self.n + from)
    }

    /// Follows best actions from `from` to `goal` ([`crate::exploit::walk`]),
    /// reading only the goal's row of the file.
    ///
    /// # Errors
    /// As [`crate::exploit::walk`]; [`Error::CorruptTable`] for an invalid
    /// stored value.
    pub fn walk<W: World + ?Sized>(&self, world: &W, from: StateId, goal: StateId) -> Result<Walk> {
        crate::exploit::walk(world, self, from, goal)
    }
}

impl crate::exploit::TableView for MappedTable {
    fn view_row(&self, state: StateId) -> Option<Row> {
        self.row_of(state)
    }
    fn view_distance(&self, from: Row, to: Row) -> Result<f64> {
        self.get_f64(from, to)
    }
    fn view_best(&self, from: Row, to: Row) -> Result<Option<ActionId>> {
        self.best(from, to)
    }
    fn view_len(&self) -> usize {
        self.n
    }
}

fn corrupt(path: &Path, message: String) -> Error {
    Error::CorruptTable {
        path: path.to_path_buf(),
        message,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baseline::all_pairs_bfs;
    use crate::persist::{Method, TableFile, save};
    use crate::table::AnyTable;
    use crate::world;

    #[test]
    fn answers_like_the_loaded_table() {
        let dir = tempfile::tempdir().unwrap();
        for spec in ["paper-graph", "paper-arm:12"] {
            let w = world::load(spec).unwrap();
            let t = all_pairs_bfs::<u16, _>(&*w.world, u128::MAX).unwrap();
            let any: AnyTable = t.clone().into();
            let path = dir.path().join("t.tbl");
            let meta = TableMeta::new(&*w.world, w.source.clone(), Method::Bfs, &any);
            save(&path, &TableFile { meta, table: any }).unwrap();
            for verify in [true, false] {
                let m = MappedTable::open(&path, verify).unwrap();
                assert_eq!(m.is_mapped(), spec != "paper-graph");
                assert_eq!(m.states(), t.states());
                let world = m.world().unwrap();
                for f in 0..t.len() {
                    for g in 0..t.len() {
                        assert_eq!(m.get_f64(f, g).unwrap(), t.get(f, g).to_f64());
                        assert_eq!(m.best(f, g).unwrap(), t.best(f, g));
                    }
                }
                let (a, b) = (t.states()[0], t.states()[t.len() - 1]);
                assert_eq!(
                    m.walk(&*world, a, b).unwrap(),
                    crate::exploit::walk(&*world, &t, a, b).unwrap()
                );
            }
        }
    }

    #[test]
    fn corrupt_values_are_errors_when_the_crc_is_skipped() {
        let dir = tempfile::tempdir().unwrap();
        let w = world::load("paper-arm:12").unwrap();
        let t = all_pairs_bfs::<u16, _>(&*w.world, u128::MAX).unwrap();
        let any: AnyTable = t.into();
        let path = dir.path().join("t.tbl");
        let meta = TableMeta::new(&*w.world, w.source.clone(), Method::Bfs, &any);
        save(&path, &TableFile { meta, table: any }).unwrap();
        let mut bytes = std::fs::read(&path).unwrap();
        let m = MappedTable::open(&path, true).unwrap();
        let (dist_at, best_at) = (m.dist_at, m.best_at);
        drop(m);
        bytes[dist_at..dist_at + 2].copy_from_slice(&[0, 0]);
        bytes[best_at + 1] = 9;
        std::fs::write(&path, &bytes).unwrap();
        let err = MappedTable::open(&path, true).err().unwrap();
        assert!(err.to_string().contains("checksum mismatch"), "{err}");
        let m = MappedTable::open(&path, false).unwrap();
        assert!(
            m.get_f64(0, 0)
                .unwrap_err()
                .to_string()
                .contains("distances are positive")
        );
        assert!(m.best(1, 0).unwrap_err().to_string().contains("best action 9"));
        assert!(m.get_f64(0, m.len()).is_err());
    }
}
