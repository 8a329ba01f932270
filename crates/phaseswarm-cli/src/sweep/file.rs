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
//!
//! [fixed]                               # settings of every run
//! jitter = 0.1
//!
//! [axes]                                # swept settings, in file order (first varies slowest)
//! method = ["forces", "cbf", "cbf-cos"]
//! c = { from = 0.0, to = 1.0, count = 5 }
//! ```

use phaseswarm_core::{Method, ModelParams};
use std::fmt::Write as _;
use std::ops::Range;
use std::path::{Path, PathBuf};
use toml::Spanned;
use toml::de::{DeString, DeTable, DeValue};

pub(crate) type Value<'i> = Spanned<DeValue<'i>>;
pub(crate) type Key<'i> = Spanned<DeString<'i>>;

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
    "fixed",
    "axes",
];

/// Why a sweep file (or a flag) is bad input: the same shape as a scenario file's error,
/// displayed as `{origin}:{line}: {key}: {reason}`, leaving out the parts that are absent.
pub use phaseswarm_scenario::ScenarioError as SweepError;

/// What kind of value a setting takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A method name.
    Method,
    /// A positive integer (`robots`, `replicates`).
    Count,
    /// A number.
    Number,
}

/// The settings a sweep can fix or sweep, besides every model parameter by its symbol.
pub const SETTINGS: &[(&str, Kind, &str)] = &[
    ("method", Kind::Method, "controller"),
    (
        "jitter",
        Kind::Number,
        "start-position jitter, ± per coordinate (m)",
    ),
    ("replicates", Kind::Count, "runs per configuration"),
    ("robots", Kind::Count, "number of robots"),
    (
        "cruise_speed",
        Kind::Number,
        "the leader's cruise speed (m/s)",
    ),
    ("gap", Kind::Number, "gap width in the wall (m)"),
    ("duration", Kind::Number, "simulated time (s)"),
];

/// The kind of the setting `name`: one of [`SETTINGS`] or a model parameter.
pub fn kind_of(name: &str) -> Option<Kind> {
    SETTINGS
        .iter()
        .find(|(n, _, _)| *n == name)
        .map(|(_, k, _)| *k)
        .or_else(|| ModelParams::info(name).map(|_| Kind::Number))
}

fn known_settings() -> String {
    let mut v: Vec<&str> = SETTINGS.iter().map(|(n, _, _)| *n).collect();
    v.extend(ModelParams::INFO.iter().map(|p| p.name));
    v.join(", ")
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
}

impl Scalar {
    /// As written in CSV cells and on plot axes: method name, integer, or the shortest
    /// round-trip form of the number.
    pub fn label(&self) -> String {
        match self {
            Scalar::Method(m) => m.name().to_string(),
            Scalar::Count(n) => n.to_string(),
            Scalar::Number(x) => format!("{x}"),
        }
    }

    /// As written in the resolved TOML file.
    pub(crate) fn toml(&self) -> String {
        match self {
            Scalar::Method(m) => format!("\"{}\"", m.name()),
            Scalar::Count(n) => n.to_string(),
            Scalar::Number(x) => toml_float(*x),
        }
    }

    /// The number, for numeric settings.
    pub fn number(&self) -> Option<f64> {
        match self {
            Scalar::Number(x) => Some(*x),
            Scalar::Count(n) => Some(*n as f64),
            Scalar::Method(_) => None,
        }
    }
}

pub use phaseswarm_scenario::{toml_float, toml_string};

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
    /// Settings of every run.
    pub fixed: Vec<Setting>,
    /// Swept settings, in file order.
    pub axes: Vec<Axis>,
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
            .enumerate()
            .map(|(index, pick)| {
                let values: Vec<(String, Scalar)> = self
                    .axes
                    .iter()
                    .zip(&pick)
                    .map(|(a, &i)| (a.name.clone(), a.values[i].clone()))
                    .collect();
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
        let _ = writeln!(o, "\n[fixed]");
        for s in &self.fixed {
            let _ = writeln!(o, "{} = {}", s.name, s.value.toml());
        }
        let _ = writeln!(o, "\n[axes]");
        for a in &self.axes {
            let vals: Vec<String> = a.values.iter().map(Scalar::toml).collect();
            let _ = writeln!(o, "{} = [{}]", a.name, vals.join(", "));
        }
        o
    }
}

