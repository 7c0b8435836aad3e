//! Worlds that change while the agent is in them: a change schedule (the
//! TOML format of [`Schedule::parse`], or `random:K:SEED`) applied to a
//! grid, a Moving AI map, an arm scene or a graph file.
//!
//! A [`ChangingWorld`] is still a [`World`] to the learner: actions and
//! their outcomes, nothing more. What changes it is the *driver* (the run's
//! step loop, for example [`crate::train::changing`]), which calls
//! [`ChangingWorld::apply_due`] with its step counter, so that a run stays
//! reproducible from its seed and schedule.
//!
//! # States
//!
//! The states are every state that exists in *any* version of the world
//! (every cell that is ever free, every configuration ever allowed): the
//! initial world's states keep their ids, later ones follow. A state that is
//! absent from the current version (a blocked cell, a prohibited
//! configuration) has no way in, and every action there leaves the agent
//! where it is; [`ChangingWorld::is_present`] says which are present. A
//! driver whose agent stands in a state as it is removed moves the agent
//! (a teleport, an episode boundary).
//!
//! # Format
//!
//! ```toml
//! # grids and Moving AI maps: cells by "x,y"
//! [[change]]
//! at = 20000                 # after the run's 20000th step
//! block = ["3,4", "3,5"]
//! free = ["10,2"]
//!
//! # arm scenes: obstacles numbered from 1, as in the scene file
//! [[change]]
//! at = 40000
//! move_obstacle = 1
//! by = [0.2, -0.1]           # workspace units
//! [[change]]
//! at = 60000
//! add_circle = { center = [0.5, 1.0], radius = 0.2 }
//! [[change]]
//! at = 60000
//! add_rectangle = { x = [0.1, 0.3], y = [1.0, 1.2] }
//! [[change]]
//! at = 80000
//! remove_obstacle = 2
//!
//! # graph files: one transition's target and/or cost
//! [[change]]
//! at = 100
//! edge = { from = "A", action = "1", to = "C", cost = 2 }
//! ```
//!
//! Changes are listed in order of `at`; several may share a step.

use std::borrow::Cow;
use std::collections::HashMap;

use rand::RngExt;

use super::arm::{Obstacle, Point, Scene};
use super::grid::GridWorld;
use super::{ActionId, ArmWorld, CostKind, Layout, Model, StateId, Step, World};
use crate::error::{Error, Result};
use crate::rng::SeededRng;

mod compile;
mod random;
mod schedule;
mod source;

pub use schedule::{Change, ChangeKind, MAX_CHANGES, Schedule, ScheduleSpec};
pub use source::schedule_of;

/// One change as the world makes it: transitions rewritten, states that
/// appear or vanish.
#[derive(Clone, Debug)]
struct Compiled {
    at: u64,
    description: String,
    /// `(state, action, new step)`.
    edits: Vec<(StateId, ActionId, Step)>,
    /// `(state, present afterwards)`.
    presence: Vec<(StateId, bool)>,
}

/// A world that changes on a schedule; see the [module docs](self).
#[derive(Clone, Debug)]
pub struct ChangingWorld {
    name: String,
    actions: Vec<String>,
    labels: Vec<String>,
    by_label: HashMap<String, StateId>,
    /// `succ[s * A + a]` in the current version.
    succ: Vec<Step>,
    present: Vec<bool>,
    changes: Vec<Compiled>,
    /// Changes made so far.
    applied: usize,
    cost_kind: CostKind,
    /// The initial world, kept to answer [`Model::layout`] before the first change.
    initial: InitialLayout,
    /// The version after the last change compiled.
    end: Current,
}

#[derive(Clone, Debug)]
enum InitialLayout {
    Grid(GridWorld),
    Arm(ArmWorld),
    Other,
}

/// The state the builder is in while compiling a schedule; kept after it
/// (the version after the last change) for [`ChangingWorld::change_now`].
#[derive(Clone, Debug)]
enum Current {
    Grid { world: GridWorld, blocked: Vec<bool> },
    Arm { scene: Scene },
    Graph,
}

