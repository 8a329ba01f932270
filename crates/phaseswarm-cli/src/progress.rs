//! Progress displays on standard error, the CLI's implementations of
//! [`phaseswarm_runs::Progress`]: over the runs of a batch ([`RunsProgress`]: a bar on a
//! terminal, plain lines otherwise) and over the steps of one run ([`StepsProgress`]: a bar on a
//! terminal, nothing otherwise).

use indicatif::{ProgressBar, ProgressState, ProgressStyle};
use std::io::IsTerminal;
use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// What a batch's display knows once it started.
struct Started {
    bar: Option<ProgressBar>,
    total: u64,
    start_done: u64,
    start: Instant,
    last: (Instant, u64),
}

/// Progress over the runs of a batch, labelled (`sweep methods: 40/120 runs …`).
pub struct RunsProgress {
    label: String,
    done: AtomicU64,
    state: Mutex<Option<Started>>,
}

impl RunsProgress {
    /// A display labelled `label`; it appears when the batch starts.
    pub fn new(label: &str) -> RunsProgress {
        RunsProgress {
            label: label.to_string(),
            done: AtomicU64::new(0),
            state: Mutex::new(None),
        }
    }

    fn bar(&self, total: u64, done: u64) -> ProgressBar {
        // Rate and ETA over this session's runs (the runs found done do not count).
        let rate = move |s: &ProgressState| {
            s.pos().saturating_sub(done) as f64 / s.elapsed().as_secs_f64().max(1e-9)
        };
        let bar = ProgressBar::new(total).with_position(done);
        bar.set_style(
            ProgressStyle::with_template(
                "{prefix} [{bar:40}] {pos}/{len} runs, {rate}, ETA {left}",
            )
            .expect("valid template")
            .with_key(
                "rate",
                move |s: &ProgressState, w: &mut dyn std::fmt::Write| {
                    let _ = write!(w, "{:.1} runs/s", rate(s));
                },
            )
            .with_key(
                "left",
                move |s: &ProgressState, w: &mut dyn std::fmt::Write| {
                    let r = rate(s);
                    let left = s.len().unwrap_or(0).saturating_sub(s.pos()) as f64;
                    let _ = if r > 0.0 {
                        write!(w, "{:.0} s", left / r)
                    } else {
                        write!(w, "?")
                    };
                },
            )
            .progress_chars("=> "),
        );
        bar.set_prefix(self.label.clone());
        bar
    }

    fn line(&self, s: &Started, done: u64) -> String {
        let secs = s.start.elapsed().as_secs_f64();
        let rate = (done - s.start_done) as f64 / secs.max(1e-9);
        let eta = if rate > 0.0 {
            format!("{:.0} s", (s.total - done) as f64 / rate)
        } else {
            "?".into()
        };
        format!(
            "{}: {done}/{} runs ({:.0}%), {rate:.1} runs/s, ETA {eta}",
            self.label,
            s.total,
            100.0 * done as f64 / s.total.max(1) as f64
        )
    }
}

impl phaseswarm_runs::Progress for RunsProgress {
    fn start(&self, total: u64, done: u64, resumed: Option<&Path>) {
        if let Some(dir) = resumed {
            eprintln!(
                "{}: resuming in {}: {done} of {total} runs already done",
                self.label,
                dir.display()
            );
        }
        self.done.store(done, Ordering::Relaxed);
        let bar = std::io::stderr()
            .is_terminal()
            .then(|| self.bar(total, done));
        *self.state.lock().expect("progress lock") = Some(Started {
            bar,
            total,
            start_done: done,
            start: Instant::now(),
            last: (Instant::now(), done),
        });
    }

    fn inc(&self) {
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        let mut state = self.state.lock().expect("progress lock");
        let Some(s) = state.as_mut() else { return };
        if let Some(bar) = &s.bar {
            bar.inc(1);
            return;
        }
        let step = (s.total / 10).max(1);
        let crossed = done / step > s.last.1 / step;
        let since = s.last.0.elapsed().as_secs_f64();
        if done == s.total || (crossed && since >= 1.0) || since >= 15.0 {
            s.last = (Instant::now(), done);
            eprintln!("{}", self.line(s, done));
        }
    }

    fn finish(&self) {
        if let Some(Started { bar: Some(bar), .. }) = &*self.state.lock().expect("progress lock") {
            bar.finish_and_clear();
        }
    }
}

/// Progress over the steps of one run: a bar on a terminal, nothing otherwise.
#[derive(Default)]
pub struct StepsProgress {
    bar: Mutex<Option<ProgressBar>>,
}

impl phaseswarm_runs::Progress for StepsProgress {
    fn start(&self, total: u64, _done: u64, _resumed: Option<&Path>) {
        if !std::io::stderr().is_terminal() {
            return;
        }
        let bar = ProgressBar::new(total);
        bar.set_style(
            ProgressStyle::with_template("run [{bar:40}] {pos}/{len} steps, {per_sec}, ETA {eta}")
                .expect("valid template")
                .progress_chars("=> "),
        );
        *self.bar.lock().expect("progress lock") = Some(bar);
    }

    fn set_position(&self, done: u64) {
        if let Some(bar) = &*self.bar.lock().expect("progress lock") {
            bar.set_position(done);
        }
    }

    fn finish(&self) {
        if let Some(bar) = self.bar.lock().expect("progress lock").take() {
            bar.finish_and_clear();
        }
    }
}
