//! Reading a version-1 scenario file: a walk over the spanned TOML tree that checks every key
//! and type, remembers the line of every key path, and builds the [`ScenarioSpec`].

use crate::ScenarioSpec;
use crate::error::{Locations, ScenarioError};
use crate::reader::{self, Key, LineIndex, Value, entries};
use phaseswarm_core::obstacles::{Obstacle, ObstacleError};
use phaseswarm_core::params::ParamError;
use phaseswarm_core::scenario::{
    Integrator, LatticeKind, Method, Numerics, ObstacleCbf, Scenario, lattice,
};
use phaseswarm_core::{ModelParams, Vec2};
use std::ops::Range;
use std::path::Path;
use toml::de::{DeTable, DeValue};

mod faults;
mod sections;

/// The only file-format version this build reads.
pub const FORMAT_VERSION: u64 = 1;

const TOP_KEYS: &[&str] = &[
    "version",
    "name",
    "method",
    "integrator",
    "obstacle_cbf",
    "numerics",
    "seed",
    "duration",
    "stop_when_decided",
    "field",
    "obstacles",
    "robots",
    "leader",
    "target",
    "gate",
    "output",
    "params",
    "faults",
];

/// Names of the obstacle types, in the order the format documents them.
const OBSTACLE_TYPES: &[&str] = &["rect", "polygon", "circle", "segment"];

/// Parse a whole document (see the crate documentation for the format).
pub(crate) fn parse(text: &str, origin: &str) -> Result<ScenarioSpec, ScenarioError> {
    let lines = LineIndex::new(text);
    let doc = DeTable::parse(text).map_err(|e| {
        let mut reason = format!("invalid TOML: {}", e.message().trim_end());
        if let Some(span) = e.span() {
            let column = text[..span.start]
                .rsplit('\n')
                .next()
                .map_or(0, |l| l.chars().count())
                + 1;
            match text.get(span.clone()) {
                Some(at) if !at.is_empty() && at.len() <= 40 && !at.contains('\n') => {
                    reason.push_str(&format!(" (at `{at}`, column {column})"));
                }
                _ => reason.push_str(&format!(" (column {column})")),
            }
            // The parser reports where it noticed the problem, which for an unclosed bracket is
            // past the value: name the value and where it opens.
            if let Some((key, open)) = open_value_at(text, span.start) {
                let open_line = lines.line(&(open..open));
                reason.push_str(&format!(
                    "; the value of `{key}` opened on line {open_line} is not closed (a missing `]` or `}}`?)"
                ));
            }
        }
        ScenarioError {
            origin: origin.to_string(),
            key: None,
            line: e.span().map(|s| lines.line(&s)),
            reason,
        }
    })?;
    let mut r = Reader {
        base: reader::Reader { origin, lines },
        locs: Locations::default(),
    };
    r.document(doc.get_ref())
}

