//! The controller's general route as it was before the one controller path: every equation its
//! own pass over the neighbours, the nominal input of each method written out (Eq. 2, Eq. 14,
//! the robust methods'), the rows built with their margins in one go per round of the robust
//! margin, the QP and the filter of a given nominal input. Kept as an oracle for
//! `controller_oracle.rs`; only its access to the controller changed (a wrapper of the public
//! fields instead of `impl Controller`).

use phaseswarm_core::cbf::{self, RobustMargin};
use phaseswarm_core::controller::{Controller, Decision, OwnState};
use phaseswarm_core::faults::ActuationBounds;
use phaseswarm_core::observation::{NeighborObs, Observation};
use phaseswarm_core::qp::{self, HalfPlane, InputLimit, LimitSet, QpSolution, QpStatus};
use phaseswarm_core::robust;
use phaseswarm_core::{Method, ModelParams, QpTag, Role, Vec2, forces, oscillator};

thread_local! {
    static INPUT_BOUND: std::cell::RefCell<Option<(f64, LimitSet)>> =
        const { std::cell::RefCell::new(None) };
}

const MARGIN_ROUNDS: usize = 8;

/// The methods' flags as they were written before the table of methods.
fn uses_cbf(m: Method) -> bool {
    !matches!(m, Method::Forces)
}
fn uses_symmetry_breaking(m: Method) -> bool {
    matches!(m, Method::CbfRhr | Method::CbfRobust)
}
fn uses_leader_priority(m: Method) -> bool {
    matches!(m, Method::CbfYield | Method::CbfRobust)
}
fn is_paper_method(m: Method) -> bool {
    matches!(
        m,
        Method::Forces | Method::Cbf | Method::CbfCos | Method::CbfPerturb
    )
}

#[derive(Debug, Clone, Copy)]
struct Constrained {
    sol: QpSolution,
    at_limit: bool,
    limit_relaxed: bool,
}

/// The old route of one controller.
pub struct Reference<'a>(pub &'a Controller);

