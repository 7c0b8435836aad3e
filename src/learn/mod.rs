//! Model-free learners: the paper's rule and the rules that make it converge.
//!
//! A [`Learner`] sees only the transitions along its own walk: "I was in `s`,
//! did `a`, it took `c`, and now I am in `s'`". It never asks the world what
//! an action *would* do. Its memory beyond the N×N [`Table`] is O(N): per
//! state, the time since the last visit and the last action taken.
//!
//! The rooms: [`Rule`] (rule.rs) says what an update does; the learner
//! (learner.rs) keeps its memory (memory.rs) and applies the update with
//! the row kernels (kernels.rs); consolidation (consolidate.rs) closes the
//! table over what was observed; [`run_ticked`] (run.rs) is the one step
//! loop; [`explore`] chooses actions. Training runs with stopping rules, curves and checkpoints are
//! [`crate::train`]'s, one level up.

mod consolidate;
pub mod explore;
mod kernels;
mod learner;
mod memory;
mod rule;
mod run;
pub mod watch;

use crate::distance::Distance;
#[cfg(doc)]
use crate::table::Table;

pub use explore::{AgentView, BadExplorerState, Explorer, ExplorerKind};
pub use learner::Learner;
pub(crate) use memory::{Counts, Derived, PairMemory, RowMemory};
pub use rule::Rule;
pub use run::{Progress, TICK, Tick, run, run_ticked, run_while};
pub use watch::{Detections, Noticed, Watcher, WatcherState};

/// Bytes a learner's tables need for `states` states under `rule`: the
/// table ([`crate::table::table_bytes`]), plus the source-major copy of the
/// distances that the backward rules keep.
pub fn learner_bytes<D: Distance>(rule: Rule, states: usize) -> u128 {
    let pairs = (states as u128) * (states as u128);
    crate::table::table_bytes::<D>(states)
        + if rule.backward() {
            pairs * D::BYTES as u128
        } else {
            0
        }
}
