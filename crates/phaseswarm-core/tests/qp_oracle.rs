//! Oracle tests for [`phaseswarm_core::qp`]: the exact 2-D solver is checked against the general
//! conic interior-point solver `clarabel` on 12 000 deterministic pseudo-random instances
//! (SplitMix64, fixed seeds), including the degenerate families that incremental 2-D programs
//! get wrong: rows through the optimum, duplicates, parallel and antiparallel rows, badly scaled
//! rows, nearly parallel rows, zero rows, a feasible set reduced to one point, and infeasible
//! sets of the antiparallel-pair, triangle and random kinds.
//!
//! Every instance gets the same checks (see [`check`]), with tolerances relative to
//! `scale = 1 + ‖û‖ + max_k |c_k| + ‖u‖`:
//! * `min_relaxation`: `-inf` when the normals lie in an open half-plane (decided from their
//!   angles), otherwise against clarabel's LP `min t  s.t.  n_k·u − t ≤ c_k`;
//! * the Solved/Relaxed classification against the sign of that `t*` (outside a band around 0);
//! * feasible: max violation, KKT stationarity (exact 2-D non-negative least squares on the active
//!   rows) and `u` against clarabel's QP `min ½uᵀu − ûᵀu  s.t.  a_k·u ≤ b_k`;
//! * infeasible: `relaxation` against `t*`, the relaxed violation against the margin, KKT of the
//!   relaxed problem, and `u` against clarabel's projection onto `{n_k·u ≤ c_k + t* + margin}`;
//! * the same answer with the rows in reverse order;
//! * analytic optima (`u = p`, `t* = t`) where the construction knows them.
//!
//! Failures print the instance as Rust source so that it can be pasted into a unit test.
//!
//! Two defects of `qp.rs` found by these tests (nearly parallel rows through one point reported
//! infeasible; same-direction rows within the old parallel tolerance returning û) are pinned by
//! the regression tests of `qp_oracle/regressions.rs`, named after them.
//!
//! This file holds the instances, the clarabel oracle and the checks; the tests are in
//! `qp_oracle/`: the families (`families.rs`), the regressions (`regressions.rs`), the checked
//! input (`checked_input.rs`) and the input limits (`limited.rs`).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use phaseswarm_core::Vec2;
use phaseswarm_core::qp::{self, HalfPlane, QpSolution, QpStatus, RELAX_MARGIN};
use std::f64::consts::PI;
use std::fmt::Write as _;

mod common;
use common::Rng;
#[path = "qp_common/mod.rs"]
mod qp_common;

fn unit(angle: f64) -> Vec2 {
    let (s, c) = angle.sin_cos();
    Vec2::new(c, s)
}

// ---------------------------------------------------------------------------------------------
// Instances.
// ---------------------------------------------------------------------------------------------

#[derive(Clone)]
struct Instance {
    u_hat: Vec2,
    rows: Vec<HalfPlane>,
    /// Known optimum of the (feasible) QP.
    expect_u: Option<Vec2>,
    /// Known `t*` (`0` for a feasible set reduced to one point).
    expect_t: Option<f64>,
    /// Multiplier of the clarabel comparison tolerance (conditioning of nearly parallel rows).
    cond: f64,
}

impl Instance {
    fn new(u_hat: Vec2, rows: Vec<HalfPlane>) -> Self {
        Instance {
            u_hat,
            rows,
            expect_u: None,
            expect_t: None,
            cond: 1.0,
        }
    }
}

fn describe(family: &str, index: usize, inst: &Instance) -> String {
    let mut s = format!("family {family} #{index}\n");
    s.push_str(&qp_common::rust_source(inst.u_hat, &inst.rows));
    if let Some(p) = inst.expect_u {
        let _ = writeln!(s, "    expected u = ({:?}, {:?})", p.x, p.y);
    }
    if let Some(t) = inst.expect_t {
        let _ = writeln!(s, "    expected t* = {t:?}");
    }
    s
}

