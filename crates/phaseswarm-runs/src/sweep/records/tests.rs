//! Tests of `runs.csv` rows: cells, round trips with every optional block.

use super::*;

#[test]
fn cells_quote_commas_and_quotes_and_read_back() {
    for s in ["plain", "a, b", "say \"hi\"", "", "\"", ",", "x\ny"] {
        let line = format!("1,{},2", cell(s));
        let back = split(&line).unwrap();
        assert_eq!(back.len(), 3, "{line}");
        assert_eq!(back[1], s.replace('\n', " "), "{line}");
    }
    assert!(split("\"open").is_err());
    assert!(split("a\"b").is_err());
}

#[test]
fn records_round_trip() {
    const LIMIT: FaultColumns = FaultColumns {
        limit: true,
        messages_failures: false,
        gate: false,
    };
    let m = Metrics {
        success_time: Some(12.5),
        stall_time: None,
        min_pair_distance: 0.8000000001,
        min_pair_distance_time: 3.0,
        min_obstacle_clearance: f64::INFINITY,
        min_obstacle_clearance_time: 0.0,
        final_center_distance: 0.1 + 0.2,
        qp_relaxed_count: 7,
        max_relaxation: 1e-9,
        steps: 10_000,
        termination: "completed".into(),
        ended: "duration".into(),
        simulated_s: 200.0,
        final_components: 1,
        max_components: 2,
        robots_in_target: 20,
        arrived_and_stayed: true,
        failure_mode: "reached".into(),
        end_followers_ahead_share: 0.25,
        end_leader_blocked_share: 0.0,
        constriction_width: f64::INFINITY,
        scenario: "narrow, passage".into(),
        input_limited_count: None,
        limit_relaxed_count: None,
        faults: None,
        gate: None,
    };
    let r = RunRecord {
        run: 5,
        config: 1,
        replicate: 2,
        seed: 7,
        labels: vec!["cbf-cos".into(), "0.1".into()],
        status: Status::Ok,
        error: String::new(),
        metrics: Some(m),
        wall_clock_s: 0.0421,
    };
    let line = r.to_line();
    assert_eq!(line.matches('\n').count(), 1);
    let back = RunRecord::parse(line.trim_end_matches('\n'), 2).unwrap();
    assert_eq!(back, r);
    // With the fault columns: the counts read back; a run without them has empty cells.
    let mut limited = r.clone();
    if let Some(m) = limited.metrics.as_mut() {
        m.input_limited_count = Some(123);
        m.limit_relaxed_count = Some(4);
    }
    for rec in [&limited, &r] {
        let line = rec.to_line_with_faults(LIMIT);
        assert_eq!(line.split(',').count(), r.to_line().split(',').count() + 2);
        assert_eq!(&RunRecord::parse(line.trim_end(), 2).unwrap(), rec);
    }
    assert!(limited.to_line_with_faults(LIMIT).ends_with(",123,4\n"));
    assert_eq!(
        header_with_faults(&["method".into()], LIMIT),
        format!("{},{}", header(&["method".into()]), FAULT_TAIL.join(","))
    );
    let e = RunRecord {
        status: Status::Error,
        error: "gamma: parameter `gamma` = -1 is invalid, really".into(),
        metrics: None,
        ..r.clone()
    };
    let line = e.to_line_with_faults(LIMIT);
    assert_eq!(RunRecord::parse(line.trim_end(), 2).unwrap(), e);
    let line = e.to_line();
    assert_eq!(RunRecord::parse(line.trim_end(), 2).unwrap(), e);
    assert_eq!(
        header(&["method".into()]).split(',').count(),
        LEAD.len() + 1 + TAIL.len()
    );
    // With the message and failure columns (alone, or after the limit's): a run with
    // faults and runs without them (empty cells) read back.
    let faulted = RunRecord {
        metrics: Some(Metrics {
            faults: Some(FaultSummary {
                success_rule: "running-robots".into(),
                report: FaultReport {
                    robots_failed: 3,
                    first_failure_time: Some(30.0),
                    messages_due: 100,
                    messages_lost: 9,
                    message_loss_fraction: Some(0.09),
                    phase_age_max: 7,
                    phase_age_mean: Some(2.5),
                    phase_unknown_fraction: Some(0.01),
                    ..FaultReport::default()
                },
                failure_cause: Some("3 robots failed, the first at 30.0 s".into()),
            }),
            ..limited.metrics.clone().unwrap()
        }),
        ..r.clone()
    };
    for limit in [false, true] {
        let cols = FaultColumns {
            limit,
            messages_failures: true,
            gate: false,
        };
        let labels = ["method".into(), "jitter".into()];
        let width = header_with_faults(&labels, cols).split(',').count();
        for rec in [&faulted, &r, &e] {
            let line = rec.to_line_with_faults(cols);
            assert_eq!(split(line.trim_end()).unwrap().len(), width, "{line}");
            let mut want = rec.clone();
            if let (false, Some(m)) = (limit, want.metrics.as_mut()) {
                m.input_limited_count = None;
                m.limit_relaxed_count = None;
            }
            assert_eq!(RunRecord::parse(line.trim_end(), 2).unwrap(), want);
        }
    }
}

