//! `asad export`: a table file as NumPy arrays and JSON labels.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use asad::export::export_npy;
use asad::persist::{self, TableFile};
use asad::table::{NO_ACTION, Row, Table};
use asad::{Distance, Model, with_table};

use super::{count_text, number_text, to_json};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// A table file (or checkpoint) written by `asad learn` or `asad solve`.
    file: PathBuf,
    /// Output format: npy (distances.npy float64 with inf for unknown,
    /// best_actions.npy int16 with -1 for none, both indexed
    /// [source, goal], and labels.json).
    #[arg(long, value_enum, default_value_t = Format::Npy)]
    format: Format,
    /// Directory to write into (created if missing).
    #[arg(short, long, value_name = "DIR")]
    output: PathBuf,
    /// Print a summary as one JSON object (schema asad.export.v1).
    #[arg(long)]
    json: bool,
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum Format {
    /// NumPy .npy arrays plus labels.json.
    Npy,
}

#[derive(serde::Serialize)]
struct Summary {
    schema: &'static str,
    table: String,
    directory: String,
    states: usize,
    files: Vec<String>,
}

pub fn run(args: Args, limit: u128) -> Result<String> {
    let written = asad::export::FILES.map(|f| args.output.join(f));
    written
        .iter()
        .fold(
            super::clash::Files::default().input("table", Some(&args.file)),
            |files, f| files.output("-o", Some(f)),
        )
        .check()?;
    if args.output.exists() && !args.output.is_dir() {
        bail!(
            "{}: exists and is not a directory; -o takes a directory",
            args.output.display()
        );
    }
    asad::export::check_outputs(&args.output)?;
    // A table of an external environment (Gymnasium) has no world to
    // check it against; its arrays need none.
    let (file, world) = match persist::load_all(&args.file, limit) {
        Ok((file, _, world)) => (file, Some(world)),
        Err(asad::Error::ExternalWorld { .. }) => (
            persist::load_with_state(&args.file, limit)
                .map_err(super::memory_hint)?
                .0,
            None,
        ),
        Err(e) => return Err(super::memory_hint(e)),
    };
    if let Some(warning) = world.and_then(|world| foreign_warning(&file, &*world)) {
        eprintln!(
            "warning: {}: {warning}; exporting it as it is",
            args.file.display()
        );
    }
    // The directories made for it, deepest first: a failed export removes
    // them again (those still empty), leaving nothing behind.
    let made: Vec<PathBuf> = args
        .output
        .ancestors()
        .take_while(|p| !p.as_os_str().is_empty() && !p.exists())
        .map(PathBuf::from)
        .collect();
    std::fs::create_dir_all(&args.output)
        .with_context(|| format!("creating the directory {}", args.output.display()))?;
    let Format::Npy = args.format;
    let out = export_npy(&file, &args.output).inspect_err(|_| {
        for dir in &made {
            let _ = std::fs::remove_dir(dir);
        }
    })?;
    let files: Vec<String> = ["distances.npy", "best_actions.npy", "labels.json"]
        .iter()
        .map(|f| args.output.join(f).display().to_string())
        .collect();
    if args.json {
        return to_json(&Summary {
            schema: "asad.export.v1",
            table: args.file.display().to_string(),
            directory: args.output.display().to_string(),
            states: out.states,
            files,
        });
    }
    let mut s = String::new();
    let _ = writeln!(
        s,
        "exported {} ({}) to {}:",
        args.file.display(),
        count_text(out.states as u64, "state", "states"),
        args.output.display()
    );
    let _ = writeln!(
        s,
        "  {}  float64 [source, goal], inf = unknown ({} bytes)",
        files[0], out.distance_bytes
    );
    let _ = writeln!(
        s,
        "  {}  int16 [source, goal], -1 = none ({} bytes)",
        files[1], out.action_bytes
    );
    let _ = writeln!(s, "  {}  state and action labels", files[2]);
    Ok(s)
}

/// A pair whose best action does not bring the learned distance down by at
/// least the action's cost: `(from row, goal row, distance, distance after
/// the step)`, the distance after being 0 at the goal.
type Break = (usize, usize, f64, f64);

/// Why `file`'s table cannot have been learned on `world`, or `None`.
///
/// Every table asad makes keeps the Lyapunov property in its one-step form:
/// for a known distance `d` from `s` to `g` with best action `a`, stepping
/// from `s` by `a` (cost `c`) reaches `g` with `d ≥ c`, or a state whose
/// distance to `g` is at most `d − c`. Following best actions then reaches
/// the goal within the learned distance, so a table that keeps it is never
/// below the truth; `query` and `render` find a break when they walk
/// through it. This checks every pair: O(N·A) steps of the world (each
/// state's successors, taken once), then one pass over the table.
fn foreign_warning(file: &TableFile, world: &dyn Model) -> Option<String> {
    let t = &file.table;
    let (broken, first) = with_table!(t, t => one_step_breaks(t, world));
    let (s, g, d, after) = first?;
    let label = |row: usize| world.state_label(t.states()[row]).into_owned();
    Some(format!(
        "the table breaks its Lyapunov property in {} (the first: from '{}' toward '{}', learned distance {}, the best action leads where it is {}); was it learned on another world? Its distances may be below the truth",
        count_text(broken, "pair", "pairs"),
        label(s),
        label(g),
        number_text(d),
        super::distance_text(after)
    ))
}

/// How many pairs of `t` break the one-step property on `world`, and the
/// first of them (goal by goal, in storage order).
fn one_step_breaks<D: Distance>(t: &Table<D>, world: &dyn Model) -> (u64, Option<Break>) {
    let (n, actions) = (t.len(), t.action_count());
    // Where each (row, action) leads and what it costs: once, not once per goal.
    let succ: Vec<(Option<Row>, f64)> = (0..n)
        .flat_map(|r| (0..actions).map(move |a| (r, a)))
        .map(|(r, a)| {
            let step = world.step(t.state(r), a);
            (t.row_of(step.to), step.cost)
        })
        .collect();
    // Real costs add up in another order than the learner added them (and
    // an octile distance's `f64` value is rounded once, its parts are not).
    let tolerance = |d: f64| {
        if D::NAME == "f64" || D::NAME == "octile" {
            1e-6 * d.abs().max(1.0)
        } else {
            0.0
        }
    };
    let (mut broken, mut first): (u64, Option<Break>) = (0, None);
    for g in 0..n {
        let (dist, best) = t.goal_row(g);
        for s in 0..n {
            let d = dist[s].to_f64();
            if !d.is_finite() {
                continue;
            }
            let after = match best[s] {
                NO_ACTION => f64::INFINITY,
                a => {
                    let (next, cost) = succ[s * actions + a as usize];
                    let after = match next {
                        Some(r) if r == g => 0.0,
                        Some(r) => dist[r].to_f64(),
                        None => f64::INFINITY,
                    };
                    // Written so that a NaN distance breaks it too.
                    if after + cost <= d + tolerance(d) {
                        continue;
                    }
                    after
                }
            };
            broken += 1;
            first.get_or_insert((s, g, d, after));
        }
    }
    (broken, first)
}
