//! `asad eval`: a table file against the exact solution of its world.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use asad::eval::scen::{Mismatch, ScenarioFailure, check_scenarios};
use asad::eval::{Evaluation, evaluate_world, evaluate_world_bytes};
use asad::persist::{self, TableFile};
use asad::world::grid::{GridWorld, Moves};
use asad::world::{Layout, movingai};
use asad::{Distance, Model, Table, with_table};

use super::{EvaluationJson, duration_text, evaluation_text_of, memory_hint, provenance, to_json};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// A table file written by `asad learn -o` or `asad solve -o`.
    file: PathBuf,
    /// Print the result as one JSON object (schema asad.eval.v1).
    #[arg(long)]
    json: bool,
    /// Skip the exploit walks (following best actions for every pair), which
    /// cost O(pairs × path length).
    #[arg(long)]
    no_walks: bool,
    /// Also check a Moving AI scenario file: each scenario's listed optimal
    /// length against the table's distance from its start to its goal.
    #[arg(long, value_name = "S.scen")]
    scen: Option<PathBuf>,
}

#[derive(serde::Serialize)]
struct Report<'a> {
    schema: &'static str,
    table: String,
    world: &'a str,
    method: &'static str,
    rule: Option<&'static str>,
    explorer: Option<&'static str>,
    seed: Option<u64>,
    steps: Option<u64>,
    distance_type: &'static str,
    table_states: usize,
    world_states: usize,
    seconds: f64,
    evaluation: EvaluationJson,
    scenarios: Option<ScenJson>,
}

#[derive(serde::Serialize)]
struct ScenJson {
    file: String,
    total: usize,
    matched: usize,
    /// The first few failures: `.scen` line, expected length, table distance.
    failures: Vec<(usize, f64, Option<f64>)>,
    /// The first few failures, for people.
    #[serde(skip)]
    failure_text: Vec<String>,
    /// Why many may fail: the table's moves are not the scenarios'.
    #[serde(skip)]
    note: Option<String>,
}

/// Checks the Moving AI scenarios of the file at `path` against `file`'s
/// table, learned on `world`.
fn check_scen_file(path: &Path, file: &TableFile, world: &dyn Model) -> Result<ScenJson> {
    let name = path.display().to_string();
    let text = match asad::input::read_text(path, "scenario file", asad::input::MAX_TEXT_BYTES) {
        Ok(text) => text,
        Err(asad::Error::Io { error, .. }) => {
            return Err(anyhow::Error::new(error).context(format!("reading {name}")));
        }
        Err(e) => return Err(e.into()),
    };
    let scen = movingai::parse_scen(&text, &name)?;
    let Layout::Grid(grid) = world.layout() else {
        bail!(
            "--scen needs a table learned on a Moving AI map; this one is of {}",
            file.meta.world.spec
        );
    };
    let check = with_table!(&file.table, t => check_scenarios(grid, t, &scen, &name, 1e-6))?;
    // Moving AI's lengths are octile: a 4-connected table (`PATH.map:4`,
    // `grid:`) or a torus only matches where they happen to agree.
    let note = (!check.all_match() && (grid.moves() != Moves::Octile || grid.wraps())).then(|| {
        format!(
            "(the scenarios' lengths are for 8-connected moves on the map as it is; this table's world is {}: learn PATH.map or PATH.map:8 for those)",
            if grid.wraps() { "a torus" } else { "4-connected" }
        )
    });
    Ok(ScenJson {
        note,
        file: name,
        total: check.total,
        matched: check.matched,
        failures: check
            .failures
            .iter()
            .take(20)
            .map(|f| (f.line, f.expected, f.found))
            .collect(),
        failure_text: check
            .failures
            .iter()
            .take(5)
            .map(|f| failure_text(grid, f))
            .collect(),
    })
}