impl ChangingWorld {
    /// The world `world` (named `name` in messages) under `spec`; a random
    /// schedule spreads its changes evenly over `steps` steps.
    ///
    /// # Errors
    /// [`Error::Parse`] naming the schedule's line for a change that does
    /// not fit the world (a cell off the grid, an obstacle that does not
    /// exist, a grid change for an arm, an unknown state or action);
    /// [`Error::InvalidWorld`] for a world kind that cannot change (only
    /// grids, Moving AI maps, arm scenes and graph files can) or a version
    /// with no free state at all.
    pub fn new(
        world: &dyn Model,
        name: &str,
        spec: &ScheduleSpec,
        steps: u64,
        schedule_file: &str,
    ) -> Result<Self> {
        let a_count = world.action_count();
        let n0 = world.state_count();
        let mut cw = ChangingWorld {
            name: name.to_string(),
            actions: (0..a_count).map(|a| world.action_label(a).into_owned()).collect(),
            labels: Vec::with_capacity(n0),
            by_label: HashMap::with_capacity(n0),
            succ: Vec::with_capacity(n0 * a_count),
            present: vec![true; n0],
            changes: Vec::new(),
            applied: 0,
            cost_kind: world.cost_kind(),
            initial: InitialLayout::Other,
            end: Current::Graph,
        };
        for s in 0..n0 as StateId {
            let l = world.state_label(s).into_owned();
            cw.by_label.insert(l.clone(), s);
            cw.labels.push(l);
            for a in 0..a_count {
                cw.succ.push(world.step(s, a));
            }
        }
        let mut current = match world.layout() {
            Layout::Grid(g) => {
                cw.initial = InitialLayout::Grid(g.clone());
                let blocked = (0..g.height())
                    .flat_map(|y| (0..g.width()).map(move |x| (x, y)))
                    .map(|(x, y)| !g.is_free(x, y))
                    .collect();
                Current::Grid {
                    world: g.clone(),
                    blocked,
                }
            }
            Layout::Arm(arm) => {
                cw.initial = InitialLayout::Arm(arm.clone());
                Current::Arm {
                    scene: arm.scene().clone(),
                }
            }
            Layout::Graph(_) => Current::Graph,
            _ => {
                return Err(Error::InvalidWorld {
                    file: name.to_string(),
                    message: "this kind of world cannot change: changes apply to grids, Moving AI maps, arm scenes and graph files".into(),
                });
            }
        };
        let schedule = match spec {
            ScheduleSpec::Given(s) => s.clone(),
            ScheduleSpec::Random { count, seed } => {
                random::random_schedule(&current, &cw, *count, *seed, steps)
            }
        };
        // The successor list of the version being compiled.
        let mut succ = cw.succ.clone();
        let mut present = cw.present.clone();
        let mut span = CostSpan::of(cw.succ.iter());
        for change in &schedule.changes {
            let compiled = cw
                .compile_change(&mut current, change, &mut succ, &mut present, schedule_file)
                .map_err(|e| match e {
                    e @ Error::Parse { .. } => e,
                    // The world this change would make is refused (a grid
                    // with every cell blocked): say which change.
                    e => Error::Parse {
                        file: schedule_file.to_string(),
                        line: change.line,
                        message: format!("{e}"),
                    },
                })?;
            if let ChangeKind::Edge { cost: Some(c), .. } = &change.what {
                span.add(*c);
                if let Some(why) = span.refusal(*c, cw.labels.len()) {
                    return Err(Error::Parse {
                        file: schedule_file.to_string(),
                        line: change.line,
                        message: why,
                    });
                }
            }
            cw.changes.push(compiled);
        }
        cw.end = current;
        cw.cost_kind = cost_kind_of(
            cw.succ
                .iter()
                .chain(cw.changes.iter().flat_map(|c| c.edits.iter().map(|e| &e.2))),
        );
        // Back to the initial version: states added by later versions are
        // absent and loop in place until their change is made.
        cw.present = (0..cw.labels.len()).map(|s| s < n0).collect();
        let extra = cw.labels.len() * a_count - cw.succ.len();
        let first_new = cw.succ.len() / a_count.max(1);
        cw.succ.reserve(extra);
        for s in first_new..cw.labels.len() {
            for _ in 0..a_count {
                cw.succ.push(Step {
                    to: s as StateId,
                    cost: 1.0,
                });
            }
        }
        Ok(cw)
    }