#[test]
fn optional_blocks_have_distinct_cell_counts() {
    let mut counts: Vec<usize> = OPTIONAL_BLOCKS
        .iter()
        .map(|&(f, m, g)| block_cells(f, m, g))
        .collect();
    counts.sort_unstable();
    counts.dedup();
    assert_eq!(counts.len(), OPTIONAL_BLOCKS.len(), "{counts:?}");
}

#[test]
fn gate_cells_round_trip_with_every_other_block() {
    let gate = GateCells {
        crossed: 19,
        first_time: Some(61.5),
        last_time: Some(140.02),
        flow: Some(0.2125),
        speed: Some(0.0871),
        lanes: 3,
        bound: Some(0.3266),
    };
    let m = Metrics {
        success_time: Some(150.0),
        stall_time: None,
        min_pair_distance: 0.81,
        min_pair_distance_time: 3.0,
        min_obstacle_clearance: 0.5,
        min_obstacle_clearance_time: 1.0,
        final_center_distance: 0.2,
        qp_relaxed_count: 0,
        max_relaxation: 0.0,
        steps: 10_000,
        termination: "completed".into(),
        ended: "duration".into(),
        simulated_s: 200.0,
        final_components: 1,
        max_components: 1,
        robots_in_target: 20,
        arrived_and_stayed: true,
        failure_mode: "reached".into(),
        end_followers_ahead_share: 0.0,
        end_leader_blocked_share: 0.0,
        constriction_width: f64::INFINITY,
        scenario: "narrow-passage".into(),
        input_limited_count: None,
        limit_relaxed_count: None,
        faults: None,
        gate: Some(gate),
    };
    let with = RunRecord {
        run: 0,
        config: 0,
        replicate: 0,
        seed: 1000,
        labels: vec!["cbf-robust".into()],
        status: Status::Ok,
        error: String::new(),
        metrics: Some(m.clone()),
        wall_clock_s: 1.5,
    };
    let without = RunRecord {
        metrics: Some(Metrics { gate: None, ..m }),
        ..with.clone()
    };
    for &(limit, messages_failures, gate) in &OPTIONAL_BLOCKS {
        let cols = FaultColumns {
            limit,
            messages_failures,
            gate,
        };
        let width = header_with_faults(&["method".into()], cols)
            .split(',')
            .count();
        for rec in [&with, &without] {
            let line = rec.to_line_with_faults(cols);
            assert_eq!(split(line.trim_end()).unwrap().len(), width, "{line}");
            let back = RunRecord::parse(line.trim_end(), 1).unwrap();
            let want = rec.metrics.as_ref().and_then(|m| m.gate).filter(|_| gate);
            assert_eq!(back.metrics.unwrap().gate, want, "{line}");
        }
    }
    assert!((gate.efficiency().unwrap() - 0.2125 / 0.3266).abs() < 1e-15);
}
