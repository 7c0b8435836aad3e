//! What a [`Learner`](super::Learner) remembers beside its table, grouped
//! by shape: per state (row), per (state, action) pair, a few counters, and
//! what it derives from the table to skip work. The first three are the
//! run's state and go into checkpoints, in this order; the derived state is
//! rebuilt from the table on load.

use super::kernels::{BLOCK, max_of, min_of};
use crate::distance::Distance;
use crate::table::{NO_ACTION, Table};

/// Per table row.
#[derive(Clone, Debug)]
pub(crate) struct RowMemory<D> {
    /// Time since each row's last visit in this episode, saturating at
    /// `D::INFINITY` ("never", or too long ago to store). Kept as a counter,
    /// not a timestamp: the update adds the step's cost to every entry in the
    /// same contiguous pass that compares it with the table, and a saturating
    /// counter needs no wide clock and never wraps.
    pub(crate) since: Vec<D>,
    /// Action last taken in each row's state (`NO_ACTION` if none).
    pub(crate) last_action: Vec<u8>,
    /// Bellman bookkeeping. A backup over an edge whose successor row has not
    /// changed since the last backup over that same edge is a no-op and is
    /// skipped; this changes no result, only the cost. `dirty[x]`: source row
    /// `x` improved since its change was last recorded (one byte, so the
    /// paper update's vector loop stays narrow)...
    pub(crate) dirty: Vec<u8>,
    /// Rows marked terminal by [`Learner::mark_terminal`](super::Learner::mark_terminal)
    /// and not left since.
    pub(crate) terminal: Vec<bool>,
    /// ...`row_changed[x]`: the step at which that was last recorded...
    pub(crate) row_changed: Vec<u64>,
}

/// Per (row, action) pair, at `row * actions + action`.
#[derive(Clone, Debug)]
pub(crate) struct PairMemory<D> {
    /// ...and one past the step of the last backup over the pair's edge.
    pub(crate) backed_up: Vec<u64>,
    /// Times each pair has been tried, saturating.
    pub(crate) tried: Vec<u32>,
    /// The cost each pair took when tried (`INFINITY` if untried), for
    /// consolidation.
    pub(crate) action_cost: Vec<D>,
}

/// The learner's counters.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Counts {
    /// Number of transitions observed; every table change is tagged with it.
    pub(crate) steps: u64,
    /// Step at which the table last improved.
    pub(crate) last_improvement: u64,
    /// (row, action) pairs tried at least once.
    pub(crate) pairs_tried: u64,
    /// How many rows are marked terminal.
    pub(crate) terminal_count: usize,
    /// Whether every cost seen so far was 1 (BFS instead of Dijkstra).
    pub(crate) all_unit_costs: bool,
}

impl Default for Counts {
    fn default() -> Self {
        Counts {
            steps: 0,
            last_improvement: 0,
            pairs_tried: 0,
            terminal_count: 0,
            all_unit_costs: true,
        }
    }
}

