//! Encoding: a [`TableFile`] (and a checkpoint's learner-state section) to
//! the bytes of a table file.

use super::layout::distance_bytes;
use super::{
    CHANGED_CHECKPOINT_VERSION, CHANGED_FORMAT_VERSION, CHECKPOINT_VERSION, CRC_LEN, FORMAT_VERSION, MAGIC,
    PREFIX_LEN, SECTION_LEN_LEN, TableFile, TableMeta,
};
use crate::distance::{Distance, DistanceKind};
use crate::error::{Error, Result};
use std::fs::File;
use std::io::{BufWriter, Write};

use crate::table::Table;
use crate::with_table;

/// Serialises a table file to bytes (the layout in the [module docs](crate::persist)).
///
/// # Errors
/// [`Error::MetadataMismatch`] when the metadata does not describe the table (number
/// of states or actions, distance type).
pub fn encode(file: &TableFile) -> Result<Vec<u8>> {
    with_table!(&file.table, t => encoded_vec(&Encoder::new(&file.meta, t, None)?))
}

/// Serialises a checkpoint: the table file and, after it, the opaque
/// learner-state section `state` (format version 2).
///
/// # Errors
/// As [`encode`].
pub fn encode_with_state(file: &TableFile, state: &[u8]) -> Result<Vec<u8>> {
    with_table!(&file.table, t => encoded_vec(&Encoder::new(&file.meta, t, Some(state))?))
}

fn encoded_vec<D: Distance>(e: &Encoder<'_, D>) -> Result<Vec<u8>> {
    let mut out = Vec::with_capacity(e.len());
    e.write_to(&mut out).expect("writing to memory does not fail");
    Ok(out)
}

/// A table file checked and ready to be written, in pieces, to any writer:
/// so that saving a table streams it to disk instead of first holding a
/// second copy of it in memory. It borrows the table, so that a learner's
/// table is saved as it is, without a copy.
pub(super) struct Encoder<'a, D: Distance> {
    meta: &'a TableMeta,
    table: &'a Table<D>,
    state: Option<&'a [u8]>,
    version: u32,
    header: Vec<u8>,
}

