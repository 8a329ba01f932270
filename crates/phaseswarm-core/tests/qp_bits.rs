//! Bit-for-bit comparison of [`phaseswarm_core::qp`] with the solver as it was before the performance work
//! made it cheaper (`qp_bits/reference.rs`, a verbatim copy): tens of thousands of seeded
//! pseudo-random programs — 0 to 40 rows, feasible and infeasible, near-parallel, duplicate and
//! antiparallel rows, rows through the origin or through the nominal input, zero and tiny
//! normals, coefficients from 1e-200 to 1e200, with and without input limits — and every
//! `QpSolution` (or error) must be identical down to the last bit (`f64::to_bits`, so also the
//! sign of a zero and the payload of a NaN).
//!
//! A failure prints the program as Rust source, to be pasted into a unit test.

use phaseswarm_core::Vec2;
use phaseswarm_core::qp::{self, HalfPlane, InputLimit, LimitSet, QpSolution, QpStatus};
use std::f64::consts::PI;

mod common;
use common::Rng;
#[path = "qp_common/mod.rs"]
mod qp_common;

/// What `reference.rs` calls `crate::geometry`.
mod geometry {
    pub use phaseswarm_core::Vec2;
}

#[path = "qp_bits/reference.rs"]
mod reference;

/// A program: the nominal input and the rows.
struct Program {
    u_hat: Vec2,
    rows: Vec<HalfPlane>,
}

impl Program {
    fn reference_rows(&self) -> Vec<reference::HalfPlane> {
        self.rows
            .iter()
            .map(|r| reference::HalfPlane::new(r.a, r.b))
            .collect()
    }

    fn describe(&self) -> String {
        qp_common::rust_source(self.u_hat, &self.rows)
    }
}

/// The bits of a solution: `u`, the status and `t*`.
fn bits(u: Vec2, relaxed: bool, relaxation: f64) -> (u64, u64, bool, u64) {
    (u.x.to_bits(), u.y.to_bits(), relaxed, relaxation.to_bits())
}

fn new_bits(s: &QpSolution) -> (u64, u64, bool, u64) {
    bits(s.u, s.status == QpStatus::Relaxed, s.relaxation)
}

fn reference_bits(s: &reference::QpSolution) -> (u64, u64, bool, u64) {
    bits(s.u, s.status == reference::QpStatus::Relaxed, s.relaxation)
}

/// A coefficient scale: mostly 1, sometimes far from it.
fn scale(rng: &mut Rng) -> f64 {
    match rng.below(6) {
        0 => rng.log_uniform(-200.0, 200.0),
        1 => rng.log_uniform(-8.0, 8.0),
        _ => 1.0,
    }
}

/// A signed zero now and then, otherwise `x`.
fn maybe_zero(rng: &mut Rng, x: f64) -> f64 {
    match rng.below(20) {
        0 => 0.0,
        1 => -0.0,
        _ => x,
    }
}

/// One row of the given kind, next to the rows built so far.
fn row(rng: &mut Rng, u_hat: Vec2, so_far: &[HalfPlane], row_scale: f64) -> HalfPlane {
    let dir = rng.unit_vec();
    let k = row_scale * scale(rng);
    let offset = rng.uniform(-1.0, 1.0) * scale(rng);
    match rng.below(16) {
        // Zero normal (either sign of b), or one too short to count.
        0 => {
            let tiny = [0.0, -0.0, 1e-305, 1e-320, 5e-324][rng.below(5)];
            HalfPlane::new(
                Vec2::new(tiny * rng.sign(), tiny * rng.sign()),
                maybe_zero(rng, offset),
            )
        }
        // Through the origin.
        1 => HalfPlane::new(dir * k, [0.0, -0.0][rng.below(2)]),
        // Through the nominal input (its boundary line contains û, up to rounding).
        2 => {
            let a = dir * k;
            HalfPlane::new(a, a.dot(u_hat))
        }
        // A duplicate of an earlier row, exact or scaled.
        3 | 4 if !so_far.is_empty() => {
            let r = so_far[rng.below(so_far.len())];
            let f = if rng.chance(0.5) {
                1.0
            } else {
                rng.log_uniform(-3.0, 3.0)
            };
            HalfPlane::new(r.a * f, r.b * f)
        }
        // Nearly parallel to an earlier row (same or opposite direction), offset nearby.
        5 | 6 if !so_far.is_empty() => {
            let r = so_far[rng.below(so_far.len())];
            let eps = rng.sign() * rng.log_uniform(-16.0, -6.0);
            let flip = if rng.chance(0.3) { -1.0 } else { 1.0 };
            let f = rng.log_uniform(-2.0, 2.0) * flip;
            let b = r.b * f + rng.uniform(-1.0, 1.0) * rng.log_uniform(-14.0, 0.0);
            HalfPlane::new(r.a.rotated(eps) * f, maybe_zero(rng, b))
        }
        // Antiparallel to an earlier row with a gap (infeasible) or an overlap.
        7 if !so_far.is_empty() => {
            let r = so_far[rng.below(so_far.len())];
            HalfPlane::new(-r.a, -r.b + rng.uniform(-1.0, 1.0) * r.a.norm())
        }
        // Axis-aligned (exact zeros in the normal), or with huge/tiny coordinates mixed.
        8 => {
            let a = if rng.chance(0.5) {
                Vec2::new(k * rng.sign(), 0.0)
            } else {
                Vec2::new(0.0, k * rng.sign())
            };
            HalfPlane::new(a, offset)
        }
        9 => HalfPlane::new(
            Vec2::new(dir.x * rng.log_uniform(-250.0, 250.0), dir.y),
            offset,
        ),
        // Offset proportional to the normal: b/‖a‖ moderate whatever the scale of a.
        10..=12 => HalfPlane::new(dir * k, maybe_zero(rng, offset * k)),
        // Violated by û (pushes the projection around), or satisfied.
        _ => {
            let a = dir * k;
            let b = a.dot(u_hat) + rng.uniform(-1.0, 0.5) * a.norm() * (1.0 + u_hat.norm());
            HalfPlane::new(a, b)
        }
    }
}

