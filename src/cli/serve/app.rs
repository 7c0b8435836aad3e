//! What `asad serve` serves: the world, a table (given, or being learned in
//! the background) and the answers of the HTTP API, as JSON values. The
//! HTTP side (mod.rs) only routes requests here and writes the answers.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, RwLock, RwLockReadGuard};
use std::time::{Duration, Instant};

use super::world_json::world_json;
use asad::learn::{self, Learner};
use asad::rng::SeededRng;
use asad::table::Table;
use asad::world::changing::ChangingWorld;
use asad::world::{Layout, StateId};
use asad::{Distance, Model, exploit};
use rand::SeedableRng;
use serde_json::{Value, json};

/// An answer that is not 200: the status and the message of the JSON error.
#[derive(Debug)]
pub struct Refusal {
    pub status: u16,
    pub message: String,
}

pub type Answer = std::result::Result<Value, Refusal>;

pub fn bad(message: impl Into<String>) -> Refusal {
    Refusal {
        status: 400,
        message: message.into(),
    }
}

/// The most (from, goal) queries one batch request may hold.
pub const MAX_BATCH: usize = 10_000;
/// Points kept on the learning curve (older ones are thinned).
const CURVE_POINTS: usize = 200;

/// Where the table comes from.
pub enum Source<D: Distance> {
    /// A table file, fixed.
    Fixed(Table<D>),
    /// Learned in the background; the learning thread holds the lock only
    /// for one short segment of the walk at a time.
    Learning(Box<Mutex<Learner<D>>>),
}

/// The learning progress, as `/api/status` and the event stream report it.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct Status {
    pub mode: &'static str,
    /// What the background work is doing: `truth` (computing the exact
    /// distances), `learning`, `done`, `stopped` or `failed: …`.
    pub phase: String,
    pub steps: u64,
    pub states_known: usize,
    pub pairs_known: u64,
    pub pairs_exact: u64,
    /// Pairs (s, g) with g reachable from s, by the exact solution; `None`
    /// until it is computed or when it does not fit.
    pub pairs_reachable: Option<u64>,
    pub fraction_known: Option<f64>,
    pub fraction_exact: Option<f64>,
    pub done: bool,
    /// `[steps, fraction known]`, at most 200 points.
    pub curve: Vec<[f64; 2]>,
    /// Increases on every change; the event stream sends a change once.
    pub version: u64,
    /// Changes made to the world and what the learner noticed (a world
    /// that can change only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub live: Option<super::live::LiveStatus>,
}

impl Status {
    /// A point `[steps, fraction known]` on the curve, which keeps at most
    /// [`CURVE_POINTS`].
    pub fn push_curve(&mut self, steps: u64) {
        self.curve
            .push([steps as f64, self.fraction_known.unwrap_or(0.0)]);
        if self.curve.len() > CURVE_POINTS {
            // Keep the first and every second point after it.
            let mut k = 0;
            self.curve.retain(|_| {
                k += 1;
                k % 2 == 1
            });
        }
    }
}

pub struct App<D: Distance> {
    pub world: Worlds,
    pub name: String,
    pub source: Source<D>,
    pub status: RwLock<Status>,
    pub stop: Arc<AtomicBool>,
    /// What `/api/world` answers; rebuilt after every change of the world.
    pub world_json: RwLock<Arc<Value>>,
    /// A world the user may change (learning mode on a grid, map, arm
    /// scene or graph).
    pub live: Option<super::live::Live>,
    /// `--seed`: of the start state and the explorer of a learning walk.
    pub seed: u64,
}

/// The world served: fixed, or one that requests change.
pub enum Worlds {
    Fixed(Box<dyn Model + Send + Sync>),
    Changing(Box<RwLock<ChangingWorld>>),
}

/// The world as it is now (a read lock while it can change).
pub enum WorldRef<'a> {
    Fixed(&'a (dyn Model + Send + Sync)),
    Changing(RwLockReadGuard<'a, ChangingWorld>),
}

impl<'a> std::ops::Deref for WorldRef<'a> {
    type Target = dyn Model + 'a;
    fn deref(&self) -> &(dyn Model + 'a) {
        match self {
            WorldRef::Fixed(w) => *w,
            WorldRef::Changing(g) => &**g,
        }
    }
}

impl WorldRef<'_> {
    /// The world, if it is one that changes.
    pub fn changing(&self) -> Option<&ChangingWorld> {
        match self {
            WorldRef::Fixed(_) => None,
            WorldRef::Changing(g) => Some(g),
        }
    }
}

