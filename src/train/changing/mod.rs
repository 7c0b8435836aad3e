//! Living in a world that changes: the driver of `asad live` and of
//! `asad learn --changes`. It walks a [`ChangingWorld`], makes its changes
//! at the scheduled steps (the learner never sees them, only their effects),
//! feeds every step through a [`Watcher`] that notices and repairs, and,
//! for `live`, alternates between driving to goals drawn from the seed
//! (exploit: one look-up per step) and exploring.
//!
//! It measures, against the truth of the world *as it is at that moment*
//! (BFS/Dijkstra over the current version, recomputed after each change):
//! per goal, whether it was reached, in how many steps, and the excess over
//! the true distance; per change, how many steps the table took to be exact
//! again and how many walks failed in between.

use std::time::Instant;

use rand::{RngExt, SeedableRng};

use crate::baseline::all_pairs_bfs;
use crate::distance::Distance;
use crate::error::{Error, Result};
use crate::learn::{Detections, Explorer, ExplorerKind, Learner, Noticed, Rule, Watcher};
use crate::rng::SeededRng;
use crate::table::{AnyTable, Table};
use crate::world::changing::ChangingWorld;
use crate::world::{Model, StateId, World};

mod report;
mod saved;
mod standing;

pub use report::{ChangeReport, CurvePoint, GoalReport, LiveReport, curve_csv};

pub use saved::{LifeOutcome, LiveFiles, SavedLife, is_life_checkpoint, live_saved, load_life};
use standing::Standing;

/// Fewest steps between consolidations after repairs (on worlds of more
/// states: as many steps as states).
pub const SETTLE_EVERY: u64 = 256;

/// Steps of a life (`asad live`) unless told otherwise: driving and
/// exploring together. (`learn --changes` explores only, for
/// [`DEFAULT_STEPS`](crate::train::DEFAULT_STEPS) as `learn` does.)
pub const DEFAULT_LIFE_STEPS: u64 = 200_000;

/// How a life is lived.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LiveConfig {
    /// The update rule.
    pub rule: Rule,
    /// The explorer of the exploring phases.
    pub explorer: ExplorerKind,
    /// Consolidate when all pairs are tried, and after repairs.
    pub consolidate: bool,
    /// The seed of every random choice (start, explorer, goals).
    pub seed: u64,
    /// Steps in all.
    pub steps: u64,
    /// Drive to goals (`live`); `false`: explore only (`learn --changes`).
    pub drive: bool,
    /// Steps of exploration before the first goal.
    pub warmup: u64,
    /// Steps of exploration between two goals.
    pub explore_steps: u64,
    /// How often (in steps) the table is compared with the truth while it is
    /// not exact; also the curve's resolution.
    pub check_every: u64,
    /// A non-deterministic (state, action) is an error instead of a warning.
    pub strict: bool,
    /// Memory limit for the table and the truth, bytes (not kept in
    /// checkpoints: the resuming command says it again).
    #[serde(skip, default = "no_limit")]
    pub limit: u128,
}

fn no_limit() -> u128 {
    u128::MAX
}

/// A life in `world`; returns its report and the learner.
///
/// # Errors
/// As [`Learner::observe`]; [`Error::TooLarge`] if the truth does not fit;
/// [`Error::NonDeterministic`] under [`LiveConfig::strict`].
pub fn live<D: Distance>(world: &mut ChangingWorld, config: &LiveConfig) -> Result<(LiveReport, Learner<D>)>
where
    Table<D>: Into<AnyTable>,
{
    live_with_progress(world, config, |_| {})
}

/// Where a life is, for a progress line.
#[derive(Clone, Copy, Debug)]
pub struct LiveProgress {
    /// Steps taken.
    pub steps: u64,
    /// Changes made so far.
    pub changes: usize,
    /// What the watcher noticed so far.
    pub detections: Detections,
    /// Goals driven to, and reached.
    pub goals: usize,
    /// ...reached.
    pub reached: usize,
}

/// [`live`], calling `on_progress` every [`crate::learn::TICK`] steps.
///
/// # Errors
/// As [`live`].
pub fn live_with_progress<D: Distance>(
    world: &mut ChangingWorld,
    config: &LiveConfig,
    mut on_progress: impl FnMut(&LiveProgress),
) -> Result<(LiveReport, Learner<D>)>
where
    Table<D>: Into<AnyTable>,
{
    let mut life = Life::<D>::new(world, config, &mut on_progress)?;
    life.run()?;
    Ok(life.finish())
}

/// What follows the exploring phase a life is in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
enum Next {
    /// A drive to a goal.
    Drive,
    /// Another phase of exploring (after a drive that found no goal).
    Explore,
}

