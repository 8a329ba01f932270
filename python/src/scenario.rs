//! `phaseswarm.Scenario`: a scenario file's content (a `ScenarioSpec`) and its resolved
//! scenario; the `with_*` methods return changed copies, re-resolved, with errors that still name
//! the file, line and key.

use crate::arrays::vec2_array;
use crate::{py_error, value_error};
use numpy::PyArray2;
use phaseswarm_core::faults::FaultValue;
use phaseswarm_core::{Method, ModelParams, Numerics};
use phaseswarm_scenario::{ScenarioError, ScenarioSpec};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use std::path::PathBuf;

/// A scenario: parameters, method, robots, obstacles, leader path, target, duration, seed.
#[pyclass(module = "phaseswarm", frozen)]
#[derive(Debug, Clone)]
pub struct Scenario {
    pub(crate) spec: ScenarioSpec,
    pub(crate) resolved: phaseswarm_core::Scenario,
}

/// `phaseswarm.ScenarioError` for `e`, with its `origin`, `line`, `key` and `reason`.
pub fn scenario_error(py: Python<'_>, e: &ScenarioError) -> PyErr {
    let attrs = [
        (
            "origin",
            e.origin
                .clone()
                .into_pyobject(py)
                .map(|o| o.into_any().unbind()),
        ),
        (
            "line",
            e.line.into_pyobject(py).map(|o| o.into_any().unbind()),
        ),
        (
            "key",
            e.key
                .clone()
                .into_pyobject(py)
                .map(|o| o.into_any().unbind()),
        ),
        (
            "reason",
            e.reason
                .clone()
                .into_pyobject(py)
                .map(|o| o.into_any().unbind()),
        ),
    ];
    let attrs: Vec<(&str, Py<PyAny>)> = attrs
        .into_iter()
        .filter_map(|(k, v)| v.ok().map(|v| (k, v)))
        .collect();
    py_error(py, "ScenarioError", e.to_string(), &attrs)
}

impl Scenario {
    /// Resolve `spec` (validation, jitter).
    pub fn from_spec(py: Python<'_>, spec: ScenarioSpec) -> PyResult<Scenario> {
        let resolved = spec.resolve().map_err(|e| scenario_error(py, &e))?;
        Ok(Scenario { spec, resolved })
    }

    /// A copy with `settings` made through the one setter ([`ScenarioSpec::set_value`]), then
    /// resolved. An error names the call (`origin`) and the setting's key; so does an error of
    /// the resolved scenario about a key set here (two parameters made inconsistent count as
    /// `params`).
    fn with_settings(
        &self,
        py: Python<'_>,
        call: &str,
        settings: impl IntoIterator<Item = (String, FaultValue)>,
    ) -> PyResult<Self> {
        let mut spec = self.spec.clone();
        let mut keys = Vec::new();
        for (key, value) in settings {
            let file_key = ScenarioSpec::file_key(&key);
            if let Err(reason) = spec.set_value(&key, value) {
                let mut e = ScenarioError::new(call, reason);
                e.key = Some(file_key);
                return Err(scenario_error(py, &e));
            }
            keys.push(file_key);
        }
        let resolved = spec.resolve().map_err(|mut e| {
            let ours = e.key.as_deref().is_some_and(|k| {
                keys.iter()
                    .any(|s| s == k || (s.starts_with("params.") && k.starts_with("params")))
            });
            if ours {
                e.origin = call.into();
                e.line = None;
            }
            scenario_error(py, &e)
        })?;
        Ok(Scenario { spec, resolved })
    }
}

/// Read a scenario from a file path or from TOML text.
#[pyfunction]
pub fn load_scenario(py: Python<'_>, source: &Bound<'_, PyAny>) -> PyResult<Scenario> {
    let spec = if let Ok(text) = source.cast::<PyString>() {
        let text: String = text.extract()?;
        let text = text.as_str();
        // TOML text has a newline or a `key = value`; anything else is a path.
        if text.contains('\n') || (text.contains('=') && !PathBuf::from(text).exists()) {
            phaseswarm_scenario::parse_spec(text, "<string>")
        } else {
            phaseswarm_scenario::load_spec(&PathBuf::from(text))
        }
    } else {
        let path: PathBuf = source.extract().map_err(|_| {
            pyo3::exceptions::PyTypeError::new_err(
                "load_scenario: expected a path (str or os.PathLike) or TOML text",
            )
        })?;
        phaseswarm_scenario::load_spec(&path)
    };
    let spec = spec.map_err(|e| scenario_error(py, &e))?;
    Scenario::from_spec(py, spec)
}

