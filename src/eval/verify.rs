//! Exactness without the ground-truth table: a goal row of integer
//! distances is exact when it satisfies Bellman's equation at every state,
//! and otherwise its truth is searched for that goal alone.
//!
//! With positive costs, `d(s) = min_a c(s,a) + d(next(s,a))` for every
//! `s ≠ g`, with `d(g) = 0` on the right, has one solution: the shortest
//! times to `g`. (Following a minimising action from any finite `d(s)`
//! lowers `d` by a positive cost at every step, so it reaches `g` along a
//! real path: `d ≥ truth`; and backward along a shortest path each `d` is
//! at most the path's cost: `d ≤ truth`.) The table's diagonal, the
//! shortest cycle, is the same minimum at `s = g`. Saturating sums keep
//! both halves, so the check holds in every integer distance type.

use std::sync::atomic::{AtomicUsize, Ordering};

use crate::baseline::bfs::GoalSearch;
use crate::distance::Distance;
use crate::error::Result;
use crate::table::{Row, Table};
use crate::world::transitions::Predecessors;
use crate::world::{CostKind, Model, StateId};

/// A model's transitions in the distance type, and their reverse: what a
/// goal's truth is searched over.
pub(super) struct ModelRows<D: Distance> {
    succ: Vec<(StateId, D)>,
    pred: Predecessors<D>,
    states: usize,
    a_count: usize,
    unit: bool,
}

impl<D: Distance> ModelRows<D> {
    /// # Errors
    /// [`Error::TransitionCostNotStorable`](crate::Error::TransitionCostNotStorable)
    /// when a cost does not fit `D`.
    pub(super) fn new<W: Model + ?Sized>(world: &W) -> Result<Self> {
        let succ = crate::baseline::successors::<D, W>(world)?;
        let (states, a_count) = (world.state_count(), world.action_count());
        let pred = Predecessors::new(&succ, states, a_count);
        Ok(ModelRows {
            succ,
            pred,
            states,
            a_count,
            unit: world.cost_kind() == CostKind::Unit,
        })
    }

    /// Bytes [`ModelRows::new`] and one [`TruthSearch`] take, for a world of
    /// `states` states and `actions` actions.
    pub(super) fn bytes(states: usize, actions: usize) -> u128 {
        let (n, edge) = (states as u128, std::mem::size_of::<(StateId, D)>() as u128);
        2 * n * actions as u128 * edge + 8 * (n + 1) + GoalSearch::<D>::scratch_bytes(states) + n * (D::BYTES as u128 + 1)
    }

    /// The successor list `succ[s * A + a] = (next, cost)`.
    pub(super) fn successors(&self) -> &[(StateId, D)] {
        &self.succ
    }

    /// A search for one goal's truth at a time.
    pub(super) fn search(&self) -> TruthSearch<'_, D> {
        TruthSearch {
            search: GoalSearch::new(&self.succ, &self.pred, self.states, self.a_count, self.unit),
            dist: vec![D::INFINITY; self.states],
            best: vec![0; self.states],
        }
    }
}

/// One goal's truth at a time (see [`ModelRows::search`]).
pub(super) struct TruthSearch<'a, D: Distance> {
    search: GoalSearch<'a, D>,
    dist: Vec<D>,
    best: Vec<u8>,
}

impl<D: Distance> TruthSearch<'_, D> {
    /// The exact times from every world state to `goal` (the shortest cycle
    /// at `goal`): the goal's row of [`all_pairs_bfs`](crate::baseline::all_pairs_bfs).
    pub(super) fn truth(&mut self, goal: usize) -> &[D] {
        self.search.goal_row(goal, &mut self.dist, &mut self.best);
        &self.dist
    }
}

/// The successors of the states of a universe (the states reachable from
/// the start), by learned row, for a table that knows every one of them.
pub(super) struct LearnedSuccessors<D: Distance> {
    /// Learned row of each universe state.
    rows: Vec<Row>,
    /// `succ[i * A + a]`: (learned row of the next state, cost) from the
    /// universe's state `i`.
    succ: Vec<(u32, D)>,
    a_count: usize,
}

impl<D: Distance> LearnedSuccessors<D> {
    /// `rows[i]`: the learned row of `universe[i]`. The universe is closed
    /// under the model's transitions, so every next state has a row too.
    pub(super) fn new(model: &ModelRows<D>, universe: &[StateId], rows: Vec<Row>) -> Self {
        let a_count = model.a_count;
        let mut row_of = vec![u32::MAX; model.states];
        for (&s, &r) in universe.iter().zip(&rows) {
            row_of[s as usize] = r as u32;
        }
        let mut succ = Vec::with_capacity(universe.len() * a_count);
        for &s in universe {
            for &(next, cost) in &model.succ[s as usize * a_count..(s as usize + 1) * a_count] {
                succ.push((row_of[next as usize], cost));
            }
        }
        LearnedSuccessors { rows, succ, a_count }
    }

    /// Whether the entry from the universe's state `i` to learned row
    /// `goal` is the minimum over its actions of cost plus the next
    /// state's entry.
    #[inline]
    fn consistent_at(&self, column: &[D], goal: Row, i: usize) -> bool {
        let mut best = D::INFINITY;
        for &(next, cost) in &self.succ[i * self.a_count..(i + 1) * self.a_count] {
            let rest = if next as usize == goal {
                D::ZERO
            } else {
                column[next as usize]
            };
            best = best.min_of(cost.add(rest));
        }
        best == column[self.rows[i]]
    }

