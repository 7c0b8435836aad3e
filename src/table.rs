//! The all-pairs table: shortest time and best action for every (state, goal).
//!
//! Storage is *goal-major*: the distances from every known state to one goal
//! are contiguous. The paper's update on arrival at a state touches exactly one
//! such row, so it runs as a straight loop over contiguous memory.

use crate::distance::Distance;
use crate::error::{Error, Result};
use crate::ids::{ActionId, StateId};

/// Stored in the best-action table where no action is known.
pub const NO_ACTION: u8 = u8::MAX;

/// Row index of a state inside a [`Table`] (discovery order for learners).
pub type Row = usize;

/// Shortest known times and best actions between every pair of known states.
///
/// The diagonal `distance(s, s)` is the shortest *cycle* through `s`, as in
/// the paper's Table 3, not zero.
#[derive(Clone, Debug)]
pub struct Table<D> {
    action_count: usize,
    /// World state of each row.
    keys: Vec<StateId>,
    /// World state id -> row, `u32::MAX` where unknown.
    rows: Vec<u32>,
    /// Allocated rows/columns; `dist.len() == capacity * capacity`.
    capacity: usize,
    /// `dist[goal * capacity + source]`
    dist: Vec<D>,
    /// `best[goal * capacity + source]`
    best: Vec<u8>,
    /// Back the storage with huge pages when it grows ([`filled_large`]).
    huge_pages: bool,
}

const UNKNOWN_ROW: u32 = u32::MAX;

/// Equal when both hold the same states in the same row order with the same
/// entries. Spare capacity is not compared: it depends only on how the table
/// grew (a learner that reserved room vs one that did not, a table read
/// from a file).
impl<D: Distance> PartialEq for Table<D> {
    fn eq(&self, other: &Self) -> bool {
        self.action_count == other.action_count
            && self.keys == other.keys
            && (0..self.len()).all(|g| self.goal_row(g) == other.goal_row(g))
    }
}

impl<D: Distance> Table<D> {
    /// An empty table for a world with `action_count` actions.
    pub fn new(action_count: usize) -> Self {
        Table {
            action_count,
            keys: Vec::new(),
            rows: Vec::new(),
            capacity: 0,
            dist: Vec::new(),
            best: Vec::new(),
            huge_pages: false,
        }
    }

    /// A table holding `states` in this row order, every entry unknown.
    ///
    /// # Errors
    /// [`Error::TooLarge`] when the table would need more than `limit` bytes;
    /// [`Error::OutOfMemory`] when the system refuses the memory.
    pub fn with_states(action_count: usize, states: &[StateId], limit: u128) -> Result<Self> {
        check_size::<D>(states.len(), limit)?;
        let mut t = Self::new(action_count);
        t.try_reserve(states.len())?;
        if let Some(&max) = states.iter().max() {
            t.rows
                .try_reserve_exact(max as usize + 1)
                .map_err(|_| out_of_memory("a table's row index", 4 * (u128::from(max) + 1)))?;
        }
        for &s in states {
            t.insert(s);
        }
        Ok(t)
    }

    /// Number of known states.
    #[inline]
    pub fn len(&self) -> usize {
        self.keys.len()
    }

    /// Whether no state is known yet.
    pub fn is_empty(&self) -> bool {
        self.keys.is_empty()
    }

    /// Number of actions of the world.
    pub fn action_count(&self) -> usize {
        self.action_count
    }

    /// World states in row order.
    pub fn states(&self) -> &[StateId] {
        &self.keys
    }

    /// The world state of a row.
    pub fn state(&self, row: Row) -> StateId {
        self.keys[row]
    }

    /// The row of a world state, if it is known.
    #[inline]
    pub fn row_of(&self, state: StateId) -> Option<Row> {
        match self.rows.get(state as usize) {
            Some(&r) if r != UNKNOWN_ROW => Some(r as Row),
            _ => None,
        }
    }

    /// Shortest known time from `from` to `to` (by row); `D::INFINITY` if none.
    #[inline]
    pub fn get(&self, from: Row, to: Row) -> D {
        self.dist[to * self.capacity + from]
    }

