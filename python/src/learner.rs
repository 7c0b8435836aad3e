//! `asad.Learner` and `asad.learn`: the crate's learners, step by step or in
//! long runs with the interpreter released.

use std::time::{Duration, Instant};

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, TryLockError};

use asad::learn::{Explorer, ExplorerKind, Rule};
use asad::table::{AnyTable, check_size};
use asad::train::{Config, Outcome, Session};
use asad::world::analysis::distance_kind_for;
use asad::world::{StateId, Step};
use asad::{Distance, DistanceKind, Model, SeededRng};
use pyo3::exceptions::{PyIndexError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use rand::SeedableRng;

use crate::table::{Naming, Table};
use crate::world::{SharedWorld, World, action_arg};
use crate::{distance_named, explorer_named, rule_named, to_py};

/// How often a long run looks for Ctrl-C (and other signals): often enough
/// to feel immediate, rarely enough that taking the interpreter back costs
/// nothing measurable.
const SIGNAL_CHECK: Duration = Duration::from_millis(50);

/// State ids a learner without a state count accepts: below 2^24, so that a
/// stray huge id cannot make the table's id index take gigabytes.
const DEFAULT_MAX_STATE: u64 = 1 << 24;

/// A learner and its explorer, of one distance type.
pub(crate) struct Core<D: Distance> {
    pub(crate) learner: asad::learn::Learner<D>,
    explorer: Box<dyn Explorer<D> + Send + Sync>,
    /// With `watch=True`: notices and repairs changes (`asad::learn::Watcher`).
    watcher: Option<asad::learn::Watcher>,
}

asad::by_distance_enum! {
    /// A [`Core`] of the distance type picked at run time.
    pub(crate) enum AnyCore = Core;
}

macro_rules! with_core {
    ($any:expr, $c:ident => $body:expr) => {
        asad::with_any!(AnyCore, $any, $c => $body)
    };
}

impl<D: Distance> Core<D> {
    fn new(rule: Rule, explorer: ExplorerKind, actions: usize, consolidate: bool) -> Self {
        Core {
            learner: asad::learn::Learner::new(rule, actions).with_consolidation(consolidate),
            explorer: explorer.build(),
            watcher: None,
        }
    }

    /// Runs `steps` steps in `world`, looking for signals every
    /// [`SIGNAL_CHECK`] (with the interpreter taken back just for that).
    /// Returns the steps taken and the signal's exception, if one stopped it.
    fn run(
        &mut self,
        world: &(dyn Model + Send + Sync),
        rng: &mut SeededRng,
        steps: u64,
    ) -> (asad::Result<u64>, Option<PyErr>) {
        let mut stopped = None;
        let mut last_check = Instant::now();
        let taken = asad::learn::run_while(world, &mut self.learner, &mut *self.explorer, rng, steps, |_| {
            if last_check.elapsed() < SIGNAL_CHECK {
                return true;
            }
            last_check = Instant::now();
            match Python::attach(|py| py.check_signals()) {
                Ok(()) => true,
                Err(e) => {
                    stopped = Some(e);
                    false
                }
            }
        });
        (taken, stopped)
    }
}

impl AnyCore {
    fn new(
        kind: DistanceKind,
        rule: Rule,
        explorer: ExplorerKind,
        actions: usize,
        consolidate: bool,
    ) -> Self {
        asad::with_distance!(kind, D => Core::<D>::new(rule, explorer, actions, consolidate).into())
    }

    fn check_fits(&self, states: usize, limit: u128) -> PyResult<()> {
        asad::with_distance!(self.kind(), D => check_size::<D>(states, limit)).map_err(to_py)
    }
}

/// A model-free learner: it sees only the transitions of its own walk.
///
/// Drive it yourself (`begin_episode`, `choose`, `observe`) for an
/// environment that only steps from where it is, or let it walk a `World`
/// with `run`. Every random choice (the explorer's, the start state's) is
/// drawn from `seed`.
#[pyclass(name = "Learner", module = "asad", frozen)]
pub struct Learner {
    rule: Rule,
    explorer: ExplorerKind,
    seed: u64,
    /// What the calls change. `run` and `consolidate` hold it while the
    /// interpreter is released; a call from another thread meanwhile is
    /// refused with a `RuntimeError` saying the learner is busy
    /// ([`Learner::state`]), where pyo3's own borrow check said only
    /// "Already mutably borrowed".
    state: Mutex<State>,
}

/// The part of a [`Learner`] that calls change.
struct State {
    core: AnyCore,
    rng: SeededRng,
    /// Largest state id + 1 accepted by `observe` and `begin_episode`.
    max_state: u64,
    /// The world it was made for or last ran on: labels its tables.
    world: Option<Py<World>>,
}

impl Learner {
    /// The learner's state, or the `RuntimeError` of a learner busy in
    /// another thread's `run` or `consolidate` (never a wait: the other
    /// call may take hours, and a signal handler on this thread must not
    /// hang). A call that panicked left no half-made change that matters
    /// here (a table is always one a walk could have made), so a poisoned
    /// lock is taken as it is.
    fn state(&self) -> PyResult<MutexGuard<'_, State>> {
        match self.state.try_lock() {
            Ok(g) => Ok(g),
            Err(TryLockError::Poisoned(p)) => Ok(p.into_inner()),
            Err(TryLockError::WouldBlock) => Err(PyRuntimeError::new_err(
                "this Learner is busy: Learner.run (or consolidate) is running in another thread; call it again once that returns",
            )),
        }
    }
}

