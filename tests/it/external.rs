//! Tables learned on an external environment (a Gymnasium environment
//! driven from Python, say): they save and load like any table, and the CLI
//! says plainly that their world cannot be rebuilt.

use std::path::Path;

use asad::learn::{ExplorerKind, Learner, Rule};
use asad::persist::{self, Method, TableFile, TableMeta};
use asad::table::AnyTable;
use asad::world::{self, Step, WorldSource};
use asad::{DistanceKind, Error};

use crate::common::{asad, ok, s, stderr};

/// A table of a 3-state ring walked from outside, as the Python bindings
/// would write it: labels are the environment's observations.
fn external_table(path: &Path) -> TableFile {
    let mut learner = Learner::<u16>::new(Rule::Bellman, 2);
    learner.begin_episode(0);
    for (action, to) in [(0, 1), (0, 2), (0, 0), (1, 2)] {
        learner.observe(action, Step { to, cost: 1.0 }).unwrap();
    }
    let table: AnyTable = learner.into_table().into();
    let meta = TableMeta {
        format_version: persist::FORMAT_VERSION,
        world: WorldSource::external("gymnasium:Ring-v0"),
        method: Method::Learn,
        rule: Some(Rule::Bellman),
        explorer: Some(ExplorerKind::Random),
        seed: Some(0),
        steps: Some(4),
        start: Some("0".into()),
        asad_version: "test".into(),
        states: table.states().iter().map(|s| s.to_string()).collect(),
        actions: vec!["0".into(), "1".into()],
        distance: DistanceKind::U16,
    };
    let file = TableFile { meta, table };
    persist::save(path, &file).unwrap();
    file
}

#[test]
fn an_external_table_round_trips_but_its_world_is_not_rebuilt() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ring.tbl");
    let file = external_table(&path);
    assert_eq!(persist::load(&path).unwrap(), file);
    let err = persist::load_with_world(&path).err().unwrap();
    assert!(
        matches!(&err, Error::ExternalWorld { name } if name == "gymnasium:Ring-v0"),
        "{err}"
    );
    assert!(matches!(
        world::load("external:gymnasium:Ring-v0").err().unwrap(),
        Error::ExternalWorld { .. }
    ));
    // A graph file that happens to be called external:… is still a graph.
    let source = WorldSource {
        spec: "external:x".into(),
        text: Some("a go a\n".into()),
        changes: None,
    };
    assert_eq!(source.external_name(), None);
    assert_eq!(world::from_source(&source).unwrap().state_count(), 1);
}

#[test]
fn eval_and_query_say_the_world_cannot_be_rebuilt() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ring.tbl");
    external_table(&path);
    let p = path.to_str().unwrap();
    for args in [vec!["eval", p], vec!["query", p, "0", "2"]] {
        let o = asad(&args);
        assert_eq!(o.status.code(), Some(1), "{args:?}");
        let err = stderr(&o);
        assert!(
            err.contains("world 'external:gymnasium:Ring-v0' is an external environment")
                && err.contains("cannot rebuild"),
            "{args:?}: {err}"
        );
        assert!(!err.contains("not a valid asad table file"), "{args:?}: {err}");
    }
}

#[test]
fn export_writes_an_external_table_without_its_world() {
    // It needs no world: export refused it as eval does ("cannot rebuild").
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ring.tbl");
    let file = external_table(&path);
    let out = dir.path().join("npy");
    let o = asad(&["export", s(&path), "-o", s(&out)]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(stderr(&o), "");
    let labels: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("labels.json")).unwrap()).unwrap();
    assert_eq!(labels["world"], "external:gymnasium:Ring-v0");
    assert_eq!(labels["states"], serde_json::json!(file.meta.states));
    // distances.npy (format 1.0): magic, version, header length, header,
    // then float64 [source, goal].
    let bytes = std::fs::read(out.join("distances.npy")).unwrap();
    let data = 10 + usize::from(u16::from_le_bytes([bytes[8], bytes[9]]));
    let n = file.table.len();
    let dist: Vec<f64> = bytes[data..]
        .chunks(8)
        .map(|b| f64::from_le_bytes(b.try_into().unwrap()))
        .collect();
    assert_eq!(dist.len(), n * n);
    for from in 0..n {
        for to in 0..n {
            let want = file.table.get_f64(from, to);
            assert_eq!(dist[from * n + to], want, "{from} -> {to}");
        }
    }
    let summary = ok(&["export", s(&path), "-o", s(&out), "--json"]);
    assert!(summary.contains("\"states\":3"), "{summary}");
}
