//! `asad export`: a table file as NumPy arrays and JSON labels.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use asad::export::export_npy;
use asad::persist::{self, TableFile};
use asad::table::AnyTable;
use asad::{DistanceKind, Model};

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
    if args.output.exists() && !args.output.is_dir() {
        bail!(
            "{}: exists and is not a directory; -o takes a directory",
            args.output.display()
        );
    }
    asad::export::check_outputs(&args.output)?;
    let (file, _, world) = persist::load_all(&args.file, limit)?;
    if let Some(warning) = foreign_warning(&file, &*world) {
        eprintln!(
            "warning: {}: {warning}; exporting it as it is",
            args.file.display()
        );
    }
    std::fs::create_dir_all(&args.output)
        .with_context(|| format!("creating the directory {}", args.output.display()))?;
    let Format::Npy = args.format;
    let out = export_npy(&file, &args.output)?;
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
/// through it. This checks every pair: O(N²) steps of the world, no memory.
fn foreign_warning(file: &TableFile, world: &dyn Model) -> Option<String> {
    let t = &file.table;
    // Real costs add up in another order than the learner added them.
    let tolerance = |d: f64| match file.meta.distance {
        DistanceKind::F64 => 1e-6 * d.abs().max(1.0),
        _ => 0.0,
    };
    let (mut broken, mut first): (u64, Option<Break>) = (0, None);
    for g in 0..t.len() {
        for s in 0..t.len() {
            if let Some(b) = one_step_break(t, world, s, g, tolerance) {
                broken += 1;
                first.get_or_insert(b);
            }
        }
    }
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

/// The break of pair (`s`, `g`) of `t`, if it has one.
fn one_step_break(
    t: &AnyTable,
    world: &dyn Model,
    s: usize,
    g: usize,
    tolerance: impl Fn(f64) -> f64,
) -> Option<Break> {
    let d = t.get_f64(s, g);
    if !d.is_finite() {
        return None;
    }
    let Some(a) = t.best(s, g) else {
        return Some((s, g, d, f64::INFINITY));
    };
    let step = world.step(t.states()[s], a);
    let after = if step.to == t.states()[g] {
        0.0
    } else {
        t.row_of(step.to).map_or(f64::INFINITY, |r| t.get_f64(r, g))
    };
    // Written so that a NaN distance breaks it too.
    let keeps = after + step.cost <= d + tolerance(d);
    (!keeps).then_some((s, g, d, after))
}
