//! What the integration tests of the real `phaseswarm` binary share: phaseswarm-testkit's
//! [`Bin`] on this crate's binary, and the testkit's fixtures (each test file uses some of it).
#![allow(dead_code, unused_imports)]

use phaseswarm_testkit::bin::Bin;
pub use phaseswarm_testkit::bin::text;
pub use phaseswarm_testkit::{fixture, s};
use std::path::Path;
use std::process::Output;

/// The binary under test.
pub const PHASESWARM: Bin = Bin(env!("CARGO_BIN_EXE_phaseswarm"));

/// Run the binary with `args` in the working directory `cwd` (no standard input).
pub fn phaseswarm(cwd: &Path, args: &[&str]) -> Output {
    PHASESWARM.run(cwd, args)
}

/// Run the binary and require exit code 0.
pub fn ok(cwd: &Path, args: &[&str]) -> Output {
    PHASESWARM.ok(cwd, args)
}

/// Run the binary and require exit code 2, no panic, and a standard error naming each of
/// `needles`; returns the standard error.
pub fn bad(cwd: &Path, args: &[&str], needles: &[&str]) -> String {
    PHASESWARM.bad(cwd, args, needles)
}
