//! The TOML scene format (see the [module docs](crate::world::arm)) and the
//! built-in `paper-arm[:R]` scene.

use std::ops::Range;

use serde::Deserialize;
use toml::Spanned;

use super::MAX_CONFIGURATIONS;
use super::geometry::{Joint, JointRange, Obstacle, Point, Rect, Scene, check_convex};
use crate::error::{Error, Result};
use crate::input::line_of;

/// The paper's scene as a scene file; see the [module docs](crate::world::arm).
pub const PAPER_ARM_SCENE: &str = include_str!("../../../examples/paper-arm.toml");

/// Joint resolution of `paper-arm` when the spec gives none.
pub const PAPER_ARM_DEFAULT_CELLS: usize = 64;

/// Reading a scene file.
impl Scene {
    /// Parses a scene file (see the [module docs](crate::world::arm)). `file`
    /// names it in error messages.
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
        let source = Source { text, file };
        let workspace = source.workspace(&def.workspace)?;
        let (base, links) = source.arm(&def.arm)?;
        let joints = source.joints(&def.joint)?;
        let obstacles = def
            .obstacle
            .iter()
            .enumerate()
            .map(|(k, o)| source.obstacle(k, o))
            .collect::<Result<Vec<_>>>()?;
        Ok(Scene {
            workspace,
            base: Point::new(base),
            links,
            joints,
            obstacles,
        })
    }

    /// The paper's scene (see the [module docs](crate::world::arm)) with `cells` cells on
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
}

/// Whether a scene file is an n-link arm's ([`chain_from_toml`]) rather
/// than the paper's 2-link arm's ([`Scene::from_toml`]): it is TOML with a
/// `joint` array of other than two tables (and not none), or with an arm
/// of no links or more than [`MAX_LINKS`](super::chain::MAX_LINKS), which
/// the n-link parser reports as a link count (the 2-link one could only
/// say that `links` is not two numbers).
pub(crate) fn is_chain_scene(text: &str) -> bool {
    let Ok(table) = toml::from_str::<toml::Table>(text) else {
        return false;
    };
    let joints = table.get("joint").and_then(|j| j.as_array()).map(Vec::len);
    let links = table
        .get("arm")
        .and_then(|a| a.get("links"))
        .and_then(|l| l.as_array())
        .map(Vec::len);
    joints.is_some_and(|n| n != 2 && n > 0) || links.is_some_and(|n| n == 0 || n > super::chain::MAX_LINKS)
}

/// Parses a scene file of an arm with any number of links: as
/// [`Scene::from_toml`], with `links` a list of one length per
/// `[[joint]]` table.
///
/// # Errors
/// As [`Scene::from_toml`]; [`Error::Parse`] when the number of links and
/// of joints differ or is not from 1 to [`MAX_LINKS`](super::chain::MAX_LINKS).
pub(crate) fn chain_from_toml(text: &str, file: &str) -> Result<super::ChainScene> {
    let def: ChainSceneDef = toml::from_str(text).map_err(|e| Error::Parse {
        file: file.to_string(),
        line: e.span().map_or(1, |s| line_of(text, s.start)),
        message: e.message().trim_end().to_string(),
    })?;
    let source = Source { text, file };
    let workspace = source.workspace(&def.workspace)?;
    let arm = def.arm.get_ref();
    let defs = def.joint.as_ref().map_or(&[][..], |j| j.get_ref());
    let n = arm.links.len();
    if !(1..=super::chain::MAX_LINKS).contains(&n) || defs.len() != n {
        return Err(source.at(
            def.arm.span(),
            format!(
                "{n} links and {} [[joint]] tables: expected from 1 to {} links, one [[joint]] table each",
                defs.len(),
                super::chain::MAX_LINKS
            ),
        ));
    }
    if !all_finite(&arm.base.0) {
        return Err(source.at(def.arm.span(), "arm base must be finite".into()));
    }
    if !arm.links.iter().all(|&l| l.is_finite() && l > 0.0) {
        return Err(source.at(
            def.arm.span(),
            format!("link lengths {:?} must be positive", arm.links),
        ));
    }
    let joints = defs
        .iter()
        .enumerate()
        .map(|(k, j)| source.joint(k, j))
        .collect::<Result<Vec<_>>>()?;
    let obstacles = def
        .obstacle
        .iter()
        .enumerate()
        .map(|(k, o)| source.obstacle(k, o))
        .collect::<Result<Vec<_>>>()?;
    Ok(super::ChainScene {
        workspace,
        base: Point::new(arm.base.0),
        links: arm.links.clone(),
        joints,
        obstacles,
    })
}

/// The cells per joint of a `paper-arm` or `paper-arm:R` spec.
///
/// # Errors
/// [`Error::InvalidWorld`] when `R` is not an integer from 1 to 4096, or
/// `spec` is not a `paper-arm` spec.
pub(super) fn paper_spec_cells(spec: &str) -> Result<usize> {
    Ok(match spec.strip_prefix("paper-arm") {
        Some("") => PAPER_ARM_DEFAULT_CELLS,
        Some(rest) => rest
            .strip_prefix(':')
            .and_then(|r| r.parse::<usize>().ok())
            .filter(|r| (1..=4096).contains(r))
            .ok_or_else(|| Error::InvalidWorld {
                file: spec.to_string(),
                message: "expected paper-arm or paper-arm:R with R cells per joint, from 1 to 4096".into(),
            })?,
        None => {
            return Err(Error::InvalidWorld {
                file: spec.to_string(),
                message: "not a paper-arm spec".into(),
            });
        }
    })
}

