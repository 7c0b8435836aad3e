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
use crate::baseline::bit_bfs::{BitSearch, LANES, RowMut};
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
        let (n, edges) = (states as u128, states.saturating_mul(actions));
        edges as u128 * std::mem::size_of::<(StateId, D)>() as u128
            + Predecessors::<D>::bytes(states, edges)
            + GoalSearch::<D>::scratch_bytes(states)
            + n * (D::BYTES as u128 + 1)
    }

    /// The successor list `succ[s * A + a] = (next, cost)`.
    pub(super) fn successors(&self) -> &[(StateId, D)] {
        &self.succ
    }

    /// The model's states.
    pub(super) fn states(&self) -> usize {
        self.states
    }

    /// Whether every cost is 1: then truths are best searched for many
    /// goals at a time ([`batches`](Self::batches)).
    pub(super) fn unit(&self) -> bool {
        self.unit
    }

    /// `goals` in batches for [`TruthBatch::solve`] (neighbouring goals
    /// together).
    pub(super) fn batches(&self, goals: &[StateId]) -> Vec<Vec<StateId>> {
        crate::baseline::bit_bfs::goal_batches(&self.succ, &self.pred, self.a_count, goals, self.states)
    }

    /// A search for the truths of a batch of goals at a time (unit costs).
    pub(super) fn batch_search(&self) -> TruthBatch<'_, D> {
        TruthBatch {
            search: BitSearch::new(&self.succ, &self.pred, self.states, self.a_count),
            rows: Vec::new(),
            states: self.states,
        }
    }

    /// Bytes one [`TruthBatch`] holds, for `states` states.
    pub(super) fn batch_bytes(states: usize) -> u128 {
        BitSearch::<D>::scratch_bytes(states) + (LANES * states) as u128 * (D::BYTES as u128 + 1)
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

/// The truths of up to [`LANES`] goals at a time, for unit costs (see
/// [`ModelRows::batch_search`]).
pub(super) struct TruthBatch<'a, D: Distance> {
    search: BitSearch<'a, D>,
    rows: Vec<(Vec<D>, Vec<u8>)>,
    states: usize,
}

impl<D: Distance> TruthBatch<'_, D> {
    /// Searches the truths of `goals` (at most [`LANES`]); then
    /// [`truth(i)`](Self::truth) is that of `goals[i]`.
    pub(super) fn solve(&mut self, goals: &[StateId]) {
        let n = self.states;
        while self.rows.len() < goals.len() {
            self.rows.push((vec![D::INFINITY; n], vec![0; n]));
        }
        let mut rows: Vec<RowMut<'_, D>> = self.rows[..goals.len()]
            .iter_mut()
            .map(|(d, b)| (&mut d[..], &mut b[..]))
            .collect();
        self.search.goal_rows(goals, &mut rows);
    }

    /// The exact times from every world state to the `i`-th goal of the
    /// last [`solve`](Self::solve), as [`TruthSearch::truth`] gives them.
    pub(super) fn truth(&self, i: usize) -> &[D] {
        &self.rows[i].0
    }
}

