//! Reading a sweep file: the sweep-specific getters of the shared [`Reader`] (counts, settings,
//! axes, the scenario reference) and [`parse`].

use super::*;
use crate::reader::{Document, Reader, Value, entries};
use phaseswarm_core::scenes::LeaderPlacement;
use std::ops::Range;
use toml::de::DeValue;

/// A setting's name, the span of its key, and its value.
pub type NamedValue<'t, 'i> = (String, Range<usize>, &'t Value<'i>);

/// Sweep-specific getters (also used by tune files).
impl Reader<'_> {
    /// A count of runs or robots: an integer from 1 to [`MAX_RUNS`].
    pub fn count(&self, key: &str, v: &Value<'_>) -> Result<u64, SweepError> {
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

    /// A setting's value of the given kind.
    pub fn scalar(&self, key: &str, kind: Kind, v: &Value<'_>) -> Result<Scalar, SweepError> {
        Ok(match kind {
            Kind::Method => {
                let methods: Vec<(&str, Method)> =
                    Method::ALL.iter().map(|m| (m.name(), *m)).collect();
                Scalar::Method(self.choice(key, v, "value", &methods)?)
            }
            Kind::Numerics => {
                let options = Numerics::ALL.map(|n| (n.name(), n));
                Scalar::Text(self.choice(key, v, "value", &options)?.name().to_string())
            }
            Kind::Count => Scalar::Count(self.count(key, v)?),
            Kind::Leader => match v.get_ref() {
                DeValue::Integer(_) => {
                    let k = self.integer(key, v)?;
                    let k = u64::try_from(k).map_err(|_| {
                        self.err(key, &v.span(), format!("a robot index is ≥ 0, got {k}"))
                    })?;
                    Scalar::Count(k)
                }
                _ => {
                    let options = LeaderPlacement::ALL.map(|p| (p.name(), p));
                    Scalar::Text(
                        self.choice(key, v, "placement", &options)?
                            .name()
                            .to_string(),
                    )
                }
            },
            Kind::Number => Scalar::Number(self.finite_number(key, v)?),
            Kind::Fault => match v.get_ref() {
                DeValue::String(s) => Scalar::Text(s.to_string()),
                DeValue::Boolean(b) => Scalar::Bool(*b),
                DeValue::Float(_) | DeValue::Integer(_) => Scalar::Number(self.number(key, v)?),
                _ => return Err(self.type_err(key, v, "a number, a string or true/false")),
            },
        })
    }

    /// The settings of a `[fixed]` or `[axes]` table, fault keys flattened: `faults.noise.x`
    /// written as a dotted key (nested tables in TOML) or as one quoted key gives the setting
    /// `faults.noise.x`.
    pub fn settings<'t, 'i>(
        &self,
        path: &str,
        t: &'t Value<'i>,
    ) -> Result<Vec<NamedValue<'t, 'i>>, SweepError> {
        fn flatten<'t, 'i>(
            name: String,
            span: Range<usize>,
            v: &'t Value<'i>,
            out: &mut Vec<NamedValue<'t, 'i>>,
        ) {
            if kind_of(&name).is_none()
                && (name == "faults" || name.starts_with("faults."))
                && let DeValue::Table(t) = v.get_ref()
            {
                for (k, item) in entries(t) {
                    flatten(format!("{name}.{}", k.get_ref()), k.span(), item, out);
                }
                return;
            }
            out.push((name, span, v));
        }
        let mut out = Vec::new();
        for (k, v) in self.table(path, t)? {
            flatten(k.get_ref().to_string(), k.span(), v, &mut out);
        }
        Ok(out)
    }

    /// The kind of the setting `name` (its key at `span`), or an error listing the known
    /// settings.
    pub fn setting_kind(
        &self,
        path: &str,
        name: &str,
        span: &Range<usize>,
    ) -> Result<Kind, SweepError> {
        kind_of(name).ok_or_else(|| {
            self.err(
                &format!("{path}.{name}"),
                span,
                format!("unknown setting `{name}` (known: {})", known_settings()),
            )
        })
    }

    /// An axis: a non-empty list of distinct values, or `{ from, to, count }` for numbers.
    pub fn axis(&self, key: &str, kind: Kind, v: &Value<'_>) -> Result<Vec<Scalar>, SweepError> {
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
                        "from" => from = Some(self.finite_number(&sub, item)?),
                        "to" => to = Some(self.finite_number(&sub, item)?),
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
    /// The `[fixed]` table: the settings of every run, each with the span of its key;
    /// `replicates` is refused with the message `replicates`.
    pub fn fixed(
        &self,
        t: &Value<'_>,
        replicates: &str,
    ) -> Result<Vec<(Setting, Range<usize>)>, SweepError> {
        let mut fixed = Vec::new();
        for (name, span, v) in self.settings("fixed", t)? {
            let kind = self.setting_kind("fixed", &name, &span)?;
            let key = format!("fixed.{name}");
            if name == "replicates" {
                return Err(self.err(&key, &span, replicates));
            }
            let value = self.scalar(&key, kind, v)?;
            fixed.push((Setting { value, name }, span));
        }
        Ok(fixed)
    }

    /// A `scenario` value: the built-in name or a file path, relative to `base_dir`.
    pub fn scenario_ref(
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
    let doc = Document::parse(text, origin, TOP_KEYS)?;
    let r = &doc.reader;
    let get = |name: &str| doc.get(name);
    doc.version("sweep", SWEEP_VERSION)?;
    let name = doc.name("sweep")?;
    let description = doc.optional_string("description")?;
    let scenario = match get("scenario") {
        None => ScenarioRef::Builtin,
        Some(v) => r.scenario_ref("scenario", v, base_dir)?,
    };
    let mode = get("mode")
        .map(|v| {
            r.choice(
                "mode",
                v,
                "value",
                &[("grid", Mode::Grid), ("zip", Mode::Zip)],
            )
        })
        .transpose()?
        .unwrap_or(Mode::Grid);
    let seed = doc.unsigned_or("seed", 0)?;
    let seeding = get("seeding")
        .map(|v| {
            r.choice(
                "seeding",
                v,
                "value",
                &[
                    ("per-run", Seeding::PerRun),
                    ("per-replicate", Seeding::PerReplicate),
                ],
            )
        })
        .transpose()?
        .unwrap_or(Seeding::PerRun);
    let stop_when_decided = get("stop_when_decided")
        .map(|v| r.boolean("stop_when_decided", v))
        .transpose()?
        .unwrap_or(DEFAULT_STOP_WHEN_DECIDED);

    let (fixed, fixed_lines): (Vec<Setting>, Vec<Range<usize>>) = match get("fixed") {
        Some(t) => r
            .fixed(
                t,
                "`replicates` is set at the top level (`replicates = N`) or swept in [axes]",
            )?
            .into_iter()
            .unzip(),
        None => (Vec::new(), Vec::new()),
    };
    let (axes, axis_spans) = read_axes(r, get("axes"), &fixed)?;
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
    check_gap(r, &scenario, &axes, &axis_spans, &fixed, &fixed_lines)?;
    match mode {
        Mode::Grid => check_grid(r, &axes, &axis_spans)?,
        Mode::Zip => check_zip(r, &axes, &axis_spans)?,
    }
    let exclude = read_exclude(r, get("exclude"), &axes, mode)?;
    let sweep = SweepFile {
        origin: origin.to_string(),
        name,
        description,
        scenario,
        mode,
        replicates,
        seed,
        seeding,
        stop_when_decided,
        fixed,
        axes,
        exclude,
    };
    check_size(&sweep, has_rep_axis)?;
    if !sweep.exclude.is_empty() && sweep.combinations().is_empty() {
        return Err(r.top_err(
            "exclude",
            "the [[exclude]] entries leave out every configuration",
        ));
    }
    Ok(sweep)
}

/// The `[axes]` table, in file order, each with the span of its key; a setting may not be both
/// fixed and swept.
fn read_axes(
    r: &Reader<'_>,
    t: Option<&Value<'_>>,
    fixed: &[Setting],
) -> Result<(Vec<Axis>, Vec<Range<usize>>), SweepError> {
    let mut axes = Vec::new();
    let mut axis_spans = Vec::new();
    if let Some(t) = t {
        for (name, span, v) in r.settings("axes", t)? {
            let kind = r.setting_kind("axes", &name, &span)?;
            let key = format!("axes.{name}");
            if fixed.iter().any(|s| s.name == name) {
                return Err(r.err(
                    &key,
                    &span,
                    format!("`{name}` is both fixed ([fixed]) and swept ([axes]); keep one"),
                ));
            }
            axes.push(Axis {
                values: r.axis(&key, kind, v)?,
                name,
            });
            axis_spans.push(span);
        }
    }
    Ok((axes, axis_spans))
}

/// The `[[exclude]]` entries (grid mode only): each a table of axis names, each with one value
/// or a list of values, every value one of that axis's values.
fn read_exclude(
    r: &Reader<'_>,
    t: Option<&Value<'_>>,
    axes: &[Axis],
    mode: Mode,
) -> Result<Vec<Exclusion>, SweepError> {
    let Some(t) = t else {
        return Ok(Vec::new());
    };
    let DeValue::Array(items) = t.get_ref() else {
        return Err(r.type_err(
            "exclude",
            t,
            "a list of tables ([[exclude]] entries, each naming axis values)",
        ));
    };
    if mode == Mode::Zip {
        return Err(r.err(
            "exclude",
            &t.span(),
            "[[exclude]] leaves configurations out of a grid; in mode = \"zip\" leave them out of the lists",
        ));
    }
    let names = || {
        axes.iter()
            .map(|a| a.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut out = Vec::new();
    for (i, item) in items.iter().enumerate() {
        let path = format!("exclude[{i}]");
        let entries = r.settings(&path, item)?;
        if entries.is_empty() {
            return Err(r.err(
                &path,
                &item.span(),
                format!(
                    "an [[exclude]] entry names at least one axis (axes: {})",
                    names()
                ),
            ));
        }
        let mut values: Vec<(String, Vec<Scalar>)> = Vec::new();
        for (name, span, v) in entries {
            let key = format!("{path}.{name}");
            let Some(axis) = axes.iter().find(|a| a.name == name) else {
                return Err(r.err(
                    &key,
                    &span,
                    format!("`{name}` is not an axis of this sweep (axes: {})", names()),
                ));
            };
            let kind = r.setting_kind(&path, &name, &span)?;
            let given: Vec<Scalar> = match v.get_ref() {
                DeValue::Array(a) if !a.is_empty() => a
                    .iter()
                    .enumerate()
                    .map(|(j, x)| r.scalar(&format!("{key}[{j}]"), kind, x))
                    .collect::<Result<_, _>>()?,
                DeValue::Array(_) => {
                    return Err(r.err(&key, &v.span(), "needs at least one value"));
                }
                _ => vec![r.scalar(&key, kind, v)?],
            };
            for g in &given {
                if !axis.values.iter().any(|a| a.label() == g.label()) {
                    let vals: Vec<String> = axis.values.iter().map(Scalar::label).collect();
                    return Err(r.err(
                        &key,
                        &v.span(),
                        format!(
                            "{} is not a value of the axis `{name}` (its values: {})",
                            g.label(),
                            vals.join(", ")
                        ),
                    ));
                }
            }
            values.push((name, given));
        }
        out.push(Exclusion { values });
    }
    Ok(out)
}

/// `gap` is a setting of the built-in narrow passage only.
fn check_gap(
    r: &Reader<'_>,
    scenario: &ScenarioRef,
    axes: &[Axis],
    axis_spans: &[Range<usize>],
    fixed: &[Setting],
    fixed_lines: &[Range<usize>],
) -> Result<(), SweepError> {
    if let ScenarioRef::File { written, .. } = scenario {
        let gap = axes
            .iter()
            .zip(axis_spans)
            .find(|(a, _)| a.name == "gap")
            .map(|(_, s)| ("axes.gap", s.clone()))
            .or_else(|| {
                fixed
                    .iter()
                    .zip(fixed_lines)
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
    Ok(())
}

/// `mode = "grid"`: no value twice in one axis.
fn check_grid(r: &Reader<'_>, axes: &[Axis], spans: &[Range<usize>]) -> Result<(), SweepError> {
    for (a, span) in axes.iter().zip(spans) {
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
    Ok(())
}

/// At most [`MAX_RUNS`] runs, counted without building the list (a huge grid would not fit in
/// memory).
fn check_size(sweep: &SweepFile, has_rep_axis: bool) -> Result<(), SweepError> {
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
        u128::from(sweep.replicates)
    };
    if configs.saturating_mul(per) > u128::from(MAX_RUNS) {
        return Err(SweepError {
            origin: sweep.origin.clone(),
            line: None,
            key: Some("axes".into()),
            reason: format!(
                "{configs} configurations × up to {per} replicates is more than {MAX_RUNS} runs"
            ),
        });
    }
    Ok(())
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
