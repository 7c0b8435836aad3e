//! Checkpoints: the complete state of a learning run, in a table file, so
//! that a run stopped at any tick continues exactly where it stopped.
//!
//! A checkpoint is a table file of format version 2 ([`crate::persist`]):
//! the learner's table as a normal, usable table (refreshed first for
//! [`Rule::Model`]), followed by a learner-state section holding everything
//! else the run depends on:
//!
//! - the learner: its per-state "time since last visit" counters and last
//!   actions, its Bellman bookkeeping (`dirty`, `row_changed`, `backed_up`),
//!   the per-(state, action) try counts and observed costs, the step
//!   counters, the current state, and for [`Rule::Model`] its stored
//!   transitions and its table as maintained between refreshes;
//! - the explorer's kind and internal state ([`Explorer::state_words`]);
//! - the random generator's state (both 128-bit words of the PCG);
//! - a plan: any JSON value the caller wants back on resume (the CLI keeps
//!   its stopping rules, output paths and learning curve there).
//!
//! # Bit-identical resumption
//!
//! [`run_ticked`] calls back at every step count that is a multiple of
//! [`TICK`] *without touching the learner* (unlike [`crate::learn::run_while`],
//! it does not refresh a model learner when it stops), so a checkpoint taken
//! at a tick captures exactly the state the uninterrupted run goes on from.
//! Loading it and running the remaining steps gives a table bit for bit equal
//! to the table of the run that was never stopped.
//!
//! # Section layout
//!
//! All integers little-endian; `n` rows, `A` actions, `B` bytes per distance.
//!
//! | bytes | content |
//! |---|---|
//! | 4 | length `J` of the JSON part, `u32` |
//! | `J` | scalars, explorer, random generator and plan, as JSON |
//! | `n·B` | time since each row's last visit |
//! | `n` | last action in each row (255 = none) |
//! | `n` | `dirty` flag of each row |
//! | `n` | whether each row is marked terminal (`Learner::mark_terminal`), 0 or 1 |
//! | `8n` | `row_changed` step of each row, `u64` |
//! | `8nA` | `backed_up` step of each (row, action), `u64` |
//! | `4nA` | times each (row, action) was tried, `u32` |
//! | `nA·B` | cost each (row, action) took (unknown if untried) |
//! | `nA·(4+B)` | [`Rule::Model`] only: observed successor row (`u32`, `u32::MAX` = none) and cost |
//! | `n·n·(B+1)` | [`Rule::Model`] only: the unrefreshed table, goal-major distances then actions |
//!
//! # Examples
//! ```
//! use asad::learn::{ExplorerKind, Learner, Rule};
//! use asad::train::checkpoint;
//! use asad::{world, SeededRng};
//! use rand::SeedableRng;
//!
//! let w = world::load("paper-graph").unwrap();
//! let mut learner = Learner::<u16>::new(Rule::Bellman, w.world.action_count());
//! let mut explorer = ExplorerKind::Random.build();
//! let mut rng = SeededRng::seed_from_u64(1);
//! asad::learn::run_ticked(&*w.world, &mut learner, &mut *explorer, &mut rng, 5_000, |_| true).unwrap();
//!
//! let dir = tempfile::tempdir().unwrap();
//! let path = dir.path().join("run.ckpt");
//! let run = checkpoint::Run { learner: &learner, explorer_kind: ExplorerKind::Random, explorer: &*explorer, rng: &rng };
//! checkpoint::save(&path, &*w.world, w.source.clone(), run, 1, &serde_json::Value::Null).unwrap();
//!
//! let (resumed, _world) = checkpoint::load(&path, u128::MAX).unwrap();
//! let checkpoint::AnyCheckpoint::U16(c) = resumed else { panic!("a u16 table") };
//! assert_eq!(c.learner.steps(), 5_000);
//! assert_eq!(c.learner.table(), learner.table());
//! ```

use std::path::Path;

use crate::baseline::bfs::NO_EDGE;
use crate::distance::{Distance, DistanceKind};
use crate::error::{Error, Result};
use crate::learn::{Counts, Derived, Explorer, ExplorerKind, Learner, PairMemory, RowMemory, Rule};
#[cfg(doc)]
use crate::learn::{TICK, run_ticked};
use crate::persist::{self, BadEntry, Method, TableFile, TableMeta};
use crate::rng::SeededRng;
use crate::table::{AnyTable, NO_ACTION, Table};
use crate::world::{Model, World, WorldSource};

