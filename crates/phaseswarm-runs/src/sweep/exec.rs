//! Running a sweep: the output directory's state (fresh, resumed, or someone else's), runs in
//! parallel with every finished run appended to `runs.csv` and flushed, progress reported to
//! the caller's [`Progress`].

use super::plan::{BASE_COPY, Plan, config_file_name};
use super::records::{self, Metrics, RunRecord, Shape, Status};
use crate::atomic::write_atomic;
use crate::error::{Context, Result, bad, bail};
use crate::single::{Finished, SingleRun};
use crate::{NoProgress, Progress};
use phaseswarm_core::{Frame, Observer, SeriesRow};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::fs::{self, File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// File names of a sweep directory.
pub const RESOLVED: &str = "sweep.resolved.toml";
/// Per-run results.
pub const RUNS: &str = "runs.csv";
/// Which shard the directory holds.
pub const SHARD: &str = "shard.json";
/// Configuration files.
pub const CONFIGS: &str = "configs";

/// `--shard K/N`: runs whose index is K modulo N.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// K, from 0.
    pub index: u64,
    /// N.
    pub count: u64,
}

impl Shard {
    /// The whole sweep.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Parse `K/N` (0 ≤ K < N).
    pub fn parse(s: &str) -> Result<Shard, String> {
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| format!("--shard {s}: expected K/N, e.g. 0/4"))?;
        let k: u64 = k
            .trim()
            .parse()
            .map_err(|_| format!("--shard {s}: K = `{k}` is not a non-negative integer"))?;
        let n: u64 = n
            .trim()
            .parse()
            .map_err(|_| format!("--shard {s}: N = `{n}` is not a positive integer"))?;
        if n == 0 {
            return Err(format!("--shard {s}: N must be at least 1"));
        }
        if k >= n {
            return Err(format!(
                "--shard {s}: K must be smaller than N (shards are numbered 0 to {})",
                n - 1
            ));
        }
        Ok(Shard { index: k, count: n })
    }

    /// Whether run `r` belongs to this shard.
    pub fn has(&self, r: u64) -> bool {
        r % self.count == self.index
    }

    /// The runs of this shard among `total`.
    pub fn runs(&self, total: u64) -> impl Iterator<Item = u64> + '_ {
        (self.index..total).step_by(self.count as usize)
    }

    /// Number of runs of this shard among `total`.
    pub fn len(&self, total: u64) -> u64 {
        if total > self.index {
            (total - self.index).div_ceil(self.count)
        } else {
            0
        }
    }

    /// The content of `shard.json`.
    pub fn manifest(&self, total: u64) -> String {
        format!(
            "{{\n  \"shard\": {},\n  \"shards\": {},\n  \"shard_runs\": {},\n  \"sweep_runs\": {total}\n}}\n",
            self.index,
            self.count,
            self.len(total)
        )
    }

    /// Read `shard.json`.
    pub fn from_manifest(text: &str) -> Option<Shard> {
        let v: serde_json::Value = serde_json::from_str(text).ok()?;
        Some(Shard {
            index: v.get("shard")?.as_u64()?,
            count: v.get("shards")?.as_u64()?,
        })
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// The first line where two texts differ, for messages.
fn first_difference(a: &str, b: &str) -> String {
    for (i, (x, y)) in a.lines().zip(b.lines()).enumerate() {
        if x != y {
            return format!("line {}: `{}` here, `{}` in the sweep", i + 1, x, y);
        }
    }
    format!(
        "{} lines here, {} in the sweep",
        a.lines().count(),
        b.lines().count()
    )
}

/// The lines of `runs.csv` read back: complete records by run index.
pub struct Existing {
    /// Run index → the line as written (with its newline) and its record.
    pub rows: BTreeMap<u64, (String, RunRecord)>,
    /// Whether the file ended in the middle of a line (an interrupted write).
    pub partial_tail: bool,
}

/// Read `path` (a `runs.csv` written for `plan`). Records must be complete, belong to `shard`
/// and not repeat; a last line without its newline is reported as `partial_tail`.
pub fn read_runs(path: &Path, plan: &Plan, shard: Shard) -> Result<Existing> {
    let text =
        fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let header = plan.runs_header();
    let mut lines = text.split_inclusive('\n');
    match lines.next() {
        Some(h) if h.trim_end_matches('\n') == header => {}
        None => {}
        Some(h) => bail!(bad(format!(
            "{}: the header is not the one this sweep writes (found `{}`); the file belongs to another sweep or another phaseswarm version",
            path.display(),
            h.trim_end()
        ))),
    }
    let mut rows = BTreeMap::new();
    let mut partial_tail = false;
    for (i, line) in lines.enumerate() {
        if !line.ends_with('\n') {
            partial_tail = true;
            break;
        }
        let n = i + 2;
        let rec = RunRecord::parse(line.trim_end_matches('\n'), plan.columns.len())
            .map_err(|e| bad(format!("{}:{n}: {e}; the file is damaged", path.display())))?;
        if rec.run >= plan.total || !shard.has(rec.run) {
            bail!(bad(format!(
                "{}:{n}: run {} is not a run of shard {shard} of this sweep ({} runs)",
                path.display(),
                rec.run,
                plan.total
            )));
        }
        if rows.contains_key(&rec.run) {
            bail!(bad(format!(
                "{}:{n}: run {} appears twice",
                path.display(),
                rec.run
            )));
        }
        rows.insert(rec.run, (line.to_string(), rec));
    }
    Ok(Existing { rows, partial_tail })
}

/// Check that `dir` holds this sweep (or nothing), writing the files that describe it when it is
/// fresh. Returns whether the directory was resumed.
pub fn prepare_dir(dir: &Path, plan: &Plan, shard: Shard) -> Result<bool> {
    let resolved = dir.join(RESOLVED);
    let resumed = if resolved.exists() {
        let text = fs::read_to_string(&resolved)
            .with_context(|| format!("cannot read {}", resolved.display()))?;
        if text != plan.resolved {
            bail!(bad(format!(
                "{} holds the results of a different sweep ({} differs at {}); use another --out, or remove the directory to start over",
                dir.display(),
                RESOLVED,
                first_difference(&text, &plan.resolved)
            )));
        }
        if let Some(copy) = &plan.base_copy {
            let have = fs::read_to_string(dir.join(BASE_COPY)).unwrap_or_default();
            if &have != copy {
                bail!(bad(format!(
                    "{}: {BASE_COPY} differs from the sweep's scenario (was the scenario file edited?); use another --out, or remove the directory to start over",
                    dir.display()
                )));
            }
        }
        let manifest = fs::read_to_string(dir.join(SHARD)).unwrap_or_default();
        match Shard::from_manifest(&manifest) {
            Some(s) if s == shard => {}
            Some(s) => bail!(bad(format!(
                "{} holds shard {s} of this sweep, not {shard}; use another --out for each shard",
                dir.display()
            ))),
            None => bail!(bad(format!(
                "{}: {SHARD} is missing or damaged; remove the directory to start over",
                dir.display()
            ))),
        }
        true
    } else {
        if !crate::outdir::is_free(dir)? {
            bail!(bad(format!(
                "{} exists and is not a sweep's output directory (no {RESOLVED}); choose another --out",
                dir.display()
            )));
        }
        false
    };
    fs::create_dir_all(dir.join(CONFIGS))
        .with_context(|| format!("cannot create output directory {}", dir.display()))?;
    write_description(dir, plan, shard)?;
    Ok(resumed)
}

/// Write the files that describe the sweep: resolved sweep, base scenario copy, shard manifest,
/// configuration files. Identical for every shard of a sweep and for a merge.
pub fn write_description(dir: &Path, plan: &Plan, shard: Shard) -> Result<()> {
    fs::create_dir_all(dir.join(CONFIGS))
        .with_context(|| format!("cannot create {}", dir.join(CONFIGS).display()))?;
    if let Some(copy) = &plan.base_copy {
        write_atomic(&dir.join(BASE_COPY), copy.as_bytes())?;
    }
    for c in &plan.configs {
        if let Some(text) = &c.file {
            write_atomic(
                &dir.join(CONFIGS).join(config_file_name(c.combo.index)),
                text.as_bytes(),
            )?;
        }
    }
    write_atomic(&dir.join(SHARD), shard.manifest(plan.total).as_bytes())?;
    // Last: its presence marks the directory as this sweep's.
    write_atomic(&dir.join(RESOLVED), plan.resolved.as_bytes())
}

/// Counts the groups of the swarm (robots linked when within r_v) at every recorded frame.
struct ShapeObserver {
    visible_range: f64,
    target: phaseswarm_core::Vec2,
    target_radius: f64,
    shape: Shape,
    parent: Vec<usize>,
    /// Positions of the robots still running in the frame, reused.
    running: Vec<phaseswarm_core::Vec2>,
}

impl ShapeObserver {
    fn new(scenario: &phaseswarm_core::Scenario) -> Self {
        ShapeObserver {
            visible_range: scenario.params.visible_range,
            target: scenario.target,
            target_radius: scenario.target_radius,
            shape: Shape::default(),
            parent: Vec::new(),
            running: Vec::new(),
        }
    }

    fn find(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }

    /// Connected components of `xs` (linked when `‖x_i − x_j‖² ≤ r2`). (Sorting by x to stop
    /// each robot's partners early cost more than it saved: the swarm is compact in x.)
    fn groups(parent: &mut Vec<usize>, xs: &[phaseswarm_core::Vec2], r2: f64) -> usize {
        parent.clear();
        parent.extend(0..xs.len());
        let mut groups = xs.len();
        for (i, &x) in xs.iter().enumerate() {
            // One group cannot become fewer: the count is final.
            if groups <= 1 {
                break;
            }
            for (j, &y) in xs.iter().enumerate().skip(i + 1) {
                if (x - y).norm_sq() <= r2 {
                    let (a, b) = (Self::find(parent, i), Self::find(parent, j));
                    if a != b {
                        parent[a] = b;
                        groups -= 1;
                    }
                }
            }
        }
        groups
    }
}

impl Observer for ShapeObserver {
    fn wants_frames(&self) -> bool {
        true
    }
    fn record(&mut self, _row: &SeriesRow, frame: Option<&Frame>) {
        let Some(f) = frame else { return };
        // Over the robots still running (a failed robot's QP tag is `failed`; docs/faults.md).
        self.running.clear();
        self.running.extend(
            f.robots
                .iter()
                .filter(|r| r.qp != phaseswarm_core::QpTag::Failed)
                .map(|r| r.position),
        );
        let r2 = self.visible_range * self.visible_range;
        let groups = Self::groups(&mut self.parent, &self.running, r2);
        self.shape.final_components = groups as u64;
        self.shape.max_components = self.shape.max_components.max(groups as u64);
        self.shape.robots_in_target = self
            .running
            .iter()
            .filter(|x| x.distance(self.target) <= self.target_radius)
            .count() as u64;
    }
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".into()
    }
}

