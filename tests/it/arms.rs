//! n-link arms (`asad::world::arm::ChainArm`, `paper-arm3:R`): the
//! configuration space is the n-torus of free configurations with 2n
//! one-joint moves; a learner becomes exact on it (against BFS); `render`
//! draws its workspace with poses and a slice of the 3-torus at a chosen θ3,
//! and refuses slices it cannot draw.

use asad::Table;
use asad::baseline::all_pairs_bfs;
use asad::render::{self, Options, Route, View};
use asad::table::AnyTable;
use asad::train::{Config, Outcome, Session};
use asad::world::arm::Obstacle;
use asad::world::arm::{ChainArm, Point};
use asad::world::{self, Layout, Model, World};

use crate::common::{fails, ok};

fn chain(spec: &str) -> ChainArm {
    let w = world::load(spec).unwrap().world;
    let Layout::Chain(c) = w.layout() else {
        panic!("{spec} is a chain arm")
    };
    c.clone()
}

/// Free exactly where no joint point leaves the workspace and no link
/// touches an obstacle: checked here independently of the world's segment
/// tests, circles by the distance from their centre to each link and the
/// rectangle by sampling each link densely. Configurations where a link is
/// within 10⁻⁹ of tangent to a circle are left out (both answers are
/// within rounding there; `paper-arm3:12` has some).
#[test]
fn free_configurations_are_those_no_link_touches() {
    let arm = chain("paper-arm3:12");
    let s = arm.scene();
    let (mut free, mut total, mut tangent) = (0, 0, 0);
    let dist = |a: Point, b: Point, c: Point| {
        let (dx, dy) = (b.x - a.x, b.y - a.y);
        let t = (((c.x - a.x) * dx + (c.y - a.y) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
        (a.x + t * dx - c.x).hypot(a.y + t * dy - c.y)
    };
    for c in 0..12usize.pow(3) {
        let cells = [c / 144, c / 12 % 12, c % 12];
        let points = s.forward(&cells);
        let inside = points.iter().all(|&p| s.workspace.contains(p));
        let mut near = false;
        let hits = points.windows(2).any(|w| {
            s.obstacles.iter().any(|o| match o {
                Obstacle::Circle { center, radius } => {
                    let d = dist(w[0], w[1], *center);
                    near |= (d - radius).abs() < 1e-9;
                    d <= *radius
                }
                Obstacle::Rectangle(r) => (0..=2000).any(|k| {
                    let t = k as f64 / 2000.0;
                    r.contains(Point {
                        x: w[0].x + t * (w[1].x - w[0].x),
                        y: w[0].y + t * (w[1].y - w[0].y),
                    })
                }),
                _ => unreachable!("the paper's scene has circles and a rectangle"),
            })
        });
        if near {
            tangent += 1;
            continue;
        }
        let want = inside && !hits;
        assert_eq!(arm.state_at(&cells).is_some(), want, "{cells:?}");
        free += usize::from(want);
        total += 1;
    }
    assert!(tangent < total / 20, "{tangent} tangent configurations");
    assert!(free < total && free > total / 2, "{free} of {total}");
}

#[test]
fn a_three_link_arm_learns_to_exact() {
    let loaded = world::load("paper-arm3:8").unwrap();
    let w = &*loaded.world;
    assert_eq!(w.action_count(), 6);
    let mut config = Config::new(None, u128::MAX);
    config.until_exact = true;
    config.steps = 2_000_000;
    let Outcome::Finished(f) = Session::<u16>::new(w, loaded.source.clone(), config)
        .unwrap()
        .run(|_| {})
        .unwrap()
    else {
        panic!()
    };
    assert!(f.exact_at.is_some(), "not exact in {} steps", f.steps);
    let truth: Table<u16> = all_pairs_bfs(w, u128::MAX).unwrap();
    let t = &f.table;
    for (s, g, d, _) in t.known_pairs() {
        assert_eq!(Some(d), truth.distance(t.state(s), t.state(g)), "{s} {g}");
    }
    let _: AnyTable = f.table.into();
}

#[test]
fn render_draws_the_workspace_and_a_slice_of_the_three_torus() {
    let arm = chain("paper-arm3:16");
    let (from, to) = (
        arm.state_by_label("0,2,0").unwrap(),
        arm.state_by_label("7,13,14").unwrap(),
    );
    let route = Route::exact(&arm, from, to);
    assert!(route.path.is_ok());
    let options = Options::new("paper-arm3:16");
    // The slice at θ3 = cell 5: its cells are free exactly where the
    // 3-link configuration (i, j, 5) is.
    let pic = render::draw(&arm, View::Slice(5), None, &options).unwrap();
    for (i, j) in [(0, 0), (4, 0), (8, 8), (3, 12), (15, 15)] {
        let (x, y) = pic.cell_pixel(i, j).unwrap();
        let want = if arm.state_at(&[i, j, 5]).is_some() {
            render::FREE
        } else {
            render::PROHIBITED
        };
        assert_eq!(pic.image.pixel(x, y), want, "({i}, {j})");
    }
    let cells = render::draw(&arm, View::Cells, Some(&route), &options).unwrap();
    let (x, y) = cells.cell_pixel(0, 2).unwrap();
    assert_eq!(cells.image.pixel(x, y), render::START);
    let ws = render::draw(&arm, View::Workspace, Some(&route), &options).unwrap();
    let p = arm.forward(to);
    let mid = Point {
        x: (p[2].x + p[3].x) / 2.0,
        y: (p[2].y + p[3].y) / 2.0,
    };
    let (x, y) = ws.point_pixel(mid).unwrap();
    assert_eq!(ws.image.pixel(x, y), render::ARM, "link 3 of the goal pose");
    let err = render::draw(&arm, View::Slice(16), None, &options).unwrap_err();
    assert!(err.to_string().contains("joint 3 has 16 cells"), "{err}");
}

/// A scene file with three `[[joint]]` tables is an n-link arm: the
/// paper's scene with links 4, 4, 3 is `paper-arm3`, state for state and
/// move for move; malformed ones are refused by line.
#[test]
fn scene_files_describe_arms_of_any_number_of_links() {
    let text = asad::world::arm::PAPER_ARM_SCENE
        .replace("links = [6, 5]", "links = [4, 4, 3]")
        .replace("[[joint]]\ncells = 64", "[[joint]]\ncells = 12");
    let text = format!("{text}\n[[joint]]\ncells = 12\n");
    let source = world::WorldSource {
        spec: "arm3.toml".into(),
        text: Some(text.clone()),
        changes: None,
    };
    let w = world::from_source(&source).unwrap();
    let Layout::Chain(from_file) = w.layout() else {
        panic!("three joints make a chain")
    };
    let preset = chain("paper-arm3:12");
    assert_eq!(from_file.state_count(), preset.state_count());
    for s in 0..preset.state_count() as u32 {
        assert_eq!(from_file.state_label(s), preset.state_label(s));
        for a in 0..6 {
            assert_eq!(from_file.step(s, a), preset.step(s, a));
        }
    }
    let bad = text.replace("links = [4, 4, 3]", "links = [4, 4]");
    let Err(err) = world::from_source(&world::WorldSource {
        spec: "bad.toml".into(),
        text: Some(bad),
        changes: None,
    }) else {
        panic!("2 links for 3 joints is refused")
    };
    let err = err.to_string();
    assert!(err.contains("2 links and 3 [[joint]] tables"), "{err}");
    assert!(err.starts_with("bad.toml:"), "{err}");
}

#[test]
fn a_scene_with_no_links_or_too_many_is_told_the_link_count() {
    let paper = asad::world::arm::PAPER_ARM_SCENE;
    let seventeen = format!("links = [{}]", ["1"; 17].join(", "));
    let no_joints = paper.replace("[[joint]]\ncells = 64\n", "");
    let seventeen_joints = paper.replacen("[[joint]]\ncells = 64\n", &"[[joint]]\ncells = 2\n".repeat(16), 1);
    let cases = [
        (paper.replace("links = [6, 5]", "links = []"), "0 links and 2"),
        (no_joints.replace("links = [6, 5]", "links = []"), "0 links and 0"),
        (paper.replace("links = [6, 5]", &seventeen), "17 links and 2"),
        (no_joints.replace("links = [6, 5]", &seventeen), "17 links and 0"),
        (
            seventeen_joints.replace("links = [6, 5]", &seventeen),
            "17 links and 17",
        ),
    ];
    // The line of the scene's `[arm]` table, as for any count that is wrong.
    let arm_line = paper.lines().position(|l| l == "[arm]").unwrap() + 1;
    for (text, counts) in cases {
        let Err(err) = world::from_source(&world::WorldSource {
            spec: "bad.toml".into(),
            text: Some(text.clone()),
            changes: None,
        }) else {
            panic!("accepted:\n{text}")
        };
        assert_eq!(
            err.to_string(),
            format!(
                "bad.toml:{arm_line}: {counts} [[joint]] tables: expected from 1 to 16 links, one [[joint]] table each"
            )
        );
    }
}

#[test]
fn the_command_line_takes_paper_arm3() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("arm3.png");
    let out_s = out.to_str().unwrap();
    let text = ok(&[
        "render",
        "paper-arm3:16",
        "--from",
        "0,2,0",
        "--to",
        "7,13,14",
        "--view",
        "both",
        "--slice",
        "3",
        "-o",
        out_s,
    ]);
    assert!(text.contains("20 moves"), "{text}");
    assert!(out.exists() && dir.path().join("arm3-workspace.png").exists());
    let err = fails(&["render", "paper-arm:16", "--slice", "3", "-o", out_s]);
    assert!(
        err.contains("a slice cuts a 3-link arm's configuration space"),
        "{err}"
    );
    let err = fails(&["world", "paper-arm3:300"]);
    assert!(err.contains("from 1 to 256"), "{err}");
    let world = ok(&["world", "paper-arm3:8"]);
    assert!(world.contains("j3+, j3-"), "{world}");
}
