//! Translation and rotation: a world and its translated or rotated copy compared term by term
//! ([`check_symmetry`]), over random worlds and quarter turns with rectangles, with a record of
//! what the cases exercised so that no test passes vacuously.

use super::common::follower_controller;
use super::*;
use phaseswarm_core::cbf::{
    obstacle_barrier, obstacle_half_plane, robot_barrier, robot_half_plane,
};
use phaseswarm_core::oscillator;
use phaseswarm_core::{Method, ObstacleCbf};
use proptest::test_runner::TestRunner;
use std::cell::Cell;

/// Compare the symmetric pair of worlds `a` (original) and `b` (transformed), where `map`
/// transforms a vector of `a`'s frame into `b`'s frame. `rel` is the relative precision.
fn check_symmetry(
    a: &Abs,
    b: &Abs,
    shift: bool,
    map: impl Fn(Vec2) -> Vec2,
    rel: f64,
) -> Result<Seen, TestCaseError> {
    let mut seen = Seen::default();
    let p = ModelParams::default();
    let (oa, ob) = (a.observe(shift, &p), b.observe(shift, &p));
    prop_assert_eq!(
        oa.neighbors.len(),
        ob.neighbors.len(),
        "the neighbour set changed"
    );
    prop_assert_eq!(
        oa.obstacles.len(),
        ob.obstacles.len(),
        "the observed obstacle set changed"
    );
    prop_assert!(
        !oa.neighbors.is_empty()
            || a.positions.len() == 1
            || a.positions[1..]
                .iter()
                .all(|x| x.distance(a.positions[0]) > p.visible_range)
    );
    let (fa, fb) = (forces(&oa, a.phases[0], &p), forces(&ob, b.phases[0], &p));
    let phase_i = a.phases[0];
    seen.neighbors = oa.neighbors.len();
    seen.obstacles = oa.obstacles.len();
    seen.f_o = fa.o != Vec2::ZERO;
    seen.shifted = shift && oa.neighbors.iter().any(|n| n.role == Role::Leader);

    // The forces are the paper's (oracle), to a relative 1e-9 of the terms' size (acos in the
    // oracle's θ is less accurate than atan2 near 0 and π: 1e-7 there for f^P).
    let oracle = oracle_forces(a, shift, &p);
    let tol_f = rel * spacing_scale(&oa.neighbors, &p).max(1e-300);
    prop_assert!(
        close(fa.f, oracle.f, tol_f),
        "f^F = {:?}, Eq. (4) gives {:?}",
        fa.f,
        oracle.f
    );
    if let Some(tol_p) = phase_tol(phase_i, &oa.neighbors, &p, 1e-7) {
        prop_assert!(
            close(fa.p, oracle.p, tol_p),
            "f^P = {:?}, Eq. (9) gives {:?}",
            fa.p,
            oracle.p
        );
    }
    prop_assert!(
        close(fa.o, oracle.o, 1e-9 * p.k_o),
        "f^O = {:?}, Eq. (3) gives {:?}",
        fa.o,
        oracle.o
    );

    // f^F.
    prop_assert!(
        close(map(fa.f), fb.f, tol_f),
        "f^F: {:?} maps to {:?}, got {:?} (tol {:e})",
        fa.f,
        map(fa.f),
        fb.f,
        tol_f
    );
    // f^P.
    if let Some(tol_p) = phase_tol(phase_i, &oa.neighbors, &p, rel) {
        prop_assert!(
            close(map(fa.p), fb.p, tol_p),
            "f^P: {:?} maps to {:?}, got {:?} (tol {:e})",
            fa.p,
            map(fa.p),
            fb.p,
            tol_p
        );
        prop_assert!(
            (fa.p.norm() - p.k_p).abs() <= 1e-12 * p.k_p,
            "|f^P| = {} != k_P",
            fa.p.norm()
        );
    }
    // f^O.
    prop_assert!(
        close(map(fa.o), fb.o, rel * p.k_o),
        "f^O: {:?} maps to {:?}, got {:?}",
        fa.o,
        map(fa.o),
        fb.o
    );

    // CBF rows and barriers, per neighbour (both lists are in canonical order, which a rotation
    // may change: match neighbours by their mapped relative position).
    for na in &oa.neighbors {
        let want = map(na.rel_position);
        let nb = ob
            .neighbors
            .iter()
            .min_by(|x, y| {
                (x.rel_position - want)
                    .norm()
                    .total_cmp(&(y.rel_position - want).norm())
            })
            .expect("non-empty");
        prop_assert!(close(nb.rel_position, want, rel * (1.0 + want.norm())));
        prop_assert!(close(
            nb.rel_velocity,
            map(na.rel_velocity),
            rel * (1.0 + na.rel_velocity.norm())
        ));
        prop_assert!(
            (nb.phase - na.phase).abs() <= rel * (1.0 + na.phase.abs()),
            "observed phase {} vs {}",
            na.phase,
            nb.phase
        );
        let (ra, rb) = (robot_half_plane(na, &p), robot_half_plane(nb, &p));
        let scale = 1.0
            + ra.b.abs()
            + na.rel_velocity.norm() * (1.0 + na.rel_velocity.norm())
            + na.rel_position.norm();
        prop_assert!(
            close(map(ra.a), rb.a, rel * ra.a.norm()),
            "robot row a: {:?} vs {:?}",
            map(ra.a),
            rb.a
        );
        prop_assert!(
            (ra.b - rb.b).abs() <= rel * scale,
            "robot row b: {} vs {}",
            ra.b,
            rb.b
        );
        let (ha, hb) = (
            robot_barrier(na.rel_position, na.rel_velocity, &p),
            robot_barrier(nb.rel_position, nb.rel_velocity, &p),
        );
        prop_assert!((ha - hb).abs() <= rel * scale, "h: {} vs {}", ha, hb);
    }
    let (va, vb) = (a.velocities[0], b.velocities[0]);
    for (sa, sb) in oa.obstacles.iter().zip(&ob.obstacles) {
        prop_assert!((sa.distance - sb.distance).abs() <= rel * (1.0 + sa.distance.abs()));
        prop_assert!(
            close(map(sa.normal), sb.normal, rel * 10.0),
            "normal {:?} vs {:?}",
            map(sa.normal),
            sb.normal
        );
        prop_assert!(close(
            map(sa.rel_point),
            sb.rel_point,
            rel * (1.0 + sa.rel_point.norm())
        ));
        for mode in [ObstacleCbf::Surface, ObstacleCbf::FixedPoint] {
            let (ra, rb) = (
                obstacle_half_plane(sa, va, &p, mode),
                obstacle_half_plane(sb, vb, &p, mode),
            );
            let scale = 1.0 + ra.b.abs() + va.norm_sq() / sa.distance;
            prop_assert!(
                close(map(ra.a), rb.a, rel * ra.a.norm()),
                "obstacle row a: {:?} vs {:?}",
                map(ra.a),
                rb.a
            );
            prop_assert!(
                (ra.b - rb.b).abs() <= 10.0 * rel * scale,
                "obstacle row b ({:?}): {} vs {}",
                mode,
                ra.b,
                rb.b
            );
        }
        let (ha, hb) = (obstacle_barrier(sa, va, &p), obstacle_barrier(sb, vb, &p));
        prop_assert!((ha - hb).abs() <= rel * (1.0 + ha.abs()));
    }

    // Eq. (8): the phase rate.
    let omega = oscillator::natural_frequency(Role::Follower, &p);
    let (pa, pb) = (
        oscillator::phase_rate(phase_i, omega, p.kappa, &oa.neighbors),
        oscillator::phase_rate(phase_i, omega, p.kappa, &ob.neighbors),
    );
    prop_assert!(
        (pa - pb).abs() <= rel * (1.0 + p.kappa * 10.0),
        "phase rate {} vs {}",
        pa,
        pb
    );

    // The follower's whole decision (forces, CBF rows, QP): its input maps with the frame.
    for method in [Method::Forces, Method::Cbf, Method::CbfCos] {
        let ctrl = follower_controller(p, method, ObstacleCbf::Surface);
        let (mut rows_a, mut rows_b) = (Vec::new(), Vec::new());
        let da = ctrl.decide(&own(a), &oa, &mut rows_a);
        let db = ctrl.decide(&own(b), &ob, &mut rows_b);
        let tol_nominal =
            tol_f + phase_tol(phase_i, &oa.neighbors, &p, rel).unwrap_or(2.0 * p.k_p) + rel * p.k_o;
        prop_assert!(
            close(map(da.nominal), db.nominal, tol_nominal),
            "{}: nominal {:?} maps to {:?}, got {:?}",
            method,
            da.nominal,
            map(da.nominal),
            db.nominal
        );
        // The projection onto the CBF half-planes is 1-Lipschitz in û; allow 1e3× for the
        // conditioning of nearly parallel active rows.
        prop_assert!(
            close(
                map(da.input),
                db.input,
                1e3 * (tol_nominal + rel * (1.0 + da.input.norm()))
            ),
            "{}: input {:?} maps to {:?}, got {:?}",
            method,
            da.input,
            map(da.input),
            db.input
        );
        prop_assert_eq!(da.qp, db.qp);
        if method == Method::Cbf {
            seen.binding = da.input != da.nominal;
            seen.relaxed = da.qp == phaseswarm_core::QpTag::Relaxed;
        }
    }
    Ok(seen)
}

