//! The one line-tracking TOML reader of every input file (scenario files, sweep files, tune
//! files): offsets → lines ([`LineIndex`]), how a value is named in messages ([`describe`]),
//! entries in document order ([`entries`]) and typed getters whose errors name the file, the
//! line and the key ([`Reader`]).

use crate::ScenarioError;
use std::ops::Range;
use toml::Spanned;
use toml::de::{DeString, DeTable, DeValue};

/// A value of a parsed document, with its byte span.
pub type Value<'i> = Spanned<DeValue<'i>>;
/// A key of a parsed document, with its byte span.
pub type Key<'i> = Spanned<DeString<'i>>;

/// Byte offsets of the starts of the lines of a text, for offset → line.
#[derive(Debug, Clone)]
pub struct LineIndex {
    starts: Vec<usize>,
}

impl LineIndex {
    /// The line starts of `text`.
    pub fn new(text: &str) -> Self {
        let starts = std::iter::once(0)
            .chain(text.match_indices('\n').map(|(i, _)| i + 1))
            .collect();
        LineIndex { starts }
    }

    /// 1-based line of the byte at `span.start`.
    pub fn line(&self, span: &Range<usize>) -> usize {
        self.starts.partition_point(|&s| s <= span.start).max(1)
    }
}

/// How a value is described in "expected …, found …" messages.
pub fn describe(v: &DeValue<'_>) -> String {
    match v {
        DeValue::String(s) => format!("string {s:?}"),
        DeValue::Integer(i) => format!("integer {i}"),
        DeValue::Float(f) => format!("float {f}"),
        DeValue::Boolean(b) => format!("boolean {b}"),
        DeValue::Datetime(d) => format!("datetime {d}"),
        DeValue::Array(a) => format!(
            "an array of {} value{}",
            a.len(),
            if a.len() == 1 { "" } else { "s" }
        ),
        DeValue::Table(_) => "a table".to_string(),
    }
}

/// Entries in document order (the parsed map is sorted by key).
pub fn entries<'t, 'i>(t: &'t DeTable<'i>) -> Vec<(&'t Key<'i>, &'t Value<'i>)> {
    let mut v: Vec<_> = t.iter().collect();
    v.sort_by_key(|(k, _)| k.span().start);
    v
}

/// Typed getters over one document; every error names `origin`, the line and the key.
#[derive(Debug, Clone)]
pub struct Reader<'a> {
    /// Where the text came from (a path, or a description), the start of every message.
    pub origin: &'a str,
    /// The document's line starts.
    pub lines: LineIndex,
}

impl<'a> Reader<'a> {
    /// A reader of `text`, named `origin` in errors.
    pub fn new(text: &str, origin: &'a str) -> Self {
        Reader {
            origin,
            lines: LineIndex::new(text),
        }
    }

    /// 1-based line of `span`.
    pub fn line(&self, span: &Range<usize>) -> usize {
        self.lines.line(span)
    }

    /// An error at `span` about `key`.
    pub fn err(&self, key: &str, span: &Range<usize>, reason: impl Into<String>) -> ScenarioError {
        ScenarioError {
            origin: self.origin.to_string(),
            key: Some(key.to_string()),
            line: Some(self.line(span)),
            reason: reason.into(),
        }
    }

    /// An error about a top-level `key` that has no line (e.g. a missing key).
    pub fn top_err(&self, key: &str, reason: impl Into<String>) -> ScenarioError {
        ScenarioError {
            origin: self.origin.to_string(),
            key: Some(key.to_string()),
            line: None,
            reason: reason.into(),
        }
    }

    /// `expected {expected}, found {what v is}`.
    pub fn type_err(&self, key: &str, v: &Value<'_>, expected: &str) -> ScenarioError {
        self.err(
            key,
            &v.span(),
            format!("expected {expected}, found {}", describe(v.get_ref())),
        )
    }

