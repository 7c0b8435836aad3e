//! What a training run does: its [`Config`], the defaults that the command
//! line and Python share, what a resumed run takes from its checkpoint, and
//! the memory check.

use std::path::{Path, PathBuf};

#[cfg(doc)]
use super::Session;
use super::checkpoint::AnyCheckpoint;
use crate::distance::DistanceKind;
use crate::error::{Error, Result};
use crate::learn::{self, ExplorerKind, Rule};
use crate::world::{Model, StateId};

/// The rule a run uses unless told otherwise: the fastest to converge of
/// the rules that cost about what the paper's does (docs/learners.md).
pub const DEFAULT_RULE: Rule = Rule::Forward;
/// The explorer a run uses unless told otherwise (docs/learners.md).
pub const DEFAULT_EXPLORER: ExplorerKind = ExplorerKind::Frontier;
/// Exploration steps unless told otherwise.
pub const DEFAULT_STEPS: u64 = 100_000;
/// The seed of every random choice unless told otherwise: the same in
/// `learn`, `live`, `serve` and Python, so that one world learned in any of
/// them walks the same way.
pub const DEFAULT_SEED: u64 = 0;
/// Seconds between periodic checkpoints unless told otherwise.
pub const DEFAULT_CHECKPOINT_SECS: f64 = 60.0;

/// Whether a run with `rule` consolidates unless told otherwise: every
/// model-free rule but the paper's (which is measured as it is written);
/// the model-based oracle has nothing to consolidate.
pub fn default_consolidation(rule: Rule) -> bool {
    !matches!(rule, Rule::Paper | Rule::Model)
}

/// What a training run does. [`Config::new`] gives the defaults that the
/// command line and Python share.
#[derive(Clone, Debug)]
pub struct Config {
    /// The update rule.
    pub rule: Rule,
    /// The explorer.
    pub explorer: ExplorerKind,
    /// Steps in all, counted from the start of the run (also of a resumed one).
    pub steps: u64,
    /// Stop at the first evaluation checkpoint (5% apart) where the table
    /// is exact, checked against the world's model (no truth table).
    pub until_exact: bool,
    /// Stop once the table has not improved for this many steps (checked
    /// every [`learn::TICK`] steps; no ground truth needed).
    pub until_stable: Option<u64>,
    /// Consolidate once every known (state, action) pair has been tried.
    pub consolidate: bool,
    /// Write a learning curve to this CSV file (needs the ground truth).
    pub curve: Option<PathBuf>,
    /// Seed of every random choice.
    pub seed: u64,
    /// The state to start in (default: the world's start state, drawn from
    /// the seed).
    pub start: Option<StateId>,
    /// Where the learned table will be saved: kept in checkpoints, so that a
    /// resumed run saves there too, and named by the interrupt checkpoint.
    pub output: Option<PathBuf>,
    /// Where periodic checkpoints go (`None`: only on interrupt).
    pub checkpoint: Option<PathBuf>,
    /// Also checkpoint every this many steps (at the next tick).
    pub checkpoint_every: Option<u64>,
    /// Checkpoint every this many seconds (checked every tick).
    pub checkpoint_secs: f64,
    /// Save a checkpoint when a stop is requested ([`Session::stop_on`]).
    pub checkpoint_on_stop: bool,
    /// Bytes the run's tables may take.
    pub limit: u128,
    /// Let the run's checkpoints replace a file that holds something else
    /// (another run's checkpoint, a table); without it such a run is
    /// refused before it starts (`asad learn --force`).
    pub overwrite: bool,
}

