//! Table files: a learned (or computed) table with everything needed to use
//! it again, in one checksummed file.
//!
//! # Layout (format version 1)
//!
//! All integers are little-endian.
//!
//! | bytes | content |
//! |---|---|
//! | 8 | magic `ASADTBL\n` |
//! | 4 | format version, `u32` (1) |
//! | 4 | header length `H`, `u32` |
//! | `H` | header: [`TableMeta`] as JSON |
//! | `N·N·B` | distances, goal-major (`[goal][source]`), `B` bytes each ([`Distance::write_le`]) |
//! | `N·N` | best actions, same order, one byte each (255 = none) |
//! | `4·N` | world state id of each row, `u32` |
//! | 4 | CRC-32 of every preceding byte |
//!
//! `N` is the number of state labels in the header and `B` the width of its
//! distance type.
//!
//! # Format version 2: checkpoints
//!
//! A checkpoint ([`crate::train::checkpoint`]) is a version-1 file with the
//! version field (and the header's `format_version`) set to 2 and one more
//! section between the row ids and the CRC:
//!
//! | bytes | content |
//! |---|---|
//! | 8 | length `S` of the learner-state section, `u64` |
//! | `S` | the learner, explorer and random-generator state, and the run's plan |
//!
//! Everything before it is a complete table, so `query` and `eval` use a
//! checkpoint like any table file ([`load`] checks the whole CRC and ignores
//! the section). Plain tables are still written as version 1, which every
//! reader of this crate reads; a reader that knows only version 1 refuses a
//! checkpoint by its version number. The header carries the world itself ([`WorldSource`](crate::world::WorldSource): the
//! file's text for file worlds), so a table can be used after the world file
//! has moved or changed.
//!
//! Loading never trusts a field it has not checked: the checksum comes before
//! the header is parsed, and the payload length must equal exactly what the
//! header implies before anything is allocated from it.

pub mod mapped;

mod decoding;
mod encoding;
mod file_bytes;
mod goal_major;
mod layout;
mod meta;
#[cfg(test)]
mod tests;
mod world;

use std::path::Path;

use crate::atomic_file;
use crate::distance::Distance;
#[cfg(doc)]
use crate::error::Error;
use crate::error::Result;
use crate::table::Table;
use crate::with_table;
use crate::world::Model;

pub use decoding::{decode, decode_with_state};
pub use encoding::{encode, encode_with_state};
pub(crate) use file_bytes::FileBytes;
pub(crate) use goal_major::{BadEntry, decode_goal_major};
pub use meta::{Method, TableFile, TableMeta};
pub use world::{check_world, check_world_meta, decode_with_world};

/// The first 8 bytes of every table file.
pub const MAGIC: &[u8; 8] = b"ASADTBL\n";

/// The first 8 bytes of a compressed first-move table
/// ([`crate::compress::CPD_MAGIC`]), defined on this floor so that a table
/// reader can tell a `.cpd` given in a table's place.
pub(crate) const CPD_MAGIC: &[u8; 8] = b"ASADCPD\n";

/// The format version of plain table files: the version this crate writes
/// for tables, and the oldest it reads.
pub const FORMAT_VERSION: u32 = 1;

/// The format version of checkpoints: a table plus a learner-state section
/// (see the [module docs](self)).
pub const CHECKPOINT_VERSION: u32 = 2;

/// The format version of a table of a world that changed while it was
/// learnt (its [`WorldSource`](crate::world::WorldSource) holds the change
/// schedule): laid out as version 1, numbered apart so that an asad which
/// cannot rebuild the changed world refuses the file instead of reading it
/// as a table of the unchanged one.
pub const CHANGED_FORMAT_VERSION: u32 = 3;

/// The format version of a checkpoint of a run in a changing world: laid
/// out as version 2, numbered apart as [`CHANGED_FORMAT_VERSION`] is. The
/// newest version this crate reads.
pub const CHANGED_CHECKPOINT_VERSION: u32 = 4;

/// Whether files of format `version` hold a learner-state section.
pub(crate) fn has_state(version: u32) -> bool {
    version == CHECKPOINT_VERSION || version == CHANGED_CHECKPOINT_VERSION
}

/// Bytes of the state-section length field in version-2 files.
const SECTION_LEN_LEN: usize = 8;

/// Memory [`load`] allows a table to take once loaded (8 GiB).
pub const DEFAULT_LOAD_LIMIT: u128 = 8 << 30;

/// Magic, version and header length.
const PREFIX_LEN: usize = 16;
const CRC_LEN: usize = 4;

/// Writes a table file atomically: to a temporary file in the same
/// directory, flushed to disk, then renamed over `path`. A crash at any point
/// leaves either the previous file or the complete new one, never a partial
/// file.
///
/// # Errors
/// [`Error::Io`] naming the path; as [`encode`].
pub fn save(path: &Path, file: &TableFile) -> Result<()> {
    with_table!(&file.table, t => save_table(path, &file.meta, t, None)).map(|_| ())
}

