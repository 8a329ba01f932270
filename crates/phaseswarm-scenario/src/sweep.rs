//! Sweep files (TOML, version 1): reading with errors that name the file, the line and the key;
//! the resolved form written next to the results; expansion into configurations and runs.
//!
//! The format is documented in `docs/sweeps.md`; in short:
//!
//! ```toml
//! version = 1
//! name = "methods"                      # default: the file name without extension
//! description = "free text"             # optional
//! scenario = "builtin:narrow-passage"   # default; or a scenario file, relative to this file
//! mode = "grid"                         # grid (Cartesian product) | zip (matched lists)
//! replicates = 200                      # runs per configuration (or an axis `replicates`)
//! seed = 0                              # base seed
//! seeding = "per-run"                   # per-run: base + run index | per-replicate: base + replicate
//! stop_when_decided = true              # default true: a run ends once it has arrived and stayed
//!
//! [fixed]                               # settings of every run
//! jitter = 0.1
//!
//! [axes]                                # swept settings, in file order (first varies slowest)
//! method = ["forces", "cbf", "cbf-cos"]
//! c = { from = 0.0, to = 1.0, count = 5 }
//! ```

use phaseswarm_core::faults::{FaultValue, Faults};
use phaseswarm_core::{Method, ModelParams, Numerics};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The only sweep-file version this build reads.
pub const SWEEP_VERSION: u64 = 1;

/// The `scenario` value that names the built-in narrow passage.
pub const BUILTIN: &str = "builtin:narrow-passage";

/// Most runs one sweep may hold.
pub const MAX_RUNS: u64 = 100_000_000;

const TOP_KEYS: &[&str] = &[
    "version",
    "name",
    "description",
    "scenario",
    "mode",
    "replicates",
    "seed",
    "seeding",
    "stop_when_decided",
    "fixed",
    "axes",
    "exclude",
];

/// Whether a sweep's runs end once their outcome is decided when the sweep file does not say
/// (`stop_when_decided`): on, since a sweep is a batch whose rates are read, and arrive-and-stay
/// is decided at its check ([`phaseswarm_core::diagnosis`]); `phaseswarm sweep --full-duration`
/// or `stop_when_decided = false` runs every run to its duration.
pub const DEFAULT_STOP_WHEN_DECIDED: bool = true;

/// Why a sweep file (or a flag) is bad input: the same shape as a scenario file's error,
/// displayed as `{origin}:{line}: {key}: {reason}`, leaving out the parts that are absent.
pub use crate::ScenarioError as SweepError;

/// What kind of value a setting takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A method name.
    Method,
    /// A positive integer (`robots`, `replicates`).
    Count,
    /// A number.
    Number,
    /// A fault key (`faults.noise.position`): a number (`inf` allowed), a string or a boolean,
    /// checked by `phaseswarm_core::faults::Faults::set`.
    Fault,
    /// A [`Numerics`] name (`exact`, `fast`), held as [`Scalar::Text`].
    Numerics,
    /// The leader's place: `front`, `middle` or `back` (held as [`Scalar::Text`]) or a robot
    /// index (an integer ≥ 0, held as [`Scalar::Count`]).
    Leader,
}

/// The settings a sweep can fix or sweep, besides every model parameter by its symbol.
pub const SETTINGS: &[(&str, Kind, &str)] = &[
    ("method", Kind::Method, "controller"),
    (
        "numerics",
        Kind::Numerics,
        "how exp and atan2 are computed: exact (default) | fast (docs/fast-math.md)",
    ),
    (
        "jitter",
        Kind::Number,
        "start-position jitter, ± per coordinate (m)",
    ),
    ("replicates", Kind::Count, "runs per configuration"),
    ("robots", Kind::Count, "number of robots"),
    (
        "leader",
        Kind::Leader,
        "the leader's place in the formation: front | middle | back (along the path's first leg; found after `robots`), or a robot index",
    ),
    (
        "cruise_speed",
        Kind::Number,
        "the leader's cruise speed (m/s)",
    ),
    ("gap", Kind::Number, "gap width in the wall (m)"),
    ("duration", Kind::Number, "simulated time (s)"),
    (
        "noise",
        Kind::Number,
        "uniform sensing noise: one bound for faults.noise.position (m), .velocity (m/s) and .obstacle (m); the model becomes \"uniform\" when it is above 0 (explicit faults.noise keys win)",
    ),
];

