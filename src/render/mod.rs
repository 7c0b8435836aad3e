//! Pictures (PNG) of worlds and paths, in the style of the paper's Figures 3
//! and 4, and a line-plot helper.
//!
//! - A grid or Moving AI map, or an arm's **configuration space** (θ1 as
//!   rows, θ2 as columns): free cells light blue, prohibited cells dark
//!   blue, the start green, the goal yellow and the path turquoise
//!   (Figures 3 and 4b). See [`View::Cells`].
//! - An arm's **workspace**: obstacles turquoise, the arm yellow, drawn at
//!   each pose along the path, faint at the start and solid at the goal, the
//!   start pose green (Figure 4a). See [`View::Workspace`].
//! - A graph world: its states on a circle, transitions as arrows, the path
//!   highlighted.
//! - [`plot::line_plot`]: curves with a legend, optionally on a logarithmic
//!   x axis (learning curves).
//!
//! Every picture has a title saying what is shown (the world, the path's
//! ends and length, where the path came from), axis labels where there are
//! axes, and a legend.
//!
//! Cells are painted as pixel blocks, a few pixels per cell, so a 256 × 256
//! map is as quick to draw as a 10 × 10 grid; maps of more than
//! [`Options::size`] cells on a side are shown at one pixel per block of
//! cells, coloured by the fraction of free cells in the block.
//!
//! # Examples
//! ```
//! use asad::render::{self, Options, Route, View};
//! let w = asad::world::load("grid:10x10:0.2:7").unwrap().world;
//! let (from, to) = (w.state_by_label("0,0").unwrap(), w.state_by_label("9,9").unwrap());
//! let route = Route::exact(&*w, from, to);
//! let pic = render::draw(&*w, View::Cells, Some(&route), &Options::new("grid:10x10:0.2:7")).unwrap();
//! let (x, y) = pic.cell_pixel(0, 0).unwrap(); // row 0, column 0: the start
//! assert_eq!(pic.image.pixel(x, y), render::START);
//! ```

pub mod animate;
mod canvas;
mod cspace;
mod frame;
mod graph;
pub mod plot;
mod text;
mod workspace;

use std::path::Path;

pub use canvas::{Image, Rgb};

use crate::error::{Error, Result};
use crate::exploit;
use crate::world::arm::Point;
use crate::world::{Layout, Model, StateId, World};

/// Free cells and configurations: light blue.
pub const FREE: Rgb = [166, 206, 240];
/// Prohibited cells and configurations: dark blue.
pub const PROHIBITED: Rgb = [22, 44, 112];
/// The start: green.
pub const START: Rgb = [44, 170, 72];
/// The goal: yellow.
pub const GOAL: Rgb = [250, 212, 30];
/// The path: turquoise.
pub const PATH: Rgb = [40, 196, 184];
/// The agent where it is now, in a frame of an animation: magenta.
pub const AGENT: Rgb = [200, 30, 150];
/// Where a path wraps around a torus (a joint without limits, a `:wrap`
/// grid), leaving the drawing at one edge and coming back at the opposite
/// one: a red disc on each edge.
pub const WRAP: Rgb = [214, 39, 40];
/// Obstacles in the workspace view: turquoise.
pub const OBSTACLE: Rgb = [40, 196, 184];
/// The arm in the workspace view: yellow.
pub const ARM: Rgb = [240, 190, 10];
/// The arm's reach in the workspace view (the circle its tip sweeps when
/// stretched out): light grey.
pub const REACH: Rgb = [200, 202, 210];
/// The inside of the workspace rectangle.
pub const WORKSPACE: Rgb = [242, 243, 246];
/// The picture's background.
pub const BACKGROUND: Rgb = [255, 255, 255];
/// Text, axes and outlines.
pub const INK: Rgb = [34, 34, 40];

/// Default side length of a picture's drawing area, in pixels.
pub const DEFAULT_SIZE: u32 = 768;

/// Which picture of a world to draw.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum View {
    /// The cells: a grid or map, or an arm's configuration space (θ1 rows,
    /// θ2 columns). For a graph world, the graph.
    Cells,
    /// An arm in its workspace with the obstacles; arm worlds only.
    Workspace,
    /// A 3-link arm's configuration space cut at joint 3's cell (θ1 rows,
    /// θ2 columns), with the path projected onto it. [`Cells`](View::Cells)
    /// of a 3-link arm is the cut through the route's start (or cell 0).
    Slice(usize),
}

/// A start and goal, and the path between them if one is known.
#[derive(Clone, Debug, PartialEq)]
pub struct Route {
    /// Where the path starts.
    pub from: StateId,
    /// Where it ends (`from` again for a shortest cycle).
    pub to: StateId,
    /// The path, or why there is none: start and goal are drawn either way.
    pub path: std::result::Result<exploit::Path, String>,
    /// Where the path comes from, shown in the title (`exact shortest path
    /// (BFS)`, `learned table t.asad …`).
    pub source: String,
}

