//! Why a run failed: the arrive-and-stay criterion and the failure-mode classifier.
//!
//! Two parts, kept apart so that the classifier can be tested on constructed cases:
//!
//! * `DiagnosisRecorder` is fed by [`crate::sim::Simulation::run`] while the run goes (the
//!   swarm measures of every step, the leader's decision, the connected components at the two
//!   steps that need them) and turns what it saw into [`RunFacts`] at the end;
//! * `classify` is a pure function from [`RunFacts`] to a [`FailureMode`].
//!
//! # Arrive and stay
//!
//! Let `t_s` be the first time the swarm centre is within the target radius (`success_time`,
//! unchanged). The run **arrived and stayed** when `t_s + hold ≤ duration` (the `hold`
//! parameter, 30 s by default) and at the step `round((t_s + hold)/Tc)` the centre is still within
//! the target radius **and** the swarm is one connected component (robots linked when their
//! centres are within r_v of each other). A swarm that streams through the target, or reaches it
//! and scatters, does not count; neither does one that arrives less than `hold` s before the end.
//!
//! The verdict is made once, at that step, and nothing after it changes it: a run with
//! `stop_when_decided` ([`crate::Scenario::stop_when_decided`]) that passes the check ends there
//! ([`crate::metrics::Termination::Decided`]), with the verdict and the mode (`reached`) the whole
//! duration gives; its end-window facts are those of its last step. A run that fails the check,
//! or never reaches the target, runs to `duration` as before.
//!
//! # Failure modes
//!
//! The facts are taken over the **end window**: the last [`END_WINDOW`] s of the run (all of it
//! if shorter). The first rule that applies gives the mode:
//!
//! 1. `reached` — the run arrived and stayed.
//! 2. `leader-encircled` — *stalled* (below) and, in at least [`MAJORITY`] of the end window's
//!    steps, at least one follower is within r_v of the leader and ahead of it (positive
//!    projection on its direction of movement, the `followers_ahead` of `series.csv`), and in at
//!    least [`MAJORITY`] of them the leader is *blocked*: its QP is active
//!    (‖u_l − û_l‖ > [`ACTIVE_TOL`]·(1 + ‖û_l‖)) while it still wants to move
//!    (‖û_l‖ ≥ [`DRIVE_FRACTION`]·η·v_cruise, i.e. it is not slowing down at its last waypoint).
//! 3. `jammed-at-gap` — *stalled* and a *narrow constriction* (below) lies within r_v of some
//!    robot at the end.
//! 4. `split` — the swarm ends in more than one connected component.
//! 5. `stalled-other` — *stalled*, none of the above.
//! 6. `timeout-moving` — none of the above: the swarm was still moving at the end (or it arrived
//!    less than `hold` s before the end, or left the target and is moving again).
//!
//! **Stalled**: the centre is outside the target radius at the end and stays within
//! [`STILL_RADIUS`] of its final position over the whole end window (a net drift of at most
//! 0.01 m/s; robots may still jitter, as under `cbf-perturb`). A run stopped by a non-finite
//! state is classified on what was recorded up to that point.
//!
//! **Narrow constriction**: the *free width* at a free point q (outside every obstacle) is the
//! length of the shortest chord through q between obstacle surfaces: min over directions u of
//! s₊(u) + s₋(u), the distances from q to the first surface along ±u ([`CHORD_DIRECTIONS`]
//! directions). A corridor of width w has free width w everywhere inside it; open space, or a
//! single wall, has a long one. The constriction width of a run is the smallest free width over
//! the points of a [`SAMPLE_SPACING`] grid within r_v of some robot at the end; it is narrow
//! when at most `w_n = 2 r_so + ` [`NARROW_SPACINGS`]` · r_c` (3.8 m with Table 1: the free
//! width for robot centres holds at most about three robots abreast at the standard distance).
//! It is computed from the obstacles alone, so it means the same in any scene; a concave
//! corner narrower than `w_n` counts as one (a dead end the swarm can jam in).

mod geometry;
pub use geometry::{
    CUT_OFF_BEYOND, CUT_OFF_MAX_CELLS, CUT_OFF_SPACING, components, constriction_width, cut_off,
    free_width, room_beside,
};

