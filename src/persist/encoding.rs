//! Encoding: a [`TableFile`] (and a checkpoint's learner-state section) to
//! the bytes of a table file.

use super::layout::distance_bytes;
use super::{CHECKPOINT_VERSION, CRC_LEN, FORMAT_VERSION, MAGIC, PREFIX_LEN, SECTION_LEN_LEN, TableFile};
use crate::distance::Distance;
use crate::error::{Error, Result};
use crate::table::{NO_ACTION, Table};
use crate::with_table;
use std::io::Write;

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
    let (version, header) = prepare(file, state.is_some())?;
    let n = file.table.len();
    let bytes = distance_bytes(file.meta.distance);
    let extra = state.map_or(0, |s| SECTION_LEN_LEN + s.len());
    let mut out =
        Vec::with_capacity(PREFIX_LEN + header.len() + n * n * (bytes + 1) + 4 * n + extra + CRC_LEN);
    stream(file, version, &header, state, &mut out).expect("writing to a Vec cannot fail");
    Ok(out)
}

/// Writes what [`encode`] (or, with `state`, [`encode_with_state`]) would
/// return to `path`, atomically, streamed: the table is not copied into a
/// file image first, so saving takes O(N) memory beside the table instead
/// of a second table's worth.
///
/// # Errors
/// As [`encode`]; [`Error::Io`] naming `path` if it cannot be written.
pub(super) fn save_streamed(path: &std::path::Path, file: &TableFile, state: Option<&[u8]>) -> Result<()> {
    let (version, header) = prepare(file, state.is_some())?;
    crate::atomic_file::write_with(path, |w| stream(file, version, &header, state, w)).map(|_| ())
}

/// Checks that the metadata describes the table; returns the format
/// version and the JSON header.
fn prepare(file: &TableFile, checkpoint: bool) -> Result<(u32, Vec<u8>)> {
    let version = if checkpoint {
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
    if u32::try_from(header.len()).is_err() {
        return Err(Error::HeaderTooLarge {
            what: "table header",
            bytes: header.len(),
        });
    }
    Ok((version, header))
}

/// A writer that keeps the CRC-32 of everything written through it.
struct Crc<'a> {
    inner: &'a mut dyn Write,
    hasher: crc32fast::Hasher,
}

impl Write for Crc<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hasher.update(&buf[..n]);
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// The file's bytes, in order, to `out`, ending with the CRC of the rest.
fn stream(
    file: &TableFile,
    version: u32,
    header: &[u8],
    state: Option<&[u8]>,
    out: &mut dyn Write,
) -> std::io::Result<()> {
    let mut w = Crc {
        inner: out,
        hasher: crc32fast::Hasher::new(),
    };
    w.write_all(MAGIC)?;
    w.write_all(&version.to_le_bytes())?;
    w.write_all(&(header.len() as u32).to_le_bytes())?;
    w.write_all(header)?;
    with_table!(&file.table, t => write_payload(t, &mut w))?;
    if let Some(state) = state {
        w.write_all(&(state.len() as u64).to_le_bytes())?;
        w.write_all(state)?;
    }
    let Crc { inner, hasher } = w;
    inner.write_all(&hasher.finalize().to_le_bytes())
}

/// The distances, best actions and row states, one goal row at a time.
fn write_payload<D: Distance>(t: &Table<D>, out: &mut dyn Write) -> std::io::Result<()> {
    let n = t.len();
    let mut row = Vec::with_capacity(n * D::BYTES.max(4));
    for goal in 0..n {
        row.clear();
        for source in 0..n {
            t.get(source, goal).write_le(&mut row);
        }
        out.write_all(&row)?;
    }
    for goal in 0..n {
        row.clear();
        row.extend((0..n).map(|source| t.best(source, goal).map_or(NO_ACTION, |a| a as u8)));
        out.write_all(&row)?;
    }
    row.clear();
    for &s in t.states() {
        row.extend_from_slice(&s.to_le_bytes());
    }
    out.write_all(&row)
}
