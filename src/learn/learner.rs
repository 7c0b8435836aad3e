//! The model-free learner: its memory, its walk and its update on each
//! transition.

use super::consolidate::consolidate_table;
use super::kernels::{BLOCK, Mirror, RowPass, backup_row, update_row};
use super::memory::{Counts, Derived, PairMemory, RowMemory};
use super::rule::Rule;
#[cfg(doc)]
use super::{ExplorerKind, run};
use crate::baseline::bfs::{NO_EDGE, solve_from_successors};
use crate::distance::Distance;
use crate::error::{Error, Result};
use crate::table::{NO_ACTION, Row, Table};
#[cfg(doc)]
use crate::world::World;
use crate::world::{ActionId, StateId, Step};

/// A model-free all-pairs learner.
///
/// # Examples
/// ```
/// use asad::{learn::{Learner, Rule, ExplorerKind}, world, SeededRng};
/// use rand::SeedableRng;
///
/// let w = world::load("paper-graph").unwrap().world;
/// let mut rng = SeededRng::seed_from_u64(7);
/// let mut learner = Learner::<u16>::new(Rule::Bellman, w.action_count());
/// let mut explorer = ExplorerKind::Random.build();
/// asad::learn::run(&*w, &mut learner, &mut *explorer, &mut rng, 500, |_| {}).unwrap();
/// let (a, e) = (w.state_by_label("A").unwrap(), w.state_by_label("E").unwrap());
/// assert_eq!(learner.table().distance(a, e), Some(1));
/// ```
#[derive(Clone, Debug)]
pub struct Learner<D: Distance> {
    // Visible to the crate for checkpoints (`crate::train::checkpoint`),
    // which save every group but `derived` and rebuild that on load.
    pub(crate) rule: Rule,
    pub(crate) table: Table<D>,
    /// The current state's row, once a walk has begun.
    pub(crate) current: Option<Row>,
    pub(crate) rows: RowMemory<D>,
    pub(crate) pairs: PairMemory<D>,
    pub(crate) counts: Counts,
    pub(crate) derived: Derived<D>,
    /// [`Rule::Model`] only: the observed transition of each (row, action),
    /// `(NO_EDGE, _)` where not yet tried.
    pub(crate) observed: Vec<(u32, D)>,
    pub(crate) consolidate_when_all_tried: bool,
    /// The world is fixed and deterministic (set by its driver, never saved):
    /// a consolidation once everything was tried makes the table final.
    pub(crate) fixed_world: bool,
}

impl<D: Distance> Learner<D> {
    /// A learner that knows nothing yet but how many actions there are.
    pub fn new(rule: Rule, action_count: usize) -> Self {
        let mut table = Table::new(action_count);
        // The backward backup writes the table at a stride.
        table.use_huge_pages(rule.backward());
        Learner {
            rule,
            table,
            current: None,
            rows: RowMemory::default(),
            pairs: PairMemory::default(),
            counts: Counts::default(),
            derived: Derived::default(),
            observed: Vec::new(),
            consolidate_when_all_tried: false,
            fixed_world: false,
        }
    }

    /// Consolidate ([`consolidate`](Self::consolidate)) automatically each
    /// time the last untried (known state, action) pair is tried. At that
    /// moment every transition the walk can reach has been observed, so one
    /// pass makes the table exact — without storing any transition.
    /// Off by default, so that a rule on its own is measured as it is.
    pub fn with_consolidation(mut self, when_all_tried: bool) -> Self {
        self.consolidate_when_all_tried = when_all_tried;
        self
    }

    /// Tells the learner that its world is fixed and deterministic, as a
    /// built-in world or a world file is (not a Gymnasium environment, whose
    /// dynamics the learner cannot know). Then, once a consolidation has run
    /// with every action of every known state tried, the table is the exact
    /// solution ([`exact_by_construction`](Self::exact_by_construction)) and
    /// no later step can improve it, so the steps after that only keep the
    /// learner's memory (time since each visit, last actions) and read no
    /// table row: the same results, at a fraction of the cost. Off by default.
    pub fn in_a_fixed_world(mut self, fixed: bool) -> Self {
        self.fixed_world = fixed;
        self
    }

