//! Atomic file writing: the one way asad writes a file (tables, checkpoints,
//! curves, pictures, exports).
//!
//! [`write()`] puts the bytes in a temporary file in the target's directory,
//! flushes it to disk and renames it over the target, so a crash at any
//! point leaves either the previous file or the complete new one, and a
//! reader (or a memory map, [`crate::persist::mapped`]) of the old file is
//! never disturbed.

use std::fs::File;
use std::io::Write;
use std::path::Path;

use crate::error::{Error, Result};

/// Writes `bytes` to `path` atomically: to a temporary file in the same
/// directory, flushed to disk, then renamed over `path`. A crash at any point
/// leaves either the previous file or the complete new one. Used for every
/// file asad writes (tables, curves, pictures).
///
/// # Errors
/// [`Error::Io`] naming the path.
pub fn write(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let mut builder = tempfile::Builder::new();
    builder.prefix(".asad-").suffix(".tmp");
    #[cfg(unix)]
    {
        // NamedTempFile defaults to 0600; a saved file should get the usual
        // permissions of a new file (0666 less the umask), like any output.
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let mut tmp = builder.tempfile_in(dir).map_err(|e| Error::io(dir, e))?;
    tmp.write_all(bytes).map_err(|e| Error::io(tmp.path(), e))?;
    tmp.as_file().sync_all().map_err(|e| Error::io(tmp.path(), e))?;
    tmp.persist(path).map_err(|e| Error::io(path, e.error))?;
    // Make the rename itself durable; best effort, as not every platform or
    // file system lets a directory be synced.
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}