/// The kind of the setting `name`: one of [`SETTINGS`], a model parameter, or a fault key
/// `faults.…` ([`Faults::KEYS`]).
pub fn kind_of(name: &str) -> Option<Kind> {
    SETTINGS
        .iter()
        .find(|(n, _, _)| *n == name)
        .map(|(_, k, _)| *k)
        .or_else(|| ModelParams::info(name).map(|_| Kind::Number))
        .or_else(|| {
            let key = name.strip_prefix("faults.")?;
            Faults::key_info(key).map(|_| Kind::Fault)
        })
}

fn known_settings() -> String {
    let mut v: Vec<String> = SETTINGS.iter().map(|(n, _, _)| n.to_string()).collect();
    v.extend(ModelParams::INFO.iter().map(|p| p.name.to_string()));
    v.extend(Faults::KEYS.iter().map(|k| format!("faults.{}", k.key)));
    v.join(", ")
}

/// A setting's name as a TOML key: quoted when it holds a `.` (`"faults.noise.position"`).
pub fn toml_key(name: &str) -> String {
    if name.contains('.') {
        toml_string(name)
    } else {
        name.to_string()
    }
}

/// One value of a setting.
#[derive(Debug, Clone, PartialEq)]
pub enum Scalar {
    /// A method.
    Method(Method),
    /// A positive integer.
    Count(u64),
    /// A number.
    Number(f64),
    /// A text (a fault key's model or shape name).
    Text(String),
    /// A boolean (a fault key's switch).
    Bool(bool),
}

impl Scalar {
    /// As written in CSV cells and on plot axes: method name, integer, or the shortest
    /// round-trip form of the number.
    pub fn label(&self) -> String {
        match self {
            Scalar::Method(m) => m.name().to_string(),
            Scalar::Count(n) => n.to_string(),
            Scalar::Number(x) => format!("{x}"),
            Scalar::Text(s) => s.clone(),
            Scalar::Bool(b) => b.to_string(),
        }
    }

    /// As written in the resolved TOML file.
    pub fn toml(&self) -> String {
        match self {
            Scalar::Method(m) => format!("\"{}\"", m.name()),
            Scalar::Count(n) => n.to_string(),
            Scalar::Number(x) => toml_float(*x),
            Scalar::Text(s) => toml_string(s),
            Scalar::Bool(b) => b.to_string(),
        }
    }

    /// As a value of a fault key ([`Faults::set`]).
    pub fn fault_value(&self) -> FaultValue {
        match self {
            Scalar::Method(m) => FaultValue::Text(m.name().to_string()),
            Scalar::Count(n) => FaultValue::Number(*n as f64),
            Scalar::Number(x) => FaultValue::Number(*x),
            Scalar::Text(s) => FaultValue::Text(s.clone()),
            Scalar::Bool(b) => FaultValue::Bool(*b),
        }
    }

    /// The number, for numeric settings.
    pub fn number(&self) -> Option<f64> {
        match self {
            Scalar::Number(x) => Some(*x),
            Scalar::Count(n) => Some(*n as f64),
            Scalar::Method(_) | Scalar::Text(_) | Scalar::Bool(_) => None,
        }
    }
}

pub use crate::{toml_float, toml_string};

/// A fixed setting.
#[derive(Debug, Clone, PartialEq)]
pub struct Setting {
    /// Setting name.
    pub name: String,
    /// Its value.
    pub value: Scalar,
}

/// A swept setting.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// Setting name.
    pub name: String,
    /// Its values, in order.
    pub values: Vec<Scalar>,
}

/// How axes combine into configurations.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Cartesian product; the first axis varies slowest.
    Grid,
    /// Matched lists: configuration i takes value i of every axis.
    Zip,
}

impl Mode {
    fn name(self) -> &'static str {
        match self {
            Mode::Grid => "grid",
            Mode::Zip => "zip",
        }
    }
}

/// How a run's seed derives from the base seed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Seeding {
    /// `seed = base + run index` (wrapping): every run its own seed.
    PerRun,
    /// `seed = base + replicate` (wrapping): every configuration sees the same seeds (common
    /// random numbers: the same jittered start layouts in every configuration).
    PerReplicate,
}