/// Identifies the JSON part of the learner-state section.
const SCHEMA: &str = "asad.learner-state.v1";

/// The parts of a run that a checkpoint saves.
pub struct Run<'a, D: Distance> {
    /// The learner.
    pub learner: &'a Learner<D>,
    /// Which built-in explorer `explorer` is (only those can be restored).
    pub explorer_kind: ExplorerKind,
    /// The explorer, for its internal state.
    pub explorer: &'a dyn Explorer<D>,
    /// The random generator.
    pub rng: &'a SeededRng,
}

/// A run restored from a checkpoint.
pub struct Checkpoint<D: Distance> {
    /// The table file's metadata (world, rule, explorer, seed, steps...).
    pub meta: TableMeta,
    /// The learner, as it was.
    pub learner: Learner<D>,
    /// The explorer's kind.
    pub explorer_kind: ExplorerKind,
    /// The explorer, with its internal state restored.
    pub explorer: Box<dyn Explorer<D> + Send + Sync>,
    /// The random generator, as it was.
    pub rng: SeededRng,
    /// The plan the checkpoint was saved with.
    pub plan: serde_json::Value,
}

crate::by_distance_enum! {
    /// A [`Checkpoint`] of the distance type stored in the file.
    #[non_exhaustive]
    pub enum AnyCheckpoint = Checkpoint;
}

impl AnyCheckpoint {
    /// The checkpoint's table-file metadata.
    pub fn meta(&self) -> &TableMeta {
        crate::with_any!(AnyCheckpoint, self, c => &c.meta)
    }
}

/// The JSON part of the learner-state section.
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct StateHeader {
    schema: String,
    distance: DistanceKind,
    rule: Rule,
    rows: usize,
    actions: usize,
    steps: u64,
    last_improvement: u64,
    pairs_tried: u64,
    all_unit_costs: bool,
    consolidate: bool,
    current: Option<usize>,
    explorer: ExplorerKind,
    explorer_state: Vec<u64>,
    rng: SeededRng,
    plan: serde_json::Value,
}

/// The learner-state section for `run` (layout in the [module docs](self)).
///
/// # Errors
/// [`Error::Encode`] if the plan cannot be written as JSON.
pub fn encode_state<D: Distance>(run: &Run<'_, D>, plan: &serde_json::Value) -> Result<Vec<u8>> {
    let l = run.learner;
    let header = StateHeader {
        schema: SCHEMA.to_string(),
        distance: kind_of::<D>(),
        rule: l.rule,
        rows: l.table.len(),
        actions: l.table.action_count(),
        steps: l.counts.steps,
        last_improvement: l.counts.last_improvement,
        pairs_tried: l.counts.pairs_tried,
        all_unit_costs: l.counts.all_unit_costs,
        consolidate: l.consolidate_when_all_tried,
        current: l.current,
        explorer: run.explorer_kind,
        explorer_state: run.explorer.state_words(),
        rng: run.rng.clone(),
        plan: plan.clone(),
    };
    let json = serde_json::to_vec(&header).map_err(|e| Error::Encode {
        what: "the learner state",
        message: format!("as JSON: {e}"),
    })?;
    let json_len = u32::try_from(json.len()).map_err(|_| Error::HeaderTooLarge {
        what: "learner-state JSON",
        bytes: json.len(),
    })?;
    let (n, a) = (l.table.len(), l.table.action_count());
    let mut out = Vec::with_capacity(4 + json.len() + arrays_len::<D>(n, a, l.rule).unwrap_or(0));
    out.extend_from_slice(&json_len.to_le_bytes());
    out.extend_from_slice(&json);
    l.rows.write_le(&mut out);
    l.pairs.write_le(&mut out);
    if l.rule == Rule::Model {
        for &(to, d) in &l.observed {
            out.extend_from_slice(&to.to_le_bytes());
            d.write_le(&mut out);
        }
        for g in 0..n {
            D::write_le_all(l.table.goal_row(g).0, &mut out);
        }
        for g in 0..n {
            out.extend_from_slice(l.table.goal_row(g).1);
        }
    }
    Ok(out)
}

