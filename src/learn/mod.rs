//! Model-free learners: the paper's rule and the Bellman-augmented rule.
//!
//! A [`Learner`] sees only the transitions along its own walk: "I was in `s`,
//! did `a`, it took `c`, and now I am in `s'`". It never asks the world what
//! an action *would* do. Its memory beyond the N×N [`Table`] is O(N): per
//! state, the clock reading at the last visit and the last action taken.

pub mod checkpoint;
pub mod explore;
pub mod parallel;
pub mod until;

use crate::SeededRng;
use crate::baseline::bfs::{NO_EDGE, solve_from_successors};
use crate::distance::Distance;
use crate::error::{Error, Result};
use crate::table::{NO_ACTION, Row, Table};
use crate::world::{ActionId, StateId, Step, World};

pub use explore::{AgentView, Explorer, ExplorerKind};

/// How the table is updated on each transition.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
#[non_exhaustive]
pub enum Rule {
    /// The paper's rule exactly (Section 3.3.1): on arriving at `s'`, every
    /// earlier-visited state `x` records the walked time since its last visit
    /// as its distance to `s'`, if that is shorter. It only ever learns the
    /// lengths of walked trajectory segments, so on worlds of a few hundred
    /// states it practically never becomes exact.
    Paper,
    /// The paper's rule, then the one-step Bellman backup over the transition
    /// `s —a→ s'`: for every goal `g`, `d[s][g] ← min(d[s][g], c + d[s'][g])`.
    /// Converges to the exact table.
    Bellman,
    /// The paper's rule fused with the *forward* one-step relaxation over
    /// `s —a→ s'`: for every source `x`, `d[x][s'] ← min(d[x][s'],
    /// d[x][s] + c)`, keeping `x`'s first action toward `s`. The same
    /// principle of optimality applied at a path's last edge instead of its
    /// first; it reads one more contiguous row, so it costs little more than
    /// the paper rule. The command line's default.
    Forward,
    /// Both backups: [`Rule::Bellman`]'s and [`Rule::Forward`]'s.
    Both,
    /// **Model-based** oracle, not a model-free learner: it stores every
    /// observed transition and answers by BFS/Dijkstra over what it has seen
    /// ([`Learner::refresh`]). No learner can do better from the same walk,
    /// so it marks the information limit of a walk. Between refreshes its
    /// table is maintained as by [`Rule::Bellman`].
    Model,
}

