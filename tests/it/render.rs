//! Pictures: the colours at known cells and points, decoded from PNG, and
//! `asad render` end to end.

use std::path::{Path, PathBuf};

use asad::render::{self, Image, Options, Route, View};
use asad::world::arm::Point;
use asad::world::{self, Layout, Model, StateId};
use asad::{persist, with_table};

use crate::common::{asad, fails, ok, s, write};

/// The tiny scene of the arm module's tests: unit links, 4 cells per joint,
/// prohibited configurations (0,0), (1,0), (2,0), (2,1) and (3,3).
const TINY: &str = include_str!("../data/tiny-arm.toml");

fn decode(bytes: &[u8]) -> Image {
    let mut reader = png::Decoder::new(std::io::Cursor::new(bytes))
        .read_info()
        .unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    buf.truncate(info.buffer_size());
    let mut img = Image::new(info.width, info.height, [0, 0, 0]);
    // Rebuild through the public API: paint every pixel.
    for y in 0..info.height {
        for x in 0..info.width {
            let i = 3 * (y * info.width + x) as usize;
            img.set(x as i64, y as i64, [buf[i], buf[i + 1], buf[i + 2]]);
        }
    }
    img
}

/// Encodes to PNG and decodes again: the file's pixels, not the buffer's.
fn through_png(pic: &render::Picture) -> Image {
    let img = decode(&pic.image.encode_png().unwrap());
    assert_eq!(&img, &pic.image);
    img
}

fn state(w: &dyn Model, label: &str) -> StateId {
    w.state_by_label(label)
        .unwrap_or_else(|| panic!("no state {label}"))
}

#[test]
fn grid_cells_have_the_paper_colours() {
    let spec = "grid:10x10:0.2:7";
    let w = world::load(spec).unwrap().world;
    let route = Route::exact(&*w, state(&*w, "0,0"), state(&*w, "9,9"));
    let path = route.path.clone().unwrap();
    assert_eq!(path.cost, 18.0);
    let pic = render::draw(&*w, View::Cells, Some(&route), &Options::new(spec)).unwrap();
    let img = through_png(&pic);
    // Grid cell (x, y) is picture cell (row y, column x).
    let at = |x: usize, y: usize| {
        let (px, py) = pic.cell_pixel(y, x).unwrap();
        img.pixel(px, py)
    };
    assert_eq!(at(0, 0), render::START);
    assert_eq!(at(9, 9), render::GOAL);
    assert_eq!(at(2, 1), render::PROHIBITED, "pinned blocked cell of seed 7");
    assert_eq!(at(9, 0), render::PROHIBITED);
    let Layout::Grid(g) = w.layout() else { panic!() };
    for &s in &path.states[1..path.states.len() - 1] {
        let (x, y) = g.cell_of(s);
        assert_eq!(at(x, y), render::PATH, "path cell {x},{y}");
    }
    let off_path = (0..10)
        .flat_map(|y| (0..10).map(move |x| (x, y)))
        .find(|&(x, y)| g.is_free(x, y) && !path.states.contains(&g.state_at(x, y).unwrap()))
        .unwrap();
    assert_eq!(at(off_path.0, off_path.1), render::FREE);
    assert!(pic.cell_pixel(10, 0).is_none());

    // Without a route: no start, goal or path colour anywhere.
    let plain = render::draw(&*w, View::Cells, None, &Options::new(spec)).unwrap();
    let (px, py) = plain.cell_pixel(0, 0).unwrap();
    assert_eq!(plain.image.pixel(px, py), render::FREE);
    for c in [render::START, render::GOAL, render::PATH] {
        assert_eq!(plain.image.count(c), 0, "{c:?}");
    }
}

