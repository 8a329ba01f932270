//! `phaseswarm run`: the run directory (every file and its consistency, without trajectories,
//! the built-in scene, the output-directory policy, reruns) and the trajectory budget.

use super::*;
use tempfile::TempDir;

#[test]
fn run_writes_a_complete_consistent_run_directory() {
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("out");
    let ran = run_small(tmp.path(), &[], &out);
    let sum = &ran.summary;
    assert_eq!(
        (sum.scenario.as_str(), sum.method.as_str(), sum.seed),
        ("small-gap", "cbf-cos", 0)
    );

    assert_eq!(
        files_in(&out),
        [
            "scenario.resolved.toml",
            "series.csv",
            "summary.json",
            "trajectories.csv"
        ]
    );
    assert!(out.join(MARKER).is_file(), "no output marker");
    assert_no_partial_files(&out);

    // summary.json
    let s = summary(&out);
    assert_eq!(s["scenario"], "small-gap");
    assert_eq!(s["method"], "cbf-cos");
    assert_eq!(s["seed"], 0);
    assert_eq!(num(&s, "jitter"), 0.0);
    assert_eq!(s["integrator"], "zoh");
    assert_eq!(s["obstacle_cbf"], "surface");
    assert_eq!(s["robots"], SMALL_ROBOTS);
    assert_eq!(num(&s, "duration"), 25.0);
    assert_eq!(s["steps"], SMALL_STEPS);
    assert_eq!(s["termination"], "completed");
    assert_eq!(num(&s["params"], "gamma"), 4.0);
    assert_eq!(num(&s["params"], "tc"), 0.02);
    assert!(num(&s, "wall_clock_s") >= 0.0);
    assert!(s["version"].is_string());
    // The diagnosis (docs/failure-modes.md): present, typed, and consistent.
    let mode = s["failure_mode"].as_str().expect("failure_mode");
    assert!(
        [
            "reached",
            "leader-encircled",
            "jammed-at-gap",
            "split",
            "stalled-other",
            "timeout-moving"
        ]
        .contains(&mode),
        "{mode}"
    );
    let arrived = s["arrived_and_stayed"]
        .as_bool()
        .expect("arrived_and_stayed");
    assert_eq!(arrived, mode == "reached");
    assert_eq!(num(&s, "hold"), 30.0);
    assert_eq!(num(&s["params"], "hold"), 30.0);
    if arrived {
        assert!(close(
            num(&s, "hold_check_time"),
            num(&s, "success_time") + 30.0
        ));
    } else {
        // 25 s is shorter than the hold: no run of this scene can arrive and stay.
        assert!(s["hold_check_time"].is_null());
    }
    assert!(s["final_components"].as_u64().unwrap() >= 1);
    for k in [
        "end_center_excursion",
        "end_followers_ahead_share",
        "end_followers_ahead_mean",
        "end_leader_blocked_share",
        "narrow_width",
    ] {
        assert!(num(&s, k) >= 0.0, "{k}");
    }
    assert!(s["end_stalled"].is_boolean());
    assert!(s["constriction_width"].is_null() || num(&s, "constriction_width") >= 0.0);

    // series.csv: one row per `every` steps plus step 0.
    let series = Csv::read(&out.join("series.csv"));
    assert_eq!(series.header, SERIES_HEADER);
    let frames = SMALL_STEPS / SMALL_EVERY + 1;
    assert_eq!(series.rows.len(), frames);
    let t = series.floats("t");
    assert_eq!(t[0], 0.0);
    assert!(
        close(*t.last().unwrap(), 25.0),
        "last t = {}",
        t.last().unwrap()
    );
    for (k, w) in t.windows(2).enumerate() {
        assert!(
            close(w[1] - w[0], 0.2),
            "series t step {k}: {} -> {}",
            w[0],
            w[1]
        );
    }

    // The summary is over every step, the series over every 10th: its minima are no lower.
    let min_pair = num(&s, "min_pair_distance");
    let series_min_pair = series
        .floats("min_pair_distance")
        .into_iter()
        .fold(f64::INFINITY, f64::min);
    assert!(
        series_min_pair >= min_pair - 1e-12,
        "series min {series_min_pair} < summary min {min_pair}"
    );
    assert!(min_pair >= 0.8 - 1e-9, "cbf-cos went below r_s: {min_pair}");
    let min_clear = num(&s, "min_obstacle_clearance");
    let series_min_clear = series
        .floats("min_obstacle_clearance")
        .into_iter()
        .fold(f64::INFINITY, f64::min);
    assert!(
        series_min_clear >= min_clear - 1e-12,
        "series min clearance {series_min_clear} < summary {min_clear}"
    );
    assert!(
        min_clear >= 0.4 - 1e-9,
        "cbf-cos went below r_so: {min_clear}"
    );
    // Where the minimum falls on a recorded row, the row shows it.
    for (key, col) in [
        ("min_pair_distance", "min_pair_distance"),
        ("min_obstacle_clearance", "min_obstacle_clearance"),
    ] {
        let at = num(&s, &format!("{key}_time"));
        assert!((0.0..=25.0 + 1e-9).contains(&at), "{key}_time = {at}");
        if let Some(i) = t.iter().position(|&x| close(x, at)) {
            assert!(
                close(series.floats(col)[i], num(&s, key)),
                "{key} at t = {at} differs from the series"
            );
        }
    }
    // The last step is always recorded.
    let centre = series.floats("center_distance");
    assert!(close(
        *centre.last().unwrap(),
        num(&s, "final_center_distance")
    ));
    // Success: the centre enters the target circle at success_time, not before.
    if let Some(ts) = s["success_time"].as_f64() {
        for (&ti, &c) in t.iter().zip(&centre) {
            if ti < ts - 1e-9 {
                assert!(
                    c >= SMALL_TARGET_RADIUS - 1e-12,
                    "centre within the target at t = {ti} before success at {ts}"
                );
            }
        }
        let i = t
            .iter()
            .position(|&x| x >= ts - 1e-9)
            .expect("a row after success");
        if close(t[i], ts) {
            assert!(centre[i] <= SMALL_TARGET_RADIUS + 1e-12);
        }
    }
    for v in series.floats("mean_speed") {
        assert!(v.is_finite() && v >= 0.0);
    }
    let ahead = series.col("followers_ahead");
    for r in &series.rows {
        let n: usize = r[ahead].parse().expect("followers_ahead is a count");
        assert!(n < SMALL_ROBOTS);
    }

    // trajectories.csv: frames × robots, robots in order, the leader first here.
    let traj = Csv::read(&out.join("trajectories.csv"));
    assert_eq!(traj.header, TRAJECTORY_HEADER);
    assert_eq!(traj.rows.len(), frames * SMALL_ROBOTS);
    let (tc, rc, rolec, qpc) = (
        traj.col("t"),
        traj.col("robot"),
        traj.col("role"),
        traj.col("qp"),
    );
    for (k, frame) in traj.rows.chunks(SMALL_ROBOTS).enumerate() {
        for (i, r) in frame.iter().enumerate() {
            assert_eq!(
                r[tc], series.rows[k][0],
                "frame {k} robot {i}: t differs from the series"
            );
            assert_eq!(r[rc], i.to_string());
            assert_eq!(r[rolec], if i == 0 { "leader" } else { "follower" });
            assert!(!r[qpc].is_empty());
        }
    }
    // The first frame is the start layout of the file.
    let (xc, yc) = (traj.col("x"), traj.col("y"));
    let start: Vec<(f64, f64)> = traj.rows[..SMALL_ROBOTS]
        .iter()
        .map(|r| (r[xc].parse().unwrap(), r[yc].parse().unwrap()))
        .collect();
    assert_eq!(
        start,
        [(3.0, 5.0), (2.0, 5.0), (2.0, 4.0), (2.0, 6.0), (1.0, 5.0)]
    );

    // scenario.resolved.toml is a valid scenario.
    let resolved = read(&out.join("scenario.resolved.toml"));
    assert!(resolved.contains("version = 1"));
    assert!(resolved.contains("name = \"small-gap\""));
    let spec = phaseswarm_scenario::load_spec(&out.join("scenario.resolved.toml")).unwrap();
    assert!(spec.resolve().is_ok());
}

