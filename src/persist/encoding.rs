//! Encoding: a [`TableFile`] (and a checkpoint's learner-state section) to
//! the bytes of a table file.

use super::layout::distance_bytes;
use super::{CHECKPOINT_VERSION, CRC_LEN, FORMAT_VERSION, MAGIC, PREFIX_LEN, SECTION_LEN_LEN, TableFile};
use crate::distance::Distance;
use crate::error::{Error, Result};
use crate::table::{NO_ACTION, Table};
use crate::with_table;

/// Serialises a table file to bytes (the layout in the [module docs](crate::persist)).
///
/// # Errors
/// [`Error::MetadataMismatch`] when the metadata does not describe the table (number
/// of states or actions, distance type).
pub fn encode(file: &TableFile) -> Result<Vec<u8>> {
    encode_parts(file, None)
}

/// Serialises a checkpoint: the table file and, after it, the opaque
/// learner-state section `state` (format version 2).
///
/// # Errors
/// As [`encode`].
pub fn encode_with_state(file: &TableFile, state: &[u8]) -> Result<Vec<u8>> {
    encode_parts(file, Some(state))
}

fn encode_parts(file: &TableFile, state: Option<&[u8]>) -> Result<Vec<u8>> {
    let version = if state.is_some() {
        CHECKPOINT_VERSION
    } else {
        FORMAT_VERSION
    };
    let meta = &file.meta;
    let n = file.table.len();
    let action_count = with_table!(&file.table, t => t.action_count());
    if meta.states.len() != n {
        return Err(Error::MetadataMismatch(format!(
            "lists {} states but the table has {n}",
            meta.states.len()
        )));
    }
    if meta.actions.len() != action_count {
        return Err(Error::MetadataMismatch(format!(
            "lists {} actions but the table has {action_count}",
            meta.actions.len()
        )));
    }
    if meta.distance != file.table.kind() {
        return Err(Error::MetadataMismatch(format!(
            "says distance type {} but the table is {}",
            meta.distance.name(),
            file.table.kind().name()
        )));
    }
    let mut header_meta = meta.clone();
    header_meta.format_version = version;
    let header = serde_json::to_vec(&header_meta).map_err(|e| Error::Encode {
        what: "table metadata",
        message: format!("as JSON: {e}"),
    })?;
    let header_len = u32::try_from(header.len()).map_err(|_| Error::HeaderTooLarge {
        what: "table header",
        bytes: header.len(),
    })?;
    let bytes = distance_bytes(meta.distance);
    let extra = state.map_or(0, |s| SECTION_LEN_LEN + s.len());
    let mut out =
        Vec::with_capacity(PREFIX_LEN + header.len() + n * n * (bytes + 1) + 4 * n + extra + CRC_LEN);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&version.to_le_bytes());
    out.extend_from_slice(&header_len.to_le_bytes());
    out.extend_from_slice(&header);
    with_table!(&file.table, t => write_payload(t, &mut out));
    if let Some(state) = state {
        out.extend_from_slice(&(state.len() as u64).to_le_bytes());
        out.extend_from_slice(state);
    }
    let crc = crc32fast::hash(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    Ok(out)
}

fn write_payload<D: Distance>(t: &Table<D>, out: &mut Vec<u8>) {
    let n = t.len();
    for goal in 0..n {
        for source in 0..n {
            t.get(source, goal).write_le(out);
        }
    }
    for goal in 0..n {
        for source in 0..n {
            out.push(t.best(source, goal).map_or(NO_ACTION, |a| a as u8));
        }
    }
    for &s in t.states() {
        out.extend_from_slice(&s.to_le_bytes());
    }
}