    /// Best known first action from `from` toward `to` (by row).
    #[inline]
    pub fn best(&self, from: Row, to: Row) -> Option<ActionId> {
        match self.best[to * self.capacity + from] {
            NO_ACTION => None,
            a => Some(a as ActionId),
        }
    }

    /// Sets one entry (by row).
    ///
    /// # Panics
    /// If `action` is not below [`NO_ACTION`].
    #[inline]
    pub fn set(&mut self, from: Row, to: Row, distance: D, action: Option<ActionId>) {
        let i = to * self.capacity + from;
        self.dist[i] = distance;
        self.best[i] = match action {
            Some(a) => u8::try_from(a)
                .ok()
                .filter(|&a| a != NO_ACTION)
                .expect("action fits in a byte"),
            None => NO_ACTION,
        };
    }

    /// Shortest known time between two world states; `None` if either state
    /// is not in the table, `Some(D::INFINITY)` if no path is known.
    pub fn distance(&self, from: StateId, to: StateId) -> Option<D> {
        Some(self.get(self.row_of(from)?, self.row_of(to)?))
    }

    /// Best known action between two world states.
    pub fn best_action(&self, from: StateId, to: StateId) -> Option<ActionId> {
        self.best(self.row_of(from)?, self.row_of(to)?)
    }

    /// Distances from every row to `goal`, and the matching best actions.
    #[inline]
    pub fn goal_row(&self, goal: Row) -> (&[D], &[u8]) {
        let start = goal * self.capacity;
        let n = self.len();
        (&self.dist[start..start + n], &self.best[start..start + n])
    }

    /// Mutable [`goal_row`](Self::goal_row).
    #[inline]
    pub fn goal_row_mut(&mut self, goal: Row) -> (&mut [D], &mut [u8]) {
        let start = goal * self.capacity;
        let n = self.len();
        (&mut self.dist[start..start + n], &mut self.best[start..start + n])
    }

    /// Goal row `goal` mutably and goal row `via` shared (both of the
    /// table's length). If `via == goal`, the shared rows are empty.
    #[inline]
    pub(crate) fn goal_rows_mut(&mut self, goal: Row, via: Row) -> (&mut [D], &mut [u8], &[D], &[u8]) {
        let n = self.len();
        let c = self.capacity;
        let (d, vd) = split_rows(&mut self.dist, goal * c, via * c, n);
        let (b, vb) = split_rows(&mut self.best, goal * c, via * c, n);
        (d, b, vd, vb)
    }

    /// The storage itself, for zero-copy views (the Python bindings hand it
    /// to numpy): distances and best actions, goal-major, with `stride`
    /// entries from one goal row to the next, so that the entry from row
    /// `from` to row `to` is at `to * stride + from`. Only the first
    /// [`len`](Self::len) entries of the first `len` goal rows are entries of
    /// the table; the rest is spare capacity.
    pub fn storage(&self) -> (&[D], &[u8], usize) {
        (&self.dist, &self.best, self.capacity)
    }

    /// Column stride between goal rows (for strided, per-source access).
    #[inline]
    pub(crate) fn stride(&self) -> usize {
        self.capacity
    }

    /// Raw storage for strided per-source loops.
    #[inline]
    pub(crate) fn raw_mut(&mut self) -> (&mut [D], &mut [u8]) {
        (&mut self.dist, &mut self.best)
    }

    /// Makes room for `total` states without reallocating.
    pub fn reserve(&mut self, total: usize) {
        if total > self.capacity {
            self.regrow(total);
        }
    }

    /// Adds a world state as a new row (every entry unknown) and returns its
    /// row; returns the existing row if the state is already known.
    pub fn insert(&mut self, state: StateId) -> Row {
        if let Some(r) = self.row_of(state) {
            return r;
        }
        let row = self.keys.len();
        if row == self.capacity {
            self.regrow(self.grown_capacity());
        }
        self.keys.push(state);
        let idx = state as usize;
        if idx >= self.rows.len() {
            self.rows.resize(idx + 1, UNKNOWN_ROW);
        }
        self.rows[idx] = row as u32;
        row
    }

    /// The capacity [`insert`](Self::insert) grows a full table to: by half,
    /// amortised O(1) inserts without quadrupling memory.
    fn grown_capacity(&self) -> usize {
        (self.capacity + self.capacity / 2).max(8)
    }

