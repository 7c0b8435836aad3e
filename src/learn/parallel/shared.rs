//! What the agents of a shared-table run share: the goal-major table of
//! packed words and the map from world states to rows, claimed on first
//! discovery.

use std::sync::atomic::{AtomicU32, AtomicU64, AtomicUsize, Ordering};

use super::packed::Packed;
use crate::error::{Error, Result};
use crate::table::{Row, Table};
use crate::world::StateId;

/// A map slot of a state no agent has reached.
pub(super) const UNKNOWN: u32 = u32::MAX;
/// A map slot whose row is being claimed.
pub(super) const CLAIMING: u32 = u32::MAX - 1;

/// What the agents share.
pub(super) struct Shared<D: Packed> {
    /// The state bound: rows and columns allocated.
    pub(super) cap: usize,
    pub(super) actions: usize,
    /// `cells[goal * cap + source]`.
    pub(super) cells: Vec<D::Cell>,
    /// World state -> row (`UNKNOWN`, `CLAIMING`).
    pub(super) row_of: Vec<AtomicU32>,
    /// Row -> world state.
    pub(super) keys: Vec<AtomicU32>,
    /// Rows claimed.
    pub(super) len: AtomicUsize,
    /// Backward rules: per source row, bumped after each improvement of one
    /// of its entries, so that a backup over an edge whose successor row has
    /// not changed since this agent last backed it up can be skipped (the
    /// shared form of `Learner`'s `dirty`/`row_changed` bookkeeping).
    pub(super) version: Vec<AtomicU64>,
}

impl<D: Packed> Shared<D> {
    #[inline]
    pub(super) fn len(&self) -> usize {
        self.len.load(Ordering::Acquire)
    }

    #[inline]
    pub(super) fn cell(&self, from: Row, to: Row) -> &D::Cell {
        &self.cells[to * self.cap + from]
    }

    /// The row of `state`, claiming the next one if no agent has reached it.
    pub(super) fn claim(&self, state: StateId) -> Result<Row> {
        let slot = self.row_of.get(state as usize).ok_or_else(|| {
            Error::SharedTable(format!(
                "the world led to state {state}, but it said it has only {} states",
                self.cap
            ))
        })?;
        let mut spins = 0u32;
        loop {
            match slot.load(Ordering::Acquire) {
                UNKNOWN => {
                    if slot
                        .compare_exchange(UNKNOWN, CLAIMING, Ordering::Acquire, Ordering::Relaxed)
                        .is_ok()
                    {
                        // Distinct states are fewer than `cap`, so the row fits.
                        let row = self.len.fetch_add(1, Ordering::AcqRel);
                        self.keys[row].store(state, Ordering::Relaxed);
                        slot.store(row as u32, Ordering::Release);
                        return Ok(row);
                    }
                }
                CLAIMING => {
                    // Another agent is between its two stores; if it was
                    // preempted there, let it run.
                    spins += 1;
                    if spins < 64 {
                        std::hint::spin_loop();
                    } else {
                        std::thread::yield_now();
                    }
                }
                row => return Ok(row as Row),
            }
        }
    }

    /// A copy as an ordinary table (no agent may be running).
    pub(super) fn to_table(&self, limit: u128) -> Result<Table<D>> {
        let n = self.len();
        let keys: Vec<StateId> = self.keys[..n].iter().map(|k| k.load(Ordering::Relaxed)).collect();
        let mut table = Table::<D>::with_states(self.actions, &keys, limit)?;
        for g in 0..n {
            let (dist, best) = table.goal_row_mut(g);
            for (i, cell) in self.cells[g * self.cap..g * self.cap + n].iter().enumerate() {
                (dist[i], best[i]) = D::read(cell);
            }
        }
        Ok(table)
    }

    /// Overwrites the shared entries with `table`'s (no agent may be running).
    pub(super) fn load_table(&self, table: &Table<D>) {
        let n = table.len();
        for g in 0..n {
            let (dist, best) = table.goal_row(g);
            for (i, cell) in self.cells[g * self.cap..g * self.cap + n].iter().enumerate() {
                D::write(cell, dist[i], best[i]);
            }
        }
    }
}
