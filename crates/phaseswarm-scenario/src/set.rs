//! [`ScenarioSpec::set`]: one setting by name and value, the one setter behind the CLI's
//! `--set NAME=VALUE` (and `--method`, `--jitter`), a sweep's settings and the Python binding's
//! `with_*` methods.

use crate::ScenarioSpec;
use phaseswarm_core::faults::FaultValue;
use phaseswarm_core::scenes::LeaderPlacement;
use phaseswarm_core::{Method, ModelParams, Numerics};

/// Why `gap`, `robots` and `noise`, settings of a sweep, are not keys of a scenario, and what to
/// use instead.
fn scene_setting_hint(key: &str) -> String {
    let instead = match key {
        "gap" => {
            "it builds the built-in narrow passage: use `run --gap W` (or a sweep's `gap` axis)"
        }
        "robots" => {
            "it builds the narrow passage for N robots: use `run --robots N` (or a sweep's `robots` axis)"
        }
        _ => {
            "it is a sweep's shorthand: set faults.noise.model=uniform and faults.noise.position, \
             faults.noise.velocity and faults.noise.obstacle (docs/faults.md)"
        }
    };
    format!("`{key}` is a sweep setting, not a key of a scenario; {instead}")
}

impl ScenarioSpec {
    /// Set `key` to the text `value` (a `--set` text: `true`/`false`, a number, else a name),
    /// as [`ScenarioSpec::set_value`] does.
    pub fn set(&mut self, key: &str, value: &str) -> Result<(), String> {
        self.set_value(key, FaultValue::parse(value))
    }

    /// Set `key` to `value`:
    /// - `faults.KEY` — a fault key (docs/faults.md), through `Faults::set`;
    /// - `method`, `numerics` — by name;
    /// - `duration` (s), `cruise_speed` (the leader's, m/s) — numbers > 0;
    /// - `jitter` (m) — a number ≥ 0;
    /// - `stop_when_decided` — `true` or `false`;
    /// - `leader` — the leader's place in the formation, `front`, `middle` or `back`
    ///   ([`LeaderPlacement`], found among the robots as they are now: set it after the robots),
    ///   or a robot index;
    /// - any model parameter by its symbol (`gamma`, `c`, `r_s`…), a number.
    ///
    /// The error is the reason, to be shown after the setting (`--set KEY=VALUE: reason`); the
    /// scenario is unchanged then. Whole-scenario rules (safety distances, the leader index in
    /// range) are checked by [`ScenarioSpec::resolve`].
    pub fn set_value(&mut self, key: &str, value: FaultValue) -> Result<(), String> {
        if let Some(fault) = key.strip_prefix("faults.") {
            return self
                .base
                .faults
                .set(fault, value)
                // The reason alone when it is about `key` (the caller names the setting).
                .map_err(|e| {
                    if e.key == key {
                        e.reason
                    } else {
                        e.to_string()
                    }
                });
        }
        match key {
            "method" => {
                self.base.method = Method::from_name(&text(&value)).ok_or_else(|| {
                    format!(
                        "unknown method \"{}\" (expected one of: {})",
                        text(&value),
                        Method::ALL.map(|m| m.name()).join(", ")
                    )
                })?;
            }
            "numerics" => {
                self.base.numerics = Numerics::from_name(&text(&value)).ok_or_else(|| {
                    format!(
                        "unknown numerics \"{}\" (expected one of: {})",
                        text(&value),
                        Numerics::ALL.map(|n| n.name()).join(", ")
                    )
                })?;
            }
            "duration" | "cruise_speed" => {
                let x = number(&value)?;
                if !(x.is_finite() && x > 0.0) {
                    return Err(format!("must be a finite number > 0, got {x}"));
                }
                if key == "duration" {
                    self.base.duration = x;
                } else {
                    self.base.cruise_speed = x;
                }
            }
            "jitter" => {
                let j = number(&value)?;
                if !(j.is_finite() && j >= 0.0) {
                    return Err(format!("must be a finite number >= 0, got {j}"));
                }
                self.jitter = j;
            }
            "stop_when_decided" => {
                self.base.stop_when_decided = match value {
                    FaultValue::Bool(b) => b,
                    v => return Err(format!("expected true or false, got \"{}\"", text(&v))),
                };
            }
            "leader" => {
                let placement = match &value {
                    FaultValue::Text(name) => LeaderPlacement::from_name(name),
                    _ => None,
                };
                self.base.leader = match (placement, &value) {
                    (Some(p), _) => p.leader(&self.base.robots, &self.base.waypoints).ok_or(
                        "the leader's place needs robots and a first path leg of non-zero length",
                    )?,
                    (None, FaultValue::Number(k)) if k.fract() == 0.0 && *k >= 0.0 => *k as usize,
                    (None, v) => {
                        return Err(format!(
                            "expected front, middle, back or a robot index, got \"{}\"",
                            text(v)
                        ));
                    }
                };
            }
            "gap" | "robots" | "noise" => return Err(scene_setting_hint(key)),
            _ => {
                let x = number(&value)?;
                self.base.params.set(key, x).map_err(|e| match e {
                    phaseswarm_core::params::ParamError::Unknown { .. } => {
                        match closest(key, ModelParams::INFO.iter().map(|p| p.name)) {
                            Some(s) => format!(
                                "unknown parameter `{key}`; did you mean `{s}`? (known: {})",
                                ModelParams::known_names()
                            ),
                            None => e.to_string(),
                        }
                    }
                    _ => e.to_string(),
                })?;
            }
        }
        Ok(())
    }

