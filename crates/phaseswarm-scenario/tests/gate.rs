//! `[gate]` in a scenario file: read, written back, and its mistakes reported by key.

use phaseswarm_scenario::parse_spec;

const SHIPPED: &str = include_str!("../../../scenarios/narrow-passage.toml");

/// The shipped passage with its `[gate]` table replaced by `gate`.
fn with_gate(gate: &str) -> String {
    let start = SHIPPED
        .find("[gate]")
        .expect("the shipped passage has a gate");
    let end = start
        + SHIPPED[start..]
            .find("\n\n")
            .expect("a blank line after it");
    format!("{}{gate}{}", &SHIPPED[..start], &SHIPPED[end..])
}

#[test]
fn the_shipped_gate_is_read_and_written_back() {
    let spec = parse_spec(SHIPPED, "narrow-passage.toml").unwrap();
    let g = spec.base.gate.expect("a gate");
    assert_eq!((g.from.x, g.from.y, g.to.x, g.to.y), (8.5, 6.75, 8.5, 9.25));
    let text = phaseswarm_scenario::to_toml(&spec.base);
    let back = parse_spec(&text, "written.toml").unwrap();
    assert_eq!(back.base.gate, spec.base.gate);
    let none = parse_spec(&with_gate(""), "t.toml").unwrap();
    assert_eq!(none.base.gate, None);
    assert!(!phaseswarm_scenario::to_toml(&none.base).contains("[gate]"));
}

#[test]
fn gate_mistakes_name_their_key() {
    for (gate, key) in [
        ("[gate]\nfrom = [8.5, 6.75]\nto = [8.5, 6.75]", "gate.to"),
        ("[gate]\nfrom = [8.5, 6.75]", "gate"),
        ("[gate]\nfrom = [8.5, 6.75]\nto = [8.5]", "gate.to"),
        (
            "[gate]\nfrom = [8.5, 6.75]\nto = [8.5, 9.25]\nwidth = 2",
            "gate",
        ),
        ("gate = 3", "gate"),
    ] {
        let e = phaseswarm_scenario::parse_spec(&with_gate(gate), "t.toml")
            .and_then(|s| s.resolve())
            .expect_err(gate)
            .to_string();
        assert!(e.contains(key), "{gate}: {e}");
    }
}
