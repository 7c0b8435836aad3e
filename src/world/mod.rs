//! Worlds: deterministic discrete systems the agent explores.
//!
//! A [`World`] is what the *learner* may touch: it can ask which actions
//! exist and carry one out. A [`Model`] additionally lists every state, which
//! only baselines and evaluation use; no learner in this crate reads it.

pub mod analysis;
pub mod arm;
pub mod changing;
pub mod graph;
pub mod grid;
pub mod movingai;
pub(crate) mod transitions;

use std::borrow::Cow;
use std::path::Path;

pub use arm::ArmWorld;
pub use graph::GraphWorld;
pub use grid::GridWorld;

pub use crate::ids::{ActionId, MAX_ACTIONS, StateId};

use crate::error::{Error, Result};
use crate::rng::SeededRng;

/// The outcome of carrying out one action.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// The state the action led to.
    pub to: StateId,
    /// The time the action took; always positive.
    pub cost: f64,
}

/// What a world's action costs look like; it picks the table's distance type.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum CostKind {
    /// Every action takes one time step.
    Unit,
    /// Every cost is a positive integer no larger than `max`.
    Integer {
        /// The largest cost of any action.
        max: u64,
    },
    /// Costs are positive real numbers.
    Real,
    /// Every cost is 1 or √2 (`std::f64::consts::SQRT_2`): an 8-connected
    /// grid. Shortest times are `a + b·√2`, which
    /// [`Octile`](crate::distance::Octile) holds exactly.
    Octile,
}

/// A deterministic world as the learner experiences it.
///
/// Implementations must be deterministic: the same state and action always
/// give the same [`Step`].
pub trait World {
    /// Number of actions; every action is available in every state.
    fn action_count(&self) -> usize;
    /// Human-readable name of an action.
    fn action_label(&self, action: ActionId) -> Cow<'_, str>;
    /// Human-readable name of a state.
    fn state_label(&self, state: StateId) -> Cow<'_, str>;
    /// The state with this label, if any.
    fn state_by_label(&self, label: &str) -> Option<StateId>;
    /// Carries out `action` in `state`.
    fn step(&self, state: StateId, action: ActionId) -> Step;
    /// Where a walk starts; worlds without a natural start draw one from `rng`.
    fn start_state(&self, rng: &mut SeededRng) -> StateId;
    /// What the action costs look like.
    fn cost_kind(&self) -> CostKind {
        CostKind::Unit
    }
    /// An upper bound on the number of states, if the world knows one. The
    /// learner uses it only to choose a compact distance type.
    fn state_count_hint(&self) -> Option<usize> {
        None
    }
}

/// A world whose states can be listed: ids `0..state_count()`.
///
/// Baselines ([`crate::baseline`]) and evaluation use this; learners do not.
pub trait Model: World {
    /// Number of states.
    fn state_count(&self) -> usize;
    /// The concrete world behind a `dyn Model`, for code that draws or
    /// describes it (grid and arm geometry).
    fn layout(&self) -> Layout<'_> {
        Layout::Other
    }
}