impl Route {
    /// The exact shortest path from `from` to `to` by
    /// [`shortest_path`](crate::baseline::shortest_path), or "unreachable".
    pub fn exact<W: Model + ?Sized>(world: &W, from: StateId, to: StateId) -> Route {
        let method = match world.cost_kind() {
            crate::world::CostKind::Unit => "BFS",
            _ => "Dijkstra",
        };
        Route {
            from,
            to,
            path: crate::baseline::shortest_path(world, from, to)
                .ok_or_else(|| "the goal cannot be reached from the start".to_string()),
            source: format!("exact shortest path ({method})"),
        }
    }
}

/// How to draw.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// The world's name in the title (its spec, say).
    pub name: String,
    /// Side length of the drawing area in pixels (the longer side, for
    /// drawings that are not square); title, axes and legend come on top.
    /// From 64 to 4096.
    pub size: u32,
}

impl Options {
    /// Options with `name` and [`DEFAULT_SIZE`].
    pub fn new(name: &str) -> Self {
        Options {
            name: name.to_string(),
            size: DEFAULT_SIZE,
        }
    }
}

/// A drawn picture and where the world's cells and points landed in it.
#[derive(Clone, Debug)]
pub struct Picture {
    /// The pixels.
    pub image: Image,
    map: PixelMap,
}

/// Where the world lies in a picture.
#[derive(Clone, Copy, Debug)]
enum PixelMap {
    /// Cells: `cell_px` pixels per cell, or one pixel per `cells_per_px`
    /// cells on a side.
    Cells {
        origin: (u32, u32),
        rows: usize,
        cols: usize,
        cell_px: u32,
        cells_per_px: u32,
    },
    /// A plane, y up: `min` is the bottom-left corner of the drawing.
    Plane {
        origin: (u32, u32),
        min: Point,
        max: Point,
        scale: f64,
    },
    /// No coordinates (a graph).
    None,
}

impl Picture {
    /// The pixel at the centre of cell `(row, col)`: for a grid `row` is y
    /// and `col` is x; for an arm's configuration space `row` is joint 1's
    /// cell i and `col` joint 2's cell j. `None` for a cell outside the
    /// world or a picture without cells.
    pub fn cell_pixel(&self, row: usize, col: usize) -> Option<(u32, u32)> {
        match self.map {
            PixelMap::Cells {
                origin,
                rows,
                cols,
                cell_px,
                cells_per_px,
            } if row < rows && col < cols => {
                let (k, s) = (cells_per_px as usize, cell_px);
                Some((
                    origin.0 + (col / k) as u32 * s + s / 2,
                    origin.1 + (row / k) as u32 * s + s / 2,
                ))
            }
            _ => None,
        }
    }

    /// The pixel showing workspace point `p`; `None` outside the drawing or
    /// in a picture without a workspace.
    pub fn point_pixel(&self, p: Point) -> Option<(u32, u32)> {
        match self.map {
            PixelMap::Plane {
                origin,
                min,
                max,
                scale,
            } if (min.x..=max.x).contains(&p.x) && (min.y..=max.y).contains(&p.y) => Some((
                origin.0 + ((p.x - min.x) * scale) as u32,
                origin.1 + ((max.y - p.y) * scale) as u32,
            )),
            _ => None,
        }
    }

    /// Writes the picture as a PNG file, atomically (see
    /// [`Image::save_png`]).
    ///
    /// # Errors
    /// [`Error::Io`] naming the path when it cannot be written.
    pub fn save_png(&self, path: &Path) -> Result<()> {
        self.image.save_png(path)
    }
}

/// Draws `world` (and `route`, if given) as `view`.
///
/// # Errors
/// [`Error::Picture`] when the view does not suit the world (a workspace
/// view of a grid or a graph; a world that is neither a grid, an arm nor a
/// graph), when `route` names a state the world does not have, or when
/// `options.size` is outside 64..=4096.
///
/// # Complexity
/// O(cells + pixels) for cells; O(pixels · poses) at worst for the
/// workspace, in practice the pixels each pose covers.
pub fn draw(world: &dyn Model, view: View, route: Option<&Route>, options: &Options) -> Result<Picture> {
    draw_at(world, view, route, None, options)
}

