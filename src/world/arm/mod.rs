//! The paper's 2-link manipulator (Section 3.1.2), in a scene read from TOML.
//!
//! The arm's base sits at a fixed point of a planar workspace. Link 1 turns
//! about the base, link 2 about the elbow at the end of link 1. A state is a
//! pair of joint cells `(i, j)`, labelled `i,j`: joint 1 at its cell `i`,
//! joint 2 at its cell `j`. Joint 1's angle is that of link 1,
//! counter-clockwise from the +x axis (y points up); joint 2's angle is that
//! of link 2 *relative to link 1*, so link 2 points at `θ1 + θ2`.
//!
//! A configuration is **prohibited** when either link, taken as a closed
//! segment, touches or crosses an obstacle, or when the base, the elbow or
//! the tip lies outside the closed workspace rectangle (the workspace is
//! convex, so then the links stay inside too). The states are the free
//! configurations only, numbered densely `0..n` in order of `i`, then `j`.
//!
//! There are 4 actions: `j1+`, `j1-`, `j2+`, `j2-`, one cell up or down on
//! one joint, each taking time 1. A joint wraps around (cell `cells − 1` is
//! next to cell 0, so the configuration space is a torus) unless the scene
//! gives it limits; then a step past either end leaves the arm where it is.
//! So does a step into a prohibited configuration: the arm is stopped, as a
//! bumping robot would be.
//!
//! # Scene files
//!
//! ```toml
//! [workspace]            # the closed rectangle the arm must stay in
//! x = [0, 24]
//! y = [0, 24]
//!
//! [arm]
//! base = [12, 12]        # where joint 1 sits
//! links = [6, 5]         # lengths of link 1 and link 2
//!
//! [[joint]]              # joint 1; exactly two [[joint]] tables
//! cells = 64             # resolution; cell i stands for offset_deg + 360·i/cells
//! offset_deg = 0         # optional, default 0
//!
//! [[joint]]              # joint 2, relative to link 1
//! cells = 48
//! limits_deg = [-150, 150]   # optional: a joint with limits does not wrap;
//!                            # cell 0 stands for -150°, cell 47 for 150°,
//!                            # evenly spaced
//!
//! [[obstacle]]
//! type = "circle"
//! center = [12, 19]
//! radius = 1.5
//!
//! [[obstacle]]
//! type = "rectangle"     # axis-aligned
//! x = [2, 6]
//! y = [3, 8]
//!
//! [[obstacle]]
//! type = "polygon"       # convex; corners in order, either direction
//! points = [[15, 2], [20, 2], [18, 6]]
//! ```
//!
//! Numbers may be written as integers or decimals. Angles are in degrees.
//! Unknown keys are refused, so a typo does not silently change the scene.
//!
//! # The built-in `paper-arm[:R]`
//!
//! The paper's scene (Section 4.2), also shipped as `examples/paper-arm.toml`:
//! workspace [0, 24] × [0, 24], base (12, 12), links 6 and 5, both joints
//! wrapping with `R` cells (cell `(i, j)` stands for `(2πi/R, 2πj/R)`), `R` =
//! 64 by default; obstacles: a circle at (12, 19) of radius 1.5, the rectangle
//! [2, 6] × [3, 8] and a circle at (20, 13) of radius 1.8.
//!
//! ```
//! let arm = asad::world::ArmWorld::paper(64).unwrap();
//! assert_eq!(arm.free_count(), 3333);
//! let [base, elbow, tip] = arm.forward(0, 0);
//! assert_eq!((base.x, elbow.x, tip.x), (12.0, 18.0, 23.0));
//! ```

pub mod chain;
mod geometry;
mod scene;

use std::borrow::Cow;

use rand::RngExt;

pub use chain::{ChainArm, ChainScene};
pub use geometry::{Joint, JointRange, Obstacle, Point, Rect, Scene};
pub(crate) use scene::is_chain_scene;
pub use scene::{PAPER_ARM_DEFAULT_CELLS, PAPER_ARM_SCENE};

use super::{ActionId, Layout, Model, StateId, Step, World};
use crate::error::{Error, Result};
use crate::rng::SeededRng;

