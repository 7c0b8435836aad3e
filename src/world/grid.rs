//! Occupancy-grid worlds: random grids (`grid:WxH…`) and, through
//! [`movingai`](super::movingai), Moving AI benchmark maps.
//!
//! A grid has `width × height` cells, each free or blocked. Cell `(x, y)` has
//! column `x` (0 at the left) and row `y` (0 at the top, as in Moving AI
//! maps and images). The agent stands on a free cell; the states are the free
//! cells only, numbered densely `0..n` in row-major order (row 0 left to
//! right, then row 1, …). State labels are `x,y`.
//!
//! # Moves
//!
//! - [`Moves::Four`]: `up` (y−1), `down` (y+1), `left` (x−1), `right` (x+1),
//!   each taking time 1.
//! - [`Moves::Octile`]: those four, then `up-left`, `up-right`, `down-left`,
//!   `down-right`, taking √2. A diagonal move may not cut a corner: both
//!   cells it passes beside (the two orthogonal neighbours on its way) must be
//!   free, as in the Moving AI benchmarks.
//!
//! A move into a blocked cell, or off the edge of a grid that does not wrap,
//! leaves the agent where it is and still takes the move's time (the agent
//! spent it trying). On a *torus* (`wrap`) moving off one edge enters the
//! opposite edge; nothing is off the edge.
//!
//! # The `grid:` spec
//!
//! `grid:WxH[:DENSITY[:SEED]][:wrap]` makes a random `W × H` grid with
//! 4 moves. Exactly `round(DENSITY · W · H)` cells are blocked, chosen
//! uniformly at random from `SEED` (a partial Fisher–Yates shuffle driven by
//! [`SeededRng`]), so one spec always gives the same grid. `DENSITY` is in
//! `[0, 1)` and defaults to `0.2` (the paper's 10×10 worlds with 20 prohibited
//! cells); `SEED` defaults to `0`. A final `:wrap` makes the grid a torus.
//! Blocked cells may cut the free cells into several parts; the agent explores
//! the part it starts in.
//!
//! ```
//! use asad::world::{self, grid::GridWorld};
//! let g = GridWorld::from_spec("grid:10x10:0.2:7").unwrap();
//! assert_eq!((g.width(), g.height(), g.free_count()), (10, 10, 80));
//! let torus = world::load("grid:10x10:0.2:7:wrap").unwrap().world;
//! assert_eq!(torus.state_count(), 80);
//! ```

use std::borrow::Cow;
use std::f64::consts::SQRT_2;

use rand::{RngExt, SeedableRng};

use super::{ActionId, CostKind, Layout, Model, StateId, Step, World};
use crate::error::{Error, Result};
use crate::rng::SeededRng;

/// The most cells a grid (free and blocked together) may have: 2^24, a
/// 4096 × 4096 map. Far beyond what an N × N table can hold, so the limit
/// only stops absurd specs from allocating gigabytes.
pub const MAX_CELLS: usize = 1 << 24;

/// Density of blocked cells when a `grid:` spec gives none.
pub const DEFAULT_DENSITY: f64 = 0.2;

/// Which moves the agent has on a grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Moves {
    /// Up, down, left, right; time 1 each.
    Four,
    /// The four, then the diagonals at time √2, without corner cutting.
    Octile,
}

impl Moves {
    /// Number of actions.
    pub fn count(self) -> usize {
        match self {
            Moves::Four => 4,
            Moves::Octile => 8,
        }
    }
}

/// `(dx, dy, label)` of every action, in action order.
const MOVES: [(i64, i64, &str); 8] = [
    (0, -1, "up"),
    (0, 1, "down"),
    (-1, 0, "left"),
    (1, 0, "right"),
    (-1, -1, "up-left"),
    (1, -1, "up-right"),
    (-1, 1, "down-left"),
    (1, 1, "down-right"),
];

/// Marks a blocked cell in the cell → state map.
const NO_STATE: StateId = StateId::MAX;

/// A grid world; see the [module docs](self).
#[derive(Clone, Debug)]
pub struct GridWorld {
    width: usize,
    height: usize,
    moves: Moves,
    wrap: bool,
    /// State of each cell (row-major), `NO_STATE` for blocked cells.
    cell_state: Vec<StateId>,
    /// Cell index (row-major) of each state.
    state_cell: Vec<u32>,
}