/// The successors of the states of a universe (the states reachable from
/// the start), by learned row, for a table that knows every one of them.
/// The states are kept in ascending learned row, so that a pass over them
/// reads a goal row front to back instead of at random.
pub(super) struct LearnedSuccessors<D: Distance> {
    /// Learned row of each universe state, ascending; "state `i`" below is
    /// the `i`-th of them.
    rows: Vec<Row>,
    /// `succ[i * A + a]`: (learned row of the next state, cost) from state
    /// `i`.
    succ: Vec<(u32, D)>,
    a_count: usize,
    /// The one cost of every transition, where there is one (unit-cost
    /// worlds): the minimum over the actions is then taken before the cost
    /// is added, once.
    uniform_cost: Option<D>,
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
        let mut order: Vec<usize> = (0..universe.len()).collect();
        order.sort_unstable_by_key(|&i| rows[i]);
        let mut succ = Vec::with_capacity(universe.len() * a_count);
        for &i in &order {
            let s = universe[i] as usize;
            for &(next, cost) in &model.succ[s * a_count..(s + 1) * a_count] {
                succ.push((row_of[next as usize], cost));
            }
        }
        let uniform_cost = succ
            .first()
            .map(|&(_, cost)| cost)
            .filter(|&c| succ.iter().all(|&(_, cost)| cost == c));
        LearnedSuccessors {
            rows: order.iter().map(|&i| rows[i]).collect(),
            succ,
            a_count,
            uniform_cost,
        }
    }

    /// Whether the entry from state `i` to learned row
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

    /// Whether goal row `goal` satisfies Bellman's equation at every state
    /// of the universe (then it is exact), and if it does, whether every
    /// state with a finite entry has a best action that keeps the equation:
    /// its cost plus the next state's entry (0 at the goal) is the state's
    /// entry. Then every exploit walk toward the goal strictly comes down
    /// and arrives, at the exact cost, without being walked. One pass over
    /// the row's actions; `scratch` holds a copy of the row
    /// with the goal's entry at 0, so that a look at an action is a plain
    /// read, with no test for the goal.
    pub(super) fn check_row(&self, learned: &Table<D>, goal: Row, scratch: &mut Vec<D>) -> RowCheck {
        let (column, best) = learned.goal_row(goal);
        scratch.clear();
        scratch.extend_from_slice(column);
        scratch[goal] = D::ZERO;
        let mut descends = true;
        let states = self.succ.chunks_exact(self.a_count).zip(&self.rows);
        if let Some(cost) = self.uniform_cost {
            // cost + min(x, y) = min(cost + x, cost + y): a saturating
            // addition never reorders two values.
            for (actions, &r) in states {
                let (d, b) = (column[r], best[r]);
                let nearest = actions
                    .iter()
                    .fold(D::INFINITY, |m, &(next, _)| m.min_of(scratch[next as usize]));
                if cost.add(nearest) != d {
                    return RowCheck {
                        consistent: false,
                        descends: false,
                    };
                }
                let via_best = actions
                    .get(usize::from(b))
                    .map_or(D::INFINITY, |&(next, _)| cost.add(scratch[next as usize]));
                descends &= !d.is_finite() || via_best == d;
            }
            return RowCheck {
                consistent: true,
                descends,
            };
        }
        for (actions, &r) in states {
            let (d, b) = (column[r], best[r]);
            let mut min = D::INFINITY;
            let mut via_best = D::INFINITY;
            for (a, &(next, cost)) in actions.iter().enumerate() {
                let value = cost.add(scratch[next as usize]);
                min = min.min_of(value);
                if a == b as usize {
                    via_best = value;
                }
            }
            if min != d {
                return RowCheck {
                    consistent: false,
                    descends: false,
                };
            }
            // A finite entry needs a best action that comes down to it.
            descends &= !d.is_finite() || via_best == d;
        }
        RowCheck {
            consistent: true,
            descends,
        }
    }

    /// Verifies the goal row of state `gi`: `Ok` with its
    /// finite entries if it is exact, `Err` with the first state whose entry
    /// is wrong.
    fn verify_goal(&self, learned: &Table<D>, gi: usize) -> std::result::Result<u64, usize> {
        let goal = self.rows[gi];
        let (column, _) = learned.goal_row(goal);
        let mut finite = 0;
        for i in 0..self.rows.len() {
            if !self.consistent_at(column, goal, i) {
                return Err(i);
            }
            finite += u64::from(column[self.rows[i]].is_finite());
        }
        Ok(finite)
    }

    /// Verifies goals `goals` in order, up to the first that is wrong;
    /// gives up early where a goal before its own was found wrong
    /// (`first_wrong`, shared by the threads of one check).
    fn scan(
        &self,
        learned: &Table<D>,
        goals: std::ops::Range<usize>,
        stop: Option<&AtomicUsize>,
        first_wrong: &AtomicUsize,
    ) -> std::result::Result<Scan, usize> {
        let mut finite = 0;
        for gi in goals.clone() {
            if let Some(why) = stop.map(|f| f.load(Ordering::SeqCst)).filter(|&w| w != 0) {
                return Err(why);
            }
            if first_wrong.load(Ordering::Relaxed) < gi {
                break; // an earlier goal decides
            }
            match self.verify_goal(learned, gi) {
                Ok(f) => finite += f,
                Err(i) => {
                    first_wrong.fetch_min(gi, Ordering::Relaxed);
                    return Ok(Scan {
                        verified_to: gi,
                        finite,
                        wrong: Some(i),
                    });
                }
            }
        }
        Ok(Scan {
            verified_to: goals.end,
            finite,
            wrong: None,
        })
    }
}

/// What [`LearnedSuccessors::check_row`] found.
pub(super) struct RowCheck {
    /// The row satisfies Bellman's equation: it is exact.
    pub(super) consistent: bool,
    /// It is exact and every finite entry's best action leads to it.
    pub(super) descends: bool,
}

