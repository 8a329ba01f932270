//! The fault models of [`crate::faults`] inside the step: phase messages rewrite the phases in
//! each robot's observation, failures remove or flag robots and switch their controllers off.
//! Built only when a model is active ([`FaultRuntime::new`] gives `None` otherwise), so the
//! no-fault step is the plain one.

use super::stages::{DecideContext, Scratch};
use crate::config::Role;
use crate::controller::Decision;
use crate::faults::failures::NEVER;
use crate::faults::messages::{PhaseHistory, is_lost};
pub use crate::faults::report::FaultReport;
use crate::faults::report::ratio;
use crate::faults::{FailureFaults, FailureKind, MessageFaults};
use crate::geometry::Vec2;
use crate::metrics;
use crate::observation::PHASE_UNKNOWN;
use crate::oscillator;
use crate::record::{QpTag, SeriesRow};
use crate::scenario::Scenario;
use crate::takeover::{Election, TakeoverReport};

/// What the fault models counted in one decide stage (per thread, then summed).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(super) struct FaultTally {
    due: u64,
    lost: u64,
    known: u64,
    unknown: u64,
    age_sum: u64,
    age_max: u64,
}

impl FaultTally {
    fn add(&mut self, o: &FaultTally) {
        self.due += o.due;
        self.lost += o.lost;
        self.known += o.known;
        self.unknown += o.unknown;
        self.age_sum += o.age_sum;
        self.age_max = self.age_max.max(o.age_max);
    }
}

/// The active fault models of a run and what they counted.
#[derive(Debug, Clone)]
pub(super) struct FaultRuntime {
    messages: MessageFaults,
    /// Every robot's recent phases; `Some` iff messages are active.
    history: Option<PhaseHistory>,
    kind: FailureKind,
    /// Each robot's failure step ([`NEVER`]); empty iff no robot can fail.
    fail_step: Vec<usize>,
    leader: usize,
    /// The robot leading now: `leader` until a takeover ([`crate::takeover`]).
    acting_leader: usize,
    /// The takeover of a failed leader (`Some` iff [`crate::takeover::enabled`]).
    takeover: Option<Box<Takeover>>,
    seed: u64,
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
    /// they are all off.
    pub(super) fn new(
        scenario: &Scenario,
        messages: &MessageFaults,
        failures: &FailureFaults,
    ) -> Option<Box<FaultRuntime>> {
        if !messages.is_active() && !failures.is_active() {
            return None;
        }
        let n = scenario.robots.len();
        let tc = scenario.params.control_period;
        Some(Box::new(FaultRuntime {
            messages: *messages,
            history: messages
                .is_active()
                .then(|| PhaseHistory::new(messages.history_len(), n)),
            kind: failures.mode,
            fail_step: if failures.is_active() {
                failures.schedule(scenario.seed, n, scenario.leader, tc)
            } else {
                Vec::new()
            },
            leader: scenario.leader,
            acting_leader: scenario.leader,
            takeover: crate::takeover::enabled(scenario.method, failures).then(|| {
                Box::new(Takeover {
                    path: crate::path::Path::new(&scenario.waypoints),
                    r_v: scenario.params.visible_range,
                    election: None,
                    report: None,
                    elections: 0,
                    tail: Default::default(),
                })
            }),
            seed: scenario.seed,
            tc,
            tally: FaultTally::default(),
        }))
    }

    fn failed(&self, j: usize, step: usize) -> bool {
        self.fail_step.get(j).is_some_and(|&k| step >= k)
    }