    /// Whether [`with_consolidation`](Self::with_consolidation) is on.
    pub fn consolidates(&self) -> bool {
        self.consolidate_when_all_tried
    }

    /// Pre-allocates room for `states` states (an optimisation only).
    pub fn reserve(&mut self, states: usize) {
        self.table.reserve(states);
    }

    /// Makes room for a walk to arrive at `state`, failing cleanly: when
    /// `state` is new and the table must grow for it, checks that the
    /// learner grown (table, the backward rules' copy of it, the row index
    /// by state id) stays within `limit()` bytes, then allocates the table.
    /// [`observe`](Self::observe) does this itself with no limit; a driver
    /// whose environment may reveal ever more states (one that is not a
    /// [`World`](crate::World) of known size) calls it with the memory
    /// limit before each `observe` and
    /// [`begin_episode`](Self::begin_episode). `limit` is called only when
    /// something must grow.
    ///
    /// # Errors
    /// [`Error::TooLarge`] over the limit, [`Error::OutOfMemory`] where the
    /// system refuses the memory; the learner is unchanged.
    pub fn make_room_for(&mut self, state: StateId, limit: impl FnOnce() -> u128) -> Result<()> {
        if self.table.row_of(state).is_some() {
            return Ok(());
        }
        let (capacity, index) = self.table.growth_for(state);
        if capacity.is_none() && index.is_none() {
            return Ok(());
        }
        let states = capacity.unwrap_or(self.table.stride());
        let index_len = index.unwrap_or(0).max(state as usize + 1);
        let bytes = super::learner_bytes::<D>(self.rule, states) + 4 * index_len as u128;
        let limit = limit();
        if bytes > limit {
            return Err(Error::TooLarge {
                states: states.max(self.table.len() + 1),
                bytes,
                limit,
            });
        }
        self.table.try_make_room_for(state)?;
        if capacity.is_some() && self.rule.backward() {
            // The copy is rebuilt at the new stride as the state arrives.
            let pairs = states as u128 * states as u128;
            crate::memory::check_grantable(
                "a learner's source-major copy of its table",
                pairs * D::BYTES as u128,
            )?;
        }
        Ok(())
    }

    /// The update rule.
    pub fn rule(&self) -> Rule {
        self.rule
    }

    /// The learned table.
    pub fn table(&self) -> &Table<D> {
        &self.table
    }

    /// Consumes the learner, returning its table.
    pub fn into_table(self) -> Table<D> {
        self.table
    }

    /// Transitions observed so far.
    pub fn steps(&self) -> u64 {
        self.counts.steps
    }

    /// Transitions observed since the table last improved.
    pub fn steps_since_improvement(&self) -> u64 {
        self.counts.steps - self.counts.last_improvement
    }

    /// The world state the agent is in, once a walk has begun.
    pub fn current_state(&self) -> Option<StateId> {
        self.current.map(|r| self.table.state(r))
    }

    /// The current state's row, once a walk has begun.
    pub fn current_row(&self) -> Option<Row> {
        self.current
    }

    /// The action last taken in a row's state.
    pub fn last_action(&self, row: Row) -> Option<ActionId> {
        match self.rows.last_action[row] {
            NO_ACTION => None,
            a => Some(a as ActionId),
        }
    }

    /// Times `action` has been tried in a row's state (saturating at `u32::MAX`).
    pub fn tried(&self, row: Row, action: ActionId) -> u32 {
        self.pairs.tried[row * self.table.action_count() + action]
    }

