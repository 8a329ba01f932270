//! One narrow-passage run per method, for profiling.
use phaseswarm_core::scenario::narrow_passage;
use phaseswarm_core::{Method, Simulation};

fn main() {
    let reps: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    for _ in 0..reps {
        for m in [Method::Cbf, Method::CbfCos, Method::Forces] {
            let mut s = narrow_passage();
            s.method = m;
            let mut sim = Simulation::new(&s).unwrap();
            std::hint::black_box(sim.run(&mut ()));
        }
    }
}