/// One failed scenario, for people: where its start or goal lies if it is
/// not a free cell, else what the table has.
fn failure_text(grid: &GridWorld, f: &ScenarioFailure) -> String {
    let line = f.line;
    if matches!(f.reason, Mismatch::Blocked | Mismatch::OutsideMap) {
        let (w, h) = (grid.width(), grid.height());
        for (end, (x, y)) in [("start", f.start), ("goal", f.goal)] {
            if x >= w || y >= h {
                return format!("line {line}: the {end} ({x}, {y}) is outside the {w}x{h} map");
            }
            if grid.state_at(x, y).is_none() {
                return format!("line {line}: the {end} ({x}, {y}) is a blocked cell of the map");
            }
        }
    }
    let found = f.found.map_or("no distance".to_string(), |d| d.to_string());
    format!("line {line}: expected {}, table has {found}", f.expected)
}

/// Refuses an evaluation whose memory, next to the table already loaded,
/// would outgrow `limit` (or that the system would not grant). The truth is
/// found goal by goal ([`evaluate_world`]), so this is about the model's
/// transitions, not a second table.
fn check_truth_memory<D: Distance>(table: &Table<D>, world: &dyn Model, limit: u128) -> asad::Result<()> {
    let states = world.state_count();
    let scratch = evaluate_world_bytes::<D>(states, world.action_count());
    let bytes = table.memory_bytes() as u128 + scratch;
    if bytes > limit {
        return Err(asad::Error::TooLarge { states, bytes, limit });
    }
    asad::memory::check_grantable("the evaluation", scratch)
}

/// Fails when the table holds distances below the truth: it cannot have
/// been learned (or solved) on this world.
fn check_not_below(ev: &Evaluation, file: &Path, spec: &str) -> Result<()> {
    if ev.below_truth > 0 {
        bail!(
            "{}: {} of {} pairs have a distance below the exact one of world '{spec}': the table does not describe this world (was it made on another world, or edited?)",
            file.display(),
            ev.below_truth,
            ev.pairs
        );
    }
    Ok(())
}

pub fn run(args: Args, limit: u128) -> Result<String> {
    let (file, _, world) = persist::load_all(&args.file, limit).map_err(memory_hint)?;
    let walks = !args.no_walks;
    let began = Instant::now();
    let ev = with_table!(&file.table, t => {
        check_truth_memory(t, &*world, limit).map_err(memory_hint)?;
        let walks = if walks { u64::MAX } else { 0 };
        evaluate_world(&*world, t, walks, None)
            .context("evaluating against the exact solution")?
            .expect("nothing stops it")
    });
    // A world that changed: what the table knew of ways that changed out
    // of the agent's reach stays as it was (counted, not refused).
    let changed = file.meta.world.changes.is_some();
    if !changed {
        check_not_below(&ev, &args.file, &file.meta.world.spec)?;
    }
    let scenarios = match &args.scen {
        None => None,
        Some(path) => Some(check_scen_file(path, &file, &*world)?),
    };
    let seconds = began.elapsed().as_secs_f64();
    let meta = &file.meta;
    let report = Report {
        schema: "asad.eval.v1",
        table: args.file.display().to_string(),
        world: &meta.world.spec,
        method: meta.method.name(),
        rule: meta.rule.map(|r| r.name()),
        explorer: meta.explorer.map(|e| e.name()),
        seed: meta.seed,
        steps: meta.steps,
        distance_type: meta.distance.name(),
        table_states: file.table.len(),
        world_states: world.state_count(),
        seconds,
        evaluation: EvaluationJson::new(&ev, walks),
        scenarios,
    };
    if args.json {
        return to_json(&report);
    }
    let mut s = String::new();
    let _ = writeln!(s, "{}: {}", report.table, provenance(meta));
    let _ = writeln!(
        s,
        "  table           {} of {} states, {} distances",
        report.table_states, report.world_states, report.distance_type
    );
    evaluation_text_of(&mut s, &ev, walks, changed);
    if let Some(sc) = &report.scenarios {
        let _ = writeln!(
            s,
            "  scenarios       {}/{} match ({})",
            sc.matched, sc.total, sc.file
        );
        for line in &sc.failure_text {
            let _ = writeln!(s, "    {line}");
        }
        if let Some(note) = &sc.note {
            let _ = writeln!(s, "    {note}");
        }
    }
    let _ = writeln!(s, "  evaluated in    {}", duration_text(seconds));
    Ok(s)
}
