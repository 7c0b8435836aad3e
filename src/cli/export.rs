//! `asad export`: a table file as NumPy arrays and JSON labels.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use asad::export::export_npy;
use asad::persist;

use super::to_json;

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
    let (file, _, _world) = persist::load_all(&args.file, limit)?;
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
        "exported {} ({} states) to {}:",
        args.file.display(),
        out.states,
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