/// [`draw`], or with `at` a frame of an animation: the agent at index `at`
/// of the route's path.
fn draw_at(
    world: &dyn Model,
    view: View,
    route: Option<&Route>,
    at: Option<usize>,
    options: &Options,
) -> Result<Picture> {
    text::ensure_font()?;
    if !(64..=4096).contains(&options.size) {
        return Err(Error::Picture(format!(
            "picture size {} px is outside 64..=4096",
            options.size
        )));
    }
    if let Some(r) = route {
        let n = world.state_count();
        for s in [r.from, r.to] {
            if s as usize >= n {
                return Err(Error::Picture(format!(
                    "state id {s} is not in world '{}' ({n} states)",
                    options.name
                )));
            }
        }
    }
    match (world.layout(), view) {
        (Layout::Grid(g), View::Cells) => Ok(cspace::grid(g, route, at, options)),
        (Layout::Arm(a), View::Cells) => Ok(cspace::arm(a, route, at, options)),
        (Layout::Arm(a), View::Workspace) => Ok(workspace::draw(a, route, at, options)),
        (Layout::Graph(_), View::Cells) if at.is_some() => Err(Error::Picture(format!(
            "world '{}' is a graph: animations exist for grids, maps and arms",
            options.name
        ))),
        (Layout::Graph(_), View::Cells) => graph::draw(world, route, options),
        (Layout::Chain(a), View::Workspace) => Ok(workspace::draw_chain(a, route, at, options)),
        (Layout::Chain(a), View::Cells | View::Slice(_)) => {
            let joints = &a.scene().joints;
            if joints.len() != 3 {
                return Err(Error::Picture(format!(
                    "world '{}' has {} joints: configuration-space pictures of chains exist for 3 joints (a slice at one θ3); draw its workspace instead",
                    options.name,
                    joints.len()
                )));
            }
            let k = match view {
                View::Slice(k) => k,
                _ => route.map_or(0, |r| a.config_of(r.from)[2]),
            };
            if k >= joints[2].cells {
                return Err(Error::Picture(format!(
                    "slice θ3 cell {k} is not a cell of world '{}' (joint 3 has {} cells)",
                    options.name, joints[2].cells
                )));
            }
            Ok(cspace::chain_slice(a, k, route, at, options))
        }
        (_, View::Slice(_)) => Err(Error::Picture(format!(
            "a slice cuts a 3-link arm's configuration space (paper-arm3), and world '{}' is not one: draw its cells instead",
            options.name
        ))),
        (Layout::Grid(_) | Layout::Graph(_), View::Workspace) => Err(Error::Picture(format!(
            "world '{}' has no workspace view: only arm worlds (paper-arm, .toml scenes) do; draw its cells instead",
            options.name
        ))),
        _ => Err(Error::Picture(format!(
            "cannot draw world '{}': pictures exist for grids (grid:…), Moving AI maps (.map), arm scenes (paper-arm, .toml) and graphs",
            options.name
        ))),
    }
}

/// `18`, `24.14`: at most two decimals.
pub(crate) fn number(x: f64) -> String {
    if x.fract() == 0.0 && x.abs() < 1e15 {
        return format!("{x:.0}");
    }
    let s = format!("{x:.2}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// The title lines about a route: its ends and length, and its source.
pub(crate) fn route_lines(world: &dyn World, route: Option<&Route>) -> Vec<String> {
    let Some(r) = route else {
        return Vec::new();
    };
    let (from, to) = (world.state_label(r.from), world.state_label(r.to));
    let first = match &r.path {
        Ok(p) => {
            let moves = p.actions.len();
            format!(
                "path {from} → {to}: length {} ({moves} move{})",
                number(p.cost),
                if moves == 1 { "" } else { "s" }
            )
        }
        Err(why) => format!("no path from {from} to {to}: {why}"),
    };
    vec![first, format!("from: {}", r.source)]
}

/// The title line of a frame of an animation: `step 12 of 52: at 9,31`.
pub(crate) fn step_line(world: &dyn World, route: &Route, k: usize) -> Option<String> {
    let p = route.path.as_ref().ok()?;
    let moves = p.actions.len();
    let k = k.min(moves);
    Some(format!(
        "step {k} of {moves}: at {}",
        world.state_label(p.states[k]),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_short() {
        assert_eq!(number(18.0), "18");
        assert_eq!(number(24.142135), "24.14");
        assert_eq!(number(2.5), "2.5");
    }

    #[test]
    fn bad_requests_are_refused() {
        let w = crate::world::load("grid:4x4:0:1").unwrap().world;
        let e = draw(&*w, View::Workspace, None, &Options::new("grid:4x4:0:1")).unwrap_err();
        assert!(e.to_string().contains("no workspace view"), "{e}");
        let mut o = Options::new("g");
        o.size = 10;
        assert!(
            draw(&*w, View::Cells, None, &o)
                .unwrap_err()
                .to_string()
                .contains("64..=4096")
        );
        let route = Route {
            from: 0,
            to: 99,
            path: Err("x".into()),
            source: "test".into(),
        };
        let e = draw(&*w, View::Cells, Some(&route), &Options::new("g")).unwrap_err();
        assert!(e.to_string().contains("state id 99"), "{e}");
    }
}
