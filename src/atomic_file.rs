//! Atomic file writing: the one way asad writes a file (tables, checkpoints,
//! curves, pictures, exports).
//!
//! [`write()`] (and [`write_with`], which streams) puts the bytes in a
//! temporary file in the target's directory, flushes it to disk and renames
//! it over the target, so a crash at any point leaves either the previous
//! file or the complete new one, and a reader (or a memory map,
//! [`crate::persist::mapped`]) of the old file is never disturbed.
//!
//! # What is at the path
//!
//! - **Nothing**: a new regular file, with the usual permissions of a new
//!   file (`0666` less the umask).
//! - **A regular file**: replaced, keeping its permission bits (and, where
//!   the process may, its owner and group).
//! - **A symbolic link**: written *through*: the link is resolved (every
//!   hop), the temporary file goes in the final target's directory and is
//!   renamed over the target; the link stays a link. A dangling link creates
//!   its target.
//! - **A directory, device, FIFO or socket**: refused with
//!   [`Error::NotARegularFile`]; it is never replaced or written to.
//!
//! # Temporary files
//!
//! Temporary files are named `.asad-<pid>-<random>.tmp`, `<pid>` being the
//! writing process. A process killed mid-write leaves its temporary file
//! behind; [`remove_stale_temporaries`] removes those whose process is gone.
//! Errors always name the path the caller asked for, never a temporary file.

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// The start of every temporary file's name.
pub const TEMP_PREFIX: &str = ".asad-";
/// The end of every temporary file's name.
pub const TEMP_SUFFIX: &str = ".tmp";

/// Symbolic links followed at most, as the kernel does (`ELOOP` beyond).
const MAX_LINKS: usize = 40;

/// Writes `bytes` to `path` atomically: to a temporary file in the target's
/// directory, flushed to disk, then renamed over the target (see the
/// [module docs](self) for links, permissions and what is refused). A crash
/// at any point leaves either the previous file or the complete new one.
/// Used for every file asad writes (tables, curves, pictures).
///
/// # Errors
/// [`Error::Io`] naming `path`; [`Error::NotARegularFile`] if `path` is a
/// directory, device, FIFO or socket.
pub fn write(path: &Path, bytes: &[u8]) -> Result<()> {
    write_with(path, |w| w.write_all(bytes)).map(|_| ())
}

/// [`write()`], with the contents streamed by `fill` through a buffer
/// instead of held in memory; returns the bytes written.
///
/// # Errors
/// As [`write()`]; an error of `fill` as [`Error::Io`] naming `path`.
pub fn write_with(path: &Path, fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>) -> Result<u64> {
    write_to_file(path, |file| {
        let mut w = BufWriter::with_capacity(1 << 20, file);
        fill(&mut w)?;
        w.flush()
    })
}

/// [`write()`], with the contents written by `fill` into the temporary file
/// itself, for writers that put parts of a file in place from several
/// threads (positional writes); returns the file's length.
///
/// # Errors
/// As [`write_with`].
pub fn write_to_file(path: &Path, fill: impl FnOnce(&File) -> std::io::Result<()>) -> Result<u64> {
    let target = resolve(path)?;
    let io = |e| Error::io(path, e);
    let mut tmp = Temp::create(&target.path).map_err(io)?;
    fill(&tmp.file).map_err(io)?;
    if let Some(old) = &target.existing {
        keep_metadata(&tmp.file, old);
    }
    tmp.file.sync_all().map_err(io)?;
    let len = tmp.file.metadata().map_err(io)?.len();
    std::fs::rename(&tmp.path, &target.path).map_err(io)?;
    tmp.persisted = true;
    // Make the rename itself durable; best effort, as not every platform or
    // file system lets a directory be synced.
    if let Ok(d) = File::open(dir_of(&target.path)) {
        let _ = d.sync_all();
    }
    Ok(len)
}

