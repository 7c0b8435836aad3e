//! Cell pictures: grids, Moving AI maps and arm configuration spaces
//! (the paper's Figures 3 and 4b).

use super::frame::{Axis, Frame, Swatch, nice_step, ticks_between};
use super::{
    AGENT, FREE, GOAL, INK, Image, Options, PATH, PROHIBITED, Picture, PixelMap, Rgb, Route, START, WRAP,
    route_lines, step_line,
};
use crate::world::arm::{ArmWorld, ChainArm, JointRange};
use crate::world::grid::{GridWorld, Moves};
use crate::world::{Model, StateId};

/// The largest a cell is drawn, in pixels: a 4 × 4 world need not fill a
/// whole picture.
const MAX_CELL_PX: u32 = 64;
/// Cells at least this big are drawn with a thin gap between them.
const GAP_FROM_PX: u32 = 8;
/// Cells smaller than this get the start and goal marked by a disc too,
/// and the path drawn as a line through cell centres.
const MARK_BELOW_PX: u32 = 10;
const GAP: [u8; 3] = [250, 251, 253];

/// A rectangle of cells, each free or not, and where states sit on it.
struct Cells<'a> {
    rows: usize,
    cols: usize,
    free: &'a dyn Fn(usize, usize) -> bool,
    /// `(row, col)` of a state.
    place: &'a dyn Fn(StateId) -> (usize, usize),
    /// The world, for state labels.
    world: &'a dyn Model,
}

/// What the axes say: label and, per axis, `value(index) = v0 + dv·index`
/// and how to print a tick value.
struct AxisSpec {
    label: String,
    v0: f64,
    dv: f64,
    /// Extent of the values for choosing a tick step.
    range: f64,
    /// Only these steps, if given (degrees).
    steps: &'static [f64],
    unit: &'static str,
    /// A joint axis: ticks show the cell index too, `45° (8)`.
    cells: bool,
    /// The axis wraps around (a joint without limits): a last tick, at 360°
    /// from the first cell, where the torus closes.
    wraps: bool,
}

impl AxisSpec {
    fn index(label: &str, n: usize) -> Self {
        AxisSpec {
            label: label.to_string(),
            v0: 0.0,
            dv: 1.0,
            range: n.saturating_sub(1) as f64,
            steps: &[],
            unit: "",
            cells: false,
            wraps: false,
        }
    }

    /// `label` names the joint; the axis adds what its ticks show.
    fn joint(label: &str, range: JointRange, n: usize) -> Self {
        let (v0, dv, extent, wraps) = match range {
            JointRange::Wrap { offset } => (offset.to_degrees(), 360.0 / n as f64, 360.0, true),
            JointRange::Limits { lo, hi } => {
                let (lo, hi) = (lo.to_degrees(), hi.to_degrees());
                (lo, (hi - lo) / (n - 1).max(1) as f64, hi - lo, false)
            }
        };
        AxisSpec {
            label: format!("{label}: degrees (cell index)"),
            v0,
            dv,
            range: extent,
            steps: &[1.0, 2.0, 5.0, 10.0, 15.0, 30.0, 45.0, 90.0, 180.0],
            unit: "°",
            cells: true,
            wraps,
        }
    }

    /// The cell index at value `v`, if `v` falls on a cell's centre.
    fn cell_at(&self, v: f64) -> Option<usize> {
        let i = (v - self.v0) / self.dv;
        ((i - i.round()).abs() < 1e-6 && i > -0.5).then(|| i.round() as usize)
    }

    /// Tick values and the cells they fall on, for `n` cells: of the round
    /// steps, the first that gives at most about 8 ticks, each on a cell
    /// (so that a tick's degrees and index are both exact); failing that,
    /// ticks at round cell indices.
    fn tick_values(&self, n: usize) -> Vec<(f64, f64)> {
        let hi = self.v0 + self.dv * n.saturating_sub(1) as f64;
        let at_index = |v: f64| ((v - self.v0) / self.dv, v);
        if self.steps.is_empty() {
            let step = nice_step(self.range, 10).max(1.0);
            return ticks_between(self.v0, hi, step)
                .into_iter()
                .map(at_index)
                .collect();
        }
        let rough = self.range / 8.0;
        let on_cells = self.steps.iter().filter(|&&s| s >= rough).find_map(|&s| {
            let ticks = ticks_between(self.v0, hi, s);
            ticks.iter().all(|&v| self.cell_at(v).is_some()).then_some(ticks)
        });
        match on_cells {
            Some(ticks) => ticks.into_iter().map(at_index).collect(),
            None => {
                let step = nice_step(n.saturating_sub(1) as f64, 8).max(1.0);
                ticks_between(0.0, n.saturating_sub(1) as f64, step)
                    .into_iter()
                    .map(|i| (i, self.v0 + self.dv * i))
                    .collect()
            }
        }
    }