impl State {
    /// `run` walks the world the learner learns: the one it was made for
    /// or first ran on. Another world's states would land in the same rows
    /// (a table mixing two worlds, below the truth of either); so would a
    /// world after steps observed by hand, and a world larger than
    /// `states=`.
    fn check_same_world(&self, py: Python<'_>, world: &Bound<'_, World>) -> PyResult<()> {
        let new = &world.get().source;
        if let Some(own) = &self.world {
            let own = &own.bind(py).get().source;
            if own != new {
                return Err(PyValueError::new_err(format!(
                    "this Learner learns world '{}'; run walks that world only (make a new Learner for '{}')",
                    own.spec, new.spec
                )));
            }
            return Ok(());
        }
        if self.steps() > 0 {
            return Err(PyValueError::new_err(format!(
                "this Learner has observed {} steps of an environment of its own; run cannot walk world '{}' into the same table (make a new Learner)",
                self.steps(),
                new.spec
            )));
        }
        let states = world.get().inner.state_count() as u64;
        if states > self.max_state {
            return Err(PyValueError::new_err(format!(
                "world '{}' has {states} states; this Learner was made for states={}",
                new.spec, self.max_state
            )));
        }
        Ok(())
    }

    fn check_state(&self, state: i64) -> PyResult<StateId> {
        if state < 0 || state as u64 >= self.max_state {
            return Err(PyIndexError::new_err(format!(
                "state {state} out of range: this learner takes states 0 to {} (pass states=N to the constructor for more)",
                self.max_state - 1
            )));
        }
        Ok(state as StateId)
    }

    fn action_count(&self) -> usize {
        with_core!(&self.core, c => c.learner.table().action_count())
    }

    fn steps(&self) -> u64 {
        with_core!(&self.core, c => c.learner.steps())
    }

    fn states(&self) -> usize {
        with_core!(&self.core, c => c.learner.table().len())
    }
}

