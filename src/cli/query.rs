//! `asad query`: one pair of states, from a table file.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use asad::DistanceKind;
use asad::Model;
use asad::compress::CompressedTable;
use asad::exploit::Path as Walk;
use asad::persist::Method;
use asad::persist::mapped::MappedTable;
use asad::world::StateId;

use super::{distance_json, distance_text, number_text, state_by_label, to_json};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// A table file written by `asad learn -o` or `asad solve -o`, or a
    /// compressed first-move table (`asad compress`, `learn --compress`),
    /// whose distance is the cost of the walk.
    file: PathBuf,
    /// Label of the state to start from.
    from: String,
    /// Label of the goal state (the same as FROM asks for the shortest cycle).
    to: String,
    /// Print the answer as one JSON object (schema asad.query.v1).
    #[arg(long)]
    json: bool,
    /// Skip the whole-file checksum. The table is memory-mapped and only
    /// the header, the row ids and the goal's row are read, so a query on a
    /// large table costs O(N) instead of a full read; values read are still
    /// range-checked, but corruption elsewhere in the file goes unnoticed.
    #[arg(long)]
    no_checksum: bool,
}

#[derive(serde::Serialize)]
struct Answer {
    schema: &'static str,
    table: String,
    world: String,
    from: String,
    to: String,
    distance: serde_json::Value,
    best_action: String,
    path: Vec<String>,
    path_actions: Vec<String>,
    path_steps: usize,
    path_cost: serde_json::Value,
}

pub fn run(args: Args) -> Result<String> {
    if asad::compress::is_cpd(&args.file) {
        return run_compressed(args);
    }
    // Mapped, not read: a query needs one goal row of an N×N table.
    let table = MappedTable::open(&args.file, !args.no_checksum)?;
    let world = table.world()?;
    let meta = table.meta();
    let spec = &meta.world.spec;
    let from = label_state(&*world, spec, &args.from)?;
    let to = label_state(&*world, spec, &args.to)?;
    for (label, state) in [(&args.from, from), (&args.to, to)] {
        if table.row_of(state).is_none() {
            bail!(
                "state '{label}' is in world '{spec}' but was never visited while this table was made ({} of {} states known); learn longer or start elsewhere",
                table.len(),
                world.state_count()
            );
        }
    }
    let (f, t) = (
        table.row_of(from).expect("checked"),
        table.row_of(to).expect("checked"),
    );
    let distance = table.get_f64(f, t)?;
    if !distance.is_finite() {
        return Err(no_path(&args, meta.method));
    }
    let path = table
        .walk(&*world, from, to)
        .with_context(|| format!("following the table from '{}' to '{}'", args.from, args.to))?;
    answer(&args, &*world, spec, meta.distance, distance, path)
}

/// [`run`] on a compressed first-move table: the path is the walk along its
/// first moves, and the distance is the walk's cost.
fn run_compressed(args: Args) -> Result<String> {
    let table = CompressedTable::open(&args.file, !args.no_checksum)?;
    let world = table.world()?;
    let meta = &table.meta().table;
    let spec = &meta.world.spec;
    let from = label_state(&*world, spec, &args.from)?;
    let to = label_state(&*world, spec, &args.to)?;
    for (label, state) in [(&args.from, from), (&args.to, to)] {
        if table.row_of(state).is_none() {
            bail!(
                "state '{label}' is in world '{spec}' but was never visited while this table was made ({} of {} states known); learn longer or start elsewhere",
                table.len(),
                world.state_count()
            );
        }
    }
    if table.next_action(from, to)?.is_none() {
        return Err(no_path(&args, meta.method));
    }
    let path = table
        .walk(&*world, from, to)
        .with_context(|| format!("following the table from '{}' to '{}'", args.from, args.to))?;
    answer(&args, &*world, spec, meta.distance, path.cost, path)
}

/// No path from `args.from` to `args.to` in the table: not learned yet, or,
/// in a table solved from the world's model, none in the world at all.
fn no_path(args: &Args, method: Method) -> anyhow::Error {
    let (from, to, file) = (&args.from, &args.to, args.file.display());
    match method {
        Method::Learn => anyhow::anyhow!("no path from '{from}' to '{to}' has been learned in {file}"),
        solved => anyhow::anyhow!(
            "there is no path from '{from}' to '{to}': {file} is the exact solution of its world ({})",
            solved.name()
        ),
    }
}

/// The answer to print, as text or JSON.
fn answer(
    args: &Args,
    world: &dyn Model,
    spec: &str,
    kind: DistanceKind,
    distance: f64,
    path: Walk,
) -> Result<String> {
    let answer = Answer {
        schema: "asad.query.v1",
        table: args.file.display().to_string(),
        world: spec.to_string(),
        from: args.from.clone(),
        to: args.to.clone(),
        distance: distance_json(distance, kind),
        best_action: world.action_label(path.actions[0]).into_owned(),
        path: path
            .states
            .iter()
            .map(|&s| world.state_label(s).into_owned())
            .collect(),
        path_actions: path
            .actions
            .iter()
            .map(|&a| world.action_label(a).into_owned())
            .collect(),
        path_steps: path.actions.len(),
        path_cost: distance_json(path.cost, kind),
    };
    if args.json {
        return to_json(&answer);
    }
    let mut s = String::new();
    let _ = writeln!(s, "from {} to {}", answer.from, answer.to);
    let _ = writeln!(s, "  distance     {}", distance_text(distance));
    let _ = writeln!(s, "  best action  {}", answer.best_action);
    let _ = writeln!(
        s,
        "  path         {}   ({} step{}, cost {})",
        answer.path.join(" -> "),
        answer.path_steps,
        if answer.path_steps == 1 { "" } else { "s" },
        number_text(path.cost)
    );
    let _ = writeln!(s, "  actions      {}", answer.path_actions.join(" "));
    Ok(s)
}

/// The state with `label`: a blocked cell or prohibited configuration says
/// so ([`asad::world::resolve_label`]); any other unknown label is listed
/// with some that exist.
fn label_state(world: &dyn Model, spec: &str, label: &str) -> Result<StateId> {
    match asad::world::resolve_label(world, spec, label) {
        Err(asad::Error::UnknownState(_)) => state_by_label(world, spec, label),
        r => Ok(r?),
    }
}
