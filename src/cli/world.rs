//! `asad world`: what a world is made of.

use std::fmt::Write as _;

use anyhow::Result;
use asad::Model;
use asad::baseline::diameter;
use asad::world::analysis::{distance_kind_for, strongly_connected_components};
use asad::world::grid::Moves;
use asad::world::{self as lib_world, BUILTIN_WORLDS, CostKind, Layout, LoadedWorld, StateId};

use super::{display_order, number_text, to_json};

/// Worlds with more states than this have their transitions listed only
/// with `--transitions`.
const LIST_STATES: usize = 30;
/// Worlds with more states than this get a diameter only with `--diameter`:
/// it costs one search per state.
const DIAMETER_STATES: usize = 5000;
/// Component sizes shown in text output.
const SHOWN_COMPONENTS: usize = 10;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[arg(
        help = concat!("The world: ", super::world_forms_brief!(), "; without it, lists the built-in worlds"),
        long_help = concat!("The world, one of:\n", super::world_forms!(), "\nWithout it, lists the built-in worlds.")
    )]
    world: Option<String>,
    /// Print the description as one JSON object (schema asad.world.v1).
    #[arg(long)]
    json: bool,
    /// List every transition, also for worlds of more than 30 states.
    #[arg(long)]
    transitions: bool,
    /// Compute the diameter also for worlds of more than 5000 states
    /// (one search per state: O(N²·A)).
    #[arg(long)]
    diameter: bool,
}

#[derive(serde::Serialize)]
struct Transition {
    from: String,
    action: String,
    to: String,
    cost: f64,
}

#[derive(serde::Serialize)]
struct Components {
    count: usize,
    strongly_connected: bool,
    /// Largest first.
    sizes: Vec<usize>,
}

#[derive(serde::Serialize)]
struct DiameterJson {
    length: f64,
    from: String,
    to: String,
}

/// The cells behind a grid or arm world.
#[derive(serde::Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
enum Geometry {
    Grid {
        width: usize,
        height: usize,
        cells: usize,
        free: usize,
        prohibited: usize,
        moves: u8,
        wraps: bool,
    },
    Arm {
        /// Cells of joint 1 (rows of the configuration space) and joint 2.
        joint_cells: [usize; 2],
        configurations: usize,
        free: usize,
        prohibited: usize,
        joints_wrap: [bool; 2],
        obstacles: usize,
    },
}

fn geometry(w: &dyn Model) -> Option<Geometry> {
    match w.layout() {
        Layout::Grid(g) => Some(Geometry::Grid {
            width: g.width(),
            height: g.height(),
            cells: g.width() * g.height(),
            free: g.free_count(),
            prohibited: g.width() * g.height() - g.free_count(),
            moves: match g.moves() {
                Moves::Four => 4,
                Moves::Octile => 8,
            },
            wraps: g.wraps(),
        }),
        Layout::Arm(a) => {
            let (n1, n2) = a.resolution();
            let joints = a.scene().joints;
            Some(Geometry::Arm {
                joint_cells: [n1, n2],
                configurations: n1 * n2,
                free: a.free_count(),
                prohibited: n1 * n2 - a.free_count(),
                joints_wrap: [joints[0].wraps(), joints[1].wraps()],
                obstacles: a.scene().obstacles.len(),
            })
        }
        _ => None,
    }
}

#[derive(serde::Serialize)]
struct Report {
    schema: &'static str,
    world: String,
    source: &'static str,
    states: usize,
    /// Grid or configuration-space dimensions and prohibited cells; `null`
    /// for graphs.
    geometry: Option<Geometry>,
    state_labels: Option<Vec<String>>,
    actions: Vec<String>,
    transitions_count: u64,
    transitions: Option<Vec<Transition>>,
    cost_kind: &'static str,
    max_cost: Option<f64>,
    distance_type: &'static str,
    components: Components,
    diameter_computed: bool,
    diameter: Option<DiameterJson>,
}

#[derive(serde::Serialize)]
struct Builtins {
    schema: &'static str,
    builtin_worlds: &'static [&'static str],
}

pub fn run(args: Args) -> Result<String> {
    let Some(spec) = &args.world else {
        return builtins(args.json);
    };
    let loaded = lib_world::load(spec)?;
    let report = describe(&loaded, &args);
    if args.json {
        return to_json(&report);
    }
    Ok(text(&report))
}

/// The list of built-in worlds, for `asad world` without a world.
fn builtins(json: bool) -> Result<String> {
    if json {
        return to_json(&Builtins {
            schema: "asad.worlds.v1",
            builtin_worlds: BUILTIN_WORLDS,
        });
    }
    Ok(format!(
        "built-in worlds: {}\n(or give the path of a world file: a graph, one 'FROM ACTION TO [COST]' per line; a Moving AI .map; an arm scene .toml)\n",
        BUILTIN_WORLDS.join(", ")
    ))
}

