//! Discrete-time safety of the CBF pipeline (Eq. 11–15, and the obstacle CBF) under the exact
//! zero-order hold of Eq. (1).
//!
//! The continuous-time CBF guarantee (Eq. 7 ⇒ forward invariance of `h ≥ 0`) assumes the
//! constraint holds at every instant; here the input is decided at the sampling instants
//! `t_k = k Tc` only and held in between, exactly as [`Simulation`](phaseswarm_core::Simulation)
//! does. So these tests check what the simulator can actually promise:
//!
//! * **two robots** under the robot CBF of Eq. (13), both deciding with the real
//!   [`Controller::decide`] from the *same* snapshot (sensed by [`SensorModel::observe`]) and
//!   integrated with the real [`Discretization`], from random safe starts, random velocities up
//!   to 1 m/s and random nominal inputs of up to 40 N pushing them together: Eq. (11)'s
//!   `h(q) ≥ −1e-9` at every step and `‖x_ij‖ ≥ r_s − 1e-6`, both at the sampling instants and in
//!   between them (the exact ZOH solution evaluated at ten sub-instants per period);
//! * **one robot driven into an obstacle** (segment, rectangle, circle, polygon, a corner of two
//!   segments, a corridor) under the obstacle CBF: `h_o ≥ −1e-9` and clearance `≥ r_so − 1e-6`.
//!
//! The nominal input is passed through `decide`'s `perturbation` argument (added to a
//! follower's û) with `k_F = k_P = 0`, so that û is exactly the adversarial push; a second
//! family keeps Table 1's `k_F`, `k_P` and adds the push on top.
//!
//! Besides the pass/fail bounds, every family asserts that it is not vacuous: the CBF must bind
//! (the decided input differs from the nominal one) in most cases, and the closest approach must
//! come within a few millimetres of the safety distance.
//!
//! **Known violation.** Random starts are at least 5 cm inside the safe set. A start *at* a
//! contact while sliding (h = 0, ρ̇ = 0, relative tangential speed v_t) loses about
//! `0.4 v_t² Tc² / r_s` (0.2 mm at 1 m/s) in the next two periods, because Eq. (13) is imposed at
//! the sampling instants only: see
//! [`sliding::sliding_contact_sampling_error_is_second_order_and_bounded`] (which bounds it) and
//! the ignored [`sliding::sliding_contact_keeps_r_s`] (which reproduces it).
//!
//! Two sweeps measure the worst `h` for the cruder readings and settings the code offers
//! (printed with `--nocapture`) and assert where safety holds and where it breaks: forward
//! Euler (safe), `ObstacleCbf::FixedPoint` (unsafe at every shape: up to ~5 cm inside r_so on
//! flat walls), and larger γ (the obstacle CBF breaks at flat faces from γ ≈ 25, the pair CBF at
//! γ = 50).
//!
//! This file holds the shared setup and the runs (the two-robot cases, the obstacle worlds and
//! cases); the tests are in `cbf_safety/`: two robots (`pair.rs`), the crowd (`crowd.rs`), one
//! robot and obstacles (`obstacles.rs`), the other readings and settings (`settings.rs`) and the
//! sliding contact (`sliding.rs`).

use phaseswarm_core::cbf::{obstacle_barrier, robot_barrier};
use phaseswarm_core::dynamics::Discretization;
use phaseswarm_core::obstacles::Obstacle;
use phaseswarm_core::qp::HalfPlane;
use phaseswarm_core::record::QpTag;
use phaseswarm_core::sense::{Observation, ObstacleObs, SensorModel, Snapshot};
use phaseswarm_core::{Integrator, Method, ModelParams, Numerics, ObstacleCbf, Vec2};
use std::f64::consts::PI;

mod common;
use common::{Rng, follower, follower_controller};

#[path = "cbf_safety/crowd.rs"]
mod crowd;
#[path = "cbf_safety/obstacles.rs"]
mod obstacles;
#[path = "cbf_safety/pair.rs"]
mod pair;
#[path = "cbf_safety/settings.rs"]
mod settings;
#[path = "cbf_safety/sliding.rs"]
mod sliding;

