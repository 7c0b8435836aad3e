//! A life's files: checkpoints (on a cadence, on a stop request, and at
//! the end), resuming from one bit for bit, and the table file of the
//! changed world.
//!
//! A checkpoint of a life is a checkpoint file ([`checkpoint`]) whose
//! world source holds the change schedule and the step reached
//! ([`ChangesSource`], format version
//! [`CHANGED_CHECKPOINT_VERSION`](crate::persist::CHANGED_CHECKPOINT_VERSION)),
//! and whose plan holds the rest of the life: its configuration, the
//! [`Watcher`]'s memory, the goals' generator, the report so far and where
//! in its phases the life was. The world as changed is rebuilt from the
//! schedule and the step; the truth is recomputed from it.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use super::{Life, LiveConfig, LiveProgress, LiveReport, Next};
use crate::baseline::all_pairs_bfs;
use crate::distance::{Distance, DistanceKind};
use crate::error::{Error, Holding, Result};
use crate::learn::{Learner, Watcher, WatcherState};
use crate::persist::{self, Method, TableFile, TableMeta};
use crate::rng::SeededRng;
use crate::table::{AnyTable, Table};
use crate::train::checkpoint::{self, AnyCheckpoint, Checkpoint, Run};
use crate::train::{DEFAULT_CHECKPOINT_SECS, Unsaved, rescue};
use crate::world::changing::ChangingWorld;
use crate::world::{ChangesSource, Model, World, WorldSource};

/// Identifies a life's plan in its checkpoints.
const PLAN_SCHEMA: &str = "asad.life-plan.v1";

/// Where a life's files go, and how often.
#[derive(Clone, Debug)]
pub struct LiveFiles {
    /// Checkpoints go here (`None`: only on a stop request, to
    /// [`stop_checkpoint`](Self::stop_checkpoint)).
    pub checkpoint: Option<PathBuf>,
    /// Also checkpoint every this many steps (at the next exploring step).
    pub checkpoint_every: Option<u64>,
    /// Checkpoint every this many seconds.
    pub checkpoint_secs: f64,
    /// The table of the world as changed, written at the end.
    pub output: Option<PathBuf>,
    /// Let checkpoints replace a file that holds another run's checkpoint
    /// or a table.
    pub overwrite: bool,
}

impl Default for LiveFiles {
    fn default() -> Self {
        LiveFiles {
            checkpoint: None,
            checkpoint_every: None,
            checkpoint_secs: DEFAULT_CHECKPOINT_SECS,
            output: None,
            overwrite: false,
        }
    }
}

impl LiveFiles {
    /// Where a stopped life saves its checkpoint: the checkpoint path, or
    /// `OUTPUT.ckpt` beside the output, or `asad-live.ckpt`.
    pub fn stop_checkpoint(&self) -> PathBuf {
        if let Some(p) = &self.checkpoint {
            return p.clone();
        }
        match &self.output {
            Some(out) => {
                let mut s = out.clone().into_os_string();
                s.push(".ckpt");
                PathBuf::from(s)
            }
            None => PathBuf::from("asad-live.ckpt"),
        }
    }
}

/// How a life ended (made once per life: its size does not matter).
#[allow(clippy::large_enum_variant)]
pub enum LifeOutcome<D: Distance> {
    /// It lived its steps.
    Finished {
        /// What it did.
        report: Box<LiveReport>,
        /// The learner, its table refreshed.
        learner: Learner<D>,
        /// The final checkpoint, if one was written.
        checkpoint: Option<PathBuf>,
        /// Outputs (the final checkpoint, the table) that could not be
        /// written where asked, and where they went instead
        /// ([`rescue_paths`](crate::train::rescue_paths)).
        unsaved: Vec<Unsaved>,
    },
    /// A stop request came; the checkpoint holds the life.
    Interrupted {
        /// The stop request's value.
        reason: usize,
        /// Steps taken.
        steps: u64,
        /// The checkpoint and its bytes.
        checkpoint: (PathBuf, u64),
    },
}

/// A life saved in a checkpoint ([`load_life`]), ready to go on.
pub struct SavedLife {
    /// The world as it was changed by the step saved.
    pub world: ChangingWorld,
    /// The world's own source, before any change.
    pub base: WorldSource,
    /// Its change schedule.
    pub changes: ChangesSource,
    /// How the life is lived (its `steps` may be raised).
    pub config: LiveConfig,
    /// Its files: the output and cadence saved, checkpoints to the file it
    /// was read from (either may be changed).
    pub files: LiveFiles,
    /// The checkpoint.
    pub checkpoint: AnyCheckpoint,
    /// The file it was read from.
    pub path: PathBuf,
}

