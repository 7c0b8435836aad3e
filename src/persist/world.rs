//! A table file's world: rebuilt from the source stored in its header and
//! checked against the table's actions and rows.

use std::path::Path;

use super::layout::{corrupt_in, parse_layout};
use super::{TableFile, TableMeta};
use crate::error::{Error, Result};
use crate::world::{self, Model, StateId};

/// [`decode_with_state`](super::decode_with_state), but rebuilds the stored world and checks the row
/// ids against it *before* the table is allocated: the table's row index
/// takes memory in proportion to the largest state id, so an id must be
/// known to be one of the world's before anything is sized by it.
///
/// # Errors
/// As [`decode`](super::decode) and [`check_world`].
#[allow(clippy::type_complexity)]
pub fn decode_with_world<'a>(
    bytes: &'a [u8],
    path: &Path,
    limit: u128,
) -> Result<(TableFile, Option<&'a [u8]>, Box<dyn Model + Send + Sync>)> {
    decode_with_world_releasing(bytes, path, limit, &|_| {})
}

/// [`decode_with_world`], giving `release` each stretch of the file's bytes
/// it is done with (see [`super::decoding::decode_layout`]). The checksum is
/// checked once, before anything else.
#[allow(clippy::type_complexity)]
pub(super) fn decode_with_world_releasing<'a>(
    bytes: &'a [u8],
    path: &Path,
    limit: u128,
    release: &(dyn Fn(&[u8]) + Sync),
) -> Result<(TableFile, Option<&'a [u8]>, Box<dyn Model + Send + Sync>)> {
    let layout = parse_layout(bytes, path, true)?;
    release(bytes);
    let n = layout.meta.states.len();
    let ids: Vec<StateId> = bytes[layout.payload.end - 4 * n..layout.payload.end]
        .chunks_exact(4)
        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    let world = check_world_of(&layout.meta, &ids, path)?;
    let (file, state) = super::decoding::decode_layout(bytes, layout, path, limit, release)?;
    Ok((file, state, world))
}

/// Rebuilds the world stored in a table file and checks that the table
/// belongs to it (see [`load_with_world`](super::load_with_world)).
///
/// # Errors
/// [`Error::CorruptTable`] when the stored world does not load or does not
/// match the table.
pub fn check_world(file: &TableFile, path: &Path) -> Result<Box<dyn Model + Send + Sync>> {
    check_world_of(&file.meta, file.table.states(), path)
}

/// [`check_world`] from a table's metadata and the state id of each row
/// (for files that hold a table's metadata without the table: compressed
/// first-move tables, [`crate::compress`]).
///
/// # Errors
/// As [`check_world`].
pub fn check_world_meta(
    meta: &TableMeta,
    ids: &[StateId],
    path: &Path,
) -> Result<Box<dyn Model + Send + Sync>> {
    check_world_of(meta, ids, path)
}

/// [`check_world`] from the metadata and the state id of each row.
pub(crate) fn check_world_of(
    meta: &TableMeta,
    ids: &[StateId],
    path: &Path,
) -> Result<Box<dyn Model + Send + Sync>> {
    let corrupt = corrupt_in(path);
    let world = world::from_source(&meta.world).map_err(|e| match e {
        // Not corruption: the file is fine, its world is just not ours to build.
        e @ Error::ExternalWorld { .. } => e,
        e => corrupt(format!(
            "the world stored in it ('{}') does not load: {e}",
            meta.world.spec
        )),
    })?;
    let actions: Vec<String> = (0..world.action_count())
        .map(|a| world.action_label(a).into_owned())
        .collect();
    if actions != meta.actions {
        return Err(corrupt(format!(
            "its actions [{}] are not those of world '{}' [{}]",
            meta.actions.join(", "),
            meta.world.spec,
            actions.join(", ")
        )));
    }
    let n = world.state_count();
    for (row, (&id, label)) in ids.iter().zip(&meta.states).enumerate() {
        if id as usize >= n {
            return Err(corrupt(format!(
                "row {row} is state id {id}, but world '{}' has only {n} states",
                meta.world.spec
            )));
        }
        let actual = world.state_label(id);
        if actual != label.as_str() {
            return Err(corrupt(format!(
                "row {row} is labelled '{label}', but state {id} of world '{}' is '{actual}'",
                meta.world.spec
            )));
        }
    }
    Ok(world)
}
