//! One row of `runs.csv` per run: writing, reading back, and the CSV cell rules.
//!
//! Cells are plain unless they hold a comma or a quote, then they are quoted (RFC 4180, quotes
//! doubled); line breaks inside messages become spaces, so every record is one line. Numbers use
//! Rust's shortest round-trip form; an absent value (no success, an infinite distance, a run
//! that could not start) is an empty cell.

use crate::rundir::{FaultSummary, RunSummary};
use phaseswarm_core::faults::FaultReport;
use phaseswarm_core::gate::GateFlow;
use phaseswarm_core::metrics::Termination;
use std::borrow::Cow;

/// The columns before the configuration's own columns.
pub const LEAD: [&str; 4] = ["run", "config", "replicate", "seed"];

/// The columns after the configuration's own columns.
pub const TAIL: [&str; 27] = [
    "status",
    "error",
    "success",
    "stall",
    "success_time",
    "stall_time",
    "min_pair_distance",
    "min_pair_distance_time",
    "min_obstacle_clearance",
    "min_obstacle_clearance_time",
    "final_center_distance",
    "qp_relaxed_count",
    "max_relaxation",
    "steps",
    "termination",
    "ended",
    "simulated_s",
    "final_components",
    "max_components",
    "robots_in_target",
    "arrived_and_stayed",
    "failure_mode",
    "end_followers_ahead_share",
    "end_leader_blocked_share",
    "constriction_width",
    "scenario",
    "wall_clock_s",
];

/// The columns after [`TAIL`] in a sweep where some configuration has an input limit
/// (`[faults.input_limit]`); absent otherwise, so a sweep without faults writes the same file
/// as before they existed.
pub const FAULT_TAIL: [&str; 2] = ["input_limited_count", "limit_relaxed_count"];

/// The columns after [`TAIL`] (and [`FAULT_TAIL`]) in a sweep where some configuration has
/// phase messages or failures (`[faults.messages]`, `[faults.failures]`; docs/faults.md); absent
/// otherwise.
pub const MESSAGE_FAILURE_TAIL: [&str; 12] = [
    "success_rule",
    "robots_failed",
    "first_failure_time",
    "leader_failed_time",
    "robots_cut_off",
    "messages_due",
    "messages_lost",
    "message_loss_fraction",
    "phase_age_max",
    "phase_age_mean",
    "phase_unknown_fraction",
    "failure_cause",
];

/// The columns after the fault blocks in a sweep where some configuration has a gate
/// (`[gate]`, the built-in narrow passage; docs/terms.md): the flow through it; absent
/// otherwise. Its length keeps the cell counts of every set of blocks distinct.
pub const GATE_TAIL: [&str; 7] = [
    "gate_crossed",
    "gate_first_time",
    "gate_last_time",
    "gate_flow",
    "gate_speed",
    "gate_lanes",
    "gate_bound",
];

/// Which optional column blocks a sweep's `runs.csv` (and `summary.csv`) has.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FaultColumns {
    /// [`FAULT_TAIL`]: some configuration has an input limit.
    pub limit: bool,
    /// [`MESSAGE_FAILURE_TAIL`]: some configuration has phase messages or failures.
    pub messages_failures: bool,
    /// [`GATE_TAIL`]: some configuration has a gate.
    pub gate: bool,
}

/// The header of `runs.csv` for these configuration columns.
pub fn header(config_columns: &[String]) -> String {
    header_with_faults(config_columns, FaultColumns::default())
}

/// The header of `runs.csv` for these configuration columns, with the optional fault blocks of
/// `fault_columns`.
pub fn header_with_faults(config_columns: &[String], fault_columns: FaultColumns) -> String {
    let mut cols: Vec<&str> = LEAD.to_vec();
    cols.extend(config_columns.iter().map(String::as_str));
    cols.extend(TAIL);
    if fault_columns.limit {
        cols.extend(FAULT_TAIL);
    }
    if fault_columns.messages_failures {
        cols.extend(MESSAGE_FAILURE_TAIL);
    }
    if fault_columns.gate {
        cols.extend(GATE_TAIL);
    }
    cols.join(",")
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Ran to its duration, or to where its outcome was decided (`ended`).
    Ok,
    /// Stopped on a non-finite state (the metrics are those up to that point).
    NonFinite,
    /// Could not start: the configuration or its jitter is rejected (see `error`).
    Error,
}

