//! Unit tests of the robust methods' pieces ([`super`]): the guidance of a follower ahead of its
//! guides, the detour of a pinned follower (round a stopped robot, round the end of a chain), the
//! pair shares, yielding, the queue point behind the leader, the deadlock detector and the
//! blocked check.

use super::*;
use crate::observation::ObstacleObs;

/// A one-leg mission path from `a` to `b` at 0.1 m/s, with `p`'s look-ahead and slow-down.
fn along(a: Vec2, b: Vec2, p: &ModelParams) -> crate::path::PathFollower {
    crate::path::PathFollower {
        path: crate::path::Path::new(&[a, b]),
        cruise_speed: 0.1,
        lookahead: p.lookahead,
        slowdown_radius: p.slowdown_radius,
    }
}

fn nb(x: f64, y: f64, role: Role) -> NeighborObs {
    NeighborObs {
        rel_position: Vec2::new(x, y),
        rel_velocity: Vec2::ZERO,
        phase: 0.0,
        role,
    }
}

/// [`detour`] of a follower with phase 0 (no neighbour of phase 0 is its guide).
fn follower_detour(
    nominal: Vec2,
    position: Vec2,
    memory: &Memory,
    obs: &Observation,
    path: &crate::path::PathFollower,
    p: &ModelParams,
) -> (Option<Vec2>, Memory) {
    detour(nominal, Role::Follower, position, 0.0, memory, obs, path, p)
}

/// A follower ahead of the leader along the path (here: before the path's start, where the
/// arc length is continued along the first leg) follows the path instead of climbing back;
/// a guide level with it or ahead, no guide at all, or the rule switched off: no guidance.
#[test]
fn a_follower_ahead_of_its_guides_follows_the_path() {
    let p = ModelParams::default();
    let path = along(Vec2::new(5.0, 8.0), Vec2::new(12.0, 8.0), &p);
    let me = Vec2::new(3.0, 8.0);
    let with = |neighbors: Vec<NeighborObs>| Observation {
        failed: vec![false; neighbors.len()],
        neighbors,
        obstacles: vec![],
        leader_heading: None,
    };
    let higher = |x: f64, y: f64| NeighborObs {
        phase: 0.1,
        ..nb(x, y, Role::Follower)
    };
    // The leader 1 m behind (west), a lower-phase neighbour ahead: towards the path, east.
    let behind = with(vec![
        nb(-1.0, 0.0, Role::Leader),
        nb(1.0, 0.0, Role::Follower),
    ]);
    let g = ahead_guidance(0.0, me, &behind, &path, &p).expect("ahead of its guides");
    assert!(
        (g.norm() - p.k_p).abs() < 1e-9 && g.x > 0.99 * g.norm(),
        "{g:?}"
    );
    // A higher phase level with it (0.1 m ahead along the leg, within GUIDE_LEVEL) still
    // counts as level; one 0.3 m ahead does not.
    let level = with(vec![nb(-1.0, 0.0, Role::Leader), higher(0.1, 0.9)]);
    assert!(ahead_guidance(0.0, me, &level, &path, &p).is_some());
    let ahead = with(vec![nb(-1.0, 0.0, Role::Leader), higher(0.3, 0.9)]);
    assert_eq!(ahead_guidance(0.0, me, &ahead, &path, &p), None);
    // A guide only 0.4 m behind is not "behind" (GUIDE_BEHIND = 0.5).
    let close = with(vec![higher(-0.4, 0.0)]);
    assert_eq!(ahead_guidance(0.0, me, &close, &path, &p), None);
    // No guide in view (a lost follower: lost_guidance's case), or the rule off.
    let lost = with(vec![nb(-1.0, 0.0, Role::Follower)]);
    assert_eq!(ahead_guidance(0.0, me, &lost, &path, &p), None);
    let off = ModelParams {
        ahead_guidance: 0.0,
        ..p
    };
    assert_eq!(ahead_guidance(0.0, me, &behind, &path, &off), None);
    // On the path, behind the leader (the usual formation): no guidance.
    let usual = with(vec![nb(1.0, 0.0, Role::Leader)]);
    assert_eq!(
        ahead_guidance(0.0, Vec2::new(7.0, 8.0), &usual, &path, &p),
        None
    );
    // The arc length continued before the start and beyond the end.
    assert_eq!(extended_arc_length(&path.path, Vec2::new(3.0, 9.0)), -2.0);
    assert_eq!(extended_arc_length(&path.path, Vec2::new(14.0, 7.0)), 9.0);
    assert_eq!(extended_arc_length(&path.path, Vec2::new(6.0, 7.0)), 1.0);
}