use crate::geometry::Vec2;
use crate::obstacles::Obstacle;
use crate::params::ModelParams;
use crate::record::SeriesRow;
use serde::{Deserialize, Serialize};

/// Length of the end window the stall, encirclement and blocking facts are taken over (s).
pub const END_WINDOW: f64 = 10.0;
/// A stalled centre stays within this distance of its final position over the end window (m).
pub const STILL_RADIUS: f64 = 0.1;
/// Share of the end window's steps a condition must hold in.
pub const MAJORITY: f64 = 0.5;
/// The leader's QP counts as active when it moves the input by more than this, relative to
/// `1 + ‖û‖`.
pub const ACTIVE_TOL: f64 = 1e-6;
/// The leader still wants to move when its nominal input is at least this share of η·v_cruise.
pub const DRIVE_FRACTION: f64 = 0.5;
/// Narrow: free width at most `2 r_so + NARROW_SPACINGS · r_c`.
pub const NARROW_SPACINGS: f64 = 3.0;
/// Spacing of the grid of points the constriction width is sampled on (m).
pub const SAMPLE_SPACING: f64 = 0.2;
/// Directions of the chords (spread over half a turn).
pub const CHORD_DIRECTIONS: usize = 12;
/// Above this many robots the constriction is sampled around the leader and the centre only.
pub const SAMPLE_ALL_ROBOTS_UP_TO: usize = 10_000;

/// How a run ended, by the rules of the module docs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FailureMode {
    /// Arrived and stayed: not a failure.
    Reached,
    /// Stalled with followers ahead of a blocked leader.
    LeaderEncircled,
    /// Stalled next to a narrow constriction.
    JammedAtGap,
    /// Ended in more than one connected component.
    Split,
    /// Stalled, none of the above.
    StalledOther,
    /// Still moving at the end.
    TimeoutMoving,
}

// The names in `summary.json` and `runs.csv`; `ALL` is in the order of precedence.
crate::config::named_choices!(FailureMode {
    Reached => "reached",
    LeaderEncircled => "leader-encircled",
    JammedAtGap => "jammed-at-gap",
    Split => "split",
    StalledOther => "stalled-other",
    TimeoutMoving => "timeout-moving",
});

impl std::fmt::Display for FailureMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// What the end window showed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WindowFacts {
    /// Steps in the window.
    pub steps: usize,
    /// Largest distance of the centre from its final position over the window (m).
    pub center_excursion: f64,
    /// Steps with at least one follower within r_v ahead of the leader.
    pub(crate) followers_ahead_steps: usize,
    /// Mean number of followers within r_v ahead of the leader.
    pub followers_ahead_mean: f64,
    /// Steps in which the leader was blocked (QP active while it wants to move).
    pub(crate) leader_blocked_steps: usize,
}

impl WindowFacts {
    /// Share of the window's steps with a follower ahead of the leader (0 when empty).
    pub fn followers_ahead_share(&self) -> f64 {
        share(self.followers_ahead_steps, self.steps)
    }
    /// Share of the window's steps with the leader blocked (0 when empty).
    pub fn leader_blocked_share(&self) -> f64 {
        share(self.leader_blocked_steps, self.steps)
    }
}

fn share(k: usize, n: usize) -> f64 {
    if n == 0 { 0.0 } else { k as f64 / n as f64 }
}

/// Everything the classifier reads about a run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RunFacts {
    /// Whether the run arrived and stayed (module docs).
    pub arrived_and_stayed: bool,
    /// Whether the centre is outside the target radius at the end.
    pub(crate) outside_target_at_end: bool,
    /// Connected components at the end (robots linked within r_v).
    pub final_components: usize,
    /// The end window.
    pub window: WindowFacts,
    /// Smallest free width within r_v of the swarm at the end (m); `inf` if none is below
    /// the sampling cap.
    pub constriction_width: f64,
    /// The narrow threshold `w_n` (m).
    pub narrow_width: f64,
}

