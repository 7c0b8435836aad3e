//! The library's error type.

use std::path::{Path, PathBuf};

/// Result with the crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong in asad's library calls.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file that a run would overwrite holds something that is not this
    /// run's: another run's checkpoint, a table, or a file that is not an
    /// asad checkpoint at all.
    #[error("{}: holds {holding}; not overwriting it (choose another file, or pass --force to overwrite it)", path.display())]
    WouldOverwrite {
        /// The file.
        path: PathBuf,
        /// What it holds.
        holding: Holding,
    },
    /// A file could not be read or written. The operating system's message
    /// is part of this error's own message (and not its `source()`, so that
    /// an error chain does not print it twice).
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        error: std::io::Error,
    },
    /// An output path that holds something other than a regular file: asad
    /// never replaces or writes into a directory, device, FIFO or socket.
    #[error("{}: is {what}; asad writes only regular files and will not replace it", path.display())]
    NotARegularFile {
        /// The path given.
        path: PathBuf,
        /// What is there ("a directory", "a character device", ...).
        what: &'static str,
    },
    /// A world file is malformed.
    #[error("{file}:{line}: {message}")]
    Parse {
        /// The file (or built-in name) being read.
        file: String,
        /// 1-based line number.
        line: usize,
        /// What was wrong and what was expected.
        message: String,
    },
    /// A world is well formed but unusable.
    #[error("{file}: {message}")]
    InvalidWorld {
        /// The file (or built-in name).
        file: String,
        /// What is wrong.
        message: String,
    },
    /// A bare name (no directory, no extension) that is neither a built-in
    /// world nor an existing file. A missing file named as one (`x.map`,
    /// `maps/x`) is an [`Error::Io`].
    #[error("unknown world '{spec}': not a built-in world ({builtins}) and no such file")]
    UnknownWorld {
        /// What was asked for.
        spec: String,
        /// The built-in names.
        builtins: String,
    },
    /// The world is an external environment (see
    /// [`WorldSource::external`](crate::world::WorldSource::external)):
    /// asad walked through it by its own interface and cannot rebuild it.
    #[error(
        "world 'external:{name}' is an external environment that asad walked through but cannot rebuild; use the table with that environment (for Gymnasium: asad.gym.policy in Python)"
    )]
    ExternalWorld {
        /// The environment's name, as stored in the table file.
        name: String,
    },
    /// A table file is corrupt, truncated, or of another format.
    #[error("{}: not a valid asad table file: {message}", path.display())]
    CorruptTable {
        /// The file.
        path: PathBuf,
        /// What check failed.
        message: String,
    },
    /// A state label that the world or table does not know.
    #[error("unknown state '{0}'")]
    UnknownState(String),
    /// The table would not fit in memory.
    #[error("a table for {states} states needs {bytes} bytes, more than the limit of {limit} bytes")]
    TooLarge {
        /// Number of states.
        states: usize,
        /// Bytes needed.
        bytes: u128,
        /// The limit in force.
        limit: u128,
    },
    /// A checkpoint that cannot be resumed as asked.
    #[error("{}: cannot resume: {reason}", path.display())]
    CannotResume {
        /// The checkpoint file.
        path: PathBuf,
        /// Why not.
        reason: String,
    },
    /// A run was stopped, and the checkpoint that would have kept its work
    /// could not be written.
    #[error("the run was interrupted, and its checkpoint could not be saved")]
    Interrupted {
        /// Why the checkpoint could not be written.
        #[source]
        reason: Box<Error>,
    },
    /// Something asad made could not be encoded (JSON, PNG).
    #[error("{what} cannot be written: {message}")]
    Encode {
        /// What was being encoded.
        what: &'static str,
        /// What the encoder said.
        message: String,
    },
    /// A learner was asked to act before its walk began.
    #[error("{call} called before begin_episode")]
    NoWalk {
        /// What was called.
        call: &'static str,
    },
    /// An action id beyond the world's actions.
    #[error("action {action} out of range: the world has {actions} actions")]
    ActionOutOfRange {
        /// The action given.
        action: usize,
        /// How many the world has.
        actions: usize,
    },
    /// A step cost the table's distance type cannot hold.
    #[error(
        "action cost {cost} cannot be stored in a {distance} table (costs must be positive{})",
        cost_hint(distance)
    )]
    CostNotStorable {
        /// The cost observed.
        cost: f64,
        /// The distance type ([`Distance::NAME`](crate::Distance::NAME)).
        distance: &'static str,
    },
    /// A world's transition whose cost the distance type cannot hold.
    #[error("cost {cost} of action '{action}' in state '{state}' cannot be stored as {distance}")]
    TransitionCostNotStorable {
        /// The cost.
        cost: f64,
        /// The action's label.
        action: String,
        /// The state's label.
        state: String,
        /// The distance type.
        distance: &'static str,
    },
    /// The table knows no path between two states (yet).
    #[error("no path from '{from}' to '{to}' has been learned yet")]
    NoPath {
        /// The start's label.
        from: String,
        /// The goal's label.
        to: String,
    },
    /// A table entry with a distance but no best action.
    #[error("table has a distance but no action from '{from}' to '{to}'")]
    MissingAction {
        /// The state's label.
        from: String,
        /// The goal's label.
        to: String,
    },
    /// Following best actions did not bring the learned distance down: the
    /// table does not describe this world.
    #[error(
        "the table breaks its Lyapunov property at '{at}' toward '{goal}' (distance {distance} does not decrease from {before}); was it learned on another world?"
    )]
    NotLyapunov {
        /// Where the walk arrived.
        at: String,
        /// The goal's label.
        goal: String,
        /// The distance there.
        distance: f64,
        /// The distance one step before.
        before: f64,
    },
    /// The same (state, action) keeps leading to different places: the
    /// world is not deterministic (under `--strict`).
    #[error(
        "state '{state}', action '{action}' keeps leading to different places: the world is not deterministic (asad learns deterministic worlds; its distances here would be optimistic)"
    )]
    NonDeterministic {
        /// The state's label.
        state: String,
        /// The action's label.
        action: String,
    },
    /// A (source, goal) pair of rows beyond the table.
    #[error("row ({from}, {to}) out of range: the table has {rows} rows")]
    RowOutOfRange {
        /// The source row.
        from: usize,
        /// The goal row.
        to: usize,
        /// The table's rows.
        rows: usize,
    },
    /// A table too large for a compressed first-move table's 24-bit ranks.
    #[error(
        "a table of {rows} rows cannot be compressed: a compressed first-move table holds at most {max} rows"
    )]
    TooManyRowsToCompress {
        /// The table's rows.
        rows: usize,
        /// The most a compressed table holds.
        max: usize,
    },
    /// Any-optimal first moves in a world with more actions than a set holds.
    #[error(
        "any-optimal first moves need a world of at most {max} actions; this one has {actions} (compress with the table's own first moves instead)"
    )]
    TooManyActionsForTies {
        /// The world's actions.
        actions: usize,
        /// The most allowed.
        max: usize,
    },
    /// A table's metadata that does not describe it (a caller's mistake).
    #[error("table metadata {0}")]
    MetadataMismatch(String),
    /// A header or section too long for its 32-bit length field.
    #[error("{what} of {bytes} bytes exceeds 4 GiB")]
    HeaderTooLarge {
        /// Which part.
        what: &'static str,
        /// Its length.
        bytes: usize,
    },
    /// An output directory that is not one.
    #[error("{}: not a directory", path.display())]
    NotADirectory {
        /// The path given.
        path: PathBuf,
    },
    /// A picture that cannot be drawn as asked.
    #[error("{0}")]
    Picture(String),
    /// A shared-table run (`--threads`) that cannot run as asked.
    #[error("{0}")]
    SharedTable(String),
    /// An input that is neither a regular file nor a pipe (a device, a
    /// socket, a directory): asad reads only what it can bound.
    #[error("{}: is {kind}, not a regular file; a {what} must be a file (or a pipe)", path.display())]
    NotAFile {
        /// The path given.
        path: PathBuf,
        /// What it is (`a character device`).
        kind: &'static str,
        /// What asad wanted to read there (`world file`).
        what: &'static str,
    },
    /// An input file larger than asad reads for its kind
    /// ([`crate::input`]).
    #[error("{}: {}more than the {limit} bytes asad reads from a {what}", path.display(), size_text(*size))]
    FileTooLarge {
        /// The file.
        path: PathBuf,
        /// What it holds (`world file`, `table file`).
        what: &'static str,
        /// Its size, where known (not for a pipe).
        size: Option<u64>,
        /// The most asad reads.
        limit: u64,
    },
    /// The system refused memory that was within the limit (a `ulimit -v`,
    /// a cgroup, strict overcommit): the allocation failed cleanly instead
    /// of aborting.
    #[error(
        "cannot allocate {bytes} bytes for {what}: the system refused the memory (is a ulimit, cgroup or overcommit limit in force?)"
    )]
    OutOfMemory {
        /// What the memory was for.
        what: &'static str,
        /// Bytes asked for.
        bytes: u128,
    },
    /// A grid cell given as a state that is blocked, so no state.
    #[error("state '{label}' is a blocked cell of world '{world}' (x {x}, y {y}): choose a free cell")]
    BlockedCell {
        /// The label given.
        label: String,
        /// The world's name.
        world: String,
        /// The cell's column.
        x: usize,
        /// The cell's row.
        y: usize,
    },
    /// An arm configuration given as a state that is prohibited, so no state.
    #[error(
        "state '{label}' is a prohibited configuration of world '{world}' (the arm collides or leaves the workspace): choose a free one"
    )]
    ProhibitedConfiguration {
        /// The label given.
        label: String,
        /// The world's name.
        world: String,
    },
}

