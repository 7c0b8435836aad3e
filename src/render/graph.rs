//! A graph world drawn as a graph: states on a circle, transitions as
//! labelled arrows, the path's arrows turquoise.

use std::collections::BTreeMap;
use std::f64::consts::TAU;

use super::frame::{Frame, Swatch};
use super::text::{self, Align, LINE};
use super::{FREE, GOAL, INK, Options, PATH, Picture, PixelMap, Route, START, number, route_lines};
use crate::error::{Error, Result};
use crate::world::{Model, StateId};

/// Graphs with more states than this are refused: the drawing would be a
/// hairball.
pub(crate) const MAX_GRAPH_STATES: usize = 60;

const EDGE: [u8; 3] = [120, 124, 140];

pub(super) fn draw(world: &dyn Model, route: Option<&Route>, options: &Options) -> Result<Picture> {
    let n = world.state_count();
    if n > MAX_GRAPH_STATES {
        return Err(Error::Invalid(format!(
            "world '{}' is a graph of {n} states, more than the {MAX_GRAPH_STATES} that draw readably; pictures of bigger worlds exist for grids, maps and arms",
            options.name
        )));
    }
    let size = options.size as f64;
    // States in label order around the circle, the first at the top.
    let mut order: Vec<StateId> = (0..n as StateId).collect();
    order.sort_by_key(|&s| world.state_label(s).into_owned());
    let mut pos = vec![(0.0, 0.0); n];
    let ring = size * 0.36;
    for (k, &s) in order.iter().enumerate() {
        let t = -TAU / 4.0 + TAU * k as f64 / n as f64;
        pos[s as usize] = (size / 2.0 + ring * t.cos(), size / 2.0 + ring * t.sin());
    }
    let node_r = (ring * (TAU / n as f64 / 2.0).sin() * 0.55).clamp(8.0, size * 0.06);

    // Transitions grouped by (from, to), with their action labels.
    let mut edges: BTreeMap<(StateId, StateId), Vec<String>> = BTreeMap::new();
    for s in 0..n as StateId {
        for a in 0..world.action_count() {
            let step = world.step(s, a);
            let mut label = world.action_label(a).into_owned();
            if step.cost != 1.0 {
                label = format!("{label} ({})", number(step.cost));
            }
            edges.entry((s, step.to)).or_default().push(label);
        }
    }
    let on_path: Vec<(StateId, StateId)> = match route.map(|r| &r.path) {
        Some(Ok(p)) => p.states.windows(2).map(|w| (w[0], w[1])).collect(),
        _ => Vec::new(),
    };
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
    let frame = Frame {
        title: format!(
            "{}: graph of {n} states, {} actions",
            options.name,
            world.action_count()
        ),
        lines: route_lines(world, route),
        body: (options.size, options.size),
        legend,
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
        let (color, width) = if highlighted { (PATH, 4.0) } else { (EDGE, 1.6) };
        let label = acts.join(", ");
        let (a, b) = (at(s), at(t));
        if s == t {
            // A loop outside the node, away from the centre.
            let (dx, dy) = (a.0 - centre.0, a.1 - centre.1);
            let len = dx.hypot(dy).max(1e-9);
            let (ux, uy) = (dx / len, dy / len);
            let lr = node_r * 0.7;
            let (lx, ly) = (a.0 + ux * (node_r + lr * 0.6), a.1 + uy * (node_r + lr * 0.6));
            img.stroke_circle(lx, ly, lr, width, color, 1.0);
            labels.push((label, lx + ux * (lr + 10.0), ly + uy * (lr + 10.0)));
            continue;
        }
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len = dx.hypot(dy);
        let (ux, uy) = (dx / len, dy / len);
        // Both directions of a pair get their own side.
        let off = if edges.contains_key(&(t, s)) {
            node_r * 0.35
        } else {
            0.0
        };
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
        labels.push((label, m.0 - uy * 11.0 * side, m.1 + ux * 11.0 * side));
    }
    for s in 0..n as StateId {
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
        text::draw(&mut img, &name, x, y - fs * LINE / 2.0, fs, INK, Align::Center);
    }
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