/// Checks, before any long work, that `path` could be written: what is
/// there may be replaced (see the [module docs](self)), and a temporary
/// file can be created in the target's directory (it is removed at once).
///
/// # Errors
/// As [`write()`].
pub fn check_writable(path: &Path) -> Result<()> {
    let target = resolve(path)?;
    Temp::create(&target.path).map_err(|e| Error::io(path, e))?;
    Ok(())
}

/// Removes, from directory `dir`, the temporary files that asad processes
/// left behind when they were killed mid-write: only files named
/// `.asad-<pid>-<random>.tmp` whose process `<pid>` no longer exists (and
/// never this process's). Returns the files removed.
///
/// # Errors
/// [`Error::Io`] if `dir` cannot be listed; a file that cannot be removed
/// is skipped.
pub fn remove_stale_temporaries(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut removed = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
        let Ok(entry) = entry else { continue };
        let name = entry.file_name();
        let Some(pid) = name.to_str().and_then(temp_owner) else {
            continue;
        };
        let is_file = entry.file_type().is_ok_and(|t| t.is_file());
        if is_file && pid != std::process::id() && !process_alive(pid) {
            let path = entry.path();
            if std::fs::remove_file(&path).is_ok() {
                removed.push(path);
            }
        }
    }
    Ok(removed)
}

/// The pid in a temporary file's name `.asad-<pid>-<random>.tmp`.
fn temp_owner(name: &str) -> Option<u32> {
    let middle = name.strip_prefix(TEMP_PREFIX)?.strip_suffix(TEMP_SUFFIX)?;
    let (pid, random) = middle.split_once('-')?;
    if random.is_empty() || !pid.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    pid.parse().ok().filter(|&p| p > 0)
}

/// Whether a process `pid` exists (one we may not signal exists too).
#[cfg(unix)]
fn process_alive(pid: u32) -> bool {
    let Ok(pid) = libc::pid_t::try_from(pid) else {
        return true;
    };
    // SAFETY: kill(2) with signal 0 sends nothing; it only checks the pid.
    let r = unsafe { libc::kill(pid, 0) };
    r == 0 || std::io::Error::last_os_error().raw_os_error() != Some(libc::ESRCH)
}

/// Without a way to ask, every owner is taken to be alive.
#[cfg(not(unix))]
fn process_alive(_pid: u32) -> bool {
    true
}

/// What a write goes to: the final path after symbolic links, and the
/// metadata of the regular file there, if any.
struct Target {
    path: PathBuf,
    existing: Option<std::fs::Metadata>,
}

/// Follows symbolic links from `path` and checks what is at the end.
fn resolve(path: &Path) -> Result<Target> {
    let mut at = path.to_path_buf();
    for _ in 0..=MAX_LINKS {
        let meta = match std::fs::symlink_metadata(&at) {
            Ok(m) => m,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Ok(Target {
                    path: at,
                    existing: None,
                });
            }
            Err(e) => return Err(Error::io(path, e)),
        };
        let kind = meta.file_type();
        if kind.is_symlink() {
            let link = std::fs::read_link(&at).map_err(|e| Error::io(path, e))?;
            at = dir_of(&at).join(link);
            continue;
        }
        if kind.is_file() {
            return Ok(Target {
                path: at,
                existing: Some(meta),
            });
        }
        return Err(Error::NotARegularFile {
            path: path.to_path_buf(),
            what: what_is(&kind),
        });
    }
    Err(Error::io(
        path,
        std::io::Error::other(format!("more than {MAX_LINKS} levels of symbolic links")),
    ))
}

/// What a file that is not a regular file is, in words.
fn what_is(kind: &std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if kind.is_char_device() {
            return "a character device";
        }
        if kind.is_block_device() {
            return "a block device";
        }
        if kind.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if kind.is_socket() {
            return "a socket";
        }
    }
    if kind.is_dir() {
        "a directory"
    } else {
        "not a regular file"
    }
}

/// The directory `path` is in (`.` for a bare name).
fn dir_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// Gives the new file the permission bits (and, best effort, the owner) of
/// the file it replaces.
fn keep_metadata(file: &File, old: &std::fs::Metadata) {
    let _ = file.set_permissions(old.permissions());
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let Ok(new) = file.metadata()
            && (new.uid() != old.uid() || new.gid() != old.gid())
        {
            let _ = std::os::unix::fs::fchown(file, Some(old.uid()), Some(old.gid()));
        }
    }
}

