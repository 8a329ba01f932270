//! The simulation: state, a scratch pipeline, and the synchronous step.
//!
//! ```text
//!   step k:  sense → decide (every robot, from the same snapshot) → measure → record → apply
//! ```
//! [`Simulation::step`] is that pipeline; [`Simulation::run`] calls it until the run has
//! finished. Every robot decides from the state at step k; only then are all robots integrated,
//! so the result does not depend on the order robots are processed in. The measures of every
//! step are folded into the metrics and the diagnosis inside `step`, so a caller that steps by
//! hand gets what `run` gets. The bare stages ([`Simulation::decide`], [`Simulation::measure`],
//! [`Simulation::apply`]) stay public for benchmarks and tests; they fold nothing.
//!
//! Submodules: `observer` ([`Observer`], [`Recorder`]), `stages` (per-thread scratch, the
//! decide context, integration), `measure` (the measure stage and the
//! brute-force clearance), `faults` (the fault models that change observations, through
//! their [`crate::faults::FaultModel`] hooks) and `accessors` (what a [`Simulation`] shows of
//! itself: its state, decisions, metrics, diagnosis, snapshot and fault report). This file is one
//! concept, the [`Simulation`] (its configuration, robot state, per-step scratch, measures and
//! fault runtime, each a struct of its own; its construction, stages and step).

mod accessors;
mod faults;
mod measure;
mod nominal;
mod observer;
mod stages;

pub use crate::methods::perturbation_noise;
pub use faults::FaultReport;
use faults::FaultRuntime;
pub use nominal::NominalError;
pub use observer::{Observer, Recorder};
use stages::{
    DecideContext, Dynamics, Next, NextChunk, PARALLEL_APPLY_MIN, Scratch, decide_and_integrate,
    integrate, sort_by_x,
};

use crate::config::Role;
use crate::controller::{Controller, Decision, OwnState};
use crate::diagnosis::{Diagnosis, DiagnosisRecorder};
use crate::dynamics::Discretization;
use crate::faults::actuation::Plant;
use crate::faults::{FaultModel, RunSetup, StepFacts};
use crate::gate::GateCounter;
use crate::geometry::Vec2;
use crate::metrics::{DecisionTally, MetricsAccumulator, RunMetrics, Termination};
use crate::neighbors::{NeighborGrid, ObstacleIndex};
use crate::observation::Observation;
use crate::pair::PairModel;
use crate::record::{Frame, QpTag, RobotSample, SeriesRow};
use crate::robust::Memory;
use crate::scenario::{Scenario, ValidationError};
use crate::sense::{ScanTable, Snapshot};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Wall-clock time spent in each stage, when timing is enabled.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageTimes {
    /// Rebuilding the neighbour grid (the shared part of sensing).
    pub sense: Duration,
    /// Per robot: gathering its observation, the forces, the CBF rows and the QP, and its
    /// integration into the next state.
    pub decide: Duration,
    /// Swarm measures and metrics.
    pub measure: Duration,
    /// Not timed here: what [`Simulation::apply`] does (a swap of the state decide integrated,
    /// or the integration of every robot) is timed by its caller.
    pub apply: Duration,
    /// Steps timed.
    pub steps: u64,
}

/// A running simulation of one scenario: its configuration, the robots' state, the scratch of a
/// step, what the steps are folded into, and the fault models' runtime.
#[derive(Debug)]
pub struct Simulation {
    config: Config,
    state: State,
    work: Work,
    measures: Measures,
    faults: FaultState,
}

/// What every step reads and no step changes (but for the controller's leader cruise speed
/// under a takeover): the scenario, the controller, the discretization, the obstacle index, and
/// the switches of [`Simulation::set_threads`] and [`Simulation::set_pair_table`].
#[derive(Debug, Clone)]
struct Config {
    scenario: Scenario,
    /// The controller every robot runs; also the source of the sensor ([`Simulation::sensor`])
    /// and of the numerics that sensing, the pair table and the fault models use.
    controller: Controller,
    discretization: Discretization,
    obstacle_index: ObstacleIndex,
    /// Whether noise-free small swarms decide through the pair table
    /// ([`Simulation::set_pair_table`]).
    pair_table: bool,
    /// The worker threads (`None`: decide on the calling thread); shared by copies.
    pool: Option<Arc<rayon::ThreadPool>>,
}