/// What the learner derives from its table and counters to skip work. It
/// changes no result; it is rebuilt, never saved.
#[derive(Clone, Debug)]
pub(crate) struct Derived<D> {
    /// The smallest of `since` per block of [`BLOCK`] rows. Every counter
    /// advances by the same cost, so a block's smallest does too; knowing it
    /// before the counters advance lets the update ask for the blocks it
    /// will read before it reads any.
    pub(crate) since_min: Vec<D>,
    /// Per goal row and block of [`BLOCK`] sources, an upper bound on the
    /// block's distances (`block_max[goal * block_stride + block]`). The
    /// paper update skips a block whose smallest time-since is at least this
    /// bound: none of its entries can improve. Entries only ever decrease, so
    /// a bound stays valid until it is tightened, when its block improves.
    /// Only full blocks' bounds are used: a block still gaining sources would
    /// need its bound raised in every goal row at each discovery.
    pub(crate) block_max: Vec<D>,
    /// Blocks per goal row of `block_max`.
    pub(crate) block_stride: usize,
    /// Backward rules only: the table's distances again, source-major
    /// (`mirror[from * mirror_stride + goal]`), kept equal to the table entry
    /// for entry. In the goal-major table the backup over an edge is a
    /// strided column, a cache line per goal; here it is two contiguous rows
    /// that vectorise like the paper's update. It costs `D::BYTES` more per
    /// pair, and every improvement is written twice — rare once the table
    /// settles.
    pub(crate) mirror: Vec<D>,
    /// Row stride of `mirror`: the table's stride when it was last rebuilt.
    pub(crate) mirror_stride: usize,
    /// The table's stride when `block_max` and `mirror` were last rebuilt.
    pub(crate) stride: usize,
    /// The table is the exact solution of a fixed world: it was consolidated
    /// when every action of every known state had been tried (none marked
    /// terminal). Each transition's cost then bounds its one-step entry, so
    /// the closure is over every transition there is. Not restored from a
    /// checkpoint (a check then verifies instead).
    pub(crate) closed: bool,
    /// One bit per row: the row has actions not yet tried and is not marked
    /// terminal. The frontier explorer looks for the nearest such row each
    /// time its target is reached; reading 64 rows a word, instead of every
    /// row's tried counts, keeps that search off the walk's critical path.
    pub(crate) untried: UntriedRows,
}

/// The rows with actions left to try, as a bitset (see [`Derived::untried`]).
#[derive(Clone, Debug, Default)]
pub(crate) struct UntriedRows {
    words: Vec<u64>,
}

impl UntriedRows {
    /// Recomputed from the tried counts and terminal flags of every row.
    pub(crate) fn rebuild(&mut self, tried: &[u32], terminal: &[bool], actions: usize) {
        self.words.clear();
        self.words.resize(terminal.len().div_ceil(64), 0);
        for (row, &t) in terminal.iter().enumerate() {
            let untried = actions > 0 && tried[row * actions..(row + 1) * actions].contains(&0);
            self.set(row, untried && !t);
        }
    }

    /// Records whether `row` has actions left to try, growing the set as
    /// rows are added.
    pub(crate) fn set(&mut self, row: usize, untried: bool) {
        let (w, bit) = (row / 64, 1u64 << (row % 64));
        if w >= self.words.len() {
            self.words.resize(w + 1, 0);
        }
        if untried {
            self.words[w] |= bit;
        } else {
            self.words[w] &= !bit;
        }
    }

    /// Whether `row` has actions left to try.
    pub(crate) fn contains(&self, row: usize) -> bool {
        self.words.get(row / 64).is_some_and(|w| w >> (row % 64) & 1 == 1)
    }

    /// Calls `f` with the rows of each word of the set that has any, in
    /// increasing order (a word's rows as an iterator that can be cloned).
    pub(crate) fn for_each_word(&self, mut f: impl FnMut(RowBits)) {
        for (w, &word) in self.words.iter().enumerate() {
            if word != 0 {
                f(RowBits {
                    base: w * 64,
                    bits: word,
                });
            }
        }
    }

    /// The rows with actions left to try, in increasing order.
    pub(crate) fn iter(&self) -> impl Iterator<Item = usize> + '_ {
        (self.words.iter().enumerate()).flat_map(|(w, &bits)| RowBits { base: w * 64, bits })
    }
}

/// The rows of one word of [`UntriedRows`], in increasing order.
#[derive(Clone, Copy)]
pub(crate) struct RowBits {
    base: usize,
    bits: u64,
}

impl Iterator for RowBits {
    type Item = usize;
    #[inline]
    fn next(&mut self) -> Option<usize> {
        (self.bits != 0).then(|| {
            let b = self.bits.trailing_zeros() as usize;
            self.bits &= self.bits - 1;
            self.base + b
        })
    }
}

// Empty, whatever `D` is (a derived `Default` would ask `D: Default`).
impl<D> Default for RowMemory<D> {
    fn default() -> Self {
        RowMemory {
            since: Vec::new(),
            last_action: Vec::new(),
            dirty: Vec::new(),
            terminal: Vec::new(),
            row_changed: Vec::new(),
        }
    }
}

impl<D> Default for PairMemory<D> {
    fn default() -> Self {
        PairMemory {
            backed_up: Vec::new(),
            tried: Vec::new(),
            action_cost: Vec::new(),
        }
    }
}