impl Seeding {
    fn name(self) -> &'static str {
        match self {
            Seeding::PerRun => "per-run",
            Seeding::PerReplicate => "per-replicate",
        }
    }
}

/// Where the base scenario comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum ScenarioRef {
    /// The built-in narrow passage (`phaseswarm_core::scenario::narrow_passage_with_gap`).
    Builtin,
    /// A scenario file: its path as written, and as resolved against the sweep file's directory.
    File {
        /// As written in the sweep file.
        written: String,
        /// Resolved path.
        path: PathBuf,
    },
}

/// A parsed, checked sweep file.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepFile {
    /// Where it was read from (for messages).
    pub origin: String,
    /// Name.
    pub name: String,
    /// Free text.
    pub description: Option<String>,
    /// Base scenario.
    pub scenario: ScenarioRef,
    /// Combination mode.
    pub mode: Mode,
    /// Runs per configuration when `replicates` is not an axis.
    pub replicates: u64,
    /// Base seed.
    pub seed: u64,
    /// Seed derivation.
    pub seeding: Seeding,
    /// Whether every run ends once it has arrived and stayed (the scenario's
    /// `stop_when_decided`, set for every configuration: the sweep's choice replaces the base
    /// scenario's); default [`DEFAULT_STOP_WHEN_DECIDED`].
    pub stop_when_decided: bool,
    /// Settings of every run.
    pub fixed: Vec<Setting>,
    /// Swept settings, in file order.
    pub axes: Vec<Axis>,
    /// `[[exclude]]` entries (grid mode): configurations left out of the product.
    pub exclude: Vec<Exclusion>,
}

/// One `[[exclude]]` entry of a grid sweep: a configuration is left out when, for every axis
/// the entry names, its value is one of the entry's values for that axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Exclusion {
    /// `(axis name, values)`, in file order; each axis at most once.
    pub values: Vec<(String, Vec<Scalar>)>,
}

impl Exclusion {
    /// Whether the configuration with these `(axis name, value)` pairs matches the entry.
    pub fn matches(&self, values: &[(String, Scalar)]) -> bool {
        self.values.iter().all(|(name, allowed)| {
            values
                .iter()
                .find(|(n, _)| n == name)
                .is_some_and(|(_, v)| allowed.iter().any(|a| a.label() == v.label()))
        })
    }
}

/// One configuration: a value for each axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Combination {
    /// Index, from 0.
    pub index: usize,
    /// `(axis name, value)` for each axis, in axis order.
    pub values: Vec<(String, Scalar)>,
    /// Runs of this configuration.
    pub replicates: u64,
    /// Index of its first run.
    pub first_run: u64,
}

impl SweepFile {
    /// The configurations, in order, with their run ranges.
    pub fn combinations(&self) -> Vec<Combination> {
        let picks: Vec<Vec<usize>> = match self.mode {
            Mode::Zip => {
                let n = self.axes.first().map_or(1, |a| a.values.len());
                (0..n).map(|i| vec![i; self.axes.len()]).collect()
            }
            Mode::Grid => {
                let mut out: Vec<Vec<usize>> = vec![Vec::new()];
                for a in &self.axes {
                    out = out
                        .into_iter()
                        .flat_map(|p| {
                            (0..a.values.len()).map(move |i| {
                                let mut q = p.clone();
                                q.push(i);
                                q
                            })
                        })
                        .collect();
                }
                out
            }
        };
        let mut first = 0u64;
        picks
            .into_iter()
            .map(|pick| -> Vec<(String, Scalar)> {
                self.axes
                    .iter()
                    .zip(&pick)
                    .map(|(a, &i)| (a.name.clone(), a.values[i].clone()))
                    .collect()
            })
            .filter(|values| !self.exclude.iter().any(|e| e.matches(values)))
            .enumerate()
            .map(|(index, values)| {
                let replicates = values
                    .iter()
                    .find_map(|(n, v)| match (n.as_str(), v) {
                        ("replicates", Scalar::Count(r)) => Some(*r),
                        _ => None,
                    })
                    .unwrap_or(self.replicates);
                let c = Combination {
                    index,
                    values,
                    replicates,
                    first_run: first,
                };
                first += replicates;
                c
            })
            .collect()
    }

    /// Total number of runs.
    #[cfg(test)]
    pub fn total_runs(&self) -> u64 {
        self.combinations().iter().map(|c| c.replicates).sum()
    }