/// The robots' state at step `step`: what the snapshot robots sense from is read off.
#[derive(Debug, Clone)]
struct State {
    positions: Vec<Vec2>,
    velocities: Vec<Vec2>,
    phases: Vec<f64>,
    /// Per-robot memory of the robust methods (zero under the paper's methods).
    memories: Vec<Memory>,
    /// The leader's progress along its path.
    leader_progress: f64,
    /// The leader's direction of movement (Eq. 16).
    leader_heading: Vec2,
    /// The step index k.
    step: usize,
}

/// Scratch reused every step, and what one stage hands the next: the sensing structures, the
/// per-thread scratch, the decisions and the state they integrate to, the frame.
#[derive(Debug)]
struct Work {
    grid: NeighborGrid,
    /// Small swarms (see [`crate::sense::BRUTE_FORCE_BELOW`]): robot indices sorted by
    /// position x, kept from step to step (nearly sorted, so re-sorting is cheap).
    by_x: Vec<u32>,
    /// Small swarms: who sees whom this step, in `by_x` order.
    scan: ScanTable,
    /// One per worker thread.
    scratch: Vec<Mutex<Scratch>>,
    /// The decisions of the last [`Simulation::decide`].
    decisions: Vec<Decision>,
    /// The state after this step, integrated by [`Simulation::decide`] ([`Next`]).
    next: Next,
    /// The caller's nominal inputs for the next decide ([`Simulation::step_with_nominal`]).
    nominal: Vec<Vec2>,
    /// The frame handed to an observer that wants frames.
    frame: Frame,
    /// What the last [`Simulation::decide`] sensed, for [`Simulation::measure`].
    sensed: Option<Sensed>,
}

impl Clone for Work {
    /// The decisions, nominal inputs and frame copied; scratch space fresh (the copy's `apply`
    /// integrates in place: the same bits).
    fn clone(&self) -> Self {
        Work {
            grid: self.grid.clone(),
            by_x: self.by_x.clone(),
            scan: ScanTable::default(),
            scratch: (0..self.scratch.len())
                .map(|_| Mutex::new(Scratch::default()))
                .collect(),
            decisions: self.decisions.clone(),
            next: Next::default(),
            nominal: self.nominal.clone(),
            frame: self.frame.clone(),
            sensed: self.sensed,
        }
    }
}

/// What every [`Simulation::step`] folds its measures into: the metrics, the diagnosis (and,
/// once the run has finished, its verdict), and the stage times when timing is on.
#[derive(Debug, Clone)]
struct Measures {
    accumulator: MetricsAccumulator,
    timing: Option<StageTimes>,
    /// Facts for the failure diagnosis, gathered by [`Simulation::step`].
    diagnosis: DiagnosisRecorder,
    /// The diagnosis, once the run has finished.
    diagnosed: Option<Diagnosis>,
    /// The robots' crossings of the scenario's gate, if it has one.
    gate: Option<GateCounter>,
}

/// The fault models' runtime.
#[derive(Debug, Clone)]
struct FaultState {
    /// The active fault models (`None` when all are off: the plain step).
    models: Option<Box<FaultRuntime>>,
    /// The true plant under actuation error (`faults.actuation`; `None`: the model is the plant).
    plant: Option<Box<Plant>>,
}

/// What the robots sensed in one decide stage, handed to the measure stage: the swarm-wide
/// minima over every robot's observation (exact for distances within r_v, since a robot senses
/// everything within r_v).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Sensed {
    /// The step the robots sensed at (a stale value from an earlier step is ignored).
    step: usize,
    /// Smallest squared centre-to-centre distance over every sensed neighbour (m²).
    min_pair_sq: f64,
    /// Smallest robot-to-obstacle-surface distance over every sensed obstacle (m).
    min_clearance: f64,
    /// Mean number of neighbours per robot.
    mean_neighbors: f64,
    /// What the decisions did with the QP and the input limit (counted by each thread as it
    /// decides, so the step needs no pass over the decisions).
    decisions: DecisionTally,
}

