//! The instance families (random rows, rows through the optimum, duplicates, parallel and
//! antiparallel rows, nearly parallel rows, infeasible antiparallel pairs, triangles and random
//! sets, feasible sets of one point, zero rows, far nominal inputs) and one test a family, each
//! instance checked by [`super::check`] through [`super::run_family`].

use super::*;

/// `k` random rows `n·u ≤ n·q + U(lo, hi)` with magnitudes `10^U(m_lo, m_hi)`.
fn random_rows(
    rng: &mut Rng,
    k: usize,
    q: Vec2,
    off: (f64, f64),
    mag: (f64, f64),
) -> Vec<HalfPlane> {
    (0..k)
        .map(|_| {
            let n = rng.unit_vec();
            let c = n.dot(q) + rng.uniform(off.0, off.1);
            row(n, c, rng.log_uniform(mag.0, mag.1))
        })
        .collect()
}

pub(super) fn gen_random(rng: &mut Rng, k_max: usize, mag: (f64, f64)) -> Instance {
    let k = rng.int(1, k_max);
    let q = rng.point(2.0);
    let rows = random_rows(rng, k, q, (-0.5, 2.0), mag);
    Instance::new(rng.point(4.0), rows)
}

/// Rows through `p` such that `p` is the optimum for `û = p + s g`, plus rows loose at `p`.
pub(super) fn gen_through(rng: &mut Rng, mag: (f64, f64)) -> Instance {
    let p = rng.point(3.0);
    let g_angle = rng.angle();
    let g = unit(g_angle);
    let u_hat = p + g * rng.log_uniform(-2.0, 0.7);
    let mut rows = Vec::new();
    match rng.int(0, 2) {
        // û − p along one row's normal; the other rows through p carry zero multipliers.
        0 => rows.push(row_through(g, p, rng.log_uniform(mag.0, mag.1))),
        // Two rows whose normal cone strictly contains û − p.
        1 => {
            let (a1, a2) = (rng.uniform(0.01, 1.55), rng.uniform(0.01, 1.55));
            rows.push(row_through(
                unit(g_angle + a1),
                p,
                rng.log_uniform(mag.0, mag.1),
            ));
            rows.push(row_through(
                unit(g_angle - a2),
                p,
                rng.log_uniform(mag.0, mag.1),
            ));
        }
        // Several rows within ±90° of g, at least one on each side.
        _ => {
            let k = rng.int(2, 6);
            for j in 0..k {
                let side = if j == 0 {
                    1.0
                } else if j == 1 {
                    -1.0
                } else {
                    rng.sign()
                };
                let off = side * rng.uniform(1e-3, 0.49 * PI);
                rows.push(row_through(
                    unit(g_angle + off),
                    p,
                    rng.log_uniform(mag.0, mag.1),
                ));
            }
        }
    }
    // More rows through p, in any direction (they may shrink the feasible set to {p}).
    for _ in 0..rng.int(0, 3) {
        let n = rng.unit_vec();
        rows.push(row_through(n, p, rng.log_uniform(mag.0, mag.1)));
    }
    // Rows strictly satisfied at p.
    for _ in 0..rng.int(0, 8) {
        let n = rng.unit_vec();
        rows.push(row(
            n,
            n.dot(p) + rng.log_uniform(-3.0, 0.3),
            rng.log_uniform(mag.0, mag.1),
        ));
    }
    rng.shuffle(&mut rows);
    rows.truncate(16);
    // Truncation may drop the rows that made p optimal: only keep the expectation if it holds.
    let mut inst = Instance::new(u_hat, rows);
    let through: Vec<Vec2> = normalized(&inst.rows)
        .into_iter()
        .filter(|(n, c)| (n.dot(p) - c).abs() <= 1e-12 * (1.0 + p.norm()))
        .map(|r| r.0)
        .collect();
    if kkt_residual(p - u_hat, &through) <= 1e-12 * (1.0 + u_hat.norm()) {
        inst.expect_u = Some(p);
    }
    inst
}

fn gen_duplicates(rng: &mut Rng) -> Instance {
    let mut inst = if rng.chance(0.5) {
        gen_random(rng, 8, (-1.0, 1.0))
    } else {
        gen_through(rng, (-1.0, 1.0))
    };
    let keep_optimum = inst.expect_u.is_some();
    for _ in 0..rng.int(1, 8) {
        let r = inst.rows[rng.int(0, inst.rows.len() - 1)];
        let dup = match rng.int(0, 2) {
            0 => r,
            1 => {
                let m = rng.log_uniform(-3.0, 3.0);
                HalfPlane::new(r.a * m, r.b * m)
            }
            _ => {
                // Offset copy: looser when the optimum must be kept, either way otherwise.
                let s = if keep_optimum { 1.0 } else { rng.sign() };
                HalfPlane::new(r.a, r.b + s * r.a.norm() * rng.log_uniform(-12.0, -6.0))
            }
        };
        inst.rows.push(dup);
    }
    rng.shuffle(&mut inst.rows);
    inst
}

