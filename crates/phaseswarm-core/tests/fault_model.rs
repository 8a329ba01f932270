//! The recipe "adding a fault model" of ARCHITECTURE.md, walked with a toy model written
//! outside the crate: a [`FaultModel`] is its values, its keys and its hooks, and the defaults
//! of the hooks it does not need do nothing.

use phaseswarm_core::Simulation;
use phaseswarm_core::faults::{
    DecisionOverride, FaultKey, FaultKind, FaultModel, FaultReport, FaultTally, FaultValue,
    Presence, ReportEnd, RunSetup, Seen, StepFacts,
};
use phaseswarm_core::geometry::Vec2;
use phaseswarm_core::observation::Observation;
use phaseswarm_core::scenario::narrow_passage;

/// `[faults.blind]`: robot `robot` sees no obstacle from step `from` on.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Blind {
    robot: Option<usize>,
    from: usize,
}

impl FaultModel for Blind {
    const TABLE: &'static str = "blind";
    const KEYS: &'static [FaultKey] = &[
        FaultKey {
            key: "blind.robot",
            kind: FaultKind::Whole,
            unit: "-",
            meaning: "the robot that sees no obstacle",
        },
        FaultKey {
            key: "blind.from",
            kind: FaultKind::Whole,
            unit: "periods",
            meaning: "from this step on",
        },
    ];
    const COLUMNS: &'static [&'static str] = &["blind_steps"];
    /// The step it goes blind from.
    type State = usize;

    fn is_on(&self) -> bool {
        self.robot.is_some()
    }

    fn set(&mut self, key: &str, value: &FaultValue) -> Result<(), String> {
        let whole = match value {
            FaultValue::Number(x) if x.fract() == 0.0 && *x >= 0.0 => *x as usize,
            v => return Err(format!("expected an integer, got {}", v.describe())),
        };
        match key {
            "robot" => self.robot = Some(whole),
            "from" => self.from = whole,
            _ => return Err(format!("unknown key `{key}`")),
        }
        Ok(())
    }

    fn check(&self) -> Result<(), (&'static str, String)> {
        Ok(())
    }

    fn start(&self, _run: &RunSetup<'_>) -> Option<usize> {
        self.is_on().then_some(self.from)
    }

    fn observe(&self, from: &usize, seen: &mut Seen<'_>) {
        if Some(seen.robot) == self.robot && seen.at.step >= *from {
            seen.observation.obstacles.clear();
        }
    }

    fn report(&self, from: &usize, end: &ReportEnd<'_>, out: &mut FaultReport) {
        // A real model adds its field to `FaultReport`; the toy reuses one.
        out.robots_failed = end.steps.saturating_sub(*from);
    }
}

#[test]
fn a_model_outside_the_crate_plugs_into_the_hooks() {
    let mut blind = Blind::default();
    assert!(!blind.is_on());
    for (k, v) in [("robot", 3.0), ("from", 2.0)] {
        blind.set(k, &FaultValue::Number(v)).unwrap();
    }
    let e = blind.set("robot", &FaultValue::Bool(true)).unwrap_err();
    assert_eq!(e, "expected an integer, got the boolean true");
    assert_eq!(Blind::KEYS.len(), 2);

    let s = narrow_passage();
    let sim = Simulation::new(&s).unwrap();
    let run = RunSetup {
        seed: s.seed,
        robots: s.robots.len(),
        leader: s.leader,
        params: &s.params,
        integrator: s.integrator,
    };
    let state = blind.start(&run).expect("on");
    let mut tally = FaultTally::default();
    let mut neighbors = Vec::new();
    // The robot nearest an obstacle, so that it sees one.
    let i = (0..s.robots.len())
        .find(|&i| {
            let mut o = Observation::default();
            sim.observe(i, &mut o);
            !o.obstacles.is_empty()
        })
        .expect("a robot sees an obstacle");
    blind.robot = Some(i);
    for step in 0..4 {
        let at = StepFacts {
            step,
            seed: s.seed,
            fail_step: &[],
            leader: s.leader,
            leader_heading: Vec2::new(1.0, 0.0),
            method: s.method,
            params: &s.params,
            phase_shift: None,
            numerics: s.numerics,
        };
        let mut obs = Observation::default();
        sim.observe(i, &mut obs);
        let mut seen = Seen {
            at: &at,
            robot: i,
            observation: &mut obs,
            neighbors: &mut neighbors,
            tally: &mut tally,
        };
        blind.observe(&state, &mut seen);
        assert_eq!(obs.obstacles.is_empty(), step >= 2, "step {step}");
        // The hooks it does not define keep their defaults.
        assert_eq!(blind.decision(&state, step, i), DecisionOverride::Keep);
        assert_eq!(blind.presence(&state, step, i), Presence::Running);
        let mut u = Vec2::new(1.0, 2.0);
        blind.actuate(&state, step, i, &mut u);
        assert_eq!(u, Vec2::new(1.0, 2.0));
    }
    let end = ReportEnd {
        steps: 10,
        control_period: s.params.control_period,
        tally: &tally,
    };
    let mut r = FaultReport::default();
    blind.report(&state, &end, &mut r);
    assert_eq!(r.robots_failed, 8);
}
