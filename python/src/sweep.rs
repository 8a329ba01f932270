//! Sweeps and studies from Python, run by `phaseswarm-runs`' executor: resumable output
//! directories (`runs.csv`, `summary.csv`, ...) exactly as `phaseswarm sweep` / `study` write them.
//!
//! The executor runs on a thread of its own while the calling thread waits with the GIL
//! released and checks for signals every 50 ms. On Ctrl-C the executor is told to start no
//! more runs (`Progress::cancelled`), the runs under way finish and are recorded, and
//! `KeyboardInterrupt` is raised: calling the same sweep again resumes it.

use crate::value_error;
use phaseswarm_runs::Progress;
use phaseswarm_runs::sweep::{exec, file, plan::Plan};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc;
use std::time::Duration;

/// Progress of a sweep from Python: an optional one-line counter on stderr, and the cancel flag.
struct PyProgress {
    label: String,
    show: bool,
    total: AtomicU64,
    done: AtomicU64,
    cancel: AtomicBool,
}

impl PyProgress {
    fn new(label: String, show: bool) -> Self {
        PyProgress {
            label,
            show,
            total: AtomicU64::new(0),
            done: AtomicU64::new(0),
            cancel: AtomicBool::new(false),
        }
    }
    fn draw(&self, end: &str) {
        if self.show {
            let (d, t) = (
                self.done.load(Ordering::Relaxed),
                self.total.load(Ordering::Relaxed),
            );
            let mut err = std::io::stderr().lock();
            let _ = write!(err, "\r{}: {d}/{t} runs{end}", self.label);
            let _ = err.flush();
        }
    }
}

impl Progress for PyProgress {
    fn start(&self, total: u64, done: u64, _resumed: Option<&Path>) {
        self.total.store(total, Ordering::Relaxed);
        self.done.store(done, Ordering::Relaxed);
        self.draw("");
    }
    fn inc(&self) {
        self.done.fetch_add(1, Ordering::Relaxed);
        self.draw("");
    }
    fn finish(&self) {
        self.draw("\n");
    }
    fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }
}

fn runs_error(py: Python<'_>, e: impl std::fmt::Display) -> PyErr {
    crate::py_error(py, "RunError", e.to_string(), &[])
}

/// Run `work` on a thread of its own; wait for it with the GIL released, checking for signals.
/// On a signal's exception (Ctrl-C), tell `progress` to start nothing more, wait for the
/// work to end, and raise that exception.
fn run_interruptible<T: Send + 'static>(
    py: Python<'_>,
    progress: std::sync::Arc<PyProgress>,
    work: impl FnOnce(&PyProgress) -> T + Send + 'static,
) -> PyResult<T> {
    let (tx, rx) = mpsc::channel();
    let p = progress.clone();
    let handle = std::thread::spawn(move || {
        let _ = tx.send(work(&p));
    });
    let mut rx = rx;
    loop {
        let (got, back) = py.detach(move || (rx.recv_timeout(Duration::from_millis(50)), rx));
        rx = back;
        match got {
            Ok(v) => {
                let _ = handle.join();
                return Ok(v);
            }
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                let _ = handle.join();
                return Err(runs_error(py, "the sweep's worker thread stopped"));
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {}
        }
        if let Err(e) = py.check_signals() {
            progress.cancel.store(true, Ordering::Relaxed);
            py.detach(move || {
                let _ = rx.recv();
                let _ = handle.join();
            });
            progress.finish();
            return Err(e);
        }
    }
}

fn default_jobs() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// One sweep run (or resumed) into `out`, summarized: its paths and counts.
fn sweep_done<'py>(
    py: Python<'py>,
    name: &str,
    out: &Path,
    outcome: &exec::Outcome,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("name", name)?;
    d.set_item("out", out.display().to_string())?;
    d.set_item("runs_csv", out.join(exec::RUNS).display().to_string())?;
    d.set_item(
        "summary_csv",
        out.join(phaseswarm_runs::sweep::SUMMARY)
            .display()
            .to_string(),
    )?;
    d.set_item("runs", outcome.shard_runs)?;
    d.set_item("ran", outcome.ran)?;
    d.set_item("skipped", outcome.skipped)?;
    d.set_item("errors", outcome.errors)?;
    d.set_item("seconds", outcome.seconds)?;
    Ok(d)
}

/// Run the sweep file `path` into `out` (default `out/sweeps/NAME`), resuming what is done.
#[pyfunction]
#[pyo3(signature = (path, out = None, jobs = None, replicates = None, progress = true, stop_when_decided = None))]
pub fn run_sweep<'py>(
    py: Python<'py>,
    path: PathBuf,
    out: Option<PathBuf>,
    jobs: Option<usize>,
    replicates: Option<u64>,
    progress: bool,
    stop_when_decided: Option<bool>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut sweep =
        file::load(&path).map_err(|e| crate::py_error(py, "ScenarioError", e.to_string(), &[]))?;
    if let Some(r) = replicates {
        sweep.replicates = r;
    }
    if let Some(stop) = stop_when_decided {
        sweep.stop_when_decided = stop;
    }
    let plan =
        Plan::new(sweep).map_err(|e| crate::py_error(py, "ScenarioError", e.to_string(), &[]))?;
    let out = out.unwrap_or_else(|| exec::default_out(&plan.sweep.name));
    let jobs = jobs.unwrap_or_else(default_jobs).max(1);
    let name = plan.sweep.name.clone();
    let p = std::sync::Arc::new(PyProgress::new(format!("sweep {name}"), progress));
    let dir = out.clone();
    let result = run_interruptible(py, p, move |p| {
        let o = exec::execute(&plan, &dir, exec::Shard::ALL, jobs, p)?;
        phaseswarm_runs::sweep::finish(&plan, &dir, false)?;
        Ok::<_, phaseswarm_runs::Error>(o)
    })?;
    let outcome = result.map_err(|e| runs_error(py, e))?;
    sweep_done(py, &name, &out, &outcome)
}

/// Run the study `name` (`paper`, `robust`) into `out`, every sweep resumed where it stopped.
#[pyfunction]
#[pyo3(signature = (name, out, jobs = None, replicates = None, progress = true, stop_when_decided = None))]
pub fn run_study<'py>(
    py: Python<'py>,
    name: &str,
    out: PathBuf,
    jobs: Option<usize>,
    replicates: Option<u64>,
    progress: bool,
    stop_when_decided: Option<bool>,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let plans = phaseswarm_runs::study::plans_with(name, &out, replicates, stop_when_decided)
        .map_err(|e| runs_error(py, e))?;
    let jobs = jobs.unwrap_or_else(default_jobs).max(1);
    let mut done = Vec::new();
    for (sweep_name, plan) in plans {
        let p = std::sync::Arc::new(PyProgress::new(
            format!("study {name}: {sweep_name}"),
            progress,
        ));
        let dir = out.clone();
        let result = run_interruptible(py, p, move |p| {
            phaseswarm_runs::study::run_sweep(&dir, sweep_name, plan, jobs, p).map(|d| d.outcome)
        })?;
        let outcome = result.map_err(|e| runs_error(py, e))?;
        done.push(sweep_done(py, sweep_name, &out.join(sweep_name), &outcome)?);
    }
    if done.is_empty() {
        return Err(value_error(format!("study {name}: no sweeps")));
    }
    Ok(done)
}