/// A program of 0 to 40 rows; every fourth one of rows with negative offsets around the origin
/// (infeasible when their normals span the plane).
fn program(rng: &mut Rng) -> Program {
    let n = match rng.below(4) {
        0 => rng.int(0, 4),
        1 | 2 => rng.int(0, 14),
        _ => rng.int(0, 40),
    };
    let u_hat = {
        let p = rng.point(1.0) * scale(rng);
        Vec2::new(maybe_zero(rng, p.x), maybe_zero(rng, p.y))
    };
    let row_scale = scale(rng);
    let mut rows = Vec::with_capacity(n);
    if rng.chance(0.25) {
        for _ in 0..n {
            let a = rng.unit_vec() * (row_scale * scale(rng));
            rows.push(HalfPlane::new(a, -rng.uniform(0.0, 1.0) * a.norm()));
        }
        // Some of them nearly parallel to each other.
        for _ in 0..rng.int(0, 3) {
            let next = row(rng, u_hat, &rows, row_scale);
            if !rows.is_empty() {
                let at = rng.below(rows.len());
                rows[at] = next;
            }
        }
    } else {
        for _ in 0..n {
            let next = row(rng, u_hat, &rows, row_scale);
            rows.push(next);
        }
    }
    if rng.chance(0.2) {
        rng.shuffle(&mut rows);
    }
    Program { u_hat, rows }
}

/// An input limit: none, a box or a disc of a few sides, sometimes invalid.
fn limit(rng: &mut Rng) -> InputLimit {
    let u_max = match rng.below(10) {
        0 => f64::INFINITY,
        1 => [0.0, -1.0, f64::NAN, 1e200][rng.below(4)],
        _ => rng.log_uniform(-3.0, 3.0),
    };
    match rng.below(3) {
        0 => InputLimit::None,
        1 => InputLimit::Box { u_max },
        _ => InputLimit::Disc {
            u_max,
            sides: [3, 4, 5, 8, 16, 64, 2][rng.below(7)],
        },
    }
}

fn reference_limit(limit: InputLimit) -> reference::InputLimit {
    match limit {
        InputLimit::None => reference::InputLimit::None,
        InputLimit::Box { u_max } => reference::InputLimit::Box { u_max },
        InputLimit::Disc { u_max, sides } => reference::InputLimit::Disc { u_max, sides },
    }
}

/// `solve`, `try_solve` and `min_relaxation` of one program, new against reference.
fn compare_unlimited(p: &Program) -> Result<(), String> {
    let rows = p.reference_rows();
    let new = qp::solve(p.u_hat, &p.rows);
    let old = reference::solve(p.u_hat, &rows);
    if new_bits(&new) != reference_bits(&old) {
        return Err(format!("solve: {new:?}, reference {old:?}"));
    }
    let new = qp::try_solve(p.u_hat, &p.rows).map(|s| new_bits(&s));
    let old = reference::try_solve(p.u_hat, &rows).map(|s| reference_bits(&s));
    if format!("{new:?}") != format!("{old:?}") {
        return Err(format!("try_solve: {new:?}, reference {old:?}"));
    }
    let new = qp::min_relaxation(&p.rows);
    let old = reference::min_relaxation(&rows);
    if new.to_bits() != old.to_bits() {
        return Err(format!("min_relaxation: {new:?}, reference {old:?}"));
    }
    Ok(())
}

