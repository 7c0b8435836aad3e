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

use std::borrow::Cow;
use std::f64::consts::TAU;

use rand::RngExt;
use serde::Deserialize;
use toml::Spanned;

use super::{ActionId, Layout, Model, StateId, Step, World};
use crate::SeededRng;
use crate::error::{Error, Result};

/// The paper's scene as a scene file; see the [module docs](self).
pub const PAPER_ARM_SCENE: &str = include_str!("../../examples/paper-arm.toml");

/// Joint resolution of `paper-arm` when the spec gives none.
pub const PAPER_ARM_DEFAULT_CELLS: usize = 64;

/// The most configurations (free and prohibited together) a scene may have:
/// 2^24, for example 4096 × 4096 cells.
pub const MAX_CONFIGURATIONS: usize = 1 << 24;

/// A point of the workspace.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Point {
    /// Horizontal coordinate.
    pub x: f64,
    /// Vertical coordinate (up).
    pub y: f64,
}

impl Point {
    fn new(p: [f64; 2]) -> Self {
        Point { x: p[0], y: p[1] }
    }
    fn sub(self, o: Point) -> Point {
        Point {
            x: self.x - o.x,
            y: self.y - o.y,
        }
    }
    fn dot(self, o: Point) -> f64 {
        self.x * o.x + self.y * o.y
    }
    fn cross(self, o: Point) -> f64 {
        self.x * o.y - self.y * o.x
    }
}

/// A closed axis-aligned rectangle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    /// Lower-left corner.
    pub min: Point,
    /// Upper-right corner.
    pub max: Point,
}

impl Rect {
    /// Whether `p` lies in the closed rectangle.
    pub fn contains(&self, p: Point) -> bool {
        (self.min.x..=self.max.x).contains(&p.x) && (self.min.y..=self.max.y).contains(&p.y)
    }
    fn corners(&self) -> [Point; 4] {
        [
            self.min,
            Point {
                x: self.max.x,
                y: self.min.y,
            },
            self.max,
            Point {
                x: self.min.x,
                y: self.max.y,
            },
        ]
    }
}

/// An obstacle: a closed region no link may touch.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum Obstacle {
    /// A disc.
    Circle {
        /// Its centre.
        center: Point,
        /// Its radius, positive.
        radius: f64,
    },
    /// An axis-aligned rectangle.
    Rectangle(Rect),
    /// A convex polygon, corners in order (either direction).
    Polygon(Vec<Point>),
}

impl Obstacle {
    /// Whether the closed segment `a`–`b` touches or crosses the obstacle.
    pub fn hits_segment(&self, a: Point, b: Point) -> bool {
        match self {
            Obstacle::Circle { center, radius } => segment_point_distance(a, b, *center) <= *radius,
            Obstacle::Rectangle(r) => segment_hits_convex(a, b, &r.corners()),
            Obstacle::Polygon(points) => segment_hits_convex(a, b, points),
        }
    }
}

/// Distance from `p` to the closed segment `a`–`b`.
fn segment_point_distance(a: Point, b: Point, p: Point) -> f64 {
    let ab = b.sub(a);
    let len2 = ab.dot(ab);
    let t = if len2 > 0.0 {
        (p.sub(a).dot(ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let closest = Point {
        x: a.x + t * ab.x,
        y: a.y + t * ab.y,
    };
    let d = p.sub(closest);
    d.dot(d).sqrt()
}

/// Separating-axis test between a closed segment and a closed convex
/// polygon: they are disjoint exactly when their projections on some edge
/// normal of either shape are disjoint.
fn segment_hits_convex(a: Point, b: Point, poly: &[Point]) -> bool {
    let separated_on = |axis: Point| {
        let (s0, s1) = (a.dot(axis), b.dot(axis));
        let (smin, smax) = (s0.min(s1), s0.max(s1));
        let (pmin, pmax) = poly
            .iter()
            .map(|p| p.dot(axis))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            });
        smax < pmin || pmax < smin
    };
    let d = b.sub(a);
    if separated_on(Point { x: -d.y, y: d.x }) || separated_on(d) {
        return false;
    }
    !(0..poly.len()).any(|k| {
        let e = poly[(k + 1) % poly.len()].sub(poly[k]);
        separated_on(Point { x: -e.y, y: e.x })
    })
}

/// How a joint's cells map to angles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JointRange {
    /// The joint turns all the way round: cell `i` stands for
    /// `offset + 2π i / cells`, and the last cell is next to cell 0.
    Wrap {
        /// Angle of cell 0, radians.
        offset: f64,
    },
    /// The joint stops at its limits: cell 0 stands for `lo`, the last cell
    /// for `hi`, evenly spaced between.
    Limits {
        /// Angle of cell 0, radians.
        lo: f64,
        /// Angle of the last cell, radians.
        hi: f64,
    },
}

