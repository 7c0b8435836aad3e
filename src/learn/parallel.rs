//! Shared-table learning: `T` agents walk the same world at the same time,
//! each on its own thread, and update one table.
//!
//! # What is shared and what is not
//!
//! Shared: the goal-major table and the map from world states to rows. Each
//! entry is one atomic word holding the distance and the best action
//! *packed* together, `(distance << 8) | action` (a `u16` distance in an
//! `AtomicU32`, a `u32` one in an `AtomicU64`), so a reader always sees a
//! distance with the action that achieved it: there are no torn pairs.
//! Writes are a lock-free minimum: load the word; only if the candidate
//! distance is *strictly* smaller, compare-and-swap, retrying while it is
//! still strictly smaller. Strictly, because that is the paper's tie rule:
//! an equal distance never replaces the action already stored.
//!
//! Per agent, as in the paper (the memory each agent carries is its own):
//! the current state, the time since each state's last visit and the action
//! last taken there, the try counts and observed costs of each (state,
//! action), the explorer and the random generator. Agent `i`'s generator is
//! `SeededRng::seed_from_u64(seed + i · 0x9E37_79B9_7F4A_7C15)` (wrapping),
//! so agent 0 draws exactly what a single-threaded run with `seed` draws.
//! Agent `i` starts at [`Config::start`] if given, else at
//! [`World::start_state`] drawn from its own generator.
//!
//! Rows are claimed on first discovery: the first agent to reach a state
//! swaps its map slot from "unknown" to "claiming", takes the next row
//! number and publishes it; an agent that finds the slot being claimed waits
//! for the number. So every agent agrees on the rows, and the rows are in
//! global discovery order. Storage for every state the world can have
//! ([`World::state_count_hint`]) is allocated up front, which is why a world
//! without that bound is refused.
//!
//! # Steps
//!
//! [`Config::steps`] is the total over all agents, split evenly (the first
//! `steps % T` agents take one more). With several agents the table depends
//! on how the threads interleave, so runs are not reproducible step for
//! step; every invariant of the table still holds: each distance is the
//! length of a path the agents walked or composed from observed
//! transitions, and its action is that path's first action.
//!
//! With `T = 1` the run is bit for bit the run of a [`Learner`] with the
//! same rule, explorer, seed, steps and consolidation setting
//! (`tests/threads.rs` checks this for every supported rule and explorer).
//!
//! # What an update reads
//!
//! As in a [`Learner`], the paper update of a goal row skips, without the
//! forward relaxation, every block of 64 source rows that cannot improve:
//! those with no state the *same agent* visited since its own previous
//! visit to the goal (that visit already recorded a shorter time for each
//! of them), and those whose smallest time-since is at least the agent's
//! bound on the block's distances. Both tests are exact because entries
//! only ever decrease, whatever the other agents do; a bound is private to
//! its agent and stays true however stale.
//!
//! # Consolidation
//!
//! With one agent, [`Learner::consolidate`]'s pass runs at the same moment a
//! learner runs it: when the last untried (known state, action) pair is
//! tried. With several, it runs once, after every agent has finished, if
//! every known pair was tried by *some* agent (their observed costs are
//! merged; the world is deterministic, so they agree). Stopping every agent
//! for a mid-run pass would cost more than it saves: once every pair has
//! been tried, the final pass makes the table exact either way.
//!
//! # Not supported
//!
//! [`Rule::Model`] (it stores its transitions per learner; refused with an
//! error), `f64` distances ([`learn_any`] refuses them: there is no
//! lock-free way to update a distance and its action together in one word
//! without giving up `f64`'s range), and [`Learner::mark_terminal`]
//! (runs here never end an episode).

use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, AtomicUsize, Ordering};
use std::time::Instant;

use rand::SeedableRng;

use crate::SeededRng;
use crate::baseline::bfs::{NO_EDGE, solve_from_successors};
use crate::distance::{Distance, DistanceKind};
use crate::error::{Error, Result};
#[cfg(doc)]
use crate::learn::Learner;
use crate::learn::{AgentView, Explorer, ExplorerKind, Rule};
use crate::table::{AnyTable, NO_ACTION, Row, Table, table_bytes};
use crate::world::{ActionId, StateId, Step, World};

