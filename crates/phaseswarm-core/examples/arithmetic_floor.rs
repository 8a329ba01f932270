//! The arithmetic floor of a narrow-passage run: only the per-neighbour equations, scalar
//! `f64`, on data already in flat arrays — no sensing, no records, no obstacles, no oscillator
//! step, no nominal input, no active QP, no integration, no bookkeeping.
//!
//! Per robot-step it does what every robot must do with each of its ≈ 6.2 neighbours (the
//! narrow passage's mean, `phaseswarm bench` and `run` report it): `‖x_ij‖`, Eq. (4)'s spacing
//! term with one libm `exp`, Eq. (8)'s phase sum, Eq. (9)'s gradient sum, Eq. (13)'s row, the
//! row normalized, and the test of the nominal input against every row. 200,000 robot-steps, as
//! many as the built-in narrow passage (20 robots × 10,000 steps).
//!
//! `scripts/bench-instructions.sh` (part `floor`) counts its instructions with callgrind: the
//! figure below which the simulation cannot go without changing results (a faster `exp`, each
//! pair's symmetric terms computed once, SIMD), against which the real run is compared.
use std::hint::black_box;

/// Robot-steps of the built-in narrow passage.
const ROBOT_STEPS: usize = 200_000;

fn main() {
    // 31 neighbours per 5 robot-steps: 6.2 on average.
    let per_five = [7usize, 6, 6, 6, 6];
    let n = 64;
    let wave = |j: usize, a: f64, b: f64| b + (j as f64 * a).sin();
    let rx: Vec<f64> = (0..n).map(|j| wave(j, 0.37, 0.3)).collect();
    let ry: Vec<f64> = (0..n).map(|j| wave(j, 0.91, 0.2)).collect();
    let vx: Vec<f64> = (0..n).map(|j| 0.01 * wave(j, 1.3, 0.0)).collect();
    let vy: Vec<f64> = (0..n).map(|j| 0.01 * wave(j, 0.7, 0.0)).collect();
    let phase: Vec<f64> = (0..n).map(|j| wave(j, 0.11, 0.0)).collect();
    // Parameters of the right order, hidden from the optimizer so that nothing folds to a constant.
    let (inv_rc, tc, r_s, gamma, eta_over_m, two_tc_over_m) =
        black_box((1.0 / 0.8, 0.02, 0.5, 1.0, 0.5, 0.04));
    let (mut ra, mut rb, mut rc) = ([0.0f64; 16], [0.0f64; 16], [0.0f64; 16]);
    let mut acc = 0.0;
    for s in 0..ROBOT_STEPS {
        let count = per_five[s % 5];
        let off = s % (n - 8);
        let own_phase = black_box(0.1);
        let (mut fx, mut fy, mut psum, mut gx, mut gy) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for j in 0..count {
            let (x, y) = (rx[off + j], ry[off + j]);
            let (qx, qy) = (vx[off + j], vy[off + j]);
            let rho = (x * x + y * y).sqrt();
            // Eq. (4): (1/r³ − 1/r²) e^{−r} d for d = x_ij / r_c.
            let (dx, dy) = (x * inv_rc, y * inv_rc);
            let r = (dx * dx + dy * dy).sqrt();
            let inv = 1.0 / r;
            let scale = (inv * inv * inv - inv * inv) * (-r).exp();
            fx -= dx * scale;
            fy -= dy * scale;
            // Eq. (8) and Eq. (9)'s sums.
            let dphi = phase[off + j] - own_phase;
            psum += dphi;
            gx += x * (dphi / rho);
            gy += y * (dphi / rho);
            // Eq. (13)'s row a · u ≤ b, normalized.
            let (nx, ny) = (x / rho, y / rho);
            let nq2 = nx * qx + ny * qy;
            let h = rho + tc * nq2 - r_s;
            let lf = nq2 + tc * ((qx * qx + qy * qy) - nq2 * nq2) / rho - tc * eta_over_m * nq2;
            let (ax, ay, b) = (nx * two_tc_over_m, ny * two_tc_over_m, lf + gamma * h);
            let norm = (ax * ax + ay * ay).sqrt();
            ra[j] = ax / norm;
            rb[j] = ay / norm;
            rc[j] = b / norm;
        }
        // The nominal input against every row (the QP's inactive case).
        let (ux, uy) = (fx + gx, fy + gy + psum);
        let inside = (0..count).all(|j| ra[j] * ux + rb[j] * uy <= rc[j]);
        acc += ux + uy + f64::from(u8::from(inside));
    }
    println!("{ROBOT_STEPS} robot-steps, checksum {acc:.6}");
}