impl RunFacts {
    /// Stalled: outside the target at the end, centre still over a non-empty end window.
    pub fn stalled(&self) -> bool {
        self.outside_target_at_end
            && self.window.steps > 0
            && self.window.center_excursion <= STILL_RADIUS
    }
    /// Followers ahead of a blocked leader for most of the end window.
    pub(crate) fn leader_encircled(&self) -> bool {
        self.window.steps > 0
            && self.window.followers_ahead_share() >= MAJORITY
            && self.window.leader_blocked_share() >= MAJORITY
    }
    /// A narrow constriction within r_v of the swarm at the end.
    pub fn near_constriction(&self) -> bool {
        self.constriction_width <= self.narrow_width
    }
}

/// The failure mode of a run (the rules of the module docs, in order).
pub(crate) fn classify(f: &RunFacts) -> FailureMode {
    if f.arrived_and_stayed {
        FailureMode::Reached
    } else if f.stalled() && f.leader_encircled() {
        FailureMode::LeaderEncircled
    } else if f.stalled() && f.near_constriction() {
        FailureMode::JammedAtGap
    } else if f.final_components > 1 {
        FailureMode::Split
    } else if f.stalled() {
        FailureMode::StalledOther
    } else {
        FailureMode::TimeoutMoving
    }
}

/// The narrow threshold `w_n = 2 r_so + NARROW_SPACINGS · r_c` (m).
pub fn narrow_width(p: &ModelParams) -> f64 {
    2.0 * p.obstacle_safety_distance + NARROW_SPACINGS * p.standard_distance
}

/// The diagnosis of a run: the arrive-and-stay verdict, the failure mode and the facts behind it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Diagnosis {
    /// The facts classified.
    pub facts: RunFacts,
    /// The failure mode (`classify`).
    pub mode: FailureMode,
    /// The hold time used (s).
    pub hold: f64,
    /// When the arrive-and-stay check was made (`success_time + hold`), if it was.
    pub hold_check_time: Option<f64>,
}

/// One step of the end window.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct WindowStep {
    center: Vec2,
    followers_ahead: usize,
    leader_blocked: bool,
}

/// Accumulates the facts of [`RunFacts`] while a run goes (see the module docs).
#[derive(Debug, Clone)]
pub(crate) struct DiagnosisRecorder {
    tc: f64,
    target_radius: f64,
    leader_drive: f64,
    hold: f64,
    hold_steps: usize,
    /// Ring buffer of the last `window.len()` steps.
    window: Vec<WindowStep>,
    filled: usize,
    next: usize,
    success_step: Option<usize>,
    hold_check: Option<(usize, bool)>,
    last_center_distance: f64,
}

impl DiagnosisRecorder {
    /// A recorder for a run with these parameters, target radius and leader cruise speed.
    pub fn new(p: &ModelParams, target_radius: f64, cruise_speed: f64) -> Self {
        let tc = p.control_period;
        let len = ((END_WINDOW / tc).round() as usize).max(1);
        DiagnosisRecorder {
            tc,
            target_radius,
            leader_drive: p.damping * cruise_speed,
            hold: p.hold,
            hold_steps: (p.hold / tc).round() as usize,
            window: vec![WindowStep::default(); len],
            filled: 0,
            next: 0,
            success_step: None,
            hold_check: None,
            last_center_distance: f64::NAN,
        }
    }

    /// Fold in step `step`: its swarm measures, the swarm centre and the leader's nominal and
    /// applied inputs.
    pub fn observe(
        &mut self,
        step: usize,
        row: &SeriesRow,
        center: Vec2,
        nominal: Vec2,
        input: Vec2,
    ) {
        let inside = row.center_distance <= self.target_radius;
        if inside && self.success_step.is_none() {
            self.success_step = Some(step);
        }
        let drive = nominal.norm();
        let active = (input - nominal).norm() > ACTIVE_TOL * (1.0 + drive);
        self.window[self.next] = WindowStep {
            center,
            followers_ahead: row.followers_ahead,
            leader_blocked: active && drive >= DRIVE_FRACTION * self.leader_drive,
        };
        self.next = (self.next + 1) % self.window.len();
        self.filled = (self.filled + 1).min(self.window.len());
        self.last_center_distance = row.center_distance;
    }

    /// The step at which the arrive-and-stay check needs the components, once known.
    pub(crate) fn hold_check_step(&self) -> Option<usize> {
        self.success_step.map(|s| s + self.hold_steps)
    }