impl Status {
    /// The name in `runs.csv`.
    pub fn name(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::NonFinite => "non-finite",
            Status::Error => "error",
        }
    }
    fn parse(s: &str) -> Option<Status> {
        [Status::Ok, Status::NonFinite, Status::Error]
            .into_iter()
            .find(|x| x.name() == s)
    }
}

/// What a run measured.
#[derive(Debug, Clone, PartialEq)]
pub struct Metrics {
    /// First time the centre is within the target radius (s).
    pub success_time: Option<f64>,
    /// Start of the first stall window (s).
    pub stall_time: Option<f64>,
    /// Smallest pair distance (m); infinite with one robot.
    pub min_pair_distance: f64,
    /// When (s).
    pub min_pair_distance_time: f64,
    /// Smallest obstacle clearance (m); infinite without obstacles.
    pub min_obstacle_clearance: f64,
    /// When (s).
    pub min_obstacle_clearance_time: f64,
    /// Final centre-to-target distance (m).
    pub final_center_distance: f64,
    /// Robot-steps with a relaxed QP.
    pub qp_relaxed_count: u64,
    /// Largest relaxation.
    pub max_relaxation: f64,
    /// Steps simulated.
    pub steps: u64,
    /// `completed`, the decided run's or the non-finite state's description.
    pub termination: String,
    /// `duration`, `decided` or `non-finite` (`summary.json`'s `ended`).
    pub ended: String,
    /// The simulated span (s), which every measure of the run covers.
    pub simulated_s: f64,
    /// Groups of the swarm at the end (connected components of the graph of robots within r_v).
    pub final_components: u64,
    /// Most groups at any recorded step.
    pub max_components: u64,
    /// Robots within the target radius of the target at the end.
    pub robots_in_target: u64,
    /// Arrived and stayed (docs/failure-modes.md).
    pub arrived_and_stayed: bool,
    /// The failure mode's name (docs/failure-modes.md).
    pub failure_mode: String,
    /// Share of the last 10 s with a follower within r_v ahead of the leader.
    pub end_followers_ahead_share: f64,
    /// Share of the last 10 s with the leader blocked by its QP.
    pub end_leader_blocked_share: f64,
    /// Smallest free width within r_v of the swarm at the end (m); infinite when none is short.
    pub constriction_width: f64,
    /// Scenario name.
    pub scenario: String,
    /// Robot-steps at the input limit (a run with `[faults.input_limit]`).
    pub input_limited_count: Option<u64>,
    /// Robot-steps whose QP was relaxed because of the input limit.
    pub limit_relaxed_count: Option<u64>,
    /// What phase messages and failures did (`None`: neither active in this run).
    pub faults: Option<FaultSummary>,
    /// The flow through the gate (`None`: the run's scenario has none).
    pub gate: Option<GateCells>,
}

/// The [`GATE_TAIL`] cells of a run: the part of a [`GateFlow`] `runs.csv` holds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GateCells {
    /// Robots that crossed the gate.
    pub crossed: u64,
    /// The first crossing (s).
    pub first_time: Option<f64>,
    /// The last crossing (s).
    pub last_time: Option<f64>,
    /// Steady flow (robots/s).
    pub flow: Option<f64>,
    /// Mean speed through the gate (m/s).
    pub speed: Option<f64>,
    /// Lanes that fit through it.
    pub lanes: u64,
    /// The lane bound (robots/s).
    pub bound: Option<f64>,
}

impl GateCells {
    /// The cells of a run's gate flow.
    pub fn of(g: &GateFlow) -> GateCells {
        GateCells {
            crossed: g.crossed as u64,
            first_time: g.first_time,
            last_time: g.last_time,
            flow: g.flow,
            speed: g.speed,
            lanes: g.lanes as u64,
            bound: g.bound,
        }
    }

    /// `flow / bound` ([`phaseswarm_core::gate::efficiency`]).
    pub fn efficiency(&self) -> Option<f64> {
        phaseswarm_core::gate::efficiency(self.flow, self.bound)
    }
}

