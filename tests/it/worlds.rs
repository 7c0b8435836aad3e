//! Grid, Moving AI and arm worlds end to end: loading, rebuilding from a
//! stored source, scenario checks, and learning them to the exact table.

use asad::baseline::all_pairs_bfs;
use asad::eval::evaluate;
use asad::eval::scen::{DEFAULT_TOLERANCE, check_scenarios};
use asad::learn::{self, ExplorerKind, Learner, Rule};
use asad::world::grid::Moves;
use asad::world::{self, Layout, Model, WorldSource, movingai};
use asad::{Distance, SeededRng, World};
use rand::SeedableRng;

use crate::common::{ARENA_MAP, ARENA_SCEN, learned, s};

/// Every transition of a model, for comparing two builds of one world.
fn transitions(w: &dyn Model) -> Vec<(String, usize, String, f64)> {
    let mut out = Vec::new();
    for s in 0..w.state_count() as u32 {
        for a in 0..w.action_count() {
            let step = w.step(s, a);
            out.push((
                w.state_label(s).into_owned(),
                a,
                w.state_label(step.to).into_owned(),
                step.cost,
            ));
        }
    }
    out
}

/// Learns with the Bellman rule and uniform random actions, checking every
/// `check_every` steps, until the table is exact; returns the steps taken.
fn learn_to_exact<D: Distance>(w: &dyn Model, seed: u64, check_every: u64, max: u64) -> Option<u64> {
    let truth = all_pairs_bfs::<D, _>(w, u128::MAX).unwrap();
    let mut learner = Learner::<D>::new(Rule::Bellman, w.action_count());
    let mut explorer = ExplorerKind::Random.build();
    let mut rng = SeededRng::seed_from_u64(seed);
    let mut steps = 0;
    while steps < max {
        learn::run(w, &mut learner, &mut *explorer, &mut rng, check_every, |_| {}).unwrap();
        steps += check_every;
        let ev = evaluate(w, learner.table(), &truth, false);
        assert_eq!(ev.below_truth, 0, "a learned distance is below the truth");
        if ev.is_exact() {
            let ev = evaluate(w, learner.table(), &truth, true);
            assert_eq!(
                ev.walks_optimal, ev.pairs,
                "exact table, but a walk is not optimal"
            );
            return Some(steps);
        }
    }
    None
}

#[test]
fn arena_map_loads_and_rebuilds_without_the_file() {
    let loaded = world::load(ARENA_MAP).unwrap();
    let w = &*loaded.world;
    let Layout::Grid(g) = w.layout() else {
        panic!("a .map loads as a grid")
    };
    assert_eq!((g.width(), g.height(), g.moves()), (49, 49, Moves::Octile));
    assert_eq!(w.action_count(), 8);
    assert_eq!(w.cost_kind(), asad::world::CostKind::Octile);
    // Column 0 of row 3 is 'T', column 1 is '.'.
    assert!(!g.is_free(0, 3) && g.is_free(1, 3));
    let free = std::fs::read_to_string(ARENA_MAP)
        .unwrap()
        .lines()
        .skip(4)
        .map(|l| l.chars().filter(|&c| c == '.').count())
        .sum::<usize>();
    assert_eq!(w.state_count(), free);
    assert_eq!(w.state_count_hint(), Some(free));

    // Table files store the spec and the text; the file need not exist.
    let stored = WorldSource {
        spec: "somewhere/else/arena.map".into(),
        text: loaded.source.text.clone(),
        changes: None,
    };
    let rebuilt = world::from_source(&stored).unwrap();
    assert_eq!(transitions(w), transitions(&*rebuilt));

    let four = world::load(&format!("{ARENA_MAP}:4")).unwrap();
    assert_eq!(four.world.action_count(), 4);
    assert_eq!(four.world.cost_kind(), asad::world::CostKind::Unit);
    assert_eq!(four.source.spec, format!("{ARENA_MAP}:4"));
    let rebuilt = world::from_source(&WorldSource {
        spec: "gone.map:4".into(),
        text: four.source.text.clone(),
        changes: None,
    })
    .unwrap();
    assert_eq!(transitions(&*four.world), transitions(&*rebuilt));
}

