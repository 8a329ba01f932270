//! Flow through a gate: a line segment across a bottleneck, such as a wall's gap, and the
//! robots that cross it.
//!
//! A scenario may name one gate (`[gate]` in a scenario file; the built-in narrow passage
//! puts it across the gap at the wall's far face). The run then records, for every robot, the
//! first time it moves through the segment from the side it started on to the other side
//! (a step from `p` to `q` crosses when `q` lies strictly on the other side of the segment's
//! line, `p` on the start side or on the line, and the point where `p → q` meets that line
//! lies on the segment). Crossing the line outside the segment, or back towards the start
//! side, does not count. It is a measurement only: no robot senses the gate or acts on it.
//!
//! From the crossing times, [`GateFlow`] reports the **steady flow**: the crossings ordered in
//! time, the first and last tenth left out (⌊c/10⌋ of the `c` crossings at each end), the flow
//! is the number of intervals between the remaining crossings over the time they span, in
//! robots per second. It compares that flow with a **geometric bound**: lanes of robots
//! spaced `r_s` apart in hexagonal packing fit `1 + ⌊(w − 2 r_so) / (√3/2 · r_s)⌋` across a gap
//! of width `w` (none when `w ≤ 2 r_so`), and a lane moving at speed `v` passes `v / r_s` robots
//! a second, so the bound is `lanes · v / r_s` with `v` the robots' mean speed through the gate
//! (the component of their velocity along the gate's normal, at their crossing step).

use crate::geometry::Vec2;
use crate::validation::ValidationError;
use serde::{Deserialize, Serialize};

/// Share of the crossings left out at each end of the steady part.
pub const UNSTEADY_SHARE: f64 = 0.1;

/// Fewest crossings in the steady part for [`GateFlow::flow`] to be defined.
pub const MIN_STEADY_CROSSINGS: usize = 3;

/// A line segment robots are counted crossing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Gate {
    /// One end.
    pub from: Vec2,
    /// The other end.
    pub to: Vec2,
}

impl Gate {
    /// The segment from `from` to `to`.
    pub fn new(from: Vec2, to: Vec2) -> Gate {
        Gate { from, to }
    }

    /// Its length: the gap width `w` of the lane bound (m).
    pub fn width(&self) -> f64 {
        self.from.distance(self.to)
    }

    /// Check that both ends are finite and distinct (key `gate.from` / `gate.to`).
    pub fn validate(&self) -> Result<(), ValidationError> {
        for (key, p) in [("gate.from", self.from), ("gate.to", self.to)] {
            if !p.is_finite() {
                return Err(ValidationError::new(
                    key,
                    format!("must be a finite point, got [{}, {}]", p.x, p.y),
                ));
            }
        }
        if self.width() == 0.0 {
            return Err(ValidationError::new(
                "gate.to",
                "must differ from gate.from: a gate is a segment of non-zero length",
            ));
        }
        Ok(())
    }

    /// Lanes of robots at spacing `r_s` in hexagonal packing that fit through the gate with
    /// clearance `r_so` from both ends: `1 + ⌊(w − 2 r_so) / (√3/2 · r_s)⌋`, or 0 when
    /// `w ≤ 2 r_so`.
    pub fn lanes(&self, r_s: f64, r_so: f64) -> usize {
        let free = self.width() - 2.0 * r_so;
        if free <= 0.0 {
            0
        } else {
            1 + (free / (0.75f64.sqrt() * r_s)).floor() as usize
        }
    }

    /// Which side of the gate's line `p` lies on: `1`, `-1`, or `0` on the line.
    fn side(&self, p: Vec2) -> i8 {
        let s = (self.to - self.from).cross(p - self.from);
        if s > 0.0 {
            1
        } else if s < 0.0 {
            -1
        } else {
            0
        }
    }

    /// Whether the step `p → q` crosses the segment from side `from_side` to the other: `q`
    /// strictly on the other side, `p` on side `from_side` or on the line (a step that ends on
    /// the line crosses with the next), and the crossing point on the segment.
    pub fn crossed(&self, p: Vec2, q: Vec2, from_side: i8) -> bool {
        from_side != 0
            && self.side(p) != -from_side
            && self.side(q) == -from_side
            && self.meets_segment(p, q)
    }

    /// Whether the step `p → q`, which reaches the other side of the gate's line (`q` strictly
    /// off it, `p` not on `q`'s side), meets the line within the segment.
    fn meets_segment(&self, p: Vec2, q: Vec2) -> bool {
        let d = self.to - self.from;
        let (sp, sq) = (d.cross(p - self.from), d.cross(q - self.from));
        let at = p + (q - p) * (sp / (sp - sq));
        let u = (at - self.from).dot(d) / d.norm_sq();
        (0.0..=1.0).contains(&u)
    }

    /// The unit normal of the gate.
    fn normal(&self) -> Vec2 {
        (self.to - self.from).perp() / self.width()
    }
}

