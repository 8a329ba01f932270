//! The optimizers: CMA-ES (the `cmaes` crate) and uniform random search, both on the unit box
//! `[0, 1]^d` that [`Space`] maps onto the searched settings.
//!
//! Both are deterministic functions of the optimizer seed and of the losses of the candidates
//! before: candidate `k` is computed by replaying the optimizer from its seed with the `k`
//! losses already known. That is how a tune resumes (the losses come back from the evaluations'
//! `runs.csv`) and how the `cmaes` crate, which evaluates a generation through a callback, is
//! driven one candidate at a time: a generation's points are drawn before any of them is
//! evaluated, so the points of a generation do not depend on its own losses.
//!
//! Bounds: CMA-ES samples in all of `R^d`; a point outside the box is evaluated at its nearest
//! point of the box (clamped) and its loss gets the penalty `‖z − clamp(z)‖²`, which pulls the
//! distribution back into the box. When CMA-ES stops on one of its own termination criteria
//! before the budget is spent, it restarts from the best point so far with a new seed.

use crate::file::{Scale, SearchParam};
use cmaes::{CMAESOptions, DVector};
use rand_chacha::ChaCha8Rng;
use rand_core::{Rng, SeedableRng};
use std::cell::RefCell;

/// The searched settings as a unit box.
#[derive(Debug, Clone)]
pub struct Space {
    /// The settings, in file order.
    pub params: Vec<SearchParam>,
}

impl Space {
    /// Dimensions.
    pub fn dim(&self) -> usize {
        self.params.len()
    }

    /// The settings' values at the point `z` of the box (clamped into it first).
    pub fn values(&self, z: &[f64]) -> Vec<f64> {
        self.params
            .iter()
            .zip(z)
            .map(|(p, &u)| {
                let u = u.clamp(0.0, 1.0);
                let x = match p.scale {
                    Scale::Linear => p.min + u * (p.max - p.min),
                    Scale::Log => (p.min.ln() + u * (p.max.ln() - p.min.ln())).exp(),
                };
                // Rounding must not leave the bounds the file gives.
                x.clamp(p.min, p.max)
            })
            .collect()
    }

    /// The point of the box of the values `x` (clamped into the bounds).
    pub fn point(&self, x: &[f64]) -> Vec<f64> {
        self.params
            .iter()
            .zip(x)
            .map(|(p, &v)| {
                let v = v.clamp(p.min, p.max);
                match p.scale {
                    Scale::Linear => (v - p.min) / (p.max - p.min),
                    Scale::Log => (v.ln() - p.min.ln()) / (p.max.ln() - p.min.ln()),
                }
            })
            .collect()
    }
}

/// The squared distance of `z` from the unit box.
pub fn penalty(z: &[f64]) -> f64 {
    z.iter().map(|&u| (u - u.clamp(0.0, 1.0)).powi(2)).sum()
}

/// CMA-ES settings.
#[derive(Debug, Clone, PartialEq)]
pub struct CmaSettings {
    /// Initial mean on the unit box.
    pub mean: Vec<f64>,
    /// Initial step size on the unit box.
    pub sigma: f64,
    /// Population.
    pub population: usize,
    /// Seed.
    pub seed: u64,
}

/// Seed of restart `r` (0: the first run).
fn restart_seed(seed: u64, r: u64) -> u64 {
    seed ^ r.wrapping_mul(0x9e37_79b9_7f4a_7c15)
}

