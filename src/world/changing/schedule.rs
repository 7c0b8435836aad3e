//! Change schedules: the TOML format and `random:K:SEED`, parsed with
//! errors that name the file and line.

use serde::Deserialize;
use toml::Spanned;

use super::pt;
use crate::error::{Error, Result};
use crate::input::line_of;
use crate::world::arm::{Obstacle, Rect};
use crate::world::grid::parse_pair;

/// Most changes a schedule may hold.
pub const MAX_CHANGES: usize = 100_000;

/// A change schedule: what happens to the world, and after which step.
#[derive(Clone, Debug, PartialEq)]
pub struct Schedule {
    /// The changes, in order of [`Change::at`].
    pub changes: Vec<Change>,
}

/// One change of a [`Schedule`].
#[derive(Clone, Debug, PartialEq)]
pub struct Change {
    /// The change is made once the run has taken this many steps.
    pub at: u64,
    /// Where the change was written (1-based line), for messages; 0 for a
    /// generated change.
    pub line: usize,
    /// What changes.
    pub what: ChangeKind,
}

/// What a [`Change`] does.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum ChangeKind {
    /// Grids and Moving AI maps: cells (`x,y`) to block and to free.
    Cells {
        /// Cells that become walls.
        block: Vec<(usize, usize)>,
        /// Cells that become free.
        free: Vec<(usize, usize)>,
    },
    /// Arm scenes: an obstacle is added.
    AddObstacle(Obstacle),
    /// Arm scenes: obstacle `obstacle` (from 0) moves by `by`.
    MoveObstacle {
        /// The obstacle, from 0.
        obstacle: usize,
        /// The translation, in workspace units.
        by: [f64; 2],
    },
    /// Arm scenes: obstacle `obstacle` (from 0) is removed.
    RemoveObstacle {
        /// The obstacle, from 0.
        obstacle: usize,
    },
    /// Graph files: a transition leads elsewhere or costs something else.
    Edge {
        /// The state it leaves, by label.
        from: String,
        /// The action, by label.
        action: String,
        /// The new target, by label (`None`: unchanged).
        to: Option<String>,
        /// The new cost (`None`: unchanged).
        cost: Option<f64>,
    },
}

impl ChangeKind {
    /// One change as a JSON object with the keys of a schedule's change
    /// but `at` (for example `{"block": ["3,4"]}` or `{"move_obstacle": 1,
    /// "by": [0.2, 0]}`), as `asad serve` takes it; `source` names it in
    /// errors.
    ///
    /// # Errors
    /// [`Error::Parse`] (line 1 of `source`) for unknown keys, wrong types
    /// and every check of [`Schedule::parse`].
    ///
    /// # Examples
    /// ```
    /// use asad::world::changing::ChangeKind;
    /// let v = serde_json::json!({"block": ["3,4"]});
    /// assert_eq!(ChangeKind::from_json(&v, "body").unwrap().describe(), "block 3,4");
    /// assert!(ChangeKind::from_json(&serde_json::json!({"at": 3}), "body").is_err());
    /// ```
    pub fn from_json(value: &serde_json::Value, source: &str) -> Result<Self> {
        let bad = |message: String| Error::Parse {
            file: source.to_string(),
            line: 1,
            message,
        };
        let def = WhatDef::deserialize(value).map_err(|e| bad(e.to_string()))?;
        kind_of(&def, &bad)
    }

    /// A short description for reports.
    pub fn describe(&self) -> String {
        let cells = |v: &[(usize, usize)]| {
            v.iter()
                .map(|(x, y)| format!("{x},{y}"))
                .collect::<Vec<_>>()
                .join(" ")
        };
        match self {
            ChangeKind::Cells { block, free } => match (block.is_empty(), free.is_empty()) {
                (false, true) => format!("block {}", cells(block)),
                (true, false) => format!("free {}", cells(free)),
                _ => format!("block {}; free {}", cells(block), cells(free)),
            },
            ChangeKind::AddObstacle(_) => "add an obstacle".to_string(),
            ChangeKind::MoveObstacle { obstacle, by } => {
                format!("move obstacle {} by [{}, {}]", obstacle + 1, by[0], by[1])
            }
            ChangeKind::RemoveObstacle { obstacle } => format!("remove obstacle {}", obstacle + 1),
            ChangeKind::Edge {
                from,
                action,
                to,
                cost,
            } => {
                let mut s = format!("edge {from} {action}");
                if let Some(to) = to {
                    s.push_str(&format!(" -> {to}"));
                }
                if let Some(c) = cost {
                    s.push_str(&format!(" cost {}", crate::world::graph::cost_text(*c)));
                }
                s
            }
        }
    }
}

