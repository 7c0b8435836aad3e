//! [`Session`]: one training run, as the command line's `asad learn` and
//! Python's `asad.learn` run it: the walk, the stopping rules, the learning
//! curve, checkpoints on a cadence and on interrupt, and resumption.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use rand::SeedableRng;

use super::checkpoint::{self, Checkpoint, Run};
use super::config::{Config, PLAN_SCHEMA, StoredPlan, check_memory, stored_plan};
use super::outcome::{Finished, Interrupted, Outcome, Phase, Stopped, Unsaved};
use super::outputs::{RunIdentity, clear_stale_temporaries, guard_checkpoints, rescue};
use super::until::Checkpoints;
use crate::baseline::all_pairs_bfs_unless_stopped;
use crate::distance::{Distance, DistanceKind};
use crate::error::{Error, Result};
use crate::eval::{
    Evaluation, ExactnessCheck, evaluate_unless_stopped, evaluate_world, exact_by_construction,
};
#[cfg(doc)]
use crate::learn::Rule;
use crate::learn::{self, Explorer, Learner, Progress};
use crate::rng::SeededRng;
use crate::table::{AnyTable, Table};
use crate::world::{Model, WorldSource};

/// One training run: a learner, its explorer and generator, walking one
/// world under a [`Config`].
///
/// # Examples
/// ```
/// use asad::train::{Config, Outcome, Session};
/// use asad::world;
///
/// let w = world::load("paper-arm:20").unwrap();
/// let mut config = Config::new(None, u128::MAX);
/// config.until_exact = true;
/// let session = Session::<u16>::new(&*w.world, w.source.clone(), config).unwrap();
/// let Outcome::Finished(done) = session.run(|_| {}).unwrap() else { unreachable!() };
/// assert!(done.exact_at.is_some());
/// // The run's own check of the final table, against the world's model.
/// assert!(done.evaluation.expect("checked when it stopped").is_exact());
/// let truth = asad::baseline::all_pairs_bfs(&*w.world, u128::MAX).unwrap();
/// assert!(asad::eval::evaluate(&*w.world, &done.table, &truth, false).is_exact());
/// ```
pub struct Session<'w, D: Distance> {
    world: &'w dyn Model,
    source: WorldSource,
    config: Config,
    learner: Learner<D>,
    explorer: Box<dyn Explorer<D> + Send + Sync>,
    rng: SeededRng,
    curve_rows: Vec<String>,
    exact_at: Option<u64>,
    /// Learning time of earlier sessions of this run.
    earlier_seconds: f64,
    resumed: Option<(PathBuf, u64)>,
    stop: Option<Arc<AtomicUsize>>,
    /// The evaluation at the learner's step is still to do (the run was
    /// stopped during it).
    check_pending: bool,
    on_phase: Option<Box<dyn FnMut(Phase) + 'w>>,
    unsaved: Vec<Unsaved>,
    /// A periodic checkpoint that could not be written; no more are tried.
    periodic_failure: Option<Error>,
    /// `--until-exact` without a curve: exactness checked incrementally,
    /// against the model, with no truth table.
    exactness: Option<ExactnessCheck<D>>,
    /// The evaluation of the table as it is now, if a check made one.
    evaluation: Option<Evaluation>,
}