/// A distance type whose table entries can be shared between threads: a
/// distance and a best action packed into one atomic word.
pub trait Packed: Distance {
    /// One table entry.
    type Cell: Send + Sync;
    /// A packed `(distance << 8) | action`, as a cell holds it.
    /// Words order as their distances do (ties by action).
    type Word: Copy + Default + Ord + Send + Sync + 'static;
    /// Packs a distance and an action.
    fn pack(distance: Self, action: u8) -> Self::Word;
    /// [`pack`](Self::pack) of a step of `cost` more than `word`'s
    /// distance (saturating at `INFINITY`), with `word`'s action.
    fn extend(word: Self::Word, cost: Self) -> Self::Word;
    /// The cell's word (relaxed).
    fn load(cell: &Self::Cell) -> Self::Word;
    /// Whether `new`'s distance is strictly below `old`'s.
    fn beats(new: Self::Word, old: Self::Word) -> bool;
    /// [`lower`](Self::lower) with a packed word.
    fn lower_word(cell: &Self::Cell, new: Self::Word) -> bool;
    /// Bytes of one [`Cell`](Self::Cell).
    const CELL_BYTES: usize;
    /// An unknown entry: distance `INFINITY`, no action.
    fn unknown() -> Self::Cell;
    /// The entry's distance and action, read together (relaxed).
    fn read(cell: &Self::Cell) -> (Self, u8);
    /// The entry's distance (relaxed).
    fn read_distance(cell: &Self::Cell) -> Self;
    /// A packed word's distance.
    fn distance_of(word: Self::Word) -> Self;
    /// Overwrites the entry (used only while no other agent runs).
    fn write(cell: &Self::Cell, distance: Self, action: u8);
    /// Lock-free minimum: stores `(distance, action)` if `distance` is
    /// strictly smaller than the entry's distance. Returns whether it did.
    fn lower(cell: &Self::Cell, distance: Self, action: u8) -> bool;
}

macro_rules! packed {
    ($d:ty, $atomic:ty, $word:ty) => {
        impl Packed for $d {
            type Cell = $atomic;
            type Word = $word;
            const CELL_BYTES: usize = std::mem::size_of::<$word>();
            #[inline(always)]
            fn pack(distance: $d, action: u8) -> $word {
                pack(distance as $word, action)
            }
            #[inline(always)]
            fn extend(word: $word, cost: $d) -> $word {
                pack(((word >> 8) as $d).add(cost) as $word, word as u8)
            }
            #[inline(always)]
            fn load(cell: &$atomic) -> $word {
                cell.load(Ordering::Relaxed)
            }
            #[inline(always)]
            fn beats(new: $word, old: $word) -> bool {
                // With the action bits of `new` all set, the words compare
                // as their distances do, strictly: an equal distance with a
                // smaller action does not win.
                (new | 0xFF) < old
            }
            #[inline]
            fn lower_word(cell: &$atomic, new: $word) -> bool {
                let mut old = cell.load(Ordering::Relaxed);
                while Self::beats(new, old) {
                    match cell.compare_exchange_weak(old, new, Ordering::Relaxed, Ordering::Relaxed) {
                        Ok(_) => return true,
                        Err(now) => old = now,
                    }
                }
                false
            }
            #[inline]
            fn unknown() -> $atomic {
                <$atomic>::new(pack(<$d>::INFINITY as $word, NO_ACTION))
            }
            #[inline]
            fn read(cell: &$atomic) -> ($d, u8) {
                let w = cell.load(Ordering::Relaxed);
                ((w >> 8) as $d, w as u8)
            }
            #[inline]
            fn read_distance(cell: &$atomic) -> $d {
                (cell.load(Ordering::Relaxed) >> 8) as $d
            }
            #[inline(always)]
            fn distance_of(word: $word) -> $d {
                (word >> 8) as $d
            }
            #[inline]
            fn write(cell: &$atomic, distance: $d, action: u8) {
                cell.store(pack(distance as $word, action), Ordering::Relaxed);
            }
            #[inline]
            fn lower(cell: &$atomic, distance: $d, action: u8) -> bool {
                Self::lower_word(cell, pack(distance as $word, action))
            }
        }
    };
}

#[inline(always)]
fn pack<W: std::ops::Shl<u32, Output = W> + std::ops::BitOr<Output = W> + From<u8>>(d: W, a: u8) -> W {
    (d << 8) | W::from(a)
}

packed!(u16, AtomicU32, u32);
packed!(u32, AtomicU64, u64);

/// What a shared-table run does.
#[derive(Clone, Debug)]
pub struct Config {
    /// The update rule ([`Rule::Model`] is refused).
    pub rule: Rule,
    /// Every agent's explorer (each agent has its own).
    pub explorer: ExplorerKind,
    /// Number of agents, one thread each; at least 1.
    pub threads: usize,
    /// Steps in total over all agents, split evenly between them (the
    /// first `steps % threads` take one more). An agent with no steps still
    /// begins its walk, so its start state is in the table.
    pub steps: u64,
    /// Seed of every random choice; agent `i` derives its own from it (see
    /// the [module](self) documentation).
    pub seed: u64,
    /// Consolidate as described in the [module](self) documentation.
    pub consolidate: bool,
    /// Where every agent starts; `None`: each draws [`World::start_state`].
    pub start: Option<StateId>,
    /// The most bytes the shared table, the final table and the agents'
    /// memory may use together.
    pub limit: u128,
}

/// The result of a shared-table run.
#[derive(Clone, Debug)]
pub struct Outcome<T> {
    /// The learned table, rows in global discovery order.
    pub table: T,
    /// Steps taken by each agent.
    pub agent_steps: Vec<u64>,
    /// Wall-clock seconds of the walk itself (all agents, from the first
    /// step to the last; not allocation, consolidation or conversion).
    pub seconds: f64,
    /// Fraction of (known state, action) pairs tried by some agent.
    pub fraction_tried: f64,
    /// The fewest steps any agent has taken since it last improved the table.
    pub steps_since_improvement: u64,
    /// Whether consolidation ran.
    pub consolidated: bool,
}