#[pymethods]
impl Learner {
    /// `actions` is the number of actions, or a `World` (which then also
    /// fixes the distance type and the states, and labels the tables).
    ///
    /// `distance`: `"u16"`, `"u32"`, `"f64"` or `"octile"` (costs 1 and √2,
    /// exactly); by default the smallest that
    /// the world's costs fit, and for a bare action count `"u16"` if
    /// `states` is below 65535, else `"u32"` (unit or integer costs: pass
    /// `"f64"` for fractional ones). `states`: the number of states, if
    /// known (ids must then be below it). `consolidate`: close the table
    /// over everything walked each time the last untried (state, action)
    /// pair is tried, which makes it exact at that moment.
    #[new]
    ///
    /// `watch`: compare every outcome of `observe` with the last outcome of
    /// the same (state, action); when the environment's dynamics changed,
    /// raise and repair every entry that relied on the old outcome, so the
    /// table keeps being true of the environment as it is now. It costs
    /// O(1) per step and changes nothing on an environment that does not
    /// change. `detections` counts what it noticed, and `nondeterministic`
    /// names a (state, action) that keeps leading to different places.
    #[pyo3(signature = (actions, *, rule = None, explore = None, seed = asad::train::DEFAULT_SEED, distance = None, states = None, consolidate = None, watch = false))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        actions: &Bound<'_, PyAny>,
        rule: Option<&str>,
        explore: Option<&str>,
        seed: u64,
        distance: Option<&str>,
        states: Option<u64>,
        consolidate: Option<bool>,
        watch: bool,
    ) -> PyResult<Self> {
        let rule = rule.map_or(Ok(asad::train::DEFAULT_RULE), rule_named)?;
        let explorer = explore.map_or(Ok(asad::train::DEFAULT_EXPLORER), explorer_named)?;
        let consolidate = consolidate.unwrap_or_else(|| asad::train::default_consolidation(rule));
        let (action_count, kind, max_state, world) = if let Ok(w) = actions.cast::<World>() {
            let inner = &w.get().inner;
            let kind = match distance {
                Some(d) => distance_named(d)?,
                None => distance_kind_for(&**inner),
            };
            (
                inner.action_count(),
                kind,
                inner.state_count() as u64,
                Some(w.clone().unbind()),
            )
        } else {
            let count: i64 = actions.extract().map_err(|_| {
                PyTypeError::new_err("actions is an int (the number of actions) or an asad.World")
            })?;
            if !(1..=asad::world::MAX_ACTIONS as i64).contains(&count) {
                return Err(PyValueError::new_err(format!(
                    "{count} actions: a learner takes 1 to {}",
                    asad::world::MAX_ACTIONS
                )));
            }
            let max_state = states.unwrap_or(DEFAULT_MAX_STATE);
            if max_state == 0 || max_state >= u32::MAX as u64 {
                return Err(PyValueError::new_err(format!(
                    "states={max_state}: expected 1 to {}",
                    u32::MAX - 1
                )));
            }
            let kind = match distance {
                Some(d) => distance_named(d)?,
                None if states.is_some_and(|n| n < u16::MAX as u64) => DistanceKind::U16,
                None => DistanceKind::U32,
            };
            (count as usize, kind, max_state, None)
        };
        let mut core = AnyCore::new(kind, rule, explorer, action_count, consolidate);
        if watch {
            with_core!(&mut core, c => c.watcher = Some(asad::learn::Watcher::new(action_count)));
        }
        Ok(Learner {
            rule,
            explorer,
            seed,
            state: Mutex::new(State {
                core,
                rng: SeededRng::seed_from_u64(seed),
                max_state,
                world,
            }),
        })
    }

    /// Starts (or restarts) the walk in `state`: an episode boundary. A
    /// restart is a teleport, and no path is ever recorded across it.
    fn begin_episode(&self, state: i64) -> PyResult<()> {
        let mut st = self.state()?;
        let s = st.check_state(state)?;
        with_core!(&mut st.core, c => {
            c.learner.make_room_for(s, asad::memory::default_limit).map_err(to_py)?;
            c.learner.begin_episode(s);
        });
        Ok(())
    }

    /// Marks the current state as terminal: the episode ended on arriving
    /// there (Gymnasium's `terminated`), so it has no action to try.
    /// Explorers then stop heading for it, and `fraction_tried` (and
    /// `consolidate=True`) no longer wait for it. Not for `truncated`: a
    /// time limit says nothing about the state. Call `begin_episode` next.
    fn mark_terminal(&self) -> PyResult<()> {
        with_core!(&mut self.state()?.core, c => match &mut c.watcher {
            None => c.learner.mark_terminal(),
            Some(w) => w.mark_terminal(&mut c.learner),
        })
        .map_err(to_py)
    }

    /// The explorer's next action in the current state.
    fn choose(&self) -> PyResult<usize> {
        let mut st = self.state()?;
        let State { core, rng, .. } = &mut *st;
        with_core!(core, c => {
            if c.learner.current_row().is_none() {
                return Err(PyRuntimeError::new_err("no walk has begun: call begin_episode(state) first"));
            }
            Ok(c.explorer.choose(&c.learner, rng))
        })
    }

    /// Records one transition: in the current state, `action` took `cost`
    /// and led to `state`.
    #[pyo3(signature = (action, state, cost = 1.0))]
    fn observe(&self, action: i64, state: i64, cost: f64) -> PyResult<()> {
        let mut st = self.state()?;
        let a = action_arg(action, st.action_count())?;
        let to = st.check_state(state)?;
        // Within the memory limit as a `World`'s learner is (`run`): a
        // MemoryError, not an interpreter aborted when the system refuses.
        with_core!(&mut st.core, c => c.learner.make_room_for(to, asad::memory::default_limit))
            .map_err(to_py)?;
        with_core!(&mut st.core, c => match &mut c.watcher {
            None => c.learner.observe(a, Step { to, cost }),
            Some(w) => w.observe(&mut c.learner, a, Step { to, cost }).map(|_| {
                if c.learner.steps().is_multiple_of(asad::train::changing::SETTLE_EVERY) {
                    w.settle(&mut c.learner);
                }
            }),
        })
        .map_err(to_py)
    }

    /// With `watch=True`: what was noticed, as a dict (`outcome`, `cost`,
    /// `lyapunov`, `raised`, `consolidations`, `nondeterministic_pairs`);
    /// `None` without.
    #[getter]
    fn detections(&self, py: Python<'_>) -> PyResult<Option<Py<PyAny>>> {
        let d = with_core!(&self.state()?.core, c => c.watcher.as_ref().map(|w| w.detections()));
        let Some(d) = d else { return Ok(None) };
        let dict = pyo3::types::PyDict::new(py);
        dict.set_item("outcome", d.outcome)?;
        dict.set_item("cost", d.cost)?;
        dict.set_item("lyapunov", d.lyapunov)?;
        dict.set_item("raised", d.raised)?;
        dict.set_item("consolidations", d.consolidations)?;
        dict.set_item("nondeterministic_pairs", d.nondeterministic_pairs)?;
        Ok(Some(dict.into_any().unbind()))
    }

    /// With `watch=True`: the first (state, action) that kept leading to
    /// different places (the environment is not deterministic), or `None`.
    #[getter]
    fn nondeterministic(&self) -> PyResult<Option<(StateId, usize)>> {
        Ok(with_core!(&self.state()?.core, c => c.watcher.as_ref().and_then(|w| w.first_nondeterministic())))
    }

    /// Walks `world` for `steps` steps (starting at its start state if no
    /// walk has begun), with the interpreter released, so other Python
    /// threads run meanwhile. Ctrl-C stops it within a fraction of a second
    /// with `KeyboardInterrupt`, keeping what was learned until then.
    /// Returns the steps taken.
    #[pyo3(signature = (world, steps))]
    fn run(&self, py: Python<'_>, world: &Bound<'_, World>, steps: u64) -> PyResult<u64> {
        let mut st = self.state()?;
        let w: SharedWorld = world.get().inner.clone();
        if w.action_count() != st.action_count() {
            return Err(PyValueError::new_err(format!(
                "the world has {} actions, this learner {}",
                w.action_count(),
                st.action_count()
            )));
        }
        st.check_same_world(py, world)?;
        let states = w.state_count() as u64;
        st.max_state = st.max_state.max(states);
        st.core
            .check_fits(w.state_count(), asad::memory::default_limit())?;
        st.world = Some(world.clone().unbind());
        let State { core, rng, .. } = &mut *st;
        let (taken, stopped) = py.detach(|| with_core!(core, c => c.run(&*w, rng, steps)));
        if let Some(e) = stopped {
            return Err(e);
        }
        taken.map_err(to_py)
    }

    /// Relaxes the table through itself: afterwards every entry is the
    /// shortest path over every transition walked so far. O(N³). Returns
    /// whether anything improved.
    fn consolidate(&self, py: Python<'_>) -> PyResult<bool> {
        let core = &mut self.state()?.core;
        Ok(py.detach(|| with_core!(core, c => c.learner.consolidate())))
    }

    /// A copy of the table learned so far. Tables of a learner made for (or
    /// run on) a `World` carry that world. Others are of an external
    /// environment called `name`, whose state `s` is labelled
    /// `str(s + state_offset)` and whose actions are labelled
    /// `action_labels` (default `"0"`, `"1"`, …).
    #[pyo3(signature = (*, name = None, state_offset = 0, action_labels = None))]
    fn table(
        &self,
        py: Python<'_>,
        name: Option<String>,
        state_offset: i64,
        action_labels: Option<Vec<String>>,
    ) -> PyResult<Table> {
        let mut st = self.state()?;
        let any: AnyTable = with_core!(&mut st.core, c => {
            c.learner.refresh();
            c.learner.table().clone().into()
        });
        let steps = st.steps();
        let naming = match &st.world {
            Some(w) if name.is_none() => Naming::World(w.bind(py).get()),
            _ => Naming::External {
                name: name.unwrap_or_else(|| "python".into()),
                state_offset,
                action_labels,
            },
        };
        Table::learned(any, naming, self.rule, self.explorer, self.seed, steps)
    }

    /// Transitions observed so far.
    #[getter]
    fn steps(&self) -> PyResult<u64> {
        Ok(self.state()?.steps())
    }

    /// States discovered so far.
    #[getter]
    fn states(&self) -> PyResult<usize> {
        Ok(self.state()?.states())
    }

    /// The current state, once a walk has begun.
    #[getter]
    fn current_state(&self) -> PyResult<Option<StateId>> {
        Ok(with_core!(&self.state()?.core, c => c.learner.current_state()))
    }

    /// Fraction of (known state, action) pairs tried at least once.
    #[getter]
    fn fraction_tried(&self) -> PyResult<f64> {
        Ok(with_core!(&self.state()?.core, c => c.learner.fraction_tried()))
    }

    /// Transitions observed since the table last improved.
    #[getter]
    fn steps_since_improvement(&self) -> PyResult<u64> {
        Ok(with_core!(&self.state()?.core, c => c.learner.steps_since_improvement()))
    }

    /// Whether it consolidates each time the last untried (state, action)
    /// pair is tried.
    #[getter]
    fn consolidates(&self) -> PyResult<bool> {
        Ok(with_core!(&self.state()?.core, c => c.learner.consolidates()))
    }

    #[getter]
    fn rule(&self) -> &'static str {
        self.rule.name()
    }

    #[getter]
    fn explorer(&self) -> &'static str {
        self.explorer.name()
    }

    #[getter]
    fn seed(&self) -> u64 {
        self.seed
    }

    #[getter(action_count)]
    fn py_action_count(&self) -> PyResult<usize> {
        Ok(self.state()?.action_count())
    }

    #[getter]
    fn distance_type(&self) -> PyResult<&'static str> {
        Ok(self.state()?.core.kind().name())
    }

    fn __repr__(&self) -> String {
        let (rule, explore, seed) = (self.rule.name(), self.explorer.name(), self.seed);
        // A repr never fails: a debugger or a log line may ask for it while
        // another thread runs the learner.
        match self.state() {
            Ok(st) => format!(
                "asad.Learner(rule={rule}, explore={explore}, seed={seed}, {} distances: {} states, {} steps)",
                st.core.kind().name(),
                st.states(),
                st.steps()
            ),
            Err(_) => {
                format!("asad.Learner(rule={rule}, explore={explore}, seed={seed}, busy in another thread)")
            }
        }
    }
}