    /// Makes every change due once `steps` steps have been taken; returns
    /// the indices of the changes made (in order).
    pub fn apply_due(&mut self, steps: u64) -> std::ops::Range<usize> {
        let first = self.applied;
        while self.applied < self.changes.len() && self.changes[self.applied].at <= steps {
            let a_count = self.actions.len();
            let c = &self.changes[self.applied];
            for &(s, a, step) in &c.edits {
                self.succ[s as usize * a_count + a] = step;
            }
            for &(s, p) in &c.presence {
                self.present[s as usize] = p;
            }
            self.applied += 1;
        }
        first..self.applied
    }

    /// The step after which the next change is made, if any is left.
    pub fn next_change_at(&self) -> Option<u64> {
        self.changes.get(self.applied).map(|c| c.at)
    }

    /// Number of changes in the schedule.
    pub fn change_count(&self) -> usize {
        self.changes.len()
    }

    /// Changes made so far.
    pub fn applied(&self) -> usize {
        self.applied
    }

    /// When change `i` is made and what it does.
    pub fn change(&self, i: usize) -> (u64, &str) {
        (self.changes[i].at, &self.changes[i].description)
    }

    /// Transitions change `i` rewrites.
    pub fn change_edits(&self, i: usize) -> usize {
        self.changes[i].edits.len()
    }

    /// Whether a state exists in the current version.
    pub fn is_present(&self, s: StateId) -> bool {
        self.present[s as usize]
    }

    /// The world's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Makes a change now, after every change of the schedule (all of them
    /// must have been made): for a driver that changes the world as it
    /// goes, as `asad serve` does when a user toggles a cell or drags an
    /// obstacle. The change is recorded as made after step `at`; states it
    /// adds get ids after every existing one, and existing ids stay.
    /// Returns the change's index (for [`change`](Self::change)).
    ///
    /// # Errors
    /// As [`new`](Self::new) for a change that does not fit the world
    /// (`source` names where it came from, line 1); [`Error::InvalidWorld`]
    /// while scheduled changes are still to be made, for more than
    /// [`MAX_CHANGES`] changes in all, or for a transition cost the world's
    /// kind of costs (and so the learner's distances) cannot hold. The
    /// world is unchanged after an error.
    pub fn change_now(&mut self, at: u64, what: ChangeKind, source: &str) -> Result<usize> {
        let refuse = |message: String| Error::InvalidWorld {
            file: source.to_string(),
            message,
        };
        if self.applied < self.changes.len() {
            return Err(refuse(format!(
                "{} scheduled changes are still to be made",
                self.changes.len() - self.applied
            )));
        }
        if self.changes.len() >= MAX_CHANGES {
            return Err(refuse(format!(
                "the world has changed {MAX_CHANGES} times, the most it may"
            )));
        }
        if let ChangeKind::Edge { cost: Some(c), .. } = &what
            && !cost_fits(self.cost_kind, *c)
        {
            return Err(refuse(format!(
                "cost {c} does not fit this world's costs ({:?}), which the table's distances are chosen for",
                self.cost_kind
            )));
        }
        if let ChangeKind::Edge { cost: Some(c), .. } = &what {
            let mut span = CostSpan::of(
                self.succ
                    .iter()
                    .chain(self.changes.iter().flat_map(|c| c.edits.iter().map(|e| &e.2))),
            );
            span.add(*c);
            if let Some(why) = span.refusal(*c, self.labels.len()) {
                return Err(refuse(why));
            }
        }
        let change = Change { at, line: 1, what };
        let mut current = self.end.clone();
        let mut succ = std::mem::take(&mut self.succ);
        let mut present = std::mem::take(&mut self.present);
        let compiled = self.compile_change(&mut current, &change, &mut succ, &mut present, source);
        self.succ = succ;
        self.present = present;
        self.changes.push(compiled?);
        self.end = current;
        self.applied += 1;
        Ok(self.applied - 1)
    }

