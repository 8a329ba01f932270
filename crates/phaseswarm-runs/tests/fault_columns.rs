//! The fault columns of `runs.csv` are the fault models' own record columns, in the order of
//! `[faults]`: failures, then messages, then the phase columns any of them fills.

use phaseswarm_core::faults::report::PHASE_COLUMNS;
use phaseswarm_core::faults::{FailureFaults, FaultModel, MessageFaults};
use phaseswarm_runs::sweep::records::MESSAGE_FAILURE_TAIL;

#[test]
fn the_csv_columns_are_the_models_columns() {
    let models: Vec<&str> = FailureFaults::COLUMNS
        .iter()
        .chain(MessageFaults::COLUMNS)
        .chain(PHASE_COLUMNS)
        .copied()
        .collect();
    let n = MESSAGE_FAILURE_TAIL.len();
    assert_eq!(MESSAGE_FAILURE_TAIL[0], "success_rule");
    assert_eq!(MESSAGE_FAILURE_TAIL[1..n - 1], models[..]);
    assert_eq!(MESSAGE_FAILURE_TAIL[n - 1], "failure_cause");
}
