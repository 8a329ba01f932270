//! Sweeps and merges: every output and its determinism, a run repeated alone from its row, an
//! interrupted sweep resumed, shards merged, failed runs recorded, bad input refused, and
//! `--replicates` and `--force`.

use super::*;
use std::io::Write as _;
use std::sync::atomic::{AtomicU64, Ordering};
use tempfile::TempDir;

#[test]
fn a_sweep_writes_every_output_and_is_deterministic() {
    let tmp = TempDir::new().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    let sweep_file = fixture("small.toml");
    let w = ok_sweep(&sweep_file, &a, Flags::default());
    assert_eq!((w.outcome.shard_runs, w.outcome.ran), (24, 24));
    assert_eq!(w.stats.len(), 6);
    let described: Vec<String> = w.plan.configs.iter().map(|c| w.plan.describe(c)).collect();
    assert!(
        described.iter().any(|d| d == "method = cbf-cos, c = 0.3"),
        "{described:?}"
    );
    let have = files(&a);
    for f in [
        "runs.csv",
        "summary.csv",
        "sweep.resolved.toml",
        "scenario.base.toml",
        "shard.json",
        "configs/config-0000.toml",
        "configs/config-0005.toml",
        "plots/success_vs_c.png",
        "plots/success_vs_c.svg",
        "plots/success_vs_method.svg",
        "plots/success_heatmap.png",
        "plots/success_heatmap.svg",
        "plots/arrived_vs_c.png",
        "plots/arrived_vs_method.svg",
        "plots/arrived_heatmap.png",
    ] {
        assert!(
            have.contains(&PathBuf::from(f)),
            "{f} missing from {have:?}"
        );
    }
    assert!(
        !have.iter().any(|f| f.to_string_lossy().contains("partial")),
        "{have:?}"
    );
    let runs = rows(&a.join("runs.csv"));
    assert_eq!(runs.len(), 24);
    for (i, r) in runs.iter().enumerate() {
        assert_eq!(r["run"], i.to_string());
        assert_eq!(r["config"], (i / 4).to_string());
        assert_eq!(r["replicate"], (i % 4).to_string());
        // seed = base seed (100) + run index
        assert_eq!(r["seed"], (100 + i).to_string());
        assert_eq!(r["status"], "ok");
        assert_eq!(r["jitter"], "0.1");
        assert_eq!(r["robots"], "5");
        assert_eq!(r["steps"], "1250");
    }
    assert_eq!(runs[5]["method"], "cbf");
    assert_eq!(runs[5]["c"], "0.3");
    assert_eq!(runs[23]["method"], "cbf-cos");
    let summary = rows(&a.join("summary.csv"));
    assert_eq!(summary.len(), 6);
    for r in &summary {
        assert_eq!(r["runs"], "4");
        let k: usize = r["successes"].parse().unwrap();
        let rate: f64 = r["success_rate"].parse().unwrap();
        let (lo, hi): (f64, f64) = (
            r["success_lo"].parse().unwrap(),
            r["success_hi"].parse().unwrap(),
        );
        assert!((rate - k as f64 / 4.0).abs() < 1e-12 && lo <= rate && rate <= hi + 1e-12);
    }
    let svg = read(&a.join("plots/success_vs_c.svg"));
    assert!(svg.contains("success rate vs c") && svg.contains("DejaVu Sans"));
    // The same sweep again: the same files, but for the wall-clock column.
    ok_sweep(&sweep_file, &b, Flags::default());
    assert_eq!(runs_without_wall_clock(&a), runs_without_wall_clock(&b));
    for f in [
        "summary.csv",
        "sweep.resolved.toml",
        "scenario.base.toml",
        "configs/config-0003.toml",
    ] {
        assert_eq!(read(&a.join(f)), read(&b.join(f)), "{f}");
    }
    // The resolved sweep is a sweep file: run from it, in its directory, it finds everything done.
    let again = ok_sweep(&a.join("sweep.resolved.toml"), &a, Flags::default());
    assert_eq!((again.outcome.ran, again.outcome.skipped), (0, 24));
}

