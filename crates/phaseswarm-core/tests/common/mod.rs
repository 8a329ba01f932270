//! Test support shared by the core integration tests (`mod common;` in each): the seeded test
//! generator and the fixture controllers and robot states. Not every test uses every helper.
#![allow(dead_code)]

use phaseswarm_core::path::{Path, PathFollower};
use phaseswarm_core::scenario::narrow_passage;
use phaseswarm_core::{
    Controller, Decision, Method, ModelParams, Numerics, ObstacleCbf, OwnState, Role, RunMetrics,
    Scenario, Simulation, Vec2,
};
use std::f64::consts::PI;

/// Deterministic generator for the tests (SplitMix64), fixed seeds: the same stream on every
/// platform, so a failing case is reproduced by its seed.
pub struct Rng(pub u64);

impl Rng {
    /// A generator started at `seed`.
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in `[0, 1)` from 53 bits.
    pub fn unit_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit_f64()
    }
    /// Uniform integer in `lo..=hi`.
    pub fn int(&mut self, lo: usize, hi: usize) -> usize {
        lo + (self.next_u64() % (hi - lo + 1) as u64) as usize
    }
    /// Uniform integer in `0..n`.
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
    /// True with probability `p`.
    pub fn chance(&mut self, p: f64) -> bool {
        self.unit_f64() < p
    }
    /// ±1 with equal probability.
    pub fn sign(&mut self) -> f64 {
        if self.chance(0.5) { 1.0 } else { -1.0 }
    }
    /// `10^U(lo, hi)`.
    pub fn log_uniform(&mut self, lo_exp: f64, hi_exp: f64) -> f64 {
        10f64.powf(self.uniform(lo_exp, hi_exp))
    }
    /// Uniform angle in `[0, 2π)`.
    pub fn angle(&mut self) -> f64 {
        self.uniform(0.0, 2.0 * PI)
    }
    /// Uniform direction.
    pub fn unit_vec(&mut self) -> Vec2 {
        let a = self.angle();
        Vec2::new(a.cos(), a.sin())
    }
    /// Uniform point in the square `[−h, h]²`.
    pub fn point(&mut self, half_width: f64) -> Vec2 {
        Vec2::new(
            self.uniform(-half_width, half_width),
            self.uniform(-half_width, half_width),
        )
    }
    /// Fisher–Yates shuffle.
    pub fn shuffle<T>(&mut self, v: &mut [T]) {
        for i in (1..v.len()).rev() {
            let j = self.int(0, i);
            v.swap(i, j);
        }
    }
    /// A uniform permutation of `0..n`.
    pub fn permutation(&mut self, n: usize) -> Vec<usize> {
        let mut p: Vec<usize> = (0..n).collect();
        self.shuffle(&mut p);
        p
    }
}

/// A controller for followers (its leader path, a unit segment from the origin, is unused).
pub fn follower_controller(
    p: ModelParams,
    method: Method,
    obstacle_cbf: ObstacleCbf,
) -> Controller {
    Controller {
        params: p,
        method,
        obstacle_cbf,
        leader_path: PathFollower {
            path: Path::new(&[Vec2::ZERO, Vec2::new(1.0, 0.0)]),
            cruise_speed: 0.1,
            lookahead: p.lookahead,
            slowdown_radius: p.slowdown_radius,
        },
        margin: None,
        actuation: None,
        limits: None,
        numerics: Numerics::Exact,
        seed: 0,
    }
}

/// A follower at `x` with velocity `v`, phase 0 and a fresh memory.
pub fn follower(x: Vec2, v: Vec2) -> OwnState {
    OwnState::new(x, v, 0.0, Role::Follower)
}

