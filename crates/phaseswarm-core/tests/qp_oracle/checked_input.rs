//! Checked input: non-finite and out-of-range data are rejected, huge and tiny coefficients are
//! the same half-planes as moderate ones.

use super::families::{gen_infeasible_triangle, gen_nearly_parallel, gen_random, gen_through};
use super::*;
use phaseswarm_core::qp::{InputLimit, LimitSet, MAX_MAGNITUDE, QpError};

#[test]
fn non_finite_input_is_rejected() {
    let good = [HalfPlane::new(Vec2::new(1.0, 0.0), 1.0)];
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let u_hat = Vec2::new(bad, 0.0);
        assert_eq!(
            qp::try_solve(u_hat, &good).map_err(|e| matches!(e, QpError::NonFiniteNominal(_))),
            Err(true),
            "û = {u_hat:?}"
        );
        for (k, row) in [
            HalfPlane::new(Vec2::new(bad, 1.0), 0.0),
            HalfPlane::new(Vec2::new(1.0, bad), 0.0),
            HalfPlane::new(Vec2::new(0.0, 1.0), bad),
            HalfPlane::new(Vec2::new(0.0, 0.0), bad),
        ]
        .into_iter()
        .enumerate()
        {
            let rows = [good[0], row];
            let err = qp::try_solve(Vec2::new(0.5, 0.5), &rows).unwrap_err();
            // (NaN ≠ NaN: compare the bits.)
            let same = |e: &QpError| {
                matches!(e, QpError::NonFiniteRow { index: 1, row: r }
                    if [r.a.x, r.a.y, r.b].map(f64::to_bits) == [row.a.x, row.a.y, row.b].map(f64::to_bits))
            };
            assert!(same(&err), "case {k}: {err:?}");
            assert!(err.to_string().contains("row 1"), "{err}");
            let limits = LimitSet::new(InputLimit::disc(10.0)).unwrap();
            let limited = qp::solve_limited(Vec2::new(0.5, 0.5), &rows, &limits).unwrap_err();
            assert!(same(&limited), "case {k}: {limited:?}");
        }
    }
}

#[test]
fn out_of_range_input_is_rejected() {
    let rows = [HalfPlane::new(Vec2::new(1.0, 0.0), 1.0)];
    let far = Vec2::new(2.0 * MAX_MAGNITUDE, 0.0);
    assert_eq!(
        qp::try_solve(far, &rows),
        Err(QpError::NominalOutOfRange(far))
    );
    // A tiny normal with a moderate offset: the line is 1e200 from the origin.
    let rows = [
        HalfPlane::new(Vec2::new(0.0, 1.0), 0.0),
        HalfPlane::new(Vec2::new(1e-200, 0.0), -1.0),
    ];
    match qp::try_solve(Vec2::ZERO, &rows) {
        Err(QpError::RowOutOfRange { index: 1, offset }) => {
            assert!((offset + 1e200).abs() <= 1e186, "{offset:e}")
        }
        other => panic!("want RowOutOfRange for row 1, got {other:?}"),
    }
    // b/‖a‖ overflows: still reported, with an infinite offset.
    let rows = [HalfPlane::new(Vec2::new(2e-300, 0.0), 1e300)];
    assert!(matches!(
        qp::try_solve(Vec2::ZERO, &rows),
        Err(QpError::RowOutOfRange { index: 0, offset }) if offset == f64::INFINITY
    ));
    // Right at the range: accepted.
    let edge = Vec2::new(MAX_MAGNITUDE, -MAX_MAGNITUDE);
    let rows = [HalfPlane::new(Vec2::new(0.0, 2.0), 2.0 * MAX_MAGNITUDE)];
    let s = qp::try_solve(edge, &rows).unwrap();
    assert_eq!((s.u, s.status), (edge, QpStatus::Solved));
}

/// Every row of `inst` multiplied by its own factor `10^U(lo, hi)`.
fn rescaled(rng: &mut Rng, inst: &Instance, lo: f64, hi: f64) -> Vec<HalfPlane> {
    inst.rows
        .iter()
        .map(|r| {
            let m = rng.log_uniform(lo, hi);
            HalfPlane::new(r.a * m, r.b * m)
        })
        .collect()
}

/// Rows scaled by 10^±300 (their squared norms overflow or underflow, and normalizing them
/// with `sqrt(a_x² + a_y²)` gives a zero or infinite norm) describe the same half-planes: the
/// solution matches that of the moderate rows, which `check` compares with clarabel.
#[test]
fn huge_and_tiny_coefficients_are_the_same_half_planes() {
    let mut rng = Rng::new(0x5EED_0101);
    let mut st = Stats::default();
    let (mut compared, mut failures) = (0, Vec::new());
    for index in 0..1500 {
        let inst = match index % 3 {
            0 => gen_random(&mut rng, 12, (-1.0, 1.0)),
            1 => gen_infeasible_triangle(&mut rng),
            _ => gen_through(&mut rng, (-1.0, 1.0)),
        };
        if let Err(e) = check(&inst, &mut st) {
            failures.push(format!(
                "moderate: {e}\n{}",
                describe("extreme", index, &inst)
            ));
            continue;
        }
        let (lo, hi) = if rng.chance(0.5) {
            (155.0, 300.0)
        } else {
            (-290.0, -155.0)
        };
        let rows = rescaled(&mut rng, &inst, lo, hi);
        let base = qp::solve(inst.u_hat, &inst.rows);
        let Ok(sol) = qp::try_solve(inst.u_hat, &rows) else {
            failures.push(format!("rejected: {}", describe("extreme", index, &inst)));
            continue;
        };
        compared += 1;
        let scale = 1.0 + inst.u_hat.norm() + base.u.norm();
        let ok = sol.status == base.status
            && (sol.u - base.u).norm() <= 1e-9 * scale * inst.cond
            && (sol.relaxation - base.relaxation).abs() <= 1e-9 * scale;
        if !ok {
            failures.push(format!(
                "{sol:?} with rows ×10^[{lo}, {hi}], {base:?} without\n{}",
                describe("extreme", index, &inst)
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} failures, first: {}",
        failures.len(),
        failures[0]
    );
    assert!(compared >= 1400, "{compared} compared");
}

/// The rows of a near-parallel family, then scaled to extremes: the same answer.
#[test]
fn nearly_parallel_rows_with_extreme_scales() {
    let mut rng = Rng::new(0x5EED_0102);
    for index in 0..500 {
        let inst = gen_nearly_parallel(&mut rng);
        let base = qp::solve(inst.u_hat, &inst.rows);
        let rows = rescaled(&mut rng, &inst, -280.0, 280.0);
        let sol = qp::try_solve(inst.u_hat, &rows).expect("finite rows in range");
        let scale = 1.0 + inst.u_hat.norm() + base.u.norm();
        assert!(
            sol.u.is_finite()
                && sol.status == base.status
                && (sol.u - base.u).norm() <= 1e-8 * scale * inst.cond,
            "{sol:?} rescaled, {base:?} moderate\n{}",
            describe("nearly_parallel_extreme", index, &inst)
        );
    }
}