#[test]
fn run_without_trajectories_skips_trajectories_csv() {
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("out");
    run_small(tmp.path(), &["--no-trajectories"], &out);
    assert_eq!(
        files_in(&out),
        ["scenario.resolved.toml", "series.csv", "summary.json"]
    );
    assert_eq!(
        Csv::read(&out.join("series.csv")).rows.len(),
        SMALL_STEPS / SMALL_EVERY + 1
    );
}

#[test]
fn run_without_a_scenario_uses_the_builtin_narrow_passage() {
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("out");
    // Relative --out: resolved against the working directory.
    ok(tmp.path(), &["run", "--no-trajectories", "--out", "out"]);
    let s = summary(&out);
    assert_eq!(s["scenario"], "narrow-passage");
    assert_eq!(s["method"], "cbf-cos");
    assert_eq!(s["robots"], 20);
    assert_eq!(s["steps"], 10_000);
    assert_eq!(
        Csv::read(&out.join("series.csv")).rows.len(),
        10_000 / 10 + 1
    );
    // ... which is the shipped file.
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/narrow-passage.toml");
    let out2 = tmp.path().join("out2");
    ok(
        tmp.path(),
        &["run", p(&shipped), "--no-trajectories", "--out", p(&out2)],
    );
    assert_eq!(
        read_bytes(&out.join("series.csv")),
        read_bytes(&out2.join("series.csv"))
    );
}

