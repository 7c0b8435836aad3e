//! `asad solve`: the exact all-pairs table of a world, laid out like the
//! paper's Tables 3 (shortest times) and 4 (best actions).

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use asad::baseline::{all_pairs_bfs, floyd_warshall};
use asad::persist::{self, Method, TableMeta};
use asad::table::AnyTable;
use asad::with_table;
use asad::world::{self, analysis::distance_kind_for};
use asad::{DistanceKind, Model, distance::Distance, distance::Octile};

use super::learn::check_output;
use super::{
    count_text, display_order, distance_json, distance_text, duration_text, memory_hint, number_text,
    search_name, to_json,
};

/// Worlds with more states than this get a summary unless `--full`.
const FULL_GRID_STATES: usize = 30;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[arg(help = super::WORLD_HELP, long_help = super::WORLD_LONG_HELP)]
    world: String,
    /// BFS from every goal (Dijkstra for non-unit costs), or Floyd–Warshall
    /// as in the paper's Listing 1. Both give the same table.
    #[arg(long, value_enum, default_value_t = MethodArg::Bfs)]
    method: MethodArg,
    /// Print the result as one JSON object (schema asad.solve.v1).
    #[arg(long)]
    json: bool,
    /// Save the table to FILE, for `asad query` and `asad eval`.
    #[arg(short, long, value_name = "FILE")]
    output: Option<PathBuf>,
    /// Print (or put in the JSON) the full N×N tables even for worlds of
    /// more than 30 states.
    #[arg(long)]
    full: bool,
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum MethodArg {
    Bfs,
    FloydWarshall,
}

#[derive(serde::Serialize)]
struct Report {
    schema: &'static str,
    world: String,
    method: &'static str,
    distance_type: &'static str,
    seconds: f64,
    states: Vec<String>,
    actions: Vec<String>,
    pairs: u64,
    pairs_with_path: u64,
    max_distance: serde_json::Value,
    /// `distances[from][to]`, rows and columns in `states` order.
    distances: Option<Vec<Vec<serde_json::Value>>>,
    /// `best_actions[from][to]`: an action label, or null.
    best_actions: Option<Vec<Vec<Option<String>>>>,
    saved_to: Option<String>,
}

pub fn run(args: Args, limit: u128) -> Result<String> {
    super::clash::Files::default()
        .world("world file", Some(&args.world))
        .output("-o", args.output.as_deref())
        .check()?;
    if let Some(out) = &args.output {
        check_output(out)?;
    }
    let loaded = world::load(&args.world)?;
    let w: &dyn Model = &*loaded.world;
    let method = match args.method {
        MethodArg::Bfs => Method::Bfs,
        MethodArg::FloydWarshall => Method::FloydWarshall,
    };
    let kind = distance_kind_for(w);
    let began = Instant::now();
    let table = solve(w, kind, method, limit)?;
    let seconds = began.elapsed().as_secs_f64();
    // Rows of the output, by label; `rows[i]` is the table row shown i-th.
    let rows: Vec<usize> = display_order(w, table.states())
        .into_iter()
        .map(|s| table.row_of(s).expect("a state of the table"))
        .collect();
    // `--method bfs` runs Dijkstra where costs are not all 1: say which.
    let search = match method {
        Method::Bfs if search_name(w) == "Dijkstra" => "dijkstra",
        m => m.name(),
    };
    let solved = Solved {
        w,
        table,
        kind,
        rows,
        search,
    };
    let longest = solved.longest();
    let full = args.full || solved.table.len() <= FULL_GRID_STATES;
    let report = solved.report(&loaded.source.spec, method, seconds, &longest, full, &args);

    let mut saved = None;
    if let Some(path) = &args.output {
        let meta = TableMeta::new(w, loaded.source.clone(), method, &solved.table);
        let bytes = super::learn::save_or_rescue(
            "table",
            path,
            |p| with_table!(&solved.table, t => persist::save_table(p, &meta, t, None)),
        )?;
        saved = Some(bytes);
    }
    if args.json {
        return to_json(&report);
    }
    let mut s = solved.text(&report, &longest, full);
    if let (Some(p), Some(bytes)) = (&args.output, saved) {
        let _ = writeln!(s, "table saved to {} ({bytes} bytes)", p.display());
    }
    Ok(s)
}