impl<'w, D: Distance> Session<'w, D>
where
    Table<D>: Into<AnyTable>,
{
    /// A new run on `world` (loaded from `source`, which checkpoints record).
    ///
    /// # Errors
    /// [`Error::TooLarge`] if the learner would not fit in
    /// [`Config::limit`].
    pub fn new(world: &'w dyn Model, source: WorldSource, config: Config) -> Result<Self> {
        before_walking::<D>(world, &source, &config, None)?;
        let mut learner = Learner::<D>::new(config.rule, world.action_count())
            .with_consolidation(config.consolidate)
            .in_a_fixed_world(true);
        if let Some(s) = config.start {
            learner.reserve(world.state_count());
            learner.begin_episode(s);
        }
        Ok(Session {
            world,
            source,
            explorer: config.explorer.build::<D>(),
            rng: SeededRng::seed_from_u64(config.seed),
            learner,
            config,
            curve_rows: Vec::new(),
            exact_at: None,
            earlier_seconds: 0.0,
            resumed: None,
            stop: None,
            check_pending: false,
            on_phase: None,
            unsaved: Vec::new(),
            periodic_failure: None,
            exactness: None,
            evaluation: None,
        })
    }

    /// The run saved in checkpoint `ckpt` (read from `path`), going on under
    /// `config` (see [`resume_config`](super::resume_config)).
    ///
    /// # Errors
    /// [`Error::CannotResume`] for a plan this version does not read;
    /// [`Error::TooLarge`] as for [`new`](Self::new).
    pub fn resume(
        world: &'w dyn Model,
        source: WorldSource,
        ckpt: Checkpoint<D>,
        path: &Path,
        config: Config,
    ) -> Result<Self> {
        before_walking::<D>(world, &source, &config, Some(path))?;
        let stored = stored_plan(&ckpt.plan, path)?;
        // A model's world is fixed (the learner is told again: it is not saved).
        let mut learner = ckpt.learner.in_a_fixed_world(true);
        // Room for every state now, as a fresh run reserves it: only the
        // speed depends on it, never a result.
        learner.reserve(world.state_count());
        let at = learner.steps();
        Ok(Session {
            world,
            source,
            config,
            learner,
            explorer: ckpt.explorer,
            rng: ckpt.rng,
            curve_rows: stored.curve_rows,
            exact_at: stored.exact_at,
            earlier_seconds: stored.seconds,
            resumed: Some((path.to_path_buf(), at)),
            stop: None,
            check_pending: stored.check_pending,
            on_phase: None,
            unsaved: Vec::new(),
            periodic_failure: None,
            exactness: None,
            evaluation: None,
        })
    }

    /// Stops the run at the next tick once `flag` is non-zero (the command
    /// line sets it from SIGINT and SIGTERM, Python from Ctrl-C); the run
    /// then saves a checkpoint (with [`Config::checkpoint_on_stop`]) and
    /// returns [`Outcome::Interrupted`] with the flag's value.
    pub fn stop_on(mut self, flag: Arc<AtomicUsize>) -> Self {
        self.stop = Some(flag);
        self
    }

    /// Calls `f` when the run goes into a phase other than walking (the
    /// ground truth, a check, the final checkpoint, the curve).
    pub fn on_phase(mut self, f: impl FnMut(Phase) + 'w) -> Self {
        self.on_phase = Some(Box::new(f));
        self
    }

    fn phase(&mut self, p: Phase) {
        if let Some(f) = &mut self.on_phase {
            f(p);
        }
    }

    /// The learner as it is now.
    pub fn learner(&self) -> &Learner<D> {
        &self.learner
    }

    /// Runs to the stopping rule, the step count or a stop request, calling
    /// `on_tick` every [`learn::TICK`] steps with the run's progress
    /// (`steps`: in all).
    ///
    /// # Errors
    /// [`Error::TooLarge`] if the ground truth does not fit; as
    /// [`Learner::observe`]; [`Error::Io`] if a checkpoint or the curve
    /// cannot be written.
    pub fn run(mut self, mut on_tick: impl FnMut(&Progress)) -> Result<Outcome<D>> {
        let w = self.world;
        // Ground truth, when a stopping rule or a curve needs it during the walk.
        let truth = if self.config.needs_truth() {
            self.phase(Phase::GroundTruth);
            let never = AtomicUsize::new(0);
            let stop = self.stop.clone();
            match all_pairs_bfs_unless_stopped::<D, _>(
                w,
                self.config.limit,
                stop.as_deref().unwrap_or(&never),
            )? {
                Some(truth) => Some(truth),
                None => {
                    // Stopped before the walk began: the checkpoint is the run as it was.
                    let reason = stop.map_or(0, |s| s.load(Ordering::SeqCst));
                    let now = Instant::now();
                    let clock = Clock {
                        began: now,
                        checking: Duration::ZERO,
                        last_checkpoint: (now, self.learner.steps()),
                    };
                    let done = self.learner.steps();
                    return self.interrupted(reason, done, &clock).map(Outcome::Interrupted);
                }
            }
        } else {
            None
        };
        if self.config.until_exact && truth.is_none() {
            self.exactness = Some(ExactnessCheck::new(w)?);
        }
        let checkpoints = Checkpoints::default();
        let began = Instant::now();
        let mut clock = Clock {
            began,
            checking: Duration::ZERO,
            last_checkpoint: (began, self.learner.steps()),
        };
        let mut done = self.learner.steps();
        let mut stable = false;
        // A check the run was stopped in is done first, as the run that was
        // never stopped did it (the saved learner is already refreshed).
        if self.check_pending && self.config.checks() {
            let reason = self.check(done, truth.as_ref(), &mut clock, false);
            if reason != 0 {
                return self.interrupted(reason, done, &clock).map(Outcome::Interrupted);
            }
        }
        // A run that already reached its stopping rule before it was saved ends
        // at once; so does one resumed with no steps left.
        let finished_before = self.config.until_exact && self.exact_at.is_some()
            || self
                .config
                .until_stable
                .is_some_and(|k| self.learner.steps_since_improvement() >= k && done > 0);
        let already_finished = finished_before || (self.resumed.is_some() && done >= self.config.steps);
        while done < self.config.steps && !finished_before {
            let target = if self.config.checks() {
                segment_end(&checkpoints, done).min(self.config.steps)
            } else {
                self.config.steps
            };
            let (taken, stop) = self.walk_segment(target - done, &mut clock, &mut on_tick)?;
            done += taken;
            if stop != 0 && done < target {
                return self.interrupted(stop, done, &clock).map(Outcome::Interrupted);
            }
            if self
                .config
                .until_stable
                .is_some_and(|k| self.learner.steps_since_improvement() >= k)
            {
                stable = true;
            }
            if (done == target || stable) && self.config.checks() {
                let reason = self.check(done, truth.as_ref(), &mut clock, true);
                if reason != 0 {
                    return self.interrupted(reason, done, &clock).map(Outcome::Interrupted);
                }
            }
            if stable || (self.config.until_exact && self.exact_at.is_some()) {
                break;
            }
        }
        let stopped = if self.exact_at.is_some() && self.config.until_exact {
            Stopped::Exact
        } else if stable || finished_before {
            Stopped::Stable
        } else {
            Stopped::Steps
        };
        self.finish(done, stopped, truth, &clock, already_finished)
            .map(Outcome::Finished)
    }

    /// The check at step `done` (refreshing a model learner first if
    /// `refresh`): records exactness and, with a curve (`truth`), the
    /// curve row. Returns the stop request that cut it short (0: none),
    /// leaving the check pending.
    fn check(&mut self, done: u64, truth: Option<&Table<D>>, clock: &mut Clock, refresh: bool) -> usize {
        self.phase(Phase::Checking(done));
        let t0 = Instant::now();
        if refresh {
            self.learner.refresh();
        }
        self.evaluation = None;
        let stop = self.stop.clone();
        let outcome = match truth {
            Some(truth) => {
                let max_walks = if self.config.curve.is_some() { 2_000 } else { 0 };
                evaluate_unless_stopped(
                    self.world,
                    self.learner.table(),
                    truth,
                    max_walks,
                    stop.as_deref(),
                )
                .map(|ev| {
                    self.curve_rows.push(curve_row(done, &ev));
                    Some(ev)
                })
            }
            None => self.check_exactness(stop.as_deref()),
        };
        clock.checking += t0.elapsed();
        match outcome {
            Ok(ev) => {
                if ev.as_ref().is_some_and(Evaluation::is_exact) && self.exact_at.is_none() {
                    self.exact_at = Some(done);
                }
                self.evaluation = ev;
                self.check_pending = false;
                0
            }
            Err(reason) => {
                self.check_pending = true;
                reason
            }
        }
    }

    /// Whether the table is exact, by the incremental check, which gives
    /// the table's evaluation (no walks) once it is: the run's final one.
    /// `Ok(None)`: not exact.
    fn check_exactness(
        &mut self,
        stop: Option<&AtomicUsize>,
    ) -> std::result::Result<Option<Evaluation>, usize> {
        // Consolidated once everything was tried: exact, nothing to verify.
        let known = if self.learner.exact_by_construction() {
            exact_by_construction(self.world, self.learner.table())
        } else {
            None
        };
        let ev = match known {
            Some(ev) => Some(ev),
            None => {
                let check = self.exactness.as_mut().expect("until-exact runs have a check");
                check.check(self.world, self.learner.table(), stop)?
            }
        };
        self.confirm_in_tests(ev.as_ref(), "the incremental check disagrees");
        Ok(ev)
    }

    /// Debug builds (the tests): `ev`, an evaluation that trusted that
    /// entries only come down in a fixed world, must be the whole one.
    fn confirm_in_tests(&self, ev: Option<&Evaluation>, what: &str) {
        if cfg!(debug_assertions)
            && let Some(ev) = ev
        {
            let full = evaluate_world(self.world, self.learner.table(), 0, None);
            assert_eq!(full.ok().flatten().as_ref(), Some(ev), "{what}");
        }
    }

    /// Walks up to `steps` steps, checkpointing on the cadence; returns the
    /// steps taken and the stop request seen (0: none).
    fn walk_segment(
        &mut self,
        steps: u64,
        clock: &mut Clock,
        on_tick: &mut impl FnMut(&Progress),
    ) -> Result<(u64, usize)> {
        let offset = self.learner.steps();
        let mut stop = 0;
        let every = self.config.checkpoint_every;
        // Beyond what a Duration holds (centuries): never by the clock.
        let secs = Duration::try_from_secs_f64(self.config.checkpoint_secs).unwrap_or(Duration::MAX);
        let (config, world, source) = (&self.config, self.world, &self.source);
        let (curve_rows, exact_at, earlier) = (&self.curve_rows, self.exact_at, self.earlier_seconds);
        let flag = self.stop.as_deref();
        let periodic_failure = &mut self.periodic_failure;
        let taken = learn::run_ticked(
            world,
            &mut self.learner,
            &mut *self.explorer,
            &mut self.rng,
            steps,
            |t| {
                on_tick(&Progress {
                    steps: offset + t.steps,
                    states: t.learner.table().len(),
                    steps_since_improvement: t.learner.steps_since_improvement(),
                    fraction_tried: t.learner.fraction_tried(),
                });
                stop = flag.map_or(0, |f| f.load(Ordering::SeqCst));
                if stop != 0 {
                    return false;
                }
                if let Some(path) = config.checkpoint.as_ref().filter(|_| periodic_failure.is_none()) {
                    let steps = t.learner.steps();
                    let due = every.is_some_and(|k| steps - clock.last_checkpoint.1 >= k)
                        || clock.last_checkpoint.0.elapsed() >= secs;
                    if due {
                        let t0 = Instant::now();
                        let record = Record {
                            curve_rows,
                            check_pending: false,
                            exact_at,
                            seconds: earlier + clock.learning(),
                        };
                        let run = Run {
                            learner: t.learner,
                            explorer_kind: config.explorer,
                            explorer: t.explorer,
                            rng: t.rng,
                        };
                        if let Err(e) = save(path, config, world, source, run, &record) {
                            // Keep learning: the final checkpoint may yet be
                            // written, or rescued elsewhere.
                            *periodic_failure = Some(e);
                        }
                        // Writing is not learning.
                        clock.checking += t0.elapsed();
                        clock.last_checkpoint = (Instant::now(), steps);
                    }
                }
                config
                    .until_stable
                    .is_none_or(|k| t.learner.steps_since_improvement() < k)
            },
        )?;
        Ok((taken, stop))
    }

    /// Saves the stop checkpoint and hands back the learner.
    fn interrupted(mut self, reason: usize, done: u64, clock: &Clock) -> Result<Interrupted<D>> {
        // A learner that has not begun its walk has nothing to save.
        let checkpoint = if self.config.checkpoint_on_stop && self.learner.current_row().is_some() {
            let path = self.config.stop_checkpoint();
            let bytes = self
                .save_now(&path, clock)
                .map_err(|e| Error::Interrupted { reason: Box::new(e) })?;
            Some((path, bytes))
        } else {
            None
        };
        self.learner.refresh();
        Ok(Interrupted {
            reason,
            steps: done,
            checkpoint,
            learner: self.learner,
        })
    }

    fn finish(
        mut self,
        done: u64,
        stopped: Stopped,
        truth: Option<Table<D>>,
        clock: &Clock,
        already_finished: bool,
    ) -> Result<Finished<D>> {
        // Learning time only: the checkpoint evaluations are not the learner's.
        let session_seconds = clock.learning();
        let seconds = self.earlier_seconds + session_seconds;
        // The final checkpoint, so that the run can be extended with --steps:
        // taken before the final refresh, which a longer run would not do here.
        // A run that was finished already keeps the checkpoint it has; one
        // that never began a walk has nothing to save.
        let mut checkpoint = None;
        if let Some(path) = self.config.checkpoint.clone()
            && !already_finished
            && !self.learner.table().is_empty()
        {
            self.phase(Phase::FinalCheckpoint);
            match self.save_now(&path, clock) {
                Ok(_) => checkpoint = Some(path),
                Err(error) => {
                    let rescued = rescue(&path, |p| self.save_now(p, clock).map(|_| ()));
                    self.unsaved.push(Unsaved {
                        what: "checkpoint",
                        path,
                        error,
                        rescued,
                    });
                }
            }
        }
        self.learner.refresh();
        if self.evaluation.is_none() && self.learner.exact_by_construction() {
            // The final evaluation, without a pass over the model.
            self.evaluation = exact_by_construction(self.world, self.learner.table());
            self.confirm_in_tests(self.evaluation.as_ref(), "not exact by construction");
        }
        if let Some(path) = self.config.curve.clone() {
            self.phase(Phase::Curve);
            if let Err(error) = write_curve(&path, &self.curve_rows) {
                let rescued = rescue(&path, |p| write_curve(p, &self.curve_rows));
                self.unsaved.push(Unsaved {
                    what: "curve",
                    path,
                    error,
                    rescued,
                });
            }
        }
        let resumed_at = self.resumed.as_ref().map(|r| r.1);
        Ok(Finished {
            steps: done,
            stopped,
            exact_at: self.exact_at,
            fraction_tried: self.learner.fraction_tried(),
            steps_since_improvement: self.learner.steps_since_improvement(),
            seconds,
            // Rates are of this session's steps.
            session_steps: done - resumed_at.unwrap_or(0),
            session_seconds,
            resumed: self.resumed,
            checkpoint,
            already_finished,
            unsaved: self.unsaved,
            evaluation: self.evaluation,
            table: self.learner.into_table(),
            truth,
        })
    }

    /// Writes a checkpoint of the run as it is now; returns its bytes.
    fn save_now(&self, path: &Path, clock: &Clock) -> Result<u64> {
        let record = Record {
            curve_rows: &self.curve_rows,
            check_pending: self.check_pending,
            exact_at: self.exact_at,
            seconds: self.earlier_seconds + clock.learning(),
        };
        let run = Run {
            learner: &self.learner,
            explorer_kind: self.config.explorer,
            explorer: &*self.explorer,
            rng: &self.rng,
        };
        save(path, &self.config, self.world, &self.source, run, &record)
    }
}