/// Everything `asad world` reports about a world.
fn describe(loaded: &LoadedWorld, args: &Args) -> Report {
    let w: &dyn Model = &*loaded.world;
    let n = w.state_count();
    let a_count = w.action_count();
    let label = |s: StateId| w.state_label(s).into_owned();
    let list = args.transitions || n <= LIST_STATES;
    let all: Vec<StateId> = (0..n as StateId).collect();
    let order = if list { display_order(w, &all) } else { all };
    let (cost_kind, max_cost) = match w.cost_kind() {
        CostKind::Unit => ("unit", Some(1.0)),
        CostKind::Integer { max } => ("integer", Some(max as f64)),
        _ => ("real", None),
    };
    let comps = strongly_connected_components(w);
    let mut sizes = comps.sizes.clone();
    sizes.sort_unstable_by(|a, b| b.cmp(a));
    let compute_diameter = args.diameter || n <= DIAMETER_STATES;
    let diam = if compute_diameter { diameter(w) } else { None };
    Report {
        schema: "asad.world.v1",
        world: loaded.source.spec.clone(),
        source: if loaded.source.text.is_some() {
            "file"
        } else {
            "built-in"
        },
        states: n,
        geometry: geometry(w),
        state_labels: list.then(|| order.iter().map(|&s| label(s)).collect()),
        actions: (0..a_count).map(|a| w.action_label(a).into_owned()).collect(),
        transitions_count: (n * a_count) as u64,
        transitions: list.then(|| {
            order
                .iter()
                .flat_map(|&s| (0..a_count).map(move |a| (s, a)))
                .map(|(s, a)| {
                    let step = w.step(s, a);
                    Transition {
                        from: label(s),
                        action: w.action_label(a).into_owned(),
                        to: label(step.to),
                        cost: step.cost,
                    }
                })
                .collect()
        }),
        cost_kind,
        max_cost,
        distance_type: distance_kind_for(w).name(),
        components: Components {
            count: comps.count(),
            strongly_connected: comps.is_strongly_connected(),
            sizes,
        },
        diameter_computed: compute_diameter,
        diameter: diam.map(|d| DiameterJson {
            length: d.length,
            from: label(d.from),
            to: label(d.to),
        }),
    }
}

/// The text form of a report.
fn text(report: &Report) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "world {} ({})", report.world, report.source);
    let _ = writeln!(s, "  states         {}", report.states);
    if let Some(g) = &report.geometry {
        geometry_text(&mut s, g);
    }
    let _ = writeln!(
        s,
        "  actions        {}: {}",
        report.actions.len(),
        report.actions.join(", ")
    );
    let _ = writeln!(s, "  transitions    {}", report.transitions_count);
    let _ = writeln!(
        s,
        "  costs          {}",
        match report.max_cost {
            Some(_) if report.cost_kind == "unit" => "unit (every action takes 1)".to_string(),
            Some(m) => format!("integer, at most {}", number_text(m)),
            None => "real".to_string(),
        }
    );
    let _ = writeln!(s, "  distance type  {}", report.distance_type);
    components_text(&mut s, &report.components);
    diameter_text(&mut s, report.diameter.as_ref(), report.diameter_computed);
    transitions_text(&mut s, report.transitions.as_deref());
    s
}

/// The grid or configuration-space line.
fn geometry_text(s: &mut String, geometry: &Geometry) {
    match geometry {
        Geometry::Grid {
            width,
            height,
            cells,
            prohibited,
            moves,
            wraps,
            ..
        } => {
            let _ = writeln!(
                s,
                "  grid           {width} x {height} cells, {prohibited} of {cells} prohibited, {moves}-connected{}",
                if *wraps { ", torus" } else { "" }
            );
        }
        Geometry::Arm {
            joint_cells: [n1, n2],
            configurations,
            prohibited,
            joints_wrap,
            obstacles,
            ..
        } => {
            let _ = writeln!(
                s,
                "  configurations {n1} x {n2} (joint 1 x joint 2), {prohibited} of {configurations} prohibited, {obstacles} obstacle{}, {}",
                if *obstacles == 1 { "" } else { "s" },
                match joints_wrap {
                    [true, true] => "both joints wrap (a torus)",
                    [false, false] => "both joints have limits",
                    [true, false] => "joint 1 wraps, joint 2 has limits",
                    [false, true] => "joint 1 has limits, joint 2 wraps",
                }
            );
        }
    }
}

/// The strongly connected components line.
fn components_text(s: &mut String, c: &Components) {
    let shown: Vec<String> = c
        .sizes
        .iter()
        .take(SHOWN_COMPONENTS)
        .map(|x| x.to_string())
        .collect();
    let _ = writeln!(
        s,
        "  components     {} strongly connected (sizes {}{}){}",
        c.count,
        shown.join(", "),
        if c.count > SHOWN_COMPONENTS { ", …" } else { "" },
        if c.strongly_connected {
            ": every state reaches every other"
        } else {
            ": a walk that leaves a component never returns to it"
        }
    );
}

/// The diameter line: its length and ends, or why there is none.
fn diameter_text(s: &mut String, diameter: Option<&DiameterJson>, computed: bool) {
    match (diameter, computed) {
        (Some(d), _) => {
            let _ = writeln!(
                s,
                "  diameter       {} ({} to {})",
                number_text(d.length),
                d.from,
                d.to
            );
        }
        (None, true) => {
            let _ = writeln!(s, "  diameter       none (no state reaches another)");
        }
        (None, false) => {
            let _ = writeln!(
                s,
                "  diameter       not computed for more than {DIAMETER_STATES} states (pass --diameter)"
            );
        }
    }
}

/// The transitions in the graph-file format, so that the listing can be
/// read back; or why they are not listed.
fn transitions_text(s: &mut String, transitions: Option<&[Transition]>) {
    match transitions {
        Some(ts) => {
            let _ = writeln!(s, "\n# transitions: FROM ACTION TO [COST]");
            for t in ts {
                let _ = write!(s, "{} {} {}", t.from, t.action, t.to);
                if t.cost != 1.0 {
                    let _ = write!(s, " {}", t.cost);
                }
                s.push('\n');
            }
        }
        None => {
            let _ = writeln!(
                s,
                "  (transitions not listed for more than {LIST_STATES} states: pass --transitions)"
            );
        }
    }
}
