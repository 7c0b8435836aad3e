//! Exact octile distances ([`asad::distance::Octile`]): on every map of the
//! tests, Dijkstra in `Octile` equals Dijkstra in `f64` (bit for bit where
//! `f64` is exact: whole distances; within rounding elsewhere; the same best
//! action unless two actions tie exactly, which `f64`'s rounding splits); a
//! learned octile table equals Dijkstra exactly; and the command line picks
//! `Octile` for 8-connected maps and reports, saves, reads and exports it.

use asad::baseline::all_pairs_bfs;
use asad::distance::Octile;
use asad::table::AnyTable;
use asad::table::Row;
use asad::train::{Config, Outcome, Session};
use asad::world::grid::Moves;
use asad::world::movingai;
use asad::world::{GridWorld, WorldSource, analysis::distance_kind_for};
use asad::{Distance, DistanceKind, Model, Table, World};

use crate::common::{ARENA_MAP, ok_in};

/// Every 8-connected map the tests read: the arena, its corner, the small
/// map of `worlds`, the fuzz corpus' maps, and random maps.
fn maps() -> Vec<(String, GridWorld)> {
    let mut out = Vec::new();
    let arena = std::fs::read_to_string(ARENA_MAP).unwrap();
    out.push(("arena.map".to_string(), arena.clone()));
    let rows: Vec<&str> = arena.lines().skip(4).take(16).map(|l| &l[..16]).collect();
    out.push((
        "arena-corner".to_string(),
        format!("type octile\nheight 16\nwidth 16\nmap\n{}\n", rows.join("\n")),
    ));
    out.push(("small".to_string(), crate::worlds::SMALL_OCTILE.to_string()));
    let corpus = concat!(env!("CARGO_MANIFEST_DIR"), "/fuzz/corpus/map");
    let mut files: Vec<_> = std::fs::read_dir(corpus)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    for f in files {
        out.push((f.display().to_string(), std::fs::read_to_string(&f).unwrap()));
    }
    for seed in 0..4u64 {
        out.push((format!("random {seed}"), random_map(seed, 14, 11)));
    }
    out.into_iter()
        .filter_map(|(name, text)| {
            let g = movingai::parse_map(&text, &name, Moves::Octile).ok()?;
            (g.state_count() > 0).then_some((name, g))
        })
        .collect()
}

/// A `w`×`h` map with about one cell in four blocked, from `seed`.
fn random_map(seed: u64, w: usize, h: usize) -> String {
    use rand::{RngExt, SeedableRng};
    let mut rng = asad::SeededRng::seed_from_u64(seed);
    let mut s = format!("type octile\nheight {h}\nwidth {w}\nmap\n");
    for _ in 0..h {
        s.extend((0..w).map(|_| if rng.random_bool(0.25) { '@' } else { '.' }));
        s.push('\n');
    }
    s
}

/// The cost, in `D`, of action `a` from row `s` of `t` toward goal row `g`
/// and on by `t` itself: `c + d(next, g)`, `None` if it leaves the table.
fn through<D: Distance>(w: &GridWorld, t: &Table<D>, s: Row, a: usize, g: Row) -> Option<D> {
    let step = w.step(t.state(s), a);
    let next = t.row_of(step.to)?;
    let rest = if next == g { D::ZERO } else { t.get(next, g) };
    Some(D::from_cost(step.cost).unwrap().add(rest))
}

#[test]
fn octile_dijkstra_equals_f64_dijkstra_on_every_map() {
    let maps = maps();
    assert!(maps.len() >= 7, "{} maps", maps.len());
    for (name, g) in &maps {
        assert_eq!(distance_kind_for(g), DistanceKind::Octile, "{name}");
        let exact = all_pairs_bfs::<Octile, _>(g, u128::MAX).unwrap();
        let float = all_pairs_bfs::<f64, _>(g, u128::MAX).unwrap();
        assert_eq!(exact.states(), float.states());
        let (mut whole, mut ties) = (0, 0);
        for s in 0..exact.len() {
            for t in 0..exact.len() {
                let (e, f) = (exact.get(s, t), float.get(s, t));
                if e.diagonal() == 0 || !e.is_finite() {
                    // Sums of whole numbers: f64 is exact, so bit for bit.
                    assert_eq!(e.to_f64().to_bits(), f.to_bits(), "{name} ({s}, {t})");
                    whole += 1;
                } else {
                    assert!(
                        (e.to_f64() - f).abs() <= 1e-9 * f,
                        "{name} ({s}, {t}): {e:?} vs {f}"
                    );
                }
                let (be, bf) = (exact.best(s, t), float.best(s, t));
                if be != bf {
                    // Only where both actions are optimal exactly: f64
                    // summed two equal lengths in different orders.
                    let (be, bf) = (be.unwrap(), bf.unwrap());
                    assert!(be < bf, "{name} ({s}, {t}): the lowest optimal action is {be}");
                    assert_eq!(
                        through(g, &exact, s, be, t),
                        through(g, &exact, s, bf, t),
                        "{name} ({s}, {t})"
                    );
                    ties += 1;
                }
            }
        }
        eprintln!(
            "{name}: {} states, {whole} whole distances bit-identical, {ties} exact ties f64 broke by rounding",
            g.state_count()
        );
    }
}

