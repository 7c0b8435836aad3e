//! Facts about a world's model: strongly connected components and the
//! distance type a table for it should use. (The diameter, an all-pairs
//! search, is [`crate::baseline::diameter()`].)
//!
//! These read the whole model ([`Model`]); learners never call them.

use super::{CostKind, Model, StateId, World};
use crate::distance::DistanceKind;

/// The strongly connected components of a world's transition graph.
///
/// A walk that leaves a component never comes back to it, so only in a
/// strongly connected world can one walk learn every pair.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Components {
    /// Component of each state, `component[s]`. Components are numbered in
    /// reverse topological order: an edge between two components goes from
    /// a higher number to a lower one.
    pub component: Vec<u32>,
    /// Number of states in each component.
    pub sizes: Vec<usize>,
}

impl Components {
    /// Number of components.
    pub fn count(&self) -> usize {
        self.sizes.len()
    }

    /// Whether every state can reach every other.
    pub fn is_strongly_connected(&self) -> bool {
        self.sizes.len() <= 1
    }
}

const UNVISITED: u32 = u32::MAX;

/// Strongly connected components by Tarjan's algorithm, iteratively (an
/// explicit stack instead of recursion, so that long chains of states cannot
/// overflow the call stack).
///
/// # Complexity
/// O(N·A) time and O(N) memory for N states and A actions.
///
/// # Examples
/// ```
/// let w = asad::world::load("paper-graph").unwrap().world;
/// let c = asad::world::analysis::strongly_connected_components(&*w);
/// assert!(c.is_strongly_connected());
/// ```
pub fn strongly_connected_components<W: Model + ?Sized>(world: &W) -> Components {
    let n = world.state_count();
    let a_count = world.action_count();
    let mut t = Tarjan {
        index: vec![UNVISITED; n],
        low: vec![0; n],
        on_stack: vec![false; n],
        stack: Vec::new(),
        calls: Vec::new(),
        counter: 0,
    };
    let mut component = vec![UNVISITED; n];
    let mut sizes = Vec::new();
    for root in 0..n as StateId {
        if t.index[root as usize] != UNVISITED {
            continue;
        }
        t.visit(root);
        while let Some(&mut (v, ref mut next)) = t.calls.last_mut() {
            if *next < a_count {
                let w = world.step(v, *next).to as usize;
                *next += 1;
                if t.index[w] == UNVISITED {
                    t.visit(w as StateId);
                } else if t.on_stack[w] {
                    t.low[v as usize] = t.low[v as usize].min(t.index[w]);
                }
                continue;
            }
            t.calls.pop();
            if let Some(&(u, _)) = t.calls.last() {
                t.low[u as usize] = t.low[u as usize].min(t.low[v as usize]);
            }
            if t.low[v as usize] == t.index[v as usize] {
                let id = sizes.len() as u32;
                let mut size = 0;
                loop {
                    let w = t.stack.pop().expect("v is on the stack");
                    t.on_stack[w as usize] = false;
                    component[w as usize] = id;
                    size += 1;
                    if w == v {
                        break;
                    }
                }
                sizes.push(size);
            }
        }
    }
    Components { component, sizes }
}

/// Tarjan's bookkeeping; `calls` replaces the recursion: (state, next action to try).
struct Tarjan {
    index: Vec<u32>,
    low: Vec<u32>,
    on_stack: Vec<bool>,
    stack: Vec<StateId>,
    calls: Vec<(StateId, usize)>,
    counter: u32,
}

impl Tarjan {
    fn visit(&mut self, v: StateId) {
        self.index[v as usize] = self.counter;
        self.low[v as usize] = self.counter;
        self.counter += 1;
        self.stack.push(v);
        self.on_stack[v as usize] = true;
        self.calls.push((v, 0));
    }
}

