//! The one error type of this crate, and where in a file a key path is.

use std::collections::HashMap;
use std::fmt;

/// Why a scenario file could not be read, parsed or validated.
///
/// Displayed as `{origin}:{line}: {key}: {reason}`, leaving out the parts that are absent, e.g.
/// `scenarios/x.toml:12: robots.positions[3]: is 0.5000 m from robot 2, closer than the safety
/// distance r_s = 0.8`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScenarioError {
    /// Where the scenario came from: a file path, or a description such as `<in-memory>`.
    pub origin: String,
    /// Key path in the file's terms (`leader.index`, `obstacles[2]`, `params.r_s`), if the error
    /// concerns one key.
    pub key: Option<String>,
    /// 1-based line in the file, where known.
    pub line: Option<usize>,
    /// What is wrong, and what is expected.
    pub reason: String,
}

impl ScenarioError {
    /// An error without key or line (e.g. a file that cannot be read).
    pub fn new(origin: impl Into<String>, reason: impl Into<String>) -> Self {
        ScenarioError {
            origin: origin.into(),
            key: None,
            line: None,
            reason: reason.into(),
        }
    }
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.origin)?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        if let Some(key) = &self.key {
            write!(f, ": {key}")?;
        }
        write!(f, ": {}", self.reason)
    }
}

impl std::error::Error for ScenarioError {}

/// Line numbers of the key paths present in a file, e.g. `robots.positions[3]` → 14.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub(crate) struct Locations {
    lines: HashMap<String, usize>,
}

impl Locations {
    pub(crate) fn insert(&mut self, key: &str, line: usize) {
        self.lines.entry(key.to_string()).or_insert(line);
    }

    /// The line of `key`, or of the nearest enclosing key present in the file
    /// (`robots.positions[3]` → `robots.positions` → `robots`).
    pub(crate) fn find(&self, key: &str) -> Option<usize> {
        let mut k = key;
        loop {
            if let Some(&line) = self.lines.get(k) {
                return Some(line);
            }
            k = parent_key(k)?;
        }
    }
}

/// `a.b[3]` → `a.b`, `a.b` → `a`, `a` → none.
fn parent_key(key: &str) -> Option<&str> {
    if key.ends_with(']') {
        key.rfind('[').map(|i| &key[..i])
    } else {
        key.rfind(['.', '[']).map(|i| &key[..i])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_leaves_out_absent_parts() {
        let mut e = ScenarioError::new("a.toml", "bad");
        assert_eq!(e.to_string(), "a.toml: bad");
        e.key = Some("leader.index".into());
        assert_eq!(e.to_string(), "a.toml: leader.index: bad");
        e.line = Some(7);
        assert_eq!(e.to_string(), "a.toml:7: leader.index: bad");
        e.key = None;
        assert_eq!(e.to_string(), "a.toml:7: bad");
    }

    #[test]
    fn locations_fall_back_to_enclosing_keys() {
        let mut l = Locations::default();
        l.insert("robots", 3);
        l.insert("robots.positions", 4);
        l.insert("robots.positions[1]", 5);
        assert_eq!(l.find("robots.positions[1]"), Some(5));
        assert_eq!(l.find("robots.positions[7]"), Some(4));
        assert_eq!(l.find("robots.jitter"), Some(3));
        assert_eq!(l.find("leader.index"), None);
    }
}