/// The key whose value is still open (inside `[` … `]` or `{` … `}`) at byte `pos` of `text`,
/// with the offset of its opening bracket; `None` at the top level. A light scan that knows
/// comments, basic and literal strings (single-line and multi-line) and table headers — enough
/// to name the value a syntax error is in.
pub(crate) fn open_value_at(text: &str, pos: usize) -> Option<(String, usize)> {
    let b = text.as_bytes();
    let pos = pos.min(b.len());
    let mut table = String::new();
    let mut depth = 0usize;
    let mut open: Option<(String, usize)> = None;
    let mut line_start = true;
    let mut i = 0;
    while i < pos {
        let c = b[i];
        match c {
            b'#' => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
                continue;
            }
            b'\n' => {
                line_start = true;
                i += 1;
                continue;
            }
            b'"' | b'\'' => {
                let triple = b.get(i..i + 3) == Some(&[c, c, c][..]);
                i += if triple { 3 } else { 1 };
                while i < b.len() {
                    if c == b'"' && b[i] == b'\\' {
                        i += 2;
                        continue;
                    }
                    if triple {
                        if b.get(i..i + 3) == Some(&[c, c, c][..]) {
                            i += 3;
                            break;
                        }
                    } else if b[i] == c || b[i] == b'\n' {
                        i += 1;
                        break;
                    }
                    i += 1;
                }
                line_start = false;
                continue;
            }
            b' ' | b'\t' | b'\r' => {
                i += 1;
                continue;
            }
            _ => {}
        }
        if depth == 0 && line_start {
            let rest = &text[i..];
            let line = rest.split('\n').next().unwrap_or("");
            if c == b'[' {
                // A table header: `[name]` or `[[name]]`.
                table = line
                    .trim_start_matches('[')
                    .split(']')
                    .next()
                    .unwrap_or("")
                    .trim()
                    .to_string();
                i += line.len();
                continue;
            }
            if let Some((k, _)) = line.split_once('=') {
                let key = k.trim().trim_matches('"').to_string();
                let full = if table.is_empty() {
                    key
                } else {
                    format!("{table}.{key}")
                };
                open = Some((full, i));
                i += k.len() + 1;
                line_start = false;
                continue;
            }
        }
        line_start = false;
        match c {
            b'[' | b'{' => {
                if depth == 0
                    && let Some((k, _)) = &open
                {
                    open = Some((k.clone(), i));
                }
                depth += 1;
            }
            b']' | b'}' => depth = depth.saturating_sub(1),
            _ => {}
        }
        i += 1;
    }
    if depth > 0 { open } else { None }
}

/// One table of the document, with its key path and where it starts.
struct Table<'t, 'i> {
    path: String,
    span: Range<usize>,
    entries: Vec<(&'t Key<'i>, &'t Value<'i>)>,
}

impl<'t, 'i> Table<'t, 'i> {
    fn get(&self, key: &str) -> Option<&'t Value<'i>> {
        self.entries
            .iter()
            .find(|(k, _)| k.get_ref() == key)
            .map(|(_, v)| *v)
    }
    fn key(&self, name: &str) -> String {
        join(&self.path, name)
    }
}

fn join(path: &str, name: &str) -> String {
    if path.is_empty() {
        name.to_string()
    } else {
        format!("{path}.{name}")
    }
}

/// The shared reader ([`crate::reader::Reader`]) plus the line of every key path seen.
struct Reader<'a> {
    base: reader::Reader<'a>,
    locs: Locations,
}

impl<'a> std::ops::Deref for Reader<'a> {
    type Target = reader::Reader<'a>;
    fn deref(&self) -> &reader::Reader<'a> {
        &self.base
    }
}