/// Run `run` of `plan` (never fails: a run that cannot start is a record with its error).
pub fn run_one(plan: &Plan, run: u64) -> RunRecord {
    let (cfg, replicate) = plan.locate(run);
    let seed = plan.sweep.run_seed(run, replicate);
    let mut rec = RunRecord {
        run,
        config: cfg.combo.index,
        replicate,
        seed,
        labels: cfg.labels.clone(),
        status: Status::Error,
        error: String::new(),
        metrics: None,
        wall_clock_s: 0.0,
    };
    let spec = match &cfg.spec {
        Ok(s) => s,
        Err(e) => {
            rec.error = e.clone();
            return rec;
        }
    };
    let mut spec = spec.clone();
    spec.base.seed = seed;
    let scenario = match spec.resolve() {
        Ok(s) => s,
        Err(e) => {
            rec.error = match e.key {
                Some(k) => format!("{k}: {}", e.reason),
                None => e.reason,
            };
            return rec;
        }
    };
    let t0 = Instant::now();
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let mut obs = ShapeObserver::new(&scenario);
        let done = SingleRun::new(&scenario, spec.jitter, 1)?.run(&mut obs, &NoProgress)?;
        Ok::<_, crate::Error>((done, obs.shape))
    }));
    let wall = t0.elapsed().as_secs_f64();
    match result {
        Err(p) => rec.error = format!("the simulation panicked: {}", panic_message(&*p)),
        Ok(Err(e)) => rec.error = e.to_string(),
        Ok(Ok((Finished { summary, metrics }, shape))) => {
            rec.status = records::status_of(&metrics.termination);
            if rec.status == Status::NonFinite {
                rec.error = summary.termination.clone();
            }
            rec.metrics = Some(Metrics::new(&summary, shape));
            rec.wall_clock_s = wall;
        }
    }
    rec
}