#[test]
fn run_into_a_directory_of_another_run_is_refused_and_force_replaces_it() {
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("out");
    run_small(tmp.path(), &["--method", "cbf"], &out);
    let before = read_bytes(&out.join("series.csv"));
    // Another scenario (method) into the same directory: refused, nothing touched.
    bad(
        tmp.path(),
        &["run", p(&small()), "--method", "forces", "--out", p(&out)],
        &["holds the output of another `phaseswarm run`", "--force"],
    );
    assert_eq!(summary(&out)["method"], "cbf");
    assert_eq!(read_bytes(&out.join("series.csv")), before);
    // --force replaces it whole: the files equal a fresh run's.
    run_small(tmp.path(), &["--method", "forces", "--force"], &out);
    assert_eq!(summary(&out)["method"], "forces");
    let fresh = tmp.path().join("fresh");
    run_small(tmp.path(), &["--method", "forces"], &fresh);
    for f in ["series.csv", "trajectories.csv", "scenario.resolved.toml"] {
        assert_eq!(read_bytes(&out.join(f)), read_bytes(&fresh.join(f)), "{f}");
    }
    assert_no_partial_files(&out);
}

#[test]
fn rerunning_the_same_run_replaces_its_directory_whole() {
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("out");
    run_small(tmp.path(), &["--method", "cbf"], &out);
    fs::write(out.join("animation.gif"), "stale").unwrap();
    // The same scenario again: its own directory, replaced whole (the stale file is gone) and
    // said so.
    let o = run_small(tmp.path(), &["--method", "cbf", "--no-trajectories"], &out);
    assert_eq!(o.claimed, Claimed::ReplacedOwn);
    let note = o.claimed.note(&out, "run").unwrap();
    assert!(note.contains("replacing the earlier output"), "{note}");
    assert_eq!(
        files_in(&out),
        ["scenario.resolved.toml", "series.csv", "summary.json"]
    );
}

#[test]
fn run_into_a_directory_of_other_files_is_refused_and_left_alone() {
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("mine");
    fs::create_dir_all(&out).unwrap();
    fs::write(out.join("notes.txt"), "keep me").unwrap();
    bad(
        tmp.path(),
        &["run", p(&small()), "--out", p(&out)],
        &["already holds files", "`notes.txt`", "--force"],
    );
    assert_eq!(read(&out.join("notes.txt")), "keep me");
    assert_eq!(files_in(&out), ["notes.txt"]);
}

#[test]
fn trajectories_above_the_budget_are_thinned_with_a_note() {
    let tmp = TempDir::new().unwrap();
    let full = tmp.path().join("full");
    run_small(tmp.path(), &[], &full);
    let all = Csv::read(&full.join("trajectories.csv")).rows.len();
    // Budget 0 MB: every frame is over it, so only the first frame is kept.
    let thin = tmp.path().join("thin");
    let o = run_small(tmp.path(), &["--trajectory-budget", "0"], &thin);
    let tp = o.prepared.trajectories;
    assert!(tp.stride > 1 && tp.full_bytes > tp.budget, "{tp:?}");
    let kept = Csv::read(&thin.join("trajectories.csv")).rows.len();
    let robots = Csv::read(&full.join("trajectories.csv"))
        .rows
        .iter()
        .filter(|r| r[0] == "0")
        .count();
    assert_eq!(kept, robots, "one frame of {robots} robots expected");
    assert!(kept < all);
    // series.csv is not thinned.
    assert_eq!(
        read_bytes(&thin.join("series.csv")),
        read_bytes(&full.join("series.csv"))
    );
    // --trajectories keeps every frame whatever the budget.
    let every = tmp.path().join("every");
    run_small(
        tmp.path(),
        &["--trajectory-budget", "0", "--trajectories"],
        &every,
    );
    assert_eq!(Csv::read(&every.join("trajectories.csv")).rows.len(), all);
    // A budget that fits keeps every frame, no note.
    let fits = tmp.path().join("fits");
    let o = run_small(tmp.path(), &[], &fits);
    assert_eq!(o.prepared.trajectories.stride, 1);
    assert!(o.prepared.trajectories.full_bytes <= o.prepared.trajectories.budget);
    assert_eq!(Csv::read(&fits.join("trajectories.csv")).rows.len(), all);
}
