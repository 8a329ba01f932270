//! Runs the narrow passage once per method and prints the metrics.
use phaseswarm_core::scenario::narrow_passage;
use phaseswarm_core::{Method, Simulation};

fn main() {
    for m in Method::ALL {
        let mut s = narrow_passage();
        s.method = m;
        let t0 = std::time::Instant::now();
        let mut sim = Simulation::new(&s).unwrap();
        let r = sim.run(&mut ());
        println!("{m}: {:.1} ms {r:?}", t0.elapsed().as_secs_f64() * 1e3);
    }
}
