//! The methods: each one's name, flags and nominal rule, in one place.
//!
//! [`Method`] names a controller; [`Method::spec`] is the one table of what it does — whether a
//! QP filters its input, whether followers see the leader's phase shifted, whether it draws a
//! perturbation, the robust rows and QP, leader priority, symmetry breaking — and its
//! [`Nominal`] rule. The controller ([`crate::controller`]) reads the spec and never a method's
//! name; adding a method is a variant here, its entry in [`Method::spec`] and, when no rule fits,
//! a [`Nominal`] rule (ARCHITECTURE.md, "Adding a method").

use crate::geometry::Vec2;
use crate::hash::splitmix64;
use serde::{Deserialize, Serialize};

/// Which controller every robot runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Eq. (2) applied directly: leader `u_trace + f^O`, followers `f^O + f^F + f^P`. No CBF,
    /// no phase shift.
    Forces,
    /// Eq. (14)–(15): nominal input inside the CBF half-planes (robots and obstacles). No shift.
    Cbf,
    /// `cbf` plus the asymmetric phase shift of Eq. (16): the paper's method.
    CbfCos,
    /// `cbf` plus a seeded uniform perturbation of amplitude `perturbation` on each
    /// follower's û, the baseline Section 3.2 argues against.
    CbfPerturb,
    /// Not in the paper (docs/robust-methods.md): `cbf-cos` plus on-demand symmetry breaking — a robot whose
    /// QP has held it still against a large nominal input for `deadlock_dwell` seconds turns its
    /// nominal input right by `rhr_angle` for `deadlock_hold` seconds (a right-hand rule),
    /// before the QP. See `crate::robust` and docs/robust-methods.md.
    CbfRhr,
    /// Not in the paper (docs/robust-methods.md): `cbf-cos` plus leader priority in the pair constraints
    /// (`leader_share`), a lateral yield term for followers in the leader's path (`k_y`) and a
    /// phase gradient that points followers at a point behind the leader (`queue_distance`).
    CbfYield,
    /// Not in the paper (docs/robust-methods.md): `cbf-yield` and `cbf-rhr` together.
    CbfRobust,
}

crate::config::named_choices!(Method {
    Forces => "forces",
    Cbf => "cbf",
    CbfCos => "cbf-cos",
    CbfPerturb => "cbf-perturb",
    CbfRhr => "cbf-rhr",
    CbfYield => "cbf-yield",
    CbfRobust => "cbf-robust",
});

/// What a method does: everything the controller and the sensor read of it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MethodSpec {
    /// The QP of Eq. (15) filters the nominal input (else the input is the nominal input, kept
    /// within the input limit).
    pub cbf: bool,
    /// Followers observe the leader's phase shifted by Eq. (16).
    pub phase_shift: bool,
    /// Followers add the seeded draw of amplitude `perturbation` to û
    /// ([`perturbation_noise`]).
    pub perturbation: bool,
    /// Not one of the paper's methods: the rows keep `safety_margin` beyond r_s and r_so and the
    /// sampled-data rows ([`crate::sampled`]), and the QP keeps the obstacle rows hard and the
    /// input within `input_bound` ([`crate::qp::solve_prioritized`]).
    pub robust: bool,
    /// The leader takes `leader_share` of each pair's budget and followers aim Eq. (9) at the
    /// queue point behind it ([`robust::pair_share`](crate::robust::pair_share), [`robust::queued_phase_gradient`](crate::robust::queued_phase_gradient)). Only
    /// with `robust`, as `symmetry_breaking`.
    pub(crate) leader_priority: bool,
    /// The right-hand rule, the detour round a stopped robot and the deadlock detector's
    /// memory ([`robust::symmetry_break`](crate::robust::symmetry_break), [`robust::detour`](crate::robust::detour), [`robust::next_memory`](crate::robust::next_memory)).
    pub(crate) symmetry_breaking: bool,
    /// The nominal input.
    pub nominal: Nominal,
}

