//! f^F at r_c, its sign, antisymmetry and sum over a swarm.

use super::*;

proptest! {
    #![proptest_config(config(0x1a7e_0003))]

    /// At ‖x_ij‖ = r_c, in any direction, for any r_c and k_F, f^F vanishes (≤ 1e-12), also
    /// with several neighbours all at r_c, sensed from absolute positions.
    #[test]
    fn spacing_force_vanishes_at_rc(
        xi in vec2(-10.0, 10.0),
        angles in prop::collection::vec(0.0..2.0 * PI, 1..7),
        r_c in 0.3..1.45f64,
        k_f in 0.0..100.0f64,
    ) {
        let p = ModelParams { standard_distance: r_c, k_f, ..ModelParams::default() };
        let mut positions = vec![xi];
        positions.extend(angles.iter().map(|a| xi + polar(r_c, *a)));
        let a = Abs { velocities: vec![Vec2::ZERO; positions.len()], phases: vec![0.0; positions.len()], positions, leader: usize::MAX, heading: Vec2::new(1.0, 0.0), obstacles: vec![] };
        let obs = a.observe(false, &p);
        prop_assert_eq!(obs.neighbors.len(), angles.len());
        let f = spacing_force(&obs.neighbors, &p);
        prop_assert!(f.norm() <= 1e-12, "f^F = {:?} at r_c = {}", f, r_c);
        // And directly on a relative position at r_c.
        for ang in &angles {
            let nb = NeighborObs { rel_position: polar(r_c, *ang), rel_velocity: Vec2::ZERO, phase: 0.0, role: Role::Follower };
            prop_assert!(spacing_force(&[nb], &p).norm() <= 1e-12);
        }
    }

    /// One neighbour: f^F is repulsive (f·x_ij < 0) inside r_c and attractive outside, and its
    /// magnitude is Eq. (4)'s closed form.
    #[test]
    fn spacing_force_sign_and_magnitude(dist in 0.2..3.0f64, ang in 0.0..2.0 * PI, r_c in 0.5..2.0f64) {
        prop_assume!((dist / r_c - 1.0).abs() > 1e-6);
        let p = ModelParams { standard_distance: r_c, ..ModelParams::default() };
        let rel = polar(dist, ang);
        let nb = NeighborObs { rel_position: rel, rel_velocity: Vec2::ZERO, phase: 0.0, role: Role::Follower };
        let f = spacing_force(&[nb], &p);
        let r = dist / r_c;
        let expect = p.k_f * (1.0 / r.powi(2) - 1.0 / r) * (-r).exp(); // ‖f‖, Eq. (4)
        prop_assert!((f.norm() - expect.abs()).abs() <= 1e-12 * (1.0 + expect.abs()), "{} vs {}", f.norm(), expect);
        if dist < r_c { prop_assert!(f.dot(rel) < 0.0) } else { prop_assert!(f.dot(rel) > 0.0) }
        prop_assert!(f.cross(rel).abs() <= 1e-12 * f.norm() * dist, "f^F is not along x_ij");
    }

    /// Two robots: f^F_i = −f^F_j (from each robot's own observation).
    #[test]
    fn spacing_force_is_antisymmetric(xi in vec2(-10.0, 10.0), dist in 0.2..1.5f64, ang in 0.0..2.0 * PI, vel in vec2(-1.0, 1.0)) {
        let p = ModelParams::default();
        let positions = vec![xi, xi + polar(dist, ang)];
        let a = Abs { velocities: vec![Vec2::ZERO, vel], phases: vec![0.0, 1.0], positions: positions.clone(), leader: usize::MAX, heading: Vec2::new(1.0, 0.0), obstacles: vec![] };
        let b = Abs { positions: vec![positions[1], positions[0]], velocities: vec![vel, Vec2::ZERO], phases: vec![1.0, 0.0], ..a.clone() };
        let (fi, fj) = (spacing_force(&a.observe(false, &p).neighbors, &p), spacing_force(&b.observe(false, &p).neighbors, &p));
        prop_assert!(fi.norm() > 0.0 || (dist - p.standard_distance).abs() < 1e-9);
        prop_assert!((fi + fj).norm() <= 1e-12 * (1.0 + fi.norm()), "f_i = {:?}, f_j = {:?}", fi, fj);
    }

    /// A swarm: the spacing forces sum to zero (Newton's third law, pair by pair), to 1e-12 of
    /// the terms' size.
    #[test]
    fn spacing_forces_sum_to_zero_over_a_swarm(points in prop::collection::vec(vec2(0.0, 4.0), 2..25)) {
        let p = ModelParams::default();
        let n = points.len();
        for i in 0..n {
            for j in i + 1..n {
                prop_assume!(points[i].distance(points[j]) > 0.05);
            }
        }
        let a = Abs { velocities: vec![Vec2::ZERO; n], phases: vec![0.0; n], positions: points.clone(), leader: usize::MAX, heading: Vec2::new(1.0, 0.0), obstacles: vec![] };
        let snap = Snapshot { positions: &a.positions, velocities: &a.velocities, phases: &a.phases, leader: usize::MAX, leader_heading: a.heading, obstacles: &[] };
        let sensor = SensorModel { visible_range: p.visible_range, phase_shift: None, numerics: Numerics::Exact };
        let (mut sum, mut scale, mut obs) = (Vec2::ZERO, 0.0, Observation::default());
        for i in 0..n {
            sensor.observe(&snap, i, &mut obs);
            sum += spacing_force(&obs.neighbors, &p);
            scale += spacing_scale(&obs.neighbors, &p);
        }
        prop_assert!(sum.norm() <= 1e-12 * scale.max(1e-300), "Σ f^F = {:?} (terms of size {})", sum, scale);
    }
}
