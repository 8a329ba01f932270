//! Every sweep file shipped under `studies/` loads and plans: its scenario resolves, its axes and
//! settings are accepted, and every configuration builds (a file with a mistake fails here, not in
//! a user's hour-long sweep). Tune files (`studies/tune/cbf-cos.toml`) are the tune crate's.

use phaseswarm_runs::sweep::{file, plan::Plan};
use std::path::{Path, PathBuf};

fn sweep_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            sweep_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "toml") {
            out.push(p);
        }
    }
}

#[test]
fn every_shipped_sweep_file_plans() {
    let studies = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../studies");
    let mut files = Vec::new();
    sweep_files(&studies, &mut files);
    files.sort();
    let tune = studies.join("tune").join("cbf-cos.toml");
    let mut planned = 0;
    for f in files.iter().filter(|f| **f != tune) {
        let sweep = file::load(f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        let plan = Plan::new(sweep).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        for c in &plan.configs {
            if let Err(e) = &c.spec {
                panic!("{}: configuration {}: {e}", f.display(), c.combo.index);
            }
        }
        planned += 1;
    }
    assert!(
        planned >= 30,
        "only {planned} sweep files found under {}",
        studies.display()
    );
}
