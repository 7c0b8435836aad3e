//! Exploit walks toward one goal, shared between the walks that pass
//! through the same state.

use crate::distance::Distance;
use crate::table::{Row, Table};
use crate::world::{ActionId, Model, StateId};

/// Where an action leads and what it costs: the world itself, or its
/// successor list (which threads can share where a world cannot).
pub(super) trait Moves {
    fn step(&self, state: StateId, action: ActionId) -> (StateId, f64);
}

/// Steps by asking the world.
pub(super) struct ByWorld<'a, W: ?Sized>(pub(super) &'a W);

impl<W: Model + ?Sized> Moves for ByWorld<'_, W> {
    fn step(&self, state: StateId, action: ActionId) -> (StateId, f64) {
        let to = self.0.step(state, action);
        (to.to, to.cost)
    }
}

/// Steps by a successor list `succ[s * a_count + a] = (next, cost)`; for
/// integer distance types, whose costs convert back exactly.
pub(super) struct ByList<'a, D> {
    pub(super) succ: &'a [(StateId, D)],
    pub(super) a_count: usize,
}

impl<D: Distance> Moves for ByList<'_, D> {
    fn step(&self, state: StateId, action: ActionId) -> (StateId, f64) {
        let (to, cost) = self.succ[state as usize * self.a_count + action];
        (to, cost.to_f64())
    }
}

/// Where the exploit walks toward one goal end, shared between the walks
/// that pass through the same state: each state's step is taken once per
/// goal, O(N) for all N walks instead of O(N · path length). It applies
/// [`exploit::walk`](crate::exploit::walk)'s rules step by step: a walk fails where a row has no
/// best action, leads to a state the table does not know, or does not bring
/// the learned distance down; it ends where it reaches the goal.
pub(super) struct GoalWalks {
    goal_row: Row,
    /// Per learned row: not yet known, fails, or the cost to the goal.
    end: Vec<WalkEnd>,
    /// Rows whose end waits for the next row's (a walk being followed).
    trail: Vec<(Row, f64)>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum WalkEnd {
    Unknown,
    Fails,
    Reaches(f64),
}

impl GoalWalks {
    pub(super) fn new(rows: usize) -> Self {
        GoalWalks {
            goal_row: 0,
            end: vec![WalkEnd::Unknown; rows],
            trail: Vec::new(),
        }
    }

    pub(super) fn reset(&mut self, goal_row: Row) {
        self.goal_row = goal_row;
        self.end.fill(WalkEnd::Unknown);
    }

    /// The cost of the walk from row `from` to `goal` (whose row is the one
    /// given to [`reset`](Self::reset)), `None` if it fails.
    pub(super) fn cost<M: Moves, D: Distance>(
        &mut self,
        moves: &M,
        table: &Table<D>,
        from: Row,
        goal: StateId,
    ) -> Option<f64> {
        if from != self.goal_row {
            // Its first step is checked as any later one would be.
            return self.follow(moves, table, from, goal);
        }
        // From the goal itself the walk is a cycle: its first step starts
        // it, where a walk passing the goal would end.
        match self.step(moves, table, from, goal) {
            Step::Fails => None,
            Step::Arrives(cost) => Some(cost),
            Step::To(next, cost) => self.follow(moves, table, next, goal).map(|rest| cost + rest),
        }
    }

    /// The end of the walk from row `row` (not the goal's) onward.
    fn follow<M: Moves, D: Distance>(
        &mut self,
        moves: &M,
        table: &Table<D>,
        row: Row,
        goal: StateId,
    ) -> Option<f64> {
        self.trail.clear();
        let mut at = row;
        // Follow steps until a row whose end is known.
        let mut end = loop {
            match self.end[at] {
                WalkEnd::Reaches(c) => break Some(c),
                WalkEnd::Fails => break None,
                WalkEnd::Unknown => {}
            }
            match self.step(moves, table, at, goal) {
                Step::Fails => {
                    self.end[at] = WalkEnd::Fails;
                    break None;
                }
                Step::Arrives(cost) => {
                    self.end[at] = WalkEnd::Reaches(cost);
                    break Some(cost);
                }
                Step::To(next, cost) => {
                    self.trail.push((at, cost));
                    at = next;
                }
            }
        };
        // Every row on the way ends where its successor does.
        while let Some((r, cost)) = self.trail.pop() {
            end = end.map(|rest| cost + rest);
            self.end[r] = match end {
                Some(c) => WalkEnd::Reaches(c),
                None => WalkEnd::Fails,
            };
        }
        end
    }

    /// One step of a walk toward `goal` from row `row`, checked as
    /// [`exploit::walk`](crate::exploit::walk) checks it.
    fn step<M: Moves, D: Distance>(
        &self,
        moves: &M,
        table: &Table<D>,
        row: Row,
        goal: StateId,
    ) -> Step {
        let g = self.goal_row;
        let Some(action) = table.best(row, g) else {
            return Step::Fails;
        };
        let (to, cost) = moves.step(table.state(row), action);
        if to == goal {
            return Step::Arrives(cost);
        }
        let Some(next) = table.row_of(to) else {
            return Step::Fails;
        };
        // Written so that an incomparable (NaN) distance fails too.
        let decreases = table.get(next, g).to_f64() < table.get(row, g).to_f64();
        if decreases {
            Step::To(next, cost)
        } else {
            Step::Fails
        }
    }
}

enum Step {
    Fails,
    Arrives(f64),
    To(Row, f64),
}