#[test]
fn any_run_repeats_alone_from_its_row() {
    let tmp = TempDir::new().unwrap();
    // The built-in narrow passage with its own geometry settings, 20 s per run.
    let sweep_file = tmp.path().join("np.toml");
    fs::write(
        &sweep_file,
        "version = 1\nreplicates = 2\nseed = 40\nseeding = \"per-replicate\"\n\
         [fixed]\njitter = 0.1\nduration = 20\n\
         [axes]\nmethod = [\"cbf-cos\", \"cbf-perturb\"]\ngap = [2.0, 3.0]\nrobots = [20, 7]\ncruise_speed = [0.12]\n",
    )
    .unwrap();
    let dir = tmp.path().join("np");
    ok_sweep(&sweep_file, &dir, Flags::default());
    let runs = rows(&dir.join("runs.csv"));
    assert_eq!(runs.len(), 16);
    assert_eq!(runs[3]["seed"], "41"); // per-replicate: base + replicate
    for r in [&runs[3], &runs[12]] {
        let cfg = dir.join(format!(
            "configs/config-{:04}.toml",
            r["config"].parse::<usize>().unwrap()
        ));
        let one = tmp.path().join(format!("run-{}", r["run"]));
        let mut spec = phaseswarm_scenario::load_spec(&cfg).unwrap();
        spec.base.seed = r["seed"].parse().unwrap();
        let sc = spec.resolve().unwrap();
        let sel = phaseswarm_runs::output::OutputSelection {
            trajectories: false,
        };
        phaseswarm_runs::output::run_to_dir(&sc, spec.jitter, &one, sel, false, 1).unwrap();
        let sum: serde_json::Value =
            serde_json::from_str(&read(&one.join("summary.json"))).unwrap();
        let cell = |k: &str| -> String {
            match &sum[k] {
                serde_json::Value::Null => String::new(),
                v => v.to_string(),
            }
        };
        for k in [
            "success_time",
            "stall_time",
            "min_pair_distance",
            "min_pair_distance_time",
            "min_obstacle_clearance",
            "final_center_distance",
            "qp_relaxed_count",
            "max_relaxation",
            "steps",
        ] {
            let (want, got) = (r[k].parse::<f64>().ok(), cell(k).parse::<f64>().ok());
            assert_eq!(
                want,
                got,
                "run {} {k}: runs.csv {:?}, the run alone {:?}",
                r["run"],
                r[k],
                cell(k)
            );
        }
        assert_eq!(sum["robots"].to_string(), r["robots"]);
        assert_eq!(sum["method"].as_str(), Some(r["method"].as_str()));
    }
}

/// A progress display that asks the batch to stop once `limit` runs are done.
struct StopAfter {
    done: AtomicU64,
    limit: u64,
}

impl Progress for StopAfter {
    fn inc(&self) {
        self.done.fetch_add(1, Ordering::Relaxed);
    }
    fn cancelled(&self) -> bool {
        self.done.load(Ordering::Relaxed) >= self.limit
    }
}

