//! The `asad` command line: argument definitions, dispatch, and the output
//! helpers the subcommands share. Each subcommand lives in its own module
//! and returns the text for standard output; `main` prints it.

mod clash;
mod compare;
mod compress;
mod eval;
mod export;
mod learn;
mod live;
mod query;
mod render;
mod serve;
mod solve;
mod world;

pub use learn::Interrupted;

use std::fmt::Write as _;

use anyhow::{Result, bail};
use asad::persist::TableMeta;
use asad::world::StateId;
use asad::{DistanceKind, Model};
use clap::{Parser, Subcommand};

/// Learn shortest times and best actions between all pairs of states of a
/// deterministic world by exploring it once, model-free (Knudsen et al.).
#[derive(Debug, Parser)]
#[command(name = "asad", version, propagate_version = true)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,

    /// Memory that one command may take for its tables (a learner and its
    /// copy, the exact solution, their search and evaluation memory), in MiB.
    /// Default: what the machine has, MemAvailable from /proc/meminfo, or the
    /// cgroup's memory limit where one is set and smaller (8192 where neither
    /// can be read).
    #[arg(long, global = true, value_name = "MIB")]
    memory_limit: Option<u64>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Explore a world without a model and learn its all-pairs table.
    Learn(learn::Args),
    /// Distance, best action and path between two states, from a table file.
    Query(query::Args),
    /// Compare a table file with the exact all-pairs solution of its world.
    Eval(eval::Args),
    /// Compute the exact all-pairs table of a world (BFS or Floyd–Warshall).
    Solve(solve::Args),
    /// Describe a world: states, actions, transitions, components, diameter.
    World(world::Args),
    /// Run several learners on one world and compare their steps to exact.
    Compare(compare::Args),
    /// Draw a world and a path as a PNG picture (grid, map, arm).
    Render(render::Args),
    /// Write a table file as NumPy arrays (.npy) and JSON labels.
    Export(export::Args),
    /// Compress a table into a first-move table (.cpd) for serving:
    /// run-length-encoded best actions, distances recovered by walking.
    Compress(compress::Args),
    /// A local web page: click a goal and watch the agent go there; an HTTP
    /// API for next actions (docs/serve.md).
    Serve(serve::Args),
    /// Live in a world that changes: drive to goals and explore, notice and repair.
    Live(live::Args),
}

/// Runs the parsed command line and returns what to print on standard output.
pub fn run(cli: Cli) -> Result<String> {
    let limit = cli
        .memory_limit
        .map_or_else(asad::memory::default_limit, |mib| u128::from(mib) << 20);
    match cli.command {
        Command::Learn(a) => learn::run(a, limit),
        Command::Query(a) => query::run(a),
        Command::Eval(a) => eval::run(a, limit),
        Command::Solve(a) => solve::run(a, limit),
        Command::World(a) => world::run(a),
        Command::Compare(a) => compare::run(a, limit),
        Command::Render(a) => render::run(a),
        Command::Export(a) => export::run(a, limit),
        Command::Compress(a) => compress::run(a),
        Command::Serve(a) => serve::run(a, limit),
        Command::Live(a) => live::run(a, limit),
    }
}

/// Every form a world spec takes, one per line, for the `--help` of every
/// command that takes a world (a macro so that help texts can `concat!` it;
/// [`WORLD_HELP`] and [`WORLD_LONG_HELP`] are the whole texts).
macro_rules! world_forms {
    () => {
        "  paper-graph                       the paper's Figure 1 graph
  paper-arm[:R]                     the paper's 2-link arm, R cells per joint (64 by default)
  paper-arm3[:R]                    a 3-link arm (links 4, 4, 3) in the paper's scene, R cells
                                    per joint (16 by default, at most 256)
  grid:WxH[:DENSITY[:SEED]][:wrap]  a random W×H grid, the fraction DENSITY of its cells blocked
                                    (default 0.2), drawn from SEED (default 0); :wrap joins
                                    opposite edges (a torus)
  PATH.map, PATH.map:8              a Moving AI map, 8-connected (diagonal steps cost √2)
  PATH.map:4                        a Moving AI map, 4-connected
  PATH.toml                         a 2-link arm scene
  any other PATH                    a graph file: one 'FROM ACTION TO [COST]' per line"
    };
}
pub(crate) use world_forms;