#[test]
fn malformed_map_file_names_the_line() {
    let text = std::fs::read_to_string(ARENA_MAP).unwrap();
    // Knock one cell out of row 10 (line 15 of the file).
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    lines[14].pop();
    let broken = lines.join("\n");
    let err = world::from_source(&WorldSource {
        spec: "arena.map".into(),
        text: Some(broken),
        changes: None,
    })
    .err()
    .unwrap();
    assert_eq!(
        err.to_string(),
        "arena.map:15: map row 10 has 48 cells, expected width 49"
    );
    // A header field given twice: the later one no longer wins unseen.
    let twice = text.replacen("width 49\n", "width 49\nheight 48\n", 1);
    assert_ne!(twice, text);
    let err = world::from_source(&WorldSource {
        spec: "arena.map".into(),
        text: Some(twice),
        changes: None,
    })
    .err()
    .unwrap();
    assert_eq!(
        err.to_string(),
        "arena.map:4: the header gives 'height H' a second time (first on line 2)"
    );
}

#[test]
fn arena_scenarios_match_the_dijkstra_table() {
    let w = world::load(ARENA_MAP).unwrap().world;
    let Layout::Grid(g) = w.layout() else {
        unreachable!()
    };
    let scen = movingai::parse_scen(&std::fs::read_to_string(ARENA_SCEN).unwrap(), "arena.map.scen").unwrap();
    assert_eq!(scen.len(), 160);
    let table = all_pairs_bfs::<f64, _>(g, u128::MAX).unwrap();
    let check = check_scenarios(g, &table, &scen, "arena.map.scen", DEFAULT_TOLERANCE).unwrap();
    assert_eq!(check.failures, []);
    assert_eq!((check.total, check.matched), (160, 160));

    // The file rounds to six significant digits: relative 1e-6 alone is
    // too tight for some short lengths (3.41421 for 2 + √2).
    let strict = scen
        .iter()
        .filter(|sc| {
            let (f, t) = (
                g.state_at(sc.start.0, sc.start.1).unwrap(),
                g.state_at(sc.goal.0, sc.goal.1).unwrap(),
            );
            let d = if f == t {
                0.0
            } else {
                table.distance(f, t).unwrap()
            };
            (d - sc.optimal).abs() <= 1e-6 * sc.optimal
        })
        .count();
    eprintln!("arena.map.scen: {strict} of 160 within relative 1e-6 without the rounding allowance");
    assert!(strict < 160);

    // 4-connected distances are longer wherever a diagonal helps, so the
    // check must reject most of them.
    let four = world::load(&format!("{ARENA_MAP}:4")).unwrap().world;
    let Layout::Grid(g4) = four.layout() else {
        unreachable!()
    };
    let t4 = all_pairs_bfs::<u16, _>(g4, u128::MAX).unwrap();
    let check4 = check_scenarios(g4, &t4, &scen, "arena.map.scen", DEFAULT_TOLERANCE).unwrap();
    eprintln!("4-connected: {} of 160 scenarios match", check4.matched);
    assert!(check4.matched < 40, "{}", check4.matched);
    assert!(check4.failures.iter().all(|f| f.found.unwrap() > f.expected));
}

/// A small 8-connected map with walls, a pillar and a corner that may not
/// be cut: √2 costs everywhere, f64 tables.
pub(crate) const SMALL_OCTILE: &str = "type octile\nheight 6\nwidth 7\nmap\n\
    .......\n\
    .@@@.@.\n\
    ...@...\n\
    .T.....\n\
    ...@@..\n\
    ....@..\n";

#[test]
fn learned_distances_on_an_octile_map_equal_dijkstra() {
    let g = movingai::parse_map(SMALL_OCTILE, "small.map", Moves::Octile).unwrap();
    assert_eq!(g.state_count(), 33);
    for seed in 0..3 {
        let steps = learn_to_exact::<f64>(&g, seed, 500, 200_000).expect("Bellman learner becomes exact");
        eprintln!("small octile map, seed {seed}: exact after at most {steps} steps");
    }
}

