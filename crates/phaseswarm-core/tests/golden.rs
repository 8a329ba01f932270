//! Golden results: the run metrics of each method on the exact narrow passage and two jittered
//! seeds, pinned bit for bit. Any change to the numerics shows up here and must be explained.
//!
//! The golden file holds one `Debug` line per run (`LABEL: RunMetrics { … }`); the test parses
//! it back into values and compares every field with the current run: floats bit for bit
//! (Rust prints the shortest digits that parse back to the same `f64`), counts and outcomes
//! exactly, and names the field that differs.
//!
//! Re-bless after a reviewed change with `PHASESWARM_BLESS=1 cargo test -p phaseswarm-core --test golden`.

use phaseswarm_core::metrics::{Extremum, Termination};
use phaseswarm_core::scenario::narrow_passage;
use phaseswarm_core::{Method, RunMetrics, Simulation};
use std::fmt::Write as _;

const GOLDEN: &str = "tests/golden/narrow_passage.txt";

/// The runs, labelled as in the golden file.
fn current() -> Vec<(String, RunMetrics)> {
    let mut out = Vec::new();
    for m in [Method::Forces, Method::Cbf, Method::CbfCos] {
        for seed in [None, Some(1u64), Some(2)] {
            let mut s = narrow_passage();
            s.method = m;
            if let Some(seed) = seed {
                s = s.jittered(0.1, seed).unwrap();
            }
            let metrics = Simulation::new(&s).unwrap().run(&mut ());
            let label = seed.map_or("exact".to_string(), |s| format!("seed {s}"));
            out.push((format!("{m} {label}"), metrics));
        }
    }
    out
}

/// A parsed `Debug` value: `Name { key: value, … }`, `Name(value)`, a number or a bare name.
#[derive(Debug, Clone, PartialEq)]
enum Value {
    Struct(String, Vec<(String, Value)>),
    Tuple(String, Box<Value>),
    Number(String),
    Word(String),
}

/// A tiny parser of the `Debug` output of plain structs and enums.
struct Parser<'a> {
    rest: &'a str,
}

impl<'a> Parser<'a> {
    fn skip_ws(&mut self) {
        self.rest = self.rest.trim_start();
    }
    fn eat(&mut self, c: char) -> bool {
        self.skip_ws();
        if let Some(r) = self.rest.strip_prefix(c) {
            self.rest = r;
            true
        } else {
            false
        }
    }
    fn expect(&mut self, c: char) {
        assert!(
            self.eat(c),
            "golden file: expected {c:?} at {:?}",
            self.rest
        );
    }
    fn token(&mut self) -> &'a str {
        self.skip_ws();
        let end = self
            .rest
            .find(|c: char| !(c.is_alphanumeric() || "_.-+".contains(c)))
            .unwrap_or(self.rest.len());
        let (t, r) = self.rest.split_at(end);
        assert!(
            !t.is_empty(),
            "golden file: expected a value at {:?}",
            self.rest
        );
        self.rest = r;
        t
    }
    fn value(&mut self) -> Value {
        let t = self.token();
        if t.starts_with(|c: char| c.is_ascii_digit() || c == '-' || c == '+') || t == "inf" {
            return Value::Number(t.to_string());
        }
        if self.eat('{') {
            let mut fields = Vec::new();
            while !self.eat('}') {
                let key = self.token().to_string();
                self.expect(':');
                fields.push((key, self.value()));
                self.eat(',');
            }
            return Value::Struct(t.to_string(), fields);
        }
        if self.eat('(') {
            let inner = self.value();
            self.expect(')');
            return Value::Tuple(t.to_string(), Box::new(inner));
        }
        Value::Word(t.to_string())
    }
}

/// The fields of a parsed struct by name.
fn field<'v>(v: &'v Value, name: &str) -> &'v Value {
    match v {
        Value::Struct(_, fields) => fields
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v)
            .unwrap_or_else(|| panic!("golden file: no field {name} in {v:?}")),
        _ => panic!("golden file: {v:?} is not a struct"),
    }
}

fn number<T: std::str::FromStr>(v: &Value) -> T {
    match v {
        Value::Number(s) => s
            .parse()
            .unwrap_or_else(|_| panic!("golden file: bad number {s}")),
        _ => panic!("golden file: {v:?} is not a number"),
    }
}

/// Compare one float bit for bit.
fn check_f64(run: &str, what: &str, golden: &Value, now: f64) {
    let g: f64 = number(golden);
    assert_eq!(
        g.to_bits(),
        now.to_bits(),
        "{run}: {what} is {now:?}, golden {g:?}"
    );
}

