//! Evaluation of a learned table against the world's ground truth, and of
//! Moving AI scenarios against a table ([`scen`]).

mod row_order;
pub mod scen;
mod verify;
mod walks;

use row_order::{RowOrder, tally_in_row_order};
pub use verify::{ExactnessCheck, exact_by_construction};
use walks::GoalWalks;

use std::sync::atomic::{AtomicUsize, Ordering};

use crate::distance::Distance;
use crate::exploit;
use crate::table::Row;
use crate::table::Table;
use crate::world::{Model, StateId};

/// How close a learned table is to the truth, over every (source, goal) pair
/// of states reachable from the walk's start (the table's first row) whose
/// true distance is finite. The diagonal counts: it is the shortest cycle.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Evaluation {
    /// States reachable from the start.
    pub states: usize,
    /// Of those, states the learner has visited.
    pub states_visited: usize,
    /// Pairs with a finite true distance.
    pub pairs: u64,
    /// Pairs whose learned distance equals the truth.
    pub exact: u64,
    /// Pairs with any learned distance.
    pub reached: u64,
    /// Pairs whose learned distance is below the truth: always 0 for a table
    /// learned on this world.
    pub below_truth: u64,
    /// Mean of (learned − true) over reached pairs; an exact pair counts 0
    /// (real distances equal within [`same_distance`]'s billionth may differ
    /// in their last bits).
    pub mean_excess: f64,
    /// Pairs whose exploit walk (following best actions) costs exactly the truth.
    pub walks_optimal: u64,
    /// Pairs whose exploit walk reaches the goal at all.
    pub walks_reached: u64,
    /// Pairs whose exploit walk was checked: all of them, a sample, or none.
    pub walks_checked: u64,
}

impl Evaluation {
    /// `exact / pairs` (1 for an empty world).
    pub fn fraction_exact(&self) -> f64 {
        ratio(self.exact, self.pairs)
    }
    /// `walks_optimal / walks_checked`.
    pub fn fraction_walks_optimal(&self) -> f64 {
        ratio(self.walks_optimal, self.walks_checked)
    }
    /// Whether every pair is exact.
    pub fn is_exact(&self) -> bool {
        self.exact == self.pairs
    }
}

fn ratio(a: u64, b: u64) -> f64 {
    if b == 0 { 1.0 } else { a as f64 / b as f64 }
}

/// Whether two distances agree: exactly for integers, to a relative 1e-9
/// for real costs (sums taken in different orders may differ in the last bits).
pub fn same_distance(learned: f64, truth: f64) -> bool {
    learned == truth || (learned - truth).abs() <= 1e-9 * truth.abs().max(1.0)
}

/// States reachable from `start` in the world's model, in BFS order.
pub fn reachable_from<W: Model + ?Sized>(world: &W, start: StateId) -> Vec<StateId> {
    let mut seen = vec![false; world.state_count()];
    let mut order = vec![start];
    seen[start as usize] = true;
    let mut i = 0;
    while i < order.len() {
        let s = order[i];
        i += 1;
        for a in 0..world.action_count() {
            let t = world.step(s, a).to;
            if !seen[t as usize] {
                seen[t as usize] = true;
                order.push(t);
            }
        }
    }
    order
}

/// Bytes [`evaluate`] takes besides the two tables, for a world of `states`
/// states: the reachable set and its order, and per thread the shared walks.
pub fn scratch_bytes(states: usize) -> u128 {
    let threads = crate::baseline::bfs::search_threads(states) as u128;
    13 * states as u128 + threads * 16 * states as u128
}

/// Bytes [`evaluate_world`] takes besides the table, for a world of
/// `states` states and `actions` actions: [`scratch_bytes`], the model's
/// transitions, and per thread one goal's search.
pub fn evaluate_world_bytes<D: Distance>(states: usize, actions: usize) -> u128 {
    let threads = crate::baseline::bfs::search_threads(states) as u128;
    scratch_bytes(states)
        + threads
            * (verify::ModelRows::<D>::bytes(states, actions) + verify::ModelRows::<D>::batch_bytes(states))
        + ExactnessCheck::<D>::bytes(states, actions)
}

/// Compares `learned` with `truth` (a baseline table of the same world, rows
/// indexed by world state). Set `walks` to false to skip the exploit walks,
/// which cost O(pairs × path length).
pub fn evaluate<W: Model + ?Sized, D: Distance>(
    world: &W,
    learned: &Table<D>,
    truth: &Table<D>,
    walks: bool,
) -> Evaluation {
    evaluate_sampled(world, learned, truth, if walks { u64::MAX } else { 0 })
}