/// What a run measured at its gate (`summary.json`'s `gate`, the `gate_*` columns of a sweep's
/// `runs.csv`); see the [module documentation](self).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GateFlow {
    /// The gate's length (m).
    pub width: f64,
    /// Lanes that fit through it ([`Gate::lanes`]).
    pub lanes: usize,
    /// Robots that crossed it.
    pub crossed: usize,
    /// The first crossing (s).
    pub first_time: Option<f64>,
    /// The last crossing (s).
    pub last_time: Option<f64>,
    /// Steady flow (robots/s): undefined with fewer than [`MIN_STEADY_CROSSINGS`] crossings in
    /// the steady part or when they all fall in one step.
    pub flow: Option<f64>,
    /// Mean speed through the gate of the robots that crossed (m/s): their velocity's
    /// component along the gate's normal at their crossing step.
    pub speed: Option<f64>,
    /// The lane bound `lanes · speed / r_s` (robots/s).
    pub bound: Option<f64>,
    /// Each robot's crossing time (s), in robot order; `None`: it did not cross.
    pub crossing_times: Vec<Option<f64>>,
}

impl GateFlow {
    /// `flow / bound` ([`efficiency`]).
    pub fn efficiency(&self) -> Option<f64> {
        efficiency(self.flow, self.bound)
    }
}

/// A flow over its lane bound, when both are defined and the bound is positive (above 1: robots
/// packed nearer than r_s).
pub fn efficiency(flow: Option<f64>, bound: Option<f64>) -> Option<f64> {
    match (flow, bound) {
        (Some(f), Some(b)) if b > 0.0 => Some(f / b),
        _ => None,
    }
}

/// Steady flow of crossing times `times` (any order): see the [module documentation](self).
pub fn steady_flow(times: &[f64]) -> Option<f64> {
    let mut t = times.to_vec();
    t.sort_by(f64::total_cmp);
    let cut = (t.len() as f64 * UNSTEADY_SHARE).floor() as usize;
    let steady = t.get(cut..t.len().saturating_sub(cut))?;
    if steady.len() < MIN_STEADY_CROSSINGS {
        return None;
    }
    let span = steady[steady.len() - 1] - steady[0];
    (span > 0.0).then(|| (steady.len() - 1) as f64 / span)
}

/// One robot's record at the gate.
#[derive(Debug, Clone, Copy)]
struct Track {
    /// Its position at the last observed step.
    last: Vec2,
    /// The side of the gate's line it was on then.
    side: i8,
    /// The side it started on (0 while it has stood on the line since the start).
    start: i8,
    /// Its crossing time and speed through the gate, once it crossed.
    crossing: Option<(f64, f64)>,
}

/// Records the robots' crossings step by step: one side test per robot and step until it has
/// crossed, the segment test only on a step that reaches the other side.
#[derive(Debug, Clone)]
pub(crate) struct GateCounter {
    gate: Gate,
    tracks: Vec<Track>,
}

impl GateCounter {
    /// A counter for robots starting at `positions`.
    pub fn new(gate: Gate, positions: &[Vec2]) -> GateCounter {
        let tracks = positions
            .iter()
            .map(|&p| {
                let side = gate.side(p);
                Track {
                    last: p,
                    side,
                    start: side,
                    crossing: None,
                }
            })
            .collect();
        GateCounter { gate, tracks }
    }

    /// Fold in the state at time `t`.
    pub fn observe(&mut self, t: f64, positions: &[Vec2], velocities: &[Vec2]) {
        let normal = self.gate.normal();
        let gate = self.gate;
        for ((tr, &q), &v) in self.tracks.iter_mut().zip(positions).zip(velocities) {
            if tr.crossing.is_some() {
                continue;
            }
            let side = gate.side(q);
            if tr.start == 0 {
                tr.start = side;
            } else if side == -tr.start && tr.side != side && gate.meets_segment(tr.last, q) {
                tr.crossing = Some((t, v.dot(normal).abs()));
            }
            tr.last = q;
            tr.side = side;
        }
    }

