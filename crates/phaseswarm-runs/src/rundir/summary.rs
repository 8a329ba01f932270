//! `summary.json`: the one type of a run's result, written and read back.

use phaseswarm_core::Scenario;
use phaseswarm_core::diagnosis::{Diagnosis, FailureMode};
use phaseswarm_core::faults::FaultReport;
use phaseswarm_core::gate::GateFlow;
use phaseswarm_core::metrics::RunMetrics;
use serde::{Deserialize, Serialize};

/// A run's result: the content of `summary.json`, written by [`RunSummary::to_json`] and read
/// back by [`RunDir::open`](super::RunDir::open). Flat, so it loads as one row in pandas or MATLAB. Non-finite
/// numbers are written as `null` and read back as infinity; the diagnosis fields are absent
/// from summaries written before the diagnosis existed and read back as their defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// phaseswarm version that produced the run.
    pub version: String,
    /// Scenario name.
    pub scenario: String,
    /// Method name.
    pub method: String,
    /// Seed.
    pub seed: u64,
    /// Jitter amplitude applied to the start positions (m).
    #[serde(deserialize_with = "null_is_infinite")]
    pub jitter: f64,
    /// Integrator name.
    pub integrator: String,
    /// Obstacle CBF reading.
    pub obstacle_cbf: String,
    /// How `exp` and `atan2` were computed: written only when not the default `exact`
    /// (`"numerics": "fast"`, docs/fast-math.md), so a default run's summary is unchanged.
    #[serde(default, skip_serializing_if = "phaseswarm_core::Numerics::is_default")]
    pub numerics: phaseswarm_core::Numerics,
    /// Number of robots.
    pub robots: usize,
    /// Simulated duration (s).
    #[serde(deserialize_with = "null_is_infinite")]
    pub duration: f64,
    /// Resolved parameters.
    pub params: phaseswarm_core::ModelParams,
    /// Smallest pair distance (m).
    #[serde(deserialize_with = "null_is_infinite")]
    pub min_pair_distance: f64,
    /// When it was reached (s).
    #[serde(deserialize_with = "null_is_infinite")]
    pub min_pair_distance_time: f64,
    /// Smallest centre-to-obstacle-surface distance (m).
    #[serde(deserialize_with = "null_is_infinite")]
    pub min_obstacle_clearance: f64,
    /// When it was reached (s).
    #[serde(deserialize_with = "null_is_infinite")]
    pub min_obstacle_clearance_time: f64,
    /// First time the centre is within the target radius (s), or null.
    pub success_time: Option<f64>,
    /// Start of the first 5 s stall window (s), or null.
    pub stall_time: Option<f64>,
    /// Final centre-to-target distance (m).
    #[serde(deserialize_with = "null_is_infinite")]
    pub final_center_distance: f64,
    /// Robot-steps with a relaxed QP.
    pub qp_relaxed_count: u64,
    /// Largest relaxation t*.
    #[serde(deserialize_with = "null_is_infinite")]
    pub max_relaxation: f64,
    /// Steps simulated.
    pub steps: usize,
    /// `completed`, `decided at t = … s (arrived and stayed)`, or `non-finite` with time and
    /// robot.
    pub termination: String,
    /// How the run ended: `duration` (it ran its whole duration), `decided` (it stopped once it
    /// had arrived and stayed, `stop_when_decided`) or `non-finite`. Empty in summaries written
    /// before it existed.
    #[serde(default)]
    pub ended: String,
    /// The simulated span (s): `steps` × Tc, the span every measure of the run is taken over
    /// (`duration` unless the run ended early).
    #[serde(deserialize_with = "null_is_infinite", default)]
    pub simulated_s: f64,
    /// Arrive and stay: the centre entered the target radius, was still inside `hold` s later,
    /// and the swarm was then one connected component (docs/failure-modes.md).
    #[serde(default)]
    pub arrived_and_stayed: Option<bool>,
    /// Hold time of the arrive-and-stay criterion (s; the `hold` parameter).
    #[serde(deserialize_with = "null_is_infinite", default)]
    pub hold: f64,
    /// When the arrive-and-stay check was made (`success_time + hold`, s), or null.
    #[serde(default)]
    pub hold_check_time: Option<f64>,
    /// `reached`, `leader-encircled`, `jammed-at-gap`, `split`, `stalled-other` or
    /// `timeout-moving` (docs/failure-modes.md).
    #[serde(default)]
    pub failure_mode: Option<FailureMode>,
    /// Connected components of the swarm at the end (robots linked within r_v).
    #[serde(default)]
    pub final_components: usize,
    /// Whether the swarm was stalled at the end (centre still for the last 10 s, outside the target).
    #[serde(default)]
    pub end_stalled: bool,
    /// Largest distance of the centre from its final position over the last 10 s (m).
    #[serde(deserialize_with = "null_is_infinite", default)]
    pub end_center_excursion: f64,
    /// Share of the last 10 s's steps with a follower within r_v ahead of the leader.
    #[serde(deserialize_with = "null_is_infinite", default)]
    pub end_followers_ahead_share: f64,
    /// Mean number of followers within r_v ahead of the leader over the last 10 s.
    #[serde(deserialize_with = "null_is_infinite", default)]
    pub end_followers_ahead_mean: f64,
    /// Share of the last 10 s's steps with the leader blocked by its QP while it wants to move.
    #[serde(deserialize_with = "null_is_infinite", default)]
    pub end_leader_blocked_share: f64,
    /// Smallest free width (shortest chord between obstacle surfaces) within r_v of a robot at
    /// the end (m); null when none is below twice the narrow threshold.
    #[serde(deserialize_with = "null_is_infinite", default)]
    pub constriction_width: f64,
    /// The narrow threshold `2 r_so + 3 r_c` (m).
    #[serde(deserialize_with = "null_is_infinite", default)]
    pub narrow_width: f64,
    /// Robot-steps whose input was at the input limit (present only with `[faults.input_limit]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub input_limited_count: Option<u64>,
    /// Robot-steps whose QP was relaxed because of the input limit, its rows alone being
    /// feasible (present only with `[faults.input_limit]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limit_relaxed_count: Option<u64>,
    /// What phase messages and failures did (docs/faults.md); absent when neither is active.
    #[serde(flatten, default, skip_serializing_if = "Option::is_none")]
    pub faults: Option<FaultSummary>,
    /// The actuation error of the run (`[faults.actuation]`, docs/faults.md): its bounds and the
    /// scales the robots drew; absent when off.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub actuation: Option<ActuationSummary>,
    /// The flow through the scenario's gate (`[gate]`; docs/terms.md): robots that crossed,
    /// when, the steady flow, their speed through it and the lane bound; absent without a gate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gate: Option<GateFlow>,
    /// Wall-clock time of the simulation (s). The only field that differs between two runs with
    /// the same inputs.
    #[serde(deserialize_with = "null_is_infinite")]
    pub wall_clock_s: f64,
}