/// What [`execute`] did.
#[derive(Debug, Clone, Copy)]
pub struct Outcome {
    /// Runs of the shard.
    pub shard_runs: u64,
    /// Runs done now.
    pub ran: u64,
    /// Runs found done already.
    pub skipped: u64,
    /// Runs that could not start.
    pub errors: u64,
    /// Seconds spent running.
    pub seconds: f64,
}

/// Run the shard's runs that `dir` does not hold yet, appending each finished run to
/// `runs.csv`; then rewrite `runs.csv` sorted by run index.
pub fn execute(
    plan: &Plan,
    dir: &Path,
    shard: Shard,
    jobs: usize,
    progress: &dyn Progress,
) -> Result<Outcome> {
    let resumed = prepare_dir(dir, plan, shard)?;
    let runs_path = dir.join(RUNS);
    let header = plan.runs_header();
    let existing = if resumed && runs_path.exists() {
        let e = read_runs(&runs_path, plan, shard)?;
        if e.partial_tail {
            // Cut the interrupted line off: its run is run again.
            let keep: usize =
                header.len() + 1 + e.rows.values().map(|(l, _)| l.len()).sum::<usize>();
            let f = OpenOptions::new()
                .write(true)
                .open(&runs_path)
                .with_context(|| format!("cannot open {}", runs_path.display()))?;
            f.set_len(keep as u64)
                .with_context(|| format!("cannot truncate {}", runs_path.display()))?;
        }
        e.rows
    } else {
        write_atomic(&runs_path, format!("{header}\n").as_bytes())?;
        BTreeMap::new()
    };
    let shard_runs = shard.len(plan.total);
    let pending: Vec<u64> = shard
        .runs(plan.total)
        .filter(|r| !existing.contains_key(r))
        .collect();
    let skipped = shard_runs - pending.len() as u64;
    let file = OpenOptions::new()
        .append(true)
        .open(&runs_path)
        .with_context(|| format!("cannot open {}", runs_path.display()))?;
    let file = Mutex::new(file);
    progress.start(shard_runs, skipped, (resumed && skipped > 0).then_some(dir));
    let errors = AtomicU64::new(0);
    let t0 = Instant::now();
    run_parallel(&pending, jobs, progress, |&r| {
        let rec = run_one(plan, r);
        if rec.status == Status::Error {
            errors.fetch_add(1, Ordering::Relaxed);
        }
        let line = rec.to_line_with_faults(plan.fault_columns);
        let mut f: std::sync::MutexGuard<'_, File> = file.lock().expect("runs.csv lock");
        f.write_all(line.as_bytes())
            .and_then(|()| f.flush())
            .with_context(|| format!("cannot append to {}", runs_path.display()))
    })?;
    let seconds = t0.elapsed().as_secs_f64();
    drop(file);
    finish_runs(&runs_path, plan, shard)?;
    Ok(Outcome {
        shard_runs,
        ran: pending.len() as u64,
        skipped,
        errors: errors.into_inner(),
        seconds,
    })
}