/// [`evaluate`], walking at most about `max_walks` pairs: every k-th pair in
/// a fixed order, so that learning curves of big worlds stay affordable and
/// reproducible.
pub fn evaluate_sampled<W: Model + ?Sized, D: Distance>(
    world: &W,
    learned: &Table<D>,
    truth: &Table<D>,
    max_walks: u64,
) -> Evaluation {
    evaluate_unless_stopped(world, learned, truth, max_walks, None).expect("nothing stops it")
}

/// [`evaluate_sampled`], unless `stop` becomes non-zero: it is looked at
/// before each goal, so that a signal during an exactness check or a final
/// evaluation of a big world ends it within a fraction of a second.
///
/// # Errors
/// The stop flag's value, if it was set.
pub fn evaluate_unless_stopped<W: Model + ?Sized, D: Distance>(
    world: &W,
    learned: &Table<D>,
    truth: &Table<D>,
    max_walks: u64,
    stop: Option<&AtomicUsize>,
) -> Result<Evaluation, usize> {
    evaluate_with(
        world,
        learned,
        Truth::Table(truth),
        max_walks,
        stop,
        WalkBy::Fastest,
        None,
    )
}

/// [`evaluate_unless_stopped`] without a ground-truth table: each goal's
/// truth is found when its turn comes, so that the evaluation holds one
/// goal row of the truth instead of all of them (the table's size again).
///
/// For integer distances a goal row is first *verified*: a row of
/// distances that satisfies Bellman's equation
/// `d(s) = min_a c(s,a) + d(next(s,a))` (with `d(goal) = 0` on the right) at
/// every state is the exact row, because costs are positive, so its
/// solution is unique. That takes one pass over the learned row, cheaper
/// than the search that finds the truth, which is run only for rows that
/// fail. Goals are split over the cores. Real costs (`f64`) are searched
/// goal by goal on one thread, in the order [`evaluate`] adds them up. The
/// evaluation is the same as [`evaluate_unless_stopped`] with the truth of
/// [`all_pairs_bfs`](crate::baseline::all_pairs_bfs).
///
/// # Complexity
/// O(N²·A) for the verified rows, plus a breadth-first search or Dijkstra
/// per row that is not exact; O(N·A) memory besides the table
/// ([`scratch_bytes`]).
///
/// # Errors
/// [`Error::TransitionCostNotStorable`](crate::Error::TransitionCostNotStorable)
/// when a cost of the world does not fit `D`. `Ok(None)` if `stop` became
/// non-zero (its value says why).
///
/// # Examples
/// ```
/// let w = asad::world::load("paper-graph").unwrap().world;
/// let truth = asad::baseline::all_pairs_bfs::<u16, _>(&*w, u128::MAX).unwrap();
/// let ev = asad::eval::evaluate_world(&*w, &truth, 0, None).unwrap().unwrap();
/// assert!(ev.is_exact());
/// assert_eq!(ev, asad::eval::evaluate(&*w, &truth, &truth, false));
/// ```
pub fn evaluate_world<W: Model + ?Sized, D: Distance>(
    world: &W,
    learned: &Table<D>,
    max_walks: u64,
    stop: Option<&AtomicUsize>,
) -> crate::error::Result<Option<Evaluation>> {
    let model = verify::ModelRows::new(world)?;
    match evaluate_with(
        world,
        learned,
        Truth::Model(&model),
        max_walks,
        stop,
        WalkBy::Fastest,
        None,
    ) {
        Ok(ev) => Ok(Some(ev)),
        Err(_) => Ok(None),
    }
}

/// Where [`evaluate_with`] finds each goal's truth.
#[derive(Clone, Copy)]
enum Truth<'t, D: Distance> {
    /// A table of the exact solution, rows by world state or not.
    Table(&'t Table<D>),
    /// The world's model, searched (or verified against) goal by goal.
    Model(&'t verify::ModelRows<D>),
}

/// How [`evaluate_with`] finds out where an exploit walk ends.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum WalkBy {
    /// By [`GoalWalks`] where its sums are exact (integer distance types),
    /// else by walking.
    Fastest,
    /// By [`exploit::walk`], pair by pair (what the fast way must equal).
    #[cfg(test)]
    Walking,
}