/// The pocket of the narrow passage: a follower pressed against the wall's face (x = 7.5,
/// surface to the east) with a stopped robot 0.8 m to its west-south-west, in its deadlock
/// response. Its detour goes round the stopped robot away from the wall (north-west), keeps
/// that side, and ends once the robot is past where it began along the path.
#[test]
fn a_pinned_follower_goes_round_the_stopped_robot_away_from_the_wall() {
    let p = ModelParams::default();
    let path = along(Vec2::new(5.0, 8.0), Vec2::new(12.0, 8.0), &p);
    let position = Vec2::new(7.1, 9.97);
    let failed_at = Vec2::new(6.37, 9.64);
    let wall = ObstacleObs {
        rel_point: Vec2::new(0.4, 0.0),
        distance: 0.4,
        normal: Vec2::new(-1.0, 0.0),
        inv_rho: 0.0,
    };
    let obs = Observation {
        neighbors: vec![nb(
            failed_at.x - position.x,
            failed_at.y - position.y,
            Role::Follower,
        )],
        obstacles: vec![wall],
        leader_heading: None,
        failed: vec![true],
    };
    let nominal = Vec2::new(3.0, -0.5); // into the wall, towards the gap
    let holding = Memory {
        hold: 1.0,
        ..Memory::default()
    };
    let (u, m) = follower_detour(nominal, position, &holding, &obs, &path, &p);
    let u = u.expect("a pinned follower in its deadlock response detours");
    // North along the wall face, round the stopped robot's top (it is 0.8 m away, nearer
    // than the 0.9 m the detour keeps, hence no westward part yet).
    assert!(u.y > 0.95 * u.norm(), "north, out of the pocket: {u:?}");
    assert!(
        (u.norm() - p.k_p.max(nominal.norm())).abs() < 1e-12,
        "{u:?}"
    );
    assert_eq!(m.detour, 1.0, "counter-clockwise round the stopped robot");
    // Kept on the next period without the deadlock response, on the same side.
    let next = Memory { hold: 0.0, ..m };
    let (u2, m2) = follower_detour(nominal, position, &next, &obs, &path, &p);
    assert!(u2.is_some() && m2.detour == 1.0 && m2.detour_time > m.detour_time);
    // Ends once the robot is 0.1 m further along the path than where it began.
    let past = Memory {
        detour_from: m.detour_from - DETOUR_PAST - 1e-3,
        ..next
    };
    let (u3, m3) = follower_detour(nominal, position, &past, &obs, &path, &p);
    assert!(u3.is_none() && m3.detour == 0.0);
    // Never without the deadlock response, a failed neighbour in contact and a wall in
    // contact; never for the leader; never outside a pocket; off at failed_detour = 0.
    let none = |role: Role, memory: &Memory, obs: &Observation, p: &ModelParams| {
        detour(nominal, role, position, 0.0, memory, obs, &path, p)
            .0
            .is_none()
    };
    assert!(none(Role::Follower, &Memory::default(), &obs, &p));
    let running = Observation {
        failed: vec![false],
        ..obs.clone()
    };
    assert!(none(Role::Follower, &holding, &running, &p));
    // Open space with a guide in view (the leader, 1.4 m north): not lost, no pocket.
    let open = Observation {
        neighbors: vec![obs.neighbors[0], nb(0.0, 1.4, Role::Leader)],
        obstacles: vec![],
        leader_heading: None,
        failed: vec![true, false],
    };
    assert!(none(Role::Follower, &holding, &open, &p));
    assert!(none(Role::Leader, &holding, &obs, &p));
    // Not a pocket: the stopped robot directly west, 1.2 m = r_s + r_so from the wall's
    // surface, leaves room for a robot between them.
    let roomy = Observation {
        neighbors: vec![nb(-0.8, 0.0, Role::Follower)],
        ..obs.clone()
    };
    assert!(none(Role::Follower, &holding, &roomy, &p));
    let off = ModelParams {
        failed_detour: 0.0,
        ..p
    };
    assert!(none(Role::Follower, &holding, &obs, &off));
}

