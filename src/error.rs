//! The library's error type.

use std::path::{Path, PathBuf};

/// Result with the crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong in asad's library calls.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        #[source]
        source: std::io::Error,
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
    /// Neither a built-in world nor an existing file.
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
    /// A request that makes no sense for this world or table.
    #[error("{0}")]
    Invalid(String),
}

impl Error {
    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
        Error::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}