/// The counts of an [`Evaluation`] over some goals.
#[derive(Clone, Copy, Debug, Default)]
struct Tally {
    pairs: u64,
    exact: u64,
    reached: u64,
    below_truth: u64,
    excess_sum: f64,
    walks_optimal: u64,
    walks_reached: u64,
    walks_checked: u64,
    /// The excesses of distance types with exact [`Distance::parts`],
    /// summed exactly as `(a, b)`, meaning `a + b·√2`.
    excess_parts: (i128, i128),
}

impl Tally {
    /// The sum of the excesses: the exact parts, rounded once, and the
    /// `f64` sum of the rest.
    fn excess(&self) -> f64 {
        let (a, b) = self.excess_parts;
        self.excess_sum + a as f64 + b as f64 * std::f64::consts::SQRT_2
    }

    fn add(&mut self, o: &Tally) {
        self.excess_parts.0 += o.excess_parts.0;
        self.excess_parts.1 += o.excess_parts.1;
        self.pairs += o.pairs;
        self.exact += o.exact;
        self.reached += o.reached;
        self.below_truth += o.below_truth;
        self.excess_sum += o.excess_sum;
        self.walks_optimal += o.walks_optimal;
        self.walks_reached += o.walks_reached;
        self.walks_checked += o.walks_checked;
    }
}

/// What every goal's evaluation reads (and threads share: no world in it).
struct Pairs<'a, D: Distance> {
    learned: &'a Table<D>,
    truth: Truth<'a, D>,
    universe: &'a [StateId],
    learned_rows: &'a [Option<Row>],
    /// With [`Truth::Model`] and every state of the universe known to the
    /// table: each state's successors, by learned row, for verification.
    verifiable: Option<verify::LearnedSuccessors<D>>,
    /// Walk every `every`-th pair (in goal-major order, counting from 1).
    every: u64,
    /// For integer distances, where every learned state is in the universe:
    /// where each pair's truth is, so that a goal's pairs are counted in
    /// the learned row's order ([`tally_in_row_order`]).
    row_order: Option<RowOrder>,
}

/// An exploit walk's cost from learned row `lf` (state `from`) to `goal`,
/// `None` if it fails; the goal's walks share a [`GoalWalks`].
type WalkCost<'f> = dyn FnMut(&mut GoalWalks, Row, StateId, StateId) -> Option<f64> + 'f;

fn evaluate_with<W: Model + ?Sized, D: Distance>(
    world: &W,
    learned: &Table<D>,
    truth: Truth<'_, D>,
    max_walks: u64,
    stop: Option<&AtomicUsize>,
    by: WalkBy,
    threads: Option<usize>,
) -> Result<Evaluation, usize> {
    evaluate_in_order(world, learned, truth, max_walks, stop, by, threads, true)
}