#[test]
fn a_path_that_wraps_around_is_marked_on_both_edges() {
    // On a 6 × 4 torus the way from (0,1) to (5,1) is one step to the left.
    let spec = "grid:6x4:0:1:wrap";
    let w = world::load(spec).unwrap().world;
    let route = Route::exact(&*w, state(&*w, "0,1"), state(&*w, "5,1"));
    assert_eq!(route.path.as_ref().unwrap().actions.len(), 1);
    let pic = render::draw(&*w, View::Cells, Some(&route), &Options::new(spec)).unwrap();
    let img = through_png(&pic);
    let (x0, y) = pic.cell_pixel(1, 0).unwrap();
    let (x5, _) = pic.cell_pixel(1, 5).unwrap();
    let cell = pic.cell_pixel(1, 1).unwrap().0 - x0;
    // A red disc on the left edge of the start's cell and on the right
    // edge of the goal's.
    assert_eq!(img.pixel(x0 - cell / 2, y), render::WRAP);
    assert_eq!(img.pixel(x5 + cell / 2, y), render::WRAP);
    assert_eq!(img.pixel(x0, y), render::START);
    assert_eq!(img.pixel(x5, y), render::GOAL);
    // A path inside the drawing has no such marks.
    let inside = Route::exact(&*w, state(&*w, "0,1"), state(&*w, "2,1"));
    let pic = render::draw(&*w, View::Cells, Some(&inside), &Options::new(spec)).unwrap();
    assert_eq!(pic.image.count(render::WRAP), 0);
}

#[test]
fn tiny_arm_configuration_space_and_workspace() {
    let arm = asad::world::ArmWorld::from_toml(TINY, "tiny.toml").unwrap();
    let w: &dyn Model = &arm;
    // (0,1) -> (1,2): around the prohibited column θ2 = 0.
    let route = Route::exact(w, state(w, "0,1"), state(w, "1,2"));
    let path = route.path.clone().unwrap();
    assert_eq!(path.actions.len(), 2);
    let pic = render::draw(w, View::Cells, Some(&route), &Options::new("tiny.toml")).unwrap();
    let img = through_png(&pic);
    let at = |i: usize, j: usize| {
        let (x, y) = pic.cell_pixel(i, j).unwrap();
        img.pixel(x, y)
    };
    assert_eq!(at(0, 1), render::START);
    assert_eq!(at(1, 2), render::GOAL);
    let (i, j) = arm.config_of(path.states[1]);
    assert_eq!(at(i, j), render::PATH);
    for (i, j) in [(0, 0), (1, 0), (2, 0), (2, 1), (3, 3)] {
        assert_eq!(at(i, j), render::PROHIBITED, "({i},{j})");
    }
    assert_eq!(at(3, 1), render::FREE);
    // Rows are θ1: the 4 × 4 cells make a square drawing.
    let (x0, y0) = pic.cell_pixel(0, 0).unwrap();
    let (x1, y1) = pic.cell_pixel(3, 3).unwrap();
    assert!(x1 > x0 && y1 > y0 && x1 - x0 == y1 - y0);

    let ws = render::draw(w, View::Workspace, Some(&route), &Options::new("tiny.toml")).unwrap();
    let img = through_png(&ws);
    for centre in [
        Point { x: 0.0, y: 2.0 },    // the circle
        Point { x: 2.0, y: 0.5 },    // the rectangle
        Point { x: -1.0, y: -1.07 }, // the triangle's centroid
    ] {
        let (x, y) = ws.point_pixel(centre).unwrap();
        assert_eq!(img.pixel(x, y), render::OBSTACLE, "obstacle at {centre:?}");
    }
    // The goal pose is solid arm yellow half-way along link 1; the start
    // pose green.
    let mid = |i: usize, j: usize, link: usize| {
        let p = arm.forward(i, j);
        Point {
            x: (p[link].x + p[link + 1].x) / 2.0,
            y: (p[link].y + p[link + 1].y) / 2.0,
        }
    };
    let (x, y) = ws.point_pixel(mid(1, 2, 1)).unwrap();
    assert_eq!(img.pixel(x, y), render::ARM);
    let (x, y) = ws.point_pixel(mid(0, 1, 1)).unwrap();
    assert_eq!(img.pixel(x, y), render::START);
    // Far from the arm, inside the workspace: the workspace colour.
    let (x, y) = ws.point_pixel(Point { x: 8.0, y: -8.0 }).unwrap();
    assert_eq!(img.pixel(x, y), render::WORKSPACE);
    // The reach circle is in the legend, below the drawing and its axis.
    let legend_rows = img.height() - 40..img.height();
    let reach_in_legend = legend_rows
        .flat_map(|y| (0..img.width()).map(move |x| (x, y)))
        .filter(|&(x, y)| img.pixel(x, y) == render::REACH)
        .count();
    assert!(
        reach_in_legend > 4,
        "{reach_in_legend} reach pixels in the legend"
    );
}