    /// The first universe state from `start` on whose entry toward learned
    /// row `goal` breaks Bellman's equation; `None`: the goal row is exact.
    pub(super) fn first_inconsistent(&self, learned: &Table<D>, goal: Row, start: usize) -> Option<usize> {
        let (column, _) = learned.goal_row(goal);
        (start..self.rows.len()).find(|&i| !self.consistent_at(column, goal, i))
    }
}

/// Whether a table that is learning is exact yet, at a cost that adds up to
/// about one pass over the table for a whole run, not one per check.
///
/// A table learned in a fixed world only ever comes down toward the
/// truth, so a goal row found exact stays exact: the check keeps a cursor
/// over the goals, verified up to it, and the state that broke the goal at
/// the cursor last time (the witness). While the witness is still wrong a
/// check costs one state's actions; when it is right the check goes on
/// from there. Integer distances are verified by Bellman's equation
/// (`LearnedSuccessors`), real ones against the goal's searched truth.
/// Call [`reset`](Self::reset) if entries can rise (the world changed).
///
/// A table the check calls exact is exact on every pair of
/// [`evaluate_world`](super::evaluate_world); it does not walk, nor count.
pub struct ExactnessCheck<D: Distance> {
    model: ModelRows<D>,
    universe: Vec<StateId>,
    learned: Option<LearnedSuccessors<D>>,
    /// Goals `universe[..next_goal]` are verified exact.
    next_goal: usize,
    /// The universe index of a source whose entry toward `next_goal` was wrong.
    witness: Option<usize>,
    /// Real distances: the truth toward `universe[next_goal]`, by world state.
    truth: Option<(usize, Vec<D>)>,
}

impl<D: Distance> ExactnessCheck<D> {
    /// A check for tables learned in `world`.
    ///
    /// # Errors
    /// [`Error::TransitionCostNotStorable`](crate::Error::TransitionCostNotStorable)
    /// when a cost does not fit `D`.
    pub fn new<W: Model + ?Sized>(world: &W) -> Result<Self> {
        Ok(ExactnessCheck {
            model: ModelRows::new(world)?,
            universe: Vec::new(),
            learned: None,
            next_goal: 0,
            witness: None,
            truth: None,
        })
    }

    /// Bytes a check takes for a world of `states` states and `actions`
    /// actions, besides the table.
    pub fn bytes(states: usize, actions: usize) -> u128 {
        let n = states as u128;
        // The model, the universe, the rows and their successors.
        ModelRows::<D>::bytes(states, actions)
            + n * (4 + 8)
            + n * actions as u128 * std::mem::size_of::<(u32, D)>() as u128
    }

    /// Forgets what was verified: for a table whose entries may have risen.
    pub fn reset(&mut self) {
        self.next_goal = 0;
        self.witness = None;
        self.truth = None;
    }

    /// Whether `learned` (a table learned in this check's world, from the
    /// start in its first row) equals the truth on every pair.
    ///
    /// # Errors
    /// The value of `stop`, if it became non-zero (looked at before each goal).
    pub fn is_exact<W: Model + ?Sized>(
        &mut self,
        world: &W,
        learned: &Table<D>,
        stop: Option<&AtomicUsize>,
    ) -> std::result::Result<bool, usize> {
        let Some(&start) = learned.states().first() else {
            return Ok(false);
        };
        if self.universe.is_empty() {
            self.universe = super::reachable_from(world, start);
        }
        if learned.len() < self.universe.len() {
            return Ok(false); // a reachable state not yet visited
        }
        if self.learned.is_none() && super::exact_sums::<D>() {
            let rows: Option<Vec<Row>> = self.universe.iter().map(|&s| learned.row_of(s)).collect();
            let Some(rows) = rows else {
                return Ok(false);
            };
            // Rows, once given, are a state's for good.
            self.learned = Some(LearnedSuccessors::new(&self.model, &self.universe, rows));
        }
        let mut search = None;
        while self.next_goal < self.universe.len() {
            if let Some(why) = stop.map(|f| f.load(Ordering::SeqCst)).filter(|&w| w != 0) {
                return Err(why);
            }
            let goal = self.universe[self.next_goal];
            let Some(lg) = learned.row_of(goal) else {
                return Ok(false);
            };
            let wrong = match &self.learned {
                Some(successors) => {
                    let (column, _) = learned.goal_row(lg);
                    if let Some(i) = self.witness
                        && !successors.consistent_at(column, lg, i)
                    {
                        return Ok(false);
                    }
                    successors.first_inconsistent(learned, lg, 0)
                }
                None => {
                    let cached = matches!(&self.truth, Some((g, _)) if *g == self.next_goal);
                    if !cached {
                        let search = search.get_or_insert_with(|| self.model.search());
                        self.truth = Some((self.next_goal, search.truth(goal as usize).to_vec()));
                    }
                    let truth = &self.truth.as_ref().expect("just searched").1;
                    let wrong_at = |i: usize| {
                        let t = truth[self.universe[i] as usize].to_f64();
                        t.is_finite()
                            && !learned.row_of(self.universe[i]).is_some_and(|lf| {
                                let l = learned.get(lf, lg).to_f64();
                                l.is_finite() && super::same_distance(l, t)
                            })
                    };
                    if let Some(i) = self.witness
                        && wrong_at(i)
                    {
                        return Ok(false);
                    }
                    (0..self.universe.len()).find(|&i| wrong_at(i))
                }
            };
            match wrong {
                Some(i) => {
                    self.witness = Some(i);
                    return Ok(false);
                }
                None => {
                    self.next_goal += 1;
                    self.witness = None;
                    self.truth = None;
                }
            }
        }
        Ok(true)
    }
}