/// Bytes of the section's arrays for `n` rows and `a` actions.
fn arrays_len<D: Distance>(n: usize, a: usize, rule: Rule) -> Option<usize> {
    let b = D::BYTES;
    let na = n.checked_mul(a)?;
    let mut total = RowMemory::<D>::encoded_len(n)?.checked_add(PairMemory::<D>::encoded_len(na)?)?;
    if rule == Rule::Model {
        total = total.checked_add(na.checked_mul(4 + b)?)?;
        total = total.checked_add(n.checked_mul(n)?.checked_mul(b + 1)?)?;
    }
    Some(total)
}

fn kind_of<D: Distance>() -> DistanceKind {
    DistanceKind::from_name(D::NAME).expect("every Distance type has a DistanceKind")
}

/// Writes a checkpoint of `run` to `path`, atomically (a crash leaves the
/// previous file intact). `source` is how to load `world` again, `seed` the
/// run's seed, and `plan` any JSON the caller wants back from [`load`].
/// Returns the file's size in bytes.
///
/// # Errors
/// [`Error::Io`] naming the path; [`Error::NoWalk`] when the learner has
/// not begun a walk.
pub fn save<D: Distance, W: World + ?Sized>(
    path: &Path,
    world: &W,
    source: WorldSource,
    run: Run<'_, D>,
    seed: u64,
    plan: &serde_json::Value,
) -> Result<u64>
where
    Table<D>: Into<AnyTable>,
{
    let learner = run.learner;
    if learner.table.is_empty() {
        return Err(Error::NoWalk {
            call: "checkpoint::save",
        });
    }
    // A model learner's table is refreshed first, on a copy (the learner
    // itself is left as it is); any other learner's is saved as it is.
    let refreshed = (learner.rule == Rule::Model).then(|| {
        let mut copy = learner.clone();
        copy.refresh();
        copy.table
    });
    let table = refreshed.as_ref().unwrap_or(&learner.table);
    let mut meta = TableMeta::of_table(world, source, Method::Learn, table);
    meta.rule = Some(learner.rule);
    meta.explorer = Some(run.explorer_kind);
    meta.seed = Some(seed);
    meta.steps = Some(learner.steps());
    meta.start = Some(world.state_label(learner.table.state(0)).into_owned());
    let state = encode_state(&run, plan)?;
    persist::save_table(path, &meta, table, Some(&state))
}

/// Reads a checkpoint, rebuilds its world from the source stored in it, and
/// checks everything: the file as [`persist::load_with_world`] does, then
/// every field of the learner state against the table (lengths, rows,
/// actions, step counters, costs), so that a restored run cannot index out
/// of bounds or reach a state the learner could not have been in.
///
/// # Errors
/// As [`persist::load_with_world`]; [`Error::CorruptTable`] for a plain
/// table (not a checkpoint) or a learner state that does not check out.
pub fn load(path: &Path, limit: u128) -> Result<(AnyCheckpoint, Box<dyn Model + Send + Sync>)> {
    let (file, state, world) = persist::load_all(path, limit)?;
    let Some(state) = state else {
        return Err(Error::CorruptTable {
            path: path.to_path_buf(),
            message: format!(
                "it is a plain table (format version {}), not a checkpoint: only a file written by `asad learn --checkpoint` (or an interrupted learn) can be resumed",
                persist::FORMAT_VERSION
            ),
        });
    };
    let TableFile { meta, table } = file;
    let any = match table {
        AnyTable::U16(t) => restore(meta, t, &state, path)?.into(),
        AnyTable::U32(t) => restore(meta, t, &state, path)?.into(),
        AnyTable::F64(t) => restore(meta, t, &state, path)?.into(),
        AnyTable::Octile(t) => restore(meta, t, &state, path)?.into(),
    };
    Ok((any, world))
}

/// Reads `n` values of `width` bytes each from the front of `bytes`.
fn take<'a>(bytes: &mut &'a [u8], n: usize, width: usize) -> &'a [u8] {
    let (head, rest) = bytes.split_at(n * width);
    *bytes = rest;
    head
}

