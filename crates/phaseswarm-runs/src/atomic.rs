//! The one way this workspace's tools write a file: under a hidden temporary sibling
//! (`.NAME.partial`), renamed into place when complete, so a file under its final name is never
//! half written, and no temporary is left behind when writing fails or is abandoned.

use crate::error::{Context, Result};
use std::fs::{self, File};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// The temporary name under which `dest` is written: `.NAME.partial` in the same directory.
pub fn partial_path(dest: &Path) -> Result<PathBuf> {
    let name = dest
        .file_name()
        .context("output path has no file name")?
        .to_string_lossy();
    Ok(dest.with_file_name(format!(".{name}.partial")))
}

/// A file being written: a temporary sibling, renamed into place by [`AtomicFile::commit`] and
/// removed if dropped uncommitted.
pub struct AtomicFile {
    tmp: PathBuf,
    dest: PathBuf,
    writer: Option<BufWriter<File>>,
}

impl AtomicFile {
    /// Start writing `dest`.
    pub fn create(dest: &Path) -> Result<AtomicFile> {
        let tmp = partial_path(dest)?;
        let file =
            File::create(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
        Ok(AtomicFile {
            tmp,
            dest: dest.to_path_buf(),
            writer: Some(BufWriter::new(file)),
        })
    }

    /// The writer.
    pub fn writer(&mut self) -> &mut BufWriter<File> {
        self.writer.as_mut().expect("not committed")
    }

    /// Flush and rename into place.
    pub fn commit(mut self) -> Result<()> {
        let w = self.writer.take().expect("not committed");
        let result = w
            .into_inner()
            .map_err(|e| e.into_error())
            .with_context(|| format!("cannot write {}", self.tmp.display()))
            .and_then(|file| {
                file.sync_all().ok();
                fs::rename(&self.tmp, &self.dest).with_context(|| {
                    format!(
                        "cannot rename {} to {}",
                        self.tmp.display(),
                        self.dest.display()
                    )
                })
            });
        if result.is_err() {
            // Never leave the temporary behind.
            let _ = fs::remove_file(&self.tmp);
        }
        result
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.writer.is_some() {
            self.writer = None;
            let _ = fs::remove_file(&self.tmp);
        }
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