#[test]
fn learned_distances_on_an_arena_corner_equal_dijkstra() {
    // The arena's top-left 16 x 16 cells: a real map piece, ~200 states.
    let text = std::fs::read_to_string(ARENA_MAP).unwrap();
    let rows: Vec<&str> = text.lines().skip(4).take(16).map(|l| &l[..16]).collect();
    let map = format!("type octile\nheight 16\nwidth 16\nmap\n{}\n", rows.join("\n"));
    let g = movingai::parse_map(&map, "arena-corner.map", Moves::Octile).unwrap();
    let steps = learn_to_exact::<f64>(&g, 1, 5_000, 2_000_000).expect("Bellman learner becomes exact");
    eprintln!(
        "arena corner ({} states): exact after at most {steps} steps",
        g.state_count()
    );
}

#[test]
fn grid_and_torus_learn_to_exact() {
    for spec in ["grid:10x10:0.2:7", "grid:10x10:0.2:7:wrap"] {
        let w = world::load(spec).unwrap().world;
        let steps = learn_to_exact::<u16>(&*w, 3, 500, 200_000).expect("exact");
        eprintln!("{spec}: exact after at most {steps} steps");
    }
    // The torus is better connected: its mean distance is shorter.
    let mean = |spec: &str| {
        let w = world::load(spec).unwrap().world;
        let t = all_pairs_bfs::<u16, _>(&*w, u128::MAX).unwrap();
        let finite: Vec<f64> = t.known_pairs().map(|(_, _, d, _)| d as f64).collect();
        finite.iter().sum::<f64>() / finite.len() as f64
    };
    assert!(mean("grid:10x10:0:1:wrap") < mean("grid:10x10:0:1"));
}

#[test]
fn paper_arm_learns_to_exact() {
    let w = world::load("paper-arm:20").unwrap().world;
    assert_eq!(w.state_count(), 325);
    let steps = learn_to_exact::<u16>(&*w, 5, 2_000, 2_000_000).expect("exact");
    eprintln!("paper-arm:20: exact after at most {steps} steps");
}

#[test]
fn specs_rebuild_from_their_source() {
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/paper-arm.toml");
    for spec in [
        "grid:12x9:0.3:4",
        "grid:5x5:0.1:2:wrap",
        "paper-arm:36",
        "paper-graph",
        scene,
    ] {
        let loaded = world::load(spec).unwrap();
        let rebuilt = world::from_source(&loaded.source).unwrap();
        assert_eq!(transitions(&*loaded.world), transitions(&*rebuilt), "{spec}");
    }
    let from_file = world::load(scene).unwrap().world;
    let builtin = world::load("paper-arm").unwrap().world;
    assert_eq!(transitions(&*from_file), transitions(&*builtin));
    assert_eq!(builtin.state_count(), 3333);
    let Layout::Arm(arm) = builtin.layout() else {
        panic!("paper-arm is an arm")
    };
    assert_eq!(arm.resolution(), (64, 64));
    assert_eq!(world::load("paper-arm:36").unwrap().world.state_count(), 1064);
    // A scene file's text is enough: the file need not exist.
    let text = std::fs::read_to_string(scene).unwrap();
    let w = world::from_source(&WorldSource {
        spec: "elsewhere/scene.TOML".into(),
        text: Some(text),
        changes: None,
    })
    .unwrap();
    assert_eq!(w.state_count(), 3333);
}

/// Weighted action times: a √2 step late in a long walk must read as √2,
/// not as √2 rounded to the clock's ulp (which would be learned as a
/// distance *below* the truth).
#[test]
fn a_sqrt2_step_reads_exactly_after_a_long_wait() {
    let text = "A wait A 300000000\nA go B 1.4142135623730951\nB go A 1.4142135623730951\nB wait B 1\n";
    let w = asad::world::GraphWorld::parse(text, "wait.txt").unwrap();
    let (a, b) = (w.state_by_label("A").unwrap(), w.state_by_label("B").unwrap());
    let mut learner = Learner::<f64>::new(Rule::Paper, w.action_count());
    learner.begin_episode(a);
    for action in [0, 1] {
        let state = learner.current_state().unwrap();
        learner.observe(action, w.step(state, action)).unwrap();
    }
    assert_eq!(learner.table().distance(a, b), Some(std::f64::consts::SQRT_2));
}

