//! Fault models (issue 14): everything is off by default and, when off, changes no bit of any
//! output.

pub mod failures;
pub mod messages;
pub mod report;

pub use failures::{FailureFaults, FailureKind};
pub use messages::MessageFaults;
pub use report::FaultReport;