/// `a = n·m`, `b = c·m`: the row `n·u ≤ c` with normal magnitude `m`.
fn row(n: Vec2, c: f64, m: f64) -> HalfPlane {
    HalfPlane::new(n * m, c * m)
}

/// The row `n·u ≤ n·p` through `p`, `b` computed from `a` itself.
fn row_through(n: Vec2, p: Vec2, m: f64) -> HalfPlane {
    let a = n * m;
    HalfPlane::new(a, a.dot(p))
}

/// Normalized non-zero rows `(n_k, c_k)`, as the solver sees them.
fn normalized(rows: &[HalfPlane]) -> Vec<(Vec2, f64)> {
    rows.iter()
        .filter_map(|r| {
            let m = r.a.norm();
            (m > 0.0).then(|| (r.a / m, r.b / m))
        })
        .collect()
}

/// Largest circular gap between the directions of `normals`; `< π` iff they positively span.
fn max_gap(normals: &[Vec2]) -> f64 {
    let mut ang: Vec<f64> = normals.iter().map(|n| n.y.atan2(n.x)).collect();
    ang.sort_by(f64::total_cmp);
    let mut gap = ang[0] + 2.0 * PI - ang[ang.len() - 1];
    for w in ang.windows(2) {
        gap = gap.max(w[1] - w[0]);
    }
    gap
}

// ---------------------------------------------------------------------------------------------
// Oracle: clarabel.
// ---------------------------------------------------------------------------------------------

/// Gap and feasibility tolerances tried in turn: the first is near what clarabel reaches in double
/// precision, the looser ones are fallbacks for the rare instance on which it stalls.
const ORACLE_TOLS: [f64; 3] = [1e-13, 1e-11, 1e-9];

fn settings(tol: f64) -> DefaultSettings<f64> {
    DefaultSettings {
        verbose: false,
        max_iter: 500,
        tol_gap_abs: tol,
        tol_gap_rel: tol,
        tol_feas: tol,
        tol_infeas_abs: 1e-10,
        tol_infeas_rel: 1e-10,
        ..DefaultSettings::default()
    }
}