impl Rule {
    /// Name as used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Rule::Paper => "paper",
            Rule::Bellman => "bellman",
            Rule::Forward => "forward",
            Rule::Both => "both",
            Rule::Model => "model",
        }
    }

    /// Every rule.
    pub const ALL: [Rule; 5] = [Rule::Paper, Rule::Bellman, Rule::Forward, Rule::Both, Rule::Model];

    /// Parses a [`name`](Self::name).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|r| r.name() == name)
    }

    /// Whether the rule does the backward (source-row) Bellman backup.
    fn backward(self) -> bool {
        matches!(self, Rule::Bellman | Rule::Both | Rule::Model)
    }

    /// Whether the rule does the forward (goal-row) relaxation.
    fn forward(self) -> bool {
        matches!(self, Rule::Forward | Rule::Both)
    }
}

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
    rule: Rule,
    table: Table<D>,
    /// Time since each row's last visit in this episode, saturating at
    /// `D::INFINITY` ("never", or too long ago to store). Kept as a counter,
    /// not a timestamp: the update adds the step's cost to every entry in the
    /// same contiguous pass that compares it with the table, and a saturating
    /// counter needs no wide clock and never wraps.
    since: Vec<D>,
    /// Action last taken in each row's state (`NO_ACTION` if none).
    last_action: Vec<u8>,
    current: Option<Row>,
    /// Number of transitions observed; every table change is tagged with it.
    steps: u64,
    /// Step at which the table last improved.
    last_improvement: u64,
    /// Bellman bookkeeping. A backup over an edge whose successor row has not
    /// changed since the last backup over that same edge is a no-op and is
    /// skipped; this changes no result, only the cost. `dirty[x]`: source row
    /// `x` improved since its change was last recorded (one byte, so the
    /// paper update's vector loop stays narrow)...
    dirty: Vec<u8>,
    /// ...`row_changed[x]`: the step at which that was last recorded...
    row_changed: Vec<u64>,
    /// ...and per (row, action), one past the step of the last backup.
    backed_up: Vec<u64>,
    /// Backward rules only: the table's distances again, source-major
    /// (`mirror[from * mirror_stride + goal]`), kept equal to the table entry
    /// for entry. In the goal-major table the backup over an edge is a
    /// strided column, a cache line per goal; here it is two contiguous rows
    /// that vectorise like the paper's update. It costs `D::BYTES` more per
    /// pair, and every improvement is written twice — rare once the table
    /// settles.
    mirror: Vec<D>,
    /// Row stride of `mirror`: the table's stride when it was last rebuilt.
    mirror_stride: usize,
    /// Per goal row and block of [`BLOCK`] sources, an upper bound on the
    /// block's distances (`block_max[goal * block_stride + block]`). The
    /// paper update skips a block whose smallest time-since is at least this
    /// bound: none of its entries can improve. Entries only ever decrease, so
    /// a bound stays valid until it is tightened, when its block improves.
    /// Only full blocks' bounds are used: a block still gaining sources would
    /// need its bound raised in every goal row at each discovery.
    block_max: Vec<D>,
    /// Blocks per goal row of `block_max`.
    block_stride: usize,
    /// The table's stride when `block_max` and `mirror` were last rebuilt.
    derived_stride: usize,
    /// The smallest of `since` per block of [`BLOCK`] rows. Every counter
    /// advances by the same cost, so a block's smallest does too; knowing it
    /// before the counters advance lets the update ask for the blocks it
    /// will read before it reads any.
    since_min: Vec<D>,
    /// Times each (row, action) has been tried, saturating.
    tried: Vec<u32>,
    /// (row, action) pairs tried at least once.
    pairs_tried: u64,
    /// Rows marked terminal by [`Learner::mark_terminal`] and not left since.
    terminal: Vec<bool>,
    /// How many rows are marked terminal.
    terminal_count: usize,
    /// [`Rule::Model`] only: the observed transition of each (row, action),
    /// `(NO_EDGE, _)` where not yet tried.
    observed: Vec<(u32, D)>,
    /// The cost each (row, action) took when tried (`INFINITY` if untried),
    /// for [`consolidate`](Self::consolidate).
    action_cost: Vec<D>,
    /// Whether every cost seen so far was 1 (BFS instead of Dijkstra).
    all_unit_costs: bool,
    consolidate_when_all_tried: bool,
}

