//! Determinism and reproducibility: the same arguments give the same files, a different seed
//! moves the jittered start, and the resolved scenario reruns the run.

use super::*;
use tempfile::TempDir;

#[test]
fn same_arguments_give_identical_outputs() {
    let tmp = TempDir::new().unwrap();
    for (name, extra) in [
        ("exact", &[][..]),
        ("jitter", &["--seed", "3", "--jitter", "0.1"][..]),
        // cbf-perturb draws random perturbations from the seed every step.
        (
            "perturb",
            &[
                "--method",
                "cbf-perturb",
                "--seed",
                "5",
                "--jitter",
                "0.05",
                "--set",
                "gamma=3",
            ][..],
        ),
    ] {
        let a = tmp.path().join(format!("{name}-a"));
        let b = tmp.path().join(format!("{name}-b"));
        for dir in [&a, &b] {
            let scene = small();
            let mut args = vec!["run", p(&scene)];
            args.extend_from_slice(extra);
            args.extend_from_slice(&["--out", p(dir)]);
            ok(tmp.path(), &args);
        }
        assert_same_run(&a, &b);
    }
}

#[test]
fn a_different_seed_with_jitter_moves_the_start_positions() {
    let tmp = TempDir::new().unwrap();
    let run = |name: &str, seed: &str, jitter: &str| {
        let out = tmp.path().join(name);
        run_small(tmp.path(), &["--seed", seed, "--jitter", jitter], &out);
        out
    };
    let s1 = run("s1", "1", "0.1");
    let s2 = run("s2", "2", "0.1");
    assert_ne!(resolved_positions(&s1), resolved_positions(&s2));
    assert_ne!(
        read_bytes(&s1.join("series.csv")),
        read_bytes(&s2.join("series.csv"))
    );
    let first_frame =
        |d: &Path| Csv::read(&d.join("trajectories.csv")).rows[..SMALL_ROBOTS].to_vec();
    assert_ne!(first_frame(&s1), first_frame(&s2));
    // Each coordinate moves by at most the jitter.
    let base = run("base", "0", "0");
    for d in [&s1, &s2] {
        for (r0, r) in first_frame(&base).iter().zip(first_frame(d)) {
            for c in [3, 4] {
                let (a, b): (f64, f64) = (r0[c].parse().unwrap(), r[c].parse().unwrap());
                assert!(
                    (a - b).abs() <= 0.1 + 1e-12,
                    "moved by {} > 0.1",
                    (a - b).abs()
                );
            }
        }
    }
    // Without jitter the seed does not move anything (cbf-cos draws nothing else).
    let z1 = run("z1", "1", "0");
    let z2 = run("z2", "2", "0");
    assert_eq!(resolved_positions(&z1), resolved_positions(&z2));
    assert_eq!(resolved_positions(&z1), resolved_positions(&base));
    assert_eq!(
        read_bytes(&z1.join("series.csv")),
        read_bytes(&z2.join("series.csv"))
    );
}

#[test]
fn rerunning_the_resolved_scenario_reproduces_the_run() {
    let tmp = TempDir::new().unwrap();
    for (name, extra) in [
        ("exact", &["--method", "cbf"][..]),
        (
            "jitter",
            &["--seed", "9", "--jitter", "0.1", "--set", "gamma=2"][..],
        ),
        (
            "perturb",
            &["--method", "cbf-perturb", "--seed", "4", "--jitter", "0.08"][..],
        ),
    ] {
        let first = tmp.path().join(format!("{name}-first"));
        let scene = small();
        let mut args = vec!["run", p(&scene)];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["--out", p(&first)]);
        ok(tmp.path(), &args);

        let again = tmp.path().join(format!("{name}-again"));
        let resolved = first.join("scenario.resolved.toml");
        ok(tmp.path(), &["run", p(&resolved), "--out", p(&again)]);
        for f in ["series.csv", "trajectories.csv", "scenario.resolved.toml"] {
            assert!(
                read_bytes(&first.join(f)) == read_bytes(&again.join(f)),
                "{name}: {f} differs on re-run"
            );
        }
        let (a, b) = (summary(&first), summary(&again));
        for key in [
            "method",
            "seed",
            "params",
            "min_pair_distance",
            "min_obstacle_clearance",
            "success_time",
            "steps",
        ] {
            assert_eq!(a[key], b[key], "{name}: summary.{key}");
        }
    }
}