impl Reader<'_> {
    /// Check a table's keys against `allowed` and record the line of each key.
    fn checked_table<'t, 'i>(
        &mut self,
        path: &str,
        v: &'t Value<'i>,
        allowed: &[&str],
    ) -> Result<Table<'t, 'i>, ScenarioError> {
        let DeValue::Table(t) = v.get_ref() else {
            return Err(self.type_err(path, v, "a table"));
        };
        self.check_table(path, v.span(), t, allowed)
    }

    fn check_table<'t, 'i>(
        &mut self,
        path: &str,
        span: Range<usize>,
        t: &'t DeTable<'i>,
        allowed: &[&str],
    ) -> Result<Table<'t, 'i>, ScenarioError> {
        let entries = entries(t);
        for (k, _) in &entries {
            self.locs
                .insert(&join(path, k.get_ref()), self.line(&k.span()));
        }
        if let Some((k, _)) = entries
            .iter()
            .find(|(k, _)| !allowed.contains(&k.get_ref().as_ref()))
        {
            let name = k.get_ref();
            let place = if path.is_empty() {
                "at the top level".to_string()
            } else {
                format!("in `{path}`")
            };
            return Err(self.err(
                &join(path, name),
                &k.span(),
                format!(
                    "unknown key `{name}` {place} (allowed: {})",
                    allowed.join(", ")
                ),
            ));
        }
        Ok(Table {
            path: path.to_string(),
            span,
            entries,
        })
    }

    /// A key that must be present; `expected` says what it holds.
    fn required<'t, 'i>(
        &self,
        t: &Table<'t, 'i>,
        name: &str,
        expected: &str,
    ) -> Result<&'t Value<'i>, ScenarioError> {
        t.get(name).ok_or_else(|| {
            let reason = format!("missing required key: expected {expected}");
            if t.path.is_empty() {
                ScenarioError {
                    origin: self.origin.to_string(),
                    key: Some(name.to_string()),
                    line: None,
                    reason,
                }
            } else {
                self.err(&t.key(name), &t.span, reason)
            }
        })
    }

    fn count(&self, key: &str, v: &Value<'_>) -> Result<usize, ScenarioError> {
        let n = self.unsigned(key, v)?;
        usize::try_from(n).map_err(|_| self.err(key, &v.span(), format!("{n} is too large")))
    }

    /// A point `[x, y]`.
    fn point(&self, key: &str, v: &Value<'_>) -> Result<Vec2, ScenarioError> {
        const EXPECTED: &str = "a point [x, y] of two numbers";
        let DeValue::Array(a) = v.get_ref() else {
            return Err(self.type_err(key, v, EXPECTED));
        };
        if a.len() != 2 {
            return Err(self.type_err(key, v, EXPECTED));
        }
        let items: Vec<&Value<'_>> = a.iter().collect();
        Ok(Vec2::new(
            self.number(key, items[0])?,
            self.number(key, items[1])?,
        ))
    }

    /// A list of points `[[x, y], …]`; element `k` is the key path `key[k]`.
    fn points(&mut self, key: &str, v: &Value<'_>) -> Result<Vec<Vec2>, ScenarioError> {
        let DeValue::Array(a) = v.get_ref() else {
            return Err(self.type_err(key, v, "a list of points [[x, y], ...]"));
        };
        let mut out = Vec::with_capacity(a.len());
        for (k, item) in a.iter().enumerate() {
            let ik = format!("{key}[{k}]");
            self.locs.insert(&ik, self.line(&item.span()));
            out.push(self.point(&ik, item)?);
        }
        Ok(out)
    }

    fn document(&mut self, root: &DeTable<'_>) -> Result<ScenarioSpec, ScenarioError> {
        let top = Table {
            path: String::new(),
            span: 0..0,
            entries: entries(root),
        };
        // The version comes first: a file of another version may well have other keys.
        let v = self.required(
            &top,
            "version",
            &format!("`version = {FORMAT_VERSION}` at the top of the file"),
        )?;
        let version = self.unsigned("version", v).map_err(|mut e| {
            e.reason = format!("{} (this build reads version {FORMAT_VERSION})", e.reason);
            e
        })?;
        if version != FORMAT_VERSION {
            return Err(self.err(
                "version",
                &v.span(),
                format!(
                    "unsupported version {version} (this build reads version {FORMAT_VERSION})"
                ),
            ));
        }
        let top = self.check_table("", 0..0, root, TOP_KEYS)?;

        let name = match top.get("name") {
            Some(v) => self.string("name", v)?.to_string(),
            None => Path::new(self.origin).file_stem().map_or_else(
                || self.origin.to_string(),
                |s| s.to_string_lossy().into_owned(),
            ),
        };
        let methods: Vec<(&str, Method)> = Method::ALL.iter().map(|m| (m.name(), *m)).collect();
        let method = match top.get("method") {
            Some(v) => self.choice("method", v, "method", &methods)?,
            None => Method::CbfCos,
        };
        let integrator = match top.get("integrator") {
            Some(v) => self.choice(
                "integrator",
                v,
                "integrator",
                &[
                    (Integrator::Zoh.name(), Integrator::Zoh),
                    (Integrator::Euler.name(), Integrator::Euler),
                ],
            )?,
            None => Integrator::default(),
        };
        let obstacle_cbf = match top.get("obstacle_cbf") {
            Some(v) => self.choice(
                "obstacle_cbf",
                v,
                "obstacle CBF",
                &[
                    (ObstacleCbf::Surface.name(), ObstacleCbf::Surface),
                    (ObstacleCbf::FixedPoint.name(), ObstacleCbf::FixedPoint),
                ],
            )?,
            None => ObstacleCbf::default(),
        };
        let numerics = match top.get("numerics") {
            Some(v) => {
                let options = Numerics::ALL.map(|n| (n.name(), n));
                self.choice("numerics", v, "numerics", &options)?
            }
            None => Numerics::default(),
        };
        let seed = match top.get("seed") {
            Some(v) => self.unsigned("seed", v)?,
            None => 0,
        };
        let v = self.required(
            &top,
            "duration",
            "the simulated time in seconds, e.g. `duration = 200.0`",
        )?;
        let duration = self.number("duration", v)?;
        let stop_when_decided = match top.get("stop_when_decided") {
            Some(v) => self.boolean("stop_when_decided", v)?,
            None => false,
        };

        let (lo, hi, walls, obstacles, file_obstacles) = self.field_and_obstacles(&top)?;

        let (robots, jitter) = self.robots(&top)?;

        let (leader, waypoints, cruise_speed) = self.leader(&top, &robots)?;
        let (target, target_radius) = self.target(&top)?;
        let gate = self.gate(&top)?;

        // [output]
        let output_every = match top.get("output") {
            Some(v) => {
                let ot = self.checked_table("output", v, &["every"])?;
                match ot.get("every") {
                    Some(v) => self.count("output.every", v)?,
                    None => 10,
                }
            }
            None => 10,
        };

        let params = self.params(&top)?;
        let faults = self.faults(&top)?;

        let base = Scenario {
            name,
            params,
            method,
            integrator,
            obstacle_cbf,
            numerics,
            field: (lo, hi),
            obstacles,
            robots,
            leader,
            waypoints,
            cruise_speed,
            target,
            target_radius,
            gate,
            duration,
            seed,
            output_every,
            stop_when_decided,
            faults,
        };
        Ok(ScenarioSpec {
            base,
            jitter,
            origin: self.origin.to_string(),
            locations: std::mem::take(&mut self.locs),
            walls,
            file_obstacles,
        })
    }
}