/// A session's timing: learning time is wall time less evaluations and
/// checkpoint writes.
struct Clock {
    began: Instant,
    checking: Duration,
    /// When and at which step the last periodic checkpoint was written.
    last_checkpoint: (Instant, u64),
}

impl Clock {
    fn learning(&self) -> f64 {
        (self.began.elapsed() - self.checking).as_secs_f64()
    }
}

/// What a checkpoint records of a session beyond the learner.
struct Record<'a> {
    curve_rows: &'a [String],
    check_pending: bool,
    exact_at: Option<u64>,
    /// Learning time so far.
    seconds: f64,
}

/// Writes a checkpoint of `run` under `config`; returns its bytes.
fn save<D: Distance>(
    path: &Path,
    config: &Config,
    world: &dyn Model,
    source: &WorldSource,
    run: Run<'_, D>,
    record: &Record<'_>,
) -> Result<u64>
where
    Table<D>: Into<AnyTable>,
{
    let stored = StoredPlan {
        schema: PLAN_SCHEMA.to_string(),
        steps_total: config.steps,
        until_exact: config.until_exact,
        until_stable: config.until_stable,
        curve: config.curve.clone(),
        curve_rows: record.curve_rows.to_vec(),
        exact_at: record.exact_at,
        output: config.output.clone(),
        checkpoint_every: config.checkpoint_every,
        checkpoint_secs: config.checkpoint_secs,
        seconds: record.seconds,
        check_pending: record.check_pending,
    };
    let plan = serde_json::to_value(&stored).map_err(|e| Error::Encode {
        what: "the learn plan",
        message: e.to_string(),
    })?;
    checkpoint::save(path, world, source.clone(), run, config.seed, &plan)
}