/// Tolerance on the barrier values (Eq. 11 and the obstacle barrier).
const H_TOL: f64 = 1e-9;
/// Tolerance on distances.
const D_TOL: f64 = 1e-6;
/// Steps per case (10 s of simulated time).
const STEPS: usize = 500;
/// Sub-instants per control period at which the continuous trajectory is checked.
const SUB: usize = 10;

fn sub_discretization(p: &ModelParams, integrator: Integrator) -> Discretization {
    let sub = ModelParams {
        control_period: p.control_period / SUB as f64,
        ..*p
    };
    Discretization::new(&sub, integrator)
}

/// The sensor of these tests (within r_v, no phase shift, exact numerics) and the
/// discretizations of `integrator` at the control period and at its `SUB` sub-steps.
fn sensing(
    p: &ModelParams,
    integrator: Integrator,
) -> (SensorModel, Discretization, Discretization) {
    let sensor = SensorModel {
        visible_range: p.visible_range,
        phase_shift: None,
        numerics: Numerics::Exact,
    };
    let disc = Discretization::new(p, integrator);
    (sensor, disc, sub_discretization(p, integrator))
}

/// The robots at `positions` with `velocities` and `phases` among `obstacles`, with no leader:
/// every robot a follower.
fn leaderless<'a>(
    positions: &'a [Vec2],
    velocities: &'a [Vec2],
    phases: &'a [f64],
    obstacles: &'a [Obstacle],
) -> Snapshot<'a> {
    Snapshot {
        positions,
        velocities,
        phases,
        leader: usize::MAX,
        leader_heading: Vec2::new(1.0, 0.0),
        obstacles,
    }
}

fn v2(v: Vec2) -> String {
    format!("Vec2::new({:?}, {:?})", v.x, v.y)
}

// ---------------------------------------------------------------------------------------------
// Two robots.
// ---------------------------------------------------------------------------------------------

/// A two-robot case: start state, and per robot the push magnitude (N) and its angle (rad)
/// from the direction towards the other robot.
#[derive(Debug, Clone)]
struct PairCase {
    x: [Vec2; 2],
    v: [Vec2; 2],
    push: [f64; 2],
    angle: [f64; 2],
}

impl PairCase {
    fn random(rng: &mut Rng, r_s: f64) -> PairCase {
        let c = Vec2::new(rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0));
        let dir = rng.unit_vec();
        // At least 5 cm beyond r_s: with |ẋ_ij| ≤ 2 m/s, h(q₀) ≥ 0.05 − 2·Tc > 0.
        let dist = rng.uniform(r_s + 0.05, 2.5);
        let x = [c - dir * (dist / 2.0), c + dir * (dist / 2.0)];
        let mut v = [
            rng.unit_vec() * rng.uniform(0.0, 1.0),
            rng.unit_vec() * rng.uniform(0.0, 1.0),
        ];
        if rng.chance(0.5) {
            // Head-on: both velocities point (roughly) at the other robot.
            v[0] = dir.rotated(rng.uniform(-0.3, 0.3)) * rng.uniform(0.5, 1.0);
            v[1] = -dir.rotated(rng.uniform(-0.3, 0.3)) * rng.uniform(0.5, 1.0);
        }
        let max_angle = if rng.chance(0.5) { 0.0 } else { PI / 3.0 };
        PairCase {
            x,
            v,
            push: [rng.uniform(0.0, 40.0), rng.uniform(0.0, 40.0)],
            angle: [
                rng.uniform(-max_angle, max_angle),
                rng.uniform(-max_angle, max_angle),
            ],
        }
    }

    fn reproducer(&self, p: &ModelParams, integrator: Integrator) -> String {
        format!(
            "PairCase {{ x: [{}, {}], v: [{}, {}], push: [{:?}, {:?}], angle: [{:?}, {:?}] }} \
             with gamma = {:?}, k_f = {:?}, k_p = {:?}, integrator = {:?}",
            v2(self.x[0]),
            v2(self.x[1]),
            v2(self.v[0]),
            v2(self.v[1]),
            self.push[0],
            self.push[1],
            self.angle[0],
            self.angle[1],
            p.gamma,
            p.k_f,
            p.k_p,
            integrator
        )
    }
}