/// Whether two decisions agree within `tol` relative: each number of [`decision_bits`] (input,
/// nominal input, phase rate, relaxation, progress) within `tol · (1 + max(|a|, |b|))` of the
/// other (a vector's components scaled by the larger norm), NaN only with NaN; the QP outcome,
/// memory (its averages for the deadlock test within `tol`, as the input) and limit flags equal.
/// `Err` names the first number that does not.
pub fn decisions_close(a: &Decision, b: &Decision, tol: f64) -> Result<(), String> {
    let close = |x: f64, y: f64, scale: f64| {
        (x.is_nan() && y.is_nan()) || x == y || (x - y).abs() <= tol * (1.0 + scale)
    };
    let vec_close = |x: Vec2, y: Vec2| {
        let scale = x.norm().max(y.norm());
        close(x.x, y.x, scale) && close(x.y, y.y, scale)
    };
    let checks = [
        ("input", vec_close(a.input, b.input)),
        ("nominal", vec_close(a.nominal, b.nominal)),
        (
            "phase rate",
            close(
                a.phase_rate,
                b.phase_rate,
                a.phase_rate.abs().max(b.phase_rate.abs()),
            ),
        ),
        (
            "relaxation",
            close(
                a.relaxation,
                b.relaxation,
                a.relaxation.abs().max(b.relaxation.abs()),
            ),
        ),
        (
            "progress",
            close(
                a.progress,
                b.progress,
                a.progress.abs().max(b.progress.abs()),
            ),
        ),
        ("qp", a.qp == b.qp),
        (
            "memory",
            // The averages of the deadlock test under noise follow the input: compared as it is.
            without_averages(a.memory) == without_averages(b.memory)
                && vec_close(a.memory.mean_nominal, b.memory.mean_nominal)
                && vec_close(a.memory.mean_input, b.memory.mean_input)
                && vec_close(a.memory.mean_velocity, b.memory.mean_velocity),
        ),
        (
            "limit flags",
            (a.at_limit, a.limit_relaxed) == (b.at_limit, b.limit_relaxed),
        ),
    ];
    match checks.iter().find(|(_, ok)| !ok) {
        None => Ok(()),
        Some((what, _)) => Err(format!("{what}: {a:?} vs {b:?}")),
    }
}

/// `m` with the averages of the deadlock test zeroed (what [`decisions_close`] compares exactly).
fn without_averages(m: phaseswarm_core::robust::Memory) -> phaseswarm_core::robust::Memory {
    phaseswarm_core::robust::Memory {
        mean_nominal: Vec2::ZERO,
        mean_input: Vec2::ZERO,
        mean_velocity: Vec2::ZERO,
        ..m
    }
}

/// A decision's numbers as bits (so that `-0.0 != 0.0` and NaNs compare by payload): input,
/// nominal input, phase rate, relaxation, progress.
pub fn decision_bits(d: &Decision) -> [u64; 7] {
    [
        d.input.x.to_bits(),
        d.input.y.to_bits(),
        d.nominal.x.to_bits(),
        d.nominal.y.to_bits(),
        d.phase_rate.to_bits(),
        d.relaxation.to_bits(),
        d.progress.to_bits(),
    ]
}

/// Crowd `idx` of the dense-crowd tests (tests/faults.rs, tests/faults_actuation.rs): 4 to 12 robots (no obstacles) placed at least 0.85 m
/// apart in a 4 m square, the first the leader, for 10 s, under `method`, with Eq. (4) and the
/// phase force off.
pub fn crowd(rng: &mut Rng, idx: usize, method: Method) -> Scenario {
    let n = 4 + idx % 9;
    let mut x: Vec<Vec2> = Vec::new();
    while x.len() < n {
        let c = Vec2::new(rng.uniform(3.0, 7.0), rng.uniform(3.0, 7.0));
        if x.iter().all(|y| y.distance(c) >= 0.85) {
            x.push(c);
        }
    }
    let mut s = narrow_passage();
    s.obstacles.clear();
    s.robots = x;
    s.leader = 0;
    s.waypoints = vec![Vec2::new(5.0, 5.0), Vec2::new(6.0, 5.0)];
    s.target = Vec2::new(5.0, 5.0);
    s.duration = 10.0;
    s.method = method;
    s.params.k_f = 0.0;
    s.params.k_p = 0.0;
    s
}

/// Run `s` to its end through the real step, every robot's nominal input pushing it at the
/// centroid with 40 N (as tests/cbf_safety.rs does).
pub fn pressed(s: &Scenario) -> RunMetrics {
    let n = s.robots.len();
    let mut sim = Simulation::new(s).unwrap();
    let mut nominal = vec![Vec2::ZERO; n];
    loop {
        let xs = sim.positions();
        let c = xs.iter().fold(Vec2::ZERO, |a, b| a + *b) / n as f64;
        for (u, x) in nominal.iter_mut().zip(xs) {
            *u = (c - *x).try_unit(1e-9).unwrap_or(Vec2::ZERO) * 40.0;
        }
        if sim.step_with_nominal(&nominal, &mut ()).unwrap()
            == phaseswarm_core::StepOutcome::Finished
        {
            break;
        }
    }
    sim.metrics().clone()
}