impl<T> Outcome<T> {
    /// Steps taken by all agents together.
    pub fn steps(&self) -> u64 {
        self.agent_steps.iter().sum()
    }
}

/// Agent `i`'s random generator for a run seeded with `seed` (see the
/// [module](self) documentation).
pub fn agent_rng(seed: u64, agent: usize) -> SeededRng {
    SeededRng::seed_from_u64(seed.wrapping_add((agent as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)))
}

/// [`learn`] for the distance type `kind`, returning an [`AnyTable`].
///
/// # Errors
/// As [`learn`]; and [`Error::Invalid`] for [`DistanceKind::F64`] (a
/// weighted world with non-integer costs) when `threads > 1`: a distance
/// and its action cannot be updated together, lock-free, in one atomic
/// word without narrowing the `f64`. (With one thread, use a [`Learner`].)
pub fn learn_any<W: World + Sync + ?Sized>(
    world: &W,
    kind: DistanceKind,
    config: &Config,
) -> Result<Outcome<AnyTable>> {
    fn any<D: Packed>(o: Outcome<Table<D>>) -> Outcome<AnyTable>
    where
        Table<D>: Into<AnyTable>,
    {
        Outcome {
            table: o.table.into(),
            agent_steps: o.agent_steps,
            seconds: o.seconds,
            fraction_tried: o.fraction_tried,
            steps_since_improvement: o.steps_since_improvement,
            consolidated: o.consolidated,
        }
    }
    match kind {
        DistanceKind::U16 => learn::<u16, W>(world, config).map(any),
        DistanceKind::U32 => learn::<u32, W>(world, config).map(any),
        DistanceKind::F64 => Err(Error::Invalid(
            "a shared table needs integer distances: this world has non-integer costs (f64 distances), \
             and a distance and its best action cannot be updated together in one atomic word without \
             narrowing the f64; learn it with one thread"
                .into(),
        )),
    }
}

