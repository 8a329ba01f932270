//! The robust methods (not in the paper; docs/robust-methods.md): `cbf-rhr`, `cbf-yield`, `cbf-robust`.
//!
//! Every piece below changes either the **nominal input** û before the QP of Eq. (15), or the
//! **split** of a pair constraint between the two robots of the pair; neither touches what makes
//! the CBF safe. The derivations and the safety argument are in `docs/robust-methods.md`; in
//! short:
//!
//! - **Right-hand rule** ([`symmetry_break`], [`next_memory`]; `cbf-rhr`, `cbf-robust`). A robot
//!   is *blocked* when it moves slower than `deadlock_speed`, its nominal input is at least
//!   `deadlock_min_input` and the QP keeps less than `deadlock_ratio` of it
//!   (`‖u*‖ < ratio·‖û‖`: active constraints cancel the nominal input). Blocked for
//!   `deadlock_dwell` seconds in a row, it turns its nominal input clockwise by `rhr_angle` for
//!   `deadlock_hold` seconds. Every robot turns the same way, so two robots that block each
//!   other head-on both sidestep to their right and pass. The turned û then goes through the
//!   same QP, so the half-planes — and the guarantee — are those of `cbf-cos`.
//! - **Leader priority** ([`pair_share`]; `cbf-yield`, `cbf-robust`). Eq. (13) gives each robot of
//!   a pair half the budget `L_f h + γ h`. Here the leader takes `leader_share` of every
//!   leader–follower pair's budget and the follower the rest; follower pairs keep ½. The two
//!   shares of a pair still add up to 1, so the pair condition — the sum of the two rows —
//!   is exactly Eq. (12)'s, and `h ≥ 0` is kept as before.
//! - **Yield** ([`yield_force`]). A follower that sees the leader and stands in the corridor
//!   ahead of it (along the leader's heading, within `yield_width` of its line) adds
//!   `k_y` times a unit vector pointing sideways out of the corridor (its own side; the left
//!   when exactly on the line) and `yield_forward` forward.
//! - **Queue point** ([`queued_phase_gradient`]). Eq. (9)'s phase gradient, with the leader's
//!   relative position replaced by that of a point `queue_distance` behind it: followers that see
//!   the leader are drawn to its rear, not onto it.
//!
//! The leader's heading is the direction Eq. (16) already assumes followers perceive
//! ([`crate::sense::Observation::leader_heading`]); as communication it is one message of two
//! numbers from the leader to the robots within r_v, once per control period, and nothing is
//! relayed further. The deadlock detector's state ([`Memory`]) is each robot's own.

use crate::config::Role;
use crate::geometry::Vec2;
use crate::hash::splitmix64;
use crate::observation::{NeighborObs, Observation};
use crate::params::ModelParams;

/// What a robot remembers between control periods (robust methods only; zero otherwise).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Memory {
    /// How long it has been blocked, without a break (s).
    pub stuck: f64,
    /// Time left on the right-hand rotation (s); 0 when off.
    pub hold: f64,
    /// State of the robot's own random number generator (SplitMix64), for the dither in a
    /// deadlock. Seeded from the run's seed and the robot's start position
    /// ([`Memory::seeded`]), so it does not depend on robot numbering or thread count.
    pub rng: u64,
    /// The detour around a failed neighbour ([`detour`]): 0 when off, else the side it goes
    /// round, +1 counter-clockwise, −1 clockwise.
    pub detour: f64,
    /// The robot's arc length along the mission path when its detour began (m).
    pub detour_from: f64,
    /// How long the detour has lasted (s).
    pub detour_time: f64,
    /// Under the noise margin only: the robot's nominal input, input and velocity, each
    /// averaged over about [`DEADLOCK_FILTER`] ([`filter_for_deadlock`]); zero otherwise.
    pub mean_nominal: Vec2,
    /// See [`Memory::mean_nominal`].
    pub mean_input: Vec2,
    /// See [`Memory::mean_nominal`].
    pub mean_velocity: Vec2,
}