/// Every form a world spec takes, on one line (a macro, as
/// [`world_forms!`]).
macro_rules! world_forms_brief {
    () => {
        "paper-graph, paper-arm[:R], paper-arm3[:R], grid:WxH[:DENSITY[:SEED]][:wrap], PATH.map[:4|:8] (Moving AI), \
         PATH.toml (arm scene) or a graph file"
    };
}
pub(crate) use world_forms_brief;

/// The one-line help of a WORLD argument: every spec form, briefly.
pub(crate) const WORLD_HELP: &str = concat!("The world: ", world_forms_brief!());

/// The `--help` text of a WORLD argument: every spec form, one per line.
pub(crate) const WORLD_LONG_HELP: &str = concat!("The world, one of:\n", world_forms!());

/// "1 pair", "2 pairs": a count and its noun, singular for one.
fn count_text(n: impl Into<u128>, singular: &str, plural: &str) -> String {
    let n = n.into();
    format!("{n} {}", if n == 1 { singular } else { plural })
}

/// The exact search over a world's model: BFS when every action takes 1,
/// Dijkstra otherwise (what `all_pairs_bfs` and `shortest_path` run).
fn search_name(w: &dyn Model) -> &'static str {
    match w.cost_kind() {
        asad::world::CostKind::Unit => "BFS",
        _ => "Dijkstra",
    }
}

/// Output as JSON: one object on one line.
fn to_json<T: serde::Serialize>(value: &T) -> Result<String> {
    let mut s = serde_json::to_string(value)?;
    s.push('\n');
    Ok(s)
}

/// A distance for JSON: an integer for integer tables, `null` when unknown.
fn distance_json(d: f64, kind: DistanceKind) -> serde_json::Value {
    if !d.is_finite() {
        serde_json::Value::Null
    } else if matches!(kind, DistanceKind::F64 | DistanceKind::Octile) {
        serde_json::json!(d)
    } else {
        serde_json::json!(d as u64)
    }
}

/// A distance for people: `∞` when unknown, at most six decimals otherwise.
fn distance_text(d: f64) -> String {
    if !d.is_finite() {
        "∞".to_string()
    } else {
        number_text(d)
    }
}