impl<'a, D: Distance> Encoder<'a, D> {
    /// Checks that the metadata describes the table, and serialises the header.
    ///
    /// # Errors
    /// As [`encode`].
    pub(super) fn new(meta: &'a TableMeta, table: &'a Table<D>, state: Option<&'a [u8]>) -> Result<Self> {
        let version = match (state.is_some(), meta.world.changes.is_some()) {
            (true, false) => CHECKPOINT_VERSION,
            (false, false) => FORMAT_VERSION,
            (true, true) => CHANGED_CHECKPOINT_VERSION,
            (false, true) => CHANGED_FORMAT_VERSION,
        };
        let n = table.len();
        let action_count = table.action_count();
        let kind = DistanceKind::from_name(D::NAME).expect("every Distance type has a DistanceKind");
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
        if meta.distance != kind {
            return Err(Error::MetadataMismatch(format!(
                "says distance type {} but the table is {}",
                meta.distance.name(),
                kind.name()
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
            meta,
            table,
            state,
            version,
            header,
        })
    }

    /// The file's length in bytes.
    pub(super) fn len(&self) -> usize {
        let n = self.table.len();
        let bytes = distance_bytes(self.meta.distance);
        let extra = self.state.map_or(0, |s| SECTION_LEN_LEN + s.len());
        PREFIX_LEN + self.header.len() + n * n * (bytes + 1) + 4 * n + extra + CRC_LEN
    }

    /// Writes the file into `file`, which is empty, from its start. A large
    /// table is written by every core ([`crate::threads`]), each encoding
    /// and writing its own goal rows in place, with the checksums of the
    /// parts combined; the bytes are those of [`write_to`](Self::write_to).
    pub(super) fn write_into(&self, file: &File) -> std::io::Result<()> {
        #[cfg(unix)]
        {
            let threads = crate::threads::max_threads().min(self.table.len());
            if threads > 1 && self.payload_len() >= SPLIT_WRITE_BYTES {
                return self.write_split(file, threads);
            }
        }
        let mut w = BufWriter::with_capacity(1 << 20, file);
        self.write_to(&mut w)?;
        w.flush()
    }

    /// Bytes of the distances and best actions.
    fn payload_len(&self) -> usize {
        let n = self.table.len();
        n * n * (D::BYTES + 1)
    }

    /// The magic, the version and the header.
    fn head(&self) -> Vec<u8> {
        let mut head = Vec::with_capacity(PREFIX_LEN + self.header.len());
        head.extend_from_slice(MAGIC);
        head.extend_from_slice(&self.version.to_le_bytes());
        head.extend_from_slice(&(self.header.len() as u32).to_le_bytes());
        head.extend_from_slice(&self.header);
        head
    }

    /// The row states and a checkpoint's learner-state section.
    fn tail(&self) -> Vec<u8> {
        let mut tail = Vec::new();
        for &s in self.table.states() {
            tail.extend_from_slice(&s.to_le_bytes());
        }
        if let Some(state) = self.state {
            tail.extend_from_slice(&(state.len() as u64).to_le_bytes());
            tail.extend_from_slice(state);
        }
        tail
    }

    /// [`write_into`](Self::write_into) over `threads` threads.
    #[cfg(unix)]
    pub(super) fn write_split(&self, file: &File, threads: usize) -> std::io::Result<()> {
        use std::os::unix::fs::FileExt;
        let n = self.table.len();
        let head = self.head();
        let mut crc = crc32fast::Hasher::new();
        crc.update(&head);
        file.write_all_at(&head, 0)?;
        let dist_at = head.len() as u64;
        let best_at = dist_at + (n * n * D::BYTES) as u64;
        let tail_at = best_at + (n * n) as u64;
        let per = n.div_ceil(threads);
        let table = self.table;
        let parts: Vec<std::io::Result<(crc32fast::Hasher, crc32fast::Hasher)>> =
            std::thread::scope(|scope| {
                let handles: Vec<_> = (0..n.div_ceil(per))
                    .map(|k| {
                        let goals = k * per..((k + 1) * per).min(n);
                        scope.spawn(move || {
                            let mut out =
                                PlacedWriter::new(file, dist_at + (goals.start * n * D::BYTES) as u64);
                            for goal in goals.clone() {
                                D::write_le_all(table.goal_row(goal).0, &mut out.buf);
                                out.spill_if_full()?;
                            }
                            let dist_crc = out.finish()?;
                            let mut out = PlacedWriter::new(file, best_at + (goals.start * n) as u64);
                            for goal in goals {
                                out.buf.extend_from_slice(table.goal_row(goal).1);
                                out.spill_if_full()?;
                            }
                            Ok((dist_crc, out.finish()?))
                        })
                    })
                    .collect();
                handles
                    .into_iter()
                    .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
                    .collect()
            });
        let mut best_crcs = Vec::with_capacity(parts.len());
        for part in parts {
            let (dist_crc, best_crc) = part?;
            crc.combine(&dist_crc);
            best_crcs.push(best_crc);
        }
        for best_crc in &best_crcs {
            crc.combine(best_crc);
        }
        let mut tail = self.tail();
        crc.update(&tail);
        tail.extend_from_slice(&crc.finalize().to_le_bytes());
        file.write_all_at(&tail, tail_at)
    }

    /// Writes the file (the layout in the [module docs](crate::persist)).
    pub(super) fn write_to(&self, w: &mut dyn Write) -> std::io::Result<()> {
        let mut out = Checksummed {
            inner: w,
            crc: crc32fast::Hasher::new(),
        };
        out.write_all(&self.head())?;
        let t = self.table;
        let mut buf = Vec::with_capacity(t.len() * D::BYTES);
        for goal in 0..t.len() {
            buf.clear();
            encode_distances(t, goal, &mut buf);
            out.write_all(&buf)?;
        }
        for goal in 0..t.len() {
            // Stored as the table keeps them: an action, or NO_ACTION.
            out.write_all(t.goal_row(goal).1)?;
        }
        out.write_all(&self.tail())?;
        let crc = out.crc.finalize();
        out.inner.write_all(&crc.to_le_bytes())
    }
}

/// Payloads at least this large are written by every core.
const SPLIT_WRITE_BYTES: usize = 64 << 20;

/// Bytes encoded into a buffer and written, with their CRC-32, at the next
/// place in a file, a megabyte at a time.
#[cfg(unix)]
struct PlacedWriter<'f> {
    file: &'f File,
    at: u64,
    buf: Vec<u8>,
    crc: crc32fast::Hasher,
}

#[cfg(unix)]
impl<'f> PlacedWriter<'f> {
    const SPILL: usize = 1 << 20;

    fn new(file: &'f File, at: u64) -> Self {
        PlacedWriter {
            file,
            at,
            buf: Vec::with_capacity(2 * Self::SPILL),
            crc: crc32fast::Hasher::new(),
        }
    }

    fn spill_if_full(&mut self) -> std::io::Result<()> {
        if self.buf.len() >= Self::SPILL {
            self.spill()?;
        }
        Ok(())
    }

    fn spill(&mut self) -> std::io::Result<()> {
        use std::os::unix::fs::FileExt;
        self.crc.update(&self.buf);
        self.file.write_all_at(&self.buf, self.at)?;
        self.at += self.buf.len() as u64;
        self.buf.clear();
        Ok(())
    }

    /// Writes what is left; returns the CRC-32 of everything written.
    fn finish(mut self) -> std::io::Result<crc32fast::Hasher> {
        self.spill()?;
        Ok(self.crc)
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

/// Appends goal row `goal`'s distances, little-endian (the entries of a
/// file are goal row by goal row, each row's sources contiguous in the
/// table; then the best actions the same way; then the row states).
fn encode_distances<D: Distance>(t: &Table<D>, goal: usize, out: &mut Vec<u8>) {
    D::write_le_all(t.goal_row(goal).0, out);
}