    /// The seed of run `run` (replicate `replicate` of its configuration).
    pub fn run_seed(&self, run: u64, replicate: u64) -> u64 {
        match self.seeding {
            Seeding::PerRun => self.seed.wrapping_add(run),
            Seeding::PerReplicate => self.seed.wrapping_add(replicate),
        }
    }

    /// The value of setting `name` in configuration `c`: the axis value, else the fixed one.
    pub fn value<'a>(&'a self, c: &'a Combination, name: &str) -> Option<&'a Scalar> {
        c.values
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v)
            .or_else(|| self.fixed.iter().find(|s| s.name == name).map(|s| &s.value))
    }

    /// The resolved sweep file: every default explicit, the scenario as `scenario` (the
    /// built-in name or the copy next to the results), comments with the counts.
    pub fn resolved_text(&self, scenario: &str) -> String {
        let combos = self.combinations();
        let total: u64 = combos.iter().map(|c| c.replicates).sum();
        let mut o = String::new();
        let _ = writeln!(
            o,
            "# The resolved sweep (phaseswarm {}): every default explicit; `phaseswarm sweep` on this\n\
             # file, in this directory, runs the same runs. {} configuration{}, {total} run{}.",
            env!("CARGO_PKG_VERSION"),
            combos.len(),
            if combos.len() == 1 { "" } else { "s" },
            if total == 1 { "" } else { "s" },
        );
        let _ = writeln!(o, "version = {SWEEP_VERSION}");
        let _ = writeln!(o, "name = {}", toml_string(&self.name));
        if let Some(d) = &self.description {
            let _ = writeln!(o, "description = {}", toml_string(d));
        }
        let _ = writeln!(o, "scenario = {}", toml_string(scenario));
        let _ = writeln!(o, "mode = \"{}\"", self.mode.name());
        if !self.axes.iter().any(|a| a.name == "replicates") {
            let _ = writeln!(o, "replicates = {}", self.replicates);
        }
        let _ = writeln!(o, "seed = {}", self.seed);
        let _ = writeln!(o, "seeding = \"{}\"", self.seeding.name());
        let _ = writeln!(o, "stop_when_decided = {}", self.stop_when_decided);
        let _ = writeln!(o, "\n[fixed]");
        for s in &self.fixed {
            let _ = writeln!(o, "{} = {}", toml_key(&s.name), s.value.toml());
        }
        let _ = writeln!(o, "\n[axes]");
        for a in &self.axes {
            let vals: Vec<String> = a.values.iter().map(Scalar::toml).collect();
            let _ = writeln!(o, "{} = [{}]", toml_key(&a.name), vals.join(", "));
        }
        for e in &self.exclude {
            let _ = writeln!(o, "\n[[exclude]]");
            for (name, vals) in &e.values {
                let vals: Vec<String> = vals.iter().map(Scalar::toml).collect();
                let _ = writeln!(o, "{} = [{}]", toml_key(name), vals.join(", "));
            }
        }
        o
    }
}

mod parse;
pub use parse::{load, parse};

#[cfg(test)]
mod tests {
    use super::*;

    fn p(text: &str) -> Result<SweepFile, SweepError> {
        parse(text, "s.toml", Path::new("."))
    }

    #[test]
    fn grid_and_zip_expand_in_file_order() {
        let s = p("version = 1\nreplicates = 3\n[axes]\nmethod = [\"cbf\", \"cbf-cos\"]\nc = [0, 0.5, 1]\n")
            .unwrap();
        assert_eq!(s.axes[0].name, "method");
        let cs = s.combinations();
        assert_eq!(cs.len(), 6);
        assert_eq!(cs[1].values[1].1, Scalar::Number(0.5));
        assert_eq!(cs[3].values[0].1, Scalar::Method(Method::CbfCos));
        assert_eq!(cs[5].first_run, 15);
        assert_eq!(s.total_runs(), 18);
        let z = p("version = 1\nmode = \"zip\"\n[axes]\nc = [0, 1]\ngap = [2.0, 3.0]\n").unwrap();
        assert_eq!(z.combinations().len(), 2);
        assert_eq!(z.total_runs(), 2);
    }

