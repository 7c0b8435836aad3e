//! The arm's geometry: points and shapes of the workspace, the collision
//! tests between a link and an obstacle, the joints' cells and angles, and
//! the forward kinematics of a [`Scene`].

use std::f64::consts::TAU;

/// A point of the workspace.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Point {
    /// Horizontal coordinate.
    pub x: f64,
    /// Vertical coordinate (up).
    pub y: f64,
}

impl Point {
    pub(super) fn new(p: [f64; 2]) -> Self {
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
    pub(super) fn step(&self, i: usize, up: bool) -> Option<usize> {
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

/// Kinematics and collisions.
impl Scene {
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
pub(super) fn check_convex(pts: &[Point]) -> std::result::Result<(), &'static str> {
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
