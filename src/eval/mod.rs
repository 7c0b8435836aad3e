//! Evaluation of a learned table against the world's ground truth, and of
//! Moving AI scenarios against a table ([`scen`]).

pub mod scen;
mod verify;
mod walks;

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
    /// Mean of (learned − true) over reached pairs.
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
        + threads * verify::ModelRows::<D>::bytes(states, actions)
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

/// Whether sums of `D` are exact in any order (integers, and the integer
/// pairs of [`Octile`](crate::distance::Octile)), so that work may be
/// shared or split without changing a result.
pub(crate) fn exact_sums<D: Distance>() -> bool {
    D::NAME != "f64"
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
}

impl Tally {
    fn add(&mut self, o: &Tally) {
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
        Truth::Model(model) if exact_sums::<D>() && states_visited == universe.len() => {
            let rows: Vec<Row> = learned_rows.iter().map(|r| r.expect("all known")).collect();
            Some(verify::LearnedSuccessors::new(model, &universe, rows))
        }
        _ => None,
    };
    let pairs = Pairs {
        learned,
        truth,
        universe: &universe,
        learned_rows: &learned_rows,
        verifiable,
        every,
    };
    // Integer costs add up exactly in any order, so a walk's cost can be
    // shared by every walk through the same state (one pass per goal), and
    // the goals split over the cores. Real costs are summed in walking
    // order, as `exploit::walk` does, and the excesses in goal order.
    let exact = by == WalkBy::Fastest && exact_sums::<D>();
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
            tally.excess_sum / tally.reached as f64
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
    for gi in goals {
        match stopped() {
            0 => {}
            why => return Err(why),
        }
        let goal = p.universe[gi];
        let lg = p.learned_rows[gi];
        if let Some(lg) = lg {
            walks.reset(lg);
        }
        let goal_pairs = GoalPairs {
            goal,
            lg,
            first_index: gi as u64 * p.universe.len() as u64,
        };
        match (p.truth, &mut search) {
            (Truth::Table(t), _) => {
                let tg = truth_table_rows[gi];
                let truth_at = |fi: usize| t.get(truth_table_rows[fi], tg);
                tally_pairs(p, &goal_pairs, truth_at, &mut walks, walk_cost, &mut tally);
            }
            (Truth::Model(_), Some(search)) => {
                let verified = match (&p.verifiable, lg) {
                    (Some(v), Some(lg)) => v.first_inconsistent(p.learned, lg, 0).is_none(),
                    _ => false,
                };
                if let (true, Some(lg)) = (verified, lg) {
                    // The learned row is the truth.
                    let (learned, rows) = (p.learned, p.learned_rows);
                    let truth_at = |fi: usize| learned.get(rows[fi].expect("verified: all known"), lg);
                    let descends = p.every != u64::MAX
                        && p.verifiable
                            .as_ref()
                            .is_some_and(|v| v.best_actions_descend(p.learned, lg));
                    if descends {
                        // Every best action keeps Bellman's equation, so
                        // each walk comes down the exact distances to the
                        // goal: it arrives, at the truth's cost.
                        let mut arrives =
                            |_: &mut GoalWalks, lf: Row, _from, _goal| Some(learned.get(lf, lg).to_f64());
                        tally_pairs(p, &goal_pairs, truth_at, &mut walks, &mut arrives, &mut tally);
                    } else {
                        tally_pairs(p, &goal_pairs, truth_at, &mut walks, walk_cost, &mut tally);
                    }
                } else {
                    let column = search.truth(goal as usize);
                    let truth_at = |fi: usize| column[p.universe[fi] as usize];
                    tally_pairs(p, &goal_pairs, truth_at, &mut walks, walk_cost, &mut tally);
                }
            }
            (Truth::Model(_), None) => unreachable!("a model's truth comes with its search"),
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

/// Adds the pairs toward one goal to `tally`; `truth_at(i)` is the truth
/// from the universe's state `i`.
fn tally_pairs<D: Distance>(
    p: &Pairs<'_, D>,
    g: &GoalPairs,
    truth_at: impl Fn(usize) -> D,
    walks: &mut GoalWalks,
    walk_cost: &mut WalkCost<'_>,
    tally: &mut Tally,
) {
    for (fi, (&from, &lf)) in p.universe.iter().zip(p.learned_rows).enumerate() {
        let t = truth_at(fi).to_f64();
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
        let l = p.learned.get(lf, lg).to_f64();
        if !l.is_finite() {
            continue;
        }
        tally.reached += 1;
        if same_distance(l, t) {
            tally.exact += 1;
        } else if l < t {
            tally.below_truth += 1;
        }
        tally.excess_sum += l - t;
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
mod tests {
    use super::*;
    use crate::baseline::all_pairs_bfs;
    use crate::learn::{ExplorerKind, Learner, Rule, run};
    use crate::rng::SeededRng;
    use rand::SeedableRng;

    /// The shared walks give what walking every pair does, on tables at
    /// every stage of learning, with every rule (the paper rule's tables
    /// break the Lyapunov property's strictness often, which is where
    /// walks fail), on an arm, a grid with walls and a graph with costs.
    #[test]
    fn shared_walks_end_where_walking_ends() {
        let worlds = ["paper-arm:10", "grid:9x9:0.3:2", "grid:6x6:0.2:1:wrap"];
        for spec in worlds {
            let w = crate::world::load(spec).unwrap().world;
            let truth = all_pairs_bfs::<u32, _>(&*w, u128::MAX).unwrap();
            for rule in [Rule::Paper, Rule::Forward, Rule::Bellman] {
                let mut l = Learner::<u32>::new(rule, w.action_count());
                let mut rng = SeededRng::seed_from_u64(11);
                let mut explorer = ExplorerKind::Random.build();
                let mut checked = 0;
                for steps in [30, 200, 1_000, 4_000, 20_000] {
                    run(&*w, &mut l, &mut *explorer, &mut rng, steps, |_| {}).unwrap();
                    for walks in [u64::MAX, 37] {
                        let fast = evaluate_with(
                            &*w,
                            l.table(),
                            Truth::Table(&truth),
                            walks,
                            None,
                            WalkBy::Fastest,
                            None,
                        );
                        let slow = evaluate_with(
                            &*w,
                            l.table(),
                            Truth::Table(&truth),
                            walks,
                            None,
                            WalkBy::Walking,
                            None,
                        );
                        assert_eq!(fast, slow, "{spec} {} after {steps} more steps", rule.name());
                        checked += fast.unwrap().walks_checked;
                    }
                }
                assert!(checked > 0);
            }
        }
        // A table of another world: walks fail on the way.
        let a = crate::world::load("grid:7x7:0.2:3").unwrap().world;
        let b = crate::world::load("grid:7x7:0.2:4").unwrap().world;
        let foreign = all_pairs_bfs::<u16, _>(&*b, u128::MAX).unwrap();
        let truth = all_pairs_bfs::<u16, _>(&*a, u128::MAX).unwrap();
        let fast = evaluate_with(
            &*a,
            &foreign,
            Truth::Table(&truth),
            u64::MAX,
            None,
            WalkBy::Fastest,
            None,
        )
        .unwrap();
        let slow = evaluate_with(
            &*a,
            &foreign,
            Truth::Table(&truth),
            u64::MAX,
            None,
            WalkBy::Walking,
            None,
        )
        .unwrap();
        assert_eq!(fast, slow);
        assert!(
            fast.walks_reached < fast.walks_checked,
            "some walks fail: {fast:?}"
        );
    }

    /// Hand-made tables where a step keeps the distance (the walk must
    /// fail there), has no action, or leaves the table.
    #[test]
    fn shared_walks_fail_where_walking_fails() {
        use crate::world::World as _;
        let w = crate::world::GraphWorld::parse("a x b\nb x c\nc x d\nd x d\n", "line").unwrap();
        let truth = all_pairs_bfs::<u16, _>(&w, u128::MAX).unwrap();
        let [a, b, c, d] = ["a", "b", "c", "d"].map(|s| w.state_by_label(s).unwrap());
        // (from, goal, distance, best action)
        type Entry = (StateId, StateId, u16, Option<usize>);
        let cases: [&[Entry]; 3] = [
            // a -> b keeps the distance 2: fails (and so does every walk through a).
            &[(a, d, 2, Some(0)), (b, d, 2, Some(0)), (c, d, 1, Some(0))],
            // b has a distance but no action.
            &[(a, d, 3, Some(0)), (b, d, 2, None), (c, d, 1, Some(0))],
            // Every step decreases: walks reach d, through the shared part.
            &[
                (a, d, 3, Some(0)),
                (b, d, 2, Some(0)),
                (c, d, 1, Some(0)),
                (d, d, 1, Some(0)),
            ],
        ];
        for (i, entries) in cases.iter().enumerate() {
            let mut t = Table::<u16>::with_states(1, &[a, b, c, d], u128::MAX).unwrap();
            for &(s, g, dist, action) in entries.iter() {
                let (rs, rg) = (t.row_of(s).unwrap(), t.row_of(g).unwrap());
                t.set(rs, rg, dist, action);
            }
            let fast = evaluate_with(
                &w,
                &t,
                Truth::Table(&truth),
                u64::MAX,
                None,
                WalkBy::Fastest,
                None,
            )
            .unwrap();
            let slow = evaluate_with(
                &w,
                &t,
                Truth::Table(&truth),
                u64::MAX,
                None,
                WalkBy::Walking,
                None,
            )
            .unwrap();
            assert_eq!(fast, slow, "case {i}");
        }
    }

    #[test]
    fn a_stop_ends_an_evaluation_and_no_stop_changes_nothing() {
        let w = crate::world::load("paper-arm:12").unwrap().world;
        let truth = all_pairs_bfs::<u16, _>(&*w, u128::MAX).unwrap();
        let mut l = Learner::<u16>::new(Rule::Paper, w.action_count());
        let mut rng = SeededRng::seed_from_u64(3);
        run(
            &*w,
            &mut l,
            &mut *ExplorerKind::Random.build(),
            &mut rng,
            3_000,
            |_| {},
        )
        .unwrap();
        for walks in [0, 50, u64::MAX] {
            let want = evaluate_sampled(&*w, l.table(), &truth, walks);
            assert!(
                want.pairs > 0 && want.exact < want.pairs,
                "a partly learned table"
            );
            let flag = AtomicUsize::new(0);
            assert_eq!(
                evaluate_unless_stopped(&*w, l.table(), &truth, walks, Some(&flag)),
                Ok(want)
            );
        }
        let flag = AtomicUsize::new(15);
        assert_eq!(
            evaluate_unless_stopped(&*w, l.table(), &truth, 0, Some(&flag)),
            Err(15)
        );
    }

    /// Learned tables at every stage of learning, of every rule, in worlds
    /// of unit, integer and real costs.
    fn learning_stages(
        spec: &str,
        explorer: ExplorerKind,
        mut at: impl FnMut(&dyn Model, &Learner<u32>, &Learner<f64>),
    ) {
        let w = crate::world::load(spec).unwrap().world;
        for rule in [Rule::Paper, Rule::Forward, Rule::Model] {
            let mut a = Learner::<u32>::new(rule, w.action_count());
            let mut b = Learner::<f64>::new(rule, w.action_count());
            let (mut ra, mut rb) = (SeededRng::seed_from_u64(5), SeededRng::seed_from_u64(5));
            let (mut ea, mut eb) = (explorer.build(), explorer.build());
            for steps in [0, 1, 30, 300, 3_000, 30_000] {
                run(&*w, &mut a, &mut *ea, &mut ra, steps, |_| {}).unwrap();
                run(&*w, &mut b, &mut *eb, &mut rb, steps, |_| {}).unwrap();
                a.refresh();
                b.refresh();
                at(&*w, &a, &b);
            }
        }
    }

    /// Evaluating against the model (verifying rows, searching the rest, on
    /// one thread or two) gives what evaluating against the whole truth
    /// table gives, on learned tables, foreign tables and the truth itself.
    #[test]
    fn evaluating_against_the_model_equals_evaluating_against_the_truth() {
        for spec in [
            "paper-arm:10",
            "grid:9x9:0.3:2",
            "grid:6x6:0.2:1:wrap",
            "paper-graph",
        ] {
            let w = crate::world::load(spec).unwrap().world;
            let truth32 = all_pairs_bfs::<u32, _>(&*w, u128::MAX).unwrap();
            let truth64 = all_pairs_bfs::<f64, _>(&*w, u128::MAX).unwrap();
            let model32 = verify::ModelRows::new(&*w).unwrap();
            let model64 = verify::ModelRows::new(&*w).unwrap();
            let mut exact_seen = false;
            learning_stages(spec, ExplorerKind::Random, |w, a, b| {
                for walks in [0, 37, u64::MAX] {
                    let want = evaluate_sampled(w, a.table(), &truth32, walks);
                    for threads in [1, 2] {
                        let got = evaluate_with(
                            w,
                            a.table(),
                            Truth::Model(&model32),
                            walks,
                            None,
                            WalkBy::Fastest,
                            Some(threads),
                        );
                        assert_eq!(got, Ok(want.clone()), "{spec} u32, {threads} threads");
                    }
                    let want = evaluate_sampled(w, b.table(), &truth64, walks);
                    let got = evaluate_with(
                        w,
                        b.table(),
                        Truth::Model(&model64),
                        walks,
                        None,
                        WalkBy::Fastest,
                        Some(2),
                    );
                    assert_eq!(got, Ok(want), "{spec} f64");
                }
                exact_seen |= evaluate(w, a.table(), &truth32, false).is_exact();
            });
            assert!(exact_seen, "{spec}: some stage is exact");
            assert!(
                evaluate_world(&*w, &truth32, 0, None)
                    .unwrap()
                    .unwrap()
                    .is_exact()
            );
        }
        // A table of another world: verification fails, the search decides.
        let a = crate::world::load("grid:7x7:0.2:3").unwrap().world;
        let b = crate::world::load("grid:7x7:0.2:4").unwrap().world;
        let foreign = all_pairs_bfs::<u16, _>(&*b, u128::MAX).unwrap();
        let truth = all_pairs_bfs::<u16, _>(&*a, u128::MAX).unwrap();
        let want = evaluate(&*a, &foreign, &truth, true);
        assert!(!want.is_exact() && want.below_truth > 0, "{want:?}");
        assert_eq!(evaluate_world(&*a, &foreign, u64::MAX, None).unwrap(), Some(want));
        // Exact distances with a best action that does not come down: the
        // walks through it are walked, and fail.
        let mut wrong = truth.clone();
        let (g, s) = (wrong.row_of(10).unwrap(), wrong.row_of(11).unwrap());
        let off = (0..a.action_count())
            .find(|&x| Some(x) != wrong.best(s, g))
            .unwrap();
        let d = wrong.get(s, g);
        wrong.set(s, g, d, Some(off));
        let want = evaluate(&*a, &wrong, &truth, true);
        assert!(
            want.is_exact() && want.walks_optimal < want.walks_checked,
            "{want:?}"
        );
        assert_eq!(evaluate_world(&*a, &wrong, u64::MAX, None).unwrap(), Some(want));
        // A stop is seen.
        let flag = AtomicUsize::new(2);
        assert_eq!(evaluate_world(&*a, &truth, 0, Some(&flag)).unwrap(), None);
    }

    /// The incremental check says "exact" exactly when the evaluation does,
    /// checked after every stage of learning, whichever way it gets there.
    #[test]
    fn the_exactness_check_agrees_with_the_evaluation() {
        // (grid:24x24:0.1:1 has over 512 states: the check splits over threads.)
        for spec in [
            "paper-arm:10",
            "grid:9x9:0.3:2",
            "paper-graph",
            "grid:24x24:0.1:1",
        ] {
            let w = crate::world::load(spec).unwrap().world;
            let truth32 = all_pairs_bfs::<u32, _>(&*w, u128::MAX).unwrap();
            let truth64 = all_pairs_bfs::<f64, _>(&*w, u128::MAX).unwrap();
            let mut checks: Option<(ExactnessCheck<u32>, ExactnessCheck<f64>)> = None;
            let mut last_rule_steps = 0;
            let mut verdicts = [0usize; 2];
            learning_stages(spec, ExplorerKind::Frontier, |w, a, b| {
                if a.steps() < last_rule_steps || checks.is_none() {
                    // A new rule's learner: a new check.
                    checks = Some((ExactnessCheck::new(w).unwrap(), ExactnessCheck::new(w).unwrap()));
                }
                last_rule_steps = a.steps();
                let (ca, cb) = checks.as_mut().unwrap();
                let want = evaluate(w, a.table(), &truth32, false).is_exact();
                assert_eq!(
                    ca.check(w, a.table(), None).map(|e| e.is_some()),
                    Ok(want),
                    "{spec} u32 at {}",
                    a.steps()
                );
                let want64 = evaluate(w, b.table(), &truth64, false).is_exact();
                assert_eq!(
                    cb.check(w, b.table(), None).map(|e| e.is_some()),
                    Ok(want64),
                    "{spec} f64 at {}",
                    b.steps()
                );
                if want {
                    // Once exact, the check's evaluation is the evaluation's.
                    assert_eq!(
                        ca.check(w, a.table(), None),
                        Ok(Some(evaluate(w, a.table(), &truth32, false)))
                    );
                    assert_eq!(
                        cb.check(w, b.table(), None),
                        Ok(Some(evaluate(w, b.table(), &truth64, false)))
                    );
                }
                verdicts[usize::from(want)] += 1;
            });
            assert!(
                verdicts[0] > 0 && verdicts[1] > 0,
                "{spec}: both verdicts seen {verdicts:?}"
            );
        }
    }
}