/// A chain of stopped robots 0.8 m apart (no room between them) with no wall near: a
/// follower pressed against the chain's first robot, in its deadlock response, goes round
/// it away from the second, out of the pocket; with the two 1.65 m apart (room for a robot
/// between them) it does not.
#[test]
fn a_follower_pinned_at_a_chain_of_stopped_robots_goes_round_its_end() {
    let p = ModelParams::default();
    let path = along(Vec2::new(0.0, 8.0), Vec2::new(12.0, 8.0), &p);
    let position = Vec2::new(2.5, 8.4);
    // The nearest stopped robot 0.8 m east-south-east, the next 0.8 m north-east of it.
    let first = Vec2::new(0.62, -0.5) * (0.8 / Vec2::new(0.62, -0.5).norm());
    let second = first + Vec2::new(0.19, 0.78) * (0.8 / Vec2::new(0.19, 0.78).norm());
    let chain = |second: Vec2| Observation {
        neighbors: vec![
            nb(first.x, first.y, Role::Follower),
            nb(second.x, second.y, Role::Follower),
        ],
        obstacles: vec![],
        leader_heading: None,
        failed: vec![true, true],
    };
    let holding = Memory {
        hold: 1.0,
        ..Memory::default()
    };
    let nominal = Vec2::new(3.0, 0.0); // along the path, into the chain
    let (u, m) = detour(
        nominal,
        Role::Follower,
        position,
        0.0,
        &holding,
        &chain(second),
        &path,
        &p,
    );
    let u = u.expect("pinned at a chain: a detour");
    let blocker = (second - first) * (1.0 / (second - first).norm());
    assert!(
        u.dot(blocker) < 0.0,
        "away from the chain's next robot: {u:?}"
    );
    assert!(m.detour != 0.0);
    // The second one in contact too but on the far side, 1.65 m from the first: room for a
    // robot between them, not a pocket (with a guide in view, the leader 1.4 m north-west, so
    // that the follower is not lost either).
    let far = first * (-0.85 / 0.8);
    let mut guided = chain(far);
    guided.neighbors.push(nb(-1.0, 1.0, Role::Leader));
    guided.failed.push(false);
    assert!(
        follower_detour(nominal, position, &holding, &guided, &path, &p)
            .0
            .is_none()
    );
}

/// A follower in a notch between two stopped robots, both at r_s and 1.52 m apart (no room
/// between them), on a detour: on either side, the tangent round the nearest one would point
/// into the other. The detour goes round the one whose tangent leaves both, out of the notch.
#[test]
fn a_detour_in_a_notch_between_two_stopped_robots_leads_out_of_it() {
    let p = ModelParams::default();
    let path = along(Vec2::new(5.0, 8.0), Vec2::new(12.0, 8.0), &p);
    let position = Vec2::new(4.74, 8.21);
    let a = Vec2::new(0.04, -0.8) * (0.8 / Vec2::new(0.04, -0.8).norm());
    let b = Vec2::new(0.45, 0.66) * (0.8 / Vec2::new(0.45, 0.66).norm());
    let obs = Observation {
        neighbors: vec![nb(a.x, a.y, Role::Follower), nb(b.x, b.y, Role::Follower)],
        obstacles: vec![],
        leader_heading: None,
        failed: vec![true, true],
    };
    let nominal = Vec2::new(3.0, 0.0);
    for side in [1.0, -1.0] {
        let on = Memory {
            detour: side,
            detour_from: path.path.nearest_arc_length(position),
            ..Memory::default()
        };
        let (u, m) = follower_detour(nominal, position, &on, &obs, &path, &p);
        let u = u.expect("the detour goes on");
        for c in [a, b] {
            assert!(u.dot(c) <= 1e-9, "side {side}: {u:?} points into {c:?}");
        }
        assert!(u.norm() > 0.5 * p.k_p, "{u:?}");
        assert!(m.detour == 1.0 || m.detour == -1.0);
    }
}