impl Config {
    /// The defaults for `rule` (or [`DEFAULT_RULE`]): [`DEFAULT_EXPLORER`],
    /// [`DEFAULT_STEPS`], [`DEFAULT_SEED`], [`default_consolidation`], no stopping
    /// rule, no outputs, checkpoints every [`DEFAULT_CHECKPOINT_SECS`] once
    /// a checkpoint path is set, and one on a stop; `limit` bytes.
    pub fn new(rule: Option<Rule>, limit: u128) -> Self {
        let rule = rule.unwrap_or(DEFAULT_RULE);
        Config {
            rule,
            explorer: DEFAULT_EXPLORER,
            steps: DEFAULT_STEPS,
            until_exact: false,
            until_stable: None,
            consolidate: default_consolidation(rule),
            curve: None,
            seed: DEFAULT_SEED,
            start: None,
            output: None,
            checkpoint: None,
            checkpoint_every: None,
            checkpoint_secs: DEFAULT_CHECKPOINT_SECS,
            checkpoint_on_stop: true,
            limit,
            overwrite: false,
        }
    }

    /// Whether the run needs the ground-truth table while it walks: a
    /// learning curve does (every check counts every pair); `until_exact`
    /// alone checks against the world's model, with no table.
    pub fn needs_truth(&self) -> bool {
        self.curve.is_some()
    }

    /// Whether the run checks the table at geometric checkpoints.
    pub(super) fn checks(&self) -> bool {
        self.until_exact || self.curve.is_some()
    }

    /// Where a stopped run saves its checkpoint: the checkpoint path, or
    /// `OUTPUT.ckpt` beside the output, or `asad-learn.ckpt`.
    pub fn stop_checkpoint(&self) -> PathBuf {
        if let Some(path) = &self.checkpoint {
            return path.clone();
        }
        match &self.output {
            Some(out) => {
                let mut s = out.clone().into_os_string();
                s.push(".ckpt");
                PathBuf::from(s)
            }
            None => PathBuf::from("asad-learn.ckpt"),
        }
    }
}

/// What the command line may change when it resumes a run; everything else
/// comes from the checkpoint.
#[derive(Clone, Debug, Default)]
pub struct ResumeOverrides {
    /// A new total of steps (at least the checkpoint's).
    pub steps: Option<u64>,
    /// A new output path.
    pub output: Option<PathBuf>,
    /// Where further checkpoints go (default: the file resumed from).
    pub checkpoint: Option<PathBuf>,
    /// A new step cadence.
    pub checkpoint_every: Option<u64>,
    /// A new time cadence.
    pub checkpoint_secs: Option<f64>,
}

/// What a session keeps in a checkpoint's plan, besides what the table
/// header and learner state hold already (world, rule, explorer, seed,
/// consolidation, steps done).
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct StoredPlan {
    pub(super) schema: String,
    pub(super) steps_total: u64,
    pub(super) until_exact: bool,
    pub(super) until_stable: Option<u64>,
    pub(super) curve: Option<PathBuf>,
    /// The learning curve so far, as CSV lines.
    pub(super) curve_rows: Vec<String>,
    pub(super) exact_at: Option<u64>,
    pub(super) output: Option<PathBuf>,
    pub(super) checkpoint_every: Option<u64>,
    pub(super) checkpoint_secs: f64,
    /// Learning time so far (not part of the result: timing only).
    pub(super) seconds: f64,
    /// The run was stopped during the evaluation at its step count, which
    /// a resumed run does first (absent from files that were not).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub(super) check_pending: bool,
}

pub(super) const PLAN_SCHEMA: &str = "asad.learn-plan.v1";

/// The plan stored in a checkpoint, checked.
pub(super) fn stored_plan(plan: &serde_json::Value, path: &Path) -> Result<StoredPlan> {
    let bad = |reason: String| Error::CannotResume {
        path: path.to_path_buf(),
        reason,
    };
    let stored: StoredPlan = serde_json::from_value(plan.clone())
        .map_err(|e| bad(format!("it holds no learn plan that this asad reads ({e})")))?;
    if stored.schema != PLAN_SCHEMA {
        return Err(bad(format!(
            "plan schema '{}', expected '{PLAN_SCHEMA}'",
            stored.schema
        )));
    }
    Ok(stored)
}