impl<D> Default for Derived<D> {
    fn default() -> Self {
        Derived {
            since_min: Vec::new(),
            block_max: Vec::new(),
            block_stride: 0,
            closed: false,
            mirror: Vec::new(),
            mirror_stride: 0,
            stride: 0,
            untried: UntriedRows::default(),
        }
    }
}

impl<D: Distance> RowMemory<D> {
    /// Room for one more row, with nothing remembered yet.
    pub(crate) fn push(&mut self) {
        self.since.push(D::INFINITY);
        self.last_action.push(NO_ACTION);
        self.row_changed.push(0);
        self.dirty.push(0);
        self.terminal.push(false);
    }

    /// Appends the checkpoint form: time-since, last actions, dirty flags,
    /// terminal flags, then `row_changed`, all little-endian.
    pub(crate) fn write_le(&self, out: &mut Vec<u8>) {
        D::write_le_all(&self.since, out);
        out.extend_from_slice(&self.last_action);
        out.extend_from_slice(&self.dirty);
        out.extend(self.terminal.iter().map(|&t| u8::from(t)));
        for &x in &self.row_changed {
            out.extend_from_slice(&x.to_le_bytes());
        }
    }

    /// Bytes of [`write_le`](Self::write_le) for `n` rows.
    pub(crate) fn encoded_len(n: usize) -> Option<usize> {
        n.checked_mul(D::BYTES + 3 + 8)
    }

    /// Reads what [`write_le`](Self::write_le) wrote for `n` rows from the
    /// front of `bytes`, which holds at least
    /// [`encoded_len`](Self::encoded_len) bytes.
    ///
    /// # Errors
    /// A message naming a terminal flag that is neither 0 nor 1.
    pub(crate) fn read_le(bytes: &mut &[u8], n: usize) -> Result<Self, String> {
        let since = take(bytes, n, D::BYTES)
            .chunks_exact(D::BYTES)
            .map(D::read_le)
            .collect();
        let last_action = take(bytes, n, 1).to_vec();
        let dirty = take(bytes, n, 1).to_vec();
        let terminal_bytes = take(bytes, n, 1);
        if let Some(i) = terminal_bytes.iter().position(|&t| t > 1) {
            return Err(format!(
                "row {i}'s terminal flag is {}, not 0 or 1",
                terminal_bytes[i]
            ));
        }
        let terminal = terminal_bytes.iter().map(|&t| t == 1).collect();
        let row_changed = u64s(take(bytes, n, 8)).collect();
        Ok(RowMemory {
            since,
            last_action,
            dirty,
            terminal,
            row_changed,
        })
    }
}

impl<D: Distance> PairMemory<D> {
    /// Room for one more row's `actions` pairs, none tried.
    pub(crate) fn push_row(&mut self, actions: usize) {
        self.backed_up.extend(std::iter::repeat_n(0, actions));
        self.tried.extend(std::iter::repeat_n(0, actions));
        self.action_cost.extend(std::iter::repeat_n(D::INFINITY, actions));
    }

    /// Appends the checkpoint form: `backed_up`, try counts, then costs,
    /// all little-endian.
    pub(crate) fn write_le(&self, out: &mut Vec<u8>) {
        for &x in &self.backed_up {
            out.extend_from_slice(&x.to_le_bytes());
        }
        for &x in &self.tried {
            out.extend_from_slice(&x.to_le_bytes());
        }
        D::write_le_all(&self.action_cost, out);
    }

    /// Bytes of [`write_le`](Self::write_le) for `pairs` pairs.
    pub(crate) fn encoded_len(pairs: usize) -> Option<usize> {
        pairs.checked_mul(8 + 4 + D::BYTES)
    }