#[derive(Debug, Clone, Copy)]
struct PairRun {
    /// Smallest h(q) at the sampling instants, and its step.
    min_h: f64,
    min_h_step: usize,
    /// Smallest ‖x_ij‖ at the sampling instants.
    min_dist: f64,
    /// Smallest ‖x_ij‖ over the sub-instants of every period.
    min_dist_between: f64,
    /// Steps at which some robot's CBF row changed its input.
    binding_steps: usize,
    /// Steps at which some QP was relaxed (impossible with a single row).
    relaxed_steps: usize,
    /// ‖x_ij‖ at the last step.
    final_dist: f64,
}

fn run_pair(case: &PairCase, p: &ModelParams, integrator: Integrator, steps: usize) -> PairRun {
    run_pair_method(case, p, integrator, steps, Method::Cbf)
}

/// One robot's decision with the push `push` as its nominal input (with `k_F = k_P = 0`, what
/// Eq. (14) adds is zero): the push through [`Controller::filter`], the method's half-planes
/// and QP.
///
/// [`Controller::filter`]: phaseswarm_core::Controller::filter
fn decide_pushed(
    ctrl: &phaseswarm_core::Controller,
    own: &phaseswarm_core::OwnState,
    obs: &Observation,
    push: Vec2,
    rows: &mut Vec<HalfPlane>,
) -> phaseswarm_core::Decision {
    ctrl.filter(own, obs, push, rows)
}

/// [`run_pair`] under `method`.
fn run_pair_method(
    case: &PairCase,
    p: &ModelParams,
    integrator: Integrator,
    steps: usize,
    method: Method,
) -> PairRun {
    let ctrl = follower_controller(*p, method, ObstacleCbf::Surface);
    let (sensor, disc, sub) = sensing(p, integrator);
    let (mut x, mut v) = (case.x, case.v);
    let phases = [0.0; 2];
    let mut obs = Observation::default();
    let mut rows: Vec<HalfPlane> = Vec::new();
    let mut out = PairRun {
        min_h: f64::INFINITY,
        min_h_step: 0,
        min_dist: f64::INFINITY,
        min_dist_between: f64::INFINITY,
        binding_steps: 0,
        relaxed_steps: 0,
        final_dist: f64::NAN,
    };
    for k in 0..=steps {
        let h = robot_barrier(x[1] - x[0], v[1] - v[0], p);
        out.final_dist = x[0].distance(x[1]);
        if h < out.min_h {
            out.min_h = h;
            out.min_h_step = k;
        }
        out.min_dist = out.min_dist.min(x[0].distance(x[1]));
        if k == steps {
            break;
        }
        let snap = leaderless(&x, &v, &phases, &[]);
        let mut u = [Vec2::ZERO; 2];
        let (mut binding, mut relaxed) = (false, false);
        for i in 0..2 {
            sensor.observe(&snap, i, &mut obs);
            let towards = (x[1 - i] - x[i]) / x[0].distance(x[1]);
            let push = towards.rotated(case.angle[i]) * case.push[i];
            let d = decide_pushed(&ctrl, &follower(x[i], v[i]), &obs, push, &mut rows);
            binding |= d.input != d.nominal;
            relaxed |= d.qp == QpTag::Relaxed;
            u[i] = d.input;
        }
        out.binding_steps += usize::from(binding);
        out.relaxed_steps += usize::from(relaxed);
        // The continuous trajectory between the instants, under the held inputs.
        let (mut xs, mut vs) = (x, v);
        for _ in 0..SUB {
            for i in 0..2 {
                (xs[i], vs[i]) = sub.step(xs[i], vs[i], u[i]);
            }
            out.min_dist_between = out.min_dist_between.min(xs[0].distance(xs[1]));
        }
        for i in 0..2 {
            (x[i], v[i]) = disc.step(x[i], v[i], u[i]);
        }
    }
    out
}

#[derive(Debug, Default)]
struct PairStats {
    cases: usize,
    binding_cases: usize,
    worst_h: f64,
    worst_dist: f64,
    worst_dist_between: f64,
    worst_h_case: Option<PairCase>,
    failures: Vec<String>,
}