    /// What [`insert`](Self::insert)ing the new `state` would allocate: the
    /// capacity the table grows to (`None` if it has room) and the length
    /// of the row index by state id (`None` if it is long enough).
    pub(crate) fn growth_for(&self, state: StateId) -> (Option<usize>, Option<usize>) {
        let capacity = (self.keys.len() == self.capacity).then(|| self.grown_capacity());
        let index = (state as usize >= self.rows.len()).then(|| state as usize + 1);
        (capacity, index)
    }

    /// Allocates what [`insert`](Self::insert)ing the new `state` would
    /// ([`growth_for`](Self::growth_for)), failing cleanly when the system
    /// refuses the memory instead of aborting.
    ///
    /// # Errors
    /// [`Error::OutOfMemory`] naming the bytes; the table's entries are
    /// unchanged.
    pub(crate) fn try_make_room_for(&mut self, state: StateId) -> Result<()> {
        let (capacity, index) = self.growth_for(state);
        if let Some(len) = index {
            self.rows
                .try_reserve(len - self.rows.len())
                .map_err(|_| out_of_memory("a table's row index", 4 * len as u128))?;
        }
        if let Some(capacity) = capacity {
            self.try_reserve(capacity)?;
        }
        Ok(())
    }

    /// [`reserve`](Self::reserve), failing cleanly when the system refuses
    /// the memory instead of aborting.
    ///
    /// # Errors
    /// [`Error::OutOfMemory`] naming the bytes; the table is unchanged.
    pub fn try_reserve(&mut self, total: usize) -> Result<()> {
        if total > self.capacity {
            let cells = total.checked_mul(total);
            let bytes = table_bytes::<D>(total);
            let too_much = || out_of_memory("a table's distances and best actions", bytes);
            let cells = cells.ok_or_else(too_much)?;
            let dist = try_filled_large(cells, D::INFINITY, self.huge_pages).ok_or_else(too_much)?;
            let best = try_filled_large(cells, NO_ACTION, self.huge_pages).ok_or_else(too_much)?;
            self.move_into(dist, best, total);
        }
        Ok(())
    }

    /// Storage allocated from now on is backed by huge pages where the
    /// system offers them (see [`filled_large`]): for the learners whose
    /// walk writes the table at a stride.
    pub(crate) fn use_huge_pages(&mut self, yes: bool) {
        self.huge_pages = yes;
    }

    fn regrow(&mut self, capacity: usize) {
        let dist = filled_large(capacity * capacity, D::INFINITY, self.huge_pages);
        let best = filled_large(capacity * capacity, NO_ACTION, self.huge_pages);
        self.move_into(dist, best, capacity);
    }

    /// Copies the entries into new storage of `capacity` rows and columns.
    fn move_into(&mut self, mut dist: Vec<D>, mut best: Vec<u8>, capacity: usize) {
        let n = self.len();
        for g in 0..n {
            let old = g * self.capacity;
            let new = g * capacity;
            dist[new..new + n].copy_from_slice(&self.dist[old..old + n]);
            best[new..new + n].copy_from_slice(&self.best[old..old + n]);
        }
        self.dist = dist;
        self.best = best;
        self.capacity = capacity;
    }

    /// Iterates `(from_row, to_row, distance, best)` over every pair with a
    /// known distance, source-major.
    pub fn known_pairs(&self) -> impl Iterator<Item = (Row, Row, D, Option<ActionId>)> + '_ {
        let n = self.len();
        (0..n).flat_map(move |f| {
            (0..n).filter_map(move |t| {
                let d = self.get(f, t);
                d.is_finite().then(|| (f, t, d, self.best(f, t)))
            })
        })
    }

    /// Bytes of memory the distance and action storage use.
    pub fn memory_bytes(&self) -> usize {
        self.dist.len() * D::BYTES + self.best.len()
    }
}

/// `data[m..m + n]` mutably and `data[v..v + n]` shared; the shared slice is
/// empty if `v == m`. The ranges must not otherwise overlap.
pub(crate) fn split_rows<T>(data: &mut [T], m: usize, v: usize, n: usize) -> (&mut [T], &[T]) {
    if v == m {
        (&mut data[m..m + n], &[])
    } else if v < m {
        let (lo, hi) = data.split_at_mut(m);
        (&mut hi[..n], &lo[v..v + n])
    } else {
        let (lo, hi) = data.split_at_mut(v);
        (&mut lo[m..m + n], &hi[..n])
    }
}

