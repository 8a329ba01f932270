//! The flow through the gate, end to end: the simulator's crossing times against an independent
//! count from every recorded frame, and the flow and bound against their definitions.

use phaseswarm_core::gate::{Gate, steady_flow};
use phaseswarm_core::scenario::{narrow_passage, scenes};
use phaseswarm_core::{Method, Recorder, Simulation, Vec2};

/// Crossing times of the paper's gap (x = 8.5, y within the gap) from frames recorded at every
/// step: the first step whose robot is east of the wall's face while the step before was west of
/// it or on it, at a height inside the gap.
fn oracle(frames: &[phaseswarm_core::Frame], g0: f64, g1: f64) -> Vec<Option<f64>> {
    let n = frames[0].robots.len();
    (0..n)
        .map(|i| {
            frames.windows(2).find_map(|w| {
                let (p, q) = (w[0].robots[i].position, w[1].robots[i].position);
                let crossing = p.x <= 8.5 && q.x > 8.5;
                let y = p.y + (q.y - p.y) * (8.5 - p.x) / (q.x - p.x);
                (crossing && (g0..=g1).contains(&y)).then_some(w[1].t)
            })
        })
        .collect()
}

#[test]
fn crossing_times_match_a_count_from_the_frames() {
    for method in [Method::Forces, Method::CbfRobust] {
        let mut s = narrow_passage().jittered(0.1, 3).unwrap();
        s.method = method;
        s.output_every = 1;
        let mut sim = Simulation::new(&s).unwrap();
        let mut rec = Recorder::new(true);
        sim.run(&mut rec);
        let flow = sim.gate_flow().expect("the built-in passage has a gate");
        let want = oracle(&rec.frames, 6.75, 9.25);
        assert_eq!(flow.crossing_times, want, "{method}");
        assert_eq!(flow.crossed, 20, "{method}: every robot passes");
        let times: Vec<f64> = want.iter().flatten().copied().collect();
        assert_eq!(flow.flow, steady_flow(&times));
        assert_eq!(flow.lanes, 3);
        let speed = flow.speed.unwrap();
        assert!(speed > 0.0 && speed < 1.0, "{speed}");
        assert_eq!(flow.bound, Some(3.0 * speed / 0.8));
        // Robots leave a 3-lane gap no faster than the lanes allow, and not absurdly slower.
        let e = flow.efficiency().unwrap();
        assert!(e > 0.2 && e < 1.2, "{method}: efficiency {e}");
    }
}

#[test]
fn the_grown_passage_has_its_gate_at_the_wall_and_others_have_none() {
    let s = scenes::passage(150, 2.5).unwrap();
    let g = s.gate.expect("a gate");
    assert_eq!(g.width(), 2.5);
    let wall = s
        .obstacles
        .iter()
        .filter_map(|o| match o {
            phaseswarm_core::Obstacle::Rect { max, .. } => Some(max.x),
            _ => None,
        })
        .fold(f64::NEG_INFINITY, f64::max);
    assert_eq!(g.from.x, wall);
    assert_eq!(g.to.x, wall);
    assert!(scenes::scaled_passage(100).gate.is_none());
    let mut bad = narrow_passage();
    bad.gate = Some(Gate::new(Vec2::new(1.0, 1.0), Vec2::new(1.0, 1.0)));
    assert_eq!(bad.validate().unwrap_err().key, "gate.to");
    assert!(Simulation::new(&bad).is_err());
    let mut none = narrow_passage();
    none.gate = None;
    let mut sim = Simulation::new(&none).unwrap();
    sim.run(&mut ());
    assert!(sim.gate_flow().is_none());
}

#[test]
fn the_gate_changes_no_run() {
    let s = narrow_passage().jittered(0.1, 5).unwrap();
    let mut without = s.clone();
    without.gate = None;
    let a = Simulation::new(&s).unwrap().run(&mut ());
    let b = Simulation::new(&without).unwrap().run(&mut ());
    assert_eq!(a, b);
}
