//! Encoding: a [`TableFile`] (and a checkpoint's learner-state section) to
//! the bytes of a table file.

use super::layout::distance_bytes;
use super::{
    CHANGED_CHECKPOINT_VERSION, CHANGED_FORMAT_VERSION, CHECKPOINT_VERSION, CRC_LEN, FORMAT_VERSION, MAGIC,
    PREFIX_LEN, SECTION_LEN_LEN, TableFile,
};
use crate::distance::Distance;
use crate::error::{Error, Result};
use std::io::Write;

use crate::table::Table;
use crate::with_table;

/// Serialises a table file to bytes (the layout in the [module docs](crate::persist)).
///
/// # Errors
/// [`Error::MetadataMismatch`] when the metadata does not describe the table (number
/// of states or actions, distance type).
pub fn encode(file: &TableFile) -> Result<Vec<u8>> {
    encoded_vec(&Encoder::new(file, None)?)
}

/// Serialises a checkpoint: the table file and, after it, the opaque
/// learner-state section `state` (format version 2).
///
/// # Errors
/// As [`encode`].
pub fn encode_with_state(file: &TableFile, state: &[u8]) -> Result<Vec<u8>> {
    encoded_vec(&Encoder::new(file, Some(state))?)
}

fn encoded_vec(e: &Encoder<'_>) -> Result<Vec<u8>> {
    let mut out = Vec::with_capacity(e.len());
    e.write_to(&mut out).expect("writing to memory does not fail");
    Ok(out)
}

/// A table file checked and ready to be written, in pieces, to any writer:
/// so that saving a table streams it to disk instead of first holding a
/// second copy of it in memory.
pub(super) struct Encoder<'a> {
    file: &'a TableFile,
    state: Option<&'a [u8]>,
    version: u32,
    header: Vec<u8>,
}

impl<'a> Encoder<'a> {
    /// Checks that the metadata describes the table, and serialises the header.
    ///
    /// # Errors
    /// As [`encode`].
    pub(super) fn new(file: &'a TableFile, state: Option<&'a [u8]>) -> Result<Self> {
        let version = match (state.is_some(), file.meta.world.changes.is_some()) {
            (true, false) => CHECKPOINT_VERSION,
            (false, false) => FORMAT_VERSION,
            (true, true) => CHANGED_CHECKPOINT_VERSION,
            (false, true) => CHANGED_FORMAT_VERSION,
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
        u32::try_from(header.len()).map_err(|_| Error::HeaderTooLarge {
            what: "table header",
            bytes: header.len(),
        })?;
        Ok(Encoder {
            file,
            state,
            version,
            header,
        })
    }

    /// The file's length in bytes.
    pub(super) fn len(&self) -> usize {
        let n = self.file.table.len();
        let bytes = distance_bytes(self.file.meta.distance);
        let extra = self.state.map_or(0, |s| SECTION_LEN_LEN + s.len());
        PREFIX_LEN + self.header.len() + n * n * (bytes + 1) + 4 * n + extra + CRC_LEN
    }

    /// Writes the file (the layout in the [module docs](crate::persist)).
    pub(super) fn write_to(&self, w: &mut dyn Write) -> std::io::Result<()> {
        let mut out = Checksummed {
            inner: w,
            crc: crc32fast::Hasher::new(),
        };
        out.write_all(MAGIC)?;
        out.write_all(&self.version.to_le_bytes())?;
        out.write_all(&(self.header.len() as u32).to_le_bytes())?;
        out.write_all(&self.header)?;
        with_table!(&self.file.table, t => write_payload(t, &mut out))?;
        if let Some(state) = self.state {
            out.write_all(&(state.len() as u64).to_le_bytes())?;
            out.write_all(state)?;
        }
        let crc = out.crc.finalize();
        out.inner.write_all(&crc.to_le_bytes())
    }
}

/// A writer that keeps the CRC-32 of what went through it.
struct Checksummed<'w> {
    inner: &'w mut dyn Write,
    crc: crc32fast::Hasher,
}

impl Write for Checksummed<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.crc.update(&buf[..n]);
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// The entries, goal row by goal row (each row's sources are contiguous in
/// the table), then the best actions the same way, then the row states.
fn write_payload<D: Distance>(t: &Table<D>, out: &mut dyn Write) -> std::io::Result<()> {
    let n = t.len();
    let mut buf = Vec::with_capacity(n * D::BYTES.max(4));
    for goal in 0..n {
        buf.clear();
        for &d in t.goal_row(goal).0 {
            d.write_le(&mut buf);
        }
        out.write_all(&buf)?;
    }
    for goal in 0..n {
        // Stored as the table keeps them: an action, or NO_ACTION.
        out.write_all(t.goal_row(goal).1)?;
    }
    buf.clear();
    for &s in t.states() {
        buf.extend_from_slice(&s.to_le_bytes());
    }
    out.write_all(&buf)
}
