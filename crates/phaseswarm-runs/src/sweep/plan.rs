//! A sweep made concrete: every configuration's scenario (or why it cannot be built), the
//! column labels, the files that describe it, and where each run belongs.

use super::file::{self, Combination, Scalar, ScenarioRef, SweepError, SweepFile};
use super::records;
use super::scene::{self, Base};
use phaseswarm_scenario::ScenarioSpec;

/// The name of the copy of a file scenario kept next to the results.
pub const BASE_COPY: &str = "scenario.base.toml";

/// One configuration.
#[derive(Debug, Clone)]
pub struct Config {
    /// Its axis values and runs.
    pub combo: Combination,
    /// Its cells in `runs.csv` and `summary.csv` (see [`Plan::columns`]).
    pub labels: Vec<String>,
    /// Its scenario before jitter, read back from its configuration file; or why it cannot be
    /// built (every run of it is recorded with this error).
    pub spec: Result<ScenarioSpec, String>,
    /// Its configuration file (`configs/config-NNNN.toml`), when it can be built.
    pub file: Option<String>,
}

/// A sweep ready to run.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The sweep file.
    pub sweep: SweepFile,
    /// Configurations, in order.
    pub configs: Vec<Config>,
    /// Configuration columns: `method`, `jitter`, `robots`, then the other axes.
    pub columns: Vec<String>,
    /// The text of `sweep.resolved.toml`.
    pub resolved: String,
    /// The text of [`BASE_COPY`], for a scenario file.
    pub base_copy: Option<String>,
    /// Total runs.
    pub total: u64,
    /// Which fault columns `runs.csv` and `summary.csv` have: [`records::FAULT_TAIL`] when some
    /// configuration has an input limit, [`records::MESSAGE_FAILURE_TAIL`] when some has phase
    /// messages or failures (docs/faults.md).
    pub fault_columns: records::FaultColumns,
}

/// The file name of configuration `c`.
pub fn config_file_name(c: usize) -> String {
    format!("config-{c:04}.toml")
}

impl Plan {
    /// Build every configuration of `sweep`. A scenario file that cannot be read is bad input;
    /// a configuration the model rejects is not (its runs are recorded with the reason).
    pub fn new(sweep: SweepFile) -> Result<Plan, SweepError> {
        let scenario_err = |reason: String| SweepError {
            origin: sweep.origin.clone(),
            line: None,
            key: Some("scenario".into()),
            reason,
        };
        // A scenario file is used through its resolved copy, so that a sweep started from the
        // original and one resumed from `sweep.resolved.toml` build the same configurations.
        let (base, base_copy, scenario_value) = match &sweep.scenario {
            ScenarioRef::Builtin => (Base::Builtin, None, file::BUILTIN.to_string()),
            ScenarioRef::File { .. } => {
                let Base::File(spec) = Base::load(&sweep).map_err(scenario_err)? else {
                    unreachable!("a file scenario loads as a file")
                };
                let copy = scene::configuration_file(
                    &spec,
                    &format!(
                        "The base scenario of sweep \"{}\", resolved: the sweep reads this copy.",
                        sweep.name
                    ),
                );
                let back = phaseswarm_scenario::parse_spec(&copy, BASE_COPY)
                    .map_err(|e| scenario_err(format!("{e} (in the resolved copy)")))?;
                (
                    Base::File(Box::new(back)),
                    Some(copy),
                    BASE_COPY.to_string(),
                )
            }
        };
        let base_robots = match &base {
            Base::Builtin => phaseswarm_core::scenario::NARROW_PASSAGE_ROBOTS.len(),
            Base::File(s) => s.base.robots.len(),
        };
        let (base_method, base_jitter) = match &base {
            Base::Builtin => (phaseswarm_core::scenario::narrow_passage().method, 0.0),
            Base::File(s) => (s.base.method, s.jitter),
        };
        let mut columns: Vec<String> = vec!["method".into(), "jitter".into(), "robots".into()];
        columns.extend(
            sweep
                .axes
                .iter()
                .map(|a| a.name.clone())
                .filter(|n| !matches!(n.as_str(), "method" | "jitter" | "robots")),
        );
        let configs = sweep
            .combinations()
            .into_iter()
            .map(|combo| {
                let labels = columns
                    .iter()
                    .map(|col| match sweep.value(&combo, col) {
                        Some(v) => v.label(),
                        None => match col.as_str() {
                            "method" => base_method.name().to_string(),
                            "jitter" => Scalar::Number(base_jitter).label(),
                            "robots" => base_robots.to_string(),
                            _ => String::new(),
                        },
                    })
                    .collect();
                let built = scene::configuration_spec(&sweep, &base, &combo);
                let (spec, file) = match built {
                    Err(e) => (Err(e), None),
                    Ok(spec) => {
                        let name = config_file_name(combo.index);
                        let text =
                            scene::configuration_file(&spec, &config_header(&sweep, &combo, &name));
                        match phaseswarm_scenario::parse_spec(&text, &format!("configs/{name}")) {
                            Ok(back) => (Ok(back), Some(text)),
                            Err(e) => (Err(e.to_string()), None),
                        }
                    }
                };
                Config {
                    combo,
                    labels,
                    spec,
                    file,
                }
            })
            .collect::<Vec<_>>();
        let total = configs.iter().map(|c| c.combo.replicates).sum();
        let any = |f: &dyn Fn(&phaseswarm_core::faults::Faults) -> bool| {
            configs
                .iter()
                .any(|c| c.spec.as_ref().is_ok_and(|s| f(&s.base.faults)))
        };
        let fault_columns = records::FaultColumns {
            limit: any(&|f| f.input_limit.is_on()),
            messages_failures: any(&|f| f.messages.is_active() || f.failures.is_active()),
            gate: configs
                .iter()
                .any(|c| c.spec.as_ref().is_ok_and(|s| s.base.gate.is_some())),
        };
        Ok(Plan {
            fault_columns,
            resolved: sweep.resolved_text(&scenario_value),
            sweep,
            configs,
            columns,
            base_copy,
            total,
        })
    }