/// [`evaluate_with`], counting each goal's pairs in the learned row's
/// order where it can (`in_row_order`, which the tests turn off to compare).
#[allow(clippy::too_many_arguments)]
fn evaluate_in_order<W: Model + ?Sized, D: Distance>(
    world: &W,
    learned: &Table<D>,
    truth: Truth<'_, D>,
    max_walks: u64,
    stop: Option<&AtomicUsize>,
    by: WalkBy,
    threads: Option<usize>,
    in_row_order: bool,
) -> Result<Evaluation, usize> {
    let universe = match learned.states().first() {
        Some(&start) => reachable_from(world, start),
        None => Vec::new(),
    };
    // Rows looked up once, not once per pair.
    let learned_rows: Vec<Option<Row>> = universe.iter().map(|&s| learned.row_of(s)).collect();
    let states_visited = learned_rows.iter().filter(|r| r.is_some()).count();
    let universe_pairs = (universe.len() as u64).pow(2);
    let every = if max_walks == 0 {
        u64::MAX
    } else {
        universe_pairs.div_ceil(max_walks).max(1)
    };
    let verifiable = match truth {
        Truth::Model(model) if D::EXACT_SUMS && states_visited == universe.len() => {
            let rows: Vec<Row> = learned_rows.iter().map(|r| r.expect("all known")).collect();
            Some(verify::LearnedSuccessors::new(model, &universe, rows))
        }
        _ => None,
    };
    // Integer costs add up exactly in any order, so a walk's cost can be
    // shared by every walk through the same state (one pass per goal), and
    // the goals split over the cores. Real costs are summed in walking
    // order, as `exploit::walk` does, and the excesses in goal order.
    let exact = by == WalkBy::Fastest && D::EXACT_SUMS;
    let row_order = (exact && D::INTEGER && in_row_order && states_visited == learned.len())
        .then(|| RowOrder::new(world, learned, truth, &universe, &learned_rows));
    let pairs = Pairs {
        learned,
        truth,
        universe: &universe,
        learned_rows: &learned_rows,
        verifiable,
        every,
        row_order,
    };
    // Threads step by a successor list (a world need not be `Sync`).
    let own_list;
    let list: Option<&[(StateId, D)]> = match truth {
        Truth::Model(model) => Some(model.successors()),
        Truth::Table(_) if exact => {
            own_list = crate::baseline::successors::<D, W>(world).ok();
            own_list.as_deref()
        }
        Truth::Table(_) => None,
    };
    let goals = universe.len();
    let threads = match list {
        Some(_) if exact => threads.unwrap_or_else(|| crate::baseline::bfs::search_threads(goals)),
        _ => 1,
    };
    let a_count = world.action_count();
    let tally = match list {
        Some(list) if exact && threads > 1 => {
            let per = goals.div_ceil(threads);
            let parts: Vec<Result<Tally, usize>> = std::thread::scope(|scope| {
                let handles: Vec<_> = (0..threads)
                    .map(|k| {
                        let pairs = &pairs;
                        let range = (k * per).min(goals)..((k + 1) * per).min(goals);
                        scope.spawn(move || {
                            let moves = walks::ByList { succ: list, a_count };
                            let mut cost =
                                |w: &mut GoalWalks, lf, _from, goal| w.cost(&moves, learned, lf, goal);
                            tally_goals(pairs, range, stop, &mut cost)
                        })
                    })
                    .collect();
                handles
                    .into_iter()
                    .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
                    .collect()
            });
            let mut all = Tally::default();
            for part in parts {
                all.add(&part?);
            }
            all
        }
        _ if exact => {
            let moves = walks::ByWorld(world);
            let mut cost = |w: &mut GoalWalks, lf, _from, goal| w.cost(&moves, learned, lf, goal);
            tally_goals(&pairs, 0..goals, stop, &mut cost)?
        }
        _ => {
            let mut cost = |_: &mut GoalWalks, _lf, from, goal| {
                exploit::walk(world, learned, from, goal).ok().map(|p| p.cost)
            };
            tally_goals(&pairs, 0..goals, stop, &mut cost)?
        }
    };
    Ok(Evaluation {
        states: universe.len(),
        states_visited,
        pairs: tally.pairs,
        exact: tally.exact,
        reached: tally.reached,
        below_truth: tally.below_truth,
        mean_excess: if tally.reached == 0 {
            0.0
        } else {
            tally.excess() / tally.reached as f64
        },
        walks_optimal: tally.walks_optimal,
        walks_reached: tally.walks_reached,
        walks_checked: tally.walks_checked,
    })
}