/// `asad learn --until-exact`'s run in `D` on `g`.
fn learn_until_exact<D: Distance>(g: &GridWorld, seed: u64) -> asad::train::Finished<D>
where
    Table<D>: Into<AnyTable>,
{
    let mut config = Config::new(None, u128::MAX);
    config.until_exact = true;
    config.steps = 5_000_000;
    config.seed = seed;
    let source = WorldSource {
        spec: "test.map".into(),
        text: None,
        changes: None,
    };
    let Outcome::Finished(f) = Session::<D>::new(g, source, config).unwrap().run(|_| {}).unwrap() else {
        panic!("not stopped")
    };
    assert!(f.exact_at.is_some(), "not exact in {} steps", f.steps);
    f
}

#[test]
fn learned_octile_tables_equal_dijkstra_and_the_f64_run() {
    for (name, g) in maps().iter().filter(|(_, g)| g.state_count() <= 400) {
        let exact = all_pairs_bfs::<Octile, _>(g, u128::MAX).unwrap();
        let octile = learn_until_exact::<Octile>(g, 0);
        let float = learn_until_exact::<f64>(g, 0);
        let (o, f) = (&octile.table, &float.table);
        let (mut differ, mut pairs) = (0, 0);
        for s in 0..o.len() {
            for t in 0..o.len() {
                let (rs, rt) = (
                    exact.row_of(o.state(s)).unwrap(),
                    exact.row_of(o.state(t)).unwrap(),
                );
                let d = o.get(s, t);
                assert_eq!(
                    d,
                    exact.get(rs, rt),
                    "{name}: learned ({s}, {t}) is not Dijkstra's"
                );
                if !d.is_finite() {
                    continue;
                }
                pairs += 1;
                // The learned best action is optimal, exactly.
                assert_eq!(
                    through(g, o, s, o.best(s, t).unwrap(), t),
                    Some(d),
                    "{name} ({s}, {t})"
                );
                let (fs, ft) = (f.row_of(o.state(s)).unwrap(), f.row_of(o.state(t)).unwrap());
                let fd = f.get(fs, ft);
                if d.diagonal() == 0 {
                    assert_eq!(d.to_f64().to_bits(), fd.to_bits(), "{name} ({s}, {t})");
                } else {
                    assert!((d.to_f64() - fd).abs() <= 1e-9 * fd, "{name} ({s}, {t})");
                }
                if o.best(s, t) != f.best(fs, ft) {
                    differ += 1;
                    let fb = f.best(fs, ft).unwrap();
                    assert_eq!(
                        through(g, o, s, fb, t),
                        Some(d),
                        "{name} ({s}, {t}): f64's action is not optimal"
                    );
                }
            }
        }
        eprintln!(
            "{name}: {} states exact after {} steps (octile) and {} (f64); {differ} of {pairs} best actions differ, each an exact tie",
            g.state_count(),
            octile.exact_at.unwrap(),
            float.exact_at.unwrap()
        );
    }
}

#[test]
fn the_command_line_learns_maps_in_octile() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("small.map"), crate::worlds::SMALL_OCTILE).unwrap();
    let out = ok_in(
        dir.path(),
        &["learn", "small.map", "--until-exact", "-o", "t.tbl", "--json"],
    );
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["distance_type"], "octile", "{out}");
    let world = ok_in(dir.path(), &["world", "small.map"]);
    assert!(world.contains("distance type  octile"), "{world}");
    // From the top-left corner to (6,2): 4 diagonal and 2 straight moves.
    let q = ok_in(dir.path(), &["query", "t.tbl", "0,0", "6,5", "--json"]);
    let q: serde_json::Value = serde_json::from_str(&q).unwrap();
    let g = movingai::parse_map(crate::worlds::SMALL_OCTILE, "small.map", Moves::Octile).unwrap();
    let truth = all_pairs_bfs::<Octile, _>(&g, u128::MAX).unwrap();
    let (a, b) = (g.state_by_label("0,0").unwrap(), g.state_by_label("6,5").unwrap());
    let d = truth.distance(a, b).unwrap();
    assert!(d.diagonal() > 0);
    assert_eq!(q["distance"].as_f64().unwrap(), d.to_f64(), "{q}");
    let eval = ok_in(dir.path(), &["eval", "t.tbl", "--json"]);
    let e: serde_json::Value = serde_json::from_str(&eval).unwrap();
    assert_eq!(e["evaluation"]["pairs_exact"], e["evaluation"]["pairs"], "{eval}");
    assert_eq!(
        e["evaluation"]["walks_optimal"], e["evaluation"]["walks_reached"],
        "{eval}"
    );
    assert_eq!(e["distance_type"], "octile", "{eval}");
    ok_in(dir.path(), &["export", "t.tbl", "--format", "npy", "-o", "npy"]);
    let npy = std::fs::read(dir.path().join("npy/distances.npy")).unwrap();
    assert!(String::from_utf8_lossy(&npy[..64]).contains("'<f8'"));
    let solved = ok_in(dir.path(), &["solve", "small.map", "-o", "s.tbl", "--json"]);
    assert!(solved.contains("\"octile\""), "{solved}");
    // The memory check counts 5 bytes a pair (4 of distance, 1 of action),
    // not f64's 9: 10,000 cells need 500,000,000 bytes.
    let row = format!("{}\n", ".".repeat(100));
    let open = format!("type octile\nheight 100\nwidth 100\nmap\n{}", row.repeat(100));
    std::fs::write(dir.path().join("open.map"), open).unwrap();
    let err = crate::common::fails_in(dir.path(), &["learn", "open.map", "--memory-limit", "100"]);
    assert!(
        err.contains("a table for 10000 states needs 500000000 bytes"),
        "{err}"
    );
}