/// Run `f` on every item on a pool of `jobs` threads (one item at a time per thread), telling
/// `progress` of every finished item; the results in the items' order, or the first error.
/// The caller starts the progress display; this ends it.
pub fn run_parallel<T: Sync, R: Send>(
    items: &[T],
    jobs: usize,
    progress: &dyn Progress,
    f: impl Fn(&T) -> Result<R> + Sync,
) -> Result<Vec<R>> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .context("cannot start the worker threads")?;
    let result = pool.install(|| {
        items
            .par_iter()
            .with_max_len(1)
            .map(|item| {
                if progress.cancelled() {
                    return Err(crate::error::bad(
                        "interrupted: no further runs were started",
                    ));
                }
                let r = f(item);
                if r.is_ok() {
                    progress.inc();
                }
                r
            })
            .collect::<Result<Vec<R>>>()
    });
    progress.finish();
    result
}

/// Rewrite `runs.csv` sorted by run index (atomically).
fn finish_runs(path: &Path, plan: &Plan, shard: Shard) -> Result<()> {
    let e = read_runs(path, plan, shard)?;
    write_sorted(path, plan, e.rows.values().map(|(l, _)| l.as_str()))
}

/// Write `runs.csv` from lines already in run order.
pub fn write_sorted<'a>(
    path: &Path,
    plan: &Plan,
    lines: impl Iterator<Item = &'a str>,
) -> Result<()> {
    let mut text = plan.runs_header();
    text.push('\n');
    for l in lines {
        text.push_str(l);
    }
    write_atomic(path, text.as_bytes())
}