/// What a symmetry case exercised, to keep the tests from passing vacuously.
#[derive(Debug, Default, Clone, Copy)]
struct Seen {
    neighbors: usize,
    obstacles: usize,
    f_o: bool,
    shifted: bool,
    binding: bool,
    relaxed: bool,
}

#[derive(Debug, Default)]
struct Coverage {
    cases: Cell<usize>,
    with_neighbors: Cell<usize>,
    with_obstacles: Cell<usize>,
    f_o: Cell<usize>,
    shifted: Cell<usize>,
    binding: Cell<usize>,
    relaxed: Cell<usize>,
}

impl Coverage {
    fn add(&self, s: Seen) {
        let inc = |c: &Cell<usize>, b: bool| c.set(c.get() + usize::from(b));
        inc(&self.cases, true);
        inc(&self.with_neighbors, s.neighbors > 0);
        inc(&self.with_obstacles, s.obstacles > 0);
        inc(&self.f_o, s.f_o);
        inc(&self.shifted, s.shifted);
        inc(&self.binding, s.binding);
        inc(&self.relaxed, s.relaxed);
    }
    /// Every feature must appear in a fair share of the cases.
    fn assert_exercised(&self, name: &str) {
        eprintln!("{name}: {self:?}");
        let n = self.cases.get();
        assert!(n >= CASES as usize, "{name}: only {n} cases ran");
        for (what, c, frac) in [
            ("neighbours", &self.with_neighbors, 0.8),
            ("observed obstacles", &self.with_obstacles, 0.3),
            ("non-zero f^O", &self.f_o, 0.1),
            ("Eq. 16 shift", &self.shifted, 0.1),
            ("binding CBF", &self.binding, 0.2),
        ] {
            assert!(
                c.get() as f64 >= frac * n as f64,
                "{name}: {what} in only {} of {n} cases",
                c.get()
            );
        }
    }
}