impl GridWorld {
    /// A grid from its blocked cells, `blocked[y * width + x]`. `name` is
    /// used in error messages.
    ///
    /// # Errors
    /// [`Error::InvalidWorld`] when the grid is empty, larger than
    /// [`MAX_CELLS`], `blocked` has the wrong length, or every cell is blocked.
    pub fn new(
        name: &str,
        width: usize,
        height: usize,
        blocked: &[bool],
        moves: Moves,
        wrap: bool,
    ) -> Result<Self> {
        let invalid = |message: String| Error::InvalidWorld {
            file: name.to_string(),
            message,
        };
        if width == 0 || height == 0 {
            return Err(invalid(format!(
                "a {width}x{height} grid has no cells; width and height must be at least 1"
            )));
        }
        let cells = width
            .checked_mul(height)
            .filter(|&c| c <= MAX_CELLS)
            .ok_or_else(|| invalid(format!("a {width}x{height} grid has more than {MAX_CELLS} cells")))?;
        if blocked.len() != cells {
            return Err(invalid(format!(
                "{} cell flags given for a {width}x{height} grid of {cells} cells",
                blocked.len()
            )));
        }
        let mut cell_state = vec![NO_STATE; cells];
        let mut state_cell = Vec::new();
        for (cell, &b) in blocked.iter().enumerate() {
            if !b {
                cell_state[cell] = state_cell.len() as StateId;
                state_cell.push(cell as u32);
            }
        }
        if state_cell.is_empty() {
            return Err(invalid(
                "every cell is blocked: a world needs at least one free cell".into(),
            ));
        }
        Ok(GridWorld {
            width,
            height,
            moves,
            wrap,
            cell_state,
            state_cell,
        })
    }

    /// A random `width × height` grid with 4 moves and `round(density ·
    /// cells)` blocked cells chosen from `seed`; see the [module docs](self).
    ///
    /// # Errors
    /// [`Error::InvalidWorld`] when `density` is not in `[0, 1)`, or as
    /// [`new`](Self::new) (for example when the density blocks every cell).
    pub fn random(
        name: &str,
        width: usize,
        height: usize,
        density: f64,
        seed: u64,
        wrap: bool,
    ) -> Result<Self> {
        if !(0.0..1.0).contains(&density) {
            return Err(Error::InvalidWorld {
                file: name.to_string(),
                message: format!("density {density} is not in [0, 1): it is the fraction of blocked cells"),
            });
        }
        let cells = width.saturating_mul(height);
        if cells == 0 || cells > MAX_CELLS {
            // Let `new` word the error.
            return Self::new(name, width, height, &[], Moves::Four, wrap);
        }
        let count = ((density * cells as f64).round() as usize).min(cells);
        let mut rng = SeededRng::seed_from_u64(seed);
        let mut order: Vec<u32> = (0..cells as u32).collect();
        for i in 0..count {
            let j = rng.random_range(i..cells);
            order.swap(i, j);
        }
        let mut blocked = vec![false; cells];
        for &c in &order[..count] {
            blocked[c as usize] = true;
        }
        Self::new(name, width, height, &blocked, Moves::Four, wrap)
    }

    /// Parses a `grid:WxH[:DENSITY[:SEED]][:wrap]` spec (see the
    /// [module docs](self)).
    ///
    /// # Errors
    /// [`Error::InvalidWorld`] naming the spec and saying which part is
    /// malformed, or as [`random`](Self::random).
    pub fn from_spec(spec: &str) -> Result<Self> {
        let invalid = |message: String| Error::InvalidWorld {
            file: spec.to_string(),
            message: format!("{message}; expected grid:WxH[:DENSITY[:SEED]][:wrap], e.g. grid:10x10:0.2:7"),
        };
        let rest = spec
            .strip_prefix("grid:")
            .ok_or_else(|| invalid("not a grid spec".into()))?;
        let mut parts: Vec<&str> = rest.split(':').collect();
        let wrap = parts.len() > 1 && parts.last() == Some(&"wrap");
        if wrap {
            parts.pop();
        }
        if parts.len() > 3 {
            return Err(invalid(format!(
                "{} parts after 'grid:', at most 3 and 'wrap'",
                parts.len()
            )));
        }
        let (w, h) = parts[0]
            .split_once(['x', 'X'])
            .ok_or_else(|| invalid(format!("size '{}' is not WxH", parts[0])))?;
        let dim = |s: &str, what: &str| -> Result<usize> {
            s.parse::<usize>()
                .ok()
                .filter(|&v| v > 0)
                .ok_or_else(|| invalid(format!("{what} '{s}' is not a positive integer")))
        };
        let (width, height) = (dim(w, "width")?, dim(h, "height")?);
        let density = match parts.get(1) {
            None => DEFAULT_DENSITY,
            Some(d) => d
                .parse::<f64>()
                .ok()
                .filter(|d| (0.0..1.0).contains(d))
                .ok_or_else(|| invalid(format!("density '{d}' is not a number in [0, 1)")))?,
        };
        let seed = match parts.get(2) {
            None => 0,
            Some(s) => s
                .parse::<u64>()
                .map_err(|_| invalid(format!("seed '{s}' is not a non-negative integer")))?,
        };
        Self::random(spec, width, height, density, seed, wrap)
    }

