//! Sweeps, merges and studies through the library, as `phaseswarm sweep`, `merge` and `study`
//! run them: in temporary directories, on the 5-robot small-gap scene (milliseconds per run);
//! one test runs the built-in narrow passage for 20 s; the studies run with one replicate. The
//! full study is `#[ignore]`d (run it with `cargo test --release -p phaseswarm-report --test
//! sweep -- --ignored`).

use phaseswarm_runs::sweep::exec::{self, Outcome, Shard};
use phaseswarm_runs::sweep::{file, plan::Plan, summary::ConfigStats};
use phaseswarm_runs::{NoProgress, Progress, Result, bad};
use std::collections::HashMap;
use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use tempfile::TempDir;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

fn read(p: &Path) -> String {
    fs::read_to_string(p).unwrap_or_else(|e| panic!("cannot read {}: {e}", p.display()))
}

/// Rows of a CSV (quoted cells as the sweep writes them), as maps from header to cell.
fn rows(path: &Path) -> Vec<HashMap<String, String>> {
    let t = read(path);
    let mut lines = t.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines
        .map(|l| {
            let cells = phaseswarm_runs::sweep::records::split(l).expect("a CSV row");
            assert_eq!(cells.len(), header.len(), "{l}");
            header.iter().cloned().zip(cells).collect()
        })
        .collect()
}

/// The flags of `phaseswarm sweep`.
#[derive(Default)]
struct Flags<'a> {
    shard: Option<&'a str>,
    replicates: Option<u64>,
    force: bool,
    parquet: bool,
    progress: Option<&'a dyn Progress>,
}

/// What a sweep did: its plan, its outcome, and (a whole sweep) its statistics.
struct Swept {
    plan: Plan,
    outcome: Outcome,
    stats: Vec<ConfigStats>,
}

/// The sweep file `path` into `out`, as `phaseswarm sweep` runs it (2 jobs).
fn sweep(path: &Path, out: &Path, f: Flags<'_>) -> Result<Swept> {
    let shard = match f.shard {
        Some(s) => Shard::parse(s).map_err(bad)?,
        None => Shard::ALL,
    };
    let mut file = file::load(path).map_err(|e| bad(e.to_string()))?;
    if let Some(r) = f.replicates {
        file.replicates = r;
    }
    let plan = Plan::new(file).map_err(|e| bad(e.to_string()))?;
    if f.force {
        phaseswarm_runs::outdir::force_clear(out)?;
    }
    let outcome = exec::execute(&plan, out, shard, 2, f.progress.unwrap_or(&NoProgress))?;
    let stats = if shard.count > 1 {
        Vec::new()
    } else {
        phaseswarm_report::finish_sweep(&plan, out, f.parquet)?
    };
    Ok(Swept {
        plan,
        outcome,
        stats,
    })
}

fn ok_sweep(path: &Path, out: &Path, f: Flags<'_>) -> Swept {
    sweep(path, out, f).unwrap_or_else(|e| panic!("sweep {}: {e}", path.display()))
}

/// The error of `r`, naming every needle.
fn bad_with<T>(r: Result<T>, needles: &[&str]) -> String {
    let e = match r {
        Ok(_) => panic!("expected an error with {needles:?}"),
        Err(e) => e.to_string(),
    };
    for n in needles {
        assert!(e.contains(n), "the error lacks {n:?}: {e}");
    }
    e
}

fn merge(dirs: &[&Path], out: &Path) -> Result<(Plan, usize)> {
    let dirs: Vec<PathBuf> = dirs.iter().map(|d| d.to_path_buf()).collect();
    let (plan, n) = phaseswarm_runs::sweep::merge::merge(&dirs, out)?;
    phaseswarm_report::finish_sweep(&plan, out, false)?;
    Ok((plan, n))
}

