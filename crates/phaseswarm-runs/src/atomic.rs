//! The one way this workspace's tools write a file: under a hidden temporary sibling
//! (`.NAME.partial`), renamed into place when complete, so a file under its final name is never
//! half written, and no temporary is left behind when writing fails or is abandoned.
//!
//! [`Partial`] is the temporary name itself (for a file another program writes, e.g. ffmpeg's
//! MP4); [`AtomicFile`] writes through it; [`write_atomic`] writes bytes in one call.

use crate::error::{Context, Result};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// A temporary sibling `.NAME.partial` of a destination: renamed into place by
/// [`Partial::commit`], removed if dropped uncommitted.
#[derive(Debug)]
pub struct Partial {
    tmp: PathBuf,
    dest: PathBuf,
    committed: bool,
}

impl Partial {
    /// The temporary name of `dest` (nothing is created).
    pub fn new(dest: &Path) -> Result<Partial> {
        let name = dest
            .file_name()
            .context("output path has no file name")?
            .to_string_lossy();
        Ok(Partial {
            tmp: dest.with_file_name(format!(".{name}.partial")),
            dest: dest.to_path_buf(),
            committed: false,
        })
    }

    /// The temporary path, to write to.
    pub fn path(&self) -> &Path {
        &self.tmp
    }

    /// Rename the (complete) temporary into place; on failure it is removed.
    pub fn commit(mut self) -> Result<()> {
        self.committed = true;
        let result = std::fs::rename(&self.tmp, &self.dest).with_context(|| {
            format!(
                "cannot rename {} to {}",
                self.tmp.display(),
                self.dest.display()
            )
        });
        if result.is_err() {
            // Never leave the temporary behind.
            let _ = std::fs::remove_file(&self.tmp);
        }
        result
    }
}

impl Drop for Partial {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// A file being written: a [`Partial`], renamed into place by [`AtomicFile::commit`] and
/// removed if dropped uncommitted.
pub struct AtomicFile {
    partial: Partial,
    writer: BufWriter<File>,
}

impl AtomicFile {
    /// Start writing `dest`.
    pub fn create(dest: &Path) -> Result<AtomicFile> {
        let partial = Partial::new(dest)?;
        let file = File::create(partial.path())
            .with_context(|| format!("cannot create {}", partial.path().display()))?;
        Ok(AtomicFile {
            partial,
            writer: BufWriter::new(file),
        })
    }

    /// The writer.
    pub fn writer(&mut self) -> &mut BufWriter<File> {
        &mut self.writer
    }

    /// Flush and rename into place.
    pub fn commit(self) -> Result<()> {
        let AtomicFile { partial, writer } = self;
        let file = writer
            .into_inner()
            .map_err(|e| e.into_error())
            .with_context(|| format!("cannot write {}", partial.path().display()))?;
        file.sync_all().ok();
        drop(file);
        partial.commit()
    }
}

/// Write `contents` to `dest` atomically.
pub fn write_atomic(dest: &Path, contents: &[u8]) -> Result<()> {
    let mut f = AtomicFile::create(dest)?;
    f.writer()
        .write_all(contents)
        .with_context(|| format!("cannot write {}", dest.display()))?;
    f.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn files_appear_whole_or_not_at_all() {
        let tmp = tempfile::tempdir().unwrap();
        let dest = tmp.path().join("a.txt");
        write_atomic(&dest, b"one").unwrap();
        assert_eq!(std::fs::read(&dest).unwrap(), b"one");
        // Abandoned: the destination keeps its old content, no temporary is left.
        let mut f = AtomicFile::create(&dest).unwrap();
        f.writer().write_all(b"two").unwrap();
        drop(f);
        assert_eq!(std::fs::read(&dest).unwrap(), b"one");
        let names: Vec<_> = std::fs::read_dir(tmp.path()).unwrap().collect();
        assert_eq!(names.len(), 1);
        // A path another program writes.
        let p = Partial::new(&dest).unwrap();
        std::fs::write(p.path(), b"three").unwrap();
        p.commit().unwrap();
        assert_eq!(std::fs::read(&dest).unwrap(), b"three");
        assert!(Partial::new(Path::new("/")).is_err());
    }
}
