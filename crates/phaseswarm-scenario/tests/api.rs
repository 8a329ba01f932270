//! The library API: the built-in scene, the round trip through `to_toml`, jitter and the
//! CLI-style overrides on a `ScenarioSpec`.

use phaseswarm_core::scenario::{Method, narrow_passage};
use phaseswarm_core::{Obstacle, Scenario, Vec2};
use phaseswarm_scenario::{
    NARROW_PASSAGE_TOML, ScenarioSpec, builtin_narrow_passage_spec, load, load_spec, parse_spec,
    to_toml,
};
use std::path::{Path, PathBuf};

fn good(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/good")
        .join(name)
}

/// 1-based line of the first line of `text` containing `needle`.
fn line_of(text: &str, needle: &str) -> usize {
    text.lines()
        .position(|l| l.contains(needle))
        .expect("needle in text")
        + 1
}

fn round_trip(s: &Scenario) -> Scenario {
    let text = to_toml(s);
    let back = parse_spec(&text, "round-trip.toml")
        .and_then(|spec| spec.resolve())
        .unwrap_or_else(|e| panic!("{e}\n--- written file ---\n{text}"));
    assert_eq!(to_toml(&back), text, "writing is not stable");
    back
}

#[test]
fn builtin_is_core_narrow_passage() {
    let spec = builtin_narrow_passage_spec();
    assert_eq!(spec.jitter, 0.0);
    assert_eq!(spec.origin(), "scenarios/narrow-passage.toml");
    assert_eq!(spec.resolve().unwrap(), narrow_passage());
    // The built-in text is the shipped file.
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/narrow-passage.toml");
    assert_eq!(
        std::fs::read_to_string(&shipped).unwrap(),
        NARROW_PASSAGE_TOML
    );
    assert_eq!(load(&shipped).unwrap(), narrow_passage());
}

#[test]
fn to_toml_round_trips_the_builtin_and_the_fixtures() {
    assert_eq!(round_trip(&narrow_passage()), narrow_passage());
    for name in [
        "minimal.toml",
        "lattice-circle-polygon.toml",
        "inline-obstacles-no-walls.toml",
    ] {
        let s = load(&good(name)).unwrap();
        assert_eq!(round_trip(&s), s, "{name}");
    }
    let mut spec = builtin_narrow_passage_spec();
    spec.jitter = 0.1;
    spec.base.seed = 11;
    let s = spec.resolve().unwrap();
    assert_eq!(round_trip(&s), s);
}

#[test]
fn to_toml_round_trips_awkward_values_exactly() {
    let mut s = narrow_passage();
    s.name = "tricky \"name\" \\ with\ttabs,\nnewlines and ünïcødé".into();
    s.seed = u64::MAX;
    s.method = Method::CbfPerturb;
    s.integrator = phaseswarm_core::Integrator::Euler;
    s.obstacle_cbf = phaseswarm_core::ObstacleCbf::FixedPoint;
    s.numerics = phaseswarm_core::Numerics::Fast;
    s.cruise_speed = 0.1 + 0.2; // 0.30000000000000004
    s.duration = 1e3 / 3.0;
    s.target_radius = std::f64::consts::PI;
    s.output_every = 7;
    s.leader = 19;
    s.robots[3].x += 1e-12;
    s.waypoints
        .push(Vec2::new(12.0 + f64::EPSILON * 8.0, 8.0 - 1e-9));
    s.obstacles.push(Obstacle::Circle {
        center: Vec2::new(14.0, 3.0),
        radius: 0.7 + 1e-15,
    });
    s.obstacles.push(Obstacle::Polygon {
        vertices: vec![
            Vec2::new(13.0, 12.0),
            Vec2::new(15.0, 12.0),
            Vec2::new(14.0, 14.0 + 1.0 / 7.0),
        ],
    });
    // Every parameter off its default, in range and consistent.
    for (k, info) in phaseswarm_core::ModelParams::INFO.iter().enumerate() {
        let v = info.default * (1.0 + (k as f64 + 1.0) * 1e-3) + 1.0 / 3.0 * 1e-6;
        // A parameter at the top of its range (a weight of 1) is moved down instead.
        let below = info.default * (1.0 - (k as f64 + 1.0) * 1e-3) - 1.0 / 3.0 * 1e-6;
        s.params
            .set(info.name, v)
            .or_else(|_| s.params.set(info.name, below))
            .unwrap();
    }
    s.validate().unwrap();
    assert_eq!(round_trip(&s), s);
}