    /// Number of columns.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Number of rows.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The move set.
    pub fn moves(&self) -> Moves {
        self.moves
    }

    /// Whether the grid is a torus.
    pub fn wraps(&self) -> bool {
        self.wrap
    }

    /// Number of free cells, which is the number of states.
    pub fn free_count(&self) -> usize {
        self.state_cell.len()
    }

    /// Whether `(x, y)` is a free cell; `false` off the grid.
    pub fn is_free(&self, x: usize, y: usize) -> bool {
        self.state_at(x, y).is_some()
    }

    /// The state standing for cell `(x, y)`; `None` for a blocked cell or a
    /// cell off the grid.
    pub fn state_at(&self, x: usize, y: usize) -> Option<StateId> {
        if x >= self.width || y >= self.height {
            return None;
        }
        match self.cell_state[y * self.width + x] {
            NO_STATE => None,
            s => Some(s),
        }
    }

    /// The cell `(x, y)` of a state.
    ///
    /// # Panics
    /// If `state` is not below [`free_count`](Self::free_count).
    pub fn cell_of(&self, state: StateId) -> (usize, usize) {
        let c = self.state_cell[state as usize] as usize;
        (c % self.width, c / self.width)
    }

    /// The cell one move `(dx, dy)` from `(x, y)`, or `None` off a grid
    /// that does not wrap.
    fn offset(&self, x: usize, y: usize, dx: i64, dy: i64) -> Option<(usize, usize)> {
        let (w, h) = (self.width as i64, self.height as i64);
        let (nx, ny) = (x as i64 + dx, y as i64 + dy);
        if self.wrap {
            Some((nx.rem_euclid(w) as usize, ny.rem_euclid(h) as usize))
        } else if (0..w).contains(&nx) && (0..h).contains(&ny) {
            Some((nx as usize, ny as usize))
        } else {
            None
        }
    }

    fn free_at(&self, cell: Option<(usize, usize)>) -> Option<StateId> {
        cell.and_then(|(x, y)| self.state_at(x, y))
    }
}

impl World for GridWorld {
    fn action_count(&self) -> usize {
        self.moves.count()
    }

    fn action_label(&self, action: ActionId) -> Cow<'_, str> {
        Cow::Borrowed(MOVES[action].2)
    }

    fn state_label(&self, state: StateId) -> Cow<'_, str> {
        let (x, y) = self.cell_of(state);
        Cow::Owned(format!("{x},{y}"))
    }

    fn state_by_label(&self, label: &str) -> Option<StateId> {
        let (x, y) = parse_pair(label)?;
        self.state_at(x, y)
    }

    fn step(&self, state: StateId, action: ActionId) -> Step {
        let (x, y) = self.cell_of(state);
        let (dx, dy, _) = MOVES[action];
        let diagonal = dx != 0 && dy != 0;
        let cost = if diagonal { SQRT_2 } else { 1.0 };
        let target = self.free_at(self.offset(x, y, dx, dy));
        // No corner cutting: both orthogonal neighbours on the way must be free.
        let allowed = !diagonal
            || (self.free_at(self.offset(x, y, dx, 0)).is_some()
                && self.free_at(self.offset(x, y, 0, dy)).is_some());
        match target {
            Some(to) if allowed => Step { to, cost },
            _ => Step { to: state, cost },
        }
    }

    fn start_state(&self, rng: &mut SeededRng) -> StateId {
        rng.random_range(0..self.state_cell.len()) as StateId
    }

    fn cost_kind(&self) -> CostKind {
        match self.moves {
            Moves::Four => CostKind::Unit,
            Moves::Octile => CostKind::Octile,
        }
    }

    fn state_count_hint(&self) -> Option<usize> {
        Some(self.state_cell.len())
    }
}