/// The end of the evaluation segment that contains step `done`: the first
/// geometric checkpoint after it. Computed from the start, so that a resumed
/// run evaluates (and refreshes a model learner) at exactly the steps the
/// uninterrupted run does.
fn segment_end(checkpoints: &Checkpoints, done: u64) -> u64 {
    let mut end = 0;
    while end <= done {
        end = checkpoints.next(end);
    }
    end
}

/// One line of the learning curve CSV.
fn curve_row(steps: u64, ev: &Evaluation) -> String {
    format!(
        "{},{},{},{},{},{}",
        steps,
        ev.fraction_exact(),
        ev.fraction_walks_optimal(),
        ev.mean_excess,
        ev.reached,
        ev.pairs
    )
}

/// The learning curve as CSV, written atomically.
fn write_curve(path: &Path, rows: &[String]) -> Result<()> {
    let mut csv =
        String::from("steps,fraction_exact,fraction_walks_optimal,mean_excess,pairs_reached,pairs\n");
    for row in rows {
        csv.push_str(row);
        csv.push('\n');
    }
    crate::atomic_file::write(path, csv.as_bytes())
}

/// Before a run: refuses to overwrite another run's checkpoint (or a
/// table) and clears the stale temporaries beside the checkpoint.
fn prepare_outputs<D: Distance>(config: &Config, source: &WorldSource, resumed: Option<&Path>) -> Result<()> {
    let id = RunIdentity {
        world: source,
        distance: kind_of::<D>(),
    };
    guard_checkpoints(config, &id)?;
    if config.checkpoint.is_some() || resumed.is_some() {
        clear_stale_temporaries(config, resumed);
    }
    Ok(())
}

/// What a run checks before its first step: that its memory fits, and that
/// its outputs can be written (`resumed`: the checkpoint it goes on from).
fn before_walking<D: Distance>(
    world: &dyn Model,
    source: &WorldSource,
    config: &Config,
    resumed: Option<&Path>,
) -> Result<()>
where
    Table<D>: Into<AnyTable>,
{
    check_memory(
        world,
        kind_of::<D>(),
        config.rule,
        config.limit,
        config.needs_truth(),
    )?;
    prepare_outputs::<D>(config, source, resumed)
}

fn kind_of<D: Distance>() -> DistanceKind {
    DistanceKind::from_name(D::NAME).expect("every Distance type has a DistanceKind")
}