#[test]
fn paper_arm_workspace_shows_its_three_obstacles() {
    let w = world::load("paper-arm:20").unwrap().world;
    let route = Route::exact(&*w, state(&*w, "0,5"), state(&*w, "10,10"));
    assert!(route.path.is_ok());
    let pic = render::draw(&*w, View::Workspace, Some(&route), &Options::new("paper-arm:20")).unwrap();
    let img = through_png(&pic);
    for (x, y) in [(12.0, 19.0), (20.0, 13.0), (4.0, 5.5)] {
        let (px, py) = pic.point_pixel(Point { x, y }).unwrap();
        assert_eq!(img.pixel(px, py), render::OBSTACLE, "({x}, {y})");
    }
    // In-between poses are faded: arm-like colours that are neither the
    // solid arm nor the background.
    let faded = img
        .data()
        .chunks_exact(3)
        .filter(|p| p[0] > 240 && p[1] > 225 && p[2] < 200 && p[2] > 60)
        .count();
    assert!(faded > 200, "{faded} faded pixels");
}

#[test]
fn big_maps_are_shown_at_a_pixel_per_block_and_unreachable_goals_are_drawn() {
    // A wall splits the map: the right half cannot be reached from the left.
    let mut text = String::from("type octile\nheight 300\nwidth 300\nmap\n");
    for _ in 0..300 {
        text.push_str(&".".repeat(150));
        text.push('@');
        text.push_str(&".".repeat(149));
        text.push('\n');
    }
    let dir = tempfile::tempdir().unwrap();
    let map = write(dir.path(), "wall.map", &text);
    let spec = s(&map);
    let w = world::load(spec).unwrap().world;
    let mut options = Options::new(spec);
    options.size = 100; // 3 cells per pixel on a side

    let route = Route::exact(&*w, state(&*w, "0,0"), state(&*w, "299,299"));
    assert!(route.path.is_err());
    let pic = render::draw(&*w, View::Cells, Some(&route), &options).unwrap();
    let (x0, _) = pic.cell_pixel(0, 0).unwrap();
    let (x1, _) = pic.cell_pixel(0, 299).unwrap();
    assert_eq!(x1 - x0, 99, "300 cells on 100 pixels");
    assert!(pic.image.count(render::START) > 0 && pic.image.count(render::GOAL) > 0);
    assert_eq!(pic.image.count(render::PATH), 0, "no path to draw");
    // The wall's column of blocks is a third blocked: between the colours.
    let (wx, wy) = pic.cell_pixel(150, 150).unwrap();
    let c = pic.image.pixel(wx, wy);
    assert!(
        c != render::FREE && c != render::PROHIBITED && c[2] > render::PROHIBITED[2],
        "{c:?}"
    );

    let reachable = Route::exact(&*w, state(&*w, "0,0"), state(&*w, "149,299"));
    let path = reachable.path.as_ref().unwrap();
    assert_eq!(path.actions.len(), 299);
    let pic = render::draw(&*w, View::Cells, Some(&reachable), &options).unwrap();
    assert!(pic.image.count(render::PATH) > 50);
}

#[test]
fn graphs_are_drawn_and_huge_graphs_refused() {
    let w = world::load("paper-graph").unwrap().world;
    let route = Route::exact(&*w, state(&*w, "A"), state(&*w, "B"));
    assert_eq!(route.path.as_ref().unwrap().cost, 4.0);
    let pic = render::draw(&*w, View::Cells, Some(&route), &Options::new("paper-graph")).unwrap();
    let img = through_png(&pic);
    for c in [render::START, render::GOAL, render::PATH, render::FREE] {
        assert!(img.count(c) > 100, "{c:?}: {}", img.count(c));
    }
    let e = render::draw(&*w, View::Workspace, None, &Options::new("paper-graph")).unwrap_err();
    assert!(e.to_string().contains("no workspace view"), "{e}");

    let dir = tempfile::tempdir().unwrap();
    let ring: String = (0..61)
        .map(|i| format!("s{i} next s{}\n", (i + 1) % 61))
        .collect();
    let g = write(dir.path(), "ring.txt", &ring);
    let w = world::load(s(&g)).unwrap().world;
    let e = render::draw(&*w, View::Cells, None, &Options::new("ring")).unwrap_err();
    assert!(e.to_string().contains("61 states"), "{e}");
}