/// How a run's changes are given: a schedule, or `random:K:SEED`.
#[derive(Clone, Debug, PartialEq)]
pub enum ScheduleSpec {
    /// A schedule (from a file).
    Given(Schedule),
    /// `K` random changes spread evenly over the run, drawn from `seed`.
    Random {
        /// How many.
        count: usize,
        /// Their seed.
        seed: u64,
    },
}

impl ScheduleSpec {
    /// `random:K:SEED`, or `None` if `spec` does not start with `random:`.
    ///
    /// # Errors
    /// [`Error::InvalidWorld`] for a malformed `random:` spec.
    pub fn parse_random(spec: &str) -> Option<Result<Self>> {
        let rest = spec.strip_prefix("random:")?;
        let bad = || Error::InvalidWorld {
            file: spec.to_string(),
            message: format!("expected random:K:SEED (K changes, at most {MAX_CHANGES}, from seed SEED)"),
        };
        let parsed = rest
            .split_once(':')
            .and_then(|(k, s)| Some((k.parse::<usize>().ok()?, s.parse::<u64>().ok()?)));
        Some(match parsed {
            Some((count, seed)) if count <= MAX_CHANGES => Ok(ScheduleSpec::Random { count, seed }),
            _ => Err(bad()),
        })
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ScheduleDef {
    #[serde(default)]
    change: Vec<Spanned<ChangeDef>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ChangeDef {
    at: u64,
    block: Option<Vec<String>>,
    free: Option<Vec<String>>,
    add_circle: Option<CircleDef>,
    add_rectangle: Option<RectDef>,
    move_obstacle: Option<u64>,
    by: Option<[f64; 2]>,
    remove_obstacle: Option<u64>,
    edge: Option<EdgeDef>,
}

/// A change without its step: what [`ChangeKind::from_json`] reads.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct WhatDef {
    block: Option<Vec<String>>,
    free: Option<Vec<String>>,
    add_circle: Option<CircleDef>,
    add_rectangle: Option<RectDef>,
    move_obstacle: Option<u64>,
    by: Option<[f64; 2]>,
    remove_obstacle: Option<u64>,
    edge: Option<EdgeDef>,
}

impl ChangeDef {
    fn what(&self) -> WhatDef {
        WhatDef {
            block: self.block.clone(),
            free: self.free.clone(),
            add_circle: self.add_circle.clone(),
            add_rectangle: self.add_rectangle.clone(),
            move_obstacle: self.move_obstacle,
            by: self.by,
            remove_obstacle: self.remove_obstacle,
            edge: self.edge.clone(),
        }
    }
}

#[derive(Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct CircleDef {
    center: [f64; 2],
    radius: f64,
}

#[derive(Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RectDef {
    x: [f64; 2],
    y: [f64; 2],
}

#[derive(Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct EdgeDef {
    from: String,
    action: String,
    to: Option<String>,
    cost: Option<f64>,
}

impl Schedule {
    /// Parses the TOML format of the [module docs](crate::world::changing). `file` names it in
    /// error messages.
    ///
    /// # Errors
    /// [`Error::Parse`] naming the line: TOML syntax, unknown keys, wrong
    /// types, a change that says no or two things, a cell that is not
    /// `x,y`, a non-positive cost or radius, changes out of order, more than
    /// [`MAX_CHANGES`].
    ///
    /// # Examples
    /// ```
    /// let s = asad::world::changing::Schedule::parse("[[change]]\nat = 5\nblock = [\"1,0\"]\n", "c.toml").unwrap();
    /// assert_eq!(s.changes[0].at, 5);
    /// let e = asad::world::changing::Schedule::parse("[[change]]\nat = 5\nblock = [\"1;0\"]\n", "c.toml").unwrap_err();
    /// assert!(e.to_string().starts_with("c.toml:1:"), "{e}");
    /// ```
    pub fn parse(text: &str, file: &str) -> Result<Self> {
        let perr = |line: usize, message: String| Error::Parse {
            file: file.to_string(),
            line,
            message,
        };
        let def: ScheduleDef = toml::from_str(text).map_err(|e| {
            perr(
                e.span().map_or(1, |s| line_of(text, s.start)),
                e.message().trim_end().to_string(),
            )
        })?;
        if def.change.len() > MAX_CHANGES {
            return Err(perr(
                1,
                format!("{} changes: at most {MAX_CHANGES}", def.change.len()),
            ));
        }
        let mut changes = Vec::with_capacity(def.change.len());
        let mut last_at = 0;
        for spanned in &def.change {
            let line = line_of(text, spanned.span().start);
            let c = spanned.get_ref();
            let bad = |m: String| perr(line, m);
            if c.at < last_at {
                return Err(bad(format!(
                    "change at step {} comes after one at step {last_at}: list changes in order of 'at'",
                    c.at
                )));
            }
            last_at = c.at;
            let what = kind_of(&c.what(), &bad)?;
            changes.push(Change { at: c.at, line, what });
        }
        Ok(Schedule { changes })
    }
}

