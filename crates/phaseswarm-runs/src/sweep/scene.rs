//! The scenario of one configuration: the base scenario with the configuration's settings.
//!
//! The built-in narrow passage takes two geometry settings of its own, `gap` (the gap width) and
//! `robots`: together they build [`phaseswarm_core::scenes::passage`], the scene
//! `phaseswarm run --robots N --gap W` builds too (the paper's field up to 78 robots, a grown one
//! beyond). A scenario file takes `robots` as "the first N robots of the file".

use super::file::{Combination, Scalar, ScenarioRef, SweepFile};
use phaseswarm_core::faults::FaultValue;
use phaseswarm_scenario::ScenarioSpec;

/// The built-in narrow passage's gap width (m).
pub const DEFAULT_GAP: f64 = 2.5;

/// The built-in narrow passage for `n` robots (20 when `None`) with a gap of `gap` m:
/// [`phaseswarm_core::scenes::passage`], its error as `key: reason`.
pub fn builtin_passage(n: Option<usize>, gap: f64) -> Result<ScenarioSpec, String> {
    phaseswarm_core::scenes::passage(n.unwrap_or(20), gap)
        .map(|s| ScenarioSpec::new(s, 0.0))
        .map_err(|e| e.to_string())
}

/// The base scenario of a sweep, loaded once.
#[derive(Debug, Clone)]
pub enum Base {
    /// The built-in narrow passage.
    Builtin,
    /// A scenario file.
    File(Box<ScenarioSpec>),
}

impl Base {
    /// Load the base scenario a sweep names (a scenario file's errors are bad input).
    pub fn load(sweep: &SweepFile) -> Result<Base, String> {
        match &sweep.scenario {
            ScenarioRef::Builtin => Ok(Base::Builtin),
            ScenarioRef::File { path, .. } => phaseswarm_scenario::load_spec(path)
                .map(|s| Base::File(Box::new(s)))
                .map_err(|e| e.to_string()),
        }
    }
}

fn number(name: &str, v: &Scalar) -> Result<f64, String> {
    v.number()
        .ok_or_else(|| format!("{name}: expected a number, got {}", v.label()))
}

/// The scenario of configuration `c` before jitter (its `jitter` set, `base.seed` 0), or why it
/// cannot be built: a value the model rejects, reported as `key: reason`.
pub fn configuration_spec(
    sweep: &SweepFile,
    base: &Base,
    c: &Combination,
) -> Result<ScenarioSpec, String> {
    let value = |name: &str| sweep.value(c, name);
    let robots = match value("robots") {
        None => None,
        Some(Scalar::Count(n)) => {
            Some(usize::try_from(*n).map_err(|_| format!("robots: {n} is too many"))?)
        }
        Some(v) => return Err(format!("robots: expected a count, got {}", v.label())),
    };
    let mut spec = match base {
        Base::Builtin => {
            let gap = match value("gap") {
                Some(v) => number("gap", v)?,
                None => DEFAULT_GAP,
            };
            builtin_passage(robots, gap)?
        }
        Base::File(s) => (**s).clone(),
    };
    // The sweep decides whether its runs end once they have arrived and stayed.
    spec.base.stop_when_decided = sweep.stop_when_decided;
    // Settings in a fixed order, so that the first error reported does not depend on the file,
    // each through the one setter.
    let set = |spec: &mut ScenarioSpec, name: &str, v: &Scalar| {
        spec.set_value(name, v.fault_value())
            .map_err(|e| format!("{name}: {e}"))
    };
    for name in ["method", "numerics"] {
        if let Some(v) = value(name) {
            set(&mut spec, name, v)?;
        }
    }
    if let (Some(n), Base::File(_)) = (robots, base) {
        let have = spec.base.robots.len();
        if n > have {
            return Err(format!(
                "robots: the scenario file has {have} robots; a sweep can take the first N of them, not {n}"
            ));
        }
        if spec.base.leader >= n {
            return Err(format!(
                "robots: the leader is robot {} of the scenario file; keeping {n} robots would drop it",
                spec.base.leader
            ));
        }
        spec.base.robots.truncate(n);
    }
    // The leader's place is found among the robots kept.
    for name in ["leader", "cruise_speed", "duration"] {
        if let Some(v) = value(name) {
            set(&mut spec, name, v)?;
        }
    }
    let mut names: Vec<&str> = c.values.iter().map(|(n, _)| n.as_str()).collect();
    names.extend(sweep.fixed.iter().map(|s| s.name.as_str()));
    for p in phaseswarm_core::ModelParams::INFO {
        if names.contains(&p.name) {
            set(&mut spec, p.name, value(p.name).expect("listed"))?;
        }
    }
    // `noise`: one uniform bound for every sensing channel, before the explicit fault keys
    // (which win).
    if let Some(v) = value("noise") {
        let d = number("noise", v)?;
        let set_noise = |spec: &mut ScenarioSpec, key: &str, v: FaultValue| {
            spec.set_value(key, v)
                .map_err(|e| format!("noise: {key}: {e}"))
        };
        for key in [
            "faults.noise.position",
            "faults.noise.velocity",
            "faults.noise.obstacle",
        ] {
            set_noise(&mut spec, key, FaultValue::Number(d))?;
        }
        if d > 0.0 && spec.base.faults.noise.model.name() == "none" {
            set_noise(
                &mut spec,
                "faults.noise.model",
                FaultValue::Text("uniform".into()),
            )?;
        }
    }
    // Fault keys (`faults.noise.position`).
    for name in &names {
        if name.starts_with("faults.") {
            set(&mut spec, name, value(name).expect("listed"))?;
        }
    }
    if let Some(v) = value("jitter") {
        set(&mut spec, "jitter", v)?;
    }
    spec.base.seed = 0;
    // The layout before jitter must be valid; the jitter is drawn per run.
    let mut unjittered = spec.clone();
    unjittered.jitter = 0.0;
    unjittered.resolve().map_err(|e| match e.key {
        Some(k) => format!("{k}: {}", e.reason),
        None => e.reason,
    })?;
    Ok(spec)
}

