//! Regressions: defects of `qp.rs` found by these tests, fixed in the 1-D step (`line_step`).

use super::families::gen_concurrent_bundle;
use super::*;

/// Rows pairwise within `|sin| ≤ 1e-12` of each other (the solver's `PARALLEL`), same direction,
/// offsets a little apart, and a far nominal input.
fn gen_parallel_within_tolerance(rng: &mut Rng) -> Instance {
    let base = rng.angle();
    let n0 = unit(base);
    let q = rng.point(1.0);
    let mut rows: Vec<HalfPlane> = (0..rng.int(2, 4))
        .map(|_| {
            let n = unit(base + rng.sign() * rng.log_uniform(-15.0, -12.0));
            row(
                n,
                n.dot(q) + rng.log_uniform(-11.0, -7.0),
                rng.log_uniform(-1.0, 1.0),
            )
        })
        .collect();
    rng.shuffle(&mut rows);
    let u_hat =
        q + n0 * rng.log_uniform(-1.0, 0.5) + n0.perp() * rng.sign() * rng.log_uniform(1.0, 5.0);
    let mut inst = Instance::new(u_hat, rows);
    inst.cond = 1e8;
    inst
}

/// Defect 1, minimal instance. Three lines through (1, 0) with normals 1e-7 apart: the feasible
/// set is a wedge (the normals lie in an open half-plane) and the optimum is (1, 0). The solver
/// finds the 1-D interval on the last line empty (its ends carry rounding ~ulp/|sin| ≫
/// FEAS_TOL), `min_relaxation` is −inf so `t* = 0`, and the retry loop widens the margin until
/// the uniformly relaxed lines, whose intersections separate only ~slack·|sin|, leave a
/// non-empty interval: it returns `Relaxed` with `relaxation: 0` and u = (1.001, ~0), which
/// violates every row by 1e-3.
#[test]
fn regression_nearly_parallel_rows_through_one_point() {
    let u_hat = Vec2::new(2.0, 0.0);
    let rows = [
        HalfPlane::new(Vec2::new(1.0, 1e-6), 1.0),
        HalfPlane::new(Vec2::new(1.0, -3e-7), 1.0),
        HalfPlane::new(Vec2::new(1.0, 2e-7), 1.0),
    ];
    let s = qp::solve(u_hat, &rows);
    let worst = max_violation(&normalized(&rows), s.u);
    assert!(
        s.status == QpStatus::Solved
            && (s.u - Vec2::new(1.0, 0.0)).norm() <= 1e-9
            && worst <= 1e-12,
        "{s:?}: max violation {worst:e}, want Solved at (1, 0)"
    );
}

/// Defect 2, minimal instance. x ≤ 0 and x + 1e-12·y ≤ 1e-9 (|sin| = 1e-12, inside the solver's
/// parallel tolerance); optimum ≈ (−9e-9, 1e4). After the first row u = (0, 1e4) violates the
/// second; on its line the first row is "parallel" with num ≈ −1e-9 < −FEAS_TOL, so the set is
/// declared empty, although rows with (nearly) the same normal can never be inconsistent.
/// `min_relaxation` is −inf, no slack changes num, the margin grows ×10 to +inf, and u = û is
/// returned: `Relaxed`, `relaxation: 0`, the row x ≤ 0 violated by 1.
#[test]
fn regression_same_direction_rows_within_parallel_tolerance() {
    let u_hat = Vec2::new(1.0, 1e4);
    let rows = [
        HalfPlane::new(Vec2::new(1.0, 0.0), 0.0),
        HalfPlane::new(Vec2::new(1.0, 1e-12), 1e-9),
    ];
    let s = qp::solve(u_hat, &rows);
    let worst = max_violation(&normalized(&rows), s.u);
    assert!(
        s.status == QpStatus::Solved
            && worst <= 1e-9
            && (s.u - Vec2::new(-9e-9, 1e4)).norm() <= 1e-6,
        "{s:?}: max violation {worst:e}, want Solved near (-9e-9, 1e4)"
    );
}

/// Defect 1 on random instances: 3–6 nearly parallel rows (|ε| = 1e-11..1e-3) through a random
/// point, plus loose rows.
#[test]
fn nearly_parallel_rows_through_a_generic_point() {
    run_family(
        "concurrent_bundle",
        0x5EED_00F1,
        1000,
        0.05,
        gen_concurrent_bundle,
    );
}

/// Defect 2 on random instances.
#[test]
fn same_direction_rows_within_parallel_tolerance() {
    run_family(
        "parallel_within_tolerance",
        0x5EED_00F2,
        1000,
        1.0,
        gen_parallel_within_tolerance,
    );
}