    /// What was measured, for safety distances `r_s` and `r_so`.
    pub fn flow(&self, r_s: f64, r_so: f64) -> GateFlow {
        let crossings = || self.tracks.iter().filter_map(|tr| tr.crossing);
        let times: Vec<f64> = crossings().map(|c| c.0).collect();
        let crossed = times.len();
        let speed = (crossed > 0).then(|| crossings().map(|c| c.1).sum::<f64>() / crossed as f64);
        let lanes = self.gate.lanes(r_s, r_so);
        GateFlow {
            width: self.gate.width(),
            lanes,
            crossed,
            first_time: times.iter().copied().reduce(f64::min),
            last_time: times.iter().copied().reduce(f64::max),
            flow: steady_flow(&times),
            speed,
            bound: speed.map(|v| lanes as f64 * v / r_s),
            crossing_times: self
                .tracks
                .iter()
                .map(|tr| tr.crossing.map(|c| c.0))
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64) -> Vec2 {
        Vec2::new(x, y)
    }

    /// The paper's gap: x = 8.5, y ∈ [6.75, 9.25].
    fn gap() -> Gate {
        Gate::new(v(8.5, 6.75), v(8.5, 9.25))
    }

    #[test]
    fn lanes_follow_hexagonal_packing() {
        // w = 2.5, r_so = 0.4, r_s = 0.8: free 1.7 m, lane pitch 0.6928 m → 1 + 2.
        assert_eq!(gap().lanes(0.8, 0.4), 3);
        let g = |w: f64| Gate::new(v(0.0, 0.0), v(0.0, w));
        assert_eq!(g(0.8).lanes(0.8, 0.4), 0);
        assert_eq!(g(0.81).lanes(0.8, 0.4), 1);
        // 2 r_so + k pitches exactly: k + 1 lanes (the pitch's own rounding aside).
        let pitch = 0.75f64.sqrt() * 0.8;
        assert_eq!(g(0.8 + 2.0 * pitch + 1e-9).lanes(0.8, 0.4), 3);
        assert_eq!(g(0.8 + 2.0 * pitch - 1e-9).lanes(0.8, 0.4), 2);
    }

    #[test]
    fn a_step_through_the_segment_crosses_and_one_beside_it_does_not() {
        let g = gap();
        let from = g.side(v(7.0, 8.0));
        assert_eq!(from, -g.side(v(9.0, 8.0)));
        assert!(g.crossed(v(8.49, 8.0), v(8.51, 8.0), from));
        assert!(g.crossed(v(8.4, 6.75), v(8.6, 6.75), from), "an end counts");
        assert!(
            !g.crossed(v(8.4, 6.7), v(8.6, 6.7), from),
            "beside the segment"
        );
        assert!(!g.crossed(v(8.51, 8.0), v(8.49, 8.0), from), "backwards");
        assert!(
            !g.crossed(v(8.4, 8.0), v(8.5, 8.0), from),
            "onto the line only"
        );
        assert!(g.crossed(v(8.5, 8.0), v(8.6, 8.0), from), "then off it");
        assert!(!g.crossed(v(8.4, 8.0), v(8.45, 8.0), from));
        assert!(!g.crossed(v(8.49, 8.0), v(8.51, 8.0), 0));
    }

    #[test]
    fn steady_flow_drops_a_tenth_at_each_end() {
        // 20 crossings: 2 dropped at each end, 16 left, 15 intervals of 2 s.
        let mut t: Vec<f64> = (0..20).map(|k| 10.0 + 2.0 * k as f64).collect();
        t[0] = 0.0; // an early outlier, left out
        t[19] = 500.0; // a late one, left out
        t.reverse();
        assert_eq!(steady_flow(&t), Some(0.5));
        assert_eq!(steady_flow(&[1.0, 2.0]), None);
        assert_eq!(steady_flow(&[1.0, 2.0, 4.0]), Some(2.0 / 3.0));
        assert_eq!(steady_flow(&[3.0, 3.0, 3.0]), None);
        assert_eq!(steady_flow(&[]), None);
    }

    #[test]
    fn the_counter_records_first_crossings_and_their_speed() {
        let g = gap();
        // Robot 0 walks through the gap at 0.1 m/s, robot 1 beside it (through the wall's
        // line outside the gap), robot 2 starts on the line and then crosses back and forth.
        let start = [v(8.0, 8.0), v(8.0, 5.0), v(8.5, 7.0)];
        let mut c = GateCounter::new(g, &start);
        let vel = [v(0.1, 0.0), v(0.1, 0.0), v(0.0, 0.0)];
        for k in 1..=100 {
            let t = k as f64 * 0.1;
            let x = 8.0 + 0.01 * k as f64;
            let third = match k {
                1..=10 => v(8.4, 7.0),
                11..=20 => v(8.6, 7.0),
                _ => v(8.4, 7.0),
            };
            c.observe(t, &[v(x, 8.0), v(x, 5.0), third], &vel);
        }
        let f = c.flow(0.8, 0.4);
        assert_eq!(f.crossed, 2);
        assert!((f.crossing_times[0].unwrap() - 5.1).abs() < 1e-9, "{f:?}");
        assert_eq!(f.crossing_times[1], None);
        assert!((f.crossing_times[2].unwrap() - 1.1).abs() < 1e-9, "{f:?}");
        assert_eq!(f.first_time, f.crossing_times[2]);
        assert_eq!(f.last_time, f.crossing_times[0]);
        assert!((f.speed.unwrap() - 0.05).abs() < 1e-12);
        assert!((f.bound.unwrap() - 3.0 * 0.05 / 0.8).abs() < 1e-12);
        assert_eq!(f.flow, None, "two crossings are no steady part");
        assert_eq!(f.efficiency(), None);
    }

    #[test]
    fn degenerate_gates_are_errors() {
        assert_eq!(
            Gate::new(v(1.0, 1.0), v(1.0, 1.0))
                .validate()
                .unwrap_err()
                .key,
            "gate.to"
        );
        assert_eq!(
            Gate::new(v(f64::NAN, 1.0), v(1.0, 2.0))
                .validate()
                .unwrap_err()
                .key,
            "gate.from"
        );
        assert!(gap().validate().is_ok());
    }
}