/// Byte offsets of line starts, for offset → 1-based line.
pub(crate) struct LineIndex {
    starts: Vec<usize>,
}

impl LineIndex {
    pub(crate) fn new(text: &str) -> Self {
        LineIndex {
            starts: std::iter::once(0)
                .chain(text.match_indices('\n').map(|(i, _)| i + 1))
                .collect(),
        }
    }
    pub(crate) fn line(&self, span: &Range<usize>) -> usize {
        self.starts.partition_point(|&s| s <= span.start).max(1)
    }
}

fn describe(v: &DeValue<'_>) -> String {
    match v {
        DeValue::String(s) => format!("string {s:?}"),
        DeValue::Integer(i) => format!("integer {i}"),
        DeValue::Float(f) => format!("float {f}"),
        DeValue::Boolean(b) => format!("boolean {b}"),
        DeValue::Datetime(d) => format!("datetime {d}"),
        DeValue::Array(a) => format!("an array of {} values", a.len()),
        DeValue::Table(_) => "a table".to_string(),
    }
}

/// Entries in document order (the parsed map is sorted by key).
pub(crate) fn entries<'t, 'i>(t: &'t DeTable<'i>) -> Vec<(&'t Key<'i>, &'t Value<'i>)> {
    let mut v: Vec<_> = t.iter().collect();
    v.sort_by_key(|(k, _)| k.span().start);
    v
}

pub(crate) struct Reader<'a> {
    pub(crate) origin: &'a str,
    pub(crate) lines: LineIndex,
}