/// One row of `runs.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct RunRecord {
    /// Run index in the sweep.
    pub run: u64,
    /// Configuration index.
    pub config: usize,
    /// Replicate within the configuration.
    pub replicate: u64,
    /// Seed of the run.
    pub seed: u64,
    /// The configuration's cells (method, jitter, robots, the other axes).
    pub labels: Vec<String>,
    /// How it ended.
    pub status: Status,
    /// Why it could not start (or the non-finite state), else empty.
    pub error: String,
    /// Measured values (absent when the run could not start).
    pub metrics: Option<Metrics>,
    /// Wall-clock time of the simulation (s): the only cell that differs between two sweeps.
    pub wall_clock_s: f64,
}

/// Shape measures a sweep adds to a run's summary (from the recorded frames).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Shape {
    /// Groups at the end.
    pub final_components: u64,
    /// Most groups at any recorded step.
    pub max_components: u64,
    /// Robots in the target at the end.
    pub robots_in_target: u64,
}

impl Metrics {
    /// From the summary a run directory would hold, and the sweep's shape measures.
    pub fn new(s: &RunSummary, shape: Shape) -> Metrics {
        Metrics {
            success_time: s.success_time,
            stall_time: s.stall_time,
            min_pair_distance: s.min_pair_distance,
            min_pair_distance_time: s.min_pair_distance_time,
            min_obstacle_clearance: s.min_obstacle_clearance,
            min_obstacle_clearance_time: s.min_obstacle_clearance_time,
            final_center_distance: s.final_center_distance,
            qp_relaxed_count: s.qp_relaxed_count,
            max_relaxation: s.max_relaxation,
            steps: s.steps as u64,
            termination: s.termination.clone(),
            ended: s.ended.clone(),
            simulated_s: s.simulated_s,
            final_components: shape.final_components,
            max_components: shape.max_components,
            robots_in_target: shape.robots_in_target,
            arrived_and_stayed: s.arrived_and_stayed == Some(true),
            failure_mode: s
                .failure_mode
                .map_or_else(String::new, |m| m.name().to_string()),
            end_followers_ahead_share: s.end_followers_ahead_share,
            end_leader_blocked_share: s.end_leader_blocked_share,
            constriction_width: s.constriction_width,
            scenario: s.scenario.clone(),
            input_limited_count: s.input_limited_count,
            limit_relaxed_count: s.limit_relaxed_count,
            faults: s.faults.clone(),
            gate: s.gate.as_ref().map(GateCells::of),
        }
    }
}

/// The status of a finished run from its termination.
pub fn status_of(t: &Termination) -> Status {
    match t {
        Termination::Completed | Termination::Decided { .. } => Status::Ok,
        Termination::NonFinite { .. } => Status::NonFinite,
    }
}

/// A float cell: shortest round-trip form (exponent form beyond 1e-4 … 1e16, see
/// [`crate::numfmt`]), empty when not finite.
pub fn num(v: f64) -> String {
    let mut out = Vec::with_capacity(24);
    crate::numfmt::push_cell(&mut out, v);
    String::from_utf8(out).expect("numbers are ASCII")
}

fn opt(v: Option<f64>) -> String {
    v.map(num).unwrap_or_default()
}

/// A cell as written: line breaks become spaces; quoted when it holds a comma or a quote.
pub fn cell(s: &str) -> Cow<'_, str> {
    let s: Cow<'_, str> = if s.contains(['\n', '\r']) {
        Cow::Owned(s.replace("\r\n", " ").replace(['\n', '\r'], " "))
    } else {
        Cow::Borrowed(s)
    };
    if s.contains([',', '"']) {
        Cow::Owned(format!("\"{}\"", s.replace('"', "\"\"")))
    } else {
        s
    }
}

