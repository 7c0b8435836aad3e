//! `asad render`: a PNG picture of a world and a path, or (`--animate`) a
//! GIF of the agent walking it.

use std::fmt::Write as _;
use std::io::Read as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use asad::compress::CompressedTable;
use asad::persist::mapped::MappedTable;
use asad::render::{self, Options, Route, View};
use asad::world::{self as lib_world, Layout, StateId};
use asad::{Model, exploit};

use super::learn::check_file;
use super::{count_text, number_text, provenance, state_by_label, to_json};

#[derive(Debug, clap::Args)]
pub struct Args {
    #[arg(
        help = concat!(
            "A table file (from `learn -o` or `solve -o`; its own path is drawn), a compressed table (`.cpd`, `asad compress`; its walk is drawn) or a world (",
            super::world_forms_brief!(),
            "; an exact shortest path is drawn)"
        ),
        long_help = concat!(
            "A table file (from `learn -o` or `solve -o`: the path is the table's own, followed by exploit), ",
            "a compressed first-move table (`.cpd`, from `asad compress`: the path is its walk), ",
            "or a world (the path is an exact shortest path, BFS or Dijkstra), one of:\n",
            super::world_forms!()
        )
    )]
    input: String,
    /// Label of the path's start; give --to with it. Without both, the world
    /// is drawn without a path.
    #[arg(long, value_name = "STATE", requires = "to")]
    from: Option<String>,
    /// Label of the path's goal (the same as --from draws the shortest cycle).
    #[arg(long, value_name = "STATE", requires = "from")]
    to: Option<String>,
    /// The PNG file to write (with --animate, the GIF file). With `--view
    /// both`, the workspace picture goes beside it, named with `-workspace`
    /// added (out.png, out-workspace.png).
    #[arg(short, long, value_name = "PNG|GIF")]
    output: PathBuf,
    /// `cells`: a grid or map, an arm's configuration space (θ1 rows, θ2
    /// columns), a graph; `workspace`: an arm in its workspace; `both`: both
    /// pictures of an arm (side by side in one animation). Default: cells,
    /// or both for an animation of an arm.
    #[arg(long, value_enum)]
    view: Option<ViewArg>,
    /// For a 3-link arm (`paper-arm3`): the cell of joint 3 at which the
    /// configuration-space picture cuts the 3-torus (default: the start's,
    /// or 0); the path is projected onto the cut.
    #[arg(long, value_name = "CELL")]
    slice: Option<usize>,
    /// Write a GIF animation of the agent walking the path (one frame per
    /// step, at most 400) instead of a still picture; needs --from and --to.
    #[arg(long, requires = "from")]
    animate: bool,
    /// Side length of the drawing in pixels (title, axes and legend come on
    /// top), from 64 to 4096. Default 768, or 360 per panel for --animate.
    #[arg(long, value_name = "PX")]
    size: Option<u32>,
    /// Print what was written as one JSON object (schema asad.render.v1).
    #[arg(long)]
    json: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum ViewArg {
    /// Cells: grid, map, configuration space; or the graph.
    #[value(alias = "cspace")]
    Cells,
    /// The arm in its workspace.
    Workspace,
    /// Both pictures of an arm.
    Both,
}

#[derive(serde::Serialize)]
struct FileJson {
    path: String,
    view: &'static str,
    width: u32,
    height: u32,
}

#[derive(serde::Serialize)]
struct Report {
    schema: &'static str,
    input: String,
    input_kind: &'static str,
    world: String,
    world_kind: &'static str,
    files: Vec<FileJson>,
    /// Frames of an animation (absent for a still picture).
    #[serde(skip_serializing_if = "Option::is_none")]
    frames: Option<usize>,
    from: Option<String>,
    to: Option<String>,
    path_source: Option<String>,
    path_found: Option<bool>,
    no_path_reason: Option<String>,
    path_steps: Option<usize>,
    path_cost: Option<f64>,
}

