//! Writing a resolved [`Scenario`] back as a version-1 file.

use crate::parse::FORMAT_VERSION;
use phaseswarm_core::faults::Faults;
use phaseswarm_core::obstacles::Obstacle;
use phaseswarm_core::{ModelParams, Scenario, Vec2};
use std::fmt::Write as _;

/// The resolved scenario `s` as a version-1 scenario file: explicit robot positions,
/// `jitter = 0.0`, `walls = false` with every obstacle (the field walls included) listed in
/// `[[obstacles]]`, every model parameter listed in `[params]`, `numerics` unless it is the
/// default `exact`, and the `[faults.*]` tables that are not at their defaults.
///
/// Parsing the result and resolving it gives back exactly `s` (floats are written in Rust's
/// shortest round-trip form), provided `s` is valid; an invalid `s` is written all the same, and
/// reading it back reports what is wrong.
pub fn to_toml(s: &Scenario) -> String {
    let mut o = String::new();
    // `write!` into a String cannot fail.
    macro_rules! w {
        ($($t:tt)*) => { let _ = writeln!(o, $($t)*); };
    }
    w!("# A resolved phaseswarm scenario: every value explicit (robot positions after any jitter,");
    w!(
        "# field walls as obstacles, all model parameters). Format: phaseswarm-scenario crate docs."
    );
    w!("version = {FORMAT_VERSION}");
    w!("name = {}", toml_string(&s.name));
    w!("method = {}", toml_string(s.method.name()));
    w!("integrator = {}", toml_string(s.integrator.name()));
    w!("obstacle_cbf = {}", toml_string(s.obstacle_cbf.name()));
    if !s.numerics.is_default() {
        // Only when not the default, so that the files of default runs stay as they were.
        w!("numerics = {}", toml_string(s.numerics.name()));
    }
    w!("seed = {}", s.seed);
    w!("duration = {}", toml_float(s.duration));
    if s.stop_when_decided {
        // Only when on, so that the files of default runs stay as they were.
        w!("stop_when_decided = true");
    }
    w!();
    w!("[field]");
    w!("min = {}", point(s.field.0));
    w!("max = {}", point(s.field.1));
    w!("walls = false");
    for (k, ob) in s.obstacles.iter().enumerate() {
        w!();
        w!("[[obstacles]] # {k}");
        match ob {
            Obstacle::Rect { min, max } => {
                w!("type = \"rect\"");
                w!("min = {}", point(*min));
                w!("max = {}", point(*max));
            }
            Obstacle::Polygon { vertices } => {
                w!("type = \"polygon\"");
                w!("vertices = {}", points_inline(vertices));
            }
            Obstacle::Circle { center, radius } => {
                w!("type = \"circle\"");
                w!("center = {}", point(*center));
                w!("radius = {}", toml_float(*radius));
            }
            Obstacle::Segment { a, b } => {
                w!("type = \"segment\"");
                w!("a = {}", point(*a));
                w!("b = {}", point(*b));
            }
        }
    }
    w!();
    w!("[robots]");
    w!("positions = [");
    for (k, x) in s.robots.iter().enumerate() {
        let role = if k == s.leader { " (leader)" } else { "" };
        w!("    {}, # {k}{role}", point(*x));
    }
    w!("]");
    w!("jitter = 0.0");
    w!();
    w!("[leader]");
    w!("index = {}", s.leader);
    w!("waypoints = {}", points_inline(&s.waypoints));
    w!("cruise_speed = {}", toml_float(s.cruise_speed));
    w!();
    w!("[target]");
    w!("point = {}", point(s.target));
    w!("radius = {}", toml_float(s.target_radius));
    w!();
    if let Some(g) = &s.gate {
        w!("[gate]");
        w!("from = {}", point(g.from));
        w!("to = {}", point(g.to));
        w!();
    }
    w!("[output]");
    w!("every = {}", s.output_every);
    w!();
    w!("[params]");
    for info in ModelParams::INFO {
        let v = s.params.get(info.name).expect("INFO names are parameters");
        let note = format!("{}, {}", info.unit, info.equation).replace(['\n', '\r'], " ");
        w!("{} = {} # {note}", info.name, toml_float(v));
    }
    faults(&mut o, &s.faults);
    o
}