/// Split one CSV line into cells (quoted cells unquoted).
pub fn split(line: &str) -> Result<Vec<String>, String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut chars = line.chars().peekable();
    let mut at_start = true;
    loop {
        if at_start && chars.peek() == Some(&'"') {
            chars.next();
            loop {
                match chars.next() {
                    Some('"') if chars.peek() == Some(&'"') => {
                        chars.next();
                        cur.push('"');
                    }
                    Some('"') => break,
                    Some(c) => cur.push(c),
                    None => return Err("a quoted cell is not closed".into()),
                }
            }
            match chars.next() {
                None => {
                    out.push(std::mem::take(&mut cur));
                    return Ok(out);
                }
                Some(',') => {
                    out.push(std::mem::take(&mut cur));
                    at_start = true;
                    continue;
                }
                Some(c) => return Err(format!("unexpected `{c}` after a quoted cell")),
            }
        }
        at_start = false;
        match chars.next() {
            None => {
                out.push(std::mem::take(&mut cur));
                return Ok(out);
            }
            Some(',') => {
                out.push(std::mem::take(&mut cur));
                at_start = true;
            }
            Some('"') => return Err("a quote inside an unquoted cell".into()),
            Some(c) => cur.push(c),
        }
    }
}

impl RunRecord {
    /// The line of `runs.csv`, with its newline (no fault cells).
    pub fn to_line(&self) -> String {
        self.to_line_with_faults(FaultColumns::default())
    }

    /// The line of `runs.csv`, with its newline, and the fault blocks of `fault_columns` (empty
    /// cells for a run without that fault or that could not start).
    pub fn to_line_with_faults(&self, fault_columns: FaultColumns) -> String {
        let mut cells: Vec<String> = vec![
            self.run.to_string(),
            self.config.to_string(),
            self.replicate.to_string(),
            self.seed.to_string(),
        ];
        cells.extend(self.labels.iter().map(|l| cell(l).into_owned()));
        cells.push(self.status.name().to_string());
        cells.push(cell(&self.error).into_owned());
        match &self.metrics {
            None => cells.extend(std::iter::repeat_n(String::new(), TAIL.len() - 3)),
            Some(m) => {
                let flag = |b: bool| if b { "1" } else { "0" }.to_string();
                cells.extend([
                    flag(m.success_time.is_some()),
                    flag(m.stall_time.is_some()),
                    opt(m.success_time),
                    opt(m.stall_time),
                    num(m.min_pair_distance),
                    num(m.min_pair_distance_time),
                    num(m.min_obstacle_clearance),
                    num(m.min_obstacle_clearance_time),
                    num(m.final_center_distance),
                    m.qp_relaxed_count.to_string(),
                    num(m.max_relaxation),
                    m.steps.to_string(),
                    cell(&m.termination).into_owned(),
                    cell(&m.ended).into_owned(),
                    num(m.simulated_s),
                    m.final_components.to_string(),
                    m.max_components.to_string(),
                    m.robots_in_target.to_string(),
                    flag(m.arrived_and_stayed),
                    cell(&m.failure_mode).into_owned(),
                    num(m.end_followers_ahead_share),
                    num(m.end_leader_blocked_share),
                    num(m.constriction_width),
                    cell(&m.scenario).into_owned(),
                ]);
            }
        }
        cells.push(num(self.wall_clock_s));
        if fault_columns.limit {
            let m = self.metrics.as_ref();
            let count = |c: Option<u64>| c.map(|n| n.to_string()).unwrap_or_default();
            cells.push(count(m.and_then(|m| m.input_limited_count)));
            cells.push(count(m.and_then(|m| m.limit_relaxed_count)));
        }
        if fault_columns.messages_failures {
            match self.metrics.as_ref().and_then(|m| m.faults.as_ref()) {
                None => cells.extend(std::iter::repeat_n(
                    String::new(),
                    MESSAGE_FAILURE_TAIL.len(),
                )),
                Some(f) => cells.extend(fault_cells(f)),
            }
        }
        if fault_columns.gate {
            match self.metrics.as_ref().and_then(|m| m.gate.as_ref()) {
                None => cells.extend(std::iter::repeat_n(String::new(), GATE_TAIL.len())),
                Some(g) => cells.extend([
                    g.crossed.to_string(),
                    opt(g.first_time),
                    opt(g.last_time),
                    opt(g.flow),
                    opt(g.speed),
                    g.lanes.to_string(),
                    opt(g.bound),
                ]),
            }
        }
        let mut line = cells.join(",");
        line.push('\n');
        line
    }

