//! Decoding: the bytes of a table file to a [`TableFile`], every value
//! checked before it is used.

use std::path::Path;

use super::layout::{Layout, corrupt_in, parse_layout};
use super::{BadEntry, TableFile, decode_goal_major};
use crate::distance::Distance;
use crate::error::{Error, Result};
use crate::table::{AnyTable, Table, check_size};
use crate::world::StateId;

/// Parses and checks the bytes of a table file. `path` is used in error
/// messages only; `limit` caps the memory the loaded table may take.
///
/// Checks, in order: the length, the magic, the format version, the CRC,
/// the header length, the JSON header, that the payload has exactly the
/// length the header implies, then every value (distances positive, actions
/// in range, state ids distinct). A checkpoint (version 2) loads as its
/// table; its learner-state section is checked by the CRC and then ignored.
///
/// # Errors
/// [`Error::CorruptTable`] saying which check failed; [`Error::TooLarge`]
/// when the table would need more than `limit` bytes. Never panics.
pub fn decode(bytes: &[u8], path: &Path, limit: u128) -> Result<TableFile> {
    decode_with_state(bytes, path, limit).map(|(file, _)| file)
}

/// [`decode`], also returning a checkpoint's learner-state section (`None`
/// for a version-1 file).
///
/// # Errors
/// As [`decode`].
pub fn decode_with_state<'a>(
    bytes: &'a [u8],
    path: &Path,
    limit: u128,
) -> Result<(TableFile, Option<&'a [u8]>)> {
    let layout = parse_layout(bytes, path, true)?;
    decode_layout(bytes, layout, path, limit, &|_| {})
}

/// [`decode_with_state`] of a file whose framing `layout` has been checked
/// (and its checksum, if the caller wants that); `release` is given each
/// stretch of the payload once it has been decoded.
pub(super) fn decode_layout<'a>(
    bytes: &'a [u8],
    layout: Layout,
    path: &Path,
    limit: u128,
    release: &(dyn Fn(&[u8]) + Sync),
) -> Result<(TableFile, Option<&'a [u8]>)> {
    let corrupt = corrupt_in(path);
    let meta = layout.meta;
    let payload = &bytes[layout.payload.clone()];
    let n = meta.states.len();
    let action_count = meta.actions.len();
    let table: AnyTable = crate::with_distance!(meta.distance, D => {
        read_table::<D>(payload, n, action_count, limit, &corrupt, release)?.into()
    });
    let state = layout.state.map(|r| &bytes[r]);
    Ok((TableFile { meta, table }, state))
}

/// Reads a payload whose length has been checked to be exactly
/// `n·n·(D::BYTES + 1) + 4·n`.
fn read_table<D: Distance>(
    payload: &[u8],
    n: usize,
    action_count: usize,
    limit: u128,
    corrupt: &dyn Fn(String) -> Error,
    release: &(dyn Fn(&[u8]) + Sync),
) -> Result<Table<D>> {
    let nn = n * n;
    let (dist, rest) = payload.split_at(nn * D::BYTES);
    let (best, ids) = rest.split_at(nn);
    let states: Vec<StateId> = ids
        .chunks_exact(4)
        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    // The table indexes rows by state id, so its index takes 4 bytes per id
    // up to the largest one: bound that as well as the N×N storage.
    let max_id = states.iter().copied().max().unwrap_or(0);
    if max_id == StateId::MAX {
        return Err(corrupt(format!("state id {max_id} is reserved")));
    }
    let index_bytes = 4 * (max_id as u128 + 1);
    check_size::<D>(n, limit.saturating_sub(index_bytes)).map_err(|_| Error::TooLarge {
        states: n,
        bytes: crate::table::table_bytes::<D>(n) + index_bytes,
        limit,
    })?;
    let mut seen = std::collections::HashMap::with_capacity(n);
    for (row, &s) in states.iter().enumerate() {
        if let Some(first) = seen.insert(s, row) {
            return Err(corrupt(format!("rows {first} and {row} are both state id {s}")));
        }
    }
    let bad = |entry| {
        corrupt(match entry {
            BadEntry::Distance {
                distance,
                source,
                goal,
            } => format!("distance {distance:?} from row {source} to row {goal}: distances are positive"),
            BadEntry::Action { action, source, goal } => format!(
                "best action {action} from row {source} to row {goal}: the world has {action_count} actions"
            ),
        })
    };
    decode_goal_major(&states, action_count, dist, best, bad, release)
}