/// Runs `config.threads` agents on `world`, sharing one table.
///
/// # Errors
/// [`Error::Invalid`] for zero threads, [`Rule::Model`], a world without a
/// [`World::state_count_hint`], or a world that leads to a state id at or
/// beyond that bound; [`Error::TooLarge`] when the memory needed exceeds
/// `config.limit`; and any error of an agent's step (as
/// [`Learner::observe`]).
///
/// # Complexity
/// Memory `N²·(CELL_BYTES + B + 1)` for the shared and the final table, with
/// `N` the world's state bound, plus `O(N·A)` per agent.
///
/// # Examples
/// ```
/// use asad::learn::{parallel, ExplorerKind, Rule};
/// let w = asad::world::load("grid:6x6:0").unwrap().world;
/// let config = parallel::Config {
///     rule: Rule::Forward,
///     explorer: ExplorerKind::Random,
///     threads: 2,
///     steps: 20_000,
///     seed: 1,
///     consolidate: true,
///     start: None,
///     limit: u128::MAX,
/// };
/// let out = parallel::learn::<u16, _>(&*w, &config).unwrap();
/// assert_eq!(out.steps(), 20_000);
/// assert_eq!(out.table.len(), 36);
/// ```
pub fn learn<D: Packed, W: World + Sync + ?Sized>(world: &W, config: &Config) -> Result<Outcome<Table<D>>> {
    let threads = config.threads;
    if threads == 0 {
        return Err(Error::Invalid("threads must be at least 1".into()));
    }
    if config.rule == Rule::Model {
        return Err(Error::Invalid(
            "rule model cannot share a table: it keeps every observed transition per learner; use one thread"
                .into(),
        ));
    }
    let cap = world.state_count_hint().ok_or_else(|| {
        Error::Invalid(
            "a shared table is allocated for every state up front, and this world does not say how many states it has"
                .into(),
        )
    })?;
    if cap >= CLAIMING as usize {
        return Err(Error::Invalid(format!(
            "{cap} states: a shared table holds at most {} states",
            CLAIMING - 1
        )));
    }
    let actions = world.action_count();
    // Counters, last actions and a scratch row (and the counters' block
    // minima), and per (state, action)
    // the try count, the observed cost and the backup mark.
    let per_agent = (cap as u128) * (D::BYTES as u128 + 1 + D::CELL_BYTES as u128)
        + (cap.div_ceil(SPAN) as u128) * D::BYTES as u128
        + if config.rule.forward() {
            0
        } else {
            (cap as u128) * (cap.div_ceil(SPAN) as u128) * D::BYTES as u128
        }
        + (cap as u128) * (actions as u128) * (4 + D::BYTES as u128 + 8);
    let bytes = (cap as u128) * (cap as u128) * D::CELL_BYTES as u128
        + table_bytes::<D>(cap)
        + per_agent * threads as u128
        + (cap as u128) * 16;
    if bytes > config.limit {
        return Err(Error::TooLarge {
            states: cap,
            bytes,
            limit: config.limit,
        });
    }
    let backward = config.rule.backward();
    let shared = Shared::<D> {
        cap,
        actions,
        cells: (0..cap * cap).map(|_| D::unknown()).collect(),
        row_of: (0..cap).map(|_| AtomicU32::new(UNKNOWN)).collect(),
        keys: (0..cap).map(|_| AtomicU32::new(0)).collect(),
        len: AtomicUsize::new(0),
        version: if backward {
            (0..cap).map(|_| AtomicU64::new(0)).collect()
        } else {
            Vec::new()
        },
    };
    let stop = AtomicBool::new(false);
    let mut agents = Vec::with_capacity(threads);
    for i in 0..threads {
        let mut rng = agent_rng(config.seed, i);
        let start = match config.start {
            Some(s) => s,
            None => world.start_state(&mut rng),
        };
        let steps = config.steps / threads as u64 + u64::from((i as u64) < config.steps % threads as u64);
        let mut agent = Agent::new(&shared, config.rule, threads == 1 && config.consolidate);
        agent.begin(start)?;
        agents.push((agent, config.explorer.build::<D>(), rng, steps));
    }
    let began = Instant::now();
    let results: Vec<Result<Agent<'_, D>>> = std::thread::scope(|scope| {
        let handles: Vec<_> = agents
            .into_iter()
            .map(|(mut agent, mut explorer, mut rng, steps)| {
                let stop = &stop;
                scope.spawn(move || {
                    let walked = agent.walk(world, &mut *explorer, &mut rng, steps, stop);
                    if walked.is_err() {
                        stop.store(true, Ordering::Relaxed);
                    }
                    walked.map(|()| agent)
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
            .collect()
    });
    let seconds = began.elapsed().as_secs_f64();
    let agents = results.into_iter().collect::<Result<Vec<_>>>()?;

    let n = shared.len();
    let mut table = shared.to_table(config.limit)?;
    // Every agent's observed costs, merged: the world is deterministic.
    let mut cost = vec![D::INFINITY; n * actions];
    for agent in &agents {
        for (c, &a) in cost.iter_mut().zip(&agent.action_cost) {
            if !c.is_finite() {
                *c = a;
            }
        }
    }
    let tried = cost.iter().filter(|c| c.is_finite()).count();
    let fraction_tried = if n == 0 {
        0.0
    } else {
        tried as f64 / (n * actions) as f64
    };
    let mut consolidated = agents.iter().any(|a| a.consolidated);
    if threads > 1 && config.consolidate && tried == n * actions {
        let unit = agents.iter().all(|a| a.all_unit_costs);
        consolidate(&mut table, &cost, unit);
        consolidated = true;
    }
    Ok(Outcome {
        table,
        agent_steps: agents.iter().map(|a| a.steps).collect(),
        seconds,
        fraction_tried,
        steps_since_improvement: agents
            .iter()
            .map(|a| a.steps - a.last_improvement)
            .min()
            .unwrap_or(0),
        consolidated,
    })
}

/// What the paper update of one shared goal row works on: the agent's own
/// counters, their block minima, last actions and scratch row (cut to the
/// row count `goal_cells.len()`, or its number of blocks), and the shared
/// cells. `via` only with the forward relaxation, `version` only with the
/// backward rules.
struct GoalPass<'a, D: Packed> {
    since: &'a mut [D],
    since_min: &'a mut [D],
    /// This goal row's block bounds ([`Agent::bound`]; empty for the
    /// forward rules).
    bound: &'a mut [D],
    last: &'a [u8],
    cand: &'a mut [D::Word],
    /// The goal's own row (its column is the cycle through it).
    goal: Row,
    goal_cells: &'a [D::Cell],
    via: &'a [D::Cell],
    version: &'a [AtomicU64],
}

avx2_dispatch! {
    /// The paper update of one shared goal row (see [`Agent::paper_update`]),
    /// using AVX2 for the private passes where the processor has it.
    fn update_goal_row[D: Packed, const BACKWARD: bool, const FORWARD: bool](pass: GoalPass<'_, D>, cost: D) -> bool
        => update_goal_row_portable::<D, BACKWARD, FORWARD>;
}

/// Rows per block of the gap test: each agent keeps the smallest of its
/// time-since counters per block ([`Agent::since_min`]), and a block with
/// no recent enough state is not read at all.
const SPAN: usize = 64;

/// Entries compared, branch-free, before a block's improvements are stored.
const LANES: usize = 16;

/// Stores each of `cands` that beats its cell (the lock-free minimum);
/// `first` is the first cell's source row. Returns whether any was stored.
#[inline(always)]
fn store_block<D: Packed, const BACKWARD: bool>(
    cands: &[D::Word],
    cells: &[D::Cell],
    version: &[AtomicU64],
    first: Row,
) -> bool {
    let mut improved = false;
    for (j, (&c, cell)) in cands.iter().zip(cells).enumerate() {
        if D::lower_word(cell, c) {
            improved = true;
            if BACKWARD {
                version[first + j].fetch_add(1, Ordering::Release);
            }
        }
    }
    improved
}

/// Every counter advances (a pass over private memory, so it vectorises),
/// then block by block [`relax_span`] — except, without the forward
/// relaxation, where no entry can improve.
///
/// Only a state this agent visited since *its own* previous visit to the
/// goal can improve: for any other, this agent's update at that visit
/// already lowered the entry to at most the time-since of that moment,
/// which is shorter than today's by the time since; entries only ever
/// decrease (other agents, backups and consolidation only lower them). So
/// a block whose smallest counter exceeds the goal's own (which counts: it
/// is the cycle) is skipped without one atomic load. If the goal was not
/// visited before in this walk, its counter is `INFINITY` and nothing is
/// skipped. With the forward relaxation the candidate through the via row
/// can improve anywhere, so every block is read.
///
/// A candidate is a time-since, so also a block whose smallest counter is
/// at least its [bound](Agent::bound) cannot improve (ties keep the stored
/// action) and is skipped. A settled table is then mostly not even read.
#[inline(always)]
fn update_goal_row_portable<D: Packed, const BACKWARD: bool, const FORWARD: bool>(
    pass: GoalPass<'_, D>,
    cost: D,
) -> bool {
    let GoalPass {
        since,
        since_min,
        bound,
        last,
        cand,
        goal,
        goal_cells,
        via,
        version,
    } = pass;
    let n = goal_cells.len();
    let (since, last, cand) = (&mut since[..n], &last[..n], &mut cand[..n]);
    let since_min = &mut since_min[..n.div_ceil(SPAN)];
    // Saturating additions of one cost keep the minima exact.
    for m in since_min.iter_mut() {
        *m = m.add(cost);
    }
    for e in since.iter_mut() {
        *e = e.add(cost);
    }
    let recent = since[goal];
    let bounded = !FORWARD && !bound.is_empty();
    let bound = if bounded {
        &mut bound[..since_min.len()]
    } else {
        &mut bound[..0]
    };
    macro_rules! wanted {
        ($b:expr, $m:expr) => {
            FORWARD || ($m <= recent && (!bounded || $m < bound[$b]))
        };
    }
    // Ask for every block that will be read before reading any, so that
    // the goal row's cache misses overlap.
    #[cfg(target_arch = "x86_64")]
    if !FORWARD {
        for (b, &m) in since_min.iter().enumerate() {
            if wanted!(b, m) {
                prefetch(&goal_cells[b * SPAN..n.min(b * SPAN + SPAN)]);
            }
        }
    }
    let mut improved = false;
    for (b, &m) in since_min.iter().enumerate() {
        if wanted!(b, m) {
            let r = b * SPAN..n.min(b * SPAN + SPAN);
            let (better, top) = relax_span::<D, BACKWARD, FORWARD>(
                &since[r.clone()],
                &last[r.clone()],
                &mut cand[r.clone()],
                &goal_cells[r.clone()],
                if FORWARD { &via[r.clone()] } else { &via[..0] },
                version,
                r.start,
                cost,
            );
            improved |= better;
            if bounded && r.len() == SPAN {
                bound[b] = D::distance_of(top);
            }
        }
    }
    improved
}

/// One block of [`update_goal_row_portable`], whose first row is `first`:
/// the walked segments become packed candidates, then, `LANES` at a time,
/// the shared words are copied with one relaxed load each (atomics do not
/// vectorise) and everything else runs on the private copies, so it does.
/// Most entries do not improve: only lanes with an improvement take the
/// compare-and-swap path, which reloads.
///
/// Also returns, without the forward relaxation and for a block of whole
/// groups, a word whose distance bounds every entry of the block from now
/// on: the largest over the lanes of the smaller of the candidate and the
/// word loaded (an entry only decreases, and one that the candidate beats
/// is lowered to it).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn relax_span<D: Packed, const BACKWARD: bool, const FORWARD: bool>(
    since: &[D],
    last: &[u8],
    cand: &mut [D::Word],
    goal_cells: &[D::Cell],
    via: &[D::Cell],
    version: &[AtomicU64],
    first: Row,
    cost: D,
) -> (bool, D::Word) {
    let n = goal_cells.len();
    let (since, last, cand) = (&since[..n], &last[..n], &mut cand[..n]);
    let mut top = D::Word::default();
    for i in 0..n {
        cand[i] = D::pack(since[i], last[i]);
    }
    let mut improved = false;
    let mut blocks = cand.chunks_exact_mut(LANES).zip(goal_cells.chunks_exact(LANES));
    for (b, (cands, cells)) in blocks.by_ref().enumerate() {
        let cands: &mut [D::Word; LANES] = cands.try_into().expect("a whole block");
        let mut any = false;
        if FORWARD {
            // Copied first, so that the relaxation vectorises.
            let mut cur = [D::Word::default(); LANES];
            for (w, cell) in cur.iter_mut().zip(cells) {
                *w = D::load(cell);
            }
            let mut vias = [D::Word::default(); LANES];
            for (w, cell) in vias.iter_mut().zip(&via[b * LANES..(b + 1) * LANES]) {
                *w = D::load(cell);
            }
            for ((c, &v), &w) in cands.iter_mut().zip(&vias).zip(&cur) {
                let f = D::extend(v, cost);
                // A walked segment wins ties: it is the paper's own record.
                *c = if D::beats(f, *c) { f } else { *c };
                any |= D::beats(*c, w);
            }
        } else {
            // Compared as loaded: a copy would only add stores.
            for (&c, cell) in cands.iter().zip(cells) {
                let w = D::load(cell);
                any |= D::beats(c, w);
                top = top.max(c.min(w));
            }
        }
        if any {
            improved |= store_block::<D, BACKWARD>(cands, cells, version, first + b * LANES);
        }
    }
    // The last, partial group, entry by entry.
    let done = n - n % LANES;
    for (j, c) in cand[done..].iter_mut().enumerate() {
        if FORWARD {
            let f = D::extend(D::load(&via[done + j]), cost);
            if D::beats(f, *c) {
                *c = f;
            }
        }
    }
    improved |= store_block::<D, BACKWARD>(&cand[done..], &goal_cells[done..], version, first + done);
    (improved, top)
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

/// [`Learner::consolidate`]'s pass over `table`, with `cost` the observed
/// cost of each (row, action). Returns whether anything changed.
fn consolidate<D: Distance>(table: &mut Table<D>, cost: &[D], unit: bool) -> bool {
    let n = table.len();
    let a_count = table.action_count();
    let mut succ = vec![(NO_EDGE, D::INFINITY); n * a_count];
    for y in 0..n {
        let (dist, best) = table.goal_row(y);
        for (x, (&d, &b)) in dist.iter().zip(best).enumerate() {
            if b != NO_ACTION && d.is_finite() && d == cost[x * a_count + b as usize] {
                succ[x * a_count + b as usize] = (y as u32, d);
            }
        }
    }
    let before = table.clone();
    solve_from_successors(table, &succ, unit);
    *table != before
}

/// A map slot of a state no agent has reached.
const UNKNOWN: u32 = u32::MAX;
/// A map slot whose row is being claimed.
const CLAIMING: u32 = u32::MAX - 1;

/// What the agents share.
struct Shared<D: Packed> {
    /// The state bound: rows and columns allocated.
    cap: usize,
    actions: usize,
    /// `cells[goal * cap + source]`.
    cells: Vec<D::Cell>,
    /// World state -> row (`UNKNOWN`, `CLAIMING`).
    row_of: Vec<AtomicU32>,
    /// Row -> world state.
    keys: Vec<AtomicU32>,
    /// Rows claimed.
    len: AtomicUsize,
    /// Backward rules: per source row, bumped after each improvement of one
    /// of its entries, so that a backup over an edge whose successor row has
    /// not changed since this agent last backed it up can be skipped (the
    /// shared form of [`Learner`]'s `dirty`/`row_changed` bookkeeping).
    version: Vec<AtomicU64>,
}

impl<D: Packed> Shared<D> {
    #[inline]
    fn len(&self) -> usize {
        self.len.load(Ordering::Acquire)
    }

    #[inline]
    fn cell(&self, from: Row, to: Row) -> &D::Cell {
        &self.cells[to * self.cap + from]
    }

    /// The row of `state`, claiming the next one if no agent has reached it.
    fn claim(&self, state: StateId) -> Result<Row> {
        let slot = self.row_of.get(state as usize).ok_or_else(|| {
            Error::Invalid(format!(
                "the world led to state {state}, but it said it has only {} states",
                self.cap
            ))
        })?;
        let mut spins = 0u32;
        loop {
            match slot.load(Ordering::Acquire) {
                UNKNOWN => {
                    if slot
                        .compare_exchange(UNKNOWN, CLAIMING, Ordering::Acquire, Ordering::Relaxed)
                        .is_ok()
                    {
                        // Distinct states are fewer than `cap`, so the row fits.
                        let row = self.len.fetch_add(1, Ordering::AcqRel);
                        self.keys[row].store(state, Ordering::Relaxed);
                        slot.store(row as u32, Ordering::Release);
                        return Ok(row);
                    }
                }
                CLAIMING => {
                    // Another agent is between its two stores; if it was
                    // preempted there, let it run.
                    spins += 1;
                    if spins < 64 {
                        std::hint::spin_loop();
                    } else {
                        std::thread::yield_now();
                    }
                }
                row => return Ok(row as Row),
            }
        }
    }

    /// A copy as an ordinary table (no agent may be running).
    fn to_table(&self, limit: u128) -> Result<Table<D>> {
        let n = self.len();
        let keys: Vec<StateId> = self.keys[..n].iter().map(|k| k.load(Ordering::Relaxed)).collect();
        let mut table = Table::<D>::with_states(self.actions, &keys, limit)?;
        for g in 0..n {
            let (dist, best) = table.goal_row_mut(g);
            for (i, cell) in self.cells[g * self.cap..g * self.cap + n].iter().enumerate() {
                (dist[i], best[i]) = D::read(cell);
            }
        }
        Ok(table)
    }

    /// Overwrites the shared entries with `table`'s (no agent may be running).
    fn load_table(&self, table: &Table<D>) {
        let n = table.len();
        for g in 0..n {
            let (dist, best) = table.goal_row(g);
            for (i, cell) in self.cells[g * self.cap..g * self.cap + n].iter().enumerate() {
                D::write(cell, dist[i], best[i]);
            }
        }
    }
}

/// One agent: its own walk and memory, the shared table.
struct Agent<'s, D: Packed> {
    shared: &'s Shared<D>,
    rule: Rule,
    /// Time since each row's last visit (saturating), as in [`Learner`].
    since: Vec<D>,
    /// The smallest of `since` in each block of [`SPAN`] rows, kept exact:
    /// the paper update skips a block none of whose states is recent enough.
    since_min: Vec<D>,
    /// Without the forward relaxation: per goal row and block of [`SPAN`]
    /// source rows, a bound on the block's largest distance as this agent
    /// last read it (`INFINITY`: none). Entries only decrease, so a bound
    /// stays true however stale; it is taken only over whole blocks, whose
    /// rows are fixed.
    bound: Vec<D>,
    /// Scratch: the paper update's packed candidates.
    cand: Vec<D::Word>,
    /// Action this agent last took in each row (`NO_ACTION` if none).
    last: Vec<u8>,
    /// Times this agent tried each (row, action), saturating.
    tried: Vec<u32>,
    pairs_tried: u64,
    /// Cost each (row, action) took when this agent tried it.
    action_cost: Vec<D>,
    all_unit_costs: bool,
    /// Backward rules: per (row, action), one past the successor row's
    /// version at this agent's last backup over it (0: never).
    backed_up: Vec<u64>,
    current: Row,
    current_state: StateId,
    steps: u64,
    last_improvement: u64,
    /// Consolidate when the last pair is tried (one agent only).
    consolidate_when_all_tried: bool,
    consolidated: bool,
}

impl<'s, D: Packed> Agent<'s, D> {
    fn new(shared: &'s Shared<D>, rule: Rule, consolidate_when_all_tried: bool) -> Self {
        let (cap, a) = (shared.cap, shared.actions);
        Agent {
            shared,
            rule,
            since: vec![D::INFINITY; cap],
            since_min: vec![D::INFINITY; cap.div_ceil(SPAN)],
            bound: if rule.forward() {
                Vec::new()
            } else {
                vec![D::INFINITY; cap * cap.div_ceil(SPAN)]
            },
            cand: vec![D::pack(D::INFINITY, NO_ACTION); cap],
            last: vec![NO_ACTION; cap],
            tried: vec![0; cap * a],
            pairs_tried: 0,
            action_cost: vec![D::INFINITY; cap * a],
            all_unit_costs: true,
            backed_up: if rule.backward() {
                vec![0; cap * a]
            } else {
                Vec::new()
            },
            current: 0,
            current_state: 0,
            steps: 0,
            last_improvement: 0,
            consolidate_when_all_tried,
            consolidated: false,
        }
    }

    fn begin(&mut self, state: StateId) -> Result<()> {
        let row = self.shared.claim(state)?;
        self.since.fill(D::INFINITY);
        self.since_min.fill(D::INFINITY);
        self.since[row] = D::ZERO;
        self.since_min[row / SPAN] = D::ZERO;
        self.current = row;
        self.current_state = state;
        Ok(())
    }

    fn walk<W: World + ?Sized>(
        &mut self,
        world: &W,
        explorer: &mut dyn Explorer<D>,
        rng: &mut SeededRng,
        steps: u64,
        stop: &AtomicBool,
    ) -> Result<()> {
        for done in 0..steps {
            if done % 4096 == 0 && stop.load(Ordering::Relaxed) {
                break;
            }
            let action = explorer.choose(&*self, rng);
            let step = world.step(self.current_state, action);
            self.observe(action, step)?;
        }
        Ok(())
    }

    /// [`Learner::observe`], on the shared table.
    fn observe(&mut self, action: ActionId, step: Step) -> Result<()> {
        let a_count = self.shared.actions;
        if action >= a_count {
            return Err(Error::Invalid(format!(
                "action {action} out of range: the world has {a_count} actions"
            )));
        }
        let cost = D::from_cost(step.cost).ok_or_else(|| {
            Error::Invalid(format!(
                "action cost {} cannot be stored in a {} table (costs must be positive integers that fit)",
                step.cost,
                D::NAME
            ))
        })?;
        let from = self.current;
        self.steps += 1;
        self.last[from] = action as u8;
        let to = self.shared.claim(step.to)?;
        let edge = from * a_count + action;
        let first_try = self.tried[edge] == 0;
        if first_try {
            self.pairs_tried += 1;
        }
        self.tried[edge] = self.tried[edge].saturating_add(1);
        self.action_cost[edge] = cost;
        self.all_unit_costs &= cost.to_f64() == 1.0;
        let forward = self.rule.forward() && from != to;
        let mut improved = match (self.rule.backward(), forward) {
            (false, false) => self.paper_update::<false, false>(from, to, cost),
            (true, false) => self.paper_update::<true, false>(from, to, cost),
            (false, true) => self.paper_update::<false, true>(from, to, cost),
            (true, true) => self.paper_update::<true, true>(from, to, cost),
        };
        self.since[to] = D::ZERO;
        self.since_min[to / SPAN] = D::ZERO;
        if self.rule.backward() {
            improved |= self.bellman_backup(from, action, cost, to);
        }
        if improved {
            self.last_improvement = self.steps;
        }
        self.current = to;
        self.current_state = step.to;
        if first_try
            && self.consolidate_when_all_tried
            && self.pairs_tried == (self.shared.len() * a_count) as u64
        {
            self.consolidate_now()?;
        }
        Ok(())
    }

    /// The paper's update of goal row `goal` on arriving there from `from`,
    /// with the forward relaxation through `from` if `FORWARD`. `BACKWARD`:
    /// record improved source rows for the backups' skipping.
    #[inline]
    fn paper_update<const BACKWARD: bool, const FORWARD: bool>(
        &mut self,
        from: Row,
        goal: Row,
        cost: D,
    ) -> bool {
        let sh = self.shared;
        let n = sh.len();
        let cap = sh.cap;
        let goal_cells = &sh.cells[goal * cap..goal * cap + n];
        let via = if FORWARD {
            &sh.cells[from * cap..from * cap + n]
        } else {
            &sh.cells[..0]
        };
        let blocks = n.div_ceil(SPAN);
        // Forward rules keep no bounds, also on a self-loop (no relaxation).
        let bound = if self.bound.is_empty() {
            &mut self.bound[..]
        } else {
            let at = goal * cap.div_ceil(SPAN);
            &mut self.bound[at..at + blocks]
        };
        let pass = GoalPass {
            since: &mut self.since[..n],
            since_min: &mut self.since_min[..blocks],
            bound,
            last: &self.last[..n],
            cand: &mut self.cand[..n],
            goal,
            goal_cells,
            via,
            version: &sh.version,
        };
        update_goal_row::<D, BACKWARD, FORWARD>(pass, cost)
    }

    /// One-step backup `d[from][g] ← min(d[from][g], cost + d[to][g])` for
    /// every goal `g`, skipped when row `to` has not changed since this
    /// agent's last backup over the same edge (which would be a no-op).
    fn bellman_backup(&mut self, from: Row, action: ActionId, cost: D, to: Row) -> bool {
        let sh = self.shared;
        let edge = from * sh.actions + action;
        // Acquire: the entries written before the version was bumped are
        // visible to the reads below.
        let version = sh.version[to].load(Ordering::Acquire);
        if self.backed_up[edge] == version + 1 {
            return false;
        }
        let n = sh.len();
        let mut improved = false;
        for g in 0..n {
            let cand = cost.add(D::read_distance(sh.cell(to, g)));
            let cell = sh.cell(from, g);
            if cand < D::read_distance(cell) && D::lower(cell, cand, action as u8) {
                improved = true;
            }
        }
        if improved {
            sh.version[from].fetch_add(1, Ordering::Release);
        }
        self.backed_up[edge] = version + 1;
        improved
    }

    /// Consolidation on the shared table (only while this is the only agent).
    fn consolidate_now(&mut self) -> Result<()> {
        let mut table = self.shared.to_table(u128::MAX)?;
        let n = table.len();
        if consolidate(
            &mut table,
            &self.action_cost[..n * self.shared.actions],
            self.all_unit_costs,
        ) {
            self.shared.load_table(&table);
            // Consolidation makes entries exact, so it only lowers them; but
            // the bounds are cheap to forget and then certainly true.
            self.bound.fill(D::INFINITY);
            for v in &self.shared.version {
                v.fetch_add(1, Ordering::Release);
            }
            self.last_improvement = self.steps;
        }
        self.consolidated = true;
        Ok(())
    }
}

impl<D: Packed> AgentView<D> for Agent<'_, D> {
    fn action_count(&self) -> usize {
        self.shared.actions
    }
    fn rows(&self) -> usize {
        self.shared.len()
    }
    fn current_row(&self) -> Option<Row> {
        Some(self.current)
    }
    fn current_state(&self) -> Option<StateId> {
        Some(self.current_state)
    }
    fn last_action(&self, row: Row) -> Option<ActionId> {
        match self.last[row] {
            NO_ACTION => None,
            a => Some(a as ActionId),
        }
    }
    fn tried(&self, row: Row, action: ActionId) -> u32 {
        self.tried[row * self.shared.actions + action]
    }
    fn fraction_tried(&self) -> f64 {
        let total = (self.shared.len() * self.shared.actions) as u64;
        if total == 0 {
            0.0
        } else {
            self.pairs_tried as f64 / total as f64
        }
    }
    fn steps(&self) -> u64 {
        self.steps
    }
    fn is_terminal(&self, _: Row) -> bool {
        false
    }
    fn distance(&self, from: Row, to: Row) -> D {
        D::read_distance(self.shared.cell(from, to))
    }
    fn best(&self, from: Row, to: Row) -> Option<ActionId> {
        match D::read(self.shared.cell(from, to)).1 {
            NO_ACTION => None,
            a => Some(a as ActionId),
        }
    }
}