fn pair_family(seed: u64, cases: usize, p: &ModelParams, integrator: Integrator) -> PairStats {
    let mut rng = Rng(seed);
    let mut st = PairStats {
        worst_h: f64::INFINITY,
        worst_dist: f64::INFINITY,
        worst_dist_between: f64::INFINITY,
        ..PairStats::default()
    };
    for idx in 0..cases {
        let case = PairCase::random(&mut rng, p.safety_distance);
        assert!(
            robot_barrier(case.x[1] - case.x[0], case.v[1] - case.v[0], p) >= 0.0,
            "unsafe start"
        );
        let r = run_pair(&case, p, integrator, STEPS);
        st.cases += 1;
        st.binding_cases += usize::from(r.binding_steps > 0);
        if r.min_h < st.worst_h {
            st.worst_h = r.min_h;
            st.worst_h_case = Some(case.clone());
        }
        st.worst_dist = st.worst_dist.min(r.min_dist);
        st.worst_dist_between = st.worst_dist_between.min(r.min_dist_between);
        let bad_h = r.min_h < -H_TOL;
        let bad_d = r.min_dist < p.safety_distance - D_TOL
            || r.min_dist_between < p.safety_distance - D_TOL;
        if bad_h || bad_d || r.relaxed_steps > 0 {
            st.failures.push(format!(
                "case #{idx}: min h = {:e} at step {}, min distance {:.9} (sampled) / {:.9} (between), \
                 relaxed steps {}\n    {}",
                r.min_h,
                r.min_h_step,
                r.min_dist,
                r.min_dist_between,
                r.relaxed_steps,
                case.reproducer(p, integrator)
            ));
        }
    }
    st
}

fn assert_pair_family(name: &str, st: &PairStats, p: &ModelParams) {
    eprintln!(
        "{name}: {} cases, CBF binding in {}, worst h = {:e}, min distance {:.6} sampled / {:.6} between instants (r_s = {})",
        st.cases,
        st.binding_cases,
        st.worst_h,
        st.worst_dist,
        st.worst_dist_between,
        p.safety_distance
    );
    assert!(
        st.failures.is_empty(),
        "{name}: {} of {} cases violate h >= -{H_TOL:e} or distance >= r_s - {D_TOL:e} (or relaxed a single-row QP):\n{}",
        st.failures.len(),
        st.cases,
        st.failures
            .iter()
            .take(5)
            .cloned()
            .collect::<Vec<_>>()
            .join("\n")
    );
    // Not vacuous: the CBF must bind in most cases, and the robots must come close to r_s.
    let binding = (st.binding_cases, st.cases, 8);
    assert_not_vacuous(name, binding, (st.worst_dist, p.safety_distance, "r_s"));
}

/// A family of cases is not vacuous: the CBF bound in at least `tenths`/10 of the `cases`
/// (`binding`: bound, cases, tenths), and the closest approach came within 5 mm of the limit
/// (`approach`: closest, limit, its name).
fn assert_not_vacuous(
    name: &str,
    (bound, cases, tenths): (usize, usize, usize),
    (closest, limit, what): (f64, f64, &str),
) {
    assert!(
        bound * 10 >= cases * tenths,
        "{name}: CBF bound in only {bound} of {cases} cases"
    );
    assert!(
        closest < limit + 5e-3,
        "{name}: closest approach {closest} never came within 5 mm of {what} — the test is not pushing hard enough"
    );
}
// ---------------------------------------------------------------------------------------------
// One robot and obstacles.
// ---------------------------------------------------------------------------------------------

#[derive(Debug, Clone, Copy, PartialEq)]
enum Shape {
    Segment,
    Rect,
    Circle,
    Polygon,
    /// Two segments meeting at a right angle.
    Corner,
    /// Two parallel segments 1.2 m apart.
    Corridor,
}

const SHAPES: [Shape; 6] = [
    Shape::Segment,
    Shape::Rect,
    Shape::Circle,
    Shape::Polygon,
    Shape::Corner,
    Shape::Corridor,
];

