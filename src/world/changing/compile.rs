//! Compiling a change: the transitions of the world's next version that
//! differ from the previous one, and the states that appear or vanish.

use super::schedule::{Change, ChangeKind};
use super::{ChangingWorld, Compiled, Current, translate};
use crate::error::{Error, Result};
use crate::world::grid::GridWorld;
use crate::world::{ActionId, ArmWorld, Model, StateId, Step};

impl ChangingWorld {
    /// Compiles one change against the version that `current`, `succ` and
    /// `present` describe (updating them to the next version): the
    /// transitions it rewrites and the states that appear or vanish.
    pub(super) fn compile_change(
        &mut self,
        current: &mut Current,
        change: &Change,
        succ: &mut Vec<Step>,
        present: &mut Vec<bool>,
        schedule_file: &str,
    ) -> Result<Compiled> {
        let a_count = self.actions.len();
        let name = self.name.clone();
        let bad = |message: String| Error::Parse {
            file: schedule_file.to_string(),
            line: change.line,
            message,
        };
        let before = present.clone();
        let mut edits = Vec::new();
        match (&mut *current, &change.what) {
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
                *g = GridWorld::new(&self.name, w, h, blocked, g.moves(), g.wraps())?;
                let version = g.clone();
                self.compile_version(&version, succ, present, &mut edits);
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
                let version = ArmWorld::new(scene.clone(), &self.name)?;
                self.compile_version(&version, succ, present, &mut edits);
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
                let s = *self
                    .by_label
                    .get(from)
                    .ok_or_else(|| bad(format!("unknown state '{from}'")))?;
                let a = self
                    .actions
                    .iter()
                    .position(|l| l == action)
                    .ok_or_else(|| bad(format!("unknown action '{action}'")))?;
                let i = s as usize * a_count + a;
                let mut step = succ[i];
                if let Some(to) = to {
                    step.to = *self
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
            .filter(|&(s, &p)| before.get(s).is_none_or(|&q| q != p))
            .map(|(s, &p)| (s as StateId, p))
            .collect::<Vec<_>>();
        Ok(Compiled {
            at: change.at,
            description: change.what.describe(),
            edits,
            presence,
        })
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
}
