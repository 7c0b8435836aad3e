//! The bytes of a table file as the loaders see them: the file mapped into
//! memory when it is a regular file, read with a bound otherwise.
//!
//! Loading a table from a mapped file lets its pages be let go as they are
//! decoded ([`FileBytes::release`]), so that loading a table of N states
//! needs the table's memory and not, on top of it, a second copy of the
//! file's bytes.

use std::fs::File;
use std::path::Path;

use crate::error::{Error, Result};

/// A table file's bytes, mapped or read.
pub(crate) enum FileBytes {
    Mapped(memmap2::Mmap),
    Read(Vec<u8>),
}

/// Files shorter than a page are read: mapping them gains nothing.
const MAP_AT_LEAST: u64 = 4096;

impl FileBytes {
    /// Maps the regular file at `path` if it is no longer than `bound`
    /// bytes, or reads it (a pipe, a short file) with the same bound.
    ///
    /// # Errors
    /// As [`crate::input::read_bounded`].
    pub(crate) fn open(path: &Path, what: &'static str, bound: u64) -> Result<Self> {
        let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
        if !meta.is_file() || meta.len() < MAP_AT_LEAST {
            return crate::input::read_bounded(path, what, bound).map(FileBytes::Read);
        }
        if meta.len() > bound {
            return Err(Error::FileTooLarge {
                path: path.to_path_buf(),
                what,
                size: Some(meta.len()),
                limit: bound,
            });
        }
        let file = File::open(path).map_err(|e| Error::io(path, e))?;
        // SAFETY: the map is read-only, and asad never modifies a table file
        // in place (it renames new files over old ones). Another program
        // writing the file while it is loaded could change what is read;
        // the checksum is checked first, the entries as they are decoded.
        let map = unsafe { memmap2::Mmap::map(&file) }.map_err(|e| Error::io(path, e))?;
        Ok(FileBytes::Mapped(map))
    }

    /// Lets the system drop the pages of `part` (a slice of these bytes)
    /// from this process's memory: they stay in the file and come back,
    /// from the page cache, if read again. Nothing happens for read bytes.
    pub(crate) fn release(&self, part: &[u8]) {
        const PAGE: usize = 4096;
        let FileBytes::Mapped(map) = self else {
            return;
        };
        let base = map.as_ptr() as usize;
        let start = part.as_ptr() as usize;
        if part.is_empty() || start < base || start + part.len() > base + map.len() {
            return;
        }
        // Whole pages only: a page shared with bytes still to be read stays.
        let (first, end) = (
            (start - base).div_ceil(PAGE) * PAGE,
            (start - base + part.len()) / PAGE * PAGE,
        );
        if first < end {
            // SAFETY: the range lies within this read-only private file map,
            // so DONTNEED only drops pages that are re-read from the file if
            // touched again; the file is not modified in place (see `open`).
            let _ =
                unsafe { map.unchecked_advise_range(memmap2::UncheckedAdvice::DontNeed, first, end - first) };
        }
    }
}

impl From<Vec<u8>> for FileBytes {
    fn from(bytes: Vec<u8>) -> Self {
        FileBytes::Read(bytes)
    }
}

impl std::ops::Deref for FileBytes {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        match self {
            FileBytes::Mapped(m) => m,
            FileBytes::Read(v) => v,
        }
    }
}