/// One joint: its resolution and the angle of each cell.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Joint {
    /// Number of cells (positions) of the joint.
    pub cells: usize,
    /// Which angles the cells stand for.
    pub range: JointRange,
}

impl Joint {
    /// The angle (radians) cell `i` stands for.
    pub fn angle(&self, i: usize) -> f64 {
        match self.range {
            JointRange::Wrap { offset } => offset + TAU * i as f64 / self.cells as f64,
            JointRange::Limits { lo, hi } => lo + (hi - lo) * i as f64 / (self.cells - 1) as f64,
        }
    }

    /// Whether the joint wraps around.
    pub fn wraps(&self) -> bool {
        matches!(self.range, JointRange::Wrap { .. })
    }

    /// The cell one step up (`up`) or down from `i`, or `None` past a limit.
    fn step(&self, i: usize, up: bool) -> Option<usize> {
        match (up, self.wraps()) {
            (true, true) => Some((i + 1) % self.cells),
            (false, true) => Some((i + self.cells - 1) % self.cells),
            (true, false) => (i + 1 < self.cells).then_some(i + 1),
            (false, false) => i.checked_sub(1),
        }
    }
}

/// An arm's scene: workspace, arm geometry, joints and obstacles.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// The closed rectangle every point of the arm must stay in.
    pub workspace: Rect,
    /// Position of joint 1.
    pub base: Point,
    /// Lengths of link 1 and link 2.
    pub links: [f64; 2],
    /// Joint 1 (absolute angle of link 1) and joint 2 (angle of link 2
    /// relative to link 1).
    pub joints: [Joint; 2],
    /// The obstacles.
    pub obstacles: Vec<Obstacle>,
}

impl Scene {
    /// Parses a scene file (see the [module docs](self)). `file` names it in
    /// error messages.
    ///
    /// # Errors
    /// [`Error::Parse`] naming the line: TOML syntax errors, missing or
    /// unknown keys and wrong types (located by the TOML parser), and values
    /// that make no sense (an empty workspace, a non-positive length or
    /// radius, a polygon that is not convex, joints with too many cells …).
    pub fn from_toml(text: &str, file: &str) -> Result<Self> {
        let def: SceneDef = toml::from_str(text).map_err(|e| Error::Parse {
            file: file.to_string(),
            line: e.span().map_or(1, |s| line_of(text, s.start)),
            message: e.message().trim_end().to_string(),
        })?;
        let at = |span: std::ops::Range<usize>, message: String| Error::Parse {
            file: file.to_string(),
            line: line_of(text, span.start),
            message,
        };
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());

        let ws = def.workspace.get_ref();
        let (wx, wy) = (ws.x.0, ws.y.0);
        if !finite(&[wx[0], wx[1], wy[0], wy[1]]) || wx[0] >= wx[1] || wy[0] >= wy[1] {
            return Err(at(
                def.workspace.span(),
                format!(
                    "workspace x = {:?}, y = {:?} is empty: expected [min, max] with min < max",
                    wx, wy
                ),
            ));
        }
        let workspace = Rect {
            min: Point::new([wx[0], wy[0]]),
            max: Point::new([wx[1], wy[1]]),
        };

        let arm = def.arm.get_ref();
        let (base, links) = (arm.base.0, arm.links.0);
        if !finite(&base) {
            return Err(at(def.arm.span(), "arm base must be finite".into()));
        }
        if !links.iter().all(|&l| l.is_finite() && l > 0.0) {
            return Err(at(
                def.arm.span(),
                format!("link lengths {:?} must be positive", links),
            ));
        }