/// Rebuilds a run from a checkpoint's table and learner-state section.
///
/// # Errors
/// [`Error::CorruptTable`] naming `path` and the check that failed.
pub fn restore<D: Distance>(
    meta: TableMeta,
    table: Table<D>,
    section: &[u8],
    path: &Path,
) -> Result<Checkpoint<D>> {
    let corrupt = |message: String| Error::CorruptTable {
        path: path.to_path_buf(),
        message: format!("learner state: {message}"),
    };
    let (h, mut rest) = read_header(section).map_err(corrupt)?;
    let (n, a) = (table.len(), table.action_count());
    check_header::<D>(&h, &meta, n, a, rest.len()).map_err(corrupt)?;
    let rows = RowMemory::<D>::read_le(&mut rest, n).map_err(corrupt)?;
    let pairs = PairMemory::<D>::read_le(&mut rest, n * a);
    check_memory(&h, &rows, &pairs, n, a).map_err(corrupt)?;
    let (observed, table) = if h.rule == Rule::Model {
        read_model(&mut rest, &pairs, table, &corrupt)?
    } else {
        (Vec::new(), table)
    };
    let mut explorer = h.explorer.build::<D>();
    explorer
        .restore_words(&h.explorer_state, n)
        .map_err(|e| corrupt(e.0))?;
    let counts = Counts {
        steps: h.steps,
        last_improvement: h.last_improvement,
        pairs_tried: h.pairs_tried,
        terminal_count: rows.terminal.iter().filter(|&&t| t).count(),
        all_unit_costs: h.all_unit_costs,
    };
    let mut table = table;
    // As `Learner::new` does, for the rows the run adds.
    table.use_huge_pages(h.rule.backward());
    let mut learner = Learner {
        rule: h.rule,
        table,
        current: h.current,
        rows,
        pairs,
        counts,
        derived: Derived::default(),
        observed,
        consolidate_when_all_tried: h.consolidate,
        // Not saved: the driver says so again (Session does).
        fixed_world: false,
    };
    learner.rebuild_derived();
    Ok(Checkpoint {
        meta,
        learner,
        explorer_kind: h.explorer,
        explorer,
        rng: h.rng,
        plan: h.plan,
    })
}

/// The section's JSON part, and the arrays after it.
fn read_header(section: &[u8]) -> Result<(StateHeader, &[u8]), String> {
    if section.len() < 4 {
        return Err(format!("{} bytes, too short for its length field", section.len()));
    }
    let json_len = u32::from_le_bytes(section[..4].try_into().expect("4 bytes")) as usize;
    if json_len > section.len() - 4 {
        return Err(format!(
            "JSON length {json_len} exceeds the {} bytes that follow it",
            section.len() - 4
        ));
    }
    let h: StateHeader = serde_json::from_slice(&section[4..4 + json_len])
        .map_err(|e| format!("not valid learner-state JSON: {e}"))?;
    if h.schema != SCHEMA {
        return Err(format!("schema '{}', expected '{SCHEMA}'", h.schema));
    }
    Ok((h, &section[4 + json_len..]))
}

/// The header against the table (`n` rows, `a` actions), its file header,
/// and the `arrays` bytes that follow it.
fn check_header<D: Distance>(
    h: &StateHeader,
    meta: &TableMeta,
    n: usize,
    a: usize,
    arrays: usize,
) -> Result<(), String> {
    if h.distance != kind_of::<D>() || h.rows != n || h.actions != a {
        return Err(format!(
            "it describes {} rows, {} actions and {} distances, but the table has {n}, {a} and {}",
            h.rows,
            h.actions,
            h.distance.name(),
            D::NAME
        ));
    }
    if meta.rule != Some(h.rule) || meta.explorer != Some(h.explorer) || meta.steps != Some(h.steps) {
        return Err("its rule, explorer or step count differ from the table header's".into());
    }
    let expected = arrays_len::<D>(n, a, h.rule);
    if expected != Some(arrays) {
        return Err(format!(
            "{arrays} bytes of arrays, but {n} rows and {a} actions need {}",
            expected.map_or_else(|| "more than can be addressed".into(), |e| e.to_string())
        ));
    }
    Ok(())
}