/// Whether `input` is a table file: an existing file that starts with the
/// table magic.
fn is_table_file(input: &str) -> bool {
    let mut magic = [0u8; 8];
    std::fs::File::open(input)
        .and_then(|mut f| f.read_exact(&mut magic))
        .is_ok_and(|()| &magic == asad::persist::MAGIC)
}

/// `out.png` -> `out-workspace.png`.
fn workspace_path(output: &Path) -> PathBuf {
    let stem = output
        .file_stem()
        .map_or_else(|| "render".into(), |s| s.to_string_lossy().into_owned());
    let ext = output
        .extension()
        .map_or_else(|| "png".into(), |e| e.to_string_lossy().into_owned());
    output.with_file_name(format!("{stem}-workspace.{ext}"))
}

pub fn run(args: Args) -> Result<String> {
    let input = Path::new(&args.input);
    let workspace = matches!(args.view, Some(ViewArg::Both)).then(|| workspace_path(&args.output));
    super::clash::Files::default()
        .input("table or world", Some(input).filter(|p| p.is_file()))
        .world("world file", Some(&args.input))
        .output("-o", Some(&args.output))
        .output("the workspace picture (-o with -workspace)", workspace.as_deref())
        .check()?;
    let what = if args.animate {
        "-o takes the path of the GIF file to write"
    } else {
        "-o takes the path of the PNG file to write"
    };
    check_file(&args.output, what, "save the picture")?;
    if let (Some(ViewArg::Both), false) = (args.view, args.animate) {
        let workspace = workspace_path(&args.output);
        check_file(
            &workspace,
            "-o takes the path of the PNG file to write",
            "save the picture",
        )?;
    }
    let table = is_table_file(&args.input);
    let compressed = !table && asad::compress::is_cpd(Path::new(&args.input));
    let (world, name, file, cpd) = if compressed {
        let c = CompressedTable::open(Path::new(&args.input), true)?;
        (c.world()?, c.meta().table.world.spec.clone(), None, Some(c))
    } else {
        let (world, name, file) = load_input(&args.input, table)?;
        (world, name, file, None)
    };
    let w: &dyn Model = &*world;
    let world_kind = world_kind(w);
    let route = match (&args.from, &args.to) {
        (Some(from), Some(to)) => {
            let (f, t) = (label_state(w, &name, from)?, label_state(w, &name, to)?);
            Some(match (&file, &cpd) {
                (Some(file), _) => learned_route(w, file, &args.input, f, t, from, to)?,
                (None, Some(c)) => compressed_route(w, c, &args.input, (f, t), (from, to))?,
                (None, None) => Route::exact(w, f, t),
            })
        }
        _ => None,
    };
    let options = Options {
        name: name.clone(),
        size: args.size.unwrap_or(if args.animate {
            ANIMATION_SIZE
        } else {
            render::DEFAULT_SIZE
        }),
    };
    let mut frames = None;
    let files = if args.animate {
        let route = route.as_ref().expect("--animate requires --from and --to");
        let (file, n) = animate(&args, world_kind, &name, w, route, &options)?;
        frames = Some(n);
        vec![file]
    } else {
        draw_views(w, views(&args, world_kind, &name)?, route.as_ref(), &options)?
    };
    let path = route.as_ref().and_then(|r| r.path.as_ref().ok());
    let report = Report {
        schema: "asad.render.v1",
        input: args.input.clone(),
        input_kind: if table {
            "table"
        } else if compressed {
            "compressed table"
        } else {
            "world"
        },
        world: name,
        world_kind,
        files,
        frames,
        from: args.from.clone(),
        to: args.to.clone(),
        path_source: route.as_ref().map(|r| r.source.clone()),
        path_found: route.as_ref().map(|r| r.path.is_ok()),
        no_path_reason: route.as_ref().and_then(|r| r.path.as_ref().err().cloned()),
        path_steps: path.map(|p| p.actions.len()),
        path_cost: path.map(|p| p.cost),
    };
    if args.json {
        return to_json(&report);
    }
    Ok(report_text(w, &report, route.as_ref()))
}

