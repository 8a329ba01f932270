//! What a run records: per-output-step samples of every robot ([`Frame`]) and of the swarm
//! ([`SeriesRow`]). Plain data, so figures and writers can be built from a recording alone.

pub use crate::config::Role;
use crate::geometry::Vec2;
use crate::qp::QpStatus;
use serde::{Deserialize, Serialize};

/// The QP outcome of one robot at one step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum QpTag {
    /// No QP was solved (method `forces`).
    None,
    /// Solved exactly.
    Solved,
    /// Infeasible; solved with the smallest uniform relaxation.
    Relaxed,
    /// The robot has failed (`faults.failures`): no decision, `u = 0`.
    Failed,
}

// The names written to `trajectories.csv`.
crate::config::named_choices!(QpTag {
    None => "none",
    Solved => "solved",
    Relaxed => "relaxed",
    Failed => "failed",
});

impl From<QpStatus> for QpTag {
    fn from(s: QpStatus) -> Self {
        match s {
            QpStatus::Solved => QpTag::Solved,
            QpStatus::Relaxed => QpTag::Relaxed,
        }
    }
}

/// One robot at one output step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RobotSample {
    /// Position x_i (m).
    pub position: Vec2,
    /// Velocity ẋ_i (m/s).
    pub velocity: Vec2,
    /// Phase φ_i (rad, not wrapped).
    pub phase: f64,
    /// Input u_i decided at this time and held over the next period (N).
    pub input: Vec2,
    /// QP outcome of that decision.
    pub qp: QpTag,
}

/// Every robot at one output step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Frame {
    /// Control step index k (t = k Tc).
    pub step: usize,
    /// Time (s).
    pub t: f64,
    /// Index of the leader in `robots`.
    pub leader: usize,
    /// All robots, by index.
    pub robots: Vec<RobotSample>,
}

/// Swarm-level measures at one step (one row of `series.csv`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SeriesRow {
    /// Time (s).
    pub t: f64,
    /// Smallest centre-to-centre distance over all pairs (m); `inf` with one robot.
    pub min_pair_distance: f64,
    /// Smallest centre-to-surface distance from any robot to any obstacle (m); `inf` without
    /// obstacles.
    pub min_obstacle_clearance: f64,
    /// Distance from the swarm centre (mean position) to the target (m).
    pub center_distance: f64,
    /// Mean speed of the robots (m/s).
    pub mean_speed: f64,
    /// Followers within r_v of the leader and ahead of it (positive projection on its
    /// direction of movement): the encirclement indicator of Fig. 4.
    pub followers_ahead: usize,
}