    /// Fraction of (known state, action) pairs tried at least once: a
    /// convergence signal that needs no ground truth. States marked
    /// [terminal](Self::mark_terminal) have no actions to try and do not count.
    pub fn fraction_tried(&self) -> f64 {
        let total = self.pairs_to_try();
        if total == 0 {
            0.0
        } else {
            self.counts.pairs_tried as f64 / total as f64
        }
    }

    /// (known state, action) pairs there are to try: those of states not
    /// marked terminal.
    fn pairs_to_try(&self) -> u64 {
        ((self.table.len() - self.counts.terminal_count) * self.table.action_count()) as u64
    }

    /// Marks the current state as terminal: the episode ended on arriving
    /// there (a Gymnasium `terminated`, such as FrozenLake's holes), so no
    /// action can be tried in it. Without this, such a state would look
    /// unexplored forever: [`ExplorerKind::Frontier`] would keep heading for
    /// it, and [`fraction_tried`](Self::fraction_tried) (and so
    /// [consolidation](Self::with_consolidation)) would never reach 1. Call
    /// [`begin_episode`](Self::begin_episode) next. If the walk does later
    /// take an action there after all, the mark is dropped.
    ///
    /// A truncated episode (a time limit) is not terminal: its last state
    /// has actions like any other, so just begin the next episode.
    ///
    /// # Errors
    /// [`Error::NoWalk`] if no walk has begun.
    pub fn mark_terminal(&mut self) -> Result<()> {
        let row = self.current.ok_or(Error::NoWalk {
            call: "mark_terminal",
        })?;
        if !self.rows.terminal[row] {
            self.rows.terminal[row] = true;
            self.derived.untried.set(row, false);
            self.counts.terminal_count += 1;
            self.consolidate_if_all_tried();
        }
        Ok(())
    }

    /// Whether a row is marked [terminal](Self::mark_terminal).
    pub fn is_terminal(&self, row: Row) -> bool {
        self.rows.terminal[row]
    }

    fn consolidate_if_all_tried(&mut self) {
        if self.consolidate_when_all_tried && self.counts.pairs_tried == self.pairs_to_try() {
            self.consolidate();
            // Real sums: a later walk may find the same path summed in
            // another order, an ulp shorter, and the rule would record it.
            self.derived.closed = self.fixed_world && self.counts.terminal_count == 0 && D::EXACT_SUMS;
        }
    }

    /// Whether the table is, by construction, the exact solution of its
    /// [fixed](Self::in_a_fixed_world) world: it was
    /// [consolidated](Self::with_consolidation) once every action of every
    /// known state had been tried, so every transition there is had been
    /// seen. (False after a checkpoint is loaded: it is not saved.)
    pub fn exact_by_construction(&self) -> bool {
        self.derived.closed
    }

    /// Consolidation: rewrites the table, from the table alone, as the
    /// shortest paths over every transition observed so far — exactly what
    /// the model-based oracle knows. Returns whether anything improved.
    ///
    /// Why it needs no stored transitions: an entry whose distance equals the
    /// cost of its own best action, `d[x][y] == c(x, best[x][y])`, can only be
    /// a one-step path, so it *is* an observed transition; and every
    /// transition that lies on a shortest observed path shows up this way (a
    /// shorter way round would contradict its being shortest). So one
    /// BFS/Dijkstra per goal over those entries gives the closure that
    /// Floyd–Warshall over the whole table would, in O(N²·A) instead of O(N³).
    /// The only memory it uses beyond the table is each (state, action)'s
    /// observed cost, O(N·A).
    pub fn consolidate(&mut self) -> bool {
        let improved = consolidate_table(
            &mut self.table,
            &self.pairs.action_cost,
            self.counts.all_unit_costs,
        );
        if improved {
            self.table_rewritten();
        }
        improved
    }

    /// [`Rule::Model`]: recomputes the table by all-pairs search over the
    /// observed transitions. Other rules: nothing to do. Call it before
    /// reading the table of a model learner; [`run`] calls it at the end.
    pub fn refresh(&mut self) {
        if self.rule == Rule::Model {
            let unit = self
                .observed
                .iter()
                .all(|e| e.0 == NO_EDGE || e.1.to_f64() == 1.0);
            solve_from_successors(&mut self.table, &self.observed, unit);
            self.table_rewritten();
        }
    }