impl Memory {
    /// The memory a robot starts with: nothing stuck, its generator seeded from the run's
    /// `seed` and its start position.
    pub fn seeded(seed: u64, start: Vec2) -> Memory {
        let h = splitmix64(seed ^ 0x726f_6275_7374_0001)
            ^ splitmix64(start.x.to_bits())
            ^ splitmix64(start.y.to_bits().rotate_left(17));
        Memory {
            rng: splitmix64(h),
            ..Memory::default()
        }
    }

    /// Two uniform draws in `[−a, a]` from the robot's generator, and the advanced memory.
    pub(crate) fn dither(&self, a: f64) -> (Vec2, Memory) {
        let s1 = self.rng.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let s2 = s1.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let u = |s: u64| (splitmix64(s) >> 11) as f64 / (1u64 << 53) as f64;
        let v = Vec2::new(a * (2.0 * u(s1) - 1.0), a * (2.0 * u(s2) - 1.0));
        (v, Memory { rng: s2, ..*self })
    }
}

/// The share of a pair's CBF budget robot `own` takes against a neighbour with role `other`:
/// `leader_share` for the leader, `1 − leader_share` for a follower facing the leader, ½
/// otherwise. For any pair, `pair_share(a, b) + pair_share(b, a) = 1`.
#[inline]
pub fn pair_share(own: Role, other: Role, p: &ModelParams) -> f64 {
    match (own, other) {
        (Role::Leader, Role::Follower) => p.leader_share,
        (Role::Follower, Role::Leader) => 1.0 - p.leader_share,
        _ => 0.5,
    }
}

/// Mission guidance of a **lost** follower: one that senses neither the leader nor any
/// neighbour whose phase is known and ahead of its own, so that Eq. (9) has no gradient to climb
/// (a group cut off from the leader, e.g. behind a wall, pulls only towards its own front robot).
/// It follows the mission path itself, as the leader does — towards the path point `lookahead`
/// beyond the point nearest to it, slowing within `slowdown_radius` of the end — with the
/// magnitude `lost_guidance · k_P` of the phase-gradient pull it lacks; the robots behind it climb
/// its phase as before. Zero for a follower that is not lost, and when `lost_guidance` is 0.
///
/// What it uses besides the observation: the mission path (mission data, known to every robot)
/// and the robot's own position on it (self-localization, as the leader's path following).
#[inline]
pub fn lost_guidance(
    own_phase: f64,
    own_position: Vec2,
    obs: &Observation,
    path: &crate::path::PathFollower,
    p: &ModelParams,
) -> Vec2 {
    if !is_lost(own_phase, obs, p) {
        return Vec2::ZERO;
    }
    path_pull(own_position, path, p, p.lost_guidance).unwrap_or(Vec2::ZERO)
}

/// Whether a follower with phase `own_phase` is **lost** ([`lost_guidance`]): it senses no
/// guide, and `lost_guidance` is on.
#[inline]
pub fn is_lost(own_phase: f64, obs: &Observation, p: &ModelParams) -> bool {
    p.lost_guidance != 0.0 && !obs.neighbors.iter().any(|nb| is_guide(nb, own_phase))
}

/// A guide of a follower with phase `own_phase`: the leader, or a neighbour whose phase is known
/// and ahead of its own.
#[inline]
fn is_guide(nb: &NeighborObs, own_phase: f64) -> bool {
    nb.role == Role::Leader || (nb.phase_known() && nb.phase > own_phase)
}

/// A follower's own path following: towards the path point `lookahead` beyond the one nearest to
/// it, slowing within `slowdown_radius` of the end, with `weight · k_P` at cruise speed; `None`
/// when the cruise speed (or η) is 0.
#[inline]
fn path_pull(
    own_position: Vec2,
    path: &crate::path::PathFollower,
    p: &ModelParams,
    weight: f64,
) -> Option<Vec2> {
    let full = p.damping * path.cruise_speed;
    (full > 0.0).then(|| path.trace(own_position, 0.0, p.damping).force * (weight * p.k_p / full))
}