    /// An integer of any size TOML allows.
    pub fn integer(&self, key: &str, v: &Value<'_>) -> Result<i128, ScenarioError> {
        let DeValue::Integer(i) = v.get_ref() else {
            return Err(self.type_err(key, v, "an integer"));
        };
        i128::from_str_radix(i.as_str(), i.radix())
            .map_err(|_| self.err(key, &v.span(), format!("the integer {i} is out of range")))
    }

    /// A number: a float or an integer (infinities and NaN pass; see [`Reader::finite_number`]).
    pub fn number(&self, key: &str, v: &Value<'_>) -> Result<f64, ScenarioError> {
        match v.get_ref() {
            DeValue::Float(f) => f
                .as_str()
                .parse::<f64>()
                .map_err(|_| self.err(key, &v.span(), format!("cannot read the float {f}"))),
            DeValue::Integer(_) => self.integer(key, v).map(|n| n as f64),
            _ => Err(self.type_err(key, v, "a number")),
        }
    }

    /// A finite number.
    pub fn finite_number(&self, key: &str, v: &Value<'_>) -> Result<f64, ScenarioError> {
        let x = self.number(key, v)?;
        if !x.is_finite() {
            return Err(self.err(key, &v.span(), format!("must be a finite number, got {x}")));
        }
        Ok(x)
    }

    /// A non-negative integer that fits in a `u64`.
    pub fn unsigned(&self, key: &str, v: &Value<'_>) -> Result<u64, ScenarioError> {
        let DeValue::Integer(i) = v.get_ref() else {
            return Err(self.type_err(key, v, "a non-negative integer"));
        };
        let n = self.integer(key, v)?;
        if n < 0 {
            return Err(self.err(
                key,
                &v.span(),
                format!("must be a non-negative integer, got {i}"),
            ));
        }
        u64::try_from(n).map_err(|_| {
            self.err(
                key,
                &v.span(),
                format!("{i} is too large (at most {})", u64::MAX),
            )
        })
    }

    /// A string.
    pub fn string<'t>(&self, key: &str, v: &'t Value<'_>) -> Result<&'t str, ScenarioError> {
        match v.get_ref() {
            DeValue::String(s) => Ok(s.as_ref()),
            _ => Err(self.type_err(key, v, "a string")),
        }
    }

    /// `true` or `false`.
    pub fn boolean(&self, key: &str, v: &Value<'_>) -> Result<bool, ScenarioError> {
        match v.get_ref() {
            DeValue::Boolean(b) => Ok(*b),
            _ => Err(self.type_err(key, v, "true or false")),
        }
    }

    /// A string naming one of `options`; `what` names the kind of value in the message
    /// (`unknown method "x" (expected one of: …)`).
    pub fn choice<T: Copy>(
        &self,
        key: &str,
        v: &Value<'_>,
        what: &str,
        options: &[(&str, T)],
    ) -> Result<T, ScenarioError> {
        let s = self.string(key, v)?;
        options
            .iter()
            .find(|(n, _)| *n == s)
            .map(|(_, t)| *t)
            .ok_or_else(|| {
                let names: Vec<&str> = options.iter().map(|(n, _)| *n).collect();
                self.err(
                    key,
                    &v.span(),
                    format!(
                        "unknown {what} {s:?} (expected one of: {})",
                        names.join(", ")
                    ),
                )
            })
    }

    /// The entries of a table value, in document order.
    pub fn table<'t, 'i>(
        &self,
        key: &str,
        v: &'t Value<'i>,
    ) -> Result<Vec<(&'t Key<'i>, &'t Value<'i>)>, ScenarioError> {
        match v.get_ref() {
            DeValue::Table(t) => Ok(entries(t)),
            _ => Err(self.type_err(key, v, "a table")),
        }
    }
}

/// A parsed document whose top-level keys were checked, the start of sweep and tune files.
pub struct Document<'a> {
    /// The reader of the document's text.
    pub reader: Reader<'a>,
    doc: Spanned<DeTable<'a>>,
}