/// The most configurations (free and prohibited together) a scene may have:
/// 2^24, for example 4096 × 4096 cells.
pub const MAX_CONFIGURATIONS: usize = 1 << 24;

/// Action labels, in action order: joint 1 up, down; joint 2 up, down.
const ACTIONS: [&str; 4] = ["j1+", "j1-", "j2+", "j2-"];

/// Marks a prohibited configuration in the configuration → state map.
const NO_STATE: StateId = StateId::MAX;

/// A 2-link arm in a scene; see the [module docs](self).
#[derive(Clone, Debug)]
pub struct ArmWorld {
    scene: Scene,
    /// State of each configuration `i * cells2 + j`, `NO_STATE` if prohibited.
    config_state: Vec<StateId>,
    /// Configuration index of each state.
    state_config: Vec<u32>,
}

impl ArmWorld {
    /// The arm world of a scene: checks every configuration for collisions.
    /// `name` is used in error messages.
    ///
    /// # Complexity
    /// O(cells1 · cells2 · obstacles) collision tests.
    ///
    /// # Errors
    /// [`Error::InvalidWorld`] when every configuration is prohibited or
    /// there are more than [`MAX_CONFIGURATIONS`].
    pub fn new(scene: Scene, name: &str) -> Result<Self> {
        let (n1, n2) = (scene.joints[0].cells, scene.joints[1].cells);
        let total = n1
            .checked_mul(n2)
            .filter(|&t| t <= MAX_CONFIGURATIONS)
            .ok_or_else(|| Error::InvalidWorld {
                file: name.to_string(),
                message: format!("{n1} x {n2} joint cells is more than {MAX_CONFIGURATIONS} configurations"),
            })?;
        let mut config_state = vec![NO_STATE; total];
        let mut state_config = Vec::new();
        for i in 0..n1 {
            for j in 0..n2 {
                if !scene.prohibited(i, j) {
                    config_state[i * n2 + j] = state_config.len() as StateId;
                    state_config.push((i * n2 + j) as u32);
                }
            }
        }
        if state_config.is_empty() {
            return Err(Error::InvalidWorld {
                file: name.to_string(),
                message: "every configuration is prohibited (is the base inside an obstacle or outside the workspace?)"
                    .into(),
            });
        }
        Ok(ArmWorld {
            scene,
            config_state,
            state_config,
        })
    }

    /// Parses a scene file and builds its world.
    ///
    /// # Errors
    /// As [`Scene::from_toml`] and [`new`](Self::new).
    pub fn from_toml(text: &str, file: &str) -> Result<Self> {
        Self::new(Scene::from_toml(text, file)?, file)
    }

    /// The paper's arm with `cells` cells per joint.
    ///
    /// # Errors
    /// As [`Scene::paper`].
    pub fn paper(cells: usize) -> Result<Self> {
        Self::new(Scene::paper(cells)?, &format!("paper-arm:{cells}"))
    }

    /// The world of a `paper-arm` or `paper-arm:R` spec.
    ///
    /// # Errors
    /// [`Error::InvalidWorld`] when `R` is not an integer from 1 to 4096.
    pub fn paper_spec(spec: &str) -> Result<Self> {
        Self::paper(scene::paper_spec_cells(spec)?)
    }

    /// The scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// Cells of joint 1 and joint 2.
    pub fn resolution(&self) -> (usize, usize) {
        (self.scene.joints[0].cells, self.scene.joints[1].cells)
    }

    /// Number of free configurations, which is the number of states.
    pub fn free_count(&self) -> usize {
        self.state_config.len()
    }

    /// Whether configuration `(i, j)` is free; `false` outside the grid.
    pub fn is_free(&self, i: usize, j: usize) -> bool {
        self.state_at(i, j).is_some()
    }

    /// The state of configuration `(i, j)`; `None` when it is prohibited or
    /// outside the grid.
    pub fn state_at(&self, i: usize, j: usize) -> Option<StateId> {
        let (n1, n2) = self.resolution();
        if i >= n1 || j >= n2 {
            return None;
        }
        match self.config_state[i * n2 + j] {
            NO_STATE => None,
            s => Some(s),
        }
    }