/// The counts over the goals `goals` (indices into the universe).
fn tally_goals<D: Distance>(
    p: &Pairs<'_, D>,
    goals: std::ops::Range<usize>,
    stop: Option<&AtomicUsize>,
    walk_cost: &mut WalkCost<'_>,
) -> Result<Tally, usize> {
    let stopped = || stop.map_or(0, |f| f.load(Ordering::SeqCst));
    let mut tally = Tally::default();
    let mut walks = GoalWalks::new(p.learned.len());
    let truth_table_rows: Vec<Row> = match p.truth {
        Truth::Table(t) => p
            .universe
            .iter()
            .map(|&s| t.row_of(s).expect("truth covers every state"))
            .collect(),
        Truth::Model(_) => Vec::new(),
    };
    let mut search = match p.truth {
        Truth::Model(model) => Some(model.search()),
        Truth::Table(_) => None,
    };
    // With unit costs, the goals whose truth must be searched are searched
    // many at a time, after the others; integer counts add up the same in
    // any order.
    let batched = match p.truth {
        Truth::Model(model) if model.unit() && D::EXACT_SUMS => Some(model),
        _ => None,
    };
    let mut pending: Vec<usize> = Vec::new();
    let mut column_scratch = Vec::new();
    let mut lined_up = Vec::new();
    for gi in goals {
        match stopped() {
            0 => {}
            why => return Err(why),
        }
        let goal = p.universe[gi];
        let lg = p.learned_rows[gi];
        let goal_pairs = GoalPairs {
            goal,
            lg,
            first_index: gi as u64 * p.universe.len() as u64,
        };
        match (p.truth, &mut search) {
            (Truth::Table(t), _) => {
                let tg = truth_table_rows[gi];
                let truth_at = |fi: usize| t.get(truth_table_rows[fi], tg);
                let row = t.goal_row(tg).0;
                tally_goal(
                    p,
                    &goal_pairs,
                    row,
                    &mut lined_up,
                    truth_at,
                    &mut walks,
                    walk_cost,
                    &mut tally,
                );
            }
            (Truth::Model(_), Some(search)) => {
                let check = match (&p.verifiable, lg) {
                    (Some(v), Some(lg)) => Some(v.check_row(p.learned, lg, &mut column_scratch)),
                    _ => None,
                };
                let verified = check.as_ref().is_some_and(|c| c.consistent);
                if let (true, Some(lg)) = (verified, lg) {
                    // The learned row is the truth.
                    let (learned, rows) = (p.learned, p.learned_rows);
                    let truth_at = |fi: usize| learned.get(rows[fi].expect("verified: all known"), lg);
                    let descends = p.every != u64::MAX && check.is_some_and(|c| c.descends);
                    if descends {
                        // Every best action keeps Bellman's equation, so
                        // each walk comes down the exact distances to the
                        // goal: it arrives, at the truth's cost.
                        tally_exact_row(p, &goal_pairs, lg, &mut tally);
                    } else {
                        tally_pairs(p, &goal_pairs, truth_at, &mut walks, walk_cost, &mut tally);
                    }
                } else if batched.is_some() {
                    pending.push(gi);
                } else {
                    let column = search.truth(goal as usize);
                    tally_searched_goal(
                        p,
                        &goal_pairs,
                        column,
                        &mut lined_up,
                        &mut walks,
                        walk_cost,
                        &mut tally,
                    );
                }
            }
            (Truth::Model(_), None) => unreachable!("a model's truth comes with its search"),
        }
    }
    if let (Some(model), false) = (batched, pending.is_empty()) {
        let mut index = vec![0usize; model.states()];
        let goal_states: Vec<StateId> = pending.iter().map(|&gi| p.universe[gi]).collect();
        for (&gi, &g) in pending.iter().zip(&goal_states) {
            index[g as usize] = gi;
        }
        let mut batch = model.batch_search();
        for goals in model.batches(&goal_states) {
            match stopped() {
                0 => {}
                why => return Err(why),
            }
            batch.solve(&goals);
            for (i, &goal) in goals.iter().enumerate() {
                let gi = index[goal as usize];
                let lg = p.learned_rows[gi];
                let goal_pairs = GoalPairs {
                    goal,
                    lg,
                    first_index: gi as u64 * p.universe.len() as u64,
                };
                let column = batch.truth(i);
                tally_searched_goal(
                    p,
                    &goal_pairs,
                    column,
                    &mut lined_up,
                    &mut walks,
                    walk_cost,
                    &mut tally,
                );
            }
        }
    }
    Ok(tally)
}

/// The pairs toward one goal: its state, learned row, and the index of
/// the pair before its first (pairs are counted in goal-major order).
struct GoalPairs {
    goal: StateId,
    lg: Option<Row>,
    first_index: u64,
}

impl GoalPairs {
    /// The universe's indices of this goal's walked pairs, in order: those
    /// whose index (from 1, goal-major) is a multiple of `every`, visited
    /// directly rather than tested one by one.
    fn walked<D: Distance>(&self, p: &Pairs<'_, D>) -> impl Iterator<Item = usize> {
        let (first, every) = (self.first_index + 1, p.every);
        let end = first + p.universe.len() as u64;
        let start = first.div_ceil(every).checked_mul(every);
        std::iter::successors(start, move |i| i.checked_add(every))
            .take_while(move |&i| i < end)
            .map(move |i| (i - first) as usize)
    }
}

