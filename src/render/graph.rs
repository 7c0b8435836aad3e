//! A graph world drawn as a graph: states on a circle, transitions as
//! labelled arrows, the path's arrows turquoise.

use std::collections::BTreeMap;
use std::f64::consts::TAU;

use super::frame::{Frame, Swatch};
use super::text::{self, Align, LINE};
use super::{
    FREE, GOAL, INK, Image, Options, PATH, Picture, PixelMap, Rgb, Route, START, number, route_lines,
};
use crate::error::{Error, Result};
use crate::world::{Model, StateId};

/// Graphs with more states than this are refused: the drawing would be a
/// hairball.
pub(crate) const MAX_GRAPH_STATES: usize = 60;

const EDGE: [u8; 3] = [120, 124, 140];

pub(super) fn draw(world: &dyn Model, route: Option<&Route>, options: &Options) -> Result<Picture> {
    let n = world.state_count();
    if n > MAX_GRAPH_STATES {
        return Err(Error::Picture(format!(
            "world '{}' is a graph of {n} states, more than the {MAX_GRAPH_STATES} that draw readably; pictures of bigger worlds exist for grids, maps and arms",
            options.name
        )));
    }
    let size = options.size as f64;
    let (pos, node_r) = place_states(world, size);
    let edges = transitions(world);
    let on_path: Vec<(StateId, StateId)> = match route.map(|r| &r.path) {
        Some(Ok(p)) => p.states.windows(2).map(|w| (w[0], w[1])).collect(),
        _ => Vec::new(),
    };
    let frame = Frame {
        title: format!(
            "{}: graph of {n} state{}, {} action{}",
            options.name,
            if n == 1 { "" } else { "s" },
            world.action_count(),
            if world.action_count() == 1 { "" } else { "s" }
        ),
        lines: route_lines(world, route),
        body: (options.size, options.size),
        legend: legend(route),
        ..Frame::default()
    };
    let (mut img, origin) = frame.canvas();
    let at = |s: StateId| {
        let (x, y) = pos[s as usize];
        (origin.0 as f64 + x, origin.1 as f64 + y)
    };
    let centre = (origin.0 as f64 + size / 2.0, origin.1 as f64 + size / 2.0);
    let label_size = (node_r * 0.6).clamp(10.0, 14.0);
    let mut labels = Vec::new();
    for (&(s, t), acts) in &edges {
        let highlighted = on_path.contains(&(s, t));
        let pen = if highlighted { (PATH, 4.0) } else { (EDGE, 1.6) };
        let label = acts.join(", ");
        let (x, y) = if s == t {
            draw_loop(&mut img, at(s), centre, node_r, pen)
        } else {
            draw_arrow(&mut img, (at(s), at(t)), node_r, edges.contains_key(&(t, s)), pen)
        };
        labels.push((label, x, y));
    }
    draw_states(&mut img, world, route, &at, node_r);
    for (label, x, y) in labels {
        text::draw(
            &mut img,
            &label,
            x,
            y - label_size * LINE / 2.0,
            label_size,
            INK,
            Align::Center,
        );
    }
    frame.decorate(&mut img);
    Ok(Picture {
        image: img,
        map: PixelMap::None,
    })
}

/// Each state's place in a drawing `size` pixels wide: in label order
/// around a circle, the first at the top; and the radius of a node.
fn place_states(world: &dyn Model, size: f64) -> (Vec<(f64, f64)>, f64) {
    let n = world.state_count();
    let mut order: Vec<StateId> = (0..n as StateId).collect();
    order.sort_by_key(|&s| world.state_label(s).into_owned());
    let mut pos = vec![(0.0, 0.0); n];
    let ring = size * 0.36;
    for (k, &s) in order.iter().enumerate() {
        let t = -TAU / 4.0 + TAU * k as f64 / n as f64;
        pos[s as usize] = (size / 2.0 + ring * t.cos(), size / 2.0 + ring * t.sin());
    }
    let node_r = (ring * (TAU / n as f64 / 2.0).sin() * 0.55).clamp(8.0, size * 0.06);
    (pos, node_r)
}

