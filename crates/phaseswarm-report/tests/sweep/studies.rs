//! Studies: a study directory of other files refused, the `robust`, `paper` (and the full,
//! ignored `paper`) and `faults` studies run and reported.

use super::*;
use std::collections::HashMap;
use tempfile::TempDir;

/// The study `name` into `dir` ([`study`]); its `STUDY.md`, which must hold each of `needles`.
fn study_md(name: &str, dir: &Path, needles: &[&str]) -> String {
    study(name, dir).unwrap();
    let md = read(&dir.join("STUDY.md"));
    for needle in needles {
        assert!(md.contains(needle), "STUDY.md lacks {needle:?}:\n{md}");
    }
    md
}

/// The rows of `runs.csv` of the study sweep `dir`: `settings` settings of every one of
/// `methods`, in file order, each run ok on the held-out seed (replicate r has seed 1000 + r).
fn held_out_runs(dir: &Path, settings: usize, methods: &[&str]) -> Vec<HashMap<String, String>> {
    let runs = rows(&dir.join("runs.csv"));
    let sweep = dir.display();
    assert_eq!(runs.len(), settings * methods.len(), "{sweep}");
    for r in &runs {
        assert_eq!(r["seed"], "1000", "{sweep}");
        assert_eq!(r["status"], "ok", "{sweep}: {r:?}");
    }
    let got: Vec<&str> = runs
        .iter()
        .take(methods.len())
        .map(|r| r["method"].as_str())
        .collect();
    assert_eq!(got, methods, "{sweep}: every method, in file order");
    runs
}

#[test]
fn a_study_directory_holding_other_files_is_refused() {
    let tmp = TempDir::new().unwrap();
    let dir = tmp.path().join("study");
    fs::create_dir_all(&dir).unwrap();
    fs::write(dir.join("thesis.tex"), "x").unwrap();
    bad_with(study("paper", &dir), &["`thesis.tex`", "--force"]);
    assert_eq!(read(&dir.join("thesis.tex")), "x");
}

#[test]
fn the_robust_study_runs_every_method_on_held_out_seeds() {
    let tmp = TempDir::new().unwrap();
    let dir = tmp.path().join("robust");
    study_md(
        "robust",
        &dir,
        &[
            "# phaseswarm study `robust`",
            "`phaseswarm study robust --replicates 1`",
            "## Arrive-and-stay rate by setting and method",
            "## Failure modes by method, over every setting",
            "| `cbf-perturb` |",
            "| gap: gap = 2 |",
            "| size-78 |",
            "| size-large: robots = 150 |",
            "| leader: leader = back |",
            "| course-slalom |",
            "| course-forest |",
            "## Flow through the gap",
            "| size-large: robots = 150 | `cbf-robust` |",
            "## Safety",
            "| runs below r_so − 1e-6 |",
            "(gap/plots/arrived_vs_method.png)",
        ],
    );
    assert!(dir.join("scenes/scenarios/course-slalom.toml").is_file());
    assert!(dir.join("scenes/scenarios/course-forest.toml").is_file());
    let methods = [
        "forces",
        "cbf",
        "cbf-cos",
        "cbf-perturb",
        "cbf-rhr",
        "cbf-yield",
        "cbf-robust",
    ];
    let modes = [
        "reached",
        "leader-encircled",
        "jammed-at-gap",
        "split",
        "stalled-other",
        "timeout-moving",
    ];
    for (sweep, settings) in [
        ("gap", 3),
        ("size", 3),
        ("size-78", 1),
        ("size-large", 2),
        ("speed", 4),
        ("leader", 2),
        ("course-slalom", 1),
        ("course-forest", 1),
    ] {
        let runs = held_out_runs(&dir.join(sweep), settings, &methods);
        for r in &runs {
            assert!(modes.contains(&r["failure_mode"].as_str()), "{r:?}");
            assert_eq!(
                r["arrived_and_stayed"] == "1",
                r["failure_mode"] == "reached"
            );
            if r["arrived_and_stayed"] == "1" {
                assert_eq!(r["success"], "1");
            }
        }
        // The modes partition the runs that started.
        for row in rows(&dir.join(sweep).join("summary.csv")) {
            let total: u64 = modes
                .iter()
                .map(|m| {
                    row[&format!("mode_{}", m.replace('-', "_"))]
                        .parse::<u64>()
                        .unwrap()
                })
                .sum();
            assert_eq!(total.to_string(), row["started"], "{sweep}: {row:?}");
            assert_eq!(row["arrived"], row["mode_reached"]);
        }
    }
    // Safety of the paper's CBF methods on every setting (r_s = 0.8 m, r_so = 0.4 m). Not
    // `cbf-perturb` at 8 N: its obstacle clearance dips about 10 µm below r_so (seed 1000, gap
    // 2.0 m: 0.3999904 m, no relaxed QP), a sampled-data effect of the large perturbation that
    // STUDY.md's safety table reports.
    for sweep in [
        "gap",
        "size",
        "size-78",
        "speed",
        "course-slalom",
        "course-forest",
    ] {
        for r in rows(&dir.join(sweep).join("runs.csv")) {
            if r["method"] != "forces" && r["method"] != "cbf-perturb" {
                let d: f64 = r["min_pair_distance"].parse().unwrap();
                let c: f64 = r["min_obstacle_clearance"].parse().unwrap();
                assert!(d >= 0.8 - 1e-6 && c >= 0.4 - 1e-6, "{sweep}: {r:?}");
            }
        }
    }
}

