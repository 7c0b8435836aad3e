//! Planar arms of any number of links: the configuration space is an
//! n-torus (or a box, for joints with limits), with 2n actions.
//!
//! The paper's 2-link arm stays [`ArmWorld`](super::ArmWorld); a
//! [`ChainArm`] is its generalisation to `n` links, with the same rules:
//! joint `k`'s angle is that of link `k` relative to link `k − 1` (joint 1's
//! is absolute, counter-clockwise from +x), every joint point must lie in the
//! closed workspace rectangle and no link, taken as a closed segment, may
//! touch an obstacle. A state is a free configuration `(c1, …, cn)`, labelled
//! `c1,…,cn`, numbered densely in lexicographic order; action `2k` moves
//! joint `k + 1` one cell up (`jK+`) and `2k + 1` one cell down (`jK-`),
//! each taking time 1, and a blocked move leaves the arm where it is.
//!
//! `paper-arm3:R` is a 3-link arm (links 4, 4 and 3, reaching 11 as the
//! paper's 6 + 5 does) in the paper's workspace with its three obstacles,
//! every joint wrapping with `R` cells.
//!
//! ```
//! let arm = asad::world::arm::ChainArm::paper3(8).unwrap();
//! assert_eq!(arm.links(), 3);
//! use asad::World;
//! assert_eq!(arm.action_count(), 6);
//! assert_eq!(arm.action_label(5), "j3-");
//! ```

use std::borrow::Cow;

use rand::RngExt;

use super::geometry::{Joint, JointRange, Obstacle, Point, Rect};
use super::{MAX_CONFIGURATIONS, NO_STATE, Scene};
use crate::error::{Error, Result};
use crate::rng::SeededRng;
use crate::world::{ActionId, Layout, MAX_ACTIONS, Model, StateId, Step, World};

/// The most links a [`ChainArm`] may have (2 actions each, within
/// [`MAX_ACTIONS`]).
pub const MAX_LINKS: usize = 16;

/// Link lengths of `paper-arm3`: 4 + 4 + 3 = 11, the reach of the paper's
/// 6 + 5.
pub const PAPER_ARM3_LINKS: [f64; 3] = [4.0, 4.0, 3.0];

/// Joint resolution of `paper-arm3` when the spec gives none.
pub const PAPER_ARM3_DEFAULT_CELLS: usize = 16;

/// An n-link arm's scene: the workspace, base and obstacles of a [`Scene`],
/// with any number of links and joints.
#[derive(Clone, Debug, PartialEq)]
pub struct ChainScene {
    /// The closed rectangle every joint point must stay in.
    pub workspace: Rect,
    /// Position of joint 1.
    pub base: Point,
    /// Length of each link, from the base out.
    pub links: Vec<f64>,
    /// Joint `k` turns link `k` relative to link `k − 1`; one per link.
    pub joints: Vec<Joint>,
    /// The obstacles.
    pub obstacles: Vec<Obstacle>,
}

impl ChainScene {
    /// The joint points, base first, of the configuration `cells`.
    pub fn forward(&self, cells: &[usize]) -> Vec<Point> {
        let mut points = Vec::with_capacity(self.links.len() + 1);
        let (mut at, mut angle) = (self.base, 0.0);
        points.push(at);
        for ((joint, &len), &c) in self.joints.iter().zip(&self.links).zip(cells) {
            angle += joint.angle(c);
            let (s, co) = angle.sin_cos();
            at = Point {
                x: at.x + len * co,
                y: at.y + len * s,
            };
            points.push(at);
        }
        points
    }

    /// Whether configuration `cells` is prohibited: a joint point leaves
    /// the workspace, or a link touches an obstacle.
    pub fn prohibited(&self, cells: &[usize]) -> bool {
        let p = self.forward(cells);
        if !p.iter().all(|&q| self.workspace.contains(q)) {
            return true;
        }
        p.windows(2)
            .any(|w| self.obstacles.iter().any(|o| o.hits_segment(w[0], w[1])))
    }
}

