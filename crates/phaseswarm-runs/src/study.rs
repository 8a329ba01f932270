//! The named studies (`paper`, `robust`): sets of sweep files built into the library (and
//! shipped under `studies/NAME/`), each run into its own directory of the study directory by the
//! sweep executor; the timings of every session kept in `timing.json`. The wording of
//! `STUDY.md` is the caller's (the CLI's).

use crate::Progress;
use crate::atomic::write_atomic;
use crate::error::{Context, Result, bail};
use crate::sweep::exec::{self, Outcome, RUNS, Shard};
use crate::sweep::file;
use crate::sweep::plan::Plan;
use crate::sweep::records::RunRecord;
use crate::sweep::summary::ConfigStats;
use std::path::{Path, PathBuf};

/// The sweep files of the `paper` study, in the order `STUDY.md` reports them.
pub const PAPER: [(&str, &str); 6] = [
    (
        "methods",
        include_str!("../../../studies/paper/methods.toml"),
    ),
    (
        "phase-shift",
        include_str!("../../../studies/paper/phase-shift.toml"),
    ),
    ("gap", include_str!("../../../studies/paper/gap.toml")),
    ("speed", include_str!("../../../studies/paper/speed.toml")),
    ("size", include_str!("../../../studies/paper/size.toml")),
    (
        "perturbation",
        include_str!("../../../studies/paper/perturbation.toml"),
    ),
];

/// The sweep files of the `robust` study (every method × every setting, held-out seeds), in
/// the order `STUDY.md` reports them. The methods are each file's `method` axis: a new method is
/// one line per file, nothing here.
pub const ROBUST: [(&str, &str); 8] = [
    ("gap", include_str!("../../../studies/robust/gap.toml")),
    ("size", include_str!("../../../studies/robust/size.toml")),
    (
        "size-78",
        include_str!("../../../studies/robust/size-78.toml"),
    ),
    (
        "size-large",
        include_str!("../../../studies/robust/size-large.toml"),
    ),
    ("speed", include_str!("../../../studies/robust/speed.toml")),
    (
        "leader",
        include_str!("../../../studies/robust/leader.toml"),
    ),
    (
        "course-slalom",
        include_str!("../../../studies/robust/course-slalom.toml"),
    ),
    (
        "course-forest",
        include_str!("../../../studies/robust/course-forest.toml"),
    ),
];

/// Scenario files the `robust` and `faults` studies' sweep files name (relative to
/// `studies/NAME/`), built
/// in: written under `scenes/` of the study directory, in the repository's layout, before the
/// sweep files are read.
pub const ROBUST_SCENES: [(&str, &str); 2] = [
    (
        "scenarios/course-slalom.toml",
        include_str!("../../../scenarios/course-slalom.toml"),
    ),
    (
        "scenarios/course-forest.toml",
        include_str!("../../../scenarios/course-forest.toml"),
    ),
];

/// The sweep files of the `faults` study (one fault model per file, every method, held-out
/// seeds), in the order `STUDY.md` reports them.
pub const FAULTS: [(&str, &str); 13] = [
    ("noise", include_str!("../../../studies/faults/noise.toml")),
    ("loss", include_str!("../../../studies/faults/loss.toml")),
    ("delay", include_str!("../../../studies/faults/delay.toml")),
    (
        "failures",
        include_str!("../../../studies/faults/failures.toml"),
    ),
    (
        "failures-random",
        include_str!("../../../studies/faults/failures-random.toml"),
    ),
    (
        "leader",
        include_str!("../../../studies/faults/leader.toml"),
    ),
    (
        "takeover",
        include_str!("../../../studies/faults/takeover.toml"),
    ),
    (
        "input-limit",
        include_str!("../../../studies/faults/input-limit.toml"),
    ),
    (
        "real-conditions",
        include_str!("../../../studies/faults/real-conditions.toml"),
    ),
    (
        "real-conditions-slalom",
        include_str!("../../../studies/faults/real-conditions-slalom.toml"),
    ),
    (
        "real-conditions-forest",
        include_str!("../../../studies/faults/real-conditions-forest.toml"),
    ),
    (
        "actuation",
        include_str!("../../../studies/faults/actuation.toml"),
    ),
    ("field", include_str!("../../../studies/faults/field.toml")),
];

/// Known studies.
pub const STUDIES: [&str; 3] = ["paper", "robust", "faults"];

/// Wall-clock time of a sweep's runs, summed over the sessions that ran them (a study run again
/// resumes; `timing.json` in the study directory keeps the earlier sessions' times).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Timing {
    /// Runs timed.
    pub runs: u64,
    /// Their wall-clock seconds.
    pub seconds: f64,
    /// Sessions that ran some of them.
    pub sessions: u64,
    /// Threads of the last session.
    pub threads: u64,
}

/// The file of a study directory that keeps the timings of every session.
pub const TIMING: &str = "timing.json";

/// The timings of `dir/timing.json` by sweep name (empty when absent or damaged).
pub fn read_timings(dir: &Path) -> serde_json::Map<String, serde_json::Value> {
    std::fs::read_to_string(dir.join(TIMING))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v.as_object().cloned())
        .unwrap_or_default()
}

/// The timing of one sweep in [`read_timings`]' map (zero when absent).
pub fn timing_of(v: Option<&serde_json::Value>) -> Timing {
    let get = |k: &str| v.and_then(|v| v.get(k));
    Timing {
        runs: get("runs").and_then(|x| x.as_u64()).unwrap_or(0),
        seconds: get("seconds").and_then(|x| x.as_f64()).unwrap_or(0.0),
        sessions: get("sessions").and_then(|x| x.as_u64()).unwrap_or(0),
        threads: get("threads").and_then(|x| x.as_u64()).unwrap_or(0),
    }
}

