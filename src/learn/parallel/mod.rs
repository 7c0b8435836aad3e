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

mod agent;
mod kernels;
mod packed;
mod shared;

use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, AtomicUsize, Ordering};
use std::time::Instant;

use rand::SeedableRng;

use agent::Agent;
pub use packed::Packed;
use shared::{CLAIMING, Shared, UNKNOWN};

use crate::distance::DistanceKind;
use crate::error::{Error, Result};
#[cfg(doc)]
use crate::learn::Learner;
use crate::learn::consolidate::consolidate_table;
use crate::learn::kernels::BLOCK;
use crate::learn::{ExplorerKind, Rule};
use crate::rng::SeededRng;
use crate::table::{AnyTable, Table, table_bytes};
use crate::world::{StateId, World};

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
/// As [`learn`]; and [`Error::SharedTable`] for [`DistanceKind::F64`] and
/// [`DistanceKind::Octile`] (a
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
        DistanceKind::F64 => Err(Error::SharedTable(
            "a shared table needs integer distances: this world has non-integer costs (f64 distances), \
             and a distance and its best action cannot be updated together in one atomic word without \
             narrowing the f64; learn it with one thread"
                .into(),
        )),
        DistanceKind::Octile => Err(Error::SharedTable(
            "a shared table packs a distance and its best action in one atomic word, and has no packing \
             for octile distances yet; learn this map with one thread"
                .into(),
        )),
    }
}

/// Runs `config.threads` agents on `world`, sharing one table.
///
/// # Errors
/// [`Error::SharedTable`] for zero threads, [`Rule::Model`], a world without a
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
    let cap = check(world, config)?;
    let threads = config.threads;
    let actions = world.action_count();
    let bytes = bytes_needed::<D>(cap, actions, config.rule, threads);
    if bytes > config.limit {
        return Err(Error::TooLarge {
            states: cap,
            bytes,
            limit: config.limit,
        });
    }
    let shared = Shared::<D> {
        cap,
        actions,
        cells: (0..cap * cap).map(|_| D::unknown()).collect(),
        row_of: (0..cap).map(|_| AtomicU32::new(UNKNOWN)).collect(),
        keys: (0..cap).map(|_| AtomicU32::new(0)).collect(),
        len: AtomicUsize::new(0),
        version: if config.rule.backward() {
            (0..cap).map(|_| AtomicU64::new(0)).collect()
        } else {
            Vec::new()
        },
    };
    let (agents, seconds) = walk_all(world, config, &shared)?;
    merge(config, &shared, &agents, seconds)
}

/// The world's state bound, once the run is known to be possible.
fn check<W: World + ?Sized>(world: &W, config: &Config) -> Result<usize> {
    if config.threads == 0 {
        return Err(Error::SharedTable("threads must be at least 1".into()));
    }
    if config.rule == Rule::Model {
        return Err(Error::SharedTable(
            "rule model cannot share a table: it keeps every observed transition per learner; use one thread"
                .into(),
        ));
    }
    let cap = world.state_count_hint().ok_or_else(|| {
        Error::SharedTable(
            "a shared table is allocated for every state up front, and this world does not say how many states it has"
                .into(),
        )
    })?;
    if cap >= CLAIMING as usize {
        return Err(Error::SharedTable(format!(
            "{cap} states: a shared table holds at most {} states",
            CLAIMING - 1
        )));
    }
    Ok(cap)
}

/// Bytes a run needs: the shared table, the final table, and per agent its
/// counters, last actions and scratch row (and the counters' block minima,
/// and without the forward relaxation the block bounds), and per (state,
/// action) the try count, the observed cost and the backup mark.
fn bytes_needed<D: Packed>(cap: usize, actions: usize, rule: Rule, threads: usize) -> u128 {
    let per_agent = (cap as u128) * (D::BYTES as u128 + 1 + D::CELL_BYTES as u128)
        + (cap.div_ceil(BLOCK) as u128) * D::BYTES as u128
        + if rule.forward() {
            0
        } else {
            (cap as u128) * (cap.div_ceil(BLOCK) as u128) * D::BYTES as u128
        }
        + (cap as u128) * (actions as u128) * (4 + D::BYTES as u128 + 8);
    (cap as u128) * (cap as u128) * D::CELL_BYTES as u128
        + table_bytes::<D>(cap)
        + per_agent * threads as u128
        + (cap as u128) * 16
}

/// Starts every agent, walks them on their threads until their steps are
/// done (or one fails), and returns them with the seconds of the walk.
fn walk_all<'s, D: Packed, W: World + Sync + ?Sized>(
    world: &W,
    config: &Config,
    shared: &'s Shared<D>,
) -> Result<(Vec<Agent<'s, D>>, f64)> {
    let threads = config.threads;
    let stop = AtomicBool::new(false);
    let mut agents = Vec::with_capacity(threads);
    for i in 0..threads {
        let mut rng = agent_rng(config.seed, i);
        let start = match config.start {
            Some(s) => s,
            None => world.start_state(&mut rng),
        };
        let steps = config.steps / threads as u64 + u64::from((i as u64) < config.steps % threads as u64);
        let mut agent = Agent::new(shared, config.rule, threads == 1 && config.consolidate);
        agent.begin(start)?;
        agents.push((agent, config.explorer.build::<D>(), rng, steps));
    }
    let began = Instant::now();
    let results: Vec<Result<Agent<'s, D>>> = std::thread::scope(|scope| {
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
    Ok((results.into_iter().collect::<Result<_>>()?, seconds))
}

/// The run's table and figures, once every agent has finished: the agents'
/// observed costs merged (the world is deterministic), and consolidation
/// if every known pair was tried by some agent.
fn merge<D: Packed>(
    config: &Config,
    shared: &Shared<D>,
    agents: &[Agent<'_, D>],
    seconds: f64,
) -> Result<Outcome<Table<D>>> {
    let n = shared.len();
    let actions = shared.actions;
    let mut table = shared.to_table(config.limit)?;
    let mut cost = vec![D::INFINITY; n * actions];
    for agent in agents {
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
    if config.threads > 1 && config.consolidate && tried == n * actions {
        let unit = agents.iter().all(|a| a.all_unit_costs);
        consolidate_table(&mut table, &cost, unit);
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