/// Once exact, an f64 table must stay put: rounding in the clock must not
/// produce ever-smaller readings that count as improvements.
#[test]
fn an_exact_octile_table_stops_improving() {
    let g = movingai::parse_map(SMALL_OCTILE, "small.map", Moves::Octile).unwrap();
    let truth = all_pairs_bfs::<f64, _>(&g, u128::MAX).unwrap();
    let learner = learned::<f64, _>(&g, Rule::Bellman, ExplorerKind::Random, 0, 400_000);
    assert!(evaluate(&g, learner.table(), &truth, false).is_exact());
    // Seed 0 is exact after at most 7000 steps (see above).
    assert!(
        learner.steps_since_improvement() > 390_000,
        "last improvement {} steps ago",
        learner.steps_since_improvement()
    );
    // The learner sums a path's costs in walking order, Dijkstra from the
    // goal backward, so the last bits may differ; nothing more may.
    let differing = truth
        .known_pairs()
        .filter(|&(f, t, d, _)| {
            let l = learner.table().distance(truth.state(f), truth.state(t)).unwrap();
            (l - d).abs() > 1e-12 * d
        })
        .count();
    assert_eq!(differing, 0, "pairs that differ from Dijkstra beyond rounding");
}

/// The whole arena learned model-free, then checked against the benchmark's
/// scenarios. About 25 s in release mode:
/// `cargo test --release --test it worlds:: -- --ignored`.
#[test]
#[ignore = "slow: run in release with --ignored"]
fn arena_learned_table_passes_every_scenario() {
    let w = world::load(ARENA_MAP).unwrap().world;
    let Layout::Grid(g) = w.layout() else {
        unreachable!()
    };
    let scen = movingai::parse_scen(&std::fs::read_to_string(ARENA_SCEN).unwrap(), "arena.map.scen").unwrap();
    let truth = all_pairs_bfs::<f64, _>(g, u128::MAX).unwrap();
    let mut learner = Learner::<f64>::new(Rule::Bellman, g.action_count());
    let mut explorer = ExplorerKind::Random.build();
    let mut rng = SeededRng::seed_from_u64(1);
    let mut steps = 0u64;
    loop {
        learn::run(g, &mut learner, &mut *explorer, &mut rng, 100_000, |_| {}).unwrap();
        steps += 100_000;
        let ev = evaluate(g, learner.table(), &truth, false);
        let check = check_scenarios(g, learner.table(), &scen, "arena.map.scen", DEFAULT_TOLERANCE).unwrap();
        eprintln!(
            "{steps} steps: {:.4} of pairs exact, {} of 160 scenarios match",
            ev.fraction_exact(),
            check.matched
        );
        assert_eq!(ev.below_truth, 0);
        if ev.is_exact() {
            assert!(check.all_match(), "{:?}", check.failures);
            break;
        }
        assert!(steps < 20_000_000, "not exact after {steps} steps");
    }
}

/// The scene examples in docs/worlds.md and in the arm module's docs parse,
/// and say what they claim.
#[test]
fn documented_scene_examples_parse() {
    fn toml_blocks(text: &str) -> Vec<String> {
        let mut blocks = Vec::new();
        let mut current: Option<String> = None;
        for line in text.lines() {
            let line = line
                .strip_prefix("//! ")
                .or(line.strip_prefix("//!"))
                .unwrap_or(line);
            match (&mut current, line.trim()) {
                (None, "```toml") => current = Some(String::new()),
                (Some(_), "```") => blocks.push(current.take().unwrap()),
                (Some(b), _) => {
                    b.push_str(line);
                    b.push('\n');
                }
                (None, _) => {}
            }
        }
        blocks
    }
    let docs = toml_blocks(include_str!("../../docs/worlds.md"));
    let module = toml_blocks(include_str!("../../src/world/arm/mod.rs"));
    assert_eq!(docs.len(), 1);
    assert_eq!(
        docs, module,
        "docs/worlds.md and the arm module show the same scene"
    );
    let w = asad::world::ArmWorld::from_toml(&docs[0], "docs/worlds.md").unwrap();
    let scene = w.scene();
    assert_eq!(w.resolution(), (64, 48));
    assert!(scene.joints[0].wraps() && !scene.joints[1].wraps());
    assert!((scene.joints[1].angle(47) - 150f64.to_radians()).abs() < 1e-12);
    assert_eq!(scene.obstacles.len(), 3);
    assert!(w.free_count() > 0 && w.free_count() < 64 * 48);
}