fn world(shape: Shape) -> Vec<Obstacle> {
    let v = Vec2::new;
    let o = match shape {
        Shape::Segment => vec![Obstacle::Segment {
            a: v(-3.0, 0.0),
            b: v(3.0, 0.0),
        }],
        Shape::Rect => vec![Obstacle::Rect {
            min: v(-1.0, -0.5),
            max: v(1.0, 0.5),
        }],
        Shape::Circle => vec![Obstacle::Circle {
            center: v(0.0, 0.0),
            radius: 0.7,
        }],
        Shape::Polygon => vec![Obstacle::Polygon {
            vertices: vec![v(-1.0, -0.6), v(1.2, -0.3), v(0.2, 0.9)],
        }],
        Shape::Corner => vec![
            Obstacle::Segment {
                a: v(0.0, 0.0),
                b: v(4.0, 0.0),
            },
            Obstacle::Segment {
                a: v(0.0, 0.0),
                b: v(0.0, 4.0),
            },
        ],
        Shape::Corridor => vec![
            Obstacle::Segment {
                a: v(-5.0, -0.6),
                b: v(5.0, -0.6),
            },
            Obstacle::Segment {
                a: v(-5.0, 0.6),
                b: v(5.0, 0.6),
            },
        ],
    };
    o.into_iter()
        .map(|o| o.validated().expect("valid obstacle"))
        .collect()
}

fn clearance(obstacles: &[Obstacle], x: Vec2) -> f64 {
    obstacles
        .iter()
        .map(|o| o.nearest(x).distance)
        .fold(f64::INFINITY, f64::min)
}

/// The nearest surface point over all obstacles.
fn nearest_obs(obstacles: &[Obstacle], x: Vec2) -> ObstacleObs {
    obstacles
        .iter()
        .map(|o| ObstacleObs::from_surface(o.nearest(x), x))
        .min_by(|a, b| a.distance.total_cmp(&b.distance))
        .expect("at least one obstacle")
}

#[derive(Debug, Clone)]
struct WallCase {
    shape: Shape,
    x: Vec2,
    v: Vec2,
    push: f64,
    /// Angle of the push from the direction towards the nearest surface point.
    angle: f64,
}

impl WallCase {
    fn random(rng: &mut Rng, shape: Shape, r_so: f64) -> WallCase {
        let obstacles = world(shape);
        loop {
            let x = match shape {
                Shape::Corridor => Vec2::new(rng.uniform(-2.0, 2.0), rng.uniform(-0.15, 0.15)),
                Shape::Corner => Vec2::new(rng.uniform(-2.0, 2.5), rng.uniform(-2.0, 2.5)),
                _ => Vec2::new(rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)),
            };
            let c = clearance(&obstacles, x);
            if !(c >= r_so + 0.05 && c <= 2.0) {
                continue;
            }
            let towards = -nearest_obs(&obstacles, x).normal;
            let v = if rng.chance(0.5) {
                towards.rotated(rng.uniform(-1.0, 1.0)) * rng.uniform(0.3, 1.0)
            } else {
                rng.unit_vec() * rng.uniform(0.0, 1.0)
            };
            let max_angle = if rng.chance(0.4) { 0.0 } else { 1.3 };
            return WallCase {
                shape,
                x,
                v,
                push: rng.uniform(0.0, 40.0),
                angle: rng.uniform(-max_angle, max_angle),
            };
        }
    }

    fn reproducer(&self, p: &ModelParams, mode: ObstacleCbf, integrator: Integrator) -> String {
        format!(
            "WallCase {{ shape: Shape::{:?}, x: {}, v: {}, push: {:?}, angle: {:?} }} with gamma = {:?}, \
             obstacle_cbf = {mode:?}, integrator = {integrator:?}",
            self.shape,
            v2(self.x),
            v2(self.v),
            self.push,
            self.angle,
            p.gamma
        )
    }
}

#[derive(Debug, Clone, Copy)]
struct WallRun {
    /// Smallest obstacle barrier over all obstacles within r_v, at the sampling instants.
    min_h: f64,
    min_h_step: usize,
    min_clearance: f64,
    min_clearance_between: f64,
    binding_steps: usize,
    relaxed_steps: usize,
}

fn run_wall(
    case: &WallCase,
    p: &ModelParams,
    mode: ObstacleCbf,
    integrator: Integrator,
    steps: usize,
) -> WallRun {
    run_wall_method(case, p, mode, integrator, steps, Method::Cbf)
}

