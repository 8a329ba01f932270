//! phaseswarm-testkit: what the tests of the phaseswarm crates share, used as a
//! `[dev-dependency]` only (never published):
//!
//! - [`fixture`]: the shared scene and sweep files of `fixtures/` (the 5-robot small-gap scene
//!   of `small-gap.toml`, 25 s, milliseconds per run, and the sweeps over it);
//! - [`files`]: the files of a directory, nothing left behind, no partial file left;
//! - [`run_dir`]: a run directory read back (`summary.json`, two runs compared);
//! - [`csv`]: CSV files read back, plain or with the sweep's quoted cells;
//! - [`run`]: `phaseswarm run ARGS` through the library, the arguments parsed as the command
//!   line parses them;
//! - [`bin`]: a binary run in a directory, its exit code and messages checked;
//! - [`err_naming`]: an error that names what it must.

pub mod bin;
pub mod csv;
pub mod files;
pub mod run;
pub mod run_dir;

pub use files::{assert_no_output, assert_no_partial_files, read, read_bytes, walk};

use std::path::{Path, PathBuf};

/// `fixtures/NAME` of this crate: the shared test scenes and sweeps (a sweep's
/// `scenario = "small-gap.toml"` is read beside it).
pub fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures")
        .join(name)
}

/// The small scene, `fixtures/small-gap.toml`: 5 robots, a wall with a gap, 25 s.
pub fn small_gap() -> PathBuf {
    fixture("small-gap.toml")
}

/// A path as the `&str` an argument list takes.
pub fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// The error of `r`, its sources included, naming each of `needles`; returns the message.
pub fn err_naming<T, E: std::error::Error>(r: Result<T, E>, needles: &[&str]) -> String {
    let e = match r {
        Ok(_) => panic!("expected an error with {needles:?}"),
        Err(e) => {
            let mut s = e.to_string();
            let mut src = e.source();
            while let Some(c) = src {
                s.push_str(&format!(": {c}"));
                src = c.source();
            }
            s
        }
    };
    for n in needles {
        assert!(e.contains(n), "the error lacks {n:?}: {e}");
    }
    e
}