fn run_cases<S: Strategy>(
    name: &str,
    seed: u64,
    strategy: S,
    test: impl Fn(S::Value) -> Result<Seen, TestCaseError>,
) where
    S::Value: std::fmt::Debug,
{
    let cov = Coverage::default();
    let mut runner = TestRunner::new(config(seed));
    let result = runner.run(&strategy, |v| {
        cov.add(test(v)?);
        Ok(())
    });
    if let Err(e) = result {
        panic!("{name}: {e}");
    }
    cov.assert_exercised(name);
}

/// Translating every position and obstacle changes nothing a robot computes.
#[test]
fn translation_invariance() {
    let p = ModelParams::default();
    run_cases(
        "translation",
        0x1a7e_0001,
        (world(), vec2(-50.0, 50.0), any::<bool>()),
        |(w, t, rects)| {
            let a = w.abs(!rects);
            let b = a.translated(t);
            prop_assume!(a.well_posed(&p) && b.well_posed(&p));
            check_symmetry(&a, &b, w.shift, |v| v, 1e-9)
        },
    );
}

/// Rotating the whole world (positions, velocities, obstacles, the leader's heading) about the
/// origin rotates forces, CBF normals and inputs, and leaves scalars unchanged.
#[test]
fn rotation_equivariance() {
    let p = ModelParams::default();
    run_cases("rotation", 0x1a7e_0002, (world(), -PI..PI), |(w, theta)| {
        let a = w.abs(true);
        let b = a.rotated(theta);
        prop_assume!(a.well_posed(&p) && b.well_posed(&p));
        check_symmetry(&a, &b, w.shift, |v| v.rotated(theta), 1e-9)
    });
}

/// Rotations by multiples of 90° also apply to axis-aligned rectangles.
#[test]
fn quarter_turn_equivariance_with_rectangles() {
    let p = ModelParams::default();
    run_cases(
        "quarter turn",
        0x1a7e_0003,
        (world(), 0u8..4),
        |(w, quarter)| {
            let a = w.abs(false);
            let theta = f64::from(quarter) * PI / 2.0;
            // An exact quarter turn maps a rectangle to a rectangle (min/max recomputed).
            let turn = |v: Vec2| match quarter {
                0 => v,
                1 => Vec2::new(-v.y, v.x),
                2 => Vec2::new(-v.x, -v.y),
                _ => Vec2::new(v.y, -v.x),
            };
            let b = Abs {
                positions: a.positions.iter().map(|x| turn(*x)).collect(),
                velocities: a.velocities.iter().map(|v| turn(*v)).collect(),
                heading: turn(a.heading),
                obstacles: a
                    .obstacles
                    .iter()
                    .map(|o| match o {
                        Obstacle::Rect { min, max } => {
                            let (p1, p2) = (turn(*min), turn(*max));
                            Obstacle::Rect {
                                min: Vec2::new(p1.x.min(p2.x), p1.y.min(p2.y)),
                                max: Vec2::new(p1.x.max(p2.x), p1.y.max(p2.y)),
                            }
                        }
                        other => map_obstacle(other, turn),
                    })
                    .collect(),
                ..a.clone()
            };
            prop_assume!(a.well_posed(&p) && b.well_posed(&p));
            check_symmetry(&a, &b, w.shift, |v| v.rotated(theta), 1e-9)
        },
    );
}
