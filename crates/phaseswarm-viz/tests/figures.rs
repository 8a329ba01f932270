//! Render every figure from synthetic recordings of the narrow-passage scene and check the files.

use phaseswarm_core::scenario::narrow_passage;
use phaseswarm_core::{Frame, QpTag, RobotSample, Scenario, SeriesRow, Vec2};
use phaseswarm_viz::{
    CENTER_DISTANCE_LABEL, MIN_DISTANCE_LABEL, PHASE_LABEL, TIME_LABEL, VizError,
    center_distance_figure, min_distance_figure, pick_snapshot_frames, snapshot_figure,
};
use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// A plausible synthetic run: the block drifts in +x and squeezes through the gap; phases grow
/// with time and are higher behind the leader; a few robots have relaxed QPs.
fn synthetic_frames(s: &Scenario) -> Vec<Frame> {
    (0..=200)
        .map(|k| {
            let t = k as f64;
            let shift = 0.035 * t;
            let lead0 = s.robots[s.leader];
            let lead_x = lead0.x + shift;
            let robots = s
                .robots
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    let x = p.x + shift;
                    let squeeze = 1.0 - 0.6 * (-((x - 8.0) / 1.5).powi(2)).exp();
                    let position = Vec2::new(x, 8.0 + (p.y - 8.0) * squeeze);
                    let phase = 0.5 * t + 0.3 * (lead_x - x) + 0.1 * (i as f64 + 0.2 * t).sin();
                    let qp = if (i + k) % 7 == 0 {
                        QpTag::Relaxed
                    } else {
                        QpTag::Solved
                    };
                    RobotSample {
                        position,
                        velocity: Vec2::new(0.035, 0.0),
                        phase,
                        input: Vec2::ZERO,
                        qp,
                    }
                })
                .collect();
            Frame {
                step: k * 100,
                t,
                leader: s.leader,
                robots,
            }
        })
        .collect()
}

fn rows(f: impl Fn(f64) -> (f64, f64)) -> Vec<SeriesRow> {
    (0..=2000)
        .map(|k| {
            let t = k as f64 * 0.1;
            let (d, c) = f(t);
            SeriesRow {
                t,
                min_pair_distance: d,
                min_obstacle_clearance: 1.0,
                center_distance: c,
                mean_speed: 0.05,
                followers_ahead: 0,
            }
        })
        .collect()
}

fn forces_rows() -> Vec<SeriesRow> {
    rows(|t| {
        (
            0.62 + 0.3 * (t / 9.0).cos() + 0.05 * (t * 1.7).sin(),
            9.0 - 3.2 * (1.0 - (-t / 40.0).exp()),
        )
    })
}

fn cbf_rows() -> Vec<SeriesRow> {
    rows(|t| (0.9 + 0.08 * (t / 7.0).sin(), (9.0 - 0.045 * t).max(0.6)))
}

/// Decoded PNG: (width, height, distinct colours, fraction of non-white pixels).
fn png_stats(path: &Path) -> (u32, u32, usize, f64, image::RgbImage) {
    let img = image::open(path).expect("PNG decodes").to_rgb8();
    let (w, h) = img.dimensions();
    let colors: HashSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    let ink = img.pixels().filter(|p| p.0 != [255, 255, 255]).count() as f64 / (w * h) as f64;
    (w, h, colors.len(), ink, img)
}

fn svg_text(paths: &[PathBuf]) -> String {
    assert_eq!(paths.len(), 2);
    assert_eq!(paths[0].extension().unwrap(), "png");
    assert_eq!(paths[1].extension().unwrap(), "svg");
    for p in paths {
        assert!(p.is_file(), "{} missing", p.display());
    }
    let svg = std::fs::read_to_string(&paths[1]).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    assert!(svg.contains("<text"), "SVG carries real text");
    svg
}

/// Only the two figure files are in `dir`: no temporary left behind.
fn only_figures(dir: &Path, stem: &str) {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, vec![format!("{stem}.png"), format!("{stem}.svg")]);
}

/// With `PHASESWARM_VIZ_SAMPLES=DIR`, also copy the figure there for a human to look at.
fn keep_sample(paths: &[PathBuf]) {
    if let Some(dir) = std::env::var_os("PHASESWARM_VIZ_SAMPLES") {
        std::fs::create_dir_all(&dir).unwrap();
        for p in paths {
            std::fs::copy(p, Path::new(&dir).join(p.file_name().unwrap())).unwrap();
        }
    }
}

