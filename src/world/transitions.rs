//! A model's transitions as flat lists: the successor list
//! `succ[s * A + a] = (next state, cost)` and its reverse, the predecessor
//! index. The baselines search these instead of calling
//! [`World::step`] again and again; the learners build successor lists of
//! their own from what they observed, with [`NO_EDGE`] where they have not.

use std::convert::Infallible;

use super::{ActionId, Model, StateId};

/// Marks an unobserved transition in a successor list.
pub(crate) const NO_EDGE: StateId = StateId::MAX;

/// Every transition of `world`, in state-then-action order:
/// `succ[s * A + a] = (next state, cost)`, each cost converted by
/// `convert(state, action, cost)`. The first conversion that fails stops
/// the listing and is returned.
pub(crate) fn try_successors<C, E, W: Model + ?Sized>(
    world: &W,
    mut convert: impl FnMut(StateId, ActionId, f64) -> Result<C, E>,
) -> Result<Vec<(StateId, C)>, E> {
    let n = world.state_count();
    let a_count = world.action_count();
    let mut succ = Vec::with_capacity(n * a_count);
    for s in 0..n as StateId {
        for a in 0..a_count {
            let step = world.step(s, a);
            succ.push((step.to, convert(s, a, step.cost)?));
        }
    }
    Ok(succ)
}

/// Every transition of `world` with its cost as given: [`try_successors`]
/// without a conversion.
pub(crate) fn successors<W: Model + ?Sized>(world: &W) -> Vec<(StateId, f64)> {
    match try_successors(world, |_, _, cost| Ok::<_, Infallible>(cost)) {
        Ok(succ) => succ,
        Err(never) => match never {},
    }
}

/// The reverse of a successor list, in compressed sparse row form: the
/// transitions into each state, as (source state, cost, action). Stored as
/// one array per field, so that a breadth-first search, which needs no
/// costs, reads 5 bytes a transition.
pub(crate) struct Predecessors<C> {
    /// The transitions into `t` are at `start[t]..start[t + 1]`.
    start: Vec<usize>,
    from: Vec<StateId>,
    action: Vec<u8>,
    cost: Vec<C>,
}

impl<C: Copy> Predecessors<C> {
    /// The predecessors of each of the `n` states of the successor list
    /// `succ` (`a_count` actions per state), skipping [`NO_EDGE`]
    /// transitions. The transitions into a state are in the order of `succ`:
    /// by source state, then action.
    pub(crate) fn new(succ: &[(StateId, C)], n: usize, a_count: usize) -> Self {
        let edges = || succ.iter().enumerate().filter(|(_, e)| e.0 != NO_EDGE);
        let mut start = vec![0usize; n + 1];
        for (_, &(to, _)) in edges() {
            start[to as usize + 1] += 1;
        }
        for i in 0..n {
            start[i + 1] += start[i];
        }
        let mut fill = start.clone();
        let m = start[n];
        let (mut from, mut action) = (vec![0 as StateId; m], vec![0u8; m]);
        // Every slot is written below; the first edge's cost only fills them.
        let mut cost = match edges().next() {
            Some((_, &(_, c))) => vec![c; m],
            None => Vec::new(),
        };
        for (i, &(to, c)) in edges() {
            let k = fill[to as usize];
            from[k] = (i / a_count) as StateId;
            // There are at most MAX_ACTIONS (255) actions, so each fits a byte.
            action[k] = (i % a_count) as u8;
            cost[k] = c;
            fill[to as usize] += 1;
        }
        Predecessors {
            start,
            from,
            action,
            cost,
        }
    }

    /// Bytes the index takes for `n` states and `edges` transitions.
    pub(crate) fn bytes(n: usize, edges: usize) -> u128 {
        let per_edge = (std::mem::size_of::<StateId>() + 1 + std::mem::size_of::<C>()) as u128;
        8 * (n as u128 + 1) + edges as u128 * per_edge
    }

    /// The transitions into state `t`, as (source state, cost, action).
    #[inline]
    pub(crate) fn of(&self, t: usize) -> impl Iterator<Item = (StateId, C, u8)> + '_ {
        let r = self.start[t]..self.start[t + 1];
        let (from, cost, action) = (&self.from[r.clone()], &self.cost[r.clone()], &self.action[r]);
        from.iter().zip(cost).zip(action).map(|((&s, &c), &a)| (s, c, a))
    }

    /// The transitions into state `t` without their costs, as (source
    /// states, actions).
    #[inline]
    pub(crate) fn sources_of(&self, t: usize) -> (&[StateId], &[u8]) {
        let r = self.start[t]..self.start[t + 1];
        (&self.from[r.clone()], &self.action[r])
    }
}