#[test]
fn an_interrupted_sweep_resumes_to_the_same_files() {
    let tmp = TempDir::new().unwrap();
    let sweep_file = fixture("long.toml");
    let full = tmp.path().join("full");
    ok_sweep(&sweep_file, &full, Flags::default());
    let total = data_rows(&full.join("runs.csv"));
    assert_eq!(total, 120);
    // Stop a sweep mid-way (the batch is cancelled; the runs under way are recorded).
    let cut = tmp.path().join("cut");
    let stop = StopAfter {
        done: AtomicU64::new(0),
        limit: 15,
    };
    let flags = Flags {
        progress: Some(&stop),
        ..Flags::default()
    };
    assert!(sweep(&sweep_file, &cut, flags).is_err());
    let done = data_rows(&cut.join("runs.csv"));
    assert!(
        done > 0 && done < total,
        "the sweep was not interrupted mid-way ({done} of {total} rows)"
    );
    assert!(!cut.join("summary.csv").exists());
    // A write cut short: a last line without its newline.
    let mut f = fs::OpenOptions::new()
        .append(true)
        .open(cut.join("runs.csv"))
        .unwrap();
    f.write_all(b"119,1,59,126,cbf-pert").unwrap();
    drop(f);
    let again = ok_sweep(&sweep_file, &cut, Flags::default());
    assert_eq!(again.outcome.skipped as usize, done);
    assert_eq!(
        runs_without_wall_clock(&full),
        runs_without_wall_clock(&cut)
    );
    for f in [
        "summary.csv",
        "sweep.resolved.toml",
        "shard.json",
        "configs/config-0001.toml",
    ] {
        assert_eq!(read(&full.join(f)), read(&cut.join(f)), "{f}");
    }
    assert_eq!(files(&full), files(&cut));
}

#[test]
fn shards_merge_into_the_single_machine_files() {
    let tmp = TempDir::new().unwrap();
    let sweep_file = fixture("small.toml");
    let whole = tmp.path().join("whole");
    ok_sweep(&sweep_file, &whole, Flags::default());
    let shard = |k: u32| tmp.path().join(format!("shard-{k}"));
    for k in 0..3 {
        let name = format!("{k}/3");
        let flags = Flags {
            shard: Some(&name),
            ..Flags::default()
        };
        let w = ok_sweep(&sweep_file, &shard(k), flags);
        assert_eq!(w.outcome.shard_runs, 8);
        // Exactly its share: round robin over run indices.
        let runs = rows(&shard(k).join("runs.csv"));
        assert_eq!(runs.len(), 8);
        assert!(
            runs.iter()
                .all(|r| r["run"].parse::<u32>().unwrap() % 3 == k)
        );
        assert!(!shard(k).join("summary.csv").exists());
    }
    let merged = tmp.path().join("merged");
    // Any order of the directories.
    let (_, n) = merge(&[&shard(2), &shard(0), &shard(1)], &merged).unwrap();
    assert_eq!(n, 3);
    assert_eq!(
        runs_without_wall_clock(&whole),
        runs_without_wall_clock(&merged)
    );
    assert_eq!(files(&whole), files(&merged));
    for f in files(&whole) {
        if f != Path::new("runs.csv") {
            assert_eq!(
                fs::read(whole.join(&f)).unwrap(),
                fs::read(merged.join(&f)).unwrap(),
                "{} differs",
                f.display()
            );
        }
    }
    // Merging again into the same directory is fine.
    merge(&[&shard(0), &shard(1), &shard(2)], &merged).unwrap();
    // Bad merges: nothing is written.
    let none = tmp.path().join("none");
    let (s0, s1, s2) = (shard(0), shard(1), shard(2));
    bad_with(merge(&[&s0, &s1], &none), &["shard 2/3 is missing"]);
    bad_with(merge(&[&s0, &s0, &s1, &s2], &none), &["given twice"]);
    bad_with(merge(&[&s0, &whole], &none), &["cut differently"]);
    bad_with(
        merge(&[tmp.path()], &none),
        &["not a sweep output directory"],
    );
    bad_with(merge(&[&s0, &s1, &s2], &s1), &["is not an earlier merge"]);
    // An unfinished shard.
    let runs = s1.join("runs.csv");
    let t = read(&runs);
    let cut: Vec<&str> = t.lines().take(5).collect();
    fs::write(&runs, cut.join("\n") + "\n").unwrap();
    bad_with(
        merge(&[&s0, &s1, &s2], &none),
        &["holds 4 of the 8 runs of shard 1/3", "run it again"],
    );
    assert!(!none.exists());
    // Another sweep's shard.
    let other = tmp.path().join("other");
    let flags = Flags {
        shard: Some("0/3"),
        ..Flags::default()
    };
    ok_sweep(&fixture("long.toml"), &other, flags);
    bad_with(merge(&[&s0, &other], &none), &["hold different sweeps"]);
    assert!(!none.exists());
}