/// What kind of world a [`Model`] is, with access to its geometry.
#[derive(Clone, Copy, Debug)]
#[non_exhaustive]
pub enum Layout<'a> {
    /// A graph read from a transition list.
    Graph(&'a GraphWorld),
    /// A grid: `grid:` specs and Moving AI maps.
    Grid(&'a GridWorld),
    /// A 2-link arm in a scene.
    Arm(&'a ArmWorld),
    /// An arm of any number of links ([`arm::chain`]).
    Chain(&'a arm::ChainArm),
    /// Any other world.
    Other,
}

/// Where a world came from, stored in table files so that `eval` and `query`
/// can rebuild it.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct WorldSource {
    /// A built-in name (`paper-graph`) or the path the world was read from.
    pub spec: String,
    /// The file's text, for worlds read from a file; `None` for built-ins.
    pub text: Option<String>,
    /// The changes made to it, for a world that changed while it was learnt
    /// ([`changing`]): the world is the one above as its change schedule
    /// left it after [`ChangesSource::at`] steps. Absent from the files of
    /// worlds that never changed (which keep their bytes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub changes: Option<ChangesSource>,
}

/// The change schedule of a [`WorldSource`] and how far it has gone.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChangesSource {
    /// `random:K:SEED`, or the name of the schedule file.
    pub spec: String,
    /// The schedule file's text (`None` for `random:K:SEED`).
    pub text: Option<String>,
    /// The steps a random schedule spreads its changes over (the run's
    /// total when it began).
    pub over: u64,
    /// Steps taken: every change due by then has been made.
    pub at: u64,
}

/// Prefix of the [`WorldSource::spec`] of an external environment.
pub const EXTERNAL_PREFIX: &str = "external:";

impl WorldSource {
    /// The source of a table learned on an *external* environment: one that
    /// asad only walked through, by its own interface, and cannot rebuild
    /// (for example a Gymnasium environment driven from Python). `name`
    /// names the environment for people (`gymnasium:FrozenLake-v1`).
    ///
    /// It is stored as the spec `external:NAME` with no text, so table files
    /// keep their format: an asad that predates this kind reads such a file
    /// and reports the world as unknown; this one says that it is external
    /// ([`Error::ExternalWorld`]).
    ///
    /// # Examples
    /// ```
    /// use asad::world::{self, WorldSource};
    /// let source = WorldSource::external("gymnasium:Taxi-v4");
    /// assert_eq!(source.spec, "external:gymnasium:Taxi-v4");
    /// assert_eq!(source.external_name(), Some("gymnasium:Taxi-v4"));
    /// let err = world::from_source(&source).err().unwrap();
    /// assert!(matches!(err, asad::Error::ExternalWorld { .. }));
    /// ```
    pub fn external(name: &str) -> Self {
        WorldSource {
            spec: format!("{EXTERNAL_PREFIX}{name}"),
            text: None,
            changes: None,
        }
    }

    /// The environment's name if this is an [`external`](Self::external)
    /// source.
    pub fn external_name(&self) -> Option<&str> {
        match self.text {
            None => self.spec.strip_prefix(EXTERNAL_PREFIX),
            Some(_) => None,
        }
    }
}

/// A world loaded by [`load`].
pub struct LoadedWorld {
    /// The world itself.
    pub world: Box<dyn Model + Send + Sync>,
    /// How to load it again.
    pub source: WorldSource,
}

/// The built-in world specs, in the form error messages list them:
/// `paper-graph`, `paper-arm[:R]`, `paper-arm3[:R]` and
/// `grid:WxH[:DENSITY[:SEED]][:wrap]` (see [`arm`], [`arm::chain`] and [`grid`]).
pub const BUILTIN_WORLDS: &[&str] = &[
    "paper-graph",
    "paper-arm[:R]",
    "paper-arm3[:R]",
    "grid:WxH[:DENSITY[:SEED]][:wrap]",
];

/// The paper's Figure 1 graph, as a graph-file text.
pub const PAPER_GRAPH: &str = include_str!("../../examples/paper-graph.txt");

/// Loads a world from a built-in spec or a file.
///
/// - `paper-graph`, `paper-arm[:R]`, `paper-arm3[:R]`,
///   `grid:WxH[:DENSITY[:SEED]][:wrap]`: built-in worlds ([`graph`], [`arm`],
///   [`arm::chain`], [`grid`]).
/// - `PATH.map` (8-connected, octile costs), `PATH.map:8` (the same) or
///   `PATH.map:4` (4-connected, unit costs): a Moving AI map ([`movingai`]).
/// - `PATH.toml`: an arm scene ([`arm`]).
/// - any other path: a graph file ([`graph`]).
///
/// File names are matched without regard to case (`.MAP` works too).
///
/// # Errors
/// [`Error::UnknownWorld`] when `spec` is neither a built-in nor an existing
/// file, and is a bare name (a spec with a directory or an extension in it
/// names a file, and a missing one is an [`Error::Io`] of kind `NotFound`);
/// [`Error::ExternalWorld`] for an `external:` spec (see
/// [`WorldSource::external`]); [`Error::Io`] when the file cannot be read;
/// [`Error::NotAFile`] for a device, socket or directory;
/// [`Error::FileTooLarge`] beyond [`MAX_TEXT_BYTES`](crate::input::MAX_TEXT_BYTES);
/// [`Error::Parse`] for bytes that are not UTF-8 (naming the line); it or
/// [`Error::InvalidWorld`] when a spec or file is malformed (naming the file
/// and line where there is one).
///
/// # Examples
/// ```
/// let arm = asad::world::load("paper-arm:20").unwrap();
/// assert_eq!(arm.world.state_count(), 325);
/// assert_eq!(arm.source.text, None);
/// ```
pub fn load(spec: &str) -> Result<LoadedWorld> {
    if let Some(name) = spec.strip_prefix(EXTERNAL_PREFIX) {
        return Err(Error::ExternalWorld {
            name: name.to_string(),
        });
    }
    if let Some(world) = builtin(spec) {
        return Ok(LoadedWorld {
            world: world?,
            source: WorldSource {
                spec: spec.to_string(),
                text: None,
                changes: None,
            },
        });
    }
    let (file, _) = file_kind(spec)?;
    let path = Path::new(file);
    // A missing name is an unknown world, unless it plainly names a file (a
    // directory or an extension in it): then the file is missing, and
    // reading it says so ([`Error::Io`]), as would any other file trouble
    // (a directory that cannot be searched, a file that cannot be read).
    if std::fs::symlink_metadata(path).is_err_and(|e| e.kind() == std::io::ErrorKind::NotFound)
        && !names_a_file(file)
    {
        return Err(Error::UnknownWorld {
            spec: spec.to_string(),
            builtins: BUILTIN_WORLDS.join(", "),
        });
    }
    let text = crate::input::read_text(path, "world file", crate::input::MAX_TEXT_BYTES).map_err(|e| {
        match e {
            // Binary, or too large for a world file: a table file, maybe.
            Error::Parse { .. } | Error::FileTooLarge { .. } if path.is_file() => {
                let mut head = [0u8; 8];
                let read = std::fs::File::open(path)
                    .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut head))
                    .is_ok();
                read.then(|| table_given_as_world(file, &head))
                    .flatten()
                    .unwrap_or(e)
            }
            e => e,
        }
    })?;
    if let Some(e) = table_given_as_world(file, text.as_bytes()) {
        return Err(e);
    }
    let source = WorldSource {
        spec: spec.to_string(),
        text: Some(text),
        changes: None,
    };
    let world = from_source(&source)?;
    Ok(LoadedWorld { world, source })
}

