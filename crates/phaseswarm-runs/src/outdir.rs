//! One output-directory policy for every command that writes a directory (`run`, `reproduce`,
//! `sweep`, `study`):
//!
//! - a directory that does not exist, or is empty, is used;
//! - a directory holding the output of the *same* command with the *same* inputs is the
//!   command's own: `run` and `reproduce` replace it whole (their outputs are deterministic),
//!   `sweep` and `study` resume it;
//! - anything else — another command's output, the same command with other inputs, files
//!   phaseswarm did not write — is refused with a message naming what is there (exit 2);
//! - `--force` replaces the directory whole (it is removed first, so nothing stale survives).
//!
//! `run` and `reproduce` mark their directories with [`MARKER`] (the command and its inputs);
//! sweeps are recognised by their `sweep.resolved.toml`, tunes by their `tune.resolved.toml`.
//! Whether a directory can be used as it is — missing or empty, not a file — is decided in one
//! place, [`is_free`], for all of them (and for Python's `run`, `sweep` and `study`).
//!
//! Nothing here prints: [`claim`] says what it did ([`Claimed`]), and the caller tells the user.

use crate::error::{Context, Result, bad};
use std::fs;
use std::path::{Path, PathBuf};

/// The file marking a directory as the output of one command with given inputs.
pub const MARKER: &str = ".phaseswarm-output.json";

/// What [`claim`] found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Claimed {
    /// The directory was new or empty.
    Fresh,
    /// It held the same command's output with the same inputs, now removed.
    ReplacedOwn,
    /// It held something else, removed because of `--force`.
    Forced,
}

impl Claimed {
    /// The note to tell the user of what [`claim`] did for `command` in `dir`, if any.
    pub fn note(self, dir: &Path, command: &str) -> Option<String> {
        match self {
            Claimed::Fresh => None,
            Claimed::ReplacedOwn => Some(format!(
                "{command}: replacing the earlier output of the same {command} in {}",
                dir.display()
            )),
            Claimed::Forced => Some(forced_note(dir, command)),
        }
    }
}

/// The note after `--force` removed the earlier contents of `dir`.
pub fn forced_note(dir: &Path, command: &str) -> String {
    format!(
        "{command}: --force: removed the earlier contents of {}",
        dir.display()
    )
}

/// An output file given by `--out`: not a directory, and its directory exists (nothing is
/// created; the error names the flag and the path).
pub fn check_output_file(out: &Path) -> Result<()> {
    if out.is_dir() {
        return Err(bad(format!(
            "--out {}: is a directory; give a file name",
            out.display()
        )));
    }
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        if !dir.is_dir() {
            return Err(bad(format!(
                "--out {}: directory {} does not exist",
                out.display(),
                dir.display()
            )));
        }
    }
    Ok(())
}

/// Whether `dir` exists and holds anything (a file of that name counts as holding something).
fn is_nonempty(dir: &Path) -> Result<bool> {
    if !dir.exists() {
        return Ok(false);
    }
    if !dir.is_dir() {
        return Ok(true);
    }
    Ok(fs::read_dir(dir)
        .with_context(|| format!("cannot read directory {}", dir.display()))?
        .next()
        .is_some())
}

/// Whether `dir` can be taken as it is, new: `Ok(true)` when it does not exist or is an empty
/// directory, `Ok(false)` when it is a directory holding something (the caller decides whether
/// that is its own output), an error naming the path when a file of that name is in the way.
/// The one check of every output directory (`run`, `reproduce`, `sweep`, `study`, `tune`,
/// `merge`, Python's `run`, `sweep` and `study`).
pub fn is_free(dir: &Path) -> Result<bool> {
    if dir.exists() && !dir.is_dir() {
        return Err(bad(format!(
            "cannot create output directory {}: a file of that name exists",
            dir.display()
        )));
    }
    Ok(!is_nonempty(dir)?)
}

/// The command and inputs recorded in `dir`'s marker, if any.
fn read_marker(dir: &Path) -> Option<(String, String)> {
    let text = fs::read_to_string(dir.join(MARKER)).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    Some((
        v.get("command")?.as_str()?.to_string(),
        v.get("inputs")?.as_str()?.to_string(),
    ))
}

/// A few entries of `dir`, for messages.
fn some_entries(dir: &Path) -> String {
    let mut names: Vec<String> = fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n != MARKER)
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    let more = names.len().saturating_sub(4);
    names.truncate(4);
    let mut s = names
        .iter()
        .map(|n| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ");
    if more > 0 {
        s.push_str(&format!(" and {more} more"));
    }
    s
}

