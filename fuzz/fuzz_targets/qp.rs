//! The exact 2-D QP of Eq. (15): random rows — independent, nearly parallel, antiparallel,
//! duplicated, with huge, tiny and non-finite coefficients — and a nominal input, solved without a
//! limit, in a box and in the disc polygon. Invariants:
//!
//! * `try_solve` / `solve_limited` reject exactly the inputs with a non-finite value or an
//!   offset beyond `MAX_MAGNITUDE` (decided here independently, with `hypot`), and accept the
//!   rest;
//! * an accepted program gives a finite `u` and a finite relaxation ≥ 0, `try_solve` equals
//!   `solve` bit for bit and `solve_limited` without a limit equals `try_solve`;
//! * `Solved`: every row holds within the solver's tolerance; `Relaxed`: every row holds within
//!   the reported relaxation (plus the margin), and the limit holds exactly.
#![no_main]

use libfuzzer_sys::fuzz_target;
use phaseswarm_core::Vec2;
use phaseswarm_core::qp::{
    self, HalfPlane, InputLimit, LimitSet, MAX_MAGNITUDE, QpStatus, RELAX_MARGIN,
};

/// Reads the fuzzer's bytes as values of a few shapes.
struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn byte(&mut self) -> u8 {
        let Some((&b, rest)) = self.0.split_first() else {
            return 0;
        };
        self.0 = rest;
        b
    }
    fn u64(&mut self) -> u64 {
        let mut v = [0u8; 8];
        for b in &mut v {
            *b = self.byte();
        }
        u64::from_le_bytes(v)
    }
    /// A number: raw bits (NaN, ±inf, subnormals), a small multiple of 1/16 (exact duplicates
    /// and parallels), or a mantissa times `10^e` with `e` in −310..=310.
    fn value(&mut self) -> f64 {
        match self.byte() % 4 {
            0 => f64::from_bits(self.u64()),
            1 => f64::from(self.byte() as i8) / 16.0,
            _ => {
                let mantissa =
                    f64::from(self.byte() as i8) / 16.0 + f64::from(self.byte()) / 4096.0;
                let e = i32::from(self.byte() as i8) * 310 / 127;
                mantissa * 10f64.powi(e)
            }
        }
    }
    /// `10^−k` for k in 3..=16 (a tiny angle).
    fn tiny(&mut self) -> f64 {
        10f64.powi(-(3 + i32::from(self.byte() % 14)))
    }
    fn scale(&mut self) -> f64 {
        10f64.powi(i32::from(self.byte() as i8) * 300 / 127)
    }
}

fn rotated(v: Vec2, angle: f64) -> Vec2 {
    let (s, c) = angle.sin_cos();
    Vec2::new(c * v.x - s * v.y, s * v.x + c * v.y)
}

fn rows_from(bytes: &mut Bytes<'_>, n: usize) -> Vec<HalfPlane> {
    let mut rows: Vec<HalfPlane> = Vec::with_capacity(n);
    for _ in 0..n {
        let prev = rows.last().copied();
        let tag = bytes.byte() % 6;
        let row = match (tag, prev) {
            // Nearly parallel to the previous row, rescaled, with its own offset.
            (1, Some(p)) => {
                let sign = if bytes.byte() & 1 == 0 { 1.0 } else { -1.0 };
                let a = rotated(p.a, sign * bytes.tiny()) * bytes.scale();
                HalfPlane::new(a, bytes.value())
            }
            // Antiparallel (or nearly) to the previous row.
            (2, Some(p)) => {
                let eps = if bytes.byte() & 1 == 0 {
                    0.0
                } else {
                    bytes.tiny()
                };
                HalfPlane::new(rotated(-p.a, eps), bytes.value())
            }
            // The previous row scaled: the same half-plane.
            (3, Some(p)) => {
                let m = bytes.scale();
                HalfPlane::new(p.a * m, p.b * m)
            }
            // Through the previous row's closest point to the origin (a point shared by rows).
            (4, Some(p)) => {
                let a = Vec2::new(bytes.value(), bytes.value());
                let at = p.a * (p.b / p.a.dot(p.a));
                HalfPlane::new(a, a.dot(at))
            }
            _ => HalfPlane::new(Vec2::new(bytes.value(), bytes.value()), bytes.value()),
        };
        rows.push(row);
    }
    rows
}

