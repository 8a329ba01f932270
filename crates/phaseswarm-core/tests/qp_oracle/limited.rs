//! Input limits: the box exactly, the disc by its inscribed polygon; clarabel with the limit's
//! rows as hard constraints is the oracle.

use super::common::Rng;
use super::families::{
    gen_infeasible_pair, gen_infeasible_triangle, gen_nearly_parallel, gen_parallel, gen_random,
    gen_single_point,
};
use super::*;
use phaseswarm_core::qp::{InputLimit, LimitSet, QpError};
use proptest::prelude::*;

/// Check `solve_limited` on one instance against clarabel: the limit exactly, the
/// classification, `t*` and `u`.
fn check_limited(u_hat: Vec2, rows: &[HalfPlane], limits: &LimitSet) -> Result<QpStatus, String> {
    let sol = qp::solve_limited(u_hat, rows, limits).map_err(|e| format!("rejected: {e}"))?;
    ensure!(limits.contains(sol.u), "limit violated: {sol:?}");
    ensure!(
        sol.u.is_finite() && sol.relaxation.is_finite() && sol.relaxation >= 0.0,
        "non-finite {sol:?}"
    );
    let soft = normalized(rows);
    let hard = normalized(limits.rows());
    let u_max = limits
        .vertices()
        .iter()
        .map(|v| v.norm())
        .fold(0.0, f64::max);
    let scale = 1.0 + u_hat.norm() + u_max + soft.iter().map(|r| r.1.abs()).fold(0.0, f64::max);
    let (t_ref, _) =
        oracle_lp_hard(&soft, &hard, None).map_err(|e| format!("clarabel LP {e:?}"))?;
    let worst = max_violation(&soft, sol.u);
    match sol.status {
        QpStatus::Solved => {
            ensure!(
                t_ref <= BAND * scale,
                "Solved but clarabel t* = {t_ref:e} > 0: {sol:?}"
            );
            ensure!(
                worst <= FEAS * scale,
                "Solved but a row is violated by {worst:e}: {sol:?}"
            );
            let mut all = soft.clone();
            all.extend_from_slice(&hard);
            let (u_ref, tol) = oracle_qp(u_hat, &all).map_err(|e| format!("clarabel QP {e:?}"))?;
            let err = (sol.u - u_ref).norm();
            ensure!(
                err <= U_ORACLE.max(3.0 * tol.sqrt()) * scale,
                "u = {:?}, clarabel {u_ref:?} (|diff| {err:e})",
                sol.u
            );
        }
        QpStatus::Relaxed => {
            ensure!(
                t_ref >= -BAND * scale,
                "Relaxed but clarabel t* = {t_ref:e} < 0: {sol:?}"
            );
            let t = sol.relaxation;
            ensure!(
                (t - t_ref.max(0.0)).abs() <= T_ORACLE * scale,
                "relaxation {t:e}, clarabel t* {t_ref:e}"
            );
            let margin = RELAX_MARGIN * (1.0 + t);
            ensure!(
                worst <= t + 1.5 * margin + 1e-12 * scale,
                "relaxed u violates by {worst:e} > t* = {t:e} + margin"
            );
            let mut all: Vec<(Vec2, f64)> =
                soft.iter().map(|&(n, c)| (n, c + t + margin)).collect();
            all.extend_from_slice(&hard);
            let (u_ref, tol) = oracle_qp(u_hat, &all).map_err(|e| format!("clarabel QP {e:?}"))?;
            let err = (sol.u - u_ref).norm();
            ensure!(
                err <= U_RELAXED.max(3.0 * tol.sqrt()) * scale,
                "relaxed u = {:?}, clarabel {u_ref:?} (|diff| {err:e})",
                sol.u
            );
        }
    }
    Ok(sol.status)
}

/// A random limit: the box or the disc polygon with a random number of sides.
fn random_limit(rng: &mut Rng) -> LimitSet {
    let u_max = rng.log_uniform(-1.0, 1.5);
    let limit = match rng.int(0, 2) {
        0 => InputLimit::Box { u_max },
        1 => InputLimit::disc(u_max),
        _ => InputLimit::Disc {
            u_max,
            sides: rng.int(3, 40),
        },
    };
    LimitSet::new(limit).expect("valid limit")
}

fn limited_family(seed: u64, count: usize, gen_rows: impl Fn(&mut Rng) -> Instance) -> [usize; 2] {
    let mut rng = Rng::new(seed);
    let mut counts = [0, 0];
    let mut failures = Vec::new();
    for index in 0..count {
        let inst = gen_rows(&mut rng);
        let limits = random_limit(&mut rng);
        match check_limited(inst.u_hat, &inst.rows, &limits) {
            Ok(QpStatus::Solved) => counts[0] += 1,
            Ok(QpStatus::Relaxed) => counts[1] += 1,
            Err(e) if e.starts_with("clarabel") => {}
            Err(e) => failures.push(format!(
                "{e}\n  {:?}\n{}",
                limits.limit(),
                describe("limited", index, &inst)
            )),
        }
    }
    assert!(
        failures.is_empty(),
        "{} failures, first: {}",
        failures.len(),
        failures[0]
    );
    assert!(counts[0] + counts[1] >= count * 97 / 100, "{counts:?}");
    counts
}