    /// Read a line written by [`RunRecord::to_line`] or [`RunRecord::to_line_with_faults`]
    /// (without its newline), for a sweep with `config_columns` configuration columns.
    pub fn parse(line: &str, config_columns: usize) -> Result<RunRecord, String> {
        let cells = split(line)?;
        let want = LEAD.len() + config_columns + TAIL.len();
        // The optional blocks differ in length, and so does every sum of them: the cell count
        // tells which are present.
        let blocks = |e: usize| {
            OPTIONAL_BLOCKS
                .into_iter()
                .find(|&(f, m, g)| block_cells(f, m, g) == e)
        };
        let Some((with_faults, with_messages, with_gate)) =
            cells.len().checked_sub(want).and_then(blocks)
        else {
            return Err(format!("{} cells, the header has {want}", cells.len()));
        };
        let b = MESSAGE_FAILURE_TAIL.len();
        let gate_at = cells.len() - if with_gate { GATE_TAIL.len() } else { 0 };
        let fault_count = |k: usize| -> Result<Option<u64>, String> {
            match cells.get(want + k).filter(|_| with_faults) {
                Some(c) if !c.is_empty() => c
                    .parse::<u64>()
                    .map(Some)
                    .map_err(|_| format!("cell {} is not an integer: {c:?}", want + k + 1)),
                _ => Ok(None),
            }
        };
        let int = |i: usize| -> Result<u64, String> {
            cells[i]
                .parse::<u64>()
                .map_err(|_| format!("cell {} is not an integer: {:?}", i + 1, cells[i]))
        };
        let float = |i: usize| -> Result<f64, String> {
            if cells[i].is_empty() {
                Ok(f64::INFINITY)
            } else {
                cells[i]
                    .parse::<f64>()
                    .map_err(|_| format!("cell {} is not a number: {:?}", i + 1, cells[i]))
            }
        };
        let optf = |i: usize| -> Result<Option<f64>, String> {
            if cells[i].is_empty() {
                Ok(None)
            } else {
                float(i).map(Some)
            }
        };
        let t = LEAD.len() + config_columns;
        let status =
            Status::parse(&cells[t]).ok_or_else(|| format!("unknown status {:?}", cells[t]))?;
        let metrics = if status == Status::Error {
            None
        } else {
            Some(Metrics {
                success_time: optf(t + 4)?,
                stall_time: optf(t + 5)?,
                min_pair_distance: float(t + 6)?,
                min_pair_distance_time: float(t + 7)?,
                min_obstacle_clearance: float(t + 8)?,
                min_obstacle_clearance_time: float(t + 9)?,
                final_center_distance: float(t + 10)?,
                qp_relaxed_count: int(t + 11)?,
                max_relaxation: float(t + 12)?,
                steps: int(t + 13)?,
                termination: cells[t + 14].clone(),
                ended: cells[t + 15].clone(),
                simulated_s: float(t + 16)?,
                final_components: int(t + 17)?,
                max_components: int(t + 18)?,
                robots_in_target: int(t + 19)?,
                arrived_and_stayed: match cells[t + 20].as_str() {
                    "1" => true,
                    "0" => false,
                    c => return Err(format!("cell {} is not 0 or 1: {c:?}", t + 21)),
                },
                failure_mode: cells[t + 21].clone(),
                end_followers_ahead_share: float(t + 22)?,
                end_leader_blocked_share: float(t + 23)?,
                constriction_width: float(t + 24)?,
                scenario: cells[t + 25].clone(),
                input_limited_count: fault_count(0)?,
                limit_relaxed_count: fault_count(1)?,
                faults: if with_messages {
                    parse_faults(&cells[gate_at - b..gate_at])?
                } else {
                    None
                },
                gate: if with_gate {
                    parse_gate(&cells[gate_at..])?
                } else {
                    None
                },
            })
        };
        Ok(RunRecord {
            run: int(0)?,
            config: int(1)? as usize,
            replicate: int(2)?,
            seed: int(3)?,
            labels: cells[LEAD.len()..t].to_vec(),
            status,
            error: cells[t + 1].clone(),
            metrics,
            wall_clock_s: float(t + TAIL.len() - 1)?,
        })
    }
}