#[test]
fn a_256_map_draws_quickly() {
    let w = world::load("grid:256x256:0.25:3").unwrap().world;
    let (from, to) = (0, w.state_count() as StateId - 1);
    let route = Route::exact(&*w, from, to);
    let t = std::time::Instant::now();
    let pic = render::draw(&*w, View::Cells, Some(&route), &Options::new("g")).unwrap();
    let bytes = pic.image.encode_png().unwrap();
    let took = t.elapsed();
    assert!(pic.image.width() < 1100 && pic.image.height() < 1100);
    // Generous for an unoptimised build on a busy machine; release takes
    // a few tens of milliseconds.
    assert!(took.as_secs_f64() < 10.0, "{took:?}");
    assert!(!bytes.is_empty());
}

// ---- the binary ----

fn read_png(p: &Path) -> Image {
    decode(&std::fs::read(p).unwrap())
}

#[test]
fn render_a_world_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("grid.png");
    let text = ok(&[
        "render",
        "grid:10x10:0.2:7",
        "--from",
        "0,0",
        "--to",
        "9,9",
        "-o",
        s(&out),
    ]);
    assert!(
        text.contains("18 moves") && text.contains("exact shortest path (BFS)"),
        "{text}"
    );
    // The file is the library's picture, pixel for pixel.
    let w = world::load("grid:10x10:0.2:7").unwrap().world;
    let route = Route::exact(&*w, state(&*w, "0,0"), state(&*w, "9,9"));
    let want = render::draw(&*w, View::Cells, Some(&route), &Options::new("grid:10x10:0.2:7")).unwrap();
    assert_eq!(read_png(&out), want.image);
    // No temporary file left behind.
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("grid.png")]);

    // No --from/--to: the world alone.
    let plain = dir.path().join("plain.png");
    let v: serde_json::Value =
        serde_json::from_str(&ok(&["render", "grid:10x10:0.2:7", "-o", s(&plain), "--json"])).unwrap();
    assert_eq!(v["schema"], "asad.render.v1");
    assert_eq!(v["path_found"], serde_json::Value::Null);
    assert_eq!(read_png(&plain).count(render::START), 0);
}

#[test]
fn render_a_learned_arm_table_both_views() {
    let dir = tempfile::tempdir().unwrap();
    let table = dir.path().join("arm.tbl");
    ok(&[
        "learn",
        "paper-arm:20",
        "--steps",
        "100000",
        "--seed",
        "1",
        "-o",
        s(&table),
    ]);
    let out = dir.path().join("arm.png");
    let v: serde_json::Value = serde_json::from_str(&ok(&[
        "render",
        s(&table),
        "--from",
        "0,5",
        "--to",
        "10,10",
        "--view",
        "both",
        "-o",
        s(&out),
        "--json",
    ]))
    .unwrap();
    assert_eq!(v["input_kind"], "table");
    assert_eq!(v["world"], "paper-arm:20");
    assert_eq!(v["path_found"], true);
    let source = v["path_source"].as_str().unwrap();
    assert!(
        source.contains("learn on paper-arm:20") && source.contains("100000 steps"),
        "{source}"
    );
    let ws_path = dir.path().join("arm-workspace.png");
    assert_eq!(v["files"][1]["path"], s(&ws_path));
    // The path is exploit's walk on the stored table.
    let (file, w) = persist::load_with_world(&table).unwrap();
    let (from, to) = (state(&*w, "0,5"), state(&*w, "10,10"));
    let walk = with_table!(&file.table, t => asad::exploit::walk(&*w, t, from, to)).unwrap();
    assert_eq!(v["path_steps"], walk.actions.len());
    for (k, view) in [View::Cells, View::Workspace].into_iter().enumerate() {
        let path = PathBuf::from(v["files"][k]["path"].as_str().unwrap());
        let img = read_png(&path);
        assert_eq!(v["files"][k]["width"], img.width());
        let route = Route {
            from,
            to,
            path: Ok(walk.clone()),
            source: source.to_string(),
        };
        let want = render::draw(&*w, view, Some(&route), &Options::new("paper-arm:20")).unwrap();
        assert_eq!(img, want.image, "{view:?}");
    }

    // A short walk leaves most states unvisited: drawn, with no path.
    let short = dir.path().join("short.tbl");
    ok(&[
        "learn",
        "paper-arm:20",
        "--steps",
        "20",
        "--seed",
        "1",
        "--start",
        "0,5",
        "-o",
        s(&short),
    ]);
    let text = ok(&[
        "render",
        s(&short),
        "--from",
        "0,5",
        "--to",
        "10,10",
        "-o",
        s(&out),
    ]);
    assert!(
        text.contains("no path from 0,5 to 10,10") && text.contains("never visited"),
        "{text}"
    );
    let img = read_png(&out);
    assert!(img.count(render::START) > 0 && img.count(render::GOAL) > 0);
    assert_eq!(img.count(render::PATH), 0);
}