/// The kind of change `c` describes; `bad` makes the error for a message.
fn kind_of(c: &WhatDef, bad: &dyn Fn(String) -> Error) -> Result<ChangeKind> {
    let kinds = [
        c.block.is_some() || c.free.is_some(),
        c.add_circle.is_some(),
        c.add_rectangle.is_some(),
        c.move_obstacle.is_some(),
        c.remove_obstacle.is_some(),
        c.edge.is_some(),
    ]
    .iter()
    .filter(|&&k| k)
    .count();
    if kinds != 1 {
        return Err(bad(format!(
            "a change makes exactly one of: block/free, add_circle, add_rectangle, move_obstacle (with by), remove_obstacle, edge; this one makes {kinds}"
        )));
    }
    if c.by.is_some() && c.move_obstacle.is_none() {
        return Err(bad("'by' belongs to move_obstacle".into()));
    }
    let obstacle_number = |k: u64| {
        usize::try_from(k)
            .ok()
            .filter(|&k| k >= 1)
            .map(|k| k - 1)
            .ok_or_else(|| bad(format!("obstacle {k}: obstacles are numbered from 1")))
    };
    let what = if c.block.is_some() || c.free.is_some() {
        let cells = |v: &Option<Vec<String>>| -> Result<Vec<(usize, usize)>> {
            v.iter()
                .flatten()
                .map(|s| parse_pair(s).ok_or_else(|| bad(format!("cell '{s}': expected \"x,y\""))))
                .collect()
        };
        ChangeKind::Cells {
            block: cells(&c.block)?,
            free: cells(&c.free)?,
        }
    } else if let Some(circle) = &c.add_circle {
        if !(circle.center.iter().all(|v| v.is_finite()) && circle.radius.is_finite() && circle.radius > 0.0)
        {
            return Err(bad(format!(
                "circle at {:?} of radius {}: expected a finite centre and a positive radius",
                circle.center, circle.radius
            )));
        }
        ChangeKind::AddObstacle(Obstacle::Circle {
            center: pt(circle.center),
            radius: circle.radius,
        })
    } else if let Some(r) = &c.add_rectangle {
        let (x, y) = (r.x, r.y);
        if !x.iter().chain(&y).all(|v| v.is_finite()) || x[0] > x[1] || y[0] > y[1] {
            return Err(bad(format!(
                "rectangle x = {x:?}, y = {y:?}: expected [min, max] with min <= max"
            )));
        }
        ChangeKind::AddObstacle(Obstacle::Rectangle(Rect {
            min: pt([x[0], y[0]]),
            max: pt([x[1], y[1]]),
        }))
    } else if let Some(k) = c.move_obstacle {
        let by =
            c.by.ok_or_else(|| bad("move_obstacle needs by = [dx, dy]".into()))?;
        if !by.iter().all(|v| v.is_finite()) {
            return Err(bad(format!("by = {by:?}: expected finite numbers")));
        }
        ChangeKind::MoveObstacle {
            obstacle: obstacle_number(k)?,
            by,
        }
    } else if let Some(k) = c.remove_obstacle {
        ChangeKind::RemoveObstacle {
            obstacle: obstacle_number(k)?,
        }
    } else {
        let e = c.edge.as_ref().expect("one kind");
        if e.to.is_none() && e.cost.is_none() {
            return Err(bad("edge changes nothing: give 'to', 'cost' or both".into()));
        }
        if let Some(cost) = e.cost
            && !(cost.is_finite() && cost > 0.0)
        {
            return Err(bad(format!("cost {cost}: expected a positive number")));
        }
        ChangeKind::Edge {
            from: e.from.clone(),
            action: e.action.clone(),
            to: e.to.clone(),
            cost: e.cost,
        }
    };
    Ok(what)
}
