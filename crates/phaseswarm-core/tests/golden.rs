//! Golden results: the run metrics of each method on the exact narrow passage and two jittered
//! seeds, pinned bit for bit. Any change to the numerics shows up here and must be explained.
//!
//! Re-bless after a reviewed change with `PHASESWARM_BLESS=1 cargo test -p phaseswarm-core --test golden`.

use phaseswarm_core::scenario::narrow_passage;
use phaseswarm_core::{Method, Simulation};
use std::fmt::Write as _;

const GOLDEN: &str = "tests/golden/narrow_passage.txt";

fn current() -> String {
    let mut out = String::new();
    for m in [Method::Forces, Method::Cbf, Method::CbfCos] {
        for seed in [None, Some(1u64), Some(2)] {
            let mut s = narrow_passage();
            s.method = m;
            if let Some(seed) = seed {
                s = s.jittered(0.1, seed).unwrap();
            }
            let metrics = Simulation::new(&s).unwrap().run(&mut ());
            let label = seed.map_or("exact".to_string(), |s| format!("seed {s}"));
            writeln!(out, "{m} {label}: {metrics:?}").unwrap();
        }
    }
    out
}

#[test]
fn narrow_passage_metrics_are_unchanged() {
    let now = current();
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(GOLDEN);
    if std::env::var_os("PHASESWARM_BLESS").is_some() {
        std::fs::write(&path, &now).unwrap();
        return;
    }
    let golden =
        std::fs::read_to_string(&path).expect("golden file (bless with PHASESWARM_BLESS=1)");
    for (g, n) in golden.lines().zip(now.lines()) {
        assert_eq!(g, n, "golden mismatch");
    }
    assert_eq!(golden.lines().count(), now.lines().count());
}