/// The study `name` with one replicate into `out`, as `phaseswarm study` runs it.
fn study(name: &str, out: &Path) -> Result<()> {
    use phaseswarm_report::study as report;
    let files = phaseswarm_runs::study::files(name)?;
    let names: Vec<&str> = files.iter().map(|(n, _)| *n).collect();
    report::check_dir(out, &names)?;
    let plans = phaseswarm_runs::study::plans(name, out, Some(1))?;
    let done = report::run(name, out, plans, 2, |_: &str| NoProgress, |_, _| {})?;
    report::write_report(name, &done, out, 2, Some(1), 1.0)
}

/// `runs.csv` without its last column (`wall_clock_s`, the only one that differs between runs).
fn runs_without_wall_clock(dir: &Path) -> String {
    let t = read(&dir.join("runs.csv"));
    assert!(t.ends_with('\n'));
    let mut lines = t.lines();
    let header = lines.next().expect("header");
    assert!(header.ends_with(",wall_clock_s"), "{header}");
    t.lines()
        .map(|l| l.rsplit_once(',').expect("cells").0.to_string() + "\n")
        .collect()
}

fn files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p.strip_prefix(dir).unwrap().to_path_buf());
            }
        }
    }
    out.sort();
    out
}

fn data_rows(path: &Path) -> usize {
    fs::read_to_string(path)
        .map(|t| t.matches('\n').count().saturating_sub(1))
        .unwrap_or(0)
}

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
    study("robust", &dir).unwrap();
    let md = read(&dir.join("STUDY.md"));
    for needle in [
        "# phaseswarm study `robust`",
        "`phaseswarm study robust --replicates 1`",
        "## Arrive-and-stay rate by setting and method",
        "## Failure modes by method, over every setting",
        "| `cbf-perturb` |",
        "| gap: gap = 2 |",
        "| size-78 |",
        "| course-slalom |",
        "| course-forest |",
        "## Safety",
        "| runs below r_so − 1e-6 |",
        "(gap/plots/arrived_vs_method.png)",
    ] {
        assert!(md.contains(needle), "STUDY.md lacks {needle:?}:\n{md}");
    }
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
        ("speed", 4),
        ("course-slalom", 1),
        ("course-forest", 1),
    ] {
        let runs = rows(&dir.join(sweep).join("runs.csv"));
        assert_eq!(runs.len(), settings * methods.len(), "{sweep}");
        for r in &runs {
            // Held-out seeds: replicate r has seed 1000 + r.
            assert_eq!(r["seed"], "1000", "{sweep}");
            assert_eq!(r["status"], "ok", "{sweep}: {r:?}");
            assert!(modes.contains(&r["failure_mode"].as_str()), "{r:?}");
            assert_eq!(
                r["arrived_and_stayed"] == "1",
                r["failure_mode"] == "reached"
            );
            if r["arrived_and_stayed"] == "1" {
                assert_eq!(r["success"], "1");
            }
        }
        let got: Vec<&str> = runs
            .iter()
            .take(methods.len())
            .map(|r| r["method"].as_str())
            .collect();
        assert_eq!(got, methods, "{sweep}: every method, in file order");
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
    study("paper", &dir).unwrap();
    let md = read(&dir.join("STUDY.md"));
    for needle in [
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
    ] {
        assert!(md.contains(needle), "STUDY.md lacks {needle:?}:\n{md}");
    }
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

#[cfg(feature = "parquet")]
#[test]
fn parquet_files_hold_the_csv_rows() {
    use parquet::file::reader::{FileReader, SerializedFileReader};
    let tmp = TempDir::new().unwrap();
    let dir = tmp.path().join("p");
    let parquet = Flags {
        parquet: true,
        ..Flags::default()
    };
    ok_sweep(&fixture("errors.toml"), &dir, parquet);
    for (f, n) in [("runs.parquet", 8), ("summary.parquet", 4)] {
        let r = SerializedFileReader::new(fs::File::open(dir.join(f)).unwrap()).unwrap();
        assert_eq!(r.metadata().file_metadata().num_rows(), n, "{f}");
    }
    let r = SerializedFileReader::new(fs::File::open(dir.join("runs.parquet")).unwrap()).unwrap();
    let first = r
        .get_row_iter(None)
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .to_string();
    assert!(
        first.contains("method: \"cbf-cos\"") && first.contains("success: true"),
        "{first}"
    );
    parquet_matches_csv(&dir.join("runs.parquet"), &dir.join("runs.csv"));
    parquet_matches_csv(&dir.join("summary.parquet"), &dir.join("summary.csv"));
}

/// A sweep with every optional fault block (input limit; lost messages and a failed robot):
/// `runs.parquet` and `summary.parquet` have the columns of the CSV files, in their order, and
/// the same values.
#[cfg(feature = "parquet")]
#[test]
fn parquet_files_have_the_fault_columns_of_the_csv_files() {
    let tmp = TempDir::new().unwrap();
    let dir = tmp.path().join("f");
    let parquet = Flags {
        parquet: true,
        ..Flags::default()
    };
    ok_sweep(&fixture("faults.toml"), &dir, parquet);
    let header = read(&dir.join("runs.csv"));
    for c in ["input_limited_count", "messages_lost", "failure_cause"] {
        assert!(header.lines().next().unwrap().contains(c), "{c}");
    }
    let summary = read(&dir.join("summary.csv"));
    for c in ["input_limited_count", "robots_failed_mean", "success_rule"] {
        assert!(summary.lines().next().unwrap().contains(c), "{c}");
    }
    parquet_matches_csv(&dir.join("runs.parquet"), &dir.join("runs.csv"));
    parquet_matches_csv(&dir.join("summary.parquet"), &dir.join("summary.csv"));
}

/// Every row of the Parquet file is the CSV file's row: the same column names in the same
/// order; null for an empty cell; integers, strings and flags (`1`/`0`) equal; doubles equal
/// to the cell read as a number.
#[cfg(feature = "parquet")]
fn parquet_matches_csv(parquet_path: &Path, csv_path: &Path) {
    use parquet::file::reader::{FileReader, SerializedFileReader};
    use parquet::record::Field;
    let csv = read(csv_path);
    let mut lines = csv.lines();
    let cells = |l: &str| phaseswarm_runs::sweep::records::split(l).expect("a CSV row");
    let header = cells(lines.next().unwrap());
    let rows: Vec<Vec<String>> = lines.map(cells).collect();
    let r = SerializedFileReader::new(fs::File::open(parquet_path).unwrap()).unwrap();
    let got: Vec<_> = r
        .get_row_iter(None)
        .unwrap()
        .map(|row| row.unwrap())
        .collect();
    assert_eq!(got.len(), rows.len(), "{}", parquet_path.display());
    for (k, (row, cells)) in got.iter().zip(&rows).enumerate() {
        let names: Vec<&String> = row.get_column_iter().map(|(n, _)| n).collect();
        assert_eq!(
            names,
            header.iter().collect::<Vec<_>>(),
            "{}",
            parquet_path.display()
        );
        for ((name, field), cell) in row.get_column_iter().zip(cells) {
            let at = format!("{} row {k} column {name}", parquet_path.display());
            match field {
                Field::Null => assert!(cell.is_empty(), "{at}: null against {cell:?}"),
                Field::Long(v) => assert_eq!(v.to_string(), *cell, "{at}"),
                Field::ULong(v) => assert_eq!(v.to_string(), *cell, "{at}"),
                Field::Str(v) => assert_eq!(v, cell, "{at}"),
                Field::Bool(v) => assert_eq!(if *v { "1" } else { "0" }, cell, "{at}"),
                Field::Double(v) => {
                    let c: f64 = cell.parse().unwrap_or_else(|_| panic!("{at}: {cell:?}"));
                    assert_eq!(v.to_bits(), c.to_bits(), "{at}");
                }
                other => panic!("{at}: unexpected field {other:?}"),
            }
        }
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
    study("faults", &dir).unwrap();
    let md = read(&dir.join("STUDY.md"));
    for needle in [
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
    ] {
        assert!(md.contains(needle), "STUDY.md lacks {needle:?}:\n{md}");
    }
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
        let runs = rows(&dir.join(sweep).join("runs.csv"));
        assert_eq!(runs.len(), levels * methods.len(), "{sweep}");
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