/// How far behind a follower along the mission path (m, in arc length of the nearest path
/// point) a guide must be for [`ahead_guidance`] to count it as behind.
pub const GUIDE_BEHIND: f64 = 0.5;

/// How far ahead of a follower along the mission path (m) a guide may be and still count as
/// level with it, in [`ahead_guidance`].
pub const GUIDE_LEVEL: f64 = 0.25;

/// A point's place along the path: the arc length of its nearest path point, continued
/// before the start along the first leg and beyond the end along the last (so a formation that
/// has not reached the path's start is still ordered along it: negative values).
fn extended_arc_length(path: &crate::path::Path, x: Vec2) -> f64 {
    let s = path.nearest_arc_length(x);
    let pts = path.points();
    if pts.len() < 2 {
        return s;
    }
    if s <= 0.0 {
        if let Some(d) = (pts[1] - pts[0]).try_unit(0.0) {
            return (x - pts[0]).dot(d).min(0.0);
        }
    } else if s >= path.length() {
        let n = pts.len();
        if let Some(d) = (pts[n - 1] - pts[n - 2]).try_unit(0.0) {
            return path.length() + (x - pts[n - 1]).dot(d).max(0.0);
        }
    }
    s
}

/// Mission guidance of a follower **ahead of its guides**: of the guides it senses — the
/// leader, and the neighbours whose phase is known and ahead of its own — at least one is more
/// than [`GUIDE_BEHIND`] behind it along the mission path and none is more than [`GUIDE_LEVEL`]
/// ahead of it (places along the path by the arc length of the nearest path point, continued
/// before the start and beyond the end). Climbing the phase gradient would turn it back into
/// the swarm behind it (a leader in the middle or at the back of the formation is otherwise
/// encircled by the robots ahead of it). Instead it follows the path, as a lost follower does:
/// `Some` of the force towards the path point `lookahead` beyond its nearest one, of magnitude
/// `ahead_guidance · k_P`, which replaces the phase-gradient term of its nominal input. `None`
/// when the rule does not apply (no guide in view, none behind, one ahead, or
/// `ahead_guidance` = 0).
///
/// What it uses besides the observation: the mission path (mission data) and the robot's own
/// position on it (self-localization); a guide's place on the path comes from its sensed
/// relative position.
#[inline]
pub fn ahead_guidance(
    own_phase: f64,
    own_position: Vec2,
    obs: &Observation,
    path: &crate::path::PathFollower,
    p: &ModelParams,
) -> Option<Vec2> {
    if p.ahead_guidance == 0.0 {
        return None;
    }
    let mut own_s = None;
    let mut behind = false;
    for nb in obs.neighbors.iter().filter(|nb| is_guide(nb, own_phase)) {
        let own_s = *own_s.get_or_insert_with(|| extended_arc_length(&path.path, own_position));
        let s = extended_arc_length(&path.path, own_position + nb.rel_position);
        if s > own_s + GUIDE_LEVEL {
            return None;
        }
        behind |= s < own_s - GUIDE_BEHIND;
    }
    if !behind {
        return None;
    }
    path_pull(own_position, path, p, p.ahead_guidance)
}

/// The leader's pace factor: `min(1, n / leader_wait)` with `n` the number of robots it sees
/// (1 when `leader_wait` is 0): a leader that sees fewer than `leader_wait` followers slows
/// down, so the swarm does not lose it; times `1 − leader_obstacle_slowdown` while it sees an obstacle.
#[inline]
pub fn leader_pace(obs: &Observation, p: &ModelParams) -> f64 {
    let near_obstacle = if obs.obstacles.is_empty() {
        1.0
    } else {
        1.0 - p.leader_obstacle_slowdown
    };
    if p.leader_wait <= 0.0 {
        return near_obstacle;
    }
    near_obstacle * (obs.neighbors.len() as f64 / p.leader_wait).min(1.0)
}