struct Life<'a, D: Distance> {
    on_progress: &'a mut dyn FnMut(&LiveProgress),
    world: &'a mut ChangingWorld,
    config: &'a LiveConfig,
    learner: Learner<D>,
    watcher: Watcher,
    explorer: Box<dyn Explorer<D> + Send + Sync>,
    rng: SeededRng,
    goal_rng: SeededRng,
    truth: Table<D>,
    /// The current truth's standing is known exact (no more checks until the next change).
    exact: bool,
    report: LiveReport,
    began: Instant,
    checking: f64,
    next_check: u64,
    curve_goals: (u64, u64),
    /// Steps left in the exploring phase, and what follows it.
    explore_left: u64,
    next: Next,
    /// Whether the first phase has begun.
    started: bool,
    /// Learning and checking time of the sessions before a resume.
    earlier: (f64, f64),
    /// Checkpoints, a stop request and the table file, if asked for.
    files: Option<saved::Saving<'a>>,
}

impl<'a, D: Distance> Life<'a, D>
where
    Table<D>: Into<AnyTable>,
{
    fn new(
        world: &'a mut ChangingWorld,
        config: &'a LiveConfig,
        on_progress: &'a mut dyn FnMut(&LiveProgress),
    ) -> Result<Self> {
        world.apply_due(0);
        let t0 = Instant::now();
        let truth = all_pairs_bfs::<D, _>(&*world, config.limit)?;
        let checking = t0.elapsed().as_secs_f64();
        let mut rng = SeededRng::seed_from_u64(config.seed);
        let mut learner =
            Learner::<D>::new(config.rule, world.action_count()).with_consolidation(config.consolidate);
        learner.reserve(world.state_count());
        learner.begin_episode(world.start_state(&mut rng));
        let made_before = world.applied();
        let changes = (0..world.change_count())
            .map(|i| {
                let (at, what) = world.change(i);
                ChangeReport {
                    at,
                    what: what.to_string(),
                    transitions: world.change_edits(i),
                    steps_to_exact: None,
                    detections: 0,
                    goals: 0,
                    failed_walks: 0,
                    below_truth_after: 0,
                    made: i < made_before,
                }
            })
            .collect();
        Ok(Life {
            on_progress,
            watcher: Watcher::new(world.action_count()),
            explorer: config.explorer.build::<D>(),
            goal_rng: SeededRng::seed_from_u64(config.seed ^ 0x9e37_79b9_7f4a_7c15),
            rng,
            learner,
            truth,
            exact: false,
            world,
            config,
            report: LiveReport {
                steps: 0,
                goals: Vec::new(),
                changes,
                detections: Detections::default(),
                curve: Vec::new(),
                warnings: Vec::new(),
                exact_at_end: false,
                explore_steps: 0,
                seconds: 0.0,
                checking_seconds: 0.0,
            },
            began: Instant::now(),
            checking,
            next_check: 0,
            curve_goals: (0, 0),
            explore_left: 0,
            next: Next::Drive,
            started: false,
            earlier: (0.0, 0.0),
            files: None,
        })
    }

    fn steps(&self) -> u64 {
        self.learner.steps()
    }

    /// One step of the walk with `action`; returns the step's outcome and
    /// whether a change was noticed.
    fn step(&mut self, action: usize) -> Result<(StateId, f64, Noticed)> {
        let state = self.learner.current_state().expect("walk has begun");
        let step = self.world.step(state, action);
        let noticed = self.watcher.observe(&mut self.learner, action, step)?;
        if noticed == Noticed::NonDeterministic {
            let (s, a) = self.watcher.first_nondeterministic().expect("just found");
            let (state, action) = (
                self.world.state_label(s).into_owned(),
                self.world.action_label(a).into_owned(),
            );
            if self.config.strict {
                return Err(Error::NonDeterministic { state, action });
            }
            self.report.warnings.push(format!(
                "state '{state}', action '{action}' keeps leading to different places: the world is not deterministic, and the learned distances are optimistic"
            ));
        }
        if noticed != Noticed::Nothing
            && let Some(c) = self.current_change()
        {
            self.report.changes[c].detections += 1;
        }
        let done = self.steps();
        // Consolidation is O(N²·A): at most once per N steps (and per
        // SETTLE_EVERY on small worlds); the repair itself is immediate.
        let every = SETTLE_EVERY.max(self.world.state_count() as u64);
        if done.is_multiple_of(every) {
            self.watcher.settle(&mut self.learner);
        }
        self.after_step(done)?;
        if done.is_multiple_of(crate::learn::TICK) {
            let progress = LiveProgress {
                steps: done,
                changes: self.world.applied(),
                detections: self.watcher.detections(),
                goals: self.report.goals.len(),
                reached: self.report.goals.iter().filter(|g| g.reached).count(),
            };
            (self.on_progress)(&progress);
        }
        Ok((step.to, step.cost, noticed))
    }

    /// The change whose transient we are in.
    fn current_change(&self) -> Option<usize> {
        self.world.applied().checked_sub(1)
    }

    /// Makes the changes that are due and checks exactness on its cadence.
    fn after_step(&mut self, done: u64) -> Result<()> {
        let made = self.world.apply_due(done);
        if !made.is_empty() {
            let t0 = Instant::now();
            self.truth = all_pairs_bfs::<D, _>(&*self.world, self.config.limit)?;
            self.checking += t0.elapsed().as_secs_f64();
            self.exact = false;
            // An agent standing where the world no longer is: moved, a
            // teleport (an episode boundary).
            let here = self.learner.current_state().expect("walk has begun");
            if !self.world.is_present(here) {
                let to = self.world.start_state(&mut self.rng);
                self.learner.begin_episode(to);
            }
            for c in made.clone() {
                self.report.changes[c].made = true;
            }
            let standing = self.standing();
            self.report.changes[made.end - 1].below_truth_after = standing.below;
            self.curve_point(done, standing);
            self.next_check = done + self.config.check_every;
        } else if !self.exact && done >= self.next_check {
            self.next_check = done + self.config.check_every;
            let standing = self.standing();
            self.curve_point(done, standing);
            if standing.is_exact() {
                self.exact = true;
                if let Some(c) = self.current_change() {
                    let at = self.report.changes[c].at;
                    self.report.changes[c].steps_to_exact.get_or_insert(done - at);
                }
            }
        } else if done >= self.next_check {
            // Exact at the last check, and nothing makes an exact table
            // wrong but a change (observations of this world only ever
            // confirm it): no need to compare again.
            self.next_check = done + self.config.check_every;
            self.curve_point(
                done,
                Standing {
                    pairs: 1,
                    exact: 1,
                    below: 0,
                },
            );
        }
        Ok(())
    }

    fn curve_point(&mut self, steps: u64, s: Standing) {
        let (begun, reached) = std::mem::take(&mut self.curve_goals);
        self.report.curve.push(CurvePoint {
            steps,
            fraction_exact: s.fraction(),
            below_truth: s.below,
            goal_success: (begun > 0).then(|| reached as f64 / begun as f64),
            changes: self.world.applied(),
        });
    }

    /// The table against the current truth, over pairs of present states
    /// reachable from where the agent is. A model learner is refreshed first.
    fn standing(&mut self) -> Standing {
        let t0 = Instant::now();
        if self.learner.rule() == Rule::Model {
            self.learner.refresh();
        }
        let here = self.learner.current_state().expect("walk has begun");
        let truth = &self.truth;
        let reach = |x: StateId| x == here || truth.distance(here, x).is_some_and(|d| d.is_finite());
        let reachable: Vec<StateId> = (0..self.world.state_count() as StateId)
            .filter(|&x| self.world.is_present(x) && reach(x))
            .collect();
        let s = standing::standing(self.learner.table(), truth, &reachable);
        self.checking += t0.elapsed().as_secs_f64();
        s
    }

    /// Lives to the end (`Ok(0)`), or until a stop request (its value):
    /// the warm-up, then drives and exploring phases in turn. A resumed
    /// life goes on from the phase it was saved in.
    fn run(&mut self) -> Result<usize> {
        let total = self.config.steps;
        if !self.started {
            self.started = true;
            self.explore_left = if self.config.drive {
                self.config.warmup.min(total)
            } else {
                total
            };
        }
        loop {
            let stop = self.explore_phase()?;
            if stop != 0 {
                return Ok(stop);
            }
            if !self.config.drive || self.steps() >= total {
                return Ok(0);
            }
            match self.next {
                Next::Drive => self.drive(total)?,
                Next::Explore => self.next = Next::Drive,
            }
            if self.explore_left == 0 {
                self.explore_left = self.config.explore_steps.min(total.saturating_sub(self.steps()));
            }
        }
    }

    /// Explores for what is left of the phase; between steps, writes the
    /// checkpoints that are due and answers a stop request (returned; 0:
    /// none).
    fn explore_phase(&mut self) -> Result<usize> {
        while self.explore_left > 0 {
            // After a change: the suspect pairs first, then the explorer.
            let action = match self.watcher.toward_suspect(&self.learner) {
                Some(a) => a,
                None => self.explorer.choose(&self.learner, &mut self.rng),
            };
            self.step(action)?;
            self.report.explore_steps += 1;
            self.explore_left -= 1;
            if self.files.is_some() {
                let stop = self.between_steps()?;
                if stop != 0 {
                    return Ok(stop);
                }
            }
        }
        Ok(0)
    }

    /// Explores `steps` steps before what comes next (a drive that found
    /// no goal).
    fn explore(&mut self, steps: u64) {
        self.explore_left = steps;
        self.next = Next::Explore;
    }

    /// Drives to one goal drawn from the seed among the present states the
    /// agent can reach, by best actions only, re-planning from the repaired
    /// table after every detection.
    fn drive(&mut self, total: u64) -> Result<()> {
        let here = self.learner.current_state().expect("walk has begun");
        let candidates: Vec<StateId> = (0..self.world.state_count() as StateId)
            .filter(|&g| {
                g != here
                    && self.world.is_present(g)
                    && self.truth.distance(here, g).is_some_and(|d| d.is_finite())
            })
            .collect();
        if candidates.is_empty() {
            let left = total - self.steps();
            self.explore(self.config.explore_steps.clamp(1, left.max(1)).min(left));
            return Ok(());
        }
        let goal = candidates[self.goal_rng.random_range(0..candidates.len())];
        let true_distance = self.truth.distance(here, goal).expect("a state").to_f64();
        // Generous: an exact table needs true_distance / (least cost) steps.
        let cap = (4.0 * true_distance).ceil() as u64 + 4 * self.world.action_count() as u64 + 16;
        let at = self.steps();
        let changes_before = self.world.applied();
        let table_exact = self.exact;
        let (mut steps, mut cost) = (0u64, 0.0);
        let mut failure = None;
        let mut cur = here;
        while cur != goal {
            if self.steps() >= total {
                // The life ended on the way: not a goal that failed.
                return Ok(());
            }
            if steps >= cap {
                failure = Some("too long".to_string());
                break;
            }
            let (Some(x), Some(g)) = (
                self.learner.table().row_of(cur),
                self.learner.table().row_of(goal),
            ) else {
                failure = Some("no path known".to_string());
                break;
            };
            let Some(action) = self.learner.table().best(x, g) else {
                failure = Some("no path known".to_string());
                break;
            };
            let before = self.learner.table().get(x, g);
            let (to, c, noticed) = self.step(action)?;
            steps += 1;
            cost += c;
            // The agent may have been moved by a change.
            let now = self.learner.current_state().expect("walk has begun");
            if now != to {
                cur = now;
                continue;
            }
            if noticed == Noticed::Nothing
                && let (Some(y), Some(g)) =
                    (self.learner.table().row_of(to), self.learner.table().row_of(goal))
            {
                let after = self.learner.table().get(y, g);
                // Lyapunov: the learned distance must fall by the step's cost.
                let fell =
                    after.is_finite() && before.is_finite() && after.to_f64() + c <= before.to_f64() + 1e-9;
                if !fell && to != goal {
                    self.watcher.lyapunov_failure(&mut self.learner, x, g, action);
                    if let Some(ch) = self.current_change() {
                        self.report.changes[ch].detections += 1;
                    }
                }
            }
            cur = to;
        }
        let reached = failure.is_none();
        if !reached && steps == 0 && self.config.explore_steps == 0 {
            // A drive that failed before its first step changed nothing:
            // without a step of exploring before the next, drives back to
            // back (`--explore-steps 0`) would fail at the same look-up
            // forever, the report growing by a goal each time.
            self.explore(1);
        }
        self.curve_goals.0 += 1;
        if reached {
            self.curve_goals.1 += 1;
        }
        if let Some(ch) = changes_before.checked_sub(1)
            && !table_exact
        {
            let r = &mut self.report.changes[ch];
            r.goals += 1;
            if !reached {
                r.failed_walks += 1;
            }
        }
        self.report.goals.push(GoalReport {
            at,
            from: self.world.state_label(here).into_owned(),
            goal: self.world.state_label(goal).into_owned(),
            reached,
            steps,
            true_distance,
            excess: reached.then_some(cost - true_distance),
            failure,
            changes_before,
            table_exact,
        });
        Ok(())
    }

    fn finish(mut self) -> (LiveReport, Learner<D>) {
        self.learner.refresh();
        let standing = self.standing();
        self.report.exact_at_end = standing.is_exact();
        self.report.steps = self.steps();
        self.report.detections = self.watcher.detections();
        self.report.checking_seconds = self.earlier.1 + self.checking;
        self.report.seconds = self.earlier.0 + (self.began.elapsed().as_secs_f64() - self.checking).max(0.0);
        (self.report, self.learner)
    }
}
