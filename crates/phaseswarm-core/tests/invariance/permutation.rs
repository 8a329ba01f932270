//! Permutations of the neighbour list.

use super::common::follower_controller;
use super::*;
use phaseswarm_core::{Method, ObstacleCbf};

fn shuffled<T: Clone>(v: &[T], mut seed: u64) -> Vec<T> {
    let mut out = v.to_vec();
    for i in (1..out.len()).rev() {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let j = ((seed >> 33) % (i as u64 + 1)) as usize;
        out.swap(i, j);
    }
    out
}

proptest! {
    #![proptest_config(config(0x1a7e_0002))]

    /// Shuffling the neighbour list changes the forces by rounding only (1e-12 relative), and
    /// not at all once the list is canonicalized; the whole decision is then bit-identical.
    #[test]
    fn permutation_invariance(w in world(), seed in any::<u64>()) {
        let p = ModelParams::default();
        let a = w.abs(false);
        prop_assume!(a.well_posed(&p));
        let obs = a.observe(w.shift, &p);
        let phase_i = a.phases[0];
        let mut shuf = Observation { neighbors: shuffled(&obs.neighbors, seed), obstacles: obs.obstacles.clone(), leader_heading: obs.leader_heading, failed: obs.failed.clone() };
        let (f0, f1) = (forces(&obs, phase_i, &p), forces(&shuf, phase_i, &p));
        let tol_f = 1e-12 * spacing_scale(&obs.neighbors, &p);
        prop_assert!(close(f0.f, f1.f, tol_f), "f^F {:?} vs {:?}", f0.f, f1.f);
        if let Some(tol_p) = phase_tol(phase_i, &obs.neighbors, &p, 1e-12) {
            prop_assert!(close(f0.p, f1.p, tol_p), "f^P {:?} vs {:?}", f0.p, f1.p);
        }
        prop_assert_eq!(f0.o, f1.o);
        shuf.canonicalize();
        prop_assert_eq!(&shuf, &obs);
        let f2 = forces(&shuf, phase_i, &p);
        prop_assert_eq!((f2.f.x.to_bits(), f2.f.y.to_bits()), (f0.f.x.to_bits(), f0.f.y.to_bits()));
        prop_assert_eq!((f2.p.x.to_bits(), f2.p.y.to_bits()), (f0.p.x.to_bits(), f0.p.y.to_bits()));
        for method in [Method::Forces, Method::Cbf, Method::CbfCos, Method::CbfRhr, Method::CbfYield, Method::CbfRobust] {
            let ctrl = follower_controller(p, method, ObstacleCbf::Surface);
            let (mut r0, mut r1) = (Vec::new(), Vec::new());
            let d0 = ctrl.decide(&own(&a), &obs, &mut r0);
            let d1 = ctrl.decide(&own(&a), &shuf, &mut r1);
            prop_assert_eq!(format!("{d0:?}"), format!("{d1:?}"));
        }
        // Shuffling the robots in the snapshot (robot i stays first) yields the same
        // observation, bit for bit: sensing canonicalizes.
        let mut order: Vec<usize> = (1..a.positions.len()).collect();
        order = shuffled(&order, seed ^ 0x55);
        let idx: Vec<usize> = std::iter::once(0).chain(order).collect();
        let b = Abs {
            positions: idx.iter().map(|&k| a.positions[k]).collect(),
            velocities: idx.iter().map(|&k| a.velocities[k]).collect(),
            phases: idx.iter().map(|&k| a.phases[k]).collect(),
            leader: idx.iter().position(|&k| k == a.leader).unwrap_or(usize::MAX),
            ..a.clone()
        };
        prop_assert_eq!(format!("{:?}", b.observe(w.shift, &p)), format!("{:?}", obs));
    }
}