#[test]
fn render_refuses_bad_requests_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.png");
    let o = s(&out);
    let e = fails(&[
        "render",
        "grid:10x10:0.2:7",
        "--from",
        "0,0",
        "--to",
        "nowhere",
        "-o",
        o,
    ]);
    assert!(e.contains("unknown state 'nowhere'"), "{e}");
    let e = fails(&[
        "render",
        "grid:10x10:0.2:7",
        "--from",
        "2,1",
        "--to",
        "9,9",
        "-o",
        o,
    ]);
    assert!(e.contains("'2,1' is a blocked cell"), "{e}");
    let e = fails(&["render", "paper-arm:20", "--from", "5,0", "--to", "0,5", "-o", o]);
    assert!(e.contains("prohibited configuration"), "{e}");
    let e = fails(&["render", "grid:10x10:0.2:7", "--view", "both", "-o", o]);
    assert!(e.contains("--view both") && e.contains("grid"), "{e}");
    let e = fails(&["render", "grid:10x10:0.2:7", "--view", "workspace", "-o", o]);
    assert!(e.contains("no workspace view"), "{e}");
    let e = fails(&["render", "grid:10x10:0.2:7", "--size", "5", "-o", o]);
    assert!(e.contains("64..=4096"), "{e}");
    let e = fails(&["render", "grid:10x10:0.2:7", "-o", "/nonexistent-dir/x.png"]);
    assert!(e.contains("/nonexistent-dir"), "{e}");
    let e = fails(&["render", "no-such-world", "-o", o]);
    assert!(e.contains("unknown world"), "{e}");
    assert!(!out.exists(), "nothing written on failure");
    // --from without --to is a usage error.
    let u = asad(&["render", "paper-graph", "--from", "A", "-o", o]);
    assert_eq!(u.status.code(), Some(2));
}

#[test]
fn world_reports_grid_and_arm_geometry() {
    let v: serde_json::Value = serde_json::from_str(&ok(&["world", "grid:10x10:0.2:7", "--json"])).unwrap();
    assert_eq!(
        v["geometry"],
        serde_json::json!({"kind": "grid", "width": 10, "height": 10, "cells": 100, "free": 80,
            "prohibited": 20, "moves": 4, "wraps": false})
    );
    assert_eq!(v["diameter"]["length"], 18.0);
    let v: serde_json::Value = serde_json::from_str(&ok(&["world", "paper-arm:20", "--json"])).unwrap();
    assert_eq!(v["geometry"]["kind"], "arm");
    assert_eq!(v["geometry"]["joint_cells"], serde_json::json!([20, 20]));
    assert_eq!(v["geometry"]["free"], 325);
    assert_eq!(v["geometry"]["prohibited"], 400 - 325);
    assert_eq!(v["geometry"]["obstacles"], 3);
    assert_eq!(v["components"]["count"], 1);
    let v: serde_json::Value = serde_json::from_str(&ok(&["world", "paper-graph", "--json"])).unwrap();
    assert_eq!(v["geometry"], serde_json::Value::Null);
    let text = ok(&["world", "paper-arm:20"]);
    assert!(
        text.contains("configurations 20 x 20 (joint 1 x joint 2), 75 of 400 prohibited"),
        "{text}"
    );
}

