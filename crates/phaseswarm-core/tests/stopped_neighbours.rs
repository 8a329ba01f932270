//! Followers beside stopped robots, end to end (`cbf-robust`): a follower that nothing but its
//! own path pull drives comes to rest behind a stopped robot on its path, or in the notch
//! between two stopped robots, unless the robust rules take it round (docs/robust-methods.md §8).
//! Each run keeps r_s to the stopped robots at every step.

use phaseswarm_core::faults::{FailureFaults, FailureKind, Faults};
use phaseswarm_core::scenario::narrow_passage;
use phaseswarm_core::{Method, Scenario, Simulation, StepOutcome, Vec2};

/// The narrow passage with the leader at (6, 8), far ahead (beyond r_v) of a follower that
/// starts at `follower`, and the robots at `stopped` stopped from the start.
fn scene(follower: Vec2, stopped: &[Vec2]) -> Scenario {
    let mut robots = vec![Vec2::new(6.0, 8.0)];
    robots.extend_from_slice(stopped);
    robots.push(follower);
    Scenario {
        method: Method::CbfRobust,
        robots,
        leader: 0,
        duration: 90.0,
        faults: Faults {
            failures: FailureFaults {
                mode: FailureKind::Stop,
                time: Some(0.0),
                robots: (1..=stopped.len()).collect(),
                ..FailureFaults::default()
            },
            ..Faults::default()
        },
        ..narrow_passage()
    }
}

/// When the follower (the last robot) first gets past `x_past`, if it does; r_s to every
/// stopped robot checked at every step.
fn time_past(s: &Scenario, x_past: f64) -> Option<f64> {
    let mut sim = Simulation::new(s).expect("valid scenario");
    let me = s.robots.len() - 1;
    let r_s = s.params.safety_distance;
    loop {
        let x = sim.positions().to_vec();
        for j in 1..me {
            let d = x[me].distance(x[j]);
            assert!(
                d >= r_s - 1e-6,
                "step {}: {d} m from stopped robot {j}",
                sim.step_index()
            );
        }
        if x[me].x > x_past {
            return Some(sim.step_index() as f64 * s.params.control_period);
        }
        if sim.step(&mut ()) == StepOutcome::Finished {
            return None;
        }
    }
}

/// Lost (the leader is out of sight, a stopped robot has no phase), the follower's path pull
/// points straight at a stopped robot on the path; the pull and the stopped robot's Eq. (4)
/// force balance, and without the rules beside stopped robots it stays there.
#[test]
fn a_lost_follower_behind_a_stopped_robot_gets_past_it() {
    let s = scene(Vec2::new(3.0, 8.0), &[Vec2::new(4.0, 8.0)]);
    let t = time_past(&s, 4.8);
    assert!(
        t.is_some_and(|t| t < 60.0),
        "past the stopped robot at {t:?} s"
    );
}

/// Pulled into the notch between two stopped robots 1.5 m apart (no room between them), the
/// follower goes round the one whose tangent leads out of the notch.
#[test]
fn a_follower_in_a_notch_between_two_stopped_robots_gets_out_and_past() {
    let s = scene(
        Vec2::new(3.0, 8.0),
        &[Vec2::new(4.0, 7.25), Vec2::new(4.0, 8.75)],
    );
    let t = time_past(&s, 4.8);
    assert!(
        t.is_some_and(|t| t < 80.0),
        "past the stopped robots at {t:?} s"
    );
}