#[test]
fn jitter_is_deterministic_and_seeded() {
    let mut spec = builtin_narrow_passage_spec();
    spec.jitter = 0.1;
    spec.base.seed = 7;
    let a = spec.resolve().unwrap();
    let b = spec.resolve().unwrap();
    assert_eq!(a, b);
    assert_eq!(a, narrow_passage().jittered(0.1, 7).unwrap());
    assert_ne!(a.robots, narrow_passage().robots);
    assert_eq!(a.seed, 7);
    spec.base.seed = 8;
    let c = spec.resolve().unwrap();
    assert_ne!(a.robots, c.robots);
    // The base stays as written.
    assert_eq!(spec.base.robots, narrow_passage().robots);
    // A file's jitter reads the same way.
    let s1 = load(&good("lattice-circle-polygon.toml")).unwrap();
    let s2 = load(&good("lattice-circle-polygon.toml")).unwrap();
    assert_eq!(s1, s2);
    let spec = load_spec(&good("lattice-circle-polygon.toml")).unwrap();
    assert_eq!(spec.jitter, 0.05);
    assert_eq!(s1, spec.base.jittered(0.05, 3).unwrap());
}

#[test]
fn cli_style_overrides_go_through_the_spec() {
    let mut spec = builtin_narrow_passage_spec();
    spec.base.method = Method::Forces;
    spec.base.params.set("gamma", 2.0).unwrap();
    spec.base.params.set("kappa", 3.0).unwrap();
    let s = spec.resolve().unwrap();
    assert_eq!(s.method, Method::Forces);
    assert_eq!((s.params.gamma, s.params.kappa), (2.0, 3.0));
    assert_eq!(s.robots, narrow_passage().robots);

    // An override that breaks the layout: the error names the file and the robot's line.
    let mut spec = builtin_narrow_passage_spec();
    spec.base.params.set("r_s", 1.2).unwrap();
    let e = spec.resolve().unwrap_err();
    assert_eq!(e.origin, "scenarios/narrow-passage.toml");
    assert_eq!(e.key.as_deref(), Some("robots.positions[1]"));
    assert_eq!(
        e.line,
        Some(line_of(NARROW_PASSAGE_TOML, "    [4.0, 8.0],"))
    );
    assert!(e.reason.contains("from robot 0"), "{e}");
    assert!(e.to_string().starts_with(&format!(
        "scenarios/narrow-passage.toml:{}: robots.positions[1]: ",
        e.line.unwrap()
    )));

    let mut spec = builtin_narrow_passage_spec();
    spec.base.leader = 25;
    let e = spec.resolve().unwrap_err();
    assert_eq!(e.key.as_deref(), Some("leader.index"));
    assert_eq!(e.line, Some(line_of(NARROW_PASSAGE_TOML, "index = 0")));

    // A parameter the file does not set: the line of [params].
    let mut spec = builtin_narrow_passage_spec();
    spec.base.params.set("r_v", 0.5).unwrap();
    let e = spec.resolve().unwrap_err();
    assert_eq!(e.key.as_deref(), Some("params.r_s"));
    assert_eq!(e.line, Some(line_of(NARROW_PASSAGE_TOML, "[params]")));

    // Jitter too large for the layout.
    let mut spec = builtin_narrow_passage_spec();
    spec.jitter = 1000.0;
    let e = spec.resolve().unwrap_err();
    assert_eq!(e.key.as_deref(), Some("robots.jitter"));
    assert_eq!(e.line, Some(line_of(NARROW_PASSAGE_TOML, "jitter = 0.0")));
}