impl SavedLife {
    /// The distance type of its table.
    pub fn distance(&self) -> DistanceKind {
        self.checkpoint.meta().distance
    }
}

/// What a life's checkpoint keeps beside the learner, its explorer and
/// generator.
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct LifePlan {
    schema: String,
    config: LiveConfig,
    output: Option<PathBuf>,
    checkpoint_every: Option<u64>,
    checkpoint_secs: f64,
    watcher: WatcherState,
    /// The goals' generator as JSON text (its 128-bit words do not fit a
    /// JSON value's numbers).
    goal_rng: String,
    report: LiveReport,
    exact: bool,
    next_check: u64,
    curve_goals: (u64, u64),
    explore_left: u64,
    next: Next,
    started: bool,
    /// Learning and checking time so far (timing only).
    seconds: (f64, f64),
}

/// The files a life writes, while it runs.
pub(super) struct Saving<'a> {
    files: &'a LiveFiles,
    base: &'a WorldSource,
    changes: &'a ChangesSource,
    stop: Option<Arc<AtomicUsize>>,
    /// When and at which step the last checkpoint was written.
    last: (Instant, u64),
    /// A periodic checkpoint that could not be written; no more are tried.
    failure: bool,
}

/// A life in `world` (from `base` under `changes`) that writes `files`,
/// answers a stop request on `stop` (between exploring steps) and, given
/// `resume`, goes on from that checkpoint (read from its path) exactly as
/// the life that was never stopped.
///
/// # Errors
/// As [`live`](super::live); [`Error::WouldOverwrite`] before the first
/// step for a checkpoint path that holds another run's checkpoint or a
/// table; [`Error::CannotResume`] for a checkpoint of another life;
/// [`Error::Interrupted`] when the stop checkpoint cannot be written. A
/// periodic checkpoint that cannot be written is skipped (no more are
/// tried); the final checkpoint or the table of a finished life that
/// cannot be is no error: it is written elsewhere, as
/// [`LifeOutcome::Finished`]'s `unsaved` says.
#[allow(clippy::too_many_arguments)]
pub fn live_saved<D: Distance>(
    world: &mut ChangingWorld,
    config: &LiveConfig,
    base: &WorldSource,
    changes: &ChangesSource,
    files: &LiveFiles,
    stop: Option<Arc<AtomicUsize>>,
    resume: Option<(Checkpoint<D>, &Path)>,
    mut on_progress: impl FnMut(&LiveProgress),
) -> Result<LifeOutcome<D>>
where
    Table<D>: Into<AnyTable>,
{
    guard(files, base, changes, config)?;
    let resumed = resume.is_some();
    let mut life = match resume {
        None => Life::<D>::new(world, config, &mut on_progress)?,
        Some((c, path)) => Life::resumed(world, config, c, path, &mut on_progress)?,
    };
    let already_finished = resumed && life.steps() >= config.steps;
    life.files = Some(Saving {
        files,
        base,
        changes,
        stop,
        last: (Instant::now(), life.steps()),
        failure: false,
    });
    let reason = life.run()?;
    if reason != 0 {
        let path = files.stop_checkpoint();
        let bytes = life
            .save(&path)
            .map_err(|e| Error::Interrupted { reason: Box::new(e) })?;
        return Ok(LifeOutcome::Interrupted {
            reason,
            steps: life.steps(),
            checkpoint: (path, bytes),
        });
    }
    // The final checkpoint, before the final refresh (which a longer life
    // would not do here). A finished life is never lost: what cannot be
    // written where asked is written elsewhere, and said so.
    let mut checkpoint = None;
    let mut unsaved = Vec::new();
    if let Some(path) = &files.checkpoint
        && !already_finished
    {
        match life.save(path) {
            Ok(_) => checkpoint = Some(path.clone()),
            Err(error) => unsaved.push(Unsaved {
                what: "checkpoint",
                path: path.clone(),
                error,
                rescued: rescue(path, |p| life.save(p).map(|_| ())),
            }),
        }
    }
    let (report, learner) = life.finish();
    if let Some(out) = &files.output {
        let source = ChangingWorld::source_at(base, changes, learner.steps());
        let table: AnyTable = learner.table().clone().into();
        let mut meta = TableMeta::new(&*world, source, Method::Learn, &table);
        meta.rule = Some(config.rule);
        meta.explorer = Some(config.explorer);
        meta.seed = Some(config.seed);
        meta.steps = Some(learner.steps());
        meta.start = Some(world.state_label(learner.table().state(0)).into_owned());
        let file = TableFile { meta, table };
        if let Err(error) = persist::save(out, &file) {
            unsaved.push(Unsaved {
                what: "table",
                path: out.clone(),
                error,
                rescued: rescue(out, |p| persist::save(p, &file).map(|_| ())),
            });
        }
    }
    Ok(LifeOutcome::Finished {
        report: Box::new(report),
        learner,
        checkpoint,
        unsaved,
    })
}

