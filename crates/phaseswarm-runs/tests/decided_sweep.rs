//! A sweep's runs that end once decided (the default) against the same sweep with every run to
//! its duration (`stop_when_decided = false`): the same arrive-and-stay verdict, failure mode and
//! success time in every run; a decided run simulated fewer steps and says so (`ended`,
//! `simulated_s`); every other run is the same row.

use phaseswarm_runs::sweep::exec::run_one;
use phaseswarm_runs::sweep::file;
use phaseswarm_runs::sweep::plan::Plan;
use std::path::Path;

const SWEEP: &str = "version = 1\nname = \"decided\"\nreplicates = 3\nseed = 1000\n\
                     seeding = \"per-replicate\"\n[fixed]\njitter = 0.1\n\
                     [axes]\nmethod = [\"cbf\", \"cbf-cos\", \"cbf-robust\"]\n";

fn plan(stop: Option<bool>) -> Plan {
    let mut sweep = file::parse(SWEEP, "decided.toml", Path::new(".")).unwrap();
    if let Some(s) = stop {
        sweep.stop_when_decided = s;
    }
    Plan::new(sweep).unwrap()
}

#[test]
fn decided_sweeps_keep_every_verdict() {
    let (on, off) = (plan(None), plan(Some(false)));
    assert!(on.sweep.stop_when_decided, "on by default");
    assert!(on.resolved.contains("\nstop_when_decided = true\n"));
    assert!(off.resolved.contains("\nstop_when_decided = false\n"));
    let mut decided = 0;
    for run in 0..on.total {
        let (a, b) = (run_one(&off, run), run_one(&on, run));
        let (m, d) = (a.metrics.as_ref().unwrap(), b.metrics.as_ref().unwrap());
        assert_eq!(m.arrived_and_stayed, d.arrived_and_stayed, "run {run}");
        assert_eq!(m.failure_mode, d.failure_mode, "run {run}");
        assert_eq!(m.success_time, d.success_time, "run {run}");
        assert_eq!(m.ended, "duration");
        assert_eq!(m.simulated_s, 200.0);
        if d.ended == "decided" {
            decided += 1;
            assert!(d.arrived_and_stayed && d.steps < m.steps, "run {run}");
            assert_eq!(d.simulated_s, d.steps as f64 * 0.02);
            assert!(d.min_pair_distance >= m.min_pair_distance, "run {run}");
            assert!(d.qp_relaxed_count <= m.qp_relaxed_count, "run {run}");
        } else {
            assert!(
                !d.arrived_and_stayed,
                "run {run}: arrived and stayed, not stopped"
            );
            let no_clock = |r: &phaseswarm_runs::sweep::records::RunRecord| {
                let mut r = r.clone();
                r.wall_clock_s = 0.0;
                r.to_line()
            };
            assert_eq!(no_clock(&b), no_clock(&a), "run {run}");
        }
    }
    assert!(decided > 0, "some run of the sweep arrives and stays");
}