/// `vec![value; len]` for the table's large arrays, over the cores, and
/// with `huge`, backed by huge pages where the system offers them.
///
/// Huge pages are for the backward rules' walk, which writes the table and
/// its mirror at a stride: with 4 KiB pages nearly every such write also
/// misses the TLB (on paper-arm:128, `--rule bellman` walks about 1.4x
/// slower without them). Everything else reads and writes rows, and there
/// the first touch decides: on a VM whose free memory goes back to the host
/// (free page reporting), fresh huge pages fill at about 0.25 GB/s and
/// fresh 4 KiB pages at about 1.3 GB/s, and only the latter go faster on two
/// cores (docs/benchmarks.md, 2026-12-20).
pub(crate) fn filled_large<T: Copy + Send>(len: usize, value: T, huge: bool) -> Vec<T> {
    let mut v = Vec::with_capacity(len);
    if huge {
        advise_huge_pages(v.spare_capacity_mut());
    }
    fill_split(&mut v, len, value);
    v
}

/// [`filled_large`], or `None` when the system refuses the memory (no abort).
pub(crate) fn try_filled_large<T: Copy + Send>(len: usize, value: T, huge: bool) -> Option<Vec<T>> {
    let mut v = Vec::new();
    v.try_reserve_exact(len).ok()?;
    if huge {
        advise_huge_pages(v.spare_capacity_mut());
    }
    fill_split(&mut v, len, value);
    Some(v)
}

/// Arrays at least this large are filled by every core ([`crate::threads`]).
const SPLIT_FILL_BYTES: usize = 64 << 20;

/// Fills the empty `v`, which has room for `len`, with `len` copies of
/// `value`. Large arrays are filled in parallel: the first write to each
/// page is what makes the system zero it, and for a table of gigabytes that
/// zeroing takes about as long as a search of the whole world.
fn fill_split<T: Copy + Send>(v: &mut Vec<T>, len: usize, value: T) {
    debug_assert!(v.is_empty() && v.capacity() >= len);
    let threads = crate::threads::max_threads();
    if threads < 2 || len * std::mem::size_of::<T>() < SPLIT_FILL_BYTES {
        v.resize(len, value);
        return;
    }
    let per = len.div_ceil(threads);
    std::thread::scope(|scope| {
        for part in v.spare_capacity_mut()[..len].chunks_mut(per) {
            scope.spawn(move || {
                for x in part {
                    x.write(value);
                }
            });
        }
    });
    // SAFETY: the scope above joined every thread, and together they wrote
    // each of the first `len` elements, which lie within the capacity.
    unsafe { v.set_len(len) };
}

/// The error for memory the system refused.
pub(crate) fn out_of_memory(what: &'static str, bytes: u128) -> Error {
    Error::OutOfMemory { what, bytes }
}