    /// For an arm scene: the scene after the last change compiled (of the
    /// schedule, or made by [`change_now`](Self::change_now)).
    pub fn scene(&self) -> Option<&Scene> {
        match &self.end {
            Current::Arm { scene } => Some(scene),
            _ => None,
        }
    }
}

/// Moves an obstacle by `by`.
fn translate(o: &mut Obstacle, by: [f64; 2]) {
    let d = pt(by);
    let shift = |p: &mut Point| {
        p.x += d.x;
        p.y += d.y;
    };
    match o {
        Obstacle::Circle { center, .. } => shift(center),
        Obstacle::Rectangle(r) => {
            shift(&mut r.min);
            shift(&mut r.max);
        }
        Obstacle::Polygon(points) => points.iter_mut().for_each(shift),
    }
}

/// The smallest and largest transition cost of every version of a world.
struct CostSpan {
    low: f64,
    high: f64,
}

impl CostSpan {
    fn of<'a>(steps: impl Iterator<Item = &'a Step>) -> Self {
        let mut span = CostSpan {
            low: f64::INFINITY,
            high: 0.0,
        };
        steps.for_each(|s| span.add(s.cost));
        span
    }

    fn add(&mut self, c: f64) {
        self.low = self.low.min(c);
        self.high = self.high.max(c);
    }

    /// Why a world of `states` states with these costs is refused, the
    /// new cost `c` named: the bound graph files are held to (a path of one
    /// step per state must not overflow, and the smallest step must stay
    /// above the billionth by which distances are compared).
    fn refusal(&self, c: f64, states: usize) -> Option<String> {
        use super::graph::{MAX_COST_SPAN, cost_text};
        let longest = states as f64 * self.high;
        if !longest.is_finite() {
            return Some(format!(
                "cost {} is too large: with {states} states a path may sum past the largest 64-bit float ({:e})",
                cost_text(c),
                f64::MAX
            ));
        }
        if longest / self.low >= MAX_COST_SPAN {
            return Some(format!(
                "cost {}: with {states} states and costs from {} to {} a path may sum to {longest:e}, where a difference of {} is within the billionth that distances are compared to; states × largest cost / smallest cost must stay under 1e9",
                cost_text(c),
                cost_text(self.low),
                cost_text(self.high),
                cost_text(self.low)
            ));
        }
        None
    }
}

/// Whether a transition of cost `c` fits a world of costs `kind`.
fn cost_fits(kind: CostKind, c: f64) -> bool {
    match kind {
        CostKind::Unit => c == 1.0,
        CostKind::Integer { max } => c.fract() == 0.0 && c >= 1.0 && c <= max as f64,
        CostKind::Octile => c == 1.0 || c == std::f64::consts::SQRT_2,
        _ => c.is_finite() && c > 0.0,
    }
}

/// The narrowest cost kind that holds every step's cost.
fn cost_kind_of<'a>(steps: impl Iterator<Item = &'a Step>) -> CostKind {
    let mut unit = true;
    let mut max = 0u64;
    let mut integer = true;
    for s in steps {
        unit &= s.cost == 1.0;
        if integer && s.cost.fract() == 0.0 && s.cost <= u32::MAX as f64 {
            max = max.max(s.cost as u64);
        } else {
            integer = false;
        }
    }
    if unit {
        CostKind::Unit
    } else if integer {
        CostKind::Integer { max }
    } else {
        CostKind::Real
    }
}

impl World for ChangingWorld {
    fn action_count(&self) -> usize {
        self.actions.len()
    }
    fn action_label(&self, action: ActionId) -> Cow<'_, str> {
        Cow::Borrowed(&self.actions[action])
    }
    fn state_label(&self, state: StateId) -> Cow<'_, str> {
        Cow::Borrowed(&self.labels[state as usize])
    }
    fn state_by_label(&self, label: &str) -> Option<StateId> {
        self.by_label.get(label).copied()
    }
    #[inline]
    fn step(&self, state: StateId, action: ActionId) -> Step {
        self.succ[state as usize * self.actions.len() + action]
    }
    fn start_state(&self, rng: &mut SeededRng) -> StateId {
        let present: Vec<StateId> = (0..self.labels.len() as StateId)
            .filter(|&s| self.is_present(s))
            .collect();
        present[rng.random_range(0..present.len())]
    }
    fn cost_kind(&self) -> CostKind {
        self.cost_kind
    }
    fn state_count_hint(&self) -> Option<usize> {
        Some(self.labels.len())
    }
}