/// The world to draw, its name, and the table file when `input` is one
/// (`table`); otherwise `input` is a world. The table is mapped, not read:
/// a route needs one goal row of it, and a picture of a table of gigabytes
/// should not need gigabytes of memory. (Its checksum is still verified.)
#[allow(clippy::type_complexity)]
fn load_input(
    input: &str,
    table: bool,
) -> Result<(Box<dyn Model + Send + Sync>, String, Option<MappedTable>)> {
    Ok(if table {
        let file = MappedTable::open(Path::new(input), true)?;
        let world = file.world()?;
        let name = file.meta().world.spec.clone();
        (world, name, Some(file))
    } else {
        let loaded = lib_world::load(input)?;
        (loaded.world, loaded.source.spec, None)
    })
}

/// The kind of world, as in the report.
fn world_kind(w: &dyn Model) -> &'static str {
    match w.layout() {
        Layout::Grid(_) => "grid",
        Layout::Arm(_) | Layout::Chain(_) => "arm",
        Layout::Graph(_) => "graph",
        _ => "other",
    }
}

/// Side length of each panel of an animation unless --size says otherwise:
/// an arm's two panels side by side stay under 1,000 pixels wide.
const ANIMATION_SIZE: u32 = 360;

/// Writes the animation of `route`: the file written and its frame count.
fn animate(
    args: &Args,
    world_kind: &str,
    name: &str,
    w: &dyn Model,
    route: &Route,
    options: &Options,
) -> Result<(FileJson, usize)> {
    let arm = world_kind == "arm";
    let (views, view_name): (&[View], _) = match args.view {
        None if arm => (&[View::Workspace, View::Cells], "workspace+cells"),
        Some(ViewArg::Both) if arm => (&[View::Workspace, View::Cells], "workspace+cells"),
        Some(ViewArg::Both) => bail!(
            "--view both draws an arm's configuration space and workspace, but '{name}' is a {world_kind} world; use --view cells"
        ),
        Some(ViewArg::Workspace) => (&[View::Workspace], "workspace"),
        None | Some(ViewArg::Cells) => (&[View::Cells], "cells"),
    };
    let anim = render::animate::animate(w, views, route, options)?;
    anim.save(&args.output)?;
    Ok((
        FileJson {
            path: args.output.display().to_string(),
            view: view_name,
            width: anim.width,
            height: anim.height,
        },
        anim.frames,
    ))
}

/// The pictures to draw: view, file and view name of each.
fn views(args: &Args, world_kind: &str, name: &str) -> Result<Vec<(View, PathBuf, &'static str)>> {
    Ok(match args.view.unwrap_or(ViewArg::Cells) {
        ViewArg::Cells => vec![(cells_view(args), args.output.clone(), "cells")],
        ViewArg::Workspace => vec![(View::Workspace, args.output.clone(), "workspace")],
        ViewArg::Both => {
            if world_kind != "arm" {
                bail!(
                    "--view both draws an arm's configuration space and workspace, but '{name}' is a {world_kind} world; use --view cells"
                );
            }
            vec![
                (cells_view(args), args.output.clone(), "cells"),
                (View::Workspace, workspace_path(&args.output), "workspace"),
            ]
        }
    })
}

/// The configuration-space view: cut at `--slice` if given.
fn cells_view(args: &Args) -> View {
    args.slice.map_or(View::Cells, View::Slice)
}