/// The non-default `[faults.*]` tables (nothing when every fault is at its default).
fn faults(o: &mut String, f: &Faults) {
    let d = Faults::default();
    if f.noise != d.noise {
        let n = &f.noise;
        let _ = writeln!(o, "\n[faults.noise]");
        let _ = writeln!(o, "model = {}", toml_string(n.model.name()));
        let _ = writeln!(o, "position = {}", toml_float(n.position));
        let _ = writeln!(o, "velocity = {}", toml_float(n.velocity));
        let _ = writeln!(o, "obstacle = {}", toml_float(n.obstacle));
        let _ = writeln!(o, "margin = {}", n.margin);
    }
    if f.input_limit != d.input_limit {
        let l = &f.input_limit;
        let _ = writeln!(o, "\n[faults.input_limit]");
        if l.is_on() {
            let _ = writeln!(o, "u_max = {}", toml_float(l.u_max));
        }
        let _ = writeln!(o, "shape = {}", toml_string(l.shape.name()));
        let _ = writeln!(o, "sides = {}", l.sides);
    }
    if f.messages != d.messages {
        let m = &f.messages;
        let _ = writeln!(o, "\n[faults.messages]");
        let _ = writeln!(o, "loss = {}", toml_float(m.loss));
        let _ = writeln!(o, "delay = {}", m.delay);
        let _ = writeln!(o, "timeout = {}", m.timeout);
        if let Some(p) = m.predict {
            let _ = writeln!(o, "predict = {p}");
        }
    }
    if f.failures != d.failures {
        let x = &f.failures;
        let _ = writeln!(o, "\n[faults.failures]");
        let _ = writeln!(o, "mode = {}", toml_string(x.mode.name()));
        if let Some(t) = x.time {
            let _ = writeln!(o, "time = {}", toml_float(t));
        }
        if x.count > 0 {
            let _ = writeln!(o, "count = {}", x.count);
        }
        if !x.robots.is_empty() {
            let list: Vec<String> = x.robots.iter().map(|j| j.to_string()).collect();
            let _ = writeln!(o, "robots = [{}]", list.join(", "));
        }
        let _ = writeln!(o, "leader = {}", x.leader);
        let _ = writeln!(o, "rate = {}", toml_float(x.rate));
    }
    // A profile is written as the values it resolved to (explicit keys included).
    if f.actuation != d.actuation {
        let a = &f.actuation;
        let range = |r: [f64; 2]| format!("[{}, {}]", toml_float(r[0]), toml_float(r[1]));
        let _ = writeln!(o, "\n[faults.actuation]");
        let _ = writeln!(o, "disturbance = {}", toml_float(a.disturbance));
        let _ = writeln!(o, "mass_scale = {}", range(a.mass_scale));
        let _ = writeln!(o, "damping_scale = {}", range(a.damping_scale));
        let _ = writeln!(o, "margin = {}", a.margin);
    }
}

/// A TOML float that reads back as exactly `x`.
pub fn toml_float(x: f64) -> String {
    if x.is_nan() {
        "nan".to_string()
    } else if x.is_infinite() {
        if x > 0.0 {
            "inf".to_string()
        } else {
            "-inf".to_string()
        }
    } else {
        // Debug formatting is the shortest string that round-trips, always with a `.` or an
        // exponent (`200.0`, `0.1`, `1e-7`), which is valid TOML float syntax.
        format!("{x:?}")
    }
}

fn point(p: Vec2) -> String {
    format!("[{}, {}]", toml_float(p.x), toml_float(p.y))
}

fn points_inline(ps: &[Vec2]) -> String {
    let items: Vec<String> = ps.iter().map(|p| point(*p)).collect();
    format!("[{}]", items.join(", "))
}

/// A TOML basic string (quoted and escaped).
pub fn toml_string(s: &str) -> String {
    let mut o = String::with_capacity(s.len() + 2);
    o.push('"');
    for c in s.chars() {
        match c {
            '"' => o.push_str("\\\""),
            '\\' => o.push_str("\\\\"),
            '\n' => o.push_str("\\n"),
            '\t' => o.push_str("\\t"),
            '\r' => o.push_str("\\r"),
            c if c.is_control() => {
                let _ = write!(o, "\\u{:04X}", c as u32);
            }
            c => o.push(c),
        }
    }
    o.push('"');
    o
}

#[cfg(test)]
mod tests {
    use super::*;
    use toml::de::{DeTable, DeValue};

    fn read_string(text: &str) -> String {
        let doc = DeTable::parse(text).unwrap();
        let (_, v) = doc.get_ref().iter().next().unwrap();
        match v.get_ref() {
            DeValue::String(s) => s.to_string(),
            other => panic!("not a string: {other:?}"),
        }
    }

    #[test]
    fn floats_round_trip_bit_exactly() {
        let mut specials = vec![
            0.0,
            -0.0,
            0.1,
            0.1 + 0.2,
            1e-7,
            1e15,
            1e16,
            1e300,
            5e-324,
            f64::MAX,
            f64::MIN_POSITIVE,
        ];
        specials.extend([
            f64::INFINITY,
            f64::NEG_INFINITY,
            3.133975,
            2.0f64.sqrt(),
            -1.5e-300,
        ]);
        // A deterministic spread of bit patterns (xorshift).
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        for _ in 0..2000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let x = f64::from_bits(state);
            if x.is_finite() {
                specials.push(x);
            }
        }
        for x in specials {
            let text = format!("x = {}", toml_float(x));
            let y = crate::parse::tests::read_number(&text);
            assert_eq!(x.to_bits(), y.to_bits(), "{text}");
        }
        assert!(
            crate::parse::tests::read_number(&format!("x = {}", toml_float(f64::NAN))).is_nan()
        );
    }

    #[test]
    fn strings_round_trip() {
        for s in [
            "",
            "plain",
            "quote \" and \\ backslash",
            "tab\tnew\nline\r",
            "bell\u{7}del\u{7f}",
            "ünïcødé ✓",
        ] {
            assert_eq!(read_string(&format!("x = {}", toml_string(s))), s);
        }
    }
}