    /// `[[exclude]]` leaves configurations out of a grid, renumbers the rest with consecutive
    /// runs, reads back from the resolved file, and refuses names and values the grid lacks.
    #[test]
    fn exclude_leaves_configurations_out() {
        let text = "version = 1\nreplicates = 2\n[axes]\nnoise = [0.0, 0.01, 0.03]\n\
                    \"faults.noise.margin\" = [false, true]\nmethod = [\"cbf\", \"cbf-cos\"]\n\
                    [[exclude]]\nnoise = 0\nfaults.noise.margin = true\n\
                    [[exclude]]\nnoise = [0.03]\nmethod = \"cbf\"\nfaults.noise.margin = [true, false]\n";
        let s = p(text).unwrap();
        let cs = s.combinations();
        // 12 in the grid; 2 without margin at noise 0 (one per method), 2 with cbf at 0.03.
        assert_eq!(cs.len(), 8);
        let label = |c: &Combination| {
            c.values
                .iter()
                .map(|(_, v)| v.label())
                .collect::<Vec<_>>()
                .join(" ")
        };
        let labels: Vec<String> = cs.iter().map(label).collect();
        assert_eq!(
            labels,
            [
                "0 false cbf",
                "0 false cbf-cos",
                "0.01 false cbf",
                "0.01 false cbf-cos",
                "0.01 true cbf",
                "0.01 true cbf-cos",
                "0.03 false cbf-cos",
                "0.03 true cbf-cos",
            ]
        );
        for (i, c) in cs.iter().enumerate() {
            assert_eq!((c.index, c.first_run), (i, 2 * i as u64));
        }
        assert_eq!(s.total_runs(), 16);
        let resolved = s.resolved_text(BUILTIN);
        assert!(resolved.contains("8 configurations, 16 runs"), "{resolved}");
        let t = parse(&resolved, "s.toml", Path::new(".")).unwrap();
        assert_eq!(t, s);
        assert_eq!(t.resolved_text(BUILTIN), resolved);

        let head = "version = 1\n[axes]\nc = [0, 1]\nmethod = [\"cbf\", \"cbf-cos\"]\n";
        let e = p(&format!("{head}[[exclude]]\ngamma = 1\n")).unwrap_err();
        assert_eq!(
            (e.line, e.key.as_deref()),
            (Some(6), Some("exclude[0].gamma"))
        );
        assert!(
            e.reason.contains("not an axis") && e.reason.contains("c, method"),
            "{e}"
        );
        let e = p(&format!("{head}[[exclude]]\nc = 0.5\n")).unwrap_err();
        assert!(
            e.reason
                .contains("not a value of the axis `c` (its values: 0, 1)"),
            "{e}"
        );
        let e = p(&format!("{head}[[exclude]]\nmethod = \"cbf-coz\"\n")).unwrap_err();
        assert!(e.reason.contains("cbf-coz"), "{e}");
        let e = p(&format!("{head}[[exclude]]\n")).unwrap_err();
        assert!(e.reason.contains("at least one axis"), "{e}");
        let e = p(&format!("{head}[[exclude]]\nc = []\n")).unwrap_err();
        assert!(e.reason.contains("at least one value"), "{e}");
        let e = p("version = 1\nexclude = 3\n[axes]\nc = [0, 1]\n").unwrap_err();
        assert!(e.reason.contains("a list of tables"), "{e}");
        let e = p(&format!("{head}[[exclude]]\nc = [0, 1]\n")).unwrap_err();
        assert!(e.reason.contains("every configuration"), "{e}");
        let e =
            p("version = 1\nmode = \"zip\"\n[axes]\nc = [0, 1]\n[[exclude]]\nc = 0\n").unwrap_err();
        assert!(e.reason.contains("zip"), "{e}");
    }

    /// The robust methods are sweep axis values like any other method.
    #[test]
    fn robust_methods_are_axis_values() {
        let s = p("version = 1\n[axes]\nmethod = [\"cbf-rhr\", \"cbf-yield\", \"cbf-robust\"]\n")
            .unwrap();
        let got: Vec<Scalar> = s
            .combinations()
            .iter()
            .map(|c| c.values[0].1.clone())
            .collect();
        assert_eq!(
            got,
            [Method::CbfRhr, Method::CbfYield, Method::CbfRobust].map(Scalar::Method)
        );
    }