impl<D: Distance> Learner<D> {
    /// A learner that knows nothing yet but how many actions there are.
    pub fn new(rule: Rule, action_count: usize) -> Self {
        Learner {
            rule,
            table: Table::new(action_count),
            since: Vec::new(),
            last_action: Vec::new(),
            current: None,
            steps: 0,
            last_improvement: 0,
            dirty: Vec::new(),
            row_changed: Vec::new(),
            backed_up: Vec::new(),
            mirror: Vec::new(),
            mirror_stride: 0,
            block_max: Vec::new(),
            block_stride: 0,
            derived_stride: 0,
            since_min: Vec::new(),
            tried: Vec::new(),
            pairs_tried: 0,
            terminal: Vec::new(),
            terminal_count: 0,
            observed: Vec::new(),
            action_cost: Vec::new(),
            all_unit_costs: true,
            consolidate_when_all_tried: false,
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

    /// Whether [`with_consolidation`](Self::with_consolidation) is on.
    pub fn consolidates(&self) -> bool {
        self.consolidate_when_all_tried
    }

    /// Pre-allocates room for `states` states (an optimisation only).
    pub fn reserve(&mut self, states: usize) {
        self.table.reserve(states);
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
        self.steps
    }

    /// Transitions observed since the table last improved.
    pub fn steps_since_improvement(&self) -> u64 {
        self.steps - self.last_improvement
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
        match self.last_action[row] {
            NO_ACTION => None,
            a => Some(a as ActionId),
        }
    }

    /// Times `action` has been tried in a row's state (saturating at `u32::MAX`).
    pub fn tried(&self, row: Row, action: ActionId) -> u32 {
        self.tried[row * self.table.action_count() + action]
    }

    /// Fraction of (known state, action) pairs tried at least once: a
    /// convergence signal that needs no ground truth. States marked
    /// [terminal](Self::mark_terminal) have no actions to try and do not count.
    pub fn fraction_tried(&self) -> f64 {
        let total = self.pairs_to_try();
        if total == 0 {
            0.0
        } else {
            self.pairs_tried as f64 / total as f64
        }
    }

    /// (known state, action) pairs there are to try: those of states not
    /// marked terminal.
    fn pairs_to_try(&self) -> u64 {
        ((self.table.len() - self.terminal_count) * self.table.action_count()) as u64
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
    /// [`Error::Invalid`] if no walk has begun.
    pub fn mark_terminal(&mut self) -> Result<()> {
        let row = self
            .current
            .ok_or_else(|| Error::Invalid("mark_terminal called before begin_episode".into()))?;
        if !self.terminal[row] {
            self.terminal[row] = true;
            self.terminal_count += 1;
            self.consolidate_if_all_tried();
        }
        Ok(())
    }

    /// Whether a row is marked [terminal](Self::mark_terminal).
    pub fn is_terminal(&self, row: Row) -> bool {
        self.terminal[row]
    }

    fn consolidate_if_all_tried(&mut self) {
        if self.consolidate_when_all_tried && self.pairs_tried == self.pairs_to_try() {
            self.consolidate();
        }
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
        let n = self.table.len();
        let a_count = self.table.action_count();
        let mut succ = vec![(NO_EDGE, D::INFINITY); n * a_count];
        for y in 0..n {
            let (dist, best) = self.table.goal_row(y);
            for (x, (&d, &b)) in dist.iter().zip(best).enumerate() {
                if b != NO_ACTION && d.is_finite() && d == self.action_cost[x * a_count + b as usize] {
                    succ[x * a_count + b as usize] = (y as u32, d);
                }
            }
        }
        let before = self.table.clone();
        solve_from_successors(&mut self.table, &succ, self.all_unit_costs);
        let improved = self.table != before;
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
        let stride = self.table.stride();
        let n = self.table.len();
        let blocks = stride.div_ceil(BLOCK);
        let mut block_max = Vec::new();
        block_max.resize(stride * blocks, D::INFINITY);
        let (dist, _, _) = self.table.storage();
        for g in 0..n {
            let row = &dist[g * stride..g * stride + n];
            for (b, chunk) in row.chunks(BLOCK).enumerate() {
                block_max[g * blocks + b] = max_of(chunk);
            }
        }
        self.block_max = block_max;
        self.block_stride = blocks;
        self.derived_stride = stride;
        self.since_min = self.since.chunks(BLOCK).map(min_of).collect();
        self.rebuild_mirror();
    }

    /// Rebuilds the backward rules' source-major copy of the distances from
    /// the table, at the table's current stride.
    fn rebuild_mirror(&mut self) {
        if !self.rule.backward() {
            return;
        }
        let stride = self.table.stride();
        let n = self.table.len();
        let (dist, _, _) = self.table.storage();
        let mut mirror = crate::table::filled_large(stride * stride, D::INFINITY);
        // In tiles, so that both the reads and the writes stay in cache.
        const TILE: usize = 64;
        for g0 in (0..n).step_by(TILE) {
            for s0 in (0..n).step_by(TILE) {
                for g in g0..(g0 + TILE).min(n) {
                    for s in s0..(s0 + TILE).min(n) {
                        mirror[s * stride + g] = dist[g * stride + s];
                    }
                }
            }
        }
        self.mirror = mirror;
        self.mirror_stride = stride;
    }

    /// After a wholesale rewrite every row may have changed.
    fn table_rewritten(&mut self) {
        self.rebuild_derived();
        self.row_changed.fill(self.steps);
        self.dirty.fill(0);
        self.last_improvement = self.steps;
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
        self.since.fill(D::INFINITY);
        self.since_min.fill(D::INFINITY);
        let row = self.arrive(state);
        self.since[row] = D::ZERO;
        self.since_min[row / BLOCK] = D::ZERO;
        self.current = Some(row);
    }

    fn arrive(&mut self, state: StateId) -> Row {
        let row = self.table.insert(state);
        if row == self.since.len() {
            self.since.push(D::INFINITY);
            if row.is_multiple_of(BLOCK) {
                self.since_min.push(D::INFINITY);
            }
            self.last_action.push(NO_ACTION);
            self.row_changed.push(0);
            self.dirty.push(0);
            self.terminal.push(false);
            let a_count = self.table.action_count();
            self.backed_up.extend(std::iter::repeat_n(0, a_count));
            self.tried.extend(std::iter::repeat_n(0, a_count));
            self.action_cost.extend(std::iter::repeat_n(D::INFINITY, a_count));
            if self.table.stride() != self.derived_stride {
                self.rebuild_derived();
            } else if (row + 1).is_multiple_of(BLOCK) {
                // The last block just filled up. Bounds on it were taken
                // over fewer sources (and ignored, see `update_row_portable`);
                // from now on they count.
                let b = row / BLOCK;
                for g in 0..row {
                    self.block_max[g * self.block_stride + b] = D::INFINITY;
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
    /// [`Error::Invalid`] if no walk has begun, the action is out of range, or
    /// the cost cannot be represented by the distance type `D`.
    pub fn observe(&mut self, action: ActionId, step: Step) -> Result<()> {
        let from = self
            .current
            .ok_or_else(|| Error::Invalid("observe called before begin_episode".into()))?;
        if action >= self.table.action_count() {
            return Err(Error::Invalid(format!(
                "action {action} out of range: the world has {} actions",
                self.table.action_count()
            )));
        }
        let cost = D::from_cost(step.cost).ok_or_else(|| {
            Error::Invalid(format!(
                "action cost {} cannot be stored in a {} table (costs must be positive{})",
                step.cost,
                D::NAME,
                if D::NAME == "f64" {
                    ""
                } else {
                    " integers that fit"
                }
            ))
        })?;
        self.steps += 1;
        self.last_action[from] = action as u8;
        if self.terminal[from] {
            self.terminal[from] = false;
            self.terminal_count -= 1;
        }
        let to = self.arrive(step.to);
        let edge = from * self.table.action_count() + action;
        let first_try = self.tried[edge] == 0;
        if first_try {
            self.pairs_tried += 1;
        }
        self.tried[edge] = self.tried[edge].saturating_add(1);
        self.action_cost[edge] = cost;
        self.all_unit_costs &= cost.to_f64() == 1.0;
        if self.rule == Rule::Model {
            self.observed[edge] = (to as u32, cost);
        }
        self.paper_update(from, to, cost);
        self.since[to] = D::ZERO;
        self.since_min[to / BLOCK] = D::ZERO;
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
        let bs = self.block_stride;
        let pass = RowPass {
            dist,
            best,
            since: &mut self.since[..n],
            last: &self.last_action[..n],
            dirty: &mut self.dirty[..],
            via_d,
            via_b,
            goal,
            block_max: &mut self.block_max[goal * bs..goal * bs + bs],
            since_min: &mut self.since_min[..],
            mirror: Mirror {
                rows: &mut self.mirror,
                stride: self.mirror_stride,
                column: goal,
            },
        };
        let improved = match (self.rule.backward(), forward) {
            (false, false) => update_row::<D, false, false>(pass, cost),
            (true, false) => update_row::<D, true, false>(pass, cost),
            (false, true) => update_row::<D, false, true>(pass, cost),
            (true, true) => update_row::<D, true, true>(pass, cost),
        };
        if improved {
            self.last_improvement = self.steps;
        }
    }

    /// One-step backup `d[from][g] ← min(d[from][g], cost + d[to][g])` for
    /// every goal `g`.
    fn bellman_backup(&mut self, from: Row, action: ActionId, cost: D, to: Row) {
        let edge = from * self.table.action_count() + action;
        if self.dirty[to] != 0 {
            self.dirty[to] = 0;
            self.row_changed[to] = self.steps;
        }
        if self.row_changed[to] < self.backed_up[edge] {
            return;
        }
        // A self-loop cannot shorten anything: costs are positive.
        let improved = from != to && {
            let n = self.table.len();
            let stride = self.table.stride();
            let ms = self.mirror_stride;
            let (dist, best) = self.table.raw_mut();
            let (m_from, m_to) = crate::table::split_rows(&mut self.mirror, from * ms, to * ms, n);
            backup_row(m_from, m_to, dist, best, stride, from, action as u8, cost)
        };
        self.backed_up[edge] = self.steps + 1;
        if improved {
            self.dirty[from] = 1;
            self.last_improvement = self.steps;
        }
    }
}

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

/// Progress of a [`run`], passed to its callback.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    /// Steps taken so far in this run.
    pub steps: u64,
    /// States discovered so far.
    pub states: usize,
    /// Steps since the table last improved.
    pub steps_since_improvement: u64,
    /// Fraction of (known state, action) pairs tried.
    pub fraction_tried: f64,
}

/// Explores `world` for `steps` steps, feeding every transition to `learner`.
/// If the learner has not begun a walk, it begins one at
/// [`World::start_state`]. `on_progress` is called whenever the learner's step count is a multiple of
/// [`checkpoint::TICK`] (4096) and at
/// the end.
///
/// # Errors
/// As [`Learner::observe`].
pub fn run<W, D, F>(
    world: &W,
    learner: &mut Learner<D>,
    explorer: &mut dyn Explorer<D>,
    rng: &mut SeededRng,
    steps: u64,
    mut on_progress: F,
) -> Result<()>
where
    W: World + ?Sized,
    D: Distance,
    F: FnMut(Progress),
{
    run_while(world, learner, explorer, rng, steps, |p| {
        on_progress(p);
        true
    })
    .map(|_| ())
}

/// [`run`], but stops early when `keep_going` (called every 4096 steps and at
/// the end) returns false. Returns the steps taken.
///
/// # Errors
/// As [`Learner::observe`].
pub fn run_while<W, D, F>(
    world: &W,
    learner: &mut Learner<D>,
    explorer: &mut dyn Explorer<D>,
    rng: &mut SeededRng,
    steps: u64,
    mut keep_going: F,
) -> Result<u64>
where
    W: World + ?Sized,
    D: Distance,
    F: FnMut(Progress) -> bool,
{
    let progress = |l: &Learner<D>, done: u64| Progress {
        steps: done,
        states: l.table.len(),
        steps_since_improvement: l.steps_since_improvement(),
        fraction_tried: l.fraction_tried(),
    };
    // One step loop for every driver: checkpoint::run_ticked, which also
    // begins the walk if needed.
    let taken = checkpoint::run_ticked(world, learner, explorer, rng, steps, |t| {
        keep_going(progress(t.learner, t.steps))
    })?;
    learner.refresh();
    if taken == steps {
        keep_going(progress(learner, steps));
    }
    Ok(taken)
}

/// The backward rules' source-major copy of the distances
/// ([`Learner::mirror`]), as the paper update of goal row `column` sees it:
/// each improved entry from source `s` is also written at
/// `rows[s * stride + column]`.
struct Mirror<'a, D> {
    rows: &'a mut [D],
    stride: usize,
    column: usize,
}

/// What the paper update of one goal row works on. `dirty` only with
/// `DIRTY` and `via_*` only with `VIA` (see [`update_row`]); the others are
/// cut to the row's length or its number of blocks.
struct RowPass<'a, D> {
    dist: &'a mut [D],
    best: &'a mut [u8],
    since: &'a mut [D],
    last: &'a [u8],
    dirty: &'a mut [u8],
    via_d: &'a [D],
    via_b: &'a [u8],
    /// The goal's own row (its column in `dist` is the cycle through it).
    goal: Row,
    /// This goal row's block bounds ([`Learner::block_max`]).
    block_max: &'a mut [D],
    since_min: &'a mut [D],
    mirror: Mirror<'a, D>,
}

avx2_dispatch! {
    /// The paper's update of one goal row (see [`Learner::paper_update`]), using
    /// AVX2 where the processor has it: the same code, compiled twice.
    /// `DIRTY` (the backward rules): also flag improved source rows for the
    /// backup's skipping, and copy improvements into the mirror (the paper rule
    /// pays for neither). `VIA`: also relax through the row `via_*` (the forward
    /// backup).
    fn update_row[D: Distance, const DIRTY: bool, const VIA: bool](pass: RowPass<'_, D>, cost: D) -> bool
        => update_row_portable::<D, DIRTY, VIA>;
}

/// Lanes per block of the row kernels: four AVX2 registers of u16, and
/// one bit each in a `u64` of improved lanes.
const BLOCK: usize = 64;

/// Runs `$body` once per block of `0..$n` with `$r` the block's range and
/// `$len` its length — a constant for full blocks, so that their loops
/// unroll into whole registers. (A macro, not a closure: closures do not
/// inherit `target_feature`, and would not be inlined into the AVX2 copies.)
macro_rules! for_blocks {
    ($n:expr, |$b:ident, $r:ident, $len:ident| $body:block) => {{
        let n = $n;
        let mut start = 0;
        let mut $b = 0;
        while start < n {
            if n - start >= BLOCK {
                let $len = BLOCK;
                let $r = start..start + BLOCK;
                $body
            } else {
                let $len = n - start;
                let $r = start..n;
                $body
            }
            start += BLOCK;
            $b += 1;
        }
    }};
}

/// Two passes. First every time-since counter advances (a contiguous pass
/// over a row that stays in L1), noting each block's smallest. Then, block
/// by block, [`relax_block`] — except where no entry can improve: without
/// the forward relaxation a candidate is a time-since, so a block whose
/// smallest time-since is at least its bound on the distances is skipped
/// without reading it. A block that does not improve stores nothing, so a
/// settled table is mostly not even read.
#[inline(always)]
fn update_row_portable<D: Distance, const DIRTY: bool, const VIA: bool>(
    pass: RowPass<'_, D>,
    cost: D,
) -> bool {
    let RowPass {
        dist,
        best,
        since,
        last,
        dirty,
        via_d,
        via_b,
        goal,
        block_max,
        since_min,
        mirror,
    } = pass;
    let n = dist.len();
    let since = &mut since[..n];
    // Only states visited since the goal's previous visit can improve: for
    // any other, that visit recorded a time shorter than today's by the
    // time since. So a block is read only if one of its states is that
    // recent (`<=`: the goal's own entry, the cycle, counts) and its
    // smallest time-since is below its bound on the distances.
    let recent = since[goal].add(cost);
    let full = n / BLOCK;
    macro_rules! wanted {
        ($b:expr) => {
            VIA || (since_min[$b] <= recent && ($b >= full || since_min[$b] < block_max[$b]))
        };
    }
    // Ask for every block that will be read before reading any, so that
    // the goal row's cache misses overlap with each other and with the
    // counters' pass.
    for_blocks!(n, |b, r, _len| {
        since_min[b] = since_min[b].add(cost);
        #[cfg(target_arch = "x86_64")]
        if wanted!(b) {
            prefetch(&dist[r]);
        }
    });
    for_blocks!(n, |_b, r, len| {
        advance_block(len, &mut since[r], cost);
    });
    let mut improved = false;
    for_blocks!(n, |b, r, len| {
        if wanted!(b) {
            let mut lanes = relax_block::<D, DIRTY, VIA>(
                len,
                &mut dist[r.clone()],
                &mut best[r.clone()],
                &since[r.clone()],
                &last[r.clone()],
                if DIRTY {
                    &mut dirty[r.clone()]
                } else {
                    &mut dirty[..0]
                },
                if VIA { &via_d[r.clone()] } else { &via_d[..0] },
                if VIA { &via_b[r.clone()] } else { &via_b[..0] },
                cost,
            );
            if lanes != 0 {
                improved = true;
                block_max[b] = max_of(&dist[r.clone()]);
                if DIRTY {
                    while lanes != 0 {
                        let s = r.start + lanes.trailing_zeros() as usize;
                        mirror.rows[s * mirror.stride + mirror.column] = dist[s];
                        lanes &= lanes - 1;
                    }
                }
            }
        }
    });
    improved
}

/// Starts loading `values` into cache.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn prefetch<T>(values: &[T]) {
    use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
    let bytes = std::mem::size_of_val(values);
    let base = values.as_ptr().cast::<i8>();
    for offset in (0..bytes).step_by(64) {
        // SAFETY: a prefetch only hints; the address lies within `values`.
        unsafe { _mm_prefetch::<_MM_HINT_T0>(base.add(offset)) };
    }
}

/// Adds `cost` to each of a block's time-since counters.
#[inline(always)]
fn advance_block<D: Distance>(n: usize, since: &mut [D], cost: D) {
    for e in since[..n].iter_mut() {
        *e = e.add(cost);
    }
}

/// The smallest of some distances (`INFINITY` for none).
#[inline(always)]
fn min_of<D: Distance>(values: &[D]) -> D {
    values.iter().fold(D::INFINITY, |m, &v| m.min_of(v))
}

/// The largest of some distances (`ZERO` for none).
#[inline(always)]
fn max_of<D: Distance>(values: &[D]) -> D {
    values.iter().fold(D::ZERO, |m, &v| if v > m { v } else { m })
}

/// One block of [`update_row_portable`]: returns a bit per improved lane
/// (with `DIRTY`; otherwise just whether any improved).
/// Both passes are branch-free loops over slices all cut to one length, so
/// they vectorise without bounds checks. (Written as `if` selects, LLVM
/// emits per-lane conditional stores instead.)
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn relax_block<D: Distance, const DIRTY: bool, const VIA: bool>(
    n: usize,
    dist: &mut [D],
    best: &mut [u8],
    since: &[D],
    last: &[u8],
    dirty: &mut [u8],
    via_d: &[D],
    via_b: &[u8],
    cost: D,
) -> u64 {
    let dist = &mut dist[..n];
    let (best, since, last) = (&mut best[..n], &since[..n], &last[..n]);
    let dirty = if DIRTY { &mut dirty[..n] } else { &mut dirty[..0] };
    let (via_d, via_b) = if VIA {
        (&via_d[..n], &via_b[..n])
    } else {
        (&via_d[..0], &via_b[..0])
    };
    let mut short = D::ZERO;
    for i in 0..n {
        let e = since[i];
        let cand = if VIA { e.min_of(via_d[i].add(cost)) } else { e };
        short = short.either(dist[i].shortfall(cand));
    }
    if short == D::ZERO {
        return 0;
    }
    let mut before = [D::ZERO; BLOCK];
    before[..n].copy_from_slice(dist);
    for i in 0..n {
        let cand = if VIA {
            since[i].min_of(via_d[i].add(cost))
        } else {
            since[i]
        };
        dist[i] = cand.min_of(dist[i]);
    }
    let lanes = (0..n).fold(0, |lanes, i| lanes | (u64::from(dist[i] != before[i]) << i));
    if lanes.count_ones() as usize * 4 > n {
        // Dense, as while the table is being built: one vector blend.
        for i in 0..n {
            let better = dist[i] != before[i];
            let action = if VIA {
                crate::table::blend(via_d[i].add(cost) < since[i], via_b[i], last[i])
            } else {
                last[i]
            };
            best[i] = crate::table::blend(better, action, best[i]);
            if DIRTY {
                dirty[i] |= better as u8;
            }
        }
        return lanes;
    }
    // Sparse: actions lane by lane, only where the distance improved; a
    // vector blend would read the whole block's actions, a cache miss for a
    // few stores.
    let mut rest = lanes;
    while rest != 0 {
        let i = rest.trailing_zeros() as usize;
        // A walked segment wins ties: it is the paper's own record.
        best[i] = if VIA && via_d[i].add(cost) < since[i] {
            via_b[i]
        } else {
            last[i]
        };
        if DIRTY {
            dirty[i] = 1;
        }
        rest &= rest - 1;
    }
    lanes
}

avx2_dispatch! {
    /// The backward backup over the edge `from --action--> to` (see
    /// [`Learner::bellman_backup`]) on the mirror's contiguous source rows:
    /// `m_from[g] ← min(m_from[g], cost + m_to[g])` for every goal `g`, each
    /// improvement copied into the goal-major table at `(g, from)`. AVX2 where
    /// the processor has it.
    #[allow(clippy::too_many_arguments)]
    fn backup_row[D: Distance](
        m_from: &mut [D],
        m_to: &[D],
        dist: &mut [D],
        best: &mut [u8],
        stride: usize,
        from: Row,
        action: u8,
        cost: D,
    ) -> bool => backup_row_portable;
}

/// One block of [`backup_row_portable`]: a bit per improved lane.
#[inline(always)]
fn backup_block<D: Distance>(n: usize, m_from: &mut [D], m_to: &[D], cost: D) -> u64 {
    let (m_from, m_to) = (&mut m_from[..n], &m_to[..n]);
    let mut short = D::ZERO;
    for i in 0..n {
        short = short.either(m_from[i].shortfall(cost.add(m_to[i])));
    }
    if short == D::ZERO {
        return 0;
    }
    let mut lanes = 0;
    for i in 0..n {
        let cand = cost.add(m_to[i]);
        lanes |= u64::from(cand < m_from[i]) << i;
        m_from[i] = cand.min_of(m_from[i]);
    }
    lanes
}

/// Blocks as in [`update_row_portable`]: a block is stored only if a lane
/// improves, so a settled table is only read.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn backup_row_portable<D: Distance>(
    m_from: &mut [D],
    m_to: &[D],
    dist: &mut [D],
    best: &mut [u8],
    stride: usize,
    from: Row,
    action: u8,
    cost: D,
) -> bool {
    let n = m_from.len();
    let m_to = &m_to[..n];
    let mut improved = false;
    let mut start = 0;
    while start < n {
        let len = if n - start >= BLOCK { BLOCK } else { n - start };
        let r = start..start + len;
        let (f, t) = (&mut m_from[r.clone()], &m_to[r.clone()]);
        let mut lanes = if len == BLOCK {
            backup_block(BLOCK, f, t, cost)
        } else {
            backup_block(len, f, t, cost)
        };
        improved |= lanes != 0;
        while lanes != 0 {
            let g = start + lanes.trailing_zeros() as usize;
            dist[g * stride + from] = m_from[g];
            best[g * stride + from] = action;
            lanes &= lanes - 1;
        }
        start += len;
    }
    improved
}

#[cfg(test)]
mod tests {
    use super::*;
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
                let bound = l.block_max[g * l.block_stride + b];
                assert!(
                    chunk.iter().all(|&d| d <= bound),
                    "{what}: goal {g} block {b} above its bound"
                );
            }
            if l.rule.backward() {
                for (s, &d) in dist.iter().enumerate() {
                    assert_eq!(
                        l.mirror[s * l.mirror_stride + g],
                        d,
                        "{what}: mirror of {s} -> {g}"
                    );
                }
            }
        }
        for (b, chunk) in l.since.chunks(BLOCK).enumerate() {
            assert_eq!(
                l.since_min[b],
                min_of(chunk),
                "{what}: smallest time-since of block {b}"
            );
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
}