impl Reader<'_> {
    pub(crate) fn err(
        &self,
        key: &str,
        span: &Range<usize>,
        reason: impl Into<String>,
    ) -> SweepError {
        SweepError {
            origin: self.origin.to_string(),
            line: Some(self.lines.line(span)),
            key: Some(key.to_string()),
            reason: reason.into(),
        }
    }

    pub(crate) fn type_err(&self, key: &str, v: &Value<'_>, expected: &str) -> SweepError {
        self.err(
            key,
            &v.span(),
            format!("expected {expected}, found {}", describe(v.get_ref())),
        )
    }

    pub(crate) fn integer(&self, key: &str, v: &Value<'_>) -> Result<i128, SweepError> {
        let DeValue::Integer(i) = v.get_ref() else {
            return Err(self.type_err(key, v, "an integer"));
        };
        i128::from_str_radix(i.as_str(), i.radix())
            .map_err(|_| self.err(key, &v.span(), format!("the integer {i} is out of range")))
    }

    pub(crate) fn unsigned(&self, key: &str, v: &Value<'_>) -> Result<u64, SweepError> {
        if !matches!(v.get_ref(), DeValue::Integer(_)) {
            return Err(self.type_err(key, v, "a non-negative integer"));
        }
        let n = self.integer(key, v)?;
        u64::try_from(n).map_err(|_| {
            self.err(
                key,
                &v.span(),
                format!("must be an integer from 0 to {}, got {n}", u64::MAX),
            )
        })
    }

    pub(crate) fn count(&self, key: &str, v: &Value<'_>) -> Result<u64, SweepError> {
        if !matches!(v.get_ref(), DeValue::Integer(_)) {
            return Err(self.type_err(key, v, "a positive integer"));
        }
        let n = self.integer(key, v)?;
        if n < 1 || n > i128::from(MAX_RUNS) {
            return Err(self.err(
                key,
                &v.span(),
                format!("must be an integer from 1 to {MAX_RUNS}, got {n}"),
            ));
        }
        Ok(n as u64)
    }

    pub(crate) fn number(&self, key: &str, v: &Value<'_>) -> Result<f64, SweepError> {
        let x = match v.get_ref() {
            DeValue::Float(f) => f
                .as_str()
                .parse::<f64>()
                .map_err(|_| self.err(key, &v.span(), format!("cannot read the float {f}")))?,
            DeValue::Integer(_) => self.integer(key, v)? as f64,
            _ => return Err(self.type_err(key, v, "a number")),
        };
        if !x.is_finite() {
            return Err(self.err(key, &v.span(), format!("must be a finite number, got {x}")));
        }
        Ok(x)
    }

    pub(crate) fn string<'t>(&self, key: &str, v: &'t Value<'_>) -> Result<&'t str, SweepError> {
        match v.get_ref() {
            DeValue::String(s) => Ok(s.as_ref()),
            _ => Err(self.type_err(key, v, "a string")),
        }
    }

    pub(crate) fn choice<T: Copy>(
        &self,
        key: &str,
        v: &Value<'_>,
        options: &[(&str, T)],
    ) -> Result<T, SweepError> {
        let s = self.string(key, v)?;
        options
            .iter()
            .find(|(n, _)| *n == s)
            .map(|(_, t)| *t)
            .ok_or_else(|| {
                let names: Vec<&str> = options.iter().map(|(n, _)| *n).collect();
                self.err(
                    key,
                    &v.span(),
                    format!(
                        "unknown value {s:?} (expected one of: {})",
                        names.join(", ")
                    ),
                )
            })
    }

    pub(crate) fn scalar(
        &self,
        key: &str,
        kind: Kind,
        v: &Value<'_>,
    ) -> Result<Scalar, SweepError> {
        Ok(match kind {
            Kind::Method => {
                let methods: Vec<(&str, Method)> =
                    Method::ALL.iter().map(|m| (m.name(), *m)).collect();
                Scalar::Method(self.choice(key, v, &methods)?)
            }
            Kind::Count => Scalar::Count(self.count(key, v)?),
            Kind::Number => Scalar::Number(self.number(key, v)?),
        })
    }

    pub(crate) fn table<'t, 'i>(
        &self,
        key: &str,
        v: &'t Value<'i>,
    ) -> Result<Vec<(&'t Key<'i>, &'t Value<'i>)>, SweepError> {
        match v.get_ref() {
            DeValue::Table(t) => Ok(entries(t)),
            _ => Err(self.type_err(key, v, "a table")),
        }
    }

    pub(crate) fn setting_kind(&self, path: &str, k: &Key<'_>) -> Result<Kind, SweepError> {
        let name = k.get_ref().as_ref();
        kind_of(name).ok_or_else(|| {
            self.err(
                &format!("{path}.{name}"),
                &k.span(),
                format!("unknown setting `{name}` (known: {})", known_settings()),
            )
        })
    }

    /// An axis: a non-empty list of distinct values, or `{ from, to, count }` for numbers.
    pub(crate) fn axis(
        &self,
        key: &str,
        kind: Kind,
        v: &Value<'_>,
    ) -> Result<Vec<Scalar>, SweepError> {
        let values = match v.get_ref() {
            DeValue::Array(a) => {
                if a.is_empty() {
                    return Err(self.err(key, &v.span(), "an axis needs at least one value"));
                }
                a.iter()
                    .enumerate()
                    .map(|(i, item)| self.scalar(&format!("{key}[{i}]"), kind, item))
                    .collect::<Result<Vec<_>, _>>()?
            }
            DeValue::Table(t) if kind == Kind::Number => {
                let mut from = None;
                let mut to = None;
                let mut count = None;
                for (k, item) in entries(t) {
                    let sub = format!("{key}.{}", k.get_ref());
                    match k.get_ref().as_ref() {
                        "from" => from = Some(self.number(&sub, item)?),
                        "to" => to = Some(self.number(&sub, item)?),
                        "count" => count = Some(self.count(&sub, item)?),
                        other => {
                            return Err(self.err(
                                &sub,
                                &k.span(),
                                format!(
                                    "unknown key `{other}` in an axis range (allowed: from, to, count)"
                                ),
                            ));
                        }
                    }
                }
                let (Some(from), Some(to), Some(count)) = (from, to, count) else {
                    return Err(self.err(
                        key,
                        &v.span(),
                        "an axis range needs `from`, `to` and `count` (evenly spaced, both ends included)",
                    ));
                };
                if count > 1 && from == to {
                    return Err(self.err(
                        key,
                        &v.span(),
                        format!("from = to with count = {count} repeats one value"),
                    ));
                }
                if count == 1 && from != to {
                    return Err(self.err(
                        key,
                        &v.span(),
                        "count = 1 needs from = to (use a list for a single value)",
                    ));
                }
                if count > 100_000 {
                    return Err(self.err(key, &v.span(), "count must be at most 100000"));
                }
                (0..count)
                    .map(|i| {
                        let x = if count == 1 {
                            from
                        } else if i == count - 1 {
                            to
                        } else {
                            from + (to - from) * i as f64 / (count - 1) as f64
                        };
                        Scalar::Number(x)
                    })
                    .collect()
            }
            _ => {
                let expected = if kind == Kind::Number {
                    "a list of values or a range { from, to, count }"
                } else {
                    "a list of values"
                };
                return Err(self.type_err(key, v, expected));
            }
        };
        Ok(values)
    }
}