/// Learns `world` model-free: a walk of `steps` steps from `start` (or the
/// world's start state, drawn from `seed` if it has none), run entirely in
/// Rust with the interpreter released; Ctrl-C stops it with
/// `KeyboardInterrupt`. Returns the learned `Table`. It is the command
/// line's `asad learn`: the same driver (`asad::train::Session`) and the
/// same defaults (rule, explorer, consolidation, memory limit).
/// `memory_limit` is in bytes (the command line's `--memory-limit` is in
/// MiB); by default what the machine has, as on the command line:
/// MemAvailable, or the cgroup's limit where one is set and smaller.
#[pyfunction]
#[pyo3(signature = (world, *, rule = None, explore = None, steps = asad::train::DEFAULT_STEPS, seed = asad::train::DEFAULT_SEED, start = None, distance = None, consolidate = None, memory_limit = None))]
#[allow(clippy::too_many_arguments)]
pub fn learn(
    py: Python<'_>,
    world: &Bound<'_, World>,
    rule: Option<&str>,
    explore: Option<&str>,
    steps: u64,
    seed: u64,
    start: Option<&Bound<'_, PyAny>>,
    distance: Option<&str>,
    consolidate: Option<bool>,
    memory_limit: Option<u128>,
) -> PyResult<Table> {
    let w = world.get();
    let inner: SharedWorld = w.inner.clone();
    let mut config = Config::new(
        rule.map(rule_named).transpose()?,
        memory_limit.unwrap_or_else(asad::memory::default_limit),
    );
    if let Some(e) = explore {
        config.explorer = explorer_named(e)?;
    }
    if let Some(c) = consolidate {
        config.consolidate = c;
    }
    config.steps = steps;
    config.seed = seed;
    config.start = start.map(|s| w.state_arg(s)).transpose()?;
    // Ctrl-C is Python's to raise, not a reason to write a checkpoint file.
    config.checkpoint_on_stop = false;
    let kind = match distance {
        Some(d) => distance_named(d)?,
        None => distance_kind_for(&*inner),
    };
    let (rule, explorer) = (config.rule, config.explorer);
    let (finished, stopped) = py.detach(|| asad::with_distance!(kind, D => train::<D>(&*inner, w, config)));
    let finished = finished.map_err(to_py)?;
    let (Some((table, total)), None) = (finished, stopped.as_ref()) else {
        return Err(stopped.unwrap_or_else(|| PyRuntimeError::new_err("the run was stopped")));
    };
    Table::learned(table, Naming::World(w), rule, explorer, seed, total)
}

