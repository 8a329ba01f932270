//! What every check of a run's input reports: a [`ValidationError`] naming the key path, and
//! the size limits those checks share.

/// The largest swarm accepted.
pub const MAX_ROBOTS: usize = 100_000_000;

/// A scenario value that breaks a rule.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key}: {reason}")]
pub struct ValidationError {
    /// Key path in the scenario file's terms, e.g. `robots.positions[3]`.
    pub key: String,
    /// What is wrong, and what is expected.
    pub reason: String,
}

impl ValidationError {
    /// An error at `key`.
    pub fn new(key: impl Into<String>, reason: impl Into<String>) -> Self {
        ValidationError {
            key: key.into(),
            reason: reason.into(),
        }
    }
}
