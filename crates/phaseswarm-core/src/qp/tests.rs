//! Unit tests of the QP: the solver, the relaxation and the input limits.

use super::hard::approx_atan2;
use super::*;

fn hp(ax: f64, ay: f64, b: f64) -> HalfPlane {
    HalfPlane::new(Vec2::new(ax, ay), b)
}

#[test]
fn inside_is_untouched() {
    let s = solve(Vec2::new(0.2, 0.3), &[hp(1.0, 0.0, 1.0), hp(0.0, 1.0, 1.0)]);
    assert_eq!(s.u, Vec2::new(0.2, 0.3));
    assert_eq!(s.status, QpStatus::Solved);
}

#[test]
fn projects_onto_one_line_and_a_corner() {
    let s = solve(Vec2::new(3.0, 0.5), &[hp(2.0, 0.0, 2.0)]);
    assert_eq!(s.u, Vec2::new(1.0, 0.5));
    let s = solve(Vec2::new(3.0, 3.0), &[hp(1.0, 0.0, 1.0), hp(0.0, 1.0, 2.0)]);
    assert!((s.u - Vec2::new(1.0, 2.0)).norm() < 1e-14);
}

#[test]
fn opposite_rows_are_relaxed_by_half_the_gap() {
    // u_x <= -1 and u_x >= 1: t* = 1, u_x = 0.
    let s = solve(
        Vec2::new(5.0, 2.0),
        &[hp(1.0, 0.0, -1.0), hp(-1.0, 0.0, -1.0)],
    );
    assert_eq!(s.status, QpStatus::Relaxed);
    assert!((s.relaxation - 1.0).abs() < 1e-12);
    assert!(s.u.x.abs() < 1e-8 && (s.u.y - 2.0).abs() < 1e-12);
}

#[test]
fn triangle_relaxation() {
    // Three rows n_k·u <= -1 with normals 120° apart: t* = 1, optimum at the origin.
    let rows: Vec<HalfPlane> = (0..3)
        .map(|k| {
            let a = Vec2::new(1.0, 0.0).rotated(k as f64 * 2.0 * std::f64::consts::PI / 3.0);
            HalfPlane::new(a * 3.0, -3.0)
        })
        .collect();
    assert!((min_relaxation(&rows) - 1.0).abs() < 1e-12);
    let s = solve(Vec2::new(4.0, -7.0), &rows);
    assert_eq!(s.status, QpStatus::Relaxed);
    assert!(s.u.norm() < 1e-6);
}

/// `all_within` is `max_violation(..) <= tol`, also with NaN and zero rows.
#[test]
fn all_within_agrees_with_max_violation() {
    let rows = [
        hp(1.0, 0.0, 1.0),
        hp(0.0, 0.0, -1.0),
        hp(f64::NAN, 1.0, 0.0),
        hp(-1.0, 2.0, 0.5),
        hp(0.3, -0.7, f64::NAN),
    ];
    for k in 0..=rows.len() {
        for u in [
            Vec2::new(0.5, 0.1),
            Vec2::new(2.0, 2.0),
            Vec2::new(-3.0, 1.0),
        ] {
            for (slack, tol) in [(0.0, 0.0), (0.1, 1e-10), (0.0, 0.6), (0.0, -0.2)] {
                let unit: Vec<UnitRow> = rows[..k].iter().filter_map(normalized).collect();
                assert_eq!(
                    all_within(
                        Rows {
                            hard: Hard::NONE,
                            soft: &unit,
                            slack
                        },
                        u,
                        tol
                    ),
                    max_violation(&rows[..k], u, slack) <= tol,
                    "{k} rows, u {u:?}, slack {slack}, tol {tol}"
                );
            }
        }
    }
}

#[test]
fn zero_rows_are_ignored() {
    let s = solve(Vec2::new(1.0, 1.0), &[hp(0.0, 0.0, -1.0)]);
    assert_eq!((s.u, s.status), (Vec2::new(1.0, 1.0), QpStatus::Solved));
}

