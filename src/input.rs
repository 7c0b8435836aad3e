//! Reading the files a user names, with a bound: world files, scenario
//! files and table files.
//!
//! Every read is bounded. A regular file larger than its kind's limit is
//! refused from its size, before anything is read; a pipe is read up to the
//! limit and refused once it goes past it; anything else (a character or
//! block device such as `/dev/zero`, a socket, a directory) is refused
//! without being opened. Text must be UTF-8: the first invalid byte is
//! reported with its file, line and column.

use std::io::Read;
use std::path::Path;

use crate::error::{Error, Result};

/// The most bytes asad reads from a world file (graph text, `.map`, scene
/// `.toml`) or a Moving AI `.scen` file: 256 MiB. A world that needs a
/// longer file has more states than an all-pairs table of it could hold.
pub const MAX_TEXT_BYTES: u64 = 256 << 20;

/// The most bytes a table file's JSON header may take: 512 MiB (it holds
/// the world file's text, at most [`MAX_TEXT_BYTES`], and a label per state).
pub const MAX_HEADER_BYTES: u64 = 512 << 20;

/// Reads the text file at `path`, a `what` (`"world file"`), of at most
/// `limit` bytes, without the byte-order mark it may start with.
///
/// # Errors
/// As [`read_bounded`]; [`Error::Parse`] naming the file, line and column of
/// the first byte that is not UTF-8.
pub fn read_text(path: &Path, what: &'static str, limit: u64) -> Result<String> {
    let bytes = read_bounded(path, what, limit)?;
    let mut text = String::from_utf8(bytes)
        .map_err(|e| not_utf8(e.as_bytes(), e.utf8_error(), &path.display().to_string(), what))?;
    // Some editors start UTF-8 files with a byte-order mark; it is no
    // part of the text, and left in it would become part of the first
    // label or header word. Stripped after the UTF-8 check, so that columns
    // in its errors still count the file's bytes.
    if text.starts_with(BOM) {
        text.drain(..BOM.len_utf8());
    }
    Ok(text)
}

/// The byte-order mark, U+FEFF, as text.
const BOM: char = '\u{feff}';

/// The [`Error::Parse`] for text that is not UTF-8 from `error.valid_up_to()` on.
fn not_utf8(bytes: &[u8], error: std::str::Utf8Error, file: &str, what: &str) -> Error {
    let at = error.valid_up_to();
    let line_start = bytes[..at].iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let line = bytes[..at].iter().filter(|&&b| b == b'\n').count() + 1;
    Error::Parse {
        file: file.to_string(),
        line,
        message: format!(
            "byte 0x{:02x} at column {} is not UTF-8: a {what} must be UTF-8 text",
            bytes[at],
            at - line_start + 1
        ),
    }
}

/// Reads the file at `path`, a `what` (`"table file"`), of at most `limit`
/// bytes (see the [module docs](self)).
///
/// # Errors
/// [`Error::Io`] when the file cannot be read; [`Error::NotAFile`] for a
/// device, socket or directory; [`Error::FileTooLarge`] past `limit`;
/// [`Error::OutOfMemory`] when the system refuses the file's bytes.
pub fn read_bounded(path: &Path, what: &'static str, limit: u64) -> Result<Vec<u8>> {
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
    let too_large = |size| Error::FileTooLarge {
        path: path.to_path_buf(),
        what,
        size,
        limit,
    };
    let mut bytes = Vec::new();
    if meta.is_file() {
        if meta.len() > limit {
            return Err(too_large(Some(meta.len())));
        }
        bytes
            .try_reserve_exact(meta.len() as usize)
            .map_err(|_| Error::OutOfMemory {
                what: "reading a file",
                bytes: meta.len().into(),
            })?;
    } else if let Some(kind) = unreadable_kind(&meta.file_type()) {
        return Err(Error::NotAFile {
            path: path.to_path_buf(),
            kind,
            what,
        });
    }
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    file.take(limit.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|e| Error::io(path, e))?;
    if bytes.len() as u64 > limit {
        // A pipe, or a file that grew while it was read.
        return Err(too_large(None));
    }
    Ok(bytes)
}

/// What a file that is not regular is, unless it is a pipe (read with a
/// bound like a file).
fn unreadable_kind(t: &std::fs::FileType) -> Option<&'static str> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return None;
        }
        if t.is_char_device() {
            return Some("a character device");
        }
        if t.is_block_device() {
            return Some("a block device");
        }
        if t.is_socket() {
            return Some("a socket");
        }
    }
    Some(if t.is_dir() {
        "a directory"
    } else {
        "not a regular file"
    })
}

/// 1-based line of byte `offset` in `text` (for errors that name the
/// line of a parsed file, from a parser's byte span).
pub(crate) fn line_of(text: &str, offset: usize) -> usize {
    text.as_bytes()[..offset.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invalid_utf8_is_named_by_line_and_column() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("w.txt");
        std::fs::write(&path, b"A x B\nB x \xffA\n").unwrap();
        let e = read_text(&path, "world file", 100).unwrap_err();
        let want = format!(
            "{}:2: byte 0xff at column 5 is not UTF-8: a world file must be UTF-8 text",
            path.display()
        );
        assert_eq!(e.to_string(), want);
    }

    #[test]
    fn a_leading_byte_order_mark_is_not_part_of_the_text() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("w.txt");
        std::fs::write(&path, b"\xef\xbb\xbfA x B\n").unwrap();
        assert_eq!(read_text(&path, "world file", 100).unwrap(), "A x B\n");
        // Only the first: a mark further in is text, as any other character.
        std::fs::write(&path, b"\xef\xbb\xbf\xef\xbb\xbfA\n").unwrap();
        assert_eq!(read_text(&path, "world file", 100).unwrap(), "\u{feff}A\n");
        // Columns of bytes that are not UTF-8 still count the mark's bytes.
        std::fs::write(&path, b"\xef\xbb\xbfA \xff\n").unwrap();
        let e = read_text(&path, "world file", 100).unwrap_err();
        assert!(e.to_string().contains(":1: byte 0xff at column 6 "), "{e}");
    }

    #[test]
    fn reads_are_bounded() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("w.txt");
        std::fs::write(&path, b"0123456789").unwrap();
        assert_eq!(read_bounded(&path, "world file", 10).unwrap().len(), 10);
        let e = read_bounded(&path, "world file", 9).unwrap_err();
        assert!(
            e.to_string()
                .ends_with(": 10 bytes, more than the 9 bytes asad reads from a world file"),
            "{e}"
        );
        let e = read_bounded(dir.path(), "world file", 9).unwrap_err();
        assert!(
            matches!(
                e,
                Error::NotAFile {
                    kind: "a directory",
                    ..
                }
            ),
            "{e}"
        );
        #[cfg(target_os = "linux")]
        {
            let e = read_bounded(Path::new("/dev/zero"), "world file", 9).unwrap_err();
            assert_eq!(
                e.to_string(),
                "/dev/zero: is a character device, not a regular file; a world file must be a file (or a pipe)"
            );
        }
    }
}