pub(super) fn gen_parallel(rng: &mut Rng) -> Instance {
    let q = rng.point(2.0);
    let mut rows = Vec::new();
    for _ in 0..rng.int(1, 3) {
        let n = rng.unit_vec();
        for _ in 0..rng.int(1, 5) {
            let nn = n * rng.sign();
            rows.push(row(
                nn,
                nn.dot(q) + rng.uniform(-0.8, 1.5),
                rng.log_uniform(-1.0, 1.0),
            ));
        }
    }
    let k = rng.int(0, 3);
    rows.extend(random_rows(rng, k, q, (-0.5, 2.0), (-1.0, 1.0)));
    rng.shuffle(&mut rows);
    Instance::new(rng.point(4.0), rows)
}

/// A bundle of `k` normals at angles `base + ε_j`, `ε_0 = 0`, `|ε_j| = 10^U(-11, -3)`; returns the
/// normals and the smallest non-zero `|ε_j|`.
fn bundle(rng: &mut Rng, base: f64, k: usize) -> (Vec<Vec2>, f64) {
    let mut eps_min: f64 = 1.0;
    let normals = (0..k)
        .map(|j| {
            let eps = if j == 0 {
                0.0
            } else {
                rng.sign() * rng.log_uniform(-11.0, -3.0)
            };
            if j > 0 {
                eps_min = eps_min.min(eps.abs());
            }
            unit(base + eps)
        })
        .collect();
    (normals, eps_min)
}

/// Rows with the given nearly parallel normals through `p`, plus loose rows, and `û = p + s n_0`:
/// `p` is the optimum, `û − p` lying in the normal cone when the bundle straddles `n_0` and on
/// a normal otherwise.
fn concurrent_bundle(rng: &mut Rng, p: Vec2, n0: Vec2, normals: &[Vec2]) -> Instance {
    let mut rows: Vec<HalfPlane> = normals
        .iter()
        .map(|&n| row_through(n, p, rng.log_uniform(-1.0, 1.0)))
        .collect();
    let extra = rng.int(0, 3);
    rows.extend(random_rows(rng, extra, p, (0.2, 2.0), (-1.0, 1.0)));
    rng.shuffle(&mut rows);
    let mut inst = Instance::new(p + n0 * rng.log_uniform(-1.0, 0.7), rows);
    inst.expect_u = Some(p);
    inst
}

/// Nearly parallel rows through a generic point `p` (so `b = a·p` carries rounding).
pub(super) fn gen_concurrent_bundle(rng: &mut Rng) -> Instance {
    let p = rng.point(2.0);
    let base = rng.angle();
    let k = rng.int(3, 6);
    let (normals, eps_min) = bundle(rng, base, k);
    let mut inst = concurrent_bundle(rng, p, unit(base), &normals);
    inst.cond = 1.0 + 1e-4 / eps_min;
    inst
}