fn check_option(run: &str, what: &str, golden: &Value, now: Option<f64>) {
    match (golden, now) {
        (Value::Word(w), None) if w == "None" => {}
        (Value::Tuple(w, inner), Some(x)) if w == "Some" => check_f64(run, what, inner, x),
        _ => panic!("{run}: {what} is {now:?}, golden {golden:?}"),
    }
}

fn check_extremum(run: &str, what: &str, golden: &Value, now: &Extremum) {
    check_f64(
        run,
        &format!("{what}.value"),
        field(golden, "value"),
        now.value,
    );
    check_f64(run, &format!("{what}.t"), field(golden, "t"), now.t);
}

/// Every field of `now` against the parsed golden `g`.
fn check_metrics(run: &str, g: &Value, now: &RunMetrics) {
    let f = |name| field(g, name);
    check_extremum(
        run,
        "min_pair_distance",
        f("min_pair_distance"),
        &now.min_pair_distance,
    );
    check_extremum(
        run,
        "min_obstacle_clearance",
        f("min_obstacle_clearance"),
        &now.min_obstacle_clearance,
    );
    check_option(run, "success_time", f("success_time"), now.success_time);
    check_option(run, "stall_time", f("stall_time"), now.stall_time);
    check_f64(
        run,
        "final_center_distance",
        f("final_center_distance"),
        now.final_center_distance,
    );
    assert_eq!(
        number::<u64>(f("qp_relaxed_count")),
        now.qp_relaxed_count,
        "{run}: qp_relaxed_count"
    );
    check_f64(
        run,
        "max_relaxation",
        f("max_relaxation"),
        now.max_relaxation,
    );
    assert_eq!(number::<usize>(f("steps")), now.steps, "{run}: steps");
    match (f("termination"), &now.termination) {
        (Value::Word(w), Termination::Completed) if w == "Completed" => {}
        (t @ Value::Struct(w, _), Termination::NonFinite { t: time, robot })
            if w == "NonFinite" =>
        {
            check_f64(run, "termination.t", field(t, "t"), *time);
            assert_eq!(number::<usize>(field(t, "robot")), *robot, "{run}: robot");
        }
        (g, n) => panic!("{run}: termination is {n:?}, golden {g:?}"),
    }
}

/// The golden file's runs: label and parsed metrics.
fn parse_golden(text: &str) -> Vec<(String, Value)> {
    text.lines()
        .map(|line| {
            let (label, rest) = line
                .split_once(": ")
                .unwrap_or_else(|| panic!("golden file: bad line {line:?}"));
            let mut p = Parser { rest };
            let v = p.value();
            assert!(
                p.rest.trim().is_empty(),
                "golden file: trailing {:?}",
                p.rest
            );
            (label.to_string(), v)
        })
        .collect()
}

#[test]
fn narrow_passage_metrics_are_unchanged() {
    let now = current();
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(GOLDEN);
    if std::env::var_os("PHASESWARM_BLESS").is_some() {
        let mut text = String::new();
        for (label, m) in &now {
            writeln!(text, "{label}: {m:?}").unwrap();
        }
        std::fs::write(&path, &text).unwrap();
        return;
    }
    let text = std::fs::read_to_string(&path).expect("golden file (bless with PHASESWARM_BLESS=1)");
    let golden = parse_golden(&text);
    assert_eq!(golden.len(), now.len(), "number of runs");
    for ((label, g), (run, m)) in golden.iter().zip(&now) {
        assert_eq!(label, run, "run order");
        assert!(
            matches!(g, Value::Struct(n, _) if n == "RunMetrics"),
            "{label}: {g:?}"
        );
        check_metrics(run, g, m);
    }
}

/// The parser reads back what `Debug` writes, including the non-finite termination.
#[test]
fn the_golden_parser_reads_debug_output() {
    let m = RunMetrics {
        min_pair_distance: Extremum {
            value: 0.1 + 0.2,
            t: 1e-7,
        },
        min_obstacle_clearance: Extremum {
            value: f64::INFINITY,
            t: 0.0,
        },
        success_time: Some(62.52),
        stall_time: None,
        final_center_distance: -3.5e300,
        qp_relaxed_count: 17,
        max_relaxation: 5e-324,
        input_limited_count: 0,
        limit_relaxed_count: 0,
        steps: 42,
        termination: Termination::NonFinite { t: 0.84, robot: 3 },
    };
    let text = format!("x: {m:?}\n");
    let golden = parse_golden(&text);
    check_metrics("x", &golden[0].1, &m);
    // And a changed value is caught.
    let mut other = m.clone();
    other.min_pair_distance.value = f64::from_bits((0.1f64 + 0.2).to_bits() + 1);
    let caught = std::panic::catch_unwind(|| check_metrics("x", &golden[0].1, &other));
    assert!(caught.is_err(), "a one-ulp change must fail");
}