#[test]
fn a_byte_order_mark_is_not_part_of_a_world_file() {
    let dir = tempfile::tempdir().unwrap();
    let graph = "a x b\nb x a\n".to_string();
    let map = std::fs::read_to_string(ARENA_MAP).unwrap();
    let scene = asad::world::arm::PAPER_ARM_SCENE.replace("cells = 64", "cells = 8");
    for (name, text) in [("g.txt", graph), ("m.map", map), ("s.toml", scene)] {
        let plain = dir.path().join(name);
        let marked = dir.path().join(format!("bom-{name}"));
        std::fs::write(&plain, &text).unwrap();
        std::fs::write(&marked, format!("\u{feff}{text}")).unwrap();
        let want = world::load(plain.to_str().unwrap()).unwrap();
        let got = world::load(marked.to_str().unwrap())
            .unwrap_or_else(|e| panic!("{name} with a byte-order mark: {e}"));
        assert_eq!(transitions(&*got.world), transitions(&*want.world), "{name}");
        // What a table stores is the text without the mark.
        assert_eq!(got.source.text, want.source.text, "{name}");
    }
}

#[test]
fn scenario_files_may_start_with_a_byte_order_mark() {
    let dir = tempfile::tempdir().unwrap();
    let tbl = dir.path().join("arena.tbl");
    let s = |p: &std::path::Path| p.to_str().unwrap().to_string();
    crate::common::ok(&["solve", ARENA_MAP, "-o", &s(&tbl)]);
    let scen = std::fs::read_to_string(ARENA_SCEN).unwrap();
    let marked = dir.path().join("bom.scen");
    std::fs::write(&marked, format!("\u{feff}{scen}")).unwrap();
    // The report less its timing.
    let eval = |scen: &str| {
        crate::common::ok(&["eval", &s(&tbl), "--scen", scen])
            .replace(scen, "SCEN")
            .lines()
            .filter(|l| !l.starts_with("  evaluated in"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    let want = eval(ARENA_SCEN);
    assert!(want.contains("scenarios       160/160 match (SCEN)"), "{want}");
    assert_eq!(eval(&s(&marked)), want);
}

#[test]
fn a_scenario_file_is_refused_naming_the_command_that_checks_it() {
    // It named asad::world::movingai::check_scenarios, which moved to
    // asad::eval::scen, and no command.
    let err = world::load(ARENA_SCEN).err().unwrap().to_string();
    assert!(
        err.contains("is not a world")
            && err.contains("asad eval TABLE --scen FILE")
            && err.contains("asad::eval::scen::check_scenarios"),
        "{err}"
    );
}

#[test]
fn a_table_file_given_as_a_world_says_what_it_is() {
    // `asad learn t.tbl` (meaning `--resume`) said only that a byte on
    // line 2 was not UTF-8; a small table whose bytes are all UTF-8 was
    // parsed as a graph file.
    let dir = tempfile::tempdir().unwrap();
    let (tbl, cpd) = (dir.path().join("t.tbl"), dir.path().join("t.cpd"));
    crate::common::ok(&["solve", "paper-graph", "-o", s(&tbl)]);
    crate::common::ok(&["compress", s(&tbl), "-o", s(&cpd)]);
    // ASADTBL, version 1, a header length under 0x80 and nothing else.
    let utf8 = dir.path().join("utf8.tbl");
    std::fs::write(&utf8, b"ASADTBL\n\x01\x00\x00\x00\x05\x00\x00\x00{}\n\n\nabcd").unwrap();
    for (file, what) in [
        (&tbl, "an asad table file, not a world"),
        (&utf8, "an asad table file, not a world"),
        (&cpd, "a compressed first-move table (.cpd), not a world"),
    ] {
        let err = world::load(s(file)).err().unwrap().to_string();
        assert!(err.starts_with(&format!("{}: {what}", file.display())), "{err}");
        let err = crate::common::fails(&["learn", s(file)]);
        assert!(err.contains(what), "{err}");
    }
    let err = world::load(s(&tbl)).err().unwrap().to_string();
    assert!(err.contains("asad learn --resume FILE"), "{err}");
}
