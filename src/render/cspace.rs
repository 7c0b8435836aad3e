//! Cell pictures: grids, Moving AI maps and arm configuration spaces
//! (the paper's Figures 3 and 4b).

use super::frame::{Axis, Frame, Swatch, nice_step, ticks_between};
use super::{
    FREE, GOAL, INK, Image, Options, PATH, PROHIBITED, Picture, PixelMap, Rgb, Route, START, route_lines,
};
use crate::world::arm::{ArmWorld, JointRange};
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
        }
    }

    fn joint(label: &str, range: JointRange, n: usize) -> Self {
        let (v0, dv, extent) = match range {
            JointRange::Wrap { offset } => (offset.to_degrees(), 360.0 / n as f64, 360.0),
            JointRange::Limits { lo, hi } => {
                let (lo, hi) = (lo.to_degrees(), hi.to_degrees());
                (lo, (hi - lo) / (n - 1).max(1) as f64, hi - lo)
            }
        };
        AxisSpec {
            label: label.to_string(),
            v0,
            dv,
            range: extent,
            steps: &[1.0, 2.0, 5.0, 10.0, 15.0, 30.0, 45.0, 90.0, 180.0],
            unit: "°",
        }
    }

    /// Tick pixel positions (cell centres) for `n` cells of `cell_px`
    /// pixels, `cells_per_px` cells per pixel.
    fn axis(&self, n: usize, cell_px: u32, cells_per_px: u32) -> Axis {
        let step = if self.steps.is_empty() {
            nice_step(self.range, 10).max(1.0)
        } else {
            let rough = self.range / 8.0;
            *self.steps.iter().find(|&&s| s >= rough).unwrap_or(&360.0)
        };
        let hi = self.v0 + self.dv * n.saturating_sub(1) as f64;
        let px = cell_px as f64 / cells_per_px as f64;
        let ticks = ticks_between(self.v0, hi, step)
            .into_iter()
            .map(|v| {
                let i = (v - self.v0) / self.dv;
                let shown = if v == 0.0 { 0.0 } else { v };
                ((i + 0.5) * px, format!("{}{}", super::number(shown), self.unit))
            })
            .collect();
        Axis {
            label: self.label.clone(),
            ticks,
        }
    }
}

/// Draws a grid or map.
pub(super) fn grid(g: &GridWorld, route: Option<&Route>, options: &Options) -> Picture {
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
        options,
        "free cell",
        "prohibited cell",
    )
}

/// Draws an arm's configuration space.
pub(super) fn arm(a: &ArmWorld, route: Option<&Route>, options: &Options) -> Picture {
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
        AxisSpec::joint("θ2, joint 2 (degrees, relative to link 1)", joints[1].range, n2),
        AxisSpec::joint("θ1, joint 1 (degrees)", joints[0].range, n1),
        route,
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
    let frame = Frame {
        title,
        lines: route_lines(cells.world, route),
        body: (bw, bh),
        x_axis: Some(x_spec.axis(cols, cell_px, k)),
        y_axis: Some(y_spec.axis(rows, cell_px, k)),
        legend: legend(free_name, prohibited_name, route),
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
        paint_route(&mut img, &blocks, r, cell_px);
    }
    frame.decorate(&mut img);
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

/// Paints the route: its path, then the start and the goal (marked by a
/// disc too when cells are small).
fn paint_route(img: &mut Image, blocks: &Blocks<'_>, r: &Route, cell_px: u32) {
    if let Ok(path) = &r.path {
        let inner_states = &path.states[1..path.states.len() - 1];
        if cell_px >= MARK_BELOW_PX {
            for &st in inner_states {
                blocks.fill(img, blocks.of(st), PATH);
            }
        } else {
            // Small cells: a line through the cell centres reads
            // better than scattered pixels, and joins diagonal moves.
            // A dark rim keeps it visible over a busy map.
            let width = (cell_px as f64).max(3.0);
            let steps: Vec<_> = path
                .states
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
}

/// `a` blended toward `b` by `t`.
fn mix(a: [u8; 3], b: [u8; 3], t: f64) -> [u8; 3] {
    [0, 1, 2].map(|i| (a[i] as f64 + (b[i] as f64 - a[i] as f64) * t).round() as u8)
}
