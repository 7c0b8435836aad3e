//! The step loop: walk a world, feed every transition to a learner. Every
//! driver (the library's [`run`], the training session, the command line,
//! Python) walks through [`run_ticked`].

#[cfg(doc)]
use super::Rule;
use super::{Explorer, Learner};
use crate::distance::Distance;
use crate::error::Result;
use crate::rng::SeededRng;
use crate::world::World;

/// Step counts at which [`run_ticked`] calls back: every multiple of this.
pub const TICK: u64 = 4096;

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
/// [`TICK`] (4096) and at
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
        states: l.table().len(),
        steps_since_improvement: l.steps_since_improvement(),
        fraction_tried: l.fraction_tried(),
    };
    // One step loop for every driver: run_ticked, which also begins the
    // walk if needed.
    let taken = run_ticked(world, learner, explorer, rng, steps, |t| {
        keep_going(progress(t.learner, t.steps))
    })?;
    learner.refresh();
    if taken == steps {
        keep_going(progress(learner, steps));
    }
    Ok(taken)
}
/// What [`run_ticked`] shows its callback: everything a checkpoint needs.
pub struct Tick<'a, D: Distance> {
    /// The learner, after [`Learner::steps`] steps in all.
    pub learner: &'a Learner<D>,
    /// The explorer.
    pub explorer: &'a dyn Explorer<D>,
    /// The random generator.
    pub rng: &'a SeededRng,
    /// Steps taken in this call so far.
    pub steps: u64,
}

/// Explores `world` for `steps` steps like [`run_while`], but
/// calls `on_tick` whenever the learner's total step count is a multiple of
/// [`TICK`] (except after the last step), and stops early when it returns
/// false. It never refreshes or consolidates on its own: the learner, the
/// explorer and the generator are left exactly as the steps made them, so a
/// checkpoint taken at a tick resumes bit-identically. Call
/// [`Learner::refresh`] before reading a [`Rule::Model`] learner's table.
///
/// Ticks depend on the total step count, not on where this call began, so a
/// resumed run ticks at the same steps as a run that was never stopped.
///
/// Returns the steps taken.
///
/// # Errors
/// As [`Learner::observe`].
pub fn run_ticked<W, D, F>(
    world: &W,
    learner: &mut Learner<D>,
    explorer: &mut dyn Explorer<D>,
    rng: &mut SeededRng,
    steps: u64,
    mut on_tick: F,
) -> Result<u64>
where
    W: World + ?Sized,
    D: Distance,
    F: FnMut(Tick<'_, D>) -> bool,
{
    if learner.current_row().is_none() {
        if let Some(n) = world.state_count_hint() {
            learner.reserve(n);
        }
        let start = world.start_state(rng);
        learner.begin_episode(start);
    }
    for done in 0..steps {
        let state = learner.current_state().expect("walk has begun");
        let action = explorer.choose(learner, rng);
        let step = world.step(state, action);
        learner.observe(action, step)?;
        if learner.steps().is_multiple_of(TICK)
            && done + 1 < steps
            && !on_tick(Tick {
                learner,
                explorer,
                rng,
                steps: done + 1,
            })
        {
            return Ok(done + 1);
        }
    }
    Ok(steps)
}