/// A number without trailing zeros: `3`, `2.5`, `0.333333`.
/// Never `-0`: a negative number that rounds to zero is `0`.
fn number_text(x: f64) -> String {
    let s = if x.fract() == 0.0 && x.abs() < 1e15 {
        format!("{x:.0}")
    } else {
        let s = format!("{x:.6}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    };
    if s == "-0" { "0".to_string() } else { s }
}

/// `12.3 ms`, `4.56 s`.
fn duration_text(seconds: f64) -> String {
    if seconds < 1e-3 {
        format!("{:.1} µs", seconds * 1e6)
    } else if seconds < 1.0 {
        format!("{:.1} ms", seconds * 1e3)
    } else {
        format!("{seconds:.2} s")
    }
}

/// `950`, `12.3 k`, `4.56 M`.
fn rate_text(x: f64) -> String {
    if !x.is_finite() {
        "-".to_string()
    } else if x >= 1e9 {
        format!("{:.2} G", x / 1e9)
    } else if x >= 1e6 {
        format!("{:.2} M", x / 1e6)
    } else if x >= 1e3 {
        format!("{:.1} k", x / 1e3)
    } else {
        format!("{x:.0}")
    }
}

/// `x/y (z%)`.
fn fraction_text(x: u64, y: u64) -> String {
    let pct = if y == 0 {
        100.0
    } else {
        100.0 * x as f64 / y as f64
    };
    format!("{x}/{y} ({pct:.1}%)")
}

/// A few labels of a world's states, for error messages.
fn some_labels(world: &dyn Model) -> String {
    const SHOWN: usize = 12;
    let n = world.state_count();
    let all: Vec<StateId> = (0..n as StateId).collect();
    let mut s = display_order(world, &all)
        .into_iter()
        .take(SHOWN)
        .map(|i| world.state_label(i).into_owned())
        .collect::<Vec<_>>()
        .join(", ");
    if n > SHOWN {
        let _ = write!(s, ", … ({} more)", n - SHOWN);
    }
    s
}

/// The state with `label`, or an error listing some that exist.
fn state_by_label(world: &dyn Model, world_name: &str, label: &str) -> Result<StateId> {
    match asad::world::resolve_label(world, world_name, label) {
        Ok(s) => Ok(s),
        Err(asad::Error::UnknownState(_)) => bail!(
            "unknown state '{label}': world '{world_name}' has no such state (its states: {})",
            some_labels(world)
        ),
        Err(e) => Err(e.into()),
    }
}

/// Compares labels so that numbers inside them compare as numbers:
/// `s2 < s10`, `(1,9) < (1,10)`.
fn natural_cmp(a: &str, b: &str) -> std::cmp::Ordering {
    use std::cmp::Ordering;
    let (mut a, mut b) = (a, b);
    loop {
        match (a.chars().next(), b.chars().next()) {
            (None, None) => return Ordering::Equal,
            (None, Some(_)) => return Ordering::Less,
            (Some(_), None) => return Ordering::Greater,
            (Some(x), Some(y)) if x.is_ascii_digit() && y.is_ascii_digit() => {
                let da = a.len() - a.trim_start_matches(|c: char| c.is_ascii_digit()).len();
                let db = b.len() - b.trim_start_matches(|c: char| c.is_ascii_digit()).len();
                let (na, nb) = (a[..da].trim_start_matches('0'), b[..db].trim_start_matches('0'));
                let ord = na.len().cmp(&nb.len()).then_with(|| na.cmp(nb));
                if ord != Ordering::Equal {
                    return ord;
                }
                (a, b) = (&a[da..], &b[db..]);
            }
            (Some(x), Some(y)) => {
                if x != y {
                    return x.cmp(&y);
                }
                (a, b) = (&a[x.len_utf8()..], &b[y.len_utf8()..]);
            }
        }
    }
}

/// The order in which to show a world's states to people: by label, with
/// numbers compared as numbers (a graph file numbers its states in order of
/// first mention, which is rarely the order its author thinks of).
fn display_order(world: &dyn Model, states: &[StateId]) -> Vec<StateId> {
    let mut order = states.to_vec();
    order.sort_by(|&x, &y| natural_cmp(&world.state_label(x), &world.state_label(y)).then(x.cmp(&y)));
    order
}

/// One line saying how a table was made, for people.
fn provenance(meta: &TableMeta) -> String {
    let mut s = format!("{} on {}", meta.method.name(), meta.world.spec);
    let mut parts = Vec::new();
    if let Some(r) = meta.rule {
        parts.push(format!("rule {}", r.name()));
    }
    if let Some(e) = meta.explorer {
        parts.push(format!("explorer {}", e.name()));
    }
    if let Some(seed) = meta.seed {
        parts.push(format!("seed {seed}"));
    }
    if let Some(steps) = meta.steps {
        parts.push(count_text(steps, "step", "steps"));
    }
    if let Some(start) = &meta.start {
        parts.push(format!("start {start}"));
    }
    if !parts.is_empty() {
        let _ = write!(s, " ({})", parts.join(", "));
    }
    s
}

/// The evaluation part of `learn` and `eval` JSON output.
#[derive(serde::Serialize)]
struct EvaluationJson {
    /// States reachable from the table's start state.
    states: usize,
    states_visited: usize,
    pairs: u64,
    pairs_exact: u64,
    pairs_reached: u64,
    pairs_below_truth: u64,
    fraction_exact: f64,
    mean_excess: f64,
    walks_optimal: Option<u64>,
    walks_reached: Option<u64>,
    fraction_walks_optimal: Option<f64>,
}

impl EvaluationJson {
    fn new(ev: &asad::eval::Evaluation, walks: bool) -> Self {
        EvaluationJson {
            states: ev.states,
            states_visited: ev.states_visited,
            pairs: ev.pairs,
            pairs_exact: ev.exact,
            pairs_reached: ev.reached,
            pairs_below_truth: ev.below_truth,
            fraction_exact: ev.fraction_exact(),
            mean_excess: ev.mean_excess,
            walks_optimal: walks.then_some(ev.walks_optimal),
            walks_reached: walks.then_some(ev.walks_reached),
            fraction_walks_optimal: walks.then(|| ev.fraction_walks_optimal()),
        }
    }
}

/// The evaluation lines of `learn` and `eval`, for people.
fn evaluation_text(out: &mut String, ev: &asad::eval::Evaluation, walks: bool) {
    evaluation_text_of(out, ev, walks, false);
}

/// [`evaluation_text`] for a table of a world that `changed` while it was
/// learnt, where entries below the truth are what the agent last knew of
/// ways it could not go back to try again.
fn evaluation_text_of(out: &mut String, ev: &asad::eval::Evaluation, walks: bool, changed: bool) {
    let _ = writeln!(
        out,
        "  states          {} reachable from the start, {} visited",
        ev.states, ev.states_visited
    );
    let _ = writeln!(out, "  pairs exact     {}", fraction_text(ev.exact, ev.pairs));
    let _ = writeln!(out, "  pairs reached   {}", fraction_text(ev.reached, ev.pairs));
    if ev.below_truth > 0 {
        let _ = writeln!(
            out,
            "  BELOW TRUTH     {} ({})",
            count_text(ev.below_truth, "pair", "pairs"),
            if changed {
                "stale: the world changed where the agent could not go back to try it again"
            } else {
                "impossible for a table learned on this world"
            }
        );
    }
    let _ = writeln!(
        out,
        "  mean excess     {} (learned minus true, over reached pairs)",
        number_text(ev.mean_excess)
    );
    if walks {
        let _ = writeln!(
            out,
            "  walks optimal   {}",
            fraction_text(ev.walks_optimal, ev.pairs)
        );
        let _ = writeln!(
            out,
            "  walks reached   {}",
            fraction_text(ev.walks_reached, ev.pairs)
        );
    }
}

/// Adds a hint to a table that does not fit.
fn memory_hint(e: asad::Error) -> anyhow::Error {
    match e {
        asad::Error::TooLarge { .. } => {
            anyhow::anyhow!("{e} (raise --memory-limit MIB if the machine has the memory)")
        }
        e => e.into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_well() {
        assert_eq!(number_text(3.0), "3");
        assert_eq!(number_text(2.5), "2.5");
        assert_eq!(number_text(1.0 / 3.0), "0.333333");
        assert_eq!(distance_text(f64::INFINITY), "∞");
        assert_eq!(fraction_text(1, 4), "1/4 (25.0%)");
        assert_eq!(rate_text(8_300_000.0), "8.30 M");
        // A mean excess of float noise below zero is 0, not "-0".
        assert_eq!(number_text(-0.0), "0");
        assert_eq!(number_text(-1e-9), "0");
        assert_eq!(number_text(-0.5), "-0.5");
        assert_eq!(count_text(1u64, "pair", "pairs"), "1 pair");
        assert_eq!(count_text(0u64, "pair", "pairs"), "0 pairs");
        assert_eq!(count_text(2u64, "pair", "pairs"), "2 pairs");
        assert_eq!(distance_json(4.0, DistanceKind::U16), serde_json::json!(4));
        assert_eq!(
            distance_json(f64::INFINITY, DistanceKind::F64),
            serde_json::Value::Null
        );
    }

    #[test]
    fn evaluation_counts_read_in_the_singular() {
        let ev = asad::eval::Evaluation {
            states: 2,
            states_visited: 2,
            pairs: 4,
            exact: 3,
            reached: 4,
            below_truth: 1,
            mean_excess: -0.0,
            walks_optimal: 4,
            walks_reached: 4,
            walks_checked: 4,
        };
        let mut s = String::new();
        evaluation_text(&mut s, &ev, false);
        assert!(
            s.contains("  BELOW TRUTH     1 pair (impossible for a table learned on this world)\n"),
            "{s}"
        );
        assert!(s.contains("  mean excess     0 (learned minus true"), "{s}");
    }

    #[test]
    fn labels_sort_naturally() {
        let mut v = vec!["s10", "s2", "B", "A", "(1,10)", "(1,9)", "s02", "x"];
        v.sort_by(|a, b| natural_cmp(a, b));
        assert_eq!(v, vec!["(1,9)", "(1,10)", "A", "B", "s2", "s02", "s10", "x"]);
    }
}