pub(super) fn gen_nearly_parallel(rng: &mut Rng) -> Instance {
    let q = rng.point(2.0);
    let base = rng.angle();
    let n0 = unit(base);
    let k = rng.int(2, 6);
    let (normals, mut eps_min) = bundle(rng, base, k);
    let mut inst = match rng.int(0, 3) {
        // Nearly parallel rows through the origin (b = 0 exactly, as for CBF rows with h = 0);
        // û along n_0, inside the cone of the bundle, so 0 is the optimum.
        0 => concurrent_bundle(rng, Vec2::ZERO, n0, &normals),
        // The bundle as one side of an infeasible triangle relaxed by t: t* = t exactly.
        1 => {
            let t = rng.log_uniform(-4.0, 0.0);
            let others = loop {
                let o = [rng.unit_vec(), rng.unit_vec()];
                if max_gap(&[n0, o[0], o[1]]) < PI - 1e-2 {
                    break o;
                }
            };
            let mut rows: Vec<HalfPlane> = normals
                .iter()
                .enumerate()
                .map(|(j, &n)| {
                    let dc = if j == 0 {
                        0.0
                    } else {
                        rng.log_uniform(-12.0, -1.0)
                    };
                    row(n, n.dot(q) - t + dc, rng.log_uniform(-1.0, 1.0))
                })
                .collect();
            for n in others {
                rows.push(row(n, n.dot(q) - t, rng.log_uniform(-1.0, 1.0)));
            }
            rng.shuffle(&mut rows);
            let mut inst = Instance::new(rng.point(4.0), rows);
            inst.expect_t = Some(t);
            inst
        }
        // Nearly parallel rows with different offsets (a far wedge vertex), maybe with a nearly
        // antiparallel row leaving a strip of positive width near q (wider than the tightest
        // offset, so that the feasible set does not retreat to a far wedge).
        _ => {
            let mut dc_min: f64 = 0.0;
            let mut rows: Vec<HalfPlane> = normals
                .iter()
                .map(|&n| {
                    let dc = if rng.chance(0.2) {
                        0.0
                    } else {
                        rng.sign() * rng.log_uniform(-12.0, -1.0)
                    };
                    dc_min = dc_min.min(dc);
                    row(n, n.dot(q) + dc, rng.log_uniform(-1.0, 1.0))
                })
                .collect();
            if rng.chance(0.4) {
                let eps = rng.sign() * rng.log_uniform(-11.0, -3.0);
                eps_min = eps_min.min(eps.abs());
                let n = -unit(base + eps);
                let width = -dc_min + rng.log_uniform(-3.0, 0.0);
                rows.push(row(n, n.dot(q) + width, rng.log_uniform(-1.0, 1.0)));
            }
            let extra = rng.int(0, 3);
            rows.extend(random_rows(rng, extra, q, (0.2, 2.0), (-1.0, 1.0)));
            rng.shuffle(&mut rows);
            let u_hat = q + n0 * rng.log_uniform(-1.0, 0.7) + n0.perp() * rng.uniform(-3.0, 3.0);
            Instance::new(u_hat, rows)
        }
    };
    // The vertex of two lines at angle ε moves by δ/ε under a perturbation δ of the data, and
    // clarabel is accurate to ~1e-10: its answers are compared with that allowance.
    inst.cond = 1.0 + 1e-4 / eps_min;
    inst
}

pub(super) fn gen_infeasible_pair(rng: &mut Rng) -> Instance {
    let q = rng.point(2.0);
    let n = rng.unit_vec();
    let gap = rng.log_uniform(-4.0, 0.5);
    let mut rows = vec![
        row(n, n.dot(q) - gap, rng.log_uniform(-1.0, 1.0)),
        row(-n, -n.dot(q) - gap, rng.log_uniform(-1.0, 1.0)),
    ];
    let analytic = rng.chance(0.5);
    for _ in 0..rng.int(0, 10) {
        let m = rng.unit_vec();
        let c = if analytic {
            m.dot(q) - gap + rng.log_uniform(-3.0, 0.5)
        } else {
            m.dot(q) + rng.uniform(-1.0, 1.0)
        };
        rows.push(row(m, c, rng.log_uniform(-1.0, 1.0)));
    }
    rng.shuffle(&mut rows);
    let mut inst = Instance::new(rng.point(4.0), rows);
    if analytic {
        inst.expect_t = Some(gap);
    }
    inst
}

/// Three unit normals that positively span the plane (largest gap below π − 1e-3).
fn spanning_triple(rng: &mut Rng) -> [Vec2; 3] {
    loop {
        let ns = [rng.unit_vec(), rng.unit_vec(), rng.unit_vec()];
        if max_gap(&ns) < PI - 1e-3 {
            return ns;
        }
    }
}

pub(super) fn gen_infeasible_triangle(rng: &mut Rng) -> Instance {
    let q = rng.point(3.0);
    let t = rng.log_uniform(-4.0, 0.5);
    let mut rows: Vec<HalfPlane> = spanning_triple(rng)
        .iter()
        .map(|&n| row(n, n.dot(q) - t, rng.log_uniform(-1.0, 1.0)))
        .collect();
    let analytic = rng.chance(0.5);
    for _ in 0..rng.int(0, 8) {
        let m = rng.unit_vec();
        let c = if analytic {
            m.dot(q) - t + rng.log_uniform(-3.0, 0.5)
        } else {
            m.dot(q) + rng.uniform(-1.0, 1.0)
        };
        rows.push(row(m, c, rng.log_uniform(-1.0, 1.0)));
    }
    rng.shuffle(&mut rows);
    let mut inst = Instance::new(rng.point(5.0), rows);
    if analytic {
        inst.expect_t = Some(t);
    }
    inst
}

/// Random rows that are infeasible by a clear margin (rejection sampled against clarabel).
fn gen_infeasible_random(rng: &mut Rng) -> Instance {
    loop {
        let k = rng.int(2, 16);
        let q = rng.point(2.0);
        let rows = random_rows(rng, k, q, (-1.5, 0.3), (-1.0, 1.0));
        let inst = Instance::new(rng.point(5.0), rows);
        if let Ok((t, _)) = oracle_lp(&normalized(&inst.rows), 1e6, 1e3) {
            if t > 1e-4 {
                return inst;
            }
        }
    }
}