/// The most compact distance type that can hold every shortest time of
/// `world` exactly:
///
/// - `u16` for unit or integer costs when `state_count_hint · max_cost <
///   65535` (no shortest path or shortest cycle is longer than that);
/// - `u32` for other integer costs while `state_count_hint · max_cost` stays
///   below `u32::MAX`;
/// - [`Octile`](crate::distance::Octile) for costs of 1 and √2 when
///   `state_count_hint < 65535` (no shortest path or cycle has 65535 moves
///   of one kind): exact, in 4 bytes;
/// - `f64` for real costs, and for integer or octile costs when `u32` (or
///   `Octile`) could overflow or the world gives no bound on its number of
///   states.
///
/// Walked times longer than the type holds are not an error: the learner
/// treats them as unknown (see [`crate::distance`]).
///
/// # Examples
/// ```
/// use asad::{DistanceKind, world::{self, analysis::distance_kind_for}};
/// let w = world::load("paper-graph").unwrap().world;
/// assert_eq!(distance_kind_for(&*w), DistanceKind::U16);
/// ```
pub fn distance_kind_for<W: World + ?Sized>(world: &W) -> DistanceKind {
    let max_cost = match world.cost_kind() {
        CostKind::Unit => 1,
        CostKind::Integer { max } => max,
        CostKind::Octile => {
            return match world.state_count_hint() {
                Some(states) if states < u16::MAX as usize => DistanceKind::Octile,
                _ => DistanceKind::F64,
            };
        }
        CostKind::Real => return DistanceKind::F64,
    };
    let Some(states) = world.state_count_hint() else {
        return DistanceKind::F64;
    };
    let longest = (states as u128).saturating_mul(max_cost as u128);
    if longest < u16::MAX as u128 {
        DistanceKind::U16
    } else if longest < u32::MAX as u128 {
        DistanceKind::U32
    } else {
        DistanceKind::F64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SeededRng;
    use crate::world::{ActionId, GraphWorld, Step};
    use std::borrow::Cow;

    fn graph(text: &str) -> GraphWorld {
        GraphWorld::parse(text, "test").unwrap()
    }

    #[test]
    fn components_of_a_chain_of_cycles() {
        // {A,B} -> {C} -> {D,E}; F alone with a self-loop, reached from nowhere.
        let w = graph("A x B\nB x A\nA y C\nB y B\nC x D\nC y C\nD x E\nE x D\nD y D\nE y E\nF x F\nF y A\n");
        let c = strongly_connected_components(&w);
        assert_eq!(c.count(), 4);
        let id = |l: &str| c.component[w.state_by_label(l).unwrap() as usize];
        assert_eq!(id("A"), id("B"));
        assert_eq!(id("D"), id("E"));
        assert_ne!(id("A"), id("C"));
        assert_ne!(id("C"), id("D"));
        // Reverse topological order: edges go from higher to lower numbers.
        assert!(id("A") > id("C") && id("C") > id("D") && id("F") > id("A"));
        let mut sizes = c.sizes.clone();
        sizes.sort_unstable();
        assert_eq!(sizes, vec![1, 1, 2, 2]);
        assert!(!c.is_strongly_connected());
    }

    /// A ring of `n` states (one action, forward) with a second action that
    /// goes back: long enough that a recursive Tarjan would overflow.
    struct Ring(usize);
    impl World for Ring {
        fn action_count(&self) -> usize {
            2
        }
        fn action_label(&self, a: ActionId) -> Cow<'_, str> {
            Cow::Owned(a.to_string())
        }
        fn state_label(&self, s: StateId) -> Cow<'_, str> {
            Cow::Owned(s.to_string())
        }
        fn state_by_label(&self, l: &str) -> Option<StateId> {
            l.parse().ok()
        }
        fn step(&self, s: StateId, a: ActionId) -> Step {
            let n = self.0 as StateId;
            let to = if a == 0 { (s + 1) % n } else { s.saturating_sub(1) };
            Step { to, cost: 1.0 }
        }
        fn start_state(&self, _: &mut SeededRng) -> StateId {
            0
        }
        fn state_count_hint(&self) -> Option<usize> {
            Some(self.0)
        }
    }
    impl Model for Ring {
        fn state_count(&self) -> usize {
            self.0
        }
    }

    #[test]
    fn deep_graphs_do_not_overflow_the_stack() {
        let c = strongly_connected_components(&Ring(1_000_000));
        assert!(c.is_strongly_connected());
        assert_eq!(c.sizes, vec![1_000_000]);
    }

    #[test]
    fn distance_kind_follows_costs_and_size() {
        assert_eq!(distance_kind_for(&Ring(65_534)), DistanceKind::U16);
        assert_eq!(distance_kind_for(&Ring(65_535)), DistanceKind::U32);
        assert_eq!(distance_kind_for(&graph("A x B 3\nB x A\n")), DistanceKind::U16);
        assert_eq!(
            distance_kind_for(&graph("A x B 40000\nB x A\n")),
            DistanceKind::U32
        );
        assert_eq!(
            distance_kind_for(&graph("A x B 4000000000\nB x A 4000000000\n")),
            DistanceKind::F64
        );
        assert_eq!(distance_kind_for(&graph("A x B 1.5\nB x A\n")), DistanceKind::F64);
    }
}