/// `solve_limited` of one program within one limit, new against reference (also the error).
fn compare_limited(p: &Program, limit: InputLimit) -> Result<(), String> {
    let new_set = LimitSet::new(limit);
    let old_set = reference::LimitSet::new(reference_limit(limit));
    let (new_set, old_set) = match (new_set, old_set) {
        (Ok(n), Ok(o)) => (n, o),
        (Err(_), Err(_)) => return Ok(()),
        (n, o) => return Err(format!("LimitSet::new: {n:?}, reference {o:?}")),
    };
    let rows = p.reference_rows();
    let new = qp::solve_limited(p.u_hat, &p.rows, &new_set).map(|s| new_bits(&s));
    let old = reference::solve_limited(p.u_hat, &rows, &old_set).map(|s| reference_bits(&s));
    if format!("{new:?}") != format!("{old:?}") {
        return Err(format!(
            "solve_limited {limit:?}: {new:?}, reference {old:?}"
        ));
    }
    Ok(())
}

/// Run `programs` programs from `seed`; panic with the first one that differs.
fn run(seed: u64, programs: usize, with_limits: bool) {
    let mut rng = Rng::new(seed);
    let (mut relaxed, mut solved) = (0, 0);
    for index in 0..programs {
        let p = program(&mut rng);
        let result = if with_limits {
            let l = limit(&mut rng);
            compare_limited(&p, l)
        } else {
            compare_unlimited(&p)
        };
        if let Err(e) = result {
            panic!("seed {seed}, program #{index}: {e}\n{}", p.describe());
        }
        match qp::solve(p.u_hat, &p.rows).status {
            QpStatus::Relaxed => relaxed += 1,
            QpStatus::Solved => solved += 1,
        }
    }
    // The generator must produce both kinds in quantity, or the comparison says little.
    assert!(
        relaxed * 10 > programs && solved * 10 > programs,
        "{relaxed} relaxed, {solved} solved of {programs}"
    );
}

#[test]
fn solve_is_bit_identical_to_the_reference() {
    run(0x5eed_0001, 20_000, false);
}

#[test]
fn solve_limited_is_bit_identical_to_the_reference() {
    run(0x5eed_0002, 6_000, true);
}

/// Moderate programs like the controller's (unit-scale rows, up to 24 of them, few
/// degeneracies), in quantity.
#[test]
fn controller_like_programs_are_bit_identical() {
    let mut rng = Rng::new(0x5eed_0003);
    for index in 0..20_000 {
        let n = rng.int(0, 24);
        let u_hat = rng.point(2.0);
        let rows: Vec<HalfPlane> = (0..n)
            .map(|_| {
                let a = rng.unit_vec() * rng.uniform(0.1, 10.0);
                HalfPlane::new(a, a.dot(u_hat) + rng.uniform(-1.5, 3.0))
            })
            .collect();
        let p = Program { u_hat, rows };
        if let Err(e) = compare_unlimited(&p) {
            panic!("program #{index}: {e}\n{}", p.describe());
        }
    }
}

/// Programs larger than every stack buffer of the solver (up to 160 rows), feasible and not.
#[test]
fn large_programs_are_bit_identical() {
    let mut rng = Rng::new(0x5eed_0005);
    for index in 0..12 {
        let n = rng.int(100, 160);
        let u_hat = rng.point(2.0);
        let infeasible = index % 2 == 1;
        let rows: Vec<HalfPlane> = (0..n)
            .map(|_| {
                let a = rng.unit_vec() * rng.uniform(0.1, 10.0);
                let b = if infeasible {
                    -rng.uniform(0.0, 1.0) * a.norm()
                } else {
                    a.dot(u_hat) + rng.uniform(-0.5, 30.0)
                };
                HalfPlane::new(a, b)
            })
            .collect();
        let p = Program { u_hat, rows };
        let check = compare_unlimited(&p).and_then(|()| compare_limited(&p, InputLimit::disc(3.0)));
        if let Err(e) = check {
            panic!("program #{index}: {e}\n{}", p.describe());
        }
    }
}

/// Controller-like programs within a disc limit that often binds (the nominal input up to
/// three times the limit), for the polygons the input-limit study uses and a few others.
#[test]
fn limited_controller_like_programs_are_bit_identical() {
    let mut rng = Rng::new(0x5eed_0004);
    for index in 0..12_000 {
        let u_max = [0.5, 1.0, 2.0, 5.0, 40.0][rng.below(5)];
        let sides = [64, 64, 16, 17, 100, 256][rng.below(6)];
        let limit = InputLimit::Disc { u_max, sides };
        let n = rng.int(0, 16);
        let u_hat = rng.unit_vec() * (u_max * rng.uniform(0.0, 3.0));
        let rows: Vec<HalfPlane> = (0..n)
            .map(|_| {
                let a = rng.unit_vec() * rng.uniform(0.1, 10.0);
                HalfPlane::new(a, a.dot(u_hat) + rng.uniform(-1.5, 3.0) * u_max)
            })
            .collect();
        let p = Program { u_hat, rows };
        if let Err(e) = compare_limited(&p, limit) {
            panic!("program #{index}: {e}\n{}", p.describe());
        }
    }
}