/// What [`LearnedSuccessors::scan`] found.
struct Scan {
    /// The first goal not verified.
    verified_to: usize,
    /// Finite entries of the verified goals.
    finite: u64,
    /// The source whose entry toward `verified_to` is wrong.
    wrong: Option<usize>,
}

/// The [`Evaluation`](super::Evaluation) (no walks) of a table known to be
/// exact by how it was made
/// ([`Learner::exact_by_construction`](crate::learn::Learner::exact_by_construction)),
/// counted without verifying: one pass over the entries instead of one over
/// every action of every entry. `None` where that cannot be trusted to be
/// the same as [`evaluate_world`](super::evaluate_world)'s: real distances
/// (whose evaluation adds up excesses in the last bits), or a table whose
/// rows are not the states reachable from its start.
pub fn exact_by_construction<W: Model + ?Sized, D: Distance>(
    world: &W,
    learned: &Table<D>,
) -> Option<super::Evaluation> {
    let &start = learned.states().first()?;
    if !D::EXACT_SUMS {
        return None;
    }
    let universe = super::reachable_from(world, start);
    let n = learned.len();
    if n != universe.len() || !universe.iter().all(|&s| learned.row_of(s).is_some()) {
        return None;
    }
    // Every row is a universe state: each goal row is the universe's sources.
    // Counted over the cores, in contiguous runs of goal rows.
    let count = |goals: std::ops::Range<usize>| -> u64 {
        goals
            .map(|g| learned.goal_row(g).0.iter().filter(|d| d.is_finite()).count() as u64)
            .sum()
    };
    let finite: u64 = crate::threads::map_runs(n, count).into_iter().sum();
    Some(exact_evaluation(n, finite))
}