#[test]
fn failed_runs_are_recorded_and_the_sweep_goes_on() {
    let tmp = TempDir::new().unwrap();
    let dir = tmp.path().join("e");
    let w = ok_sweep(&fixture("errors.toml"), &dir, Flags::default());
    let c = &w.plan.configs[1];
    assert!(c.spec.is_err());
    assert_eq!(
        w.plan.describe(c),
        "gamma = -1, jitter = 0.1, tc = 0.02, duration = 25"
    );
    let t = read(&dir.join("runs.csv"));
    let lines: Vec<&str> = t.lines().collect();
    assert_eq!(lines.len(), 9);
    let status = |i: usize| lines[i + 1].split(',').nth(10).unwrap().to_string();
    assert_eq!((status(0), status(1)), ("ok".into(), "ok".into()));
    assert_eq!(status(2), "error");
    assert!(
        lines[3].contains("gamma: parameter `gamma` = -1 is invalid"),
        "{}",
        lines[3]
    );
    assert_eq!(status(4), "error");
    assert!(
        lines[5].contains("\"robots.jitter: no jittered layout with amplitude 5000"),
        "{}",
        lines[5]
    );
    assert_eq!(status(6), "error");
    assert!(
        lines[7].contains("gamma · tc = 4 must be below 1"),
        "{}",
        lines[7]
    );
    let summary = rows(&dir.join("summary.csv"));
    assert_eq!(
        summary
            .iter()
            .map(|r| r["errors"].as_str())
            .collect::<Vec<_>>(),
        vec!["0", "2", "2", "2"]
    );
    assert_eq!(summary[1]["success_rate"], "");
    assert_eq!(summary[3]["non_finite"], "0");
    assert_eq!(summary[0]["success_rate"], "1");
    // No configuration file for a configuration that cannot be built.
    assert!(dir.join("configs/config-0000.toml").exists());
    assert!(!dir.join("configs/config-0001.toml").exists());
    assert!(dir.join("plots/success_by_configuration.png").exists());
}