/// The yield force of a follower (zero when it does not see the leader or is not in front of
/// it). `obs.leader_heading` is the leader's direction of movement.
pub fn yield_force(obs: &Observation, p: &ModelParams) -> Vec2 {
    let (Some(e), Some(leader)) = (
        obs.leader_heading,
        obs.neighbors.iter().find(|n| n.role == Role::Leader),
    ) else {
        return Vec2::ZERO;
    };
    let r = -leader.rel_position; // from the leader to me
    let along = r.dot(e);
    let lateral = e.cross(r); // > 0: left of the leader's line
    if along <= 0.0 || lateral.abs() >= p.yield_width {
        return Vec2::ZERO;
    }
    let side = if lateral >= 0.0 { 1.0 } else { -1.0 };
    let dir = (e.perp() * side + e * p.yield_forward)
        .try_unit(1e-12)
        .unwrap_or(e.perp());
    dir * (p.k_y * (1.0 - lateral.abs() / p.yield_width))
}

/// Eq. (9) with the leader seen at `queue_distance` behind its position:
/// `f^P = k_P F/‖F‖`, `F = Σ_j (ⁱφ_j − φ_i) y_ij/‖y_ij‖` with `y_ij = x_ij` for followers and
/// `x_il − queue_distance · e_l` for the leader; 0 when `‖F‖ ≤ 1e-12`. Without a heading it is
/// Eq. (9).
pub fn queued_phase_gradient(own_phase: f64, obs: &Observation, p: &ModelParams) -> Vec2 {
    let mut big_f = Vec2::ZERO;
    for n in &obs.neighbors {
        let y = queue_target(n, obs.leader_heading, p);
        let r = y.norm();
        if r == 0.0 || !n.phase_known() {
            continue;
        }
        big_f += y * ((n.phase - own_phase) / r);
    }
    big_f.try_unit(1e-12).map_or(Vec2::ZERO, |u| u * p.k_p)
}

#[inline]
fn queue_target(n: &NeighborObs, heading: Option<Vec2>, p: &ModelParams) -> Vec2 {
    match (n.role, heading) {
        (Role::Leader, Some(e)) => n.rel_position - e * p.queue_distance,
        _ => n.rel_position,
    }
}

/// The nominal input the QP receives, and the memory with its generator advanced: while the
/// deadlock response is on (`memory.hold > 0`), `nominal` turned clockwise by `rhr_angle` plus
/// a dither of amplitude `deadlock_noise` per coordinate; else `nominal` unchanged.
#[inline]
pub fn symmetry_break(nominal: Vec2, memory: &Memory, p: &ModelParams) -> (Vec2, Memory) {
    if memory.hold > 0.0 {
        let turned = nominal.rotated(-p.rhr_angle);
        if p.deadlock_noise > 0.0 {
            let (d, m) = memory.dither(p.deadlock_noise);
            (turned + d, m)
        } else {
            (turned, *memory)
        }
    } else {
        (nominal, *memory)
    }
}

/// Distance beyond r_s within which a blocked follower counts as touching a failed neighbour
/// and starts its detour (m).
pub const DETOUR_CONTACT: f64 = 0.1;
/// The detour keeps the robot this far beyond r_s from the failed robot it goes round (m).
pub const DETOUR_HUG: f64 = 0.1;
/// A detour ends once the robot is this far along the mission path beyond where it began (m)…
pub const DETOUR_PAST: f64 = 0.1;
/// … or the failed robot is more than this beyond r_s away (m), or after [`DETOUR_MAX_TIME`].
pub const DETOUR_LOST: f64 = 0.6;
/// The longest detour (s).
pub const DETOUR_MAX_TIME: f64 = 30.0;