/// The evaluation (no walks) of an exact table over `states` states
/// reachable from its start, `pairs` of them with a finite distance: every
/// pair exact, so no excess (real distances that are the same distance may
/// differ in their last bits, which is no excess either).
fn exact_evaluation(states: usize, pairs: u64) -> super::Evaluation {
    super::Evaluation {
        states,
        states_visited: states,
        pairs,
        exact: pairs,
        reached: pairs,
        below_truth: 0,
        mean_excess: 0.0,
        walks_optimal: 0,
        walks_reached: 0,
        walks_checked: 0,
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
/// from there, over the cores. Integer distances are verified by Bellman's
/// equation (see [`evaluate_world`](super::evaluate_world)), real ones against the goal's searched
/// truth. Call [`reset`](Self::reset) if entries can rise (the world
/// changed).
///
/// # Examples
/// ```
/// use asad::eval::ExactnessCheck;
/// let w = asad::world::load("paper-graph").unwrap().world;
/// let truth = asad::baseline::all_pairs_bfs::<u16, _>(&*w, u128::MAX).unwrap();
/// let mut check = ExactnessCheck::<u16>::new(&*w).unwrap();
/// let ev = check.check(&*w, &truth, None).unwrap().expect("the truth is exact");
/// assert_eq!(ev, asad::eval::evaluate(&*w, &truth, &truth, false));
/// ```
pub struct ExactnessCheck<D: Distance> {
    model: ModelRows<D>,
    universe: Vec<StateId>,
    learned: Option<LearnedSuccessors<D>>,
    /// The first `next_goal` goals are verified exact: in `learned`'s
    /// order (ascending row) for integer distances, in `universe` order for
    /// real ones.
    next_goal: usize,
    /// Finite entries toward the verified goals.
    finite: u64,
    /// The index, in `learned`'s order, of a source whose entry toward
    /// `next_goal` was wrong.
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
            finite: 0,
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
        self.finite = 0;
        self.witness = None;
        self.truth = None;
    }

    /// Whether `learned` (a table learned in this check's world, from the
    /// start in its first row) equals the truth on every pair: if it does,
    /// its [`Evaluation`](super::Evaluation) (that of [`evaluate_world`](super::evaluate_world)
    /// without walks), else `None`.
    ///
    /// # Errors
    /// The value of `stop`, if it became non-zero (looked at before each goal).
    pub fn check<W: Model + ?Sized>(
        &mut self,
        world: &W,
        learned: &Table<D>,
        stop: Option<&AtomicUsize>,
    ) -> std::result::Result<Option<super::Evaluation>, usize> {
        let Some(&start) = learned.states().first() else {
            return Ok(None);
        };
        if self.universe.is_empty() {
            self.universe = super::reachable_from(world, start);
        }
        if learned.len() < self.universe.len() {
            return Ok(None); // a reachable state not yet visited
        }
        if self.learned.is_none() && D::EXACT_SUMS {
            let rows: Option<Vec<Row>> = self.universe.iter().map(|&s| learned.row_of(s)).collect();
            let Some(rows) = rows else {
                return Ok(None);
            };
            // Rows, once given, are a state's for good.
            self.learned = Some(LearnedSuccessors::new(&self.model, &self.universe, rows));
        }
        let exact = match self.learned.take() {
            Some(successors) => {
                let exact = self.check_by_bellman(&successors, learned, stop);
                self.learned = Some(successors);
                exact?
            }
            None => self.check_by_truth(learned, stop)?,
        };
        Ok(exact.then(|| {
            let u = self.universe.len();
            exact_evaluation(u, self.finite)
        }))
    }

    /// Integer distances: the goals from the cursor on, by Bellman's
    /// equation, split over the cores.
    fn check_by_bellman(
        &mut self,
        successors: &LearnedSuccessors<D>,
        learned: &Table<D>,
        stop: Option<&AtomicUsize>,
    ) -> std::result::Result<bool, usize> {
        let goals = self.universe.len();
        if self.next_goal >= goals {
            return Ok(true);
        }
        if let Some(i) = self.witness {
            let goal = successors.rows[self.next_goal];
            let (column, _) = learned.goal_row(goal);
            if !successors.consistent_at(column, goal, i) {
                return Ok(false);
            }
        }
        let first = self.next_goal;
        let threads = crate::baseline::bfs::search_threads(goals - first);
        let per = (goals - first).div_ceil(threads);
        let first_wrong = AtomicUsize::new(usize::MAX);
        let parts: Vec<std::result::Result<Scan, usize>> = if threads <= 1 {
            vec![successors.scan(learned, first..goals, stop, &first_wrong)]
        } else {
            std::thread::scope(|scope| {
                let handles: Vec<_> = (0..threads)
                    .map(|k| {
                        let range = (first + k * per).min(goals)..(first + (k + 1) * per).min(goals);
                        let first_wrong = &first_wrong;
                        scope.spawn(move || successors.scan(learned, range, stop, first_wrong))
                    })
                    .collect();
                handles
                    .into_iter()
                    .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
                    .collect()
            })
        };
        let mut finite = 0;
        for part in parts {
            let part = part?;
            finite += part.finite;
            if let Some(i) = part.wrong {
                self.next_goal = part.verified_to;
                self.finite += finite;
                self.witness = Some(i);
                return Ok(false);
            }
        }
        self.next_goal = goals;
        self.finite += finite;
        self.witness = None;
        Ok(true)
    }

    /// Real distances: goal by goal against the goal's searched truth.
    fn check_by_truth(
        &mut self,
        learned: &Table<D>,
        stop: Option<&AtomicUsize>,
    ) -> std::result::Result<bool, usize> {
        let mut search = None;
        while self.next_goal < self.universe.len() {
            if let Some(why) = stop.map(|f| f.load(Ordering::SeqCst)).filter(|&w| w != 0) {
                return Err(why);
            }
            let goal = self.universe[self.next_goal];
            let Some(lg) = learned.row_of(goal) else {
                return Ok(false);
            };
            let cached = matches!(&self.truth, Some((g, _)) if *g == self.next_goal);
            if !cached {
                let search = search.get_or_insert_with(|| self.model.search());
                self.truth = Some((self.next_goal, search.truth(goal as usize).to_vec()));
            }
            let truth = &self.truth.as_ref().expect("just searched").1;
            let universe = &self.universe;
            let wrong_at = |i: usize| {
                let t = truth[universe[i] as usize].to_f64();
                t.is_finite()
                    && !learned.row_of(universe[i]).is_some_and(|lf| {
                        let l = learned.get(lf, lg).to_f64();
                        l.is_finite() && super::same_distance(l, t)
                    })
            };
            if let Some(i) = self.witness
                && wrong_at(i)
            {
                return Ok(false);
            }
            if let Some(i) = (0..universe.len()).find(|&i| wrong_at(i)) {
                self.witness = Some(i);
                return Ok(false);
            }
            for &s in universe {
                let t = truth[s as usize].to_f64();
                if t.is_finite() {
                    self.finite += 1;
                }
            }
            self.next_goal += 1;
            self.witness = None;
            self.truth = None;
        }
        Ok(true)
    }
}