    /// The header of `runs.csv`.
    pub fn runs_header(&self) -> String {
        records::header_with_faults(&self.columns, self.fault_columns)
    }

    /// The configuration and replicate of run `run`.
    pub fn locate(&self, run: u64) -> (&Config, u64) {
        let k = self
            .configs
            .partition_point(|c| c.combo.first_run <= run)
            .saturating_sub(1);
        let c = &self.configs[k];
        (c, run - c.combo.first_run)
    }

    /// A configuration described in one line: `method = cbf, c = 0.3`.
    pub fn describe(&self, c: &Config) -> String {
        if c.combo.values.is_empty() {
            return "the only configuration".into();
        }
        c.combo
            .values
            .iter()
            .map(|(n, v)| format!("{n} = {}", v.label()))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

fn config_header(sweep: &SweepFile, c: &Combination, name: &str) -> String {
    let mut h = format!(
        "Configuration {} of sweep \"{}\" (phaseswarm {}).\n",
        c.index,
        sweep.name,
        env!("CARGO_PKG_VERSION")
    );
    for (n, v) in &c.values {
        h.push_str(&format!("  {n} = {}\n", v.label()));
    }
    h.push_str(&format!(
        "Repeat one of its runs (the seed is in runs.csv):\n  phaseswarm run configs/{name} --seed SEED --out DIR"
    ));
    h
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn runs_locate_their_configuration() {
        let s = file::parse(
            "version = 1\n[axes]\nreplicates = [2, 3, 1]\n",
            "s.toml",
            Path::new("."),
        )
        .unwrap();
        let p = Plan::new(s).unwrap();
        assert_eq!(p.total, 6);
        let at = |r| {
            let (c, rep) = p.locate(r);
            (c.combo.index, rep)
        };
        assert_eq!(
            (0..6).map(at).collect::<Vec<_>>(),
            vec![(0, 0), (0, 1), (1, 0), (1, 1), (1, 2), (2, 0)]
        );
        assert_eq!(p.columns, vec!["method", "jitter", "robots", "replicates"]);
        assert_eq!(p.configs[1].labels, vec!["cbf-cos", "0", "20", "3"]);
    }
}