#[cfg(test)]
pub(crate) mod tests {
    #[test]
    fn open_value_names_the_unclosed_key() {
        let t = "a = 1\n[robots]\npositions = [\n  [1, 2], # ] not here\n  [3, 4],\ns = \"[\"\n";
        let (k, at) = super::open_value_at(t, t.len()).unwrap();
        assert_eq!(k, "robots.positions");
        assert_eq!(&t[at..at + 1], "[");
        assert_eq!(super::open_value_at("x = [1, 2]\ny = 3\n", 17), None);
        assert_eq!(
            super::open_value_at("[t]\nk = { a = [1, \"]\" }\n", 20).map(|v| v.0),
            Some("t.k".to_string())
        );
    }

    use super::*;

    /// Read `x = …` through the same number reader the format uses.
    pub(crate) fn read_number(text: &str) -> f64 {
        let doc = DeTable::parse(text).unwrap();
        let r = Reader {
            base: reader::Reader::new(text, "t"),
            locs: Locations::default(),
        };
        let (_, v) = doc.get_ref().iter().next().unwrap();
        r.number("x", v).unwrap()
    }

    #[test]
    fn numbers_accept_integers_and_toml_floats() {
        assert_eq!(read_number("x = 200"), 200.0);
        assert_eq!(read_number("x = -3"), -3.0);
        assert_eq!(read_number("x = 0x10"), 16.0);
        assert_eq!(read_number("x = 1_000.5"), 1000.5);
        assert_eq!(read_number("x = 1e-7"), 1e-7);
        assert_eq!(read_number("x = +inf"), f64::INFINITY);
        assert_eq!(read_number("x = -inf"), f64::NEG_INFINITY);
        assert!(read_number("x = nan").is_nan());
    }

    #[test]
    fn walls_match_core() {
        let np = phaseswarm_core::scenario::narrow_passage();
        assert_eq!(
            phaseswarm_core::scenes::field_walls(np.field.0, np.field.1).to_vec(),
            np.obstacles[..4].to_vec()
        );
    }
}
