//! `asad compress`: a table (or a world's exact table, solved goal by goal)
//! as a compressed first-move table (`.cpd`).

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use asad::Model;
use asad::compress::{self, Compressed, FirstMoves};
use asad::persist::mapped::MappedTable;
use asad::world::{self, analysis::distance_kind_for};

use super::learn::check_file;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// A table file written by `asad learn -o` or `asad solve -o` (or a
    /// checkpoint), read through its memory map in blocks of sources.
    #[arg(required_unless_present = "world")]
    table: Option<PathBuf>,
    /// Instead of a table file: the exact table of WORLD, source by source
    /// (forward BFS, or Dijkstra where costs differ, from where each
    /// source's actions lead), never holding the table: the same file as
    /// `solve -o` then `compress`, for worlds whose table would not fit.
    #[arg(long, conflicts_with = "table", value_name = "WORLD")]
    world: Option<String>,
    /// The compressed table to write (atomically).
    #[arg(short, long, value_name = "FILE.cpd")]
    output: PathBuf,
    /// Store any optimal first move where several are (by the table's
    /// distances), chosen to make runs long, instead of the table's own:
    /// a much smaller file whose walks cost what the table's cost but may
    /// take other, equally short, paths. The world may have at most 63
    /// actions.
    #[arg(long)]
    any_optimal: bool,
    /// Use at most T threads to search the sources of --world. [default: the number of cores]
    #[arg(long, value_name = "T", requires = "world")]
    threads: Option<usize>,
    /// Print the summary as one JSON object (schema asad.compress.v1).
    #[arg(long)]
    json: bool,
}

#[derive(serde::Serialize)]
struct Report {
    schema: &'static str,
    input: String,
    world: String,
    states: usize,
    order: &'static str,
    /// `table` (the table's own first moves) or `any-optimal`.
    first_moves: &'static str,
    runs: u64,
    runs_per_row: f64,
    bytes: u64,
    bytes_per_pair: f64,
    /// Bytes of the uncompressed table file (the table it came from, or the
    /// one `solve -o` would write).
    table_bytes: u64,
    seconds: f64,
    saved_to: String,
}

pub fn run(args: Args) -> Result<String> {
    super::clash::Files::default()
        .input("table", args.table.as_deref())
        .world("world file", args.world.as_deref())
        .output("-o", Some(&args.output))
        .check()?;
    check_output(&args.output)?;
    let began = Instant::now();
    let moves = if args.any_optimal {
        FirstMoves::AnyOptimal
    } else {
        FirstMoves::Table
    };
    let (compressed, input, table_bytes) = match (&args.table, &args.world) {
        (Some(path), _) => {
            let table = MappedTable::open(path, true)?;
            let world = table.world()?;
            let c = compress::compress_mapped(&table, &*world, path, moves)?;
            let bytes = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
            (c, path.display().to_string(), bytes)
        }
        (None, Some(spec)) => {
            match args.threads {
                Some(0) => bail!("--threads 0: expected a number of threads, 1 or more"),
                Some(t) => asad::threads::set_max_threads(t),
                None => asad::threads::set_max_threads(asad::threads::cores()),
            }
            let loaded = world::load(spec)?;
            let w: &dyn Model = &*loaded.world;
            let kind = distance_kind_for(w);
            let c = compress::compress_world(w, loaded.source.clone(), kind, moves)
                .with_context(|| format!("solving and compressing world '{spec}'"))?;
            let bytes = table_file_bytes(&c);
            (c, format!("world {}", loaded.source.spec), bytes)
        }
        (None, None) => bail!("a table file (or --world WORLD) is needed"),
    };
    let bytes = super::learn::save_or_rescue("compressed table", &args.output, |p| compressed.save(p))?;
    let report = report(
        &compressed,
        input,
        bytes,
        table_bytes,
        began.elapsed().as_secs_f64(),
        &args,
    );
    if args.json {
        return super::to_json(&report);
    }
    Ok(text(&report))
}

/// Fails early when the `.cpd` could not be written.
pub(super) fn check_output(out: &std::path::Path) -> Result<()> {
    check_file(
        out,
        "-o takes the path of the .cpd file to write",
        "save the compressed table",
    )
}

/// The bytes of the table file the compressed table stands for: its
/// distances and actions, row ids, header and framing (as `persist` writes).
fn table_file_bytes(c: &Compressed) -> u64 {
    let n = c.ids.len() as u64;
    let width = asad::with_distance!(c.meta.table.distance, D => <D as asad::Distance>::BYTES) as u64;
    let header = serde_json::to_vec(&c.meta.table).map_or(0, |h| h.len() as u64);
    16 + header + n * n * (width + 1) + 4 * n + 4
}

fn report(c: &Compressed, input: String, bytes: u64, table_bytes: u64, seconds: f64, args: &Args) -> Report {
    let n = c.ids.len();
    let pairs = (n as f64) * (n as f64);
    Report {
        schema: "asad.compress.v1",
        input,
        world: c.meta.table.world.spec.clone(),
        states: n,
        order: match c.meta.order {
            compress::Order::Dfs => "dfs",
            compress::Order::Hilbert => "hilbert",
            _ => "rows",
        },
        first_moves: match c.meta.first_moves {
            FirstMoves::AnyOptimal => "any-optimal",
            _ => "table",
        },
        runs: c.meta.runs,
        runs_per_row: c.meta.runs as f64 / n.max(1) as f64,
        bytes,
        bytes_per_pair: bytes as f64 / pairs.max(1.0),
        table_bytes,
        seconds,
        saved_to: args.output.display().to_string(),
    }
}

fn text(r: &Report) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "compressed {} ({} states, world {})",
        r.input, r.states, r.world
    );
    let _ = writeln!(
        s,
        "  runs            {} ({:.1} per row, order {}, first moves: {})",
        r.runs, r.runs_per_row, r.order, r.first_moves
    );
    let _ = writeln!(
        s,
        "  size            {} bytes, {:.4} bytes per pair ({:.1}x smaller than the {}-byte table file)",
        r.bytes,
        r.bytes_per_pair,
        r.table_bytes as f64 / r.bytes.max(1) as f64,
        r.table_bytes
    );
    let _ = writeln!(s, "  time            {}", super::duration_text(r.seconds));
    let _ = writeln!(s, "saved to {}", r.saved_to);
    s
}
