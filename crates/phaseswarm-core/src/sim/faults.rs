//! The fault models of [`crate::faults`] inside the step: the models that change who is seen
//! and what is received (phase messages, failures) run here, each through its
//! [`FaultModel`] hooks, with the takeover of a failed leader ([`crate::takeover`]). Built only
//! when one of them is on ([`FaultRuntime::new`] gives `None` otherwise), so the no-fault step
//! is the plain one. (Sensing noise and actuation error hook into the stages directly:
//! `super::stages`.)

use crate::controller::Decision;
use crate::faults::failures::{FailureState, NEVER};
use crate::faults::messages::PhaseHistory;
pub use crate::faults::report::FaultReport;
use crate::faults::report::phase_columns;
use crate::faults::{
    DecisionOverride, FailureFaults, FailureKind, FaultModel, FaultTally, MessageFaults, Presence,
    ReportEnd, RunSetup, Seen, StepFacts, StepStart,
};
use crate::geometry::Vec2;
use crate::observation::Observation;
use crate::record::QpTag;
use crate::scenario::Scenario;
use crate::takeover::{Election, TakeoverReport};

/// The active fault models of a run that change observations, and what they counted.
#[derive(Debug, Clone)]
pub(super) struct FaultRuntime {
    /// Phase messages and every robot's recent phases (`Some` iff messages are active).
    messages: Option<(MessageFaults, PhaseHistory)>,
    /// Failures and each robot's failure step (`Some` iff a robot can fail).
    failures: Option<(FailureFaults, FailureState)>,
    /// The robot leading now: the scenario's leader until a takeover ([`crate::takeover`]).
    acting_leader: usize,
    /// The takeover of a failed leader (`Some` iff [`crate::takeover::enabled`]).
    takeover: Option<Box<Takeover>>,
    tc: f64,
    tally: FaultTally,
}

/// The takeover's state in a run: the mission, the election in progress, what it did.
#[derive(Debug, Clone)]
struct Takeover {
    path: crate::path::Path,
    r_v: f64,
    election: Option<Election>,
    report: Option<TakeoverReport>,
    elections: usize,
    tail: crate::takeover::Tail,
}

impl FaultRuntime {
    /// The runtime of `scenario`'s fault models (validated with the scenario), `None` when
    /// phase messages and failures are both off.
    pub(super) fn new(scenario: &Scenario, run: &RunSetup<'_>) -> Option<Box<FaultRuntime>> {
        let f = &scenario.faults;
        let messages = f.messages.start(run).map(|s| (f.messages, s));
        let failures = f.failures.start(run).map(|s| (f.failures.clone(), s));
        if messages.is_none() && failures.is_none() {
            return None;
        }
        Some(Box::new(FaultRuntime {
            messages,
            failures,
            acting_leader: scenario.leader,
            takeover: crate::takeover::enabled(scenario.method, &f.failures).then(|| {
                Box::new(Takeover {
                    path: crate::path::Path::new(&scenario.waypoints),
                    r_v: scenario.params.visible_range,
                    election: None,
                    report: None,
                    elections: 0,
                    tail: Default::default(),
                })
            }),
            tc: scenario.params.control_period,
            tally: FaultTally::default(),
        }))
    }

    /// Each robot's failure step ([`NEVER`]); empty when no robot can fail.
    pub(super) fn fail_steps(&self) -> &[usize] {
        self.failures.as_ref().map_or(&[], |(_, s)| s.fail_steps())
    }

    fn kind(&self) -> FailureKind {
        self.failures
            .as_ref()
            .map_or(FailureKind::Stop, |(_, s)| s.kind())
    }

    fn presence(&self, j: usize, step: usize) -> Presence {
        self.failures
            .as_ref()
            .map_or(Presence::Running, |(m, s)| m.presence(s, step, j))
    }

    fn failed(&self, j: usize, step: usize) -> bool {
        self.presence(j, step) != Presence::Running
    }

    /// Whether robot `j` has vanished by `step` (it is then in no swarm measure).
    pub(super) fn vanished(&self, j: usize, step: usize) -> bool {
        self.presence(j, step) == Presence::Gone
    }

    /// The robot leading now (the scenario's leader until a takeover).
    pub(super) fn acting_leader(&self) -> usize {
        self.acting_leader
    }

    /// The takeover of a failed leader at the start of step `step` (after
    /// [`FaultRuntime::begin_step`], before sensing): notice the failure, run one round of the
    /// election ([`crate::takeover`]); returns the new leader when one takes its role now.
    /// `progress`: the failed leader's path progress (carried by its heading message).
    pub(super) fn advance_takeover(
        &mut self,
        step: usize,
        positions: &[Vec2],
        progress: f64,
    ) -> Option<usize> {
        let l = self.acting_leader;
        let kind = self.kind();
        let fail_step = self
            .failures
            .as_ref()
            .map_or(&[][..], |(_, s)| s.fail_steps());
        let t = self.takeover.as_deref_mut()?;
        let k_l = fail_step.get(l).copied().unwrap_or(NEVER);
        if step < k_l {
            return None;
        }
        let running = |j: usize| fail_step.get(j).is_none_or(|&k| step < k);
        if t.election.is_none() {
            // A stopped leader's beacon is seen from its failure step on; a vanished one is
            // missed one period later, by the robots that had it within r_v then.
            let notice = match kind {
                FailureKind::Stop => true,
                FailureKind::Vanish => step == k_l + 1,
            };
            if !notice {
                return None;
            }
            let waypoint = crate::takeover::next_waypoint(&t.path, progress);
            t.election =
                Election::start(step, l, positions[l], waypoint, positions, &running, t.r_v);
            if t.election.is_some() {
                t.elections += 1;
            }
        }
        let e = t.election.as_mut()?;
        let winners = e.advance(positions, &running, t.r_v);
        let best = winners
            .iter()
            .copied()
            .reduce(|a, b| match (e.key(a), e.key(b)) {
                (Some(ka), Some(kb)) if kb.less(&ka) => b,
                _ => a,
            })?;
        t.report = Some(TakeoverReport {
            noticed_time: e.start_step() as f64 * self.tc,
            time: step as f64 * self.tc,
            leader: best,
            winners: winners.len(),
            elections: t.elections,
        });
        t.election = None;
        self.acting_leader = best;
        Some(best)
    }