    /// Tick pixel positions (cell centres) for `n` cells of `cell_px`
    /// pixels, `cells_per_px` cells per pixel.
    fn axis(&self, n: usize, cell_px: u32, cells_per_px: u32) -> Axis {
        let px = cell_px as f64 / cells_per_px as f64;
        let label = |i: f64, v: f64| {
            let shown = if v == 0.0 { 0.0 } else { v };
            let value = format!("{}{}", super::number(shown), self.unit);
            if self.cells {
                format!("{value} ({})", i.round())
            } else {
                value
            }
        };
        let mut ticks: Vec<(f64, String)> = self
            .tick_values(n)
            .into_iter()
            .map(|(i, v)| ((i + 0.5) * px, label(i, v)))
            .collect();
        if self.wraps {
            // Cell n is cell 0 again: the torus closes half a cell past the
            // drawing's edge.
            let v = self.v0 + 360.0;
            ticks.push((
                (n as f64 + 0.5) * px,
                format!("{}{}", super::number(v), self.unit),
            ));
        }
        Axis {
            label: self.label.clone(),
            ticks,
        }
    }
}

/// Draws a grid or map.
///
/// `at`, for a frame of an animation: the index in the route's path of the
/// state the agent is in; the path is drawn up to there and the agent marked.
pub(super) fn grid(g: &GridWorld, route: Option<&Route>, at: Option<usize>, options: &Options) -> Picture {
    let (w, h) = (g.width(), g.height());
    let prohibited = w * h - g.free_count();
    let moves = match g.moves() {
        Moves::Four => "4-connected",
        Moves::Octile => "8-connected (octile)",
    };
    let title = format!(
        "{}: {w} × {h} grid, {moves}{}, {prohibited} of {} cells prohibited",
        options.name,
        if g.wraps() { ", torus" } else { "" },
        w * h
    );
    let cells = Cells {
        rows: h,
        cols: w,
        free: &|r, c| g.is_free(c, r),
        place: &|s| {
            let (x, y) = g.cell_of(s);
            (y, x)
        },
        world: g,
    };
    draw(
        &cells,
        title,
        AxisSpec::index("x (column)", w),
        AxisSpec::index("y (row)", h),
        route,
        at,
        options,
        "free cell",
        "prohibited cell",
    )
}

/// Draws an arm's configuration space.
/// (`at` as for [`grid`]).
pub(super) fn arm(a: &ArmWorld, route: Option<&Route>, at: Option<usize>, options: &Options) -> Picture {
    let (n1, n2) = a.resolution();
    let joints = a.scene().joints;
    let prohibited = n1 * n2 - a.free_count();
    let title = format!(
        "{}: configuration space, {n1} × {n2} (θ1 rows, θ2 columns), {prohibited} of {} prohibited",
        options.name,
        n1 * n2
    );
    let cells = Cells {
        rows: n1,
        cols: n2,
        free: &|i, j| a.is_free(i, j),
        place: &|s| a.config_of(s),
        world: a,
    };
    draw(
        &cells,
        title,
        AxisSpec::joint("θ2, joint 2 (relative to link 1)", joints[1].range, n2),
        AxisSpec::joint("θ1, joint 1", joints[0].range, n1),
        route,
        at,
        options,
        "free configuration",
        "prohibited (collision)",
    )
}

/// Draws a 3-link arm's configuration space cut at joint 3's cell `k`
/// (θ1 rows, θ2 columns): the configurations free at that θ3, and the
/// route's path projected onto the plane (its θ3 may change on the way).
pub(super) fn chain_slice(
    a: &ChainArm,
    k: usize,
    route: Option<&Route>,
    at: Option<usize>,
    options: &Options,
) -> Picture {
    let joints = &a.scene().joints;
    let (n1, n2) = (joints[0].cells, joints[1].cells);
    let free = |i: usize, j: usize| a.state_at(&[i, j, k]).is_some();
    let prohibited = (0..n1)
        .flat_map(|i| (0..n2).map(move |j| (i, j)))
        .filter(|&(i, j)| !free(i, j))
        .count();
    let title = format!(
        "{}: configuration space at θ3 = {:.1}° (cell {k} of {}), {n1} × {n2} (θ1 rows, θ2 columns), {prohibited} of {} prohibited{}",
        options.name,
        joints[2].angle(k).to_degrees(),
        joints[2].cells,
        n1 * n2,
        if route.is_some() { "; path projected" } else { "" }
    );
    let cells = Cells {
        rows: n1,
        cols: n2,
        free: &free,
        place: &|s| {
            let c = a.config_of(s);
            (c[0], c[1])
        },
        world: a,
    };
    draw(
        &cells,
        title,
        AxisSpec::joint("θ2, joint 2 (relative to link 1)", joints[1].range, n2),
        AxisSpec::joint("θ1, joint 1", joints[0].range, n1),
        route,
        at,
        options,
        "free configuration",
        "prohibited (collision)",
    )
}