/// [`run_wall`] under `method`.
fn run_wall_method(
    case: &WallCase,
    p: &ModelParams,
    mode: ObstacleCbf,
    integrator: Integrator,
    steps: usize,
    method: Method,
) -> WallRun {
    let obstacles = world(case.shape);
    let ctrl = follower_controller(*p, method, mode);
    let (sensor, disc, sub) = sensing(p, integrator);
    let (mut x, mut v) = (case.x, case.v);
    let mut obs = Observation::default();
    let mut rows: Vec<HalfPlane> = Vec::new();
    let mut out = WallRun {
        min_h: f64::INFINITY,
        min_h_step: 0,
        min_clearance: f64::INFINITY,
        min_clearance_between: f64::INFINITY,
        binding_steps: 0,
        relaxed_steps: 0,
    };
    for k in 0..=steps {
        for o in &obstacles {
            let s = ObstacleObs::from_surface(o.nearest(x), x);
            if s.distance <= p.visible_range {
                let h = obstacle_barrier(&s, v, p);
                if h < out.min_h {
                    out.min_h = h;
                    out.min_h_step = k;
                }
            }
        }
        out.min_clearance = out.min_clearance.min(clearance(&obstacles, x));
        if k == steps {
            break;
        }
        let xs = [x];
        let vs = [v];
        let snap = leaderless(&xs, &vs, &[0.0], &obstacles);
        sensor.observe(&snap, 0, &mut obs);
        let towards = -nearest_obs(&obstacles, x).normal;
        let d = decide_pushed(
            &ctrl,
            &follower(x, v),
            &obs,
            towards.rotated(case.angle) * case.push,
            &mut rows,
        );
        out.binding_steps += usize::from(d.input != d.nominal);
        out.relaxed_steps += usize::from(d.qp == QpTag::Relaxed);
        let (mut xb, mut vb) = (x, v);
        for _ in 0..SUB {
            (xb, vb) = sub.step(xb, vb, d.input);
            out.min_clearance_between = out.min_clearance_between.min(clearance(&obstacles, xb));
        }
        (x, v) = disc.step(x, v, d.input);
    }
    out
}

#[derive(Debug)]
struct WallStats {
    cases: usize,
    binding_cases: usize,
    worst_h: f64,
    worst_clearance: f64,
    worst_clearance_between: f64,
    worst_h_case: Option<WallCase>,
    failures: Vec<String>,
}

fn wall_family(
    seed: u64,
    shape: Shape,
    cases: usize,
    p: &ModelParams,
    mode: ObstacleCbf,
    integrator: Integrator,
) -> WallStats {
    let mut rng = Rng(seed);
    let mut st = WallStats {
        cases: 0,
        binding_cases: 0,
        worst_h: f64::INFINITY,
        worst_clearance: f64::INFINITY,
        worst_clearance_between: f64::INFINITY,
        worst_h_case: None,
        failures: Vec::new(),
    };
    for idx in 0..cases {
        let case = WallCase::random(&mut rng, shape, p.obstacle_safety_distance);
        let r = run_wall(&case, p, mode, integrator, STEPS);
        st.cases += 1;
        st.binding_cases += usize::from(r.binding_steps > 0);
        if r.min_h < st.worst_h {
            st.worst_h = r.min_h;
            st.worst_h_case = Some(case.clone());
        }
        st.worst_clearance = st.worst_clearance.min(r.min_clearance);
        st.worst_clearance_between = st.worst_clearance_between.min(r.min_clearance_between);
        let r_so = p.obstacle_safety_distance;
        if r.min_h < -H_TOL
            || r.min_clearance < r_so - D_TOL
            || r.min_clearance_between < r_so - D_TOL
            || r.relaxed_steps > 0
        {
            st.failures.push(format!(
                "case #{idx}: min h_o = {:e} at step {}, clearance {:.9} (sampled) / {:.9} (between), relaxed steps {}\n    {}",
                r.min_h,
                r.min_h_step,
                r.min_clearance,
                r.min_clearance_between,
                r.relaxed_steps,
                case.reproducer(p, mode, integrator)
            ));
        }
    }
    st
}
