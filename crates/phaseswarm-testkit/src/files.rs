//! The files of a directory: listed, read, and checked for what must not be there.

use std::fs;
use std::path::{Path, PathBuf};

/// The text of `path`.
pub fn read(path: &Path) -> String {
    fs::read_to_string(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
}

/// The bytes of `path`.
pub fn read_bytes(path: &Path) -> Vec<u8> {
    fs::read(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
}

/// Every file under `dir`, recursively, sorted.
pub fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in fs::read_dir(&d).unwrap_or_else(|e| panic!("cannot list {}: {e}", d.display())) {
            let p = e.expect("directory entry").path();
            if p.is_dir() {
                stack.push(p);
            } else {
                files.push(p);
            }
        }
    }
    files.sort();
    files
}

/// Every file under `dir`, recursively, as paths relative to `dir`, sorted.
pub fn walk_relative(dir: &Path) -> Vec<PathBuf> {
    walk(dir)
        .into_iter()
        .map(|p| p.strip_prefix(dir).expect("below dir").to_path_buf())
        .collect()
}

/// The names in `dir` (not recursive), sorted.
pub fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display()))
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// `dir` is absent, or an empty directory.
pub fn assert_no_output(dir: &Path) {
    if dir.exists() {
        let left: Vec<PathBuf> = walk(dir);
        assert!(
            left.is_empty(),
            "{} was left behind with {left:?}",
            dir.display()
        );
        assert!(dir.is_dir(), "{} was left behind as a file", dir.display());
    }
}

/// No temporary file is left in `dir`: every file is written under a hidden temporary name
/// (run files, reports and MP4s as `.NAME.partial`, figures and GIFs by the viz crate as
/// `.NAME.tmp-…`) and renamed into place, so any hidden file but the output marker is one left
/// behind. Returns the figures (PNG, SVG) and GIFs seen, so a caller can check they were there.
pub fn assert_no_partial_files(dir: &Path) -> usize {
    let files = walk(dir);
    let partial: Vec<&PathBuf> = files
        .iter()
        .filter(|p| {
            p.file_name().is_some_and(|n| {
                let n = n.to_string_lossy();
                (n.starts_with('.') && n != phaseswarm_runs::outdir::MARKER)
                    || n.contains(".partial")
                    || n.contains(".tmp-")
            })
        })
        .collect();
    assert!(partial.is_empty(), "temporary files left: {partial:?}");
    files
        .iter()
        .filter(|p| {
            p.extension()
                .is_some_and(|e| e == "png" || e == "svg" || e == "gif")
        })
        .count()
}