    /// The key path, in the scenario file's terms, of the setting `key` of
    /// [`ScenarioSpec::set_value`]: `params.gamma` for `gamma`, `leader.cruise_speed`,
    /// `robots.jitter`, `leader.index`, `faults.noise.position` as it is, and `params.NAME` for
    /// any other name (read as a model parameter, known or not); what errors of the setting name.
    pub fn file_key(key: &str) -> String {
        match key {
            "cruise_speed" => "leader.cruise_speed".into(),
            "jitter" => "robots.jitter".into(),
            "leader" => "leader.index".into(),
            // The settings a sweep knows besides the model parameters, and the fault keys.
            k if k.starts_with("faults.")
                || k == "stop_when_decided"
                || crate::sweep::SETTINGS.iter().any(|(name, _, _)| *name == k) =>
            {
                k.into()
            }
            // Everything else is read as a model parameter, known or not.
            k => format!("params.{k}"),
        }
    }
}

/// The value as text, for names and messages: a name as it is, a number in its shortest form.
fn text(value: &FaultValue) -> String {
    match value {
        FaultValue::Number(x) => format!("{x}"),
        FaultValue::Text(s) => s.clone(),
        FaultValue::Bool(b) => b.to_string(),
        FaultValue::List(xs) => format!("{xs:?}"),
    }
}

/// The number of a numeric setting.
fn number(value: &FaultValue) -> Result<f64, String> {
    match value {
        FaultValue::Number(x) => Ok(*x),
        v => Err(format!("`{}` is not a number", text(v))),
    }
}

/// The candidate closest to `name` by edit distance, when it is close (at most 2 edits, and
/// fewer than half of `name`'s length).
fn closest<'a>(name: &str, candidates: impl Iterator<Item = &'a str>) -> Option<&'a str> {
    let dist = |a: &str, b: &str| {
        let (a, b): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
        let mut prev: Vec<usize> = (0..=b.len()).collect();
        for (i, ca) in a.iter().enumerate() {
            let mut cur = vec![i + 1; b.len() + 1];
            for (j, cb) in b.iter().enumerate() {
                cur[j + 1] = (prev[j] + usize::from(ca != cb))
                    .min(prev[j + 1] + 1)
                    .min(cur[j] + 1);
            }
            prev = cur;
        }
        prev[b.len()]
    };
    let lower = name.to_lowercase();
    candidates
        .map(|c| (dist(&lower, &c.to_lowercase()), c))
        .filter(|&(d, _)| d <= 2 && 2 * d < name.chars().count())
        .min_by_key(|&(d, _)| d)
        .map(|(_, c)| c)
}

#[cfg(test)]
mod tests {
    use crate::{ScenarioSpec, builtin_narrow_passage_spec};

    #[test]
    fn every_kind_of_key() {
        let mut s = builtin_narrow_passage_spec();
        s.set("gamma", "2.5").unwrap();
        assert_eq!(s.base.params.gamma, 2.5);
        s.set("faults.noise.position", "0.02").unwrap();
        assert_eq!(s.base.faults.noise.position, 0.02);
        s.set("method", "cbf-robust").unwrap();
        assert_eq!(s.base.method, phaseswarm_core::Method::CbfRobust);
        s.set("numerics", "fast").unwrap();
        assert_eq!(s.base.numerics, phaseswarm_core::Numerics::Fast);
        s.set("leader", "back").unwrap();
        assert_eq!(s.base.robots[s.base.leader].x, 0.535898);
        s.set("leader", "3").unwrap();
        s.set("jitter", "0.25").unwrap();
        assert_eq!(s.jitter, 0.25);
        s.set("duration", "12.5").unwrap();
        s.set("cruise_speed", "0.2").unwrap();
        assert_eq!((s.base.duration, s.base.cruise_speed), (12.5, 0.2));
        assert_eq!(s.base.leader, 3);
        let before = s.clone();
        for (k, v, why) in [
            ("gamma", "x", "`x` is not a number"),
            ("method", "cbf-magic", "unknown method \"cbf-magic\""),
            ("numerics", "slow", "unknown numerics \"slow\""),
            (
                "leader",
                "left",
                "expected front, middle, back or a robot index",
            ),
            ("duration", "-1", "must be a finite number > 0"),
        ] {
            let e = s.set(k, v).unwrap_err();
            assert!(e.starts_with(why), "{k}={v}: {e}");
        }
        assert!(s.set("no_such_parameter", "1").is_err());
        for (k, hint) in [
            ("gap", "run --gap W"),
            ("robots", "run --robots N"),
            ("noise", "faults.noise.model=uniform"),
        ] {
            let e = s.set(k, "3").unwrap_err();
            assert!(
                e.starts_with(&format!("`{k}` is a sweep setting")) && e.contains(hint),
                "{e}"
            );
        }
        let e = s.set("gama", "1").unwrap_err();
        assert!(
            e.starts_with("unknown parameter `gama`; did you mean `gamma`?"),
            "{e}"
        );
        let e = s.set("faults.noise.model", "pink").unwrap_err();
        assert!(e.starts_with("expected \"none\""), "{e}");
        assert!(s.set("jitter", "-0.1").is_err());
        assert_eq!(ScenarioSpec::file_key("gamma"), "params.gamma");
        assert_eq!(ScenarioSpec::file_key("nope"), "params.nope");
        assert_eq!(ScenarioSpec::file_key("method"), "method");
        assert_eq!(
            ScenarioSpec::file_key("faults.noise.model"),
            "faults.noise.model"
        );
        assert!(s.set("faults.noise.bogus", "1").is_err());
        assert_eq!(s, before, "a failed setting leaves the spec as it was");
    }
}