/// Every frame of a GIF as the viewer shows it: each frame's rectangle
/// painted over the last, its transparent pixels leaving what was there.
/// Also each frame's rectangle, to see that frames hold only what changed.
fn gif_frames(bytes: &[u8]) -> (Vec<Image>, Vec<(u16, u16)>) {
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::RGBA);
    let mut d = opts.read_info(bytes).unwrap();
    let (w, h) = (d.width() as u32, d.height() as u32);
    let mut screen = Image::new(w, h, [0, 0, 0]);
    let (mut frames, mut rects) = (Vec::new(), Vec::new());
    while let Some(f) = d.read_next_frame().unwrap() {
        for y in 0..f.height as u32 {
            for x in 0..f.width as u32 {
                let i = 4 * (y * f.width as u32 + x) as usize;
                if f.buffer[i + 3] != 0 {
                    let p = [f.buffer[i], f.buffer[i + 1], f.buffer[i + 2]];
                    screen.set((x + f.left as u32) as i64, (y + f.top as u32) as i64, p);
                }
            }
        }
        rects.push((f.width, f.height));
        frames.push(screen.clone());
    }
    (frames, rects)
}

#[test]
fn a_grid_animation_walks_the_path_one_frame_per_step() {
    let spec = "grid:10x10:0.2:7";
    let w = world::load(spec).unwrap().world;
    let route = Route::exact(&*w, state(&*w, "0,0"), state(&*w, "9,9"));
    let path = route.path.clone().unwrap();
    let mut o = Options::new(spec);
    o.size = 200;
    let anim = render::animate::animate(&*w, &[View::Cells], &route, &o).unwrap();
    assert_eq!(
        anim.frames,
        path.states.len(),
        "the start, then one frame per step"
    );
    assert_eq!(anim.states, path.states);
    let (frames, rects) = gif_frames(&anim.bytes);
    assert_eq!(frames.len(), path.actions.len() + 1);
    assert_eq!((frames[0].width(), frames[0].height()), (anim.width, anim.height));
    // Frame k shows the agent in the k-th cell of the path, and the path
    // behind it: the previous cell is path-coloured (or the start).
    let at = |s: StateId| {
        let (x, y) = w
            .state_label(s)
            .split_once(',')
            .map(|(a, b)| (a.parse().unwrap(), b.parse().unwrap()))
            .unwrap();
        anim.cell_pixel(y, x).unwrap()
    };
    for (k, frame) in frames.iter().enumerate() {
        let (x, y) = at(path.states[k]);
        assert_eq!(frame.pixel(x, y), render::AGENT, "frame {k}");
        if k >= 2 {
            let (x, y) = at(path.states[k - 1]);
            assert_eq!(frame.pixel(x, y), render::PATH, "frame {k}: the cell just left");
        }
        let (gx, gy) = at(route.to);
        if k < path.actions.len() {
            assert_eq!(frame.pixel(gx, gy), render::GOAL, "frame {k}: the goal ahead");
        }
    }
    // Only the first frame is whole: the others hold what changed.
    let whole = (anim.width as u16, anim.height as u16);
    assert_eq!(rects[0], whole);
    assert!(
        rects[1..]
            .iter()
            .all(|&(fw, fh)| (fw as u32) * (fh as u32) < (whole.0 as u32 * whole.1 as u32) / 2),
        "{rects:?}"
    );
}