/// The learner's memory: nothing here may later index out of bounds or put
/// the learner somewhere its own steps could not have.
fn check_memory<D: Distance>(
    h: &StateHeader,
    rows: &RowMemory<D>,
    pairs: &PairMemory<D>,
    n: usize,
    a: usize,
) -> Result<(), String> {
    let valid_time = |d: D| !d.to_f64().is_nan() && d.to_f64() >= 0.0;
    if let Some(i) = rows.since.iter().position(|&d| !valid_time(d)) {
        return Err(format!(
            "row {i}'s time since its last visit is {:?}",
            rows.since[i]
        ));
    }
    if let Some(i) = rows
        .last_action
        .iter()
        .position(|&x| x != NO_ACTION && x as usize >= a)
    {
        return Err(format!(
            "row {i}'s last action is {}, but the world has {a} actions",
            rows.last_action[i]
        ));
    }
    if rows.dirty.iter().any(|&x| x > 1) {
        return Err("a dirty flag is neither 0 nor 1".into());
    }
    if h.last_improvement > h.steps
        || rows.row_changed.iter().any(|&x| x > h.steps)
        || pairs.backed_up.iter().any(|&x| x > h.steps + 1)
    {
        return Err(format!("a step counter is beyond the {} steps taken", h.steps));
    }
    check_tries(h, pairs, a)?;
    match h.current {
        Some(r) if r < n => Ok(()),
        None if n == 0 && h.steps == 0 => Ok(()),
        other => Err(format!(
            "current row {other:?} is not one of the table's {n} rows"
        )),
    }
}

/// Try counts against the header's count, and each tried pair's cost.
fn check_tries<D: Distance>(h: &StateHeader, pairs: &PairMemory<D>, a: usize) -> Result<(), String> {
    let tried_pairs = pairs.tried.iter().filter(|&&t| t > 0).count() as u64;
    if tried_pairs != h.pairs_tried {
        return Err(format!(
            "{tried_pairs} (row, action) pairs have been tried, but it says {}",
            h.pairs_tried
        ));
    }
    for (i, (&t, &c)) in pairs.tried.iter().zip(&pairs.action_cost).enumerate() {
        let cost_ok = if t == 0 {
            !c.is_finite()
        } else {
            c.is_finite() && D::from_cost(c.to_f64()) == Some(c)
        };
        if !cost_ok || (h.all_unit_costs && t > 0 && c.to_f64() != 1.0) {
            return Err(format!(
                "row {} action {} was tried {t} times with cost {c:?}",
                i / a.max(1),
                i % a.max(1)
            ));
        }
    }
    Ok(())
}

/// A model learner's observed transitions and unrefreshed table.
type ModelPart<D> = (Vec<(u32, D)>, Table<D>);

/// [`Rule::Model`]'s part: its observed transitions, and its table as
/// maintained between refreshes (which replaces the refreshed `table`).
fn read_model<D: Distance>(
    rest: &mut &[u8],
    pairs: &PairMemory<D>,
    table: Table<D>,
    corrupt: &dyn Fn(String) -> Error,
) -> Result<ModelPart<D>> {
    let (n, a, b) = (table.len(), table.action_count(), D::BYTES);
    let raw = take(rest, n * a, 4 + b);
    let mut observed = Vec::with_capacity(n * a);
    for (i, c) in raw.chunks_exact(4 + b).enumerate() {
        let to = u32::from_le_bytes(c[..4].try_into().expect("4 bytes"));
        let d = D::read_le(&c[4..]);
        let ok = if to == NO_EDGE {
            pairs.tried[i] == 0 && !d.is_finite()
        } else {
            (to as usize) < n && pairs.tried[i] > 0 && d == pairs.action_cost[i]
        };
        if !ok {
            return Err(corrupt(format!(
                "observed transition {i} leads to row {to} with cost {d:?}"
            )));
        }
        observed.push((to, d));
    }
    let distances = take(rest, n * n, b);
    let actions = take(rest, n * n, 1);
    let t = persist::decode_goal_major(
        table.states(),
        a,
        distances,
        actions,
        |e| {
            let message = match e {
                BadEntry::Distance {
                    distance,
                    source,
                    goal,
                } => {
                    format!("unrefreshed distance {distance:?} from row {source} to row {goal}")
                }
                BadEntry::Action { action, source, goal } => {
                    format!("unrefreshed best action {action} from row {source} to row {goal}")
                }
            };
            corrupt(message)
        },
        &|_| {},
    )?;
    Ok((observed, t))
}