/// The detour around a failed (stopped) neighbour, for a follower of a robust method with the
/// right-hand rule: a robot pinned between a stopped robot and a wall (or a crowd) has no way
/// forward, and turning its nominal input (the right-hand rule) only presses it into the
/// pocket. Like a bug algorithm's boundary following, the robot instead goes round the stopped
/// robot along its boundary until it is past the point where it was blocked:
///
/// - **starts** when the deadlock response is on (`memory.hold > 0`), the nearest failed
///   neighbour is within r_s + [`DETOUR_CONTACT`], and a *blocker* is in contact too, with no
///   room for a robot between it and the stopped robot (a pocket): the nearest obstacle surface
///   within r_so + [`DETOUR_CONTACT`] and nearer than r_s + r_so to the stopped robot, or else
///   another stopped robot within r_s + [`DETOUR_CONTACT`] and nearer than 2 r_s to the first
///   (a chain of stopped robots); the side is the tangent pointing away from the blocker, out of
///   the pocket, and is kept for the whole detour (round the next stopped robot of a chain too,
///   once that one is the nearest: the boundary of the chain is followed). It also starts, with
///   no obstacle in view, for a **lost** follower ([`is_lost`]) whose own path pull presses it
///   against the nearest failed neighbour within r_c ([`pressed_by_path`]; no pocket, but the
///   pull and that robot's spacing force hold it still): the side is the one its pull slides to;
/// - **goes** along the tangent, pulled back to r_s + [`DETOUR_HUG`] from the stopped robot,
///   with the magnitude `failed_detour · k_P` (or the nominal's, if larger). The stopped robot
///   it goes round is the nearest in contact whose tangent on the side leaves every other
///   contact (`follow_contact`): in a notch between two stopped robots the nearest one's
///   tangent can point into the other, and the QP would hold the robot there; with no such
///   tangent on the side, the side is turned round;
/// - **ends** when the robot's arc length along the mission path exceeds the one where it
///   began by [`DETOUR_PAST`] and its nominal input no longer points into a failed neighbour
///   in contact, when the failed robot is more than r_s + [`DETOUR_LOST`] away, or after
///   [`DETOUR_MAX_TIME`].
///
/// The QP filters the detour like any nominal input, so it changes no safety argument. It uses
/// the failure beacon (a failed robot's "failed" bit, [`Observation::neighbor_failed`]), the
/// mission path, the robot's own position on it and its own phase (whether it is lost).
/// Returns the input to use while the detour is on (else `None`) and the memory with the
/// detour's state updated.
#[allow(clippy::too_many_arguments)] // the robot's own state, unbundled: robust does not see OwnState
pub fn detour(
    nominal: Vec2,
    role: Role,
    position: Vec2,
    phase: f64,
    memory: &Memory,
    obs: &Observation,
    path: &crate::path::PathFollower,
    p: &ModelParams,
) -> (Option<Vec2>, Memory) {
    let off = Memory {
        detour: 0.0,
        detour_from: 0.0,
        detour_time: 0.0,
        ..*memory
    };
    if p.failed_detour == 0.0 || role != Role::Follower || obs.failed.is_empty() {
        return (None, off);
    }
    let nearest = obs
        .neighbors
        .iter()
        .enumerate()
        .filter(|&(k, _)| obs.neighbor_failed(k))
        .map(|(_, nb)| (nb.rel_position.norm(), nb.rel_position))
        .min_by(|a, b| a.0.total_cmp(&b.0));
    let Some((rho, rel)) = nearest else {
        return (None, off);
    };
    if rho <= 0.0 {
        return (None, off);
    }
    let r_s = p.safety_distance;
    let away = rel * (-1.0 / rho); // from the failed robot to this one
    let tangent = Vec2::new(-away.y, away.x); // counter-clockwise round the failed robot
    let mut m = *memory;
    if memory.detour == 0.0 {
        if memory.hold <= 0.0 || rho > pressed_reach(p) {
            return (None, off);
        }
        // Pinned (touching the stopped robot): the nearest obstacle surface, or another stopped
        // robot, is in contact too, and no robot fits between it and the stopped robot (a
        // pocket). `normal` points from the blocker to this robot.
        let pocket = || {
            let wall = obs
                .obstacles
                .iter()
                .min_by(|a, b| a.distance.total_cmp(&b.distance))
                .filter(|o| o.distance <= p.obstacle_safety_distance + DETOUR_CONTACT)
                .filter(|o| (rel - o.rel_point).norm() < r_s + p.obstacle_safety_distance)
                .map(|o| o.normal);
            wall.or_else(|| {
                obs.neighbors
                    .iter()
                    .enumerate()
                    .filter(|&(k, nb)| obs.neighbor_failed(k) && nb.rel_position != rel)
                    .map(|(_, nb)| nb.rel_position)
                    .filter(|&b| b.norm() <= r_s + DETOUR_CONTACT && (b - rel).norm() < 2.0 * r_s)
                    .min_by(|a, b| a.norm().total_cmp(&b.norm()))
                    .map(|b| b * (-1.0 / b.norm()))
            })
        };
        let touching = rho <= r_s + DETOUR_CONTACT;
        // Or, in the open (no obstacle in view), a lost follower whose own path pull presses it
        // against the stopped robot ([`pressed_by_path`]): no pocket, but the pull and the
        // stopped robot's spacing force hold it still behind it. It goes round on the side its
        // pull slides to.
        let lone = || {
            let drive = lost_guidance(phase, position, obs, path, p);
            (obs.obstacles.is_empty() && drive.dot(rel) > 0.0).then_some(
                if tangent.dot(drive) >= 0.0 {
                    tangent
                } else {
                    -tangent
                },
            )
        };
        let Some(normal) = touching.then(pocket).flatten().or_else(lone) else {
            return (None, off);
        };
        let toward = tangent.dot(normal);
        m.detour = if toward >= 0.0 { 1.0 } else { -1.0 };
        m.detour_from = path.path.nearest_arc_length(position);
        m.detour_time = 0.0;
    } else if (path.path.nearest_arc_length(position) > memory.detour_from + DETOUR_PAST
        && !presses_into_failed(nominal, obs, r_s + DETOUR_CONTACT))
        || rho > r_s + DETOUR_LOST
        || memory.detour_time >= DETOUR_MAX_TIME
    {
        return (None, off);
    }
    m.detour_time += p.control_period;
    // In a notch between two stopped robots in contact (or a stopped robot and a wall), the
    // side's tangent round the nearest one can point into the other, and the QP then stops the
    // robot where it is. Follow the first contact, nearest first, whose tangent on this side
    // leaves every other contact; if none does on this side, the side leads into a dead end
    // and is turned round.
    let (rho, rel) = follow_contact(obs, (rho, rel), &mut m.detour, p);
    let away = rel * (-1.0 / rho);
    let tangent = Vec2::new(-away.y, away.x);
    let radial = ((rho - (r_s + DETOUR_HUG)) / 0.2).clamp(-1.0, 1.0);
    let dir = tangent * m.detour - away * radial;
    let n = dir.norm();
    if n == 0.0 {
        return (None, off);
    }
    let magnitude = (p.failed_detour * p.k_p).max(nominal.norm());
    (Some(dir * (magnitude / n)), m)
}