/// The default output directory of a sweep named `name`.
pub fn default_out(name: &str) -> PathBuf {
    PathBuf::from("out").join("sweeps").join(safe_name(name))
}

/// `name` as a file name: every character but letters, digits and `-_.` becomes `_`.
pub fn safe_name(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_split_round_robin() {
        let s = Shard::parse("1/3").unwrap();
        assert_eq!(s.runs(8).collect::<Vec<_>>(), vec![1, 4, 7]);
        assert_eq!(s.len(8), 3);
        assert_eq!(Shard::parse("2/3").unwrap().len(8), 2);
        assert_eq!(Shard::parse("5/8").unwrap().len(3), 0);
        for bad in ["3/3", "1", "a/2", "0/0", "-1/2"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
        assert_eq!(Shard::from_manifest(&s.manifest(8)), Some(s));
    }

    #[test]
    fn shape_groups_match_the_diagnosis_components() {
        use phaseswarm_core::Vec2;
        // Swarms of 0 to 30 robots spread over growing squares (one group to many), a NaN robot
        // (a group of its own) and robots exactly r apart.
        // Weyl sequence of the golden ratio: spread in [0, 1), deterministic.
        let mut k = 0u32;
        let mut next = || {
            k += 1;
            (f64::from(k) * 0.618_033_988_749_895).fract()
        };
        let mut parent = Vec::new();
        let mut counts = std::collections::BTreeSet::new();
        for n in 0..=30 {
            for side in [1.0, 4.0, 8.0, 16.0] {
                let mut xs: Vec<Vec2> = (0..n)
                    .map(|_| Vec2::new(next() * side, next() * side))
                    .collect();
                if n > 3 {
                    xs[2] = Vec2::new(f64::NAN, 0.0);
                    xs[3] = xs[1] + Vec2::new(1.5, 0.0);
                }
                if n > 6 {
                    xs[4] = Vec2::new(f64::NEG_INFINITY, 1.0);
                    // Shared x (a lattice column) and a robot just beyond r in x.
                    xs[5] = Vec2::new(xs[0].x, xs[0].y + 1.4);
                    xs[6] = Vec2::new(xs[0].x + 1.5000000000000002, xs[0].y);
                }
                let want = phaseswarm_core::diagnosis::components(&xs, 1.5);
                let g = ShapeObserver::groups(&mut parent, &xs, 1.5 * 1.5);
                assert_eq!(g, want, "{xs:?}");
                counts.insert(g);
            }
        }
        assert!(counts.len() > 5, "{counts:?}");
    }
}