/// An n-link arm; see the [module docs](self).
#[derive(Clone, Debug)]
pub struct ChainArm {
    scene: ChainScene,
    /// State of each configuration (mixed radix, joint 1 most significant),
    /// `NO_STATE` if prohibited.
    config_state: Vec<StateId>,
    /// Configuration index of each state.
    state_config: Vec<u32>,
    labels: Vec<String>,
}

impl ChainArm {
    /// The world of a scene: checks every configuration for collisions.
    ///
    /// # Complexity
    /// O(configurations · links · obstacles) collision tests.
    ///
    /// # Errors
    /// [`Error::InvalidWorld`] (naming `name`) for no links, more than
    /// [`MAX_LINKS`], link and joint counts that differ, a link that is not
    /// positive, a joint with no cells (or limits and one cell), more than
    /// [`MAX_CONFIGURATIONS`], or every configuration prohibited.
    pub fn new(scene: ChainScene, name: &str) -> Result<Self> {
        let bad = |message: String| Error::InvalidWorld {
            file: name.to_string(),
            message,
        };
        let n = scene.links.len();
        if n == 0 || n > MAX_LINKS || n * 2 > MAX_ACTIONS || scene.joints.len() != n {
            return Err(bad(format!(
                "{n} links and {} joints: expected from 1 to {MAX_LINKS} links, one joint each",
                scene.joints.len()
            )));
        }
        if !scene.links.iter().all(|&l| l.is_finite() && l > 0.0) {
            return Err(bad(format!("link lengths {:?} must be positive", scene.links)));
        }
        if let Some(k) = scene
            .joints
            .iter()
            .position(|j| j.cells == 0 || (!j.wraps() && j.cells < 2))
        {
            return Err(bad(format!(
                "joint {} has {} cells: expected at least 1 (2 with limits)",
                k + 1,
                scene.joints[k].cells
            )));
        }
        let total = scene
            .joints
            .iter()
            .try_fold(1usize, |t, j| t.checked_mul(j.cells))
            .filter(|&t| t <= MAX_CONFIGURATIONS)
            .ok_or_else(|| {
                let cells: Vec<String> = scene.joints.iter().map(|j| j.cells.to_string()).collect();
                bad(format!(
                    "{} joint cells is more than {MAX_CONFIGURATIONS} configurations",
                    cells.join(" x ")
                ))
            })?;
        let mut config_state = vec![NO_STATE; total];
        let mut state_config = Vec::new();
        let mut cells = vec![0; n];
        for (c, state) in config_state.iter_mut().enumerate() {
            decode(&scene.joints, c, &mut cells);
            if !scene.prohibited(&cells) {
                *state = state_config.len() as StateId;
                state_config.push(c as u32);
            }
        }
        if state_config.is_empty() {
            return Err(bad(
                "every configuration is prohibited (is the base inside an obstacle or outside the workspace?)".into(),
            ));
        }
        let labels = (1..=n)
            .flat_map(|k| [format!("j{k}+"), format!("j{k}-")])
            .collect();
        Ok(ChainArm {
            scene,
            config_state,
            state_config,
            labels,
        })
    }

    /// A 3-link arm in the paper's workspace (see the [module docs](self))
    /// with `cells` cells on every joint.
    ///
    /// # Errors
    /// [`Error::InvalidWorld`] when `cells` is 0 or more than 256 (256³ is
    /// [`MAX_CONFIGURATIONS`]).
    pub fn paper3(cells: usize) -> Result<Self> {
        let name = format!("paper-arm3:{cells}");
        if !(1..=256).contains(&cells) {
            return Err(Error::InvalidWorld {
                file: name,
                message: "the resolution must be from 1 to 256 cells per joint".into(),
            });
        }
        let paper = Scene::paper(cells)?;
        let joint = Joint {
            cells,
            range: JointRange::Wrap { offset: 0.0 },
        };
        let scene = ChainScene {
            workspace: paper.workspace,
            base: paper.base,
            links: PAPER_ARM3_LINKS.to_vec(),
            joints: vec![joint; 3],
            obstacles: paper.obstacles,
        };
        Self::new(scene, &name)
    }

