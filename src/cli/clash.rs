//! Refuses, before any work, a command that would write over its own input
//! or write two of its outputs to one file.
//!
//! Every output is written atomically (a temporary file renamed over the
//! old one), which keeps a crash from damaging anything but does nothing
//! against `compress a.tbl -o a.tbl`: the table read would be replaced by
//! the compressed one, and `learn --checkpoint f -o f` would leave a table
//! where the checkpoint it just advertised should be. Files are compared by
//! where they lead (symbolic links followed, `./a` and `a` the same).

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};

/// The files a command reads and writes, each with the option or argument
/// that names it (for the error).
#[derive(Default)]
pub(super) struct Files<'a> {
    inputs: Vec<(&'a str, &'a Path)>,
    outputs: Vec<(&'a str, &'a Path)>,
    /// An output that may be an input (a run resumed from the checkpoint
    /// it goes on writing).
    continued: Option<(&'a str, &'a str)>,
}

impl<'a> Files<'a> {
    /// A file the command reads (nothing if `path` is `None`).
    pub(super) fn input(mut self, what: &'a str, path: Option<&'a Path>) -> Self {
        self.inputs.extend(path.map(|p| (what, p)));
        self
    }

    /// A world the command reads: the file of `spec` if it names one that
    /// exists (not a built-in world).
    pub(super) fn world(self, what: &'a str, spec: Option<&'a str>) -> Self {
        let file = spec.and_then(asad::world::spec_file).map(Path::new);
        self.input(what, file.filter(|f| f.is_file()))
    }

    /// A file the command writes (nothing if `path` is `None`).
    pub(super) fn output(mut self, what: &'a str, path: Option<&'a Path>) -> Self {
        self.outputs.extend(path.map(|p| (what, p)));
        self
    }

    /// Output `output` may be input `input`: the command goes on with the
    /// file it read.
    pub(super) fn continuing(mut self, input: &'a str, output: &'a str) -> Self {
        self.continued = Some((input, output));
        self
    }

    /// # Errors
    /// When an output is an input (unless [`continuing`](Self::continuing)
    /// allows that pair), or when two outputs are one file.
    pub(super) fn check(&self) -> Result<()> {
        let inputs: Vec<_> = self
            .inputs
            .iter()
            .filter_map(|&(what, p)| Some((what, p, std::fs::canonicalize(p).ok()?)))
            .collect();
        let mut written: Vec<(&str, &Path, PathBuf)> = Vec::new();
        for &(what, path) in &self.outputs {
            let Some(place) = place(path) else { continue };
            if let Some(&(read, _, _)) = inputs
                .iter()
                .find(|(read, _, p)| *p == place && self.continued != Some((read, what)))
            {
                bail!(
                    "{}: is the {read} this command reads, and {what} would replace it; give {what} another file",
                    path.display()
                );
            }
            if let Some(&(other, _, _)) = written.iter().find(|(_, _, p)| *p == place) {
                bail!(
                    "{}: both {other} and {what} would write it, and one would replace the other; give each its own file",
                    path.display()
                );
            }
            written.push((what, path, place));
        }
        Ok(())
    }
}

/// Where writing `path` puts the file: the file itself if it exists, else
/// the named entry in its (existing) directory. `None` if neither resolves;
/// writing there fails anyway, with its own error.
fn place(path: &Path) -> Option<PathBuf> {
    if let Ok(p) = std::fs::canonicalize(path) {
        return Some(p);
    }
    let name = path.file_name()?;
    Some(std::fs::canonicalize(directory_of(path)).ok()?.join(name))
}

/// The directory a file path names its file in (`.` for a bare name).
pub(super) fn directory_of(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_output_onto_an_input_or_another_output_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let table = dir.path().join("a.tbl");
        std::fs::write(&table, "table").unwrap();
        let same = dir.path().join(".").join("a.tbl");
        let other = dir.path().join("b.cpd");
        let err = Files::default()
            .input("table", Some(&table))
            .output("-o", Some(&same))
            .check()
            .unwrap_err();
        assert!(
            format!("{err:#}").contains("is the table this command reads, and -o would replace it"),
            "{err:#}"
        );
        // Two outputs that do not exist yet.
        let err = Files::default()
            .output("-o", Some(&other))
            .output("--compress", Some(&dir.path().join("b.cpd")))
            .check()
            .unwrap_err();
        assert!(
            format!("{err:#}").contains("both -o and --compress would write it"),
            "{err:#}"
        );
        // Different files, and the file a resumed run goes on with.
        Files::default()
            .input("table", Some(&table))
            .output("-o", Some(&other))
            .check()
            .unwrap();
        Files::default()
            .input("checkpoint", Some(&table))
            .output("--checkpoint", Some(&same))
            .continuing("checkpoint", "--checkpoint")
            .check()
            .unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn a_link_to_the_input_is_the_input() {
        let dir = tempfile::tempdir().unwrap();
        let world = dir.path().join("w.txt");
        std::fs::write(&world, "a x b\nb x a\n").unwrap();
        let link = dir.path().join("link.txt");
        std::os::unix::fs::symlink(&world, &link).unwrap();
        let spec = world.to_str().unwrap();
        let err = Files::default()
            .world("world file", Some(spec))
            .output("-o", Some(&link))
            .check()
            .unwrap_err();
        assert!(format!("{err:#}").contains("is the world file"), "{err:#}");
        // A built-in world is no file.
        Files::default()
            .world("world file", Some("paper-graph"))
            .output("-o", Some(&link))
            .check()
            .unwrap();
    }
}