#[test]
fn the_paper_study_runs_and_reports() {
    let tmp = TempDir::new().unwrap();
    let dir = tmp.path().join("study");
    let md = study_md(
        "paper",
        &dir,
        &[
            "# phaseswarm study `paper`",
            "`phaseswarm study paper --replicates 1`",
            "## The three methods of Section 4",
            "## `cbf-cos` against the phase-shift weight c",
            "## `cbf-cos` against the gap width",
            "## `cbf-cos` against the leader's cruise speed",
            "## `cbf-cos` against the swarm size",
            "## The baseline the paper argues against: `cbf-perturb`",
            "**What the numbers say.**",
            "Check: a = 0 and `cbf` give identical runs for 1 of 1 seeds, as they must",
            "## Timing",
            "Benchmark: the `methods` sweep — 3 runs of 10000 steps with 20 robots — took",
            "(methods/plots/success_vs_method.png)",
            "(phase-shift/plots/success_vs_c.png)",
            "(size/plots/success_vs_robots.png)",
        ],
    );
    for (sweep, configs) in [
        ("methods", 3),
        ("phase-shift", 5),
        ("gap", 3),
        ("speed", 4),
        ("size", 3),
        ("perturbation", 5),
    ] {
        assert_eq!(
            rows(&dir.join(sweep).join("summary.csv")).len(),
            configs,
            "{sweep}"
        );
        assert!(dir.join(sweep).join("plots").is_dir());
    }
    // Run again: everything is done; the timing of the first session is kept.
    let bench = |md: &str| {
        md.lines()
            .find(|l| l.starts_with("Benchmark:"))
            .map(String::from)
    };
    let first = bench(&md).expect("benchmark line");
    assert!(first.contains("threads;"), "{first}");
    study("paper", &dir).unwrap();
    let again = read(&dir.join("STUDY.md"));
    assert_eq!(
        bench(&again).unwrap().split("; this session").next(),
        first.split("; this session").next()
    );
    assert!(dir.join("timing.json").exists());
    let size = rows(&dir.join("size/runs.csv"));
    assert_eq!(
        size.iter()
            .map(|r| r["robots"].as_str())
            .collect::<Vec<_>>(),
        vec!["10", "20", "40"]
    );
    // robots = 20 is the shipped scene: the same run as cbf-cos in the methods sweep.
    let methods = rows(&dir.join("methods/runs.csv"));
    for k in [
        "success_time",
        "stall_time",
        "min_pair_distance",
        "final_center_distance",
    ] {
        assert_eq!(size[1][k], methods[2][k], "{k}");
    }
}

