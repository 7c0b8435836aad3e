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

use rand::{RngExt, SeedableRng};

use super::arm::{Obstacle, Point, Scene};
use super::grid::GridWorld;
use super::{ActionId, ArmWorld, CostKind, Layout, Model, StateId, Step, World};
use crate::error::{Error, Result};
use crate::rng::SeededRng;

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
}

#[derive(Clone, Debug)]
enum InitialLayout {
    Grid(GridWorld),
    Arm(ArmWorld),
    Other,
}

/// The state the builder is in while compiling a schedule.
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
            ScheduleSpec::Random { count, seed } => random_schedule(&current, &cw, *count, *seed, steps),
        };
        // The successor list of the version being compiled.
        let mut succ = cw.succ.clone();
        let mut present = cw.present.clone();
        for change in &schedule.changes {
            let bad = |message: String| Error::Parse {
                file: schedule_file.to_string(),
                line: change.line,
                message,
            };
            let mut edits = Vec::new();
            match (&mut current, &change.what) {
                (Current::Grid { world: g, blocked }, ChangeKind::Cells { block, free }) => {
                    let (w, h) = (g.width(), g.height());
                    for &(x, y) in block.iter().chain(free) {
                        if x >= w || y >= h {
                            return Err(bad(format!("cell {x},{y} is off the {w}x{h} grid")));
                        }
                    }
                    for &(x, y) in block {
                        blocked[y * w + x] = true;
                    }
                    for &(x, y) in free {
                        blocked[y * w + x] = false;
                    }
                    *g = GridWorld::new(name, w, h, blocked, g.moves(), g.wraps())?;
                    let version = g.clone();
                    cw.compile_version(&version, &mut succ, &mut present, &mut edits);
                }
                (
                    Current::Arm { scene },
                    kind @ (ChangeKind::AddObstacle(_)
                    | ChangeKind::MoveObstacle { .. }
                    | ChangeKind::RemoveObstacle { .. }),
                ) => {
                    let count = scene.obstacles.len();
                    match kind {
                        ChangeKind::AddObstacle(o) => scene.obstacles.push(o.clone()),
                        ChangeKind::MoveObstacle { obstacle, by } => {
                            let o = scene.obstacles.get_mut(*obstacle).ok_or_else(|| {
                                bad(format!(
                                    "obstacle {}: the scene has {count} obstacles now",
                                    obstacle + 1
                                ))
                            })?;
                            translate(o, *by);
                        }
                        ChangeKind::RemoveObstacle { obstacle } => {
                            if *obstacle >= count {
                                return Err(bad(format!(
                                    "obstacle {}: the scene has {count} obstacles now",
                                    obstacle + 1
                                )));
                            }
                            scene.obstacles.remove(*obstacle);
                        }
                        _ => unreachable!("matched above"),
                    }
                    let version = ArmWorld::new(scene.clone(), name)?;
                    cw.compile_version(&version, &mut succ, &mut present, &mut edits);
                }
                (
                    Current::Graph,
                    ChangeKind::Edge {
                        from,
                        action,
                        to,
                        cost,
                    },
                ) => {
                    let s = *cw
                        .by_label
                        .get(from)
                        .ok_or_else(|| bad(format!("unknown state '{from}'")))?;
                    let a = cw
                        .actions
                        .iter()
                        .position(|l| l == action)
                        .ok_or_else(|| bad(format!("unknown action '{action}'")))?;
                    let i = s as usize * a_count + a;
                    let mut step = succ[i];
                    if let Some(to) = to {
                        step.to = *cw
                            .by_label
                            .get(to)
                            .ok_or_else(|| bad(format!("unknown state '{to}'")))?;
                    }
                    if let Some(c) = cost {
                        step.cost = *c;
                    }
                    if succ[i] != step {
                        succ[i] = step;
                        edits.push((s, a, step));
                    }
                }
                (current, what) => {
                    let kind = match current {
                        Current::Grid { .. } => "a grid: it takes block and free",
                        Current::Arm { .. } => {
                            "an arm scene: it takes add_circle, add_rectangle, move_obstacle and remove_obstacle"
                        }
                        Current::Graph => "a graph: it takes edge",
                    };
                    return Err(bad(format!(
                        "'{}' does not apply to {name}, {kind}",
                        what.describe()
                    )));
                }
            }
            let presence = present
                .iter()
                .enumerate()
                .filter(|&(s, &p)| cw.present.get(s).is_none_or(|&q| q != p))
                .map(|(s, &p)| (s as StateId, p))
                .collect::<Vec<_>>();
            // `cw.present` tracks the previous version while compiling.
            cw.present.clone_from(&present);
            cw.changes.push(Compiled {
                at: change.at,
                description: change.what.describe(),
                edits,
                presence,
            });
        }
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

    /// Diffs `version` against `succ` (the previous version), appending new
    /// states to the universe; updates `succ` and `present`.
    fn compile_version(
        &mut self,
        version: &dyn Model,
        succ: &mut Vec<Step>,
        present: &mut Vec<bool>,
        edits: &mut Vec<(StateId, ActionId, Step)>,
    ) {
        let a_count = self.actions.len();
        // Universe id of each of the version's states.
        let ids: Vec<StateId> = (0..version.state_count() as StateId)
            .map(|s| {
                let l = version.state_label(s);
                match self.by_label.get(l.as_ref()) {
                    Some(&u) => u,
                    None => {
                        let u = self.labels.len() as StateId;
                        self.by_label.insert(l.to_string(), u);
                        self.labels.push(l.into_owned());
                        present.push(false);
                        for _ in 0..a_count {
                            succ.push(Step { to: u, cost: 1.0 });
                        }
                        u
                    }
                }
            })
            .collect();
        let mut now_present = vec![false; self.labels.len()];
        for (s, &u) in ids.iter().enumerate() {
            now_present[u as usize] = true;
            for a in 0..a_count {
                let step = version.step(s as StateId, a);
                let new = Step {
                    to: ids[step.to as usize],
                    cost: step.cost,
                };
                let i = u as usize * a_count + a;
                if succ[i] != new {
                    succ[i] = new;
                    edits.push((u, a, new));
                }
            }
        }
        for (u, &p) in now_present.iter().enumerate() {
            if !p && present[u] {
                // Gone: no way in (every way in was rewritten above, since
                // no present state leads here now), and no way out.
                for a in 0..a_count {
                    let i = u * a_count + a;
                    let stay = Step {
                        to: u as StateId,
                        cost: 1.0,
                    };
                    if succ[i] != stay {
                        succ[i] = stay;
                        edits.push((u as StateId, a, stay));
                    }
                }
            }
        }
        *present = now_present;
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

/// `count` random changes spread evenly over `steps` steps: on grids
/// alternately a free cell blocked and a blocked cell next to a free one
/// freed (so that it opens a way), on arms an obstacle moved by up to a
/// tenth of the workspace, on graphs a transition sent to a random state.
fn random_schedule(current: &Current, cw: &ChangingWorld, count: usize, seed: u64, steps: u64) -> Schedule {
    let mut rng = SeededRng::seed_from_u64(seed);
    let at = |i: usize| steps.saturating_mul(i as u64 + 1) / (count as u64 + 1);
    let mut changes = Vec::with_capacity(count);
    match current {
        Current::Grid { world, blocked } => {
            let (w, h) = (world.width(), world.height());
            let mut blocked = blocked.clone();
            for i in 0..count {
                let free_cells: Vec<usize> = (0..w * h).filter(|&c| !blocked[c]).collect();
                let openings: Vec<usize> = (0..w * h)
                    .filter(|&c| {
                        blocked[c] && {
                            let (x, y) = (c % w, c / w);
                            [(0i64, 1i64), (1, 0), (0, -1), (-1, 0)].iter().any(|&(dx, dy)| {
                                let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                                nx >= 0
                                    && ny >= 0
                                    && (nx as usize) < w
                                    && (ny as usize) < h
                                    && !blocked[ny as usize * w + nx as usize]
                            })
                        }
                    })
                    .collect();
                let open = (i % 2 == 1 && !openings.is_empty()) || free_cells.len() < 2;
                let what = if open && !openings.is_empty() {
                    let c = openings[rng.random_range(0..openings.len())];
                    blocked[c] = false;
                    ChangeKind::Cells {
                        block: vec![],
                        free: vec![(c % w, c / w)],
                    }
                } else if free_cells.len() >= 2 {
                    let c = free_cells[rng.random_range(0..free_cells.len())];
                    blocked[c] = true;
                    ChangeKind::Cells {
                        block: vec![(c % w, c / w)],
                        free: vec![],
                    }
                } else {
                    continue;
                };
                changes.push(Change {
                    at: at(i),
                    line: 0,
                    what,
                });
            }
        }
        Current::Arm { scene } => {
            let n = scene.obstacles.len();
            let ws = scene.workspace;
            let (sx, sy) = ((ws.max.x - ws.min.x) / 10.0, (ws.max.y - ws.min.y) / 10.0);
            for i in 0..count {
                let what = if n == 0 {
                    let c = [
                        rng.random_range(ws.min.x..=ws.max.x),
                        rng.random_range(ws.min.y..=ws.max.y),
                    ];
                    ChangeKind::AddObstacle(Obstacle::Circle {
                        center: pt(c),
                        radius: sx.min(sy).max(f64::MIN_POSITIVE),
                    })
                } else {
                    ChangeKind::MoveObstacle {
                        obstacle: rng.random_range(0..n),
                        by: [rng.random_range(-sx..=sx), rng.random_range(-sy..=sy)],
                    }
                };
                changes.push(Change {
                    at: at(i),
                    line: 0,
                    what,
                });
            }
        }
        Current::Graph => {
            let n = cw.labels.len();
            let a_count = cw.actions.len();
            for i in 0..count {
                let s = rng.random_range(0..n);
                let a = rng.random_range(0..a_count);
                let t = rng.random_range(0..n);
                changes.push(Change {
                    at: at(i),
                    line: 0,
                    what: ChangeKind::Edge {
                        from: cw.labels[s].clone(),
                        action: cw.actions[a].clone(),
                        to: Some(cw.labels[t].clone()),
                        cost: None,
                    },
                });
            }
        }
    }
    Schedule { changes }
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