    #[test]
    fn replicates_axis_and_seeds() {
        let s = p("version = 1\nseed = 10\n[axes]\nreplicates = [2, 5]\n").unwrap();
        let cs = s.combinations();
        assert_eq!(
            (cs[0].replicates, cs[1].replicates, cs[1].first_run),
            (2, 5, 2)
        );
        assert_eq!(s.run_seed(4, 2), 14);
        let s = p("version = 1\nseed = 10\nseeding = \"per-replicate\"\n").unwrap();
        assert_eq!(s.run_seed(4, 2), 12);
        let s = p(&format!("version = 1\nseed = {}\n", u64::MAX)).unwrap();
        assert_eq!(s.run_seed(1, 1), 0);
    }

    #[test]
    fn ranges_are_inclusive() {
        let s = p("version = 1\n[axes]\nc = { from = 0, to = 1, count = 3 }\n").unwrap();
        assert_eq!(
            s.axes[0].values,
            vec![
                Scalar::Number(0.0),
                Scalar::Number(0.5),
                Scalar::Number(1.0)
            ]
        );
    }

    #[test]
    fn resolved_text_reads_back_identically() {
        let s = p("version = 1\nname = \"x\"\ndescription = \"a \\\"b\\\"\"\nreplicates = 4\n[fixed]\njitter = 0.1\n[axes]\ngamma = [1, 2.5]\nmethod = [\"cbf\"]\nrobots = [5, 7]\n")
            .unwrap();
        let text = s.resolved_text(BUILTIN);
        let t = parse(&text, "s.toml", Path::new(".")).unwrap();
        assert_eq!(t, s);
        assert_eq!(t.resolved_text(BUILTIN), text);
    }

    #[test]
    fn errors_name_line_key_and_reason() {
        let e = p("version = 1\n[axes]\nc = [0, 1]\nbogus = [1]\n").unwrap_err();
        assert_eq!((e.line, e.key.as_deref()), (Some(4), Some("axes.bogus")));
        assert!(e.reason.contains("unknown setting `bogus`"), "{e}");
        let e = p("version = 1\n[axes]\nmethod = [\"cbf\", \"cbf-coz\"]\n").unwrap_err();
        assert_eq!(e.key.as_deref(), Some("axes.method[1]"));
        assert!(e.reason.contains("cbf-coz"), "{e}");
        let e = p("version = 1\n[axes]\nrobots = [0]\n").unwrap_err();
        assert!(e.reason.contains("from 1"), "{e}");
        let e = p("version = 1\nmode = \"zip\"\n[axes]\nc = [0, 1]\ngap = [2.0]\n").unwrap_err();
        assert_eq!((e.line, e.key.as_deref()), (Some(5), Some("axes.gap")));
        let e = p("version = 1\n[axes]\nc = []\n").unwrap_err();
        assert!(e.reason.contains("at least one"), "{e}");
        let e = p("version = 1\n[axes]\nc = [1, 1.0]\n").unwrap_err();
        assert!(e.reason.contains("twice"), "{e}");
        let e = p("version = 1\n[fixed]\nc = 1\n[axes]\nc = [1]\n").unwrap_err();
        assert!(e.reason.contains("both fixed"), "{e}");
        let e = p("version = 2\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "s.toml:1: version: this build reads sweep files of version 1, not 2"
        );
        let e = p("name = \"x\"\n").unwrap_err();
        assert!(
            e.to_string().contains("version: missing required key"),
            "{e}"
        );
        let e = p("version = 1\nscenario = \"x.toml\"\n[axes]\ngap = [2.0]\n").unwrap_err();
        assert!(e.reason.contains("built-in narrow passage"), "{e}");
        let e = p("version = 1\n[axes]\nc = [nan]\n").unwrap_err();
        assert!(e.reason.contains("finite"), "{e}");
        let e = p("version = 1\nreplicates = 2\n[axes]\nreplicates = [1, 2]\n").unwrap_err();
        assert!(e.reason.contains("also an axis"), "{e}");
        let e = p("version = 1\n[axes]\nc = [0, 1\n").unwrap_err();
        assert!(e.reason.starts_with("invalid TOML"), "{e}");
        let e = p(
            "version = 1\nreplicates = 100000\n[axes]\nc = { from = 0, to = 1, count = 100000 }\n",
        )
        .unwrap_err();
        assert!(e.reason.contains("more than"), "{e}");
    }

