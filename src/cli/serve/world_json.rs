//! What `/api/world` answers: what the page needs to draw the world, for a
//! fixed world (its layout) and for one that changes (the initial world's
//! geometry, and which of the states exist now).

use asad::Model;
use asad::rng::SeededRng;
use asad::world::arm::{Obstacle, Scene};
use asad::world::changing::ChangingWorld;
use asad::world::{ArmWorld, GridWorld, Layout, StateId};
use rand::SeedableRng;
use serde_json::{Value, json};

/// The geometry of a world that changes: the initial world's, which every
/// version shares (the grid's size, the arm's links and resolution).
pub enum Geometry {
    Grid(GridWorld),
    Arm(ArmWorld),
    /// A graph: drawn from its transitions, as they are.
    Graph,
}

impl Geometry {
    /// The geometry of `w`, if it can change (a grid, map, arm scene or
    /// graph file).
    pub fn of(w: &dyn Model) -> Option<Geometry> {
        match w.layout() {
            Layout::Grid(g) => Some(Geometry::Grid(g.clone())),
            Layout::Arm(a) => Some(Geometry::Arm(a.clone())),
            Layout::Graph(_) => Some(Geometry::Graph),
            _ => None,
        }
    }
}

/// `a,b` as two numbers: the label of a grid's cell (`x,y`) or of an arm's
/// configuration (`i,j`).
pub fn parse_pair(label: &str) -> Option<(usize, usize)> {
    let (a, b) = label.split_once(',')?;
    Some((a.trim().parse().ok()?, b.trim().parse().ok()?))
}

/// A state's cell (grids: `[y, x]`) or configuration (arms: `[i, j]`),
/// from its label: a changing world's ids are not the initial world's.
fn cell_of_label(w: &dyn Model, s: StateId) -> [usize; 2] {
    let (a, b) = parse_pair(&w.state_label(s)).unwrap_or((0, 0));
    [a, b]
}

/// What the page needs to draw the world (schema `asad.serve.world.v1`).
/// `seed`: the `--seed` whose start state a learning walk begins in
/// (`start`).
pub fn world_json(w: &dyn Model, name: &str, mode: &str, seed: u64) -> Value {
    let n = w.state_count();
    let mut v = head(w, name, mode, seed);
    match w.layout() {
        Layout::Grid(g) => {
            let (cols, rows) = (g.width(), g.height());
            let free: String = (0..rows)
                .flat_map(|r| (0..cols).map(move |c| (r, c)))
                .map(|(r, c)| if g.is_free(c, r) { '1' } else { '0' })
                .collect();
            let place: Vec<[usize; 2]> = (0..n as StateId)
                .map(|s| {
                    let (x, y) = g.cell_of(s);
                    [y, x]
                })
                .collect();
            grid_cells(&mut v, rows, cols, free, place);
        }
        Layout::Arm(a) => {
            let (n1, n2) = a.resolution();
            let free: String = (0..n1)
                .flat_map(|i| (0..n2).map(move |j| (i, j)))
                .map(|(i, j)| if a.is_free(i, j) { '1' } else { '0' })
                .collect();
            let place: Vec<[usize; 2]> = (0..n as StateId)
                .map(|s| {
                    let (i, j) = a.config_of(s);
                    [i, j]
                })
                .collect();
            arm_cells(&mut v, a, a.scene(), free, place);
        }
        _ => graph(&mut v, w),
    }
    v
}