    /// Rebuilds what the learner derives from the table (the block bounds,
    /// and the backward rules' mirror) at the table's current stride.
    pub(crate) fn rebuild_derived(&mut self) {
        self.derived
            .rebuild(&self.table, &self.rows.since, self.rule.backward());
        let a_count = self.table.action_count();
        self.derived
            .untried
            .rebuild(&self.pairs.tried, &self.rows.terminal, a_count);
    }

    /// Records in [`Derived::untried`] whether `row` has actions left to try.
    fn note_untried(&mut self, row: Row) {
        let a = self.table.action_count();
        let untried = !self.rows.terminal[row] && self.pairs.tried[row * a..(row + 1) * a].contains(&0);
        self.derived.untried.set(row, untried);
    }

    /// After a wholesale rewrite every row may have changed.
    fn table_rewritten(&mut self) {
        self.rebuild_derived();
        self.rows.row_changed.fill(self.counts.steps);
        self.rows.dirty.fill(0);
        self.counts.last_improvement = self.counts.steps;
    }

    /// Starts (or restarts) a walk in `state`: an episode boundary.
    ///
    /// A restart is a teleport, and the agent did not walk it, so no path is
    /// recorded across it: every state's time since its last visit is
    /// forgotten, which keeps the paper update from crediting a walked
    /// segment that runs through the reset, and the backups of the other
    /// rules only ever combine observed transitions. Everything learned
    /// before stays. Episodic environments call this on every reset (for a
    /// Gymnasium environment: after `terminated` or `truncated`, with the
    /// observation `reset` returns); [`run`] calls it once, at
    /// [`World::start_state`], if no walk has begun.
    ///
    /// # Examples
    /// A line `a → b → c` that stays at `c`; after walking it, the agent is
    /// put back at `a`. Had the reset counted as a step, arriving at `b`
    /// would record a path `c → b` that the world does not have.
    /// ```
    /// use asad::{World, learn::{Learner, Rule}, world::GraphWorld};
    /// let w = GraphWorld::parse("a go b\nb go c\nc go c\n", "line").unwrap();
    /// let [a, b, c] = ["a", "b", "c"].map(|s| w.state_by_label(s).unwrap());
    /// let mut learner = Learner::<u16>::new(Rule::Bellman, 1);
    /// learner.begin_episode(a);
    /// for _ in 0..2 {
    ///     let state = learner.current_state().unwrap();
    ///     learner.observe(0, w.step(state, 0)).unwrap();
    /// }
    /// learner.begin_episode(a); // the teleport c ⇒ a
    /// learner.observe(0, w.step(a, 0)).unwrap();
    /// assert_eq!(learner.table().distance(a, c), Some(2));
    /// assert_eq!(learner.table().distance(c, b), Some(u16::MAX)); // unknown: no such path
    /// ```
    pub fn begin_episode(&mut self, state: StateId) {
        self.rows.since.fill(D::INFINITY);
        self.derived.since_min.fill(D::INFINITY);
        let row = self.arrive(state);
        self.rows.since[row] = D::ZERO;
        self.derived.since_min[row / BLOCK] = D::ZERO;
        self.current = Some(row);
    }