/// Whether the checked solvers must accept the program (`None`: too close to the range limit
/// to tell independently).
fn must_accept(u_hat: Vec2, rows: &[HalfPlane]) -> Option<bool> {
    if !u_hat.is_finite() || rows.iter().any(|r| !(r.a.is_finite() && r.b.is_finite())) {
        return Some(false);
    }
    let near = |x: f64, at: f64| (x / at - 1.0).abs() <= 1e-9;
    let m = u_hat.x.abs().max(u_hat.y.abs());
    let mut accept = m <= MAX_MAGNITUDE;
    let mut sure = !near(m, MAX_MAGNITUDE);
    for r in rows {
        let norm = r.a.x.hypot(r.a.y);
        if near(norm, 1e-300) {
            sure = false; // at the zero-row threshold
        }
        if norm <= 1e-300 {
            continue; // a zero row
        }
        let c = (r.b / norm).abs();
        if near(c, MAX_MAGNITUDE) {
            sure = false;
        }
        if c > MAX_MAGNITUDE {
            accept = false;
        }
    }
    sure.then_some(accept)
}

/// Normalized `(n, c)` of the rows that are not zero rows.
fn normalized(rows: &[HalfPlane]) -> Vec<(Vec2, f64)> {
    rows.iter()
        .filter_map(|r| {
            let m = r.a.x.abs().max(r.a.y.abs());
            if !(m > 0.0) {
                return None;
            }
            let a = r.a / m;
            let n = a.norm();
            (m * n > 1e-300).then(|| (a / n, r.b / m / n))
        })
        .collect()
}

fn check(u_hat: Vec2, rows: &[HalfPlane], limits: &LimitSet) {
    let result = qp::solve_limited(u_hat, rows, limits);
    let expected = must_accept(u_hat, rows);
    if let Some(accept) = expected {
        assert_eq!(
            result.is_ok(),
            accept,
            "acceptance: {result:?} for û = {u_hat:?}, rows {rows:?}"
        );
    }
    let Ok(sol) = result else {
        return;
    };
    assert!(
        sol.u.is_finite() && sol.relaxation.is_finite() && sol.relaxation >= 0.0,
        "non-finite output {sol:?} for û = {u_hat:?}, rows {rows:?}, {limits:?}"
    );
    assert!(
        limits.contains(sol.u),
        "limit violated: {sol:?}, {limits:?}"
    );
    if limits.rows().is_empty() {
        let plain = qp::solve(u_hat, rows);
        assert_eq!(sol, plain, "checked and unchecked solvers differ");
    }
    let norm_rows = normalized(rows);
    let c_max = norm_rows.iter().map(|r| r.1.abs()).fold(0.0, f64::max);
    let scale = 1.0 + u_hat.norm() + c_max + sol.u.norm();
    let worst = norm_rows
        .iter()
        .map(|(n, c)| n.dot(sol.u) - c)
        .fold(f64::NEG_INFINITY, f64::max);
    let allowed = match sol.status {
        QpStatus::Solved => {
            assert_eq!(sol.relaxation, 0.0);
            1e-8 * scale
        }
        QpStatus::Relaxed => {
            sol.relaxation + 2.0 * RELAX_MARGIN * (1.0 + sol.relaxation) + 1e-8 * scale
        }
    };
    assert!(
        !(worst > allowed),
        "row violated by {worst:e} > {allowed:e}: {sol:?}\n  û = {u_hat:?}\n  rows = {rows:?}\n  {:?}",
        limits.limit()
    );
}

fuzz_target!(|data: &[u8]| {
    let mut bytes = Bytes(data);
    let n = usize::from(bytes.byte() % 25);
    let limit_kind = bytes.byte();
    let u_max = match bytes.byte() % 4 {
        0 => bytes.value().abs(),
        1 => f64::from(bytes.byte()) + 1.0,
        2 => f64::from(bytes.byte()) / 64.0 + 1e-3,
        _ => f64::INFINITY,
    };
    let sides = 3 + usize::from(bytes.byte() % 126);
    let u_hat = Vec2::new(bytes.value(), bytes.value());
    let rows = rows_from(&mut bytes, n);
    check(
        u_hat,
        &rows,
        &LimitSet::new(InputLimit::None).expect("no limit"),
    );
    let limit = if limit_kind & 1 == 0 {
        InputLimit::Box { u_max }
    } else {
        InputLimit::Disc { u_max, sides }
    };
    match LimitSet::new(limit) {
        Ok(limits) => check(u_hat, &rows, &limits),
        Err(_) => assert!(
            !(1.0 / MAX_MAGNITUDE..=MAX_MAGNITUDE).contains(&u_max) && u_max != f64::INFINITY,
            "valid limit {limit:?} rejected"
        ),
    }
});
