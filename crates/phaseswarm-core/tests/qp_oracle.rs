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
//! the regression tests at the end of the file, named after them.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use phaseswarm_core::Vec2;
use phaseswarm_core::qp::{
    self, HalfPlane, InputLimit, LimitSet, MAX_MAGNITUDE, QpError, QpSolution, QpStatus,
    RELAX_MARGIN,
};
use proptest::prelude::*;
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

// ---------------------------------------------------------------------------------------------
// Families.
// ---------------------------------------------------------------------------------------------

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

fn gen_random(rng: &mut Rng, k_max: usize, mag: (f64, f64)) -> Instance {
    let k = rng.int(1, k_max);
    let q = rng.point(2.0);
    let rows = random_rows(rng, k, q, (-0.5, 2.0), mag);
    Instance::new(rng.point(4.0), rows)
}

/// Rows through `p` such that `p` is the optimum for `û = p + s g`, plus rows loose at `p`.
fn gen_through(rng: &mut Rng, mag: (f64, f64)) -> Instance {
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

fn gen_parallel(rng: &mut Rng) -> Instance {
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
fn gen_concurrent_bundle(rng: &mut Rng) -> Instance {
    let p = rng.point(2.0);
    let base = rng.angle();
    let k = rng.int(3, 6);
    let (normals, eps_min) = bundle(rng, base, k);
    let mut inst = concurrent_bundle(rng, p, unit(base), &normals);
    inst.cond = 1.0 + 1e-4 / eps_min;
    inst
}

fn gen_nearly_parallel(rng: &mut Rng) -> Instance {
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

fn gen_infeasible_pair(rng: &mut Rng) -> Instance {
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

fn gen_infeasible_triangle(rng: &mut Rng) -> Instance {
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
fn gen_single_point(rng: &mut Rng) -> Instance {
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

// ---------------------------------------------------------------------------------------------
// Regressions: defects of qp.rs found by this file, fixed in the 1-D step (`line_step`).
// ---------------------------------------------------------------------------------------------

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

// ---------------------------------------------------------------------------------------------
// Checked input: non-finite and out-of-range data are rejected, huge and tiny coefficients are
// the same half-planes as moderate ones.
// ---------------------------------------------------------------------------------------------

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

// ---------------------------------------------------------------------------------------------
// Input limits: the box exactly, the disc by its inscribed polygon; clarabel with the limit's
// rows as hard constraints is the oracle.
// ---------------------------------------------------------------------------------------------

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
