//! What a [`Simulation`] shows of itself: the stage times, the scenario, controller and sensor,
//! the robots' state and the last decisions, the metrics and the diagnosis, the acting leader and
//! a takeover, the snapshot robots sense from and what one robot observes, and what the fault
//! models did.

use super::faults;
use super::{FaultReport, Simulation, StageTimes, own_state};
use crate::controller::{Controller, Decision, OwnState};
use crate::diagnosis::Diagnosis;
use crate::gate::GateFlow;
use crate::geometry::Vec2;
use crate::metrics::RunMetrics;
use crate::observation::Observation;
use crate::record::RobotSample;
use crate::robust::Memory;
use crate::scenario::Scenario;
use crate::sense::{SensorModel, Snapshot};

impl Simulation {
    /// Stage times accumulated since timing was enabled.
    pub fn stage_times(&self) -> Option<StageTimes> {
        self.measures.timing
    }

    /// Mean number of neighbours per robot at the last [`Simulation::decide`].
    pub fn mean_neighbors(&self) -> f64 {
        self.work.sensed.map_or(f64::NAN, |s| s.mean_neighbors)
    }

    /// Approximate heap bytes held by the simulation's per-robot state and scratch.
    pub fn heap_bytes(&self) -> usize {
        use std::mem::size_of;
        self.state.positions.capacity() * size_of::<Vec2>()
            + self.state.velocities.capacity() * size_of::<Vec2>()
            + self.state.phases.capacity() * size_of::<f64>()
            + self.state.memories.capacity() * size_of::<Memory>()
            + self.work.decisions.capacity() * size_of::<Decision>()
            + self.config.scenario.robots.capacity() * size_of::<Vec2>()
            + self.work.frame.robots.capacity() * size_of::<RobotSample>()
            + self.work.grid.heap_bytes()
            + self.work.scan.heap_bytes()
            + self.work.next.heap_bytes()
    }

    /// The scenario being run.
    pub fn scenario(&self) -> &Scenario {
        &self.config.scenario
    }
    /// The controller every robot runs.
    pub fn controller(&self) -> &Controller {
        &self.config.controller
    }
    /// What every robot senses with, read from the controller: its visible range r_v, the
    /// phase shift of Eq. (16) under the methods that use it, and its numerics.
    pub fn sensor(&self) -> SensorModel {
        let c = &self.config.controller;
        SensorModel {
            visible_range: c.params.visible_range,
            phase_shift: c.method.uses_phase_shift().then_some(c.params.phase_shift),
            numerics: c.numerics,
        }
    }
    /// Current step index k.
    pub fn step_index(&self) -> usize {
        self.state.step
    }
    /// Current time k·Tc (s).
    pub fn time(&self) -> f64 {
        self.state.step as f64 * self.config.scenario.params.control_period
    }
    /// Positions.
    pub fn positions(&self) -> &[Vec2] {
        &self.state.positions
    }
    /// Velocities.
    pub fn velocities(&self) -> &[Vec2] {
        &self.state.velocities
    }
    /// Per-robot memories (the robust methods' deadlock detectors).
    pub fn memories(&self) -> &[Memory] {
        &self.state.memories
    }
    /// Phases.
    pub fn phases(&self) -> &[f64] {
        &self.state.phases
    }
    /// The leader's direction of movement (Eq. 16).
    pub fn leader_heading(&self) -> Vec2 {
        self.state.leader_heading
    }
    /// The decisions of the last [`Simulation::decide`].
    pub fn decisions(&self) -> &[Decision] {
        &self.work.decisions
    }
    /// Metrics so far: folded in by every [`Simulation::step`] (not by the bare stages
    /// [`Simulation::decide`], [`Simulation::measure`], [`Simulation::apply`]).
    pub fn metrics(&self) -> &RunMetrics {
        &self.measures.accumulator.metrics
    }
    /// The failure diagnosis and arrive-and-stay verdict, once the run has finished (by
    /// [`Simulation::run`] or by [`Simulation::step`] returning
    /// [`StepOutcome::Finished`](super::StepOutcome::Finished));
    /// `None` before; see [`crate::diagnosis`].
    pub fn diagnosis(&self) -> Option<&Diagnosis> {
        self.measures.diagnosed.as_ref()
    }

    /// What the run measured at the scenario's gate so far ([`crate::gate`]); `None` without a
    /// gate.
    pub fn gate_flow(&self) -> Option<GateFlow> {
        let p = &self.config.scenario.params;
        self.measures
            .gate
            .as_ref()
            .map(|g| g.flow(p.safety_distance, p.obstacle_safety_distance))
    }

    /// The robot leading now: the scenario's leader, or the follower that took over from it
    /// ([`crate::takeover`]).
    pub fn leader(&self) -> usize {
        self.faults
            .models
            .as_ref()
            .map_or(self.config.scenario.leader, |f| f.acting_leader())
    }

    /// What the takeover of a failed leader did (robust methods; `None` when no follower took
    /// over).
    pub fn takeover(&self) -> Option<crate::takeover::TakeoverReport> {
        self.faults
            .models
            .as_ref()
            .and_then(|f| f.takeover_report())
    }

    /// The snapshot robots sense from.
    pub fn snapshot(&self) -> Snapshot<'_> {
        Snapshot {
            positions: &self.state.positions,
            velocities: &self.state.velocities,
            phases: &self.state.phases,
            leader: self.leader(),
            leader_heading: self.state.leader_heading,
            obstacles: &self.config.scenario.obstacles,
        }
    }

    /// What robot `i` observes now.
    pub fn observe(&self, i: usize, out: &mut Observation) {
        self.sensor().observe(&self.snapshot(), i, out);
    }

    /// Robot `i`'s own state now.
    pub fn own_state(&self, i: usize) -> OwnState {
        own_state(
            &self.snapshot(),
            i,
            self.state.leader_progress,
            self.state.memories[i],
            self.state.step,
        )
    }

    /// What the fault models did so far (robots failed, messages lost, phase ages); `None`
    /// when every fault model is off.
    pub fn fault_report(&self) -> Option<FaultReport> {
        self.faults.models.as_ref().map(|f| {
            let mut r = f.report(self.state.step);
            if r.robots_failed > 0 {
                r.robots_cut_off = self.robots_cut_off(f);
            }
            r
        })
    }

    /// [`FaultReport::robots_cut_off`]: the running robots no free path leads past the stopped
    /// ones (not the vanished) into the target circle, now.
    fn robots_cut_off(&self, f: &faults::FaultRuntime) -> Option<usize> {
        let run = f.running(self.state.step);
        let (mut stopped, mut running) = (Vec::new(), Vec::new());
        for (j, &x) in self.state.positions.iter().enumerate() {
            if run(j) {
                running.push(x);
            } else if !f.vanished(j, self.state.step) {
                stopped.push(x);
            }
        }
        let s = &self.config.scenario;
        crate::diagnosis::cut_off(
            &s.obstacles,
            s.field,
            &stopped,
            &running,
            s.target,
            s.target_radius,
            s.params.safety_distance,
            s.params.obstacle_safety_distance,
        )
    }
}