/// Transitions grouped by (from, to), with their action labels (and costs
/// other than 1).
fn transitions(world: &dyn Model) -> BTreeMap<(StateId, StateId), Vec<String>> {
    let mut edges: BTreeMap<(StateId, StateId), Vec<String>> = BTreeMap::new();
    for s in 0..world.state_count() as StateId {
        for a in 0..world.action_count() {
            let step = world.step(s, a);
            let mut label = world.action_label(a).into_owned();
            if step.cost != 1.0 {
                label = format!("{label} ({})", number(step.cost));
            }
            edges.entry((s, step.to)).or_default().push(label);
        }
    }
    edges
}

/// The legend: states and transitions, and the route's marks.
fn legend(route: Option<&Route>) -> Vec<(Swatch, String)> {
    let mut legend = vec![
        (Swatch::Fill(FREE), "state".to_string()),
        (Swatch::Line(EDGE), "transition (its actions)".into()),
    ];
    if let Some(r) = route {
        legend.push((Swatch::Fill(START), "start".into()));
        legend.push((Swatch::Fill(GOAL), "goal".into()));
        if r.path.is_ok() {
            legend.push((Swatch::Line(PATH), "path".into()));
        }
    }
    legend
}

/// Draws a transition from the node at `a` to itself: a loop outside the
/// node, away from the `centre`, in `pen` (colour, width). Returns where its
/// label goes.
fn draw_loop(img: &mut Image, a: (f64, f64), centre: (f64, f64), node_r: f64, pen: (Rgb, f64)) -> (f64, f64) {
    let (color, width) = pen;
    let (dx, dy) = (a.0 - centre.0, a.1 - centre.1);
    let len = dx.hypot(dy).max(1e-9);
    let (ux, uy) = (dx / len, dy / len);
    let lr = node_r * 0.7;
    let (lx, ly) = (a.0 + ux * (node_r + lr * 0.6), a.1 + uy * (node_r + lr * 0.6));
    img.stroke_circle(lx, ly, lr, width, color, 1.0);
    (lx + ux * (lr + 10.0), ly + uy * (lr + 10.0))
}

/// Draws a transition between the nodes at `ends` as an arrow in `pen`
/// (colour, width), off to its side when the `two_way` reverse transition
/// exists too. Returns where its label goes.
fn draw_arrow(
    img: &mut Image,
    (a, b): ((f64, f64), (f64, f64)),
    node_r: f64,
    two_way: bool,
    pen: (Rgb, f64),
) -> (f64, f64) {
    let (color, width) = pen;
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len = dx.hypot(dy);
    let (ux, uy) = (dx / len, dy / len);
    // Both directions of a pair get their own side.
    let off = if two_way { node_r * 0.35 } else { 0.0 };
    let (px, py) = (-uy * off, ux * off);
    let start = (a.0 + ux * node_r + px, a.1 + uy * node_r + py);
    let tip = (b.0 - ux * (node_r + 1.0) + px, b.1 - uy * (node_r + 1.0) + py);
    let head = 7.0 + width * 1.5;
    let base = (tip.0 - ux * head, tip.1 - uy * head);
    img.stroke_segment(start, base, width, color, 1.0);
    img.fill_convex(
        &[
            tip,
            (base.0 - uy * head * 0.5, base.1 + ux * head * 0.5),
            (base.0 + uy * head * 0.5, base.1 - ux * head * 0.5),
        ],
        color,
        1.0,
    );
    let m = (
        start.0 + (tip.0 - start.0) * 0.35,
        start.1 + (tip.1 - start.1) * 0.35,
    );
    let side = if off > 0.0 { 1.0 } else { 0.6 };
    (m.0 - uy * 11.0 * side, m.1 + ux * 11.0 * side)
}

/// Draws every state as a labelled node at `at(state)`: the goal yellow, the
/// start green, the others light blue.
fn draw_states(
    img: &mut Image,
    world: &dyn Model,
    route: Option<&Route>,
    at: &dyn Fn(StateId) -> (f64, f64),
    node_r: f64,
) {
    for s in 0..world.state_count() as StateId {
        let (x, y) = at(s);
        let fill = match route {
            Some(r) if r.to == s => GOAL,
            Some(r) if r.from == s => START,
            _ => FREE,
        };
        img.fill_circle(x, y, node_r + 1.5, INK, 1.0);
        img.fill_circle(x, y, node_r, fill, 1.0);
        let name = world.state_label(s);
        let fs = (node_r * 0.9).clamp(9.0, 20.0);
        let name = text::fit(&name, fs, (2.0 * node_r) as u32);
        text::draw(img, &name, x, y - fs * LINE / 2.0, fs, INK, Align::Center);
    }
}