/// `"N bytes, "` for [`Error::FileTooLarge`] where the size is known.
fn size_text(size: Option<u64>) -> String {
    size.map_or_else(String::new, |s| format!("{s} bytes, "))
}

/// What an existing file holds, as [`Error::WouldOverwrite`] reports it.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Holding {
    /// A checkpoint of another run.
    Checkpoint {
        /// Its world's spec.
        world: String,
        /// Its rule's name.
        rule: String,
        /// Its explorer's name.
        explorer: String,
        /// Its seed.
        seed: u64,
        /// The step it was saved at.
        steps: u64,
    },
    /// A table file (not a checkpoint).
    Table {
        /// Its world's spec.
        world: String,
    },
    /// A file that is not an asad table or checkpoint, or one too damaged
    /// to say.
    Other,
}

impl std::fmt::Display for Holding {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Holding::Checkpoint {
                world,
                rule,
                explorer,
                seed,
                steps,
            } => write!(
                f,
                "a checkpoint of another run (world {world}, rule {rule}, explorer {explorer}, seed {seed}, at step {steps})"
            ),
            Holding::Table { world } => write!(f, "a table of world {world}, not a checkpoint"),
            Holding::Other => f.write_str("a file that is not an asad checkpoint"),
        }
    }
}

/// The end of [`Error::CostNotStorable`]'s message for distance type `name`.
fn cost_hint(name: &str) -> &'static str {
    match name {
        "f64" => "",
        "octile" => " whole numbers or whole multiples of √2 that fit",
        _ => " integers that fit",
    }
}

impl Error {
    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
        Error::Io {
            path: path.to_path_buf(),
            error: source,
        }
    }
}
