//! What a table file says about its table: [`TableMeta`] (the JSON header),
//! [`Method`], and [`TableFile`], a table with its metadata.

use super::FORMAT_VERSION;
use crate::distance::{Distance, DistanceKind};
use crate::learn::{ExplorerKind, Rule};
use crate::table::{AnyTable, Table};
use crate::world::{World, WorldSource};

/// How a table was made.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum Method {
    /// Learned model-free by [`crate::learn`].
    Learn,
    /// Computed by [`crate::baseline::all_pairs_bfs()`].
    Bfs,
    /// Computed by [`crate::baseline::floyd_warshall()`].
    FloydWarshall,
}

impl Method {
    /// Name as used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Method::Learn => "learn",
            Method::Bfs => "bfs",
            Method::FloydWarshall => "floyd-warshall",
        }
    }
}

/// Everything about a table except its numbers: stored as the JSON header.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TableMeta {
    /// Always [`FORMAT_VERSION`] when written by this crate.
    pub format_version: u32,
    /// The world the table belongs to.
    pub world: WorldSource,
    /// How the table was made.
    pub method: Method,
    /// The update rule, for learned tables.
    pub rule: Option<Rule>,
    /// The explorer, for learned tables.
    pub explorer: Option<ExplorerKind>,
    /// The random seed, for learned tables.
    pub seed: Option<u64>,
    /// Exploration steps, for learned tables.
    pub steps: Option<u64>,
    /// Label of the state the walk began in, for learned tables.
    #[serde(default)]
    pub start: Option<String>,
    /// Version of asad that wrote the file.
    pub asad_version: String,
    /// Label of the world state of each table row, in row order.
    pub states: Vec<String>,
    /// Label of each action, in action order.
    pub actions: Vec<String>,
    /// The distance type of the payload.
    pub distance: DistanceKind,
}

impl TableMeta {
    /// Metadata describing `table`, made by `method` on `world` (loaded from
    /// `source`). The learning fields (`rule`, `explorer`, `seed`, `steps`,
    /// `start`) are left empty for the caller to fill in.
    pub fn new<W: World + ?Sized>(world: &W, source: WorldSource, method: Method, table: &AnyTable) -> Self {
        crate::with_table!(table, t => Self::of_table(world, source, method, t))
    }

    /// [`TableMeta::new`] for a table of a known distance type.
    pub fn of_table<W: World + ?Sized, D: Distance>(
        world: &W,
        source: WorldSource,
        method: Method,
        table: &Table<D>,
    ) -> Self {
        TableMeta {
            format_version: FORMAT_VERSION,
            world: source,
            method,
            rule: None,
            explorer: None,
            seed: None,
            steps: None,
            start: None,
            asad_version: env!("CARGO_PKG_VERSION").to_string(),
            states: table
                .states()
                .iter()
                .map(|&s| world.state_label(s).into_owned())
                .collect(),
            actions: (0..world.action_count())
                .map(|a| world.action_label(a).into_owned())
                .collect(),
            distance: DistanceKind::from_name(D::NAME).expect("every Distance type has a DistanceKind"),
        }
    }
}

/// A table with its metadata: the content of a table file.
#[derive(Clone, Debug, PartialEq)]
pub struct TableFile {
    /// What the table is and where it came from.
    pub meta: TableMeta,
    /// The distances and best actions.
    pub table: AnyTable,
}