/// The hand-picked corner cases, one by one: they must be bit-identical too.
#[test]
fn corner_cases_are_bit_identical() {
    let hp = |ax: f64, ay: f64, b: f64| HalfPlane::new(Vec2::new(ax, ay), b);
    let cases: Vec<(Vec2, Vec<HalfPlane>)> = vec![
        (Vec2::new(1.0, 1.0), vec![]),
        (
            Vec2::new(1.0, 1.0),
            vec![hp(0.0, 0.0, -1.0), hp(0.0, 0.0, 1.0)],
        ),
        (
            Vec2::new(-0.0, 0.0),
            vec![hp(1.0, 0.0, -0.0), hp(0.0, -1.0, 0.0)],
        ),
        (
            Vec2::new(2.0, 0.0),
            vec![hp(1.0, 0.0, -0.0), hp(1.0, 1e-17, 0.0)],
        ),
        (
            Vec2::new(5.0, 2.0),
            vec![hp(1.0, 0.0, -1.0), hp(-1.0, 0.0, -1.0)],
        ),
        (
            Vec2::new(3.0, 3.0),
            vec![hp(1e300, 0.0, 1e300), hp(0.0, 1e-250, 2e-250)],
        ),
        (
            Vec2::new(3.0, 3.0),
            vec![hp(1e-160, 1e-150, 1e-150), hp(1e200, 1e200, 0.0)],
        ),
        (
            Vec2::new(1e150, -1e150),
            vec![hp(1.0, 1.0, 0.0), hp(-1.0, 1.0, 1e149)],
        ),
        (
            Vec2::new(1.0, 0.0),
            vec![hp(1.0, 0.0, 0.5), hp(1.0, 1e-12, 0.5), hp(1.0, -1e-12, 0.5)],
        ),
        (
            Vec2::new(0.0, 4.0),
            (0..3)
                .map(|k| {
                    let a = Vec2::new(1.0, 0.0).rotated(k as f64 * 2.0 * PI / 3.0);
                    HalfPlane::new(a * 3.0, -3.0)
                })
                .collect(),
        ),
        (
            Vec2::new(0.3, 0.7),
            vec![
                hp(f64::NAN, 1.0, 0.0),
                hp(1.0, 0.0, f64::INFINITY),
                hp(0.0, 1.0, 0.5),
            ],
        ),
        (
            Vec2::new(f64::NAN, 0.0),
            vec![hp(1.0, 0.0, 0.5), hp(0.0, 1.0, 0.5)],
        ),
        (
            Vec2::new(f64::INFINITY, 1.0),
            vec![hp(1.0, 0.0, 0.5), hp(-1.0, 0.0, 0.5)],
        ),
    ];
    for (i, (u_hat, rows)) in cases.into_iter().enumerate() {
        let p = Program { u_hat, rows };
        let check = compare_unlimited(&p).and_then(|()| {
            [
                InputLimit::Box { u_max: 1.0 },
                InputLimit::disc(0.5),
                InputLimit::Disc {
                    u_max: 2.0,
                    sides: 3,
                },
            ]
            .into_iter()
            .try_for_each(|l| compare_limited(&p, l))
        });
        if let Err(e) = check {
            panic!("case {i}: {e}\n{}", p.describe());
        }
    }
}

/// The comparison can fail: a solution that differs in one bit is caught.
#[test]
fn one_differing_bit_is_caught() {
    let p = Program {
        u_hat: Vec2::new(3.0, 0.5),
        rows: vec![HalfPlane::new(Vec2::new(2.0, 0.0), 2.0)],
    };
    let s = qp::solve(p.u_hat, &p.rows);
    let nudged = QpSolution {
        u: Vec2::new(f64::from_bits(s.u.x.to_bits() ^ 1), s.u.y),
        ..s
    };
    let old = reference::solve(p.u_hat, &p.reference_rows());
    assert_eq!(new_bits(&s), reference_bits(&old));
    assert_ne!(new_bits(&nudged), reference_bits(&old));
    let zero = QpSolution {
        u: Vec2::new(0.0, 0.0),
        ..s
    };
    let negative_zero = QpSolution {
        u: Vec2::new(-0.0, 0.0),
        ..s
    };
    assert_ne!(new_bits(&zero), new_bits(&negative_zero));
}