        if def.joint.get_ref().len() != 2 {
            return Err(at(
                def.joint.span(),
                format!(
                    "{} [[joint]] tables: expected exactly two (joint 1, then joint 2)",
                    def.joint.get_ref().len()
                ),
            ));
        }
        let mut joints = [Joint {
            cells: 1,
            range: JointRange::Wrap { offset: 0.0 },
        }; 2];
        for (k, j) in def.joint.get_ref().iter().enumerate() {
            let span = j.span();
            let j = j.get_ref();
            if j.cells == 0 {
                return Err(at(
                    span,
                    format!("joint {} has 0 cells: expected at least 1", k + 1),
                ));
            }
            let range = match (j.offset_deg, j.limits_deg) {
                (Some(_), Some(_)) => {
                    return Err(at(
                        span,
                        format!(
                            "joint {} gives both offset_deg and limits_deg: a joint either wraps (offset_deg) or stops at limits (limits_deg)",
                            k + 1
                        ),
                    ));
                }
                (None, Some(Pair([lo, hi]))) => {
                    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                        return Err(at(
                            span,
                            format!(
                                "joint {} limits_deg = [{lo}, {hi}]: expected [low, high] with low < high",
                                k + 1
                            ),
                        ));
                    }
                    if j.cells < 2 {
                        return Err(at(
                            span,
                            format!(
                                "joint {} has limits but 1 cell: expected at least 2, one at each limit",
                                k + 1
                            ),
                        ));
                    }
                    JointRange::Limits {
                        lo: lo.to_radians(),
                        hi: hi.to_radians(),
                    }
                }
                (offset, None) => {
                    let offset = offset.unwrap_or(0.0);
                    if !offset.is_finite() {
                        return Err(at(span, format!("joint {} offset_deg must be finite", k + 1)));
                    }
                    JointRange::Wrap {
                        offset: offset.to_radians(),
                    }
                }
            };
            joints[k] = Joint {
                cells: j.cells,
                range,
            };
        }
        if joints[0]
            .cells
            .checked_mul(joints[1].cells)
            .is_none_or(|c| c > MAX_CONFIGURATIONS)
        {
            return Err(at(
                def.joint.span(),
                format!(
                    "{} x {} joint cells is more than {MAX_CONFIGURATIONS} configurations",
                    joints[0].cells, joints[1].cells
                ),
            ));
        }

        let mut obstacles = Vec::with_capacity(def.obstacle.len());
        for (k, o) in def.obstacle.iter().enumerate() {
            let span = o.span();
            let bad = |what: String| at(span.clone(), format!("obstacle {}: {what}", k + 1));
            obstacles.push(match o.get_ref() {
                ObstacleDef::Circle { center, radius } => {
                    let center = &center.0;
                    if !(finite(center) && radius.is_finite() && *radius > 0.0) {
                        return Err(bad(format!(
                            "circle at {center:?} of radius {radius}: expected a finite centre and a positive radius"
                        )));
                    }
                    Obstacle::Circle {
                        center: Point::new(*center),
                        radius: *radius,
                    }
                }
                ObstacleDef::Rectangle { x, y } => {
                    let (x, y) = (&x.0, &y.0);
                    if !finite(&[x[0], x[1], y[0], y[1]]) || x[0] > x[1] || y[0] > y[1] {
                        return Err(bad(format!(
                            "rectangle x = {x:?}, y = {y:?}: expected [min, max] with min <= max"
                        )));
                    }
                    Obstacle::Rectangle(Rect {
                        min: Point::new([x[0], y[0]]),
                        max: Point::new([x[1], y[1]]),
                    })
                }
                ObstacleDef::Polygon { points } => {
                    let points: Vec<[f64; 2]> = points.iter().map(|p| p.0).collect();
                    let pts: Vec<Point> = points.iter().map(|&p| Point::new(p)).collect();
                    if let Err(why) = check_convex(&pts) {
                        return Err(bad(format!("polygon {points:?} {why}")));
                    }
                    Obstacle::Polygon(pts)
                }
            });
        }
        Ok(Scene {
            workspace,
            base: Point::new(base),
            links,
            joints,
            obstacles,
        })
    }

    /// The paper's scene (see the [module docs](self)) with `cells` cells on
    /// both joints.
    ///
    /// # Errors
    /// [`Error::InvalidWorld`] when `cells` is 0 or more than 4096.
    pub fn paper(cells: usize) -> Result<Self> {
        if !(1..=4096).contains(&cells) {
            return Err(Error::InvalidWorld {
                file: format!("paper-arm:{cells}"),
                message: "the resolution must be from 1 to 4096 cells per joint".into(),
            });
        }
        let mut scene = Scene::from_toml(PAPER_ARM_SCENE, "examples/paper-arm.toml")
            .expect("the built-in paper-arm scene parses");
        for j in &mut scene.joints {
            j.cells = cells;
        }
        Ok(scene)
    }

    /// Joint angles `(θ1, θ2)`, radians, of configuration `(i, j)`.
    pub fn angles(&self, i: usize, j: usize) -> (f64, f64) {
        (self.joints[0].angle(i), self.joints[1].angle(j))
    }

    /// Base, elbow and tip positions for joint angles `(θ1, θ2)` (θ2 relative
    /// to link 1).
    pub fn forward_angles(&self, theta1: f64, theta2: f64) -> [Point; 3] {
        let (s1, c1) = theta1.sin_cos();
        let (s12, c12) = (theta1 + theta2).sin_cos();
        let elbow = Point {
            x: self.base.x + self.links[0] * c1,
            y: self.base.y + self.links[0] * s1,
        };
        let tip = Point {
            x: elbow.x + self.links[1] * c12,
            y: elbow.y + self.links[1] * s12,
        };
        [self.base, elbow, tip]
    }

    /// Base, elbow and tip positions of configuration `(i, j)`.
    pub fn forward(&self, i: usize, j: usize) -> [Point; 3] {
        let (t1, t2) = self.angles(i, j);
        self.forward_angles(t1, t2)
    }

    /// Whether joint angles `(θ1, θ2)` are prohibited: a link touches or
    /// crosses an obstacle, or the arm leaves the workspace.
    pub fn prohibited_angles(&self, theta1: f64, theta2: f64) -> bool {
        let [base, elbow, tip] = self.forward_angles(theta1, theta2);
        if ![base, elbow, tip].iter().all(|&p| self.workspace.contains(p)) {
            return true;
        }
        self.obstacles
            .iter()
            .any(|o| o.hits_segment(base, elbow) || o.hits_segment(elbow, tip))
    }

    /// Whether configuration `(i, j)` is prohibited.
    pub fn prohibited(&self, i: usize, j: usize) -> bool {
        let (t1, t2) = self.angles(i, j);
        self.prohibited_angles(t1, t2)
    }
}