    /// The pace of a leader that took over: relays the swarm's tail one hop and returns
    /// [`crate::takeover::wait_pace`] of the leader's lag (1 before any takeover, and without
    /// takeover).
    pub(super) fn successor_pace(&mut self, step: usize, positions: &[Vec2]) -> f64 {
        let fail_step = self
            .failures
            .as_ref()
            .map_or(&[][..], |(_, s)| s.fail_steps());
        let Some(t) = self.takeover.as_deref_mut() else {
            return 1.0;
        };
        if t.report.is_none() {
            return 1.0;
        }
        let running = |j: usize| fail_step.get(j).is_none_or(|&k| step < k);
        t.tail.advance(&t.path, positions, &running, t.r_v);
        let l = self.acting_leader;
        let lag = t.path.nearest_arc_length(positions[l]) - t.tail.get(l);
        crate::takeover::wait_pace(lag)
    }

    /// What the last takeover did (`None`: none happened, or takeover is off).
    pub(super) fn takeover_report(&self) -> Option<TakeoverReport> {
        self.takeover.as_ref().and_then(|t| t.report)
    }

    /// Whether any robot can fail (the measures then leave failed robots out).
    pub(super) fn has_failures(&self) -> bool {
        self.failures.is_some()
    }

    /// Start of step `step`, before sensing: every model's [`FaultModel::begin_step`] (the
    /// phases go into the history, a robot that vanishes now is put at rest).
    pub(super) fn begin_step(&mut self, step: usize, phases: &[f64], velocities: &mut [Vec2]) {
        let mut s = StepStart {
            step,
            phases,
            velocities,
        };
        if let Some((m, h)) = &mut self.messages {
            m.begin_step(h, &mut s);
        }
        if let Some((m, st)) = &mut self.failures {
            m.begin_step(st, &mut s);
        }
    }

    /// Robot `i`'s observation `obs` (as sensed, with `neighbors` the index of each neighbour)
    /// under the models: [`FaultModel::observe`] of failures (vanished robots removed, failed
    /// ones flagged with an unknown phase), then of messages (the others' phases from their
    /// newest delivered message); counts the known and unknown phases. Returns whether `i`'s
    /// controller is off ([`FaultModel::decision`]; its decision is then [`failed_decision`]).
    pub(super) fn observe(
        &self,
        at: &StepFacts<'_>,
        i: usize,
        obs: &mut Observation,
        neighbors: &mut Vec<(Vec2, u32)>,
        tally: &mut FaultTally,
    ) -> bool {
        let mut seen = Seen {
            at,
            robot: i,
            observation: obs,
            neighbors,
            tally,
        };
        if let Some((m, st)) = &self.failures {
            m.observe(st, &mut seen);
        }
        if let Some((m, h)) = &self.messages {
            m.observe(h, &mut seen);
        }
        for nb in &seen.observation.neighbors {
            if nb.phase.is_nan() {
                seen.tally.unknown += 1;
            } else {
                seen.tally.known += 1;
            }
        }
        self.failures
            .as_ref()
            .is_some_and(|(m, st)| m.decision(st, at.step, i) == DecisionOverride::ControllerOff)
    }

    /// Fold one decide stage's tallies in.
    pub(super) fn fold(&mut self, t: &FaultTally) {
        self.tally.add(t);
    }

    /// The robots still running at `step` (neither stopped nor vanished), for the swarm
    /// measures.
    pub(super) fn running(&self, step: usize) -> impl Fn(usize) -> bool + '_ {
        move |j| !self.failed(j, step)
    }

    /// Positions of the robots running at `step`, and the leader's index among them (0 when
    /// the leader has failed): what the success rule and the diagnosis look at.
    pub(super) fn running_positions(&self, step: usize, positions: &[Vec2]) -> (Vec<Vec2>, usize) {
        let run = self.running(step);
        let leader = (0..self.acting_leader).filter(|&j| run(j)).count();
        let xs = (0..positions.len())
            .filter(|&j| run(j))
            .map(|j| positions[j])
            .collect();
        (xs, if run(self.acting_leader) { leader } else { 0 })
    }

    /// The report at the end of a run of `steps` steps: every model's [`FaultModel::report`],
    /// the phase columns and the takeover.
    pub(super) fn report(&self, steps: usize) -> FaultReport {
        let end = ReportEnd {
            steps,
            control_period: self.tc,
            tally: &self.tally,
        };
        let mut r = FaultReport::default();
        if let Some((m, st)) = &self.failures {
            m.report(st, &end, &mut r);
        }
        if let Some((m, h)) = &self.messages {
            m.report(h, &end, &mut r);
        }
        phase_columns(&self.tally, &mut r);
        r.takeover_time = self.takeover_report().map(|r| r.time);
        r.new_leader = self.takeover_report().map(|r| r.leader);
        r
    }
}

/// The decision of a failed robot: controller off, `u = 0`, phase frozen.
pub(super) fn failed_decision(progress: f64, memory: crate::robust::Memory) -> Decision {
    Decision::off(QpTag::Failed, progress, memory)
}