/// Asks the kernel to back `memory` with transparent huge pages. Must come
/// before the memory is first touched; only a hint, silently ignored where
/// unsupported.
fn advise_huge_pages<T>(memory: &mut [std::mem::MaybeUninit<T>]) {
    #[cfg(target_os = "linux")]
    {
        const HUGE: usize = 2 << 20;
        let start = memory.as_mut_ptr() as usize;
        let end = start + std::mem::size_of_val(memory);
        // Only whole huge pages inside the allocation.
        let (first, last) = (start.div_ceil(HUGE) * HUGE, end / HUGE * HUGE);
        if first < last {
            // SAFETY: the range lies within `memory`, which this process
            // owns; MADV_HUGEPAGE changes no contents and cannot fail in a
            // way that matters (the result is a hint's).
            unsafe {
                libc::madvise(first as *mut libc::c_void, last - first, libc::MADV_HUGEPAGE);
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = memory;
}

/// `if pick { new } else { old }` as mask arithmetic, which vectorises to a
/// blend; written as a select, LLVM emits per-lane conditional stores.
#[inline(always)]
pub(crate) fn blend(pick: bool, new: u8, old: u8) -> u8 {
    let mask = (pick as u8).wrapping_neg();
    (new & mask) | (old & !mask)
}

/// Bytes a table for `states` states needs.
pub fn table_bytes<D: Distance>(states: usize) -> u128 {
    (states as u128) * (states as u128) * (D::BYTES as u128 + 1)
}

/// Checks that a table for `states` states fits in `limit` bytes.
///
/// # Errors
/// [`Error::TooLarge`] giving the bytes needed.
pub fn check_size<D: Distance>(states: usize, limit: u128) -> Result<()> {
    let bytes = table_bytes::<D>(states);
    if bytes > limit {
        return Err(Error::TooLarge { states, bytes, limit });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grows_without_losing_entries() {
        let mut t: Table<u16> = Table::new(2);
        for s in 0..20u32 {
            t.insert(s * 3);
        }
        t.set(1, 2, 7, Some(1));
        t.set(19, 0, 3, Some(0));
        for s in 100..200u32 {
            t.insert(s);
        }
        assert_eq!(t.len(), 120);
        assert_eq!(t.get(1, 2), 7);
        assert_eq!(t.best(1, 2), Some(1));
        assert_eq!(t.get(19, 0), 3);
        assert_eq!(t.distance(57, 0), Some(3));
        assert_eq!(t.get(2, 1), u16::INFINITY);
        assert_eq!(t.best(2, 1), None);
        assert_eq!(t.row_of(4), None);
        assert_eq!(t.insert(57), 19);
    }

    #[test]
    fn memory_the_system_refuses_is_an_error() {
        let mut t: Table<u16> = Table::new(2);
        t.insert(4);
        for states in [1 << 31, 1 << 40] {
            let e = t.try_reserve(states).unwrap_err();
            assert!(matches!(e, Error::OutOfMemory { .. }), "{e}");
        }
        assert_eq!((t.len(), t.row_of(4)), (1, Some(0)));
        t.try_reserve(100).unwrap();
        assert_eq!((t.stride(), t.row_of(4)), (100, Some(0)));
    }

    #[test]
    fn refuses_tables_over_the_limit() {
        let err = Table::<u16>::with_states(2, &[0, 1, 2], 26).unwrap_err();
        assert_eq!(
            err.to_string(),
            "a table for 3 states needs 27 bytes, more than the limit of 26 bytes"
        );
    }
}

crate::by_distance_enum! {
    /// A table of any distance type, for code that picks the type at run time
    /// (the CLI and table files).
    ///
    /// Not `#[non_exhaustive]`: [`with_table!`](crate::with_table) must match every variant from
    /// other crates too, and adding a variant breaks its users either way.
    #[derive(Clone, Debug, PartialEq)]
    pub enum AnyTable = Table;
}

/// Runs `$body` with `$t` bound to the concrete [`Table`] inside an
/// [`AnyTable`] (by value, reference or mutable reference, as `$any` is).
///
/// # Examples
/// ```
/// use asad::{table::AnyTable, with_table, Table};
/// let any: AnyTable = Table::<u32>::new(2).into();
/// assert_eq!(with_table!(&any, t => t.action_count()), 2);
/// ```
#[macro_export]
macro_rules! with_table {
    ($any:expr, $t:ident => $body:expr) => {
        $crate::with_any!($crate::table::AnyTable, $any, $t => $body)
    };
}

impl AnyTable {
    /// Number of known states.
    pub fn len(&self) -> usize {
        with_table!(self, t => t.len())
    }

    /// Whether no state is known.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// World states in row order.
    pub fn states(&self) -> &[StateId] {
        with_table!(self, t => t.states())
    }

    /// Distance between rows as `f64` (`INFINITY` if unknown).
    pub fn get_f64(&self, from: Row, to: Row) -> f64 {
        with_table!(self, t => t.get(from, to).to_f64())
    }

    /// Best action between rows.
    pub fn best(&self, from: Row, to: Row) -> Option<ActionId> {
        with_table!(self, t => t.best(from, to))
    }

    /// Row of a world state.
    pub fn row_of(&self, state: StateId) -> Option<Row> {
        with_table!(self, t => t.row_of(state))
    }
}