/// [`world_json`] for a world that changes: the cells that are free now,
/// the obstacles where they are now.
pub fn changing_json(cw: &ChangingWorld, geometry: &Geometry, name: &str, mode: &str, seed: u64) -> Value {
    let n = cw.state_count();
    let mut v = head(cw, name, mode, seed);
    let place: Vec<[usize; 2]> = (0..n as StateId).map(|s| cell_of_label(cw, s)).collect();
    let mask = |rows: usize, cols: usize, at: &dyn Fn([usize; 2]) -> usize| {
        let mut free = vec![b'0'; rows * cols];
        for (s, &p) in place.iter().enumerate() {
            if cw.is_present(s as StateId) && at(p) < free.len() {
                free[at(p)] = b'1';
            }
        }
        String::from_utf8(free).expect("ASCII")
    };
    match geometry {
        Geometry::Grid(g) => {
            let (cols, rows) = (g.width(), g.height());
            // Grid labels are x,y: place is [y, x].
            let place: Vec<[usize; 2]> = place.iter().map(|&[x, y]| [y, x]).collect();
            let free = mask(rows, cols, &|[x, y]| y * cols + x);
            grid_cells(&mut v, rows, cols, free, place);
        }
        Geometry::Arm(a) => {
            let (n1, n2) = a.resolution();
            let free = mask(n1, n2, &|[i, j]| i * n2 + j);
            let scene = cw.scene().unwrap_or(a.scene());
            arm_cells(&mut v, a, scene, free, place);
        }
        Geometry::Graph => graph(&mut v, cw),
    }
    v["changeable"] = json!(true);
    v
}

fn head(w: &dyn Model, name: &str, mode: &str, seed: u64) -> Value {
    let n = w.state_count();
    let labels: Vec<_> = (0..n as StateId).map(|s| w.state_label(s)).collect();
    let actions: Vec<_> = (0..w.action_count()).map(|a| w.action_label(a as _)).collect();
    let start = w.start_state(&mut SeededRng::seed_from_u64(seed));
    json!({
        "schema": "asad.serve.world.v1",
        "name": name,
        "mode": mode,
        "states": n,
        "actions": actions,
        "labels": labels,
        "start": w.state_label(start),
    })
}

fn grid_cells(v: &mut Value, rows: usize, cols: usize, free: String, place: Vec<[usize; 2]>) {
    v["kind"] = json!("grid");
    v["cells"] = json!({"rows": rows, "cols": cols, "free": free, "place": place,
        "row_label": "y (row)", "col_label": "x (column)"});
}

fn arm_cells(v: &mut Value, a: &ArmWorld, sc: &Scene, free: String, place: Vec<[usize; 2]>) {
    let (n1, n2) = a.resolution();
    let poses: Vec<[f64; 4]> = place
        .iter()
        .map(|&[i, j]| {
            let [_, e, t] = a.forward(i, j);
            [e.x, e.y, t.x, t.y]
        })
        .collect();
    let obstacles: Vec<Value> = sc
        .obstacles
        .iter()
        .filter_map(|o| match o {
            Obstacle::Circle { center, radius } => Some(json!({"circle": [center.x, center.y, radius]})),
            Obstacle::Rectangle(r) => Some(json!({"polygon": [
                [r.min.x, r.min.y], [r.max.x, r.min.y], [r.max.x, r.max.y], [r.min.x, r.max.y]
            ]})),
            Obstacle::Polygon(ps) => {
                Some(json!({"polygon": ps.iter().map(|p| [p.x, p.y]).collect::<Vec<_>>()}))
            }
            #[allow(unreachable_patterns)]
            _ => None,
        })
        .collect();
    v["kind"] = json!("arm");
    v["cells"] = json!({"rows": n1, "cols": n2, "free": free, "place": place,
        "row_label": "θ1, joint 1 (cell)", "col_label": "θ2, joint 2 (cell)"});
    v["arm"] = json!({
        "base": [sc.base.x, sc.base.y],
        "links": sc.links,
        "workspace": [sc.workspace.min.x, sc.workspace.min.y, sc.workspace.max.x, sc.workspace.max.y],
        "obstacles": obstacles,
        "poses": poses,
    });
}

fn graph(v: &mut Value, w: &dyn Model) {
    let n = w.state_count();
    let edges: Vec<[StateId; 2]> = (0..n as StateId)
        .flat_map(|s| (0..w.action_count()).map(move |a| (s, a)))
        .map(|(s, a)| [s, w.step(s, a as _).to])
        .filter(|[a, b]| a != b)
        .collect();
    v["kind"] = json!("graph");
    v["edges"] = json!(edges);
}