#[test]
fn min_distance_figure_is_drawn() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (forces_rows(), cbf_rows());
    let p = narrow_passage().params;
    let start = Instant::now();
    let paths = min_distance_figure(
        &dir.path().join("fig6"),
        &[("(a) forces", &a), ("(b) cbf", &b)],
        p.safety_distance,
        p.standard_distance,
    )
    .unwrap();
    eprintln!("fig6: {:?}", start.elapsed());
    let svg = svg_text(&paths);
    for label in [
        TIME_LABEL,
        MIN_DISTANCE_LABEL,
        "(a) forces",
        "(b) cbf",
        "safety distance r_s = 0.8 m",
    ] {
        assert!(svg.contains(label), "SVG lacks {label:?}");
    }
    let (w, h, colors, ink, img) = png_stats(&paths[0]);
    assert_eq!((w, h), (1200, 500));
    // Thresholds (measured at this commit: 260 colours, ink 0.056, 10,086 / 1,803 / 1,878
    // pixels of the three line colours) are set well below what a correct figure draws and well
    // above what a broken one does: antialiased text and lines give hundreds of shades, while
    // a blank or flat canvas has a handful; axes, grid and two curves cover a few per cent of
    // the canvas, and more than half means the background was not painted white.
    assert!(colors > 50, "only {colors} colours");
    assert!(ink > 0.02 && ink < 0.5, "ink {ink}");
    // The blue curve and the red and green reference lines are there: > 500 pixels of each
    // exact colour is a line across much of a panel, more than a legend swatch alone draws.
    for c in [[31, 119, 180], [214, 39, 40], [44, 160, 44]] {
        assert!(
            img.pixels().filter(|p| p.0 == c).count() > 500,
            "colour {c:?} missing"
        );
    }
    only_figures(dir.path(), "fig6");
    keep_sample(&paths);
}

#[test]
fn center_distance_figure_is_drawn() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (forces_rows(), cbf_rows());
    let paths = center_distance_figure(
        &dir.path().join("fig9"),
        &[("(a) cbf", &a), ("(b) cbf-cos", &b)],
        narrow_passage().target_radius,
    )
    .unwrap();
    let svg = svg_text(&paths);
    for label in [
        TIME_LABEL,
        CENTER_DISTANCE_LABEL,
        "(b) cbf-cos",
        "target radius = 2 m",
    ] {
        assert!(svg.contains(label), "SVG lacks {label:?}");
    }
    let (w, h, colors, ink, _) = png_stats(&paths[0]);
    assert_eq!((w, h), (1200, 500));
    // As for Fig. 6 (measured: 257 colours, ink 0.039): antialiased text and curves, a few per
    // cent of the canvas inked.
    assert!(colors > 50 && ink > 0.02, "{colors} colours, ink {ink}");
    only_figures(dir.path(), "fig9");
    keep_sample(&paths);
}

#[test]
fn snapshot_figure_is_drawn() {
    let dir = tempfile::tempdir().unwrap();
    let s = narrow_passage();
    let frames = synthetic_frames(&s);
    let picked = pick_snapshot_frames(&frames, 6);
    assert_eq!(
        picked.iter().map(|f| f.t).collect::<Vec<_>>(),
        vec![0.0, 40.0, 80.0, 120.0, 160.0, 200.0]
    );
    let start = Instant::now();
    let paths = snapshot_figure(
        &dir.path().join("fig8"),
        &s,
        &picked,
        "narrow passage, cbf-cos (synthetic)",
    )
    .unwrap();
    eprintln!("fig8: {:?}", start.elapsed());
    let svg = svg_text(&paths);
    for label in [
        PHASE_LABEL,
        "t = 0.0 s",
        "t = 200.0 s",
        "x (m)",
        "y (m)",
        "narrow passage, cbf-cos (synthetic)",
    ] {
        assert!(svg.contains(label), "SVG lacks {label:?}");
    }
    let (w, h, colors, ink, img) = png_stats(&paths[0]);
    assert_eq!((w, h), (1500, 1000));
    // Measured at this commit: 1,786 colours, ink 0.56, 1,197 pure-red pixels. The phase
    // colours of 20 robots in 6 panels plus the colour bar give far more than 100 shades; the
    // obstacles and discs of six panels ink more than 5 % of the canvas.
    assert!(colors > 100, "only {colors} colours");
    assert!(ink > 0.05, "ink {ink}");
    // Leader rings (red, one per panel, about 200 pixels each as measured; the bound of 300
    // fails when the rings are missing or fewer than two are drawn) and the viridis ends
    // (colour bar) are drawn.
    assert!(img.pixels().filter(|p| p.0 == [230, 0, 0]).count() > 300);
    for c in [[68, 1, 84], [253, 231, 37]] {
        assert!(
            img.pixels().any(|p| p.0 == c),
            "colour bar end {c:?} missing"
        );
    }
    only_figures(dir.path(), "fig8");
    keep_sample(&paths);

    // Fewer frames than the grid holds is fine; the file is replaced in place.
    let again = snapshot_figure(&dir.path().join("fig8"), &s, &picked[..2], "").unwrap();
    assert_eq!(again, paths);
    only_figures(dir.path(), "fig8");
}