/// A lost follower (no guide in view) whose path pull runs into a stopped robot on the path
/// ahead, 0.9 m away, with the pull balanced by that robot's spacing force: pressed (counted
/// as blocked while still), and in its deadlock response it goes round; not with a guide in
/// view, a stopped robot behind it, or an obstacle in view (only a pocket starts a detour
/// there).
#[test]
fn a_lost_follower_held_behind_a_stopped_robot_goes_round_it() {
    let p = ModelParams::default();
    let path = along(Vec2::new(0.0, 8.0), Vec2::new(12.0, 8.0), &p);
    let position = Vec2::new(5.0, 8.05);
    let ahead = Observation {
        neighbors: vec![nb(0.9, -0.05, Role::Follower)],
        obstacles: vec![],
        leader_heading: None,
        failed: vec![true],
    };
    assert!(pressed_by_path(position, 0.0, &ahead, &path, &p));
    let mut guided = ahead.clone();
    guided.neighbors.push(nb(-1.0, 1.0, Role::Leader));
    guided.failed.push(false);
    assert!(!pressed_by_path(position, 0.0, &guided, &path, &p));
    let behind = Observation {
        neighbors: vec![nb(-0.9, 0.0, Role::Follower)],
        ..ahead.clone()
    };
    assert!(!pressed_by_path(position, 0.0, &behind, &path, &p));
    // Still, with a nominal input near zero: the deadlock response starts after the dwell when
    // pressed, never otherwise.
    let still = [Vec2::new(0.01, 0.0), Vec2::new(0.01, 0.0), Vec2::ZERO];
    let mut m = Memory::default();
    let mut unpressed = Memory::default();
    let periods = (p.deadlock_dwell / p.control_period).ceil() as usize + 1;
    for _ in 0..periods {
        m = deadlock_memory(&m, still, false, true, true, &p);
        unpressed = deadlock_memory(&unpressed, still, false, true, false, &p);
    }
    assert!(m.hold > 0.0 && unpressed.hold == 0.0);
    // Its detour goes round the stopped robot on the side the pull slides to (the pull aims at
    // the path, south of the line to the stopped robot: clockwise, south), and not while a
    // guide is in view.
    let holding = Memory {
        hold: 1.0,
        ..Memory::default()
    };
    let nominal = Vec2::new(0.05, 0.0);
    let (u, md) = follower_detour(nominal, position, &holding, &ahead, &path, &p);
    let u = u.expect("a lost follower held behind a stopped robot detours");
    assert!(
        u.y < 0.0 && u.dot(ahead.neighbors[0].rel_position).abs() <= 0.05 * u.norm(),
        "{u:?}"
    );
    assert_ne!(md.detour, 0.0);
    assert!(
        follower_detour(nominal, position, &holding, &guided, &path, &p)
            .0
            .is_none()
    );
    let walled = Observation {
        obstacles: vec![ObstacleObs {
            rel_point: Vec2::new(0.0, -1.2),
            distance: 1.2,
            normal: Vec2::new(0.0, 1.0),
            inv_rho: 0.0,
        }],
        ..ahead.clone()
    };
    assert!(
        follower_detour(nominal, position, &holding, &walled, &path, &p)
            .0
            .is_none()
    );
    // Past where it began along the path but its nominal input still pointing into the
    // stopped robot in contact (0.85 m): the detour goes on; once the nominal input leaves it,
    // the detour ends.
    let ahead = Observation {
        neighbors: vec![nb(0.85, -0.05, Role::Follower)],
        ..ahead.clone()
    };
    let past = Memory {
        detour_from: md.detour_from - DETOUR_PAST - 1e-3,
        ..md
    };
    let (on, _) = follower_detour(Vec2::new(3.0, 0.0), position, &past, &ahead, &path, &p);
    assert!(on.is_some());
    let (off, m_off) = follower_detour(Vec2::new(0.0, 3.0), position, &past, &ahead, &path, &p);
    assert!(off.is_none() && m_off.detour == 0.0);
}

