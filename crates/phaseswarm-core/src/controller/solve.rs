//! The safety filter: the QP of Eq. (15) over the method's rows (with the robust margin's
//! rounds when set) within the input limit, or, under `forces`, the nominal input within the
//! limit.

use super::{Controller, Filtered, OwnState};
use crate::cbf::RobustMargin;
use crate::geometry::Vec2;
use crate::methods::MethodSpec;
use crate::observation::Observation;
use crate::qp::{self, HalfPlane, InputLimit, LimitSet, QpSolution, QpStatus};
use crate::record::QpTag;

thread_local! {
    /// The disc `‖u‖ ≤ input_bound` of the robust methods without an input limit, built once per
    /// thread and bound.
    static INPUT_BOUND: std::cell::RefCell<Option<(f64, LimitSet)>> =
        const { std::cell::RefCell::new(None) };
}

thread_local! {
    /// The rows of [`Controller::solve_buffered`]: the buffer rows, then the pair and obstacle
    /// rows.
    static BUFFERED: std::cell::RefCell<Vec<HalfPlane>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Rounds of the a-posteriori bound on `‖u‖` of the robust margin without an input limit.
const MARGIN_ROUNDS: usize = 8;

/// The outcome of the constrained QP: the solution and what the input limit did.
#[derive(Debug, Clone, Copy)]
struct Constrained {
    sol: QpSolution,
    at_limit: bool,
    limit_relaxed: bool,
}

impl Controller {
    /// The input for the nominal input `nominal` of a robot whose pass left its rows in `rows`:
    /// the QP of Eq. (15) over the method's rows ([`Controller::finish_rows`]; `rows` holds
    /// them afterwards) within the input limit, or, under `forces` (no rows), `nominal` within
    /// the limit.
    #[inline(always)]
    pub(super) fn safety_filter(
        &self,
        spec: &MethodSpec,
        own: &OwnState,
        obs: &Observation,
        nominal: Vec2,
        rows: &mut Vec<HalfPlane>,
    ) -> Filtered {
        if !spec.cbf {
            rows.clear();
            let (input, at_limit) = self.limit_direct(nominal);
            return Filtered {
                input,
                qp: QpTag::None,
                relaxation: 0.0,
                at_limit,
                limit_relaxed: false,
            };
        }
        let c = self.constrained(spec, own, obs, nominal, rows);
        Filtered {
            input: c.sol.u,
            qp: c.sol.status.into(),
            relaxation: c.sol.relaxation,
            at_limit: c.at_limit,
            limit_relaxed: c.limit_relaxed,
        }
    }

    /// The QP of Eq. (15) over the method's rows (with the robust margin when set) within the
    /// input limit (when set). The margin's direction term needs a bound `U` on `‖u*‖`, found a
    /// posteriori: the first round takes `U = 0`; each further round `U = 1.1 ‖u*‖` of the last
    /// (capped by the input limit's `‖u‖` bound), and a round whose solution is solved and keeps
    /// its `U` is used — verified, so the margin's implication holds. If no round up to
    /// [`MARGIN_ROUNDS`] verifies (or one is relaxed), the first round's solution is used, and
    /// the step is not covered by the proof: raising `U` moves the vertex of two nearly parallel
    /// rows far out, and repeating that lets the input grow without bound.
    #[inline(always)]
    fn constrained(
        &self,
        spec: &MethodSpec,
        own: &OwnState,
        obs: &Observation,
        nominal: Vec2,
        rows: &mut Vec<HalfPlane>,
    ) -> Constrained {
        if self.unit_rows(spec) {
            // The pass normalized the rows, and nothing else acts on them.
            return Constrained {
                sol: qp::solve_normalized(nominal, rows),
                at_limit: false,
                limit_relaxed: false,
            };
        }
        let hard_from = obs.neighbors.len();
        let Some(bounds) = self.margin else {
            self.finish_rows(spec, own, obs, rows, None);
            return self.solve_method_rows(spec, nominal, rows, hard_from);
        };
        self.with_margin(
            spec,
            own,
            obs,
            nominal,
            rows,
            RobustMargin::new(&bounds, 0.0),
        )
    }

    /// [`Controller::constrained`] with the robust margin: its rounds, each on a copy of the
    /// pass's rows (kept behind them in `rows` until the last round); `margin` is the first
    /// round's (`U = 0`).
    #[inline(never)]
    fn with_margin(
        &self,
        spec: &MethodSpec,
        own: &OwnState,
        obs: &Observation,
        nominal: Vec2,
        rows: &mut Vec<HalfPlane>,
        margin: RobustMargin,
    ) -> Constrained {
        let hard_from = obs.neighbors.len();
        let base = rows.len();
        let buffer = self.noise_buffer(spec, &margin);
        let solve_with = |u_bound: f64, rows: &mut Vec<HalfPlane>| {
            let m = RobustMargin { u_bound, ..margin };
            rows.truncate(base);
            rows.extend_from_within(..base);
            self.finish_rows(spec, own, obs, &mut rows[base..], Some(&m));
            let c = self.solve_method_rows(spec, nominal, &rows[base..], hard_from);
            if buffer > 0.0 && c.sol.status == QpStatus::Solved && hard_from > 0 {
                self.solve_buffered(spec, own, obs, nominal, &rows[base..], buffer, c)
            } else {
                c
            }
        };
        let c = self.margin_rounds(spec, own, rows, solve_with);
        rows.drain(..base);
        c
    }

    /// The width of the noise buffer (m) of a robust method under the noise margin `margin`:
    /// `noise_buffer · (2 ε_x + |k₁| ε_v / γ)`, the most by which a noisy pair row can ask for
    /// more distance than the true one at rest (the position error counted for both the row's
    /// distance and the margin's `γ ε_x`); 0 for the paper's methods and with the buffer off.
    fn noise_buffer(&self, spec: &MethodSpec, margin: &RobustMargin) -> f64 {
        let p = &self.params;
        if !spec.robust || p.noise_buffer <= 0.0 || p.gamma <= 0.0 {
            return 0.0;
        }
        let k1 = (1.0 - p.control_period * p.damping_rate() + p.gamma * p.control_period).abs();
        p.noise_buffer * (2.0 * margin.eps_position + k1 * margin.eps_velocity / p.gamma)
    }

    /// The noise buffer over a solved program `solved` of the pair and obstacle rows `rows`
    /// (pair rows first): every pair row again, its offset lowered by its share of `γ · width`
    /// (the row for r_s + `width`), as a level below the pair rows. The buffer rows are kept
    /// when they can be; otherwise they are relaxed by the least uniform amount that keeps every
    /// pair and obstacle row (and the input limit or bound) — those stay exactly as solved, so
    /// the step is covered as `solved` was. Without the buffer, a robot pressed from several
    /// sides sits where its noisy pair rows conflict, and a relaxed pair row keeps nothing.
    #[allow(clippy::too_many_arguments)]
    #[cold]
    #[inline(never)]
    fn solve_buffered(
        &self,
        spec: &MethodSpec,
        own: &OwnState,
        obs: &Observation,
        nominal: Vec2,
        rows: &[HalfPlane],
        width: f64,
        solved: Constrained,
    ) -> Constrained {
        let n = obs.neighbors.len();
        let q = self.row_params(spec);
        BUFFERED.with(|cell| {
            let mut all = cell.borrow_mut();
            all.clear();
            all.extend(rows[..n].iter().enumerate().map(|(k, r)| HalfPlane {
                a: r.a,
                b: r.b - self.pair_weight(spec, own, obs, k, &q) * q.gamma * width,
            }));
            all.extend_from_slice(rows);
            let keep = |sol: QpSolution| {
                sol.u.is_finite().then_some(Constrained {
                    sol: QpSolution {
                        u: sol.u,
                        status: QpStatus::Solved,
                        relaxation: 0.0,
                    },
                    at_limit: self.limits.as_ref().is_some_and(|l| on_boundary(l, sol.u)),
                    limit_relaxed: solved.limit_relaxed,
                })
            };
            // Without a limit, the input bound the pair and obstacle rows were solved within.
            qp::solve_prioritized(nominal, &all, n, self.limits.as_ref())
                .filter(|s| self.limits.is_some() || s.u.norm() <= self.params.input_bound)
                .and_then(keep)
                .unwrap_or(solved)
        })
    }

    /// The rounds of [`Controller::constrained`] with the robust margin; `solve_with(U, rows)`
    /// solves one round.
    fn margin_rounds(
        &self,
        spec: &MethodSpec,
        own: &OwnState,
        rows: &mut Vec<HalfPlane>,
        solve_with: impl Fn(f64, &mut Vec<HalfPlane>) -> Constrained,
    ) -> Constrained {
        let robust_cap = if spec.robust {
            self.params.input_bound
        } else {
            f64::INFINITY
        };
        // With the actuation margin too, `U` must bound the effective input (the input the
        // model needs to match the true plant), not only `‖u*‖`.
        let speed = own.velocity.norm();
        let effective = |norm: f64| {
            self.actuation.as_ref().map_or(norm, |a| {
                a.effective_input_bound(norm, speed, self.params.damping)
            })
        };
        let cap = self
            .limits
            .as_ref()
            .map_or(robust_cap, |l| match l.limit() {
                InputLimit::None => robust_cap,
                InputLimit::Box { u_max } => u_max * std::f64::consts::SQRT_2,
                InputLimit::Disc { u_max, .. } => u_max,
            });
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
        // Not verified. The robust methods' input never exceeds the cap (`input_bound`, or the
        // input limit): a solved round at U = cap is verified whatever its `‖u*‖`.
        if cap.is_finite() {
            let c = solve_with(cap, rows);
            if !relaxed(&c) && c.sol.u.norm() <= cap {
                return c;
            }
        }
        // The first round's solution, and its rows: this step is not covered.
        solve_with(0.0, rows)
    }

    /// The method's QP over `rows` (pair rows first, obstacle rows from `hard_from` on): the
    /// paper's methods relax every row uniformly when the rows have no common point
    /// ([`Controller::solve_within_limits`]); the robust methods keep the obstacle rows hard and
    /// relax the pair rows only ([`qp::solve_prioritized`]), unless the obstacle rows themselves
    /// (with the input limit) have no common point, where every row is relaxed uniformly.
    #[inline(always)]
    fn solve_method_rows(
        &self,
        spec: &MethodSpec,
        nominal: Vec2,
        rows: &[HalfPlane],
        hard_from: usize,
    ) -> Constrained {
        let c = self.solve_within_limits(nominal, rows);
        if !spec.robust
            || (c.sol.status == QpStatus::Solved
                && (self.limits.is_some() || c.sol.u.norm() <= self.params.input_bound))
        {
            return c;
        }
        self.solve_obstacles_first(nominal, rows, hard_from, c)
    }

    /// [`Controller::solve_method_rows`] for a relaxed program of a robust method.
    #[cold]
    #[inline(never)]
    fn solve_obstacles_first(
        &self,
        nominal: Vec2,
        rows: &[HalfPlane],
        hard_from: usize,
        uniform: Constrained,
    ) -> Constrained {
        if let Some(limits) = &self.limits {
            return match qp::solve_prioritized(nominal, rows, hard_from, Some(limits)) {
                Some(sol) => Constrained {
                    sol,
                    at_limit: on_boundary(limits, sol.u),
                    limit_relaxed: uniform.limit_relaxed,
                },
                None => uniform,
            };
        }
        // Without an input limit: within the disc of radius `input_bound`.
        INPUT_BOUND.with(|cell| {
            let mut cached = cell.borrow_mut();
            let u_max = self.params.input_bound;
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
            // The program without the bound first (its 64 sides make the enumeration of
            // `solve_prioritized` and every projection many times dearer): when its solution
            // lies inside the bound, it is the bounded program's solution too (the bound only
            // removes points, and the least relaxation cannot fall below the unbounded one).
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

    /// [`qp::solve`], or [`qp::solve_limited`] within the input limit.
    #[inline(always)]
    fn solve_within_limits(&self, nominal: Vec2, rows: &[HalfPlane]) -> Constrained {
        match &self.limits {
            None => Constrained {
                sol: qp::solve(nominal, rows),
                at_limit: false,
                limit_relaxed: false,
            },
            Some(limits) => solve_within(limits, nominal, rows),
        }
    }

    /// Under `forces` (no QP): Eq. (2)'s input projected onto the input limit (the nearest
    /// admissible input: a clamp per component for the box, onto the polygon for the disc),
    /// and whether it is at the limit.
    fn limit_direct(&self, u: Vec2) -> (Vec2, bool) {
        if self.limits.is_none() {
            return (u, false);
        }
        let c = self.solve_within_limits(u, &[]);
        (c.sol.u, c.at_limit)
    }
}

/// [`qp::solve_limited`] within `limits`, and what the limit did.
#[inline(never)]
fn solve_within(limits: &LimitSet, nominal: Vec2, rows: &[HalfPlane]) -> Constrained {
    match qp::solve_limited(nominal, rows, limits) {
        Ok(sol) => Constrained {
            sol,
            at_limit: on_boundary(limits, sol.u),
            limit_relaxed: sol.status == QpStatus::Relaxed
                && qp::solve(nominal, rows).status == QpStatus::Solved,
        },
        // Only for a non-finite nominal input or row (a run whose state is no longer
        // finite, which ends there): no input, inside any limit.
        Err(_) => Constrained {
            sol: QpSolution {
                u: Vec2::ZERO,
                status: QpStatus::Relaxed,
                relaxation: f64::INFINITY,
            },
            at_limit: false,
            limit_relaxed: false,
        },
    }
}

/// Whether `u` is on the boundary of the limit set (some limit row active to 1e-9 relative).
fn on_boundary(limits: &LimitSet, u: Vec2) -> bool {
    limits
        .rows()
        .iter()
        .any(|r| r.a.dot(u) >= r.b * (1.0 - 1e-9))
}