    /// Reads what [`write_le`](Self::write_le) wrote for `pairs` pairs from
    /// the front of `bytes`, which holds at least
    /// [`encoded_len`](Self::encoded_len) bytes.
    pub(crate) fn read_le(bytes: &mut &[u8], pairs: usize) -> Self {
        let backed_up = u64s(take(bytes, pairs, 8)).collect();
        let tried = take(bytes, pairs, 4)
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes(c.try_into().expect("4 bytes")))
            .collect();
        let action_cost = take(bytes, pairs, D::BYTES)
            .chunks_exact(D::BYTES)
            .map(D::read_le)
            .collect();
        PairMemory {
            backed_up,
            tried,
            action_cost,
        }
    }
}

impl<D: Distance> Derived<D> {
    /// Rebuilds everything from the table and the time-since counters, at
    /// the table's current stride; the mirror only if `mirrored` (the
    /// backward rules).
    pub(crate) fn rebuild(&mut self, table: &Table<D>, since: &[D], mirrored: bool) {
        let stride = table.stride();
        let n = table.len();
        let blocks = stride.div_ceil(BLOCK);
        let mut block_max = Vec::new();
        block_max.resize(stride * blocks, D::INFINITY);
        let (dist, _, _) = table.storage();
        for g in 0..n {
            let row = &dist[g * stride..g * stride + n];
            for (b, chunk) in row.chunks(BLOCK).enumerate() {
                block_max[g * blocks + b] = max_of(chunk);
            }
        }
        self.block_max = block_max;
        self.block_stride = blocks;
        self.stride = stride;
        self.since_min = since.chunks(BLOCK).map(min_of).collect();
        if mirrored {
            self.rebuild_mirror(table);
        }
    }

    /// Rebuilds the backward rules' source-major copy of the distances from
    /// the table, at the table's current stride.
    fn rebuild_mirror(&mut self, table: &Table<D>) {
        let stride = table.stride();
        let n = table.len();
        let (dist, _, _) = table.storage();
        // At the same stride the old copy is written over in place: the
        // model rule rebuilds it at every refresh, and fresh memory costs
        // the system a page zeroed for every 4 KiB. Entries beyond the `n`
        // states are never written, so they are still `INFINITY` (states
        // are only ever added).
        let mut mirror = std::mem::take(&mut self.mirror);
        if self.mirror_stride != stride || mirror.len() != stride * stride {
            drop(mirror); // the old copy goes before the new one is made
            mirror = crate::table::filled_large(stride * stride, D::INFINITY, true);
        }
        // Each thread writes the mirror rows of a run of sources.
        let threads = crate::threads::for_goals(n);
        let per = n.div_ceil(threads).max(1);
        // (An empty table has stride 0, and no rows to write.)
        let sources = mirror[..n * stride].chunks_mut((per * stride).max(1));
        if threads < 2 {
            sources.for_each(|rows| transpose_into(rows, 0, dist, stride, n));
        } else {
            std::thread::scope(|scope| {
                for (k, rows) in sources.enumerate() {
                    scope.spawn(move || transpose_into(rows, k * per, dist, stride, n));
                }
            });
        }
        self.mirror = mirror;
        self.mirror_stride = stride;
    }
}

/// Writes `rows`, the mirror rows of the sources from `first` on, from the
/// goal-major distances `dist` of `n` states at `stride`.
fn transpose_into<D: Distance>(rows: &mut [D], first: usize, dist: &[D], stride: usize, n: usize) {
    let sources = first..first + rows.len() / stride;
    // In tiles, so that both the reads and the writes stay in cache.
    const TILE: usize = 64;
    for g0 in (0..n).step_by(TILE) {
        for s0 in sources.clone().step_by(TILE) {
            for g in g0..(g0 + TILE).min(n) {
                for s in s0..(s0 + TILE).min(sources.end) {
                    rows[(s - first) * stride + g] = dist[g * stride + s];
                }
            }
        }
    }
}

/// Reads `n` values of `width` bytes each from the front of `bytes`.
fn take<'a>(bytes: &mut &'a [u8], n: usize, width: usize) -> &'a [u8] {
    let (head, rest) = bytes.split_at(n * width);
    *bytes = rest;
    head
}

fn u64s(b: &[u8]) -> impl Iterator<Item = u64> + '_ {
    b.chunks_exact(8)
        .map(|c| u64::from_le_bytes(c.try_into().expect("8 bytes")))
}