impl<'a> Document<'a> {
    /// Parse `text` (named `origin` in errors) and check that every top-level key is in
    /// `allowed`.
    pub fn parse(text: &'a str, origin: &'a str, allowed: &[&str]) -> Result<Self, ScenarioError> {
        let reader = Reader::new(text, origin);
        let doc = DeTable::parse(text).map_err(|e| ScenarioError {
            origin: origin.to_string(),
            line: e.span().map(|s| reader.line(&s)),
            key: None,
            reason: format!("invalid TOML: {}", e.message().trim_end()),
        })?;
        for (k, _) in entries(doc.get_ref()) {
            let name = k.get_ref().as_ref();
            if !allowed.contains(&name) {
                return Err(reader.err(
                    name,
                    &k.span(),
                    format!(
                        "unknown key `{name}` at the top level (allowed: {})",
                        allowed.join(", ")
                    ),
                ));
            }
        }
        Ok(Document { reader, doc })
    }

    /// The value of the top-level key `name`.
    pub fn get(&self, name: &str) -> Option<&Value<'a>> {
        self.doc.get_ref().get(name)
    }

    /// `version = N`, required, which must be `expected`; `kind` names the file kind
    /// (`this build reads sweep files of version 1, not 2`).
    pub fn version(&self, kind: &str, expected: u64) -> Result<u64, ScenarioError> {
        let r = &self.reader;
        let version = self.get("version").ok_or_else(|| {
            r.top_err(
                "version",
                format!("missing required key: expected `version = {expected}`"),
            )
        })?;
        let v = r.unsigned("version", version)?;
        if v != expected {
            return Err(r.err(
                "version",
                &version.span(),
                format!("this build reads {kind} files of version {expected}, not {v}"),
            ));
        }
        Ok(v)
    }

    /// `name = "…"`, not blank; by default the file stem of the origin, else `fallback`.
    pub fn name(&self, fallback: &str) -> Result<String, ScenarioError> {
        Ok(match self.get("name") {
            Some(v) => {
                let s = self.reader.string("name", v)?;
                if s.trim().is_empty() {
                    return Err(self.reader.err("name", &v.span(), "must not be empty"));
                }
                s.to_string()
            }
            None => std::path::Path::new(self.reader.origin)
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| fallback.into()),
        })
    }

    /// An optional string.
    pub fn optional_string(&self, name: &str) -> Result<Option<String>, ScenarioError> {
        self.get(name)
            .map(|v| self.reader.string(name, v).map(str::to_string))
            .transpose()
    }

    /// An optional non-negative integer, `default` when absent.
    pub fn unsigned_or(&self, name: &str, default: u64) -> Result<u64, ScenarioError> {
        Ok(self
            .get(name)
            .map(|v| self.reader.unsigned(name, v))
            .transpose()?
            .unwrap_or(default))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_index() {
        let ix = LineIndex::new("a\nbc\n\nd");
        assert_eq!(ix.line(&(0..1)), 1);
        assert_eq!(ix.line(&(1..2)), 1);
        assert_eq!(ix.line(&(2..3)), 2);
        assert_eq!(ix.line(&(5..6)), 3);
        assert_eq!(ix.line(&(6..7)), 4);
    }

    #[test]
    fn unknown_top_keys_and_versions_are_named() {
        let e = Document::parse("version = 1\nfoo = 2\n", "f.toml", &["version"])
            .err()
            .unwrap();
        assert_eq!(
            e.to_string(),
            "f.toml:2: foo: unknown key `foo` at the top level (allowed: version)"
        );
        let d = Document::parse("version = 2\n", "f.toml", &["version"]).unwrap();
        assert_eq!(
            d.version("sweep", 1).unwrap_err().to_string(),
            "f.toml:1: version: this build reads sweep files of version 1, not 2"
        );
        assert_eq!(d.name("x").unwrap(), "f");
    }
}