/// Whether a **lost** follower's own path pull ([`lost_guidance`]), at least
/// `deadlock_min_input` long, points into a failed neighbour within r_c (`pressed_reach`).
/// Such a follower can come to rest with a nominal input near zero: a stopped robot on the path
/// ahead balances the pull with its Eq. (4) spacing force, a still point [`is_blocked`], which
/// reads a nominal input the QP cuts, never sees. With `pressed`
/// [`deadlock_memory`] counts it as blocked while it is still, and the [`detour`] takes it
/// round. What it uses: the mission path, the robot's own position and phase, and the failure
/// beacon.
pub fn pressed_by_path(
    position: Vec2,
    phase: f64,
    obs: &Observation,
    path: &crate::path::PathFollower,
    p: &ModelParams,
) -> bool {
    let drive = lost_guidance(phase, position, obs, path, p);
    drive.norm() >= p.deadlock_min_input && presses_into_failed(drive, obs, pressed_reach(p))
}

/// How near a failed neighbour must be for [`pressed_by_path`]: r_c, where Eq. (4) turns from
/// attraction to repulsion (a pull balanced by the spacing force comes to rest nearer than
/// that), and at least the detour's contact distance r_s + [`DETOUR_CONTACT`].
fn pressed_reach(p: &ModelParams) -> f64 {
    p.standard_distance.max(p.safety_distance + DETOUR_CONTACT)
}