/// The built-in narrow passage (the paper's Fig. 5 scene, `scenarios/narrow-passage.toml`);
/// with `gap` (m) and `robots`, the scene `phaseswarm run --robots N --gap W` and a sweep's
/// `robots` and `gap` axes build: the paper's 16 m field up to 78 robots, a field grown with
/// the swarm beyond (duration max(200, 4·N) s).
#[pyfunction]
#[pyo3(signature = (gap = None, robots = None))]
pub fn narrow_passage(
    py: Python<'_>,
    gap: Option<f64>,
    robots: Option<usize>,
) -> PyResult<Scenario> {
    if gap.is_none() && robots.is_none() {
        return Scenario::from_spec(py, phaseswarm_scenario::builtin_narrow_passage_spec());
    }
    let scene = phaseswarm_core::scenes::passage(robots.unwrap_or(20), gap.unwrap_or(2.5))
        .map_err(|e| value_error(format!("narrow_passage: {e}")))?;
    Scenario::from_spec(py, ScenarioSpec::new(scene, 0.0))
}

/// The names of the methods.
#[pyfunction]
pub fn method_names() -> Vec<&'static str> {
    Method::ALL.iter().map(|m| m.name()).collect()
}

/// The names of the model parameters (as in scenario files' `[params]`).
#[pyfunction]
pub fn param_names() -> Vec<&'static str> {
    ModelParams::INFO.iter().map(|p| p.name).collect()
}

#[pymethods]
impl Scenario {
    /// A copy with model parameters changed, e.g. `with_params(gamma=3.0, r_s=0.7)` (names as
    /// in `param_names()` and `phaseswarm params`). An unknown name or a value out of range
    /// raises `ScenarioError` naming the call and the key.
    #[pyo3(signature = (**params))]
    fn with_params(&self, py: Python<'_>, params: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut settings = Vec::new();
        for (k, v) in params.into_iter().flat_map(|d| d.iter()) {
            let name: String = k.extract()?;
            let value = setting_value(py, "with_params", &name, &v)?;
            settings.push((name, value));
        }
        self.with_settings(py, "with_params", settings)
    }

    /// A copy with fault models changed (docs/faults.md), keys as in a scenario file's
    /// `[faults]` tables or the CLI's `--set faults.KEY=VALUE`: nested like the tables,
    /// `with_faults({"noise": {"model": "uniform", "position": 0.03}, "messages": {"loss": 0.1}})`,
    /// or dotted, `with_faults({"noise.model": "uniform", "failures.robots": [4, 7]})` (a leading
    /// `faults.` is allowed). Values: numbers, strings, booleans, lists of numbers; a wrong key
    /// or value raises `ScenarioError` naming the call and the key.
    fn with_faults(&self, py: Python<'_>, faults: &Bound<'_, PyDict>) -> PyResult<Self> {
        let mut flat = Vec::new();
        flatten_faults(py, faults, "", &mut flat)?;
        let settings = flat.into_iter().map(|(k, v)| (format!("faults.{k}"), v));
        self.with_settings(py, "with_faults", settings)
    }

    /// A copy with another method (`forces`, `cbf`, `cbf-cos`, `cbf-perturb`, `cbf-rhr`,
    /// `cbf-yield`, `cbf-robust`).
    fn with_method(&self, py: Python<'_>, method: &str) -> PyResult<Self> {
        let setting = ("method".to_string(), FaultValue::Text(method.into()));
        self.with_settings(py, "with_method", [setting])
    }