/// Draws and writes each picture, in order.
fn draw_views(
    w: &dyn Model,
    views: Vec<(View, PathBuf, &'static str)>,
    route: Option<&Route>,
    options: &Options,
) -> Result<Vec<FileJson>> {
    let mut files = Vec::new();
    for (view, path, view_name) in views {
        let pic = render::draw(w, view, route, options)?;
        pic.save_png(&path)?;
        files.push(FileJson {
            path: path.display().to_string(),
            view: view_name,
            width: pic.image.width(),
            height: pic.image.height(),
        });
    }
    Ok(files)
}

/// The report as text: the files written, and the path.
fn report_text(w: &dyn Model, report: &Report, route: Option<&Route>) -> String {
    let mut s = String::new();
    for f in &report.files {
        match report.frames {
            Some(n) => writeln!(
                s,
                "wrote {} (animation, {} view, {}x{} px, {})",
                f.path,
                f.view,
                f.width,
                f.height,
                count_text(n as u64, "frame", "frames")
            ),
            None => writeln!(
                s,
                "wrote {} ({} view, {}x{} px)",
                f.path, f.view, f.width, f.height
            ),
        }
        .expect("writing to a String");
    }
    if let Some(r) = route {
        let (from, to) = (w.state_label(r.from), w.state_label(r.to));
        match &r.path {
            Ok(p) => {
                let _ = writeln!(
                    s,
                    "  path {from} -> {to}: {}, cost {} ({})",
                    count_text(p.actions.len() as u64, "move", "moves"),
                    number_text(p.cost),
                    r.source
                );
            }
            Err(why) => {
                let _ = writeln!(s, "  no path from {from} to {to}: {why}; start and goal drawn");
            }
        }
    }
    s
}

/// The state with `label`; for a blocked cell or prohibited configuration,
/// an error that says so rather than only "unknown".
fn label_state(w: &dyn Model, name: &str, label: &str) -> Result<StateId> {
    if w.state_by_label(label).is_none()
        && let Some((a, b)) = label
            .split_once(',')
            .and_then(|(a, b)| Some((a.trim().parse::<usize>().ok()?, b.trim().parse::<usize>().ok()?)))
    {
        match w.layout() {
            Layout::Grid(g) if a < g.width() && b < g.height() => {
                bail!(
                    "state '{label}' is a blocked cell of world '{name}' (x {a}, y {b}): choose a free cell"
                )
            }
            Layout::Arm(arm) if a < arm.resolution().0 && b < arm.resolution().1 => {
                bail!(
                    "state '{label}' is a prohibited configuration of world '{name}' (the arm collides or leaves the workspace): choose a free one"
                )
            }
            _ => {}
        }
    }
    state_by_label(w, name, label)
}

/// The route a table file gives: exploit's walk, or why there is none.
/// A table that contradicts itself is an error, not a missing path.
fn learned_route(
    w: &dyn Model,
    t: &MappedTable,
    input: &str,
    from: StateId,
    to: StateId,
    from_label: &str,
    to_label: &str,
) -> Result<Route> {
    let source = format!("table {input}, {}", provenance(t.meta()));
    let unvisited = [(from, from_label), (to, to_label)]
        .into_iter()
        .find(|&(s, _)| t.row_of(s).is_none());
    let path = if let Some((_, label)) = unvisited {
        Err(format!("'{label}' was never visited while the table was made"))
    } else if !t
        .get_f64(t.row_of(from).expect("checked"), t.row_of(to).expect("checked"))?
        .is_finite()
    {
        Err("the table has learned no path".to_string())
    } else {
        Ok(exploit::walk(w, t, from, to)
            .with_context(|| format!("following the table from '{from_label}' to '{to_label}'"))?)
    };
    Ok(Route {
        from,
        to,
        path,
        source,
    })
}

/// The route a compressed first-move table gives: its walk, or why there
/// is none.
fn compressed_route(
    w: &dyn Model,
    table: &CompressedTable,
    input: &str,
    (from, to): (StateId, StateId),
    (from_label, to_label): (&str, &str),
) -> Result<Route> {
    let source = format!("compressed table {input}, {}", provenance(&table.meta().table));
    let unvisited = [(from, from_label), (to, to_label)]
        .into_iter()
        .find(|&(s, _)| table.row_of(s).is_none());
    let path = if let Some((_, label)) = unvisited {
        Err(format!("'{label}' was never visited while the table was made"))
    } else if table.next_action(from, to)?.is_none() {
        Err("the table has learned no path".to_string())
    } else {
        Ok(table
            .walk(w, from, to)
            .with_context(|| format!("following the table from '{from_label}' to '{to_label}'"))?)
    };
    Ok(Route {
        from,
        to,
        path,
        source,
    })
}
