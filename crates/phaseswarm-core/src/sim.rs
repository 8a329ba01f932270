//! The simulation: state, a scratch pipeline, and the synchronous step.
//!
//! ```text
//!   step k:  sense → decide (every robot, from the same snapshot) → measure → apply (integrate)
//! ```
//! Every robot decides from the state at step k; only then are all robots integrated, so the
//! result does not depend on the order robots are processed in.

use crate::controller::{Controller, Decision, OwnState};
use crate::dynamics::Discretization;
use crate::geometry::Vec2;
use crate::metrics::{self, MetricsAccumulator, RunMetrics, Termination};
use crate::path::{Path, PathFollower};
use crate::qp::HalfPlane;
use crate::record::{Frame, RobotSample, Role, SeriesRow};
use crate::scenario::uniform;
use crate::scenario::{Method, Scenario, ValidationError};
use crate::sense::{Observation, SensorModel, Snapshot};
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;

/// Receives the recorded outputs of a run.
pub trait Observer {
    /// Whether [`Observer::record`] wants the per-robot frame (building it costs a copy).
    fn wants_frames(&self) -> bool {
        true
    }
    /// Called at step 0, every `output_every` steps, and at the last step.
    fn record(&mut self, row: &SeriesRow, frame: Option<&Frame>);
}

/// Discards everything.
impl Observer for () {
    fn wants_frames(&self) -> bool {
        false
    }
    fn record(&mut self, _: &SeriesRow, _: Option<&Frame>) {}
}

/// Keeps outputs in memory.
#[derive(Debug, Clone, Default)]
pub struct Recorder {
    /// Whether frames are kept.
    pub keep_frames: bool,
    /// Series rows at the output interval.
    pub series: Vec<SeriesRow>,
    /// Frames at the output interval (if kept).
    pub frames: Vec<Frame>,
}

impl Recorder {
    /// A recorder that keeps series rows, and frames when `keep_frames`.
    pub fn new(keep_frames: bool) -> Self {
        Recorder {
            keep_frames,
            ..Default::default()
        }
    }
}

impl Observer for Recorder {
    fn wants_frames(&self) -> bool {
        self.keep_frames
    }
    fn record(&mut self, row: &SeriesRow, frame: Option<&Frame>) {
        self.series.push(*row);
        if let Some(f) = frame {
            self.frames.push(f.clone());
        }
    }
}

/// A running simulation of one scenario.
#[derive(Debug, Clone)]
pub struct Simulation {
    scenario: Scenario,
    controller: Controller,
    sensor: SensorModel,
    discretization: Discretization,
    positions: Vec<Vec2>,
    velocities: Vec<Vec2>,
    phases: Vec<f64>,
    leader_progress: f64,
    leader_heading: Vec2,
    step: usize,
    perturbation_rng: ChaCha8Rng,
    // Scratch, reused every step.
    observation: Observation,
    rows: Vec<HalfPlane>,
    decisions: Vec<Decision>,
    frame: Frame,
    accumulator: MetricsAccumulator,
    /// Smallest pair distance² and obstacle clearance seen while sensing, and the step.
    sensed: Option<(usize, f64, f64)>,
}

impl Simulation {
    /// Set up a run of `scenario` (validated first). Robots start at rest with phase 0.
    pub fn new(scenario: &Scenario) -> Result<Simulation, ValidationError> {
        scenario.validate()?;
        let p = scenario.params;
        let leader_path = PathFollower {
            path: Path::new(&scenario.waypoints),
            cruise_speed: scenario.cruise_speed,
            lookahead: p.lookahead,
            slowdown_radius: p.slowdown_radius,
        };
        let n = scenario.robots.len();
        let x_l = scenario.robots[scenario.leader];
        let first = leader_path.trace(x_l, 0.0, p.damping);
        let heading = (first.lookahead_point - x_l)
            .try_unit(1e-12)
            .or_else(|| (scenario.waypoints[1] - scenario.waypoints[0]).try_unit(0.0))
            .unwrap_or(Vec2::new(1.0, 0.0));
        let controller = Controller {
            params: p,
            method: scenario.method,
            obstacle_cbf: scenario.obstacle_cbf,
            leader_path,
        };
        let sensor = SensorModel {
            visible_range: p.visible_range,
            phase_shift: scenario.method.uses_phase_shift().then_some(p.phase_shift),
        };
        let zero = Decision {
            input: Vec2::ZERO,
            nominal: Vec2::ZERO,
            phase_rate: 0.0,
            qp: crate::record::QpTag::None,
            relaxation: 0.0,
            progress: 0.0,
        };
        Ok(Simulation {
            controller,
            sensor,
            discretization: Discretization::new(&p, scenario.integrator),
            positions: scenario.robots.clone(),
            velocities: vec![Vec2::ZERO; n],
            phases: vec![0.0; n],
            leader_progress: 0.0,
            leader_heading: heading,
            step: 0,
            perturbation_rng: ChaCha8Rng::seed_from_u64(scenario.seed ^ 0x7065_7274_7572_6200),
            observation: Observation::default(),
            rows: Vec::with_capacity(32),
            decisions: vec![zero; n],
            frame: Frame {
                step: 0,
                t: 0.0,
                leader: scenario.leader,
                robots: Vec::with_capacity(n),
            },
            accumulator: MetricsAccumulator::new(scenario.target_radius, p.control_period),
            sensed: None,
            scenario: scenario.clone(),
        })
    }