#[test]
fn shares_of_a_pair_add_up_to_one() {
    let mut p = ModelParams::default();
    for w in [0.0, 0.3, 0.5, 0.8, 1.0] {
        p.leader_share = w;
        for a in [Role::Leader, Role::Follower] {
            for b in [Role::Leader, Role::Follower] {
                if a == Role::Leader && b == Role::Leader {
                    continue; // one leader
                }
                assert_eq!(pair_share(a, b, &p) + pair_share(b, a, &p), 1.0);
            }
        }
    }
}

#[test]
fn yield_points_out_of_the_corridor() {
    let p = ModelParams::default();
    let e = Vec2::new(1.0, 0.0);
    // I am 1 m ahead of the leader, 0.3 m to its left: the leader is at (−1, −0.3) from me.
    let obs = Observation {
        neighbors: vec![nb(-1.0, -0.3, Role::Leader)],
        obstacles: vec![],
        leader_heading: Some(e),
        failed: vec![],
    };
    let f = yield_force(&obs, &p);
    assert!(f.y > 0.0 && f.x > 0.0, "{f:?}");
    let expect = p.k_y * (1.0 - 0.3 / p.yield_width);
    assert!((f.norm() - expect).abs() < 1e-12);
    // Mirrored: to the right.
    let obs_r = Observation {
        neighbors: vec![nb(-1.0, 0.3, Role::Leader)],
        ..obs.clone()
    };
    assert!(yield_force(&obs_r, &p).y < 0.0);
    // Behind the leader, beside its corridor, or without a heading: nothing.
    for (x, y, h) in [
        (1.0, 0.0, Some(e)),
        (-0.5, -1.65, Some(e)),
        (-1.0, 0.0, None),
    ] {
        let o = Observation {
            neighbors: vec![nb(x, y, Role::Leader)],
            obstacles: vec![],
            leader_heading: h,
            failed: vec![],
        };
        assert_eq!(yield_force(&o, &p), Vec2::ZERO);
    }
    // Exactly on the line: to the left (one handedness for everyone).
    let o = Observation {
        neighbors: vec![nb(-1.0, 0.0, Role::Leader)],
        obstacles: vec![],
        leader_heading: Some(e),
        failed: vec![],
    };
    assert!(yield_force(&o, &p).y > 0.0);
}

#[test]
fn queue_point_is_behind_the_leader() {
    let p = ModelParams::default();
    let e = Vec2::new(1.0, 0.0);
    // The leader 1 m to my left (+y), heading +x, with a higher phase: I am drawn to
    // (−queue_distance, 1), i.e. backwards as well as towards it.
    let mut l = nb(0.0, 1.0, Role::Leader);
    l.phase = 1.0;
    let obs = Observation {
        neighbors: vec![l],
        obstacles: vec![],
        leader_heading: Some(e),
        failed: vec![],
    };
    let f = queued_phase_gradient(0.0, &obs, &p);
    let expect = Vec2::new(-p.queue_distance, 1.0).try_unit(0.0).unwrap() * p.k_p;
    assert!((f - expect).norm() < 1e-12, "{f:?}");
    // Without a heading, Eq. (9).
    let plain = Observation {
        leader_heading: None,
        ..obs
    };
    assert_eq!(
        queued_phase_gradient(0.0, &plain, &p),
        crate::forces::phase_gradient_force(0.0, &plain.neighbors, &p)
    );
}

