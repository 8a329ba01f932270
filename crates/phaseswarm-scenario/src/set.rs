//! [`ScenarioSpec::set`]: one setting by name and text value, the one setter behind the CLI's
//! `--set NAME=VALUE`, a sweep's settings and the Python binding.

use crate::ScenarioSpec;
use phaseswarm_core::faults::FaultValue;
use phaseswarm_core::scenes::LeaderPlacement;
use phaseswarm_core::{Method, Numerics};

impl ScenarioSpec {
    /// Set `key` to the text `value`:
    /// - `faults.KEY` — a fault key (docs/faults.md), through `Faults::set`;
    /// - `method`, `numerics` — by name;
    /// - `duration` (s), `cruise_speed` (the leader's, m/s) — numbers > 0;
    /// - `stop_when_decided` — `true` or `false`;
    /// - `leader` — the leader's place in the formation, `front`, `middle` or `back`
    ///   ([`LeaderPlacement`], found among the robots as they are now: set it after the robots),
    ///   or a robot index;
    /// - any model parameter by its symbol (`gamma`, `c`, `r_s`…), a number.
    ///
    /// The error is the reason, to be shown after the setting (`--set KEY=VALUE: reason`); the
    /// scenario is unchanged then. Whole-scenario rules (safety distances, the leader index in
    /// range) are checked by [`ScenarioSpec::resolve`].
    pub fn set(&mut self, key: &str, value: &str) -> Result<(), String> {
        let v = value.trim();
        if let Some(fault) = key.strip_prefix("faults.") {
            return self
                .base
                .faults
                .set(fault, FaultValue::parse(value))
                .map_err(|e| e.to_string());
        }
        match key {
            "method" => {
                self.base.method = Method::from_name(v).ok_or_else(|| {
                    format!(
                        "unknown method \"{v}\" (expected one of: {})",
                        Method::ALL.map(|m| m.name()).join(", ")
                    )
                })?;
            }
            "numerics" => {
                self.base.numerics = Numerics::from_name(v).ok_or_else(|| {
                    format!(
                        "unknown numerics \"{v}\" (expected one of: {})",
                        Numerics::ALL.map(|n| n.name()).join(", ")
                    )
                })?;
            }
            "duration" | "cruise_speed" => {
                let x: f64 = v
                    .parse()
                    .map_err(|_| format!("`{value}` is not a number"))?;
                if !(x.is_finite() && x > 0.0) {
                    return Err(format!("must be a finite number > 0, got {x}"));
                }
                if key == "duration" {
                    self.base.duration = x;
                } else {
                    self.base.cruise_speed = x;
                }
            }
            "stop_when_decided" => {
                self.base.stop_when_decided = match v {
                    "true" => true,
                    "false" => false,
                    _ => return Err(format!("expected true or false, got \"{v}\"")),
                };
            }
            "leader" => {
                self.base.leader = match (LeaderPlacement::from_name(v), v.parse::<usize>()) {
                    (Some(p), _) => p.leader(&self.base.robots, &self.base.waypoints).ok_or(
                        "the leader's place needs robots and a first path leg of non-zero length",
                    )?,
                    (None, Ok(k)) => k,
                    (None, Err(_)) => {
                        return Err(format!(
                            "expected front, middle, back or a robot index, got \"{v}\""
                        ));
                    }
                };
            }
            _ => {
                let number: f64 = v
                    .parse()
                    .map_err(|_| format!("`{value}` is not a number"))?;
                self.base
                    .params
                    .set(key, number)
                    .map_err(|e| e.to_string())?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use crate::builtin_narrow_passage_spec;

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
        assert!(s.set("faults.noise.bogus", "1").is_err());
        assert_eq!(s, before, "a failed setting leaves the spec as it was");
    }
}