#[test]
fn obstacle_names_follow_the_file() {
    let text = std::fs::read_to_string(good("lattice-circle-polygon.toml")).unwrap();
    let mut spec = parse_spec(&text, "scene.toml").unwrap();
    assert_eq!(spec.base.obstacles.len(), 4 + 3);
    assert_eq!(spec.base.name, "lattice round a circle");
    spec.base.robots[0] = Vec2::new(10.0, 4.5);
    let e = spec.resolve().unwrap_err();
    assert!(
        e.reason.contains(&format!(
            "inside obstacles[0] (circle, line {})",
            line_of(&text, "[[obstacles]]")
        )),
        "{e}"
    );
    spec.base.robots[0] = Vec2::new(19.8, 6.0);
    let e = spec.resolve().unwrap_err();
    assert!(
        e.reason.contains("from the right wall (field.walls)"),
        "{e}"
    );
    // Once the caller changes the obstacle list, only core's index is known.
    spec.base.obstacles.push(Obstacle::Circle {
        center: Vec2::new(18.0, 10.0),
        radius: 0.5,
    });
    spec.base.robots[0] = Vec2::new(18.0, 10.0);
    let e = spec.resolve().unwrap_err();
    assert!(e.reason.contains("inside obstacle 7 (circle)"), "{e}");
}

#[test]
fn defaults_and_in_memory_specs() {
    let text = std::fs::read_to_string(good("minimal.toml")).unwrap();
    let spec = parse_spec(&text, "some/dir/small-scene.toml").unwrap();
    let s = spec.resolve().unwrap();
    assert_eq!(s.name, "small-scene");
    assert_eq!(s.method, Method::CbfCos);
    assert_eq!(
        (s.seed, s.output_every, s.target_radius, s.leader),
        (0, 10, 2.0, 0)
    );
    assert_eq!(s.duration, 60.0);
    assert_eq!(s.obstacles.len(), 4, "walls by default");
    assert_eq!(s.params, phaseswarm_core::ModelParams::default());

    let spec = ScenarioSpec::new(narrow_passage(), 0.0);
    assert_eq!(spec.resolve().unwrap(), narrow_passage());
    let mut bad = narrow_passage();
    bad.output_every = 0;
    let e = ScenarioSpec::new(bad, 0.0).resolve().unwrap_err();
    assert_eq!(
        e.to_string(),
        "<in-memory>: output.every: must be at least 1 step"
    );
}

/// Obstacles changed in memory are checked before any robot is measured against them: a bad
/// shape is an error naming the obstacle (the robot-versus-obstacle rule would otherwise ask a
/// broken shape for its nearest point).
#[test]
fn bad_obstacles_in_memory_are_errors_not_panics() {
    let inverted = Obstacle::Rect {
        min: Vec2::new(3.0, 3.0),
        max: Vec2::new(2.0, 4.0),
    };
    let nan = Obstacle::Rect {
        min: Vec2::new(f64::NAN, 3.0),
        max: Vec2::new(2.0, 4.0),
    };
    let empty = Obstacle::Polygon {
        vertices: Vec::new(),
    };
    for o in [inverted, nan, empty] {
        let mut s = narrow_passage();
        s.obstacles.push(o.clone());
        let k = s.obstacles.len() - 1;
        let e = ScenarioSpec::new(s, 0.1).resolve().unwrap_err().to_string();
        assert!(e.contains(&format!("obstacles[{k}]")), "{o:?}: {e}");
    }
}