/// Whether `nominal` points into a failed neighbour within `reach` (a detour that ended there
/// would be pressed straight back against it).
fn presses_into_failed(nominal: Vec2, obs: &Observation, reach: f64) -> bool {
    obs.neighbors
        .iter()
        .enumerate()
        .filter(|&(k, _)| obs.neighbor_failed(k))
        .any(|(_, nb)| nb.rel_position.norm() <= reach && nominal.dot(nb.rel_position) > 0.0)
}

/// The stopped robot a detour on `side` goes round: of the failed neighbours in contact
/// (within r_s + [`DETOUR_CONTACT`]), nearest first, the first whose tangent on `side` does not
/// point into another contact (another such stopped robot, or an obstacle surface within
/// r_so + [`DETOUR_CONTACT`]). When none does on `side`, `side` is turned round if one does on
/// the other side. `nearest` (distance, relative position) when there is no contact or no
/// free tangent on either side.
fn follow_contact(
    obs: &Observation,
    nearest: (f64, Vec2),
    side: &mut f64,
    p: &ModelParams,
) -> (f64, Vec2) {
    let reach = p.safety_distance + DETOUR_CONTACT;
    let mut contacts: Vec<(f64, Vec2)> = obs
        .neighbors
        .iter()
        .enumerate()
        .filter(|&(k, _)| obs.neighbor_failed(k))
        .map(|(_, nb)| (nb.rel_position.norm(), nb.rel_position))
        .filter(|&(d, _)| d > 0.0 && d <= reach)
        .collect();
    if contacts.len() < 2
        && obs
            .obstacles
            .iter()
            .all(|o| o.distance > p.obstacle_safety_distance + DETOUR_CONTACT)
    {
        return nearest;
    }
    contacts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let walls: Vec<Vec2> = obs
        .obstacles
        .iter()
        .filter(|o| o.distance <= p.obstacle_safety_distance + DETOUR_CONTACT)
        .map(|o| o.normal)
        .collect();
    let free = |c: &(f64, Vec2), s: f64| {
        let away = c.1 * (-1.0 / c.0);
        let dir = Vec2::new(-away.y, away.x) * s;
        contacts
            .iter()
            .filter(|o| o.1 != c.1)
            .all(|o| dir.dot(o.1) <= 0.0)
            && walls.iter().all(|n| dir.dot(*n) >= 0.0)
    };
    if let Some(c) = contacts.iter().find(|c| free(c, *side)) {
        return *c;
    }
    if let Some(c) = contacts.iter().find(|c| free(c, -*side)) {
        *side = -*side;
        return *c;
    }
    nearest
}

/// Whether a robot moving at `velocity` is blocked: slow, a nominal input of at least
/// `deadlock_min_input`, and a QP solution `u` shorter than `deadlock_ratio · ‖nominal‖`.
#[inline]
pub fn is_blocked(nominal: Vec2, u: Vec2, velocity: Vec2, p: &ModelParams) -> bool {
    let un = nominal.norm();
    velocity.norm() < p.deadlock_speed
        && un >= p.deadlock_min_input
        && un > 0.0
        && u.norm() < p.deadlock_ratio * un
}