    /// Record the arrive-and-stay check at `step` (the [`DiagnosisRecorder::hold_check_step`]):
    /// whether the centre is inside (from the last observed row) and the components then.
    pub(crate) fn observe_hold_check(&mut self, step: usize, components: usize) {
        let inside = self.last_center_distance <= self.target_radius;
        self.hold_check = Some((step, inside && components == 1));
    }

    /// Whether the run has arrived and stayed, confirmed by the check at `step` (the
    /// [`DiagnosisRecorder::hold_check_step`]): from then on its verdict is decided, whatever
    /// follows (a run that stops there gets the verdict and the failure mode `reached` of the
    /// whole duration).
    pub(crate) fn arrived_and_stayed_at(&self, step: usize) -> bool {
        self.hold_check == Some((step, true))
    }

    /// The facts at the end of the run, from the final positions and the scene.
    pub fn finish(
        &self,
        p: &ModelParams,
        obstacles: &[Obstacle],
        positions: &[Vec2],
        leader: usize,
    ) -> Diagnosis {
        let len = self.window.len();
        let steps: Vec<&WindowStep> = (0..self.filled)
            .map(|k| &self.window[(self.next + len - self.filled + k) % len])
            .collect();
        let last = steps.last().map(|s| s.center).unwrap_or(Vec2::ZERO);
        let window = WindowFacts {
            steps: steps.len(),
            center_excursion: steps
                .iter()
                .map(|s| s.center.distance(last))
                .fold(0.0, f64::max),
            followers_ahead_steps: steps.iter().filter(|s| s.followers_ahead > 0).count(),
            followers_ahead_mean: if steps.is_empty() {
                0.0
            } else {
                steps.iter().map(|s| s.followers_ahead as f64).sum::<f64>() / steps.len() as f64
            },
            leader_blocked_steps: steps.iter().filter(|s| s.leader_blocked).count(),
        };
        let w_n = narrow_width(p);
        let facts = RunFacts {
            arrived_and_stayed: self.hold_check.is_some_and(|(_, ok)| ok),
            outside_target_at_end: self.last_center_distance.is_nan()
                || self.last_center_distance > self.target_radius,
            final_components: components(positions, p.visible_range),
            window,
            constriction_width: constriction_width(
                obstacles,
                positions,
                leader,
                p.visible_range,
                2.0 * w_n,
            ),
            narrow_width: w_n,
        };
        Diagnosis {
            facts,
            mode: classify(&facts),
            hold: self.hold,
            hold_check_time: self.hold_check.map(|(k, _)| k as f64 * self.tc),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base() -> RunFacts {
        RunFacts {
            arrived_and_stayed: false,
            outside_target_at_end: true,
            final_components: 1,
            window: WindowFacts {
                steps: 500,
                center_excursion: 0.02,
                followers_ahead_steps: 500,
                followers_ahead_mean: 2.0,
                leader_blocked_steps: 500,
            },
            constriction_width: 2.5,
            narrow_width: 3.8,
        }
    }

    #[test]
    fn each_mode_from_constructed_facts() {
        let f = base();
        assert_eq!(classify(&f), FailureMode::LeaderEncircled);
        // Reached wins over everything.
        assert_eq!(
            classify(&RunFacts {
                arrived_and_stayed: true,
                ..f
            }),
            FailureMode::Reached
        );
        // Leader not blocked: jammed next to the gap.
        let mut g = f;
        g.window.leader_blocked_steps = 0;
        assert_eq!(classify(&g), FailureMode::JammedAtGap);
        // No follower ahead: jammed too.
        let mut g = f;
        g.window.followers_ahead_steps = 0;
        assert_eq!(classify(&g), FailureMode::JammedAtGap);
        // Not near a constriction: stalled-other, or split when in pieces.
        g.constriction_width = f64::INFINITY;
        assert_eq!(classify(&g), FailureMode::StalledOther);
        g.final_components = 2;
        assert_eq!(classify(&g), FailureMode::Split);
        // Jammed wins over split (the jam caused the split).
        g.constriction_width = 2.0;
        assert_eq!(classify(&g), FailureMode::JammedAtGap);
        // Moving: split if in pieces, else timeout.
        let mut g = f;
        g.window.center_excursion = 1.0;
        assert_eq!(classify(&g), FailureMode::TimeoutMoving);
        g.final_components = 3;
        assert_eq!(classify(&g), FailureMode::Split);
        // Inside the target but not held (arrived late, or not one group): never stalled.
        let mut g = f;
        g.outside_target_at_end = false;
        assert_eq!(classify(&g), FailureMode::TimeoutMoving);
        // An empty window (a run stopped at once) is not stalled.
        let mut g = f;
        g.window = WindowFacts {
            steps: 0,
            center_excursion: 0.0,
            followers_ahead_steps: 0,
            followers_ahead_mean: 0.0,
            leader_blocked_steps: 0,
        };
        assert_eq!(classify(&g), FailureMode::TimeoutMoving);
    }

    #[test]
    fn boundaries_are_inclusive() {
        let f = base();
        let mut g = f;
        g.window.center_excursion = STILL_RADIUS;
        assert_eq!(classify(&g), FailureMode::LeaderEncircled);
        g.window.center_excursion = STILL_RADIUS * (1.0 + 1e-12);
        assert_eq!(classify(&g), FailureMode::TimeoutMoving);
        let mut g = f;
        g.window.followers_ahead_steps = 250;
        g.window.leader_blocked_steps = 250;
        assert_eq!(classify(&g), FailureMode::LeaderEncircled);
        g.window.leader_blocked_steps = 249;
        assert_eq!(classify(&g), FailureMode::JammedAtGap);
        let mut g = f;
        g.window.leader_blocked_steps = 0;
        g.constriction_width = g.narrow_width;
        assert_eq!(classify(&g), FailureMode::JammedAtGap);
        g.constriction_width = g.narrow_width + 1e-9;
        assert_eq!(classify(&g), FailureMode::StalledOther);
    }

    #[test]
    fn names_round_trip() {
        for m in FailureMode::ALL {
            assert_eq!(FailureMode::from_name(m.name()), Some(m));
        }
        assert_eq!(FailureMode::from_name("nope"), None);
    }

    fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Obstacle {
        Obstacle::Rect {
            min: Vec2::new(x0, y0),
            max: Vec2::new(x1, y1),
        }
        .validated()
        .unwrap()
    }

    #[test]
    fn free_width_of_a_corridor_a_gap_and_open_space() {
        // Corridor between y = 0 and y = 2 (two slabs), 20 m long.
        let corridor = [rect(-10.0, -1.0, 10.0, 0.0), rect(-10.0, 2.0, 10.0, 3.0)];
        for y in [0.3, 1.0, 1.7] {
            let w = free_width(&corridor, Vec2::new(0.0, y), 10.0);
            assert!((w - 2.0).abs() < 1e-3, "y = {y}: {w}");
        }
        // Inside an obstacle: not free.
        assert!(free_width(&corridor, Vec2::new(0.0, -0.5), 10.0).is_nan());
        // One wall only: nothing shorter than the search limit.
        let wall = [rect(-10.0, -1.0, 10.0, 0.0)];
        assert_eq!(free_width(&wall, Vec2::new(0.0, 1.0), 10.0), 10.0);
        // Two discs 3 m apart (surface to surface): the chord between them, at the midpoint.
        let discs = [
            Obstacle::Circle {
                center: Vec2::new(-2.5, 0.0),
                radius: 1.0,
            }
            .validated()
            .unwrap(),
            Obstacle::Circle {
                center: Vec2::new(2.5, 0.0),
                radius: 1.0,
            }
            .validated()
            .unwrap(),
        ];
        let w = free_width(&discs, Vec2::ZERO, 10.0);
        assert!((w - 3.0).abs() < 1e-3, "{w}");
    }

    #[test]
    fn constriction_width_sees_a_gap_within_r_of_the_swarm() {
        // A wall at x ∈ [7.5, 8.5] with a gap y ∈ [6.75, 9.25], as the narrow passage.
        let wall = [rect(7.5, 0.0, 8.5, 6.75), rect(7.5, 9.25, 8.5, 16.0)];
        // Swarm 1 m before the wall's face: the gap (2.5 m) is within r_v = 1.5 of a robot.
        let near = [Vec2::new(6.5, 8.0), Vec2::new(5.7, 8.3)];
        let w = constriction_width(&wall, &near, 0, 1.5, 7.6);
        assert!((w - 2.5).abs() < 0.05, "{w}");
        // 3 m before it: no point within 1.5 m of a robot has a short chord.
        let far = [Vec2::new(4.5, 8.0), Vec2::new(3.7, 8.3)];
        assert_eq!(constriction_width(&wall, &far, 0, 1.5, 7.6), f64::INFINITY);
        // No obstacles at all.
        assert_eq!(constriction_width(&[], &near, 0, 1.5, 7.6), f64::INFINITY);
    }

    #[test]
    fn components_link_within_r() {
        let xs = [
            Vec2::new(0.0, 0.0),
            Vec2::new(1.5, 0.0),
            Vec2::new(3.0, 0.0),
            Vec2::new(4.6, 0.0),
        ];
        assert_eq!(components(&xs, 1.5), 2);
        assert_eq!(components(&xs, 1.6), 1);
        assert_eq!(components(&xs[..1], 1.5), 1);
        assert_eq!(
            components(&[Vec2::new(0.0, 0.0), Vec2::new(f64::NAN, 0.0)], 1.5),
            2
        );
        // The grid path agrees with the brute-force path: 100 robots on a line at 1 m, cut twice.
        let mut line: Vec<Vec2> = (0..100).map(|i| Vec2::new(i as f64, 0.0)).collect();
        for p in &mut line[40..] {
            p.x += 5.0;
        }
        for p in &mut line[70..] {
            p.x += 5.0;
        }
        assert_eq!(components(&line, 1.5), 3);
    }

    #[test]
    fn recorder_checks_arrival_after_hold_and_windows_the_end() {
        let p = ModelParams {
            hold: 1.0,
            ..Default::default()
        };
        let mut r = DiagnosisRecorder::new(&p, 2.0, 0.1);
        let row = |d: f64, ahead: usize| SeriesRow {
            t: 0.0,
            min_pair_distance: 1.0,
            min_obstacle_clearance: 1.0,
            center_distance: d,
            mean_speed: 0.0,
            followers_ahead: ahead,
        };
        // Outside for 10 steps, then inside.
        for k in 0..10 {
            r.observe(k, &row(5.0, 1), Vec2::ZERO, Vec2::new(2.0, 0.0), Vec2::ZERO);
        }
        assert_eq!(r.hold_check_step(), None);
        r.observe(10, &row(1.0, 0), Vec2::ZERO, Vec2::ZERO, Vec2::ZERO);
        assert_eq!(r.hold_check_step(), Some(60));
        r.observe_hold_check(60, 1);
        let xs = [Vec2::ZERO, Vec2::new(1.0, 0.0)];
        let d = r.finish(&p, &[], &xs, 0);
        assert!(d.facts.arrived_and_stayed);
        assert_eq!(d.mode, FailureMode::Reached);
        assert_eq!(d.hold_check_time, Some(60.0 * 0.02));
        // 11 steps seen, window of 500: blocked in 10 (nominal 2 N ≥ ½ · 20 · 0.1, input 0).
        assert_eq!(d.facts.window.steps, 11);
        assert_eq!(d.facts.window.leader_blocked_steps, 10);
        assert_eq!(d.facts.window.followers_ahead_steps, 10);
        // Split at the check: not arrived.
        r.observe_hold_check(60, 2);
        assert!(!r.finish(&p, &[], &xs, 0).facts.arrived_and_stayed);
        // The ring buffer keeps the last END_WINDOW s only.
        let mut r = DiagnosisRecorder::new(&p, 2.0, 0.1);
        for k in 0..2000 {
            let c = Vec2::new(if k < 1500 { k as f64 } else { 1500.0 }, 0.0);
            r.observe(k, &row(5.0, 0), c, Vec2::ZERO, Vec2::ZERO);
        }
        let d = r.finish(&p, &[], &xs, 0);
        assert_eq!(d.facts.window.steps, 500);
        assert_eq!(d.facts.window.center_excursion, 0.0);
        assert!(d.facts.stalled());
        assert_eq!(d.mode, FailureMode::StalledOther);
    }
}
