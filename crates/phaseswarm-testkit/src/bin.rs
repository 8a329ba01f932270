//! A binary run in a working directory, as a user runs it: its exit code, standard output and
//! standard error. The binary is named by its path (`env!("CARGO_BIN_EXE_phaseswarm")` in the
//! tests of the crate that builds it).

use std::path::Path;
use std::process::{Command, Output, Stdio};

/// A binary to run.
#[derive(Debug, Clone, Copy)]
pub struct Bin(pub &'static str);

/// Bytes as (lossy) UTF-8 text.
pub fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

impl Bin {
    /// A command of the binary with `args` (nothing else set).
    pub fn command(self, args: &[&str]) -> Command {
        let mut c = Command::new(self.0);
        c.args(args);
        c
    }

    /// Run with `args` in the working directory `cwd` (no standard input).
    pub fn run(self, cwd: &Path, args: &[&str]) -> Output {
        self.command(args)
            .current_dir(cwd)
            .stdin(Stdio::null())
            .output()
            .expect("the binary runs")
    }

    /// The command, its exit code and its output, for assertion messages.
    pub fn describe(self, args: &[&str], out: &Output) -> String {
        let name = Path::new(self.0)
            .file_name()
            .map_or(self.0.into(), |n| n.to_string_lossy());
        format!(
            "{name} {}\nstatus: {:?}\nstdout:\n{}\nstderr:\n{}",
            args.join(" "),
            out.status.code(),
            text(&out.stdout),
            text(&out.stderr)
        )
    }

    /// Run and require exit code 0.
    pub fn ok(self, cwd: &Path, args: &[&str]) -> Output {
        let out = self.run(cwd, args);
        assert_eq!(out.status.code(), Some(0), "{}", self.describe(args, &out));
        out
    }

    /// Run and require exit code 0; returns the standard output.
    pub fn ok_stdout(self, cwd: &Path, args: &[&str]) -> String {
        text(&self.ok(cwd, args).stdout)
    }

    /// Run and require exit code 2, no panic, and a standard error naming each of `needles`;
    /// returns the standard error.
    pub fn bad(self, cwd: &Path, args: &[&str], needles: &[&str]) -> String {
        let out = self.run(cwd, args);
        let err = text(&out.stderr);
        assert!(!err.contains("panicked"), "{}", self.describe(args, &out));
        assert_eq!(out.status.code(), Some(2), "{}", self.describe(args, &out));
        for n in needles {
            assert!(
                err.contains(n),
                "stderr lacks {n:?}:\n{}",
                self.describe(args, &out)
            );
        }
        err
    }
}
