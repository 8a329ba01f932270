//! One scenario run to its end, the one way every caller runs one: `phaseswarm run` (through
//! [`crate::output::write_run`]), each run of a sweep ([`crate::sweep::exec::run_one`]) and
//! Python's `run`. The simulation is set up and checked first ([`SingleRun::new`]), so a caller
//! can refuse a bad scenario before it touches an output directory; [`SingleRun::run`] then
//! steps it to its end, hands its outputs to the caller's observer, and builds the
//! [`RunSummary`] (the content of `summary.json`).

use crate::Progress;
use crate::error::{Context, Error, Result, bad};
use crate::rundir::RunSummary;
use phaseswarm_core::metrics::RunMetrics;
use phaseswarm_core::{Observer, Scenario, Simulation, StepOutcome};
use std::time::Instant;

/// How many robot-steps run between two checks of [`Progress::cancelled`]: a millisecond or
/// two of simulation, so a cancellation (Ctrl-C from Python) is answered at once and the check
/// costs nothing.
pub const ROBOT_STEPS_PER_CHECK: usize = 20_000;

/// A run of one scenario, set up and checked, not started.
pub struct SingleRun<'s> {
    scenario: &'s Scenario,
    jitter: f64,
    sim: Simulation,
}

/// What [`SingleRun::run`] returns.
#[derive(Debug, Clone)]
pub struct Finished {
    /// The run's summary (`summary.json`).
    pub summary: RunSummary,
    /// The metrics the summary was built from (with the termination).
    pub metrics: RunMetrics,
}

impl<'s> SingleRun<'s> {
    /// Set up a run of `scenario` (whose start positions were jittered by `jitter`, recorded in
    /// the summary) on `threads` worker threads (results are identical for any count). A
    /// scenario that breaks a rule is an [`Error::Scenario`] naming the key.
    pub fn new(scenario: &'s Scenario, jitter: f64, threads: usize) -> Result<Self> {
        if threads == 0 {
            return Err(bad("threads = 0: must be at least 1"));
        }
        let mut sim = Simulation::new(scenario).map_err(Error::Scenario)?;
        sim.set_threads(threads)
            .context("cannot start the thread pool")?;
        Ok(SingleRun {
            scenario,
            jitter,
            sim,
        })
    }

    /// The scenario being run.
    pub fn scenario(&self) -> &'s Scenario {
        self.scenario
    }

    /// Run to the end (the duration, a non-finite state, or with `stop_when_decided` the
    /// passing arrive-and-stay check), handing the outputs to `observer`. `progress` is told
    /// the steps to run when the run starts and that it is over when it ends (its position
    /// is the observer's to report); between chunks of steps it is asked whether to stop
    /// ([`Progress::cancelled`]), and a cancelled run is an error.
    pub fn run(mut self, observer: &mut dyn Observer, progress: &dyn Progress) -> Result<Finished> {
        let s = self.scenario;
        let chunk = (ROBOT_STEPS_PER_CHECK / s.robots.len().max(1)).max(1);
        progress.start(s.steps() as u64, 0, None);
        let t0 = Instant::now();
        let finished = loop {
            if (0..chunk).any(|_| self.sim.step(observer) == StepOutcome::Finished) {
                break true;
            }
            if progress.cancelled() {
                break false;
            }
        };
        let wall = t0.elapsed().as_secs_f64();
        progress.finish();
        if !finished {
            return Err(bad("interrupted: the run was stopped before its end"));
        }
        let diagnosis = self
            .sim
            .diagnosis()
            .context("the run finished without a diagnosis")?;
        let metrics = self.sim.metrics().clone();
        let summary = RunSummary::new(s, self.jitter, &metrics, diagnosis, wall)
            .with_faults(s, self.sim.fault_report())
            .with_gate(self.sim.gate_flow());
        Ok(Finished { summary, metrics })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Counts the rows it is handed.
    #[derive(Default)]
    struct Rows(usize);

    impl Observer for Rows {
        fn wants_frames(&self) -> bool {
            false
        }
        fn record(
            &mut self,
            _row: &phaseswarm_core::SeriesRow,
            _f: Option<&phaseswarm_core::Frame>,
        ) {
            self.0 += 1;
        }
    }

    /// Asks to stop at its first chance.
    struct Stop;

    impl Progress for Stop {
        fn cancelled(&self) -> bool {
            true
        }
    }

    #[test]
    fn runs_to_the_end_as_simulation_run_does() {
        let mut s = phaseswarm_core::scenario::narrow_passage();
        s.duration = 2.0;
        let done = SingleRun::new(&s, 0.0, 1)
            .unwrap()
            .run(&mut Rows::default(), &crate::NoProgress)
            .unwrap();
        let mut sim = Simulation::new(&s).unwrap();
        let m = sim.run(&mut ());
        assert_eq!(done.metrics, m);
        let mut want = RunSummary::new(&s, 0.0, &m, sim.diagnosis().unwrap(), 0.0)
            .with_faults(&s, sim.fault_report())
            .with_gate(sim.gate_flow());
        want.wall_clock_s = done.summary.wall_clock_s;
        assert_eq!(done.summary, want);
    }

    #[test]
    fn bad_input_and_cancellation_are_errors() {
        let mut s = phaseswarm_core::scenario::narrow_passage();
        let e = SingleRun::new(&s, 0.0, 0).err().unwrap().to_string();
        assert!(e.contains("threads"), "{e}");
        // Stopped after its first chunk of steps, long before its end.
        s.duration = 100.0;
        let mut rows = Rows::default();
        let e = SingleRun::new(&s, 0.0, 1).unwrap().run(&mut rows, &Stop);
        assert!(e.unwrap_err().to_string().contains("interrupted"));
        let chunk = ROBOT_STEPS_PER_CHECK / s.robots.len();
        assert!(chunk < s.steps() / 2);
        assert_eq!(rows.0, chunk.div_ceil(s.output_every), "{} rows", rows.0);
        s.params.control_period = -1.0;
        match SingleRun::new(&s, 0.0, 1) {
            Err(Error::Scenario(v)) => assert!(!v.key.is_empty(), "{v}"),
            Err(e) => panic!("{e}"),
            Ok(_) => panic!("a negative control period was accepted"),
        }
    }
}