#[test]
fn faults_are_read_and_written_back() {
    use phaseswarm_core::faults::{LimitShape, NoiseModel};
    let s = load(&good("faults.toml")).unwrap();
    let f = &s.faults;
    assert_eq!(f.noise.model, NoiseModel::Uniform);
    assert_eq!(
        (f.noise.position, f.noise.velocity, f.noise.obstacle),
        (0.02, 0.01, 0.03)
    );
    assert!(f.noise.margin);
    assert_eq!(f.input_limit.u_max, 20.0);
    assert_eq!(f.input_limit.shape, LimitShape::Box);
    assert_eq!(f.input_limit.sides, 16);
    assert_eq!(round_trip(&s), s);
    // Default faults write nothing.
    let plain = load(&good("minimal.toml")).unwrap();
    assert!(!to_toml(&plain).contains("[faults"));
    // One table off, the other on.
    let mut only_limit = plain.clone();
    only_limit.faults.input_limit.u_max = 7.5;
    let text = to_toml(&only_limit);
    assert!(text.contains("[faults.input_limit]") && !text.contains("[faults.noise]"));
    assert_eq!(round_trip(&only_limit), only_limit);
}

#[test]
fn message_and_failure_faults_are_read_and_written_back() {
    use phaseswarm_core::faults::FailureKind;
    let s = load(&good("faults-messages-failures.toml")).unwrap();
    let f = &s.faults;
    assert_eq!((f.messages.loss, f.messages.delay), (0.1, 5));
    assert_eq!(f.messages.timeout, 50);
    assert_eq!(f.messages.predict, Some(true));
    assert_eq!(f.failures.mode, FailureKind::Vanish);
    assert_eq!(f.failures.time, Some(30.0));
    assert_eq!(f.failures.robots, [2, 1]);
    assert!(f.failures.leader && f.failures.count == 0);
    assert_eq!(round_trip(&s), s);
    // Only the tables that differ from the defaults are written.
    let mut only_count = load(&good("minimal.toml")).unwrap();
    only_count.faults.failures.count = 1;
    only_count.faults.failures.rate = 0.01;
    let text = to_toml(&only_count);
    assert!(text.contains("[faults.failures]") && !text.contains("[faults.messages]"));
    assert!(!text.contains("time =") && !text.contains("robots ="));
    assert_eq!(round_trip(&only_count), only_count);
}

#[test]
fn numerics_is_read_written_only_when_fast_and_rejected_when_unknown() {
    use phaseswarm_core::Numerics;
    let s = narrow_passage();
    assert_eq!(s.numerics, Numerics::Exact);
    // The default is left out of the written file (the files of default runs are unchanged).
    assert!(!to_toml(&s).contains("numerics"));
    let fast = Scenario {
        numerics: Numerics::Fast,
        ..s.clone()
    };
    let text = to_toml(&fast);
    assert_eq!(
        line_of(&text, "numerics"),
        line_of(&text, "obstacle_cbf") + 1
    );
    assert!(text.contains("numerics = \"fast\""));
    assert_eq!(round_trip(&fast), fast);
    // A file: explicit exact, fast, and a bad value and type with the line of the value.
    let base = "version = 1\nduration = 10\nnumerics = VALUE\n[field]\nmin = [0, 0]\nmax = [10, 10]\n\
                [robots]\npositions = [[2, 5], [1, 5]]\n[leader]\nwaypoints = [[2, 5], [8, 5]]\n\
                cruise_speed = 0.1\n[target]\npoint = [8, 5]\n";
    let read = |v: &str| parse_spec(&base.replace("VALUE", v), "n.toml").and_then(|s| s.resolve());
    assert_eq!(read("\"exact\"").unwrap().numerics, Numerics::Exact);
    assert_eq!(read("\"fast\"").unwrap().numerics, Numerics::Fast);
    let e = read("\"Fast\"").unwrap_err().to_string();
    assert_eq!(
        e,
        "n.toml:3: numerics: unknown numerics \"Fast\" (expected one of: exact, fast)"
    );
    let e = read("true").unwrap_err().to_string();
    assert!(e.starts_with("n.toml:3: numerics: "), "{e}");
}