/// Dense row-major `m × n` to CSC, skipping exact zeros.
fn csc(m: usize, n: usize, dense: &[f64]) -> CscMatrix<f64> {
    let (mut colptr, mut rowval, mut nzval) = (vec![0], Vec::new(), Vec::new());
    for j in 0..n {
        for i in 0..m {
            let v = dense[i * n + j];
            if v != 0.0 {
                rowval.push(i);
                nzval.push(v);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(m, n, colptr, rowval, nzval)
}

/// `argmin ½‖u − û‖²  s.t.  a_k·u ≤ b_k` by clarabel, with the tolerance it reached.
///
/// By strong convexity an objective gap `ε` bounds the error of `u` by `√(2ε)`, and on degenerate
/// instances (several rows through the optimum) an interior-point `u` is indeed only that accurate;
/// hence the tight tolerances.
fn oracle_qp(u_hat: Vec2, rows: &[(Vec2, f64)]) -> Result<(Vec2, f64), SolverStatus> {
    if rows.is_empty() {
        return Ok((u_hat, 0.0));
    }
    let p = CscMatrix::identity(2);
    let q = [-u_hat.x, -u_hat.y];
    let dense: Vec<f64> = rows.iter().flat_map(|(a, _)| [a.x, a.y]).collect();
    let a = csc(rows.len(), 2, &dense);
    let b: Vec<f64> = rows.iter().map(|r| r.1).collect();
    let cones = [SupportedConeT::NonnegativeConeT(rows.len())];
    let mut status = SolverStatus::Unsolved;
    for tol in ORACLE_TOLS {
        let mut solver =
            DefaultSolver::new(&p, &q, &a, &b, &cones, settings(tol)).expect("clarabel setup");
        solver.solve();
        status = solver.solution.status;
        if status == SolverStatus::Solved {
            return Ok((Vec2::new(solver.solution.x[0], solver.solution.x[1]), tol));
        }
        if status == SolverStatus::AlmostSolved && tol == ORACLE_TOLS[ORACLE_TOLS.len() - 1] {
            // Typical of relaxed sets that are strips of width ~1e-9: the iterate is still good,
            // but is compared as if the gap were only 1e-7.
            return Ok((Vec2::new(solver.solution.x[0], solver.solution.x[1]), 1e-7));
        }
    }
    Err(status)
}

/// `min t  s.t.  n_k·u − t ≤ c_k,  |u|∞ ≤ r_box,  t ≥ −t_floor` by clarabel: `(t*, u)`.
fn oracle_lp(rows: &[(Vec2, f64)], r_box: f64, t_floor: f64) -> Result<(f64, Vec2), SolverStatus> {
    let safety_box = [
        (Vec2::new(1.0, 0.0), r_box),
        (Vec2::new(-1.0, 0.0), r_box),
        (Vec2::new(0.0, 1.0), r_box),
        (Vec2::new(0.0, -1.0), r_box),
    ];
    oracle_lp_hard(rows, &safety_box, Some(t_floor))
}

/// `min t  s.t.  n_k·u − t ≤ c_k (soft),  m_j·u ≤ d_j (hard)` and, if given, `t ≥ −t_floor`, by
/// clarabel: `(t*, u)`. The hard rows must bound `u` (or the floor bound `t`).
fn oracle_lp_hard(
    soft: &[(Vec2, f64)],
    hard: &[(Vec2, f64)],
    t_floor: Option<f64>,
) -> Result<(f64, Vec2), SolverStatus> {
    let m = soft.len() + hard.len() + usize::from(t_floor.is_some());
    let mut dense = Vec::with_capacity(3 * m);
    let mut b = Vec::with_capacity(m);
    for (n, c) in soft {
        dense.extend_from_slice(&[n.x, n.y, -1.0]);
        b.push(*c);
    }
    for (n, c) in hard {
        dense.extend_from_slice(&[n.x, n.y, 0.0]);
        b.push(*c);
    }
    if let Some(t_floor) = t_floor {
        dense.extend_from_slice(&[0.0, 0.0, -1.0]);
        b.push(t_floor);
    }
    let p = CscMatrix::zeros((3, 3));
    let q = [0.0, 0.0, 1.0];
    let a = csc(m, 3, &dense);
    let cones = [SupportedConeT::NonnegativeConeT(m)];
    let mut status = SolverStatus::Unsolved;
    for tol in ORACLE_TOLS {
        let mut solver =
            DefaultSolver::new(&p, &q, &a, &b, &cones, settings(tol)).expect("clarabel setup");
        solver.solve();
        status = solver.solution.status;
        if status == SolverStatus::Solved {
            let x = &solver.solution.x;
            return Ok((x[2], Vec2::new(x[0], x[1])));
        }
    }
    Err(status)
}

// ---------------------------------------------------------------------------------------------
// Independent checks.
// ---------------------------------------------------------------------------------------------

/// `min_{λ ≥ 0} ‖r + Σ λ_k n_k‖` over the given unit normals. In two dimensions the projection of
/// `−r` onto a polyhedral cone lies on one generator or inside the cone of two, so enumerating the
/// empty set, singletons and pairs gives the exact non-negative least-squares residual.
fn kkt_residual(r: Vec2, normals: &[Vec2]) -> f64 {
    // Computed without forming Σ λ_k n_k: near-parallel active rows have huge multipliers, and the
    // cancellation in r + Σ λ_k n_k would swamp the residual.
    let w = -r;
    for (i, &ni) in normals.iter().enumerate() {
        for &nj in &normals[i + 1..] {
            let det = ni.cross(nj);
            // w = λ_i n_i + λ_j n_j with λ ≥ 0 (Cramer's rule, signs only): residual 0.
            if det != 0.0 && w.cross(nj) / det >= 0.0 && ni.cross(w) / det >= 0.0 {
                return 0.0;
            }
        }
    }
    let mut best = r.norm();
    for &n in normals {
        // λ = w·n > 0 leaves the component of r across n.
        if w.dot(n) > 0.0 {
            best = best.min(r.cross(n).abs());
        }
    }
    best
}

/// `max_k (n_k·u − c_k)` (`-inf` for no rows).
fn max_violation(rows: &[(Vec2, f64)], u: Vec2) -> f64 {
    rows.iter()
        .map(|(n, c)| n.dot(u) - c)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Stationarity residual of `u` for `min ½‖u − û‖²  s.t.  n_k·u ≤ c_k + slack`, with the rows
/// within `act_tol` of their boundary taken as active.
fn stationarity(u_hat: Vec2, u: Vec2, rows: &[(Vec2, f64)], slack: f64, act_tol: f64) -> f64 {
    let active: Vec<Vec2> = rows
        .iter()
        .filter(|(n, c)| (n.dot(u) - c - slack).abs() <= act_tol)
        .map(|r| r.0)
        .collect();
    kkt_residual(u - u_hat, &active)
}

// Tolerances, relative to `scale` (see the module documentation).
/// Band around `t* = 0` in which the classification is not checked.
const BAND: f64 = 1e-7;
/// Feasible `u`: max normalized violation.
const FEAS: f64 = 1e-9;
/// Rows this close to their boundary are active in the KKT check.
const ACTIVE: f64 = 1e-8;
/// KKT stationarity residual.
const KKT: f64 = 1e-8;
/// Feasible `u` against clarabel.
const U_ORACLE: f64 = 1e-6;
/// Relaxed `u` against clarabel's projection onto the (possibly tiny) relaxed set.
const U_RELAXED: f64 = 1e-5;
/// `min_relaxation` against clarabel's LP.
const T_ORACLE: f64 = 1e-7;
/// Against analytically known optima.
const EXACT: f64 = 1e-9;

#[derive(Default, Debug)]
struct Stats {
    instances: usize,
    solved: usize,
    relaxed: usize,
    in_band: usize,
    lp_compared: usize,
    qp_compared: usize,
    relaxed_compared: usize,
    /// LP optimum on the safety box `|u|∞ ≤ 1e3·scale` and moving with it: `t*` not compared.
    lp_on_box: usize,
    lp_failed: usize,
    /// Normals in an open half-plane (`t* = -inf`), decided from their angles.
    not_spanning: usize,
    /// The first few statuses with which clarabel failed.
    oracle_statuses: Vec<String>,
    qp_failed: usize,
    analytic: usize,
    // `max_u_err`, `max_relaxed_u_err` and `max_t_err` are relative to their bound (fail above 1),
    // `max_relaxed_excess` to the margin, the others to `scale`.
    max_u_err: f64,
    max_relaxed_u_err: f64,
    max_t_err: f64,
    max_violation: f64,
    max_kkt: f64,
    max_relaxed_excess: f64,
    max_analytic_err: f64,
}

impl Stats {
    fn note_failure(&mut self, what: String) {
        if self.oracle_statuses.len() < 8 {
            self.oracle_statuses.push(what);
        }
    }
}

/// `return Err(..)` unless the condition holds; a comparison with a NaN does not hold.
macro_rules! ensure {
    ($cond:expr, $($fmt:tt)+) => {
        let holds: bool = $cond;
        if !holds {
            return Err(format!($($fmt)+));
        }
    };
}

/// `t*` by clarabel's LP, inside the safety box `|u|∞ ≤ 1e3·scale`; when the LP optimum touches
/// the box, only if a box 100 times larger gives the same value. `None` (and counted) otherwise.
fn reference_t(rows: &[(Vec2, f64)], scale: f64, t_floor: f64, st: &mut Stats) -> Option<f64> {
    let r_box = 1e3 * scale;
    let on_box = |u: Vec2, r: f64| u.x.abs().max(u.y.abs()) >= 0.5 * r;
    let result = oracle_lp(rows, r_box, t_floor).and_then(|(t, u)| {
        if !on_box(u, r_box) {
            return Ok(Some(t));
        }
        oracle_lp(rows, 100.0 * r_box, t_floor)
            .map(|(t2, _)| ((t2 - t).abs() <= T_ORACLE * scale).then_some(t2))
    });
    match result {
        Ok(Some(t)) => Some(t),
        Ok(None) => {
            st.lp_on_box += 1;
            None
        }
        Err(e) => {
            st.lp_failed += 1;
            st.note_failure(format!("LP {e:?}"));
            None
        }
    }
}

/// Run every check on one instance; `Err` describes the first failed one.
fn check(inst: &Instance, st: &mut Stats) -> Result<(), String> {
    st.instances += 1;
    let sol: QpSolution = qp::solve(inst.u_hat, &inst.rows);
    // The checked entry points accept finite data and return the same solution, bit for bit.
    ensure!(
        qp::try_solve(inst.u_hat, &inst.rows) == Ok(sol),
        "try_solve differs from solve: {:?} vs {sol:?}",
        qp::try_solve(inst.u_hat, &inst.rows)
    );
    let t_mr = qp::min_relaxation(&inst.rows);
    let rows = normalized(&inst.rows);
    let raw: Vec<(Vec2, f64)> = inst
        .rows
        .iter()
        .filter(|r| r.a.norm() > 0.0)
        .map(|r| (r.a, r.b))
        .collect();
    let u = sol.u;
    // Far optima (vertices of nearly parallel rows) are only as accurate as their coordinates.
    let mut scale = 1.0
        + inst.u_hat.norm()
        + rows.iter().map(|r| r.1.abs()).fold(0.0, f64::max)
        + if u.is_finite() { u.norm() } else { 0.0 };
    if let Some(p) = inst.expect_u {
        scale += p.norm();
    }
    ensure!(u.is_finite(), "non-finite u = {u:?} ({sol:?})");
    ensure!(
        sol.relaxation.is_finite() && sol.relaxation >= 0.0,
        "relaxation {} must be finite and ≥ 0 ({sol:?})",
        sol.relaxation
    );
    match sol.status {
        QpStatus::Solved => st.solved += 1,
        QpStatus::Relaxed => st.relaxed += 1,
    }

    // t* and the classification: the sign pattern of the normals, then clarabel's LP.
    let mut t_ref = None;
    let normals: Vec<Vec2> = rows.iter().map(|r| r.0).collect();
    if rows.is_empty() || max_gap(&normals) > PI + 1e-9 {
        // The normals lie in an open half-plane: every row holds far enough along some direction.
        ensure!(
            t_mr == f64::NEG_INFINITY,
            "normals do not positively span the plane (largest gap {:e}) but min_relaxation = {t_mr:e}",
            if rows.is_empty() {
                2.0 * PI
            } else {
                max_gap(&normals)
            }
        );
        st.not_spanning += 1;
        t_ref = Some(f64::NEG_INFINITY);
    } else {
        let t_floor = 10.0 * scale;
        match reference_t(&rows, scale, t_floor, st) {
            Some(t) if t <= -t_floor + T_ORACLE * scale => {
                st.lp_compared += 1;
                ensure!(
                    t_mr <= t + T_ORACLE * scale,
                    "clarabel LP t* at its floor {t:e} (unbounded below) but min_relaxation = {t_mr:e}"
                );
                t_ref = Some(t);
            }
            Some(t) => {
                st.lp_compared += 1;
                let err = (t_mr - t).abs();
                let bound = T_ORACLE * scale * inst.cond;
                st.max_t_err = st.max_t_err.max(err / bound);
                ensure!(
                    err <= bound,
                    "min_relaxation = {t_mr:e}, clarabel LP t* = {t:e} (diff {err:e})"
                );
                t_ref = Some(t);
            }
            None => {}
        }
    }
    if let Some(t) = t_ref {
        if t > BAND * scale {
            ensure!(
                sol.status == QpStatus::Relaxed,
                "clarabel t* = {t:e} > 0 (infeasible) but {sol:?}"
            );
            let err = (sol.relaxation - t).abs();
            ensure!(
                err <= T_ORACLE * scale * inst.cond,
                "relaxation {:e} differs from clarabel t* = {t:e} by {err:e}",
                sol.relaxation
            );
        } else if t < -BAND * scale {
            ensure!(
                sol.status == QpStatus::Solved,
                "clarabel t* = {t:e} < 0 (feasible) but {sol:?}"
            );
        } else {
            st.in_band += 1;
        }
    }

    // The optimum is unique: the row order must not matter (beyond rounding).
    if t_ref.is_some_and(|t| t.abs() > BAND * scale) {
        let reversed: Vec<HalfPlane> = inst.rows.iter().rev().copied().collect();
        let rev = qp::solve(inst.u_hat, &reversed);
        let err = (rev.u - u).norm();
        ensure!(
            rev.status == sol.status && err <= 1e-8 * scale * inst.cond,
            "row order matters: {sol:?} forwards, {rev:?} with the rows reversed"
        );
        ensure!(
            (rev.relaxation - sol.relaxation).abs() <= 1e-12 * scale * inst.cond,
            "row order changes the relaxation: {sol:?} forwards, {rev:?} reversed"
        );
    }

    // Analytic expectations.
    if let Some(t) = inst.expect_t {
        st.analytic += 1;
        let err = (t_mr - t).abs();
        st.max_analytic_err = st.max_analytic_err.max(err / scale);
        ensure!(
            err <= EXACT * scale,
            "min_relaxation = {t_mr:e}, constructed t* = {t:e}"
        );
        if t > 0.0 {
            ensure!(
                sol.status == QpStatus::Relaxed,
                "constructed t* = {t:e} > 0 but {sol:?}"
            );
        }
        let err = (sol.relaxation - t).abs();
        ensure!(
            err <= EXACT * scale,
            "relaxation = {:e}, constructed t* = {t:e}",
            sol.relaxation
        );
    }
    if let Some(p) = inst.expect_u {
        st.analytic += 1;
        let err = (u - p).norm();
        st.max_analytic_err = st.max_analytic_err.max(err / scale);
        // With nearly parallel rows through p, rounding b = a·p moves the true vertex by ~ulp/ε.
        ensure!(
            err <= 1e-8 * scale * inst.cond,
            "u = {u:?}, constructed optimum p = {p:?} (|u − p| = {err:e})"
        );
    }

    match sol.status {
        QpStatus::Solved => {
            ensure!(
                sol.relaxation == 0.0,
                "solved with relaxation {}",
                sol.relaxation
            );
            let viol = max_violation(&rows, u).max(0.0);
            st.max_violation = st.max_violation.max(viol / scale);
            ensure!(
                viol <= FEAS * scale,
                "Solved but max violation {viol:e} at u = {u:?}"
            );
            let kkt = stationarity(inst.u_hat, u, &rows, 0.0, ACTIVE * scale);
            st.max_kkt = st.max_kkt.max(kkt / scale);
            ensure!(
                kkt <= KKT * scale,
                "KKT stationarity residual {kkt:e} at u = {u:?}"
            );
            if t_ref.is_some_and(|t| t < -BAND * scale) {
                match oracle_qp(inst.u_hat, &raw) {
                    Ok((u_ref, tol)) => {
                        st.qp_compared += 1;
                        let err = (u - u_ref).norm();
                        let bound = U_ORACLE.max(3.0 * tol.sqrt()) * scale * inst.cond;
                        st.max_u_err = st.max_u_err.max(err / bound);
                        ensure!(
                            err <= bound,
                            "u = {u:?}, clarabel u = {u_ref:?} (|diff| = {err:e})"
                        );
                    }
                    Err(e) => {
                        st.qp_failed += 1;
                        st.note_failure(format!("QP {e:?}"));
                    }
                }
            }
        }
        QpStatus::Relaxed => {
            let t = sol.relaxation;
            let err = (t - t_mr.max(0.0)).abs();
            ensure!(
                err <= 1e-12 * scale,
                "relaxation {t:e} but min_relaxation {t_mr:e}"
            );
            let margin = RELAX_MARGIN * (1.0 + t);
            let worst = max_violation(&rows, u);
            // Mathematically max_k(n_k·u − c_k) ≥ t* for every u; the solver may only exceed t*
            // by its margin.
            ensure!(
                worst >= t - EXACT * scale,
                "max_k(n_k·u − c_k) = {worst:e} < t* = {t:e}"
            );
            let excess = worst - t;
            st.max_relaxed_excess = st.max_relaxed_excess.max(excess / margin);
            ensure!(
                excess <= 1.5 * margin + 1e-12 * scale,
                "relaxed u = {u:?} violates by t* + {excess:e}, margin is {margin:e}"
            );
            let slack = t + margin;
            let kkt = stationarity(inst.u_hat, u, &rows, slack, ACTIVE * scale);
            st.max_kkt = st.max_kkt.max(kkt / scale);
            ensure!(
                kkt <= KKT * scale,
                "relaxed KKT stationarity residual {kkt:e} at u = {u:?}"
            );
            let relaxed: Vec<(Vec2, f64)> = rows.iter().map(|&(n, c)| (n, c + slack)).collect();
            match oracle_qp(inst.u_hat, &relaxed) {
                Ok((u_ref, tol)) => {
                    st.relaxed_compared += 1;
                    let err = (u - u_ref).norm();
                    let bound = U_RELAXED.max(3.0 * tol.sqrt()) * scale;
                    st.max_relaxed_u_err = st.max_relaxed_u_err.max(err / bound);
                    ensure!(
                        err <= bound,
                        "relaxed u = {u:?}, clarabel projection onto relaxed set = {u_ref:?} \
                         (|diff| = {err:e})"
                    );
                }
                Err(e) => {
                    st.qp_failed += 1;
                    st.note_failure(format!("relaxed QP {e:?}"));
                }
            }
        }
    }
    Ok(())
}

/// Generate `count` instances of a family from `seed`, check them all and panic with the first
/// few failures; clarabel may fail or be inconclusive on at most a fraction `oracle_skips` of
/// them. Returns the statistics for further family-specific assertions.
fn run_family(
    family: &str,
    seed: u64,
    count: usize,
    oracle_skips: f64,
    mut generate: impl FnMut(&mut Rng) -> Instance,
) -> Stats {
    let mut rng = Rng::new(seed);
    let mut st = Stats::default();
    let mut failures = Vec::new();
    let mut n_failed = 0;
    for i in 0..count {
        let inst = generate(&mut rng);
        assert!(
            !inst.rows.is_empty() || inst.expect_u.is_none(),
            "generator produced no rows"
        );
        if let Err(msg) = check(&inst, &mut st) {
            n_failed += 1;
            if failures.len() < 3 {
                failures.push(format!("{msg}\n{}", describe(family, i, &inst)));
            }
        }
    }
    eprintln!("{family}: {st:?}");
    assert!(
        n_failed == 0,
        "{family}: {n_failed} of {count} instances failed; first ones:\n\n{}",
        failures.join("\n")
    );
    // The oracle must actually have been consulted.
    let skipped = st.lp_failed + st.qp_failed + st.lp_on_box;
    assert!(
        skipped as f64 <= oracle_skips * count as f64,
        "{family}: clarabel failed or was inconclusive on {skipped} of {count} instances: {st:?}"
    );
    assert_eq!(st.instances, count);
    st
}

// The tests, by topic (declared after the checks: `ensure!` is in scope from its definition on).
#[path = "qp_oracle/checked_input.rs"]
mod checked_input;
#[path = "qp_oracle/families.rs"]
mod families;
#[path = "qp_oracle/limited.rs"]
mod limited;
#[path = "qp_oracle/regressions.rs"]
mod regressions;