/// The exact table of `w` by `method`, in the distance type `kind`.
fn solve(w: &dyn Model, kind: DistanceKind, method: Method, limit: u128) -> Result<AnyTable> {
    Ok(match (kind, method) {
        (DistanceKind::U16, Method::FloydWarshall) => {
            floyd_warshall::<u16, _>(w, limit).map_err(memory_hint)?.into()
        }
        (DistanceKind::U32, Method::FloydWarshall) => {
            floyd_warshall::<u32, _>(w, limit).map_err(memory_hint)?.into()
        }
        (DistanceKind::F64, Method::FloydWarshall) => {
            floyd_warshall::<f64, _>(w, limit).map_err(memory_hint)?.into()
        }
        (DistanceKind::U16, _) => all_pairs_bfs::<u16, _>(w, limit).map_err(memory_hint)?.into(),
        (DistanceKind::U32, _) => all_pairs_bfs::<u32, _>(w, limit).map_err(memory_hint)?.into(),
        (DistanceKind::F64, _) => all_pairs_bfs::<f64, _>(w, limit).map_err(memory_hint)?.into(),
        (DistanceKind::Octile, Method::FloydWarshall) => {
            floyd_warshall::<Octile, _>(w, limit).map_err(memory_hint)?.into()
        }
        (DistanceKind::Octile, _) => all_pairs_bfs::<Octile, _>(w, limit).map_err(memory_hint)?.into(),
    })
}

/// Pairs with a path, and of the longest entries the first in display
/// order: `(distance, from row, to row)`.
struct Longest {
    with_path: u64,
    max: Option<(f64, usize, usize)>,
}

/// Whether entry `a` (distance, from row, to row) is the longer of two, or
/// as long and shown first.
fn later(rank: &[usize], a: (f64, usize, usize), b: (f64, usize, usize)) -> bool {
    a.0 > b.0 || (a.0 == b.0 && (rank[a.1], rank[a.2]) < (rank[b.1], rank[b.2]))
}

/// A solved world, with the order its states are shown in.
struct Solved<'a> {
    w: &'a dyn Model,
    table: AnyTable,
    kind: DistanceKind,
    /// `rows[i]` is the table row shown i-th.
    rows: Vec<usize>,
    /// The search that solved it, for people: `bfs`, `dijkstra`,
    /// `floyd-warshall`.
    search: &'static str,
}