/// [`save`] for a checkpoint: [`encode_with_state`], written atomically.
/// Returns the file's size in bytes.
///
/// # Errors
/// As [`save`].
pub fn save_with_state(path: &Path, file: &TableFile, state: &[u8]) -> Result<u64> {
    with_table!(&file.table, t => save_table(path, &file.meta, t, Some(state)))
}

/// [`save`] (or, with a `state`, [`save_with_state`]) of a table the caller
/// keeps: it is written as it is, not copied into a [`TableFile`] first.
/// Returns the file's size in bytes.
///
/// # Errors
/// As [`save`].
pub fn save_table<D: Distance>(
    path: &Path,
    meta: &TableMeta,
    table: &Table<D>,
    state: Option<&[u8]>,
) -> Result<u64> {
    let encoder = encoding::Encoder::new(meta, table, state)?;
    atomic_file::write_to_file(path, |file| encoder.write_into(file))
}

/// Reads and checks a table file; see [`decode`]. Tables that would need more
/// than [`DEFAULT_LOAD_LIMIT`] bytes of memory are refused.
///
/// Every loader reads the file with a bound ([`read_table_file`]).
///
/// # Errors
/// [`Error::Io`] when the file cannot be read; as [`read_table_file`];
/// otherwise as [`decode`].
pub fn load(path: &Path) -> Result<TableFile> {
    load_with_state(path, DEFAULT_LOAD_LIMIT).map(|(file, _)| file)
}

/// The bytes of the table file at `path`, for a table of at most `limit`
/// bytes in memory: a file (or pipe) of at most three times `limit` (the
/// table, a checkpoint's learner state and a model learner's second table)
/// plus [`MAX_HEADER_BYTES`](crate::input::MAX_HEADER_BYTES); never a device.
///
/// # Errors
/// As [`crate::input::read_bounded`].
pub fn read_table_file(path: &Path, limit: u128) -> Result<Vec<u8>> {
    crate::input::read_bounded(path, "table file", file_bound(limit))
}

/// The most bytes a table file for a table of `limit` bytes may have (see
/// [`read_table_file`]).
fn file_bound(limit: u128) -> u64 {
    limit
        .saturating_mul(3)
        .saturating_add(u128::from(crate::input::MAX_HEADER_BYTES))
        .min(u128::from(u64::MAX)) as u64
}

/// The table file at `path`, mapped (or read, when it is not a regular
/// file), with the bound of [`read_table_file`]. The loaders decode from
/// this and let each stretch of the map go once it is decoded, so that a
/// table and its file are not both in memory at once.
pub(crate) fn open_table_file(path: &Path, limit: u128) -> Result<FileBytes> {
    file_bytes::FileBytes::open(path, "table file", file_bound(limit))
}

/// [`load`], also returning a checkpoint's learner-state section (`None`
/// for a plain version-1 table). `limit` caps the table's memory.
///
/// # Errors
/// As [`load`].
pub fn load_with_state(path: &Path, limit: u128) -> Result<(TableFile, Option<Vec<u8>>)> {
    let bytes = open_table_file(path, limit)?;
    let layout = layout::parse_layout(&bytes, path, true)?;
    bytes.release(&bytes);
    let (file, state) = decoding::decode_layout(&bytes, layout, path, limit, &|part| bytes.release(part))?;
    Ok((file, state.map(<[u8]>::to_vec)))
}

/// [`load_with_state`] and [`load_with_world`] in one: the table, a
/// checkpoint's learner-state section, and the world, checked against each
/// other before the table is allocated.
///
/// # Errors
/// As [`load_with_world`].
#[allow(clippy::type_complexity)]
pub fn load_all(
    path: &Path,
    limit: u128,
) -> Result<(TableFile, Option<Vec<u8>>, Box<dyn Model + Send + Sync>)> {
    let bytes = open_table_file(path, limit)?;
    let (file, state, world) =
        world::decode_with_world_releasing(&bytes, path, limit, &|part| bytes.release(part))?;
    Ok((file, state.map(<[u8]>::to_vec), world))
}

/// [`load`], then rebuilds the table's world from the source stored in it
/// and checks that the table belongs to it: the same action labels, and each
/// row's state id carrying the row's label.
///
/// # Errors
/// As [`load`]; [`Error::CorruptTable`] when the stored world does not load
/// or does not match the table; [`Error::ExternalWorld`] when the table was
/// learned on an external environment, which cannot be rebuilt
/// ([`WorldSource::external`](crate::world::WorldSource::external)).
pub fn load_with_world(path: &Path) -> Result<(TableFile, Box<dyn Model + Send + Sync>)> {
    let (file, _, world) = load_all(path, DEFAULT_LOAD_LIMIT)?;
    Ok((file, world))
}
