//! The gate columns of a sweep: `runs.csv` has them when a configuration's scene has a gate
//! (the built-in narrow passage), they agree with their definitions, `summary.csv` holds their
//! medians, and a scene without a gate writes no such columns.

use phaseswarm_runs::NoProgress;
use phaseswarm_runs::sweep::exec::{self, Shard};
use phaseswarm_runs::sweep::{file, plan::Plan, records::GATE_TAIL, summary::quantile};
use std::collections::HashMap;
use std::fs;

fn rows(text: &str) -> Vec<HashMap<String, String>> {
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines
        .map(|l| {
            let cells = phaseswarm_runs::sweep::records::split(l).unwrap();
            header.iter().cloned().zip(cells).collect()
        })
        .collect()
}

fn number(row: &HashMap<String, String>, key: &str) -> f64 {
    row[key]
        .parse()
        .unwrap_or_else(|_| panic!("{key}: {:?}", row[key]))
}

#[test]
fn a_passage_sweep_reports_the_flow_through_its_gap() {
    let dir = tempfile::tempdir().unwrap();
    let text = "version = 1\nname = \"gate\"\nscenario = \"builtin:narrow-passage\"\n\
                mode = \"grid\"\nreplicates = 3\nseed = 7\n\n[fixed]\njitter = 0.1\n\
                robots = 10\nduration = 120.0\n\n[axes]\nmethod = [\"forces\", \"cbf-robust\"]\n";
    let sweep = file::parse(text, "gate.toml", dir.path()).unwrap();
    let plan = Plan::new(sweep).unwrap();
    assert!(plan.runs_header().ends_with(&GATE_TAIL.join(",")));
    let out = dir.path().join("out");
    exec::execute(&plan, &out, Shard::ALL, 2, &NoProgress).unwrap();
    phaseswarm_report::finish_sweep(&plan, &out, false).unwrap();
    let runs = rows(&fs::read_to_string(out.join("runs.csv")).unwrap());
    assert_eq!(runs.len(), 6);
    assert!(
        runs.iter()
            .filter(|r| r["arrived_and_stayed"] == "1")
            .count()
            >= 4
    );
    for r in &runs {
        let crossed = number(r, "gate_crossed");
        assert!((0.0..=10.0).contains(&crossed), "{r:?}");
        assert_eq!(r["gate_lanes"], "3", "a 2.5 m gap holds 3 lanes");
        if r["arrived_and_stayed"] == "1" {
            assert_eq!(crossed, 10.0, "an arrived swarm is through the gap: {r:?}");
            let (first, last) = (number(r, "gate_first_time"), number(r, "gate_last_time"));
            assert!(0.0 < first && first <= last, "{r:?}");
            assert!(last <= number(r, "success_time") + 30.0, "{r:?}");
            let (speed, bound) = (number(r, "gate_speed"), number(r, "gate_bound"));
            assert!((bound - 3.0 * speed / 0.8).abs() <= 1e-12 * bound, "{r:?}");
            // The steady part spans the middle crossings, so it is no longer than first..last.
            let flow = number(r, "gate_flow");
            assert!(flow >= 7.0 / (last - first) - 1e-12, "{r:?}");
        }
    }
    let summary = rows(&fs::read_to_string(out.join("summary.csv")).unwrap());
    assert_eq!(summary.len(), 2);
    for s in &summary {
        let mut flows: Vec<f64> = runs
            .iter()
            .filter(|r| r["method"] == s["method"] && !r["gate_flow"].is_empty())
            .map(|r| number(r, "gate_flow"))
            .collect();
        flows.sort_by(f64::total_cmp);
        let median = quantile(&flows, 0.5);
        assert!(
            (number(s, "gate_flow_median") - median).abs() <= 1e-12 * median,
            "{s:?}"
        );
        let crossed: f64 = runs
            .iter()
            .filter(|r| r["method"] == s["method"])
            .map(|r| number(r, "gate_crossed"))
            .sum();
        assert_eq!(number(s, "gate_crossed_mean"), crossed / 3.0);
    }
}

#[test]
fn a_scene_without_a_gate_has_no_gate_columns() {
    let dir = tempfile::tempdir().unwrap();
    let course = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/course-slalom.toml"
    );
    let text = format!(
        "version = 1\nname = \"nogate\"\nscenario = \"{course}\"\nmode = \"grid\"\n\
         replicates = 1\nseed = 7\n\n[axes]\nmethod = [\"forces\"]\n"
    );
    let plan = Plan::new(file::parse(&text, "nogate.toml", dir.path()).unwrap()).unwrap();
    assert!(!plan.runs_header().contains("gate_"));
}