    /// The configuration `(i, j)` of a state.
    ///
    /// # Panics
    /// If `state` is not below [`free_count`](Self::free_count).
    pub fn config_of(&self, state: StateId) -> (usize, usize) {
        let c = self.state_config[state as usize] as usize;
        let n2 = self.scene.joints[1].cells;
        (c / n2, c % n2)
    }

    /// Base, elbow and tip positions of configuration `(i, j)`.
    pub fn forward(&self, i: usize, j: usize) -> [Point; 3] {
        self.scene.forward(i, j)
    }
}

impl World for ArmWorld {
    fn action_count(&self) -> usize {
        ACTIONS.len()
    }

    fn action_label(&self, action: ActionId) -> Cow<'_, str> {
        Cow::Borrowed(ACTIONS[action])
    }

    fn state_label(&self, state: StateId) -> Cow<'_, str> {
        let (i, j) = self.config_of(state);
        Cow::Owned(format!("{i},{j}"))
    }

    fn state_by_label(&self, label: &str) -> Option<StateId> {
        let (i, j) = super::grid::parse_pair(label)?;
        self.state_at(i, j)
    }

    fn step(&self, state: StateId, action: ActionId) -> Step {
        let (i, j) = self.config_of(state);
        let [j1, j2] = &self.scene.joints;
        let target = match action {
            0 => j1.step(i, true).map(|i| (i, j)),
            1 => j1.step(i, false).map(|i| (i, j)),
            2 => j2.step(j, true).map(|j| (i, j)),
            _ => j2.step(j, false).map(|j| (i, j)),
        };
        let to = target.and_then(|(i, j)| self.state_at(i, j)).unwrap_or(state);
        Step { to, cost: 1.0 }
    }

    fn start_state(&self, rng: &mut SeededRng) -> StateId {
        rng.random_range(0..self.state_config.len()) as StateId
    }

    fn state_count_hint(&self) -> Option<usize> {
        Some(self.state_config.len())
    }
}

impl Model for ArmWorld {
    fn state_count(&self) -> usize {
        self.state_config.len()
    }