/// The error for a file that starts as an asad table file (`ASADTBL`) or
/// compressed first-move table (`ASADCPD`) does, given where a world is
/// expected (`asad learn t.tbl` for `asad learn --resume t.ckpt`, say): it
/// said only that a byte on line 2 was not UTF-8. The magics are those of
/// `persist` and `compress`, floors above this one.
fn table_given_as_world(file: &str, head: &[u8]) -> Option<Error> {
    let message = if head.starts_with(b"ASADTBL\n") {
        "an asad table file, not a world: query, eval, export, compress and render read it (a checkpoint continues with asad learn --resume FILE); to learn again, give the world it was learned on"
    } else if head.starts_with(b"ASADCPD\n") {
        "a compressed first-move table (.cpd), not a world: asad query and asad render read it"
    } else {
        return None;
    };
    Some(Error::InvalidWorld {
        file: file.to_string(),
        message: message.into(),
    })
}

/// Rebuilds a world from a stored [`WorldSource`] (for example from a table
/// file), without touching the file system: built-in specs are rebuilt from
/// the spec, files from their stored text, the spec's file name deciding the
/// format as in [`load`]; a world that changed is rebuilt as its schedule
/// left it ([`changing::ChangingWorld::from_source`]).
///
/// # Errors
/// As [`load`], and as [`changing::ChangingWorld::from_source`].
pub fn from_source(source: &WorldSource) -> Result<Box<dyn Model + Send + Sync>> {
    if source.changes.is_some() {
        return Ok(Box::new(changing::ChangingWorld::from_source(source)?));
    }
    if let Some(name) = source.external_name() {
        return Err(Error::ExternalWorld {
            name: name.to_string(),
        });
    }
    let Some(text) = &source.text else {
        return builtin(&source.spec).unwrap_or_else(|| {
            Err(Error::UnknownWorld {
                spec: source.spec.clone(),
                builtins: BUILTIN_WORLDS.join(", "),
            })
        });
    };
    let (file, kind) = file_kind(&source.spec)?;
    Ok(match kind {
        FileKind::Map(moves) => Box::new(movingai::parse_map(text, file, moves)?),
        // The paper's 2-link arm, with its own errors (a file that is not
        // TOML among them), unless the file is plainly an n-link arm's.
        FileKind::Scene => {
            if arm::is_chain_scene(text) {
                Box::new(arm::ChainArm::from_toml(text, file)?)
            } else {
                Box::new(ArmWorld::from_toml(text, file)?)
            }
        }
        FileKind::Graph => Box::new(GraphWorld::parse(text, &source.spec)?),
    })
}

/// Whether `file` (a spec that is no built-in) plainly names a file: a
/// directory in it (`maps/x`), or an extension (`x.map`, `g.txt`). A bare
/// name (`paper-grid`) may be a mistyped built-in as well as a file.
fn names_a_file(file: &str) -> bool {
    file.contains('/') || file.contains(std::path::MAIN_SEPARATOR) || Path::new(file).extension().is_some()
}

/// What a file holds, judged by its name alone.
enum FileKind {
    Map(grid::Moves),
    Scene,
    Graph,
}