#[test]
fn missing_directory_is_an_error_naming_the_path_and_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let stem = dir.path().join("no-such-dir").join("fig");
    let (a, b) = (forces_rows(), cbf_rows());
    let s = narrow_passage();
    let frames = synthetic_frames(&s);
    let picked = pick_snapshot_frames(&frames, 6);
    let errors: Vec<VizError> = vec![
        min_distance_figure(&stem, &[("(a)", &a), ("(b)", &b)], 0.8, 1.0).unwrap_err(),
        center_distance_figure(&stem, &[("(a)", &a)], 2.0).unwrap_err(),
        snapshot_figure(&stem, &s, &picked, "t").unwrap_err(),
    ];
    for e in errors {
        let msg = e.to_string();
        assert!(msg.contains(&stem.display().to_string()), "{msg}");
        assert!(
            e.path().starts_with(dir.path().join("no-such-dir")),
            "{msg}"
        );
        assert!(matches!(e, VizError::Io { .. }), "{e:?}");
    }
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "nothing may be left behind"
    );
}

#[test]
fn unusable_input_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let stem = dir.path().join("bad");
    let s = narrow_passage();
    let frames = synthetic_frames(&s);
    let seven: Vec<&Frame> = frames.iter().take(7).collect();
    let e = snapshot_figure(&stem, &s, &seven, "").unwrap_err();
    assert!(
        matches!(e, VizError::Input { .. }) && e.to_string().contains("got 7"),
        "{e}"
    );
    assert!(snapshot_figure(&stem, &s, &[], "").is_err());
    let mut broken = frames[0].clone();
    broken.leader = 99;
    assert!(
        snapshot_figure(&stem, &s, &[&broken], "")
            .unwrap_err()
            .to_string()
            .contains("leader index 99")
    );
    assert!(min_distance_figure(&stem, &[], 0.8, 1.0).is_err());
    let a = cbf_rows();
    assert!(min_distance_figure(&stem, &[("a", &a)], f64::NAN, 1.0).is_err());
    assert!(center_distance_figure(&stem, &[("a", &a)], -1.0).is_err());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn degenerate_data_still_draws() {
    // One robot (distances are inf), a single row, all phases equal.
    let dir = tempfile::tempdir().unwrap();
    let one = [SeriesRow {
        t: 0.0,
        min_pair_distance: f64::INFINITY,
        min_obstacle_clearance: f64::INFINITY,
        center_distance: 3.0,
        mean_speed: 0.0,
        followers_ahead: 0,
    }];
    min_distance_figure(&dir.path().join("a"), &[("only", &one)], 0.8, 1.0).unwrap();
    center_distance_figure(&dir.path().join("b"), &[("only", &one)], 2.0).unwrap();
    let s = narrow_passage();
    let mut f = synthetic_frames(&s).swap_remove(0);
    for r in &mut f.robots {
        r.phase = 0.0;
    }
    snapshot_figure(&dir.path().join("c"), &s, &[&f], "flat").unwrap();
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 6);
}

#[test]
fn four_runs_side_by_side() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (forces_rows(), cbf_rows());
    let panels = [
        ("(a) forces", &a[..]),
        ("(b) cbf", &b[..]),
        ("(c) cbf-cos", &b[..]),
        ("(d) cbf-perturb", &a[..]),
    ];
    let paths = min_distance_figure(&dir.path().join("fig6-all"), &panels, 0.8, 1.0).unwrap();
    let svg = svg_text(&paths);
    assert!(svg.contains("(d) cbf-perturb"));
    let (w, h, ..) = png_stats(&paths[0]);
    assert_eq!((w, h), (1200, 500));
    if let Some(dir) = std::env::var_os("PHASESWARM_VIZ_SAMPLES_EXTRA") {
        std::fs::copy(&paths[0], Path::new(&dir).join("fig6-all.png")).unwrap();
    }
}