    /// A copy with another way of computing `exp` and `atan2`: `exact` (the default) or `fast`
    /// (fewer instructions, different bits; docs/fast-math.md).
    fn with_numerics(&self, py: Python<'_>, numerics: &str) -> PyResult<Self> {
        let setting = ("numerics".to_string(), FaultValue::Text(numerics.into()));
        self.with_settings(py, "with_numerics", [setting])
    }

    /// A copy with another leader: `"front"`, `"middle"` or `"back"` of the formation (along
    /// the path's first leg; the middle is the robot nearest the centroid), or a robot index.
    fn with_leader(&self, py: Python<'_>, leader: &Bound<'_, PyAny>) -> PyResult<Self> {
        let value = setting_value(py, "with_leader", "leader", leader)?;
        self.with_settings(py, "with_leader", [("leader".to_string(), value)])
    }

    /// A copy with another seed (jitter and perturbations).
    fn with_seed(&self, py: Python<'_>, seed: u64) -> PyResult<Self> {
        let mut spec = self.spec.clone();
        spec.base.seed = seed;
        Scenario::from_spec(py, spec)
    }

    /// A copy whose start positions are jittered by a uniform draw in ±`jitter` m per
    /// coordinate (seeded by the seed).
    fn with_jitter(&self, py: Python<'_>, jitter: f64) -> PyResult<Self> {
        let setting = ("jitter".to_string(), FaultValue::Number(jitter));
        self.with_settings(py, "with_jitter", [setting])
    }

    /// A copy with another simulated duration (s).
    fn with_duration(&self, py: Python<'_>, duration: f64) -> PyResult<Self> {
        let setting = ("duration".to_string(), FaultValue::Number(duration));
        self.with_settings(py, "with_duration", [setting])
    }

    /// The resolved scenario as a scenario file (TOML) that reads back exactly.
    fn to_toml(&self) -> String {
        phaseswarm_scenario::to_toml(&self.resolved)
    }

    /// Scenario name.
    #[getter]
    fn name(&self) -> String {
        self.resolved.name.clone()
    }
    /// Method name.
    #[getter]
    fn method(&self) -> &'static str {
        self.resolved.method.name()
    }
    /// How `exp` and `atan2` are computed (`exact` or `fast`).
    #[getter]
    fn numerics(&self) -> &'static str {
        self.resolved.numerics.name()
    }
    /// Seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.resolved.seed
    }
    /// Jitter amplitude (m).
    #[getter]
    fn jitter(&self) -> f64 {
        self.spec.jitter
    }
    /// Simulated duration (s).
    #[getter]
    fn duration(&self) -> f64 {
        self.resolved.duration
    }
    /// Control steps of the run (duration / Tc).
    #[getter]
    fn steps(&self) -> usize {
        self.resolved.steps()
    }
    /// Number of robots.
    #[getter]
    fn n_robots(&self) -> usize {
        self.resolved.robots.len()
    }
    /// Index of the leader.
    #[getter]
    fn leader(&self) -> usize {
        self.resolved.leader
    }
    /// Start positions, N × 2 (m), after jitter.
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        vec2_array(py, self.resolved.robots.iter().copied())
    }
    /// The leader's waypoints, K × 2 (m).
    #[getter]
    fn waypoints<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        vec2_array(py, self.resolved.waypoints.iter().copied())
    }
    /// Target point (m).
    #[getter]
    fn target(&self) -> (f64, f64) {
        (self.resolved.target.x, self.resolved.target.y)
    }
    /// Target radius (m).
    #[getter]
    fn target_radius(&self) -> f64 {
        self.resolved.target_radius
    }
    /// The model parameters by name (as in `[params]`).
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for info in ModelParams::INFO {
            d.set_item(info.name, self.resolved.params.get(info.name))?;
        }
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let mut s = format!(
            "Scenario(name={:?}, method={:?}, robots={}, seed={}, jitter={}, duration={}",
            self.resolved.name,
            self.resolved.method.name(),
            self.resolved.robots.len(),
            self.resolved.seed,
            self.spec.jitter,
            self.resolved.duration
        );
        // Parameters that differ from Table 1, and the fault keys set.
        let defaults = ModelParams::default();
        let changed: Vec<String> = ModelParams::INFO
            .iter()
            .filter_map(|p| {
                let v = self.resolved.params.get(p.name)?;
                (defaults.get(p.name) != Some(v)).then(|| format!("{}={v}", p.name))
            })
            .collect();
        if !changed.is_empty() {
            s.push_str(&format!(", params={{{}}}", changed.join(", ")));
        }
        if self.resolved.faults != phaseswarm_core::faults::Faults::default() {
            let text = phaseswarm_scenario::to_toml(&self.resolved);
            let keys = fault_lines(&text);
            s.push_str(&format!(", faults={{{}}}", keys.join(", ")));
        }
        if self.resolved.numerics != Numerics::default() {
            s.push_str(&format!(", numerics={:?}", self.resolved.numerics.name()));
        }
        s.push(')');
        s
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.resolved == other.resolved
    }
}