/// Candidate `losses.len()` of CMA-ES (a point of `R^d`; evaluate it at [`Space::values`]),
/// given the losses of the candidates before it (without the bound penalty: it is added here).
pub fn cma_candidate(s: &CmaSettings, losses: &[f64]) -> Result<Vec<f64>, String> {
    let k = losses.len();
    let mut mean = s.mean.clone();
    let mut offset = 0usize; // candidates of the runs before the current restart
    let mut best: Option<(f64, Vec<f64>)> = None;
    for restart in 0u64.. {
        let seen: RefCell<Vec<Vec<f64>>> = RefCell::new(Vec::new());
        let f = |z: &DVector<f64>| {
            let mut seen = seen.borrow_mut();
            let i = offset + seen.len();
            let z: Vec<f64> = z.iter().copied().collect();
            let loss = if i < k { losses[i] + penalty(&z) } else { 0.0 };
            seen.push(z);
            loss
        };
        let mut cma = CMAESOptions::new(mean.clone(), s.sigma)
            .population_size(s.population)
            .seed(restart_seed(s.seed, restart))
            .build(f)
            .map_err(|e| format!("CMA-ES rejects its settings: {e:?}"))?;
        loop {
            let stop = cma.next();
            let points = seen.borrow();
            if offset + points.len() > k {
                return Ok(points[k - offset].clone());
            }
            if stop.is_some() {
                break;
            }
        }
        drop(cma);
        let points = seen.into_inner();
        for (j, z) in points.iter().enumerate() {
            let l = losses[offset + j] + penalty(z);
            if best.as_ref().is_none_or(|(b, _)| l < *b) {
                best = Some((l, z.iter().map(|u| u.clamp(0.0, 1.0)).collect()));
            }
        }
        offset += points.len();
        if let Some((_, z)) = &best {
            mean = z.clone();
        }
    }
    unreachable!("the restarts loop returns")
}

/// Candidate `k` of random search: uniform on the box, from its own stream of the seed.
pub fn random_candidate(dim: usize, seed: u64, k: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x7261_6e64_6f6d_0001);
    rng.set_stream(k);
    (0..dim)
        .map(|_| (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn space() -> Space {
        Space {
            params: vec![
                SearchParam {
                    name: "c".into(),
                    min: 0.0,
                    max: 3.0,
                    scale: Scale::Linear,
                    line: None,
                },
                SearchParam {
                    name: "kappa".into(),
                    min: 1.0,
                    max: 100.0,
                    scale: Scale::Log,
                    line: None,
                },
            ],
        }
    }

    #[test]
    fn the_box_maps_onto_the_bounds() {
        let s = space();
        assert_eq!(s.values(&[0.5, 0.5]), vec![1.5, 10.000000000000002]);
        assert_eq!(s.values(&[-1.0, 2.0]), vec![0.0, 100.0]);
        let z = s.point(&[1.5, 10.0]);
        assert!((z[0] - 0.5).abs() < 1e-12 && (z[1] - 0.5).abs() < 1e-12);
        assert_eq!(penalty(&[-0.5, 1.5, 0.3]), 0.5);
    }

    /// Driving CMA-ES one candidate at a time gives the points its own loop gives, and it
    /// minimizes a quadratic.
    #[test]
    fn replayed_cma_es_is_the_crate_s_cma_es() {
        let target = [0.3, 0.7];
        let loss = |z: &[f64]| (z[0] - target[0]).powi(2) + (z[1] - target[1]).powi(2);
        let s = CmaSettings {
            mean: vec![0.5, 0.5],
            sigma: 0.3,
            population: 6,
            seed: 7,
        };
        let mut losses = Vec::new();
        let mut points = Vec::new();
        for _ in 0..120 {
            let z = cma_candidate(&s, &losses).unwrap();
            let clamped: Vec<f64> = z.iter().map(|u| u.clamp(0.0, 1.0)).collect();
            losses.push(loss(&clamped));
            points.push(z);
        }
        // The crate's own loop with the same objective.
        let direct = RefCell::new(Vec::new());
        let mut cma = CMAESOptions::new(vec![0.5, 0.5], 0.3)
            .population_size(6)
            .seed(7)
            .build(|z: &DVector<f64>| {
                let z: Vec<f64> = z.iter().copied().collect();
                let c: Vec<f64> = z.iter().map(|u| u.clamp(0.0, 1.0)).collect();
                direct.borrow_mut().push(z.clone());
                loss(&c) + penalty(&z)
            })
            .unwrap();
        for _ in 0..20 {
            assert!(cma.next().is_none());
        }
        drop(cma);
        assert_eq!(direct.into_inner(), points);
        let best = losses.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(best < 1e-4, "{best}");
    }

    #[test]
    fn random_search_is_uniform_and_reproducible() {
        let a: Vec<Vec<f64>> = (0..2000).map(|k| random_candidate(2, 3, k)).collect();
        assert_eq!(a[5], random_candidate(2, 3, 5));
        assert_ne!(a[5], random_candidate(2, 4, 5));
        let mean = a.iter().map(|z| z[0]).sum::<f64>() / 2000.0;
        assert!((mean - 0.5).abs() < 0.03, "{mean}");
        assert!(a.iter().flatten().all(|u| (0.0..1.0).contains(u)));
    }
}