/// The sweep files of the study `name`.
pub fn files(name: &str) -> Result<&'static [(&'static str, &'static str)]> {
    Ok(match name {
        "paper" => &PAPER,
        "robust" => &ROBUST,
        "faults" => &FAULTS,
        _ => bail!("unknown study `{name}` (known: {})", STUDIES.join(", ")),
    })
}

/// Write the scenes the study's sweep files name (the obstacle courses of the `robust` and
/// `faults` studies, under `out/scenes`) and return the directory the sweep files' relative
/// paths resolve against.
fn scenes(name: &str, out: &Path) -> Result<PathBuf> {
    if name != "robust" && name != "faults" {
        return Ok(".".into());
    }
    // The sweep files name their scenes relative to `studies/NAME/`: the scenes are written
    // under `out/scenes` so that those paths resolve.
    let scenes = out.join("scenes");
    for (path, text) in ROBUST_SCENES {
        let dest = scenes.join(path);
        if let Some(parent) = dest.parent() {
            std::fs::create_dir_all(parent)
                .with_context(|| format!("cannot create output directory {}", parent.display()))?;
        }
        write_atomic(&dest, text.as_bytes())?;
    }
    // The sweep files' directory must exist for `..` in their paths to resolve.
    let base = scenes.join("studies").join(name);
    std::fs::create_dir_all(&base)
        .with_context(|| format!("cannot create output directory {}", base.display()))?;
    Ok(base)
}

/// The plans of the study `name` (with `replicates` per configuration instead of the files'),
/// every sweep checked before anything runs; the scenes they name are written under `out`.
/// Every run ends once it has arrived and stayed ([`file::DEFAULT_STOP_WHEN_DECIDED`]); see
/// [`plans_with`].
pub fn plans(name: &str, out: &Path, replicates: Option<u64>) -> Result<Vec<(&'static str, Plan)>> {
    plans_with(name, out, replicates, None)
}

/// [`plans`], with `stop_when_decided` for every sweep instead of the files' (`Some(false)`:
/// `phaseswarm study --full-duration`, every run to its duration).
pub fn plans_with(
    name: &str,
    out: &Path,
    replicates: Option<u64>,
    stop_when_decided: Option<bool>,
) -> Result<Vec<(&'static str, Plan)>> {
    let files = files(name)?;
    let base_dir = scenes(name, out)?;
    let mut plans = Vec::new();
    for &(sweep_name, text) in files {
        let origin = format!("studies/{name}/{sweep_name}.toml");
        let mut sweep = file::parse(text, &origin, &base_dir)?;
        if let Some(r) = replicates {
            sweep.replicates = r;
        }
        if let Some(stop) = stop_when_decided {
            sweep.stop_when_decided = stop;
        }
        plans.push((sweep_name, Plan::new(sweep)?));
    }
    Ok(plans)
}

/// One sweep of a study, run and summarized.
pub struct SweepDone {
    /// The sweep's name in the study.
    pub name: &'static str,
    /// Its plan.
    pub plan: Plan,
    /// Its statistics per configuration.
    pub stats: Vec<ConfigStats>,
    /// Its runs, by run index.
    pub records: Vec<RunRecord>,
    /// What this session ran.
    pub outcome: Outcome,
    /// Its runs' wall-clock time over every session.
    pub timing: Timing,
}

/// Run the sweep `sweep_name` of a study into `out/sweep_name` (resuming), write its
/// `summary.csv`, add this session to `out/timing.json`, and read its runs back.
pub fn run_sweep(
    out: &Path,
    sweep_name: &'static str,
    plan: Plan,
    jobs: usize,
    progress: &dyn Progress,
) -> Result<SweepDone> {
    let dir = out.join(sweep_name);
    let outcome = exec::execute(&plan, &dir, Shard::ALL, jobs, progress)?;
    let stats = crate::sweep::finish(&plan, &dir, false)?;
    let mut timings = read_timings(out);
    let mut timing = timing_of(timings.get(sweep_name));
    if outcome.ran > 0 {
        timing.runs += outcome.ran;
        timing.seconds += outcome.seconds;
        timing.sessions += 1;
        timing.threads = jobs as u64;
    }
    timings.insert(
        sweep_name.to_string(),
        serde_json::json!({
            "runs": timing.runs,
            "seconds": timing.seconds,
            "sessions": timing.sessions,
            "threads": timing.threads,
        }),
    );
    let text = serde_json::to_string_pretty(&timings).context("cannot encode timing.json")?;
    write_atomic(&out.join(TIMING), (text + "\n").as_bytes())?;
    let records = exec::read_runs(&dir.join(RUNS), &plan, Shard::ALL)?
        .rows
        .into_values()
        .map(|(_, r)| r)
        .collect();
    Ok(SweepDone {
        name: sweep_name,
        plan,
        stats,
        records,
        outcome,
        timing,
    })
}

impl SweepDone {
    /// The statistics of the configuration whose `setting` is `value`.
    pub fn config(&self, setting: &str, value: &file::Scalar) -> Option<&ConfigStats> {
        self.stats.iter().find(|s| {
            self.plan
                .sweep
                .value(&self.plan.configs[s.config].combo, setting)
                == Some(value)
        })
    }

    /// The runs of configuration `config`.
    pub fn records_of(&self, config: usize) -> Vec<&RunRecord> {
        self.records.iter().filter(|r| r.config == config).collect()
    }
}