/// Rows through `p` whose normals positively span: the feasible set is `{p}` and `t* = 0`.
pub(super) fn gen_single_point(rng: &mut Rng) -> Instance {
    let p = rng.point(3.0);
    let mut rows: Vec<HalfPlane> = spanning_triple(rng)
        .iter()
        .map(|&n| row_through(n, p, rng.log_uniform(-1.0, 1.0)))
        .collect();
    for _ in 0..rng.int(0, 3) {
        let n = rng.unit_vec();
        rows.push(row_through(n, p, rng.log_uniform(-1.0, 1.0)));
    }
    for _ in 0..rng.int(0, 4) {
        let n = rng.unit_vec();
        rows.push(row(
            n,
            n.dot(p) + rng.log_uniform(-3.0, 0.3),
            rng.log_uniform(-1.0, 1.0),
        ));
    }
    rng.shuffle(&mut rows);
    let mut inst = Instance::new(rng.point(5.0), rows);
    inst.expect_u = Some(p);
    inst.expect_t = Some(0.0);
    inst
}

fn gen_zero_rows(rng: &mut Rng) -> Instance {
    let mut inst = gen_random(rng, 10, (-1.0, 1.0));
    for _ in 0..rng.int(1, 3) {
        let at = rng.int(0, inst.rows.len());
        let b = rng.uniform(-2.0, 2.0);
        inst.rows.insert(at, HalfPlane::new(Vec2::new(0.0, 0.0), b));
    }
    inst
}

fn gen_far(rng: &mut Rng) -> Instance {
    let k = rng.int(1, 16);
    let q = rng.point(1.0) * rng.log_uniform(-2.0, 2.0);
    let width = rng.log_uniform(-2.0, 2.0);
    let rows = random_rows(rng, k, q, (-0.3 * width, width), (-1.0, 1.0));
    Instance::new(rng.unit_vec() * rng.log_uniform(0.0, 3.0), rows)
}

// ---------------------------------------------------------------------------------------------
// Tests.
// ---------------------------------------------------------------------------------------------

#[test]
fn random_mixed() {
    let st = run_family("random_mixed", 0x5EED_0001, 2000, 0.01, |r| {
        gen_random(r, 16, (-1.0, 1.0))
    });
    assert!(
        st.solved > 200 && st.relaxed > 200,
        "family should mix both outcomes: {st:?}"
    );
}

#[test]
fn rows_through_the_optimum() {
    let st = run_family("through_optimum", 0x5EED_0002, 1500, 0.01, |r| {
        gen_through(r, (-1.0, 1.0))
    });
    assert!(
        st.analytic > 1400,
        "most instances should keep their constructed optimum: {st:?}"
    );
}

#[test]
fn duplicate_rows() {
    run_family("duplicates", 0x5EED_0003, 1000, 0.01, gen_duplicates);
}

#[test]
fn parallel_and_antiparallel_rows() {
    let st = run_family("parallel", 0x5EED_0004, 1000, 0.01, gen_parallel);
    assert!(
        st.solved > 100 && st.relaxed > 100,
        "family should mix both outcomes: {st:?}"
    );
}

#[test]
fn badly_scaled_rows() {
    run_family("scaled", 0x5EED_0005, 1000, 0.01, |r| {
        if r.chance(0.5) {
            gen_random(r, 16, (-6.0, 6.0))
        } else {
            gen_through(r, (-6.0, 6.0))
        }
    });
}

#[test]
fn nearly_parallel_rows() {
    run_family(
        "nearly_parallel",
        0x5EED_0006,
        1000,
        0.05,
        gen_nearly_parallel,
    );
}

#[test]
fn infeasible_antiparallel_pair() {
    let st = run_family(
        "infeasible_pair",
        0x5EED_0007,
        1000,
        0.01,
        gen_infeasible_pair,
    );
    assert_eq!(st.relaxed, 1000);
}

#[test]
fn infeasible_triangle() {
    let st = run_family(
        "infeasible_triangle",
        0x5EED_0008,
        1000,
        0.01,
        gen_infeasible_triangle,
    );
    assert_eq!(st.relaxed, 1000);
}

#[test]
fn infeasible_random() {
    let st = run_family(
        "infeasible_random",
        0x5EED_0009,
        1000,
        0.01,
        gen_infeasible_random,
    );
    assert_eq!(st.relaxed, 1000);
}

#[test]
fn feasible_set_is_one_point() {
    run_family("single_point", 0x5EED_000A, 500, 0.01, gen_single_point);
}

#[test]
fn zero_rows_are_ignored() {
    run_family("zero_rows", 0x5EED_000B, 500, 0.01, gen_zero_rows);
}

#[test]
fn far_nominal_and_large_offsets() {
    run_family("far", 0x5EED_000C, 500, 0.01, gen_far);
}