/// Whether `path` holds a checkpoint of a life in a changing world (read
/// from its header alone; `false` for anything else).
pub fn is_life_checkpoint(path: &Path) -> bool {
    super::super::outputs::read_meta(path)
        .is_some_and(|(_, v)| v == crate::persist::CHANGED_CHECKPOINT_VERSION)
}

/// Reads the life saved in checkpoint `path`, rebuilding its world as it
/// was changed by then.
///
/// # Errors
/// As [`checkpoint::load`]; [`Error::CannotResume`] for a checkpoint that
/// is not of a life (a static `learn` run's: resume it with `asad learn
/// --resume`) or whose plan this asad does not read.
pub fn load_life(path: &Path, limit: u128) -> Result<SavedLife> {
    let (ckpt, _) = checkpoint::load(path, limit)?;
    let meta = ckpt.meta();
    let bad = |reason: String| Error::CannotResume {
        path: path.to_path_buf(),
        reason,
    };
    let Some(changes) = meta.world.changes.clone() else {
        return Err(bad(
            "it is a checkpoint of a run in a world that does not change".into()
        ));
    };
    let plan = crate::with_any!(AnyCheckpoint, &ckpt, c => plan_of(&c.plan, path))?;
    let world = ChangingWorld::from_source(&meta.world)?;
    let base = WorldSource {
        changes: None,
        ..meta.world.clone()
    };
    let mut config = plan.config;
    config.limit = limit;
    let files = LiveFiles {
        checkpoint: Some(path.to_path_buf()),
        checkpoint_every: plan.checkpoint_every,
        checkpoint_secs: plan.checkpoint_secs,
        output: plan.output,
        overwrite: false,
    };
    Ok(SavedLife {
        world,
        base,
        changes,
        config,
        files,
        checkpoint: ckpt,
        path: path.to_path_buf(),
    })
}

fn plan_of(plan: &serde_json::Value, path: &Path) -> Result<LifePlan> {
    let bad = |reason: String| Error::CannotResume {
        path: path.to_path_buf(),
        reason,
    };
    let p: LifePlan = serde_json::from_value(plan.clone())
        .map_err(|e| bad(format!("it holds no life plan that this asad reads ({e})")))?;
    if p.schema != PLAN_SCHEMA {
        return Err(bad(format!(
            "plan schema '{}', expected '{PLAN_SCHEMA}'",
            p.schema
        )));
    }
    Ok(p)
}

/// Refuses, before the first step, a life whose checkpoints would replace
/// a file that holds anything but a checkpoint of this same life (unless
/// [`LiveFiles::overwrite`]); clears the temporaries killed writes left
/// beside it.
fn guard(files: &LiveFiles, base: &WorldSource, changes: &ChangesSource, config: &LiveConfig) -> Result<()> {
    let path = files.stop_checkpoint();
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let _ = crate::atomic_file::remove_stale_temporaries(&dir);
    if files.overwrite {
        return Ok(());
    }
    let Ok(m) = std::fs::metadata(&path) else {
        return Ok(());
    };
    if !m.is_file() || m.len() == 0 {
        return Ok(());
    }
    let holding = match super::super::outputs::read_meta(&path) {
        None => Holding::Other,
        Some((meta, v)) if !persist::has_state(v) => Holding::Table {
            world: meta.world.spec,
        },
        Some((meta, _)) => {
            let same_world = meta.world.changes.as_ref().is_some_and(|c| {
                (c.spec.as_str(), &c.text, c.over) == (changes.spec.as_str(), &changes.text, changes.over)
            }) && WorldSource {
                changes: None,
                ..meta.world.clone()
            } == *base;
            let same = same_world
                && meta.rule == Some(config.rule)
                && meta.explorer == Some(config.explorer)
                && meta.seed == Some(config.seed);
            if same {
                return Ok(());
            }
            Holding::Checkpoint {
                world: meta.world.spec,
                rule: meta.rule.map_or("?", |r| r.name()).to_string(),
                explorer: meta.explorer.map_or("?", |e| e.name()).to_string(),
                seed: meta.seed.unwrap_or(0),
                steps: meta.steps.unwrap_or(0),
            }
        }
    };
    Err(Error::WouldOverwrite { path, holding })
}

