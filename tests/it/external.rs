//! Tables learned on an external environment (a Gymnasium environment
//! driven from Python, say): they save and load like any table, and the CLI
//! says plainly that their world cannot be rebuilt.

use std::path::Path;

use asad::learn::{ExplorerKind, Learner, Rule};
use asad::persist::{self, Method, TableFile, TableMeta};
use asad::table::AnyTable;
use asad::world::{self, Step, WorldSource};
use asad::{DistanceKind, Error};

use crate::common::{asad, stderr};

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