impl Model for GridWorld {
    fn state_count(&self) -> usize {
        self.state_cell.len()
    }

    fn layout(&self) -> Layout<'_> {
        Layout::Grid(self)
    }
}

/// Parses `a,b` (white space around either number allowed).
pub(crate) fn parse_pair(label: &str) -> Option<(usize, usize)> {
    let (a, b) = label.split_once(',')?;
    Some((a.trim().parse().ok()?, b.trim().parse().ok()?))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn open(width: usize, height: usize, moves: Moves, wrap: bool) -> GridWorld {
        GridWorld::new("t", width, height, &vec![false; width * height], moves, wrap).unwrap()
    }

    fn go(g: &GridWorld, from: &str, action: &str) -> String {
        let a = (0..g.action_count())
            .find(|&a| g.action_label(a) == action)
            .unwrap();
        let s = g.state_by_label(from).unwrap();
        g.state_label(g.step(s, a).to).into_owned()
    }

    #[test]
    fn spec_parts_and_defaults() {
        let g = GridWorld::from_spec("grid:7x3").unwrap();
        assert_eq!((g.width(), g.height(), g.wraps()), (7, 3, false));
        // round(0.2 * 21) = 4 blocked cells by default.
        assert_eq!(g.free_count(), 17);
        let g = GridWorld::from_spec("grid:7x3:0:5:wrap").unwrap();
        assert_eq!((g.free_count(), g.wraps()), (21, true));
        let g = GridWorld::from_spec("grid:10x10:0.2:7").unwrap();
        assert_eq!(g.free_count(), 80);
        assert_eq!(g.action_count(), 4);
        assert_eq!(g.cost_kind(), CostKind::Unit);
        assert_eq!(g.state_count_hint(), Some(80));
    }

    #[test]
    fn malformed_specs_say_what_is_wrong() {
        for (spec, want) in [
            ("grid:10", "size '10' is not WxH"),
            ("grid:0x4", "width '0' is not a positive integer"),
            ("grid:4xq", "height 'q' is not a positive integer"),
            ("grid:4x4:1", "density '1' is not a number in [0, 1)"),
            ("grid:4x4:0.2:-1", "seed '-1' is not a non-negative integer"),
            ("grid:4x4:0.2:1:2", "4 parts after 'grid:'"),
            ("grid:5000x5000", "more than 16777216 cells"),
        ] {
            let err = GridWorld::from_spec(spec).unwrap_err().to_string();
            assert!(err.starts_with(&format!("{spec}: ")), "{err}");
            assert!(err.contains(want), "{spec}: {err}");
        }
        let err = GridWorld::from_spec("grid:1x1:0.9").unwrap_err().to_string();
        assert!(err.contains("every cell is blocked"), "{err}");
    }

    #[test]
    fn the_seed_decides_the_grid() {
        let cells = |spec: &str| {
            let g = GridWorld::from_spec(spec).unwrap();
            (0..g.free_count() as StateId)
                .map(|s| g.cell_of(s))
                .collect::<Vec<_>>()
        };
        assert_eq!(cells("grid:10x10:0.2:7"), cells("grid:10x10:0.2:7"));
        assert_eq!(cells("grid:10x10:0.2:7"), cells("grid:10x10:0.2:7:wrap"));
        assert_ne!(cells("grid:10x10:0.2:7"), cells("grid:10x10:0.2:8"));
        // Pinned, so that a change in how grids are drawn cannot go unnoticed
        // (table files store only the spec).
        let g = GridWorld::from_spec("grid:10x10:0.2:7").unwrap();
        let blocked: Vec<String> = (0..10)
            .flat_map(|y| (0..10).map(move |x| (x, y)))
            .filter(|&(x, y)| !g.is_free(x, y))
            .map(|(x, y)| format!("{x},{y}"))
            .collect();
        assert_eq!(blocked.len(), 20);
        assert_eq!(blocked, PINNED_10X10_SEED7);
    }

    const PINNED_10X10_SEED7: [&str; 20] = [
        "9,0", "2,1", "6,1", "8,1", "1,2", "2,2", "6,2", "7,2", "2,3", "3,3", "8,3", "2,4", "2,6", "9,6",
        "7,7", "1,8", "2,8", "4,8", "6,8", "1,9",
    ];

    #[test]
    fn states_are_the_free_cells_in_row_major_order() {
        let mut blocked = vec![false; 6];
        blocked[1] = true; // (1,0)
        blocked[5] = true; // (2,1)
        let g = GridWorld::new("t", 3, 2, &blocked, Moves::Four, false).unwrap();
        let labels: Vec<_> = (0..g.state_count() as StateId)
            .map(|s| g.state_label(s))
            .collect();
        assert_eq!(labels, ["0,0", "2,0", "0,1", "1,1"]);
        assert_eq!(g.state_at(1, 0), None);
        assert_eq!(g.state_at(3, 0), None);
        assert_eq!(g.state_by_label(" 1 , 1"), Some(3));
        assert_eq!(g.state_by_label("1,0"), None);
        assert_eq!(g.state_by_label("x"), None);
    }

    #[test]
    fn bumping_leaves_the_agent_in_place() {
        let mut blocked = vec![false; 9];
        blocked[4] = true; // centre (1,1)
        let g = GridWorld::new("t", 3, 3, &blocked, Moves::Four, false).unwrap();
        assert_eq!(go(&g, "0,0", "up"), "0,0");
        assert_eq!(go(&g, "0,0", "left"), "0,0");
        assert_eq!(go(&g, "0,0", "right"), "1,0");
        assert_eq!(go(&g, "1,0", "down"), "1,0");
        assert_eq!(go(&g, "2,2", "down"), "2,2");
        assert_eq!(go(&g, "2,2", "up"), "2,1");
        let s = g.state_by_label("0,0").unwrap();
        assert_eq!(g.step(s, 0), Step { to: s, cost: 1.0 });
    }

    #[test]
    fn a_torus_wraps_at_every_edge() {
        let g = open(4, 3, Moves::Four, true);
        assert_eq!(go(&g, "0,0", "up"), "0,2");
        assert_eq!(go(&g, "0,0", "left"), "3,0");
        assert_eq!(go(&g, "3,2", "right"), "0,2");
        assert_eq!(go(&g, "3,2", "down"), "3,0");
        // A blocked cell across the seam still stops the agent.
        let mut blocked = vec![false; 12];
        blocked[3] = true; // (3,0)
        let g = GridWorld::new("t", 4, 3, &blocked, Moves::Four, true).unwrap();
        assert_eq!(go(&g, "0,0", "left"), "0,0");
        let g = open(4, 3, Moves::Octile, true);
        assert_eq!(go(&g, "0,0", "up-left"), "3,2");
    }

    #[test]
    fn diagonals_cost_sqrt2_and_never_cut_corners() {
        let g = open(3, 3, Moves::Octile, false);
        assert_eq!(g.cost_kind(), CostKind::Octile);
        assert_eq!(
            crate::world::analysis::distance_kind_for(&g),
            crate::DistanceKind::Octile
        );
        let s = g.state_by_label("1,1").unwrap();
        let step = g.step(s, 7);
        assert_eq!(g.state_label(step.to), "2,2");
        assert_eq!(step.cost, SQRT_2);
        assert_eq!(go(&g, "0,0", "up-left"), "0,0");
        let mut blocked = vec![false; 9];
        blocked[1] = true; // (1,0)
        let g = GridWorld::new("t", 3, 3, &blocked, Moves::Octile, false).unwrap();
        assert_eq!(go(&g, "0,1", "up-right"), "0,1"); // (1,0) beside the way is blocked
        assert_eq!(go(&g, "2,1", "up-left"), "2,1");
        assert_eq!(go(&g, "0,1", "down-right"), "1,2");
        let s = g.state_by_label("0,1").unwrap();
        assert_eq!(
            g.step(s, 5).cost,
            SQRT_2,
            "a refused diagonal still takes its time"
        );
    }

    #[test]
    fn start_states_are_uniform_over_free_cells() {
        let g = GridWorld::from_spec("grid:4x4:0.5:3").unwrap();
        let mut rng = SeededRng::seed_from_u64(1);
        let mut seen = vec![0u32; g.free_count()];
        for _ in 0..8000 {
            seen[g.start_state(&mut rng) as usize] += 1;
        }
        // 8 free cells, 1000 expected each; 5 standard deviations is about ±150.
        assert!(seen.iter().all(|&c| (850..1150).contains(&c)), "{seen:?}");
    }
}