    fn layout(&self) -> Layout<'_> {
        Layout::Arm(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Unit links from the origin, 4 cells per joint (0°, 90°, 180°, 270°).
    /// Worked out by hand, with (i, j) the cells of θ1 and θ2 (relative):
    /// - the rectangle [1.5, 2.5] × [0, 1] touches link 2 of (0,0), which
    ///   lies along its bottom edge from (1,0) to (2,0);
    /// - the circle at (0, 2) holds the tip of (1,0);
    /// - the triangle around (-1, -1) holds the tips of (2,1) and (3,3);
    /// - the workspace starts at x = -1.5, which the tip of (2,0) at (-2, 0)
    ///   leaves.
    ///
    /// Every other segment is at least 0.2 away from every obstacle.
    const TINY: &str = include_str!("../../../tests/data/tiny-arm.toml");

    fn prohibited(w: &ArmWorld) -> Vec<(usize, usize)> {
        let (n1, n2) = w.resolution();
        (0..n1)
            .flat_map(|i| (0..n2).map(move |j| (i, j)))
            .filter(|&(i, j)| !w.is_free(i, j))
            .collect()
    }

    #[test]
    fn tiny_scene_matches_the_hand_worked_c_space() {
        let w = ArmWorld::from_toml(TINY, "tiny.toml").unwrap();
        assert_eq!(prohibited(&w), [(0, 0), (1, 0), (2, 0), (2, 1), (3, 3)]);
        assert_eq!(w.free_count(), 11);
        assert_eq!(w.state_count_hint(), Some(11));
        // Each obstacle alone, to see that each test does its own share.
        let without = |k: usize| {
            let mut scene = Scene::from_toml(TINY, "tiny.toml").unwrap();
            scene.obstacles.remove(k);
            prohibited(&ArmWorld::new(scene, "t").unwrap())
        };
        assert_eq!(without(0), [(1, 0), (2, 0), (2, 1), (3, 3)]);
        assert_eq!(without(1), [(0, 0), (2, 0), (2, 1), (3, 3)]);
        assert_eq!(without(2), [(0, 0), (1, 0), (2, 0)]);
    }

    #[test]
    fn joints_wrap_and_bumps_stay() {
        let w = ArmWorld::from_toml(TINY, "tiny.toml").unwrap();
        let go = |from: &str, a: usize| {
            w.state_label(w.step(w.state_by_label(from).unwrap(), a).to)
                .into_owned()
        };
        assert_eq!(go("3,1", 0), "0,1"); // joint 1 wraps 3 -> 0
        assert_eq!(go("0,1", 1), "3,1");
        assert_eq!(go("1,3", 2), "1,3"); // wraps to (1,0), which is prohibited
        assert_eq!(go("0,1", 3), "0,1"); // (0,0) is prohibited
        assert_eq!(go("0,2", 2), "0,3");
        assert_eq!(go("0,3", 2), "0,3"); // wraps to (0,0): prohibited
        assert_eq!(go("1,1", 1), "0,1");
        assert_eq!(w.state_by_label("0,0"), None);
        assert_eq!(w.action_label(3), "j2-");
    }

    #[test]
    fn joint_limits_stop_instead_of_wrapping() {
        let text = TINY.replacen(
            "[[joint]]\ncells = 4\n\n[[joint]]\ncells = 4\n",
            "[[joint]]\ncells = 4\n\n[[joint]]\ncells = 3\nlimits_deg = [-90, 90]\n",
            1,
        );
        let w = ArmWorld::from_toml(&text, "l.toml").unwrap();
        let j2 = w.scene().joints[1];
        assert_eq!(j2.angle(0), -std::f64::consts::FRAC_PI_2);
        assert_eq!(j2.angle(1), 0.0);
        assert_eq!(j2.angle(2), std::f64::consts::FRAC_PI_2);
        // θ2 = 0 at cell 1: the old (·, 0) column is now (·, 1).
        assert!(!w.is_free(0, 1) && !w.is_free(1, 1) && !w.is_free(2, 1));
        let go = |from: &str, a: usize| {
            w.state_label(w.step(w.state_by_label(from).unwrap(), a).to)
                .into_owned()
        };
        assert_eq!(go("0,2", 2), "0,2"); // past the upper limit
        assert_eq!(go("0,0", 3), "0,0"); // past the lower limit
        assert_eq!(go("3,2", 3), "3,1");
        assert_eq!(go("3,1", 2), "3,2");
    }

    #[test]
    fn forward_kinematics_puts_link_2_relative_to_link_1() {
        let w = ArmWorld::paper(4).unwrap();
        let [base, elbow, tip] = w.forward(1, 1); // θ1 = 90°, θ2 = 90° -> link 2 points at 180°
        assert_eq!((base.x, base.y), (12.0, 12.0));
        assert!((elbow.x - 12.0).abs() < 1e-12 && (elbow.y - 18.0).abs() < 1e-12);
        assert!((tip.x - 7.0).abs() < 1e-12 && (tip.y - 18.0).abs() < 1e-12);
    }

    #[test]
    fn paper_arm_free_counts_match_the_prototype() {
        for (cells, free) in [(64, 3333), (36, 1064), (20, 325)] {
            let w = ArmWorld::paper(cells).unwrap();
            assert_eq!(w.free_count(), free, "paper-arm:{cells}");
            assert_eq!(w.resolution(), (cells, cells));
        }
    }

    #[test]
    fn paper_specs() {
        assert_eq!(ArmWorld::paper_spec("paper-arm").unwrap().resolution(), (64, 64));
        assert_eq!(ArmWorld::paper_spec("paper-arm:20").unwrap().free_count(), 325);
        for bad in ["paper-arm:0", "paper-arm:x", "paper-arm:5000", "paper-arm20"] {
            let e = ArmWorld::paper_spec(bad).unwrap_err().to_string();
            assert!(e.starts_with(&format!("{bad}: ")), "{e}");
        }
    }
}