    /// The scenario being run.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }
    /// The controller every robot runs.
    pub fn controller(&self) -> &Controller {
        &self.controller
    }
    /// Current step index k.
    pub fn step_index(&self) -> usize {
        self.step
    }
    /// Current time k·Tc (s).
    pub fn time(&self) -> f64 {
        self.step as f64 * self.scenario.params.control_period
    }
    /// Positions.
    pub fn positions(&self) -> &[Vec2] {
        &self.positions
    }
    /// Velocities.
    pub fn velocities(&self) -> &[Vec2] {
        &self.velocities
    }
    /// Phases.
    pub fn phases(&self) -> &[f64] {
        &self.phases
    }
    /// The leader's direction of movement (Eq. 16).
    pub fn leader_heading(&self) -> Vec2 {
        self.leader_heading
    }
    /// The decisions of the last [`Simulation::decide`].
    pub fn decisions(&self) -> &[Decision] {
        &self.decisions
    }
    /// Metrics so far.
    pub fn metrics(&self) -> &RunMetrics {
        &self.accumulator.metrics
    }

    fn role(&self, i: usize) -> Role {
        if i == self.scenario.leader {
            Role::Leader
        } else {
            Role::Follower
        }
    }

    /// The snapshot robots sense from.
    pub fn snapshot(&self) -> Snapshot<'_> {
        Snapshot {
            positions: &self.positions,
            velocities: &self.velocities,
            phases: &self.phases,
            leader: self.scenario.leader,
            leader_heading: self.leader_heading,
            obstacles: &self.scenario.obstacles,
        }
    }

    /// What robot `i` observes now.
    pub fn observe(&self, i: usize, out: &mut Observation) {
        self.sensor.observe(&self.snapshot(), i, out);
    }

    /// Robot `i`'s own state now.
    pub fn own_state(&self, i: usize) -> OwnState {
        OwnState {
            position: self.positions[i],
            velocity: self.velocities[i],
            phase: self.phases[i],
            role: self.role(i),
            progress: if i == self.scenario.leader {
                self.leader_progress
            } else {
                0.0
            },
        }
    }

    /// Sense and decide for every robot, from the current snapshot.
    pub fn decide(&mut self) {
        let perturb = self.scenario.method == Method::CbfPerturb;
        let amplitude = self.scenario.params.perturbation;
        let mut obs = std::mem::take(&mut self.observation);
        let mut rows = std::mem::take(&mut self.rows);
        let (mut pair_sq, mut clearance) = (f64::INFINITY, f64::INFINITY);
        for i in 0..self.positions.len() {
            self.observe(i, &mut obs);
            for nb in &obs.neighbors {
                pair_sq = pair_sq.min(nb.rel_position.norm_sq());
            }
            for o in &obs.obstacles {
                clearance = clearance.min(o.distance);
            }
            let own = self.own_state(i);
            let noise = if perturb && own.role == Role::Follower {
                Vec2::new(
                    uniform(&mut self.perturbation_rng, amplitude),
                    uniform(&mut self.perturbation_rng, amplitude),
                )
            } else {
                Vec2::ZERO
            };
            self.decisions[i] = self.controller.decide(&own, &obs, noise, &mut rows);
        }
        self.observation = obs;
        self.rows = rows;
        self.sensed = Some((self.step, pair_sq, clearance));
    }

    /// The swarm measures of the current state.
    ///
    /// After [`Simulation::decide`] on this state, the smallest pair distance and obstacle
    /// clearance come from what the robots sensed (exact whenever they are within r_v, since
    /// robots sense everything within r_v); otherwise they are computed by brute force.
    pub fn measure(&self) -> SeriesRow {
        let n = self.positions.len();
        let r_v = self.scenario.params.visible_range;
        let sensed = self.sensed.filter(|s| s.0 == self.step);
        let min_pair_distance = match sensed {
            Some((_, pair_sq, _)) if pair_sq <= r_v * r_v => pair_sq.sqrt(),
            _ => metrics::min_pair_distance(&self.positions),
        };
        let clearance = match sensed {
            Some((_, _, c)) if c <= r_v => c,
            _ => self.brute_force_clearance(),
        };
        let mean_speed = self.velocities.iter().map(|v| v.norm()).sum::<f64>() / n as f64;
        let leader = self.scenario.leader;
        let x_l = self.positions[leader];
        let r2 = self.scenario.params.visible_range.powi(2);
        let followers_ahead = (0..n)
            .filter(|&j| {
                let rel = self.positions[j] - x_l;
                j != leader && rel.norm_sq() <= r2 && rel.dot(self.leader_heading) > 0.0
            })
            .count();
        SeriesRow {
            t: self.time(),
            min_pair_distance,
            min_obstacle_clearance: clearance,
            center_distance: metrics::center(&self.positions).distance(self.scenario.target),
            mean_speed,
            followers_ahead,
        }
    }

    fn brute_force_clearance(&self) -> f64 {
        let mut clearance = f64::INFINITY;
        for x in &self.positions {
            for o in &self.scenario.obstacles {
                if o.distance_lower_bound(*x) < clearance {
                    clearance = clearance.min(o.nearest(*x).distance);
                }
            }
        }
        clearance
    }

    /// Integrate every robot over one control period with the decided inputs; returns the first
    /// robot whose state became non-finite, if any.
    pub fn apply(&mut self) -> Option<usize> {
        let tc = self.scenario.params.control_period;
        let mut bad = None;
        for i in 0..self.positions.len() {
            let d = &self.decisions[i];
            let (x, v) = self
                .discretization
                .step(self.positions[i], self.velocities[i], d.input);
            self.positions[i] = x;
            self.velocities[i] = v;
            self.phases[i] += tc * d.phase_rate;
            if bad.is_none() && !(x.is_finite() && v.is_finite() && self.phases[i].is_finite()) {
                bad = Some(i);
            }
        }
        let leader = self.scenario.leader;
        self.leader_progress = self.decisions[leader].progress;
        let v_l = self.velocities[leader];
        if v_l.norm() > self.scenario.params.heading_min_speed {
            self.leader_heading = v_l / v_l.norm();
        }
        self.step += 1;
        bad
    }

    /// Fill the reusable frame with the current state and decisions.
    fn fill_frame(&mut self) {
        self.frame.step = self.step;
        self.frame.t = self.time();
        self.frame.robots.clear();
        for i in 0..self.positions.len() {
            let d = &self.decisions[i];
            self.frame.robots.push(RobotSample {
                position: self.positions[i],
                velocity: self.velocities[i],
                phase: self.phases[i],
                input: d.input,
                qp: d.qp,
            });
        }
    }

    /// Run to the scenario's duration (or until a state becomes non-finite), reporting outputs
    /// to `observer`. Metrics are computed at every step, outputs every `output_every` steps.
    pub fn run(&mut self, observer: &mut dyn Observer) -> RunMetrics {
        let steps = self.scenario.steps();
        let every = self.scenario.output_every;
        let wants_frames = observer.wants_frames();
        while self.step <= steps {
            let k = self.step;
            self.decide();
            let row = self.measure();
            self.accumulator.observe(k, &row);
            if k % every == 0 || k == steps {
                if wants_frames {
                    self.fill_frame();
                    observer.record(&row, Some(&self.frame));
                } else {
                    observer.record(&row, None);
                }
            }
            if k == steps {
                break;
            }
            for d in &self.decisions {
                self.accumulator
                    .observe_qp(d.qp == crate::record::QpTag::Relaxed, d.relaxation);
            }
            if let Some(robot) = self.apply() {
                self.accumulator.metrics.termination = Termination::NonFinite {
                    t: self.time(),
                    robot,
                };
                break;
            }
        }
        self.accumulator.metrics.steps = self.step;
        self.accumulator.metrics.clone()
    }
}