impl Model for ChangingWorld {
    fn state_count(&self) -> usize {
        self.labels.len()
    }
    fn layout(&self) -> Layout<'_> {
        // Geometry only while it is the initial world's.
        match (&self.initial, self.applied) {
            (InitialLayout::Grid(g), 0) if g.free_count() == self.labels.len() => Layout::Grid(g),
            (InitialLayout::Arm(a), 0) if a.free_count() == self.labels.len() => Layout::Arm(a),
            _ => Layout::Other,
        }
    }
}

/// A point from `[x, y]`.
fn pt(p: [f64; 2]) -> Point {
    Point { x: p[0], y: p[1] }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world;

    fn given(text: &str) -> ScheduleSpec {
        ScheduleSpec::Given(Schedule::parse(text, "c.toml").unwrap())
    }

    #[test]
    fn a_grid_cell_blocks_and_frees() {
        let w = world::load("grid:3x1:0").unwrap().world;
        let spec = given("[[change]]\nat = 2\nblock = [\"1,0\"]\n[[change]]\nat = 4\nfree = [\"1,0\"]\n");
        let mut cw = ChangingWorld::new(&*w, "grid:3x1:0", &spec, 10, "c.toml").unwrap();
        let (a, b, c) = (0, 1, 2);
        let right = (0..w.action_count()).find(|&k| w.step(a, k).to == b).unwrap();
        assert_eq!(cw.step(a, right).to, b);
        assert_eq!(cw.apply_due(1), 0..0);
        assert_eq!(cw.apply_due(2), 0..1);
        assert_eq!(cw.step(a, right).to, a, "the blocked cell bounces");
        assert!(!cw.is_present(b));
        assert_eq!(cw.step(b, right).to, b, "an absent state loops in place");
        assert_eq!(cw.apply_due(9), 1..2);
        assert_eq!(cw.step(a, right).to, b);
        assert_eq!(cw.step(b, right).to, c);
        assert!(cw.is_present(b));
    }

    #[test]
    fn a_freed_wall_becomes_a_new_state() {
        let w = world::load("grid:3x1:0").unwrap().world;
        let spec = given("[[change]]\nat = 0\nblock = [\"2,0\"]\n[[change]]\nat = 5\nfree = [\"2,0\"]\n");
        let mut cw = ChangingWorld::new(&*w, "g", &spec, 10, "c.toml").unwrap();
        assert_eq!(cw.state_count(), 3);
        cw.apply_due(0);
        assert!(!cw.is_present(2));
        assert!(
            (0..2).all(|a| cw.step(1, a).to != 2),
            "no way into a blocked cell"
        );
        cw.apply_due(5);
        assert!(cw.is_present(2));
        assert!((0..4).any(|a| cw.step(1, a).to == 2));
    }

    #[test]
    fn an_arm_obstacle_moves_and_the_cspace_is_recomputed() {
        let w = world::load("paper-arm:16").unwrap().world;
        let spec = given("[[change]]\nat = 1\nmove_obstacle = 1\nby = [0.5, 0.5]\n");
        let mut cw = ChangingWorld::new(&*w, "paper-arm:16", &spec, 10, "c.toml").unwrap();
        cw.apply_due(1);
        let Layout::Arm(arm) = w.layout() else { panic!() };
        let mut scene = arm.scene().clone();
        translate(&mut scene.obstacles[0], [0.5, 0.5]);
        let moved = ArmWorld::new(scene, "moved").unwrap();
        assert!(cw.change_edits(0) > 0);
        for s in 0..moved.state_count() as StateId {
            let u = cw.state_by_label(&moved.state_label(s)).unwrap();
            assert!(cw.is_present(u));
            for a in 0..4 {
                let t = moved.step(s, a).to;
                assert_eq!(cw.state_label(cw.step(u, a).to), moved.state_label(t));
            }
        }
        let present = (0..cw.state_count() as StateId)
            .filter(|&s| cw.is_present(s))
            .count();
        assert_eq!(present, moved.state_count());
    }

    #[test]
    fn a_change_made_now_equals_the_same_change_scheduled() {
        let w = world::load("grid:5x4:0").unwrap().world;
        let none = ScheduleSpec::Given(Schedule { changes: vec![] });
        let mut now = ChangingWorld::new(&*w, "g", &none, 0, "none").unwrap();
        let block = ChangeKind::Cells {
            block: vec![(2, 1), (2, 2)],
            free: vec![],
        };
        assert_eq!(now.change_now(7, block, "body").unwrap(), 0);
        let free = ChangeKind::Cells {
            block: vec![],
            free: vec![(2, 1)],
        };
        assert_eq!(now.change_now(9, free, "body").unwrap(), 1);
        let spec =
            given("[[change]]\nat = 7\nblock = [\"2,1\", \"2,2\"]\n[[change]]\nat = 9\nfree = [\"2,1\"]\n");
        let mut scheduled = ChangingWorld::new(&*w, "g", &spec, 10, "c.toml").unwrap();
        scheduled.apply_due(9);
        assert_eq!(now.succ, scheduled.succ);
        assert_eq!(now.present, scheduled.present);
        assert_eq!(now.labels, scheduled.labels);
        assert_eq!((now.applied(), now.change(1)), (2, (9, "free 2,1")));
        // A change that does not fit leaves the world as it was.
        let before = now.succ.clone();
        let off = ChangeKind::Cells {
            block: vec![(9, 9)],
            free: vec![],
        };
        let e = now.change_now(10, off, "body").unwrap_err();
        assert!(e.to_string().contains("cell 9,9 is off the 5x4 grid"), "{e}");
        let moved = ChangeKind::MoveObstacle {
            obstacle: 0,
            by: [1.0, 0.0],
        };
        assert!(now.change_now(10, moved, "body").is_err());
        assert_eq!((now.succ == before, now.applied()), (true, 2));
        // Scheduled changes come first.
        let mut pending = ChangingWorld::new(&*w, "g", &spec, 10, "c.toml").unwrap();
        let e = pending
            .change_now(1, ChangeKind::RemoveObstacle { obstacle: 0 }, "body")
            .unwrap_err();
        assert!(
            e.to_string().contains("2 scheduled changes are still to be made"),
            "{e}"
        );
    }

    #[test]
    fn an_arm_obstacle_moved_now_moves_in_its_scene() {
        let w = world::load("paper-arm:16").unwrap().world;
        let none = ScheduleSpec::Given(Schedule { changes: vec![] });
        let mut cw = ChangingWorld::new(&*w, "a", &none, 0, "none").unwrap();
        let Layout::Arm(arm) = w.layout() else { panic!() };
        let before = arm.scene().obstacles[0].clone();
        let by = [0.25, -0.5];
        cw.change_now(3, ChangeKind::MoveObstacle { obstacle: 0, by }, "body")
            .unwrap();
        let mut want = before;
        translate(&mut want, by);
        assert_eq!(cw.scene().unwrap().obstacles[0], want);
        assert!(cw.change_edits(0) > 0);
    }

    #[test]
    fn a_graph_edge_changes_target_and_cost() {
        let w = world::load("paper-graph").unwrap().world;
        let spec =
            given("[[change]]\nat = 3\nedge = { from = \"A\", action = \"2\", to = \"B\", cost = 2.5 }\n");
        let mut cw = ChangingWorld::new(&*w, "paper-graph", &spec, 10, "c.toml").unwrap();
        assert_eq!(cw.cost_kind(), CostKind::Real);
        let (a, b) = (cw.state_by_label("A").unwrap(), cw.state_by_label("B").unwrap());
        cw.apply_due(3);
        assert_eq!(cw.step(a, 1), Step { to: b, cost: 2.5 });
    }

    #[test]
    fn edge_costs_are_held_to_the_cost_span_of_graph_files() {
        // A graph file with these costs is refused (world::graph); a change
        // schedule once let them through: 1e308 summed to inf (a table
        // `query` called broken), 1e-300 made every path through it cost 0.
        let w = world::load("paper-graph").unwrap().world;
        let edge = |cost: &str| {
            given(&format!(
                "[[change]]\nat = 3\nedge = {{ from = \"A\", action = \"2\", cost = 2 }}\n\n[[change]]\nat = 5\nedge = {{ from = \"C\", action = \"1\", cost = {cost} }}\n"
            ))
        };
        for (cost, why) in [
            (
                "1e308",
                "c.toml:5: cost 1e308 is too large: with 5 states a path may sum past",
            ),
            (
                "1e-300",
                "c.toml:5: cost 1e-300: with 5 states and costs from 1e-300 to 2",
            ),
            (
                "5e8",
                "c.toml:5: cost 500000000: with 5 states and costs from 1 to 500000000",
            ),
        ] {
            let e = ChangingWorld::new(&*w, "paper-graph", &edge(cost), 10, "c.toml").unwrap_err();
            assert!(e.to_string().starts_with(why), "{cost}: {e}");
        }
        ChangingWorld::new(&*w, "paper-graph", &edge("70000"), 10, "c.toml").unwrap();
        // A change made now is held to the same bound.
        let mut cw = ChangingWorld::new(&*w, "paper-graph", &edge("2.5"), 10, "c.toml").unwrap();
        cw.apply_due(10);
        let what = |cost: f64| ChangeKind::Edge {
            from: "B".into(),
            action: "1".into(),
            to: None,
            cost: Some(cost),
        };
        let e = cw.change_now(11, what(1e-12), "now").unwrap_err();
        assert!(e.to_string().contains("cost 1e-12: with 5 states"), "{e}");
        cw.change_now(11, what(3.0), "now").unwrap();
    }

    #[test]
    fn changes_that_do_not_fit_the_world_name_their_line() {
        let w = world::load("paper-graph").unwrap().world;
        let e = ChangingWorld::new(
            &*w,
            "paper-graph",
            &given("\n[[change]]\nat = 3\nblock = [\"1,1\"]\n"),
            10,
            "c.toml",
        )
        .unwrap_err();
        assert!(
            e.to_string().starts_with("c.toml:2: 'block 1,1' does not apply"),
            "{e}"
        );
        let g = world::load("grid:4x4:0").unwrap().world;
        let e = ChangingWorld::new(
            &*g,
            "g",
            &given("[[change]]\nat = 3\nblock = [\"9,1\"]\n"),
            10,
            "c.toml",
        )
        .unwrap_err();
        assert!(e.to_string().contains("cell 9,1 is off the 4x4 grid"), "{e}");
        let arm = world::load("paper-arm:8").unwrap().world;
        let e = ChangingWorld::new(
            &*arm,
            "a",
            &given("[[change]]\nat = 3\nremove_obstacle = 7\n"),
            10,
            "c.toml",
        )
        .unwrap_err();
        assert!(e.to_string().contains("obstacle 7: the scene has"), "{e}");
    }

    #[test]
    fn random_schedules_are_seeded_and_spread_over_the_run() {
        for spec in ["grid:8x8:0.2:1", "paper-arm:16", "paper-graph"] {
            let w = world::load(spec).unwrap().world;
            let r = ScheduleSpec::parse_random("random:4:9").unwrap().unwrap();
            let a = ChangingWorld::new(&*w, spec, &r, 1000, "random").unwrap();
            let b = ChangingWorld::new(&*w, spec, &r, 1000, "random").unwrap();
            assert_eq!(a.change_count(), 4, "{spec}");
            let ats: Vec<u64> = (0..4).map(|i| a.change(i).0).collect();
            assert_eq!(ats, [200, 400, 600, 800], "{spec}");
            assert_eq!(a.succ, b.succ);
            assert_eq!(
                (0..4).map(|i| b.change(i).1.to_string()).collect::<Vec<_>>(),
                (0..4).map(|i| a.change(i).1.to_string()).collect::<Vec<_>>()
            );
        }
        assert!(ScheduleSpec::parse_random("random:x:1").unwrap().is_err());
        assert!(ScheduleSpec::parse_random("changes.toml").is_none());
    }
}