#[allow(clippy::too_many_arguments)]
fn draw(
    cells: &Cells<'_>,
    title: String,
    x_spec: AxisSpec,
    y_spec: AxisSpec,
    route: Option<&Route>,
    at: Option<usize>,
    options: &Options,
    free_name: &str,
    prohibited_name: &str,
) -> Picture {
    let (rows, cols) = (cells.rows, cells.cols);
    let (cell_px, k) = cell_size(rows.max(cols) as u32, options.size);
    let (bw, bh) = (
        (cols as u32).div_ceil(k) * cell_px,
        (rows as u32).div_ceil(k) * cell_px,
    );
    let wraps = route
        .map(|r| wrap_steps(cells, k as usize, r))
        .unwrap_or_default();
    let mut legend = legend(free_name, prohibited_name, route);
    if !wraps.is_empty() {
        legend.push((Swatch::Fill(WRAP), "path wraps around".into()));
    }
    let mut lines = route_lines(cells.world, route);
    if let (Some(r), Some(k)) = (route, at) {
        legend.push((Swatch::Fill(AGENT), "the agent".into()));
        lines.extend(step_line(cells.world, r, k));
    }
    let frame = Frame {
        title,
        lines,
        body: (bw, bh),
        x_axis: Some(x_spec.axis(cols, cell_px, k)),
        y_axis: Some(y_spec.axis(rows, cell_px, k)),
        legend,
        outline: true,
    };
    let (mut img, origin) = frame.canvas();
    let s = cell_px as i64;
    let gap = cell_px >= GAP_FROM_PX;
    let blocks = Blocks {
        cells,
        origin: (origin.0 as i64, origin.1 as i64),
        s,
        inner: if gap { s - 1 } else { s },
        k: k as usize,
    };
    if gap {
        img.fill_rect(blocks.origin.0, blocks.origin.1, bw as i64, bh as i64, GAP);
    }
    paint_cells(&mut img, &blocks);
    if let Some(r) = route {
        paint_route(&mut img, &blocks, r, at, cell_px);
    }
    frame.decorate(&mut img);
    // On top of the outline, small enough to leave the tick labels be.
    if let Some(r) = route {
        let ends = [blocks.of(r.from), blocks.of(r.to)];
        paint_wraps(&mut img, &blocks, &wraps, cell_px, ends);
    }
    Picture {
        image: img,
        map: PixelMap::Cells {
            origin,
            rows,
            cols,
            cell_px,
            cells_per_px: k,
        },
    }
}

/// Pixels per cell and cells per pixel for the longest side of `longest`
/// cells in a drawing of `size` pixels: whole pixels per cell up to
/// [`MAX_CELL_PX`], or one pixel per block of cells.
fn cell_size(longest: u32, size: u32) -> (u32, u32) {
    if longest <= size {
        ((size / longest).clamp(1, MAX_CELL_PX), 1)
    } else {
        (1, longest.div_ceil(size))
    }
}

/// The legend: free and prohibited cells, and the route's marks.
fn legend(free_name: &str, prohibited_name: &str, route: Option<&Route>) -> Vec<(Swatch, String)> {
    let mut legend = vec![
        (Swatch::Fill(FREE), free_name.to_string()),
        (Swatch::Fill(PROHIBITED), prohibited_name.to_string()),
    ];
    if let Some(r) = route {
        legend.push((Swatch::Fill(START), "start".into()));
        legend.push((Swatch::Fill(GOAL), "goal".into()));
        if r.path.is_ok() {
            legend.push((Swatch::Fill(PATH), "path".into()));
        }
    }
    legend
}

/// Where blocks of `k × k` cells land in the picture: block `(br, bc)` is
/// `s` pixels on a side from `origin`, of which `inner` are painted (the
/// rest is the gap between cells).
struct Blocks<'a> {
    cells: &'a Cells<'a>,
    origin: (i64, i64),
    s: i64,
    inner: i64,
    k: usize,
}