/// The scenario file of a configuration: [`phaseswarm_scenario::to_toml`] of its scenario
/// with its jitter, so that `phaseswarm run FILE --seed S` repeats the run with seed `S`.
pub fn configuration_file(spec: &ScenarioSpec, header: &str) -> String {
    let body = phaseswarm_scenario::to_toml(&spec.base);
    let body = body.replacen(
        "\njitter = 0.0\n",
        &format!("\njitter = {:?}\n", spec.jitter),
        1,
    );
    let mut out = String::new();
    for line in header.lines() {
        out.push_str("# ");
        out.push_str(line);
        out.push('\n');
    }
    out.push_str(&body);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_robots_axis_builds_core_layouts() {
        // The layouts themselves are tested in phaseswarm_core::scenes.
        let spec = |n: Option<usize>, gap: f64| builtin_passage(n, gap).map(|s| s.base);
        assert_eq!(
            spec(None, 2.5).unwrap(),
            phaseswarm_core::scenes::narrow_passage()
        );
        assert_eq!(
            spec(Some(300), 2.0).unwrap(),
            phaseswarm_core::scenes::passage(300, 2.0).unwrap()
        );
        assert_eq!(
            spec(Some(0), 2.5).unwrap_err(),
            "robots: at least one robot is needed"
        );
        assert!(
            spec(Some(20), 16.0)
                .unwrap_err()
                .starts_with("gap: must be between 0 and 16 m")
        );
    }

    #[test]
    fn configuration_files_repeat_the_configuration() {
        let sweep = super::super::file::parse(
            "version = 1\n[fixed]\njitter = 0.1\ngamma = 3\n[axes]\ngap = [2.0]\nrobots = [12]\n",
            "s.toml",
            std::path::Path::new("."),
        )
        .unwrap();
        let c = &sweep.combinations()[0];
        let spec = configuration_spec(&sweep, &Base::Builtin, c).unwrap();
        let text = configuration_file(&spec, "configuration 0\nline two");
        let back = phaseswarm_scenario::parse_spec(&text, "config.toml").unwrap();
        assert_eq!(back.base, spec.base);
        assert_eq!(back.jitter, 0.1);
        assert_eq!(back.base.params.gamma, 3.0);
        assert_eq!(back.base.robots.len(), 12);
    }

    #[test]
    fn actuation_and_profile_settings_reach_the_scenario_and_its_file() {
        let sweep = super::super::file::parse(
            "version = 1\n[fixed]\n\"faults.actuation.mass_scale\" = \"[0.9, 1.1]\"\n[axes]\n\"faults.profile\" = [\"field\"]\n\"faults.actuation.disturbance\" = [0.5]\n",
            "s.toml",
            std::path::Path::new("."),
        )
        .unwrap();
        let c = &sweep.combinations()[0];
        let spec = configuration_spec(&sweep, &Base::Builtin, c).unwrap();
        let a = &spec.base.faults.actuation;
        assert_eq!(
            (a.disturbance, a.mass_scale, a.margin),
            (0.5, [0.9, 1.1], true)
        );
        assert_eq!(spec.base.faults.messages.delay, 2);
        let text = configuration_file(&spec, "configuration 0");
        let back = phaseswarm_scenario::parse_spec(&text, "config.toml").unwrap();
        assert_eq!(back.base, spec.base);
    }

    #[test]
    fn fault_settings_reach_the_scenario_and_its_file() {
        let sweep = super::super::file::parse(
            "version = 1\n[fixed]\nfaults.noise.model = \"uniform\"\n[axes]\nfaults.noise.position = [0.03]\nfaults.input_limit.u_max = [20]\n",
            "s.toml",
            std::path::Path::new("."),
        )
        .unwrap();
        let c = &sweep.combinations()[0];
        let spec = configuration_spec(&sweep, &Base::Builtin, c).unwrap();
        let f = &spec.base.faults;
        assert_eq!(f.noise.model.name(), "uniform");
        assert_eq!((f.noise.position, f.input_limit.u_max), (0.03, 20.0));
        let text = configuration_file(&spec, "configuration 0");
        let back = phaseswarm_scenario::parse_spec(&text, "config.toml").unwrap();
        assert_eq!(back.base, spec.base);
        let bad = super::super::file::parse(
            "version = 1\n[axes]\nfaults.noise.model = [\"pink\"]\n",
            "s.toml",
            std::path::Path::new("."),
        )
        .unwrap();
        let e = configuration_spec(&bad, &Base::Builtin, &bad.combinations()[0]).unwrap_err();
        assert_eq!(
            e,
            "faults.noise.model: expected \"none\", \"uniform\" or \"gaussian\", got \"pink\""
        );
    }

    /// `noise = δ` sets every channel's bound and the uniform model; an explicit key wins; 0
    /// leaves the model off.
    #[test]
    fn the_noise_setting_sets_every_channel() {
        let spec_of = |text: &str| {
            let sweep =
                super::super::file::parse(text, "s.toml", std::path::Path::new(".")).unwrap();
            configuration_spec(&sweep, &Base::Builtin, &sweep.combinations()[0]).unwrap()
        };
        let f = spec_of("version = 1\n[axes]\nnoise = [0.03]\n").base.faults;
        assert_eq!(f.noise.model.name(), "uniform");
        assert_eq!(
            (f.noise.position, f.noise.velocity, f.noise.obstacle),
            (0.03, 0.03, 0.03)
        );
        let f = spec_of(
            "version = 1\n[fixed]\n\"faults.noise.velocity\" = 0.5\n\"faults.noise.model\" = \"gaussian\"\n[axes]\nnoise = [0.03]\n",
        )
        .base
        .faults;
        assert_eq!(f.noise.model.name(), "gaussian");
        assert_eq!((f.noise.position, f.noise.velocity), (0.03, 0.5));
        let f = spec_of("version = 1\n[axes]\nnoise = [0.0]\n").base.faults;
        assert_eq!(f, phaseswarm_core::faults::Faults::default());
    }

    #[test]
    fn rejected_values_are_reported_not_panicked() {
        let sweep = super::super::file::parse(
            "version = 1\n[axes]\ngamma = [-1]\ngap = [0.5, 20]\nr_s = [1.6]\n",
            "s.toml",
            std::path::Path::new("."),
        )
        .unwrap();
        for c in sweep.combinations() {
            let e = configuration_spec(&sweep, &Base::Builtin, &c).unwrap_err();
            assert!(e.starts_with("gamma") || e.starts_with("gap"), "{e}");
        }
    }
}
