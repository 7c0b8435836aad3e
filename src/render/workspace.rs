//! The arm in its workspace (the paper's Figure 4a): obstacles, and the arm
//! at each pose along the path, fading in from start to goal.

use super::frame::{Axis, Frame, Swatch, nice_step, ticks_between};
use super::{
    ARM, BACKGROUND, GOAL, INK, Image, OBSTACLE, Options, Picture, PixelMap, REACH, Route, START, WORKSPACE,
    number, route_lines, step_line,
};
use crate::world::arm::{ArmWorld, ChainArm, Obstacle, Point, Rect};
use crate::world::{Model, StateId};

/// The most poses drawn between start and goal; longer paths show every
/// k-th pose so that the arm stays readable.
const MAX_POSES: usize = 40;
/// Opacity of the first and last in-between pose.
const FADE: (f64, f64) = (0.12, 0.55);
const TRACE: [u8; 3] = [110, 110, 125];
/// Opacity of the start and goal poses in a frame of an animation, behind
/// the arm where it is now.
const GHOST: f64 = 0.4;

/// What the workspace picture needs of an arm of any number of links.
struct Arm<'a> {
    world: &'a dyn Model,
    workspace: Rect,
    base: Point,
    links: Vec<f64>,
    obstacles: &'a [Obstacle],
    /// The joint points of a state, base first.
    points: &'a dyn Fn(StateId) -> Vec<Point>,
}

/// Draws the workspace; `at`, for a frame of an animation, is the index in
/// the route's path of the arm's pose now: the start and goal poses are
/// then faint, the tip's path drawn up to there and the arm solid there.
pub(super) fn draw(a: &ArmWorld, route: Option<&Route>, at: Option<usize>, options: &Options) -> Picture {
    let scene = a.scene();
    let points = |s| {
        let (i, j) = a.config_of(s);
        a.forward(i, j).to_vec()
    };
    let arm = Arm {
        world: a,
        workspace: scene.workspace,
        base: scene.base,
        links: scene.links.to_vec(),
        obstacles: &scene.obstacles,
        points: &points,
    };
    draw_arm_scene(&arm, route, at, options)
}

/// [`draw`] for an arm of any number of links.
pub(super) fn draw_chain(
    a: &ChainArm,
    route: Option<&Route>,
    at: Option<usize>,
    options: &Options,
) -> Picture {
    let scene = a.scene();
    let points = |s| a.forward(s);
    let arm = Arm {
        world: a,
        workspace: scene.workspace,
        base: scene.base,
        links: scene.links.clone(),
        obstacles: &scene.obstacles,
        points: &points,
    };
    draw_arm_scene(&arm, route, at, options)
}

/// `6 and 5`, `4, 4 and 3`.
fn lengths(links: &[f64]) -> String {
    let all: Vec<String> = links.iter().map(|&l| number(l)).collect();
    match all.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} and {last}", rest.join(", ")),
        _ => all.join(""),
    }
}

fn draw_arm_scene(a: &Arm<'_>, route: Option<&Route>, at: Option<usize>, options: &Options) -> Picture {
    let (min, max) = extent(a.workspace, a.obstacles);
    let (ww, wh) = (max.x - min.x, max.y - min.y);
    let scale = options.size as f64 / ww.max(wh);
    let (bw, bh) = ((ww * scale).round() as u32, (wh * scale).round() as u32);
    let now = match (route.map(|r| &r.path), at) {
        (Some(Ok(p)), Some(k)) => Some((k.min(p.states.len() - 1), p)),
        _ => None,
    };
    let poses = match now {
        Some(_) => Vec::new(),
        None => route.map(poses).unwrap_or_default(),
    };
    let mut lines = route_lines(a.world, route);
    if let (Some(r), Some((k, _))) = (route, now) {
        lines.extend(step_line(a.world, r, k));
    }
    let frame = Frame {
        title: format!(
            "{}: the arm (link{} {}) in its workspace, {} obstacle{}",
            options.name,
            if a.links.len() == 1 { "" } else { "s" },
            lengths(&a.links),
            a.obstacles.len(),
            if a.obstacles.len() == 1 { "" } else { "s" }
        ),
        lines,
        body: (bw, bh),
        x_axis: Some(axis(min.x, max.x, false, "x", scale)),
        y_axis: Some(axis(min.y, max.y, true, "y", scale)),
        legend: if now.is_some() {
            frame_legend()
        } else {
            legend(route)
        },
        outline: true,
    };
    let (mut img, origin) = frame.canvas();
    let plane = Plane {
        origin,
        min,
        max,
        scale,
    };
    img.fill_rect(origin.0 as i64, origin.1 as i64, bw as i64, bh as i64, BACKGROUND);
    paint_scene(&mut img, a, &plane);
    let link_w = (options.size as f64 / 90.0).max(3.0);
    let arm_at = |img: &mut Image, s, color, alpha| draw_arm(img, a, &plane, link_w, s, color, alpha);
    if let (Some(r), Some((k, path))) = (route, now) {
        arm_at(&mut img, r.from, START, Some(GHOST));
        arm_at(&mut img, r.to, GOAL, Some(GHOST));
        draw_trace(&mut img, a, &plane, &path.states[..=k]);
        arm_at(&mut img, path.states[k], ARM, None);
    } else if let Some(Ok(path)) = route.map(|r| &r.path) {
        draw_trace(&mut img, a, &plane, &path.states);
    }
    let k = poses.len();
    for (n, &s) in poses.iter().enumerate().skip(1).take(k.saturating_sub(2)) {
        let t = if k > 3 {
            (n - 1) as f64 / (k - 3) as f64
        } else {
            1.0
        };
        arm_at(&mut img, s, ARM, Some(FADE.0 + (FADE.1 - FADE.0) * t));
    }
    if let Some(r) = route.filter(|_| now.is_none()) {
        arm_at(&mut img, r.from, START, None);
        arm_at(&mut img, r.to, ARM, None);
    }
    let (bx, by) = plane.to_px(a.base);
    img.fill_circle(bx, by, link_w * 0.8, INK, 1.0);
    frame.decorate(&mut img);
    Picture {
        image: img,
        map: PixelMap::Plane {
            origin,
            min,
            max,
            scale,
        },
    }
}

