//! Prints the leader's heading and velocity over time (cbf-cos, exact scene).
use phaseswarm_core::Simulation;
use phaseswarm_core::scenario::narrow_passage;

fn main() {
    let s = narrow_passage();
    let mut sim = Simulation::new(&s).unwrap();
    for k in 0..3000 {
        sim.decide();
        if k % 100 == 0 || (1300..1500).contains(&k) && k % 10 == 0 {
            let h = sim.leader_heading();
            let v = sim.velocities()[0];
            let d = sim.decisions()[0];
            println!(
                "k={k} t={:.2} heading=({:.3},{:.3}) v=({:.4},{:.4}) u=({:.3},{:.3}) nominal=({:.3},{:.3}) qp={:?}",
                sim.time(),
                h.x,
                h.y,
                v.x,
                v.y,
                d.input.x,
                d.input.y,
                d.nominal.x,
                d.nominal.y,
                d.qp
            );
        }
        sim.apply();
    }
}