impl Blocks<'_> {
    /// The block holding `state`.
    fn of(&self, state: StateId) -> (usize, usize) {
        let (r, c) = (self.cells.place)(state);
        (r / self.k, c / self.k)
    }

    /// The pixel at the centre of a block.
    fn centre(&self, (br, bc): (usize, usize)) -> (f64, f64) {
        (
            self.origin.0 as f64 + (bc as f64 + 0.5) * self.s as f64,
            self.origin.1 as f64 + (br as f64 + 0.5) * self.s as f64,
        )
    }

    /// Paints a block in `color`.
    fn fill(&self, img: &mut Image, (br, bc): (usize, usize), color: Rgb) {
        img.fill_rect(
            self.origin.0 + bc as i64 * self.s,
            self.origin.1 + br as i64 * self.s,
            self.inner,
            self.inner,
            color,
        );
    }
}

/// Paints every block: the free fraction of its cells.
fn paint_cells(img: &mut Image, blocks: &Blocks<'_>) {
    let (cells, ku) = (blocks.cells, blocks.k);
    let (rows, cols) = (cells.rows, cells.cols);
    for br in 0..rows.div_ceil(ku) {
        for bc in 0..cols.div_ceil(ku) {
            let (mut free, mut total) = (0usize, 0usize);
            for r in br * ku..((br + 1) * ku).min(rows) {
                for c in bc * ku..((bc + 1) * ku).min(cols) {
                    free += (cells.free)(r, c) as usize;
                    total += 1;
                }
            }
            let color = if free == total {
                FREE
            } else if free == 0 {
                PROHIBITED
            } else {
                mix(PROHIBITED, FREE, free as f64 / total as f64)
            };
            blocks.fill(img, (br, bc), color);
        }
    }
}

/// Paints the route: its path (up to the agent at index `at`, if given),
/// then the start and the goal (marked by a disc too when cells are small),
/// then the agent.
fn paint_route(img: &mut Image, blocks: &Blocks<'_>, r: &Route, at: Option<usize>, cell_px: u32) {
    let last =
        |path: &crate::exploit::Path| at.map_or(path.states.len() - 1, |k| k.min(path.states.len() - 1));
    if let Ok(path) = &r.path {
        let inner_states = &path.states[1..last(path).max(1)];
        if cell_px >= MARK_BELOW_PX {
            for &st in inner_states {
                blocks.fill(img, blocks.of(st), PATH);
            }
        } else {
            // Small cells: a line through the cell centres reads
            // better than scattered pixels, and joins diagonal moves.
            // A dark rim keeps it visible over a busy map.
            let width = (cell_px as f64).max(3.0);
            let steps: Vec<_> = path.states[..=last(path)]
                .windows(2)
                .map(|pair| (blocks.of(pair[0]), blocks.of(pair[1])))
                .filter(|(a, b)| a.0.abs_diff(b.0) <= 1 && a.1.abs_diff(b.1) <= 1)
                .collect();
            for (color, w, alpha) in [(INK, width + 2.5, 0.7), (PATH, width, 1.0)] {
                for &(a, b) in &steps {
                    img.stroke_segment(blocks.centre(a), blocks.centre(b), w, color, alpha);
                }
            }
        }
    }
    blocks.fill(img, blocks.of(r.from), START);
    blocks.fill(img, blocks.of(r.to), GOAL);
    if cell_px < MARK_BELOW_PX {
        let rad = 6.0f64.max(cell_px as f64);
        for (st, color) in [(r.from, START), (r.to, GOAL)] {
            let (x, y) = blocks.centre(blocks.of(st));
            img.fill_circle(x, y, rad + 1.5, INK, 1.0);
            img.fill_circle(x, y, rad, color, 1.0);
        }
    }
    if let (Ok(path), Some(_)) = (&r.path, at) {
        let (x, y) = blocks.centre(blocks.of(path.states[last(path)]));
        let rad = (cell_px as f64 * 0.42).max(4.0);
        img.fill_circle(x, y, rad + 1.5, INK, 1.0);
        img.fill_circle(x, y, rad, AGENT, 1.0);
    }
}

/// A step that wraps around: the block it leaves and the block it enters.
type Wrap = ((usize, usize), (usize, usize));

/// The steps of `r`'s path that wrap around, in blocks of `k × k` cells:
/// `(from block, to block)` where the two are not neighbours.
fn wrap_steps(cells: &Cells<'_>, k: usize, r: &Route) -> Vec<Wrap> {
    let Ok(path) = &r.path else {
        return Vec::new();
    };
    let block = |s: StateId| {
        let (row, col) = (cells.place)(s);
        (row / k, col / k)
    };
    path.states
        .windows(2)
        .map(|pair| (block(pair[0]), block(pair[1])))
        .filter(|(a, b)| a.0.abs_diff(b.0) > 1 || a.1.abs_diff(b.1) > 1)
        .collect()
}

