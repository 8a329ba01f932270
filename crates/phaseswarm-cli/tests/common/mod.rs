//! Helpers shared by the integration tests that run the real `phaseswarm` binary.

use std::path::Path;
use std::process::{Command, Output, Stdio};

/// Run the binary with `args` in the working directory `cwd` (no standard input).
pub fn phaseswarm(cwd: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_phaseswarm"))
        .args(args)
        .current_dir(cwd)
        .stdin(Stdio::null())
        .output()
        .expect("the phaseswarm binary runs")
}

/// Bytes as (lossy) UTF-8 text.
pub fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// The command, its exit code and its output, for assertion messages.
pub fn describe(args: &[&str], out: &Output) -> String {
    format!(
        "phaseswarm {}\nstatus: {:?}\nstdout:\n{}\nstderr:\n{}",
        args.join(" "),
        out.status.code(),
        text(&out.stdout),
        text(&out.stderr)
    )
}