impl Worlds {
    pub fn read(&self) -> WorldRef<'_> {
        match self {
            Worlds::Fixed(w) => WorldRef::Fixed(&**w),
            Worlds::Changing(l) => WorldRef::Changing(l.read().unwrap_or_else(|e| e.into_inner())),
        }
    }
}

impl<D: Distance> App<D>
where
    Table<D>: Sync,
{
    pub fn new(
        world: Worlds,
        name: String,
        source: Source<D>,
        live: Option<super::live::Live>,
        seed: u64,
    ) -> Self {
        let mode = match source {
            Source::Fixed(_) => "table",
            Source::Learning(_) => "learning",
        };
        let mut json = world_json(&*world.read(), &name, mode, seed);
        if live.is_some() {
            json["changeable"] = json!(true);
        }
        App {
            world,
            name,
            source,
            status: RwLock::new(Status {
                mode,
                phase: "truth".into(),
                live: live.as_ref().map(|_| super::live::LiveStatus::default()),
                ..Status::default()
            }),
            stop: Arc::new(AtomicBool::new(false)),
            world_json: RwLock::new(Arc::new(json)),
            live,
            seed,
        }
    }

    /// Runs `f` on the table as it is now.
    pub fn with_table<T>(&self, f: impl FnOnce(&Table<D>) -> T) -> T {
        match &self.source {
            Source::Fixed(t) => f(t),
            Source::Learning(m) => f(m.lock().unwrap_or_else(|e| e.into_inner()).table()),
        }
    }

    pub fn world(&self) -> Arc<Value> {
        Arc::clone(&self.world_json.read().unwrap_or_else(|e| e.into_inner()))
    }

    pub fn status(&self) -> Status {
        self.status.read().unwrap_or_else(|e| e.into_inner()).clone()
    }

    pub fn update(&self, f: impl FnOnce(&mut Status)) {
        let mut s = self.status.write().unwrap_or_else(|e| e.into_inner());
        f(&mut s);
        s.version += 1;
    }

    /// The state a request names: a label (a JSON string, or a query
    /// parameter) or an id (a JSON integer), present in `world`: the world
    /// as it is now, read once ([`Worlds::read`]) for the check and the
    /// answer, so that no change can land between them (a state checked
    /// present, then blocked, would get an answer that moves onto itself).
    pub fn state(
        &self,
        world: &WorldRef<'_>,
        what: &str,
        v: Option<&Value>,
    ) -> std::result::Result<StateId, Refusal> {
        let id = self.state_id(world, what, v)?;
        // A state a change removed keeps its id and label, and every action
        // there loops in place: answering for it would send a robot round
        // in a circle, so it is refused, naming the change.
        if world.changing().is_some_and(|c| !c.is_present(id)) {
            return Err(Refusal {
                status: 409,
                message: format!(
                    "state '{}' for '{what}' is not present in world '{}' now: a change blocked it",
                    clip(&world.state_label(id)),
                    self.name
                ),
            });
        }
        Ok(id)
    }

    /// The id a label or id names, present or not.
    fn state_id(
        &self,
        world: &WorldRef<'_>,
        what: &str,
        v: Option<&Value>,
    ) -> std::result::Result<StateId, Refusal> {
        let n = world.state_count();
        match v {
            None | Some(Value::Null) => Err(bad(format!("missing '{what}': a state label or id"))),
            Some(Value::String(label)) => world.state_by_label(label).ok_or_else(|| {
                bad(format!(
                    "unknown state '{}' for '{what}' in world '{}'",
                    clip(label),
                    self.name
                ))
            }),
            Some(Value::Number(x)) => match x.as_u64() {
                Some(id) if id < n as u64 => Ok(id as StateId),
                _ => Err(bad(format!(
                    "state id {x} for '{what}' is not in world '{}' (ids 0 to {})",
                    self.name,
                    n.saturating_sub(1)
                ))),
            },
            Some(_) => Err(bad(format!(
                "'{what}' must be a state label (string) or id (integer)"
            ))),
        }
    }

    /// One look-up: the best action from `from` toward `goal` and where it
    /// leads, in `w`, the world the states were checked in.
    pub fn next(&self, w: &WorldRef<'_>, from: StateId, goal: StateId) -> Value {
        let w = &**w;
        let (action, learned) = self.with_table(|t| {
            let action = exploit::next_action(t, from, goal).ok().flatten();
            let learned = t
                .distance(from, goal)
                .map(|d| d.to_f64())
                .filter(|d| d.is_finite());
            (action, learned)
        });
        let mut v = json!({
            "from": w.state_label(from),
            "from_id": from,
            "goal": w.state_label(goal),
            "goal_id": goal,
            "at_goal": from == goal,
            "learned_distance": learned,
        });
        if from == goal {
            v["action"] = Value::Null;
            return v;
        }
        match action {
            Some(a) => {
                let step = w.step(from, a);
                v["action"] = json!(w.action_label(a));
                v["action_id"] = json!(a);
                v["to"] = json!(w.state_label(step.to));
                v["to_id"] = json!(step.to);
                v["cost"] = json!(step.cost);
            }
            None => {
                v["action"] = Value::Null;
                v["reason"] = json!(if learned.is_none() {
                    "the table knows no path to the goal from here (yet)"
                } else {
                    "the table has no action stored for this pair"
                });
            }
        }
        v
    }

    /// The learned walk from `from` to `goal`, the learned and the true
    /// distance.
    pub fn route(&self, w: &WorldRef<'_>, from: StateId, goal: StateId) -> Value {
        let w = &**w;
        let truth = asad::baseline::shortest_path(w, from, goal);
        let (learned, walk) = self.with_table(|t| {
            (
                t.distance(from, goal)
                    .map(|d| d.to_f64())
                    .filter(|d| d.is_finite()),
                exploit::walk(w, t, from, goal),
            )
        });
        let labels = |states: &[StateId]| states.iter().map(|&s| w.state_label(s)).collect::<Vec<_>>();
        let mut v = json!({
            "from": w.state_label(from),
            "goal": w.state_label(goal),
            "learned_distance": learned,
            "true_distance": truth.as_ref().map(|p| p.cost),
            "true_steps": truth.as_ref().map(|p| p.actions.len()),
        });
        match walk {
            Ok(p) => {
                v["path"] = json!(labels(&p.states));
                v["steps"] = json!(p.actions.len());
                v["cost"] = json!(p.cost);
            }
            Err(e) => {
                v["path"] = Value::Null;
                v["reason"] = json!(format!("{e:#}"));
            }
        }
        v
    }

    /// Learned distances from `from` to every state, in state-id order
    /// (`null`: not known, or not present now).
    pub fn distances(&self, w: &WorldRef<'_>, from: StateId) -> Value {
        let n = w.state_count();
        let changing = w.changing();
        // A state a change removed is no goal any more, whatever distance
        // the table still holds for it.
        let present = |g: StateId| changing.is_none_or(|c| c.is_present(g));
        let d: Vec<Option<f64>> = self.with_table(|t| {
            (0..n as StateId)
                .map(|g| {
                    t.distance(from, g)
                        .map(|d| d.to_f64())
                        .filter(|d| d.is_finite() && present(g))
                })
                .collect()
        });
        let max = d.iter().flatten().copied().fold(0.0, f64::max);
        json!({"from": w.state_label(from), "max": max, "distances": d})
    }

    /// For an arm: the configuration whose tip is nearest workspace point
    /// `(x, y)` among those the table can reach from `from` (and `from`
    /// itself).
    pub fn pick(&self, w: &WorldRef<'_>, x: f64, y: f64, from: StateId) -> Answer {
        let layout = w.layout();
        let changing = w.changing();
        // A changing world's ids are not the initial arm's: its states are
        // placed by their labels (i,j), and only present ones count.
        let (a, by_label) = match (&layout, self.live.as_ref().map(|l| &l.geometry)) {
            (Layout::Arm(a), _) => (*a, false),
            (_, Some(super::world_json::Geometry::Arm(a))) => (a, true),
            _ => {
                return Err(bad(format!(
                    "world '{}' is not an arm: pick a cell's state instead",
                    self.name
                )));
            }
        };
        if !(x.is_finite() && y.is_finite()) {
            return Err(bad("x and y must be finite numbers"));
        }
        let n = w.state_count();
        let config = |s: StateId| {
            if by_label {
                super::world_json::parse_pair(&w.state_label(s))
            } else {
                Some(a.config_of(s))
            }
        };
        let present = |s: StateId| changing.is_none_or(|c| c.is_present(s));
        let best = self.with_table(|t| {
            (0..n as StateId)
                .filter(|&s| {
                    s == from || (present(s) && t.distance(from, s).is_some_and(|d| d.to_f64().is_finite()))
                })
                .filter_map(|s| {
                    let (i, j) = config(s)?;
                    let tip = a.forward(i, j)[2];
                    Some((((tip.x - x).powi(2) + (tip.y - y).powi(2)).sqrt(), s, tip))
                })
                .min_by(|p, q| p.0.total_cmp(&q.0).then(p.1.cmp(&q.1)))
        });
        let Some((d, s, tip)) = best else {
            return Err(bad("no configuration to pick from here"));
        };
        Ok(json!({
            "state": w.state_label(s),
            "state_id": s,
            "tip": [tip.x, tip.y],
            "distance_to_point": d,
        }))
    }

    /// The background work: the exact solution (for the fraction of pairs
    /// known and exact), then, when learning, the walk until the table is
    /// exact or the server stops. `steps_per_second` (0: no limit) keeps
    /// the learning slow enough to watch.
    pub fn background(&self, limit: u128, steps_per_second: u64) {
        let fixed = match &self.world {
            Worlds::Fixed(w) => w,
            Worlds::Changing(w) => return self.background_live(w, limit, steps_per_second),
        };
        let w: &dyn Model = &**fixed;
        let truth = match asad::baseline::all_pairs_bfs::<D, _>(w, limit) {
            Ok(t) => Some(t),
            Err(e) => {
                self.update(|s| s.phase = format!("no exact solution: {e:#}"));
                None
            }
        };
        // The pairs to know: from every state the walk can reach (or, for a
        // table, every state it has) to every goal reachable from there,
        // as `asad eval` counts them. Another component is not the
        // learner's to know.
        let pairs_from = |sources: &mut dyn Iterator<Item = StateId>| -> Option<u64> {
            let t = truth.as_ref()?;
            Some(
                sources
                    .filter_map(|s| t.row_of(s))
                    .map(|r| (0..t.len()).filter(|&g| t.get(r, g).to_f64().is_finite()).count() as u64)
                    .sum(),
            )
        };
        // One generator, as `asad learn --seed` has: the start, then the walk.
        let mut rng = SeededRng::seed_from_u64(self.seed);
        let reachable = match &self.source {
            Source::Fixed(t) => pairs_from(&mut t.states().iter().copied()),
            Source::Learning(m) => {
                let mut l = m.lock().unwrap_or_else(|e| e.into_inner());
                let start = begin_walk(w, &mut l, &mut rng);
                let seen = reachable_from(w, start);
                pairs_from(&mut (0..w.state_count() as StateId).filter(|&s| seen[s as usize]))
            }
        };
        self.update(|s| s.pairs_reachable = reachable);
        let measure = |table: &Table<D>, steps: u64| {
            let (known, exact) = compare(table, truth.as_ref());
            self.update(|s| {
                s.steps = steps;
                s.states_known = table.len();
                s.pairs_known = known;
                s.pairs_exact = exact;
                s.fraction_known = reachable.map(|r| if r == 0 { 1.0 } else { known as f64 / r as f64 });
                s.fraction_exact = reachable.map(|r| if r == 0 { 1.0 } else { exact as f64 / r as f64 });
                s.push_curve(steps);
            });
            reachable.is_some_and(|r| exact == r)
        };
        let learner = match &self.source {
            Source::Fixed(t) => {
                measure(t, 0);
                self.update(|s| {
                    s.phase = "done".into();
                    s.done = true;
                });
                return;
            }
            Source::Learning(m) => m,
        };
        self.update(|s| s.phase = "learning".into());
        let mut explorer = asad::train::DEFAULT_EXPLORER.build::<D>();
        // Short segments when the learning is slowed down, so that the
        // page sees the table fill in.
        let segment = match steps_per_second {
            0 => learn::TICK,
            n => (n / 20).clamp(16, learn::TICK),
        };
        measure(learner.lock().unwrap_or_else(|e| e.into_inner()).table(), 0);
        let started = Instant::now();
        let mut last_measure = Instant::now() - Duration::from_secs(1);
        loop {
            if self.stop.load(Ordering::SeqCst) {
                self.update(|s| s.phase = "stopped".into());
                return;
            }
            let steps = {
                let mut l = learner.lock().unwrap_or_else(|e| e.into_inner());
                if let Err(e) = learn::run(w, &mut l, &mut *explorer, &mut rng, segment, |_| {}) {
                    self.update(|s| s.phase = format!("failed: {e:#}"));
                    return;
                }
                let steps = l.steps();
                if last_measure.elapsed() >= Duration::from_millis(200) {
                    last_measure = Instant::now();
                    if measure(l.table(), steps) {
                        self.update(|s| {
                            s.phase = "done".into();
                            s.done = true;
                        });
                        return;
                    }
                }
                steps
            };
            if steps_per_second > 0 {
                let due = Duration::from_secs_f64(steps as f64 / steps_per_second as f64);
                if let Some(wait) = due.checked_sub(started.elapsed()) {
                    std::thread::sleep(wait.min(Duration::from_millis(250)));
                }
            }
        }
    }
}