impl Reader<'_> {
    /// A `scenario` value: the built-in name or a file path, relative to `base_dir`.
    pub(crate) fn scenario_ref(
        &self,
        key: &str,
        v: &Value<'_>,
        base_dir: &Path,
    ) -> Result<ScenarioRef, SweepError> {
        let s = self.string(key, v)?;
        if s == BUILTIN {
            Ok(ScenarioRef::Builtin)
        } else if let Some(other) = s.strip_prefix("builtin:") {
            Err(self.err(
                key,
                &v.span(),
                format!("unknown built-in scenario `{other}` (known: {BUILTIN})"),
            ))
        } else if s.is_empty() {
            Err(self.err(key, &v.span(), "must not be empty"))
        } else {
            Ok(ScenarioRef::File {
                written: s.to_string(),
                path: base_dir.join(s),
            })
        }
    }
}

/// Parse a sweep file's text. `origin` names it in errors (and its file stem is the default
/// name); a relative `scenario` path is resolved against `base_dir`.
pub fn parse(text: &str, origin: &str, base_dir: &Path) -> Result<SweepFile, SweepError> {
    let lines = LineIndex::new(text);
    let doc = DeTable::parse(text).map_err(|e| SweepError {
        origin: origin.to_string(),
        line: e.span().map(|s| lines.line(&s)),
        key: None,
        reason: format!("invalid TOML: {}", e.message().trim_end()),
    })?;
    let r = Reader { origin, lines };
    let top = entries(doc.get_ref());
    let get = |name: &str| {
        top.iter()
            .find(|(k, _)| k.get_ref() == name)
            .map(|(_, v)| *v)
    };
    for (k, _) in &top {
        let name = k.get_ref().as_ref();
        if !TOP_KEYS.contains(&name) {
            return Err(r.err(
                name,
                &k.span(),
                format!(
                    "unknown key `{name}` at the top level (allowed: {})",
                    TOP_KEYS.join(", ")
                ),
            ));
        }
    }
    let top_err = |key: &str, reason: &str| SweepError {
        origin: origin.to_string(),
        line: None,
        key: Some(key.to_string()),
        reason: reason.to_string(),
    };
    let version = get("version")
        .ok_or_else(|| top_err("version", "missing required key: expected `version = 1`"))?;
    let v = r.unsigned("version", version)?;
    if v != SWEEP_VERSION {
        return Err(r.err(
            "version",
            &version.span(),
            format!("this build reads sweep files of version {SWEEP_VERSION}, not {v}"),
        ));
    }
    let name = match get("name") {
        Some(v) => {
            let s = r.string("name", v)?;
            if s.trim().is_empty() {
                return Err(r.err("name", &v.span(), "must not be empty"));
            }
            s.to_string()
        }
        None => Path::new(origin)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "sweep".into()),
    };
    let description = get("description")
        .map(|v| r.string("description", v).map(str::to_string))
        .transpose()?;
    let scenario = match get("scenario") {
        None => ScenarioRef::Builtin,
        Some(v) => {
            let s = r.string("scenario", v)?;
            if s == BUILTIN {
                ScenarioRef::Builtin
            } else if let Some(other) = s.strip_prefix("builtin:") {
                return Err(r.err(
                    "scenario",
                    &v.span(),
                    format!("unknown built-in scenario `{other}` (known: {BUILTIN})"),
                ));
            } else if s.is_empty() {
                return Err(r.err("scenario", &v.span(), "must not be empty"));
            } else {
                ScenarioRef::File {
                    written: s.to_string(),
                    path: base_dir.join(s),
                }
            }
        }
    };
    let mode = get("mode")
        .map(|v| r.choice("mode", v, &[("grid", Mode::Grid), ("zip", Mode::Zip)]))
        .transpose()?
        .unwrap_or(Mode::Grid);
    let seed = get("seed")
        .map(|v| r.unsigned("seed", v))
        .transpose()?
        .unwrap_or(0);
    let seeding = get("seeding")
        .map(|v| {
            r.choice(
                "seeding",
                v,
                &[
                    ("per-run", Seeding::PerRun),
                    ("per-replicate", Seeding::PerReplicate),
                ],
            )
        })
        .transpose()?
        .unwrap_or(Seeding::PerRun);

    let mut fixed = Vec::new();
    let mut fixed_lines = Vec::new();
    if let Some(t) = get("fixed") {
        for (k, v) in r.table("fixed", t)? {
            let kind = r.setting_kind("fixed", k)?;
            let name = k.get_ref().to_string();
            let key = format!("fixed.{name}");
            if name == "replicates" {
                return Err(r.err(
                    &key,
                    &k.span(),
                    "`replicates` is set at the top level (`replicates = N`) or swept in [axes]",
                ));
            }
            fixed.push(Setting {
                value: r.scalar(&key, kind, v)?,
                name,
            });
            fixed_lines.push(k.span());
        }
    }
    let mut axes = Vec::new();
    let mut axis_spans = Vec::new();
    if let Some(t) = get("axes") {
        for (k, v) in r.table("axes", t)? {
            let kind = r.setting_kind("axes", k)?;
            let name = k.get_ref().to_string();
            let key = format!("axes.{name}");
            if fixed.iter().any(|s| s.name == name) {
                return Err(r.err(
                    &key,
                    &k.span(),
                    format!("`{name}` is both fixed ([fixed]) and swept ([axes]); keep one"),
                ));
            }
            axes.push(Axis {
                values: r.axis(&key, kind, v)?,
                name,
            });
            axis_spans.push(k.span());
        }
    }
    let has_rep_axis = axes.iter().any(|a| a.name == "replicates");
    let replicates = match get("replicates") {
        Some(v) if has_rep_axis => {
            return Err(r.err(
                "replicates",
                &v.span(),
                "`replicates` is also an axis; keep one",
            ));
        }
        Some(v) => r.count("replicates", v)?,
        None => 1,
    };
    if let ScenarioRef::File { written, .. } = &scenario {
        let gap = axes
            .iter()
            .zip(&axis_spans)
            .find(|(a, _)| a.name == "gap")
            .map(|(_, s)| ("axes.gap", s.clone()))
            .or_else(|| {
                fixed
                    .iter()
                    .zip(&fixed_lines)
                    .find(|(s, _)| s.name == "gap")
                    .map(|(_, s)| ("fixed.gap", s.clone()))
            });
        if let Some((key, span)) = gap {
            return Err(r.err(
                key,
                &span,
                format!(
                    "`gap` is a parameter of the built-in narrow passage (scenario = \"{BUILTIN}\"), not of the scenario file {written}"
                ),
            ));
        }
    }
    match mode {
        Mode::Grid => {
            for (a, span) in axes.iter().zip(&axis_spans) {
                let mut seen = std::collections::HashMap::new();
                for (i, x) in a.values.iter().enumerate() {
                    if let Some(j) = seen.insert(x.label(), i) {
                        return Err(r.err(
                            &format!("axes.{}", a.name),
                            span,
                            format!(
                                "the value {} appears twice (positions {j} and {i}); each configuration must differ",
                                x.label()
                            ),
                        ));
                    }
                }
            }
        }
        Mode::Zip => check_zip(&r, &axes, &axis_spans)?,
    }
    let sweep = SweepFile {
        origin: origin.to_string(),
        name,
        description,
        scenario,
        mode,
        replicates,
        seed,
        seeding,
        fixed,
        axes,
    };
    // Count without building the list (a huge grid would not fit in memory).
    let mut configs: u128 = 1;
    for a in &sweep.axes {
        configs = match sweep.mode {
            Mode::Grid => configs.saturating_mul(a.values.len() as u128),
            Mode::Zip => a.values.len() as u128,
        };
    }
    let per = if has_rep_axis {
        sweep
            .axes
            .iter()
            .find(|a| a.name == "replicates")
            .map(|a| {
                a.values
                    .iter()
                    .filter_map(|v| match v {
                        Scalar::Count(n) => Some(*n as u128),
                        _ => None,
                    })
                    .max()
                    .unwrap_or(1)
            })
            .unwrap_or(1)
    } else {
        u128::from(replicates)
    };
    if configs.saturating_mul(per) > u128::from(MAX_RUNS) {
        return Err(SweepError {
            origin: origin.to_string(),
            line: None,
            key: Some("axes".into()),
            reason: format!(
                "{configs} configurations × up to {per} replicates is more than {MAX_RUNS} runs"
            ),
        });
    }
    Ok(sweep)
}