/// The legend of a frame of an animation.
fn frame_legend() -> Vec<(Swatch, String)> {
    vec![
        (Swatch::Fill(OBSTACLE), "obstacle".to_string()),
        (Swatch::Ring(REACH), "the arm's reach".to_string()),
        (Swatch::Line(START), "start (faint)".into()),
        (Swatch::Line(GOAL), "goal (faint)".into()),
        (Swatch::Line(ARM), "the arm now".into()),
        (Swatch::Line(TRACE), "tip's path so far".into()),
    ]
}

/// An axis from `lo` to `hi` at `scale` pixels per unit, `flip`ped for y
/// (which grows up, pixels down).
fn axis(lo: f64, hi: f64, flip: bool, label: &str, scale: f64) -> Axis {
    let step = nice_step(hi - lo, 8);
    Axis {
        label: label.to_string(),
        ticks: ticks_between(lo, hi, step)
            .into_iter()
            .map(|v| {
                let px = if flip { (hi - v) * scale } else { (v - lo) * scale };
                (px, number(if v == 0.0 { 0.0 } else { v }))
            })
            .collect(),
    }
}

/// The drawing's extent: the workspace and every obstacle.
fn extent(workspace: Rect, obstacles: &[Obstacle]) -> (Point, Point) {
    let (mut min, mut max) = (workspace.min, workspace.max);
    let mut grow = |p: Point| {
        min = Point {
            x: min.x.min(p.x),
            y: min.y.min(p.y),
        };
        max = Point {
            x: max.x.max(p.x),
            y: max.y.max(p.y),
        };
    };
    for o in obstacles {
        match o {
            Obstacle::Circle { center, radius } => {
                grow(Point {
                    x: center.x - radius,
                    y: center.y - radius,
                });
                grow(Point {
                    x: center.x + radius,
                    y: center.y + radius,
                });
            }
            Obstacle::Rectangle(r) => {
                grow(r.min);
                grow(r.max);
            }
            Obstacle::Polygon(ps) => ps.iter().for_each(|&p| grow(p)),
        }
    }
    (min, max)
}

/// The legend: obstacles, the arm's reach, and the arm's poses and the
/// tip's path.
fn legend(route: Option<&Route>) -> Vec<(Swatch, String)> {
    let mut legend = vec![
        (Swatch::Fill(OBSTACLE), "obstacle".to_string()),
        (Swatch::Ring(REACH), "the arm's reach".to_string()),
    ];
    if let Some(r) = route {
        legend.push((Swatch::Line(START), "arm at the start".into()));
        if r.path.as_ref().is_ok_and(|p| p.states.len() > 2) {
            legend.push((Swatch::Fade(fade(FADE.0), fade(FADE.1)), "along the path".into()));
        }
        legend.push((Swatch::Line(ARM), "arm at the goal".into()));
        if r.path.is_ok() {
            legend.push((Swatch::Line(TRACE), "tip's path".into()));
        }
    }
    legend
}