/// What [`Simulation::step`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepOutcome {
    /// One step done; the run goes on.
    Running,
    /// The run has finished (its last step was recorded, or a state became non-finite): the
    /// metrics are final and [`Simulation::diagnosis`] is available. Further calls do nothing.
    Finished,
}

impl Clone for Simulation {
    /// A copy of the state and configuration; scratch space is fresh, the thread pool shared.
    fn clone(&self) -> Self {
        Simulation {
            config: self.config.clone(),
            state: self.state.clone(),
            work: self.work.clone(),
            measures: self.measures.clone(),
            faults: self.faults.clone(),
        }
    }
}

impl Simulation {
    /// Set up a run of `scenario` (validated first). Robots start at rest with phase 0.
    pub fn new(scenario: &Scenario) -> Result<Simulation, ValidationError> {
        scenario.validate()?;
        let p = scenario.params;
        let controller = Controller::for_valid(scenario)?;
        let n = scenario.robots.len();
        let x_l = scenario.robots[scenario.leader];
        let first = controller.leader_path.trace(x_l, 0.0, p.damping);
        let heading = (first.lookahead_point - x_l)
            .try_unit(1e-12)
            .or_else(|| (scenario.waypoints[1] - scenario.waypoints[0]).try_unit(0.0))
            .unwrap_or(Vec2::new(1.0, 0.0));
        let zero = Decision::off(QpTag::None, 0.0, Memory::default());
        let obstacle_index = ObstacleIndex::new(&scenario.obstacles, p.visible_range);
        let run = RunSetup {
            seed: scenario.seed,
            robots: n,
            leader: scenario.leader,
            params: &p,
            integrator: scenario.integrator,
        };
        let faults = FaultRuntime::new(scenario, &run);
        let plant = scenario.faults.actuation.start(&run).map(Box::new);
        Ok(Simulation {
            config: Config {
                scenario: scenario.clone(),
                controller,
                discretization: Discretization::new(&p, scenario.integrator),
                obstacle_index,
                pair_table: true,
                pool: None,
            },
            state: State {
                positions: scenario.robots.clone(),
                velocities: vec![Vec2::ZERO; n],
                phases: vec![0.0; n],
                memories: scenario
                    .robots
                    .iter()
                    .map(|x| Memory::seeded(scenario.seed, *x))
                    .collect(),
                leader_progress: 0.0,
                leader_heading: heading,
                step: 0,
            },
            work: Work {
                grid: NeighborGrid::new(),
                by_x: Vec::new(),
                scan: ScanTable::default(),
                scratch: vec![Mutex::new(Scratch::default())],
                decisions: vec![zero; n],
                next: Next::default(),
                nominal: Vec::new(),
                frame: Frame {
                    step: 0,
                    t: 0.0,
                    leader: scenario.leader,
                    robots: Vec::with_capacity(n),
                },
                sensed: None,
            },
            measures: Measures {
                accumulator: MetricsAccumulator::new(scenario.target_radius, p.control_period),
                timing: None,
                diagnosis: DiagnosisRecorder::new(
                    &p,
                    scenario.target_radius,
                    scenario.cruise_speed,
                ),
                diagnosed: None,
                gate: scenario.gate.map(|g| GateCounter::new(g, &scenario.robots)),
            },
            faults: FaultState {
                models: faults,
                plant,
            },
        })
    }