/// The full `paper` study (4,600 runs of 10,000 steps): `cargo test --release -p
/// phaseswarm-report --test sweep -- --ignored --nocapture`. Prints the benchmark line of STUDY.md.
#[test]
#[ignore = "the full study takes minutes"]
fn full_paper_study() {
    let dir = std::env::var_os("PHASESWARM_STUDY_OUT")
        .map(PathBuf::from)
        .unwrap_or_else(|| std::env::temp_dir().join("phaseswarm-study-paper"));
    use phaseswarm_report::study as report;
    let plans = phaseswarm_runs::study::plans("paper", &dir, None).unwrap();
    let done = report::run("paper", &dir, plans, 2, |_: &str| NoProgress, |_, _| {}).unwrap();
    report::write_report("paper", &done, &dir, 2, None, 1.0).unwrap();
    let md = read(&dir.join("STUDY.md"));
    let bench = md
        .lines()
        .find(|l| l.starts_with("Benchmark:"))
        .expect("benchmark line");
    println!("{bench}");
}

#[test]
fn the_faults_study_runs_every_fault_model_and_says_what_safety_rests_on() {
    let tmp = TempDir::new().unwrap();
    let dir = tmp.path().join("faults");
    study_md(
        "faults",
        &dir,
        &[
            "# phaseswarm study `faults`",
            "`phaseswarm study faults --replicates 1`",
            "## Headline",
            "## Arrive-and-stay rate by fault level and method",
            "## Safety by fault level: guaranteed, observed, broken",
            "| noise: noise = 0.1, faults.noise.margin = true | robust margin:",
            "| noise: noise = 0.1, faults.noise.margin = false | none |",
            "| leader: faults.failures.mode = vanish |",
            "| input-limit: faults.input_limit.u_max = 1 |",
            "(loss/plots/arrived_vs_faults.messages.loss.png)",
            "runs with a robot cut off · arrive and stay without them",
        ],
    );
    let methods = [
        "cbf",
        "cbf-cos",
        "cbf-perturb",
        "cbf-rhr",
        "cbf-yield",
        "cbf-robust",
    ];
    for (sweep, levels) in [
        // 4 noise levels × margin off/on, less noise 0 with the margin (its margin is zero).
        ("noise", 7),
        ("loss", 4),
        ("delay", 4),
        ("failures", 4),
        ("failures-random", 3),
        ("leader", 2),
        ("takeover", 2),
        ("input-limit", 7),
    ] {
        held_out_runs(&dir.join(sweep), levels, &methods);
    }
    assert!(
        !rows(&dir.join("noise").join("runs.csv"))
            .iter()
            .any(|r| r["noise"] == "0" && r["faults.noise.margin"] == "true"),
        "noise 0 runs once, without the margin"
    );
    // The fault columns: every failure run reports the failed robots, every limited run its
    // steps at the limit.
    for r in rows(&dir.join("failures").join("runs.csv")) {
        // No failure: that run has no active fault model, and its fault cells are empty.
        let want = match r["faults.failures.count"].as_str() {
            "0" => "",
            n => n,
        };
        assert_eq!(r["robots_failed"], want, "{r:?}");
        // A run with a stopped robot says how many running ones it cut off (a count).
        if want.is_empty() {
            assert_eq!(r["robots_cut_off"], "", "{r:?}");
        } else {
            r["robots_cut_off"].parse::<usize>().expect("a count");
        }
    }
    for r in rows(&dir.join("leader").join("runs.csv")) {
        assert_eq!(r["leader_failed_time"], "30", "{r:?}");
    }
    for r in rows(&dir.join("takeover").join("runs.csv")) {
        assert_eq!(r["leader_failed_time"], "60", "{r:?}");
    }
    for r in rows(&dir.join("input-limit").join("runs.csv")) {
        let limited = r["faults.input_limit.u_max"] != "inf";
        assert_eq!(r["input_limited_count"].is_empty(), !limited, "{r:?}");
    }
}