#[test]
fn detector_dwells_then_holds_then_releases() {
    let p = ModelParams::default();
    let mut m = Memory::default();
    let steps_to_trigger = (p.deadlock_dwell / p.control_period).round() as usize;
    for k in 0..steps_to_trigger {
        assert_eq!(m.hold, 0.0, "step {k}");
        m = next_memory(&m, true, &p);
    }
    assert_eq!(m.hold, p.deadlock_hold);
    let u = Vec2::new(2.0, 0.0);
    let p0 = ModelParams {
        deadlock_noise: 0.0,
        ..p
    };
    let (turned, _) = symmetry_break(u, &m, &p0);
    assert!(turned.y < 0.0, "turned right: {turned:?}");
    assert!((turned.norm() - 2.0).abs() < 1e-12);
    // A break in the blockage resets the dwell.
    let mut m2 = Memory::default();
    m2 = next_memory(&m2, true, &p);
    m2 = next_memory(&m2, false, &p);
    assert_eq!((m2.stuck, m2.hold), (0.0, 0.0));
    // The hold counts down to 0.
    for _ in 0..((p.deadlock_hold / p.control_period).round() as usize) {
        m = next_memory(&m, true, &p);
    }
    assert!(m.hold <= 1e-9, "{m:?}");
    assert_eq!(symmetry_break(u, &Memory::default(), &p).0, u);
}

#[test]
fn blocked_needs_slow_large_and_cancelled() {
    let p = ModelParams::default();
    let u_hat = Vec2::new(3.0, 0.0);
    assert!(is_blocked(u_hat, Vec2::new(0.1, 0.0), Vec2::ZERO, &p));
    assert!(!is_blocked(u_hat, Vec2::new(2.0, 0.0), Vec2::ZERO, &p));
    assert!(!is_blocked(u_hat, Vec2::ZERO, Vec2::new(0.1, 0.0), &p));
    assert!(!is_blocked(Vec2::new(0.1, 0.0), Vec2::ZERO, Vec2::ZERO, &p));
}

#[test]
fn deadlock_averages_follow_a_first_order_filter() {
    let p = ModelParams::default();
    let a = p.control_period / DEADLOCK_FILTER;
    let (nominal, u, v) = (
        Vec2::new(2.0, -1.0),
        Vec2::new(0.5, 0.25),
        Vec2::new(-0.01, 0.02),
    );
    let mut m = Memory::default();
    for k in 1..=200 {
        m = filter_for_deadlock(&m, nominal, u, v, &p);
        // Closed form of x_k = x_{k-1} + a (c - x_{k-1}) from 0: c (1 - (1 - a)^k).
        let share = 1.0 - (1.0 - a).powi(k);
        for (got, want) in [
            (m.mean_nominal, nominal),
            (m.mean_input, u),
            (m.mean_velocity, v),
        ] {
            assert!(
                (got - want * share).norm() < 1e-12,
                "step {k}: {got:?} vs {want:?}·{share}"
            );
        }
    }
    // The rest of the memory is untouched.
    let seeded = Memory::seeded(7, Vec2::new(1.0, 2.0));
    let f = filter_for_deadlock(&seeded, nominal, u, v, &p);
    assert_eq!(
        (f.rng, f.stuck, f.hold, f.detour),
        (seeded.rng, seeded.stuck, seeded.hold, seeded.detour)
    );
}