    /// Parses a scene file of any number of links (the 2-link format with
    /// `links` a list and one `[[joint]]` table per link) and builds its
    /// world.
    ///
    /// # Errors
    /// As [`Scene::from_toml`] (naming the line) and [`new`](Self::new).
    pub fn from_toml(text: &str, file: &str) -> Result<Self> {
        Self::new(super::scene::chain_from_toml(text, file)?, file)
    }

    /// The world of a `paper-arm3` or `paper-arm3:R` spec.
    ///
    /// # Errors
    /// [`Error::InvalidWorld`] when `R` is not an integer from 1 to 256.
    pub fn paper3_spec(spec: &str) -> Result<Self> {
        let cells = match spec.strip_prefix("paper-arm3") {
            Some("") => PAPER_ARM3_DEFAULT_CELLS,
            Some(rest) => rest
                .strip_prefix(':')
                .and_then(|r| r.parse::<usize>().ok())
                .filter(|r| (1..=256).contains(r))
                .ok_or_else(|| Error::InvalidWorld {
                    file: spec.to_string(),
                    message: "expected paper-arm3 or paper-arm3:R with R cells per joint, from 1 to 256"
                        .into(),
                })?,
            None => {
                return Err(Error::InvalidWorld {
                    file: spec.to_string(),
                    message: "not a paper-arm3 spec".into(),
                });
            }
        };
        Self::paper3(cells)
    }

    /// The scene.
    pub fn scene(&self) -> &ChainScene {
        &self.scene
    }

    /// Number of links (and joints).
    pub fn links(&self) -> usize {
        self.scene.links.len()
    }

    /// Number of free configurations, which is the number of states.
    pub fn free_count(&self) -> usize {
        self.state_config.len()
    }

    /// The state of configuration `cells`; `None` when it is prohibited,
    /// outside the grid or has the wrong number of joints.
    pub fn state_at(&self, cells: &[usize]) -> Option<StateId> {
        if cells.len() != self.links() {
            return None;
        }
        let mut c = 0usize;
        for (j, &x) in self.scene.joints.iter().zip(cells) {
            if x >= j.cells {
                return None;
            }
            c = c * j.cells + x;
        }
        match self.config_state[c] {
            NO_STATE => None,
            s => Some(s),
        }
    }

    /// The configuration of a state, joint 1 first.
    ///
    /// # Panics
    /// If `state` is not below [`free_count`](Self::free_count).
    pub fn config_of(&self, state: StateId) -> Vec<usize> {
        let mut cells = vec![0; self.links()];
        decode(
            &self.scene.joints,
            self.state_config[state as usize] as usize,
            &mut cells,
        );
        cells
    }

    /// The joint points, base first, of a state.
    pub fn forward(&self, state: StateId) -> Vec<Point> {
        self.scene.forward(&self.config_of(state))
    }
}

/// Configuration index `c` as cells, joint 1 most significant.
fn decode(joints: &[Joint], mut c: usize, cells: &mut [usize]) {
    for (j, x) in joints.iter().zip(cells.iter_mut()).rev() {
        *x = c % j.cells;
        c /= j.cells;
    }
}

impl World for ChainArm {
    fn action_count(&self) -> usize {
        2 * self.links()
    }

    fn action_label(&self, action: ActionId) -> Cow<'_, str> {
        Cow::Borrowed(&self.labels[action])
    }

    fn state_label(&self, state: StateId) -> Cow<'_, str> {
        let cells: Vec<String> = self.config_of(state).iter().map(|c| c.to_string()).collect();
        Cow::Owned(cells.join(","))
    }

    fn state_by_label(&self, label: &str) -> Option<StateId> {
        let cells: Option<Vec<usize>> = label.split(',').map(|c| c.trim().parse().ok()).collect();
        self.state_at(&cells?)
    }

    fn step(&self, state: StateId, action: ActionId) -> Step {
        let mut cells = self.config_of(state);
        let k = action / 2;
        let to = self.scene.joints[k]
            .step(cells[k], action.is_multiple_of(2))
            .and_then(|c| {
                cells[k] = c;
                self.state_at(&cells)
            })
            .unwrap_or(state);
        Step { to, cost: 1.0 }
    }

    fn start_state(&self, rng: &mut SeededRng) -> StateId {
        rng.random_range(0..self.state_config.len()) as StateId
    }

    fn state_count_hint(&self) -> Option<usize> {
        Some(self.state_config.len())
    }
}

