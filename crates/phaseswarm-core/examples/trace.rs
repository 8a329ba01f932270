//! Prints the leader, the centre and followers-ahead over time for one method.
use phaseswarm_core::scenario::narrow_passage;
use phaseswarm_core::{Method, Recorder, Simulation};

fn main() {
    let m = Method::from_name(&std::env::args().nth(1).unwrap_or("cbf-cos".into())).unwrap();
    let mut s = narrow_passage();
    s.method = m;
    if let Some(c) = std::env::args().nth(2) {
        s.params.phase_shift = c.parse().unwrap();
    }
    let mut sim = Simulation::new(&s).unwrap();
    let mut rec = Recorder::new(true);
    let r = sim.run(&mut rec);
    for (row, f) in rec.series.iter().zip(&rec.frames).step_by(50) {
        let l = f.robots[0];
        let maxx = f
            .robots
            .iter()
            .map(|r| r.position.x)
            .fold(f64::MIN, f64::max);
        let minx = f
            .robots
            .iter()
            .map(|r| r.position.x)
            .fold(f64::MAX, f64::min);
        let dphi: Vec<String> = f
            .robots
            .iter()
            .take(6)
            .map(|r| format!("{:.2}", r.phase - l.phase))
            .collect();
        println!(
            "t={:6.1} L=({:.2},{:.2}) v={:.3} cd={:.2} ahead={} speed={:.3} x∈[{:.2},{:.2}] dphi={}",
            row.t,
            l.position.x,
            l.position.y,
            l.velocity.norm(),
            row.center_distance,
            row.followers_ahead,
            row.mean_speed,
            minx,
            maxx,
            dphi.join(",")
        );
    }
    println!("{r:?}");
}