#[test]
fn an_arm_animation_shows_the_workspace_and_the_configuration_space() {
    let arm = asad::world::ArmWorld::from_toml(TINY, "tiny.toml").unwrap();
    let w: &dyn Model = &arm;
    let (from, to) = (state(w, "0,1"), state(w, "1,2"));
    let route = Route::exact(w, from, to);
    let path = route.path.clone().unwrap();
    let mut o = Options::new("tiny");
    o.size = 160;
    let anim = render::animate::animate(w, &[View::Workspace, View::Cells], &route, &o).unwrap();
    let (frames, _) = gif_frames(&anim.bytes);
    assert_eq!(frames.len(), path.states.len());
    let (first, last) = (&frames[0], frames.last().unwrap());
    let (fx, fy) = anim.cell_pixel(0, 1).unwrap();
    let (tx, ty) = anim.cell_pixel(1, 2).unwrap();
    assert_eq!(first.pixel(fx, fy), render::AGENT, "the dot starts at the start");
    assert_eq!(last.pixel(tx, ty), render::AGENT, "and ends at the goal");
    assert_ne!(first.pixel(tx, ty), render::AGENT);
    // The workspace panel, left of the cells: the arm's tip at the goal
    // pose is drawn in the arm's colour only in the last frame.
    // The workspace panel, left of the cells: the arm (solid, in the arm's
    // colour) is at the start pose in the first frame and at the goal pose
    // in the last.
    let on_link2 = |i: usize, j: usize| {
        let [_, mid, tip] = arm.forward(i, j);
        let p = Point {
            x: (tip.x * 3.0 + mid.x) / 4.0,
            y: (tip.y * 3.0 + mid.y) / 4.0,
        };
        anim.point_pixel(p).unwrap()
    };
    let arm_near = |img: &Image, (px, py): (u32, u32)| {
        (px - 2..=px + 2).any(|x| (py - 2..=py + 2).any(|y| img.pixel(x, y) == render::ARM))
    };
    assert!(on_link2(0, 1).0 < fx, "workspace on the left");
    assert!(arm_near(first, on_link2(0, 1)), "the arm at the start pose first");
    assert!(arm_near(last, on_link2(1, 2)), "the arm at the goal pose last");
}

#[test]
fn render_animate_end_to_end_and_its_refusals() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("walk.gif");
    let v: serde_json::Value = serde_json::from_str(&ok(&[
        "render",
        "grid:10x10:0.2:7",
        "--from",
        "0,0",
        "--to",
        "9,9",
        "--animate",
        "--size",
        "200",
        "-o",
        s(&out),
        "--json",
    ]))
    .unwrap();
    assert_eq!(v["frames"], 19);
    assert_eq!(v["path_steps"], 18);
    let bytes = std::fs::read(&out).unwrap();
    let w = world::load("grid:10x10:0.2:7").unwrap().world;
    let route = Route::exact(&*w, state(&*w, "0,0"), state(&*w, "9,9"));
    let mut o = Options::new("grid:10x10:0.2:7");
    o.size = 200;
    let want = render::animate::animate(&*w, &[View::Cells], &route, &o).unwrap();
    assert_eq!(bytes, want.bytes, "the file is the library's animation");
    assert!(bytes.len() < 60_000, "small: {} bytes", bytes.len());

    let o = s(&out);
    let u = asad(&["render", "grid:10x10:0.2:7", "--animate", "-o", o]);
    assert_eq!(u.status.code(), Some(2), "--animate needs --from and --to");
    let e = fails(&[
        "render",
        "paper-graph",
        "--from",
        "A",
        "--to",
        "B",
        "--animate",
        "-o",
        o,
    ]);
    assert!(e.contains("animations exist for grids, maps and arms"), "{e}");
    let e = fails(&[
        "render",
        "grid:8x8:0:1:wrap",
        "--from",
        "0,0",
        "--to",
        "0,0",
        "--animate",
        "--view",
        "both",
        "-o",
        o,
    ]);
    assert!(e.contains("--view both"), "{e}");
}

#[test]
fn a_very_long_state_label_is_cut_to_what_fits() {
    // Both labels are far wider than a node, so each is cut to the same
    // prefix and the pictures are the same.
    let dir = tempfile::tempdir().unwrap();
    let picture = |len: usize| {
        let label = "x".repeat(len);
        let g = write(
            dir.path(),
            &format!("g{len}.txt"),
            &format!("{label} a b\nb a {label}\n"),
        );
        let w = world::load(s(&g)).unwrap().world;
        render::draw(&*w, View::Cells, None, &Options::new("g")).unwrap()
    };
    let long = picture(200_000);
    let short = picture(2_000);
    assert!(
        long.image == short.image,
        "a 200,000-character label is drawn as a 2,000-character one"
    );
    assert!(picture(1).image != short.image, "labels are drawn at all");
}