/// `mode = "zip"`: lists of equal length, and no two configurations alike.
fn check_zip(r: &Reader<'_>, axes: &[Axis], spans: &[Range<usize>]) -> Result<(), SweepError> {
    let Some(first) = axes.first() else {
        return Ok(());
    };
    for (a, span) in axes.iter().zip(spans).skip(1) {
        if a.values.len() != first.values.len() {
            return Err(r.err(
                &format!("axes.{}", a.name),
                span,
                format!(
                    "mode = \"zip\" needs lists of equal length: `{}` has {} values, `{}` has {}",
                    first.name,
                    first.values.len(),
                    a.name,
                    a.values.len()
                ),
            ));
        }
    }
    let tuple = |i: usize| {
        axes.iter()
            .map(|a| a.values[i].label())
            .collect::<Vec<_>>()
            .join("\u{1f}")
    };
    let mut seen = std::collections::HashMap::new();
    for i in 0..first.values.len() {
        if let Some(j) = seen.insert(tuple(i), i) {
            return Err(r.err(
                &format!("axes.{}", first.name),
                &spans[0],
                format!("configurations {j} and {i} are the same; each configuration must differ"),
            ));
        }
    }
    Ok(())
}

/// Read and parse the sweep file at `path`.
pub fn load(path: &Path) -> Result<SweepFile, SweepError> {
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| SweepError {
        origin: origin.clone(),
        line: None,
        key: None,
        reason: format!("cannot read the sweep file: {e}"),
    })?;
    let dir = path.parent().unwrap_or(Path::new("."));
    parse(&text, &origin, dir)
}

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

    /// The robust methods of issue 8 are sweep axis values like any other method.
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
}