impl Method {
    /// What this method does, as the table's row is built.
    const fn row(self) -> MethodSpec {
        const PAPER: MethodSpec = MethodSpec {
            cbf: true,
            phase_shift: false,
            perturbation: false,
            robust: false,
            leader_priority: false,
            symmetry_breaking: false,
            nominal: Nominal::Paper,
        };
        const ROBUST: MethodSpec = MethodSpec {
            phase_shift: true,
            robust: true,
            nominal: Nominal::Robust,
            ..PAPER
        };
        match self {
            Method::Forces => MethodSpec {
                cbf: false,
                nominal: Nominal::Forces,
                ..PAPER
            },
            Method::Cbf => PAPER,
            Method::CbfCos => MethodSpec {
                phase_shift: true,
                ..PAPER
            },
            Method::CbfPerturb => MethodSpec {
                perturbation: true,
                ..PAPER
            },
            Method::CbfRhr => MethodSpec {
                symmetry_breaking: true,
                ..ROBUST
            },
            Method::CbfYield => MethodSpec {
                leader_priority: true,
                nominal: Nominal::Yield,
                ..ROBUST
            },
            Method::CbfRobust => MethodSpec {
                leader_priority: true,
                symmetry_breaking: true,
                nominal: Nominal::Yield,
                ..ROBUST
            },
        }
    }
    /// What this method does: its row of the one table of methods.
    #[inline]
    pub fn spec(self) -> &'static MethodSpec {
        const TABLE: [MethodSpec; Method::ALL.len()] = {
            let mut t = [Method::Forces.row(); Method::ALL.len()];
            let mut k = 0;
            while k < t.len() {
                t[k] = Method::ALL[k].row();
                k += 1;
            }
            t
        };
        &TABLE[self as usize]
    }
    /// Whether the QP of Eq. (15) is solved.
    pub fn uses_cbf(self) -> bool {
        self.spec().cbf
    }
    /// Whether followers see the leader's phase shifted by Eq. (16).
    pub fn uses_phase_shift(self) -> bool {
        self.spec().phase_shift
    }
    /// Whether robots break deadlocks by the right-hand rule (`crate::robust`).
    pub fn uses_symmetry_breaking(self) -> bool {
        self.spec().symmetry_breaking
    }
    /// Whether the leader has priority and followers yield to it (`crate::robust`).
    pub fn uses_leader_priority(self) -> bool {
        self.spec().leader_priority
    }
    /// Whether the method is one of the paper's (`forces`, `cbf`, `cbf-cos`, `cbf-perturb`).
    pub fn is_paper_method(self) -> bool {
        !self.spec().robust
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A method's nominal input û: the leader's and a follower's, each a sum taken left to right
/// (the order is part of the result, bit for bit).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Nominal {
    /// Eq. (2): leader `u_trace + f^O`, followers `f^O + f^F + f^P`.
    Forces,
    /// Eq. (14): leader `u_trace`, followers `f^P + f^F` plus the perturbation (zero unless the
    /// method draws one).
    Paper,
    /// The robust methods without leader priority: leader `u_trace` at its pace
    /// ([`robust::leader_pace`](crate::robust::leader_pace)), followers `f^P + f^F` plus the lost followers' guidance
    /// ([`robust::lost_guidance`](crate::robust::lost_guidance)); a follower ahead of all its guides `f^F` plus its path
    /// guidance instead ([`robust::ahead_guidance`](crate::robust::ahead_guidance)).
    Robust,
    /// The robust methods with leader priority: as [`Nominal::Robust`], with `f^P` aimed at the
    /// queue point and the yield term ([`robust::yield_force`](crate::robust::yield_force)) before the guidance.
    Yield,
}

/// The `cbf-perturb` noise of robot `i` at step `k`: two uniform draws in `[−a, a]` from a
/// counter-based hash of (seed, step, robot), so it does not depend on thread count or order.
pub fn perturbation_noise(seed: u64, step: usize, robot: usize, a: f64) -> Vec2 {
    let base = seed
        ^ (step as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (robot as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    let u = |k: u64| (splitmix64(base.wrapping_add(k)) >> 11) as f64 / (1u64 << 53) as f64;
    Vec2::new(a * (2.0 * u(1) - 1.0), a * (2.0 * u(2) - 1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_in_declaration_order() {
        let methods: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
        assert_eq!(
            methods,
            [
                "forces",
                "cbf",
                "cbf-cos",
                "cbf-perturb",
                "cbf-rhr",
                "cbf-yield",
                "cbf-robust"
            ]
        );
        for m in Method::ALL {
            assert_eq!(Method::from_name(m.name()), Some(m));
            assert_eq!(m.to_string(), m.name());
        }
        assert_eq!(Method::from_name("cbf_cos"), None);
    }

    /// The table says what the methods' documentation says.
    #[test]
    fn the_table_matches_the_methods() {
        use Method::*;
        let with =
            |f: fn(&MethodSpec) -> bool| Method::ALL.into_iter().filter(move |m| f(m.spec()));
        let names = |f: fn(&MethodSpec) -> bool| with(f).collect::<Vec<_>>();
        assert_eq!(names(|s| !s.cbf), [Forces]);
        assert_eq!(
            names(|s| s.phase_shift),
            [CbfCos, CbfRhr, CbfYield, CbfRobust]
        );
        assert_eq!(names(|s| s.perturbation), [CbfPerturb]);
        assert_eq!(names(|s| s.robust), [CbfRhr, CbfYield, CbfRobust]);
        assert_eq!(names(|s| s.leader_priority), [CbfYield, CbfRobust]);
        assert_eq!(names(|s| s.symmetry_breaking), [CbfRhr, CbfRobust]);
        // Leader priority comes with the yield rule, and only the robust methods have either, or
        // symmetry breaking (the controller's route for the paper's CBF methods relies on it).
        for m in Method::ALL {
            let s = m.spec();
            assert!(
                s.robust || !(s.leader_priority || s.symmetry_breaking),
                "{m}"
            );
            assert_eq!(s.leader_priority, s.nominal == Nominal::Yield, "{m}");
            assert_eq!(
                s.robust,
                matches!(s.nominal, Nominal::Robust | Nominal::Yield)
            );
        }
    }
}
