//! `phaseswarm run`: the options (`--set`, `--method`, `--seed`, `--jitter`, the numerics and
//! fault keys, `--robots`, `--gap`, `--leader`) and the scenario warnings.

use super::*;
use tempfile::TempDir;

#[test]
fn set_overrides_show_in_summary_and_resolved_file() {
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("out");
    run_small(tmp.path(), &["--set", "gamma=2", "--set", "c=0.5"], &out);
    let s = summary(&out);
    assert_eq!(num(&s["params"], "gamma"), 2.0);
    assert_eq!(num(&s["params"], "c"), 0.5);
    assert_eq!(
        num(&s["params"], "r_s"),
        0.8,
        "other parameters keep their defaults"
    );
    let resolved = read(&out.join("scenario.resolved.toml"));
    assert!(
        resolved.lines().any(|l| l.starts_with("gamma = 2.0")),
        "{resolved}"
    );
    assert!(
        resolved.lines().any(|l| l.starts_with("c = 0.5")),
        "{resolved}"
    );
    // The override changes the run.
    let plain = tmp.path().join("plain");
    run_small(tmp.path(), &[], &plain);
    assert_ne!(
        read_bytes(&out.join("series.csv")),
        read_bytes(&plain.join("series.csv"))
    );
}

#[test]
fn method_flag_shows_in_summary() {
    let tmp = TempDir::new().unwrap();
    for m in ["forces", "cbf", "cbf-cos", "cbf-perturb"] {
        let out = tmp.path().join(m);
        let ran = run_small(tmp.path(), &["--method", m], &out);
        assert_eq!((ran.summary.method.as_str(), ran.summary.seed), (m, 0));
        assert_eq!(summary(&out)["method"], m);
        assert!(read(&out.join("scenario.resolved.toml")).contains(&format!("method = \"{m}\"")));
    }
    // Without CBF nothing keeps r_s; with it, the pair distance never goes below r_s.
    assert!(num(&summary(&tmp.path().join("cbf")), "min_pair_distance") >= 0.8 - 1e-9);
}

#[test]
fn seed_and_jitter_flags_show_in_summary() {
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("out");
    run_small(tmp.path(), &["--seed", "42", "--jitter", "0.1"], &out);
    let s = summary(&out);
    assert_eq!(s["seed"], 42);
    assert_eq!(num(&s, "jitter"), 0.1);
    assert!(read(&out.join("scenario.resolved.toml")).contains("seed = 42"));
}

#[test]
fn set_numerics_fast() {
    let tmp = TempDir::new().unwrap();
    let (exact, fast) = (tmp.path().join("exact"), tmp.path().join("fast"));
    run_small(tmp.path(), &[], &exact);
    run_small(tmp.path(), &["--set", "numerics=fast"], &fast);
    assert_eq!(summary(&fast)["numerics"], "fast");
    assert!(summary(&exact).get("numerics").is_none());
    let resolved = read(&fast.join("scenario.resolved.toml"));
    assert!(
        resolved.lines().any(|l| l == "numerics = \"fast\""),
        "{resolved}"
    );
    let trajectory = |dir: &Path| read(&dir.join("trajectories.csv"));
    assert!(trajectory(&fast) != trajectory(&exact), "no bit changed");
}

#[test]
fn set_fault_keys() {
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("out");
    run_small(
        tmp.path(),
        &[
            "--set",
            "faults.input_limit.u_max=1.5",
            "--set",
            "faults.noise.model=uniform",
            "--set",
            "faults.noise.position=0.01",
        ],
        &out,
    );
    let s = summary(&out);
    assert!(s["input_limited_count"].as_u64().unwrap() > 0, "{s}");
    let resolved = read(&out.join("scenario.resolved.toml"));
    for line in [
        "[faults.noise]",
        "model = \"uniform\"",
        "position = 0.01",
        "u_max = 1.5",
    ] {
        assert!(resolved.lines().any(|l| l == line), "{line}: {resolved}");
    }
}

/// A scenario whose target or waypoint lies inside an obstacle, or whose target circle covers
/// the field, is valid but warned about (`phaseswarm check` prints the warnings), naming the
/// file, line and key.
#[test]
fn warnings_about_targets_and_waypoints_in_obstacles() {
    let tmp = TempDir::new().unwrap();
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/narrow-passage.toml");
    let text = fs::read_to_string(&shipped).unwrap();
    let warnings = |path: &Path| {
        let spec = phaseswarm_scenario::load_spec(path).unwrap();
        let s = spec.resolve().unwrap();
        let w: Vec<String> = spec.warnings(&s).iter().map(|e| e.to_string()).collect();
        w.join("\n")
    };
    assert_eq!(warnings(&shipped), "");
    let bad = text
        .replace("point = [12.0, 8.0]", "point = [8.0, 3.0]")
        .replace("[9.5, 8.0], [12.0, 8.0]]", "[8.0, 12.0], [12.0, 8.0]]");
    assert_ne!(bad, text);
    let path = tmp.path().join("bad.toml");
    fs::write(&path, &bad).unwrap();
    let err = warnings(&path);
    let line_of = |needle: &str| 1 + bad.lines().position(|l| l.starts_with(needle)).unwrap();
    assert!(
        err.contains(&format!(
            "bad.toml:{}: target.point: the target (8, 3) is inside obstacle",
            line_of("point =")
        )),
        "{err}"
    );
    assert!(
        err.contains(&format!(
            "bad.toml:{}: leader.waypoints[2]: waypoint 2 (8, 12) is inside obstacle",
            line_of("waypoints =")
        )),
        "{err}"
    );
    let huge = text.replace("radius = 2.0", "radius = 30.0");
    fs::write(&path, &huge).unwrap();
    let err = warnings(&path);
    assert!(
        err.contains("target.radius: the target radius 30 m covers the whole field"),
        "{err}"
    );
}

/// `--robots N --gap W` build the scene a sweep's `robots` and `gap` axes build
/// (`phaseswarm_core::scenes::passage`), `--set leader=…` picks the leader, and bad values are
/// refused before anything is written.
#[test]
fn robots_gap_and_leader_build_the_sweeps_scene() {
    let tmp = TempDir::new().unwrap();
    let ran = ok(
        tmp.path(),
        &[
            "run",
            "--robots",
            "3",
            "--gap",
            "2.0",
            "--set",
            "leader=back",
            "--set",
            "duration=2",
            "--out",
            "r",
        ],
    );
    let mut want = phaseswarm_core::scenes::passage(3, 2.0).unwrap();
    // Of the two rearmost robots, (4, 8) and (4, 7), the one on the path's line.
    want.leader = 1;
    want.duration = 2.0;
    assert_eq!(ran.prepared.resolved, want);
    let big = run_args(
        tmp.path(),
        &[
            "run",
            "--robots",
            "150",
            "--set",
            "duration=0.02",
            "--out",
            "b",
        ],
    )
    .unwrap();
    assert_eq!(big.prepared.resolved, {
        let mut s = phaseswarm_core::scenes::passage(150, 2.5).unwrap();
        s.duration = 0.02;
        s
    });
    bad(
        tmp.path(),
        &["run", "--robots", "0", "--out", "z"],
        &["--robots 0"],
    );
    bad(
        tmp.path(),
        &["run", "--gap", "16", "--out", "z"],
        &["--gap: must be between 0 and 16 m"],
    );
    bad(
        tmp.path(),
        &["run", "--set", "leader=left", "--out", "z"],
        &["--set leader=left: expected front, middle, back"],
    );
    assert!(!tmp.path().join("z").exists());
}