    /// Decide with `threads` worker threads (1: on the calling thread, the default). Results
    /// are bit-identical for every thread count, since every robot reads the same snapshot.
    pub fn set_threads(&mut self, threads: usize) -> Result<(), rayon::ThreadPoolBuildError> {
        let threads = threads.max(1);
        if threads == 1 {
            self.config.pool = None;
            self.work.scratch.truncate(1);
            return Ok(());
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()?;
        self.work.scratch = (0..threads)
            .map(|_| Mutex::new(Scratch::default()))
            .collect();
        self.config.pool = Some(Arc::new(pool));
        Ok(())
    }

    /// Whether robots decide through the pair table (on by default): without sensing noise
    /// and fault models, the scan of a small swarm computes each pair's shared terms once for
    /// both robots ([`crate::pair::PairTerms`]: `‖x_ij‖`, the unit normal, Eq. 4's term and
    /// the pair budget) and each robot's controller reads them instead of computing them from
    /// its observation. Off, every robot evaluates [`Controller::decide`] on its own
    /// observation. The decisions agree within 1e-12 relative (`tests/pair_table.rs`); the
    /// switch is there to show it.
    pub fn set_pair_table(&mut self, on: bool) {
        self.config.pair_table = on;
    }

    /// Start (or stop) timing the stages; see [`Simulation::stage_times`].
    pub fn enable_timing(&mut self, on: bool) {
        self.measures.timing = on.then(StageTimes::default);
    }

    /// What every robot decides from at the current step: the snapshot and the configuration;
    /// `by_x` and `scan` as in [`DecideContext`].
    fn context<'a>(&'a self, by_x: &'a [u32], scan: &'a ScanTable) -> DecideContext<'a> {
        DecideContext {
            snapshot: self.snapshot(),
            grid: &self.work.grid,
            by_x,
            scan,
            obstacle_index: &self.config.obstacle_index,
            sensor: self.sensor(),
            controller: &self.config.controller,
            leader_progress: self.state.leader_progress,
            memories: &self.state.memories,
            step: self.state.step,
            nominal: &self.work.nominal,
            faults: self.faults.models.as_deref(),
            facts: StepFacts {
                step: self.state.step,
                seed: self.config.scenario.seed,
                fail_step: self.faults.models.as_ref().map_or(&[], |f| f.fail_steps()),
                leader: self.leader(),
                leader_heading: self.state.leader_heading,
                method: self.config.controller.method,
                params: &self.config.controller.params,
                phase_shift: self.sensor().phase_shift,
                numerics: self.config.controller.numerics,
            },
            noise: &self.config.scenario.faults.noise,
        }
    }

    /// What robot `i` observes at the current step with the fault models applied (what
    /// [`Simulation::decide`] hands its controller): phases from the newest delivered
    /// messages, failed neighbours flagged, vanished ones removed, sensing noise added.
    /// Without fault models, the same as [`Simulation::observe`].
    pub fn observe_with_faults(&mut self, i: usize, out: &mut Observation) {
        let Some(f) = &mut self.faults.models else {
            let noise = self.config.scenario.faults.noise;
            self.observe(i, out);
            return noise.apply(self.config.scenario.seed, self.state.step, i, out);
        };
        f.begin_step(
            self.state.step,
            &self.state.phases,
            &mut self.state.velocities,
        );
        // The velocities may have changed since decide integrated them.
        self.work.next.ready = None;
        // Every robot scanned, in x order with its own pair table (the grid is not rebuilt).
        let mut order = Vec::new();
        sort_by_x(&mut order, &self.state.positions);
        let mut table = ScanTable::default();
        table.rebuild(
            &self.state.positions,
            &order,
            self.config.scenario.params.visible_range,
        );
        let mut scratch = Scratch::default();
        if let Some(f) = self.faults.models.as_deref() {
            let ctx = self.context(&order, &table);
            ctx.observe_with(f, i, &mut scratch);
            ctx.add_noise(i, &mut scratch);
        }
        std::mem::swap(out, &mut scratch.observation);
    }

    /// Sense and decide for every robot, from the current snapshot.
    pub fn decide(&mut self) {
        let t0 = self.measures.timing.map(|_| Instant::now());
        if let Some(f) = &mut self.faults.models {
            f.begin_step(
                self.state.step,
                &self.state.phases,
                &mut self.state.velocities,
            );
            // The new leader inherits the failed one's path progress (`leader_progress`) and,
            // until it moves, its heading.
            f.advance_takeover(
                self.state.step,
                &self.state.positions,
                self.state.leader_progress,
            );
            let pace = f.successor_pace(self.state.step, &self.state.positions);
            self.config.controller.leader_path.cruise_speed =
                self.config.scenario.cruise_speed * pace;
        }
        if self.state.positions.len() > crate::sense::BRUTE_FORCE_BELOW {
            self.work.grid.rebuild_on(
                &self.state.positions,
                self.config.scenario.params.visible_range,
                self.config.pool.as_deref(),
            );
            self.work.by_x.clear();
        } else {
            sort_by_x(&mut self.work.by_x, &self.state.positions);
            // Without fault models the table also builds every robot's observation.
            let mut scan = std::mem::take(&mut self.work.scan);
            match self.faults.models {
                Some(_) => scan.rebuild(
                    &self.state.positions,
                    &self.work.by_x,
                    self.config.scenario.params.visible_range,
                ),
                None => {
                    // Each pair's terms once for both robots, when the robots decide from the
                    // observations as sensed (no sensing noise) and have CBF rows (`forces`,
                    // which needs Eq. 4 alone, computes it faster per robot).
                    let model = PairModel::new(&self.config.controller.params);
                    let pairs = (self.config.pair_table
                        && !self.config.scenario.faults.noise.is_on()
                        && self.config.controller.method.spec().cbf)
                        .then_some((&model, self.config.controller.numerics));
                    scan.rebuild_observing(
                        &self.snapshot(),
                        &self.work.by_x,
                        &self.sensor(),
                        &self.config.obstacle_index,
                        pairs,
                    )
                }
            }
            self.work.scan = scan;
        }
        let t1 = self.measures.timing.map(|_| Instant::now());
        for s in &mut self.work.scratch {
            s.get_mut().expect("scratch lock").reset();
        }
        // Taken out while every robot decides from the context (which borrows the rest).
        let mut decisions = std::mem::take(&mut self.work.decisions);
        let mut next = std::mem::take(&mut self.work.next);
        next.resize(decisions.len());
        let tc = self.config.scenario.params.control_period;
        let dy = Dynamics {
            model: &self.config.discretization,
            plant: self.faults.plant.as_deref(),
            step: self.state.step,
        };
        let disc = &dy;
        let ctx = self.context(&self.work.by_x, &self.work.scan);
        // Each robot is decided and, right after, integrated into `next` (see `Next`).
        let bad = match &self.config.pool {
            None => {
                let mut scratch = self.work.scratch[0].lock().expect("scratch lock");
                let chunk = NextChunk {
                    positions: &mut next.positions,
                    velocities: &mut next.velocities,
                    phases: &mut next.phases,
                    memories: &mut next.memories,
                };
                decide_and_integrate(&ctx, disc, tc, 0, &mut decisions, chunk, &mut scratch)
            }
            Some(pool) => {
                use rayon::prelude::*;
                let threads = self.work.scratch.len();
                let chunk = (decisions.len() / (threads * 8)).max(64);
                let scratch = &self.work.scratch;
                let Next {
                    positions,
                    velocities,
                    phases,
                    memories,
                    ..
                } = &mut next;
                pool.install(|| {
                    decisions
                        .par_chunks_mut(chunk)
                        .zip(positions.par_chunks_mut(chunk))
                        .zip(velocities.par_chunks_mut(chunk))
                        .zip(phases.par_chunks_mut(chunk))
                        .zip(memories.par_chunks_mut(chunk))
                        .enumerate()
                        .filter_map(|(c, ((((ds, x), v), p), m))| {
                            let t = rayon::current_thread_index().unwrap_or(0) % threads;
                            let mut s = scratch[t].lock().expect("scratch lock");
                            let next = NextChunk {
                                positions: x,
                                velocities: v,
                                phases: p,
                                memories: m,
                            };
                            decide_and_integrate(&ctx, disc, tc, c * chunk, ds, next, &mut s)
                        })
                        // The first non-finite robot: the smallest of the chunks' first ones.
                        .min()
                })
            }
        };
        next.ready = Some((self.state.step, bad));
        self.work.decisions = decisions;
        self.work.next = next;
        let (mut pair_sq, mut clearance, mut neighbors) = (f64::INFINITY, f64::INFINITY, 0u64);
        let mut tally = DecisionTally::default();
        for s in &mut self.work.scratch {
            let s = s.get_mut().expect("scratch lock");
            pair_sq = pair_sq.min(s.pair_sq);
            clearance = clearance.min(s.clearance);
            neighbors += s.neighbors;
            tally.merge(&s.decisions);
            if let Some(f) = &mut self.faults.models {
                f.fold(&s.tally);
            }
        }
        self.work.sensed = Some(Sensed {
            step: self.state.step,
            min_pair_sq: pair_sq,
            min_clearance: clearance,
            mean_neighbors: neighbors as f64 / self.state.positions.len() as f64,
            decisions: tally,
        });
        if let (Some(t), Some(t0), Some(t1)) = (self.measures.timing.as_mut(), t0, t1) {
            t.sense += t1 - t0;
            t.decide += t1.elapsed();
        }
    }

    /// Integrate every robot over one control period with the decided inputs; returns the first
    /// robot whose state became non-finite, if any.
    pub fn apply(&mut self) -> Option<usize> {
        let bad = match self.work.next.ready.take() {
            // Integrated by this step's decide: swap the buffers.
            Some((step, bad)) if step == self.state.step => {
                let next = &mut self.work.next;
                std::mem::swap(&mut self.state.positions, &mut next.positions);
                std::mem::swap(&mut self.state.velocities, &mut next.velocities);
                std::mem::swap(&mut self.state.phases, &mut next.phases);
                std::mem::swap(&mut self.state.memories, &mut next.memories);
                bad
            }
            _ => self.integrate_in_place(),
        };
        let leader = self.leader();
        self.state.leader_progress = self.work.decisions[leader].progress;
        let v_l = self.state.velocities[leader];
        if v_l.norm() > self.config.scenario.params.heading_min_speed {
            self.state.leader_heading = v_l / v_l.norm();
        }
        self.state.step += 1;
        bad
    }

    /// [`Simulation::apply`] without the decide stage's next state: every robot integrated in
    /// place with its decision, and its memory taken from it.
    fn integrate_in_place(&mut self) -> Option<usize> {
        let tc = self.config.scenario.params.control_period;
        let dy = Dynamics {
            model: &self.config.discretization,
            plant: self.faults.plant.as_deref(),
            step: self.state.step,
        };
        let n = self.state.positions.len();
        let bad = match &self.config.pool {
            // Every robot is integrated on its own, so splitting the robots into chunks changes
            // nothing; the first non-finite robot is the smallest of the chunks' first ones.
            Some(pool) if n >= PARALLEL_APPLY_MIN => {
                use rayon::prelude::*;
                let chunk = (n / (self.work.scratch.len() * 8)).max(1024);
                let (xs, vs, ps) = (
                    &mut self.state.positions,
                    &mut self.state.velocities,
                    &mut self.state.phases,
                );
                let ds = &self.work.decisions;
                pool.install(|| {
                    xs.par_chunks_mut(chunk)
                        .zip(vs.par_chunks_mut(chunk))
                        .zip(ps.par_chunks_mut(chunk))
                        .zip(ds.par_chunks(chunk))
                        .enumerate()
                        .filter_map(|(c, (((x, v), p), d))| {
                            integrate(&dy, tc, c * chunk, x, v, p, d).map(|k| c * chunk + k)
                        })
                        .min()
                })
            }
            _ => integrate(
                &dy,
                tc,
                0,
                &mut self.state.positions,
                &mut self.state.velocities,
                &mut self.state.phases,
                &self.work.decisions,
            ),
        };
        // The robust methods' per-robot memories advance with the state.
        for (m, d) in self.state.memories.iter_mut().zip(&self.work.decisions) {
            *m = d.memory;
        }
        bad
    }

    /// Fill the reusable frame with the current state and decisions.
    fn fill_frame(&mut self) {
        self.work.frame.step = self.state.step;
        self.work.frame.t = self.time();
        self.work.frame.leader = self.leader();
        self.work.frame.robots.clear();
        for i in 0..self.state.positions.len() {
            let d = &self.work.decisions[i];
            self.work.frame.robots.push(RobotSample {
                position: self.state.positions[i],
                velocity: self.state.velocities[i],
                phase: self.state.phases[i],
                input: d.input,
                qp: d.qp,
            });
        }
    }

    /// One step of the run: sense → decide → measure → apply → record.
    ///
    /// The measures of the state the robots decided on are folded into the metrics and the
    /// diagnosis and handed to `observer` (at step 0, every `output_every` steps and at the last
    /// step); the last step (k = duration/Tc, or with `stop_when_decided` the step whose
    /// arrive-and-stay check passed) is measured but not integrated. Stepping by hand
    /// until [`StepOutcome::Finished`] gives exactly the metrics, diagnosis and outputs of
    /// [`Simulation::run`].
    pub fn step(&mut self, observer: &mut dyn Observer) -> StepOutcome {
        if self.measures.diagnosed.is_some() {
            return StepOutcome::Finished;
        }
        let k = self.state.step;
        self.decide();
        let row = self.measure_and_fold(k);
        // Arrived and stayed, confirmed at this step's check: with `stop_when_decided`, the last.
        let decided = self.config.scenario.stop_when_decided
            && k < self.config.scenario.steps()
            && self.measures.diagnosis.arrived_and_stayed_at(k);
        self.record(k, &row, decided, observer);
        if k == self.config.scenario.steps() {
            return self.finish();
        }
        if decided {
            self.measures.accumulator.metrics.termination = Termination::Decided { t: self.time() };
            return self.finish();
        }
        if let Some(s) = self.work.sensed {
            self.measures.accumulator.observe_decisions(&s.decisions);
        }
        if let Some(robot) = self.apply() {
            self.measures.accumulator.metrics.termination = Termination::NonFinite {
                t: self.time(),
                robot,
            };
            return self.finish();
        }
        self.measures.accumulator.metrics.steps = self.state.step;
        StepOutcome::Running
    }

    /// Run to the scenario's duration (or until a state becomes non-finite, or with
    /// `stop_when_decided` until the run has arrived and stayed), reporting outputs
    /// to `observer`: [`Simulation::step`] until the run has finished.
    pub fn run(&mut self, observer: &mut dyn Observer) -> RunMetrics {
        while self.step(observer) == StepOutcome::Running {}
        self.measures.accumulator.metrics.clone()
    }

    /// The record stage of step `k`: hand the row (and the frame, if wanted) to `observer` at
    /// the output interval and at the last step (`k = duration/Tc`, or `last`: the run ends here).
    fn record(&mut self, k: usize, row: &SeriesRow, last: bool, observer: &mut dyn Observer) {
        if last || k % self.config.scenario.output_every == 0 || k == self.config.scenario.steps() {
            if observer.wants_frames() {
                self.fill_frame();
                observer.record(row, Some(&self.work.frame));
            } else {
                observer.record(row, None);
            }
        }
    }

    /// End the run: final step count and the diagnosis.
    fn finish(&mut self) -> StepOutcome {
        self.measures.accumulator.metrics.steps = self.state.step;
        let running = self.running_positions();
        let (positions, leader) = running.as_ref().map_or(
            (&self.state.positions[..], self.config.scenario.leader),
            |r| (&r.0[..], r.1),
        );
        self.measures.diagnosed = Some(self.measures.diagnosis.finish(
            &self.config.scenario.params,
            &self.config.scenario.obstacles,
            positions,
            leader,
        ));
        StepOutcome::Finished
    }
}

/// Robot `i`'s own state in the snapshot `w` at step `step`, with its `memory`: the one place it
/// is read off the simulation's state (the leader's path progress is `leader_progress`, a
/// follower's 0).
#[inline]
fn own_state(
    w: &Snapshot<'_>,
    i: usize,
    leader_progress: f64,
    memory: Memory,
    step: usize,
) -> OwnState {
    let role = if i == w.leader {
        Role::Leader
    } else {
        Role::Follower
    };
    let progress = if role == Role::Leader {
        leader_progress
    } else {
        0.0
    };
    OwnState::new(w.positions[i], w.velocities[i], w.phases[i], role)
        .with_progress(progress)
        .with_memory(memory)
        .at(i, step)
}