/// `stop_when_decided`: off by default and then left out of the written file; read as a
/// boolean with the file, line and key of a bad value; set by name as `--set` does.
#[test]
fn stop_when_decided_is_read_written_only_when_on_and_rejected_when_not_a_boolean() {
    let s = narrow_passage();
    assert!(!s.stop_when_decided);
    assert!(!to_toml(&s).contains("stop_when_decided"));
    let on = Scenario {
        stop_when_decided: true,
        ..s.clone()
    };
    let text = to_toml(&on);
    assert_eq!(
        line_of(&text, "stop_when_decided"),
        line_of(&text, "duration") + 1
    );
    assert_eq!(round_trip(&on), on);
    let base = "version = 1\nduration = 10\nstop_when_decided = VALUE\n[field]\nmin = [0, 0]\nmax = [10, 10]\n\
                [robots]\npositions = [[2, 5], [1, 5]]\n[leader]\nwaypoints = [[2, 5], [8, 5]]\n\
                cruise_speed = 0.1\n[target]\npoint = [8, 5]\n";
    let read = |v: &str| parse_spec(&base.replace("VALUE", v), "d.toml").and_then(|s| s.resolve());
    assert!(read("true").unwrap().stop_when_decided);
    assert!(!read("false").unwrap().stop_when_decided);
    let e = read("\"yes\"").unwrap_err().to_string();
    assert!(
        e.starts_with("d.toml:3: stop_when_decided: ") && e.contains("true or false"),
        "{e}"
    );
    let e = read("1").unwrap_err().to_string();
    assert!(e.starts_with("d.toml:3: stop_when_decided: "), "{e}");
    let mut spec = builtin_narrow_passage_spec();
    spec.set("stop_when_decided", "true").unwrap();
    assert!(spec.base.stop_when_decided);
    let e = spec.set("stop_when_decided", "on").unwrap_err();
    assert!(e.contains("true or false"), "{e}");
}

#[test]
fn actuation_and_the_field_profile_are_read_and_written_back() {
    let minimal = std::fs::read_to_string(good("minimal.toml")).unwrap();
    // The explicit key comes first in the file and still overrides the profile.
    let text = format!(
        "{minimal}\n[faults]\nactuation.mass_scale = [0.9, 1.1]\nprofile = \"field\"\n\
         [faults.messages]\ndelay = 3\n"
    );
    let s = parse_spec(&text, "field.toml").unwrap().resolve().unwrap();
    let f = &s.faults;
    assert_eq!(f.actuation.mass_scale, [0.9, 1.1]);
    assert_eq!(f.actuation.disturbance, 0.2);
    assert!(f.actuation.margin && f.noise.margin);
    assert_eq!((f.messages.delay, f.messages.loss), (3, 0.1));
    assert_eq!(f.failures.count, 1);
    let back = round_trip(&s);
    assert_eq!(back, s);
    assert!(to_toml(&s).contains("[faults.actuation]"));
    // Bad values: file:line:key.
    for (bad, key) in [
        (
            "[faults.actuation]\nmass_scale = [1.2, 0.8]\n",
            "faults.actuation.mass_scale",
        ),
        (
            "[faults.actuation]\ndisturbance = -1\n",
            "faults.actuation.disturbance",
        ),
        (
            "[faults.actuation]\nmargin = 1\n",
            "faults.actuation.margin",
        ),
        (
            "[faults.actuation]\nwobble = 1\n",
            "faults.actuation.wobble",
        ),
        ("[faults]\nprofile = \"lab\"\n", "faults.profile"),
    ] {
        let text = format!("{minimal}\n{bad}");
        let e = parse_spec(&text, "bad.toml")
            .and_then(|s| s.resolve())
            .unwrap_err();
        let shown = e.to_string();
        let line = line_of(&text, bad.lines().nth(1).unwrap());
        assert!(
            shown.starts_with(&format!("bad.toml:{line}:")) && shown.contains(key),
            "{bad:?}: {shown}"
        );
    }
}