impl Reference<'_> {
    fn lost_guidance(&self, own: &OwnState, obs: &Observation) -> Vec2 {
        robust::lost_guidance(
            own.phase,
            own.position,
            obs,
            &self.0.leader_path,
            &self.0.params,
        )
    }

    fn trace(&self, own: &OwnState) -> (Vec2, f64) {
        match own.role {
            Role::Leader => {
                let t = self
                    .0
                    .leader_path
                    .trace(own.position, own.progress, self.0.params.damping);
                (t.force, t.progress)
            }
            Role::Follower => (Vec2::ZERO, own.progress),
        }
    }

    /// The decision by the definitions; `perturbation` is added to a follower's û under the
    /// paper's CBF methods.
    pub fn decide(
        &self,
        own: &OwnState,
        obs: &Observation,
        perturbation: Vec2,
        rows: &mut Vec<HalfPlane>,
    ) -> Decision {
        let p = &self.0.params;
        let omega = oscillator::natural_frequency(own.role, p);
        let (trace, progress) = self.trace(own);
        rows.clear();
        let phase_rate = oscillator::phase_rate(own.phase, omega, p.kappa, &obs.neighbors);
        if !uses_cbf(self.0.method) {
            let f_o = forces::obstacle_force(&obs.obstacles, p);
            let nominal = match own.role {
                Role::Leader => trace + f_o,
                Role::Follower => {
                    f_o + forces::spacing_force_with(&obs.neighbors, p, self.0.numerics)
                        + forces::phase_gradient_force(own.phase, &obs.neighbors, p)
                }
            };
            let (input, at_limit) = self.limit_direct(nominal);
            return Decision {
                input,
                nominal,
                phase_rate,
                qp: QpTag::None,
                relaxation: 0.0,
                progress,
                memory: own.memory,
                at_limit,
                limit_relaxed: false,
            };
        }
        if !is_paper_method(self.0.method) {
            return self.decide_robust(own, obs, phase_rate, trace, progress, rows);
        }
        let nominal = match own.role {
            Role::Leader => trace,
            Role::Follower => {
                forces::phase_gradient_force(own.phase, &obs.neighbors, p)
                    + forces::spacing_force_with(&obs.neighbors, p, self.0.numerics)
                    + perturbation
            }
        };
        let c = self.constrained(own, obs, nominal, rows);
        Decision {
            input: c.sol.u,
            nominal,
            phase_rate,
            qp: c.sol.status.into(),
            relaxation: c.sol.relaxation,
            progress,
            memory: own.memory,
            at_limit: c.at_limit,
            limit_relaxed: c.limit_relaxed,
        }
    }

    fn decide_robust(
        &self,
        own: &OwnState,
        obs: &Observation,
        phase_rate: f64,
        trace: Vec2,
        progress: f64,
        rows: &mut Vec<HalfPlane>,
    ) -> Decision {
        let p = &self.0.params;
        let priority = uses_leader_priority(self.0.method);
        let spacing = || forces::spacing_force_with(&obs.neighbors, p, self.0.numerics);
        let ahead = robust::ahead_guidance(own.phase, own.position, obs, &self.0.leader_path, p);
        let nominal = match (own.role, ahead) {
            (Role::Leader, _) => trace * robust::leader_pace(obs, p),
            (Role::Follower, Some(g)) if priority => spacing() + robust::yield_force(obs, p) + g,
            (Role::Follower, Some(g)) => spacing() + g,
            (Role::Follower, None) if priority => {
                robust::queued_phase_gradient(own.phase, obs, p)
                    + spacing()
                    + robust::yield_force(obs, p)
                    + self.lost_guidance(own, obs)
            }
            (Role::Follower, None) => {
                forces::phase_gradient_force(own.phase, &obs.neighbors, p)
                    + spacing()
                    + self.lost_guidance(own, obs)
            }
        };
        let breaking = uses_symmetry_breaking(self.0.method);
        let (nominal, memory) = if breaking {
            match robust::detour(
                nominal,
                own.role,
                own.position,
                own.phase,
                &own.memory,
                obs,
                &self.0.leader_path,
                p,
            ) {
                (Some(around), memory) => (around, memory),
                (None, memory) => robust::symmetry_break(nominal, &memory, p),
            }
        } else {
            (nominal, own.memory)
        };
        let c = self.constrained(own, obs, nominal, rows);
        let sol = c.sol;
        let memory = if breaking {
            let failed_in_view = obs.failed.iter().any(|&f| f);
            robust::deadlock_memory(
                &memory,
                [nominal, sol.u, own.velocity],
                self.0.margin.is_some(),
                failed_in_view,
                failed_in_view
                    && robust::pressed_by_path(
                        own.position,
                        own.phase,
                        obs,
                        &self.0.leader_path,
                        p,
                    ),
                p,
            )
        } else {
            memory
        };
        Decision {
            input: sol.u,
            nominal,
            phase_rate,
            qp: sol.status.into(),
            relaxation: sol.relaxation,
            progress,
            memory,
            at_limit: c.at_limit,
            limit_relaxed: c.limit_relaxed,
        }
    }

    /// The decision for the caller's nominal input `u_hat`.
    pub fn filter(
        &self,
        own: &OwnState,
        obs: &Observation,
        u_hat: Vec2,
        rows: &mut Vec<HalfPlane>,
    ) -> Decision {
        let p = &self.0.params;
        let omega = oscillator::natural_frequency(own.role, p);
        let phase_rate = oscillator::phase_rate(own.phase, omega, p.kappa, &obs.neighbors);
        let progress = if own.role == Role::Leader {
            self.0
                .leader_path
                .trace(own.position, own.progress, p.damping)
                .progress
        } else {
            own.progress
        };
        let (input, qp, relaxation, at_limit, limit_relaxed) = if uses_cbf(self.0.method) {
            let c = self.constrained(own, obs, u_hat, rows);
            (
                c.sol.u,
                c.sol.status.into(),
                c.sol.relaxation,
                c.at_limit,
                c.limit_relaxed,
            )
        } else {
            rows.clear();
            let (u, at_limit) = self.limit_direct(u_hat);
            (u, QpTag::None, 0.0, at_limit, false)
        };
        Decision {
            input,
            nominal: u_hat,
            phase_rate,
            qp,
            relaxation,
            progress,
            memory: own.memory,
            at_limit,
            limit_relaxed,
        }
    }

    fn row_params(&self) -> ModelParams {
        let p = &self.0.params;
        let extra = if is_paper_method(self.0.method) {
            0.0
        } else {
            p.safety_margin
        };
        ModelParams {
            safety_distance: p.safety_distance + extra,
            obstacle_safety_distance: p.obstacle_safety_distance + extra,
            ..*p
        }
    }

    fn actuation_pair_margin(
        act: &ActuationBounds,
        own: &OwnState,
        nb: &NeighborObs,
        q: &ModelParams,
        row: &HalfPlane,
        failed: bool,
        noise: Option<&RobustMargin>,
    ) -> f64 {
        let mut stopped = 0.0;
        if failed {
            let rho = nb.rel_position.norm();
            let n = nb.rel_position / rho;
            let v_j = own.velocity + nb.rel_velocity;
            let err = noise.map_or(0.0, |m| {
                m.eps_velocity + (2.0 * m.eps_position / rho).min(2.0) * v_j.norm()
            });
            let nv = n.dot(v_j);
            stopped = act.stopped_neighbor_margin(row.a.norm(), q.damping, [nv - err, nv + err]);
        }
        let lowered = HalfPlane::new(row.a, row.b - stopped);
        stopped + act.row_margin(&lowered, own.velocity, q.damping)
    }

    fn rows_with_margin(
        &self,
        own: &OwnState,
        obs: &Observation,
        rows: &mut Vec<HalfPlane>,
        margin: Option<&RobustMargin>,
    ) {
        rows.clear();
        if !uses_cbf(self.0.method) {
            return;
        }
        let robust = !is_paper_method(self.0.method);
        let q = self.row_params();
        let priority = robust && uses_leader_priority(self.0.method);
        for (k, nb) in obs.neighbors.iter().enumerate() {
            let failed = obs.neighbor_failed(k);
            let share = priority.then(|| robust::pair_share(own.role, nb.role, &q));
            let mut row = cbf::neighbor_half_plane(nb, &q, share, failed);
            if let Some(m) = margin {
                let w = if failed { 1.0 } else { share.unwrap_or(1.0) };
                row.b -= m.pair(nb, &q, &row, w);
            }
            rows.push(row);
        }
        for o in &obs.obstacles {
            let mut row = cbf::obstacle_half_plane(o, own.velocity, &q, self.0.obstacle_cbf);
            if let Some(m) = margin {
                row.b -= m.obstacle(o, own.velocity, &q, &row, self.0.obstacle_cbf);
            }
            rows.push(row);
        }
        if robust {
            phaseswarm_core::sampled::tighten(
                rows,
                own.role,
                own.velocity,
                obs,
                &q,
                priority,
                margin,
            );
        }
        if let Some(act) = &self.0.actuation {
            let n = obs.neighbors.len();
            for (k, (row, nb)) in rows.iter_mut().zip(&obs.neighbors).enumerate() {
                let failed = obs.neighbor_failed(k);
                row.b -= Self::actuation_pair_margin(act, own, nb, &q, row, failed, margin);
            }
            for row in rows.iter_mut().skip(n) {
                row.b -= act.row_margin(row, own.velocity, q.damping);
            }
        }
    }

    fn constrained(
        &self,
        own: &OwnState,
        obs: &Observation,
        nominal: Vec2,
        rows: &mut Vec<HalfPlane>,
    ) -> Constrained {
        let hard_from = obs.neighbors.len();
        let Some(bounds) = self.0.margin else {
            self.rows_with_margin(own, obs, rows, None);
            return self.solve_method_rows(nominal, rows, hard_from);
        };
        let robust_cap = if is_paper_method(self.0.method) {
            f64::INFINITY
        } else {
            self.0.params.input_bound
        };
        let speed = own.velocity.norm();
        let effective = |norm: f64| {
            self.0.actuation.as_ref().map_or(norm, |a| {
                a.effective_input_bound(norm, speed, self.0.params.damping)
            })
        };
        let cap = self
            .0
            .limits
            .as_ref()
            .map_or(robust_cap, |l| match l.limit() {
                InputLimit::None => robust_cap,
                InputLimit::Box { u_max } => u_max * std::f64::consts::SQRT_2,
                InputLimit::Disc { u_max, .. } => u_max,
            });
        let solve_with = |u_bound: f64, rows: &mut Vec<HalfPlane>| {
            let m = RobustMargin::new(&bounds, u_bound);
            self.rows_with_margin(own, obs, rows, Some(&m));
            self.solve_method_rows(nominal, rows, hard_from)
        };
        let first = solve_with(0.0, rows);
        let relaxed = |c: &Constrained| c.sol.status == QpStatus::Relaxed;
        if relaxed(&first) || effective(first.sol.u.norm()) == 0.0 {
            return first;
        }
        let mut u_bound = (1.1 * effective(first.sol.u.norm())).min(effective(cap));
        for _ in 1..MARGIN_ROUNDS {
            let c = solve_with(u_bound, rows);
            if relaxed(&c) {
                break;
            }
            let norm = effective(c.sol.u.norm());
            if norm <= u_bound {
                return c;
            }
            u_bound = (1.1 * norm).min(effective(cap));
        }
        if cap.is_finite() {
            let c = solve_with(cap, rows);
            if !relaxed(&c) && c.sol.u.norm() <= cap {
                return c;
            }
        }
        solve_with(0.0, rows)
    }

    fn solve_method_rows(
        &self,
        nominal: Vec2,
        rows: &[HalfPlane],
        hard_from: usize,
    ) -> Constrained {
        let c = self.solve_within_limits(nominal, rows);
        if is_paper_method(self.0.method)
            || (c.sol.status == QpStatus::Solved
                && (self.0.limits.is_some() || c.sol.u.norm() <= self.0.params.input_bound))
        {
            return c;
        }
        self.solve_obstacles_first(nominal, rows, hard_from, c)
    }

    fn solve_obstacles_first(
        &self,
        nominal: Vec2,
        rows: &[HalfPlane],
        hard_from: usize,
        uniform: Constrained,
    ) -> Constrained {
        if let Some(limits) = &self.0.limits {
            return match qp::solve_prioritized(nominal, rows, hard_from, Some(limits)) {
                Some(sol) => Constrained {
                    sol,
                    at_limit: on_boundary(limits, sol.u),
                    limit_relaxed: uniform.limit_relaxed,
                },
                None => uniform,
            };
        }
        INPUT_BOUND.with(|cell| {
            let mut cached = cell.borrow_mut();
            let u_max = self.0.params.input_bound;
            if cached.as_ref().is_none_or(|(b, _)| *b != u_max) {
                let set = LimitSet::new(InputLimit::Disc {
                    u_max,
                    sides: qp::DISC_SIDES,
                });
                *cached = set.ok().map(|set| (u_max, set));
            }
            let Some((_, bound)) = cached.as_ref() else {
                return uniform;
            };
            let inside = |s: &QpSolution| bound.rows().iter().all(|r| r.a.dot(s.u) <= r.b);
            let sol = qp::solve_prioritized(nominal, rows, hard_from, None)
                .filter(|s| s.status == QpStatus::Relaxed && inside(s))
                .or_else(|| qp::solve_prioritized(nominal, rows, hard_from, Some(bound)))
                .or_else(|| qp::solve_limited(nominal, rows, bound).ok());
            match sol {
                Some(sol) => Constrained {
                    sol,
                    at_limit: false,
                    limit_relaxed: false,
                },
                None => uniform,
            }
        })
    }

    fn solve_within_limits(&self, nominal: Vec2, rows: &[HalfPlane]) -> Constrained {
        match &self.0.limits {
            None => Constrained {
                sol: qp::solve(nominal, rows),
                at_limit: false,
                limit_relaxed: false,
            },
            Some(limits) => match qp::solve_limited(nominal, rows, limits) {
                Ok(sol) => Constrained {
                    sol,
                    at_limit: on_boundary(limits, sol.u),
                    limit_relaxed: sol.status == QpStatus::Relaxed
                        && qp::solve(nominal, rows).status == QpStatus::Solved,
                },
                Err(_) => Constrained {
                    sol: QpSolution {
                        u: Vec2::ZERO,
                        status: QpStatus::Relaxed,
                        relaxation: f64::INFINITY,
                    },
                    at_limit: false,
                    limit_relaxed: false,
                },
            },
        }
    }

    fn limit_direct(&self, u: Vec2) -> (Vec2, bool) {
        if self.0.limits.is_none() {
            return (u, false);
        }
        let c = self.solve_within_limits(u, &[]);
        (c.sol.u, c.at_limit)
    }
}

fn on_boundary(limits: &LimitSet, u: Vec2) -> bool {
    limits
        .rows()
        .iter()
        .any(|r| r.a.dot(u) >= r.b * (1.0 - 1e-9))
}