/// A robot jittering in place under noise (its input let through in two periods, turned back
/// in the third, its speed above `deadlock_speed` every third period): the instantaneous test
/// (noise-free, or under noise with no failed neighbour in view) never starts the deadlock
/// response; under noise with a failed neighbour in view the averaged test starts it within the
/// dwell plus a few filter time constants. A robot that advances is never blocked.
#[test]
fn jitter_in_place_beside_a_stopped_robot_is_blocked_on_the_averages() {
    let p = ModelParams::default();
    let nominal = Vec2::new(1.0, 0.1);
    let periods = (20.0 / p.control_period) as usize;
    let signal = |k: usize| {
        let u = if k % 3 == 2 { nominal * -2.0 } else { nominal };
        let speed = if k % 3 == 0 {
            2.0 * p.deadlock_speed
        } else {
            0.0
        };
        let v = Vec2::new(if k % 2 == 0 { speed } else { -speed }, 0.0);
        (u, v)
    };
    for (noisy, failed_in_view, starts) in [
        (false, false, false),
        (false, true, false),
        (true, false, false),
        (true, true, true),
    ] {
        let mut m = Memory::default();
        let mut started = None;
        for k in 0..periods {
            let (u, v) = signal(k);
            m = deadlock_memory(&m, [nominal, u, v], noisy, failed_in_view, false, &p);
            if m.hold > 0.0 && started.is_none() {
                started = Some(k as f64 * p.control_period);
            }
            if !noisy {
                assert_eq!(m.mean_input, Vec2::ZERO, "no averages noise-free");
            }
        }
        match started {
            Some(t) => {
                assert!(
                    starts,
                    "noisy {noisy}, failed {failed_in_view}: started at {t} s"
                );
                assert!(
                    t <= p.deadlock_dwell + 5.0 * DEADLOCK_FILTER,
                    "started at {t} s"
                );
            }
            None => assert!(
                !starts,
                "noisy {noisy}, failed {failed_in_view}: never started"
            ),
        }
        let mut moving = Memory::default();
        for _ in 0..periods {
            let v = Vec2::new(0.05, 0.0);
            moving = deadlock_memory(
                &moving,
                [nominal, nominal, v],
                noisy,
                failed_in_view,
                false,
                &p,
            );
            assert_eq!(moving.hold, 0.0);
        }
    }
}

/// The rules beside stopped robots read the observation as a set: shuffling the neighbours
/// (with their failure flags) leaves the detour, its memory and the pressed test unchanged,
/// for a follower in a notch, one held behind a stopped robot and one pinned at a wall.
#[test]
fn the_rules_beside_stopped_robots_do_not_depend_on_the_neighbour_order() {
    let p = ModelParams::default();
    let path = along(Vec2::new(0.0, 8.0), Vec2::new(12.0, 8.0), &p);
    let wall = ObstacleObs {
        rel_point: Vec2::new(0.4, 0.0),
        distance: 0.4,
        normal: Vec2::new(-1.0, 0.0),
        inv_rho: 0.0,
    };
    // Each case: neighbours as (x, y, failed), and the obstacles in view.
    type Case = (Vec<(f64, f64, bool)>, Vec<ObstacleObs>);
    let cases: [Case; 3] = [
        (
            vec![(0.04, -0.8, true), (0.47, 0.65, true), (-1.2, 0.3, false)],
            vec![],
        ),
        (
            vec![(0.9, -0.05, true), (-1.3, 0.2, false), (0.2, 1.45, true)],
            vec![],
        ),
        (
            vec![(-0.73, -0.33, true), (-0.2, 0.9, false), (0.1, -1.3, true)],
            vec![wall],
        ),
    ];
    let position = Vec2::new(5.0, 8.05);
    for (k, (neighbors, obstacles)) in cases.iter().enumerate() {
        let obs_of = |order: &[usize]| Observation {
            neighbors: order
                .iter()
                .map(|&j| nb(neighbors[j].0, neighbors[j].1, Role::Follower))
                .collect(),
            obstacles: obstacles.clone(),
            leader_heading: None,
            failed: order.iter().map(|&j| neighbors[j].2).collect(),
        };
        let base = obs_of(&[0, 1, 2]);
        for order in [[1, 0, 2], [2, 1, 0], [1, 2, 0]] {
            let shuffled = obs_of(&order);
            for memory in [
                Memory {
                    hold: 1.0,
                    ..Memory::default()
                },
                Memory {
                    detour: 1.0,
                    detour_from: 5.0,
                    ..Memory::default()
                },
                Memory {
                    detour: -1.0,
                    detour_from: 5.0,
                    ..Memory::default()
                },
            ] {
                let nominal = Vec2::new(3.0, -0.2);
                let a = follower_detour(nominal, position, &memory, &base, &path, &p);
                let b = follower_detour(nominal, position, &memory, &shuffled, &path, &p);
                assert_eq!(a, b, "case {k}, order {order:?}, memory {memory:?}");
            }
            assert_eq!(
                pressed_by_path(position, 0.0, &base, &path, &p),
                pressed_by_path(position, 0.0, &shuffled, &path, &p),
                "case {k}"
            );
        }
    }
}