/// Runs one training session, looking for signals every [`SIGNAL_CHECK`]
/// (with the interpreter taken back just for that). Returns the table and
/// its step count (`None` if it was stopped), and the signal's exception.
fn train<D: Distance>(
    world: &(dyn Model + Send + Sync),
    w: &World,
    config: Config,
) -> (asad::Result<Option<(AnyTable, u64)>>, Option<PyErr>)
where
    asad::table::Table<D>: Into<AnyTable>,
{
    let session = match Session::<D>::new(world, w.source.clone(), config) {
        Ok(s) => s,
        Err(e) => return (Err(e), None),
    };
    let flag = Arc::new(AtomicUsize::new(0));
    let mut stopped = None;
    let mut last_check = Instant::now();
    let outcome = session.stop_on(Arc::clone(&flag)).run(|_| {
        if last_check.elapsed() < SIGNAL_CHECK {
            return;
        }
        last_check = Instant::now();
        if let Err(e) = Python::attach(|py| py.check_signals()) {
            stopped = Some(e);
            flag.store(1, Ordering::SeqCst);
        }
    });
    match outcome {
        Ok(Outcome::Finished(f)) => (Ok(Some((f.table.into(), f.steps))), None),
        Ok(Outcome::Interrupted(_)) => (Ok(None), stopped),
        Err(e) => (Err(e), stopped),
    }
}