/// Refuse to remove a directory that holds the working directory or is the home directory.
fn check_removable(dir: &Path) -> Result<()> {
    let canon = dir
        .canonicalize()
        .with_context(|| format!("cannot resolve {}", dir.display()))?;
    let cwd = std::env::current_dir()
        .ok()
        .and_then(|c| c.canonicalize().ok());
    let home = std::env::var_os("HOME")
        .map(PathBuf::from)
        .and_then(|h| h.canonicalize().ok());
    if cwd.is_some_and(|c| c.starts_with(&canon)) || home.is_some_and(|h| h == canon) {
        return Err(bad(format!(
            "--force: refusing to remove {}: it holds the working directory (or is the home directory); give a subdirectory as --out",
            dir.display()
        )));
    }
    Ok(())
}

/// Remove `dir` whole (it exists).
pub fn remove_whole(dir: &Path) -> Result<()> {
    check_removable(dir)?;
    if dir.is_dir() {
        fs::remove_dir_all(dir)
    } else {
        fs::remove_file(dir)
    }
    .with_context(|| format!("cannot remove {}", dir.display()))
}

/// `--force` on a directory that is not empty: remove it whole. Returns whether it did (the
/// caller tells the user, [`forced_note`]).
pub fn force_clear(dir: &Path) -> Result<bool> {
    if !is_nonempty(dir)? {
        return Ok(false);
    }
    remove_whole(dir)?;
    Ok(true)
}

/// Take `dir` for the output of `command` with `inputs` (any text identifying the inputs, e.g.
/// the resolved scenario), following the module's policy; the directory exists, empty except
/// for its marker, on success.
pub fn claim(dir: &Path, command: &str, inputs: &str, force: bool) -> Result<Claimed> {
    let claimed = if force && force_clear(dir)? {
        Claimed::Forced
    } else if is_free(dir)? {
        Claimed::Fresh
    } else {
        match read_marker(dir) {
            Some((c, i)) if c == command && i == inputs => {
                remove_whole(dir)?;
                Claimed::ReplacedOwn
            }
            Some((c, _)) if c == command => {
                return Err(bad(format!(
                    "{} holds the output of another `phaseswarm {command}` (different inputs); choose another --out, or pass --force to replace the directory whole",
                    dir.display()
                )));
            }
            Some((c, _)) => {
                return Err(bad(format!(
                    "{} holds the output of `phaseswarm {c}`, not of `{command}`; choose another --out, or pass --force to replace the directory whole",
                    dir.display()
                )));
            }
            None => {
                return Err(bad(format!(
                    "{} already holds files phaseswarm {command} did not write ({}); choose another --out, or pass --force to replace the directory whole",
                    dir.display(),
                    some_entries(dir)
                )));
            }
        }
    };
    fs::create_dir_all(dir)
        .with_context(|| format!("cannot create output directory {}", dir.display()))?;
    let marker = serde_json::json!({ "command": command, "inputs": inputs });
    let text = serde_json::to_string_pretty(&marker).context("cannot encode the output marker")?;
    crate::atomic::write_atomic(&dir.join(MARKER), (text + "\n").as_bytes())?;
    Ok(claimed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn policy_fresh_own_other_forced() {
        let tmp = std::env::temp_dir().join(format!("phaseswarm-outdir-{}", std::process::id()));
        let _ = fs::remove_dir_all(&tmp);
        let d = tmp.join("o");
        assert_eq!(claim(&d, "run", "a", false).unwrap(), Claimed::Fresh);
        fs::write(d.join("x.csv"), "1").unwrap();
        // Same command and inputs: replaced whole (x.csv gone).
        assert_eq!(claim(&d, "run", "a", false).unwrap(), Claimed::ReplacedOwn);
        assert!(!d.join("x.csv").exists());
        // Other inputs, other command, foreign files: refused, untouched.
        fs::write(d.join("x.csv"), "1").unwrap();
        let e = claim(&d, "run", "b", false).unwrap_err().to_string();
        assert!(
            e.contains("different inputs") && e.contains("--force"),
            "{e}"
        );
        let e = claim(&d, "reproduce", "a", false).unwrap_err().to_string();
        assert!(e.contains("`phaseswarm run`"), "{e}");
        fs::remove_file(d.join(MARKER)).unwrap();
        let e = claim(&d, "run", "a", false).unwrap_err().to_string();
        assert!(e.contains("`x.csv`"), "{e}");
        assert!(d.join("x.csv").exists());
        // --force: replaced whole.
        assert_eq!(claim(&d, "run", "b", true).unwrap(), Claimed::Forced);
        assert!(!d.join("x.csv").exists());
        let _ = fs::remove_dir_all(&tmp);
    }
}