    /// `numerics` is a setting: fixed or an axis of its two names; others are refused with the
    /// line of the value; the resolved file reads back the same.
    #[test]
    fn numerics_is_a_setting() {
        let s = p("version = 1\n[axes]\nmethod = [\"cbf\"]\nnumerics = [\"exact\", \"fast\"]\n")
            .unwrap();
        assert_eq!(kind_of("numerics"), Some(Kind::Numerics));
        let labels: Vec<String> = s.axes[1].values.iter().map(Scalar::label).collect();
        assert_eq!(labels, ["exact", "fast"]);
        let again = parse(&s.resolved_text(BUILTIN), "s.toml", Path::new(".")).unwrap();
        assert_eq!(again, s);
        let f = p("version = 1\n[fixed]\nnumerics = \"fast\"\n").unwrap();
        assert_eq!(f.fixed[0].value, Scalar::Text("fast".into()));
        let e = p("version = 1\n[axes]\nnumerics = [\"exact\", \"rapid\"]\n").unwrap_err();
        assert_eq!(
            (e.line, e.key.as_deref()),
            (Some(3), Some("axes.numerics[1]"))
        );
        assert!(
            e.reason.contains("\"rapid\"") && e.reason.contains("exact, fast"),
            "{e}"
        );
        let e = p("version = 1\n[fixed]\nnumerics = 1\n").unwrap_err();
        assert_eq!(
            (e.line, e.key.as_deref()),
            (Some(3), Some("fixed.numerics"))
        );
    }

    /// `stop_when_decided`: on unless the file says otherwise, written explicitly in the resolved
    /// file; a value that is not a boolean is refused with its line.
    #[test]
    fn stop_when_decided_defaults_on_and_reads_back() {
        let s = p("version = 1\n").unwrap();
        assert_eq!(s.stop_when_decided, DEFAULT_STOP_WHEN_DECIDED);
        assert!(s.stop_when_decided);
        let off = p("version = 1\nstop_when_decided = false\n").unwrap();
        assert!(!off.stop_when_decided);
        let text = off.resolved_text(BUILTIN);
        assert!(text.contains("\nstop_when_decided = false\n"), "{text}");
        assert_eq!(p(&text).unwrap(), off);
        let e = p("version = 1\nstop_when_decided = \"no\"\n").unwrap_err();
        assert_eq!(
            (e.line, e.key.as_deref()),
            (Some(2), Some("stop_when_decided"))
        );
        assert!(e.reason.contains("true or false"), "{e}");
    }

    /// Fault keys are settings: dotted (nested tables) or quoted, numbers (inf too), strings
    /// and booleans; the resolved file quotes them and reads back the same.
    #[test]
    fn fault_keys_are_settings() {
        let text = "version = 1\n[fixed]\nfaults.noise.model = \"uniform\"\n\"faults.noise.margin\" = true\n\
                    [axes]\nfaults.noise.position = [0.0, 0.01]\nfaults.input_limit.u_max = [inf, 20]\n\
                    \"faults.input_limit.shape\" = [\"disc\", \"box\"]\n";
        let s = p(text).unwrap();
        assert_eq!(s.fixed[0].name, "faults.noise.model");
        assert_eq!(s.fixed[0].value, Scalar::Text("uniform".into()));
        assert_eq!(s.fixed[1].value, Scalar::Bool(true));
        let names: Vec<&str> = s.axes.iter().map(|a| a.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "faults.noise.position",
                "faults.input_limit.u_max",
                "faults.input_limit.shape"
            ]
        );
        assert_eq!(s.axes[1].values[0], Scalar::Number(f64::INFINITY));
        assert_eq!(s.combinations().len(), 8);
        let resolved = s.resolved_text(BUILTIN);
        assert!(
            resolved.contains("\"faults.noise.position\" = [0.0, 0.01]"),
            "{resolved}"
        );
        let back = p(&resolved).unwrap();
        assert_eq!(back.resolved_text(BUILTIN), resolved);
        assert_eq!(back.axes, s.axes);
        let e = p("version = 1\n[axes]\nfaults.noise.loudness = [1, 2]\n").unwrap_err();
        assert_eq!(e.key.as_deref(), Some("axes.faults.noise.loudness"));
        assert!(e.reason.contains("faults.noise.position"), "{e}");
        assert_eq!(e.line, Some(3));
    }
}
