//! The policy of `phaseswarm sweep`: the flags applied to a sweep file (shard, replicates,
//! stop when decided, output directory, jobs) before it runs, and what it tells of its
//! configurations.

use super::exec::{self, Outcome, Shard};
use super::plan::Plan;
use crate::Progress;
use crate::error::{Result, bad};
use std::path::{Path, PathBuf};

/// What `phaseswarm sweep` is asked: a sweep file and its flags.
#[derive(Debug, Clone)]
pub struct SweepRequest<'a> {
    /// The sweep file.
    pub file: &'a Path,
    /// `--shard K/N` (the whole sweep when `None`).
    pub shard: Option<&'a str>,
    /// `--replicates`: runs per configuration instead of the file's.
    pub replicates: Option<u64>,
    /// `--stop-when-decided` (`Some(true)`) or `--full-duration` (`Some(false)`).
    pub stop_when_decided: Option<bool>,
    /// Output directory (default: [`exec::default_out`] of the sweep's name).
    pub out: Option<PathBuf>,
    /// Runs in parallel (`phaseswarm sweep`'s default: the cores of the machine).
    pub jobs: usize,
}

/// A sweep checked and planned, not started: what [`SweepRequest::prepare`] decided.
#[derive(Debug)]
pub struct PreparedSweep {
    /// The plan, with the flags applied.
    pub plan: Plan,
    /// Output directory.
    pub out: PathBuf,
    /// The shard run.
    pub shard: Shard,
    /// Runs in parallel.
    pub jobs: usize,
    /// The label of its lines (`sweep NAME`, `sweep NAME shard K/N`).
    pub label: String,
}

impl SweepRequest<'_> {
    /// Parse the shard, read the sweep file, apply the flags and plan it; nothing is written.
    pub fn prepare(&self) -> Result<PreparedSweep> {
        let shard = match self.shard {
            Some(s) => Shard::parse(s).map_err(bad)?,
            None => Shard::ALL,
        };
        let mut sweep = super::file::load(self.file).map_err(|e| bad(e.to_string()))?;
        if let Some(r) = self.replicates {
            if sweep.axes.iter().any(|a| a.name == "replicates") {
                return Err(bad(format!(
                    "--replicates {r}: {} sweeps `replicates` as an axis; change the axis in the file instead",
                    self.file.display()
                )));
            }
            sweep.replicates = r;
        }
        if let Some(stop) = self.stop_when_decided {
            sweep.stop_when_decided = stop;
        }
        let plan = Plan::new(sweep).map_err(|e| bad(e.to_string()))?;
        let out = self
            .out
            .clone()
            .unwrap_or_else(|| exec::default_out(&plan.sweep.name));
        let label = if shard.count > 1 {
            format!("sweep {} shard {shard}", plan.sweep.name)
        } else {
            format!("sweep {}", plan.sweep.name)
        };
        Ok(PreparedSweep {
            plan,
            out,
            shard,
            jobs: self.jobs,
            label,
        })
    }
}

impl PreparedSweep {
    /// One warning per configuration the model rejects (the first ten, then how many more).
    pub fn rejected_warnings(&self) -> Vec<String> {
        let (plan, label) = (&self.plan, &self.label);
        let rejected: Vec<_> = plan.configs.iter().filter(|c| c.spec.is_err()).collect();
        let mut lines: Vec<String> = rejected
            .iter()
            .take(10)
            .map(|c| {
                format!(
                    "{label}: warning: configuration {} ({}) is rejected: {}; its {} runs are recorded as errors",
                    c.combo.index,
                    plan.describe(c),
                    c.spec.as_ref().err().map_or("", String::as_str),
                    c.combo.replicates
                )
            })
            .collect();
        if rejected.len() > 10 {
            lines.push(format!(
                "{label}: warning: {} more configurations are rejected (see runs.csv)",
                rejected.len() - 10
            ));
        }
        lines
    }

    /// Run the shard into the output directory ([`exec::execute`]).
    pub fn execute(&self, progress: &dyn Progress) -> Result<Outcome> {
        exec::execute(&self.plan, &self.out, self.shard, self.jobs, progress)
    }

    /// The line told once the runs are done: how many, how many now and how fast, how many
    /// were done already or could not start.
    pub fn outcome_line(&self, o: &Outcome) -> String {
        let jobs = self.jobs;
        format!(
            "{}: {} runs ({} now in {:.2} s on {jobs} thread{}, {} already done{})",
            self.label,
            o.shard_runs,
            o.ran,
            o.seconds,
            if jobs == 1 { "" } else { "s" },
            o.skipped,
            if o.errors > 0 {
                format!(", {} could not start", o.errors)
            } else {
                String::new()
            }
        )
    }
}