impl Solved<'_> {
    fn label(&self, row: usize) -> String {
        self.w.state_label(self.table.states()[row]).into_owned()
    }

    fn action_label(&self, a: Option<usize>) -> Option<String> {
        a.map(|a| self.w.action_label(a).into_owned())
    }

    /// One pass in storage order (goal-major: contiguous), keeping of the
    /// longest entries the first in display order.
    fn longest(&self) -> Longest {
        let (table, n) = (&self.table, self.table.len());
        let mut rank = vec![0; n];
        for (i, &r) in self.rows.iter().enumerate() {
            rank[r] = i;
        }
        // Goal rows split over the cores: (distance, display rank of the
        // pair) orders every entry strictly, so the parts' firsts combine
        // into the first of all.
        let part = |goals: std::ops::Range<usize>| {
            with_table!(table, t => {
                let mut with_path = 0u64;
                let mut max: Option<(f64, usize, usize)> = None;
                for g in goals {
                    let (dist, _) = t.goal_row(g);
                    for (f, &d) in dist.iter().enumerate() {
                        if d.is_finite() {
                            with_path += 1;
                            let d = d.to_f64();
                            if max.is_none_or(|m| later(&rank, (d, f, g), m)) {
                                max = Some((d, f, g));
                            }
                        }
                    }
                }
                Longest { with_path, max }
            })
        };
        let parts = asad::threads::map_runs(n, part);
        parts.into_iter().fold(
            Longest {
                with_path: 0,
                max: None,
            },
            |a, b| Longest {
                with_path: a.with_path + b.with_path,
                max: match (a.max, b.max) {
                    (Some(x), Some(y)) => Some(if later(&rank, y, x) { y } else { x }),
                    (x, y) => x.or(y),
                },
            },
        )
    }

    fn report(
        &self,
        spec: &str,
        method: Method,
        seconds: f64,
        longest: &Longest,
        full: bool,
        args: &Args,
    ) -> Report {
        let (w, table, rows, kind) = (self.w, &self.table, &self.rows, self.kind);
        let n = table.len();
        Report {
            schema: "asad.solve.v1",
            world: spec.to_string(),
            method: method.name(),
            distance_type: kind.name(),
            seconds,
            states: rows.iter().map(|&r| self.label(r)).collect(),
            actions: (0..w.action_count())
                .map(|a| w.action_label(a).into_owned())
                .collect(),
            pairs: (n * n) as u64,
            pairs_with_path: longest.with_path,
            max_distance: longest
                .max
                .map_or(serde_json::Value::Null, |(d, _, _)| distance_json(d, kind)),
            distances: full.then(|| {
                rows.iter()
                    .map(|&f| {
                        rows.iter()
                            .map(|&t| distance_json(table.get_f64(f, t), kind))
                            .collect()
                    })
                    .collect()
            }),
            best_actions: full.then(|| {
                rows.iter()
                    .map(|&f| {
                        rows.iter()
                            .map(|&t| self.action_label(table.best(f, t)))
                            .collect()
                    })
                    .collect()
            }),
            saved_to: args.output.as_ref().map(|p| p.display().to_string()),
        }
    }

    /// The text form of `report`, without the line about a saved table.
    fn text(&self, report: &Report, longest: &Longest, full: bool) -> String {
        let (table, rows) = (&self.table, &self.rows);
        let n = table.len();
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{}: {}, {}, solved by {} in {} ({} distances)",
            report.world,
            count_text(n as u64, "state", "states"),
            count_text(report.actions.len() as u64, "action", "actions"),
            self.search,
            duration_text(report.seconds),
            report.distance_type
        );
        let _ = writeln!(
            s,
            "  pairs with a path  {} of {}",
            longest.with_path, report.pairs
        );
        if let Some((d, f, t)) = longest.max {
            let _ = writeln!(
                s,
                "  longest entry      {} ({} to {})",
                number_text(d),
                self.label(f),
                self.label(t)
            );
        }
        if full {
            let _ = writeln!(
                s,
                "\nshortest time (rows: from, columns: to; the diagonal is the shortest cycle; ∞: no path)"
            );
            grid(&mut s, &report.states, |i, j| {
                distance_text(table.get_f64(rows[i], rows[j]))
            });
            let _ = writeln!(s, "\nbest first action (-: none)");
            grid(&mut s, &report.states, |i, j| {
                self.action_label(table.best(rows[i], rows[j]))
                    .unwrap_or_else(|| "-".to_string())
            });
        } else {
            let _ = writeln!(s, "  ({n}×{n} tables not shown: pass --full to print them)");
        }
        s
    }
}

/// An N×N grid with labels as row and column headers, right-aligned columns;
/// `cell(i, j)` is the entry in row `i` and column `j` of the grid.
fn grid(s: &mut String, labels: &[String], cell: impl Fn(usize, usize) -> String) {
    let n = labels.len();
    let cells: Vec<Vec<String>> = (0..n).map(|f| (0..n).map(|t| cell(f, t)).collect()).collect();
    let row_w = labels.iter().map(|l| l.chars().count()).max().unwrap_or(0);
    let col_w: Vec<usize> = (0..n)
        .map(|t| {
            cells
                .iter()
                .map(|r| r[t].chars().count())
                .chain([labels[t].chars().count()])
                .max()
                .unwrap_or(1)
        })
        .collect();
    let _ = write!(s, "  {:row_w$}", "");
    for (t, l) in labels.iter().enumerate() {
        let _ = write!(s, "  {:>w$}", l, w = col_w[t]);
    }
    s.push('\n');
    for (f, row) in cells.iter().enumerate() {
        let _ = write!(s, "  {:<row_w$}", labels[f]);
        for (t, c) in row.iter().enumerate() {
            let _ = write!(s, "  {:>w$}", c, w = col_w[t]);
        }
        s.push('\n');
    }
}