#[test]
fn limited_random_rows_against_clarabel() {
    let [solved, relaxed] = limited_family(0x5EED_0201, 1500, |r| {
        let mut inst = gen_random(r, 12, (-1.0, 1.0));
        // Nominal inputs well beyond the limits, too.
        inst.u_hat = inst.u_hat * r.log_uniform(0.0, 2.0);
        inst
    });
    assert!(
        solved > 150 && relaxed > 150,
        "{solved} solved, {relaxed} relaxed"
    );
}

#[test]
fn limited_infeasible_and_degenerate_rows_against_clarabel() {
    limited_family(0x5EED_0202, 1200, |r| match r.int(0, 3) {
        0 => gen_infeasible_triangle(r),
        1 => gen_infeasible_pair(r),
        2 => gen_single_point(r),
        _ => gen_parallel(r),
    });
}

#[test]
fn limited_nearly_parallel_rows_against_clarabel() {
    let mut rng = Rng::new(0x5EED_0203);
    let mut failures = Vec::new();
    for index in 0..600 {
        let inst = gen_nearly_parallel(&mut rng);
        let limits = random_limit(&mut rng);
        let sol = qp::solve_limited(inst.u_hat, &inst.rows, &limits).expect("accepted");
        // The limit always holds exactly; the rows within the solver's tolerance, scaled by the
        // conditioning of the nearly parallel pair.
        let soft = normalized(&inst.rows);
        let worst = max_violation(&soft, sol.u);
        let scale = 1.0 + inst.u_hat.norm() + soft.iter().map(|r| r.1.abs()).fold(0.0, f64::max);
        let allowed = sol.relaxation + 2.0 * RELAX_MARGIN * (1.0 + sol.relaxation) + FEAS * scale;
        if !(limits.contains(sol.u) && sol.u.is_finite() && worst <= allowed) {
            failures.push(format!(
                "{sol:?}: worst {worst:e}\n{}",
                describe("limited_np", index, &inst)
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures[0]);
}

/// Closed forms. The box without rows is the coordinate clamp; a row `u_x ≤ −2 u_max` is
/// infeasible in the box with `t* = u_max`; an infinite limit is no limit, bit for bit.
#[test]
fn limited_closed_forms() {
    let boxed = LimitSet::new(InputLimit::Box { u_max: 2.0 }).unwrap();
    for u_hat in [
        Vec2::new(5.0, -7.0),
        Vec2::new(1.0, 3.0),
        Vec2::new(-0.5, 0.25),
    ] {
        let s = qp::solve_limited(u_hat, &[], &boxed).unwrap();
        let clamp = Vec2::new(u_hat.x.clamp(-2.0, 2.0), u_hat.y.clamp(-2.0, 2.0));
        assert_eq!(
            (s.u, s.status, s.relaxation),
            (clamp, QpStatus::Solved, 0.0)
        );
    }
    let rows = [HalfPlane::new(Vec2::new(3.0, 0.0), -12.0)];
    let s = qp::solve_limited(Vec2::new(1.0, 1.5), &rows, &boxed).unwrap();
    assert_eq!(s.status, QpStatus::Relaxed);
    // (u_x sits at the relaxed bound plus the margin RELAX_MARGIN·(1 + t*).)
    assert!((s.relaxation - 2.0).abs() <= 1e-12, "{s:?}");
    assert!((s.u - Vec2::new(-2.0, 1.5)).norm() <= 1e-8, "{s:?}");
    // Feasible without a limit, infeasible within it: reported as relaxed.
    let rows = [HalfPlane::new(Vec2::new(0.0, -1.0), -3.0)];
    assert_eq!(qp::solve(Vec2::ZERO, &rows).status, QpStatus::Solved);
    let s = qp::solve_limited(Vec2::ZERO, &rows, &boxed).unwrap();
    assert_eq!(s.status, QpStatus::Relaxed);
    assert!(
        (s.relaxation - 1.0).abs() <= 1e-12 && (s.u.y - 2.0).abs() <= 1e-8,
        "{s:?}"
    );

    for k in [3, 4, 7, 64, 1000] {
        let disc = LimitSet::new(InputLimit::Disc {
            u_max: 10.0,
            sides: k,
        })
        .unwrap();
        let eps = disc.error_bound();
        let half = PI / k as f64;
        assert!((eps - 10.0 * (1.0 - half.cos())).abs() <= 1e-12);
        assert!(eps <= 10.0 * half * half / 2.0);
        let turn = 10.0 * (2.0 * (half / 2.0).sin() + 1.0 - half.cos());
        let mut rng = Rng::new(k as u64);
        for _ in 0..500 {
            let u_hat = rng.unit_vec() * rng.log_uniform(-1.0, 3.0);
            let s = qp::solve_limited(u_hat, &[], &disc).unwrap();
            assert_eq!(s.status, QpStatus::Solved);
            assert!(s.u.norm() <= 10.0, "{s:?}");
            // Against the exact projection onto the disc.
            let exact = if u_hat.norm() <= 10.0 {
                u_hat
            } else {
                u_hat * (10.0 / u_hat.norm())
            };
            assert!(
                (s.u - exact).norm() <= turn + 1e-9,
                "k = {k}: {s:?}, disc projection {exact:?}, bound {turn}"
            );
            if u_hat.norm() <= 10.0 - eps {
                assert!((s.u - u_hat).norm() <= 1e-12, "inside the polygon: {s:?}");
            } else {
                assert!(s.u.norm() >= 10.0 - eps - 1e-9, "{s:?}");
            }
        }
    }

    let mut rng = Rng::new(0x5EED_0204);
    for limit in [
        InputLimit::None,
        InputLimit::Box {
            u_max: f64::INFINITY,
        },
        InputLimit::disc(f64::INFINITY),
    ] {
        let none = LimitSet::new(limit).unwrap();
        assert!(none.rows().is_empty() && none.error_bound() == 0.0);
        for _ in 0..200 {
            let inst = gen_random(&mut rng, 10, (-1.0, 1.0));
            assert_eq!(
                qp::solve_limited(inst.u_hat, &inst.rows, &none),
                qp::try_solve(inst.u_hat, &inst.rows)
            );
        }
    }
}

#[test]
fn invalid_limits_are_rejected() {
    for (limit, sides) in [
        (InputLimit::Box { u_max: 0.0 }, 4),
        (InputLimit::Box { u_max: -1.0 }, 4),
        (InputLimit::Box { u_max: f64::NAN }, 4),
        (InputLimit::Box { u_max: 1e200 }, 4),
        (InputLimit::Box { u_max: 1e-200 }, 4),
        (
            InputLimit::Disc {
                u_max: 1.0,
                sides: 2,
            },
            2,
        ),
        (
            InputLimit::Disc {
                u_max: 1.0,
                sides: 100_000,
            },
            100_000,
        ),
        (InputLimit::disc(f64::NEG_INFINITY), qp::DISC_SIDES),
    ] {
        let err = LimitSet::new(limit).unwrap_err();
        assert!(
            matches!(err, QpError::InvalidLimit { sides: s, .. } if s == sides),
            "{limit:?}: {err:?}"
        );
        assert!(err.to_string().contains("input limit"), "{err}");
    }
}

fn finite_row() -> impl Strategy<Value = HalfPlane> {
    (-5.0..5.0f64, -5.0..5.0f64, -5.0..5.0f64, -3.0..3.0f64).prop_map(|(ax, ay, b, e)| {
        let m = 10f64.powf(e);
        HalfPlane::new(Vec2::new(ax * m, ay * m), b * m)
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    /// For any finite rows, nominal input and limit: the limit holds exactly, the output is
    /// finite, Solved rows hold, Relaxed rows hold within the relaxation, and a larger limit
    /// never needs a larger relaxation (the limit sets are nested).
    #[test]
    fn limited_solution_properties(
        ux in -50.0..50.0f64,
        uy in -50.0..50.0f64,
        rows in prop::collection::vec(finite_row(), 0..10),
        u_max in 0.1..30.0f64,
        disc in any::<bool>(),
        sides in 3usize..80,
    ) {
        let u_hat = Vec2::new(ux, uy);
        let make = |u_max: f64| {
            LimitSet::new(if disc { InputLimit::Disc { u_max, sides } } else { InputLimit::Box { u_max } })
                .unwrap()
        };
        let limits = make(u_max);
        let sol = qp::solve_limited(u_hat, &rows, &limits).unwrap();
        prop_assert!(limits.contains(sol.u), "{:?}", sol);
        prop_assert!(sol.u.is_finite() && sol.relaxation.is_finite() && sol.relaxation >= 0.0);
        let soft = normalized(&rows);
        let scale = 1.0 + u_hat.norm() + u_max + soft.iter().map(|r| r.1.abs()).fold(0.0, f64::max);
        let worst = max_violation(&soft, sol.u);
        let allowed = sol.relaxation + 2.0 * RELAX_MARGIN * (1.0 + sol.relaxation) + FEAS * scale;
        prop_assert!(worst <= allowed, "{:?}: worst {:e}", sol, worst);
        if sol.status == QpStatus::Solved {
            prop_assert_eq!(sol.relaxation, 0.0);
        }
        let wider = qp::solve_limited(u_hat, &rows, &make(2.0 * u_max)).unwrap();
        prop_assert!(wider.relaxation <= sol.relaxation + 1e-9 * scale, "{:?} vs {:?}", wider, sol);
        // Without a limit the relaxation can only be smaller still.
        let free = qp::try_solve(u_hat, &rows).unwrap();
        prop_assert!(free.relaxation <= sol.relaxation + 1e-9 * scale, "{:?} vs {:?}", free, sol);
    }
}