/// Begins a learning walk as `asad learn` begins it: its start state is
/// the first draw of `rng` (seeded with `--seed`), which then goes on to
/// make the explorer's choices, so that a world served with `--seed S`
/// walks as `asad learn --seed S` does. Returns the start.
pub fn begin_walk<D: Distance>(w: &dyn Model, learner: &mut Learner<D>, rng: &mut SeededRng) -> StateId {
    let start = w.start_state(rng);
    learner.begin_episode(start);
    start
}

/// Which states a walk from `start` can reach.
fn reachable_from(w: &dyn Model, start: StateId) -> Vec<bool> {
    let mut seen = vec![false; w.state_count()];
    let mut stack = vec![start];
    seen[start as usize] = true;
    while let Some(s) = stack.pop() {
        for a in 0..w.action_count() {
            let to = w.step(s, a as _).to;
            if !std::mem::replace(&mut seen[to as usize], true) {
                stack.push(to);
            }
        }
    }
    seen
}

/// Pairs the table knows (a finite distance) and pairs where it equals the
/// truth.
fn compare<D: Distance>(table: &Table<D>, truth: Option<&Table<D>>) -> (u64, u64) {
    let rows = table.len();
    let (mut known, mut exact) = (0u64, 0u64);
    let map: Option<Vec<_>> = truth.map(|t| table.states().iter().map(|&s| t.row_of(s)).collect());
    for g in 0..rows {
        let (d, _) = table.goal_row(g as _);
        for (f, x) in d.iter().enumerate() {
            if !x.to_f64().is_finite() {
                continue;
            }
            known += 1;
            if let (Some(t), Some(map)) = (truth, &map)
                && let (Some(tf), Some(tg)) = (map[f], map[g])
                && t.get(tf, tg) == *x
            {
                exact += 1;
            }
        }
    }
    (known, exact)
}