/// Marks each wrapping step with a red disc on the edge it leaves by and
/// one on the opposite edge, where it comes back. Small cells, where the
/// path is a line through cell centres, get the line drawn on to the edge
/// too (but not over the start's or goal's mark, `ends`).
fn paint_wraps(
    img: &mut Image,
    blocks: &Blocks<'_>,
    wraps: &[Wrap],
    cell_px: u32,
    ends: [(usize, usize); 2],
) {
    let (x0, y0) = (blocks.origin.0 as f64, blocks.origin.1 as f64);
    let ku = blocks.k;
    let (x1, y1) = (
        x0 + (blocks.cells.cols.div_ceil(ku) as i64 * blocks.s) as f64,
        y0 + (blocks.cells.rows.div_ceil(ku) as i64 * blocks.s) as f64,
    );
    // The edge point straight out of block `b` toward `other` (opposite
    // the way the step seems to go inside the drawing).
    let exit = |b: (usize, usize), other: (usize, usize)| {
        let (cx, cy) = blocks.centre(b);
        if b.0.abs_diff(other.0) > 1 {
            (cx, if other.0 > b.0 { y0 } else { y1 })
        } else {
            (if other.1 > b.1 { x0 } else { x1 }, cy)
        }
    };
    let width = (cell_px as f64).max(3.0);
    let rad = (cell_px as f64 * 0.3).clamp(3.5, 5.5);
    for &(a, b) in wraps {
        for (from, to) in [(a, b), (b, a)] {
            let edge = exit(from, to);
            if cell_px < MARK_BELOW_PX && !ends.contains(&from) {
                img.stroke_segment(blocks.centre(from), edge, width, PATH, 1.0);
            }
            img.fill_circle(edge.0, edge.1, rad + 1.5, INK, 1.0);
            img.fill_circle(edge.0, edge.1, rad, WRAP, 1.0);
        }
    }
}

/// `a` blended toward `b` by `t`.
fn mix(a: [u8; 3], b: [u8; 3], t: f64) -> [u8; 3] {
    [0, 1, 2].map(|i| (a[i] as f64 + (b[i] as f64 - a[i] as f64) * t).round() as u8)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(axis: &Axis) -> Vec<&str> {
        axis.ticks.iter().map(|(_, l)| l.as_str()).collect()
    }

    #[test]
    fn joint_axes_show_degrees_and_cells_and_close_at_360() {
        let wrap = JointRange::Wrap { offset: 0.0 };
        let spec = AxisSpec::joint("θ1, joint 1", wrap, 64);
        assert_eq!(spec.label, "θ1, joint 1: degrees (cell index)");
        let axis = spec.axis(64, 8, 1);
        assert_eq!(
            labels(&axis),
            [
                "0° (0)",
                "45° (8)",
                "90° (16)",
                "135° (24)",
                "180° (32)",
                "225° (40)",
                "270° (48)",
                "315° (56)",
                "360°"
            ]
        );
        // Ticks sit on cell centres; 360° is cell 64, that is cell 0 again.
        assert_eq!(axis.ticks[1].0, 8.5 * 8.0);
        assert_eq!(axis.ticks.last().unwrap().0, 64.5 * 8.0);
        // 20 cells of 18°: 45° is no cell's angle, 90° is cell 5.
        let axis = AxisSpec::joint("θ2", wrap, 20).axis(20, 10, 1);
        assert_eq!(
            labels(&axis),
            ["0° (0)", "90° (5)", "180° (10)", "270° (15)", "360°"]
        );
        // A joint with limits does not wrap: no 360° tick.
        let limits = JointRange::Limits {
            lo: -90f64.to_radians(),
            hi: 90f64.to_radians(),
        };
        let axis = AxisSpec::joint("θ2", limits, 19).axis(19, 10, 1);
        assert_eq!(
            labels(&axis),
            [
                "-90° (0)",
                "-60° (3)",
                "-30° (6)",
                "0° (9)",
                "30° (12)",
                "60° (15)",
                "90° (18)"
            ]
        );
        // Grid axes are cell indices alone, as before.
        let axis = AxisSpec::index("x (column)", 10).axis(10, 10, 1);
        assert_eq!(labels(&axis), ["0", "1", "2", "3", "4", "5", "6", "7", "8", "9"]);
    }
}