/// Time constant of the averages the deadlock test reads under the noise margin (s).
pub const DEADLOCK_FILTER: f64 = 1.0;

/// The memory with its averages of the nominal input, the input and the velocity advanced by one
/// control period (a first-order filter with time constant [`DEADLOCK_FILTER`]).
#[inline]
pub fn filter_for_deadlock(
    memory: &Memory,
    nominal: Vec2,
    u: Vec2,
    velocity: Vec2,
    p: &ModelParams,
) -> Memory {
    let a = (p.control_period / DEADLOCK_FILTER).min(1.0);
    Memory {
        mean_nominal: memory.mean_nominal + (nominal - memory.mean_nominal) * a,
        mean_input: memory.mean_input + (u - memory.mean_input) * a,
        mean_velocity: memory.mean_velocity + (velocity - memory.mean_velocity) * a,
        ..*memory
    }
}

/// The memory after one control period of the deadlock detector, from this period's
/// `[nominal, u, velocity]`.
///
/// Noise-free (`noisy` false), [`is_blocked`] reads them as they are. Under the noise margin the
/// averages of [`filter_for_deadlock`] are kept, and when a failed (stopped) neighbour is in view
/// the test reads those instead. A robot pressed into a pocket beside a stopped robot (by its
/// path pull, into a wall) does not come to rest under noise: its noisy rows let the input
/// through in one period and turn it back in the next, so it jitters in place at a few cm/s and
/// its input is often as long as its nominal. The instantaneous test then fails in some period of
/// every dwell, the deadlock response never starts, and so neither does the [`detour`] round the
/// stopped robot. The jitter averages out, a real advance does not. Elsewhere (the queue at a
/// gap, the crowd at the target) the instantaneous test stays: there the averaged one starts the
/// response more often and slowed the rear of the swarm on `course-slalom` (docs/robust-methods.md).
/// What it uses: the robot's own input and velocity, and the failure beacon.
#[inline]
pub fn deadlock_memory(
    memory: &Memory,
    [nominal, u, velocity]: [Vec2; 3],
    noisy: bool,
    failed_in_view: bool,
    pressed: bool,
    p: &ModelParams,
) -> Memory {
    let still = |v: Vec2| pressed && v.norm() < p.deadlock_speed;
    if !noisy {
        return next_memory(
            memory,
            is_blocked(nominal, u, velocity, p) || still(velocity),
            p,
        );
    }
    let m = filter_for_deadlock(memory, nominal, u, velocity, p);
    let blocked = if failed_in_view {
        is_blocked(m.mean_nominal, m.mean_input, m.mean_velocity, p) || still(m.mean_velocity)
    } else {
        is_blocked(nominal, u, velocity, p)
    };
    next_memory(&m, blocked, p)
}

/// The memory after one control period. While the rotation is on it counts down; otherwise a
/// blocked period adds Tc to `stuck` (any other resets it), and reaching `deadlock_dwell`
/// switches the rotation on for `deadlock_hold`.
pub fn next_memory(memory: &Memory, blocked: bool, p: &ModelParams) -> Memory {
    let tc = p.control_period;
    if memory.hold > 0.0 {
        return Memory {
            stuck: 0.0,
            hold: (memory.hold - tc).max(0.0),
            ..*memory
        };
    }
    if !blocked {
        return Memory {
            stuck: 0.0,
            hold: 0.0,
            ..*memory
        };
    }
    let stuck = memory.stuck + tc;
    if stuck >= p.deadlock_dwell - 1e-9 {
        Memory {
            stuck: 0.0,
            hold: p.deadlock_hold,
            ..*memory
        }
    } else {
        Memory {
            stuck,
            hold: 0.0,
            ..*memory
        }
    }
}

#[cfg(test)]
mod tests;