    fn arrive(&mut self, state: StateId) -> Row {
        let row = self.table.insert(state);
        if row == self.rows.since.len() {
            self.rows.push();
            if row.is_multiple_of(BLOCK) {
                self.derived.since_min.push(D::INFINITY);
            }
            let a_count = self.table.action_count();
            self.pairs.push_row(a_count);
            self.derived.untried.set(row, a_count > 0);
            if self.table.stride() != self.derived.stride {
                self.rebuild_derived();
            } else if (row + 1).is_multiple_of(BLOCK) {
                // The last block just filled up. Bounds on it were taken
                // over fewer sources (and ignored, see `update_row_portable`);
                // from now on they count.
                let b = row / BLOCK;
                for g in 0..row {
                    self.derived.block_max[g * self.derived.block_stride + b] = D::INFINITY;
                }
            }
            if self.rule == Rule::Model {
                self.observed
                    .extend(std::iter::repeat_n((NO_EDGE, D::INFINITY), a_count));
            }
        }
        row
    }

    /// Records one transition: the agent, in its current state, took `action`,
    /// which took `step.cost` and led to `step.to`.
    ///
    /// # Errors
    /// [`Error::NoWalk`] if no walk has begun, [`Error::ActionOutOfRange`],
    /// [`Error::CostNotStorable`] if the distance type `D` cannot hold
    /// the cost, or [`Error::OutOfMemory`] if the system refuses the memory
    /// the table must grow by for a new state (the learner is unchanged).
    pub fn observe(&mut self, action: ActionId, step: Step) -> Result<()> {
        // (`let else`, not `ok_or`: an error built on every step, then
        // dropped, costs even when unused.)
        let Some(from) = self.current else {
            return Err(Error::NoWalk { call: "observe" });
        };
        if action >= self.table.action_count() {
            return Err(Error::ActionOutOfRange {
                action,
                actions: self.table.action_count(),
            });
        }
        let Some(cost) = D::from_cost(step.cost) else {
            return Err(Error::CostNotStorable {
                cost: step.cost,
                distance: D::NAME,
            });
        };
        self.make_room_for(step.to, || u128::MAX)?;
        self.counts.steps += 1;
        self.rows.last_action[from] = action as u8;
        let was_terminal = self.rows.terminal[from];
        if was_terminal {
            self.rows.terminal[from] = false;
            self.counts.terminal_count -= 1;
        }
        let to = self.arrive(step.to);
        let edge = from * self.table.action_count() + action;
        let first_try = self.pairs.tried[edge] == 0;
        if first_try {
            self.counts.pairs_tried += 1;
        }
        self.pairs.tried[edge] = self.pairs.tried[edge].saturating_add(1);
        if first_try || was_terminal {
            self.note_untried(from);
        }
        self.pairs.action_cost[edge] = cost;
        self.counts.all_unit_costs &= cost.to_f64() == 1.0;
        if self.rule == Rule::Model {
            self.observed[edge] = (to as u32, cost);
        }
        self.paper_update(from, to, cost);
        self.rows.since[to] = D::ZERO;
        self.derived.since_min[to / BLOCK] = D::ZERO;
        if self.rule.backward() {
            self.bellman_backup(from, action, cost, to);
        }
        self.current = Some(to);
        if first_try {
            self.consolidate_if_all_tried();
        }
        Ok(())
    }

    /// On arrival at `goal` from `from` by an action costing `cost`: every
    /// state visited in this episode records the time since its last visit,
    /// and the action it took then, if shorter. `goal`'s own counter still
    /// runs from its previous visit, so the diagonal gets the cycle length.
    /// With [`Rule::Forward`] the same pass also relaxes through `from`.
    #[inline]
    fn paper_update(&mut self, from: Row, goal: Row, cost: D) {
        let n = self.table.len();
        let forward = self.rule.forward() && from != goal;
        let (dist, best, via_d, via_b) = self.table.goal_rows_mut(goal, if forward { from } else { goal });
        let bs = self.derived.block_stride;
        let pass = RowPass {
            dist,
            best,
            since: &mut self.rows.since[..n],
            last: &self.rows.last_action[..n],
            dirty: &mut self.rows.dirty[..],
            via_d,
            via_b,
            goal,
            block_max: &mut self.derived.block_max[goal * bs..goal * bs + bs],
            since_min: &mut self.derived.since_min[..],
            mirror: Mirror {
                rows: &mut self.derived.mirror,
                stride: self.derived.mirror_stride,
                column: goal,
            },
            settled: self.derived.closed,
        };
        let improved = match (self.rule.backward(), forward) {
            (false, false) => update_row::<D, false, false>(pass, cost),
            (true, false) => update_row::<D, true, false>(pass, cost),
            (false, true) => update_row::<D, false, true>(pass, cost),
            (true, true) => update_row::<D, true, true>(pass, cost),
        };
        if improved {
            self.counts.last_improvement = self.counts.steps;
        }
    }