/// The `actuation` object of `summary.json`: the bounds the controller knew and the true scales
/// the robots drew (smallest and largest over the swarm).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActuationSummary {
    /// `D` (N) per component.
    pub disturbance: f64,
    /// The configured range of the mass scale.
    pub mass_scale: [f64; 2],
    /// The configured range of the damping scale.
    pub damping_scale: [f64; 2],
    /// Whether the robust margin was on.
    pub margin: bool,
    /// Smallest and largest true mass scale drawn over the robots.
    pub mass_scale_drawn: [f64; 2],
    /// Smallest and largest true damping scale drawn over the robots.
    pub damping_scale_drawn: [f64; 2],
}

impl ActuationSummary {
    /// The summary of `s`'s actuation error (`None` when off).
    pub fn of(s: &Scenario) -> Option<ActuationSummary> {
        let a = &s.faults.actuation;
        if !a.is_on() {
            return None;
        }
        let (mut m, mut e) = (
            [f64::INFINITY, f64::NEG_INFINITY],
            [f64::INFINITY, f64::NEG_INFINITY],
        );
        for i in 0..s.robots.len() {
            let (sm, se) = a.scales(s.seed, i);
            m = [m[0].min(sm), m[1].max(sm)];
            e = [e[0].min(se), e[1].max(se)];
        }
        Some(ActuationSummary {
            disturbance: a.disturbance,
            mass_scale: a.mass_scale,
            damping_scale: a.damping_scale,
            margin: a.margin,
            mass_scale_drawn: m,
            damping_scale_drawn: e,
        })
    }
}