/// Checks that `pts` is a convex polygon with positive area, corners in
/// order, turning once around.
fn check_convex(pts: &[Point]) -> std::result::Result<(), &'static str> {
    if pts.len() < 3 {
        return Err("has fewer than 3 corners");
    }
    if !pts.iter().all(|p| p.x.is_finite() && p.y.is_finite()) {
        return Err("has a corner that is not finite");
    }
    let n = pts.len();
    let (mut pos, mut neg, mut turning) = (false, false, 0.0f64);
    for k in 0..n {
        let e1 = pts[(k + 1) % n].sub(pts[k]);
        let e2 = pts[(k + 2) % n].sub(pts[(k + 1) % n]);
        let c = e1.cross(e2);
        pos |= c > 0.0;
        neg |= c < 0.0;
        turning += c.atan2(e1.dot(e2));
    }
    if pos && neg {
        return Err("is not convex: expected the corners of a convex polygon, in order");
    }
    if !pos && !neg {
        return Err("has no area: its corners lie on a line");
    }
    // A star (pentagram) turns twice; a convex polygon once.
    if (turning.abs() - TAU).abs() > 1e-6 {
        return Err("winds around more than once: expected the corners of a convex polygon, in order");
    }
    Ok(())
}

/// 1-based line of byte `offset` in `text`.
fn line_of(text: &str, offset: usize) -> usize {
    text.as_bytes()[..offset.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// Two numbers written `[a, b]`. (A plain `[f64; 2]` would silently drop
/// a third number.)
#[derive(Clone, Copy, Deserialize)]
#[serde(try_from = "Vec<f64>")]
struct Pair([f64; 2]);

impl TryFrom<Vec<f64>> for Pair {
    type Error = String;
    fn try_from(v: Vec<f64>) -> std::result::Result<Self, String> {
        match v[..] {
            [a, b] => Ok(Pair([a, b])),
            _ => Err(format!("expected two numbers [a, b], found {}", v.len())),
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneDef {
    workspace: Spanned<WorkspaceDef>,
    arm: Spanned<ArmDef>,
    joint: Spanned<Vec<Spanned<JointDef>>>,
    #[serde(default)]
    obstacle: Vec<Spanned<ObstacleDef>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct WorkspaceDef {
    x: Pair,
    y: Pair,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ArmDef {
    base: Pair,
    links: Pair,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct JointDef {
    cells: usize,
    offset_deg: Option<f64>,
    limits_deg: Option<Pair>,
}

#[derive(Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
enum ObstacleDef {
    Circle { center: Pair, radius: f64 },
    Rectangle { x: Pair, y: Pair },
    Polygon { points: Vec<Pair> },
}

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
        let cells = match spec.strip_prefix("paper-arm") {
            Some("") => PAPER_ARM_DEFAULT_CELLS,
            Some(rest) => rest
                .strip_prefix(':')
                .and_then(|r| r.parse::<usize>().ok())
                .filter(|r| (1..=4096).contains(r))
                .ok_or_else(|| Error::InvalidWorld {
                    file: spec.to_string(),
                    message: "expected paper-arm or paper-arm:R with R cells per joint, from 1 to 4096"
                        .into(),
                })?,
            None => {
                return Err(Error::InvalidWorld {
                    file: spec.to_string(),
                    message: "not a paper-arm spec".into(),
                });
            }
        };
        Self::paper(cells)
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
    const TINY: &str = include_str!("../../tests/data/tiny-arm.toml");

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

    /// Independent references: Liang–Barsky clipping for rectangles,
    /// "an end inside or an edge crossed" for convex polygons.
    fn clip_hits(a: Point, b: Point, r: &Rect) -> bool {
        let d = b.sub(a);
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for (p, q) in [
            (-d.x, a.x - r.min.x),
            (d.x, r.max.x - a.x),
            (-d.y, a.y - r.min.y),
            (d.y, r.max.y - a.y),
        ] {
            if p == 0.0 {
                if q < 0.0 {
                    return false;
                }
            } else if p < 0.0 {
                t0 = t0.max(q / p);
            } else {
                t1 = t1.min(q / p);
            }
        }
        t0 <= t1
    }

    fn edges_hit(a: Point, b: Point, poly: &[Point]) -> bool {
        let orient = |p: Point, q: Point, r: Point| q.sub(p).cross(r.sub(p));
        let n = poly.len();
        let sign = orient(poly[0], poly[1], poly[2]).signum();
        let inside = |p: Point| (0..n).all(|k| orient(poly[k], poly[(k + 1) % n], p) * sign >= 0.0);
        let crosses = |p: Point, q: Point| {
            let (d1, d2) = (orient(a, b, p), orient(a, b, q));
            let (d3, d4) = (orient(p, q, a), orient(p, q, b));
            d1 * d2 <= 0.0 && d3 * d4 <= 0.0
        };
        inside(a) || inside(b) || (0..n).any(|k| crosses(poly[k], poly[(k + 1) % n]))
    }

    proptest::proptest! {
        #[test]
        fn separating_axes_agree_with_clipping(
            ax in -5.0..5.0f64, ay in -5.0..5.0f64, bx in -5.0..5.0f64, by in -5.0..5.0f64,
            x0 in -4.0..4.0f64, w in 0.1..4.0f64, y0 in -4.0..4.0f64, h in 0.1..4.0f64,
            cx in -3.0..3.0f64, cy in -3.0..3.0f64, rot in 0.0..6.3f64, k in 3usize..8,
        ) {
            let (a, b) = (Point { x: ax, y: ay }, Point { x: bx, y: by });
            let r = Rect { min: Point { x: x0, y: y0 }, max: Point { x: x0 + w, y: y0 + h } };
            proptest::prop_assert_eq!(Obstacle::Rectangle(r).hits_segment(a, b), clip_hits(a, b, &r));
            // A regular k-gon of radius 2, turned by `rot`.
            let poly: Vec<Point> = (0..k)
                .map(|i| {
                    let t = rot + TAU * i as f64 / k as f64;
                    Point { x: cx + 2.0 * t.cos(), y: cy + 2.0 * t.sin() }
                })
                .collect();
            proptest::prop_assert_eq!(Obstacle::Polygon(poly.clone()).hits_segment(a, b), edges_hit(a, b, &poly));
        }
    }

    #[test]
    fn segment_tests_count_touching() {
        let p = |x, y| Point { x, y };
        let sq = Obstacle::Rectangle(Rect {
            min: p(0.0, 0.0),
            max: p(1.0, 1.0),
        });
        assert!(sq.hits_segment(p(1.0, 2.0), p(1.0, 1.0))); // ends on a corner
        assert!(sq.hits_segment(p(-1.0, 0.5), p(2.0, 0.5))); // crosses, both ends outside
        assert!(sq.hits_segment(p(0.2, 0.2), p(0.3, 0.3))); // inside
        assert!(!sq.hits_segment(p(1.5, -1.0), p(2.5, 1.0)));
        assert!(!sq.hits_segment(p(-0.5, 1.0), p(1.0, 2.5))); // passes the corner diagonally
        let tri = Obstacle::Polygon(vec![p(0.0, 0.0), p(2.0, 0.0), p(0.0, 2.0)]);
        assert!(tri.hits_segment(p(1.0, 1.0), p(3.0, 3.0))); // touches the hypotenuse
        assert!(!tri.hits_segment(p(1.1, 1.1), p(3.0, 3.0)));
        let c = Obstacle::Circle {
            center: p(0.0, 0.0),
            radius: 1.0,
        };
        assert!(c.hits_segment(p(-2.0, 1.0), p(2.0, 1.0))); // tangent
        assert!(!c.hits_segment(p(-2.0, 1.01), p(2.0, 1.01)));
        assert!(!c.hits_segment(p(1.5, 0.0), p(3.0, 0.0)));
    }

    #[test]
    fn malformed_scenes_name_the_line() {
        let err = |text: &str| match Scene::from_toml(text, "s.toml") {
            Ok(_) => panic!("accepted:\n{text}"),
            Err(e) => e.to_string(),
        };
        let with = |from: &str, to: &str| {
            assert!(TINY.contains(from));
            TINY.replacen(from, to, 1)
        };
        // TOML syntax and type errors, located by the toml crate.
        let e = err(&with("links = [1, 1]", "links = [1 1]"));
        assert!(e.starts_with("s.toml:8: "), "{e}");
        let e = err(&with("links = [1, 1]", "links = [1, 1, 1]"));
        assert_eq!(e, "s.toml:8: expected two numbers [a, b], found 3");
        let e = err(&with(
            "cells = 4\n\n[[joint]]",
            "cells = 4\nlimit_deg = 3\n\n[[joint]]",
        ));
        assert!(e.starts_with("s.toml:12: ") && e.contains("limit_deg"), "{e}");
        let e = err(&with("type = \"circle\"", "type = \"oval\""));
        assert!(e.starts_with("s.toml:") && e.contains("oval"), "{e}");
        // Values checked by asad, located through the spans.
        let e = err(&with("radius = 0.25", "radius = 0"));
        assert!(e.starts_with("s.toml:21: obstacle 2: circle"), "{e}");
        let e = err(&with("[-1.0, -0.8]]", "[-1.0, -0.8], [-1.0, -1.1]]"));
        assert!(
            e.starts_with("s.toml:26: obstacle 3: polygon") && e.contains("not convex"),
            "{e}"
        );
        let e = err(&with("x = [-1.5, 10]", "x = [10, -1.5]"));
        assert!(e.starts_with("s.toml:2: workspace"), "{e}");
        let e = err(&with("[[joint]]\ncells = 4\n\n[[obstacle]]", "[[obstacle]]"));
        assert!(e.contains("1 [[joint]] tables: expected exactly two"), "{e}");
        let e = err(&with(
            "cells = 4\n\n[[obstacle]]",
            "cells = 4\nlimits_deg = [0, 90]\noffset_deg = 1\n\n[[obstacle]]",
        ));
        assert!(e.starts_with("s.toml:13: joint 2 gives both"), "{e}");
        let star = "points = [[0, 10], [6, -8], [-9.5, 3], [9.5, 3], [-6, -8]]";
        let e = err(&with("points = [[-1.2, -1.2], [-0.8, -1.2], [-1.0, -0.8]]", star));
        assert!(e.contains("winds around more than once"), "{e}");
        let e = ArmWorld::from_toml(&with("base = [0, 0]", "base = [2, 0.5]"), "s.toml").unwrap_err();
        assert!(e.to_string().contains("every configuration is prohibited"), "{e}");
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

    #[test]
    fn the_example_file_is_the_built_in_scene() {
        let file = Scene::from_toml(
            &std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/paper-arm.toml"))
                .unwrap(),
            "examples/paper-arm.toml",
        )
        .unwrap();
        assert_eq!(file, Scene::paper(64).unwrap());
        assert_eq!(file.obstacles.len(), 3);
    }
}