/// Every combination of the optional blocks (limit, messages and failures, gate).
const OPTIONAL_BLOCKS: [(bool, bool, bool); 8] = [
    (false, false, false),
    (true, false, false),
    (false, true, false),
    (true, true, false),
    (false, false, true),
    (true, false, true),
    (false, true, true),
    (true, true, true),
];

/// Cells the optional blocks add.
const fn block_cells(limit: bool, messages: bool, gate: bool) -> usize {
    (limit as usize) * FAULT_TAIL.len()
        + (messages as usize) * MESSAGE_FAILURE_TAIL.len()
        + (gate as usize) * GATE_TAIL.len()
}

/// The cells of one optional block as read back, named by its column list for the errors.
struct Block<'a> {
    cells: &'a [String],
    names: &'a [&'a str],
}

impl Block<'_> {
    /// Whether every cell is empty (the run had nothing of this block).
    fn is_empty(&self) -> bool {
        self.cells.iter().all(String::is_empty)
    }
    fn int(&self, i: usize) -> Result<u64, String> {
        let c = &self.cells[i];
        c.parse::<u64>()
            .map_err(|_| format!("{} is not an integer: {c:?}", self.names[i]))
    }
    fn opt_float(&self, i: usize) -> Result<Option<f64>, String> {
        let c = &self.cells[i];
        if c.is_empty() {
            return Ok(None);
        }
        c.parse::<f64>()
            .map(Some)
            .map_err(|_| format!("{} is not a number: {c:?}", self.names[i]))
    }
}

/// Read the [`GATE_TAIL`] cells back (all empty: the run had no gate).
fn parse_gate(c: &[String]) -> Result<Option<GateCells>, String> {
    let b = Block {
        cells: c,
        names: &GATE_TAIL,
    };
    if b.is_empty() {
        return Ok(None);
    }
    Ok(Some(GateCells {
        crossed: b.int(0)?,
        first_time: b.opt_float(1)?,
        last_time: b.opt_float(2)?,
        flow: b.opt_float(3)?,
        speed: b.opt_float(4)?,
        lanes: b.int(5)?,
        bound: b.opt_float(6)?,
    }))
}

/// The [`MESSAGE_FAILURE_TAIL`] cells of a run.
fn fault_cells(f: &FaultSummary) -> Vec<String> {
    let r = &f.report;
    vec![
        cell(&f.success_rule).into_owned(),
        r.robots_failed.to_string(),
        opt(r.first_failure_time),
        opt(r.leader_failed_time),
        r.robots_cut_off.map_or(String::new(), |k| k.to_string()),
        r.messages_due.to_string(),
        r.messages_lost.to_string(),
        opt(r.message_loss_fraction),
        r.phase_age_max.to_string(),
        opt(r.phase_age_mean),
        opt(r.phase_unknown_fraction),
        cell(f.failure_cause.as_deref().unwrap_or("")).into_owned(),
    ]
}

/// Read the [`MESSAGE_FAILURE_TAIL`] cells back (all empty: the run had no active fault model).
fn parse_faults(c: &[String]) -> Result<Option<FaultSummary>, String> {
    let b = Block {
        cells: c,
        names: &MESSAGE_FAILURE_TAIL,
    };
    if b.is_empty() {
        return Ok(None);
    }
    Ok(Some(FaultSummary {
        success_rule: c[0].clone(),
        report: FaultReport {
            robots_failed: b.int(1)? as usize,
            first_failure_time: b.opt_float(2)?,
            leader_failed_time: b.opt_float(3)?,
            robots_cut_off: match c[4].as_str() {
                "" => None,
                _ => Some(b.int(4)? as usize),
            },
            messages_due: b.int(5)?,
            messages_lost: b.int(6)?,
            message_loss_fraction: b.opt_float(7)?,
            phase_age_max: b.int(8)?,
            phase_age_mean: b.opt_float(9)?,
            phase_unknown_fraction: b.opt_float(10)?,
            // Not in the CSV columns (summary.json only).
            ..FaultReport::default()
        },
        failure_cause: (!c[11].is_empty()).then(|| c[11].clone()),
    }))
}

#[cfg(test)]
mod tests;