/// The `key = value` lines of the resolved file's `[faults.*]` tables, as `noise.position=0.03`.
fn fault_lines(toml: &str) -> Vec<String> {
    let mut table: Option<String> = None;
    let mut out = Vec::new();
    for line in toml.lines() {
        let line = line.split('#').next().unwrap_or("").trim();
        if let Some(name) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            table = name.strip_prefix("faults.").map(str::to_string);
            continue;
        }
        if let (Some(t), Some((k, v))) = (&table, line.split_once('=')) {
            out.push(format!("{t}.{}={}", k.trim(), v.trim()));
        }
    }
    out
}

/// The flat `(key, value)` pairs of a `with_faults` dict: nested dicts become dotted keys.
fn flatten_faults(
    py: Python<'_>,
    d: &Bound<'_, PyDict>,
    prefix: &str,
    out: &mut Vec<(String, FaultValue)>,
) -> PyResult<()> {
    for (k, v) in d.iter() {
        let key: String = k.extract().map_err(|_| {
            let mut e = ScenarioError::new("with_faults", format!("key {k}: not a string"));
            e.key = (!prefix.is_empty()).then(|| format!("faults.{prefix}"));
            scenario_error(py, &e)
        })?;
        let key = if prefix.is_empty() {
            key.strip_prefix("faults.").unwrap_or(&key).to_string()
        } else {
            format!("{prefix}.{key}")
        };
        if let Ok(sub) = v.cast::<PyDict>() {
            flatten_faults(py, sub, &key, out)?;
            continue;
        }
        let value = setting_value(py, "with_faults", &format!("faults.{key}"), &v)?;
        out.push((key, value));
    }
    Ok(())
}

/// A Python value as a setting's value: a boolean, a number, a string or a list of numbers; else
/// a `ScenarioError` naming the call and the key.
fn setting_value(
    py: Python<'_>,
    call: &str,
    key: &str,
    v: &Bound<'_, PyAny>,
) -> PyResult<FaultValue> {
    // bool before numbers: Python's True is also an int.
    if let Ok(b) = v.cast::<pyo3::types::PyBool>() {
        Ok(FaultValue::Bool(b.is_true()))
    } else if let Ok(x) = v.extract::<f64>() {
        Ok(FaultValue::Number(x))
    } else if let Ok(t) = v.extract::<String>() {
        Ok(FaultValue::Text(t))
    } else if let Ok(xs) = v.extract::<Vec<f64>>() {
        Ok(FaultValue::List(xs))
    } else {
        let mut e = ScenarioError::new(
            call,
            format!(
                "{v}: expected a number, a string, a boolean, a list of numbers{}",
                if key.starts_with("faults.") {
                    " or a dict of those"
                } else {
                    ""
                }
            ),
        );
        e.key = Some(ScenarioSpec::file_key(key));
        Err(scenario_error(py, &e))
    }
}

impl Scenario {
    /// The resolved scenario, with `stop_when_decided` replaced when given (`None`: as the
    /// scenario says, off unless its file sets `stop_when_decided = true`).
    pub(crate) fn with_stop(&self, stop_when_decided: Option<bool>) -> phaseswarm_core::Scenario {
        let mut s = self.resolved.clone();
        if let Some(stop) = stop_when_decided {
            s.stop_when_decided = stop;
        }
        s
    }
}
