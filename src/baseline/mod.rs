//! Model-based baselines that read the whole world: ground truth for
//! evaluation, the paper's Floyd–Warshall comparison, single shortest paths
//! and the diameter.
//!
//! The two all-pairs solvers ([`all_pairs_bfs`], [`floyd_warshall()`]) return
//! the same [`Table`](crate::Table) type as the learners, with row `i`
//! holding world state `i` and the diagonal holding the shortest cycle.

pub mod bfs;
pub(crate) mod bit_bfs;
pub mod diameter;
pub mod floyd_warshall;
pub mod path;

pub use bfs::{all_pairs_bfs, all_pairs_bfs_bytes, all_pairs_bfs_unless_stopped};
pub use diameter::{Diameter, diameter};
pub use floyd_warshall::{close, floyd_warshall};
pub use path::shortest_path;

use crate::distance::Distance;
use crate::error::{Error, Result};
use crate::world::{Model, StateId, transitions};

/// Every transition of a model, converted to the distance type once:
/// `succ[s * A + a] = (next state, cost)`.
pub(crate) fn successors<D: Distance, W: Model + ?Sized>(world: &W) -> Result<Vec<(StateId, D)>> {
    transitions::try_successors(world, |s, a, cost| {
        D::from_cost(cost).ok_or_else(|| Error::TransitionCostNotStorable {
            cost,
            action: world.action_label(a).into_owned(),
            state: world.state_label(s).into_owned(),
            distance: D::NAME,
        })
    })
}

/// The identity row order `0..n`.
pub(crate) fn all_states(n: usize) -> Vec<StateId> {
    (0..n as StateId).collect()
}