/// A label cut to 64 characters for an error message.
fn clip(s: &str) -> String {
    if s.chars().count() <= 64 {
        s.to_string()
    } else {
        format!("{}…", s.chars().take(64).collect::<String>())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use asad::train::{Config, Outcome, Session};

    /// The background walk (its start, then segments of `learn::run` with
    /// the same generator and explorer) is the walk of `asad learn` with
    /// the same seed: the same table after the same steps. (The start was
    /// drawn from a generator of its own, and the walk began from a fresh
    /// one: another walk than `learn --seed`'s.)
    #[test]
    fn a_served_world_walks_as_asad_learn_does() {
        let loaded = asad::world::load("grid:8x8:0.2:3").unwrap();
        let w = &*loaded.world;
        for seed in [asad::train::DEFAULT_SEED, 5] {
            let config = Config::new(None, 1 << 30);
            let mut learner =
                Learner::<u16>::new(config.rule, w.action_count()).with_consolidation(config.consolidate);
            let mut rng = SeededRng::seed_from_u64(seed);
            let start = begin_walk(w, &mut learner, &mut rng);
            let mut explorer = asad::train::DEFAULT_EXPLORER.build::<u16>();
            for _ in 0..10 {
                learn::run(w, &mut learner, &mut *explorer, &mut rng, 50, |_| {}).unwrap();
            }
            let mut config = Config::new(None, 1 << 30);
            config.seed = seed;
            config.steps = 500;
            let Outcome::Finished(learned) = Session::<u16>::new(w, loaded.source.clone(), config)
                .unwrap()
                .run(|_| {})
                .unwrap()
            else {
                panic!("the run was not stopped")
            };
            assert_eq!(
                Some(start),
                learned.table.states().first().copied(),
                "seed {seed}"
            );
            assert!(learner.table() == &learned.table, "seed {seed}: another walk");
        }
    }
}