/// Splits a file spec into the file name and what the file holds.
fn file_kind(spec: &str) -> Result<(&str, FileKind)> {
    let lower = |s: &str| s.to_ascii_lowercase();
    if let Some((file, moves)) = spec.rsplit_once(':')
        && lower(file).ends_with(".map")
    {
        let moves = match moves {
            "4" => grid::Moves::Four,
            "8" => grid::Moves::Octile,
            _ => {
                return Err(Error::InvalidWorld {
                    file: spec.to_string(),
                    message: format!(
                        "unknown move set '{moves}': expected {file} or {file}:8 (8-connected, octile costs) or {file}:4 (4-connected)"
                    ),
                });
            }
        };
        return Ok((file, FileKind::Map(moves)));
    }
    let name = lower(spec);
    if name.ends_with(".map") {
        Ok((spec, FileKind::Map(grid::Moves::Octile)))
    } else if name.ends_with(".toml") {
        Ok((spec, FileKind::Scene))
    } else if name.ends_with(".scen") {
        Err(Error::InvalidWorld {
            file: spec.to_string(),
            message: "a Moving AI scenario file is not a world: learn or solve the .map it names, then check the scenarios against the table (asad eval TABLE --scen FILE; in Rust asad::eval::scen::check_scenarios)".into(),
        })
    } else {
        Ok((spec, FileKind::Graph))
    }
}

/// The file a world spec reads, as [`load`] would read it: the spec, or for
/// a Moving AI map with a move set (`arena.map:4`) the part before it.
/// `None` for a built-in world, an external environment, and a spec that
/// names no world file (a `.scen` file, an unknown move set). Only the
/// spelling is looked at: the file need not exist.
///
/// # Examples
/// ```
/// use asad::world::spec_file;
/// assert_eq!(spec_file("maps/arena.map:4"), Some("maps/arena.map"));
/// assert_eq!(spec_file("scene.toml"), Some("scene.toml"));
/// assert_eq!(spec_file("paper-arm:64"), None);
/// ```
pub fn spec_file(spec: &str) -> Option<&str> {
    if spec.starts_with(EXTERNAL_PREFIX) || is_builtin(spec) {
        return None;
    }
    file_kind(spec).ok().map(|(file, _)| file)
}

/// Whether `spec` names a built-in world (well formed or not): the names
/// [`builtin`] builds.
fn is_builtin(spec: &str) -> bool {
    let family =
        |name: &str| spec == name || spec.strip_prefix(name).is_some_and(|rest| rest.starts_with(':'));
    spec == "paper-graph" || family("paper-arm") || family("paper-arm3") || spec.starts_with("grid:")
}

/// The built-in world for `spec`, or `None` when `spec` names no built-in.
fn builtin(spec: &str) -> Option<Result<Box<dyn Model + Send + Sync>>> {
    if spec == "paper-graph" {
        Some(Ok(Box::new(
            GraphWorld::parse(PAPER_GRAPH, "paper-graph").expect("the built-in paper graph parses"),
        )))
    } else if spec == "paper-arm" || spec.starts_with("paper-arm:") {
        Some(ArmWorld::paper_spec(spec).map(|w| Box::new(w) as Box<dyn Model + Send + Sync>))
    } else if spec == "paper-arm3" || spec.starts_with("paper-arm3:") {
        Some(arm::ChainArm::paper3_spec(spec).map(|w| Box::new(w) as Box<dyn Model + Send + Sync>))
    } else if spec.starts_with("grid:") {
        Some(GridWorld::from_spec(spec).map(|w| Box::new(w) as Box<dyn Model + Send + Sync>))
    } else {
        None
    }
}

/// Resolves a state label of `world` (named `name` in messages): the state,
/// or for a label that names a grid cell or arm configuration which is not a
/// state, an error that says which it is.
///
/// # Errors
/// [`Error::BlockedCell`] for a blocked cell of a grid, [`Error::ProhibitedConfiguration`]
/// for a prohibited configuration of an arm, [`Error::UnknownState`]
/// for any other label the world does not know.
///
/// # Examples
/// ```
/// let w = asad::world::load("grid:3x1:0").unwrap().world;
/// assert_eq!(asad::world::resolve_label(&*w, "grid:3x1:0", "2,0").unwrap(), 2);
/// let e = asad::world::resolve_label(&*w, "grid:3x1:0", "5,0").unwrap_err();
/// assert_eq!(e.to_string(), "unknown state '5,0'");
/// ```
pub fn resolve_label(world: &dyn Model, name: &str, label: &str) -> Result<StateId> {
    if let Some(s) = world.state_by_label(label) {
        return Ok(s);
    }
    let cell = label
        .split_once(',')
        .and_then(|(a, b)| Some((a.trim().parse::<usize>().ok()?, b.trim().parse::<usize>().ok()?)));
    if let Some((a, b)) = cell {
        match world.layout() {
            Layout::Grid(g) if a < g.width() && b < g.height() => {
                return Err(Error::BlockedCell {
                    label: label.to_string(),
                    world: name.to_string(),
                    x: a,
                    y: b,
                });
            }
            Layout::Arm(arm) if a < arm.resolution().0 && b < arm.resolution().1 => {
                return Err(Error::ProhibitedConfiguration {
                    label: label.to_string(),
                    world: name.to_string(),
                });
            }
            _ => {}
        }
    }
    Err(Error::UnknownState(label.to_string()))
}