    fn vanished(&self, j: usize, step: usize) -> bool {
        self.kind == FailureKind::Vanish && self.failed(j, step)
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
        let fail_step = &self.fail_step;
        let t = self.takeover.as_deref_mut()?;
        let k_l = fail_step.get(l).copied().unwrap_or(NEVER);
        if step < k_l {
            return None;
        }
        let running = |j: usize| fail_step.get(j).is_none_or(|&k| step < k);
        if t.election.is_none() {
            // A stopped leader's beacon is seen from its failure step on; a vanished one is
            // missed one period later, by the robots that had it within r_v then.
            let notice = match self.kind {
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
        let fail_step = &self.fail_step;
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
        !self.fail_step.is_empty()
    }

    /// Start of step `step`, before sensing: the phases go into the history, and a robot that
    /// vanishes now is put at rest (with `u = 0` it then stays where it vanished).
    pub(super) fn begin_step(&mut self, step: usize, phases: &[f64], velocities: &mut [Vec2]) {
        if let Some(h) = &mut self.history {
            h.push(step, phases);
        }
        if self.kind == FailureKind::Vanish {
            for (v, &k) in velocities.iter_mut().zip(&self.fail_step) {
                if k == step {
                    *v = Vec2::ZERO;
                }
            }
        }
    }

    /// Robot `i`'s observation under the fault models, in `scratch.observation`: sensed as
    /// without faults (through [`crate::sense::SensorModel::observe_scan`], which also gives
    /// each neighbour's index), vanished robots removed, failed ones flagged with an unknown
    /// phase, the others' phases from their newest delivered message. Returns whether `i`
    /// itself has failed (its decision is then [`failed_decision`]).
    pub(super) fn observe(&self, ctx: &DecideContext<'_>, i: usize, scratch: &mut Scratch) -> bool {
        let (step, w) = (ctx.step, &ctx.snapshot);
        let Scratch {
            observation: obs,
            cand,
            ids,
            tally,
            ..
        } = scratch;
        if self.vanished(i, step) {
            obs.clear();
            return true;
        }
        if ctx.by_x.is_empty() {
            ids.clear();
            ctx.grid
                .for_each_candidate(w.positions[i], |j| ids.push(j as u32));
            ctx.sensor
                .observe_listed(w, i, ids, ctx.obstacle_index, cand, obs);
        } else {
            ctx.sensor
                .observe_scan(w, i, ctx.by_x, ctx.scan, ctx.obstacle_index, cand, obs);
        }
        let flag = self.has_failures();
        let mut keep = 0;
        // `cand` holds (relative position, index) of every neighbour in the observation's order.
        for (k, &(_, j)) in cand.iter().enumerate() {
            let j = j as usize;
            let failed = self.failed(j, step);
            if failed && self.kind == FailureKind::Vanish {
                continue;
            }
            let mut nb = obs.neighbors[k];
            if failed {
                nb.phase = PHASE_UNKNOWN;
                tally.unknown += 1;
            } else if let Some(h) = &self.history {
                let m = &self.messages;
                let sends_before = self.fail_step.get(j).copied().unwrap_or(NEVER);
                if let Some(sent) = step.checked_sub(m.delay).filter(|&s| s < sends_before) {
                    tally.due += 1;
                    tally.lost += u64::from(is_lost(self.seed, sent, i, j, m.loss));
                }
                match m.newest_delivered(self.seed, step, i, j, sends_before) {
                    Some(sent) => {
                        let age = (step - sent) as u64;
                        let mut phase = h.get(sent, j);
                        if m.predicts(ctx.controller.method) {
                            let role = if j == w.leader {
                                Role::Leader
                            } else {
                                Role::Follower
                            };
                            let omega = oscillator::natural_frequency(role, &ctx.controller.params);
                            phase += omega * (self.tc * age as f64);
                        }
                        nb.phase = match ctx.sensor.phase_shift {
                            Some(c) if j == w.leader => oscillator::observed_leader_phase_with(
                                phase,
                                c,
                                w.leader_heading,
                                -nb.rel_position,
                                ctx.sensor.numerics,
                            ),
                            _ => phase,
                        };
                        tally.known += 1;
                        tally.age_sum += age;
                        tally.age_max = tally.age_max.max(age);
                    }
                    None => {
                        nb.phase = PHASE_UNKNOWN;
                        tally.unknown += 1;
                    }
                }
            } else {
                tally.known += 1;
            }
            obs.neighbors[keep] = nb;
            if flag {
                obs.failed.push(failed);
            }
            keep += 1;
        }
        obs.neighbors.truncate(keep);
        if self.vanished(w.leader, step) {
            obs.leader_heading = None;
        }
        self.failed(i, step)
    }

    /// Fold one decide stage's tallies in.
    pub(super) fn fold(&mut self, t: &FaultTally) {
        self.tally.add(t);
    }

    /// The robots still running at `step` (neither stopped nor vanished) and those still
    /// present (not vanished), for the swarm measures.
    fn running(&self, step: usize) -> impl Fn(usize) -> bool + '_ {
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

    /// The swarm measures with failed robots (module docs of [`crate::faults::failures`]):
    /// pair distances and clearance over the robots present (stopped ones included), centre,
    /// speed and followers ahead over the running ones. `sensed`: the decide stage's minima
    /// (over what present robots sensed), if they are of this step.
    pub(super) fn measure(
        &self,
        sim: &super::Simulation,
        sensed_pair_sq: Option<f64>,
        sensed_clearance: Option<f64>,
    ) -> SeriesRow {
        let step = sim.step;
        let r_v = sim.scenario.params.visible_range;
        let present: Vec<Vec2> = (0..sim.positions.len())
            .filter(|&j| !self.vanished(j, step))
            .map(|j| sim.positions[j])
            .collect();
        let min_pair_distance = match sensed_pair_sq {
            Some(s) if s <= r_v * r_v => s.sqrt(),
            _ => metrics::min_pair_distance_grid(&present),
        };
        let clearance = match sensed_clearance {
            Some(c) if c <= r_v => c,
            _ => super::brute_force_clearance(&present, &sim.scenario.obstacles),
        };
        let run = self.running(step);
        let (running, _) = self.running_positions(step, &sim.positions);
        let speeds: Vec<f64> = (0..sim.positions.len())
            .filter(|&j| run(j))
            .map(|j| sim.velocities[j].norm())
            .collect();
        let acting = self.acting_leader;
        let x_l = sim.positions[acting];
        let heading = sim.leader_heading;
        let followers_ahead = if self.vanished(acting, step) {
            0
        } else {
            (0..sim.positions.len())
                .filter(|&j| {
                    let rel = sim.positions[j] - x_l;
                    j != acting && run(j) && rel.norm_sq() <= r_v * r_v && rel.dot(heading) > 0.0
                })
                .count()
        };
        SeriesRow {
            t: sim.time(),
            min_pair_distance,
            min_obstacle_clearance: clearance,
            center_distance: metrics::center(&running).distance(sim.scenario.target),
            mean_speed: speeds.iter().sum::<f64>() / speeds.len() as f64,
            followers_ahead,
        }
    }

    /// The report at the end of a run of `steps` steps.
    pub(super) fn report(&self, steps: usize) -> FaultReport {
        let t = self.tally;
        let failed: Vec<usize> = self
            .fail_step
            .iter()
            .copied()
            .filter(|&k| k <= steps)
            .collect();
        let time = |k: usize| k as f64 * self.tc;
        FaultReport {
            robots_failed: failed.len(),
            first_failure_time: failed.iter().min().map(|&k| time(k)),
            leader_failed_time: self
                .fail_step
                .get(self.leader)
                .filter(|&&k| k <= steps)
                .map(|&k| time(k)),
            messages_due: t.due,
            messages_lost: t.lost,
            message_loss_fraction: ratio(t.lost, t.due),
            phase_age_max: t.age_max,
            phase_age_mean: ratio(t.age_sum, t.known),
            phase_unknown_fraction: ratio(t.unknown, t.known + t.unknown),
            takeover_time: self.takeover_report().map(|r| r.time),
            new_leader: self.takeover_report().map(|r| r.leader),
        }
    }
}

/// The decision of a failed robot: controller off, `u = 0`, phase frozen.
pub(super) fn failed_decision(progress: f64, memory: crate::robust::Memory) -> Decision {
    Decision::off(QpTag::Failed, progress, memory)
}
