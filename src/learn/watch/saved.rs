//! A [`Watcher`]'s memory as a checkpoint keeps it: the last outcome of
//! every (row, action) pair, the outcome changes counted per pair, whether
//! repairs wait for a consolidation, and what it has noticed. Its scratch
//! space is rebuilt on use and not kept.

use super::{Detections, NONE, Watcher};
use crate::world::{ActionId, StateId};

/// What a [`Watcher`] remembers ([`Watcher::state`], [`Watcher::from_state`]).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WatcherState {
    actions: usize,
    /// Last outcome's row of each (row, action), `u32::MAX` if none.
    pub(super) last_to: Vec<u32>,
    /// ...its cost, as the bits of an `f64` (NaN if never seen).
    last_cost: Vec<u64>,
    /// Outcome changes per pair, saturating.
    changes: Vec<u8>,
    pending: bool,
    detections: Detections,
    first_nondeterministic: Option<(StateId, ActionId)>,
    /// The suspect pairs, waiting to be re-tried.
    suspects: Vec<usize>,
}

impl Watcher {
    /// Its memory, for a checkpoint.
    pub fn state(&self) -> WatcherState {
        WatcherState {
            actions: self.actions,
            last_to: self.last_to.clone(),
            last_cost: self.last_cost.iter().map(|c| c.to_bits()).collect(),
            changes: self.changes.clone(),
            pending: self.pending,
            detections: self.detections,
            first_nondeterministic: self.first_nondeterministic,
            suspects: (0..self.suspect.len()).filter(|&i| self.suspect[i]).collect(),
        }
    }

    /// The watcher that [`state`](Self::state) saved, for a learner with
    /// `rows` rows and `actions` actions, checked so that it cannot index
    /// out of bounds.
    ///
    /// # Errors
    /// What does not check out, as a message.
    pub fn from_state(s: WatcherState, rows: usize, actions: usize) -> Result<Watcher, String> {
        if s.actions != actions {
            return Err(format!(
                "the watcher was for {} actions, the world has {actions}",
                s.actions
            ));
        }
        let pairs = s.last_to.len();
        if s.last_cost.len() != pairs || s.changes.len() != pairs {
            return Err(format!(
                "the watcher keeps {pairs} outcomes but {} costs and {} change counts",
                s.last_cost.len(),
                s.changes.len()
            ));
        }
        if pairs > rows * actions || (actions > 0 && !pairs.is_multiple_of(actions)) {
            return Err(format!(
                "the watcher keeps {pairs} outcomes, which is not a whole number of the table's {rows} rows of {actions} actions"
            ));
        }
        if let Some(i) = s.last_to.iter().position(|&t| t != NONE && t as usize >= rows) {
            return Err(format!(
                "the watcher's outcome {i} leads to row {}, beyond the table's {rows} rows",
                s.last_to[i]
            ));
        }
        if let Some(&i) = s.suspects.iter().find(|&&i| i >= pairs) {
            return Err(format!(
                "the watcher's suspect pair {i} is beyond its {pairs} outcomes"
            ));
        }
        let mut w = Watcher::new(actions);
        w.suspect = vec![false; pairs];
        for &i in &s.suspects {
            w.suspects += usize::from(!w.suspect[i]);
            w.suspect[i] = true;
        }
        w.last_to = s.last_to;
        w.last_cost = s.last_cost.into_iter().map(f64::from_bits).collect();
        w.changes = s.changes;
        w.pending = s.pending;
        w.detections = s.detections;
        w.first_nondeterministic = s.first_nondeterministic;
        Ok(w)
    }
}