/// Where the plane lies in the picture: `min` (bottom left) to `max`, y
/// up, `scale` pixels per unit from `origin`.
struct Plane {
    origin: (u32, u32),
    min: Point,
    max: Point,
    scale: f64,
}

impl Plane {
    /// The pixel position of `p`.
    fn to_px(&self, p: Point) -> (f64, f64) {
        (
            self.origin.0 as f64 + (p.x - self.min.x) * self.scale,
            self.origin.1 as f64 + (self.max.y - p.y) * self.scale,
        )
    }
}

/// Paints the workspace rectangle, the arm's reach and the obstacles.
fn paint_scene(img: &mut Image, scene: &Arm<'_>, plane: &Plane) {
    let to_px = |p: Point| plane.to_px(p);
    let ws = scene.workspace;
    let (wx0, wy0) = to_px(Point {
        x: ws.min.x,
        y: ws.max.y,
    });
    let (wx1, wy1) = to_px(Point {
        x: ws.max.x,
        y: ws.min.y,
    });
    img.fill_rect(
        wx0.round() as i64,
        wy0.round() as i64,
        (wx1 - wx0).round() as i64,
        (wy1 - wy0).round() as i64,
        WORKSPACE,
    );
    // Summed from the base out, as `l1 + l2` for the paper's arm.
    let reach = scene.links[1..].iter().fold(scene.links[0], |r, &l| r + l);
    let (bx, by) = to_px(scene.base);
    img.stroke_circle(bx, by, reach * plane.scale, 1.5, REACH, 1.0);
    for o in scene.obstacles {
        match o {
            Obstacle::Circle { center, radius } => {
                let (x, y) = to_px(*center);
                img.fill_circle(x, y, radius * plane.scale, OBSTACLE, 1.0);
            }
            Obstacle::Rectangle(r) => {
                let corners = [
                    r.min,
                    Point {
                        x: r.max.x,
                        y: r.min.y,
                    },
                    r.max,
                    Point {
                        x: r.min.x,
                        y: r.max.y,
                    },
                ];
                img.fill_convex(&corners.map(to_px), OBSTACLE, 1.0);
            }
            Obstacle::Polygon(ps) => {
                let pts: Vec<(f64, f64)> = ps.iter().map(|&p| to_px(p)).collect();
                img.fill_convex(&pts, OBSTACLE, 1.0);
            }
        }
    }
}

/// Draws the path of the arm's tip through `states`.
fn draw_trace(img: &mut Image, a: &Arm<'_>, plane: &Plane, states: &[StateId]) {
    let tips: Vec<(f64, f64)> = states
        .iter()
        .map(|&s| plane.to_px(*(a.points)(s).last().expect("an arm has a base")))
        .collect();
    for t in tips.windows(2) {
        img.stroke_segment(t[0], t[1], 1.5, TRACE, 0.9);
    }
}

/// Draws the arm at state `s` with links `link_w` pixels wide in `color`:
/// faded to opacity `alpha` for an in-between pose, or solid and outlined
/// (`None`) at the start and the goal.
fn draw_arm(
    img: &mut Image,
    a: &Arm<'_>,
    plane: &Plane,
    link_w: f64,
    s: StateId,
    color: [u8; 3],
    alpha: Option<f64>,
) {
    let p: Vec<(f64, f64)> = (a.points)(s).into_iter().map(|p| plane.to_px(p)).collect();
    let (alpha, outline) = alpha.map_or((1.0, true), |alpha| (alpha, false));
    if outline {
        for w in p.windows(2) {
            img.stroke_segment(w[0], w[1], link_w + 3.0, INK, alpha);
        }
    }
    for w in p.windows(2) {
        img.stroke_segment(w[0], w[1], link_w, color, alpha);
    }
    // The joints between links (the paper's elbow).
    for q in &p[1..p.len() - 1] {
        img.fill_circle(q.0, q.1, link_w * 0.35, INK, alpha);
    }
}

/// The poses to draw: the start, at most [`MAX_POSES`] evenly spread
/// in-between poses, and the goal.
fn poses(r: &Route) -> Vec<StateId> {
    match &r.path {
        Ok(p) => {
            let inner = &p.states[1..p.states.len() - 1];
            let every = inner.len().div_ceil(MAX_POSES).max(1);
            let mut v = vec![r.from];
            v.extend(inner.iter().skip(every / 2).step_by(every));
            v.push(r.to);
            v
        }
        Err(_) => vec![r.from, r.to],
    }
}

/// The arm's colour as it looks at opacity `alpha` over the workspace.
fn fade(alpha: f64) -> [u8; 3] {
    [0, 1, 2].map(|i| (WORKSPACE[i] as f64 + (ARM[i] as f64 - WORKSPACE[i] as f64) * alpha).round() as u8)
}