/// A fixed stream of numbers in `[0, 1)` (xorshift64*).
fn stream(mut state: u64) -> impl FnMut() -> f64 {
    move || {
        state ^= state >> 12;
        state ^= state << 25;
        state ^= state >> 27;
        (state.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The line of a 1-D step in direction `angle` whose unconstrained optimum is `q`, at
/// `s_opt` from its point `p0` (tolerance 0), and that optimum as the step computes it.
fn line_through(q: Vec2, angle: f64, s_opt: f64) -> (Line, Vec2) {
    let d = Vec2::new(angle.cos(), angle.sin());
    let p0 = q - d * s_opt;
    let scale = 1.0 + s_opt.abs() + p0.norm();
    let line = Line {
        p0,
        d,
        s_opt,
        scale,
        negligible: 8.0 * f64::EPSILON * scale,
        tol: 0.0,
    };
    (line, p0 + d * s_opt)
}

/// Whether the first pass of a 1-D step along `line` skips every one of `rows`.
fn first_pass_skips(rows: &[UnitRow], line: &Line) -> bool {
    let mut b = Bounds {
        lo: f64::NEG_INFINITY,
        hi: f64::INFINITY,
        lo_w: 0.0,
        hi_w: 0.0,
    };
    fold_bounds::<true>(rows, 0.0, line, &mut b).is_ok()
        && (b.lo, b.hi) == (f64::NEG_INFINITY, f64::INFINITY)
}

/// The claims of `Hard::deep_inside`, tested where they are tightest: points and lines at
/// radii from `inner · (1 − 1e-8)` to `inner · (1 − 1e-16)`, in every direction. Where the
/// test says "deep inside", every hard row's computed violation is negative, and the first
/// pass of a 1-D step skips every hard row (no bound, no end of the step). Points it does
/// not call deep inside must exist too (the margin is not vacuous).
#[test]
fn deep_inside_means_every_hard_row_holds() {
    let mut unit_f64 = stream(0x2545_f491_4f6c_dd1d);
    let limits = [
        InputLimit::Box { u_max: 1.0 },
        InputLimit::Box { u_max: 1e-150 },
        InputLimit::disc(1.0),
        InputLimit::disc(3.7e140),
        InputLimit::Disc {
            u_max: 2e-120,
            sides: 3,
        },
        InputLimit::Disc {
            u_max: 5.0,
            sides: MAX_DISC_SIDES,
        },
    ];
    let (mut inside, mut outside) = (0, 0);
    for limit in limits {
        let set = LimitSet::new(limit).unwrap();
        let hard = set.hard();
        for _ in 0..20_000 {
            let shrink = 1.0 - 10f64.powf(-8.0 - 8.0 * unit_f64());
            // Half of them along a row's normal, where the row is closest.
            let towards = if unit_f64() < 0.5 {
                let angle = 2.0 * std::f64::consts::PI * unit_f64();
                Vec2::new(angle.cos(), angle.sin())
            } else {
                hard.rows[(unit_f64() * hard.rows.len() as f64) as usize].a
            };
            let u = towards * (hard.inner * shrink);
            if hard.deep_inside(u.norm(), u.norm()) {
                inside += 1;
                for &HalfPlane { a: n, b: c } in hard.rows {
                    assert!(
                        n.dot(u) - c - 0.0 < 0.0,
                        "{limit:?}: {u:?} violates ({n:?}, {c})"
                    );
                }
            } else {
                outside += 1;
            }
            // A line through u (its unconstrained optimum), from a point p0 on it.
            let angle = 2.0 * std::f64::consts::PI * unit_f64();
            let s_opt = (unit_f64() - 0.5) * 4.0 * hard.c_max;
            let (line, q) = line_through(u, angle, s_opt);
            if hard.deep_inside(q.norm(), line.s_opt.abs() + line.p0.norm()) {
                assert!(
                    first_pass_skips(hard.rows, &line),
                    "{limit:?}: a hard row bounds the line through {q:?}"
                );
            }
        }
    }
    assert!(
        inside > 10_000 && outside > 10_000,
        "{inside} inside, {outside} not"
    );
}

/// `approx_atan2` is within 0.0038 rad of `atan2` (dense samples of the octant's `t`, and
/// every quadrant).
#[test]
fn approx_atan2_is_within_its_bound() {
    let mut worst: f64 = 0.0;
    for i in 0..=400_000 {
        let a = std::f64::consts::PI * (i as f64 / 200_000.0 - 1.0);
        for r in [1e-150, 1.0, 3e140] {
            let (y, x) = (a.sin() * r, a.cos() * r);
            let e = (approx_atan2(y, x) - y.atan2(x)).abs();
            let e = e.min((e - 2.0 * std::f64::consts::PI).abs());
            worst = worst.max(e);
        }
    }
    assert!(worst < 0.0038, "worst error {worst}");
    assert!(
        worst > 0.003,
        "worst error {worst}: the approximation is not the documented one"
    );
    // And the bound `Hard::window` puts on `acos`.
    for i in 0..1_000_000 {
        let x = i as f64 / 1e6;
        assert!(
            x.acos() <= std::f64::consts::FRAC_PI_2 * (1.0 - x).sqrt(),
            "acos {x}"
        );
    }
}

/// The claim of `Hard::window`: at points outside the inner disc (up to 100 times its
/// radius, many of them just outside, some along a row's normal or between two rows), every
/// row outside the window has a negative computed violation, at the point and on every line
/// through it, and the window is mostly much smaller than the polygon.
#[test]
fn rows_outside_the_window_hold() {
    let mut unit_f64 = stream(0x9e37_79b9_7f4a_7c15);
    let (mut narrow, mut total) = (0, 0);
    for limit in [
        InputLimit::disc(1.0),
        InputLimit::disc(2e-140),
        InputLimit::Disc {
            u_max: 7e120,
            sides: 17,
        },
        InputLimit::Disc {
            u_max: 3.0,
            sides: MAX_DISC_SIDES,
        },
    ] {
        let set = LimitSet::new(limit).unwrap();
        let full = set.hard();
        for _ in 0..20_000 {
            // A prefix of the rows now and then, as `project_hard` passes them.
            let hard = if unit_f64() < 0.3 {
                Hard {
                    rows: &full.rows[..(unit_f64() * full.rows.len() as f64) as usize],
                    ..full
                }
            } else {
                full
            };
            let grow = if unit_f64() < 0.5 {
                1.0 + 10f64.powf(-16.0 + 14.0 * unit_f64())
            } else {
                10f64.powf(2.0 * unit_f64())
            };
            let towards = match (unit_f64() * 3.0) as usize {
                0 => full.rows[(unit_f64() * full.rows.len() as f64) as usize].a,
                1 => {
                    let j = (unit_f64() * full.rows.len() as f64) as usize;
                    let a = 2.0 * std::f64::consts::PI * (j as f64 + 0.5) / full.sides as f64;
                    Vec2::new(a.cos(), a.sin())
                }
                _ => {
                    let a = 2.0 * std::f64::consts::PI * unit_f64();
                    Vec2::new(a.cos(), a.sin())
                }
            };
            let q = towards * (hard.inner * grow);
            // The point as a checked point, and as the optimum of a line through it.
            let outside_point = hard.window(q, q.norm());
            let angle = 2.0 * std::f64::consts::PI * unit_f64();
            let (line, ql) = line_through(q, angle, (unit_f64() - 0.5) * 4.0 * q.norm());
            let outside_line = hard.window(ql, line.s_opt.abs() + line.p0.norm());
            if let Some(w) = outside_point {
                total += 1;
                if w.first.len() + w.second.len() < hard.rows.len() / 2 {
                    narrow += 1;
                }
                for (j, &HalfPlane { a: n, b: c }) in hard.rows.iter().enumerate() {
                    if !w.first.contains(&j) && !w.second.contains(&j) {
                        assert!(
                            n.dot(q) - c - 0.0 < 0.0,
                            "{limit:?}: row {j} outside the window at {q:?} is violated"
                        );
                    }
                }
            }
            if let Some(w) = outside_line {
                for (j, row) in hard.rows.iter().enumerate() {
                    if !w.first.contains(&j) && !w.second.contains(&j) {
                        assert!(
                            first_pass_skips(std::slice::from_ref(row), &line),
                            "{limit:?}: row {j} outside the window bounds the line through {ql:?}"
                        );
                    }
                }
            }
        }
    }
    assert!(
        total > 40_000 && narrow * 2 > total,
        "{narrow} narrow windows of {total}"
    );
}