    /// One-step backup `d[from][g] ← min(d[from][g], cost + d[to][g])` for
    /// every goal `g`.
    fn bellman_backup(&mut self, from: Row, action: ActionId, cost: D, to: Row) {
        let edge = from * self.table.action_count() + action;
        if self.rows.dirty[to] != 0 {
            self.rows.dirty[to] = 0;
            self.rows.row_changed[to] = self.counts.steps;
        }
        if self.rows.row_changed[to] < self.pairs.backed_up[edge] {
            return;
        }
        // A self-loop cannot shorten anything: costs are positive.
        let improved = from != to && {
            let n = self.table.len();
            let stride = self.table.stride();
            let ms = self.derived.mirror_stride;
            let (dist, best) = self.table.raw_mut();
            let (m_from, m_to) = crate::table::split_rows(&mut self.derived.mirror, from * ms, to * ms, n);
            backup_row(m_from, m_to, dist, best, stride, from, action as u8, cost)
        };
        self.pairs.backed_up[edge] = self.counts.steps + 1;
        if improved {
            self.rows.dirty[from] = 1;
            self.counts.last_improvement = self.counts.steps;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::kernels::min_of;
    use super::super::{ExplorerKind, run};
    use super::*;
    use crate::rng::SeededRng;
    use crate::world;
    use rand::SeedableRng;

    /// What the learner derives from its table and counters must agree with
    /// them: the mirror entry for entry, the block bounds from above, the
    /// per-block smallest time-since exactly.
    fn assert_derived_consistent<D: Distance>(l: &Learner<D>, what: &str) {
        let n = l.table.len();
        for g in 0..n {
            let (dist, _) = l.table.goal_row(g);
            // Only full blocks' bounds are kept (and used).
            for (b, chunk) in dist.chunks_exact(BLOCK).enumerate() {
                let bound = l.derived.block_max[g * l.derived.block_stride + b];
                assert!(
                    chunk.iter().all(|&d| d <= bound),
                    "{what}: goal {g} block {b} above its bound"
                );
            }
            if l.rule.backward() {
                for (s, &d) in dist.iter().enumerate() {
                    assert_eq!(
                        l.derived.mirror[s * l.derived.mirror_stride + g],
                        d,
                        "{what}: mirror of {s} -> {g}"
                    );
                }
            }
        }
        for (b, chunk) in l.rows.since.chunks(BLOCK).enumerate() {
            assert_eq!(
                l.derived.since_min[b],
                min_of(chunk),
                "{what}: smallest time-since of block {b}"
            );
        }
    }

    #[test]
    fn a_walk_that_keeps_finding_states_is_held_to_a_memory_limit() {
        // An environment driven through `observe` (Python, Gymnasium) may
        // reveal ever more states; the table grew without a bound, and
        // memory the system refused aborted the process.
        for rule in [Rule::Forward, Rule::Bellman] {
            let mut l = Learner::<u16>::new(rule, 1);
            l.begin_episode(0);
            let limit = super::super::learner_bytes::<u16>(rule, 12) + 4 * 100;
            let mut refused = None;
            for s in 1..100 {
                l.make_room_for(s, || limit)
                    .map_err(|e| refused = Some((s, e)))
                    .ok();
                if refused.is_some() {
                    break;
                }
                l.observe(0, Step { to: s, cost: 1.0 }).unwrap();
            }
            // 8 rows fit, then 12; 18 do not.
            let (s, e) = refused.expect("a limit");
            assert_eq!(s, 12, "{rule:?}");
            assert!(matches!(e, Error::TooLarge { states: 18, .. }), "{e}");
            assert!(e.to_string().contains("more than the limit of"), "{e}");
            // Unchanged: it goes on where it was, and known states need nothing.
            assert_eq!((l.table().len(), l.steps()), (12, 11));
            l.make_room_for(3, || 0).unwrap();
            l.observe(0, Step { to: 3, cost: 1.0 }).unwrap();
            assert_eq!(l.table().distance(0, 3), Some(3));
            // A state id whose row index alone is over the limit.
            let e = l.make_room_for(u32::MAX - 1, || limit).unwrap_err();
            assert!(matches!(e, Error::TooLarge { .. }), "{e}");
        }
    }

    #[test]
    fn derived_state_follows_growth_episodes_and_consolidation() {
        let w = world::load("grid:20x20:0.25:3").unwrap().world;
        for rule in [Rule::Paper, Rule::Forward, Rule::Bellman, Rule::Both, Rule::Model] {
            for consolidate in [false, true] {
                let what = format!("{} consolidate={consolidate}", rule.name());
                let mut l = Learner::<u16>::new(rule, w.action_count()).with_consolidation(consolidate);
                let mut rng = SeededRng::seed_from_u64(5);
                let mut ex = ExplorerKind::Frontier.build();
                for episode in 0..6 {
                    run(&*w, &mut l, &mut *ex, &mut rng, 1_500, |_| {}).unwrap();
                    assert_derived_consistent(&l, &format!("{what} episode {episode}"));
                    l.begin_episode(w.start_state(&mut rng));
                    assert_derived_consistent(&l, &format!("{what} after reset {episode}"));
                }
            }
        }
    }

    /// In a fixed world the steps after the closing consolidation read no
    /// table row, and change nothing: the table, the counters, the last
    /// actions and every count are what a learner that keeps updating has,
    /// at every stage, for every rule that consolidates.
    #[test]
    fn a_settled_table_skips_work_and_changes_nothing() {
        let w = world::load("grid:12x12:0.2:3").unwrap().world;
        for rule in [Rule::Paper, Rule::Forward, Rule::Bellman, Rule::Both] {
            let learner = || Learner::<u16>::new(rule, w.action_count()).with_consolidation(true);
            let mut settled = learner().in_a_fixed_world(true);
            let mut plain = learner();
            let (mut ra, mut rb) = (SeededRng::seed_from_u64(6), SeededRng::seed_from_u64(6));
            let (mut ea, mut eb) = (ExplorerKind::Frontier.build(), ExplorerKind::Frontier.build());
            let mut closed_at = None;
            for stage in 0..40 {
                run(&*w, &mut settled, &mut *ea, &mut ra, 250, |_| {}).unwrap();
                run(&*w, &mut plain, &mut *eb, &mut rb, 250, |_| {}).unwrap();
                let what = format!("{} stage {stage}", rule.name());
                assert!(settled.table == plain.table, "{what}");
                assert_eq!(settled.rows.since, plain.rows.since, "{what}");
                assert_eq!(settled.derived.since_min, plain.derived.since_min, "{what}");
                assert_derived_consistent(&settled, &what);
                assert_eq!(settled.rows.last_action, plain.rows.last_action, "{what}");
                assert_eq!(settled.pairs.backed_up, plain.pairs.backed_up, "{what}");
                assert_eq!(
                    settled.counts.last_improvement, plain.counts.last_improvement,
                    "{what}"
                );
                assert!(!plain.exact_by_construction());
                if settled.exact_by_construction() && closed_at.is_none() {
                    closed_at = Some(stage);
                }
            }
            assert!(
                closed_at.is_some_and(|s| s < 30),
                "{}: closed at {closed_at:?}",
                rule.name()
            );
        }
    }
}
