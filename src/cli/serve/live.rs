//! A world the user changes while it is learned (`POST /api/change`): a
//! cell toggled, an obstacle dragged. The change goes through the library's
//! changing-world machinery ([`ChangingWorld::change_now`]); the learner
//! is never told, and notices it model-free: its walk is watched by a
//! [`Watcher`], which sees outcomes differ from the last time and raises
//! the entries that relied on them; after a change the walk explores with
//! the `recent` explorer (every action of every state in turn) until the
//! table is exact again for the world as it is now.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use asad::eval::same_distance;
use asad::learn::{Detections, ExplorerKind, Watcher};
use asad::rng::SeededRng;
use asad::table::Table;
use asad::train::changing::SETTLE_EVERY;
use asad::world::StateId;
use asad::world::changing::{ChangeKind, ChangingWorld};
use asad::{Distance, Error, Model, World};
use rand::SeedableRng;
use serde_json::{Value, json};

use super::app::{Answer, App, Refusal, Source, Worlds, bad};
use super::world_json::{Geometry, changing_json};

/// The most changes one server makes (requests beyond get 409).
pub const MAX_LIVE_CHANGES: usize = 10_000;

/// What a changeable world keeps beside the world itself.
pub struct Live {
    /// Bumped by every change; the learning thread compares it.
    pub generation: AtomicU64,
    pub geometry: Geometry,
}

impl Live {
    pub fn new(geometry: Geometry) -> Self {
        Live {
            generation: AtomicU64::new(0),
            geometry,
        }
    }
}

/// The part of `/api/status` about changes.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct LiveStatus {
    /// Changes made so far.
    pub changes: usize,
    /// The last change, described.
    pub last_change: Option<String>,
    /// The learning step after which it was made.
    pub last_change_at: Option<u64>,
    /// Every detection so far (outcome + cost + Lyapunov).
    pub detections_total: u64,
    /// What the watcher noticed and did.
    pub detections: Detections,
}