/// The fault fields of `summary.json` (docs/faults.md): the success rule, what the phase
/// messages and failures did, and the fault a failed run is put down to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaultSummary {
    /// `all-robots`, or `running-robots` when robots can fail: whose centre must reach the
    /// target (a stopped or vanished robot is not counted).
    pub success_rule: String,
    /// Robots failed, messages lost, phase ages, unknown phases.
    #[serde(flatten)]
    pub report: FaultReport,
    /// The fault behind a run that did not reach the target, e.g. `leader failed at 30.0 s`;
    /// null otherwise.
    pub failure_cause: Option<String>,
}

impl FaultSummary {
    /// From a run's fault report; `failures`: whether robots could fail.
    pub fn new(report: FaultReport, failures: bool, mode: FailureMode) -> FaultSummary {
        FaultSummary {
            success_rule: if failures {
                "running-robots"
            } else {
                "all-robots"
            }
            .to_string(),
            report,
            failure_cause: phaseswarm_core::faults::report::failure_cause(mode, &report),
        }
    }
}

impl RunSummary {
    /// Assemble the summary of a finished run.
    pub fn new(
        s: &Scenario,
        jitter: f64,
        m: &RunMetrics,
        d: &Diagnosis,
        wall_clock_s: f64,
    ) -> RunSummary {
        let f = &d.facts;
        RunSummary {
            version: env!("CARGO_PKG_VERSION").to_string(),
            scenario: s.name.clone(),
            method: s.method.name().to_string(),
            seed: s.seed,
            jitter,
            integrator: s.integrator.name().to_string(),
            obstacle_cbf: s.obstacle_cbf.name().to_string(),
            numerics: s.numerics,
            robots: s.robots.len(),
            duration: s.duration,
            params: s.params,
            min_pair_distance: m.min_pair_distance.value,
            min_pair_distance_time: m.min_pair_distance.t,
            min_obstacle_clearance: m.min_obstacle_clearance.value,
            min_obstacle_clearance_time: m.min_obstacle_clearance.t,
            success_time: m.success_time,
            stall_time: m.stall_time,
            final_center_distance: m.final_center_distance,
            qp_relaxed_count: m.qp_relaxed_count,
            max_relaxation: m.max_relaxation,
            steps: m.steps,
            termination: m.termination.to_string(),
            ended: m.termination.ended().to_string(),
            simulated_s: m.steps as f64 * s.params.control_period,
            arrived_and_stayed: Some(f.arrived_and_stayed),
            hold: d.hold,
            hold_check_time: d.hold_check_time,
            failure_mode: Some(d.mode),
            final_components: f.final_components,
            end_stalled: f.stalled(),
            end_center_excursion: f.window.center_excursion,
            end_followers_ahead_share: f.window.followers_ahead_share(),
            end_followers_ahead_mean: f.window.followers_ahead_mean,
            end_leader_blocked_share: f.window.leader_blocked_share(),
            constriction_width: f.constriction_width,
            narrow_width: f.narrow_width,
            input_limited_count: s
                .faults
                .input_limit
                .is_on()
                .then_some(m.input_limited_count),
            limit_relaxed_count: s
                .faults
                .input_limit
                .is_on()
                .then_some(m.limit_relaxed_count),
            faults: None,
            actuation: ActuationSummary::of(s),
            gate: None,
            wall_clock_s,
        }
    }

    /// With the fault fields of a run whose fault report is `report` (`Simulation::fault_report`;
    /// `None`: every fault model off, no fields).
    pub fn with_faults(mut self, s: &Scenario, report: Option<FaultReport>) -> RunSummary {
        self.faults = report.map(|r| {
            let mode = self.failure_mode.unwrap_or(FailureMode::Reached);
            FaultSummary::new(r, s.faults.failures.is_active(), mode)
        });
        self
    }

    /// With the flow through the gate (`Simulation::gate_flow`; `None`: no gate, no field).
    pub fn with_gate(mut self, gate: Option<GateFlow>) -> RunSummary {
        self.gate = gate;
        self
    }

    /// Pretty JSON. Non-finite numbers (e.g. no obstacle: clearance = inf) become null.
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).expect("summary serializes");
        s.push('\n');
        s
    }
}

/// `null` (how JSON holds a non-finite number) as infinity.
fn null_is_infinite<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::INFINITY))
}