/// The configuration of the run saved in checkpoint `ckpt` (read from
/// `path`), with what `overrides` changes.
///
/// # Errors
/// [`Error::CannotResume`] if the checkpoint holds no plan this version
/// reads, or the new step total is below the steps already done.
pub fn resume_config(
    ckpt: &AnyCheckpoint,
    path: &Path,
    overrides: ResumeOverrides,
    limit: u128,
) -> Result<Config> {
    let meta = ckpt.meta();
    let bad = |reason: &str| Error::CannotResume {
        path: path.to_path_buf(),
        reason: reason.to_string(),
    };
    let (plan, consolidate) = crate::with_any!(AnyCheckpoint, ckpt, c => (&c.plan, c.learner.consolidates()));
    let stored = stored_plan(plan, path)?;
    let done = meta.steps.unwrap_or(0);
    let steps = overrides.steps.unwrap_or(stored.steps_total);
    if steps < done {
        return Err(bad(&format!(
            "the checkpoint is at step {done} already; --steps (the total, counted from the start of the run) must be at least {done}"
        )));
    }
    let (Some(rule), Some(explorer), Some(seed)) = (meta.rule, meta.explorer, meta.seed) else {
        return Err(bad("its header has no rule, explorer or seed"));
    };
    Ok(Config {
        rule,
        explorer,
        steps,
        until_exact: stored.until_exact,
        until_stable: stored.until_stable,
        consolidate,
        curve: stored.curve,
        seed,
        start: None,
        output: overrides.output.or(stored.output),
        checkpoint: Some(overrides.checkpoint.unwrap_or_else(|| path.to_path_buf())),
        checkpoint_every: overrides.checkpoint_every.or(stored.checkpoint_every),
        checkpoint_secs: overrides.checkpoint_secs.unwrap_or(stored.checkpoint_secs),
        checkpoint_on_stop: true,
        limit,
        overwrite: false,
    })
}

/// Bytes a run of `rule` with `kind` distances on `world` needs for its
/// learner ([`learn::learner_bytes`]: the table, and the source-major copy
/// of the distances that the backward rules keep).
pub fn learner_bytes_for(world: &dyn Model, kind: DistanceKind, rule: Rule) -> u128 {
    let states = world.state_count();
    crate::with_distance!(kind, D => learn::learner_bytes::<D>(rule, states))
}

/// Refuses now, rather than after a long walk, a run that would outgrow
/// `limit`: its learner ([`learner_bytes_for`]), and with `truth` (a run
/// that keeps the ground-truth table while it walks: `--curve`,
/// [`Config::needs_truth`]) also that table
/// ([`all_pairs_bfs_bytes`](crate::baseline::all_pairs_bfs_bytes)) and the
/// evaluation's own memory. (Exactness checks and the final evaluation
/// hold the model's transitions, O(N·A), not a second table; the final
/// evaluation is skipped, with a message, if even they do not fit.) Then asks the system for that much memory once
/// ([`crate::memory::check_grantable`]), so that a `ulimit -v` or strict
/// overcommit is found here, not as an abort later.
///
/// # Errors
/// [`Error::TooLarge`] with the bytes needed (all of them);
/// [`Error::OutOfMemory`] when the system would not grant them.
pub fn check_memory(
    world: &dyn Model,
    kind: DistanceKind,
    rule: Rule,
    limit: u128,
    truth: bool,
) -> Result<()> {
    let states = world.state_count();
    let mut bytes = learner_bytes_for(world, kind, rule);
    if truth {
        bytes += crate::with_distance!(kind, D => crate::baseline::all_pairs_bfs_bytes::<D>(states, world.action_count()))
            + crate::eval::scratch_bytes(states);
    }
    if bytes > limit {
        return Err(Error::TooLarge { states, bytes, limit });
    }
    let what = if truth {
        "the learner and the exact solution"
    } else {
        "the learner"
    };
    crate::memory::check_grantable(what, bytes)
}
