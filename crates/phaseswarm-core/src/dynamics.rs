//! Eq. (1), `m ẍ + η ẋ = u`, discretized over one control period `Tc` with `u` held.
//!
//! **Zero-order hold (exact).** With `a = e^{−η Tc / m}` and the terminal velocity `u/η`:
//! ```text
//!   v(Tc) = u/η + (v₀ − u/η) a
//!   x(Tc) = x₀ + (u/η) Tc + (v₀ − u/η) (m/η) (1 − a)
//! ```
//! **Forward Euler** (option): `x' = x + Tc v`, `v' = v + Tc (u − η v)/m` (stable while
//! `η Tc / m < 2`; 0.4 with Table 1).

use crate::config::Integrator;
use crate::geometry::Vec2;
use crate::params::ModelParams;

/// Precomputed coefficients of one control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Discretization {
    integrator: Integrator,
    tc: f64,
    inv_eta: f64,
    inv_m: f64,
    decay: f64,
    m_over_eta: f64,
    damping_rate: f64,
}

impl Discretization {
    /// Coefficients for `params` and `integrator`.
    pub fn new(params: &ModelParams, integrator: Integrator) -> Self {
        let tc = params.control_period;
        let rate = params.damping_rate();
        Discretization {
            integrator,
            tc,
            inv_eta: 1.0 / params.damping,
            inv_m: 1.0 / params.mass,
            decay: (-rate * tc).exp(),
            m_over_eta: params.mass / params.damping,
            damping_rate: rate,
        }
    }

    /// Advance position `x` and velocity `v` by one period under input `u`.
    #[inline]
    pub fn step(&self, x: Vec2, v: Vec2, u: Vec2) -> (Vec2, Vec2) {
        match self.integrator {
            Integrator::Zoh => {
                let v_inf = u * self.inv_eta;
                let dv = v - v_inf;
                (
                    x + v_inf * self.tc + dv * (self.m_over_eta * (1.0 - self.decay)),
                    v_inf + dv * self.decay,
                )
            }
            Integrator::Euler => (
                x + v * self.tc,
                v + (u * self.inv_m - v * self.damping_rate) * self.tc,
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Closed-form solution of Eq. (1) for constant u at time t.
    fn exact(x0: Vec2, v0: Vec2, u: Vec2, p: &ModelParams, t: f64) -> (Vec2, Vec2) {
        let (m, eta) = (p.mass, p.damping);
        let e = (-eta * t / m).exp();
        let vinf = u / eta;
        (
            x0 + vinf * t + (v0 - vinf) * (m / eta) * (1.0 - e),
            vinf + (v0 - vinf) * e,
        )
    }

    #[test]
    fn zoh_matches_closed_form_over_many_steps() {
        for (m, eta) in [(1.0, 20.0), (2.5, 0.3), (0.2, 7.0)] {
            let p = ModelParams {
                mass: m,
                damping: eta,
                ..ModelParams::default()
            };
            let d = Discretization::new(&p, Integrator::Zoh);
            let (x0, v0, u) = (
                Vec2::new(1.0, -2.0),
                Vec2::new(0.3, 0.7),
                Vec2::new(-1.5, 4.0),
            );
            let (mut x, mut v) = (x0, v0);
            for k in 1..=500 {
                (x, v) = d.step(x, v, u);
                let (xe, ve) = exact(x0, v0, u, &p, k as f64 * p.control_period);
                assert!(
                    (x - xe).norm() < 1e-11 * (1.0 + xe.norm()),
                    "m={m} eta={eta} k={k}"
                );
                assert!((v - ve).norm() < 1e-11 * (1.0 + ve.norm()));
            }
        }
    }

    /// Independent of the closed form: fine RK4 integration of m ẍ + η ẋ = u agrees with one
    /// ZOH step.
    #[test]
    fn zoh_matches_rk4_integration_of_the_ode() {
        let p = ModelParams {
            mass: 2.5,
            damping: 3.0,
            control_period: 0.3,
            ..ModelParams::default()
        };
        let (x0, v0, u) = (
            Vec2::new(0.5, 1.0),
            Vec2::new(-0.4, 0.2),
            Vec2::new(2.0, -1.0),
        );
        let accel = |v: Vec2| (u - v * p.damping) / p.mass;
        let (mut x, mut v) = (x0, v0);
        let n = 10_000;
        let h = p.control_period / n as f64;
        for _ in 0..n {
            let (k1x, k1v) = (v, accel(v));
            let (k2x, k2v) = (v + k1v * (h / 2.0), accel(v + k1v * (h / 2.0)));
            let (k3x, k3v) = (v + k2v * (h / 2.0), accel(v + k2v * (h / 2.0)));
            let (k4x, k4v) = (v + k3v * h, accel(v + k3v * h));
            x += (k1x + k2x * 2.0 + k3x * 2.0 + k4x) * (h / 6.0);
            v += (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (h / 6.0);
        }
        let (xz, vz) = Discretization::new(&p, Integrator::Zoh).step(x0, v0, u);
        assert!(
            (xz - x).norm() < 1e-12 && (vz - v).norm() < 1e-12,
            "{xz:?} {x:?} {vz:?} {v:?}"
        );
    }

    #[test]
    fn euler_converges_to_closed_form_at_first_order() {
        let (x0, v0, u) = (
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(0.0, 2.0),
        );
        let mut errors = Vec::new();
        for tc in [0.004, 0.002, 0.001] {
            let p = ModelParams {
                control_period: tc,
                ..ModelParams::default()
            };
            let d = Discretization::new(&p, Integrator::Euler);
            let (mut x, mut v) = (x0, v0);
            let n = (0.2 / tc).round() as usize;
            for _ in 0..n {
                (x, v) = d.step(x, v, u);
            }
            let (xe, _) = exact(x0, v0, u, &p, 0.2);
            errors.push((x - xe).norm());
        }
        // Halving Tc halves the error (first order), within 10%.
        for w in errors.windows(2) {
            let ratio = w[0] / w[1];
            assert!(
                (ratio - 2.0).abs() < 0.2,
                "ratio {ratio}, errors {errors:?}"
            );
        }
        // And a single Euler step is exactly the formula.
        let p = ModelParams::default();
        let (x, v) = Discretization::new(&p, Integrator::Euler).step(x0, v0, u);
        assert_eq!(x, Vec2::new(0.02, 0.0));
        assert!((v - Vec2::new(1.0 - 0.4, 0.04)).norm() < 1e-15);
    }
}