impl<D: Distance> App<D>
where
    Table<D>: Sync,
{
    /// POST /api/change: one change, `{"block": ["x,y"]}`, `{"free": […]}`,
    /// `{"move_obstacle": K, "by": [dx, dy]}`, `{"add_circle": …}`,
    /// `{"add_rectangle": …}`, `{"remove_obstacle": K}` or `{"edge": …}`.
    pub fn change(&self, body: &Value) -> Answer {
        let (Worlds::Changing(world), Some(live)) = (&self.world, &self.live) else {
            return Err(Refusal {
                status: 409,
                message: match self.source {
                    Source::Fixed(_) => {
                        "this server follows a table file, which cannot change: serve a world to change it"
                            .into()
                    }
                    Source::Learning(_) => format!(
                        "world '{}' cannot change: only grids, Moving AI maps, arm scenes and graph files can",
                        self.name
                    ),
                },
            });
        };
        // Checked here, not left to the parser: on an array or `null` it
        // names its own internal type, which says nothing to the client.
        if !body.is_object() {
            let given = match body {
                Value::Array(_) => "an array",
                Value::Null => "null",
                Value::String(_) => "a string",
                Value::Number(_) => "a number",
                Value::Bool(_) => "a boolean",
                Value::Object(_) => "an object",
            };
            let shape = match live.geometry {
                Geometry::Grid(_) => {
                    r#"with "block" and/or "free" lists of cells: {"block": ["x,y", …], "free": ["x,y", …]}"#
                }
                Geometry::Arm(_) => {
                    r#"with one change: {"move_obstacle": K, "by": [dx, dy]}, {"add_circle": {"center": [x, y], "radius": r}}, {"add_rectangle": {"x": [x0, x1], "y": [y0, y1]}} or {"remove_obstacle": K}"#
                }
                Geometry::Graph => {
                    r#"with one change: {"edge": {"from": S, "action": A, "to": T, "cost": C}}"#
                }
            };
            return Err(bad(format!(
                "the body must be a JSON object {shape}, not {given}"
            )));
        }
        let what = ChangeKind::from_json(body, "the request body").map_err(|e| match e {
            Error::Parse { message, .. } => bad(message),
            e => bad(format!("{e:#}")),
        })?;
        // An empty list is a change of nothing: it would count as a change
        // and send the learner exploring again for no reason.
        if let ChangeKind::Cells { block, free } = &what
            && block.is_empty()
            && free.is_empty()
        {
            return Err(bad(
                r#"the change blocks and frees no cell: there is nothing to change (give cells "x,y" in "block" or "free")"#,
            ));
        }
        let at = self.status().steps;
        let mut w = world.write().unwrap_or_else(|e| e.into_inner());
        if w.applied() >= MAX_LIVE_CHANGES {
            return Err(Refusal {
                status: 409,
                message: format!("the world has changed {MAX_LIVE_CHANGES} times, the most one server makes"),
            });
        }
        let i = w.change_now(at, what, "the request body").map_err(|e| match e {
            Error::Parse { message, .. } => bad(message),
            e => Refusal {
                status: 409,
                message: format!("{e:#}"),
            },
        })?;
        let json = changing_json(&w, &live.geometry, &self.name, "learning", self.seed);
        let (_, description) = w.change(i);
        let answer = json!({
            "change": i + 1,
            "what": description,
            "at": at,
            "transitions": w.change_edits(i),
            "states": w.state_count(),
        });
        let description = description.to_string();
        // Bumped while the world is still locked: no measure against the
        // old truth can follow the change unseen.
        live.generation.fetch_add(1, Ordering::SeqCst);
        drop(w);
        *self.world_json.write().unwrap_or_else(|e| e.into_inner()) = Arc::new(json);
        self.update(|s| {
            // Not exact any more until the learner has shown it is.
            s.done = false;
            s.phase = "learning".into();
            if let Some(l) = &mut s.live {
                l.changes = i + 1;
                l.last_change = Some(description);
                l.last_change_at = Some(at);
            }
        });
        Ok(answer)
    }

    /// The background work on a world that changes: the walk, watched;
    /// after every change the truth again (for the fractions), the agent
    /// moved if its state is gone, and exploration by `recent` until the
    /// table is exact. Waits while it is exact.
    pub fn background_live(
        &self,
        world: &std::sync::RwLock<ChangingWorld>,
        limit: u128,
        steps_per_second: u64,
    ) {
        let Source::Learning(learner) = &self.source else {
            return;
        };
        let live = self.live.as_ref().expect("a changeable world");
        let lock_world = || world.read().unwrap_or_else(|e| e.into_inner());
        let lock_learner = || learner.lock().unwrap_or_else(|e| e.into_inner());
        let actions = lock_world().action_count();
        let mut watcher = Watcher::new(actions);
        let mut explorer = asad::train::DEFAULT_EXPLORER.build::<D>();
        let mut rng = SeededRng::seed_from_u64(self.seed);
        super::app::begin_walk(&*lock_world(), &mut lock_learner(), &mut rng);
        let segment = match steps_per_second {
            0 => asad::learn::TICK,
            n => (n / 20).clamp(16, asad::learn::TICK),
        };
        let mut seen = u64::MAX;
        let mut truth: Option<Table<D>> = None;
        let mut sources: Vec<StateId> = Vec::new();
        let mut exact = false;
        let started = Instant::now();
        let mut last_measure = Instant::now() - Duration::from_secs(1);
        while !self.stop.load(Ordering::SeqCst) {
            let generation = live.generation.load(Ordering::SeqCst);
            if generation != seen {
                let w = lock_world();
                truth = match asad::baseline::all_pairs_bfs::<D, _>(&*w, limit) {
                    Ok(t) => Some(t),
                    Err(e) => {
                        self.update(|s| s.phase = format!("no exact solution: {e:#}"));
                        None
                    }
                };
                let mut l = lock_learner();
                let here = l.current_state().expect("the walk has begun");
                if !w.is_present(here) {
                    // Its state is gone: the agent is moved (an episode boundary).
                    l.begin_episode(w.start_state(&mut rng));
                }
                let here = l.current_state().expect("the walk has begun");
                sources = match &truth {
                    Some(t) => (0..w.state_count() as StateId)
                        .filter(|&x| w.is_present(x) && t.distance(here, x).is_some_and(|d| d.is_finite()))
                        .collect(),
                    None => Vec::new(),
                };
                if seen != u64::MAX {
                    explorer = ExplorerKind::Recent.build::<D>();
                }
                seen = generation;
                exact = false;
                last_measure = Instant::now() - Duration::from_secs(1);
                self.update(|s| {
                    s.phase = "learning".into();
                    s.done = false;
                });
            }
            if exact {
                std::thread::sleep(Duration::from_millis(50));
                continue;
            }
            let steps = {
                let w = lock_world();
                let mut l = lock_learner();
                let every = SETTLE_EVERY.max(w.state_count() as u64);
                for _ in 0..segment {
                    let state = l.current_state().expect("the walk has begun");
                    let action = explorer.choose(&*l, &mut rng);
                    if let Err(e) = watcher.observe(&mut l, action, w.step(state, action)) {
                        self.update(|s| s.phase = format!("failed: {e:#}"));
                        return;
                    }
                    if l.steps().is_multiple_of(every) {
                        watcher.settle(&mut l);
                    }
                }
                let steps = l.steps();
                if last_measure.elapsed() >= Duration::from_millis(200) {
                    last_measure = Instant::now();
                    // Measured before the refill, so that the page sees
                    // the raised entries as unknown.
                    let pending = watcher.pending() || live.generation.load(Ordering::SeqCst) != seen;
                    let all = self.measure_live(
                        &l,
                        truth.as_ref(),
                        &sources,
                        steps,
                        watcher.detections(),
                        !pending,
                    );
                    exact = all && !pending;
                    watcher.settle(&mut l);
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
        self.update(|s| s.phase = "stopped".into());
    }

    /// The table against the truth of the world as it is now, over the
    /// pairs from the present states the agent can reach; returns whether
    /// every one is exact.
    fn measure_live(
        &self,
        l: &asad::learn::Learner<D>,
        truth: Option<&Table<D>>,
        sources: &[StateId],
        steps: u64,
        detections: Detections,
        settled: bool,
    ) -> bool {
        let table = l.table();
        let (mut pairs, mut known, mut exact) = (0u64, 0u64, 0u64);
        if let Some(t) = truth {
            let rows: Vec<(usize, Option<usize>)> = sources
                .iter()
                .map(|&x| (t.row_of(x).expect("the truth has every state"), table.row_of(x)))
                .collect();
            for &(tg, lg) in &rows {
                let (truth_row, _) = t.goal_row(tg);
                let learned_row = lg.map(|g| table.goal_row(g).0);
                for &(tf, lf) in &rows {
                    let want = truth_row[tf];
                    if !want.is_finite() {
                        continue;
                    }
                    pairs += 1;
                    let got = match (learned_row, lf) {
                        (Some(row), Some(f)) => row[f],
                        _ => D::INFINITY,
                    };
                    if got.is_finite() {
                        known += 1;
                        exact += u64::from(got == want || same_distance(got.to_f64(), want.to_f64()));
                    }
                }
            }
        }
        let fraction = |k: u64| if pairs == 0 { 1.0 } else { k as f64 / pairs as f64 };
        let all = truth.is_some() && exact == pairs;
        let done = all && settled;
        self.update(|s| {
            s.steps = steps;
            s.states_known = table.len();
            s.pairs_known = known;
            s.pairs_exact = exact;
            s.pairs_reachable = truth.map(|_| pairs);
            s.fraction_known = truth.map(|_| fraction(known));
            s.fraction_exact = truth.map(|_| fraction(exact));
            s.push_curve(steps);
            if let Some(live) = &mut s.live {
                live.detections = detections;
                live.detections_total = detections.total();
            }
            if done {
                s.phase = "done".into();
                s.done = true;
            }
        });
        all
    }
}