/// A scene file's text and name: turns its parts into a [`Scene`]'s,
/// locating each error by the span of the part it is about.
struct Source<'a> {
    text: &'a str,
    file: &'a str,
}

impl Source<'_> {
    /// An error on the line where `span` starts.
    fn at(&self, span: Range<usize>, message: String) -> Error {
        Error::Parse {
            file: self.file.to_string(),
            line: line_of(self.text, span.start),
            message,
        }
    }

    /// The `[workspace]` rectangle: finite, and not empty.
    fn workspace(&self, def: &Spanned<WorkspaceDef>) -> Result<Rect> {
        let ws = def.get_ref();
        let (wx, wy) = (ws.x.0, ws.y.0);
        if !all_finite(&[wx[0], wx[1], wy[0], wy[1]]) || wx[0] >= wx[1] || wy[0] >= wy[1] {
            return Err(self.at(
                def.span(),
                format!(
                    "workspace x = {:?}, y = {:?} is empty: expected [min, max] with min < max",
                    wx, wy
                ),
            ));
        }
        Ok(Rect {
            min: Point::new([wx[0], wy[0]]),
            max: Point::new([wx[1], wy[1]]),
        })
    }

    /// The `[arm]` table: a finite base and positive link lengths.
    fn arm(&self, def: &Spanned<ArmDef>) -> Result<([f64; 2], [f64; 2])> {
        let arm = def.get_ref();
        let (base, links) = (arm.base.0, arm.links.0);
        if !all_finite(&base) {
            return Err(self.at(def.span(), "arm base must be finite".into()));
        }
        if !links.iter().all(|&l| l.is_finite() && l > 0.0) {
            return Err(self.at(def.span(), format!("link lengths {:?} must be positive", links)));
        }
        Ok((base, links))
    }

    /// The two `[[joint]]` tables, with at most [`MAX_CONFIGURATIONS`]
    /// configurations between them.
    fn joints(&self, def: &Spanned<Vec<Spanned<JointDef>>>) -> Result<[Joint; 2]> {
        let defs = def.get_ref();
        if defs.len() != 2 {
            return Err(self.at(
                def.span(),
                format!(
                    "{} [[joint]] tables: expected exactly two (joint 1, then joint 2)",
                    defs.len()
                ),
            ));
        }
        let joints = [self.joint(0, &defs[0])?, self.joint(1, &defs[1])?];
        if joints[0]
            .cells
            .checked_mul(joints[1].cells)
            .is_none_or(|c| c > MAX_CONFIGURATIONS)
        {
            return Err(self.at(
                def.span(),
                format!(
                    "{} x {} joint cells is more than {MAX_CONFIGURATIONS} configurations",
                    joints[0].cells, joints[1].cells
                ),
            ));
        }
        Ok(joints)
    }

    /// Joint `k + 1`: at least one cell, and either an offset (it wraps) or
    /// limits (it does not, and has a cell at each).
    fn joint(&self, k: usize, def: &Spanned<JointDef>) -> Result<Joint> {
        let span = def.span();
        let j = def.get_ref();
        if j.cells == 0 {
            return Err(self.at(span, format!("joint {} has 0 cells: expected at least 1", k + 1)));
        }
        let range = match (j.offset_deg, j.limits_deg) {
            (Some(_), Some(_)) => {
                return Err(self.at(
                    span,
                    format!(
                        "joint {} gives both offset_deg and limits_deg: a joint either wraps (offset_deg) or stops at limits (limits_deg)",
                        k + 1
                    ),
                ));
            }
            (None, Some(Pair([lo, hi]))) => {
                if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                    return Err(self.at(
                        span,
                        format!(
                            "joint {} limits_deg = [{lo}, {hi}]: expected [low, high] with low < high",
                            k + 1
                        ),
                    ));
                }
                if j.cells < 2 {
                    return Err(self.at(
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
                    return Err(self.at(span, format!("joint {} offset_deg must be finite", k + 1)));
                }
                JointRange::Wrap {
                    offset: offset.to_radians(),
                }
            }
        };
        Ok(Joint {
            cells: j.cells,
            range,
        })
    }

    /// Obstacle `k + 1`: a circle with a positive radius, a rectangle that
    /// is not inside out, or a convex polygon.
    fn obstacle(&self, k: usize, def: &Spanned<ObstacleDef>) -> Result<Obstacle> {
        let span = def.span();
        let bad = |what: String| self.at(span.clone(), format!("obstacle {}: {what}", k + 1));
        Ok(match def.get_ref() {
            ObstacleDef::Circle { center, radius } => {
                let center = &center.0;
                if !(all_finite(center) && radius.is_finite() && *radius > 0.0) {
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
                if !all_finite(&[x[0], x[1], y[0], y[1]]) || x[0] > x[1] || y[0] > y[1] {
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
        })
    }
}

/// Whether every number is finite.
fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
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
struct ChainSceneDef {
    workspace: Spanned<WorkspaceDef>,
    arm: Spanned<ChainArmDef>,
    // Optional so that an arm with too many links and no `[[joint]]` is
    // told its link count, not that a key is missing.
    joint: Option<Spanned<Vec<Spanned<JointDef>>>>,
    #[serde(default)]
    obstacle: Vec<Spanned<ObstacleDef>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ChainArmDef {
    base: Pair,
    links: Vec<f64>,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::ArmWorld;

    /// The hand-worked scene of the `arm` tests.
    const TINY: &str = include_str!("../../../tests/data/tiny-arm.toml");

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