impl<'a, D: Distance> Life<'a, D>
where
    Table<D>: Into<AnyTable>,
{
    /// The life saved in `c` (read from `path`), in `world` as it was
    /// changed by then.
    fn resumed(
        world: &'a mut ChangingWorld,
        config: &'a LiveConfig,
        c: Checkpoint<D>,
        path: &Path,
        on_progress: &'a mut dyn FnMut(&LiveProgress),
    ) -> Result<Self> {
        let bad = |reason: String| Error::CannotResume {
            path: path.to_path_buf(),
            reason,
        };
        let plan = plan_of(&c.plan, path)?;
        let learner = c.learner;
        let steps = learner.steps();
        if c.meta.rule != Some(config.rule)
            || c.meta.explorer != Some(config.explorer)
            || c.meta.seed != Some(config.seed)
            || learner.consolidates() != config.consolidate
            || plan.report.changes.len() != world.change_count()
        {
            return Err(bad(
                "its rule, explorer, seed or changes are not this life's".into()
            ));
        }
        if config.steps < steps {
            return Err(bad(format!(
                "the checkpoint is at step {steps} already; --steps (the total, counted from the start of the run) must be at least {steps}"
            )));
        }
        world.apply_due(steps);
        let t0 = Instant::now();
        let truth = all_pairs_bfs::<D, _>(&*world, config.limit)?;
        let checking = t0.elapsed().as_secs_f64();
        let rows = learner.table().len();
        let watcher = Watcher::from_state(plan.watcher, rows, world.action_count()).map_err(bad)?;
        let goal_rng: SeededRng = serde_json::from_str(&plan.goal_rng)
            .map_err(|e| bad(format!("the goals' generator does not read back: {e}")))?;
        let mut learner = learner;
        learner.reserve(world.state_count());
        Ok(Life {
            on_progress,
            world,
            config,
            learner,
            watcher,
            explorer: c.explorer,
            rng: c.rng,
            goal_rng,
            truth,
            exact: plan.exact,
            report: plan.report,
            began: Instant::now(),
            checking,
            next_check: plan.next_check,
            curve_goals: plan.curve_goals,
            explore_left: plan.explore_left,
            next: plan.next,
            started: plan.started,
            earlier: plan.seconds,
            files: None,
        })
    }

    /// Writes a checkpoint of the life as it is; returns its bytes.
    fn save(&self, path: &Path) -> Result<u64> {
        let files = self.files.as_ref().expect("a life with files");
        let learning = (self.began.elapsed().as_secs_f64() - self.checking).max(0.0);
        let plan = LifePlan {
            schema: PLAN_SCHEMA.to_string(),
            config: self.config.clone(),
            output: files.files.output.clone(),
            checkpoint_every: files.files.checkpoint_every,
            checkpoint_secs: files.files.checkpoint_secs,
            watcher: self.watcher.state(),
            goal_rng: serde_json::to_string(&self.goal_rng).map_err(|e| Error::Encode {
                what: "the goals' generator",
                message: e.to_string(),
            })?,
            report: self.report.clone(),
            exact: self.exact,
            next_check: self.next_check,
            curve_goals: self.curve_goals,
            explore_left: self.explore_left,
            next: self.next,
            started: self.started,
            seconds: (self.earlier.0 + learning, self.earlier.1 + self.checking),
        };
        let plan = serde_json::to_value(&plan).map_err(|e| Error::Encode {
            what: "the life plan",
            message: e.to_string(),
        })?;
        let source = ChangingWorld::source_at(files.base, files.changes, self.steps());
        let run = Run {
            learner: &self.learner,
            explorer_kind: self.config.explorer,
            explorer: &*self.explorer,
            rng: &self.rng,
        };
        checkpoint::save(path, &*self.world, source, run, self.config.seed, &plan)
    }
}

impl<D: Distance> Life<'_, D>
where
    Table<D>: Into<AnyTable>,
{
    /// Between two exploring steps: the stop request (returned; 0: none),
    /// and a checkpoint if one is due.
    pub(super) fn between_steps(&mut self) -> Result<usize> {
        let steps = self.steps();
        let f = self.files.as_ref().expect("a life with files");
        if let Some(flag) = &f.stop {
            let reason = flag.load(Ordering::SeqCst);
            if reason != 0 {
                return Ok(reason);
            }
        }
        let Some(path) = f.files.checkpoint.clone().filter(|_| !f.failure) else {
            return Ok(0);
        };
        let secs = Duration::try_from_secs_f64(f.files.checkpoint_secs).unwrap_or(Duration::MAX);
        let due = f.files.checkpoint_every.is_some_and(|k| steps - f.last.1 >= k)
            || (steps.is_multiple_of(256) && f.last.0.elapsed() >= secs);
        if due {
            let t0 = Instant::now();
            let failed = self.save(&path).is_err();
            self.checking += t0.elapsed().as_secs_f64();
            let f = self.files.as_mut().expect("a life with files");
            // Keep living: the final checkpoint may yet be written.
            f.failure = failed;
            f.last = (Instant::now(), steps);
        }
        Ok(0)
    }
}
