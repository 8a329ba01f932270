//! `phaseswarm animate`, `view` and `export` end to end: what each prints on a run directory of
//! the small scene, and the flags the command line itself rejects (the drivers are tested in
//! phaseswarm-viz's tests/run_dirs.rs).

use std::fs;
use tempfile::TempDir;

mod common;
use common::{fixture, ok, s, text};

#[test]
fn animate_view_and_export_print_what_they_wrote() {
    let tmp = TempDir::new().unwrap();
    let run = tmp.path().join("run");
    let small = fixture("small-gap.toml");
    ok(tmp.path(), &["run", s(&small), "--out", s(&run)]);
    let out = text(&ok(tmp.path(), &["animate", s(&run)]).stdout);
    assert!(
        out.contains("animation.gif") && out.contains(" frames of 720x600"),
        "{out}"
    );
    let png = tmp.path().join("f.png");
    let out = text(
        &ok(
            tmp.path(),
            &["animate", s(&run), "--out", s(&png), "--at", "5"],
        )
        .stdout,
    );
    assert!(out.contains("f.png: one 720x600 frame"), "{out}");
    // A given colour scale (a negative first end, as REPORT.md writes it) gives another still.
    let scaled = tmp.path().join("g.png");
    ok(
        tmp.path(),
        &[
            "animate",
            s(&run),
            "--out",
            s(&scaled),
            "--at",
            "5",
            "--phase-range=-10,-9",
        ],
    );
    assert_ne!(
        std::fs::read(&png).unwrap(),
        std::fs::read(&scaled).unwrap()
    );
    let out = text(&ok(tmp.path(), &["view", s(&run)]).stdout);
    assert!(
        out.contains("viewer.html") && out.contains("open it in a web browser"),
        "{out}"
    );
    let out = text(&ok(tmp.path(), &["view", s(&run), "--max-samples", "200"]).stdout);
    assert!(out.contains("(down-sampled)"), "{out}");
    let out = text(&ok(tmp.path(), &["export", s(&run)]).stdout);
    assert!(
        out.contains("foxglove.mcap") && out.contains("/scene"),
        "{out}"
    );
    let out = text(&ok(tmp.path(), &["export", s(&run), "--profile", "ros2"]).stdout);
    assert!(
        out.contains("ros2.mcap") && out.contains("/markers"),
        "{out}"
    );

    // What the command line rejects, and an MP4 without ffmpeg on PATH: exit 2, nothing written.
    let r = s(&run);
    let mp4 = tmp.path().join("a.mp4");
    for (args, needles) in [
        (&["animate", r, "--fps", "nan"][..], &["--fps"][..]),
        (&["animate", r, "--speed", "fast"], &["--speed"]),
        (
            &["animate", r, "--size", "big"],
            &["--size", "WIDTHxHEIGHT"],
        ),
        (
            &["animate", r, "--phase-range", "0.1,-0.5"],
            &["--phase-range", "below"],
        ),
        (&["view", r, "--max-samples", "5"], &["--max-samples"]),
        (&["export", r, "--format", "bag"], &["mcap"]),
        (&["export", r, "--profile", "ros1"], &["foxglove", "ros2"]),
        (
            &["animate", r, "--out", s(&mp4)],
            &["ffmpeg", "PATH", "GIF"],
        ),
    ] {
        let o = common::PHASESWARM
            .command(args)
            .env("PATH", tmp.path().join("no-bin"))
            .output()
            .unwrap();
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        for n in needles {
            assert!(err.contains(n), "{args:?}: no `{n}` in {err}");
        }
    }
    assert!(!mp4.exists());
    let mut names: Vec<String> = fs::read_dir(&run)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            ".phaseswarm-output.json",
            "animation.gif",
            "foxglove.mcap",
            "ros2.mcap",
            "scenario.resolved.toml",
            "series.csv",
            "summary.json",
            "trajectories.csv",
            "viewer.html"
        ]
    );
}