impl Model for ChainArm {
    fn state_count(&self) -> usize {
        self.state_config.len()
    }

    fn layout(&self) -> Layout<'_> {
        Layout::Chain(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::ArmWorld;

    /// The 2-link chain of the paper's scene is the paper's arm: the same
    /// free configurations, states, labels and moves.
    #[test]
    fn two_links_are_the_paper_arm() {
        let cells = 24;
        let paper = ArmWorld::paper(cells).unwrap();
        let s = paper.scene().clone();
        let chain = ChainArm::new(
            ChainScene {
                workspace: s.workspace,
                base: s.base,
                links: s.links.to_vec(),
                joints: s.joints.to_vec(),
                obstacles: s.obstacles.clone(),
            },
            "chain",
        )
        .unwrap();
        assert_eq!(chain.state_count(), paper.state_count());
        assert_eq!(chain.action_count(), paper.action_count());
        for st in 0..paper.state_count() as StateId {
            assert_eq!(chain.state_label(st), paper.state_label(st));
            for a in 0..4 {
                assert_eq!(chain.step(st, a), paper.step(st, a), "state {st} action {a}");
                assert_eq!(chain.action_label(a), paper.action_label(a));
            }
        }
    }

    #[test]
    fn three_links_step_one_joint_and_collide_per_link() {
        let arm = ChainArm::paper3(16).unwrap();
        assert_eq!(arm.action_count(), 6);
        assert!(arm.free_count() < 16 * 16 * 16);
        for st in (0..arm.state_count() as StateId).step_by(37) {
            let from = arm.config_of(st);
            assert_eq!(arm.state_by_label(&arm.state_label(st)), Some(st));
            for a in 0..6 {
                let to = arm.config_of(arm.step(st, a).to);
                let moved: Vec<usize> = (0..3).filter(|&k| from[k] != to[k]).collect();
                assert!(moved.is_empty() || moved == vec![a / 2], "{from:?} -{a}-> {to:?}");
                if let [k] = moved[..] {
                    let d = (to[k] + 16 - from[k]) % 16;
                    assert_eq!(d, if a % 2 == 0 { 1 } else { 15 });
                }
            }
        }
        // Straight up, the joints are at (12, 16), (12, 20) and the tip at
        // (12, 23): link 2 crosses the circle at (12, 19).
        let s = arm.scene();
        let up = 4; // 90° of 16 cells
        let pts = s.forward(&[up, 0, 0]);
        assert!((pts[3].y - 23.0).abs() < 1e-9 && (pts[3].x - 12.0).abs() < 1e-9);
        assert!(
            s.prohibited(&[up, 0, 0]),
            "straight up crosses the circle at (12, 19)"
        );
        assert_eq!(arm.state_at(&[up, 0, 0]), None);
        assert_eq!(arm.state_by_label("4,0"), None);
        assert_eq!(arm.state_by_label("4,0,0,0"), None);
    }

    #[test]
    fn bad_chains_are_refused() {
        let arm = ChainArm::paper3(4).unwrap();
        let mut s = arm.scene().clone();
        s.links.push(1.0);
        assert!(
            ChainArm::new(s.clone(), "x")
                .unwrap_err()
                .to_string()
                .contains("4 links and 3 joints")
        );
        s.links = vec![1.0, -1.0, 1.0];
        assert!(
            ChainArm::new(s, "x")
                .unwrap_err()
                .to_string()
                .contains("must be positive")
        );
        assert!(ChainArm::paper3(257).is_err());
        assert!(ChainArm::paper3_spec("paper-arm3:0").is_err());
        assert!(ChainArm::paper3_spec("paper-arm3:x").is_err());
        assert_eq!(
            ChainArm::paper3_spec("paper-arm3").unwrap().scene().joints[0].cells,
            16
        );
    }
}