/// Adds the pairs toward one goal to `tally`, as [`tally_pairs`] would, for
/// a learned goal row `lg` that is the truth and whose every best action
/// keeps Bellman's equation (so every walk arrives at the exact cost):
/// every finite entry is a pair reached exactly, and every walked one an
/// optimal walk. One pass over the row, with nothing to compare.
fn tally_exact_row<D: Distance>(p: &Pairs<'_, D>, g: &GoalPairs, lg: Row, tally: &mut Tally) {
    let (column, _) = p.learned.goal_row(lg);
    let entry = |fi: usize| column[p.learned_rows[fi].expect("verified: every state is known")];
    // When the universe is every row of the table, its entries are the
    // whole row, counted front to back.
    let finite = if p.learned_rows.len() == column.len() {
        column.iter().filter(|d| d.is_finite()).count() as u64
    } else {
        (0..p.learned_rows.len())
            .filter(|&fi| entry(fi).is_finite())
            .count() as u64
    };
    // The walked pairs are those whose index (from 1, goal-major) is a
    // multiple of `every`: all of them when every pair is walked (the
    // default), otherwise visited directly rather than tested one by one.
    let walked = if p.every == 1 {
        finite
    } else {
        g.walked(p).filter(|&fi| entry(fi).is_finite()).count() as u64
    };
    tally.pairs += finite;
    tally.reached += finite;
    tally.exact += finite;
    tally.walks_checked += walked;
    tally.walks_reached += walked;
    tally.walks_optimal += walked;
}

/// [`tally_goal`] with a searched truth: `column`, indexed by world state.
fn tally_searched_goal<D: Distance>(
    p: &Pairs<'_, D>,
    g: &GoalPairs,
    column: &[D],
    lined_up: &mut Vec<D>,
    walks: &mut GoalWalks,
    walk_cost: &mut WalkCost<'_>,
    tally: &mut Tally,
) {
    let truth_at = |fi: usize| column[p.universe[fi] as usize];
    tally_goal(p, g, column, lined_up, truth_at, walks, walk_cost, tally);
}

/// [`tally_in_row_order`] where the evaluation counts in row order, else
/// [`tally_pairs`]. `truth_row` is the goal's truth, indexed as the
/// evaluation's [`RowOrder`] says; `truth_at(i)` is the truth from the
/// universe's state `i`.
#[allow(clippy::too_many_arguments)]
fn tally_goal<D: Distance>(
    p: &Pairs<'_, D>,
    g: &GoalPairs,
    truth_row: &[D],
    lined_up: &mut Vec<D>,
    truth_at: impl Fn(usize) -> D,
    walks: &mut GoalWalks,
    walk_cost: &mut WalkCost<'_>,
    tally: &mut Tally,
) {
    match &p.row_order {
        Some(order) => tally_in_row_order(
            p, g, truth_row, order, lined_up, truth_at, walks, walk_cost, tally,
        ),
        None => tally_pairs(p, g, truth_at, walks, walk_cost, tally),
    }
}

/// Adds the pairs toward one goal to `tally`; `truth_at(i)` is the truth
/// from the universe's state `i`. `walks` start afresh for the goal (only
/// goals counted here are walked: an exact row that descends is counted by
/// [`tally_exact_row`] without walks).
fn tally_pairs<D: Distance>(
    p: &Pairs<'_, D>,
    g: &GoalPairs,
    truth_at: impl Fn(usize) -> D,
    walks: &mut GoalWalks,
    walk_cost: &mut WalkCost<'_>,
    tally: &mut Tally,
) {
    if let Some(lg) = g.lg {
        walks.reset(lg);
    }
    for (fi, (&from, &lf)) in p.universe.iter().zip(p.learned_rows).enumerate() {
        let truth = truth_at(fi);
        let t = truth.to_f64();
        let index = g.first_index + fi as u64 + 1;
        if !t.is_finite() {
            continue;
        }
        let walk = index.is_multiple_of(p.every);
        tally.walks_checked += u64::from(walk);
        tally.pairs += 1;
        let (Some(lf), Some(lg)) = (lf, g.lg) else {
            continue;
        };
        let learned = p.learned.get(lf, lg);
        let l = learned.to_f64();
        if !l.is_finite() {
            continue;
        }
        tally.reached += 1;
        let same = same_distance(l, t);
        if same {
            tally.exact += 1;
        } else if l < t {
            tally.below_truth += 1;
        }
        match (learned.parts(), truth.parts()) {
            (Some(l), Some(t)) => {
                tally.excess_parts.0 += i128::from(l.0 - t.0);
                tally.excess_parts.1 += i128::from(l.1 - t.1);
            }
            // An exact pair of reals may differ in its last bits: no excess.
            _ if same => {}
            _ => tally.excess_sum += l - t,
        }
        if !walk {
            continue;
        }
        if let Some(cost) = walk_cost(walks, lf, from, g.goal) {
            tally.walks_reached += 1;
            tally.walks_optimal += u64::from(same_distance(cost, t));
        }
    }
}

#[cfg(test)]
mod tests;