/// A temporary file beside `target`, removed when dropped unless renamed.
struct Temp {
    path: PathBuf,
    file: File,
    persisted: bool,
}

impl Temp {
    /// Creates `.asad-<pid>-<random>.tmp` in `target`'s directory, with the
    /// permissions of a new file (0666 less the umask).
    fn create(target: &Path) -> std::io::Result<Temp> {
        let dir = dir_of(target);
        let mut last = None;
        for attempt in 0..64u32 {
            let path = dir.join(format!(
                "{TEMP_PREFIX}{}-{}{TEMP_SUFFIX}",
                std::process::id(),
                random_name(attempt)
            ));
            let mut options = OpenOptions::new();
            options.write(true).create_new(true);
            #[cfg(unix)]
            {
                use std::os::unix::fs::OpenOptionsExt;
                options.mode(0o666);
            }
            match options.open(&path) {
                Ok(file) => {
                    return Ok(Temp {
                        path,
                        file,
                        persisted: false,
                    });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => last = Some(e),
                Err(e) => return Err(e),
            }
        }
        Err(last.unwrap_or_else(|| std::io::Error::other("no free temporary file name")))
    }
}

impl Drop for Temp {
    fn drop(&mut self) {
        if !self.persisted {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// Eight random lower-case letters and digits (from the standard library's
/// randomly keyed hasher, the time and `salt`).
fn random_name(salt: u32) -> String {
    use std::hash::{BuildHasher, Hasher};
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u32(salt);
    if let Ok(t) = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH) {
        h.write_u128(t.as_nanos());
    }
    let mut x = h.finish();
    (0..8)
        .map(|_| {
            let c = b"abcdefghijklmnopqrstuvwxyz0123456789"[(x % 36) as usize];
            x /= 36;
            c as char
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temporary_names_carry_their_owner() {
        assert_eq!(temp_owner(".asad-1234-ab12cd34.tmp"), Some(1234));
        assert_eq!(temp_owner(".asad-r69kzm.tmp"), None);
        assert_eq!(temp_owner(".asad--x.tmp"), None);
        assert_eq!(temp_owner(".asad-12-.tmp"), None);
        assert_eq!(temp_owner("asad-12-x.tmp"), None);
        assert_eq!(temp_owner(".asad-0-x.tmp"), None);
    }

    #[test]
    fn errors_name_the_path_asked_for() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("missing").join("t.tbl");
        let e = write(&path, b"x").unwrap_err().to_string();
        assert!(e.starts_with(&path.display().to_string()), "{e}");
        assert!(!e.contains(TEMP_PREFIX), "{e}");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
        // A directory in the way: its error once, not twice.
        std::fs::create_dir(dir.path().join("d")).unwrap();
        let e = write(&dir.path().join("d"), b"x").unwrap_err();
        assert!(std::error::Error::source(&e).is_none());
        let e = Error::io(&path, std::io::Error::from(std::io::ErrorKind::IsADirectory));
        assert!(
            std::error::Error::source(&e).is_none(),
            "the OS error is in the message only"
        );
    }

    #[cfg(unix)]
    #[test]
    fn only_dead_owners_temporaries_are_removed() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let mine = d.join(format!(".asad-{}-live.tmp", std::process::id()));
        // pid_max is at most 2^22 on Linux: this pid cannot be alive.
        let dead = d.join(".asad-99999999-dead.tmp");
        let other = d.join(".asad-oldstyle.tmp");
        let user = d.join("99999999-x.tmp");
        for p in [&mine, &dead, &other, &user] {
            std::fs::write(p, b"x").unwrap();
        }
        assert_eq!(remove_stale_temporaries(d).unwrap(), vec![dead.clone()]);
        assert!(mine.exists() && other.exists() && user.exists() && !dead.exists());
    }
}