#[test]
fn bad_input_is_refused_and_writes_nothing() {
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("out");
    let write = |name: &str, body: &str| {
        let p = tmp.path().join(name);
        fs::write(&p, body).unwrap();
        p
    };
    let cases: Vec<(PathBuf, Vec<&str>)> = vec![
        (
            write(
                "unknown.toml",
                "version = 1\n[axes]\nc = [0, 1]\nspeed = [1]\n",
            ),
            vec![
                "unknown.toml:4: axes.speed: unknown setting `speed`",
                "cruise_speed",
            ],
        ),
        (
            write(
                "method.toml",
                "version = 1\n[axes]\nmethod = [\"cbf\", \"cbf-coss\"]\n",
            ),
            vec![
                "method.toml:3: axes.method[1]: unknown value \"cbf-coss\"",
                "cbf-perturb",
            ],
        ),
        (
            write(
                "zip.toml",
                "version = 1\nmode = \"zip\"\n[axes]\nc = [0, 1]\ngap = [2.0]\n",
            ),
            vec!["zip.toml:5: axes.gap", "equal length"],
        ),
        (
            write("type.toml", "version = 1\n[fixed]\njitter = \"big\"\n"),
            vec!["type.toml:3: fixed.jitter: expected a number, found string"],
        ),
        (
            write("toml.toml", "version = 1\n[axes\n"),
            vec!["toml.toml:2", "invalid TOML"],
        ),
        (
            write("scen.toml", "version = 1\nscenario = \"nowhere.toml\"\n"),
            vec!["scen.toml: scenario:", "nowhere.toml", "cannot read"],
        ),
        (
            write("count.toml", "version = 1\nreplicates = 0\n"),
            vec!["count.toml:2: replicates: must be an integer from 1"],
        ),
        (
            tmp.path().join("missing.toml"),
            vec!["missing.toml: cannot read the sweep file"],
        ),
    ];
    for (file, needles) in &cases {
        bad_with(sweep(file, &out, Flags::default()), needles);
        assert!(!out.exists(), "{} left output", file.display());
    }
    let good = fixture("small.toml");
    let shard = |s| Flags {
        shard: Some(s),
        ..Flags::default()
    };
    bad_with(
        sweep(&good, &out, shard("4/4")),
        &["--shard 4/4", "smaller than N"],
    );
    bad_with(sweep(&good, &out, shard("x")), &["--shard x", "K/N"]);
    assert!(!out.exists());
    // A directory of another sweep, or not a sweep's at all.
    ok_sweep(&good, &out, Flags::default());
    let before = read(&out.join("runs.csv"));
    bad_with(
        sweep(&fixture("long.toml"), &out, Flags::default()),
        &[
            "holds the results of a different sweep",
            "sweep.resolved.toml differs at line",
        ],
    );
    bad_with(
        sweep(&good, &out, shard("0/2")),
        &["holds shard 0/1 of this sweep, not 0/2"],
    );
    assert_eq!(read(&out.join("runs.csv")), before);
    let foreign = tmp.path().join("foreign");
    fs::create_dir(&foreign).unwrap();
    fs::write(foreign.join("notes.txt"), "mine").unwrap();
    bad_with(
        sweep(&good, &foreign, Flags::default()),
        &["is not a sweep's output directory"],
    );
    assert_eq!(files(&foreign), vec![PathBuf::from("notes.txt")]);
    // A damaged runs.csv is reported, not overwritten.
    fs::write(
        out.join("runs.csv"),
        before.replacen("\n1,0,1,", "\n1,0,1,xx", 1),
    )
    .unwrap();
    bad_with(
        sweep(&good, &out, Flags::default()),
        &["runs.csv:3:", "damaged"],
    );
    bad_with(
        study("nope", &tmp.path().join("st")),
        &["unknown study `nope`", "paper, robust, faults"],
    );
}

#[test]
fn replicates_override_the_file_and_force_replaces_the_directory() {
    let tmp = TempDir::new().unwrap();
    let dir = tmp.path().join("trial");
    let small = fixture("small.toml");
    let one = || Flags {
        replicates: Some(1),
        ..Flags::default()
    };
    // 2 methods × 3 values of c × 1 replicate instead of 4.
    ok_sweep(&small, &dir, one());
    assert_eq!(data_rows(&dir.join("runs.csv")), 6);
    assert!(read(&dir.join("sweep.resolved.toml")).contains("replicates = 1"));
    for r in rows(&dir.join("summary.csv")) {
        assert_eq!(r["runs"], "1");
        assert!(r.contains_key("deadlock_rate") && r.contains_key("below_rs_rate"));
    }
    // The same trial again is the same sweep: resumed, nothing run again.
    let again = ok_sweep(&small, &dir, one());
    assert_eq!((again.outcome.ran, again.outcome.skipped), (0, 6));
    // The file's own replicates are another sweep: refused, then force starts over.
    bad_with(
        sweep(&small, &dir, Flags::default()),
        &["holds the results of a different sweep"],
    );
    assert_eq!(data_rows(&dir.join("runs.csv")), 6);
    fs::write(dir.join("notes.txt"), "x").unwrap();
    let force = Flags {
        force: true,
        ..Flags::default()
    };
    ok_sweep(&small, &dir, force);
    assert_eq!(data_rows(&dir.join("runs.csv")), 24);
    assert!(!dir.join("notes.txt").exists(), "force keeps old files");
}
